//! skylit sky stage (to be built).
