//! Caps that keep the reader's memory bounded on hostile input: a reader
//! holds at most one run of text (a CityGML coordinate list or attribute, a
//! CityJSONSeq line) or one CityJSON document at a time, and these caps say
//! how large that may be. Each is enforced on the decompressed stream, so a
//! small `.gz` that inflates to gigabytes of whitespace stops at the cap.
//!
//! A stream that passes a cap ends with an I/O error of kind `InvalidData`
//! whose text names the cap and the `--limit` setting that raises it.

use std::io::{self, BufRead, Read};

/// The reader's caps, in bytes of decompressed text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Longest run of CityGML text without markup (`<`): one coordinate
    /// list, attribute value or text node. `--limit text-mib=N`.
    pub max_text_bytes: u64,
    /// Longest CityJSONSeq line (one feature). `--limit text-mib=N`.
    pub max_line_bytes: u64,
    /// Largest CityJSON document, which is read into memory whole
    /// (CityJSONSeq has no such cap). `--limit document-mib=N`.
    pub max_document_bytes: u64,
}

/// One mebibyte.
pub const MIB: u64 = 1024 * 1024;

impl Default for ReadLimits {
    /// 128 MiB of text (a single ring of about four million vertices),
    /// 2 GiB for a whole CityJSON document.
    fn default() -> ReadLimits {
        ReadLimits {
            max_text_bytes: 128 * MIB,
            max_line_bytes: 128 * MIB,
            max_document_bytes: 2048 * MIB,
        }
    }
}

/// What a [`Capped`] stream counts.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Cap {
    /// Bytes since the last `<`.
    WithoutMarkup(u64),
    /// Bytes since the last line feed.
    Line(u64),
    /// Bytes in all.
    Total(u64),
}

/// A stream that fails once it passes its [`Cap`].
pub(crate) struct Capped<R> {
    inner: R,
    cap: Cap,
    /// Bytes counted towards the cap so far.
    run: u64,
    failed: bool,
}

impl<R: BufRead> Capped<R> {
    pub(crate) fn new(inner: R, cap: Cap) -> Capped<R> {
        Capped {
            inner,
            cap,
            run: 0,
            failed: false,
        }
    }

    fn error(&self) -> io::Error {
        let (what, limit, key) = match self.cap {
            Cap::WithoutMarkup(n) => (
                "of text without markup (one coordinate list, attribute or text)",
                n,
                "text-mib",
            ),
            Cap::Line(n) => ("in one line", n, "text-mib"),
            Cap::Total(n) => (
                "in one CityJSON document (read whole; CityJSONSeq has no such cap)",
                n,
                "document-mib",
            ),
        };
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "more than {} MiB {what}; raise the cap with --limit {key}=N",
                limit.div_ceil(MIB)
            ),
        )
    }
}

/// The run after `bytes` under `cap`, and whether it passed the cap.
fn advance(cap: Cap, run: u64, bytes: &[u8]) -> (u64, bool) {
    let (reset, limit) = match cap {
        Cap::WithoutMarkup(n) => (Some(b'<'), n),
        Cap::Line(n) => (Some(b'\n'), n),
        Cap::Total(n) => (None, n),
    };
    let run = match reset.and_then(|r| memchr::memrchr(r, bytes)) {
        Some(at) => (bytes.len() - at - 1) as u64,
        None => run + bytes.len() as u64,
    };
    (run, run > limit)
}

impl<R: BufRead> Read for Capped<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Capped<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        if self.failed {
            return Err(self.error());
        }
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let (run, over) = advance(self.cap, self.run, &buf[..amt.min(buf.len())]);
            self.run = run;
            self.failed |= over;
        }
        self.inner.consume(amt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &[u8], cap: Cap) -> io::Result<Vec<u8>> {
        let mut out = Vec::new();
        Capped::new(io::BufReader::with_capacity(7, text), cap).read_to_end(&mut out)?;
        Ok(out)
    }

    #[test]
    fn runs_under_the_cap_pass_and_longer_ones_fail_naming_the_cap() {
        let ok = b"<a>12345678</a><b>12345678</b>";
        assert_eq!(read_all(ok, Cap::WithoutMarkup(12)).unwrap(), ok);
        let long = b"<a>1234567890123456</a>";
        let e = read_all(long, Cap::WithoutMarkup(12)).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("--limit text-mib="), "{e}");
        assert!(read_all(b"ab\ncd\nef\n", Cap::Line(3)).is_ok());
        assert!(read_all(b"ab\ncdefgh\n", Cap::Line(3)).is_err());
        assert!(read_all(b"0123456789", Cap::Total(10)).is_ok());
        assert!(read_all(b"0123456789a", Cap::Total(10)).is_err());
    }
}
