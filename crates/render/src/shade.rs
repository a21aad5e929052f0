//! What a hit looks like: `base × (ambient × A + sun × max(0, n·s) × V_sun)`
//! in linear RGB, where A is the baked light map at the hit and `V_sun` is
//! 1 when a shadow ray towards the sun escapes.

use glam::Vec3;

use crate::RenderError;

/// Which light the image shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Look {
    /// Base colour × (ambient × A + sun).
    #[default]
    Ao,
    /// The flat look of local lighting: ambient constant (A taken as 1).
    NoAo,
    /// The light map alone, in grey: pixel = A.
    AoOnly,
}

/// A directional sun.
///
/// Invariant: `dir` is a unit vector above the horizon (towards the sun).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sun {
    dir: Vec3,
}

impl Sun {
    /// Default azimuth, degrees clockwise from north: south-south-west.
    pub const DEFAULT_AZIMUTH_DEG: f32 = 200.0;
    /// Default elevation above the horizon, degrees.
    pub const DEFAULT_ELEVATION_DEG: f32 = 45.0;

    /// The sun at `azimuth_deg` (clockwise from north, 0 to 360) and
    /// `elevation_deg` above the horizon (more than 0, at most 90).
    pub fn new(azimuth_deg: f32, elevation_deg: f32) -> Result<Sun, RenderError> {
        let in_sky =
            (0.0..=360.0).contains(&azimuth_deg) && elevation_deg > 0.0 && elevation_deg <= 90.0;
        if !in_sky {
            return Err(RenderError::BadSun {
                azimuth_deg,
                elevation_deg,
            });
        }
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        Ok(Sun {
            dir: Vec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin()).normalize(),
        })
    }

    /// Unit vector towards the sun.
    pub fn dir(&self) -> Vec3 {
        self.dir
    }
}

impl Default for Sun {
    /// South-south-west (200°), 45° high.
    fn default() -> Sun {
        Sun::new(Sun::DEFAULT_AZIMUTH_DEG, Sun::DEFAULT_ELEVATION_DEG)
            .unwrap_or(Sun { dir: Vec3::Z })
    }
}

/// How to render. Stages choose no defaults; [`Default`] holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Which light.
    pub look: Look,
    /// The sun of the direct term.
    pub sun: Sun,
    /// Weight of the sky light (times A).
    pub ambient: f32,
    /// Weight of the direct sun.
    pub sun_strength: f32,
    /// Samples per pixel, jittered in a grid of `ceil(√n)²` strata.
    pub samples_per_pixel: u32,
    /// Linear colour of rays that hit nothing.
    pub background: [f32; 3],
}

impl Default for RenderSettings {
    fn default() -> RenderSettings {
        RenderSettings {
            look: Look::Ao,
            sun: Sun::default(),
            ambient: 0.55,
            sun_strength: 0.6,
            samples_per_pixel: 4,
            background: [0.52, 0.62, 0.78],
        }
    }
}

/// The colour of a hit in linear RGB. `ao` is the light map there, `sun_cos`
/// is `max(0, n·s)` and `sun_visible` whether the shadow ray escaped.
pub(crate) fn shade(
    settings: &RenderSettings,
    look: Look,
    base: [f32; 3],
    ao: f32,
    sun_cos: f32,
    sun_visible: bool,
) -> [f32; 3] {
    let direct = if sun_visible { sun_cos } else { 0.0 } * settings.sun_strength;
    match look {
        Look::AoOnly => [ao; 3],
        Look::Ao => base.map(|c| c * (settings.ambient * ao + direct)),
        Look::NoAo => base.map(|c| c * (settings.ambient + direct)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sun_points_to_its_azimuth() {
        let s = Sun::new(90.0, 1.0).unwrap().dir();
        assert!(s.x > 0.99 && s.z > 0.0, "east, just above the horizon: {s}");
        let s = Sun::new(180.0, 45.0).unwrap().dir();
        assert!(
            s.y < -0.7 && (s.z - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-4,
            "south: {s}"
        );
    }

    #[test]
    fn sun_outside_the_sky_is_an_error() {
        for (az, el) in [
            (-1.0, 30.0),
            (361.0, 30.0),
            (90.0, 0.0),
            (90.0, 91.0),
            (f32::NAN, 9.0),
        ] {
            assert!(Sun::new(az, el).is_err(), "{az}, {el}");
        }
        assert_eq!(Sun::default(), Sun::new(200.0, 45.0).unwrap());
    }

    #[test]
    fn looks_differ_only_in_the_ambient_term() {
        let set = RenderSettings::default();
        let base = [0.5, 0.4, 0.3];
        let full = shade(&set, Look::Ao, base, 0.2, 0.5, true);
        let flat = shade(&set, Look::NoAo, base, 0.2, 0.5, true);
        assert!(full[0] < flat[0]);
        assert_eq!(shade(&set, Look::Ao, base, 1.0, 0.5, true), flat);
        assert_eq!(shade(&set, Look::AoOnly, base, 0.2, 0.5, false), [0.2; 3]);
    }
}
