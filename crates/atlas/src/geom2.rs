//! Small 2D helpers in chart-plane coordinates: convex hull, minimal-area
//! bounding rectangle, barycentric weights, closest point on a triangle.

use glam::Vec2;

/// Twice the signed area of triangle (a, b, c); positive when counter-clockwise.
pub(crate) fn cross2(a: Vec2, b: Vec2, c: Vec2) -> f32 {
    (b - a).perp_dot(c - a)
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, no repeated point.
pub(crate) fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut pts: Vec<Vec2> = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross2(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The direction (unit vector) of the side of the minimal-area bounding
/// rectangle of `points`; `Vec2::X` when the points span no area. Ties keep
/// the first hull edge, so the result is deterministic.
pub(crate) fn min_area_rect_axis(points: &[Vec2]) -> Vec2 {
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return Vec2::X;
    }
    let mut best = (f32::INFINITY, Vec2::X);
    for i in 0..hull.len() {
        let e = hull[(i + 1) % hull.len()] - hull[i];
        let len = e.length();
        if len < 1e-6 {
            continue;
        }
        let u = e / len;
        let v = u.perp();
        let (mut umin, mut umax, mut vmin, mut vmax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for p in &hull {
            let a = p.dot(u);
            let b = p.dot(v);
            umin = umin.min(a);
            umax = umax.max(a);
            vmin = vmin.min(b);
            vmax = vmax.max(b);
        }
        let area = (umax - umin) * (vmax - vmin);
        // a relative tolerance keeps near-ties on the first edge
        if area < best.0 * (1.0 - 1e-5) {
            best = (area, u);
        }
    }
    best.1
}

/// True when two triangles share interior area (overlap deeper than 0.1 mm);
/// triangles that only touch along an edge or at a corner do not overlap,
/// nor do triangles without area.
pub(crate) fn triangles_overlap(a: &[Vec2; 3], b: &[Vec2; 3]) -> bool {
    const EPS_M: f32 = 1e-4;
    for t in [a, b] {
        if cross2(t[0], t[1], t[2]).abs() < 1e-10 {
            return false;
        }
    }
    for t in [a, b] {
        for i in 0..3 {
            let Some(n) = (t[(i + 1) % 3] - t[i]).perp().try_normalize() else {
                continue;
            };
            let span = |u: &[Vec2; 3]| {
                u.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                    (lo.min(p.dot(n)), hi.max(p.dot(n)))
                })
            };
            let (alo, ahi) = span(a);
            let (blo, bhi) = span(b);
            if ahi <= blo + EPS_M || bhi <= alo + EPS_M {
                return false;
            }
        }
    }
    true
}

/// Barycentric weights of `p` in triangle `t`; `None` when it has no area.
pub(crate) fn barycentric(t: &[Vec2; 3], p: Vec2) -> Option<[f32; 3]> {
    let d = cross2(t[0], t[1], t[2]);
    if d.abs() < 1e-12 {
        return None;
    }
    let w0 = cross2(p, t[1], t[2]) / d;
    let w1 = cross2(t[0], p, t[2]) / d;
    Some([w0, w1, 1.0 - w0 - w1])
}

/// The point of triangle `t` closest to `p`, as barycentric weights, and its
/// squared distance. Works for degenerate (zero-area) triangles too.
pub(crate) fn closest_on_triangle(t: &[Vec2; 3], p: Vec2) -> ([f32; 3], f32) {
    if let Some(w) = barycentric(t, p) {
        if w.iter().all(|&x| x >= 0.0) {
            return (w, 0.0);
        }
    }
    let mut best = ([1.0, 0.0, 0.0], f32::INFINITY);
    for i in 0..3 {
        let j = (i + 1) % 3;
        let e = t[j] - t[i];
        let l2 = e.length_squared();
        let s = if l2 > 0.0 {
            ((p - t[i]).dot(e) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = t[i] + e * s;
        let d2 = (p - q).length_squared();
        if d2 < best.1 {
            let mut w = [0.0; 3];
            w[i] = 1.0 - s;
            w[j] = s;
            best = (w, d2);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_area_rect_follows_a_rotated_rectangle() {
        let (s, c) = 0.3f32.sin_cos();
        let u = Vec2::new(c, s);
        let v = u.perp();
        let pts = [Vec2::ZERO, u * 10.0, u * 10.0 + v * 3.0, v * 3.0];
        let axis = min_area_rect_axis(&pts);
        assert!(axis.dot(u).abs() > 0.9999 || axis.dot(v).abs() > 0.9999);
    }

    #[test]
    fn triangles_sharing_an_edge_do_not_overlap_but_folded_ones_do() {
        let a = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(0.0, 2.0)];
        let b = [
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(0.0, 2.0),
        ];
        assert!(!triangles_overlap(&a, &b));
        let folded = [
            Vec2::new(2.0, 0.0),
            Vec2::new(0.5, 0.5),
            Vec2::new(0.0, 2.0),
        ];
        assert!(triangles_overlap(&a, &folded));
        let v = Vec2::new;
        let a = [v(0.5, 1.8076923), v(187.5, 0.8846154), v(37.899982, 0.5)].map(|p| p * 0.1);
        let b = [v(37.899982, 0.5), v(187.5, 0.8846154), v(75.29999, 3.5)].map(|p| p * 0.1);
        assert!(
            triangles_overlap(&a, &b),
            "slivers folded over a shared edge"
        );
    }

    #[test]
    fn closest_point_lies_on_the_nearest_edge() {
        let t = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(0.0, 2.0)];
        let (w, d2) = closest_on_triangle(&t, Vec2::new(1.0, -1.0));
        let q = t[0] * w[0] + t[1] * w[1] + t[2] * w[2];
        assert!((q - Vec2::new(1.0, 0.0)).length() < 1e-6 && (d2 - 1.0).abs() < 1e-6);
    }
}
