//! CityJSONSeq (`.city.jsonl`, CityJSON 1.1 and 2.0): the first line is a
//! CityJSON object with `transform`, `metadata` and perhaps
//! `geometry-templates` and `appearance`; every further line is one
//! CityJSONFeature with its own vertices and, perhaps, its own appearance.
//! Read line by line: one feature is in memory at a time.

use std::io::BufRead;

use super::reader::{real_vertices, ObjectReader, Scope};
use super::schema::{Document, Feature};
use super::{
    appearance, check_version, finish, header, io_error, parse_error, read_objects, templates, utf8,
};
use crate::diagnostics::{Diagnostic, Level};
use crate::input::InputContext;
use crate::model::{Format, ModelSink};
use crate::{ReadError, ReadOptions, ReadReport};

/// Reads a CityJSONSeq into `sink`: header, then the objects of each feature
/// line in order, then `finish`.
pub(crate) fn read_cityjson_seq(
    input: &mut dyn BufRead,
    ctx: &InputContext,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    let mut lines = Lines {
        input,
        buf: Vec::new(),
        number: 0,
        bytes: 0,
    };

    // the header line: the first one that is not blank
    let header_bytes = loop {
        if !lines.next(ctx)? {
            return Err(ReadError::Malformed {
                file: ctx.file.clone().into(),
                line: lines.number.max(1),
                column: 1,
                message: "empty CityJSONSeq: no header line".into(),
            });
        }
        if !lines.buf.trim_ascii().is_empty() {
            break std::mem::take(&mut lines.buf);
        }
    };
    let header_line = lines.number;
    let text = utf8(ctx, &header_bytes, header_line)?;
    let doc: Document =
        serde_json::from_str(text).map_err(|e| parse_error(ctx, text, &e, header_line))?;
    let mut reader = ObjectReader::new(ctx, options);
    let version = check_version(ctx, doc.kind.as_deref(), doc.version.as_ref(), &mut reader)?;
    let header = header(&mut reader, Format::CityJsonSeq, version, doc.metadata);
    sink.header(&header);
    reader.templates = templates(&mut reader, doc.geometry_templates);
    let transform = doc.transform;
    let mut shared_appearance = appearance(&mut reader, doc.appearance, Some(header_line));
    if doc.city_objects.as_ref().is_some_and(|o| !o.0.is_empty()) {
        let msg = "the header line holds city objects; CityJSONSeq keeps them in features, \
                   so they are read as a feature"
            .to_string();
        reader.report(
            Level::Warning,
            "seq-header-objects",
            None,
            Some(header_line),
            msg,
        );
    }
    if let Some(objects) = &doc.city_objects {
        let vertices = real_vertices(doc.vertices, transform.as_ref());
        let mut scope = Scope {
            vertices: &vertices,
            appearance: &mut shared_appearance,
            line: Some(header_line),
        };
        read_objects(&mut reader, objects, &mut scope, sink);
    }

    // one feature a line
    while lines.next(ctx)? {
        let line = lines.number;
        if lines.buf.trim_ascii().is_empty() {
            continue;
        }
        let feature = std::str::from_utf8(&lines.buf)
            .map_err(|_| ("text is not UTF-8".to_string(), None))
            .and_then(|text| {
                serde_json::from_str::<Feature>(text)
                    .map_err(|e| (super::geometry::strip_position(&e), Some(e.column() as u32)))
            });
        let feature = match feature {
            Ok(f) if f.kind.as_deref() == Some("CityJSONFeature") => f,
            Ok(f) => {
                let found = f.kind.as_deref().unwrap_or("no type").to_string();
                bad_line(
                    &mut reader,
                    line,
                    None,
                    format!("expected a CityJSONFeature, found {found:?}; line skipped"),
                );
                continue;
            }
            Err((message, column)) => {
                bad_line(
                    &mut reader,
                    line,
                    column,
                    format!("{message}; line skipped"),
                );
                continue;
            }
        };
        let vertices = real_vertices(feature.vertices, transform.as_ref());
        let mut own_appearance = feature
            .appearance
            .map(|raw| appearance(&mut reader, Some(raw), Some(line)));
        let objects = feature
            .city_objects
            .unwrap_or(super::schema::OrderedMap(Vec::new()));
        let mut scope = Scope {
            vertices: &vertices,
            appearance: own_appearance.as_mut().unwrap_or(&mut shared_appearance),
            line: Some(line),
        };
        read_objects(&mut reader, &objects, &mut scope, sink);
    }
    let bytes = lines.bytes;
    Ok(finish(reader, bytes, sink))
}

/// Reports a feature line that could not be used.
fn bad_line(reader: &mut ObjectReader, line: u32, column: Option<u32>, message: String) {
    reader.diagnostics.push(Diagnostic {
        level: Level::Error,
        kind: "seq-line-malformed",
        file: reader.ctx.file.clone(),
        line: Some(line),
        column: column.map(|c| c.max(1)),
        object: None,
        message,
    });
}

/// Lines as bytes, so that a line that is not UTF-8 costs only itself.
struct Lines<'i> {
    input: &'i mut dyn BufRead,
    buf: Vec<u8>,
    number: u32,
    bytes: u64,
}

impl Lines<'_> {
    /// Reads the next line into `buf`; `false` at the end.
    fn next(&mut self, ctx: &InputContext) -> Result<bool, ReadError> {
        self.buf.clear();
        let n = self
            .input
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| io_error(ctx, e))?;
        if n == 0 {
            return Ok(false);
        }
        self.number = self.number.saturating_add(1);
        self.bytes += n as u64;
        Ok(true)
    }
}
