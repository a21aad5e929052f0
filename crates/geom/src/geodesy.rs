//! Geodetic coordinates on the GRS80 ellipsoid (WGS84 differs by 0.1 mm in
//! the semi-minor axis), ECEF, and the east-north-up (ENU) tangent frame.
//!
//! Angles are degrees, heights and ECEF metres. Heights are taken as
//! ellipsoidal; an orthometric height (PLATEAU's EPSG:6697 uses JGD2011
//! vertical) only shifts the whole model, which the local frame removes.

use glam::{DMat3, DVec3};

/// Semi-major axis (m).
pub const A: f64 = 6_378_137.0;
/// Flattening of GRS80.
pub const F: f64 = 1.0 / 298.257_222_101;
/// First eccentricity squared.
pub const E2: f64 = F * (2.0 - F);

/// Earth-centred, earth-fixed position of a point given as latitude,
/// longitude (degrees) and ellipsoidal height (metres).
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, h: f64) -> DVec3 {
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let n = A / (1.0 - E2 * sp * sp).sqrt();
    DVec3::new(
        (n + h) * cp * cl,
        (n + h) * cp * sl,
        (n * (1.0 - E2) + h) * sp,
    )
}

/// Latitude, longitude (degrees) and ellipsoidal height (metres) of an
/// ECEF position, as a `DVec3` in that order. Iterates the latitude
/// (converges to well below a micrometre in five steps near the surface).
pub fn ecef_to_geodetic(p: DVec3) -> DVec3 {
    let lon = p.y.atan2(p.x);
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let mut lat = p.z.atan2(r * (1.0 - E2));
    let mut h = 0.0;
    for _ in 0..8 {
        let (s, c) = lat.sin_cos();
        let n = A / (1.0 - E2 * s * s).sqrt();
        // stable at all latitudes, unlike r / cos(lat) - n
        h = r * c + p.z * s - A * A / n;
        lat = p.z.atan2(r * (1.0 - E2 * n / (n + h)));
    }
    DVec3::new(lat.to_degrees(), lon.to_degrees(), h)
}

/// The east-north-up frame at a geodetic origin: ECEF ↔ local metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enu {
    /// Origin in ECEF.
    pub origin_ecef: DVec3,
    /// Rows are the east, north and up unit vectors in ECEF.
    pub rotation: DMat3,
}

impl Enu {
    /// The frame at latitude, longitude (degrees), height (metres).
    pub fn new(lat_deg: f64, lon_deg: f64, h: f64) -> Enu {
        let (sp, cp) = lat_deg.to_radians().sin_cos();
        let (sl, cl) = lon_deg.to_radians().sin_cos();
        let east = DVec3::new(-sl, cl, 0.0);
        let north = DVec3::new(-sp * cl, -sp * sl, cp);
        let up = DVec3::new(cp * cl, cp * sl, sp);
        Enu {
            origin_ecef: geodetic_to_ecef(lat_deg, lon_deg, h),
            // glam matrices are column-major: the transpose has the axes as rows.
            rotation: DMat3::from_cols(east, north, up).transpose(),
        }
    }

    /// ECEF position → east, north, up metres.
    pub fn from_ecef(&self, p: DVec3) -> DVec3 {
        self.rotation * (p - self.origin_ecef)
    }

    /// East, north, up metres → ECEF position.
    pub fn to_ecef(&self, enu: DVec3) -> DVec3 {
        self.rotation.transpose() * enu + self.origin_ecef
    }

    /// Latitude, longitude, height → east, north, up metres.
    pub fn from_geodetic(&self, lat_deg: f64, lon_deg: f64, h: f64) -> DVec3 {
        self.from_ecef(geodetic_to_ecef(lat_deg, lon_deg, h))
    }

    /// East, north, up metres → latitude, longitude, height.
    pub fn to_geodetic(&self, enu: DVec3) -> DVec3 {
        ecef_to_geodetic(self.to_ecef(enu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equator_and_pole_have_the_textbook_ecef() {
        let e = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!((e - DVec3::new(A, 0.0, 0.0)).length() < 1e-9);
        let p = geodetic_to_ecef(90.0, 0.0, 0.0);
        // GRS80 semi-minor axis b = 6 356 752.314 140 m
        assert!((p.z - 6_356_752.314_140).abs() < 1e-3, "{p}");
        assert!(p.x.abs() < 1e-6);
        let w = geodetic_to_ecef(0.0, 90.0, 100.0);
        assert!((w - DVec3::new(0.0, A + 100.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn yokosuka_round_trips_to_a_tenth_of_a_millimetre() {
        let (lat, lon, h) = (35.26, 139.74, 42.0);
        let e = geodetic_to_ecef(lat, lon, h);
        // near Tokyo Bay: x and y negative/positive, |p| about 6.371e6
        assert!(e.x < 0.0 && e.y > 0.0 && e.z > 0.0);
        assert!((e.length() - 6_371_000.0).abs() < 10_000.0);
        let back = ecef_to_geodetic(e);
        assert!((back.x - lat).abs() < 1e-9 && (back.y - lon).abs() < 1e-9);
        assert!((back.z - h).abs() < 1e-4, "{back}");
        for lat in [-89.9, -45.0, 0.0, 52.5, 89.99] {
            let b = ecef_to_geodetic(geodetic_to_ecef(lat, 13.4, 1000.0));
            assert!(
                (b.x - lat).abs() < 1e-9 && (b.z - 1000.0).abs() < 1e-4,
                "{b}"
            );
        }
    }

    #[test]
    fn enu_has_one_hundred_thousandth_degree_north_as_1_109_m() {
        let enu = Enu::new(35.26, 139.74, 0.0);
        let p = enu.from_geodetic(35.26 + 1e-5, 139.74, 0.0);
        assert!((p.y - 1.1094).abs() < 1e-3, "{p}");
        assert!(p.x.abs() < 1e-6 && p.z.abs() < 1e-3);
        let q = enu.from_geodetic(35.26, 139.74 + 1e-5, 0.0);
        // east: N cos(lat) dλ = 6385.6 km * 0.8166 * 1.745e-7 ≈ 0.910 m
        assert!((q.x - 0.9101).abs() < 1e-3 && q.y.abs() < 1e-3, "{q}");
        let up = enu.from_geodetic(35.26, 139.74, 10.0);
        assert!((up - DVec3::new(0.0, 0.0, 10.0)).length() < 1e-6);
        let g = enu.to_geodetic(DVec3::new(120.0, -80.0, 30.0));
        assert!(
            (enu.from_geodetic(g.x, g.y, g.z) - DVec3::new(120.0, -80.0, 30.0)).length() < 1e-6
        );
    }
}
