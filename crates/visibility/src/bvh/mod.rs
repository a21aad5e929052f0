//! The 4-wide BVH: layout, the ray and hit types, and the per-lane triangle
//! test shared with the oracle. Building, traversal and validation live in
//! their own files, each an `impl Bvh` block.

mod build;
pub(crate) mod traverse;
mod validate;

use glam::Vec3;

/// Lanes per node and per leaf pack.
pub(crate) const LANES: usize = 4;
/// Child link of an unused slot.
pub(crate) const EMPTY: u32 = u32::MAX;
/// Set in a child link that names a leaf pack (the rest is the pack index).
pub(crate) const LEAF_BIT: u32 = 1 << 31;
/// Triangle id of a padding lane in a pack.
pub(crate) const NO_TRIANGLE: u32 = u32::MAX;
/// Deepest binary tree the builder makes (beyond this it splits at the
/// object median, which halves the count); the traversal stack is sized from
/// it: a 4-wide node pushes at most 3 children per level.
pub(crate) const MAX_BUILD_DEPTH: usize = 96;
/// Traversal stack entries.
pub(crate) const STACK_SIZE: usize = 3 * MAX_BUILD_DEPTH + 4;

/// A node of the 4-wide BVH: the boxes of its 4 children in SoA layout.
///
/// `bounds[2 * axis]` holds the 4 minima and `bounds[2 * axis + 1]` the 4
/// maxima of that axis, so a ray picks its near and far plane per axis once
/// (by the sign of its direction) and each visit is one branch-free 4-lane
/// slab test. 6 × 16 + 16 + 4 = 116 bytes of fields in 128 (aligned to 64:
/// exactly two cache lines; the leaf mask lives in what would otherwise be
/// padding).
/// Unused slots have an empty box (min = +∞, max = −∞), which no ray enters.
#[derive(Debug, Clone, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node4 {
    pub(crate) bounds: [[f32; LANES]; 6],
    /// Child links: a node index, `LEAF_BIT | pack index`, or `EMPTY`.
    pub(crate) child: [u32; LANES],
    /// Bit `slot` set when `child[slot]` is a leaf pack: the traversal splits
    /// the slab test's hit mask into leaves and inner nodes with two ANDs
    /// instead of a data-dependent branch per hit child.
    pub(crate) leaves: u32,
}

/// Up to 4 triangles in SoA layout, precomputed for Möller–Trumbore:
/// `v0` and the edges `e1 = v1 − v0`, `e2 = v2 − v0` per axis. Padding lanes
/// are all zero (determinant 0: never hit). 144 bytes of fields in 192
/// (aligned to 64: three whole cache lines, where 144 unaligned bytes
/// would straddle three or four).
#[derive(Debug, Clone, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Tri4 {
    pub(crate) v0: [[f32; LANES]; 3],
    pub(crate) e1: [[f32; LANES]; 3],
    pub(crate) e2: [[f32; LANES]; 3],
}

// the sizes the docs above state
const _: () = assert!(std::mem::size_of::<Node4>() == 128 && std::mem::align_of::<Node4>() == 64);
const _: () = assert!(std::mem::size_of::<Tri4>() == 192 && std::mem::align_of::<Tri4>() == 64);

/// A bounding volume hierarchy over f32 triangles in the local frame.
///
/// Invariant (see [`Bvh::assert_well_formed`]): every child box contains
/// everything below it, every input triangle is in exactly one leaf lane,
/// and the tree is no deeper than the traversal stack allows. Node 0 is the
/// root. Triangle numbers in [`Hit`] are indices into the input slice.
#[derive(Debug, Clone)]
pub struct Bvh {
    pub(crate) nodes: Vec<Node4>,
    pub(crate) packs: Vec<Tri4>,
    /// Input triangle index per pack lane (`NO_TRIANGLE` for padding).
    pub(crate) pack_ids: Vec<[u32; LANES]>,
    /// The input triangles, in input order (non-finite ones made degenerate).
    pub(crate) triangles: Vec<[Vec3; 3]>,
    /// Triangles with a non-finite corner, kept as degenerate points.
    pub(crate) non_finite: usize,
}

/// A ray: origin and unit direction in the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Origin (already moved off its surface, see [`crate::offset_ray_origin`]).
    pub origin: Vec3,
    /// Direction (unit length for `t` in metres).
    pub dir: Vec3,
}

/// The nearest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray (in units of `dir`).
    pub t: f32,
    /// Index of the triangle in the slice given to [`Bvh::build`].
    pub triangle: u32,
    /// Barycentric coordinate of corner 1 (hit = v0 + u (v1 − v0) + v (v2 − v0)).
    pub u: f32,
    /// Barycentric coordinate of corner 2.
    pub v: f32,
}

impl Bvh {
    /// Number of input triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The input triangles, in input order (so `Hit::triangle` indexes them).
    pub fn triangles(&self) -> &[[Vec3; 3]] {
        &self.triangles
    }

    /// Number of 4-wide nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of 4-triangle leaf packs.
    pub fn pack_count(&self) -> usize {
        self.packs.len()
    }

    /// Mean number of used child slots per node (of 4).
    pub fn mean_children(&self) -> f32 {
        let used: usize = self
            .nodes
            .iter()
            .map(|n| n.child.iter().filter(|&&c| c != EMPTY).count())
            .sum();
        used as f32 / self.nodes.len().max(1) as f32
    }

    /// Input triangles that had a non-finite corner; they never occlude.
    pub fn non_finite_triangles(&self) -> usize {
        self.non_finite
    }

    /// Box of the whole scene, `(min, max)`; empty (min > max) without triangles.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let r = &self.nodes[0].bounds;
        let lo = Vec3::new(
            fold(&r[0], f32::min),
            fold(&r[2], f32::min),
            fold(&r[4], f32::min),
        );
        let hi = Vec3::new(
            fold(&r[1], f32::max),
            fold(&r[3], f32::max),
            fold(&r[5], f32::max),
        );
        (lo, hi)
    }
}

/// Folds the 4 lanes of a bound row.
fn fold(row: &[f32; LANES], f: fn(f32, f32) -> f32) -> f32 {
    row.iter().copied().reduce(f).unwrap_or(f32::NAN)
}

/// Möller–Trumbore for one triangle given as `v0, e1, e2`, both faces:
/// `Some((t, u, v))` when the ray hits it at `0 < t < t_max`. Edges and
/// corners count as inside (`u, v >= 0`, `u + v <= 1`). The 4-lane pack test
/// and the oracle both call this, so they agree bit for bit.
#[inline(always)]
pub(crate) fn mt_lane(
    o: [f32; 3],
    d: [f32; 3],
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    t_max: f32,
) -> (bool, f32, f32, f32) {
    // p = d × e2, det = e1 · p
    let px = d[1] * e2[2] - d[2] * e2[1];
    let py = d[2] * e2[0] - d[0] * e2[2];
    let pz = d[0] * e2[1] - d[1] * e2[0];
    let det = e1[0] * px + e1[1] * py + e1[2] * pz;
    let inv = 1.0 / det;
    // s = o − v0, u = (s · p) / det
    let sx = o[0] - v0[0];
    let sy = o[1] - v0[1];
    let sz = o[2] - v0[2];
    let u = (sx * px + sy * py + sz * pz) * inv;
    // q = s × e1, v = (d · q) / det, t = (e2 · q) / det
    let qx = sy * e1[2] - sz * e1[1];
    let qy = sz * e1[0] - sx * e1[2];
    let qz = sx * e1[1] - sy * e1[0];
    let v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv;
    let t = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv;
    // NaN (det = 0) fails every comparison, so degenerate lanes never hit
    let hit = det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && t < t_max;
    (hit, t, u, v)
}
