//! The event loop: one pass over the XML events with an explicit stack of
//! frames (no recursion), dispatching each element by namespace family and
//! local name. Geometry, objects and appearances have their own files, each
//! an `impl Parser` block.

use std::io::BufRead;

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

use super::appearance::AppState;
use super::lines::{count_newlines, line_column_of, LineCounting};
use super::names::{self, classify_ns, LodProperty, Ns};
use super::numbers::CoordinateSyntax;
use super::object::{CrossRefs, ObjectBuild};
use super::prescan;
use crate::crs::Crs;
use crate::diagnostics::{Diagnostic, Diagnostics, Level};
use crate::model::{Envelope, Format, Header, Lod, ModelSink};
use crate::open::Input;
use crate::{ReadError, ReadOptions, ReadReport};

/// Deepest element nesting the reader follows; deeper subtrees are skipped
/// with a diagnostic. Real CityGML nests about 20 levels.
pub(crate) const MAX_DEPTH: usize = 256;

/// Errors in a row at one position after which the reader gives up: the
/// XML parser cannot move on.
const MAX_STUCK_ERRORS: u32 = 8;

/// What an open element means to the reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    /// Descend, nothing to do here.
    Transparent,
    /// The CityModel (or the root of a document holding city objects).
    Root,
    /// `cityObjectMember` or a similar member outside any object.
    Member,
    /// A city object; its builder is on the object stack.
    Object,
    /// The root's `gml:boundedBy`.
    RootBoundedBy,
    /// The root's `gml:Envelope`.
    RootEnvelope,
    /// `gml:lowerCorner` / `gml:upperCorner` (or a `gml:pos` in the envelope).
    Corner,
    /// A TINRelief's or ReliefFeature's `lod` element.
    ReliefLod,
    /// A geometry aggregate (MultiSurface, Solid, …); may carry a gml:id.
    Aggregate,
    /// A `gml:Solid`: its `interior` shells are skipped.
    Solid,
    /// Polygon, Triangle, PolygonPatch, Rectangle.
    Polygon,
    /// `exterior` / `outerBoundaryIs` of a polygon.
    Exterior,
    /// `interior` / `innerBoundaryIs` of a polygon.
    Interior,
    /// A LinearRing of a polygon.
    Ring,
    /// Coordinates of a ring: `gml:posList`.
    PosList,
    /// One `gml:pos` of a ring.
    Pos,
    /// GML 2 `gml:coordinates` of a ring.
    Coordinates,
    /// ImplicitGeometry.
    Implicit,
    /// Its `transformationMatrix`.
    Matrix,
    /// Its `relativeGMLGeometry` / `relativeGeometry`.
    Relative,
    /// Its `referencePoint`.
    RefPoint,
    /// The `gml:pos` of the reference point.
    RefPos,
    /// An appearance element (see `appearance.rs`).
    App(super::appearance::AppRole),
}

/// One open element. The context fields are inherited by children.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    pub role: Role,
    /// LoD from the nearest `lodN…` property.
    pub lod: Option<Lod>,
    /// The thematic surface instance (index into the object's list).
    pub surface: Option<u32>,
    /// Inside a room, storey or other interior space.
    pub interior: bool,
    /// Inside an odd number of `OrientableSurface orientation="-"`.
    pub reversed: bool,
    /// `srsDimension` from this element or an ancestor.
    pub srs_dim: Option<u8>,
    /// Index of the geometry id range this element opened.
    pub geom: Option<u32>,
}

impl Frame {
    fn top() -> Frame {
        Frame {
            role: Role::Transparent,
            lod: None,
            surface: None,
            interior: false,
            reversed: false,
            srs_dim: None,
            geom: None,
        }
    }

    fn child(&self) -> Frame {
        Frame {
            role: Role::Transparent,
            geom: None,
            ..*self
        }
    }
}

/// The attributes the reader looks at, by local name (prefixes ignored).
#[derive(Debug, Default)]
pub(super) struct Attrs {
    pub id: Option<String>,
    pub href: Option<String>,
    pub srs_name: Option<String>,
    pub srs_dim: Option<u8>,
    pub reversed: bool,
    pub uri: Option<String>,
    pub ring: Option<String>,
    pub syntax: Option<CoordinateSyntax>,
}

/// The whole state of one read.
pub(super) struct Parser<'a> {
    pub input: &'a Input,
    pub options: &'a ReadOptions,
    pub sink: &'a mut dyn ModelSink,
    pub diags: Diagnostics,
    pub frames: Vec<Frame>,
    /// Depth of a subtree being skipped (0: not skipping).
    pub skip_depth: u32,
    /// Open city objects, innermost last.
    pub objects: Vec<ObjectBuild>,
    pub cross: CrossRefs,
    pub app: AppState,
    /// Text of the element being collected.
    pub text: String,
    pub collecting: bool,
    /// GML 2 coordinate separators of the open `gml:coordinates`.
    pub syntax: CoordinateSyntax,
    /// Line of the current element's start.
    pub line: u32,
    /// Byte offset just past the current start tag (its `>`) in the
    /// decompressed input: where [`crate::Polygon::source`] points.
    pub tag_end: u64,
    // header
    pub header_sent: bool,
    pub version: Option<u8>,
    pub first_srs: Option<String>,
    pub envelope_corners: Vec<f64>,
    pub root_envelope: Option<Envelope>,
    pub saw_citygml: bool,
    // counts
    pub emitted: u64,
    pub anon: u64,
    /// Namespace declarations in scope.
    scopes: Scopes,
    /// First error of the object being read, if it broke.
    pub broken_reason: Option<String>,
}

/// Reads a CityGML input into `sink`.
pub(crate) fn read_citygml(
    input: &Input,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    let io_err = |source| ReadError::Io {
        file: input.ctx.file.clone().into(),
        source,
    };
    // first look: which ids are referenced, are there appearances
    let cap = crate::limits::Cap::WithoutMarkup(options.limits.max_text_bytes);
    let scan = prescan::scan(input.open_capped(cap).map_err(io_err)?).map_err(io_err)?;
    let mut parser = Parser::new(input, options, sink, scan);
    let stream = input.open_capped(cap).map_err(io_err)?;
    parser.run(stream)
}

impl<'a> Parser<'a> {
    fn new(
        input: &'a Input,
        options: &'a ReadOptions,
        sink: &'a mut dyn ModelSink,
        scan: prescan::RefScan,
    ) -> Self {
        let track = scan.has_appearance;
        Parser {
            input,
            options,
            sink,
            diags: Diagnostics::default(),
            frames: Vec::with_capacity(64),
            skip_depth: 0,
            objects: Vec::new(),
            cross: CrossRefs::new(scan.refs, scan.defined),
            app: AppState::new(options.theme.clone(), track),
            text: String::new(),
            collecting: false,
            syntax: CoordinateSyntax::default(),
            line: 1,
            tag_end: 0,
            header_sent: false,
            version: None,
            first_srs: None,
            envelope_corners: Vec::new(),
            root_envelope: None,
            saw_citygml: false,
            emitted: 0,
            anon: 0,
            scopes: Scopes::default(),
            broken_reason: None,
        }
    }

    /// Records a diagnostic at the current line.
    pub fn diag(
        &mut self,
        level: Level,
        kind: &'static str,
        object: Option<String>,
        message: String,
    ) {
        let line = self.line;
        self.diag_at(level, kind, Some(line), object, message);
    }

    /// Records a diagnostic at a given line.
    pub fn diag_at(
        &mut self,
        level: Level,
        kind: &'static str,
        line: Option<u32>,
        object: Option<String>,
        message: String,
    ) {
        self.diags.push(Diagnostic {
            level,
            kind,
            file: self.input.ctx.file.clone(),
            line,
            column: None,
            object,
            message,
        });
    }

    /// Counts a deliberate skip; the first occurrence is the example.
    pub fn skip_count(&mut self, kind: &'static str, message: String) {
        let file = self.input.ctx.file.clone();
        let line = self.line;
        let object = self.objects.last().map(|o| o.id.clone());
        self.diags.count(Level::Info, kind, 1, || Diagnostic {
            level: Level::Info,
            kind,
            file,
            line: Some(line),
            column: None,
            object,
            message,
        });
    }

    /// The id of the innermost open object, for messages.
    pub fn object_id(&self) -> Option<String> {
        self.objects.last().map(|o| o.id.clone())
    }

    /// Sends the header if it was not sent yet. Called before any other
    /// call on the sink.
    pub fn ensure_header(&mut self) {
        if self.header_sent {
            return;
        }
        self.header_sent = true;
        let crs = match &self.first_srs {
            Some(name) => Crs::parse(name),
            None => Crs::unknown(""),
        };
        let header = Header {
            format: Format::CityGml,
            version: format!("{}.0", self.version.unwrap_or(2)),
            crs,
            envelope: self.root_envelope,
            late_appearances: self.app.tracks_late(),
        };
        self.sink.header(&header);
    }

    /// The event loop.
    fn run(&mut self, stream: Box<dyn BufRead>) -> Result<ReadReport, ReadError> {
        let mut reader = Reader::from_reader(LineCounting::new(stream));
        {
            let config = reader.config_mut();
            config.check_end_names = true;
            config.expand_empty_elements = false;
            // whitespace between tags is no event at all; trailing spaces
            // stay so text around an entity reference does not run together
            config.trim_text_start = true;
            config.trim_text_end = false;
        }
        let mut buf: Vec<u8> = Vec::with_capacity(64 * 1024);
        let mut last_error_pos = u64::MAX;
        let mut stuck = 0u32;
        let mut total_errors = 0u64;
        loop {
            buf.clear();
            let event = reader.read_event_into(&mut buf);
            let line_after = reader.get_ref().line();
            match event {
                Ok(Event::Start(e)) => {
                    self.scopes.open(&e);
                    let ns = self.scopes.resolve(e.name().as_ref());
                    self.line = line_after.saturating_sub(count_newlines(e.as_bytes()) as u32);
                    self.tag_end = reader.buffer_position();
                    self.on_start(ns, &e)?;
                }
                Ok(Event::Empty(e)) => {
                    self.scopes.open(&e);
                    let ns = self.scopes.resolve(e.name().as_ref());
                    self.line = line_after.saturating_sub(count_newlines(e.as_bytes()) as u32);
                    self.tag_end = reader.buffer_position();
                    self.on_start(ns, &e)?;
                    self.on_end();
                    self.scopes.close();
                }
                Ok(Event::End(_)) => {
                    self.line = line_after;
                    self.on_end();
                    self.scopes.close();
                }
                Ok(Event::Text(t)) => {
                    if self.collecting {
                        self.text.push_str(&t);
                    }
                }
                Ok(Event::CData(t)) => {
                    if self.collecting {
                        self.text.push_str(&t);
                    }
                }
                Ok(Event::GeneralRef(r)) => {
                    self.line = line_after;
                    if self.collecting {
                        match resolve_reference(&r) {
                            Some(c) => self.text.push(c),
                            None => {
                                // a separator, so numbers around it stay apart
                                self.text.push(' ');
                                self.diag(
                                    Level::Warning,
                                    "xml-unknown-entity",
                                    self.object_id(),
                                    format!("entity reference &{}; is not expanded", shorten(&r)),
                                );
                            }
                        }
                    }
                }
                Ok(Event::DocType(d)) => {
                    self.line = line_after;
                    if d.contains("ENTITY") {
                        self.diag(
                            Level::Info,
                            "dtd-entities-ignored",
                            None,
                            "the DOCTYPE declares entities; they are never expanded".into(),
                        );
                    }
                }
                Ok(Event::Eof) => break,
                Ok(_) => {}
                Err(err) => {
                    // errors the parser does not place itself (text that is
                    // no UTF-8) are reported where the last event ended,
                    // not at the file's first byte
                    let pos = match reader.error_position() {
                        0 => reader.buffer_position(),
                        p => p,
                    };
                    self.line = line_after;
                    // before the first object: the document is broken
                    if self.emitted == 0 {
                        let (line, column) = match self.input.open() {
                            Ok(s) => line_column_of(s, pos),
                            Err(_) => (line_after, 1),
                        };
                        return Err(ReadError::Malformed {
                            file: self.input.ctx.file.clone().into(),
                            line,
                            column,
                            message: err.to_string(),
                        });
                    }
                    total_errors += 1;
                    if pos == last_error_pos {
                        stuck += 1;
                    } else {
                        stuck = 0;
                        last_error_pos = pos;
                    }
                    self.on_xml_error(&err.to_string());
                    if matches!(
                        err,
                        quick_xml::Error::IllFormed(
                            quick_xml::errors::IllFormedError::MismatchedEndTag { .. }
                        )
                    ) {
                        // the parser closed the element: so do we
                        self.on_end();
                        self.scopes.close();
                    }
                    if stuck >= MAX_STUCK_ERRORS || total_errors > 1_000_000 {
                        self.diag(
                            Level::Error,
                            "xml-unrecoverable",
                            None,
                            "the XML parser cannot continue; the rest of the file is not read"
                                .into(),
                        );
                        break;
                    }
                }
            }
        }
        let bytes = reader.get_ref().consumed();
        self.finish_document()?;
        Ok(ReadReport {
            diagnostics: std::mem::take(&mut self.diags),
            bytes,
            themes: self.app.themes.clone(),
        })
    }

    /// An XML error after objects were read: the open object is dropped
    /// when it closes; outside objects the error is recorded.
    fn on_xml_error(&mut self, message: &str) {
        if self.objects.is_empty() {
            self.diag(Level::Error, "xml-malformed", None, message.to_string());
        } else if self.broken_reason.is_none() {
            self.broken_reason = Some(message.to_string());
        }
    }

    /// End of input: open objects were cut off; deferred objects go out;
    /// appearance that found no target is reported.
    fn finish_document(&mut self) -> Result<(), ReadError> {
        if !self.objects.is_empty() || !self.frames.is_empty() {
            for o in std::mem::take(&mut self.objects) {
                self.diag_at(
                    Level::Error,
                    "object-truncated",
                    Some(o.line),
                    Some(o.id.clone()),
                    format!("{} {} is cut off by the end of the file", o.kind, o.id),
                );
            }
            self.diag(
                Level::Warning,
                "xml-truncated",
                None,
                "the file ends inside an element".into(),
            );
        }
        if !self.saw_citygml {
            return Err(ReadError::UnknownFormat {
                file: self.input.ctx.file.clone().into(),
                reason: "no CityGML namespace in the document".into(),
            });
        }
        self.flush_deferred(true);
        self.ensure_header();
        self.report_unused_appearance();
        self.sink.finish();
        Ok(())
    }

    /// Parses the attributes the reader looks at.
    fn attrs(&mut self, e: &BytesStart) -> Attrs {
        let mut a = Attrs::default();
        if e.attributes_raw().trim().is_empty() {
            return a;
        }
        for attr in e.attributes().with_checks(false) {
            let attr = match attr {
                Ok(attr) => attr,
                Err(err) => {
                    self.attr_error(err.to_string());
                    break;
                }
            };
            let key = attr.key.local_name();
            let value = || -> String {
                let raw: &str = &attr.value;
                if raw.contains('&') {
                    quick_xml::escape::unescape(raw)
                        .map(|c| c.into_owned())
                        .unwrap_or_else(|_| raw.to_string())
                } else {
                    raw.to_string()
                }
            };
            match key.as_ref() {
                "id" => a.id = Some(value()),
                "href" => a.href = Some(value()),
                "srsName" if self.first_srs.is_none() => a.srs_name = Some(value()),
                "srsDimension" => a.srs_dim = attr.value.trim().parse::<u8>().ok(),
                "orientation" => a.reversed = attr.value.trim() == "-",
                "uri" => a.uri = Some(value()),
                "ring" => a.ring = Some(value()),
                "cs" | "ts" | "decimal" => {
                    let s = a.syntax.get_or_insert_with(CoordinateSyntax::default);
                    let c = attr.value.chars().next();
                    match (key.as_ref(), c) {
                        ("cs", Some(c)) => s.cs = c,
                        ("ts", Some(c)) => s.ts = c,
                        ("decimal", Some(c)) => s.decimal = c,
                        _ => {}
                    }
                }
                _ => {}
            }
        }
        a
    }

    fn attr_error(&mut self, message: String) {
        if self.objects.is_empty() {
            self.diag(
                Level::Error,
                "xml-malformed",
                None,
                format!("attribute: {message}"),
            );
        } else if self.broken_reason.is_none() {
            self.broken_reason = Some(format!("attribute: {message}"));
        }
    }

    /// Begins skipping the subtree of the element just started.
    pub fn skip_subtree(&mut self) {
        self.skip_depth = 1;
    }

    pub fn start_text(&mut self) {
        self.text.clear();
        self.collecting = true;
    }

    fn on_start(&mut self, ns: Ns, e: &BytesStart) -> Result<(), ReadError> {
        if self.skip_depth > 0 {
            self.skip_depth += 1;
            return Ok(());
        }
        if self.frames.len() >= MAX_DEPTH {
            self.diag(
                Level::Warning,
                "nesting-too-deep",
                self.object_id(),
                format!("elements nest deeper than {MAX_DEPTH} levels; the subtree is skipped"),
            );
            self.skip_subtree();
            return Ok(());
        }
        let parent = self.frames.last().copied();
        let mut frame = parent.map(|p| p.child()).unwrap_or_else(Frame::top);
        let local_name = e.local_name();
        let local: &str = local_name.as_ref();
        let in_object = !self.objects.is_empty();
        match ns {
            Ns::CityGml(version) => {
                self.saw_citygml = true;
                if self.version.is_none() {
                    self.version = Some(version);
                }
                if !self.start_citygml(local, e, parent, &mut frame) {
                    return Ok(());
                }
            }
            Ns::Gml => {
                if !self.start_gml(local, e, parent, &mut frame) {
                    return Ok(());
                }
            }
            Ns::Helper => {
                self.skip_subtree();
                return Ok(());
            }
            Ns::None | Ns::Other => {
                let at_member = matches!(parent.map(|p| p.role), Some(Role::Member));
                if in_object {
                    self.skip_count(
                        "ade-element-skipped",
                        format!(
                            "element {} of an extension or unknown schema",
                            e.name().as_ref()
                        ),
                    );
                    self.skip_subtree();
                    return Ok(());
                }
                if at_member {
                    self.skip_count(
                        "unknown-object-skipped",
                        format!("object {} is not a CityGML object", e.name().as_ref()),
                    );
                    self.skip_subtree();
                    return Ok(());
                }
                // a wrapper around the city model (WFS and the like): descend
            }
        }
        self.frames.push(frame);
        Ok(())
    }

    /// CityGML-namespace elements. Returns false when the element was not
    /// pushed (skipped).
    fn start_citygml(
        &mut self,
        local: &str,
        e: &BytesStart,
        parent: Option<Frame>,
        frame: &mut Frame,
    ) -> bool {
        let parent_role = parent.map(|p| p.role);
        // appearance elements first: they have their own little grammar
        if let Some(Role::App(r)) = parent_role {
            return self.start_appearance_child(r, local, e, frame);
        }
        // generic attributes are most elements of many files: out first
        if local.ends_with("Attribute") && !self.objects.is_empty() {
            self.skip_subtree();
            return false;
        }
        if local == "Appearance" {
            return self.start_appearance(frame);
        }
        if parent.is_none() && local == "CityModel" {
            frame.role = Role::Root;
            return true;
        }
        if let Some(kind) = names::object_kind(local) {
            let a = self.attrs(e);
            self.start_object(kind, a.id, frame);
            return true;
        }
        let in_object = !self.objects.is_empty();
        if !in_object {
            match local {
                "cityObjectMember" | "featureMember" | "member" | "featureMembers" => {
                    frame.role = Role::Member;
                }
                "appearanceMember" => {}
                // a CRS definition and version history: nothing to draw
                "engineeringCRS" | "versionMember" | "versionTransitionMember" => {
                    self.skip_subtree();
                    return false;
                }
                _ => {
                    if matches!(parent_role, Some(Role::Member) | Some(Role::Root) | None) {
                        self.skip_count("unknown-object-skipped", format!("{local} is not read"));
                        self.skip_subtree();
                        return false;
                    }
                }
            }
            return true;
        }
        if names::is_skipped_relief(local) {
            self.skip_count(
                "relief-component-skipped",
                format!("{local} is not read (only TINRelief)"),
            );
            self.skip_subtree();
            return false;
        }
        if let Some(kind) = names::thematic_surface(local) {
            let a = self.attrs(e);
            let kind = if frame.interior {
                crate::model::SurfaceType::Interior
            } else {
                kind
            };
            let obj = self.objects.last_mut().expect("in object");
            obj.thematic.push((a.id, kind));
            frame.surface = Some((obj.thematic.len() - 1) as u32);
            frame.lod = None;
            return true;
        }
        if names::is_interior_space(local) {
            frame.interior = true;
            return true;
        }
        if let Some(prop) = names::lod_property(local) {
            match prop {
                LodProperty::Ignored => {
                    self.skip_subtree();
                    return false;
                }
                LodProperty::Geometry(n) => {
                    frame.lod = Some(Lod::new(n));
                    if local == "lod0RoofEdge" {
                        // 2.0's roof outline is 3.0's LoD0 RoofSurface
                        let obj = self.objects.last_mut().expect("in object");
                        obj.thematic.push((None, crate::model::SurfaceType::Roof));
                        frame.surface = Some((obj.thematic.len() - 1) as u32);
                    }
                    let a = self.attrs(e);
                    if let Some(href) = a.href {
                        self.add_ref(frame, &href);
                    }
                }
                LodProperty::Implicit(n) => {
                    frame.lod = Some(Lod::new(n));
                }
            }
            return true;
        }
        match local {
            "lod" if parent_role == Some(Role::Object) => {
                frame.role = Role::ReliefLod;
                self.start_text();
            }
            "ImplicitGeometry" => self.start_implicit(frame),
            "transformationMatrix" if parent_role == Some(Role::Implicit) => {
                frame.role = Role::Matrix;
                self.start_text();
            }
            "relativeGMLGeometry" | "relativeGeometry" if parent_role == Some(Role::Implicit) => {
                frame.role = Role::Relative;
                let a = self.attrs(e);
                if let Some(href) = a.href {
                    self.implicit_template_ref(&href);
                }
            }
            "referencePoint" if parent_role == Some(Role::Implicit) => {
                frame.role = Role::RefPoint;
            }
            "libraryObject" | "mimeType" => {
                self.skip_subtree();
                return false;
            }
            // attributes and addresses: nothing with area below
            "address" | "externalReference" | "generalizesTo" | "relativeToTerrain"
            | "relativeToWater" => {
                self.skip_subtree();
                return false;
            }
            _ => {}
        }
        true
    }

    fn on_end(&mut self) {
        if self.skip_depth > 0 {
            self.skip_depth -= 1;
            return;
        }
        let Some(frame) = self.frames.pop() else {
            return;
        };
        match frame.role {
            Role::Transparent | Role::Root | Role::Member | Role::RootBoundedBy => {}
            Role::Object => self.end_object(),
            Role::RootEnvelope => self.end_envelope(),
            Role::Corner => {
                self.collecting = false;
                let text = std::mem::take(&mut self.text);
                let mut v = Vec::new();
                if super::numbers::parse_numbers(&text, &mut v).is_ok() {
                    self.envelope_corners.extend(v);
                }
                self.text = text;
            }
            Role::ReliefLod => {
                self.collecting = false;
                let lod = Lod::parse(&self.text);
                if let (Some(lod), Some(obj)) = (lod, self.objects.last_mut()) {
                    obj.relief_lod = Some(lod);
                }
            }
            Role::Aggregate | Role::Solid => self.end_aggregate(&frame),
            Role::Polygon => self.end_polygon(&frame),
            Role::Exterior | Role::Interior => {}
            Role::Ring => self.end_ring(&frame),
            Role::PosList | Role::Pos | Role::Coordinates => self.end_coordinates(&frame),
            Role::Implicit => self.end_implicit(&frame),
            Role::Matrix => self.end_matrix(),
            Role::Relative | Role::RefPoint => {}
            Role::RefPos => self.end_ref_pos(),
            Role::App(r) => self.end_appearance(r),
        }
    }

    fn end_envelope(&mut self) {
        let c = std::mem::take(&mut self.envelope_corners);
        let (lo, hi) = match c.len() {
            6 => ((c[0], c[1], c[2]), (c[3], c[4], c[5])),
            4 => ((c[0], c[1], 0.0), (c[2], c[3], 0.0)),
            _ => return,
        };
        self.root_envelope = Some(Envelope {
            min: glam::DVec3::new(lo.0, lo.1, lo.2),
            max: glam::DVec3::new(hi.0, hi.1, hi.2),
        });
    }

    /// The id of a generated object: kind and a running number.
    pub fn anonymous_id(&mut self, kind: &str) -> String {
        self.anon += 1;
        format!("{kind}-anonymous-{}", self.anon)
    }

    /// Starts a city object: a new builder naming the enclosing object as parent.
    fn start_object(&mut self, kind: &'static str, id: Option<String>, frame: &mut Frame) {
        let id = id.unwrap_or_else(|| self.anonymous_id(kind));
        let parent = self.objects.last().map(|o| o.id.clone());
        // a TINRelief without its own lod takes the ReliefFeature's
        let inherited_lod = self.objects.last().and_then(|o| o.relief_lod);
        if self.objects.is_empty() {
            self.broken_reason = None;
        }
        let mut obj = ObjectBuild::new(id, kind, parent, self.line);
        obj.relief_lod = inherited_lod;
        self.objects.push(obj);
        *frame = Frame {
            role: Role::Object,
            ..Frame::top()
        };
    }

    /// Known attributes with the header's srsName recorded.
    pub fn attrs_with_srs(&mut self, e: &BytesStart) -> Attrs {
        let mut a = self.attrs(e);
        if let Some(name) = a.srs_name.take() {
            if self.first_srs.is_none() {
                self.first_srs = Some(name);
            }
        }
        a
    }
}

/// Namespace declarations in scope, kept here rather than by the XML
/// parser: the parser's resolver caps nesting at 65535 levels and costs more
/// than this list, which real files fill once at the root.
#[derive(Debug, Default)]
struct Scopes {
    /// Prefix key ("" for the default namespace), its family, the depth that declared it.
    bindings: Vec<(u128, Ns, u32)>,
    depth: u32,
}

/// A prefix as one number, so a lookup compares integers: up to 15 bytes
/// verbatim plus the length; longer prefixes (rare) are hashed into it.
fn prefix_key(prefix: &[u8]) -> u128 {
    let mut bytes = [0u8; 16];
    if prefix.len() <= 15 {
        bytes[..prefix.len()].copy_from_slice(prefix);
        bytes[15] = prefix.len() as u8;
    } else {
        bytes[..8].copy_from_slice(&super::prescan::id_hash_bytes(prefix).to_le_bytes());
        bytes[15] = 0xff;
    }
    u128::from_le_bytes(bytes)
}

impl Scopes {
    /// An element opens: one level deeper, with its own declarations.
    fn open(&mut self, e: &BytesStart) {
        self.depth += 1;
        if !e.attributes_raw().contains("xmlns") {
            return;
        }
        for attr in e.attributes().with_checks(false).flatten() {
            let key: &str = attr.key.as_ref();
            let prefix = if key == "xmlns" {
                ""
            } else if let Some(p) = key.strip_prefix("xmlns:") {
                p
            } else {
                continue;
            };
            let uri = attr.value.trim();
            let ns = if uri.is_empty() {
                Ns::None
            } else {
                classify_ns(uri)
            };
            self.bindings
                .push((prefix_key(prefix.as_bytes()), ns, self.depth));
        }
    }

    /// The family of an element name's namespace.
    fn resolve(&self, qname: &str) -> Ns {
        let bytes = qname.as_bytes();
        let prefix = memchr::memchr(b':', bytes).map_or(&bytes[..0], |i| &bytes[..i]);
        let key = prefix_key(prefix);
        match self.bindings.iter().rev().find(|(p, _, _)| *p == key) {
            Some((_, ns, _)) => *ns,
            None if prefix.is_empty() => Ns::None,
            None => Ns::Other,
        }
    }

    /// An element closes: its declarations go out of scope.
    fn close(&mut self) {
        while self
            .bindings
            .last()
            .is_some_and(|(_, _, d)| *d >= self.depth)
        {
            self.bindings.pop();
        }
        self.depth = self.depth.saturating_sub(1);
    }
}

/// Resolves a predefined entity or character reference; `None` for
/// anything else (never expanded).
fn resolve_reference(r: &quick_xml::events::BytesRef) -> Option<char> {
    if r.is_char_ref() {
        return r.resolve_char_ref().ok().flatten();
    }
    match &**r {
        "lt" => Some('<'),
        "gt" => Some('>'),
        "amp" => Some('&'),
        "apos" => Some('\''),
        "quot" => Some('"'),
        _ => None,
    }
}

pub(super) fn shorten(s: &str) -> String {
    s.chars().take(60).collect()
}
