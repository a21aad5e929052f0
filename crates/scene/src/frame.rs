//! The local frame: where f64 source coordinates become f32 local metres.
//! See `docs/adr/0001-local-frame.md`.

use glam::{DVec3, Vec3};
use skylit_geom::Enu;
use skylit_read::{Crs, CrsKind, Envelope};

/// The origin (in the source CRS) and CRS of a scene. Local axes are east,
/// north, up in metres.
///
/// For projected CRS the local frame is the source grid shifted to `origin`
/// and scaled to metres. For geographic CRS (latitude, longitude, height) it
/// is the tangent plane (east-north-up) at `origin` on the GRS80/WGS84
/// ellipsoid, reached through ECEF. Local and unknown CRS are taken as
/// metres, shifted to `origin`.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFrame {
    /// Origin in source coordinates and axis order.
    pub origin: DVec3,
    /// The source CRS.
    pub crs: Crs,
}

/// A projected origin is rounded to whole source units (metres, or feet),
/// so the same data always gets the same origin and local coordinates.
const PROJECTED_ROUNDING: f64 = 1.0;
/// A geographic origin is rounded to 1e-6 degree (about 0.1 m).
const GEOGRAPHIC_ROUNDING_DEG: f64 = 1e-6;
/// An envelope whose centre lies further than this from the first point
/// (metres, or degrees for geographic CRS) is taken as wrong and ignored.
const ENVELOPE_TRUST_M: f64 = 100_000.0;
const ENVELOPE_TRUST_DEG: f64 = 1.0;

/// The frame's conversion prepared once (the ENU rotation costs trig calls):
/// what [`LocalFrame::to_local_f64`] does, without recomputing it per point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameTransform {
    /// Shift then scale: `(p - origin) * scale`.
    Grid {
        /// The origin in source units.
        origin: DVec3,
        /// Metres per source unit on each axis.
        scale: DVec3,
    },
    /// Latitude, longitude, height → ENU at the origin.
    Geographic(Enu),
}

impl FrameTransform {
    /// Source coordinates → local metres (f64).
    pub fn to_local_f64(&self, p_source: DVec3) -> DVec3 {
        match self {
            FrameTransform::Grid { origin, scale } => (p_source - *origin) * *scale,
            FrameTransform::Geographic(enu) => {
                enu.from_geodetic(p_source.x, p_source.y, p_source.z)
            }
        }
    }

    /// Source coordinates → local metres (f32).
    pub fn to_local(&self, p_source: DVec3) -> Vec3 {
        narrow(self.to_local_f64(p_source))
    }

    /// Local metres → source coordinates.
    pub fn to_source(&self, p_local: DVec3) -> DVec3 {
        match self {
            FrameTransform::Grid { origin, scale } => p_local / *scale + *origin,
            FrameTransform::Geographic(enu) => enu.to_geodetic(p_local),
        }
    }
}

impl LocalFrame {
    /// A frame with this CRS and origin (source coordinates, axis order).
    pub fn new(crs: Crs, origin: DVec3) -> LocalFrame {
        LocalFrame { origin, crs }
    }

    /// A metric frame with origin zero: local coordinates are the source
    /// coordinates (synthetic scenes, tests).
    pub fn local_metres() -> LocalFrame {
        LocalFrame::new(Crs::parse("#local"), DVec3::ZERO)
    }

    /// The origin a file gets: the centre of its envelope when there is a
    /// usable one near the data, else the first point of the first object;
    /// rounded (whole source units for projected, 1e-6° for geographic) so
    /// that it is reproducible. `first_point` is the first coordinate of the
    /// first object; the envelope is ignored when it is empty, not finite,
    /// or too far from that point (a wrong `boundedBy`). Returns the origin
    /// and whether the envelope was rejected.
    pub fn choose_origin(
        crs: &Crs,
        envelope: Option<&Envelope>,
        first_point: Option<DVec3>,
    ) -> (DVec3, bool) {
        let centre = envelope
            .filter(|e| !e.is_empty() && e.min.is_finite() && e.max.is_finite())
            .map(Envelope::center);
        let trust = if crs.is_geographic() {
            ENVELOPE_TRUST_DEG
        } else {
            ENVELOPE_TRUST_M
        };
        let mut rejected = false;
        let raw = match (centre, first_point) {
            (Some(c), Some(p)) if (c.truncate() - p.truncate()).length() > trust => {
                rejected = true;
                p
            }
            (Some(c), _) => c,
            (None, Some(p)) => p,
            (None, None) => DVec3::ZERO,
        };
        let step = if crs.is_geographic() {
            GEOGRAPHIC_ROUNDING_DEG
        } else {
            PROJECTED_ROUNDING
        };
        // Heights are rounded to whole metres either way.
        let rounded = DVec3::new(round_to(raw.x, step), round_to(raw.y, step), raw.z.round());
        (rounded, rejected)
    }

    /// The conversion, prepared for many points.
    pub fn transform(&self) -> FrameTransform {
        match self.crs.kind {
            CrsKind::Geographic => {
                FrameTransform::Geographic(Enu::new(self.origin.x, self.origin.y, self.origin.z))
            }
            CrsKind::Projected { xy_to_m, z_to_m } => FrameTransform::Grid {
                origin: self.origin,
                scale: DVec3::new(xy_to_m, xy_to_m, z_to_m),
            },
            CrsKind::Local | CrsKind::Unknown => FrameTransform::Grid {
                origin: self.origin,
                scale: DVec3::ONE,
            },
        }
    }

    /// Source coordinates → local metres as f32: the only f64 → f32
    /// conversion of coordinates in skylit. For many points use
    /// [`LocalFrame::transform`] once.
    pub fn to_local(&self, p_source: DVec3) -> Vec3 {
        self.transform().to_local(p_source)
    }

    /// Source coordinates → local metres, kept in f64.
    pub fn to_local_f64(&self, p_source: DVec3) -> DVec3 {
        self.transform().to_local_f64(p_source)
    }

    /// Local metres → source coordinates: exact (up to rounding) for grid
    /// CRS; through ECEF and an iterated latitude (< 1 µm) for geographic.
    pub fn to_source(&self, p_local: DVec3) -> DVec3 {
        self.transform().to_source(p_local)
    }

    /// A direction given in east-north-up → the local frame, normalised.
    ///
    /// Identity for every CRS: the local axes are east, north, up in metres
    /// for projected and local CRS (grid north; the meridian convergence of
    /// the projection, under 2° in a UTM zone, is not corrected) and the
    /// tangent plane at the origin for geographic CRS. Over a city the
    /// curvature of the earth turns ENU by under 0.1° per 10 km.
    pub fn normal_to_local(&self, n_enu: DVec3) -> Vec3 {
        n_enu.normalize_or_zero().as_vec3()
    }

    /// True when coordinates of `other` can go into this frame unchanged:
    /// the same EPSG code and kind, or the same name, or both metric without
    /// a georeference.
    pub fn accepts(&self, other: &Crs) -> bool {
        let a = &self.crs;
        (a.epsg.is_some() && a.epsg == other.epsg && a.kind == other.kind)
            || (a.name == other.name && a.kind == other.kind)
            || (matches!(a.kind, CrsKind::Local | CrsKind::Unknown)
                && matches!(other.kind, CrsKind::Local | CrsKind::Unknown))
    }
}

/// Local metres f64 → f32: the one place in skylit where a coordinate
/// becomes f32. Local coordinates are small (a city spans a few km), so f32
/// keeps them to well under a millimetre.
pub(crate) fn narrow(p_local: DVec3) -> Vec3 {
    p_local.as_vec3()
}

fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(min: DVec3, max: DVec3) -> Envelope {
        Envelope { min, max }
    }

    #[test]
    fn projected_origin_is_the_rounded_envelope_centre() {
        let crs = Crs::parse("EPSG:25833");
        let e = env(
            DVec3::new(389_990.2, 5_818_990.7, 30.2),
            DVec3::new(390_010.9, 5_819_011.1, 61.9),
        );
        let (o, rejected) = LocalFrame::choose_origin(
            &crs,
            Some(&e),
            Some(DVec3::new(390_000.0, 5_819_000.0, 35.0)),
        );
        assert_eq!(o, DVec3::new(390_001.0, 5_819_001.0, 46.0));
        assert!(!rejected);
        let f = LocalFrame::new(crs, o);
        let p = DVec3::new(390_003.5, 5_819_000.25, 50.0);
        assert_eq!(f.to_local(p), Vec3::new(2.5, -0.75, 4.0));
        assert_eq!(f.to_source(f.to_local_f64(p)), p);
    }

    #[test]
    fn a_far_away_envelope_is_not_trusted() {
        let crs = Crs::parse("EPSG:25833");
        let e = env(DVec3::ZERO, DVec3::ONE);
        let (o, rejected) = LocalFrame::choose_origin(
            &crs,
            Some(&e),
            Some(DVec3::new(390_000.4, 5_819_000.6, 35.2)),
        );
        assert!(rejected);
        assert_eq!(o, DVec3::new(390_000.0, 5_819_001.0, 35.0));
        let (o, _) = LocalFrame::choose_origin(&crs, None, None);
        assert_eq!(o, DVec3::ZERO);
    }

    #[test]
    fn us_survey_feet_become_metres() {
        let crs = Crs::parse("EPSG:2263");
        let f = LocalFrame::new(crs, DVec3::new(1_000_000.0, 200_000.0, 0.0));
        let p = f.to_local_f64(DVec3::new(1_003_937.0, 200_000.0, 3937.0));
        assert!((p - DVec3::new(1200.0, 0.0, 1200.0)).length() < 1e-9, "{p}");
    }

    #[test]
    fn geographic_frame_is_enu_in_metres() {
        let crs = Crs::parse("http://www.opengis.net/def/crs/EPSG/0/6697");
        let (o, _) = LocalFrame::choose_origin(
            &crs,
            None,
            Some(DVec3::new(35.260_000_4, 139.740_000_3, 3.4)),
        );
        assert_eq!(o.z, 3.0);
        assert!((o.x - 35.26).abs() < 1e-12 && (o.y - 139.74).abs() < 1e-12);
        let f = LocalFrame::new(crs, o);
        let north = f.to_local_f64(DVec3::new(35.26 + 1e-5, 139.74, 3.0));
        assert!(
            (north.y - 1.109).abs() < 1e-3 && north.x.abs() < 1e-6,
            "{north}"
        );
        let up = f.to_local_f64(DVec3::new(35.26, 139.74, 13.0));
        assert!((up.z - 10.0).abs() < 1e-6);
        let p = DVec3::new(35.2612, 139.7391, 25.5);
        let back = f.to_source(f.to_local_f64(p));
        assert!(
            (back.x - p.x).abs() < 1e-10
                && (back.y - p.y).abs() < 1e-10
                && (back.z - p.z).abs() < 1e-5,
            "{back}"
        );
        assert_eq!(f.normal_to_local(DVec3::new(0.0, 0.0, 2.0)), Vec3::Z);
    }

    #[test]
    fn same_epsg_is_accepted_whatever_the_spelling() {
        let f = LocalFrame::new(Crs::parse("EPSG:25832"), DVec3::ZERO);
        assert!(f.accepts(&Crs::parse("urn:ogc:def:crs:EPSG::25832")));
        assert!(!f.accepts(&Crs::parse("EPSG:25833")));
        assert!(!f.accepts(&Crs::parse("EPSG:4326")));
    }
}
