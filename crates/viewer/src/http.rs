//! The slice of HTTP/1.1 (RFC 9112) the viewer speaks: request heads of
//! GET and HEAD, read with a size limit, and complete responses with a
//! `Content-Length` and `Connection: close` (one request per connection,
//! which keeps the server simple; the page makes a handful of requests,
//! and one per tile of a tileset). Bodies come from memory or, for a
//! tileset's files, from an open file, streamed.
//! Requests with a body, chunked requests and other methods are refused.

use std::io::{self, Read, Write};

/// Largest request head accepted (request line and headers), bytes.
/// Browsers send well under 2 KiB to a local server.
pub const MAX_HEAD_BYTES: usize = 16 * 1024;

/// Most header lines accepted.
pub const MAX_HEADERS: usize = 64;

/// The methods the viewer answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// GET: head and body.
    Get,
    /// HEAD: the head GET would send, no body.
    Head,
}

/// A parsed request head.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// GET or HEAD.
    pub method: Method,
    /// The request target exactly as sent (e.g. `/model.glb?x=1`).
    pub target: String,
    /// The `Host` header, if any.
    pub host: Option<String>,
}

/// Why a request was refused before routing; each maps to a status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// Malformed request line or header, or a body: 400.
    BadRequest(&'static str),
    /// A method other than GET and HEAD: 405.
    MethodNotAllowed,
    /// The head is larger than [`MAX_HEAD_BYTES`] or has too many headers: 431.
    HeadTooLarge,
    /// Not HTTP/1.0 or HTTP/1.1: 505.
    Version,
}

impl Refusal {
    /// The response that answers this refusal.
    pub fn response(&self) -> Response {
        match self {
            Refusal::BadRequest(why) => Response::text(400, "Bad Request", why),
            Refusal::MethodNotAllowed => {
                let mut r = Response::text(405, "Method Not Allowed", "only GET and HEAD");
                r.headers.push(("Allow", "GET, HEAD".into()));
                r
            }
            Refusal::HeadTooLarge => Response::text(
                431,
                "Request Header Fields Too Large",
                "request head too large",
            ),
            Refusal::Version => Response::text(
                505,
                "HTTP Version Not Supported",
                "only HTTP/1.0 and HTTP/1.1",
            ),
        }
    }
}

/// Reads one request head from `stream`: bytes up to the blank line,
/// at most [`MAX_HEAD_BYTES`]. `Ok(None)` when the peer closed before
/// sending anything. Timeouts come from the stream's read timeout and
/// surface as `Err`.
pub fn read_head(stream: &mut impl Read) -> io::Result<Option<Result<Vec<u8>, Refusal>>> {
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    loop {
        let n = stream.read(&mut buf)?;
        if n == 0 {
            if head.is_empty() {
                return Ok(None);
            }
            return Ok(Some(Err(Refusal::BadRequest("request head ends early"))));
        }
        // look for the end only around the new bytes
        let from = head.len().saturating_sub(3);
        head.extend_from_slice(&buf[..n]);
        if let Some(end) = find(&head[from..], b"\r\n\r\n") {
            if from + end + 4 > MAX_HEAD_BYTES {
                return Ok(Some(Err(Refusal::HeadTooLarge)));
            }
            head.truncate(from + end + 4);
            return Ok(Some(Ok(head)));
        }
        // lines ended by LF alone: answer 400 at once rather than wait
        if find(&head[from.saturating_sub(1)..], b"\n\n").is_some() {
            return Ok(Some(Err(Refusal::BadRequest(
                "request lines must end in CR LF",
            ))));
        }
        if head.len() > MAX_HEAD_BYTES {
            return Ok(Some(Err(Refusal::HeadTooLarge)));
        }
    }
}

/// Whether `bytes` hold a whole request head (or lines ended by LF alone,
/// which [`read_head`] answers at once).
pub fn head_complete(bytes: &[u8]) -> bool {
    find(bytes, b"\r\n\r\n").is_some() || find(bytes, b"\n\n").is_some()
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// Parses a request head (ending in the blank line).
pub fn parse_head(head: &[u8]) -> Result<Request, Refusal> {
    let text = std::str::from_utf8(head).map_err(|_| Refusal::BadRequest("head is not UTF-8"))?;
    let mut lines = text.split("\r\n");

    // request line: METHOD SP TARGET SP VERSION
    let line = lines.next().unwrap_or_default();
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(Refusal::BadRequest("malformed request line"));
    };
    if target.is_empty() || target.bytes().any(|b| b <= b' ' || b == 0x7f) {
        return Err(Refusal::BadRequest("malformed request target"));
    }
    if version != "HTTP/1.1" && version != "HTTP/1.0" {
        return Err(if version.starts_with("HTTP/") {
            Refusal::Version
        } else {
            Refusal::BadRequest("malformed request line")
        });
    }
    let method = match method {
        "GET" => Method::Get,
        "HEAD" => Method::Head,
        m if !m.is_empty() && m.bytes().all(|b| b.is_ascii_uppercase()) => {
            return Err(Refusal::MethodNotAllowed)
        }
        _ => return Err(Refusal::BadRequest("malformed method")),
    };

    // headers: only Host matters; a body is refused
    let mut host = None;
    let mut count = 0;
    for line in lines.take_while(|l| !l.is_empty()) {
        count += 1;
        if count > MAX_HEADERS {
            return Err(Refusal::HeadTooLarge);
        }
        let (name, value) = line
            .split_once(':')
            .ok_or(Refusal::BadRequest("malformed header"))?;
        if name.is_empty() || name.bytes().any(|b| b <= b' ') {
            return Err(Refusal::BadRequest("malformed header name"));
        }
        let value = value.trim_matches([' ', '\t']);
        if name.eq_ignore_ascii_case("host") {
            if host.is_some() {
                return Err(Refusal::BadRequest("two Host headers"));
            }
            host = Some(value.to_string());
        } else if name.eq_ignore_ascii_case("transfer-encoding")
            || (name.eq_ignore_ascii_case("content-length") && value != "0")
        {
            return Err(Refusal::BadRequest("GET and HEAD take no body"));
        }
    }
    Ok(Request {
        method,
        target: target.to_string(),
        host,
    })
}

/// A complete response.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Response {
    /// Status code.
    pub status: u16,
    /// Reason phrase.
    pub reason: &'static str,
    /// Headers besides `Content-Length` and `Connection`.
    pub headers: Vec<(&'static str, String)>,
    /// The body (sent for GET, left out for HEAD).
    pub body: Body,
}

/// A body: embedded bytes, the shared model, or a file streamed from disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Body {
    /// Bytes compiled into the binary.
    Static(&'static [u8]),
    /// The model, shared by every connection.
    Shared(std::sync::Arc<[u8]>),
    /// A short generated text.
    Owned(Vec<u8>),
    /// A file of a tileset's folder, read as it is written out.
    File(std::sync::Arc<FileBody>),
}

/// An open file and the length it had when it was opened, which the
/// `Content-Length` promises; equal only to itself.
#[derive(Debug)]
pub struct FileBody {
    /// The open file.
    pub file: std::fs::File,
    /// Bytes to send.
    pub len: u64,
}

impl PartialEq for FileBody {
    fn eq(&self, other: &FileBody) -> bool {
        std::ptr::eq(self, other)
    }
}

impl Eq for FileBody {}

impl Body {
    /// The bytes held in memory; empty for a file, which is streamed.
    pub fn bytes(&self) -> &[u8] {
        match self {
            Body::Static(b) => b,
            Body::Shared(b) => b,
            Body::Owned(b) => b,
            Body::File(_) => &[],
        }
    }

    /// The length of the body, bytes.
    pub fn len(&self) -> u64 {
        match self {
            Body::File(f) => f.len,
            b => b.bytes().len() as u64,
        }
    }

    /// Whether the body is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the body; a file in pieces, failing if it has shrunk since
    /// it was opened (the client then sees the connection close early).
    fn write_to(&self, out: &mut impl Write) -> io::Result<()> {
        match self {
            Body::File(f) => {
                let sent = io::copy(&mut (&f.file).take(f.len), out)?;
                if sent < f.len {
                    return Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        "the file shrank while it was sent",
                    ));
                }
                Ok(())
            }
            b => out.write_all(b.bytes()),
        }
    }
}

impl Response {
    /// A plain-text response (errors).
    pub fn text(status: u16, reason: &'static str, text: &str) -> Response {
        Response {
            status,
            reason,
            headers: vec![("Content-Type", "text/plain; charset=utf-8".into())],
            body: Body::Owned(format!("{status} {reason}: {text}\n").into_bytes()),
        }
    }

    /// The 404 every unknown path gets.
    pub fn not_found() -> Response {
        Response::text(404, "Not Found", "not a file of this viewer")
    }

    /// The value of header `name` (case-insensitive), if set.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    /// Writes the response; the body only when `with_body` (not for HEAD).
    pub fn write_to(&self, out: &mut impl Write, with_body: bool) -> io::Result<()> {
        let mut head = format!("HTTP/1.1 {} {}\r\n", self.status, self.reason);
        for (name, value) in &self.headers {
            head.push_str(&format!("{name}: {value}\r\n"));
        }
        head.push_str(&format!(
            "Content-Length: {}\r\nConnection: close\r\n\r\n",
            self.body.len()
        ));
        out.write_all(head.as_bytes())?;
        if with_body {
            self.body.write_to(out)?;
        }
        out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Request, Refusal> {
        parse_head(s.as_bytes())
    }

    #[test]
    fn get_and_head_are_parsed_with_their_host() {
        let r = parse("GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nAccept: */*\r\n\r\n")
            .unwrap();
        assert_eq!(r.method, Method::Get);
        assert_eq!(r.target, "/model.glb");
        assert_eq!(r.host.as_deref(), Some("127.0.0.1:8080"));
        let r = parse("HEAD / HTTP/1.0\r\n\r\n").unwrap();
        assert_eq!((r.method, r.host), (Method::Head, None));
    }

    #[test]
    fn other_methods_bodies_and_versions_are_refused() {
        let refused = [
            ("POST / HTTP/1.1\r\n\r\n", Refusal::MethodNotAllowed),
            (
                "DELETE /model.glb HTTP/1.1\r\n\r\n",
                Refusal::MethodNotAllowed,
            ),
            ("GET / HTTP/2.0\r\n\r\n", Refusal::Version),
            (
                "GET / HTTP/1.1\r\nContent-Length: 5\r\n\r\n",
                Refusal::BadRequest("GET and HEAD take no body"),
            ),
            (
                "GET / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n",
                Refusal::BadRequest("GET and HEAD take no body"),
            ),
        ];
        for (head, want) in refused {
            assert_eq!(parse(head), Err(want), "{head:?}");
        }
        for head in [
            "GET  / HTTP/1.1\r\n\r\n",
            "GET / HTTP/1.1 x\r\n\r\n",
            "GET\r\n\r\n",
            "get / HTTP/1.1\r\n\r\n",
            "GET / HTTP/1.1\r\nno colon\r\n\r\n",
            "GET / HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n",
        ] {
            assert!(
                matches!(parse(head), Err(Refusal::BadRequest(_))),
                "{head:?}"
            );
        }
    }

    #[test]
    fn head_reading_stops_at_the_blank_line_and_at_the_size_limit() {
        let mut ok: &[u8] = b"GET / HTTP/1.1\r\n\r\nleftover";
        let head = read_head(&mut ok).unwrap().unwrap().unwrap();
        assert_eq!(head, b"GET / HTTP/1.1\r\n\r\n");

        let huge = format!(
            "GET / HTTP/1.1\r\nX: {}\r\n\r\n",
            "a".repeat(MAX_HEAD_BYTES)
        );
        let mut r = huge.as_bytes();
        let too_large = read_head(&mut r).unwrap().unwrap();
        assert!(too_large == Err(Refusal::HeadTooLarge), "head accepted");

        let mut empty: &[u8] = b"";
        assert_eq!(read_head(&mut empty).unwrap(), None);
        let mut cut: &[u8] = b"GET / HT";
        assert!(matches!(
            read_head(&mut cut).unwrap().unwrap(),
            Err(Refusal::BadRequest(_))
        ));
    }

    #[test]
    fn too_many_headers_is_431() {
        let mut head = String::from("GET / HTTP/1.1\r\n");
        for i in 0..=MAX_HEADERS {
            head.push_str(&format!("X-{i}: 1\r\n"));
        }
        head.push_str("\r\n");
        assert_eq!(parse(&head), Err(Refusal::HeadTooLarge));
        assert_eq!(Refusal::HeadTooLarge.response().status, 431);
    }

    #[test]
    fn head_responses_keep_the_length_and_drop_the_body() {
        let r = Response::text(404, "Not Found", "x");
        let (mut get, mut head) = (Vec::new(), Vec::new());
        r.write_to(&mut get, true).unwrap();
        r.write_to(&mut head, false).unwrap();
        let get = String::from_utf8(get).unwrap();
        let head = String::from_utf8(head).unwrap();
        assert!(get.starts_with(&head), "{get:?} / {head:?}");
        assert!(head.ends_with("\r\n\r\n"));
        assert!(head.contains(&format!("Content-Length: {}\r\n", r.body.bytes().len())));
        assert!(get.len() > head.len());
    }
}
