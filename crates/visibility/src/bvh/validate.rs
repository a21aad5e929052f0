//! Validation of the BVH invariant, for tests and debug builds.

use super::{Bvh, EMPTY, LANES, LEAF_BIT, NO_TRIANGLE, STACK_SIZE};

impl Bvh {
    /// Panics unless the BVH is well formed: every child box contains the
    /// boxes below it (and a leaf box the corners of its triangles), every
    /// input triangle is in exactly one leaf lane, padding lanes are zero,
    /// every node is reached exactly once, and the depth fits the traversal
    /// stack.
    pub fn assert_well_formed(&self) {
        let mut seen = vec![0u32; self.triangles.len()];
        let mut node_seen = vec![false; self.nodes.len()];
        let mut pack_seen = vec![false; self.packs.len()];
        assert!(!self.nodes.is_empty(), "BVH has no root node");

        // walk from the root, carrying the box the parent gave each node
        let mut todo = vec![(0u32, None::<([f32; 3], [f32; 3])>, 1usize)];
        while let Some((node, parent_box, depth)) = todo.pop() {
            assert!(
                3 * depth < STACK_SIZE,
                "BVH depth {depth} exceeds the traversal stack"
            );
            let n = &self.nodes[node as usize];
            assert!(!node_seen[node as usize], "node {node} reached twice");
            node_seen[node as usize] = true;
            for slot in 0..LANES {
                let lo = [n.bounds[0][slot], n.bounds[2][slot], n.bounds[4][slot]];
                let hi = [n.bounds[1][slot], n.bounds[3][slot], n.bounds[5][slot]];
                let link = n.child[slot];
                assert_eq!(
                    n.leaves >> slot & 1 == 1,
                    link != EMPTY && link & LEAF_BIT != 0,
                    "node {node} slot {slot}: leaf mask disagrees with the link"
                );
                if link == EMPTY {
                    assert!(
                        (0..3).all(|a| lo[a] == f32::INFINITY && hi[a] == f32::NEG_INFINITY),
                        "node {node} slot {slot}: empty slot with a box"
                    );
                    continue;
                }
                if let Some((plo, phi)) = parent_box {
                    assert!(
                        (0..3).all(|a| plo[a] <= lo[a] && hi[a] <= phi[a]),
                        "node {node} slot {slot}: child box outside its parent's box"
                    );
                }
                if link & LEAF_BIT != 0 {
                    // a leaf: its triangles' corners inside the box, each triangle once
                    let pack = (link & !LEAF_BIT) as usize;
                    assert!(!pack_seen[pack], "pack {pack} in two leaves");
                    pack_seen[pack] = true;
                    for lane in 0..LANES {
                        let id = self.pack_ids[pack][lane];
                        let p = &self.packs[pack];
                        if id == NO_TRIANGLE {
                            assert!(
                                (0..3).all(|a| p.e1[a][lane] == 0.0 && p.e2[a][lane] == 0.0),
                                "pack {pack} lane {lane}: padding is not degenerate"
                            );
                            continue;
                        }
                        let triangle = self
                            .triangles
                            .get(id as usize)
                            .unwrap_or_else(|| panic!("pack {pack}: triangle {id} out of range"));
                        seen[id as usize] += 1;
                        for corner in triangle {
                            assert!(
                                (0..3).all(|a| lo[a] <= corner[a] && corner[a] <= hi[a]),
                                "triangle {id} outside its leaf box"
                            );
                        }
                        assert_eq!(
                            p.v0[0][lane], triangle[0].x,
                            "pack {pack} lane {lane}: v0 differs from triangle {id}"
                        );
                    }
                } else {
                    assert!(
                        (link as usize) < self.nodes.len(),
                        "node {node}: child {link} out of range"
                    );
                    todo.push((link, Some((lo, hi)), depth + 1));
                }
            }
        }

        // coverage
        if let Some(id) = seen.iter().position(|&c| c != 1) {
            panic!("triangle {id} is in {} leaves, needs exactly 1", seen[id]);
        }
        assert!(node_seen.iter().all(|&s| s), "unreachable nodes");
        assert!(pack_seen.iter().all(|&s| s), "unreachable packs");
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::super::Bvh;

    fn two_triangles() -> Bvh {
        Bvh::build(&[
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::Z, Vec3::Z + Vec3::X, Vec3::Z + Vec3::Y],
        ])
    }

    #[test]
    #[should_panic(expected = "outside its leaf box")]
    fn validator_catches_a_triangle_outside_its_box() {
        let mut bvh = two_triangles();
        bvh.triangles[0][1].x = 5.0;
        bvh.assert_well_formed();
    }

    #[test]
    #[should_panic(expected = "needs exactly 1")]
    fn validator_catches_a_missing_triangle() {
        let mut bvh = two_triangles();
        bvh.triangles.push([Vec3::ZERO; 3]);
        bvh.assert_well_formed();
    }
}
