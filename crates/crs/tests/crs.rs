//! Placement against PROJ itself: points of every shared city model,
//! converted to ECEF by [`Georef`] and by PROJ's `cs2cs` (Debian
//! `proj-bin`, an independent implementation with EPSG's database), must
//! agree within 5 cm.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use glam::DVec3;
use skylit_crs::{Geoid, Georef};
use skylit_read::{CityObject, Crs, Header, LateAppearance, Material, ModelSink, Texture};

fn data(rel: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")).join(rel)
}

fn example(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples")).join(name)
}

/// Keeps the CRS and every `stride`-th vertex of the file.
#[derive(Default)]
struct Points {
    crs: Option<Crs>,
    points: Vec<DVec3>,
    seen: usize,
    stride: usize,
}

impl ModelSink for Points {
    fn header(&mut self, header: &Header) {
        self.crs = Some(header.crs.clone());
    }
    fn material(&mut self, _: Material) -> u32 {
        0
    }
    fn texture(&mut self, _: Texture) -> u32 {
        0
    }
    fn object(&mut self, object: CityObject) {
        for s in &object.surfaces {
            for p in &s.polygons {
                for v in &p.exterior.points {
                    if self.seen.is_multiple_of(self.stride) && self.points.len() < 200 {
                        self.points.push(*v);
                    }
                    self.seen += 1;
                }
            }
        }
    }
    fn late_appearance(&mut self, _: LateAppearance) {}
}

fn read_points(path: &Path, stride: usize) -> (Crs, Vec<DVec3>) {
    assert!(path.exists(), "missing {}", path.display());
    let mut sink = Points {
        stride,
        ..Points::default()
    };
    skylit_read::read_path(path, &Default::default(), &mut sink).unwrap();
    (sink.crs.unwrap(), sink.points)
}

/// PROJ's ECEF of `points` (source axis order), through `cs2cs`.
fn cs2cs(source: &str, points: &[DVec3]) -> Vec<DVec3> {
    let mut child = Command::new("cs2cs")
        .args(["-f", "%.6f", source, "EPSG:4978"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cs2cs (Debian package proj-bin, installed by scripts/test) cannot run: {e}")
        });
    {
        let mut stdin = child.stdin.take().unwrap();
        for p in points {
            writeln!(stdin, "{:.9} {:.9} {:.6}", p.x, p.y, p.z).unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "cs2cs {source}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse().unwrap_or_else(|_| panic!("cs2cs line '{l}'")))
                .collect();
            DVec3::new(v[0], v[1], v[2])
        })
        .collect()
}

/// The largest distance between skylit's and PROJ's ECEF for the points.
fn worst_m(georef: &Georef, proj_source: &str, swap: bool, points: &[DVec3]) -> f64 {
    let swapped: Vec<DVec3> = points
        .iter()
        .map(|p| if swap { DVec3::new(p.y, p.x, p.z) } else { *p })
        .collect();
    let reference = cs2cs(proj_source, &swapped);
    assert_eq!(reference.len(), points.len());
    points
        .iter()
        .zip(&reference)
        .map(|(p, r)| (georef.ecef(*p).unwrap() - *r).length())
        .fold(0.0, f64::max)
}

/// The CRS as the reference takes it: the horizontal part of a compound
/// code (PROJ keeps the heights of a 2D CRS as they are, as skylit does
/// without a geoid; for a compound code without its vertical grid PROJ 9
/// falls back to a "ballpark" horizontal shift, about 100 m off for
/// EPSG:7415, which is no reference).
fn proj_name(crs: &Crs) -> String {
    let code = match crs.epsg.unwrap() {
        7415 => 28992,
        6697 => 6668,
        c => c,
    };
    format!("EPSG:{code}")
}

/// EPSG CRS whose first axis is northing: files write easting first all
/// the same (as skylit reads them), so the reference gets (y, x).
fn northing_first(crs: &Crs) -> bool {
    matches!(crs.epsg, Some(31466..=31469))
}

fn check(path: &Path, stride: usize, tolerance_m: f64) -> f64 {
    let (crs, points) = read_points(path, stride);
    assert!(
        points.len() >= 10,
        "{}: {} points",
        path.display(),
        points.len()
    );
    let georef = Georef::new(&crs, None).unwrap();
    let worst = worst_m(&georef, &proj_name(&crs), northing_first(&crs), &points);
    eprintln!(
        "{}: EPSG:{} {} points, worst {:.4} m",
        path.display(),
        crs.epsg.unwrap(),
        points.len(),
        worst
    );
    assert!(
        worst <= tolerance_m,
        "{}: skylit and PROJ differ by {worst:.3} m",
        path.display()
    );
    worst
}

#[test]
fn example_city_lands_where_proj_puts_it() {
    check(&example("district.gml"), 7, 0.05);
}

#[test]
fn utm_32_nrw_tin_lands_where_proj_puts_it() {
    check(
        &data("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml"),
        37,
        0.05,
    );
}

#[test]
fn plateau_geographic_lands_where_proj_puts_it() {
    check(
        &data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml"),
        31,
        0.05,
    );
    check(
        &data("plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml"),
        97,
        0.05,
    );
}

#[test]
fn lyon_conic_lands_where_proj_puts_it() {
    check(
        &data("ogc_citygml30_buildings/Opera-Lyon_CityGML3.0_LOD2_with_xAL3_FullyStructured.gml"),
        3,
        0.05,
    );
}

#[test]
fn helmert_datums_land_where_proj_puts_them() {
    // datums reached through a 7-parameter shift (PROJ without grids
    // takes the same kind of shift): Swiss CH1903+, British OSGB36,
    // Dutch Amersfoort
    check(
        &data("cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json"),
        101,
        0.05,
    );
    check(&data("london_lod2_citygml20/London_LOD2.gml"), 503, 0.05);
    check(&data("cityjson_v2.0_delft_3dfier/delft.json"), 211, 0.05);
    check(
        &data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"),
        13,
        0.05,
    );
}

#[test]
fn gauss_krueger_dhdn_lands_where_proj_puts_it() {
    check(
        &data("ogc_citygml30_buildings/Building_CityGML3.0_LOD2_with_several_attributes.gml"),
        3,
        0.05,
    );
}

#[test]
fn the_geoid_lifts_heights_as_proj_does() {
    // EGM96 heights (EPSG:5773) over UTM 33N: PROJ applies the same grid
    let grid = Path::new("/usr/share/proj/egm96_15.gtx");
    assert!(
        grid.exists(),
        "{} (Debian package proj-data, installed by scripts/test) is missing",
        grid.display()
    );
    let (crs, points) = read_points(&example("district.gml"), 7);
    let georef = Georef::new(&crs, Some(Geoid::from_gtx(grid).unwrap())).unwrap();
    let worst = worst_m(&georef, "EPSG:25833+5773", false, &points);
    eprintln!("district with EGM96: worst {worst:.4} m");
    assert!(worst <= 0.05, "{worst}");
    // and the undulation is Berlin's, about 40 m
    let lift = georef.geodetic(points[0]).unwrap().h_m - points[0].z;
    assert!((35.0..45.0).contains(&lift), "{lift}");
}
