//! CityJSON 1.0, 1.1 and 2.0 documents and CityJSONSeq (`.city.jsonl`).
//!
//! In: the text of a CityJSON file. Out: calls on a [`ModelSink`](crate::ModelSink) — the
//! header, then one [`CityObject`](crate::CityObject) at a time in file
//! order, its chosen LoD only — and a [`ReadReport`].
//!
//! - A document is parsed whole (its vertices are global) into typed, borrowed
//!   serde structs ([`schema`]); each city object stays raw until it is built,
//!   so a broken object costs a diagnostic, not the file.
//! - A CityJSONSeq is read line by line: the header line (transform,
//!   metadata, templates), then one CityJSONFeature a line with its own
//!   vertices. A bad line is an Error diagnostic naming it; the rest goes on.
//! - Geometry ([`geometry`]): MultiSurface, CompositeSurface, Solid (exterior
//!   shell), MultiSolid, CompositeSolid, GeometryInstance. Points and lines
//!   are skipped with an Info count.
//! - Semantics map onto [`SurfaceType`](crate::SurfaceType); polygons
//!   without semantics take their object's type (TINRelief: terrain,
//!   PlantCover: vegetation, …).
//! - Appearance ([`mod@appearance`]): materials (diffuse colour, transparency)
//!   and textures with `vertices-texture`, of one theme: the caller's, else
//!   the file's `default-theme-texture` / `default-theme-material`, else the
//!   first one the file uses. Texture images are never read here; their
//!   URIs are only checked.
//! - Left out: `+Extension` object types (Info count), extension members and
//!   attributes (ignored), inner shells of solids, versions before 1.0
//!   ([`ReadError::UnsupportedVersion`]).

mod appearance;
mod document;
mod geometry;
mod reader;
mod schema;
mod seq;

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::PathBuf;

use serde_json::value::RawValue;

pub(crate) use document::read_cityjson;
pub(crate) use seq::read_cityjson_seq;

use appearance::Appearance;
use reader::{ObjectReader, Templates};
use schema::{
    AppearanceJson, GeometryThemes, Metadata, ObjectJson, OrderedMap, TemplatesJson, VersionText,
};

use crate::crs::Crs;
use crate::diagnostics::Level;
use crate::input::InputContext;
use crate::model::{Envelope, Format, Header};
use crate::{ReadError, ReadReport};

/// How users upgrade an old file.
const UPGRADE_HINT: &str = "skylit reads CityJSON 1.0, 1.1 and 2.0; \
     upgrade it with `cjio FILE upgrade save OUT.json`";

/// Checks `type` and `version`; returns the version as written. A version
/// after 2.0 is read as 2.0, with a warning.
fn check_version(
    ctx: &InputContext,
    kind: Option<&str>,
    version: Option<&VersionText>,
    reader: &mut ObjectReader,
) -> Result<String, ReadError> {
    let version = version_of(ctx, kind, version)?;
    if major(&version).is_some_and(|m| m > 2) {
        let msg = format!("CityJSON version {version} is newer than 2.0; read as 2.0");
        reader.report(Level::Warning, "version-unknown", None, None, msg);
    }
    Ok(version)
}

/// `type` must be "CityJSON", `version` 1.x or later.
fn version_of(
    ctx: &InputContext,
    kind: Option<&str>,
    version: Option<&VersionText>,
) -> Result<String, ReadError> {
    match kind {
        Some("CityJSON") => {}
        other => {
            return Err(ReadError::UnknownFormat {
                file: PathBuf::from(&ctx.file),
                reason: match other {
                    Some(t) => format!("JSON \"type\" is {t:?}, expected \"CityJSON\""),
                    None => "JSON without \"type\": \"CityJSON\"".into(),
                },
            })
        }
    }
    let Some(VersionText(version)) = version else {
        return Err(unsupported(ctx, "(none)"));
    };
    match major(version) {
        Some(m) if m >= 1 => Ok(version.clone()),
        _ => Err(unsupported(ctx, version)),
    }
}

/// The major version number: 2 for "2.0".
fn major(version: &str) -> Option<u32> {
    version.split('.').next()?.trim().parse().ok()
}

/// The error for a text that did not parse as CityJSON: an old version or
/// another type when the text says so (old shapes differ), else the JSON
/// error with its place. `first_line` is the file line of the text's start.
fn parse_error(
    ctx: &InputContext,
    text: &str,
    e: &serde_json::Error,
    first_line: u32,
) -> ReadError {
    match serde_json::from_str::<schema::Probe>(text) {
        Ok(p) => match version_of(ctx, p.kind.as_deref(), p.version.as_ref()) {
            Err(wrong) => wrong,
            Ok(_) => malformed(ctx, e, first_line),
        },
        Err(_) => malformed(ctx, e, first_line),
    }
}

fn unsupported(ctx: &InputContext, version: &str) -> ReadError {
    ReadError::UnsupportedVersion {
        file: PathBuf::from(&ctx.file),
        version: version.to_string(),
        hint: UPGRADE_HINT.to_string(),
    }
}

/// A JSON syntax or shape error as [`ReadError::Malformed`]; `line` is the
/// file line of the text's first line.
fn malformed(ctx: &InputContext, e: &serde_json::Error, first_line: u32) -> ReadError {
    ReadError::Malformed {
        file: PathBuf::from(&ctx.file),
        line: (e.line() as u32)
            .max(1)
            .saturating_add(first_line.saturating_sub(1)),
        column: (e.column() as u32).max(1),
        message: geometry::strip_position(e),
    }
}

fn io_error(ctx: &InputContext, source: std::io::Error) -> ReadError {
    ReadError::Io {
        file: PathBuf::from(&ctx.file),
        source,
    }
}

/// The text of `bytes` without a byte-order mark, or where it is not UTF-8.
fn utf8<'b>(ctx: &InputContext, bytes: &'b [u8], first_line: u32) -> Result<&'b str, ReadError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| {
        let before = &bytes[..e.valid_up_to()];
        let line = before.iter().filter(|&&b| b == b'\n').count() as u32;
        let column = before.iter().rev().take_while(|&&b| b != b'\n').count() as u32 + 1;
        ReadError::Malformed {
            file: PathBuf::from(&ctx.file),
            line: first_line.saturating_add(line),
            column,
            message: "text is not UTF-8".into(),
        }
    })
}

/// The header from `metadata`: CRS and extent.
fn header(
    reader: &mut ObjectReader,
    format: Format,
    version: String,
    metadata: Option<&RawValue>,
) -> Header {
    let metadata: Metadata = match metadata.map(|m| serde_json::from_str(m.get())) {
        None => Metadata::default(),
        Some(Ok(m)) => m,
        Some(Err(e)) => {
            let msg = format!("metadata ignored: {}", geometry::strip_position(&e));
            reader.report(Level::Warning, "metadata-malformed", None, None, msg);
            Metadata::default()
        }
    };
    let crs = match (&metadata.reference_system, &metadata.crs) {
        (Some(name), _) => Crs::parse(name),
        (None, Some(schema::LegacyCrs { epsg: Some(code) })) => {
            Crs::from_epsg(&format!("EPSG:{code}"), *code, None)
        }
        _ => Crs::unknown(""),
    };
    let envelope = match metadata.geographical_extent.as_deref() {
        None => None,
        Some(&[x0, y0, z0, x1, y1, z1])
            if [x0, y0, z0, x1, y1, z1].iter().all(|v| v.is_finite()) =>
        {
            Some(Envelope {
                min: glam::DVec3::new(x0, y0, z0),
                max: glam::DVec3::new(x1, y1, z1),
            })
        }
        Some(other) => {
            let msg = format!(
                "geographicalExtent has {} numbers, needs 6 finite ones; ignored",
                other.len()
            );
            reader.report(Level::Warning, "extent-malformed", None, None, msg);
            None
        }
    };
    Header {
        format,
        version,
        crs,
        late_appearances: false,
        envelope,
    }
}

/// An `appearance` member; a broken one is reported and applies nothing.
fn appearance(reader: &mut ObjectReader, raw: Option<&RawValue>, line: Option<u32>) -> Appearance {
    match raw.map(|a| serde_json::from_str::<AppearanceJson>(a.get())) {
        None => Appearance::default(),
        Some(Ok(a)) => {
            let a = Appearance::new(a);
            reader.themes.prefer(a.default_theme.as_deref());
            a
        }
        Some(Err(e)) => {
            let msg = format!("appearance ignored: {}", geometry::strip_position(&e));
            reader.report(Level::Warning, "appearance-malformed", None, line, msg);
            Appearance::default()
        }
    }
}

/// `geometry-templates`, each template parsed once.
fn templates(reader: &mut ObjectReader, raw: Option<&RawValue>) -> Templates {
    let Some(raw) = raw else {
        return Templates::default();
    };
    let json: TemplatesJson = match serde_json::from_str(raw.get()) {
        Ok(t) => t,
        Err(e) => {
            let msg = format!(
                "geometry-templates ignored: {}",
                geometry::strip_position(&e)
            );
            reader.report(Level::Warning, "templates-malformed", None, None, msg);
            return Templates::default();
        }
    };
    let geometries = json
        .templates
        .unwrap_or_default()
        .into_iter()
        .map(|t| match geometry::parse_geometry(t) {
            Ok(geometry::Geometry::Surfaces(g)) => Ok(g),
            Ok(_) => Err("a template must have surfaces".to_string()),
            Err(e) => Err(e.0),
        })
        .collect();
    let vertices = reader::real_vertices(json.vertices_templates, None);
    Templates {
        geometries,
        vertices,
    }
}

/// First pass over a set of objects: each parsed (a broken one is reported
/// and left out), the parents named by `children` (for files whose parts do
/// not name their parent), and, when there is an appearance to apply, the
/// themes in file order.
fn first_pass<'a>(
    reader: &mut ObjectReader,
    objects: &'a OrderedMap<Cow<'a, str>, &'a RawValue>,
    line: Option<u32>,
    probe_themes: bool,
) -> (Vec<(&'a str, ObjectJson<'a>)>, HashMap<String, String>) {
    let mut parsed = Vec::with_capacity(objects.0.len());
    let mut parents = HashMap::new();
    for (id, raw) in &objects.0 {
        let object: ObjectJson = match serde_json::from_str(raw.get()) {
            Ok(o) => o,
            Err(e) => {
                let msg = format!("not a city object: {}", geometry::strip_position(&e));
                reader.report(Level::Error, "object-malformed", Some(id), line, msg);
                continue;
            }
        };
        for child in object.children.iter().flatten() {
            parents
                .entry(child.to_string())
                .or_insert_with(|| id.to_string());
        }
        if probe_themes {
            for g in object.geometry.iter().flatten() {
                // a broken geometry is reported when it is built
                let Ok(g) = serde_json::from_str::<GeometryThemes>(g.get()) else {
                    continue;
                };
                let materials = g.material.iter().flat_map(|m| &m.0);
                let textures = g.texture.iter().flat_map(|t| &t.0);
                for (theme, _) in materials.chain(textures) {
                    reader.themes.observe(theme);
                }
            }
        }
        parsed.push((id.as_ref(), object));
    }
    (parsed, parents)
}

/// Reads a set of objects (a document's, a feature's) into the sink.
fn read_objects(
    reader: &mut ObjectReader,
    objects: &OrderedMap<Cow<'_, str>, &RawValue>,
    scope: &mut reader::Scope,
    sink: &mut dyn crate::ModelSink,
) {
    let probe_themes = !scope.appearance.is_empty();
    let (parsed, parents) = first_pass(reader, objects, scope.line, probe_themes);
    for (id, object) in &parsed {
        let parent = parents.get(*id).map(String::as_str);
        reader.emit(id, object, parent, scope, sink);
    }
}

/// Closes a read: theme check, finish, report.
fn finish(mut reader: ObjectReader, bytes: u64, sink: &mut dyn crate::ModelSink) -> ReadReport {
    if let Some(wanted) = reader.options.theme.as_deref() {
        if !reader.themes.seen.is_empty() && !reader.themes.seen.iter().any(|t| t == wanted) {
            let msg = format!(
                "theme {wanted:?} is not in the file (themes: {}); no appearance applied",
                reader.themes.seen.join(", ")
            );
            reader.report(Level::Warning, "theme-not-found", None, None, msg);
        }
    }
    sink.finish();
    ReadReport {
        diagnostics: reader.diagnostics,
        bytes,
        themes: reader.themes.seen,
    }
}

#[cfg(test)]
mod tests;
