//! Plane geometry of the check, f64 in local metres: signed areas, convex
//! clipping (Sutherland–Hodgman against a convex polygon), a convex polygon
//! grown by a distance, point in triangle.

use glam::DVec2;

/// Twice the signed area of the triangle `a b c` (positive when
/// counter-clockwise).
pub fn cross(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Signed area of a polygon (positive when counter-clockwise).
pub fn signed_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| ring[i].perp_dot(ring[(i + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// The triangle counter-clockwise (two corners swapped when it was not).
pub fn ccw(t: [DVec2; 3]) -> [DVec2; 3] {
    if cross(t[0], t[1], t[2]) < 0.0 {
        [t[0], t[2], t[1]]
    } else {
        t
    }
}

/// `subject` clipped to the convex, counter-clockwise polygon `clip`
/// (closed: points on its boundary are kept). The result is convex when
/// the subject is; it may be empty or have repeated points where the two
/// only touch.
pub fn clip_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut out: Vec<DVec2> = subject.to_vec();
    let mut input = Vec::with_capacity(subject.len() + clip.len());
    let n = clip.len();
    for i in 0..n {
        if out.is_empty() {
            break;
        }
        let (a, b) = (clip[i], clip[(i + 1) % n]);
        let edge = b - a;
        // distance-like side test: ≥ 0 inside (left of the edge)
        let side = |p: DVec2| edge.perp_dot(p - a);
        std::mem::swap(&mut out, &mut input);
        out.clear();
        let m = input.len();
        for j in 0..m {
            let (p, q) = (input[j], input[(j + 1) % m]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push(p + (q - p) * t);
            }
        }
    }
    out
}

/// Unit vectors of a regular octagon whose edges lie at distance 1 from
/// the centre: adding `r` times them to a convex polygon's corners and
/// taking the hull covers every point within `r` of it (and reaches at
/// most `r / cos(22.5°)` ≈ 1.08 `r`).
fn octagon() -> [DVec2; 8] {
    let r = 1.0 / (std::f64::consts::PI / 8.0).cos();
    std::array::from_fn(|k| {
        let a = std::f64::consts::PI / 8.0 + k as f64 * std::f64::consts::PI / 4.0;
        DVec2::new(a.cos(), a.sin()) * r
    })
}

/// The convex polygon `poly` grown by `r` (every point within `r` of it
/// inside; corners cut by the octagon, not rounded), counter-clockwise.
/// A sliver grows by `r` too: no corner is mitred out far.
pub fn grow_convex(poly: &[DVec2], r: f64) -> Vec<DVec2> {
    let oct = octagon();
    let points: Vec<DVec2> = poly
        .iter()
        .flat_map(|&p| oct.iter().map(move |&o| p + o * r))
        .collect();
    convex_hull(points)
}

/// Counter-clockwise convex hull (Andrew's monotone chain), without
/// collinear points.
pub fn convex_hull(mut points: Vec<DVec2>) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<DVec2> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// True when `p` lies in the closed triangle `t` (either orientation).
pub fn in_triangle(p: DVec2, t: &[DVec2; 3]) -> bool {
    let d0 = cross(t[0], t[1], p);
    let d1 = cross(t[1], t[2], p);
    let d2 = cross(t[2], t[0], p);
    let neg = d0 < 0.0 || d1 < 0.0 || d2 < 0.0;
    let pos = d0 > 0.0 || d1 > 0.0 || d2 > 0.0;
    !(neg && pos)
}

/// Barycentric weights of `p` in the triangle `t` (not degenerate).
pub fn barycentric(p: DVec2, t: &[DVec2; 3]) -> [f64; 3] {
    let area = cross(t[0], t[1], t[2]);
    let w0 = cross(t[1], t[2], p) / area;
    let w1 = cross(t[2], t[0], p) / area;
    [w0, w1, 1.0 - w0 - w1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn clipping_a_square_by_a_triangle_keeps_the_overlap() {
        let square = [v(0.0, 0.0), v(2.0, 0.0), v(2.0, 2.0), v(0.0, 2.0)];
        let tri = [v(1.0, -1.0), v(3.0, 1.0), v(1.0, 3.0)];
        let out = clip_convex(&square, &tri);
        // the triangle's edges pass through (2, 0) and (2, 2): the overlap is
        // the square's right half
        assert!((signed_area(&out) - 2.0).abs() < 1e-12, "{out:?}");
        let tri = [v(1.0, 0.0), v(3.0, 0.0), v(1.0, 2.0)];
        assert!((signed_area(&clip_convex(&square, &tri)) - 1.5).abs() < 1e-12);
        assert!(clip_convex(&square, &[v(5.0, 5.0), v(6.0, 5.0), v(5.0, 6.0)]).is_empty());
    }

    #[test]
    fn a_grown_sliver_reaches_only_its_distance() {
        let sliver = ccw([v(0.0, 0.0), v(100.0, 0.0), v(100.0, 0.5)]);
        let grown = grow_convex(&sliver, 0.1);
        let reach = 0.1 / (std::f64::consts::PI / 8.0).cos() + 1e-9;
        for p in &grown {
            // distance to the sliver's nearest corner or edge is at most the reach
            let d = sliver
                .iter()
                .enumerate()
                .map(|(i, &a)| {
                    let b = sliver[(i + 1) % 3];
                    let t = ((*p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    (*p - (a + (b - a) * t)).length()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(d <= reach, "{p:?} is {d} m away");
        }
        assert!(signed_area(&grown) > signed_area(&sliver));
        for p in [v(-0.09, 0.0), v(50.0, -0.09), v(100.09, 0.5)] {
            let inside =
                (0..grown.len()).all(|i| cross(grown[i], grown[(i + 1) % grown.len()], p) >= 0.0);
            assert!(inside, "{p:?} within 0.1 m is inside");
        }
    }

    #[test]
    fn point_in_triangle_and_weights() {
        let t = [v(0.0, 0.0), v(0.0, 4.0), v(4.0, 0.0)];
        assert!(in_triangle(v(1.0, 1.0), &t));
        assert!(in_triangle(v(0.0, 2.0), &t), "edge points are inside");
        assert!(!in_triangle(v(3.0, 3.0), &t));
        let w = barycentric(v(1.0, 1.0), &t);
        assert!((w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.25).abs() < 1e-12);
    }
}
