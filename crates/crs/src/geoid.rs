//! Geoid models: the undulation N (metres) between the geoid and the WGS 84
//! ellipsoid, so that an orthometric height H becomes h = H + N.
//!
//! Format: NOAA's GTX grid as PROJ ships it (`egm96_15.gtx` in Debian's
//! `proj-data`): a 40-byte big-endian header (south-west latitude and
//! longitude, latitude and longitude spacing as f64 degrees, rows and
//! columns as i32), then rows × columns big-endian f32 values, row by row
//! from the south, each row from the west. A value of −88.8888 marks a
//! cell without data. Other grid formats (GeoTIFF) convert to GTX with
//! `gdal_translate -of GTX`.

use std::path::{Path, PathBuf};

/// Why a geoid model cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum GeoidError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a GTX grid.
    #[error("{file}: not a GTX geoid grid: {reason}")]
    Format {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A point lies outside the grid or on a cell without data.
    #[error("geoid {name}: no undulation at latitude {lat_deg:.6}, longitude {lon_deg:.6}")]
    Outside {
        /// The grid's file name.
        name: String,
        /// Latitude, degrees.
        lat_deg: f64,
        /// Longitude, degrees.
        lon_deg: f64,
    },
}

/// Grids larger than this many cells are refused (EGM2008 at 1' is 233 M
/// cells, 0.9 GB as f32; a city needs far less).
pub const MAX_GEOID_CELLS: u64 = 64 * 1024 * 1024;

/// A geoid undulation grid, interpolated bilinearly.
#[derive(Debug, Clone, PartialEq)]
pub struct Geoid {
    name: String,
    south_deg: f64,
    west_deg: f64,
    dlat_deg: f64,
    dlon_deg: f64,
    rows: usize,
    cols: usize,
    values: Vec<f32>,
}

/// GTX's mark of a cell without data.
const NO_DATA: f32 = -88.8888;

impl Geoid {
    /// Reads a GTX grid.
    pub fn from_gtx(path: &Path) -> Result<Geoid, GeoidError> {
        let bytes = std::fs::read(path).map_err(|source| GeoidError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        Geoid::from_gtx_bytes(&name, &bytes).map_err(|reason| GeoidError::Format {
            file: path.to_path_buf(),
            reason,
        })
    }

    /// Parses GTX bytes; `name` names the grid in messages.
    pub fn from_gtx_bytes(name: &str, bytes: &[u8]) -> Result<Geoid, String> {
        if bytes.len() < 40 {
            return Err(format!(
                "{} bytes, shorter than the 40-byte header",
                bytes.len()
            ));
        }
        let f64_at = |i: usize| f64::from_be_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
        let i32_at = |i: usize| i32::from_be_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
        let (south, west, dlat, dlon) = (f64_at(0), f64_at(8), f64_at(16), f64_at(24));
        let (rows, cols) = (i32_at(32), i32_at(36));
        if ![south, west, dlat, dlon].iter().all(|v| v.is_finite()) || dlat <= 0.0 || dlon <= 0.0 {
            return Err(format!(
                "header has origin ({south}, {west}) and spacing ({dlat}, {dlon})"
            ));
        }
        if rows < 2 || cols < 2 {
            return Err(format!("{rows} × {cols} cells, needs at least 2 × 2"));
        }
        let cells = rows as u64 * cols as u64;
        if cells > MAX_GEOID_CELLS {
            return Err(format!(
                "{rows} × {cols} cells, more than the {MAX_GEOID_CELLS} skylit reads; cut it to the area of the model (gdal_translate -projwin)"
            ));
        }
        let want = 40 + cells as usize * 4;
        if bytes.len() != want {
            return Err(format!(
                "{} bytes, but {rows} × {cols} cells need {want}",
                bytes.len()
            ));
        }
        let values = bytes[40..]
            .chunks_exact(4)
            .map(|c| f32::from_be_bytes(c.try_into().expect("4 bytes")))
            .collect();
        Ok(Geoid {
            name: name.to_string(),
            south_deg: south,
            west_deg: west,
            dlat_deg: dlat,
            dlon_deg: dlon,
            rows: rows as usize,
            cols: cols as usize,
            values,
        })
    }

    /// The grid's name (its file name).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// True when the columns go once around the globe (the last column's
    /// east neighbour is the first).
    fn wraps(&self) -> bool {
        (self.cols as f64 * self.dlon_deg - 360.0).abs() < 1e-9
    }

    /// N at a point, metres (bilinear between the four surrounding nodes).
    pub fn undulation_m(&self, lat_deg: f64, lon_deg: f64) -> Result<f64, GeoidError> {
        let outside = || GeoidError::Outside {
            name: self.name.clone(),
            lat_deg,
            lon_deg,
        };
        let fy = (lat_deg - self.south_deg) / self.dlat_deg;
        let mut fx = (lon_deg - self.west_deg) / self.dlon_deg;
        if self.wraps() {
            fx = fx.rem_euclid(self.cols as f64);
        }
        let last_row = (self.rows - 1) as f64;
        let last_col = if self.wraps() {
            self.cols as f64
        } else {
            (self.cols - 1) as f64
        };
        if !(0.0..=last_row).contains(&fy) || !(0.0..=last_col).contains(&fx) {
            return Err(outside());
        }
        let (r0, c0) = (
            (fy.floor() as usize).min(self.rows - 2),
            fx.floor() as usize,
        );
        let (ty, tx) = (fy - r0 as f64, fx - c0 as f64);
        let col = |c: usize| {
            if self.wraps() {
                c % self.cols
            } else {
                c.min(self.cols - 1)
            }
        };
        let at = |r: usize, c: usize| self.values[r * self.cols + col(c)];
        let corners = [
            at(r0, c0),
            at(r0, c0 + 1),
            at(r0 + 1, c0),
            at(r0 + 1, c0 + 1),
        ];
        if corners
            .iter()
            .any(|&v| (v - NO_DATA).abs() < 1e-3 || !v.is_finite())
        {
            return Err(outside());
        }
        let [a, b, c, d] = corners.map(f64::from);
        Ok((a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 × 4 grid from (50 N, 10 E) at 1° spacing, value = 10 × row + col.
    fn grid() -> Vec<u8> {
        let mut b = Vec::new();
        for v in [50.0f64, 10.0, 1.0, 1.0] {
            b.extend(v.to_be_bytes());
        }
        b.extend(3i32.to_be_bytes());
        b.extend(4i32.to_be_bytes());
        for r in 0..3 {
            for c in 0..4 {
                b.extend(((10 * r + c) as f32).to_be_bytes());
            }
        }
        b
    }

    #[test]
    fn interpolates_between_nodes() {
        let g = Geoid::from_gtx_bytes("t.gtx", &grid()).unwrap();
        assert_eq!(g.undulation_m(50.0, 10.0).unwrap(), 0.0);
        assert!((g.undulation_m(51.5, 12.25).unwrap() - 17.25).abs() < 1e-9);
        assert_eq!(g.undulation_m(52.0, 13.0).unwrap(), 23.0);
        assert!(g.undulation_m(49.9, 11.0).is_err());
        assert!(g.undulation_m(51.0, 13.5).is_err());
    }

    #[test]
    fn short_or_huge_grids_are_refused() {
        let b = grid();
        let e = Geoid::from_gtx_bytes("t.gtx", &b[..b.len() - 4]).unwrap_err();
        assert!(e.contains("need"), "{e}");
        let mut huge = b[..40].to_vec();
        huge[32..36].copy_from_slice(&100_000i32.to_be_bytes());
        huge[36..40].copy_from_slice(&100_000i32.to_be_bytes());
        let e = Geoid::from_gtx_bytes("t.gtx", &huge).unwrap_err();
        assert!(e.contains("more than"), "{e}");
    }
}
