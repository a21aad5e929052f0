//! Triangle soups in f64 world coordinates, moved into a local frame the
//! way the scene stage does it (subtract an f64 origin, then round to f32).
//! For tests that want geometry without the reader or the scene builder.

use glam::{DVec3, Vec3};

/// Triangles in f64 world coordinates.
#[derive(Debug, Clone, Default)]
pub struct World {
    /// The triangles, counter-clockwise seen from their front.
    pub triangles: Vec<[DVec3; 3]>,
}

impl World {
    /// Two triangles of the quad a, b, c, d (counter-clockwise).
    pub fn quad(&mut self, a: DVec3, b: DVec3, c: DVec3, d: DVec3) {
        self.triangles.push([a, b, c]);
        self.triangles.push([a, c, d]);
    }

    /// A closed box from `lo` to `hi` facing outward (12 triangles).
    pub fn closed_box(&mut self, lo: DVec3, hi: DVec3) {
        let p = DVec3::new;
        let (a, b) = (lo, hi);
        self.quad(
            p(a.x, a.y, b.z),
            p(b.x, a.y, b.z),
            p(b.x, b.y, b.z),
            p(a.x, b.y, b.z),
        );
        self.quad(
            p(a.x, a.y, a.z),
            p(a.x, b.y, a.z),
            p(b.x, b.y, a.z),
            p(b.x, a.y, a.z),
        );
        self.quad(
            p(a.x, a.y, a.z),
            p(b.x, a.y, a.z),
            p(b.x, a.y, b.z),
            p(a.x, a.y, b.z),
        );
        self.quad(
            p(b.x, b.y, a.z),
            p(a.x, b.y, a.z),
            p(a.x, b.y, b.z),
            p(b.x, b.y, b.z),
        );
        self.quad(
            p(a.x, b.y, a.z),
            p(a.x, a.y, a.z),
            p(a.x, a.y, b.z),
            p(a.x, b.y, b.z),
        );
        self.quad(
            p(b.x, a.y, a.z),
            p(b.x, b.y, a.z),
            p(b.x, b.y, b.z),
            p(b.x, a.y, b.z),
        );
    }

    /// A ground square of half-size `r` around `c`, at `c.z`, facing up.
    pub fn ground(&mut self, c: DVec3, r: f64) {
        let p = |x: f64, y: f64| DVec3::new(c.x + x, c.y + y, c.z);
        self.quad(p(-r, -r), p(r, -r), p(r, r), p(-r, r));
    }

    /// The triangles in the local frame with the given f64 origin.
    pub fn local(&self, origin: DVec3) -> Vec<[Vec3; 3]> {
        self.triangles
            .iter()
            .map(|t| t.map(|p| to_local(p, origin)))
            .collect()
    }
}

/// World to local: the one f64 → f32 step.
pub fn to_local(p: DVec3, origin: DVec3) -> Vec3 {
    (p - origin).as_vec3()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_box_encloses_its_volume_facing_outward() {
        let mut w = World::default();
        w.closed_box(DVec3::ZERO, DVec3::new(2.0, 3.0, 4.0));
        assert_eq!(w.triangles.len(), 12);
        // the divergence theorem: Σ a · (b × c) / 6 is the enclosed volume,
        // positive when every face points outward
        let volume: f64 = w
            .triangles
            .iter()
            .map(|[a, b, c]| a.dot(b.cross(*c)) / 6.0)
            .sum();
        assert!((volume - 24.0).abs() < 1e-9, "{volume}");
    }
}
