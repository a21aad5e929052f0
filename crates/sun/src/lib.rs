//! Sun and weather for skylit: where the sun stands at a place and a
//! moment, and which steps of a period it is up.
//!
//! In: a [`Location`] (latitude, longitude: the caller places its model
//! through `skylit-crs`), a [`Period`] of local standard time with its
//! [`UtcOffset`], a [`Step`]. Out: [`SunPosition`]s (NREL SPA through the
//! `solar-positioning` crate) and a [`SunPath`], the sun directions of the
//! steps with the sun up, each a direction of a global set for the
//! per-direction visibility backends. See `docs/adr/0012-sun-and-weather.md`.
//!
//! Weather: [`Weather`] reads EnergyPlus weather files (EPW); [`perez`]
//! spreads each hour's diffuse radiation over sky [`Patches`] (Tregenza
//! 145, Reinhart 577) with the Perez all-weather sky, into one
//! cumulative [`PatchSky`].
//!
//! Conventions: times are local standard time (no daylight saving) at a
//! fixed offset; a step's sun position is taken at its middle; the sun
//! shades from its apparent (refracted) direction and is up while its
//! centre's apparent elevation is above 0°.

pub mod epw;
pub mod path;
pub mod perez;
pub mod position;
pub mod time;

pub use epw::{Weather, WeatherHour};
pub use path::{SunPath, SunSample};
pub use perez::{PatchSky, Patches};
pub use position::{sun_position, Location, SunPosition};
pub use time::{LocalTime, Period, Step, TimeStep, UtcOffset};

/// Why a sun or weather input cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SunError {
    /// A text option that does not read.
    #[error("{what} '{text}' does not read: expected {expected}")]
    Parse {
        /// What was being read (`UTC offset`, `period`, …).
        what: &'static str,
        /// The text given.
        text: String,
        /// What would have been read.
        expected: &'static str,
    },
    /// A place off the globe.
    #[error("location {lat_deg}, {lon_deg} (height {height_m} m) is not on the globe: latitude needs ±90°, longitude ±180°")]
    Location {
        /// Latitude given.
        lat_deg: f64,
        /// Longitude given.
        lon_deg: f64,
        /// Height given.
        height_m: f64,
    },
    /// A weather file that cannot be read.
    #[error("{file}{}: {message}", if *line > 0 { format!(":{line}") } else { String::new() })]
    Weather {
        /// The file.
        file: String,
        /// Its line (1-based; 0: the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The position algorithm refused a moment (outside SPA's years).
    #[error("no sun position: {reason}")]
    Position {
        /// What `solar-positioning` said.
        reason: String,
    },
}
