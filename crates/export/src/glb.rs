//! The GLB container (glTF 2.0 binary, spec section 4.4): a 12-byte header
//! (`glTF`, version 2, total length), a JSON chunk padded with spaces to a
//! multiple of 4 bytes, and an optional BIN chunk padded with zeros.
//! All integers little-endian. [`split_glb`] reads the chunks back, for
//! tests and for containers (3D Tiles) that wrap GLBs.

use crate::encode::{build, Document, ImagePlacement};
use crate::gltf_json::Root;
use crate::{ExportError, ExportModel};

const MAGIC: &[u8; 4] = b"glTF";
const VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Encodes `model` as GLB bytes: every image embedded, deterministic.
pub fn encode_glb(model: &ExportModel) -> Result<Vec<u8>, ExportError> {
    let doc = build(model, ImagePlacement::Embedded, None)?;
    glb_from_document(&doc)
}

/// Packs a document (buffer 0 without `uri`) into a GLB.
pub fn glb_from_document(doc: &Document) -> Result<Vec<u8>, ExportError> {
    let json = serde_json::to_vec(&doc.root)?;
    glb_from_parts(&json, &doc.bin)
}

/// Packs JSON text and BIN bytes into a GLB; an empty `bin` writes no BIN
/// chunk.
pub fn glb_from_parts(json: &[u8], bin: &[u8]) -> Result<Vec<u8>, ExportError> {
    let json_len = padded(json.len());
    let bin_len = padded(bin.len());
    let total = 12 + 8 + json_len + if bin.is_empty() { 0 } else { 8 + bin_len };
    let total32 = u32::try_from(total).map_err(|_| ExportError::TooLarge {
        what: "GLB file",
        size: total as u64,
        limit: u32::MAX as u64,
    })?;

    let mut out = Vec::with_capacity(total);
    // header
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    // JSON chunk, padded with spaces (valid JSON whitespace)
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(json);
    out.resize(out.len() + json_len - json.len(), b' ');
    // BIN chunk, padded with zeros
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.resize(out.len() + bin_len - bin.len(), 0);
    }
    debug_assert_eq!(out.len(), total);
    Ok(out)
}

fn padded(len: usize) -> usize {
    len.div_ceil(4) * 4
}

/// The two chunks of a GLB.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GlbChunks<'a> {
    /// JSON chunk, including its space padding.
    pub json: &'a [u8],
    /// BIN chunk, including its zero padding, if present.
    pub bin: Option<&'a [u8]>,
}

impl GlbChunks<'_> {
    /// The JSON chunk parsed as a glTF document.
    pub fn root(&self) -> Result<Root, ExportError> {
        Ok(serde_json::from_slice(self.json)?)
    }
}

/// Splits GLB bytes into their chunks, checking header, lengths and
/// chunk order.
pub fn split_glb(bytes: &[u8]) -> Result<GlbChunks<'_>, ExportError> {
    let bad = |reason: &str| ExportError::BadGlb {
        reason: reason.to_string(),
    };
    let u32_at = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at + 4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.len() < 20 || &bytes[0..4] != MAGIC {
        return Err(bad("no glTF header"));
    }
    if u32_at(4) != Some(VERSION) {
        return Err(bad("version is not 2"));
    }
    if u32_at(8) != Some(bytes.len() as u32) || bytes.len() > u32::MAX as usize {
        return Err(bad("header length differs from the byte count"));
    }
    let chunk = |at: usize| -> Option<(u32, &[u8], usize)> {
        let len = u32_at(at)? as usize;
        let kind = u32_at(at + 4)?;
        let data = bytes.get(at + 8..at + 8 + len)?;
        Some((kind, data, at + 8 + len))
    };
    let (kind, json, next) = chunk(12).ok_or_else(|| bad("JSON chunk runs past the end"))?;
    if kind != CHUNK_JSON || json.len() % 4 != 0 {
        return Err(bad("first chunk is not a padded JSON chunk"));
    }
    if next == bytes.len() {
        return Ok(GlbChunks { json, bin: None });
    }
    let (kind, bin, end) = chunk(next).ok_or_else(|| bad("BIN chunk runs past the end"))?;
    if kind != CHUNK_BIN || bin.len() % 4 != 0 || end != bytes.len() {
        return Err(bad(
            "second chunk is not a padded BIN chunk ending the file",
        ));
    }
    Ok(GlbChunks {
        json,
        bin: Some(bin),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_padded_and_read_back() {
        let glb = glb_from_parts(b"{\"a\":1}", &[1, 2, 3, 4, 5]).unwrap();
        assert_eq!(glb.len(), 12 + 8 + 8 + 8 + 8);
        assert_eq!(&glb[20..28], b"{\"a\":1} ");
        let chunks = split_glb(&glb).unwrap();
        assert_eq!(chunks.json, b"{\"a\":1} ");
        assert_eq!(chunks.bin, Some(&[1, 2, 3, 4, 5, 0, 0, 0][..]));
    }

    #[test]
    fn truncated_glb_is_an_error_not_a_panic() {
        let glb = glb_from_parts(b"{}", &[7; 16]).unwrap();
        for cut in [0, 11, 19, 30, glb.len() - 1] {
            assert!(split_glb(&glb[..cut]).is_err(), "cut at {cut}");
        }
    }
}
