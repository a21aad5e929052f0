//! skylit atlas stage (to be built).
