//! skylit visibility stage (to be built).
