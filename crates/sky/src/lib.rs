//! Sky stage: where light comes from and how much of it.
//!
//! In: a sky model ([`Sky`]) and a way of sampling it ([`Sampling`]).
//! Out: either fixed, normalised sets of [`Directions`] shared by many
//! points (the paper's Ω′, as [`DirectionSets`] that interleave so that
//! neighbouring texels see different ones; what the per-direction
//! backends answer), or a [`CosineLattice`] that draws stratified
//! cosine-weighted directions around each point's normal, seeded from the
//! point's position.
//!
//! Both follow the one AO formula of `DESIGN.md`:
//! `A = Σ w_i V_i max(0, d_i·n) / Σ w_i max(0, d_i·up)` with `w_i` the
//! solid-angle weight times the radiance `L(d_i)`. Directions at or below the
//! horizon (`d.z <= 0`, local z is up) are dark: never traced, never counted.
//! Open horizontal ground therefore gets exactly 1.0 under every sky.

mod directions;
mod lattice;
mod radiance;
mod sets;

pub use directions::Directions;
pub use lattice::{tangent_frame, CosineLattice, PointFrame};
pub use radiance::Sky;
pub use sets::{DirectionSets, Sampling};

use glam::Vec3;

/// Errors of the sky stage: a direction set that breaks the [`Directions`]
/// invariant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkyError {
    /// A direction set needs at least one direction.
    #[error("direction set is empty")]
    Empty,
    /// Directions and weights have different lengths.
    #[error("{directions} directions but {weights} weights")]
    LengthMismatch {
        /// Number of directions given.
        directions: usize,
        /// Number of weights given.
        weights: usize,
    },
    /// A direction is not a unit vector (or not finite).
    #[error("direction {index} {dir:?} has length {length}, needs 1")]
    NotUnit {
        /// Index in the set.
        index: usize,
        /// The direction.
        dir: Vec3,
        /// Its length.
        length: f32,
    },
    /// A direction is at or below the horizon: it is dark and must not be in a set.
    #[error("direction {index} {dir:?} is not above the horizon (z <= 0)")]
    BelowHorizon {
        /// Index in the set.
        index: usize,
        /// The direction.
        dir: Vec3,
    },
    /// A number of interleaved direction sets out of range.
    #[error("{count} direction sets, needs 1 to {max}")]
    BadSetCount {
        /// Sets asked for.
        count: u32,
        /// Most allowed.
        max: u32,
    },
    /// A weight is zero, negative or not finite.
    #[error("direction {index} has weight {weight}, needs a finite value > 0")]
    BadWeight {
        /// Index in the set.
        index: usize,
        /// The weight.
        weight: f32,
    },
}
