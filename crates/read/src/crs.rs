//! Coordinate reference systems as they are named in real files.
//!
//! Covers the srsName forms seen in the wild: `EPSG:25832`,
//! `urn:ogc:def:crs:EPSG::25833`, `urn:ogc:def:crs:EPSG:6.12:25833`,
//! `http(s)://www.opengis.net/def/crs/EPSG/0/6697`, compound
//! `urn:ogc:def:crs,crs:EPSG::27700,crs:EPSG::5101`, AdV names such as
//! `urn:adv:crs:ETRS89_UTM32*DE_DHHN2016_NH*GCG2016`, local CRS (`#local-CRS-1`,
//! `urn:ogc:def:crs:local:…`) and CityJSON's `referenceSystem`.
//! It does not project anything: it says whether coordinates are metric,
//! in feet, or geographic (latitude, longitude, height), which is all the
//! local frame needs. No CRS database: a table of the geographic and
//! foot-based codes that city models use; every other EPSG code is taken as a
//! projected CRS in metres.

use serde::{Deserialize, Serialize};

/// What the coordinates mean, as far as the local frame cares.
///
/// In JSON it is flattened into its [`Crs`]: `"kind": "projected"` with
/// `"xy_to_m"` and `"z_to_m"` beside it, or `"geographic"`, `"local"`,
/// `"unknown"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum CrsKind {
    /// Projected (or local engineering) CRS: x east, y north, z up, scaled to
    /// metres by the factors.
    Projected {
        /// Metres per horizontal unit (1.0 for metres, 1200/3937 for US survey feet).
        xy_to_m: f64,
        /// Metres per vertical unit.
        z_to_m: f64,
    },
    /// Geographic CRS in latitude, longitude (degrees), ellipsoidal or
    /// orthometric height (metres), in that axis order (EPSG's order).
    Geographic,
    /// A local engineering CRS: metric, no georeference.
    Local,
    /// Not recognised: treated as metric, with a warning.
    Unknown,
}

/// A reference system: the name as written and what it means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crs {
    /// The name exactly as the file wrote it ("" when the file gave none).
    pub name: String,
    /// Horizontal (or 2D/3D) EPSG code, when there is one.
    pub epsg: Option<u32>,
    /// Vertical EPSG code of a compound CRS.
    pub vertical_epsg: Option<u32>,
    /// How to read the coordinates.
    #[serde(flatten)]
    pub kind: CrsKind,
}

/// One US survey foot in metres.
pub const US_SURVEY_FOOT_M: f64 = 1200.0 / 3937.0;
/// One international foot in metres.
pub const FOOT_M: f64 = 0.3048;

impl Crs {
    /// A CRS the file did not name.
    pub fn unknown(name: &str) -> Crs {
        Crs {
            name: name.to_string(),
            epsg: None,
            vertical_epsg: None,
            kind: CrsKind::Unknown,
        }
    }

    /// Parses any srsName / referenceSystem form. Never fails: unrecognised
    /// names give [`CrsKind::Unknown`].
    pub fn parse(name: &str) -> Crs {
        let trimmed = name.trim();
        let lower = trimmed.to_ascii_lowercase();
        if lower.is_empty() {
            return Crs::unknown(trimmed);
        }
        if lower.starts_with('#') || lower.contains(":local") || lower.contains("local-crs") {
            return Crs {
                name: trimmed.to_string(),
                epsg: None,
                vertical_epsg: None,
                kind: CrsKind::Local,
            };
        }
        if lower.starts_with("urn:adv:crs:") {
            return parse_adv(trimmed);
        }
        let codes = epsg_codes(&lower);
        let Some(&first) = codes.first() else {
            return Crs::unknown(trimmed);
        };
        let vertical = codes.get(1).copied();
        Crs::from_epsg(trimmed, first, vertical)
    }

    /// Builds the CRS for an EPSG code pair.
    pub fn from_epsg(name: &str, epsg: u32, vertical: Option<u32>) -> Crs {
        let kind = if is_geographic(epsg) {
            CrsKind::Geographic
        } else {
            let xy = horizontal_unit_m(epsg).unwrap_or(1.0);
            let z = vertical.and_then(vertical_unit_m).unwrap_or(
                // A foot-based projected CRS without a vertical part: real
                // files (NYC) give heights in the same unit.
                xy,
            );
            CrsKind::Projected {
                xy_to_m: xy,
                z_to_m: z,
            }
        };
        Crs {
            name: name.to_string(),
            epsg: Some(epsg),
            vertical_epsg: vertical,
            kind,
        }
    }

    /// True when the coordinates are latitude, longitude, height.
    pub fn is_geographic(&self) -> bool {
        self.kind == CrsKind::Geographic
    }
}

/// Every number that follows an "EPSG" marker, in order: handles `EPSG:n`,
/// `EPSG::n`, `EPSG:version:n`, `/EPSG/0/n` and compound lists.
fn epsg_codes(lower: &str) -> Vec<u32> {
    let mut out = Vec::new();
    let mut rest = lower;
    while let Some(pos) = rest.find("epsg") {
        rest = &rest[pos + 4..];
        // The code is the last number before the next "epsg" or the end,
        // skipping a version segment such as "0" in /EPSG/0/25832 or "6.12" in
        // EPSG:6.12:25832.
        let segment_end = rest.find("epsg").unwrap_or(rest.len());
        let segment = &rest[..segment_end];
        let code = segment
            .split(|c: char| !c.is_ascii_digit() && c != '.')
            .filter(|s| !s.is_empty() && !s.contains('.'))
            .filter_map(|s| s.parse::<u32>().ok())
            .rfind(|&n| n != 0);
        if let Some(code) = code {
            out.push(code);
        }
    }
    out
}

/// AdV (German survey) CRS names: `ETRS89_UTM32`, `DE_DHDN_3GK2`, … with
/// height systems `DE_DHHN92_NH`, `DE_DHHN2016_NH`.
fn parse_adv(name: &str) -> Crs {
    let upper = name.to_ascii_uppercase();
    let horizontal = if let Some(i) = upper.find("UTM") {
        let zone: String = upper[i + 3..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        zone.parse::<u32>()
            .ok()
            .filter(|z| (28..=38).contains(z))
            .map(|z| 25800 + z)
    } else if let Some(i) = upper.find("3GK") {
        let zone: String = upper[i + 3..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        zone.parse::<u32>()
            .ok()
            .filter(|z| (2..=5).contains(z))
            .map(|z| 31464 + z)
    } else if upper.contains("ETRS89_LAT-LON") || upper.contains("ETRS89_LAT_LON") {
        Some(4258)
    } else {
        None
    };
    let vertical = if upper.contains("DHHN2016") {
        Some(7837)
    } else if upper.contains("DHHN92") {
        Some(5783)
    } else if upper.contains("DHHN12") {
        Some(7699)
    } else {
        None
    };
    match horizontal {
        Some(code) => Crs::from_epsg(name, code, vertical),
        None => Crs::unknown(name),
    }
}

/// Geographic 2D/3D CRS (and compound CRS built on one) that city models use.
fn is_geographic(code: u32) -> bool {
    matches!(
        code,
        4326 | 4979
            | 4258
            | 4937
            | 4269
            | 4617
            | 4283
            | 7844
            | 4612
            | 6668
            | 6697
            | 4019
            | 4167
            | 4490
            | 4674
            | 4618
            | 4150
            | 4151
            | 4171
            | 4619
            | 4647
            | 4759
            | 4957
            | 6318
            | 7843
            | 9000
            | 4896
            | 7912
    )
}

/// Horizontal unit of foot-based projected CRS. `None` means metres.
fn horizontal_unit_m(code: u32) -> Option<f64> {
    match code {
        // NAD83 / State Plane zones in US survey feet (New York Long Island 2263 among them).
        2222..=2289
        | 2867..=2888
        | 2891..=2922
        | 2925..=2964
        | 3359
        | 3361
        | 3363
        | 3365
        | 3367..=3374
        | 3404
        | 3406..=3407
        | 3418..=3431
        | 3433..=3446
        | 3448..=3449
        | 3451..=3452
        | 3454..=3455
        | 3457
        | 6418..=6419
        | 6422..=6453
        | 6455..=6483
        | 6488..=6495
        | 6497..=6533
        | 6535..=6558
        | 6582..=6627
        | 6635..=6637
        | 6879..=6887 => Some(US_SURVEY_FOOT_M),
        _ => None,
    }
}

/// Vertical unit of a vertical CRS. `None` means metres (or unknown).
fn vertical_unit_m(code: u32) -> Option<f64> {
    match code {
        // NAVD88 height (ftUS), NGVD29 height (ftUS).
        6360 | 5702 => Some(US_SURVEY_FOOT_M),
        // NAVD88 height (ft).
        8228 => Some(FOOT_M),
        _ => Some(1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_forms_seen_in_real_files() {
        assert_eq!(Crs::parse("EPSG:25832").epsg, Some(25832));
        assert_eq!(Crs::parse("urn:ogc:def:crs:EPSG::25833").epsg, Some(25833));
        assert_eq!(
            Crs::parse("urn:ogc:def:crs:EPSG:6.12:25833").epsg,
            Some(25833)
        );
        let g = Crs::parse("http://www.opengis.net/def/crs/EPSG/0/6697");
        assert_eq!(g.epsg, Some(6697));
        assert!(g.is_geographic());
        let c = Crs::parse("urn:ogc:def:crs,crs:EPSG::27700,crs:EPSG::5101");
        assert_eq!((c.epsg, c.vertical_epsg), (Some(27700), Some(5101)));
        let a = Crs::parse("urn:adv:crs:ETRS89_UTM32*DE_DHHN2016_NH*GCG2016");
        assert_eq!((a.epsg, a.vertical_epsg), (Some(25832), Some(7837)));
        let gk = Crs::parse("urn:adv:crs:DE_DHDN_3GK4*DE_DHHN92_NH");
        assert_eq!((gk.epsg, gk.vertical_epsg), (Some(31468), Some(5783)));
        assert_eq!(Crs::parse("#local-CRS-1").kind, CrsKind::Local);
        assert_eq!(
            Crs::parse("https://www.opengis.net/def/crs/EPSG/0/7415").epsg,
            Some(7415)
        );
        assert_eq!(Crs::parse("nonsense").kind, CrsKind::Unknown);
    }

    #[test]
    fn feet_become_metres() {
        let ny = Crs::parse("EPSG:2263");
        assert_eq!(
            ny.kind,
            CrsKind::Projected {
                xy_to_m: US_SURVEY_FOOT_M,
                z_to_m: US_SURVEY_FOOT_M
            }
        );
        let ny_m = Crs::parse("urn:ogc:def:crs,crs:EPSG::2263,crs:EPSG::6360");
        assert!(
            matches!(ny_m.kind, CrsKind::Projected { z_to_m, .. } if z_to_m == US_SURVEY_FOOT_M)
        );
        assert_eq!(
            Crs::parse("EPSG:25832").kind,
            CrsKind::Projected {
                xy_to_m: 1.0,
                z_to_m: 1.0
            }
        );
    }
}
