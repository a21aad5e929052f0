//! [`SceneBuilder`]: the [`ModelSink`] that triangulates each polygon as it
//! arrives and fills the scene's tables.
//!
//! Memory: the scene itself (per triangle 40 bytes of [`Triangle`] and 24
//! of texture coordinates; per polygon about 64 bytes plus its id) and, for
//! the file being read only, what late appearances need: per triangle the
//! three corner indices into the polygon's rings (12 bytes), per polygon its
//! ring starts (4 bytes a ring plus 8), and maps from polygon, ring, surface
//! and object ids to indices. The f64 model is never held: each object is
//! dropped once triangulated.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::DVec3;
use skylit_geom::{triangulate, Repair};
use skylit_read::{
    CityObject, Crs, CrsKind, Diagnostic, Diagnostics, Envelope, Header, LateAppearance, Level,
    Material, ModelSink, Polygon, SurfaceType, Texture,
};

use crate::frame::{narrow, FrameTransform, LocalFrame};
use crate::{Scene, SceneObject, ScenePolygon, SceneSurface, Triangle};

/// Builds a [`Scene`] from one or more model files streamed through
/// [`ModelSink`]. Call [`SceneBuilder::begin_input`] before each file,
/// hand the builder to the reader, then [`SceneBuilder::build`].
///
/// The first file's header fixes the CRS; the origin is chosen at the first
/// object (see [`LocalFrame::choose_origin`]) unless fixed with
/// [`SceneBuilder::with_origin`]. Later files in the same CRS share the
/// frame; a file in another CRS is skipped with an Error diagnostic.
#[derive(Debug, Default)]
pub struct SceneBuilder {
    // the frame: CRS from the first header, origin from the first object
    crs: Option<Crs>,
    envelope: Option<Envelope>,
    fixed_origin: Option<DVec3>,
    frame: Option<(LocalFrame, FrameTransform)>,

    // the file being read
    file: String,
    input_open: bool,
    skip_file: bool,
    file_state: FileState,

    // the scene's tables
    inputs: Vec<PathBuf>,
    objects: Vec<SceneObject>,
    surfaces: Vec<SceneSurface>,
    polygons: Vec<ScenePolygon>,
    triangles: Vec<Triangle>,
    uvs: Vec<[[f32; 2]; 3]>,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    diagnostics: Diagnostics,

    // objects handed on from now are occluder-only (a tile's halo)
    occluders: bool,

    // parents named before they appear, resolved in `build`
    object_ids: HashMap<String, u32>,
    unresolved_parents: Vec<(u32, String)>,
}

/// What late appearances of the current file need; cleared at its end.
#[derive(Debug, Default)]
struct FileState {
    /// First polygon / triangle of this file.
    polygon_base: u32,
    triangle_base: u32,
    polygon_ids: HashMap<String, u32>,
    ring_ids: HashMap<String, (u32, u32)>,
    surface_ids: HashMap<String, Range<u32>>,
    object_polygons: HashMap<String, Range<u32>>,
    /// Per triangle since `triangle_base`: corner indices into the
    /// concatenated rings of its polygon.
    corners: Vec<[u32; 3]>,
    /// Per polygon since `polygon_base`: where its ring starts begin in
    /// `ring_starts` (n rings + 1 entries, the last the vertex count).
    ring_table: Vec<u32>,
    ring_starts: Vec<u32>,
    closures_dropped: u64,
    interiors_dropped: u64,
    objects_skipped: u64,
}

impl SceneBuilder {
    /// An empty builder.
    pub fn new() -> SceneBuilder {
        SceneBuilder::default()
    }

    /// Fixes the origin (source coordinates) instead of choosing it from the
    /// first file: for synthetic scenes, or to re-read data in the frame of
    /// an earlier result.
    pub fn with_origin(mut self, origin: DVec3) -> SceneBuilder {
        self.fixed_origin = Some(origin);
        self
    }

    /// Starts the next input file; its path names it in diagnostics.
    pub fn begin_input(&mut self, path: &Path) {
        self.end_file();
        self.inputs.push(path.to_path_buf());
        self.file = path.display().to_string();
        self.input_open = true;
    }

    /// Marks the objects handed on from now as occluder-only (`true`: a
    /// tile's halo, which blocks light but gets none) or as baked (`false`,
    /// the default).
    pub fn set_occluder_only(&mut self, occluders: bool) {
        self.occluders = occluders;
    }

    /// Adds diagnostics from elsewhere (the reader's report) to the scene's.
    pub fn merge_diagnostics(&mut self, diagnostics: Diagnostics) {
        self.diagnostics.merge(diagnostics);
    }

    /// Triangles so far.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Objects so far (an object of a skipped file is not counted).
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    /// The finished scene: parents resolved, per-file state dropped.
    pub fn build(mut self) -> Scene {
        self.end_file();
        // resolve parents that appeared after their children
        for (child, parent) in std::mem::take(&mut self.unresolved_parents) {
            match self.object_ids.get(&parent) {
                Some(&p) => self.objects[child as usize].parent = Some(p),
                None => {
                    let obj = &self.objects[child as usize];
                    let file = self
                        .inputs
                        .get(obj.input as usize)
                        .map(|p| p.display().to_string())
                        .unwrap_or_default();
                    self.diagnostics.push(Diagnostic {
                        level: Level::Warning,
                        kind: "parent-not-found",
                        file,
                        line: None,
                        column: None,
                        object: Some(obj.id.clone()),
                        message: format!("parent object {parent} is not in the input"),
                    });
                }
            }
        }
        let frame = match self.frame {
            Some((f, _)) => f,
            None => {
                let crs = self.crs.unwrap_or_else(|| Crs::unknown(""));
                let origin = self.fixed_origin.unwrap_or_else(|| {
                    LocalFrame::choose_origin(&crs, self.envelope.as_ref(), None).0
                });
                LocalFrame::new(crs, origin)
            }
        };
        Scene {
            frame,
            inputs: self.inputs,
            objects: self.objects,
            surfaces: self.surfaces,
            polygons: self.polygons,
            triangles: self.triangles,
            uvs: self.uvs,
            materials: self.materials,
            textures: self.textures,
            diagnostics: self.diagnostics,
        }
    }

    fn diag(
        &self,
        level: Level,
        kind: &'static str,
        line: Option<u32>,
        object: Option<&str>,
        message: String,
    ) -> Diagnostic {
        Diagnostic {
            level,
            kind,
            file: self.file.clone(),
            line: line.filter(|&l| l > 0),
            column: None,
            object: object.map(str::to_string),
            message,
        }
    }

    fn warn(
        &mut self,
        level: Level,
        kind: &'static str,
        line: Option<u32>,
        object: Option<&str>,
        message: String,
    ) {
        let d = self.diag(level, kind, line, object, message);
        self.diagnostics.push(d);
    }

    /// Closes the current file: counts what it dropped, frees its maps.
    fn end_file(&mut self) {
        let st = std::mem::take(&mut self.file_state);
        let example = |msg: &str| self.diag(Level::Info, "", None, None, msg.to_string());
        let closure = example("ClosureSurface dropped: virtual, neither occludes nor is baked");
        let interior = example("interior surface dropped: not part of the outer hull");
        let skipped = example("object skipped: the file's CRS differs from the scene's");
        self.diagnostics.count(
            Level::Info,
            "closure-surface-dropped",
            st.closures_dropped,
            || Diagnostic {
                kind: "closure-surface-dropped",
                ..closure
            },
        );
        self.diagnostics.count(
            Level::Info,
            "interior-surface-dropped",
            st.interiors_dropped,
            || Diagnostic {
                kind: "interior-surface-dropped",
                ..interior
            },
        );
        self.diagnostics.count(
            Level::Error,
            "object-skipped-crs",
            st.objects_skipped,
            || Diagnostic {
                kind: "object-skipped-crs",
                level: Level::Error,
                ..skipped
            },
        );
        self.file_state = FileState {
            polygon_base: self.polygons.len() as u32,
            triangle_base: self.triangles.len() as u32,
            ..FileState::default()
        };
        self.skip_file = false;
    }

    /// Decides the frame at the first object, from the first header's CRS
    /// and envelope and the object's first point.
    fn ensure_frame(&mut self, object: &CityObject) -> FrameTransform {
        if let Some((_, t)) = &self.frame {
            return *t;
        }
        let crs = self.crs.clone().unwrap_or_else(|| Crs::unknown(""));
        let first = object
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .flat_map(|p| p.exterior.points.first())
            .find(|p| p.is_finite())
            .copied();
        let origin = match self.fixed_origin {
            Some(o) => o,
            None => {
                let (o, rejected) = LocalFrame::choose_origin(&crs, self.envelope.as_ref(), first);
                if rejected {
                    self.warn(
                        Level::Warning,
                        "envelope-far-from-data",
                        Some(object.line),
                        Some(&object.id),
                        "the file's envelope lies far from its first object; origin taken from the object".into(),
                    );
                }
                o
            }
        };
        if crs.kind == CrsKind::Unknown {
            let message = if crs.name.trim().is_empty() {
                "no reference system given: coordinates taken as metres".to_string()
            } else {
                format!(
                    "reference system {:?} not recognised: coordinates taken as metres",
                    crs.name
                )
            };
            self.warn(Level::Warning, "crs-unknown", None, None, message);
        }
        let frame = LocalFrame::new(crs, origin);
        let t = frame.transform();
        self.frame = Some((frame, t));
        t
    }

    /// Triangulates one polygon into the tables; failures become diagnostics.
    fn add_polygon(&mut self, t: &FrameTransform, surface: u32, polygon: &Polygon, object: &str) {
        // convert to local metres first: the triangulation then works in an
        // isotropic metric space for every CRS (degrees are not)
        let ext: Vec<DVec3> = polygon
            .exterior
            .points
            .iter()
            .map(|&p| t.to_local_f64(p))
            .collect();
        let holes: Vec<Vec<DVec3>> = polygon
            .interiors
            .iter()
            .map(|r| r.points.iter().map(|&p| t.to_local_f64(p)).collect())
            .collect();
        let hole_refs: Vec<&[DVec3]> = holes.iter().map(Vec::as_slice).collect();
        let what = || {
            polygon
                .id
                .as_deref()
                .map(|id| format!("polygon {id}: "))
                .unwrap_or_default()
        };
        let tri = match triangulate(&ext, &hole_refs) {
            Ok(tri) => tri,
            Err(e) => {
                self.warn(
                    Level::Error,
                    "degenerate-polygon",
                    Some(polygon.line),
                    Some(object),
                    format!("{}{e}", what()),
                );
                return;
            }
        };
        for r in &tri.repairs {
            let kind = match r {
                Repair::FallbackUsed => "triangulation-fallback",
                _ => "polygon-repaired",
            };
            self.warn(
                Level::Warning,
                kind,
                Some(polygon.line),
                Some(object),
                format!("{}{r}", what()),
            );
        }
        if tri.triangles.is_empty() {
            self.warn(
                Level::Error,
                "degenerate-polygon",
                Some(polygon.line),
                Some(object),
                format!("{}no triangles left", what()),
            );
            return;
        }

        // ring table: where each ring starts in the concatenated vertices
        let pi = self.polygons.len() as u32;
        let st = &mut self.file_state;
        st.ring_table.push(st.ring_starts.len() as u32);
        let mut start = 0u32;
        let rings = std::iter::once(&polygon.exterior).chain(&polygon.interiors);
        for ring in rings.clone() {
            st.ring_starts.push(start);
            start += ring.points.len() as u32;
        }
        st.ring_starts.push(start);

        // texture coordinates given inline, per vertex
        let mut uv_all: Option<Vec<[f32; 2]>> = None;
        let mut uv_bad = false;
        if rings.clone().any(|r| r.uv.is_some()) {
            let mut all = Vec::with_capacity(start as usize);
            for ring in rings.clone() {
                match &ring.uv {
                    Some(uv) if uv.len() >= ring.points.len() => {
                        all.extend_from_slice(&uv[..ring.points.len()])
                    }
                    Some(_) => {
                        uv_bad = true;
                        all.extend(std::iter::repeat_n([0.0, 0.0], ring.points.len()));
                    }
                    None => all.extend(std::iter::repeat_n([0.0, 0.0], ring.points.len())),
                }
            }
            uv_all = Some(all);
        }

        // the triangles, their corners and texture coordinates
        let point = |i: u32| -> DVec3 {
            let i = i as usize;
            if i < ext.len() {
                return ext[i];
            }
            let mut j = i - ext.len();
            for h in &holes {
                if j < h.len() {
                    return h[j];
                }
                j -= h.len();
            }
            DVec3::ZERO // unreachable: indices come from the rings
        };
        let first = self.triangles.len() as u32;
        for idx in &tri.triangles {
            self.triangles.push(Triangle {
                p: idx.map(|i| narrow(point(i))),
                polygon: pi,
            });
            self.uvs.push(match &uv_all {
                Some(uv) => idx.map(|i| uv[i as usize]),
                None => [[0.0; 2]; 3],
            });
            self.file_state.corners.push(*idx);
        }
        let end = self.triangles.len() as u32;
        if uv_bad {
            self.warn(
                Level::Warning,
                "texcoords-count-mismatch",
                Some(polygon.line),
                Some(object),
                format!(
                    "{}texture coordinates do not match the ring's vertices",
                    what()
                ),
            );
        }

        // ids that late appearances may target
        let st = &mut self.file_state;
        if let Some(id) = &polygon.id {
            st.polygon_ids.insert(id.clone(), pi);
        }
        for (k, ring) in rings.enumerate() {
            if let Some(id) = &ring.id {
                st.ring_ids.insert(id.clone(), (pi, k as u32));
            }
        }
        let normal = self
            .frame
            .as_ref()
            .map(|(f, _)| f.normal_to_local(tri.normal))
            .unwrap_or_default();
        self.polygons.push(ScenePolygon {
            surface,
            id: polygon.id.clone(),
            normal,
            material: polygon.material,
            texture: if uv_all.is_some() {
                polygon.texture
            } else {
                None
            },
            triangles: first..end,
            source: polygon.source,
        });
    }

    /// Sets texture coordinates of ring `ring` of polygon `pi` from a late
    /// appearance.
    fn apply_texcoords(&mut self, pi: u32, ring: u32, texture: u32, uv: &[[f32; 2]], target: &str) {
        let st = &self.file_state;
        let local = (pi - st.polygon_base) as usize;
        let base = st.ring_table[local] as usize;
        let n_rings = st
            .ring_table
            .get(local + 1)
            .map_or(st.ring_starts.len(), |&n| n as usize)
            - base
            - 1;
        if ring as usize >= n_rings {
            return;
        }
        let (r0, r1) = (
            st.ring_starts[base + ring as usize],
            st.ring_starts[base + ring as usize + 1],
        );
        let count = (r1 - r0) as usize;
        // a repeated closing coordinate is tolerated
        if uv.len() != count && uv.len() != count + 1 {
            self.warn(
                Level::Warning,
                "texcoords-count-mismatch",
                None,
                Some(target),
                format!(
                    "ring {target}: {} texture coordinates for {count} vertices",
                    uv.len()
                ),
            );
            return;
        }
        let range = self.polygons[pi as usize].triangles.clone();
        for t in range {
            let corners = self.file_state.corners[(t - self.file_state.triangle_base) as usize];
            for (c, &i) in corners.iter().enumerate() {
                if (r0..r1).contains(&i) {
                    self.uvs[t as usize][c] = uv[(i - r0) as usize];
                }
            }
        }
        self.polygons[pi as usize].texture = Some(texture);
    }
}

impl ModelSink for SceneBuilder {
    fn header(&mut self, header: &Header) {
        if !self.input_open {
            // driven without begin_input: name the input by its number
            let n = self.inputs.len();
            self.begin_input(Path::new(&format!("<input {n}>")));
        }
        self.input_open = false;
        match &self.crs {
            None => {
                self.crs = Some(header.crs.clone());
                self.envelope = header.envelope;
            }
            Some(first) => {
                let frame = LocalFrame::new(first.clone(), DVec3::ZERO);
                let metric = |c: &Crs| !matches!(c.kind, CrsKind::Geographic);
                if frame.accepts(&header.crs) {
                } else if metric(first)
                    && metric(&header.crs)
                    && (header.crs.epsg.is_none() || first.epsg.is_none())
                {
                    // one of them names no EPSG code: most likely the same
                    // grid written differently
                    self.warn(
                        Level::Warning,
                        "crs-assumed-same",
                        None,
                        None,
                        format!(
                            "reference system {:?} taken as the scene's {:?}",
                            header.crs.name, first.name
                        ),
                    );
                } else {
                    self.warn(
                        Level::Error,
                        "crs-mismatch",
                        None,
                        None,
                        format!(
                            "reference system {:?} differs from the scene's {:?}; the file's objects are skipped",
                            header.crs.name, first.name
                        ),
                    );
                    self.skip_file = true;
                }
            }
        }
    }

    fn material(&mut self, material: Material) -> u32 {
        self.materials.push(material);
        (self.materials.len() - 1) as u32
    }

    fn texture(&mut self, texture: Texture) -> u32 {
        self.textures.push(texture);
        (self.textures.len() - 1) as u32
    }

    fn object(&mut self, object: CityObject) {
        if self.skip_file {
            self.file_state.objects_skipped += 1;
            return;
        }
        let t = self.ensure_frame(&object);
        let oi = self.objects.len() as u32;

        // the object, its parent if already known
        let parent = object.parent.as_ref().and_then(|p| {
            let found = self.object_ids.get(p).copied();
            if found.is_none() {
                self.unresolved_parents.push((oi, p.clone()));
            }
            found
        });
        if self.object_ids.contains_key(&object.id) {
            self.warn(
                Level::Warning,
                "duplicate-object-id",
                Some(object.line),
                Some(&object.id),
                "object id used twice; parents resolve to the first".into(),
            );
        } else {
            self.object_ids.insert(object.id.clone(), oi);
        }
        self.objects.push(SceneObject {
            id: object.id.clone(),
            kind: object.kind.clone(),
            parent,
            input: self.inputs.len().saturating_sub(1) as u32,
            occluder_only: self.occluders,
        });

        // its surfaces: closure and interior ones are dropped
        let object_first = self.polygons.len() as u32;
        for surface in &object.surfaces {
            match surface.kind {
                SurfaceType::Closure => {
                    self.file_state.closures_dropped += 1;
                    continue;
                }
                SurfaceType::Interior => {
                    self.file_state.interiors_dropped += 1;
                    continue;
                }
                _ => {}
            }
            let si = self.surfaces.len() as u32;
            self.surfaces.push(SceneSurface {
                object: oi,
                id: surface.id.clone(),
                kind: surface.kind,
                lod: surface.lod,
            });
            let first = self.polygons.len() as u32;
            for polygon in &surface.polygons {
                self.add_polygon(&t, si, polygon, &object.id);
            }
            if let Some(id) = &surface.id {
                self.file_state
                    .surface_ids
                    .insert(id.clone(), first..self.polygons.len() as u32);
            }
        }
        self.file_state
            .object_polygons
            .insert(object.id.clone(), object_first..self.polygons.len() as u32);
    }

    fn late_appearance(&mut self, appearance: LateAppearance) {
        if self.skip_file {
            return;
        }
        match appearance {
            LateAppearance::Material { target, material } => {
                let st = &self.file_state;
                let range = st
                    .polygon_ids
                    .get(&target)
                    .map(|&p| p..p + 1)
                    .or_else(|| st.surface_ids.get(&target).cloned())
                    .or_else(|| st.object_polygons.get(&target).cloned());
                match range {
                    Some(r) => {
                        for p in r {
                            self.polygons[p as usize].material = Some(material);
                        }
                    }
                    None => self.warn(
                        Level::Warning,
                        "appearance-target-not-found",
                        None,
                        Some(&target),
                        format!("material target {target} is not a polygon, surface or object of this file"),
                    ),
                }
            }
            LateAppearance::TexCoords {
                polygon,
                ring,
                texture,
                uv,
            } => {
                let st = &self.file_state;
                let found = st.ring_ids.get(&ring).copied().or_else(|| {
                    // a ring without id: only the exterior of a hole-free polygon can be meant
                    st.polygon_ids.get(&polygon).map(|&p| (p, 0))
                });
                match found {
                    Some((pi, k)) => self.apply_texcoords(pi, k, texture, &uv, &ring),
                    None => self.warn(
                        Level::Warning,
                        "appearance-target-not-found",
                        None,
                        Some(&ring),
                        format!("texture coordinates target ring {ring} of polygon {polygon}, not in this file"),
                    ),
                }
            }
        }
    }

    fn finish(&mut self) {
        self.end_file();
    }
}
