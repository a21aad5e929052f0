//! A copy of a CityJSON document (1.0, 1.1, 2.0) or CityJSONSeq with the
//! light inserted (ADR 0014):
//!
//! - `appearance`: one texture per light-map page (`{"type": "PNG",
//!   "image": URI}`) appended to `textures`, one texture vertex per ring
//!   vertex appended to `vertices-texture`; existing entries keep their
//!   indices.
//! - per baked geometry, `texture.<theme>.values` nested like its
//!   `boundaries`: `[texture, uv…]` per ring of a textured polygon,
//!   `[[null]]` for every other polygon (inner shells, surfaces that are
//!   not baked).
//! - `skylit_sky_view`: a member of every baked semantic surface object
//!   (CityJSON puts a semantic surface's attributes beside its `type`) and
//!   in `attributes` of every baked city object; a value already there is
//!   replaced.
//!
//! Everything else is copied as the input's text, member by member (the
//! members of a rewritten object keep their order; `appearance` moves after
//! `CityObjects`). Geometry vertices are untouched.
//!
//! Memory: a document is held whole, as the reader holds it, with its real
//! vertices and the texture vertices as text until `appearance` is
//! written. A CityJSONSeq is copied line by line: one feature at a time.
//! Each feature gets its own appearance with the pages it uses (a feature
//! without one that relied on the header line's appearance gets a copy of
//! it, so that its own indices keep meaning the same).
//!
//! Left out: geometry instances (a template's texture coordinates would be
//! every instance's); surfaces of other LoDs than the baked one.

use std::collections::{BTreeSet, HashMap};
use std::fmt;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use serde_json::value::RawValue;
use serde_json::Value;

use super::{Light, WriteBackError, ATTRIBUTE};

/// What the copy did, for the summary.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CityJsonReport {
    /// CityJSON version of the input ("1.0", "1.1", "2.0").
    pub version: String,
    /// A CityJSONSeq (line by line) rather than one document.
    pub seq: bool,
    /// CityJSONFeature lines copied (CityJSONSeq).
    pub features: usize,
    /// Polygons that got texture coordinates.
    pub polygons: usize,
    /// Rings that got texture coordinates.
    pub rings: usize,
    /// Semantic surfaces that got the attribute.
    pub surface_attributes: usize,
    /// City objects that got the attribute.
    pub object_attributes: usize,
    /// Attributes that were there already and were replaced.
    pub replaced_attributes: usize,
    /// Geometry instances of baked objects, left untextured.
    pub instances: usize,
    /// Problems that left something out, one line each (file:line: what).
    pub notes: Vec<String>,
}

/// Writes `input` (the scene's input `input_index`) with the light of
/// `light` into `out`: page `i` of the light maps is `page_uris[i]`, the
/// texture theme is `theme`.
pub fn write_cityjson(
    input: &Path,
    input_index: u32,
    light: &Light,
    page_uris: &[String],
    theme: &str,
    out: &mut dyn Write,
) -> Result<CityJsonReport, WriteBackError> {
    let seq = match skylit_read::format_of(input) {
        Ok(skylit_read::Format::CityJson) => false,
        Ok(skylit_read::Format::CityJsonSeq) => true,
        Ok(other) => {
            return Err(WriteBackError::Unsupported {
                file: input.to_path_buf(),
                message: format!("is {}, not CityJSON", other.name()),
            })
        }
        Err(e) => {
            return Err(WriteBackError::Unsupported {
                file: input.to_path_buf(),
                message: e.to_string(),
            })
        }
    };
    let mut stream = skylit_read::open_text(input).map_err(|e| WriteBackError::Unsupported {
        file: input.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut copy = Copy {
        file: input.to_path_buf(),
        targets: Targets::new(light, input_index),
        page_uris,
        theme,
        report: CityJsonReport {
            seq,
            ..CityJsonReport::default()
        },
    };
    if seq {
        copy.seq(&mut stream, out)?;
    } else {
        let mut bytes = Vec::new();
        stream
            .read_to_end(&mut bytes)
            .map_err(|source| copy.io(source))?;
        copy.document(&bytes, out)?;
    }
    Ok(copy.report)
}

/// A JSON object's members in file order, the values still raw text.
struct Members<'a>(Vec<(String, &'a RawValue)>);

impl<'de> Deserialize<'de> for Members<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Members<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry::<String, &'de RawValue>()? {
                    out.push(entry);
                }
                Ok(Members(out))
            }
        }
        d.deserialize_map(V)
    }
}

impl<'a> Members<'a> {
    fn get(&self, key: &str) -> Option<&'a RawValue> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| *v)
    }
}

/// An object's members as output text: raw where unchanged.
#[derive(Default)]
struct ObjectText<'a>(Vec<(String, std::borrow::Cow<'a, str>)>);

impl<'a> ObjectText<'a> {
    fn raw(members: &Members<'a>) -> ObjectText<'a> {
        ObjectText(
            members
                .0
                .iter()
                .map(|(k, v)| (k.clone(), std::borrow::Cow::Borrowed(v.get())))
                .collect(),
        )
    }

    /// Sets `key` to `value`, in place if it is there, else at the end;
    /// `true` when it was there.
    fn set(&mut self, key: &str, value: String) -> bool {
        match self.0.iter_mut().find(|(k, _)| k == key) {
            Some(slot) => {
                slot.1 = std::borrow::Cow::Owned(value);
                true
            }
            None => {
                self.0
                    .push((key.to_string(), std::borrow::Cow::Owned(value)));
                false
            }
        }
    }

    fn text(&self) -> String {
        let mut s = String::from("{");
        for (i, (k, v)) in self.0.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push_str(&json_string(k));
            s.push(':');
            s.push_str(v);
        }
        s.push('}');
        s
    }
}

/// `text` as a JSON string literal.
fn json_string(text: &str) -> String {
    serde_json::to_string(text).unwrap_or_else(|_| "\"\"".into())
}

/// A number as JSON text with at most `decimals` decimals, trailing zeros
/// dropped (deterministic, and short for the many texture vertices).
fn number(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "0".into();
    }
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// Decimals of a texture coordinate: 1e-7 of a page is 0.0008 texel of
/// the largest page (8192), far below a texel.
const UV_DECIMALS: usize = 7;

/// Decimals of the attribute, as in the CityGML copy.
const ATTRIBUTE_DECIMALS: usize = 9;

/// The scene's side of one input: its objects by id, its polygons by
/// object and [`skylit_read::cityjson_source`].
struct Targets<'l> {
    light: &'l Light<'l>,
    objects: HashMap<&'l str, u32>,
    polygons: HashMap<(u32, u64), u32>,
    /// Per object of the input, the pages its polygons use.
    pages: HashMap<u32, BTreeSet<u32>>,
}

impl<'l> Targets<'l> {
    fn new(light: &'l Light<'l>, input_index: u32) -> Targets<'l> {
        let scene = light.scene;
        let objects = scene
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.input == input_index && !o.occluder_only)
            .map(|(oi, o)| (o.id.as_str(), oi as u32))
            .collect();
        let mut polygons = HashMap::new();
        let mut pages: HashMap<u32, BTreeSet<u32>> = HashMap::new();
        for (pi, p) in scene.polygons.iter().enumerate() {
            let object = scene.surfaces[p.surface as usize].object;
            let o = &scene.objects[object as usize];
            let (Some(source), true) = (p.source, o.input == input_index) else {
                continue;
            };
            polygons.insert((object, source), pi as u32);
            if let Some(page) = light.page_of(pi as u32) {
                pages.entry(object).or_default().insert(page);
            }
        }
        Targets {
            light,
            objects,
            polygons,
            pages,
        }
    }
}

/// What a CityJSONSeq's header line gives every feature.
struct Header {
    transform: Option<Transform>,
    /// Its appearance's text: the base of a feature that has none.
    appearance: Option<String>,
}

/// One copy in progress.
struct Copy<'c> {
    file: PathBuf,
    targets: Targets<'c>,
    page_uris: &'c [String],
    theme: &'c str,
    report: CityJsonReport,
}

/// Where the texture vertices and texture indices of a set of objects go
/// (a document's, one feature's).
struct TextureSink {
    /// Texture index of each page (`None`: not listed).
    page_texture: Vec<Option<u32>>,
    /// Texture vertices already in the appearance.
    base_vertices: usize,
    /// The new texture vertices as JSON text (`[u,v],[u,v]`).
    vertices: String,
    count: usize,
}

impl TextureSink {
    fn push(&mut self, uv: [f64; 2]) -> usize {
        if self.count > 0 {
            self.vertices.push(',');
        }
        self.vertices.push('[');
        self.vertices.push_str(&number(uv[0], UV_DECIMALS));
        self.vertices.push(',');
        self.vertices.push_str(&number(uv[1], UV_DECIMALS));
        self.vertices.push(']');
        self.count += 1;
        self.base_vertices + self.count - 1
    }
}

/// How deep a geometry's boundaries nest above the polygons.
#[derive(Clone, Copy)]
enum Shape {
    /// MultiSurface, CompositeSurface: `[polygon…]`.
    Surfaces,
    /// Solid: `[shell…]`.
    Solid,
    /// MultiSolid, CompositeSolid: `[solid…]`.
    Solids,
}

/// The members of one geometry that the copy reads.
#[derive(Deserialize)]
struct GeometryHead<'a> {
    #[serde(rename = "type", default)]
    kind: Option<String>,
    #[serde(borrow, default)]
    boundaries: Option<&'a RawValue>,
}

/// A polygon of a geometry in boundary order: its rings, and its index
/// among the exterior-shell polygons (what [`skylit_read::cityjson_source`]
/// counts); `None` in an inner shell.
struct PolygonRef<'v> {
    rings: &'v [Value],
    exterior: Option<u32>,
    /// Solid and position in its exterior shell (for semantics values).
    at: (usize, usize),
}

/// The polygons of `boundaries`, nested by `shape`, with the nesting kept
/// as sizes so that values can be written alike: `None` when the
/// boundaries are not nested as the type says.
fn polygons_of(boundaries: &Value, shape: Shape) -> Option<Vec<Vec<Vec<PolygonRef<'_>>>>> {
    // solids → shells → polygons
    let solids: Vec<&Value> = match shape {
        Shape::Surfaces | Shape::Solid => vec![boundaries],
        Shape::Solids => boundaries.as_array()?.iter().collect(),
    };
    let mut counter = 0u32;
    let mut out = Vec::with_capacity(solids.len());
    for (k, solid) in solids.into_iter().enumerate() {
        let shells: Vec<&Value> = match shape {
            Shape::Surfaces => vec![solid],
            Shape::Solid | Shape::Solids => solid.as_array()?.iter().collect(),
        };
        let mut shells_out = Vec::with_capacity(shells.len());
        for (s, shell) in shells.into_iter().enumerate() {
            let mut polys = Vec::new();
            for (i, p) in shell.as_array()?.iter().enumerate() {
                let exterior = (s == 0).then(|| {
                    counter += 1;
                    counter - 1
                });
                polys.push(PolygonRef {
                    rings: p.as_array()?.as_slice(),
                    exterior,
                    at: (k, i),
                });
            }
            shells_out.push(polys);
        }
        out.push(shells_out);
    }
    Some(out)
}

/// The semantic surface index of the exterior polygon at `(solid, i)`.
fn semantic_of(values: Option<&Value>, shape: Shape, (k, i): (usize, usize)) -> Option<usize> {
    let v = values?;
    let leaf = match shape {
        Shape::Surfaces => v.get(i)?,
        Shape::Solid => v.get(0)?.get(i)?,
        Shape::Solids => v.get(k)?.get(0)?.get(i)?,
    };
    leaf.as_u64().map(|s| s as usize)
}

impl<'c> Copy<'c> {
    fn io(&self, source: std::io::Error) -> WriteBackError {
        WriteBackError::Io {
            file: self.file.clone(),
            source,
        }
    }

    fn malformed(&self, line: u64, message: String) -> WriteBackError {
        WriteBackError::Malformed {
            file: self.file.clone(),
            line,
            message,
        }
    }

    /// The file and, in a CityJSONSeq, the line, for messages.
    fn place(&self, line: Option<u64>) -> String {
        match line {
            Some(l) => format!("{}:{l}", self.file.display()),
            None => self.file.display().to_string(),
        }
    }

    /// A whole document: members in order, `CityObjects` rewritten object
    /// by object as it is written, `appearance` last.
    fn document(&mut self, bytes: &[u8], out: &mut dyn Write) -> Result<(), WriteBackError> {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        let text = std::str::from_utf8(bytes)
            .map_err(|_| self.malformed(1, "text is not UTF-8".into()))?;
        let top: Members = serde_json::from_str(text)
            .map_err(|e| self.malformed(e.line() as u64, format!("not a JSON object: {e}")))?;
        self.report.version = version(&top);
        let transform = transform(top.get("transform"));
        let vertices = real_vertices(top.get("vertices"), transform.as_ref());
        let appearance: Option<Members> = match top.get("appearance") {
            Some(raw) => Some(
                serde_json::from_str(raw.get())
                    .map_err(|e| self.malformed(0, format!("appearance: {e}")))?,
            ),
            None => None,
        };
        let (base_textures, base_vertices) = appearance_counts(appearance.as_ref());
        let mut sink = TextureSink {
            page_texture: (0..self.page_uris.len())
                .map(|i| Some((base_textures + i) as u32))
                .collect(),
            base_vertices,
            vertices: String::new(),
            count: 0,
        };

        out.write_all(b"{").map_err(|e| self.io(e))?;
        let mut first = true;
        for (key, raw) in &top.0 {
            if key == "appearance" {
                continue;
            }
            if !first {
                out.write_all(b",").map_err(|e| self.io(e))?;
            }
            first = false;
            write!(out, "{}:", json_string(key)).map_err(|e| self.io(e))?;
            if key == "CityObjects" {
                let objects: Members = serde_json::from_str(raw.get())
                    .map_err(|e| self.malformed(0, format!("CityObjects: {e}")))?;
                out.write_all(b"{").map_err(|e| self.io(e))?;
                for (i, (id, object)) in objects.0.iter().enumerate() {
                    if i > 0 {
                        out.write_all(b",").map_err(|e| self.io(e))?;
                    }
                    let text = self.object(id, object, &vertices, &mut sink, None)?;
                    write!(out, "{}:", json_string(id)).map_err(|e| self.io(e))?;
                    out.write_all(text.as_deref().unwrap_or(object.get()).as_bytes())
                        .map_err(|e| self.io(e))?;
                }
                out.write_all(b"}").map_err(|e| self.io(e))?;
            } else {
                out.write_all(raw.get().as_bytes())
                    .map_err(|e| self.io(e))?;
            }
        }
        let pages: Vec<u32> = (0..self.page_uris.len() as u32).collect();
        let appearance_text = if sink.count > 0 {
            Some(self.appearance(appearance.as_ref(), &pages, &sink))
        } else {
            top.get("appearance").map(|raw| raw.get().to_string())
        };
        if let Some(text) = appearance_text {
            if !first {
                out.write_all(b",").map_err(|e| self.io(e))?;
            }
            write!(out, "\"appearance\":{text}").map_err(|e| self.io(e))?;
        }
        out.write_all(b"}\n").map_err(|e| self.io(e))?;
        Ok(())
    }

    /// A CityJSONSeq: the header line as it is, then each feature line
    /// with its light, one at a time.
    fn seq(&mut self, input: &mut dyn BufRead, out: &mut dyn Write) -> Result<(), WriteBackError> {
        let mut buf = Vec::new();
        let mut line = 0u64;
        let mut header: Option<Header> = None;
        loop {
            buf.clear();
            let n = input.read_until(b'\n', &mut buf).map_err(|e| self.io(e))?;
            if n == 0 {
                break;
            }
            line += 1;
            let body = buf.strip_suffix(b"\n").unwrap_or(&buf);
            let body = body.strip_suffix(b"\r").unwrap_or(body);
            let ending = &buf[body.len()..];
            if body.trim_ascii().is_empty() {
                out.write_all(&buf).map_err(|e| self.io(e))?;
                continue;
            }
            let Some(head) = &header else {
                // the header line: copied, kept for its transform and appearance
                let body = body.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(body);
                let text = std::str::from_utf8(body)
                    .map_err(|_| self.malformed(line, "text is not UTF-8".into()))?;
                let members: Members = serde_json::from_str(text)
                    .map_err(|e| self.malformed(line, format!("not a JSON object: {e}")))?;
                self.report.version = version(&members);
                header = Some(Header {
                    transform: transform(members.get("transform")),
                    appearance: members.get("appearance").map(|a| a.get().to_string()),
                });
                out.write_all(&buf).map_err(|e| self.io(e))?;
                continue;
            };
            match self.feature(body, line, head)? {
                Some(text) => {
                    out.write_all(text.as_bytes()).map_err(|e| self.io(e))?;
                    out.write_all(ending).map_err(|e| self.io(e))?;
                }
                // the reader skipped it with a diagnostic: copied as it is
                None => out.write_all(&buf).map_err(|e| self.io(e))?,
            }
        }
        Ok(())
    }

    /// One CityJSONFeature line with its light, or `None` when it is no
    /// feature the reader read or holds nothing baked (copied unchanged).
    fn feature(
        &mut self,
        body: &[u8],
        line: u64,
        head: &Header,
    ) -> Result<Option<String>, WriteBackError> {
        let Ok(text) = std::str::from_utf8(body) else {
            return Ok(None);
        };
        let Ok(feature) = serde_json::from_str::<Members>(text) else {
            return Ok(None);
        };
        let kind: Option<String> = feature
            .get("type")
            .and_then(|t| serde_json::from_str(t.get()).ok());
        if kind.as_deref() != Some("CityJSONFeature") {
            return Ok(None);
        }
        self.report.features += 1;
        let Some(objects) = feature.get("CityObjects") else {
            return Ok(None);
        };
        let Ok(objects) = serde_json::from_str::<Members>(objects.get()) else {
            return Ok(None);
        };

        // the pages its objects use, each one texture of the feature's appearance
        let used: BTreeSet<u32> = objects
            .0
            .iter()
            .filter_map(|(id, _)| self.targets.objects.get(id.as_str()))
            .filter_map(|o| self.targets.pages.get(o))
            .flatten()
            .copied()
            .collect();
        let base_text = match feature.get("appearance") {
            Some(raw) => Some(raw.get()),
            None => head.appearance.as_deref(),
        };
        let base: Option<Members> = match base_text {
            Some(text) => Some(serde_json::from_str(text).map_err(|e| {
                self.malformed(line, format!("appearance is not a JSON object: {e}"))
            })?),
            None => None,
        };
        let (base_textures, base_vertices) = appearance_counts(base.as_ref());
        let mut page_texture = vec![None; self.page_uris.len()];
        for (i, &page) in used.iter().enumerate() {
            if let Some(slot) = page_texture.get_mut(page as usize) {
                *slot = Some((base_textures + i) as u32);
            }
        }
        let mut sink = TextureSink {
            page_texture,
            base_vertices,
            vertices: String::new(),
            count: 0,
        };

        let vertices = real_vertices(feature.get("vertices"), head.transform.as_ref());
        let mut objects_out = ObjectText::raw(&objects);
        let mut changed = false;
        for (i, (id, object)) in objects.0.iter().enumerate() {
            if let Some(text) = self.object(id, object, &vertices, &mut sink, Some(line))? {
                objects_out.0[i].1 = std::borrow::Cow::Owned(text);
                changed = true;
            }
        }
        if !changed {
            return Ok(None);
        }
        let mut out = ObjectText::raw(&feature);
        out.set("CityObjects", objects_out.text());
        if sink.count > 0 {
            let pages: Vec<u32> = used.into_iter().collect();
            out.set("appearance", self.appearance(base.as_ref(), &pages, &sink));
        }
        Ok(Some(out.text()))
    }

    /// The appearance with the pages `pages` appended to `textures` and the
    /// sink's texture vertices to `vertices-texture`; other members kept.
    fn appearance(&self, base: Option<&Members>, pages: &[u32], sink: &TextureSink) -> String {
        let textures: Vec<String> = pages
            .iter()
            .map(|&p| {
                let uri = self.page_uris.get(p as usize).map_or("", String::as_str);
                format!("{{\"type\":\"PNG\",\"image\":{}}}", json_string(uri))
            })
            .collect();
        let appended = |existing: Option<&RawValue>, new: &str| -> String {
            let old: Vec<&RawValue> = existing
                .and_then(|raw| serde_json::from_str(raw.get()).ok())
                .unwrap_or_default();
            let mut s = String::from("[");
            for (i, v) in old.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                s.push_str(v.get());
            }
            if !old.is_empty() && !new.is_empty() {
                s.push(',');
            }
            s.push_str(new);
            s.push(']');
            s
        };
        let mut out = base.map(ObjectText::raw).unwrap_or_default();
        let get = |key: &str| base.and_then(|b| b.get(key));
        out.set("textures", appended(get("textures"), &textures.join(",")));
        out.set(
            "vertices-texture",
            appended(get("vertices-texture"), &sink.vertices),
        );
        out.text()
    }

    /// One city object with its light, or `None` when the scene has none
    /// of it (copied unchanged).
    fn object(
        &mut self,
        id: &str,
        raw: &RawValue,
        vertices: &[DVec3],
        sink: &mut TextureSink,
        line: Option<u64>,
    ) -> Result<Option<String>, WriteBackError> {
        let Some(&object) = self.targets.objects.get(id) else {
            return Ok(None);
        };
        let Ok(members) = serde_json::from_str::<Members>(raw.get()) else {
            return Ok(None);
        };
        let mut out = ObjectText::raw(&members);

        // geometries: texture values and the semantic surfaces' attribute
        let geometries: Vec<&RawValue> = members
            .get("geometry")
            .and_then(|g| serde_json::from_str(g.get()).ok())
            .unwrap_or_default();
        let mut changed = false;
        let mut geometry_texts: Vec<std::borrow::Cow<str>> = Vec::with_capacity(geometries.len());
        for (gi, g) in geometries.iter().enumerate() {
            match self.geometry(object, id, gi as u32, g, vertices, sink, line)? {
                Some(text) => {
                    changed = true;
                    geometry_texts.push(std::borrow::Cow::Owned(text));
                }
                None => geometry_texts.push(std::borrow::Cow::Borrowed(g.get())),
            }
        }
        if changed {
            out.set("geometry", format!("[{}]", geometry_texts.join(",")));
        }

        // the object's mean over its baked surfaces
        if let Some(mean) = self.targets.light.object_mean[object as usize] {
            let value = number(mean, ATTRIBUTE_DECIMALS);
            let attributes: Option<Members> = match members.get("attributes") {
                Some(raw) => match serde_json::from_str(raw.get()) {
                    Ok(a) => Some(a),
                    Err(_) => {
                        self.report.notes.push(format!(
                            "{}: object {id}: attributes are not a JSON object; no {ATTRIBUTE}",
                            self.place(line)
                        ));
                        None
                    }
                },
                None => Some(Members(Vec::new())),
            };
            if let Some(attributes) = attributes {
                let mut a = ObjectText::raw(&attributes);
                if a.set(ATTRIBUTE, value) {
                    self.report.replaced_attributes += 1;
                }
                out.set("attributes", a.text());
                self.report.object_attributes += 1;
                changed = true;
            }
        }
        Ok(changed.then(|| out.text()))
    }

    /// One geometry with its light, or `None` when none of its polygons is
    /// in the scene (copied unchanged).
    #[allow(clippy::too_many_arguments)] // one geometry's full context; a struct would only rename it
    fn geometry(
        &mut self,
        object: u32,
        id: &str,
        index: u32,
        raw: &RawValue,
        vertices: &[DVec3],
        sink: &mut TextureSink,
        line: Option<u64>,
    ) -> Result<Option<String>, WriteBackError> {
        let Ok(head) = serde_json::from_str::<GeometryHead>(raw.get()) else {
            return Ok(None);
        };
        let shape = match head.kind.as_deref() {
            Some("MultiSurface" | "CompositeSurface") => Shape::Surfaces,
            Some("Solid") => Shape::Solid,
            Some("MultiSolid" | "CompositeSolid") => Shape::Solids,
            Some("GeometryInstance") => {
                self.report.instances += 1;
                return Ok(None);
            }
            _ => return Ok(None),
        };
        let Some(boundaries) = head
            .boundaries
            .and_then(|b| serde_json::from_str::<Value>(b.get()).ok())
        else {
            return Ok(None);
        };
        let Some(nested) = polygons_of(&boundaries, shape) else {
            return Ok(None);
        };
        let scene_polygon = |p: &PolygonRef| {
            let key = (object, skylit_read::cityjson_source(index, p.exterior?));
            self.targets.polygons.get(&key).copied()
        };
        if !nested
            .iter()
            .flatten()
            .flatten()
            .any(|p| scene_polygon(p).is_some())
        {
            return Ok(None);
        }
        let Ok(members) = serde_json::from_str::<Members>(raw.get()) else {
            return Ok(None);
        };
        let mut out = ObjectText::raw(&members);
        let light = self.targets.light;

        // texture values nested like the boundaries
        let mut textured = 0usize;
        let mut rings = 0usize;
        let mut polygon_value = |p: &PolygonRef, sink: &mut TextureSink| -> String {
            let Some(pi) = scene_polygon(p) else {
                return "[[null]]".into();
            };
            let Some(texture) = light
                .page_of(pi)
                .and_then(|page| sink.page_texture.get(page as usize).copied().flatten())
            else {
                return "[[null]]".into();
            };
            // every vertex of every ring, the closing repeat included
            let mut uv = Vec::with_capacity(p.rings.len());
            for ring in p.rings {
                let Some(ring) = ring.as_array() else {
                    return "[[null]]".into();
                };
                let mut st = Vec::with_capacity(ring.len());
                for v in ring {
                    let Some(point) = v.as_u64().and_then(|i| vertices.get(i as usize)) else {
                        return "[[null]]".into();
                    };
                    let Some(c) = light.texture_coordinates(pi, *point) else {
                        return "[[null]]".into();
                    };
                    st.push(c);
                }
                uv.push(st);
            }
            let mut s = String::from("[");
            for (r, st) in uv.iter().enumerate() {
                if r > 0 {
                    s.push(',');
                }
                s.push('[');
                s.push_str(&texture.to_string());
                for &c in st {
                    s.push(',');
                    s.push_str(&sink.push(c).to_string());
                }
                s.push(']');
            }
            s.push(']');
            textured += 1;
            rings += uv.len();
            s
        };
        let mut values = String::from("[");
        for (k, solid) in nested.iter().enumerate() {
            if k > 0 {
                values.push(',');
            }
            if matches!(shape, Shape::Solids) {
                values.push('[');
            }
            for (s, shell) in solid.iter().enumerate() {
                if s > 0 {
                    values.push(',');
                }
                if !matches!(shape, Shape::Surfaces) {
                    values.push('[');
                }
                for (i, p) in shell.iter().enumerate() {
                    if i > 0 {
                        values.push(',');
                    }
                    values.push_str(&polygon_value(p, sink));
                }
                if !matches!(shape, Shape::Surfaces) {
                    values.push(']');
                }
            }
            if matches!(shape, Shape::Solids) {
                values.push(']');
            }
        }
        values.push(']');
        let texture: Members = match members.get("texture") {
            Some(raw) => serde_json::from_str(raw.get()).unwrap_or(Members(Vec::new())),
            None => Members(Vec::new()),
        };
        if textured > 0 || texture.get(self.theme).is_some() {
            if texture.get(self.theme).is_some() {
                return Err(WriteBackError::Unsupported {
                    file: self.file.clone(),
                    message: format!(
                        "{}object {id}: geometry {index} already has a texture of theme '{}' \
                         (a second bake would add a second one; --light-theme names another)",
                        line.map_or(String::new(), |l| format!("line {l}: ")),
                        self.theme
                    ),
                });
            }
            let mut t = ObjectText::raw(&texture);
            t.set(self.theme, format!("{{\"values\":{values}}}"));
            out.set("texture", t.text());
            self.report.polygons += textured;
            self.report.rings += rings;
        }

        // the semantic surfaces: each the mean of the scene surface its polygons became
        if let Some(semantics) = members
            .get("semantics")
            .and_then(|raw| serde_json::from_str::<Members>(raw.get()).ok())
        {
            let surfaces: Vec<&RawValue> = semantics
                .get("surfaces")
                .and_then(|s| serde_json::from_str(s.get()).ok())
                .unwrap_or_default();
            let values: Option<Value> = semantics
                .get("values")
                .and_then(|v| serde_json::from_str(v.get()).ok());
            let mut mean: Vec<Option<f64>> = vec![None; surfaces.len()];
            for p in nested.iter().flatten().flatten() {
                let (Some(pi), Some(s)) = (
                    scene_polygon(p),
                    semantic_of(values.as_ref(), shape, p.at).filter(|_| p.exterior.is_some()),
                ) else {
                    continue;
                };
                let surface = light.scene.polygons[pi as usize].surface;
                if let Some(slot) = mean.get_mut(s) {
                    if slot.is_none() {
                        *slot = light.surface_mean[surface as usize];
                    }
                }
            }
            if mean.iter().any(Option::is_some) {
                let mut texts = Vec::with_capacity(surfaces.len());
                for (s, raw) in surfaces.iter().enumerate() {
                    let parsed = serde_json::from_str::<Members>(raw.get());
                    match (mean[s], parsed) {
                        (Some(m), Ok(members)) => {
                            let mut t = ObjectText::raw(&members);
                            if t.set(ATTRIBUTE, number(m, ATTRIBUTE_DECIMALS)) {
                                self.report.replaced_attributes += 1;
                            }
                            self.report.surface_attributes += 1;
                            texts.push(t.text());
                        }
                        _ => texts.push(raw.get().to_string()),
                    }
                }
                let mut sem = ObjectText::raw(&semantics);
                sem.set("surfaces", format!("[{}]", texts.join(",")));
                out.set("semantics", sem.text());
            }
        }
        Ok(Some(out.text()))
    }
}

/// `version` as written ("" when missing).
fn version(top: &Members) -> String {
    top.get("version")
        .and_then(|v| serde_json::from_str::<Value>(v.get()).ok())
        .map(|v| match v {
            Value::String(s) => s,
            other => other.to_string(),
        })
        .unwrap_or_default()
}

/// `transform`: real = vertex * scale + translate.
#[derive(Deserialize)]
struct Transform {
    scale: [f64; 3],
    translate: [f64; 3],
}

fn transform(raw: Option<&RawValue>) -> Option<Transform> {
    serde_json::from_str(raw?.get()).ok()
}

/// Real vertices, as the reader computes them (`vertex * scale +
/// translate`), so that texture coordinates are taken at the very points
/// the bake saw.
fn real_vertices(raw: Option<&RawValue>, transform: Option<&Transform>) -> Vec<DVec3> {
    let vertices: Vec<[f64; 3]> = raw
        .and_then(|r| serde_json::from_str(r.get()).ok())
        .unwrap_or_default();
    match transform {
        Some(t) => {
            let s = DVec3::from_array(t.scale);
            let o = DVec3::from_array(t.translate);
            vertices
                .into_iter()
                .map(|v| DVec3::from_array(v) * s + o)
                .collect()
        }
        None => vertices.into_iter().map(DVec3::from_array).collect(),
    }
}

/// How many textures and texture vertices an appearance has.
fn appearance_counts(appearance: Option<&Members>) -> (usize, usize) {
    let count = |key: &str| {
        appearance
            .and_then(|a| a.get(key))
            .and_then(|raw| serde_json::from_str::<Vec<&RawValue>>(raw.get()).ok())
            .map_or(0, |v| v.len())
    };
    (count("textures"), count("vertices-texture"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_deterministic() {
        assert_eq!(number(0.5, 7), "0.5");
        assert_eq!(number(1.0, 7), "1");
        assert_eq!(number(-0.000_000_01, 7), "0");
        assert_eq!(number(0.123_456_789, 7), "0.1234568");
        assert_eq!(number(f64::NAN, 7), "0");
    }

    #[test]
    fn members_keep_their_order_and_text() {
        let text = r#"{"b": [1, 2], "a": {"x": 1}, "b2": "é"}"#;
        let m: Members = serde_json::from_str(text).unwrap();
        let keys: Vec<&str> = m.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "b2"]);
        assert_eq!(m.get("b").unwrap().get(), "[1, 2]");
        let mut o = ObjectText::raw(&m);
        assert!(o.set("a", "2".into()));
        assert!(!o.set("c", "3".into()));
        assert_eq!(o.text(), r#"{"b":[1, 2],"a":2,"b2":"é","c":3}"#);
    }

    #[test]
    fn solids_count_exterior_shell_polygons_only() {
        let b: Value =
            serde_json::from_str("[[[[[0,1,2]],[[2,1,3]]],[[[4,5,6]]]],[[[[7,8,9]]]]]").unwrap();
        let nested = polygons_of(&b, Shape::Solids).unwrap();
        let ext: Vec<Option<u32>> = nested
            .iter()
            .flatten()
            .flatten()
            .map(|p| p.exterior)
            .collect();
        assert_eq!(ext, [Some(0), Some(1), None, Some(2)]);
        assert!(polygons_of(&serde_json::json!([0, 1]), Shape::Solid).is_none());
    }
}
