//! Sun positions: NREL's Solar Position Algorithm (Reda & Andreas 2004,
//! ±0.0003°) through the `solar-positioning` crate, at a [`Location`] and a
//! moment of local standard time (ADR 0012).
//!
//! The direction that shades is the apparent one (refracted, with SPA's
//! standard atmosphere: 1013.25 hPa, 12 °C, as pvlib's `spa_python`
//! defaults); the sun counts as up while its centre's apparent elevation
//! is above 0°.

use glam::DVec3;
use solar_positioning::time::JulianDate;
use solar_positioning::{delta_t, RefractionCorrection, SolarPositions};

use crate::time::{LocalTime, UtcOffset};
use crate::SunError;

/// Julian date of the Unix epoch.
const UNIX_EPOCH_JD: f64 = 2_440_587.5;

/// A place on the globe.
///
/// Invariant: latitude within ±90°, longitude within ±180°, finite height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Location {
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
}

impl Location {
    /// The place at latitude and longitude (degrees, WGS 84) and height
    /// (metres; only parallax, SPA's observer height).
    pub fn new(lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<Location, SunError> {
        let ok = lat_deg.abs() <= 90.0 && lon_deg.abs() <= 180.0 && height_m.is_finite();
        if !ok {
            return Err(SunError::Location {
                lat_deg,
                lon_deg,
                height_m,
            });
        }
        Ok(Location {
            lat_deg,
            lon_deg,
            height_m,
        })
    }

    /// Reads `LAT,LON` (degrees; `--location`).
    pub fn parse(text: &str) -> Result<Location, SunError> {
        let bad = || SunError::Parse {
            what: "location",
            text: text.to_string(),
            expected: "LAT,LON in degrees, such as 36.1,-79.95",
        };
        let (a, b) = text.split_once(',').ok_or_else(bad)?;
        let lat: f64 = a.trim().parse().map_err(|_| bad())?;
        let lon: f64 = b.trim().parse().map_err(|_| bad())?;
        Location::new(lat, lon, 0.0)
    }

    /// Latitude, degrees north.
    pub fn lat_deg(&self) -> f64 {
        self.lat_deg
    }

    /// Longitude, degrees east.
    pub fn lon_deg(&self) -> f64 {
        self.lon_deg
    }

    /// Height, metres.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }
}

/// Where the sun stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunPosition {
    /// Azimuth, degrees clockwise from north, `[0, 360)`.
    pub azimuth_deg: f64,
    /// Geometric elevation of the centre (no refraction), degrees.
    pub elevation_deg: f64,
    /// Apparent elevation (refracted), degrees: the one that shades.
    pub apparent_elevation_deg: f64,
}

impl SunPosition {
    /// Whether the sun is up (its centre's apparent elevation above 0°).
    pub fn is_up(&self) -> bool {
        self.apparent_elevation_deg > 0.0
    }

    /// The apparent direction to the sun, unit, in true east-north-up.
    pub fn enu(&self) -> DVec3 {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.apparent_elevation_deg.to_radians(),
        );
        DVec3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin())
    }
}

/// ΔT (TT − UT1, seconds) that the positions use at `utc_s` (Unix seconds):
/// Espenak & Meeus' polynomials through `solar-positioning`.
pub fn delta_t_s(utc_s: f64) -> Result<f64, SunError> {
    let year = 1970.0 + utc_s / (365.2425 * 86_400.0);
    delta_t::estimate(year).map_err(|e| SunError::Position {
        reason: e.to_string(),
    })
}

/// The sun at `location` at `t_local_s` (seconds since the local epoch,
/// [`LocalTime`]'s scale, fractions kept) of local standard time `offset`.
pub fn sun_position(
    location: &Location,
    offset: UtcOffset,
    t_local_s: f64,
) -> Result<SunPosition, SunError> {
    let utc_s = t_local_s - f64::from(offset.minutes()) * 60.0;
    sun_position_utc(location, utc_s, delta_t_s(utc_s)?)
}

/// The sun at `location` at `utc_s` (Unix seconds) with ΔT `delta_t_s`.
pub fn sun_position_utc(
    location: &Location,
    utc_s: f64,
    delta_t_s: f64,
) -> Result<SunPosition, SunError> {
    let err = |e: solar_positioning::Error| SunError::Position {
        reason: e.to_string(),
    };
    let jd = JulianDate::new(UNIX_EPOCH_JD + utc_s / 86_400.0, delta_t_s).map_err(err)?;
    let place = solar_positioning::Location {
        latitude: location.lat_deg,
        longitude: location.lon_deg,
    };
    let prepared = SolarPositions::new()
        .for_time_from_julian(jd)
        .map_err(err)?;
    let geometric = prepared.at(place, location.height_m, None).map_err(err)?;
    let atmosphere = RefractionCorrection::new(1013.25, 12.0).map_err(err)?;
    let apparent = prepared
        .at(place, location.height_m, Some(atmosphere))
        .map_err(err)?;
    Ok(SunPosition {
        azimuth_deg: geometric.azimuth(),
        elevation_deg: geometric.elevation_angle(),
        apparent_elevation_deg: apparent.elevation_angle(),
    })
}

/// The sun at a [`LocalTime`].
pub fn sun_at(
    location: &Location,
    offset: UtcOffset,
    t: LocalTime,
) -> Result<SunPosition, SunError> {
    sun_position(location, offset, t.0 as f64)
}
