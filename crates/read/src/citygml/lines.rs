//! Line numbers from byte offsets without rescanning: a `BufRead` wrapper
//! that counts newlines in every block the XML reader consumes.

use std::io::{self, BufRead, Read};

/// Counts newlines in the bytes consumed through it.
pub(crate) struct LineCounting<R> {
    inner: R,
    /// Bytes consumed so far.
    consumed: u64,
    /// Newlines among them.
    newlines: u64,
}

impl<R: BufRead> LineCounting<R> {
    /// Wraps `inner`.
    pub fn new(inner: R) -> Self {
        LineCounting {
            inner,
            consumed: 0,
            newlines: 0,
        }
    }

    /// The 1-based line of the next byte to be consumed.
    pub fn line(&self) -> u32 {
        u32::try_from(self.newlines + 1).unwrap_or(u32::MAX)
    }

    /// Bytes consumed so far.
    pub fn consumed(&self) -> u64 {
        self.consumed
    }

    fn count(&mut self, bytes: &[u8]) {
        self.consumed += bytes.len() as u64;
        self.newlines += count_newlines(bytes);
    }
}

/// Newlines in `bytes`; a plain loop the compiler vectorises.
pub(crate) fn count_newlines(bytes: &[u8]) -> u64 {
    bytes.iter().filter(|&&b| b == b'\n').count() as u64
}

impl<R: BufRead> Read for LineCounting<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineCounting<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        // The bytes to consume are still in the inner buffer: fill_buf returns
        // them again without reading.
        let mut counted = 0u64;
        let mut nl = 0u64;
        if let Ok(buf) = self.inner.fill_buf() {
            let take = amt.min(buf.len());
            nl = count_newlines(&buf[..take]);
            counted = take as u64;
        }
        self.consumed += counted;
        self.newlines += nl;
        self.inner.consume(amt);
    }
}

/// Line and column (1-based, column in bytes) of byte `offset` in a stream,
/// by reading it again from the start: only for the one fatal error.
pub(crate) fn line_column_of(mut reader: impl Read, offset: u64) -> (u32, u32) {
    let mut line = 1u64;
    let mut line_start = 0u64;
    let mut pos = 0u64;
    let mut buf = vec![0u8; 64 * 1024];
    while pos < offset {
        let n = match reader.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        let take = ((offset - pos) as usize).min(n);
        for (i, &b) in buf[..take].iter().enumerate() {
            if b == b'\n' {
                line += 1;
                line_start = pos + i as u64 + 1;
            }
        }
        pos += take as u64;
    }
    let column = offset.saturating_sub(line_start) + 1;
    (
        u32::try_from(line).unwrap_or(u32::MAX),
        u32::try_from(column).unwrap_or(u32::MAX),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_follow_consumed_bytes() {
        let text = b"a\nb\n\nc";
        let mut r = LineCounting::new(io::BufReader::with_capacity(2, &text[..]));
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        assert_eq!(r.line(), 2);
        let mut rest = String::new();
        r.read_to_string(&mut rest).unwrap();
        assert_eq!(r.line(), 4);
        assert_eq!(r.consumed(), 6);
        assert_eq!(line_column_of(&text[..], 5), (4, 1));
        assert_eq!(line_column_of(&text[..], 1), (1, 2));
    }
}
