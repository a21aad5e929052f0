//! A streamed copy of a CityGML file (1.0, 2.0, 3.0) with the light
//! inserted (ADR 0014). Two passes over the input text, neither holding
//! the document:
//!
//! 1. **Scan** (XML events): every gml:id (as a 64-bit hash, to find
//!    duplicates and free names), the baked polygons (found by
//!    [`skylit_scene::ScenePolygon::source`], the byte offset past their
//!    start tag) with their rings' coordinates turned into light-map
//!    coordinates at once, the insertion point of the generic attribute
//!    in every baked surface and object (before its first child that the
//!    schema puts after generic attributes), and the end of the root's
//!    last member (where the appearance goes).
//! 2. **Copy** (bytes): the input's bytes to the output, with the
//!    insertions at their offsets; nothing else changes.
//!
//! What is held: per textured ring its coordinates (two f64 a vertex,
//! written as text only at the end) and per id 8 bytes.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::{BufRead, Read, Write};
use std::path::Path;

use glam::DVec3;
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;
use quick_xml::NsReader;

use super::{xml_escape, Light, WriteBackError, ATTRIBUTE};

/// What the copy did, for the summary.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CityGmlReport {
    /// CityGML version of the input ("1.0", "2.0", "3.0").
    pub version: String,
    /// Polygons that got texture coordinates.
    pub polygons: usize,
    /// Rings that got texture coordinates.
    pub rings: usize,
    /// Polygons given a gml:id because they had none.
    pub polygon_ids_added: usize,
    /// Rings given a gml:id because they had none.
    pub ring_ids_added: usize,
    /// Surfaces that got the attribute.
    pub surface_attributes: usize,
    /// City objects that got the attribute.
    pub object_attributes: usize,
    /// Polygons written once although the scene holds them more than
    /// once (xlink-shared, implicit geometry templates).
    pub shared_polygons: usize,
    /// Problems that left something out, one line each (file:line: what).
    pub notes: Vec<String>,
}

/// The namespaces the inserted elements use, by CityGML version.
struct Names {
    version: u8,
    gml: &'static str,
    app: &'static str,
    gen: &'static str,
    core: &'static str,
}

impl Names {
    fn of(version: u8) -> Names {
        match version {
            1 => Names {
                version,
                gml: "http://www.opengis.net/gml",
                app: "http://www.opengis.net/citygml/appearance/1.0",
                gen: "http://www.opengis.net/citygml/generics/1.0",
                core: "http://www.opengis.net/citygml/1.0",
            },
            3 => Names {
                version,
                gml: "http://www.opengis.net/gml/3.2",
                app: "http://www.opengis.net/citygml/appearance/3.0",
                gen: "http://www.opengis.net/citygml/generics/3.0",
                core: "http://www.opengis.net/citygml/3.0",
            },
            _ => Names {
                version: 2,
                gml: "http://www.opengis.net/gml",
                app: "http://www.opengis.net/citygml/appearance/2.0",
                gen: "http://www.opengis.net/citygml/generics/2.0",
                core: "http://www.opengis.net/citygml/2.0",
            },
        }
    }

    /// The generic attribute element with `value`.
    fn attribute(&self, value: f64) -> String {
        if self.version == 3 {
            format!(
                "<core:genericAttribute xmlns:core=\"{}\" xmlns:gen=\"{}\"><gen:DoubleAttribute>\
                 <gen:name>{ATTRIBUTE}</gen:name><gen:value>{value:.9}</gen:value>\
                 </gen:DoubleAttribute></core:genericAttribute>",
                self.core, self.gen
            )
        } else {
            format!(
                "<gen:doubleAttribute xmlns:gen=\"{}\" name=\"{ATTRIBUTE}\">\
                 <gen:value>{value:.9}</gen:value></gen:doubleAttribute>",
                self.gen
            )
        }
    }

    /// May `(namespace, local)` stand before the generic attributes of a
    /// city object? (The schema's order: GML's own properties, the
    /// lifespan, external references, … appearances; then the generic
    /// attributes; then the object's own properties and geometry.)
    fn precedes_attributes(&self, ns: &[u8], local: &[u8]) -> bool {
        if ns == self.gml.as_bytes() {
            return true;
        }
        let core = ns == self.core.as_bytes();
        let before_v2: &[&[u8]] = &[
            b"creationDate",
            b"terminationDate",
            b"externalReference",
            b"generalizesTo",
            b"relativeToTerrain",
            b"relativeToWater",
        ];
        if self.version == 3 {
            let also: &[&[u8]] = &[
                b"validFrom",
                b"validTo",
                b"adeOfAbstractFeatureWithLifespan",
                b"relatedTo",
                b"appearance",
                b"genericAttribute",
            ];
            core && (before_v2.contains(&local) || also.contains(&local))
        } else {
            (core && before_v2.contains(&local))
                || (ns == self.app.as_bytes() && local == b"appearance")
                || ns == self.gen.as_bytes()
        }
    }
}

/// A ring found in pass 1.
struct RingOut {
    /// Its gml:id, or `None` until one is given.
    id: Option<String>,
    /// Where ` gml:id="…"` goes (before the start tag's `>`).
    id_at: u64,
    /// s, t per vertex as written (closing vertex included).
    st: Vec<[f64; 2]>,
}

/// A textured polygon found in pass 1.
struct PolygonOut {
    id: Option<String>,
    id_at: u64,
    /// The element's prefix for `gml:id` (`None`: GML is its default namespace).
    gml_prefix: Option<String>,
    page: u32,
    rings: Vec<RingOut>,
    line: u64,
}

/// What is inserted at an offset.
enum Insert {
    Text(String),
    /// The whole appearance member.
    Appearance,
}

/// An open element in pass 1.
#[derive(Default)]
struct Frame {
    /// Where the attribute goes, once known, and its value.
    attribute: Option<(f64, Option<u64>)>,
    /// This element is a textured polygon (index into the polygon list).
    polygon: Option<usize>,
    /// This is a ring of the open polygon.
    ring: bool,
    /// Coordinates are collected (posList, pos, coordinates).
    coords: bool,
    /// srsDimension in force.
    srs_dim: Option<usize>,
    /// `gml:coordinates` separators (decimal, cs, ts).
    gml2: Option<(char, char, char)>,
}

/// Writes `input` with the light of `light` into `out`: the appearance
/// of theme `theme` with one ParameterizedTexture per light-map page
/// (`page_uris[i]` relative to the output), texture coordinates per
/// ring, and the mean sky view per surface and object. `input_index` is
/// the input's index in the scene.
pub fn write_citygml(
    input: &Path,
    input_index: u32,
    light: &Light,
    page_uris: &[String],
    theme: &str,
    out: &mut dyn Write,
) -> Result<CityGmlReport, WriteBackError> {
    let scan = scan(input, input_index, light, theme)?;
    let Scan {
        names,
        mut polygons,
        mut inserts,
        mut report,
        ids,
        duplicates,
    } = scan;

    // targets whose ids are not unique are left out: a texture must name one ring
    polygons.retain(|p| {
        let dup = p.id.as_ref().filter(|id| duplicates.contains(&hash(id)));
        let dup_ring = p
            .rings
            .iter()
            .filter_map(|r| r.id.as_ref())
            .find(|id| duplicates.contains(&hash(id)));
        match dup.or(dup_ring) {
            Some(id) => {
                report.notes.push(format!(
                    "{}:{}: gml:id '{}' is not unique; the polygon is not textured",
                    input.display(),
                    p.line,
                    id
                ));
                false
            }
            None => true,
        }
    });

    // fresh ids where a target has none
    let mut taken: HashSet<u64> = ids;
    let mut counter = 0u64;
    let mut fresh = |stem: &str| loop {
        counter += 1;
        let id = format!("skylit-{stem}{counter}");
        if taken.insert(hash(&id)) {
            return id;
        }
    };
    for p in &mut polygons {
        let attr = |id: &str| match &p.gml_prefix {
            Some(prefix) => format!(" {prefix}:id=\"{id}\""),
            None => format!(" xmlns:skylitgml=\"{}\" skylitgml:id=\"{id}\"", names.gml),
        };
        if p.id.is_none() {
            let id = fresh("p");
            inserts.push((p.id_at, Insert::Text(attr(&id))));
            p.id = Some(id);
            report.polygon_ids_added += 1;
        }
        for r in &mut p.rings {
            if r.id.is_none() {
                let id = fresh("r");
                inserts.push((r.id_at, Insert::Text(attr(&id))));
                r.id = Some(id);
                report.ring_ids_added += 1;
            }
        }
        report.polygons += 1;
        report.rings += p.rings.len();
    }

    // pass 2: the bytes with the insertions
    inserts.sort_by_key(|(at, _)| *at);
    let io = |source| WriteBackError::Io {
        file: input.to_path_buf(),
        source,
    };
    let mut src = skylit_read::open_text(input).map_err(|e| WriteBackError::Unsupported {
        file: input.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut at = 0u64;
    for (offset, insert) in &inserts {
        copy_exact(&mut src, out, offset - at).map_err(io)?;
        at = *offset;
        match insert {
            Insert::Text(t) => out.write_all(t.as_bytes()).map_err(io)?,
            Insert::Appearance => {
                write_appearance(out, &names, &polygons, page_uris, theme).map_err(io)?
            }
        }
    }
    std::io::copy(&mut src, out).map_err(io)?;
    Ok(report)
}

/// Copies exactly `n` bytes.
fn copy_exact(src: &mut dyn BufRead, out: &mut dyn Write, n: u64) -> std::io::Result<()> {
    let copied = std::io::copy(&mut src.take(n), out)?;
    if copied != n {
        return Err(std::io::Error::new(
            std::io::ErrorKind::UnexpectedEof,
            "the input changed while it was copied",
        ));
    }
    Ok(())
}

/// The appearance member: one ParameterizedTexture per page, one target
/// per polygon, one coordinate list per ring.
fn write_appearance(
    out: &mut dyn Write,
    names: &Names,
    polygons: &[PolygonOut],
    page_uris: &[String],
    theme: &str,
) -> std::io::Result<()> {
    let mut by_page: BTreeMap<u32, Vec<&PolygonOut>> = BTreeMap::new();
    for p in polygons {
        by_page.entry(p.page).or_default().push(p);
    }
    let v3 = names.version == 3;
    let (member, member_ns, data) = if v3 {
        (
            "core:appearanceMember",
            ("core", names.core),
            "app:surfaceData",
        )
    } else {
        (
            "app:appearanceMember",
            ("app", names.app),
            "app:surfaceDataMember",
        )
    };
    write!(out, "\n<{member} xmlns:{}=\"{}\"", member_ns.0, member_ns.1)?;
    if v3 {
        write!(out, " xmlns:app=\"{}\"", names.app)?;
    }
    write!(
        out,
        "><app:Appearance><app:theme>{}</app:theme>",
        xml_escape(theme)
    )?;
    let coords = |out: &mut dyn Write, st: &[[f64; 2]]| -> std::io::Result<()> {
        for (i, [s, t]) in st.iter().enumerate() {
            if i > 0 {
                out.write_all(b" ")?;
            }
            write!(out, "{s:.6} {t:.6}")?;
        }
        Ok(())
    };
    for (page, list) in by_page {
        let uri = page_uris
            .get(page as usize)
            .map(String::as_str)
            .unwrap_or("");
        write!(
            out,
            "\n<{data}><app:ParameterizedTexture><app:imageURI>{}</app:imageURI>\
             <app:mimeType>image/png</app:mimeType>",
            xml_escape(uri)
        )?;
        for p in list {
            let pid = p.id.as_deref().unwrap_or_default();
            if v3 {
                write!(
                    out,
                    "\n<app:textureParameterization><app:TextureAssociation><app:target>#{}</app:target>\
                     <app:textureParameterization><app:TexCoordList>",
                    xml_escape(pid)
                )?;
                for r in &p.rings {
                    out.write_all(b"<app:textureCoordinates>")?;
                    coords(out, &r.st)?;
                    out.write_all(b"</app:textureCoordinates>")?;
                }
                for r in &p.rings {
                    let rid = r.id.as_deref().unwrap_or_default();
                    write!(out, "<app:ring>#{}</app:ring>", xml_escape(rid))?;
                }
                out.write_all(
                    b"</app:TexCoordList></app:textureParameterization></app:TextureAssociation></app:textureParameterization>",
                )?;
            } else {
                write!(
                    out,
                    "\n<app:target uri=\"#{}\"><app:TexCoordList>",
                    xml_escape(pid)
                )?;
                for r in &p.rings {
                    let rid = r.id.as_deref().unwrap_or_default();
                    write!(
                        out,
                        "<app:textureCoordinates ring=\"#{}\">",
                        xml_escape(rid)
                    )?;
                    coords(out, &r.st)?;
                    out.write_all(b"</app:textureCoordinates>")?;
                }
                out.write_all(b"</app:TexCoordList></app:target>")?;
            }
        }
        let data_end = if v3 {
            "</app:ParameterizedTexture></app:surfaceData>"
        } else {
            "</app:ParameterizedTexture></app:surfaceDataMember>"
        };
        out.write_all(data_end.as_bytes())?;
    }
    write!(out, "</app:Appearance></{member}>")
}

/// What pass 1 found.
struct Scan {
    names: Names,
    polygons: Vec<PolygonOut>,
    inserts: Vec<(u64, Insert)>,
    report: CityGmlReport,
    /// Hashes of every gml:id.
    ids: HashSet<u64>,
    /// Hashes of the ids seen more than once.
    duplicates: HashSet<u64>,
}

/// FNV-1a of an id: 8 bytes per id instead of the string (a collision
/// only makes a fresh id skip one more name, or a unique id look shared).
fn hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Pass 1 over the XML events.
fn scan(
    input: &Path,
    input_index: u32,
    light: &Light,
    theme: &str,
) -> Result<Scan, WriteBackError> {
    let scene = light.scene;
    let file = || input.to_path_buf();

    // the scene's polygons, surfaces and objects of this input, by where and what they are
    let in_input = |object: u32| scene.objects[object as usize].input == input_index;
    let mut polygon_at: HashMap<u64, u32> = HashMap::new();
    let mut shared = 0usize;
    for (pi, p) in scene.polygons.iter().enumerate() {
        let surface = &scene.surfaces[p.surface as usize];
        let (Some(source), true) = (p.source, in_input(surface.object)) else {
            continue;
        };
        if light.page_of(pi as u32).is_none() {
            continue;
        }
        // the first use keeps it: one coordinate list per ring
        match polygon_at.entry(source) {
            std::collections::hash_map::Entry::Occupied(_) => shared += 1,
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(pi as u32);
            }
        }
    }
    let surface_by_id: HashMap<&str, u32> = scene
        .surfaces
        .iter()
        .enumerate()
        .filter(|(si, s)| in_input(s.object) && light.surface_mean[*si].is_some())
        .filter_map(|(si, s)| Some((s.id.as_deref()?, si as u32)))
        .collect();
    let object_by_id: HashMap<&str, u32> = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(oi, o)| o.input == input_index && light.object_mean[*oi].is_some())
        .map(|(oi, o)| (o.id.as_str(), oi as u32))
        .collect();

    let stream = skylit_read::open_text(input).map_err(|e| WriteBackError::Unsupported {
        file: file(),
        message: e.to_string(),
    })?;
    let mut reader = NsReader::from_reader(stream);
    {
        let config = reader.config_mut();
        config.check_end_names = true;
        config.expand_empty_elements = false;
        config.trim_text_start = true;
        config.trim_text_end = false;
    }

    let mut names = Names::of(2);
    let mut version_known = false;
    let mut polygons: Vec<PolygonOut> = Vec::new();
    let mut inserts: Vec<(u64, Insert)> = Vec::new();
    let mut report = CityGmlReport {
        shared_polygons: shared,
        ..CityGmlReport::default()
    };
    let mut ids: HashSet<u64> = HashSet::new();
    let mut duplicates: HashSet<u64> = HashSet::new();
    let mut frames: Vec<Frame> = Vec::new();
    let mut text = String::new();
    let mut last_member_end: Option<u64> = None;
    let mut root_end: Option<u64> = None;
    let mut in_theme = false;
    let mut seen_polygons: HashSet<u64> = HashSet::new();
    let mut buf = Vec::new();
    let mut last_end = 0u64;
    let mut newlines = 0u64;
    let mut counted_to = 0u64;
    let malformed = |line: u64, message: String| WriteBackError::Malformed {
        file: file(),
        line,
        message,
    };

    loop {
        buf.clear();
        let before = last_end;
        let event = reader.read_event_into(&mut buf);
        let after = reader.buffer_position();
        // lines: count the newlines of every event's bytes as they pass
        let line_of = |newlines: u64| newlines + 1;
        let event = match event {
            Ok(x) => x,
            Err(e) => {
                return Err(malformed(
                    line_of(newlines) + line_in(input, counted_to, reader.error_position()),
                    e.to_string(),
                ))
            }
        };
        let bytes_nl = match &event {
            Event::Start(e) | Event::Empty(e) => memchr::memchr_iter(b'\n', e.as_bytes()).count(),
            Event::Text(t) => memchr::memchr_iter(b'\n', t.as_bytes()).count(),
            Event::Comment(t) => memchr::memchr_iter(b'\n', t.as_bytes()).count(),
            _ => 0,
        } as u64;
        let line = newlines + 1;
        match event {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let empty = matches!(event, Event::Empty(_));
                let ns_bytes: Vec<u8> = match reader.resolver().resolve_element(e.name()).0 {
                    ResolveResult::Bound(n) => n.into_inner().as_bytes().to_vec(),
                    _ => Vec::new(),
                };
                let local = e.local_name().into_inner().as_bytes().to_vec();
                if !version_known {
                    if let Some(v) = citygml_version(&ns_bytes) {
                        names = Names::of(v);
                        version_known = true;
                    }
                }
                // the parent's attribute goes before this child unless the schema puts it first
                if let Some(parent) = frames.last_mut() {
                    if let Some((_, at @ None)) = parent.attribute.as_mut() {
                        if !names.precedes_attributes(&ns_bytes, &local) {
                            *at = Some(before);
                        }
                    }
                }
                let mut frame = Frame {
                    srs_dim: frames.last().and_then(|f| f.srs_dim),
                    ..Frame::default()
                };
                let mut id = None;
                for attr in e.attributes().with_checks(false).flatten() {
                    // as the reader takes them: by local name
                    match attr.key.local_name().into_inner() {
                        "id" => id = Some(attribute_value(&attr.value)),
                        "srsDimension" => frame.srs_dim = attr.value.trim().parse().ok(),
                        _ => {}
                    }
                }
                if let Some(id) = &id {
                    let h = hash(id);
                    if !ids.insert(h) {
                        duplicates.insert(h);
                    }
                    let mean = object_by_id
                        .get(id.as_str())
                        .and_then(|&o| light.object_mean[o as usize])
                        .map(|m| (m, true))
                        .or_else(|| {
                            surface_by_id
                                .get(id.as_str())
                                .and_then(|&s| light.surface_mean[s as usize])
                                .map(|m| (m, false))
                        });
                    if let (Some((mean, object)), false) = (mean, empty) {
                        frame.attribute = Some((mean, None));
                        if object {
                            report.object_attributes += 1;
                        } else {
                            report.surface_attributes += 1;
                        }
                    }
                }
                let is_gml = ns_bytes.starts_with(b"http://www.opengis.net/gml");
                let parent_polygon = frames.iter().rev().find_map(|f| f.polygon);
                let in_ring = frames.last().is_some_and(|f| f.ring);
                match local.as_slice() {
                    b"Polygon"
                        if is_gml
                            && !empty
                            && polygon_at.contains_key(&after)
                            && seen_polygons.insert(after) =>
                    {
                        let pi = polygon_at[&after];
                        frame.polygon = Some(polygons.len());
                        polygons.push(PolygonOut {
                            id: id.clone(),
                            id_at: after - 1,
                            gml_prefix: prefix_of(e),
                            page: light.page_of(pi).unwrap_or(0),
                            rings: Vec::new(),
                            line,
                        });
                    }
                    b"LinearRing" if is_gml && !empty => {
                        if let Some(pi) = parent_polygon {
                            let direct =
                                frames.len() >= 2 && frames[frames.len() - 2].polygon == Some(pi);
                            if direct {
                                frame.ring = true;
                                polygons[pi].rings.push(RingOut {
                                    id: id.clone(),
                                    id_at: after - 1,
                                    st: Vec::new(),
                                });
                            }
                        }
                    }
                    b"posList" | b"pos" | b"coordinates" if is_gml && in_ring => {
                        frame.coords = true;
                        if local.as_slice() == b"coordinates" {
                            frame.gml2 = Some(gml2_syntax(e));
                        }
                        text.clear();
                    }
                    b"theme"
                        if ns_bytes.starts_with(b"http://www.opengis.net/citygml/appearance") =>
                    {
                        in_theme = true;
                        text.clear();
                    }
                    _ => {}
                }
                if empty {
                    // an empty element closes at once
                    if frames.len() == 1 {
                        last_member_end = Some(after);
                    }
                } else {
                    frames.push(frame);
                }
            }
            Event::Text(ref t) => {
                let collecting = in_theme || frames.last().is_some_and(|f| f.coords);
                if collecting {
                    text.push_str(t);
                }
            }
            Event::GeneralRef(_) => text.push(' '),
            Event::End(_) => {
                let Some(frame) = frames.pop() else {
                    return Err(malformed(line, "an end tag without a start".into()));
                };
                if in_theme {
                    in_theme = false;
                    if text.trim() == theme {
                        return Err(WriteBackError::Unsupported {
                            file: file(),
                            message: format!(
                                "line {line}: the model already has an appearance of theme '{theme}'; \
                                 choose another name with --theme"
                            ),
                        });
                    }
                }
                if frame.coords {
                    let pi = frames.iter().rev().find_map(|f| f.polygon);
                    let scene_pi = pi.map(|pi| {
                        let source = polygons_source(&polygon_at, &polygons, pi);
                        (pi, source)
                    });
                    if let Some((pi, Some(scene_pi))) = scene_pi {
                        let points = parse_points(&text, frame.srs_dim, frame.gml2);
                        let ring = polygons[pi].rings.last_mut();
                        if let (Some(ring), Ok(points)) = (ring, points) {
                            for p in points {
                                if let Some(st) = light.texture_coordinates(scene_pi, p) {
                                    ring.st.push(st);
                                }
                            }
                        }
                    }
                    text.clear();
                }
                if let Some((value, at)) = frame.attribute {
                    inserts.push((at.unwrap_or(before), Insert::Text(names.attribute(value))));
                }
                match frames.len() {
                    0 => root_end = Some(before),
                    1 => last_member_end = Some(after),
                    _ => {}
                }
            }
            Event::Eof => break,
            _ => {}
        }
        newlines += bytes_nl;
        counted_to = after;
        last_end = after;
    }

    // rings without coordinates (or with a count that does not match) are left out
    for p in &mut polygons {
        p.rings.retain(|r| r.st.len() >= 3);
    }
    polygons.retain(|p| !p.rings.is_empty());

    let Some(root_end) = root_end else {
        return Err(WriteBackError::Unsupported {
            file: file(),
            message: "the document has no root element".into(),
        });
    };
    if !version_known {
        return Err(WriteBackError::Unsupported {
            file: file(),
            message: "no CityGML namespace (1.0, 2.0 or 3.0) found".into(),
        });
    }
    inserts.push((
        last_member_end.unwrap_or(root_end).min(root_end),
        Insert::Appearance,
    ));
    report.version = format!("{}.0", names.version);
    Ok(Scan {
        names,
        polygons,
        inserts,
        report: CityGmlReport { ..report },
        ids,
        duplicates,
    })
}

/// The scene polygon a textured polygon stands for.
fn polygons_source(
    polygon_at: &HashMap<u64, u32>,
    polygons: &[PolygonOut],
    pi: usize,
) -> Option<u32> {
    // the polygon's offset is its id_at + 1 (the byte past '>')
    polygon_at.get(&(polygons[pi].id_at + 1)).copied()
}

/// The line of `offset` when the parser failed: newlines between the last
/// counted event and the error.
fn line_in(input: &Path, from: u64, offset: u64) -> u64 {
    let Ok(mut s) = skylit_read::open_text(input) else {
        return 0;
    };
    if std::io::copy(&mut (&mut s).take(from), &mut std::io::sink()).is_err() {
        return 0;
    }
    let mut rest = Vec::new();
    if s.take(offset.saturating_sub(from))
        .read_to_end(&mut rest)
        .is_err()
    {
        return 0;
    }
    memchr::memchr_iter(b'\n', &rest).count() as u64
}

/// CityGML's major version from a namespace URI.
fn citygml_version(ns: &[u8]) -> Option<u8> {
    let ns = std::str::from_utf8(ns).ok()?;
    let rest = ns.strip_prefix("http://www.opengis.net/citygml/")?;
    match rest.rsplit('/').next()? {
        "1.0" => Some(1),
        "2.0" => Some(2),
        "3.0" => Some(3),
        _ => None,
    }
}

/// The element's namespace prefix, if any.
fn prefix_of(e: &BytesStart) -> Option<String> {
    e.name().prefix().map(|p| p.into_inner().to_string())
}

/// `gml:coordinates` separators: decimal, coordinate, tuple.
fn gml2_syntax(e: &BytesStart) -> (char, char, char) {
    let mut syntax = ('.', ',', ' ');
    for attr in e.attributes().with_checks(false).flatten() {
        let c = attribute_value(&attr.value).chars().next();
        match (attr.key.local_name().into_inner(), c) {
            ("decimal", Some(c)) => syntax.0 = c,
            ("cs", Some(c)) => syntax.1 = c,
            ("ts", Some(c)) => syntax.2 = c,
            _ => {}
        }
    }
    syntax
}

/// An attribute's value with its entity references expanded.
fn attribute_value(raw: &str) -> String {
    if raw.contains('&') {
        quick_xml::escape::unescape(raw)
            .map(|c| c.into_owned())
            .unwrap_or_else(|_| raw.to_string())
    } else {
        raw.to_string()
    }
}

/// The points of a coordinate text, as the reader takes them.
fn parse_points(
    text: &str,
    srs_dim: Option<usize>,
    gml2: Option<(char, char, char)>,
) -> Result<Vec<DVec3>, ()> {
    let mut numbers = Vec::new();
    let dim = match gml2 {
        Some((decimal, cs, ts)) => {
            let mut dim = 0;
            for tuple in text.split(|c: char| c == ts || (ts == ' ' && c.is_whitespace())) {
                let tuple = tuple.trim();
                if tuple.is_empty() {
                    continue;
                }
                let parts: Vec<&str> = tuple.split(cs).collect();
                dim = parts.len();
                for part in parts {
                    let part = part.trim().replace(decimal, ".");
                    numbers.push(part.parse::<f64>().map_err(|_| ())?);
                }
            }
            dim
        }
        None => {
            for token in text.split_ascii_whitespace() {
                numbers.push(token.parse::<f64>().map_err(|_| ())?);
            }
            match srs_dim {
                Some(d @ 2..=3) => d,
                _ if numbers.len() == 2 => 2,
                _ if !numbers.len().is_multiple_of(3) && numbers.len().is_multiple_of(2) => 2,
                _ => 3,
            }
        }
    };
    if dim < 2 || !numbers.len().is_multiple_of(dim) {
        return Err(());
    }
    Ok(numbers
        .chunks_exact(dim)
        .map(|c| DVec3::new(c[0], c[1], if dim == 3 { c[2] } else { 0.0 }))
        .collect())
}
