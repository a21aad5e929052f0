//! A whole CityJSON document (`.json`, `.city.json`): read into memory once,
//! parsed into borrowed serde structs, then handed on object by object.

use std::io::BufRead;

use super::reader::{real_vertices, ObjectReader, Scope};
use super::schema::Document;
use super::{
    appearance, check_version, finish, header, io_error, parse_error, read_objects, templates, utf8,
};
use crate::diagnostics::Level;
use crate::input::InputContext;
use crate::model::{Format, ModelSink};
use crate::{ReadError, ReadOptions, ReadReport};

/// Reads a CityJSON document into `sink`: header, then every object in file
/// order, then `finish`.
pub(crate) fn read_cityjson(
    input: &mut dyn BufRead,
    ctx: &InputContext,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    // read the text
    let mut bytes = Vec::new();
    input
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(ctx, e))?;
    let text = utf8(ctx, &bytes, 1)?;

    // parse the members; a shape error in an old version is that version's fault
    let doc: Document = serde_json::from_str(text).map_err(|e| parse_error(ctx, text, &e, 1))?;
    let mut reader = ObjectReader::new(ctx, options);
    let version = check_version(ctx, doc.kind.as_deref(), doc.version.as_ref(), &mut reader)?;

    // header first, then what every object refers to
    let header = header(&mut reader, Format::CityJson, version, doc.metadata);
    sink.header(&header);
    if let Some(ext) = doc.extensions.as_ref().filter(|e| !e.0.is_empty()) {
        let names: Vec<&str> = ext.0.iter().map(|(k, _)| k.as_ref()).collect();
        let msg = format!(
            "extensions {} are not read; their members are ignored",
            names.join(", ")
        );
        reader.report(Level::Info, "extension-ignored", None, None, msg);
    }
    reader.templates = templates(&mut reader, doc.geometry_templates);
    let vertices = real_vertices(doc.vertices, doc.transform.as_ref());
    let mut appearance = appearance(&mut reader, doc.appearance, None);

    // first pass: child links and themes; second pass: the objects
    let objects = doc
        .city_objects
        .unwrap_or(super::schema::OrderedMap(Vec::new()));
    let mut scope = Scope {
        vertices: &vertices,
        appearance: &mut appearance,
        line: None,
    };
    read_objects(&mut reader, &objects, &mut scope, sink);
    Ok(finish(reader, bytes.len() as u64, sink))
}
