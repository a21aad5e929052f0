//! The local frame: where f64 source coordinates become f32 local metres.
//! See `docs/adr/0001-local-frame.md`.

use glam::{DVec3, Vec3};
use skylit_read::Crs;

/// The origin (in the source CRS) and CRS of a scene. Local axes are east,
/// north, up in metres.
///
/// For projected CRS the local frame is the source grid shifted to `origin`
/// and scaled to metres. For geographic CRS (latitude, longitude, height) it
/// is the tangent plane (east-north-up) at `origin` on the GRS80/WGS84
/// ellipsoid, reached through ECEF.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFrame {
    /// Origin in source coordinates and axis order.
    pub origin: DVec3,
    /// The source CRS.
    pub crs: Crs,
}
