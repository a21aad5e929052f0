//! Building: binned SAH binary tree, then collapse into 4-wide nodes.

use glam::Vec3;

use super::{Bvh, Node4, Tri4, EMPTY, LANES, LEAF_BIT, MAX_BUILD_DEPTH, NO_TRIANGLE};

/// SAH bins per axis.
const BINS: usize = 16;
/// Largest leaf: one 4-lane pack.
const MAX_LEAF: usize = LANES;
/// Cost of a node visit relative to a pack test (both are one 4-lane test).
const TRAVERSAL_COST: f32 = 1.0;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Aabb {
    lo: Vec3,
    hi: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
    };

    fn grow(&mut self, other: &Aabb) {
        self.lo = self.lo.min(other.lo);
        self.hi = self.hi.max(other.hi);
    }

    fn grow_point(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }

    /// Half the surface area (the SAH only compares areas).
    fn half_area(&self) -> f32 {
        let e = self.hi - self.lo;
        if e.x < 0.0 {
            return 0.0;
        }
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// A triangle while building: its box, centroid and input index.
#[derive(Debug, Clone, Copy)]
struct Prim {
    bounds: Aabb,
    centroid: Vec3,
    id: u32,
}

/// A node of the binary build tree.
#[derive(Debug, Clone)]
struct BinNode {
    bounds: Aabb,
    /// Leaf: prims `[start, start + count)`; inner: `count == 0`, children.
    start: usize,
    count: usize,
    left: usize,
    right: usize,
}

impl Bvh {
    /// Builds the BVH over `triangles` (local frame). Triangles with a
    /// non-finite corner are kept as degenerate points at the origin: they
    /// keep their place in the numbering but never occlude.
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        // keep the input, making non-finite triangles harmless
        let mut non_finite = 0;
        let triangles: Vec<[Vec3; 3]> = triangles
            .iter()
            .map(|t| {
                if t.iter().all(|p| p.is_finite()) {
                    *t
                } else {
                    non_finite += 1;
                    [Vec3::ZERO; 3]
                }
            })
            .collect();

        // one build primitive per triangle
        let mut prims: Vec<Prim> = triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let mut bounds = Aabb::EMPTY;
                t.iter().for_each(|&p| bounds.grow_point(p));
                Prim {
                    bounds,
                    centroid: (bounds.lo + bounds.hi) * 0.5,
                    id: i as u32,
                }
            })
            .collect();

        // binary tree by binned SAH
        let mut bin_nodes = Vec::with_capacity(2 * prims.len().max(1));
        if !prims.is_empty() {
            let n = prims.len();
            build_binary(&mut prims, 0, n, 0, &mut bin_nodes);
        }

        // collapse into 4-wide nodes, packs in depth-first order
        let mut bvh = Bvh {
            nodes: Vec::new(),
            packs: Vec::new(),
            pack_ids: Vec::new(),
            triangles,
            non_finite,
        };
        if bin_nodes.is_empty() {
            bvh.nodes.push(empty_node());
        } else {
            bvh.collapse(&bin_nodes, &prims, 0);
        }
        #[cfg(debug_assertions)]
        bvh.assert_well_formed();
        bvh
    }

    /// Emits the 4-wide node for binary node `b` (and everything below it);
    /// returns its index.
    fn collapse(&mut self, bin: &[BinNode], prims: &[Prim], b: usize) -> u32 {
        let index = self.nodes.len();
        self.nodes.push(empty_node());

        // gather up to 4 children by opening the largest inner child
        let mut children: Vec<usize> = if bin[b].count > 0 {
            vec![b]
        } else {
            vec![bin[b].left, bin[b].right]
        };
        while children.len() < LANES {
            let widest = children
                .iter()
                .enumerate()
                .filter(|(_, &c)| bin[c].count == 0)
                .max_by(|(_, &a), (_, &c)| {
                    bin[a]
                        .bounds
                        .half_area()
                        .total_cmp(&bin[c].bounds.half_area())
                });
            let Some((slot, &c)) = widest else { break };
            children[slot] = bin[c].left;
            children.insert(slot + 1, bin[c].right);
        }

        // fill the slots: leaves become packs, inner nodes recurse
        for (slot, &c) in children.iter().enumerate() {
            let node = &bin[c];
            let link = if node.count > 0 {
                LEAF_BIT | self.push_pack(&prims[node.start..node.start + node.count])
            } else {
                self.collapse(bin, prims, c)
            };
            let n = &mut self.nodes[index];
            for axis in 0..3 {
                n.bounds[2 * axis][slot] = pad_down(node.bounds.lo[axis]);
                n.bounds[2 * axis + 1][slot] = pad_up(node.bounds.hi[axis]);
            }
            n.child[slot] = link;
            if link & LEAF_BIT != 0 {
                n.leaves |= 1 << slot;
            }
        }
        index as u32
    }

    /// Stores up to 4 triangles as one SoA pack; returns its index.
    fn push_pack(&mut self, leaf: &[Prim]) -> u32 {
        let mut pack = Tri4 {
            v0: [[0.0; LANES]; 3],
            e1: [[0.0; LANES]; 3],
            e2: [[0.0; LANES]; 3],
        };
        let mut ids = [NO_TRIANGLE; LANES];
        for (lane, prim) in leaf.iter().enumerate() {
            let [a, b, c] = self.triangles[prim.id as usize];
            let (e1, e2) = (b - a, c - a);
            for axis in 0..3 {
                pack.v0[axis][lane] = a[axis];
                pack.e1[axis][lane] = e1[axis];
                pack.e2[axis][lane] = e2[axis];
            }
            ids[lane] = prim.id;
        }
        self.packs.push(pack);
        self.pack_ids.push(ids);
        (self.packs.len() - 1) as u32
    }
}

/// A node with 4 empty slots.
fn empty_node() -> Node4 {
    let mut bounds = [[0.0; LANES]; 6];
    for axis in 0..3 {
        bounds[2 * axis] = [f32::INFINITY; LANES];
        bounds[2 * axis + 1] = [f32::NEG_INFINITY; LANES];
    }
    Node4 {
        bounds,
        child: [EMPTY; LANES],
        leaves: 0,
    }
}

/// Builds the binary subtree over `prims[start..end]`; returns its node index.
fn build_binary(
    prims: &mut [Prim],
    start: usize,
    end: usize,
    depth: usize,
    out: &mut Vec<BinNode>,
) -> usize {
    // bounds of the boxes and of the centroids
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for p in &prims[start..end] {
        bounds.grow(&p.bounds);
        cbounds.grow_point(p.centroid);
    }
    let count = end - start;
    let index = out.len();
    out.push(BinNode {
        bounds,
        start,
        count,
        left: 0,
        right: 0,
    });
    if count == 1 {
        return index;
    }

    // choose a split: binned SAH, or the object median when too deep or flat
    let split = if depth < MAX_BUILD_DEPTH / 2 {
        sah_split(&prims[start..end], &bounds, &cbounds)
    } else {
        None
    };
    let mid = match split {
        Some(SahSplit::Leaf) if count <= MAX_LEAF => return index,
        Some(SahSplit::At { axis, bin }) => {
            let scale = BINS as f32 / (cbounds.hi[axis] - cbounds.lo[axis]);
            let lo = cbounds.lo[axis];
            let slice = &mut prims[start..end];
            let mut i = 0;
            for j in 0..slice.len() {
                if bin_of(slice[j].centroid[axis], lo, scale) < bin {
                    slice.swap(i, j);
                    i += 1;
                }
            }
            start + i
        }
        _ => median_split(&mut prims[start..end], &cbounds) + start,
    };
    if count <= MAX_LEAF && (mid == start || mid == end) {
        return index;
    }

    // children
    let left = build_binary(prims, start, mid, depth + 1, out);
    let right = build_binary(prims, mid, end, depth + 1, out);
    out[index].count = 0;
    out[index].left = left;
    out[index].right = right;
    index
}

/// The result of the SAH: make a leaf, or split at a bin boundary.
enum SahSplit {
    Leaf,
    At { axis: usize, bin: usize },
}

/// Bin of a centroid coordinate.
#[inline]
fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// Best split over 16 bins on each axis, or leaf if that is cheaper; `None`
/// when all centroids coincide.
fn sah_split(prims: &[Prim], bounds: &Aabb, cbounds: &Aabb) -> Option<SahSplit> {
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        let extent = cbounds.hi[axis] - cbounds.lo[axis];
        if extent <= 0.0 || !extent.is_finite() {
            continue;
        }
        // fill the bins
        let scale = BINS as f32 / extent;
        let mut boxes = [Aabb::EMPTY; BINS];
        let mut counts = [0usize; BINS];
        for p in prims {
            let b = bin_of(p.centroid[axis], cbounds.lo[axis], scale);
            boxes[b].grow(&p.bounds);
            counts[b] += 1;
        }
        // sweep from the right, then from the left
        let mut right_cost = [0.0f32; BINS];
        let (mut acc, mut n) = (Aabb::EMPTY, 0);
        for b in (1..BINS).rev() {
            acc.grow(&boxes[b]);
            n += counts[b];
            right_cost[b] = acc.half_area() * n as f32;
        }
        let (mut acc, mut n) = (Aabb::EMPTY, 0);
        for b in 1..BINS {
            acc.grow(&boxes[b - 1]);
            n += counts[b - 1];
            if n == 0 || n == prims.len() {
                continue;
            }
            let cost = acc.half_area() * n as f32 + right_cost[b];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    let (cost, axis, bin) = best?;
    let area = bounds.half_area();
    let split_cost = TRAVERSAL_COST
        + if area > 0.0 {
            cost / area
        } else {
            prims.len() as f32
        };
    let leaf_cost = prims.len().div_ceil(LANES) as f32;
    if prims.len() <= MAX_LEAF && leaf_cost <= split_cost {
        Some(SahSplit::Leaf)
    } else {
        Some(SahSplit::At { axis, bin })
    }
}

/// Splits at the object median of the widest centroid axis; returns the
/// count of the left half (always 1..len).
fn median_split(prims: &mut [Prim], cbounds: &Aabb) -> usize {
    let e = cbounds.hi - cbounds.lo;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = prims.len() / 2;
    prims.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    mid
}

/// Box faces are moved outward by at least one ulp and at least
/// [`FACE_PAD_M`]: a ray that runs exactly in a box's face plane (a zero
/// direction component, whose reciprocal the traversal makes ±1e30) would
/// otherwise leave the box at t = 0 and miss the hits on that face which the
/// per-triangle test (and the oracle) finds. With the pad it stays inside
/// for 1e10 m.
const FACE_PAD_M: f32 = 1e-20;

/// `x` moved down by the face pad.
fn pad_down(x: f32) -> f32 {
    x.next_down().min(x - FACE_PAD_M)
}

/// `x` moved up by the face pad.
fn pad_up(x: f32) -> f32 {
    x.next_up().max(x + FACE_PAD_M)
}
