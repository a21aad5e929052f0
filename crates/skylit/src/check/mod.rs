//! `skylit check`: buildings against the terrain — floating, sunk, off the
//! terrain — and the cheap extras (buildings that overlap, duplicates,
//! objects far outside their file's envelope), with a report people can
//! act on and the light as evidence.
//!
//! The ground-contact rule (docs/adr/0011-ground-contact.md): a building's
//! or part's gap is its base minus the lowest terrain height under its
//! footprint, the gap a viewer sees on the downhill side. Above
//! `tolerance_m` it floats, below minus the tolerance it is sunk; a
//! well-placed building on a slope (base at the lowest terrain point, the
//! usual LoD2 rule) has gap 0. Parts are checked on their own; a Building
//! made only of parts is checked through them. Where the inputs hold
//! terrain but none under a footprint, that footprint is `no-terrain`;
//! where the inputs hold no terrain at all, ground contact is not checked.
//!
//! Steps of [`check`], each its own module:
//! - [`load`]: the scene, plus object lines and file headers;
//! - [`terrain`]: every Terrain triangle in a grid ([`grid`]), the lowest
//!   point under a footprint ([`plane`]: exact convex clipping);
//! - [`footprint`]: base, top and footprint triangles of each building;
//! - [`overlap`]: overlapping footprints and duplicates;
//! - [`envelope`]: objects far outside their file's envelope;
//! - [`light`]: the sky light at the foot of flagged buildings and of
//!   well-placed neighbours, from the AO engine;
//! - [`report`]: the JSON report and the human summary;
//! - [`geojson`]: the flagged footprints for GIS;
//! - [`highlight`]: the report's findings as colours for `skylit render`.
//!
//! Everything is linear in the triangles: grids, never all pairs.

pub mod envelope;
pub mod footprint;
pub mod geojson;
pub mod grid;
pub mod highlight;
pub mod light;
pub mod load;
pub mod overlap;
pub mod plane;
pub mod report;
pub mod terrain;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use skylit_read::{Format, ReadOptions};
use skylit_scene::Scene;

use crate::progress::Progress;
use crate::Error;
use footprint::Footprint;
use geojson::Shape;
use grid::{Box2, Grid};
use report::{ao4, mm, Counts, Input, LightEvidence, OtherObject, ReportOptions, TerrainFacts};
pub use report::{Finding, FindingKind, Report};
use terrain::{Ground, Layer, Lowest, TERRAIN_REACH_M};

/// Default tolerance of the gap, metres (`--tolerance`).
pub const DEFAULT_TOLERANCE_M: f64 = 0.2;
/// Default rays per probe point of the light evidence.
pub const DEFAULT_LIGHT_RAYS: u32 = 64;
/// Well-placed neighbours whose feet a flagged building is compared with.
pub const NEIGHBOURS: usize = 5;
/// ... looked for within this distance of its centre, metres.
pub const NEIGHBOUR_RADIUS_M: f64 = 250.0;
/// The light evidence is computed for at most this many floating or sunk
/// buildings, the largest gaps first: it is the costly part (32 probe
/// points × 64 rays per building and neighbour), and past a few hundred a
/// city's problem is its terrain or its heights as a whole, not one
/// building.
pub const LIGHT_MAX_FINDINGS: usize = 500;

/// Everything a check needs, typed.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// Model files that form one scene (buildings and terrain).
    pub models: Vec<PathBuf>,
    /// What to read.
    pub read: ReadOptions,
    /// Gaps within ± this are well placed, metres (≥ 0).
    pub tolerance_m: f64,
    /// Rays per probe point for the light evidence; `None`: no evidence.
    pub light_rays: Option<u32>,
    /// Kinds that [`CheckResult::failed`] fails on.
    pub fail_on: Vec<FindingKind>,
    /// Write the JSON report here (`.json`).
    pub report: Option<PathBuf>,
    /// Write the findings as GeoJSON here (`.geojson` or `.json`).
    pub geojson: Option<PathBuf>,
    /// The GeoJSON in WGS 84 longitude, latitude (RFC 7946) instead of the
    /// input CRS; needs an input CRS with an EPSG code ([`skylit_crs`]).
    pub wgs84: bool,
}

impl CheckOptions {
    /// A check of `models` with the defaults.
    pub fn new(models: Vec<PathBuf>) -> CheckOptions {
        CheckOptions {
            models,
            read: ReadOptions::default(),
            tolerance_m: DEFAULT_TOLERANCE_M,
            light_rays: Some(DEFAULT_LIGHT_RAYS),
            fail_on: Vec::new(),
            report: None,
            geojson: None,
            wgs84: false,
        }
    }
}

/// A check's outcome: the report, the shapes of its findings, times.
#[derive(Debug, Clone)]
pub struct CheckResult {
    /// The report (the `--json` document).
    pub report: Report,
    /// Each finding's footprint in the input CRS (parallel to
    /// `report.findings`).
    pub shapes: Vec<Shape>,
    /// The input CRS (the first file's).
    pub crs: skylit_read::Crs,
    /// Seconds per step: read, check, light, total.
    pub seconds: Vec<(&'static str, f64)>,
    /// Rays traced for the light evidence.
    pub rays: u64,
    /// Diagnostics of reading, one line per kind.
    pub warnings: Vec<String>,
    /// Files written.
    pub outputs: Vec<String>,
}

impl CheckResult {
    /// The JSON report as `--json` prints it (pretty, a final newline).
    pub fn json(&self) -> String {
        json_text(&self.report)
    }

    /// True when a finding is of a kind in `fail_on`.
    pub fn failed(&self) -> bool {
        let fail_on = &self.report.options.fail_on;
        self.report
            .findings
            .iter()
            .any(|f| fail_on.contains(&f.kind))
    }

    /// The findings as GeoJSON (see [`geojson`]), in the input CRS.
    pub fn geojson(&self) -> geojson::FeatureCollection {
        let decimals = if self.crs.is_geographic() { 8 } else { 3 };
        geojson::collection(&self.report.findings, &self.shapes, self.crs.epsg, decimals)
    }

    /// The findings as GeoJSON in WGS 84 longitude, latitude, as RFC 7946
    /// wants it (no `crs` member), through [`skylit_crs`].
    pub fn geojson_wgs84(&self) -> Result<geojson::FeatureCollection, Error> {
        let georef = georef(&self.crs)?;
        let geographic = self.crs.is_geographic();
        let convert = |p: DVec2| -> Result<DVec2, Error> {
            // shapes are easting first; the source axis order for geographic
            // CRS is latitude first
            let source = if geographic {
                DVec3::new(p.y, p.x, 0.0)
            } else {
                p.extend(0.0)
            };
            let g = georef.geodetic(source).map_err(|e| wgs84_error(&e))?;
            Ok(DVec2::new(g.lon_deg, g.lat_deg))
        };
        let shapes = self
            .shapes
            .iter()
            .map(|s| {
                Ok(match s {
                    Shape::Point(p) => Shape::Point(convert(*p)?),
                    Shape::Polygons(polys) => Shape::Polygons(
                        polys
                            .iter()
                            .map(|rings| {
                                rings
                                    .iter()
                                    .map(|r| r.iter().map(|&p| convert(p)).collect())
                                    .collect()
                            })
                            .collect::<Result<_, Error>>()?,
                    ),
                })
            })
            .collect::<Result<Vec<Shape>, Error>>()?;
        Ok(geojson::collection(&self.report.findings, &shapes, None, 8))
    }

    /// The human summary.
    pub fn summary(&self) -> String {
        report::render_summary(&self.report, &self.seconds)
    }
}

/// The ground contact of one footprint.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Contact {
    /// Base minus the lowest ground under the footprint, and which ground.
    Gap {
        gap_m: f64,
        lowest: Lowest,
        layer: Layer,
    },
    /// No terrain under the footprint.
    NoTerrain,
    /// The inputs have no terrain.
    NotChecked,
}

/// Runs the check.
pub fn check(options: &CheckOptions, progress: &dyn Progress) -> Result<CheckResult, Error> {
    let total = Instant::now();
    if !(options.tolerance_m.is_finite() && options.tolerance_m >= 0.0) {
        return Err(Error::InvalidOption {
            option: "--tolerance",
            reason: format!(
                "must be a number of metres ≥ 0, got {}",
                options.tolerance_m
            ),
        });
    }
    if options.light_rays == Some(0) {
        return Err(Error::InvalidOption {
            option: "--light-rays",
            reason: "must be at least 1".into(),
        });
    }

    // the outputs checked before the work: none of them an input
    let mut outputs = skylit_export::OutputSet::new();
    outputs.protect(&options.models)?;
    if let Some(path) = &options.report {
        outputs.check(path)?;
        skylit_export::check_extension(path, &["json"], "a JSON report")?;
    }
    if let Some(path) = &options.geojson {
        outputs.check(path)?;
        skylit_export::check_extension(path, &["geojson", "json"], "GeoJSON")?;
    }

    // read
    progress.stage("reading", 0);
    let t = Instant::now();
    let loaded = load::load(&options.models, &options.read)?;
    let read_s = t.elapsed().as_secs_f64();
    let scene = &loaded.scene;
    if options.wgs84 {
        // fail before the work when the CRS cannot be placed
        georef(&scene.frame.crs)?;
    }

    // ground contact, overlaps, far objects
    progress.stage("checking", 0);
    let t = Instant::now();
    let ground = Ground::of(scene);
    let terrain = &ground.terrain;
    let buildings = footprint::buildings(scene);
    let fps = &buildings.footprints;
    let contacts: Vec<Contact> = fps
        .par_iter()
        .map(|f| {
            if terrain.is_empty() {
                return Contact::NotChecked;
            }
            match ground.lowest_under(&f.triangles) {
                Some((lowest, layer)) => Contact::Gap {
                    gap_m: f.base_m - lowest.z_m,
                    lowest,
                    layer,
                },
                None => Contact::NoTerrain,
            }
        })
        .collect();
    let overlaps = overlap::overlaps(scene, fps, options.tolerance_m);
    let boxes = envelope::object_boxes(scene);
    let far = envelope::far_outside(scene, &loaded.files, &boxes);
    let check_s = t.elapsed().as_secs_f64();

    // the light at the feet of flagged buildings and their neighbours
    let t = Instant::now();
    let kind_of = |c: &Contact| match *c {
        Contact::Gap { gap_m, .. } if gap_m > options.tolerance_m => Some(FindingKind::Floating),
        Contact::Gap { gap_m, .. } if gap_m < -options.tolerance_m => Some(FindingKind::Sunk),
        Contact::NoTerrain => Some(FindingKind::NoTerrain),
        _ => None,
    };
    let mut flagged: Vec<usize> = (0..fps.len())
        .filter(|&i| {
            matches!(
                kind_of(&contacts[i]),
                Some(FindingKind::Floating | FindingKind::Sunk)
            )
        })
        .collect();
    // the largest gaps first, at most LIGHT_MAX_FINDINGS of them
    let gap_of = |i: usize| match contacts[i] {
        Contact::Gap { gap_m, .. } => gap_m.abs(),
        _ => 0.0,
    };
    flagged.sort_by(|&a, &b| gap_of(b).total_cmp(&gap_of(a)).then(a.cmp(&b)));
    flagged.truncate(LIGHT_MAX_FINDINGS);
    let well_placed: Vec<usize> = (0..fps.len())
        .filter(|&i| matches!(contacts[i], Contact::Gap { .. }) && kind_of(&contacts[i]).is_none())
        .collect();
    let mut evidence: BTreeMap<usize, LightEvidence> = BTreeMap::new();
    let mut rays = 0;
    if let Some(light_rays) = options.light_rays.filter(|_| !flagged.is_empty()) {
        progress.stage("light", 0);
        let neighbours = nearest_well_placed(scene, fps, &flagged, &well_placed);
        // a floating building where its gap shows; the others all round
        let mut probed: Vec<(usize, Option<f64>)> = flagged
            .iter()
            .map(|&i| {
                let below = (kind_of(&contacts[i]) == Some(FindingKind::Floating))
                    .then(|| fps[i].base_m - options.tolerance_m);
                (i, below)
            })
            .chain(neighbours.iter().flatten().map(|&n| (n, None)))
            .collect();
        probed.sort_by_key(|p| p.0);
        probed.dedup_by_key(|p| p.0);
        let (feet, traced) = light::feet(scene, fps, &probed, &ground, light_rays)?;
        rays = traced;
        let foot_of = |i: usize| {
            let k = probed.binary_search_by_key(&i, |p| p.0).ok()?;
            Some(feet[k]).filter(|f| f.points > 0)
        };
        for (k, &i) in flagged.iter().enumerate() {
            let near: Vec<f64> = neighbours[k]
                .iter()
                .filter_map(|&n| foot_of(n))
                .map(|f| f.ao)
                .collect();
            let own = foot_of(i);
            evidence.insert(
                i,
                LightEvidence {
                    foot: own.map(|f| ao4(f.ao)),
                    foot_points: own.map_or(0, |f| f.points),
                    neighbours: (!near.is_empty())
                        .then(|| ao4(near.iter().sum::<f64>() / near.len() as f64)),
                    neighbour_count: near.len(),
                },
            );
        }
    }
    let light_s = t.elapsed().as_secs_f64();
    progress.done();

    // the findings
    let ctx = Context {
        scene,
        lines: &loaded.lines,
        formats: loaded
            .files
            .iter()
            .map(|f| f.header.as_ref().map(|h| h.format))
            .collect(),
    };
    let mut counts = Counts {
        objects: scene.objects.len(),
        buildings: buildings.objects,
        checked: fps.len(),
        without_geometry: buildings.without_geometry,
        without_footprint: buildings.without_footprint,
        ..Counts::default()
    };
    let mut findings: Vec<(Finding, Shape, f64)> = Vec::new();
    for (i, f) in fps.iter().enumerate() {
        let Some(kind) = kind_of(&contacts[i]) else {
            if matches!(contacts[i], Contact::Gap { .. }) {
                counts.well_placed += 1;
            }
            continue;
        };
        let mut finding = ctx.building_finding(f, kind);
        if let Contact::Gap {
            gap_m,
            lowest,
            layer,
        } = contacts[i]
        {
            finding.gap_m = Some(mm(gap_m));
            let low = ctx.source(lowest.at.extend(lowest.z_m));
            finding.terrain_z = Some(mm(low.z));
            finding.low_point = Some(ctx.round_source(low));
            finding.ground = Some(match layer {
                Layer::Terrain => report::GroundLayer::Terrain,
                Layer::RoadsAndWater => report::GroundLayer::RoadsAndWater,
            });
        }
        finding.light = evidence.remove(&i);
        let severity = finding.gap_m.map_or(f.area_m2, f64::abs);
        findings.push((finding, ctx.shape(f), severity));
    }
    for o in &overlaps {
        let kind = if o.duplicate {
            FindingKind::Duplicate
        } else {
            FindingKind::Intersecting
        };
        let (first, second) = (&fps[o.first], &fps[o.second]);
        let mut finding = ctx.building_finding(second, kind);
        finding.other = Some(ctx.other(first.object as usize));
        finding.overlap_m2 = Some(mm(o.area_m2));
        findings.push((finding, ctx.shape(second), o.area_m2));
    }
    for &(o, distance_m) in &far {
        let (lo, hi) = boxes[o].unwrap_or_default();
        let centre = (lo + hi) * 0.5;
        let mut finding = ctx.finding(o, FindingKind::FarOutside, centre);
        finding.distance_m = Some(mm(distance_m));
        findings.push((finding, Shape::Point(ctx.source_xy(centre)), distance_m));
    }

    // in report order: kind, then severity, then where
    findings.sort_by(|a, b| {
        a.0.kind
            .cmp(&b.0.kind)
            .then(b.2.total_cmp(&a.2))
            .then_with(|| a.0.file.cmp(&b.0.file))
            .then(a.0.line.cmp(&b.0.line))
            .then_with(|| a.0.id.cmp(&b.0.id))
    });
    for (f, _, _) in &findings {
        counts.add(f.kind);
    }
    let (findings, shapes): (Vec<Finding>, Vec<Shape>) =
        findings.into_iter().map(|(f, s, _)| (f, s)).unzip();

    let report = Report {
        skylit_check_report: report::REPORT_VERSION,
        crs: scene.frame.crs.name.clone(),
        inputs: loaded
            .files
            .iter()
            .enumerate()
            .map(|(i, f)| Input {
                file: f.path.display().to_string(),
                format: f
                    .header
                    .as_ref()
                    .map_or("", |h| h.format.name())
                    .to_string(),
                crs: f
                    .header
                    .as_ref()
                    .map_or(String::new(), |h| h.crs.name.clone()),
                objects: scene
                    .objects
                    .iter()
                    .filter(|o| o.input as usize == i)
                    .count(),
            })
            .collect(),
        options: ReportOptions {
            tolerance_m: options.tolerance_m,
            terrain_reach_m: TERRAIN_REACH_M,
            light_rays: options.light_rays,
            fail_on: options.fail_on.clone(),
        },
        terrain: TerrainFacts {
            objects: terrain.objects,
            triangles: terrain.triangles(),
            roads_and_water_triangles: ground.roads_and_water.triangles(),
            contact_checked: !terrain.is_empty(),
        },
        counts,
        findings,
    };
    let mut result = CheckResult {
        report,
        shapes,
        crs: scene.frame.crs.clone(),
        seconds: vec![
            ("read", read_s),
            ("check", check_s),
            ("light", light_s),
            ("total", total.elapsed().as_secs_f64()),
        ],
        rays,
        warnings: crate::diagnostic_lines(&scene.diagnostics),
        outputs: Vec::new(),
    };

    // the files, together or not at all
    if let Some(path) = &options.report {
        outputs.write(path, result.json().as_bytes())?;
    }
    if let Some(path) = &options.geojson {
        let collection = if options.wgs84 {
            result.geojson_wgs84()?
        } else {
            result.geojson()
        };
        outputs.write(path, json_text(&collection).as_bytes())?;
    }
    let written = outputs.commit()?;
    result.outputs = written
        .files
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    Ok(result)
}

/// The input CRS on the globe, for `--wgs84`.
fn georef(crs: &skylit_read::Crs) -> Result<skylit_crs::Georef, Error> {
    skylit_crs::Georef::new(crs, None).map_err(|e| wgs84_error(&e))
}

/// A CRS error as the check's option error (the CRS library's own hints
/// name flags of other commands).
fn wgs84_error(e: &skylit_crs::CrsError) -> Error {
    let reason = match e {
        skylit_crs::CrsError::NoEpsg { name } => format!(
            "the input CRS '{name}' names no EPSG code, so it cannot be placed on the globe; leave out --wgs84 to write the GeoJSON in the input CRS"
        ),
        other => other.to_string(),
    };
    Error::InvalidOption {
        option: "--wgs84",
        reason,
    }
}

/// Pretty JSON with a final newline; serialising these plain structs
/// cannot fail (string keys, finite numbers or null).
fn json_text(value: &impl serde::Serialize) -> String {
    let mut text = serde_json::to_string_pretty(value).unwrap_or_default();
    text.push('\n');
    text
}

/// For each flagged footprint, up to [`NEIGHBOURS`] nearest well-placed
/// ones within [`NEIGHBOUR_RADIUS_M`] (not parts of the same building).
fn nearest_well_placed(
    scene: &Scene,
    fps: &[Footprint],
    flagged: &[usize],
    well_placed: &[usize],
) -> Vec<Vec<usize>> {
    let boxes: Vec<Box2> = well_placed
        .iter()
        .map(|&i| Box2::around([fps[i].centre]))
        .collect();
    let grid = Grid::build(&boxes);
    let mut candidates = Vec::new();
    flagged
        .iter()
        .map(|&i| {
            let c = fps[i].centre;
            grid.query(
                &Box2::around([c]).grown(NEIGHBOUR_RADIUS_M),
                &mut candidates,
            );
            let mut near: Vec<(f64, usize)> = candidates
                .iter()
                .map(|&k| well_placed[k as usize])
                .filter(|&n| !overlap::same_building(scene, fps[i].object, fps[n].object))
                .map(|n| ((fps[n].centre - c).length(), n))
                .filter(|(d, _)| *d <= NEIGHBOUR_RADIUS_M)
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            near.into_iter().take(NEIGHBOURS).map(|(_, n)| n).collect()
        })
        .collect()
}

/// What turning scene objects into findings needs.
struct Context<'a> {
    scene: &'a Scene,
    lines: &'a [u32],
    formats: Vec<Option<Format>>,
}

impl Context<'_> {
    /// Local metres → the input CRS.
    fn source(&self, p_local: DVec3) -> DVec3 {
        self.scene.frame.to_source(p_local)
    }

    fn source_z(&self, p_local: DVec3) -> f64 {
        self.source(p_local).z
    }

    /// Local → source, easting first (longitude first for geographic).
    fn source_xy(&self, p_local: DVec3) -> DVec2 {
        let s = self.source(p_local);
        if self.scene.frame.crs.is_geographic() {
            DVec2::new(s.y, s.x)
        } else {
            s.truncate()
        }
    }

    /// Rounds a source coordinate: mm for metric units, 1e-8 degree.
    fn round_source(&self, p: DVec3) -> [f64; 3] {
        if self.scene.frame.crs.is_geographic() {
            let d = |v: f64| (v * 1e8).round() / 1e8;
            [d(p.x), d(p.y), mm(p.z)]
        } else {
            [mm(p.x), mm(p.y), mm(p.z)]
        }
    }

    fn file(&self, object: usize) -> String {
        let input = self.scene.objects[object].input as usize;
        self.scene
            .inputs
            .get(input)
            .map(|p| p.display().to_string())
            .unwrap_or_default()
    }

    /// The object's line, where the format has useful ones (CityGML).
    fn line(&self, object: usize) -> Option<u32> {
        let input = self.scene.objects[object].input as usize;
        let useful = self.formats.get(input).copied().flatten() != Some(Format::CityJson);
        self.lines.get(object).copied().filter(|&l| useful && l > 0)
    }

    /// A finding about any object, located at `at_local`.
    fn finding(&self, object: usize, kind: FindingKind, at_local: DVec3) -> Finding {
        let o = &self.scene.objects[object];
        Finding {
            id: o.id.clone(),
            object_type: o.kind.clone(),
            kind,
            gap_m: None,
            footprint_area_m2: None,
            location: self.round_source(self.source(at_local)),
            file: self.file(object),
            line: self.line(object),
            parent: o.parent.map(|p| self.scene.objects[p as usize].id.clone()),
            base_z: None,
            terrain_z: None,
            low_point: None,
            ground: None,
            footprint_from: None,
            other: None,
            overlap_m2: None,
            distance_m: None,
            light: None,
        }
    }

    /// A finding about a building, at its footprint's centre and base.
    fn building_finding(&self, f: &Footprint, kind: FindingKind) -> Finding {
        let at = f.centre.extend(f.base_m);
        Finding {
            footprint_area_m2: Some(mm(f.area_m2)),
            base_z: Some(mm(self.source_z(at))),
            footprint_from: Some(f.source),
            ..self.finding(f.object as usize, kind, at)
        }
    }

    fn other(&self, object: usize) -> OtherObject {
        OtherObject {
            id: self.scene.objects[object].id.clone(),
            file: self.file(object),
            line: self.line(object),
        }
    }

    /// The footprint's outline in the input CRS, easting first.
    fn shape(&self, f: &Footprint) -> Shape {
        let rings = footprint::outline(&f.triangles);
        let polys = geojson::polygons(rings);
        Shape::Polygons(
            polys
                .into_iter()
                .map(|rings| {
                    rings
                        .into_iter()
                        .map(|r| {
                            r.into_iter()
                                .map(|p| self.source_xy(p.extend(f.base_m)))
                                .collect()
                        })
                        .collect()
                })
                .collect(),
        )
    }
}
