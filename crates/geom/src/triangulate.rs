//! Polygon → triangles: checks and repairs, Newell normal, projection,
//! ear clipping or the sweep, verification, fallback.

use glam::{DVec2, DVec3};

use crate::earcut::earcut;
use crate::fallback::fallback;
use crate::monotone::triangulate_monotone;
use crate::plane::{newell, PlaneBasis};

/// Relative tolerance of the area check that decides whether ear clipping
/// succeeded: the triangles' summed (absolute) area must match the polygon's
/// projected area to this fraction. Rounding in the 2D projection stays
/// near 1e-15; anything above 1e-9 means a piece was lost or doubled.
const AREA_CHECK_REL: f64 = 1e-9;

/// Polygons with more vertices than this go to the sweep
/// ([`triangulate_monotone`], O(n log n) whatever the shape) before ear
/// clipping; smaller ones to ear clipping first, whose triangles are less
/// thin. Ear clipping on a clean 10 000-vertex ring takes tens of
/// milliseconds but grows quadratically on jagged ones (see
/// docs/bench/2026-12-21-sweep-triangulation.md).
pub const SWEEP_FIRST_ABOVE: usize = 10_000;

/// A polygon counts as having zero area when its area is below this
/// fraction of its bounding-box diagonal squared (a 100 m long sliver
/// thinner than 1e-8 m).
const ZERO_AREA_REL: f64 = 1e-10;

/// A triangulated polygon.
///
/// Invariant: every index is a position in the concatenation of the input
/// rings (exterior, then holes in order, as passed in), so per-vertex data
/// such as texture coordinates carries over; triangles wind like the
/// exterior ring, i.e. counter-clockwise around `normal`.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulation {
    /// Index triples into the concatenated input rings.
    pub triangles: Vec<[u32; 3]>,
    /// Unit Newell normal of the exterior ring.
    pub normal: DVec3,
    /// Vector area of the polygon: half the Newell vector of the exterior
    /// minus those of the holes. The triangles' vector areas sum to it.
    pub area_vector: DVec3,
    /// What was repaired on the way.
    pub repairs: Vec<Repair>,
}

/// A repair made to a polygon before triangulating it. `ring` is 0 for the
/// exterior, k for the k-th hole (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Repair {
    /// The ring repeated its first point at the end; the copy is unused.
    ClosingPointRemoved {
        /// Ring number.
        ring: u32,
    },
    /// Consecutive equal points; the repeats are unused.
    DuplicatePointsRemoved {
        /// Ring number.
        ring: u32,
        /// How many points were dropped.
        count: u32,
    },
    /// A hole with fewer than 3 distinct points or no area was left out.
    DegenerateHoleDropped {
        /// Ring number.
        ring: u32,
    },
    /// Neither ear clipping nor the sweep gave triangles that cover the
    /// polygon once (self-intersection, hole outside, …); the simple
    /// fallback triangulated it, possibly with overlaps.
    FallbackUsed,
}

impl std::fmt::Display for Repair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Repair::ClosingPointRemoved { ring } => {
                write!(f, "ring {ring}: repeated closing point removed")
            }
            Repair::DuplicatePointsRemoved { ring, count } => {
                write!(
                    f,
                    "ring {ring}: {count} repeated consecutive point(s) removed"
                )
            }
            Repair::DegenerateHoleDropped { ring } => {
                write!(f, "ring {ring}: degenerate hole left out")
            }
            Repair::FallbackUsed => write!(
                f,
                "not a simple polygon (crossing or touching rings); fallback triangulation used"
            ),
        }
    }
}

/// Why a polygon cannot be triangulated. The scene turns these into
/// diagnostics that name the file, line and object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeomError {
    /// The exterior ring has fewer than 3 distinct points.
    #[error("exterior ring has {distinct} distinct point(s), needs 3")]
    TooFewPoints {
        /// Distinct consecutive points found.
        distinct: usize,
    },
    /// The exterior ring has (almost) no area: all points on a line.
    #[error("polygon has zero area ({area:e} m² for a {diagonal:.3} m extent)")]
    ZeroArea {
        /// The area found.
        area: f64,
        /// The bounding-box diagonal.
        diagonal: f64,
    },
    /// A coordinate is NaN or infinite.
    #[error("ring {ring} vertex {vertex} is not finite: {point}")]
    NonFinite {
        /// Ring number (0 = exterior).
        ring: u32,
        /// Vertex index in the ring.
        vertex: u32,
        /// The value found.
        point: DVec3,
    },
    /// More vertices than a u32 index can address.
    #[error("polygon has {count} vertices; at most u32::MAX are supported")]
    TooManyVertices {
        /// Vertex count.
        count: usize,
    },
}

/// Triangulates a polygon given by its exterior ring and holes (without or
/// with a repeated closing point). See [`Triangulation`] for the indexing.
pub fn triangulate(exterior: &[DVec3], holes: &[&[DVec3]]) -> Result<Triangulation, GeomError> {
    // check the input: finite, addressable
    let count = exterior.len() + holes.iter().map(|h| h.len()).sum::<usize>();
    if count > u32::MAX as usize {
        return Err(GeomError::TooManyVertices { count });
    }
    for (r, ring) in std::iter::once(exterior)
        .chain(holes.iter().copied())
        .enumerate()
    {
        if let Some(v) = ring.iter().position(|p| !p.is_finite()) {
            return Err(GeomError::NonFinite {
                ring: r as u32,
                vertex: v as u32,
                point: ring[v],
            });
        }
    }

    // drop repeated points; each ring becomes a list of original indices
    let mut repairs = Vec::new();
    let ext = clean_ring(exterior, 0, 0, &mut repairs);
    if ext.len() < 3 {
        return Err(GeomError::TooFewPoints {
            distinct: ext.len(),
        });
    }
    let origin = exterior[ext[0] as usize];
    let n_ext = newell(ext.iter().map(|&i| exterior[i as usize]), origin);
    let (lo, hi) = ext
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &i| {
            let p = exterior[i as usize];
            (lo.min(p), hi.max(p))
        });
    let diagonal = (hi - lo).length();
    let area = n_ext.length() / 2.0;
    if area.is_nan() || area <= ZERO_AREA_REL * diagonal * diagonal {
        return Err(GeomError::ZeroArea { area, diagonal });
    }
    let normal = n_ext / (2.0 * area);

    // holes: cleaned, degenerate ones dropped, oriented against the exterior
    let mut area_vector = n_ext / 2.0;
    let mut hole_rings: Vec<Vec<u32>> = Vec::with_capacity(holes.len());
    let mut offset = exterior.len() as u32;
    for (k, hole) in holes.iter().enumerate() {
        let ring = (k + 1) as u32;
        let idx = clean_ring(hole, ring, offset, &mut repairs);
        let pts = || idx.iter().map(|&i| hole[(i - offset) as usize]);
        let n_hole = newell(pts(), origin);
        if idx.len() < 3 || n_hole.length() / 2.0 <= ZERO_AREA_REL * diagonal * diagonal {
            repairs.push(Repair::DegenerateHoleDropped { ring });
        } else {
            let n_hole = if n_hole.dot(normal) > 0.0 {
                -n_hole
            } else {
                n_hole
            };
            area_vector += n_hole / 2.0;
            hole_rings.push(idx);
        }
        offset += hole.len() as u32;
    }
    let point = |i: u32| -> DVec3 {
        let mut i = i as usize;
        if i < exterior.len() {
            return exterior[i];
        }
        i -= exterior.len();
        for h in holes {
            if i < h.len() {
                return h[i];
            }
            i -= h.len();
        }
        DVec3::NAN // unreachable: indices come from the rings
    };

    // fast paths: a triangle, a convex quad
    if hole_rings.is_empty() && ext.len() <= 4 {
        if let Some(triangles) = fast_path(&ext, normal, &point) {
            return Ok(Triangulation {
                triangles,
                normal,
                area_vector,
                repairs,
            });
        }
    }

    // project onto the plane, counter-clockwise around the normal
    let basis = PlaneBasis::new(origin, normal);
    let rings2d: Vec<Vec<(u32, DVec2)>> = std::iter::once(&ext)
        .chain(hole_rings.iter())
        .map(|r| r.iter().map(|&i| (i, basis.project(point(i)))).collect())
        .collect();
    let expected2d = area_vector.dot(normal) * 2.0;

    // ear clipping and the sweep, each checked; the fallback when both fail
    let total: usize = rings2d.iter().map(Vec::len).sum();
    let covers =
        |t: &Vec<[u32; 3]>| area_matches(t, &|i| basis.project(point(i)), expected2d, diagonal);
    let ears = || earcut(&rings2d).filter(covers);
    let sweep = || triangulate_monotone(&rings2d).filter(covers);
    let found = if total > SWEEP_FIRST_ABOVE {
        sweep().or_else(ears)
    } else {
        ears().or_else(sweep)
    };
    let mut triangles = found.unwrap_or_else(|| {
        repairs.push(Repair::FallbackUsed);
        fallback(&rings2d)
    });
    triangles.retain(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    reinsert_collinear(&mut triangles, &rings2d);
    Ok(Triangulation {
        triangles,
        normal,
        area_vector,
        repairs,
    })
}

/// Original indices of a ring with consecutive repeats (and the closing
/// point) removed.
fn clean_ring(ring: &[DVec3], ring_no: u32, offset: u32, repairs: &mut Vec<Repair>) -> Vec<u32> {
    let mut idx: Vec<u32> = Vec::with_capacity(ring.len());
    let mut dups = 0;
    for (i, p) in ring.iter().enumerate() {
        if idx
            .last()
            .is_some_and(|&l| ring[(l - offset) as usize] == *p)
        {
            dups += 1;
        } else {
            idx.push(offset + i as u32);
        }
    }
    let mut closing = false;
    while idx.len() > 1
        && ring[(idx[0] - offset) as usize] == ring[(idx[idx.len() - 1] - offset) as usize]
    {
        idx.pop();
        closing = true;
    }
    if closing {
        repairs.push(Repair::ClosingPointRemoved { ring: ring_no });
    }
    if dups > 0 {
        repairs.push(Repair::DuplicatePointsRemoved {
            ring: ring_no,
            count: dups,
        });
    }
    idx
}

/// Ear clipping drops vertices that lie on a straight run of the boundary.
/// Left out, they would be T-junctions against the neighbouring polygons
/// (which do use them): each is put back by splitting the triangle whose
/// edge it lies on, so every ring vertex is a corner again. The split keeps
/// both halves counter-clockwise and the area unchanged.
fn reinsert_collinear(tris: &mut Vec<[u32; 3]>, rings: &[Vec<(u32, DVec2)>]) {
    let Some(max) = rings.iter().flatten().map(|p| p.0 as usize).max() else {
        return;
    };
    let mut used = vec![false; max + 1];
    for &i in tris.iter().flatten() {
        used[i as usize] = true;
    }
    let mut pos = vec![DVec2::NAN; max + 1];
    for &(i, p) in rings.iter().flatten() {
        pos[i as usize] = p;
    }
    let dropped: Vec<(u32, DVec2)> = rings
        .iter()
        .flatten()
        .copied()
        .filter(|p| !used[p.0 as usize])
        .collect();
    // the search is dropped × triangles; skip it for pathological sizes
    if dropped.is_empty() || dropped.len().saturating_mul(tris.len()) > 50_000_000 {
        return;
    }
    for (i, p) in dropped {
        if used[i as usize] {
            continue;
        }
        let hit = (0..tris.len()).find_map(|t| {
            (0..3).find_map(|k| {
                let (a, b) = (tris[t][k], tris[t][(k + 1) % 3]);
                let (pa, pb) = (pos[a as usize], pos[b as usize]);
                let d = pb - pa;
                let len2 = d.length_squared();
                let s = d.dot(p - pa) / len2;
                ((d.perp_dot(p - pa)).abs() <= 1e-10 * len2 && s > 1e-12 && s < 1.0 - 1e-12)
                    .then_some((t, k))
            })
        });
        if let Some((t, k)) = hit {
            let (a, b, c) = (tris[t][k], tris[t][(k + 1) % 3], tris[t][(k + 2) % 3]);
            tris[t] = [a, i, c];
            tris.push([i, b, c]);
            used[i as usize] = true;
        }
    }
}

/// A triangle as is; a convex quad split along its shorter diagonal.
fn fast_path(ext: &[u32], normal: DVec3, point: &impl Fn(u32) -> DVec3) -> Option<Vec<[u32; 3]>> {
    match *ext {
        [a, b, c] => Some(vec![[a, b, c]]),
        [a, b, c, d] => {
            let p = [point(a), point(b), point(c), point(d)];
            let convex = (0..4).all(|k| {
                let (u, v, w) = (p[(k + 3) % 4], p[k], p[(k + 1) % 4]);
                (v - u).cross(w - v).dot(normal) > 0.0
            });
            if !convex {
                return None;
            }
            if p[0].distance_squared(p[2]) <= p[1].distance_squared(p[3]) {
                Some(vec![[a, b, c], [a, c, d]])
            } else {
                Some(vec![[a, b, d], [b, c, d]])
            }
        }
        _ => None,
    }
}

/// True when the triangles cover the polygon once: their signed and their
/// absolute 2D areas both equal the polygon's area (up to rounding, which
/// grows with the extent squared).
fn area_matches(
    tris: &[[u32; 3]],
    p2d: &impl Fn(u32) -> DVec2,
    expected: f64,
    diagonal: f64,
) -> bool {
    let mut signed = 0.0;
    let mut absolute = 0.0;
    for t in tris {
        let (a, b, c) = (p2d(t[0]), p2d(t[1]), p2d(t[2]));
        let a2 = (b - a).perp_dot(c - a);
        signed += a2;
        absolute += a2.abs();
    }
    let tol = AREA_CHECK_REL * expected.abs() + 1e-13 * diagonal * diagonal;
    (signed - expected).abs() <= tol && (absolute - expected).abs() <= tol
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    /// Deterministic xorshift for generated polygons.
    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn all_points(ext: &[DVec3], holes: &[&[DVec3]]) -> Vec<DVec3> {
        ext.iter()
            .chain(holes.iter().flat_map(|h| h.iter()))
            .copied()
            .collect()
    }

    /// The property every triangulation keeps: triangle area vectors sum to
    /// the polygon's vector area (exterior minus holes), every triangle
    /// faces along the normal, and together they cover the area once.
    fn check(ext: &[DVec3], holes: &[&[DVec3]]) -> Triangulation {
        let t = triangulate(ext, holes).expect("valid polygon");
        let pts = all_points(ext, holes);
        let o = ext[0];
        let mut sum = DVec3::ZERO;
        let mut abs = 0.0;
        for tri in &t.triangles {
            let [a, b, c] = tri.map(|i| pts[i as usize] - o);
            let av = (b - a).cross(c - a) / 2.0;
            sum += av;
            abs += av.length();
            assert!(
                av.dot(t.normal) >= -1e-9 * t.area_vector.length(),
                "backward triangle {tri:?}"
            );
        }
        // expected from the rings directly, independent of the implementation
        let n_ext = newell(ext.iter().copied(), o) / 2.0;
        let mut expected = n_ext;
        for h in holes {
            let nh = newell(h.iter().copied(), o) / 2.0;
            expected -= nh.length() * n_ext.normalize();
        }
        let rel = (sum - expected).length() / expected.length();
        assert!(
            rel < 1e-6,
            "area vector off by {rel:e}: {sum} vs {expected}"
        );
        assert!((t.area_vector - expected).length() / expected.length() < 1e-6);
        assert!(
            (abs - expected.length()).abs() / expected.length() < 1e-6,
            "overlap: {abs} vs {}",
            expected.length()
        );
        assert!((t.normal - n_ext.normalize()).length() < 1e-9);
        t
    }

    fn ring2(xy: &[(f64, f64)]) -> Vec<DVec3> {
        xy.iter().map(|&(x, y)| DVec3::new(x, y, 0.0)).collect()
    }

    fn star(
        rng: &mut Rng,
        centre: DVec3,
        r_min: f64,
        r_max: f64,
        n: usize,
        clockwise: bool,
    ) -> Vec<DVec3> {
        let mut pts: Vec<DVec3> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * (k as f64 + 0.8 * rng.f()) / n as f64;
                let r = r_min + (r_max - r_min) * rng.f();
                centre + DVec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        if clockwise {
            pts.reverse();
        }
        pts
    }

    fn place(ring: &[DVec3], rot: DQuat, offset: DVec3) -> Vec<DVec3> {
        ring.iter().map(|&p| rot * p + offset).collect()
    }

    #[test]
    fn triangle_and_convex_quad_take_the_fast_path() {
        let t = check(&ring2(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]), &[]);
        assert_eq!(t.triangles, vec![[0, 1, 2]]);
        let q = check(
            &ring2(&[(0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (0.0, 1.0)]),
            &[],
        );
        assert_eq!(q.triangles.len(), 2);
        // concave quad (dart) goes the long way and still covers once
        let d = check(
            &ring2(&[(0.0, 0.0), (2.0, 1.0), (4.0, 0.0), (2.0, 3.0)]),
            &[],
        );
        assert_eq!(d.triangles.len(), 2);
    }

    #[test]
    fn clockwise_polygon_keeps_its_downward_normal() {
        let t = check(
            &ring2(&[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.5), (1.0, 0.0)]),
            &[],
        );
        assert!((t.normal - DVec3::NEG_Z).length() < 1e-12);
    }

    #[test]
    fn l_shape_comb_and_collinear_runs() {
        check(
            &ring2(&[
                (0.0, 0.0),
                (3.0, 0.0),
                (3.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (0.0, 3.0),
            ]),
            &[],
        );
        let mut comb = vec![(0.0, 0.0), (20.0, 0.0)];
        for k in (0..10).rev() {
            let x = 2.0 * k as f64;
            comb.extend([
                (x + 2.0, 5.0),
                (x + 1.5, 5.0),
                (x + 1.5, 1.0),
                (x + 0.5, 1.0),
                (x + 0.5, 5.0),
                (x, 5.0),
            ]);
        }
        check(&ring2(&comb), &[]);
        // every side split into collinear pieces, including a spike-free
        // run that passes through a corner
        let mut run = Vec::new();
        for k in 0..10 {
            run.push((k as f64, 0.0));
        }
        for k in 0..10 {
            run.push((10.0, k as f64));
        }
        for k in 0..10 {
            run.push((10.0 - k as f64, 10.0));
        }
        for k in 0..10 {
            run.push((0.0, 10.0 - k as f64));
        }
        let t = check(&ring2(&run), &[]);
        // every vertex is a corner: no T-junctions against neighbours
        let mut used = [false; 40];
        t.triangles
            .iter()
            .flatten()
            .for_each(|&i| used[i as usize] = true);
        assert!(used.iter().all(|&u| u), "collinear vertices left out");
        assert_eq!(t.triangles.len(), 38);
    }

    #[test]
    fn repeated_points_are_repaired_and_reported() {
        let ext = ring2(&[
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.0),
        ]);
        let t = check(&ext, &[]);
        assert!(t.repairs.contains(&Repair::ClosingPointRemoved { ring: 0 }));
        assert!(t
            .repairs
            .contains(&Repair::DuplicatePointsRemoved { ring: 0, count: 1 }));
        // unused indices never appear
        assert!(t.triangles.iter().flatten().all(|&i| i != 2 && i != 5));
    }

    #[test]
    fn broken_rings_are_rejected_with_a_reason() {
        let two = ring2(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 0.0)]);
        assert_eq!(
            triangulate(&two, &[]),
            Err(GeomError::TooFewPoints { distinct: 2 })
        );
        let line = ring2(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]);
        assert!(matches!(
            triangulate(&line, &[]),
            Err(GeomError::ZeroArea { .. })
        ));
        let mut nan = ring2(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        nan[1].y = f64::NAN;
        assert!(matches!(
            triangulate(&nan, &[]),
            Err(GeomError::NonFinite {
                ring: 0,
                vertex: 1,
                ..
            })
        ));
        let hole = ring2(&[(0.2, 0.2), (0.3, 0.3)]);
        let sq = ring2(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        let t = triangulate(&sq, &[&hole]).unwrap();
        assert_eq!(t.repairs, vec![Repair::DegenerateHoleDropped { ring: 1 }]);
    }

    #[test]
    fn square_with_holes_in_any_orientation() {
        let sq = ring2(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]);
        let h1 = ring2(&[(1.0, 1.0), (3.0, 1.0), (3.0, 3.0), (1.0, 3.0)]); // same orientation as exterior
        let h2 = ring2(&[(5.0, 5.0), (5.0, 8.0), (8.0, 8.0), (8.0, 5.0)]);
        let t = check(&sq, &[&h1, &h2]);
        assert!(
            t.triangles.iter().flatten().any(|&i| i >= 4),
            "holes are used"
        );
    }

    #[test]
    fn touching_holes_and_holes_touching_the_exterior() {
        let sq = ring2(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]);
        // two holes sharing the vertex (5, 5)
        let a = ring2(&[(2.0, 2.0), (5.0, 5.0), (2.0, 5.0)]);
        let b = ring2(&[(5.0, 5.0), (8.0, 8.0), (8.0, 5.0)]);
        check(&sq, &[&a, &b]);
        // a hole touching the exterior edge at (10, 5)
        let c = ring2(&[(7.0, 4.0), (10.0, 5.0), (7.0, 6.0)]);
        check(&sq, &[&c]);
        // a hole touching an exterior corner
        let d = ring2(&[(0.0, 0.0), (3.0, 1.0), (1.0, 3.0)]);
        check(&sq, &[&d]);
    }

    #[test]
    fn random_stars_with_holes_tilted_and_far_from_the_origin() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..300 {
            let n_holes = case % 4;
            // with holes at radius 10 ± 4, at least 8 vertices keep the
            // exterior's edges outside radius 15
            let n = if n_holes > 0 { 8 } else { 3 } + (rng.f() * 60.0) as usize;
            let ext = star(&mut rng, DVec3::ZERO, 20.0, 40.0, n, false);
            let holes: Vec<Vec<DVec3>> = (0..n_holes)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n_holes.max(1) as f64;
                    let c = DVec3::new(10.0 * a.cos(), 10.0 * a.sin(), 0.0);
                    {
                        let (m, cw) = (3 + (rng.f() * 8.0) as usize, rng.f() < 0.5);
                        star(&mut rng, c, 1.0, 4.0, m, cw)
                    }
                })
                .collect();
            let rot = DQuat::from_euler(
                glam::EulerRot::XYZ,
                rng.f() * 6.3,
                rng.f() * 6.3,
                rng.f() * 6.3,
            );
            let rot = if case % 3 == 0 { DQuat::IDENTITY } else { rot };
            let offset = if case % 2 == 0 {
                DVec3::new(390_000.0, 5_819_000.0, 35.0)
            } else {
                DVec3::ZERO
            };
            let ext = place(&ext, rot, offset);
            let holes: Vec<Vec<DVec3>> = holes.iter().map(|h| place(h, rot, offset)).collect();
            let refs: Vec<&[DVec3]> = holes.iter().map(Vec::as_slice).collect();
            let t = check(&ext, &refs);
            assert!(
                !t.repairs.contains(&Repair::FallbackUsed),
                "case {case} ({n} vertices, {n_holes} holes) needed the fallback"
            );
        }
    }

    #[test]
    fn large_polygons_with_many_holes_stay_on_the_ear_clipper() {
        let mut rng = Rng(7);
        let ext = star(&mut rng, DVec3::ZERO, 900.0, 1000.0, 4000, false);
        // a grid of small square holes, alternately oriented
        let mut holes = Vec::new();
        for i in -5..5 {
            for j in -5..5 {
                let c = DVec3::new(i as f64 * 60.0 + 30.0, j as f64 * 60.0 + 30.0, 0.0);
                let mut h: Vec<DVec3> =
                    [(-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0)]
                        .iter()
                        .map(|&(x, y)| c + DVec3::new(x, y, 0.0))
                        .collect();
                if (i + j) % 2 == 0 {
                    h.reverse();
                }
                holes.push(h);
            }
        }
        let refs: Vec<&[DVec3]> = holes.iter().map(Vec::as_slice).collect();
        let t = check(&ext, &refs);
        assert!(!t.repairs.contains(&Repair::FallbackUsed));
        // every vertex is a corner (bridge copies that were collinear may
        // be gone, so the count can stay under n + 2h - 2)
        let mut used = vec![false; 4400];
        t.triangles
            .iter()
            .flatten()
            .for_each(|&i| used[i as usize] = true);
        assert!(used.iter().all(|&u| u), "vertices left out");
        assert!(t.triangles.len() <= 4000 + 400 + 2 * 100 - 2);
    }

    #[test]
    fn vertical_wall_at_utm_offsets_with_a_window_hole() {
        let o = DVec3::new(390_123.25, 5_819_456.5, 40.0);
        let wall: Vec<DVec3> = [(0.0, 0.0), (12.0, 0.0), (12.0, 9.0), (0.0, 9.0)]
            .iter()
            .map(|&(x, z)| o + DVec3::new(x * 0.6, x * 0.8, z))
            .collect();
        let window: Vec<DVec3> = [(2.0, 2.0), (2.0, 4.0), (4.0, 4.0), (4.0, 2.0)]
            .iter()
            .map(|&(x, z)| o + DVec3::new(x * 0.6, x * 0.8, z))
            .collect();
        let t = check(&wall, &[&window]);
        assert!(
            (t.normal - DVec3::new(0.8, -0.6, 0.0)).length() < 1e-9,
            "{}",
            t.normal
        );
    }

    #[test]
    fn self_intersecting_ring_falls_back_and_keeps_the_area_vector() {
        // a bow-tie with an extra vertex: no valid ear clipping exists
        let ext = ring2(&[(0.0, 0.0), (4.0, 4.0), (4.0, 0.0), (2.0, -1.0), (0.0, 4.0)]);
        let t = triangulate(&ext, &[]).unwrap();
        let pts = all_points(&ext, &[]);
        let sum: DVec3 = t
            .triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|i| pts[i as usize]);
                (b - a).cross(c - a) / 2.0
            })
            .sum();
        assert!(
            (sum - t.area_vector).length() < 1e-9 * t.area_vector.length().max(1.0),
            "{sum} vs {}",
            t.area_vector
        );
    }

    #[test]
    fn giant_broken_ring_falls_back_quickly_and_keeps_the_area_vector() {
        let mut rng = Rng(99);
        let mut ext = star(&mut rng, DVec3::ZERO, 900.0, 1000.0, 5000, false);
        // a self-intersection: swap two vertices on opposite sides
        ext.swap(10, 2510);
        let hole = star(&mut rng, DVec3::ZERO, 50.0, 60.0, 20, true);
        let t = triangulate(&ext, &[&hole]).unwrap();
        assert!(t.repairs.contains(&Repair::FallbackUsed));
        let pts = all_points(&ext, &[&hole]);
        let sum: DVec3 = t
            .triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|i| pts[i as usize]);
                (b - a).cross(c - a) / 2.0
            })
            .sum();
        assert!((sum - t.area_vector).length() < 1e-6 * t.area_vector.length());
    }

    #[test]
    fn fallback_alone_covers_random_polygons_with_holes() {
        let mut rng = Rng(42);
        for _ in 0..50 {
            let m = 5 + (rng.f() * 30.0) as usize;
            let ext = star(&mut rng, DVec3::ZERO, 20.0, 40.0, m, false);
            let hole = star(&mut rng, DVec3::new(3.0, -2.0, 0.0), 2.0, 6.0, 6, true);
            let basis = PlaneBasis::new(ext[0], DVec3::Z);
            let e2: Vec<(u32, DVec2)> = ext
                .iter()
                .enumerate()
                .map(|(i, &p)| (i as u32, basis.project(p)))
                .collect();
            let h2: Vec<(u32, DVec2)> = hole
                .iter()
                .enumerate()
                .map(|(i, &p)| ((i + ext.len()) as u32, basis.project(p)))
                .collect();
            let tris = fallback(&[e2.clone(), h2.clone()]);
            let expected = newell(ext.iter().copied(), DVec3::ZERO).z / 2.0
                + newell(hole.iter().copied(), DVec3::ZERO).z / 2.0;
            let pts = all_points(&ext, &[&hole]);
            let (mut s, mut a) = (0.0, 0.0);
            for t in &tris {
                let [p, q, r] = t.map(|i| pts[i as usize]);
                let z = (q - p).cross(r - p).z / 2.0;
                s += z;
                a += z.abs();
            }
            assert!((s - expected).abs() < 1e-9 * expected, "{s} vs {expected}");
            assert!(
                (a - expected).abs() < 1e-9 * expected,
                "fallback overlapped: {a} vs {expected}"
            );
        }
    }

    #[test]
    fn issue_14_4_huge_stars_and_spiky_rings_get_the_sweep_not_the_fan() {
        // 200 000 spikes: quadratic ear clipping took minutes, then the
        // step budget handed it to a fan that overlapped; the sweep covers
        // it once. A regular 10 000-spike star (ear clipping first, over
        // its budget) and a jagged 30 000-vertex ring too.
        let regular = |n: usize| -> Vec<DVec3> {
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = if k % 2 == 0 { 1000.0 } else { 500.0 };
                    DVec3::new(r * a.cos(), r * a.sin(), 0.0)
                })
                .collect()
        };
        let mut rng = Rng(3);
        let jagged = star(
            &mut rng,
            DVec3::new(390_000.0, 5_819_000.0, 0.0),
            900.0,
            1000.0,
            30_000,
            false,
        );
        for ring in [regular(200_000), regular(10_000), jagged] {
            let t = check(&ring, &[]);
            assert_eq!(t.triangles.len(), ring.len() - 2);
            assert!(
                !t.repairs.contains(&Repair::FallbackUsed),
                "{:?}",
                t.repairs
            );
        }
        assert!(crate::earcut::step_budget(1_000_000) < 200_000_000);
    }
}
