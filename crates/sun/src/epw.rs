//! EnergyPlus Weather files (EPW, the input of Ladybug, SOLWEIG and CEA):
//! the `LOCATION` line and the hourly rows' radiation.
//!
//! Covered: the 8 header lines (only `LOCATION` is read: latitude,
//! longitude, time zone, elevation) and the data rows' year, month, day,
//! hour (1–24, hour-ending local standard time), extraterrestrial direct
//! normal, global horizontal (GHI), direct normal (DNI) and diffuse
//! horizontal (DHI) radiation, Wh/m² over the hour (fields 1–4, 12, 14–16
//! of the EnergyPlus Auxiliary Programs' table). Left out: every other
//! field (temperatures, wind, illuminances). A row with a radiation field
//! missing (EPW's 9999) or malformed is an error naming the file and line;
//! the extraterrestrial value may be missing (then computed: Spencer 1971,
//! as pvlib's `get_extra_radiation`).

use std::path::Path;

use crate::time::{LocalTime, UtcOffset};
use crate::SunError;

/// One hour of a weather file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeatherHour {
    /// The hour's start, local standard time (the stamp is its end).
    pub start: LocalTime,
    /// Line in the file (1-based).
    pub line: usize,
    /// Global horizontal radiation, Wh/m².
    pub ghi: f64,
    /// Direct normal radiation, Wh/m².
    pub dni: f64,
    /// Diffuse horizontal radiation, Wh/m².
    pub dhi: f64,
    /// Extraterrestrial direct normal radiation, Wh/m² (the file's, or
    /// Spencer's where it has none).
    pub extra_dni: f64,
}

impl WeatherHour {
    /// The middle of the hour, seconds of local standard time (where its
    /// sun position is taken).
    pub fn middle_s(&self) -> f64 {
        self.start.0 as f64 + 1800.0
    }
}

/// A weather file's place and hours.
#[derive(Debug, Clone, PartialEq)]
pub struct Weather {
    /// The file, as given.
    pub file: String,
    /// Place name of the `LOCATION` line.
    pub place: String,
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Local standard time of the stamps.
    pub utc_offset: UtcOffset,
    /// Elevation, metres.
    pub elevation_m: f64,
    /// The hours in file order.
    pub hours: Vec<WeatherHour>,
}

/// EPW's missing-value code of the radiation fields.
const MISSING: f64 = 9999.0;

impl Weather {
    /// Reads an EPW file.
    pub fn read(path: &Path) -> Result<Weather, SunError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SunError::Weather {
            file: file.clone(),
            line: 0,
            message: format!("cannot be read: {e}"),
        })?;
        let text = String::from_utf8_lossy(&bytes);
        Weather::parse(&file, &text)
    }

    /// Reads EPW text; `file` names it in errors.
    pub fn parse(file: &str, text: &str) -> Result<Weather, SunError> {
        let err = |line: usize, message: String| SunError::Weather {
            file: file.to_string(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        // the LOCATION line comes first
        let (n, location) = lines.next().ok_or_else(|| {
            err(
                1,
                "empty file; an EPW file starts with a LOCATION line".into(),
            )
        })?;
        let f: Vec<&str> = location.split(',').map(str::trim).collect();
        if f.first().map(|s| s.to_ascii_uppercase()) != Some("LOCATION".into()) || f.len() < 10 {
            return Err(err(
                n,
                "expected LOCATION,city,state,country,source,WMO,latitude,longitude,time zone,elevation".into(),
            ));
        }
        let num = |i: usize, what: &str| -> Result<f64, SunError> {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(n, format!("{what} '{}' is not a number", f[i])))
        };
        let (lat_deg, lon_deg) = (num(6, "latitude")?, num(7, "longitude")?);
        if lat_deg.abs() > 90.0 || lon_deg.abs() > 180.0 {
            return Err(err(
                n,
                format!("latitude {lat_deg}, longitude {lon_deg} are not on the globe"),
            ));
        }
        let tz = num(8, "time zone")?;
        let utc_offset = UtcOffset::from_hours(tz)
            .ok_or_else(|| err(n, format!("time zone {tz} h is outside ±18 h")))?;
        let elevation_m = num(9, "elevation")?;
        let place = [f[1], f[2], f[3]]
            .iter()
            .filter(|s| !s.is_empty())
            .copied()
            .collect::<Vec<_>>()
            .join(", ");

        // seven more header lines, then the hourly rows
        let mut hours = Vec::with_capacity(8784);
        for (n, line) in lines.skip(7) {
            if line.trim().is_empty() {
                continue;
            }
            hours.push(parse_row(n, line).map_err(|m| err(n, m))?);
        }
        if hours.is_empty() {
            return Err(err(0, "no hourly rows after the 8 header lines".into()));
        }
        Ok(Weather {
            file: file.to_string(),
            place,
            lat_deg,
            lon_deg,
            utc_offset,
            elevation_m,
            hours,
        })
    }

    /// Sums over the hours: (GHI, DNI, DHI), kWh/m².
    pub fn sums_kwh(&self) -> (f64, f64, f64) {
        self.hours.iter().fold((0.0, 0.0, 0.0), |(g, b, d), h| {
            (g + h.ghi / 1000.0, b + h.dni / 1000.0, d + h.dhi / 1000.0)
        })
    }
}

/// One data row.
fn parse_row(line: usize, text: &str) -> Result<WeatherHour, String> {
    let f: Vec<&str> = text.split(',').map(str::trim).collect();
    if f.len() < 16 {
        return Err(format!(
            "{} fields; an EPW data row has at least 16 (radiation is in fields 14 to 16)",
            f.len()
        ));
    }
    let int = |i: usize, what: &str| -> Result<i64, String> {
        f[i].parse::<i64>()
            .map_err(|_| format!("field {} ({what}) '{}' is not a whole number", i + 1, f[i]))
    };
    let (year, month, day, hour) = (
        int(0, "year")?,
        int(1, "month")?,
        int(2, "day")?,
        int(3, "hour")?,
    );
    if !(1..=24).contains(&hour) {
        return Err(format!(
            "hour {hour} is outside 1 to 24 (EPW hours end at the stamp)"
        ));
    }
    let year = i32::try_from(year).map_err(|_| format!("year {year} is out of range"))?;
    let start = u32::try_from(month)
        .ok()
        .zip(u32::try_from(day).ok())
        .and_then(|(m, d)| LocalTime::from_civil(year, m, d, (hour as u32 - 1) * 3600))
        .ok_or_else(|| format!("date {year}-{month:02}-{day:02} does not exist"))?;
    let value = |i: usize, what: &str| -> Result<f64, String> {
        let v: f64 = f[i]
            .parse()
            .map_err(|_| format!("field {} ({what}) '{}' is not a number", i + 1, f[i]))?;
        if v >= MISSING {
            return Err(format!("field {} ({what}) is missing (9999)", i + 1));
        }
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!(
                "field {} ({what}) {v} is not a radiation (needs ≥ 0 Wh/m²)",
                i + 1
            ));
        }
        Ok(v)
    };
    let (ghi, dni, dhi) = (
        value(13, "global horizontal radiation")?,
        value(14, "direct normal radiation")?,
        value(15, "diffuse horizontal radiation")?,
    );
    let civil = start.civil();
    let extra_dni = match value(11, "extraterrestrial direct normal radiation") {
        Ok(v) if v > 0.0 => v,
        _ => spencer_extra_dni(day_of_year(civil.year, civil.month, civil.day)),
    };
    let _ = line;
    Ok(WeatherHour {
        start,
        line,
        ghi,
        dni,
        dhi,
        extra_dni,
    })
}

/// Day of the year, 1-based.
fn day_of_year(year: i32, month: u32, day: u32) -> u32 {
    (1..month)
        .map(|m| crate::time::days_in_month(year, m))
        .sum::<u32>()
        + day
}

/// Extraterrestrial direct normal irradiance, W/m² (Spencer 1971 with a
/// solar constant of 1366.1 W/m², pvlib's default).
pub fn spencer_extra_dni(day_of_year: u32) -> f64 {
    let b = std::f64::consts::TAU * f64::from(day_of_year) / 365.0;
    1366.1
        * (1.00011
            + 0.034221 * b.cos()
            + 0.00128 * b.sin()
            + 0.000719 * (2.0 * b).cos()
            + 0.000077 * (2.0 * b).sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "LOCATION,Somewhere,ST,CTRY,TMY3,123,36.1,-79.95,-5.0,273.0\n\
        DESIGN CONDITIONS,0\nTYPICAL/EXTREME PERIODS,0\nGROUND TEMPERATURES,0\n\
        HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0\nCOMMENTS 1,\nCOMMENTS 2,\nDATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n";

    fn row(hour: u32, ghi: &str) -> String {
        format!("1999,1,1,{hour},60,flags,0,0,77,99300,0,1415,0,{ghi},100,50,0\n")
    }

    #[test]
    fn rows_read_with_their_hour_and_place() {
        let w =
            Weather::parse("w.epw", &format!("{HEAD}{}{}", row(1, "0"), row(13, "400"))).unwrap();
        assert_eq!(w.utc_offset.minutes(), -300);
        assert_eq!(w.place, "Somewhere, ST, CTRY");
        assert_eq!(w.hours.len(), 2);
        assert_eq!(w.hours[1].start.to_string(), "1999-01-01T12:00");
        assert_eq!(w.hours[1].ghi, 400.0);
        assert_eq!(w.hours[1].extra_dni, 1415.0);
        assert_eq!(w.hours[1].line, 10);
    }

    #[test]
    fn malformed_files_name_file_line_and_field() {
        let e = |text: &str| Weather::parse("w.epw", text).unwrap_err().to_string();
        assert!(e("").contains("w.epw:1"), "{}", e(""));
        assert!(e("DESIGN,0\n").contains("LOCATION"));
        let bad = e(&format!("{HEAD}{}{}", row(1, "0"), row(2, "abc")));
        assert!(
            bad.starts_with("w.epw:10:") && bad.contains("field 14"),
            "{bad}"
        );
        let missing = e(&format!("{HEAD}{}", row(3, "9999")));
        assert!(
            missing.contains("w.epw:9:") && missing.contains("missing"),
            "{missing}"
        );
        let hour = e(&format!("{HEAD}{}", row(25, "0")));
        assert!(hour.contains("hour 25"), "{hour}");
        let short = e(&format!("{HEAD}1999,1,1,1\n"));
        assert!(short.contains("4 fields"), "{short}");
        assert!(e(HEAD).contains("no hourly rows"));
    }
}
