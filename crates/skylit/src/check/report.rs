//! The check's report: the JSON document of `skylit check --json` (schema
//! `docs/schemas/check-report.schema.json`, version [`REPORT_VERSION`]) as
//! plain serde structs, and its human summary.
//!
//! Every key is always written (`null` where it does not apply), numbers
//! are rounded (metres to the millimetre, source coordinates to 1e-3 of
//! their unit or 1e-8 degree), findings come in a fixed order: the same
//! inputs give the same bytes.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use super::footprint::FootprintSource;

/// The report format's version, written as `"skylit_check_report"`.
pub const REPORT_VERSION: u32 = 1;

/// What is wrong with a building (or other object).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FindingKind {
    /// Its base lies more than the tolerance above the lowest terrain
    /// under its footprint.
    Floating,
    /// Its base lies more than the tolerance below the lowest terrain
    /// under its footprint.
    Sunk,
    /// The inputs have terrain, but none lies under its footprint (nor
    /// roads or water).
    NoTerrain,
    /// Its footprint and heights overlap another building's.
    Intersecting,
    /// Another building has the same footprint and height.
    Duplicate,
    /// It lies far outside its file's envelope.
    FarOutside,
}

impl FindingKind {
    /// Every kind, in report order.
    pub const ALL: [FindingKind; 6] = [
        FindingKind::Floating,
        FindingKind::Sunk,
        FindingKind::NoTerrain,
        FindingKind::Intersecting,
        FindingKind::Duplicate,
        FindingKind::FarOutside,
    ];

    /// The name in the report and on the command line (`no-terrain`).
    pub fn name(self) -> &'static str {
        match self {
            FindingKind::Floating => "floating",
            FindingKind::Sunk => "sunk",
            FindingKind::NoTerrain => "no-terrain",
            FindingKind::Intersecting => "intersecting",
            FindingKind::Duplicate => "duplicate",
            FindingKind::FarOutside => "far-outside",
        }
    }

    /// The kind of a name; `None` for anything else.
    pub fn parse(name: &str) -> Option<FindingKind> {
        FindingKind::ALL
            .into_iter()
            .find(|k| k.name() == name.trim())
    }
}

impl std::fmt::Display for FindingKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// [`REPORT_VERSION`].
    pub skylit_check_report: u32,
    /// The reference system of the inputs, as the first file names it.
    pub crs: String,
    /// The input files.
    pub inputs: Vec<Input>,
    /// The options the check ran with.
    pub options: ReportOptions,
    /// The terrain found in the inputs.
    pub terrain: TerrainFacts,
    /// Counts.
    pub counts: Counts,
    /// What was found, in report order (kind, then severity).
    pub findings: Vec<Finding>,
}

/// One input file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// The path as given.
    pub file: String,
    /// CityGML, CityJSON or CityJSONSeq.
    pub format: String,
    /// Its reference system as written.
    pub crs: String,
    /// City objects read from it.
    pub objects: usize,
}

/// The options used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportOptions {
    /// Gaps within ± this are well placed, metres.
    pub tolerance_m: f64,
    /// Terrain within this of a footprint counts as under it, metres.
    pub terrain_reach_m: f64,
    /// Rays per probe point of the light evidence; `null`: not computed.
    pub light_rays: Option<u32>,
    /// Kinds that make `skylit check` exit with status 3.
    pub fail_on: Vec<FindingKind>,
}

/// The terrain of the inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TerrainFacts {
    /// Objects with terrain surfaces.
    pub objects: usize,
    /// Terrain triangles.
    pub triangles: usize,
    /// Triangles of roads and water on the ground, which stand in where
    /// no terrain lies under a footprint.
    pub roads_and_water_triangles: usize,
    /// False when the inputs hold no terrain: then ground contact is not
    /// checked and nothing is `no-terrain`.
    pub contact_checked: bool,
}

/// How many of what.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Counts {
    /// City objects in the inputs.
    pub objects: usize,
    /// Buildings and building parts.
    pub buildings: usize,
    /// Of them with a footprint, checked.
    pub checked: usize,
    /// Of them without geometry of their own (a Building made only of its
    /// parts, which are checked).
    pub without_geometry: usize,
    /// Of them with geometry but no footprint (only vertical polygons).
    pub without_footprint: usize,
    /// Checked ones whose gap lies within the tolerance.
    pub well_placed: usize,
    /// Findings per kind.
    pub floating: usize,
    /// See [`FindingKind::Sunk`].
    pub sunk: usize,
    /// See [`FindingKind::NoTerrain`].
    pub no_terrain: usize,
    /// Pairs of buildings that overlap.
    pub intersecting: usize,
    /// Pairs of duplicates.
    pub duplicate: usize,
    /// See [`FindingKind::FarOutside`].
    pub far_outside: usize,
}

impl Counts {
    /// The count of one kind.
    pub fn of(&self, kind: FindingKind) -> usize {
        match kind {
            FindingKind::Floating => self.floating,
            FindingKind::Sunk => self.sunk,
            FindingKind::NoTerrain => self.no_terrain,
            FindingKind::Intersecting => self.intersecting,
            FindingKind::Duplicate => self.duplicate,
            FindingKind::FarOutside => self.far_outside,
        }
    }

    pub(crate) fn add(&mut self, kind: FindingKind) {
        *match kind {
            FindingKind::Floating => &mut self.floating,
            FindingKind::Sunk => &mut self.sunk,
            FindingKind::NoTerrain => &mut self.no_terrain,
            FindingKind::Intersecting => &mut self.intersecting,
            FindingKind::Duplicate => &mut self.duplicate,
            FindingKind::FarOutside => &mut self.far_outside,
        } += 1;
    }
}

/// One thing found about one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// The object's id (gml:id or CityJSON key).
    pub id: String,
    /// Its type ("Building", "BuildingPart", …).
    #[serde(rename = "type")]
    pub object_type: String,
    /// What was found.
    pub kind: FindingKind,
    /// Base minus the lowest terrain under the footprint, metres
    /// (floating, sunk; `null` otherwise).
    pub gap_m: Option<f64>,
    /// Footprint area, m² (`null` for objects that are not buildings).
    pub footprint_area_m2: Option<f64>,
    /// The footprint's centre at the base height (or the object's box
    /// centre), in the input CRS and its axis order.
    pub location: [f64; 3],
    /// The input file.
    pub file: String,
    /// The line where the object starts (`null` where the format has no
    /// useful line: CityJSON documents).
    pub line: Option<u32>,
    /// The id of the enclosing object, for building parts.
    pub parent: Option<String>,
    /// Height of the base in the input CRS (floating, sunk).
    pub base_z: Option<f64>,
    /// Height of the lowest terrain under the footprint in the input CRS
    /// (floating, sunk).
    pub terrain_z: Option<f64>,
    /// Where that lowest terrain point is, in the input CRS: where the
    /// gap is widest.
    pub low_point: Option<[f64; 3]>,
    /// Which ground the terrain height came from (floating, sunk).
    pub ground: Option<GroundLayer>,
    /// What the footprint was made of.
    pub footprint_from: Option<FootprintSource>,
    /// The other building (intersecting, duplicate).
    pub other: Option<OtherObject>,
    /// Overlap of the two footprints, m² (intersecting, duplicate).
    pub overlap_m2: Option<f64>,
    /// Distance outside the file's envelope, metres (far-outside).
    pub distance_m: Option<f64>,
    /// Sky light at the foot against well-placed neighbours (floating,
    /// sunk; `null` when not computed).
    pub light: Option<LightEvidence>,
}

/// The ground a gap was measured against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GroundLayer {
    /// Terrain surfaces (TINRelief, CityJSON LandUse).
    Terrain,
    /// Roads and water on the ground, where no terrain lies under the
    /// footprint.
    RoadsAndWater,
}

/// The other building of a pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OtherObject {
    /// Its id.
    pub id: String,
    /// Its file.
    pub file: String,
    /// Its line (`null` for CityJSON documents).
    pub line: Option<u32>,
}

/// The light at a flagged building's foot and at its neighbours'.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LightEvidence {
    /// Mean sky light (uniform sky: sky view factor) of the terrain
    /// within 1 m of the footprint; `null` when no probe point fits.
    pub foot: Option<f64>,
    /// Probe points at its foot.
    pub foot_points: usize,
    /// The same mean over the nearest well-placed buildings; `null` when
    /// none is near.
    pub neighbours: Option<f64>,
    /// How many neighbours.
    pub neighbour_count: usize,
}

/// Rounds metres (and other source units) to the millimetre.
pub(crate) fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// Rounds a light value to 1e-4.
pub(crate) fn ao4(v: f64) -> f64 {
    (v * 10_000.0).round() / 10_000.0
}

/// How many findings the summary lists.
pub const WORST: usize = 10;

/// The human summary: counts by kind, the worst ten gaps, a few of each
/// other kind, and `seconds` (read, check, light, total).
pub fn render_summary(r: &Report, seconds: &[(&str, f64)]) -> String {
    let mut out = String::new();
    let c = &r.counts;
    let files: Vec<&str> = r.inputs.iter().map(|i| i.file.as_str()).collect();
    let _ = writeln!(out, "skylit check  {}", files.join(", "));
    let _ = writeln!(
        out,
        "  buildings    {} buildings and parts: {} checked, {} made only of parts, {} without footprint",
        c.buildings, c.checked, c.without_geometry, c.without_footprint
    );
    if r.terrain.contact_checked {
        let _ = writeln!(
            out,
            "  terrain      {} {}, {} triangles (roads and water: {}); tolerance ±{} m",
            r.terrain.objects,
            if r.terrain.objects == 1 {
                "object"
            } else {
                "objects"
            },
            r.terrain.triangles,
            r.terrain.roads_and_water_triangles,
            r.options.tolerance_m
        );
        let _ = writeln!(out, "  well placed  {}", c.well_placed);
    } else {
        let _ = writeln!(
            out,
            "  terrain      none in the inputs: ground contact not checked (give the terrain file too)"
        );
    }
    for kind in FindingKind::ALL {
        let contact = matches!(
            kind,
            FindingKind::Floating | FindingKind::Sunk | FindingKind::NoTerrain
        );
        if contact && !r.terrain.contact_checked {
            continue;
        }
        let n = c.of(kind);
        let what = match kind {
            FindingKind::Intersecting | FindingKind::Duplicate if n == 1 => " pair",
            FindingKind::Intersecting | FindingKind::Duplicate => " pairs",
            _ => "",
        };
        let _ = writeln!(out, "  {:<12} {n}{what}", kind.name());
    }

    // the worst gaps
    let mut gaps: Vec<&Finding> = r.findings.iter().filter(|f| f.gap_m.is_some()).collect();
    gaps.sort_by(|a, b| {
        let g = |f: &Finding| f.gap_m.unwrap_or(0.0).abs();
        g(b).total_cmp(&g(a))
    });
    if !gaps.is_empty() {
        let _ = writeln!(out, "  worst gaps:");
        for f in gaps.iter().take(WORST) {
            let _ = writeln!(out, "    {}", finding_line(f));
        }
    }
    // a few of each other kind
    for kind in [
        FindingKind::NoTerrain,
        FindingKind::Intersecting,
        FindingKind::Duplicate,
        FindingKind::FarOutside,
    ] {
        let of: Vec<&Finding> = r.findings.iter().filter(|f| f.kind == kind).collect();
        if of.is_empty() {
            continue;
        }
        let _ = writeln!(out, "  {}:", kind.name());
        for f in of.iter().take(WORST / 2) {
            let _ = writeln!(out, "    {}", finding_line(f));
        }
        if of.len() > WORST / 2 {
            let _ = writeln!(out, "    … and {} more (see --json)", of.len() - WORST / 2);
        }
    }
    if !seconds.is_empty() {
        let parts: Vec<String> = seconds.iter().map(|(k, s)| format!("{k} {s:.2}")).collect();
        let _ = writeln!(out, "  time         {} s", parts.join(", "));
    }
    out
}

/// One finding in one line: kind, gap or partner, id, type, where.
pub fn finding_line(f: &Finding) -> String {
    let mut s = format!("{:<12} ", f.kind.name());
    match f.kind {
        FindingKind::Floating | FindingKind::Sunk => {
            let _ = write!(s, "gap {:+.2} m  ", f.gap_m.unwrap_or(f64::NAN));
            if f.ground == Some(GroundLayer::RoadsAndWater) {
                let _ = write!(s, "(to the road or water) ");
            }
        }
        FindingKind::Intersecting | FindingKind::Duplicate => {
            if let Some(o) = &f.other {
                let _ = write!(s, "with {} ({:.1} m²)  ", o.id, f.overlap_m2.unwrap_or(0.0));
            }
        }
        FindingKind::FarOutside => {
            let _ = write!(s, "{:.0} m outside  ", f.distance_m.unwrap_or(0.0));
        }
        FindingKind::NoTerrain => {}
    }
    let [x, y, z] = f.location;
    let _ = write!(
        s,
        "{} ({})  at {x:.3}, {y:.3}, {z:.3}  {}",
        f.id, f.object_type, f.file
    );
    if let Some(line) = f.line {
        let _ = write!(s, ":{line}");
    }
    if let Some(l) = &f.light {
        if let Some(foot) = l.foot {
            let _ = write!(s, "  sky light at foot {foot:.2}");
            if let Some(n) = l.neighbours {
                let _ = write!(s, " vs {n:.2} at {} neighbours", l.neighbour_count);
            }
        }
    }
    s
}
