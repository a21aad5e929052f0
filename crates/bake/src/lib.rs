//! skylit bake stage (to be built).
