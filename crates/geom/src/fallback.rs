//! The simple, always-terminating triangulator used when [`crate::earcut`]
//! gives up (self-intersecting rings, holes outside the exterior, rounding
//! trouble).
//!
//! Holes are joined to the exterior by a bridge to the nearest vertex whose
//! connecting segment crosses no edge (the nearest vertex at all when none
//! is visible), then ears are clipped one at a time: a convex vertex whose
//! triangle holds no other vertex if there is one, else the most convex
//! vertex. Clipping a vertex off a closed ring keeps the ring's vector area
//! exactly, so the triangles always sum to the polygon's Newell vector; for
//! broken input some may overlap or face backwards. Cost O(n²) per hole and
//! O(n²) for the clipping (O(n³) worst case), so above [`CAREFUL_LIMIT`]
//! vertices holes bridge to the nearest vertex and the ring is cut as a fan
//! (O(n h)): broken giant rings cost time linear in their size.

use glam::DVec2;

/// Above this many vertices the fallback stops looking for good bridges and
/// ears.
pub const CAREFUL_LIMIT: usize = 2_000;

/// Triangulates `rings` (exterior counter-clockwise first, holes clockwise).
pub fn fallback(rings: &[Vec<(u32, DVec2)>]) -> Vec<[u32; 3]> {
    let careful = rings.iter().map(Vec::len).sum::<usize>() <= CAREFUL_LIMIT;
    let mut ring: Vec<(u32, DVec2)> = rings.first().cloned().unwrap_or_default();
    // Bridge the holes, rightmost first so bridges rarely cross later holes.
    let mut holes: Vec<&Vec<(u32, DVec2)>> =
        rings.iter().skip(1).filter(|h| !h.is_empty()).collect();
    holes.sort_by(|a, b| max_x(b).total_cmp(&max_x(a)));
    for (k, hole) in holes.iter().enumerate() {
        let later = if careful { &holes[k + 1..] } else { &[][..] };
        bridge(&mut ring, hole, later, careful);
    }
    if careful {
        clip(ring)
    } else {
        (1..ring.len().saturating_sub(1))
            .map(|k| [ring[0].0, ring[k].0, ring[k + 1].0])
            .collect()
    }
}

fn max_x(r: &[(u32, DVec2)]) -> f64 {
    r.iter().map(|p| p.1.x).fold(f64::NEG_INFINITY, f64::max)
}

fn cross(o: DVec2, a: DVec2, b: DVec2) -> f64 {
    (a - o).perp_dot(b - o)
}

/// True when segments a–b and c–d cross at a point inside both (touching
/// at shared end points does not count).
fn crosses(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    if a == c || a == d || b == c || b == d {
        return false;
    }
    let d1 = cross(a, b, c);
    let d2 = cross(a, b, d);
    let d3 = cross(c, d, a);
    let d4 = cross(c, d, b);
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

fn segment_hits_ring(a: DVec2, b: DVec2, ring: &[(u32, DVec2)]) -> bool {
    (0..ring.len()).any(|k| crosses(a, b, ring[k].1, ring[(k + 1) % ring.len()].1))
}

/// Splices `hole` into `ring` through a two-way bridge from its rightmost
/// vertex.
fn bridge(
    ring: &mut Vec<(u32, DVec2)>,
    hole: &[(u32, DVec2)],
    later: &[&Vec<(u32, DVec2)>],
    careful: bool,
) {
    let h = (0..hole.len())
        .max_by(|&a, &b| {
            hole[a]
                .1
                .x
                .total_cmp(&hole[b].1.x)
                .then(hole[b].1.y.total_cmp(&hole[a].1.y))
        })
        .unwrap_or(0);
    let hp = hole[h].1;
    if !careful {
        let m = (0..ring.len())
            .min_by(|&a, &b| {
                ring[a]
                    .1
                    .distance_squared(hp)
                    .total_cmp(&ring[b].1.distance_squared(hp))
            })
            .unwrap_or(0);
        splice(ring, m, hole, h);
        return;
    }
    let mut order: Vec<usize> = (0..ring.len()).collect();
    order.sort_by(|&a, &b| {
        ring[a]
            .1
            .distance_squared(hp)
            .total_cmp(&ring[b].1.distance_squared(hp))
            .then(a.cmp(&b))
    });
    let m = order
        .iter()
        .copied()
        .find(|&m| {
            let mp = ring[m].1;
            !segment_hits_ring(mp, hp, ring)
                && !segment_hits_ring(mp, hp, hole)
                && !later.iter().any(|l| segment_hits_ring(mp, hp, l))
        })
        .or(order.first().copied())
        .unwrap_or(0);
    splice(ring, m, hole, h);
}

/// ring[..=m], hole[h..], hole[..=h], ring[m..]: a two-way bridge m–h.
fn splice(ring: &mut Vec<(u32, DVec2)>, m: usize, hole: &[(u32, DVec2)], h: usize) {
    let mut spliced = Vec::with_capacity(ring.len() + hole.len() + 2);
    spliced.extend_from_slice(&ring[..=m]);
    spliced.extend_from_slice(&hole[h..]);
    spliced.extend_from_slice(&hole[..=h]);
    spliced.extend_from_slice(&ring[m..]);
    *ring = spliced;
}

/// Ear clipping that always finishes.
fn clip(mut ring: Vec<(u32, DVec2)>) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(ring.len().saturating_sub(2));
    let mut start = 0;
    while ring.len() > 3 {
        let n = ring.len();
        let corner = |k: usize| (ring[(k + n - 1) % n].1, ring[k].1, ring[(k + 1) % n].1);
        // a convex vertex whose triangle holds no other vertex
        let clean = (0..n).map(|j| (start + j) % n).find(|&k| {
            let (a, b, c) = corner(k);
            cross(a, b, c) > 0.0
                && !ring.iter().any(|&(_, p)| {
                    p != a
                        && p != b
                        && p != c
                        && cross(a, b, p) >= 0.0
                        && cross(b, c, p) >= 0.0
                        && cross(c, a, p) >= 0.0
                })
        });
        // else the most convex one
        let k = clean.unwrap_or_else(|| {
            (0..n)
                .max_by(|&x, &y| {
                    let (a, b, c) = corner(x);
                    let (d, e, f) = corner(y);
                    cross(a, b, c).total_cmp(&cross(d, e, f)).then(y.cmp(&x))
                })
                .unwrap_or(0)
        });
        out.push([ring[(k + n - 1) % n].0, ring[k].0, ring[(k + 1) % n].0]);
        ring.remove(k);
        start = k.saturating_sub(1);
    }
    if ring.len() == 3 {
        out.push([ring[0].0, ring[1].0, ring[2].0]);
    }
    out
}
