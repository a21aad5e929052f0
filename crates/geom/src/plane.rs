//! Newell vectors and the 2D basis of a polygon's plane.

use glam::{DVec2, DVec3};

/// The Newell vector of a closed ring: twice its vector area. Its direction
/// is the ring's normal (counter-clockwise seen from the tip), its length
/// twice the area of the ring projected onto the plane normal to it.
///
/// `origin` is subtracted from every point first: with projected coordinates
/// such as x ≈ 390000 the products would otherwise lose about ten digits.
pub fn newell(points: impl IntoIterator<Item = DVec3> + Clone, origin: DVec3) -> DVec3 {
    let mut it = points.clone().into_iter();
    let Some(first) = it.next() else {
        return DVec3::ZERO;
    };
    let first = first - origin;
    let mut prev = first;
    let mut n = DVec3::ZERO;
    for p in it {
        let p = p - origin;
        n += prev.cross(p);
        prev = p;
    }
    n + prev.cross(first)
}

/// An orthonormal basis (u, v) of the plane normal to `normal`, with
/// `u × v = normal`: a ring that is counter-clockwise around the normal
/// stays counter-clockwise (positive area) in (u, v) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneBasis {
    /// Point that maps to (0, 0).
    pub origin: DVec3,
    /// First axis.
    pub u: DVec3,
    /// Second axis.
    pub v: DVec3,
    /// Unit normal.
    pub normal: DVec3,
}

impl PlaneBasis {
    /// The basis for a unit `normal` through `origin`.
    pub fn new(origin: DVec3, normal: DVec3) -> PlaneBasis {
        // Start from the world axis least aligned with the normal, so the
        // cross product never degenerates.
        let a = normal.abs();
        let helper = if a.x <= a.y && a.x <= a.z {
            DVec3::X
        } else if a.y <= a.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let u = helper.cross(normal).normalize();
        let v = normal.cross(u);
        PlaneBasis {
            origin,
            u,
            v,
            normal,
        }
    }

    /// 2D coordinates of `p` projected onto the plane.
    pub fn project(&self, p: DVec3) -> DVec2 {
        let d = p - self.origin;
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newell_of_unit_square_is_twice_its_area_up() {
        let sq = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        assert_eq!(newell(sq, DVec3::ZERO), DVec3::new(0.0, 0.0, 2.0));
    }

    #[test]
    fn basis_keeps_counter_clockwise_positive() {
        for n in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let b = PlaneBasis::new(DVec3::ZERO, n);
            assert!((b.u.cross(b.v) - n).length() < 1e-12);
        }
    }
}
