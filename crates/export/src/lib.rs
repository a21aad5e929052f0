//! skylit export stage (to be built).
