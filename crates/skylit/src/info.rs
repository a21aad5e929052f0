//! `skylit info`: what a model file holds, counted while it streams past.
//!
//! The counts come from the reader's stream (objects, surfaces, polygons,
//! appearances) and from the scene builder (triangles, triangulation
//! diagnostics), so `info` reports exactly what a bake would use.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use skylit_read::{
    CityObject, Crs, CrsKind, Diagnostics, Envelope, Header, LateAppearance, Level, Material,
    ModelSink, ReadOptions, Texture, TextureStatus,
};

use crate::Error;

/// Everything `skylit info` reports about one file (or the total of several).
#[derive(Debug, Clone, Default, Serialize)]
pub struct InfoReport {
    /// The file, as given.
    pub file: String,
    /// "CityGML", "CityJSON", "CityJSONSeq".
    pub format: String,
    /// Version of the format.
    pub version: String,
    /// Reference system.
    pub crs: Option<Crs>,
    /// Bounding box of all coordinates read, in the source CRS and axis order.
    pub bbox: Option<BboxReport>,
    /// The envelope the file declares, if any.
    pub declared_envelope: Option<BboxReport>,
    /// LoDs present in the file (before the choice).
    pub lods: Vec<String>,
    /// LoDs kept (after the choice).
    pub lods_used: Vec<String>,
    /// Object counts by type, as the standards spell it.
    pub objects: BTreeMap<String, u64>,
    /// Surface counts by semantic type.
    pub surfaces: BTreeMap<String, u64>,
    /// Polygons read.
    pub polygons: u64,
    /// Polygons with at least one hole.
    pub polygons_with_holes: u64,
    /// Triangles in the scene (occluding surfaces only).
    pub triangles: u64,
    /// Appearance themes seen.
    pub themes: Vec<String>,
    /// Materials registered.
    pub materials: u64,
    /// Texture images by status.
    pub textures: TextureCounts,
    /// Polygons of the scene with a facade texture (appearances given after
    /// the objects, as PLATEAU's are, count too).
    pub textured_polygons: u64,
    /// Bytes of model text read.
    pub bytes: u64,
    /// Seconds spent reading and triangulating.
    pub seconds: f64,
    /// Diagnostics grouped by kind.
    pub diagnostics: Vec<DiagnosticGroup>,
}

/// A box as two corner lists.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BboxReport {
    /// Smallest coordinates.
    pub min: [f64; 3],
    /// Largest coordinates.
    pub max: [f64; 3],
}

impl From<Envelope> for BboxReport {
    fn from(e: Envelope) -> Self {
        BboxReport {
            min: e.min.to_array(),
            max: e.max.to_array(),
        }
    }
}

/// Texture images by status.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct TextureCounts {
    /// Images that exist.
    pub found: u64,
    /// Allowed paths with no file.
    pub missing: u64,
    /// Paths refused because they would leave the input folder.
    pub refused: u64,
}

/// One kind of diagnostic with its count and first examples.
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosticGroup {
    /// Kind name.
    pub kind: String,
    /// "info", "warning" or "error".
    pub level: Level,
    /// Occurrences.
    pub count: u64,
    /// The first few, formatted `file:line: object id: message`.
    pub examples: Vec<String>,
}

/// Counts what streams past, then hands every call on to `inner`.
struct CountingSink<'a> {
    report: InfoReport,
    bbox: Envelope,
    lods: Vec<skylit_read::Lod>,
    lods_used: Vec<skylit_read::Lod>,
    inner: &'a mut dyn ModelSink,
}

impl ModelSink for CountingSink<'_> {
    fn header(&mut self, header: &Header) {
        self.report.format = header.format.name().to_string();
        self.report.version = header.version.clone();
        self.report.crs = Some(header.crs.clone());
        self.report.declared_envelope = header.envelope.map(BboxReport::from);
        self.inner.header(header);
    }

    fn material(&mut self, material: Material) -> u32 {
        self.report.materials += 1;
        self.inner.material(material)
    }

    fn texture(&mut self, texture: Texture) -> u32 {
        match texture.status {
            TextureStatus::Found => self.report.textures.found += 1,
            TextureStatus::Missing => self.report.textures.missing += 1,
            TextureStatus::Refused => self.report.textures.refused += 1,
        }
        self.inner.texture(texture)
    }

    fn object(&mut self, object: CityObject) {
        *self.report.objects.entry(object.kind.clone()).or_default() += 1;
        for lod in &object.lods_present {
            if !self.lods.contains(lod) {
                self.lods.push(*lod);
            }
        }
        for surface in &object.surfaces {
            if !self.lods_used.contains(&surface.lod) {
                self.lods_used.push(surface.lod);
            }
            *self
                .report
                .surfaces
                .entry(surface.kind.name().to_string())
                .or_default() += 1;
            for polygon in &surface.polygons {
                self.report.polygons += 1;
                if !polygon.interiors.is_empty() {
                    self.report.polygons_with_holes += 1;
                }
                for p in &polygon.exterior.points {
                    self.bbox.extend(*p);
                }
            }
        }
        self.inner.object(object);
    }

    fn late_appearance(&mut self, appearance: LateAppearance) {
        self.inner.late_appearance(appearance);
    }

    fn finish(&mut self) {
        self.inner.finish();
    }
}

/// Groups diagnostics for the report.
pub fn group_diagnostics(diagnostics: &Diagnostics) -> Vec<DiagnosticGroup> {
    diagnostics
        .kinds()
        .map(|(kind, s)| DiagnosticGroup {
            kind: kind.to_string(),
            level: s.level,
            count: s.count,
            examples: s.examples.iter().map(|d| d.to_string()).collect(),
        })
        .collect()
}

/// Reads one file and reports what it holds.
pub fn info_file(path: &Path, options: &ReadOptions) -> Result<InfoReport, Error> {
    let start = Instant::now();
    let mut builder = skylit_scene::SceneBuilder::new();
    builder.begin_input(path);
    let mut sink = CountingSink {
        report: InfoReport {
            file: path.display().to_string(),
            ..InfoReport::default()
        },
        bbox: Envelope::EMPTY,
        lods: Vec::new(),
        lods_used: Vec::new(),
        inner: &mut builder,
    };
    let read = skylit_read::read_path(path, options, &mut sink)
        .map_err(|source| Error::Read { source })?;
    let CountingSink {
        mut report,
        bbox,
        mut lods,
        mut lods_used,
        ..
    } = sink;
    let scene = builder.build();
    lods.sort();
    lods_used.sort();
    report.lods = lods.iter().map(|l| l.to_string()).collect();
    report.lods_used = lods_used.iter().map(|l| l.to_string()).collect();
    report.bbox = (!bbox.is_empty()).then(|| bbox.into());
    report.triangles = scene.triangles.len() as u64;
    // counted in the scene: late appearances are applied there
    report.textured_polygons = scene
        .polygons
        .iter()
        .filter(|p| p.texture.is_some())
        .count() as u64;
    report.themes = read.themes;
    report.bytes = read.bytes;
    let mut diagnostics = read.diagnostics;
    diagnostics.merge(scene.diagnostics);
    report.diagnostics = group_diagnostics(&diagnostics);
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Adds up the reports of several files.
pub fn total(reports: &[InfoReport]) -> InfoReport {
    let mut t = InfoReport {
        file: "total".into(),
        ..InfoReport::default()
    };
    let mut bbox: Option<BboxReport> = None;
    for r in reports {
        for (k, v) in &r.objects {
            *t.objects.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &r.surfaces {
            *t.surfaces.entry(k.clone()).or_default() += v;
        }
        t.polygons += r.polygons;
        t.polygons_with_holes += r.polygons_with_holes;
        t.triangles += r.triangles;
        t.materials += r.materials;
        t.textures.found += r.textures.found;
        t.textures.missing += r.textures.missing;
        t.textures.refused += r.textures.refused;
        t.textured_polygons += r.textured_polygons;
        t.bytes += r.bytes;
        t.seconds += r.seconds;
        for (all, of) in [(&mut t.lods, &r.lods), (&mut t.lods_used, &r.lods_used)] {
            for l in of {
                if !all.contains(l) {
                    all.push(l.clone());
                }
            }
        }
        for th in &r.themes {
            if !t.themes.contains(th) {
                t.themes.push(th.clone());
            }
        }
        if let Some(b) = r.bbox {
            // Boxes of different CRS do not add up; the total keeps the first
            // file's CRS and only merges boxes of the same one.
            if t.crs.is_none() {
                t.crs = r.crs.clone();
            }
            if t.crs == r.crs {
                bbox = Some(match bbox {
                    None => b,
                    Some(a) => BboxReport {
                        min: std::array::from_fn(|i| a.min[i].min(b.min[i])),
                        max: std::array::from_fn(|i| a.max[i].max(b.max[i])),
                    },
                });
            }
        }
        for g in &r.diagnostics {
            match t.diagnostics.iter_mut().find(|x| x.kind == g.kind) {
                Some(x) => x.count += g.count,
                None => t.diagnostics.push(g.clone()),
            }
        }
    }
    t.lods.sort();
    t.lods_used.sort();
    t.bbox = bbox;
    t
}

/// The report as text for a terminal.
pub fn render_text(r: &InfoReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "{}", r.file);
    if !r.format.is_empty() {
        let _ = writeln!(s, "  format      {} {}", r.format, r.version);
    }
    if let Some(crs) = &r.crs {
        let name = if crs.name.is_empty() {
            "(none given)"
        } else {
            crs.name.as_str()
        };
        let kind = match crs.kind {
            CrsKind::Projected { xy_to_m, z_to_m } if xy_to_m == 1.0 && z_to_m == 1.0 => {
                "projected, metres".to_string()
            }
            CrsKind::Projected { xy_to_m, z_to_m } => {
                format!("projected, a unit is {xy_to_m} m across and {z_to_m} m up")
            }
            CrsKind::Geographic => "geographic: latitude, longitude, height".into(),
            CrsKind::Local => "local, metres".into(),
            CrsKind::Unknown if crs.name.trim().is_empty() => "coordinates read as metres".into(),
            CrsKind::Unknown => "not recognised; read as metres".into(),
        };
        let _ = writeln!(s, "  crs         {name} ({kind})");
    }
    if let Some(b) = &r.bbox {
        let _ = writeln!(
            s,
            "  bbox        {:.3} {:.3} {:.3} .. {:.3} {:.3} {:.3}",
            b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
        );
    }
    if !r.lods.is_empty() {
        let _ = writeln!(
            s,
            "  lods        {} (used: {})",
            r.lods.join(", "),
            r.lods_used.join(", ")
        );
    }
    let objects: u64 = r.objects.values().sum();
    let _ = writeln!(s, "  objects     {objects}");
    for (k, v) in &r.objects {
        let _ = writeln!(s, "    {k:<28}{v}");
    }
    let surfaces: u64 = r.surfaces.values().sum();
    let _ = writeln!(s, "  surfaces    {surfaces}");
    for (k, v) in &r.surfaces {
        let _ = writeln!(s, "    {k:<28}{v}");
    }
    let _ = writeln!(
        s,
        "  polygons    {} ({} with holes)",
        r.polygons, r.polygons_with_holes
    );
    let _ = writeln!(s, "  triangles   {}", r.triangles);
    let _ = writeln!(
        s,
        "  appearance  themes [{}], {} materials, textures {} found / {} missing / {} refused, {} textured polygons",
        r.themes.join(", "),
        r.materials,
        r.textures.found,
        r.textures.missing,
        r.textures.refused,
        r.textured_polygons
    );
    let mb = r.bytes as f64 / 1e6;
    let _ = writeln!(
        s,
        "  read        {mb:.1} MB in {:.2} s ({:.0} MB/s)",
        r.seconds,
        mb / r.seconds.max(1e-9)
    );
    if r.diagnostics.is_empty() {
        let _ = writeln!(s, "  diagnostics none");
    } else {
        let _ = writeln!(s, "  diagnostics");
        for g in &r.diagnostics {
            let level = match g.level {
                Level::Info => "info",
                Level::Warning => "warning",
                Level::Error => "error",
            };
            let _ = writeln!(s, "    {level:<8}{:<32}{}", g.kind, g.count);
            for e in g.examples.iter().take(3) {
                let _ = writeln!(s, "            {e}");
            }
        }
    }
    s
}
