//! Bake stage: sky light for points of the scene.
//!
//! In: a [`skylit_visibility::Bvh`] of the scene's occluding triangles and
//! the sky settings. Out: per-point AO [`ao::Estimate`]s (value, standard
//! error, rays traced), in parallel and deterministic.
//!
//! - [`ao`]: the per-point AO estimator ([`ao::AoEngine`]).
//! - [`lightmap`]: the per-texel bake of atlas pages ([`lightmap::bake_lightmaps`]).
//! - [`shares`]: a global direction set split among a texel's samples
//!   ([`shares::TexelShares`]), and the texel's estimate over its shares.
//! - [`directional`]: the same bake with a per-direction visibility backend
//!   and a global direction set ([`directional::bake_lightmaps_directional`]).
//! - [`vertices`]: the per-vertex bake with adaptive subdivision ([`vertices::bake_vertices`]).
//! - [`weighted`]: points through a per-direction backend with the
//!   caller's directions and weights (sun positions, sky patches).

pub mod ao;
pub mod directional;
pub mod lightmap;
pub mod shares;
pub mod vertices;
pub mod weighted;
