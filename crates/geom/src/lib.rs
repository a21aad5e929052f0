//! skylit geom stage (to be built).
