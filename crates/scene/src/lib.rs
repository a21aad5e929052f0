//! skylit scene stage (to be built).
