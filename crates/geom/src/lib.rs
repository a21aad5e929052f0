//! Geometry beneath every stage: polygon triangulation and geodesy, all f64,
//! and the deterministic hash that seeds sampling.
//!
//! In: polygon rings as `DVec3` (any plane, any offset), geodetic coordinates.
//! Out: [`Triangulation`] (index triples into the original ring vertices,
//! plus the Newell normal and the repairs made) and ECEF / ENU positions.
//!
//! - [`triangulate()`]: Newell normal → projection onto the polygon's plane →
//!   hole bridging + ear clipping ([`earcut`]) or, for large rings and where
//!   ear clipping runs out of its step budget, a sweep-line monotone
//!   decomposition ([`monotone`], O(n log n)); checked, with a simple
//!   bridging ear-clipper as the fallback for broken rings ([`fallback`]).
//!   No Steiner points: every triangle corner is an original ring vertex.
//! - [`plane`]: Newell vectors and 2D bases of a plane.
//! - [`geodesy`]: GRS80/WGS84 geodetic ↔ ECEF, and the east-north-up frame.
//! - [`hash`]: SplitMix64 and position hashes (sky directions, atlas and
//!   render jitter, test streams).

pub mod earcut;
pub mod fallback;
pub mod geodesy;
pub mod hash;
pub mod monotone;
pub mod plane;
mod triangulate;

pub use geodesy::{ecef_to_geodetic, geodetic_to_ecef, Enu};
pub use plane::{newell, PlaneBasis};
pub use triangulate::{triangulate, GeomError, Repair, Triangulation, SWEEP_FIRST_ABOVE};
