//! Turns raw CityJSON city objects into [`CityObject`]s, one at a time:
//! geometry by geometry, polygon by polygon, with semantics, materials and
//! textures applied. Shared by the document and the CityJSONSeq reader; what
//! differs between them (where vertices and appearance come from, which line
//! an object is on) arrives in a [`Scope`].

use glam::DVec3;
use serde_json::value::RawValue;

use super::appearance::{Appearance, Env, Registry, Themes};
use super::geometry::{
    default_surface_type, parse_geometry, Geometry, PolygonIdx, RingTextures, Semantic,
    SurfaceGeometry,
};
use super::schema::{Idx, ObjectJson};
use crate::diagnostics::{Diagnostic, Diagnostics, Level};
use crate::input::InputContext;
use crate::model::{CityObject, ModelSink, Polygon, Ring, Surface, SurfaceType};
use crate::ReadOptions;

/// `geometry-templates`, parsed once.
#[derive(Default)]
pub(super) struct Templates {
    /// Each template, or why it cannot be used.
    pub geometries: Vec<Result<SurfaceGeometry, String>>,
    /// Real template vertices (never quantised).
    pub vertices: Vec<DVec3>,
}

/// Where the objects being read get their vertices and appearance.
pub(super) struct Scope<'s> {
    /// Real vertices.
    pub vertices: &'s [DVec3],
    /// The appearance their indices refer to.
    pub appearance: &'s mut Appearance,
    /// The line the objects are on (CityJSONSeq); `None` in a document.
    pub line: Option<u32>,
}

/// State kept across all objects of a file.
pub(super) struct ObjectReader<'r> {
    /// Where the file is, for messages and textures.
    pub ctx: &'r InputContext,
    /// The caller's wishes.
    pub options: &'r ReadOptions,
    /// Everything reported so far.
    pub diagnostics: Diagnostics,
    /// Theme choice.
    pub themes: Themes,
    /// Sink indices of materials and textures.
    pub registry: Registry,
    /// Templates for GeometryInstance.
    pub templates: Templates,
}

/// Per object: what diagnostics and surfaces need to know.
struct ObjectInfo<'o> {
    id: &'o str,
    kind: &'o str,
    line: Option<u32>,
}

/// Why a ring could not be used.
enum RingProblem {
    IndexOutOfRange(u32),
    NotFinite(DVec3),
    TooFewPoints(usize),
}

impl RingProblem {
    /// The diagnostic kind and message for a ring that costs its polygon.
    fn describe(&self) -> (&'static str, String) {
        match *self {
            RingProblem::TooFewPoints(n) => (
                "ring-too-few-points",
                format!("ring has {n} distinct vertices, needs 3; polygon skipped"),
            ),
            RingProblem::IndexOutOfRange(i) if i == Idx::INVALID.0 => (
                "vertex-index-out-of-range",
                "ring has a vertex index that is no unsigned integer; polygon skipped".into(),
            ),
            RingProblem::IndexOutOfRange(i) => (
                "vertex-index-out-of-range",
                format!("vertex index {i} is out of range; polygon skipped"),
            ),
            RingProblem::NotFinite(p) => (
                "coordinate-not-finite",
                format!("vertex {p} is not finite; polygon skipped"),
            ),
        }
    }
}

/// A ring that was kept: which one of the polygon's rings, and whether its
/// repeated closing point was dropped (its uv must be dropped too).
#[derive(Clone, Copy)]
struct KeptRing {
    index: usize,
    dropped_closing: bool,
}

impl<'r> ObjectReader<'r> {
    /// A reader for one file.
    pub fn new(ctx: &'r InputContext, options: &'r ReadOptions) -> ObjectReader<'r> {
        ObjectReader {
            ctx,
            options,
            diagnostics: Diagnostics::default(),
            themes: Themes::new(options.theme.as_deref()),
            registry: Registry::default(),
            templates: Templates::default(),
        }
    }

    /// Records one diagnostic about `object`.
    pub fn report(
        &mut self,
        level: Level,
        kind: &'static str,
        object: Option<&str>,
        line: Option<u32>,
        message: String,
    ) {
        self.diagnostics.push(Diagnostic {
            level,
            kind,
            file: self.ctx.file.clone(),
            line,
            column: None,
            object: object.map(str::to_string),
            message,
        });
    }

    /// Records a problem of one object.
    fn problem(&mut self, level: Level, kind: &'static str, info: &ObjectInfo, message: String) {
        self.report(level, kind, Some(info.id), info.line, message);
    }

    /// Counts something deliberately skipped or repaired; only the first
    /// occurrence of a kind builds its message.
    fn note(&mut self, kind: &'static str, info: &ObjectInfo, message: impl FnOnce() -> String) {
        let file = &self.ctx.file;
        self.diagnostics.count(Level::Info, kind, 1, || Diagnostic {
            level: Level::Info,
            kind,
            file: file.clone(),
            line: info.line,
            column: None,
            object: Some(info.id.to_string()),
            message: message(),
        });
    }

    /// Builds one city object and hands it to the sink. `parent_hint` is
    /// the parent known from another object's `children`.
    pub fn emit(
        &mut self,
        id: &str,
        object: &ObjectJson,
        parent_hint: Option<&str>,
        scope: &mut Scope,
        sink: &mut dyn ModelSink,
    ) {
        let info = ObjectInfo {
            id,
            kind: &object.kind,
            line: scope.line,
        };
        // extension types (+NoiseBuilding) are outside what skylit knows
        if object.kind.starts_with('+') {
            let kind = &object.kind;
            self.note("extension-object-skipped", &info, || {
                format!("extension object type {kind} skipped")
            });
            return;
        }
        let mut surfaces = Vec::new();
        for (gi, raw_geometry) in object.geometry.iter().flatten().enumerate() {
            self.add_geometry(&mut surfaces, raw_geometry, gi as u32, &info, scope, sink);
        }
        let parent = object
            .parents
            .as_ref()
            .and_then(|p| p.first())
            .map(|p| p.to_string())
            .or_else(|| parent_hint.map(str::to_string));
        let mut city_object = CityObject {
            id: id.to_string(),
            kind: object.kind.to_string(),
            parent,
            surfaces,
            lods_present: Vec::new(),
            line: info.line.unwrap_or(1),
        };
        city_object.select_lod(self.options.lod);
        sink.object(city_object);
    }

    /// Parses one geometry (the object's `geometry[index]`) and adds its
    /// surfaces.
    fn add_geometry(
        &mut self,
        out: &mut Vec<Surface>,
        raw: &RawValue,
        index: u32,
        info: &ObjectInfo,
        scope: &mut Scope,
        sink: &mut dyn ModelSink,
    ) {
        let vertices = scope.vertices;
        match parse_geometry(raw) {
            Ok(Geometry::Surfaces(g)) => {
                let lookup = |i: Idx| vertices.get(i.0 as usize).copied();
                let at = Some(index);
                self.add_surfaces(out, &g, at, &lookup, info, scope.appearance, sink);
            }
            Ok(Geometry::Instance {
                template,
                reference,
                matrix,
            }) => {
                let Some(origin) = vertices.get(reference.0 as usize).copied() else {
                    let msg = format!(
                        "GeometryInstance reference point {} is out of range ({} vertices)",
                        reference.0,
                        vertices.len()
                    );
                    self.problem(Level::Error, "vertex-index-out-of-range", info, msg);
                    return;
                };
                // Take the templates out while their surfaces are added, so
                // that `self` stays free for diagnostics and the registry.
                let templates = std::mem::take(&mut self.templates);
                match templates.geometries.get(template as usize) {
                    Some(Ok(g)) => {
                        let tv = &templates.vertices;
                        let lookup = |i: Idx| {
                            tv.get(i.0 as usize)
                                .map(|&p| apply_matrix(&matrix, p) + origin)
                        };
                        // a template's polygons are not the object's own
                        self.add_surfaces(out, g, None, &lookup, info, scope.appearance, sink);
                    }
                    Some(Err(why)) => {
                        let msg = format!("geometry template {template}: {why}");
                        self.problem(Level::Error, "geometry-malformed", info, msg);
                    }
                    None => {
                        let msg = format!(
                            "GeometryInstance names template {template}, the file has {}",
                            templates.geometries.len()
                        );
                        self.problem(Level::Error, "template-index-out-of-range", info, msg);
                    }
                }
                self.templates = templates;
            }
            Ok(Geometry::NoSurfaces(kind)) => {
                self.note("geometry-without-surfaces", info, || {
                    format!("{kind} has no surfaces to bake; skipped")
                });
            }
            Err(e) => {
                let msg = format!("geometry skipped: {}", e.0);
                self.problem(Level::Error, "geometry-malformed", info, msg);
            }
        }
    }

    /// Adds the polygons of one surface geometry, grouped by semantic
    /// surface, with the chosen theme's material and texture. `geometry`
    /// is its index in the object's `geometry` (`None` for a template):
    /// with the polygon's index it becomes [`Polygon::source`].
    #[allow(clippy::too_many_arguments)] // one geometry's full context; a struct would only rename it
    fn add_surfaces(
        &mut self,
        out: &mut Vec<Surface>,
        g: &SurfaceGeometry,
        geometry: Option<u32>,
        lookup: &dyn Fn(Idx) -> Option<DVec3>,
        info: &ObjectInfo,
        appearance: &mut Appearance,
        sink: &mut dyn ModelSink,
    ) {
        let Some(lod) = g.lod else {
            let msg = "geometry has no lod; skipped".to_string();
            self.problem(Level::Error, "lod-missing", info, msg);
            return;
        };
        for why in &g.value_errors {
            self.problem(Level::Warning, "values-malformed", info, why.clone());
        }
        if g.misaligned_values > 0 {
            let msg = "semantic or appearance values do not line up with the boundaries; \
                       the missing entries are taken as null"
                .to_string();
            self.problem(Level::Warning, "values-misaligned", info, msg);
        }

        // pick the theme's per-polygon materials and textures
        let themes = g.materials.iter().map(|(t, _)| t);
        for theme in themes.chain(g.textures.iter().map(|(t, _)| t)) {
            self.themes.observe(theme);
        }
        let theme = self.themes.chosen.clone().unwrap_or_default();
        let materials = g
            .materials
            .iter()
            .find(|(t, _)| *t == theme)
            .map(|(_, v)| v.as_slice());
        let textures = g
            .textures
            .iter()
            .find(|(t, _)| *t == theme)
            .map(|(_, v)| v.as_slice());

        // one surface per semantic surface, one more for polygons without
        let default_kind = default_surface_type(info.kind);
        let untyped = g.semantic_types.len();
        let mut grouped: Vec<Option<Surface>> = (0..=untyped).map(|_| None).collect();
        for (p, rings) in g.polygons.iter().enumerate() {
            let Some((mut polygon, kept)) = self.polygon(rings, lookup, info) else {
                continue;
            };
            polygon.source = geometry.map(|gi| crate::model::cityjson_source(gi, p as u32));
            if let Some(Some(entries)) = textures.and_then(|t| t.get(p)) {
                self.apply_texture(
                    &mut polygon,
                    rings,
                    &kept,
                    entries,
                    &theme,
                    appearance,
                    info,
                    sink,
                );
            }
            if let Some(Some(m)) = materials.and_then(|m| m.get(p)).copied() {
                polygon.material = appearance.material(m, &theme, &mut self.registry, sink);
                if polygon.material.is_none() {
                    let msg = format!("material {m} does not exist");
                    self.problem(Level::Warning, "material-index-out-of-range", info, msg);
                }
            }
            let (slot, kind) = self.semantic_slot(g, p, default_kind, info);
            grouped[slot]
                .get_or_insert_with(|| Surface {
                    id: None,
                    kind,
                    lod,
                    polygons: Vec::new(),
                })
                .polygons
                .push(polygon);
        }
        out.extend(grouped.into_iter().flatten());
    }

    /// Which group polygon `p` goes to, and that group's type.
    fn semantic_slot(
        &mut self,
        g: &SurfaceGeometry,
        p: usize,
        default_kind: SurfaceType,
        info: &ObjectInfo,
    ) -> (usize, SurfaceType) {
        let untyped = g.semantic_types.len();
        let Some(s) = g.semantics.get(p).copied().flatten() else {
            return (untyped, default_kind);
        };
        match g.semantic_types.get(s as usize) {
            Some(Semantic::Known(kind)) => (s as usize, *kind),
            Some(Semantic::Unknown(name)) => {
                self.note("semantic-type-unknown", info, || {
                    format!(
                        "semantic surface type {name} is unknown; taken as {}",
                        default_kind.name()
                    )
                });
                (s as usize, default_kind)
            }
            None => {
                let msg = format!("semantic value {s} is out of range ({} surfaces)", untyped);
                self.problem(Level::Warning, "semantic-index-out-of-range", info, msg);
                (untyped, default_kind)
            }
        }
    }

    /// Builds one polygon from its index rings, or reports why not.
    fn polygon(
        &mut self,
        rings: &PolygonIdx,
        lookup: &dyn Fn(Idx) -> Option<DVec3>,
        info: &ObjectInfo,
    ) -> Option<(Polygon, Vec<KeptRing>)> {
        let mut polygon = Polygon {
            line: info.line.unwrap_or(1),
            ..Polygon::default()
        };
        let mut kept = Vec::with_capacity(rings.len());
        if rings.is_empty() {
            let msg = "polygon has no rings".to_string();
            self.problem(Level::Error, "ring-too-few-points", info, msg);
            return None;
        }
        for (r, ring) in rings.iter().enumerate() {
            let (points, dropped_closing) = match ring_points(ring, lookup) {
                Ok(p) => p,
                Err(RingProblem::TooFewPoints(n)) if r > 0 => {
                    let msg = format!("hole has {n} distinct vertices, needs 3; hole dropped");
                    self.problem(Level::Warning, "hole-too-few-points", info, msg);
                    continue;
                }
                Err(problem) => {
                    let (kind, msg) = problem.describe();
                    self.problem(Level::Error, kind, info, msg);
                    return None;
                }
            };
            if dropped_closing {
                self.note("ring-closing-point-removed", info, || {
                    "ring repeats its first vertex at the end; the repeat was dropped".into()
                });
            }
            let ring = Ring {
                id: None,
                points,
                uv: None,
            };
            if r == 0 {
                polygon.exterior = ring;
            } else {
                polygon.interiors.push(ring);
            }
            kept.push(KeptRing {
                index: r,
                dropped_closing,
            });
        }
        Some((polygon, kept))
    }

    /// Puts texture coordinates on the polygon's rings when they line up;
    /// otherwise reports why and leaves the polygon untextured.
    #[allow(clippy::too_many_arguments)] // one polygon's full context; a struct would only rename it
    fn apply_texture(
        &mut self,
        polygon: &mut Polygon,
        rings: &PolygonIdx,
        kept: &[KeptRing],
        entries: &RingTextures,
        theme: &str,
        appearance: &mut Appearance,
        info: &ObjectInfo,
        sink: &mut dyn ModelSink,
    ) {
        // the exterior ring's entry names the texture; [null] means none
        let Some(texture) = entries.first().and_then(|e| e.first()).and_then(|l| l.0) else {
            return;
        };

        // gather the uv of every kept ring before anything is registered
        let mut uvs = Vec::with_capacity(kept.len());
        for k in kept {
            let entry = entries.get(k.index).map(Vec::as_slice).unwrap_or(&[]);
            let ids = entry.get(1..).unwrap_or(&[]);
            if ids.len() != rings[k.index].len() {
                let msg = format!(
                    "ring {} has {} vertices but {} texture coordinates; polygon left untextured",
                    k.index,
                    rings[k.index].len(),
                    ids.len()
                );
                self.problem(Level::Warning, "texture-coords-mismatch", info, msg);
                return;
            }
            let uv: Option<Vec<[f32; 2]>> = ids
                .iter()
                .map(|l| l.0.and_then(|i| appearance.uv.get(i as usize)).copied())
                .collect();
            let Some(mut uv) = uv else {
                let msg = format!(
                    "ring {} names a texture coordinate that does not exist ({} in the file); polygon left untextured",
                    k.index,
                    appearance.uv.len()
                );
                self.problem(Level::Warning, "texture-coords-mismatch", info, msg);
                return;
            };
            if k.dropped_closing {
                uv.pop();
            }
            uvs.push(uv);
        }

        let mut env = Env {
            registry: &mut self.registry,
            ctx: self.ctx,
            diagnostics: &mut self.diagnostics,
        };
        let Some(id) = appearance.texture(texture, theme, &mut env, sink) else {
            let msg = format!("texture {texture} does not exist; polygon left untextured");
            self.problem(Level::Warning, "texture-index-out-of-range", info, msg);
            return;
        };
        polygon.texture = Some(id);
        let mut uvs = uvs.into_iter();
        polygon.exterior.uv = uvs.next();
        for (hole, uv) in polygon.interiors.iter_mut().zip(uvs) {
            hole.uv = Some(uv);
        }
    }
}

/// The points of one ring, without a repeated closing point (`true` when one
/// was dropped).
fn ring_points(
    ring: &[Idx],
    lookup: &dyn Fn(Idx) -> Option<DVec3>,
) -> Result<(Vec<DVec3>, bool), RingProblem> {
    let mut points = Vec::with_capacity(ring.len());
    for &i in ring {
        let p = lookup(i).ok_or(RingProblem::IndexOutOfRange(i.0))?;
        if !p.is_finite() {
            return Err(RingProblem::NotFinite(p));
        }
        points.push(p);
    }
    let dropped = points.len() >= 2 && points.first() == points.last();
    if dropped {
        points.pop();
    }
    if points.len() < 3 {
        return Err(RingProblem::TooFewPoints(points.len()));
    }
    Ok((points, dropped))
}

/// A template vertex placed by a row-major 4x4 matrix (affine; a projective
/// last row is honoured when it gives a usable w).
fn apply_matrix(m: &[f64; 16], p: DVec3) -> DVec3 {
    let row = |r: usize| m[4 * r] * p.x + m[4 * r + 1] * p.y + m[4 * r + 2] * p.z + m[4 * r + 3];
    let q = DVec3::new(row(0), row(1), row(2));
    let w = row(3);
    if w != 0.0 && w != 1.0 && w.is_finite() {
        q / w
    } else {
        q
    }
}

/// Real vertices: `vertex * scale + translate` when quantised. Takes the
/// parsed array by value: `[f64; 3]` and `DVec3` share a layout, so the
/// collect reuses its allocation instead of holding the vertices twice.
pub(super) fn real_vertices(
    raw: Option<Vec<[f64; 3]>>,
    transform: Option<&super::schema::Transform>,
) -> Vec<DVec3> {
    let raw = raw.unwrap_or_default();
    match transform {
        Some(t) => {
            let s = DVec3::from_array(t.scale);
            let o = DVec3::from_array(t.translate);
            raw.into_iter()
                .map(|v| DVec3::from_array(v) * s + o)
                .collect()
        }
        None => raw.into_iter().map(DVec3::from_array).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closing_point_is_dropped_once() {
        let pts = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ZERO];
        let lookup = |i: Idx| pts.get(i.0 as usize).copied();
        let (p, dropped) = ring_points(&[Idx(0), Idx(1), Idx(2), Idx(3)], &lookup)
            .ok()
            .unwrap();
        assert!(dropped);
        assert_eq!(p.len(), 3);
        assert!(matches!(
            ring_points(&[Idx(0), Idx(1), Idx(3)], &lookup),
            Err(RingProblem::TooFewPoints(2))
        ));
        assert!(matches!(
            ring_points(&[Idx(0), Idx(1), Idx(9)], &lookup),
            Err(RingProblem::IndexOutOfRange(9))
        ));
    }

    #[test]
    fn matrix_scales_then_translates() {
        let m = [
            2.0, 0.0, 0.0, 10.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ];
        assert_eq!(
            apply_matrix(&m, DVec3::new(1.0, 1.0, 1.0)),
            DVec3::new(12.0, 2.0, 2.0)
        );
    }
}
