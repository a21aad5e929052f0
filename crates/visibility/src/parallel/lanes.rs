//! The per-point prefilter of one triangle, 4 points at a time as lanes,
//! and its one-point form (the lane tests' oracle).

use wide::{f32x4, CmpGe, CmpGt, CmpLt};

use super::raster::Edges;
use super::{Axes, Prepared};

/// The per-point prefilter of one triangle for 4 points at a time, all
/// as lanes: below the cell's bound and the plane (when it has usable
/// gradients), inside the grown projection ([`Edges`]) and `in_front`,
/// each with the same operations as the one-point form.
pub(super) struct LaneTests {
    /// `s0`, `x0`, `y0` (the first corner), `gx`, `gy` and the margin of the
    /// plane's depth (`s0 = ∞` when there is no plane test).
    pub(super) plane: [f32x4; 6],
    /// `a`, `b`, `c` of each edge.
    pub(super) edges: [[f32x4; 3]; 3],
    pub(super) v0: [f32x4; 3],
    pub(super) normal: [f32x4; 3],
    /// `|normal|₁`.
    pub(super) normal_l1: f32x4,
    /// `normal · d > 0`.
    pub(super) facing_up: bool,
}

impl LaneTests {
    pub(super) fn new(
        t: &Prepared,
        c: &[[f32; 3]; 3],
        plane: Option<(f32, f32, f32)>,
        edges: &Edges,
        facing: f32,
    ) -> LaneTests {
        let sp = f32x4::splat;
        let n = t.normal;
        LaneTests {
            plane: match plane {
                Some((gx, gy, pm)) => [c[0][2], c[0][0], c[0][1], gx, gy, pm].map(sp),
                None => [f32::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0].map(sp),
            },
            edges: [0, 1, 2].map(|k| [sp(edges.a[k]), sp(edges.b[k]), sp(edges.c[k])]),
            v0: t.v0.map(sp),
            normal: n.map(sp),
            normal_l1: sp(n[0].abs() + n[1].abs() + n[2].abs()),
            facing_up: facing > 0.0,
        }
    }

    /// The lanes (bit `l` for point `l`) of the origins `o` that pass.
    #[inline(always)]
    pub(super) fn pass(&self, axes: &Axes, o: &[f32x4; 3], bound: f32x4) -> u32 {
        let [x, y, s] = axes.project(o);
        let [s0, x0, y0, gx, gy, pm] = self.plane;
        let mut ok = s.cmp_lt(bound) & s.cmp_lt(s0 + gx * (x - x0) + gy * (y - y0) + pm);
        for [a, b, c] in self.edges {
            ok &= (a * x + b * y + c).cmp_ge(f32x4::ZERO);
        }
        if ok.move_mask() == 0 {
            return 0;
        }
        // `in_front`
        let r = [self.v0[0] - o[0], self.v0[1] - o[1], self.v0[2] - o[2]];
        let dist = r[0] * self.normal[0] + r[1] * self.normal[1] + r[2] * self.normal[2];
        let slack = f32x4::splat(1e-6)
            * (r[0].abs() + r[1].abs() + r[2].abs() + f32x4::ONE)
            * self.normal_l1;
        ok &= if self.facing_up {
            dist.cmp_gt(-slack)
        } else {
            dist.cmp_lt(slack)
        };
        ok.move_mask() as u32
    }
}

/// Whether origin `o` lies on the side of the triangle's plane that a ray
/// along `d` (with `facing = normal · d`) must start from to meet it at
/// t > 0, or within rounding of the plane: a cheap and safe reject before
/// the exact test (in exact arithmetic a hit needs `(v0 − o) · normal` of
/// the sign of `facing`; the slack of 1e-6 of the scale is far above the
/// f32 error of the relative vector `o − v0` and far below the ray
/// origins' offset of 1e-4 m, so points on the triangle's own plane, which
/// are offset to the far side, are rejected here and never reach the
/// exact test).
// the one-point form of the test in `LaneTests::pass`
#[cfg(test)]
pub(super) fn in_front(o: [f32; 3], t: &Prepared, normal: [f32; 3], facing: f32) -> bool {
    let rx = t.v0[0] - o[0];
    let ry = t.v0[1] - o[1];
    let rz = t.v0[2] - o[2];
    let dist = rx * normal[0] + ry * normal[1] + rz * normal[2];
    let slack = 1e-6
        * (rx.abs() + ry.abs() + rz.abs() + 1.0)
        * (normal[0].abs() + normal[1].abs() + normal[2].abs());
    if facing > 0.0 {
        dist > -slack
    } else {
        dist < slack
    }
}

#[cfg(test)]
mod tests {
    use super::super::raster::edge_functions;
    use super::super::tests::rng;
    use super::*;
    use crate::depthmap::{image_basis, project};
    use glam::Vec3;

    #[test]
    fn lane_prefilter_is_the_one_point_prefilter() {
        // random triangles, directions and points near them: the 4-lane
        // tests pass exactly the lanes the one-point tests pass
        let mut st = 11u64;
        let mut r = || rng(&mut st) * 4.0 - 2.0;
        let mut passed = 0;
        for _ in 0..2_000 {
            let tri = [0, 1, 2].map(|_| Vec3::new(r(), r(), r()));
            let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
            let t = Prepared {
                v0: tri[0].to_array(),
                e1: e1.to_array(),
                e2: e2.to_array(),
                normal: e1.cross(e2).to_array(),
                centre: Vec3::ZERO,
                radius: 0.0,
            };
            let w = Vec3::new(r(), r(), r().abs() + 0.01).normalize();
            let (u, v) = image_basis(w);
            let c = tri.map(|p| project(p, u, v, w));
            let a1 = [c[1][0] - c[0][0], c[1][1] - c[0][1], c[1][2] - c[0][2]];
            let a2 = [c[2][0] - c[0][0], c[2][1] - c[0][1], c[2][2] - c[0][2]];
            let area2 = a1[0] * a2[1] - a1[1] * a2[0];
            let gx = (a1[2] * a2[1] - a2[2] * a1[1]) / area2;
            let gy = (a2[2] * a1[0] - a1[2] * a2[0]) / area2;
            let margin = 0.01 * r().abs();
            let edges = edge_functions(&c, area2, margin);
            let normal = t.normal;
            let facing = normal[0] * w.x + normal[1] * w.y + normal[2] * w.z;
            let plane = (r() > 0.0).then_some((gx, gy, margin));
            let tests = LaneTests::new(&t, &c, plane, &edges, facing);
            let axes = Axes::new(u, v, w);
            let o = [0, 1, 2, 3]
                .map(|_| tri[0] + 0.5 * (e1 + e2) * r() + 0.1 * Vec3::new(r(), r(), r()));
            let bound = c[0][2] + r();
            let lanes = [0, 1, 2].map(|k| f32x4::from(o.map(|p| p[k])));
            let mask = tests.pass(&axes, &lanes, f32x4::splat(bound));
            for (l, p) in o.iter().enumerate() {
                let [x, y, s] = project(*p, u, v, w);
                let below = match plane {
                    Some((gx, gy, pm)) => {
                        s < c[0][2] + gx * (x - c[0][0]) + gy * (y - c[0][1]) + pm
                    }
                    None => true,
                };
                let want = s < bound
                    && below
                    && edges.inside(x, y)
                    && in_front(p.to_array(), &t, normal, facing);
                assert_eq!(mask >> l & 1 == 1, want);
                passed += usize::from(want);
            }
        }
        // the test means something: some lanes pass, most do not
        assert!(passed > 100 && passed < 4_000, "{passed}");
    }
}
