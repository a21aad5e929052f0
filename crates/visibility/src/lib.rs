//! Visibility stage: "is anything in the way?" for rays in the local frame.
//!
//! In: f32 triangles of the scene's local frame (`[[Vec3; 3]]`). Out: a
//! [`Bvh`] that answers [`Bvh::occluded`] (any hit before `t_max`, stops at
//! the first — all the bake asks) and [`Bvh::intersect`] (nearest [`Hit`],
//! for the renderer), one ray or a batch at a time, counting its work in
//! [`TraceStats`]. [`offset_ray_origin`] moves a surface point off its own
//! surface before it becomes a ray origin. [`oracle`] is the brute-force
//! reference the tests compare with. [`directional`] is the contract of the
//! backends that answer a whole direction set for many points at once;
//! [`depthmap`] is the paper's depth-image backend (its resolution and bias
//! rule, [`depthmap::DepthMapParams`], is shared with the GPU backend);
//! [`parallel`] is the exact per-direction backend (an irregular z-buffer
//! over the bake's points, pair for pair the BVH's answers).
//!
//! # Why our own BVH
//!
//! The bake traces billions of short, incoherent shadow rays and nothing
//! else; the layout of that one loop decides the speed. A crate such as
//! `obvhs` (0.4) is a good general CWBVH/BVH2 library, but it has its own
//! ray and triangle types and traversal callbacks, and we want to control
//! the any-hit loop (leaf tests as soon as a box is hit, nearest inner child
//! first, one stack shared by a point's ray bundle, work counters) and the
//! exact triangle test the brute-force oracle shares. Ours is about 1,200
//! lines and fully safe; the 4-lane arithmetic goes through `wide::f32x4`
//! (SSE on baseline x86-64, NEON/WASM elsewhere, plain arrays otherwise):
//! the same code written with `[f32; 4]` loops was only partly
//! autovectorised and 1.5× slower on the benchmark.
//!
//! - built as a binary BVH with binned SAH (16 bins, all three axes), then
//!   collapsed into a 4-wide BVH whose nodes hold the 4 child boxes in SoA
//!   layout (`[[f32; 4]; 6]`, 96 bytes; with the child links and leaf mask
//!   a node is 128 bytes, two cache lines) so that one node visit is one
//!   4-lane slab test;
//! - leaves are packs of up to 4 triangles, also SoA (`v0, e1, e2` as
//!   `[[f32; 4]; 3]` each), tested with a 4-lane Möller–Trumbore;
//! - any-hit traversal tests a leaf as soon as its box is hit, enters the
//!   nearest hit inner child directly and pushes the others far to near, so
//!   occluded rays meet their occluder early; a per-node leaf mask splits the
//!   slab test's hit mask without a branch per child (branch mispredictions,
//!   not arithmetic, are much of the cost of a node visit);
//!   [`Bvh::occluded_bundle`] traces the rays of one origin with one stack;
//! - both faces occlude (no backface culling); degenerate triangles and
//!   padding lanes never hit (determinant exactly 0);
//! - box tests are conservative (Ize, "Robust BVH Ray Traversal": the exit
//!   distance is scaled by 1 + 2γ₃), so the BVH never loses a hit that the
//!   per-triangle test finds: it agrees exactly with [`oracle`].
//!
//! [`Bvh::assert_well_formed`] validates the structure (tests and debug
//! builds call it).

mod bvh;
pub mod depthmap;
pub mod directional;
mod offset;
pub mod oracle;
pub mod parallel;
mod stats;

pub use bvh::{Bvh, Hit, Ray};
pub use offset::{offset_ray_origin, OFFSET_FLOOR_M};
pub use stats::TraceStats;
