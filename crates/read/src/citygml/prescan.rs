//! A quick first look at the text, before the real read: which ids are
//! targets of `xlink:href` (and how often), which of them are defined, and
//! whether the file has appearances at all.
//!
//! This is what lets the reader keep geometry across objects only when a
//! later (or earlier) object will ask for it, instead of indexing every
//! polygon of the city. Ids are kept as 64-bit hashes: a collision costs at
//! most a polygon kept in memory that nobody asks for.

use std::collections::{HashMap, HashSet};
use std::io::{self, Read};

use memchr::memmem;

/// What the first look found.
#[derive(Debug, Default)]
pub(crate) struct RefScan {
    /// Hash of a referenced id → number of `xlink:href="#id"` that name it.
    pub refs: HashMap<u64, u32>,
    /// Hashes of referenced ids that some element defines.
    pub defined: HashSet<u64>,
    /// The text mentions `Appearance`: appearance targets must be tracked.
    pub has_appearance: bool,
}

/// FNV-1a, 64 bit: stable across runs and platforms.
pub(crate) fn id_hash(id: &str) -> u64 {
    id_hash_bytes(id.as_bytes())
}

/// [`id_hash`] of raw bytes.
pub(crate) fn id_hash_bytes(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Longest attribute value looked at; longer ones are not ids.
const MAX_VALUE: usize = 2048;
const CHUNK: usize = 1 << 20;

/// Scans the whole stream once.
pub(crate) fn scan(mut reader: impl Read) -> io::Result<RefScan> {
    let href = memmem::Finder::new(b"href=");
    let id = memmem::Finder::new(b"id=");
    let appearance = memmem::Finder::new(b"Appearance");
    let mut out = RefScan::default();
    let mut ids: Vec<u64> = Vec::new();
    let mut buf: Vec<u8> = Vec::with_capacity(CHUNK + MAX_VALUE);
    let mut eof = false;
    while !eof {
        // fill the buffer up to a chunk beyond what was kept
        let keep = buf.len();
        buf.resize(keep + CHUNK, 0);
        let mut filled = keep;
        while filled < buf.len() {
            match reader.read(&mut buf[filled..]) {
                Ok(0) => {
                    eof = true;
                    break;
                }
                Ok(n) => filled += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        buf.truncate(filled);

        // matches that start before `limit` are taken now; the rest wait for
        // the next chunk, which starts at `limit`
        let limit = if eof {
            buf.len()
        } else {
            buf.len().saturating_sub(MAX_VALUE + 8)
        };
        if !out.has_appearance && appearance.find(&buf).is_some() {
            out.has_appearance = true;
        }
        for pos in href.find_iter(&buf) {
            if pos >= limit {
                break;
            }
            if let Some(v) = quoted_value(&buf[pos + 5..]) {
                if let Some(target) = v.strip_prefix(b"#") {
                    if let Ok(s) = std::str::from_utf8(target) {
                        *out.refs.entry(id_hash(s)).or_insert(0) += 1;
                    }
                }
            }
        }
        for pos in id.find_iter(&buf) {
            if pos >= limit {
                break;
            }
            // `gml:id=`, or a plain ` id=`; not `uuid=` or `href=`-like names
            let before = if pos == 0 { b' ' } else { buf[pos - 1] };
            if before != b':' && !before.is_ascii_whitespace() {
                continue;
            }
            if let Some(v) = quoted_value(&buf[pos + 3..]) {
                if let Ok(s) = std::str::from_utf8(v) {
                    ids.push(id_hash(s));
                }
            }
        }
        buf.drain(..limit);
    }
    out.defined = ids
        .into_iter()
        .filter(|h| out.refs.contains_key(h))
        .collect();
    Ok(out)
}

/// The value of an attribute whose `=` was just passed: `"…"` or `'…'`.
fn quoted_value(rest: &[u8]) -> Option<&[u8]> {
    let quote = *rest.first()?;
    if quote != b'"' && quote != b'\'' {
        return None;
    }
    let body = &rest[1..rest.len().min(MAX_VALUE)];
    let end = memchr::memchr(quote, body)?;
    Some(&body[..end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_and_definitions_are_counted() {
        let text = br##"<a gml:id="p1"/><b xlink:href="#p1"/><c xlink:href='#p1'/><d xlink:href="#nope"/><e uuid="p2"/>"##;
        let scan = scan(io::BufReader::with_capacity(7, &text[..])).unwrap();
        assert_eq!(scan.refs.get(&id_hash("p1")), Some(&2));
        assert_eq!(scan.refs.get(&id_hash("nope")), Some(&1));
        assert!(scan.defined.contains(&id_hash("p1")));
        assert!(!scan.defined.contains(&id_hash("nope")));
        assert!(!scan.has_appearance);
    }
}
