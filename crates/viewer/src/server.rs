//! The server: a `TcpListener` polled for connections until a stop flag is
//! set, one thread per connection up to a bound, one request per
//! connection. Limits keep a slow or hostile client from holding it: the
//! request head must arrive within [`ServerOptions::head_timeout`] and
//! within [`crate::http::MAX_HEAD_BYTES`], and the whole response within
//! [`ServerOptions::write_timeout`] (one deadline per connection that a
//! slow reader cannot stretch); far more connections than a page needs are
//! allowed, so idle or stalled ones cannot take every slot.

use std::io::{self, Read};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use crate::http::{self, Response};
use crate::site::{host_allowed, Site};
use crate::ViewerError;

/// How often the accept loop looks at the stop flag. Short enough that
/// Ctrl-C feels immediate, long enough to cost nothing.
const POLL: Duration = Duration::from_millis(20);

/// How long [`Server::serve`] waits after the stop for responses still
/// being written.
pub const STOP_GRACE: Duration = Duration::from_secs(2);

/// Limits of the server.
#[derive(Debug, Clone, Copy)]
pub struct ServerOptions {
    /// Connections served at once; more get 503 at once.
    pub max_connections: usize,
    /// Time for the whole request head to arrive.
    pub head_timeout: Duration,
    /// Time for the whole response to be written, however slowly the
    /// client reads.
    pub write_timeout: Duration,
}

impl Default for ServerOptions {
    fn default() -> ServerOptions {
        ServerOptions {
            max_connections: 256,
            head_timeout: Duration::from_secs(5),
            write_timeout: Duration::from_secs(30),
        }
    }
}

/// A bound server, ready to [`serve`](Server::serve).
#[derive(Debug)]
pub struct Server {
    listener: TcpListener,
    addr: SocketAddr,
    site: Arc<Site>,
    options: ServerOptions,
}

impl Server {
    /// Binds `host:port` (port 0: a free port chosen by the system).
    /// `host` is an IP address or a name that resolves to one; the first
    /// address that binds wins.
    pub fn bind(
        host: &str,
        port: u16,
        site: Site,
        options: ServerOptions,
    ) -> Result<Server, ViewerError> {
        let shown = if host.contains(':') {
            format!("[{host}]:{port}")
        } else {
            format!("{host}:{port}")
        };
        let addrs: Vec<SocketAddr> = (host, port)
            .to_socket_addrs()
            .map_err(|source| ViewerError::Bind {
                addr: shown.clone(),
                source,
            })?
            .collect();
        let mut last = None;
        for a in &addrs {
            match TcpListener::bind(a) {
                Ok(listener) => {
                    let addr = listener.local_addr().map_err(|source| ViewerError::Bind {
                        addr: shown.clone(),
                        source,
                    })?;
                    listener
                        .set_nonblocking(true)
                        .map_err(|source| ViewerError::Bind {
                            addr: shown.clone(),
                            source,
                        })?;
                    return Ok(Server {
                        listener,
                        addr,
                        site: Arc::new(site),
                        options,
                    });
                }
                Err(e) => last = Some(e),
            }
        }
        Err(match last {
            Some(source) => ViewerError::Bind {
                addr: shown,
                source,
            },
            None => ViewerError::NoAddress {
                host: host.to_string(),
            },
        })
    }

    /// The address bound (with the port the system chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Whether only loopback clients can reach the server.
    pub fn is_loopback(&self) -> bool {
        self.addr.ip().is_loopback()
    }

    /// The URL of the page. A server on every interface (0.0.0.0, ::) is
    /// shown with the loopback address, which reaches it from this machine.
    pub fn url(&self) -> String {
        let mut addr = self.addr;
        if addr.ip().is_unspecified() {
            addr.set_ip(match addr {
                SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
                SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
            });
        }
        format!("http://{addr}/")
    }

    /// Answers requests until `stop` becomes true, then returns once the
    /// connections in flight have finished or [`STOP_GRACE`] has passed
    /// (browsers keep idle preconnected sockets open; those are not
    /// waited for).
    pub fn serve(&self, stop: &AtomicBool) -> Result<(), ViewerError> {
        let active = Arc::new(AtomicUsize::new(0));
        let loopback_only = self.is_loopback();
        while !stop.load(Ordering::Relaxed) {
            let stream = match self.listener.accept() {
                Ok((stream, _peer)) => stream,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    thread::sleep(POLL);
                    continue;
                }
                // the client gave up before we took it, or a signal came
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::Interrupted
                            | io::ErrorKind::ConnectionAborted
                            | io::ErrorKind::ConnectionReset
                    ) =>
                {
                    continue
                }
                Err(source) => {
                    // out of file descriptors and the like: wait, then go on
                    if is_transient(&source) {
                        thread::sleep(POLL * 5);
                        continue;
                    }
                    return Err(ViewerError::Accept {
                        addr: self.addr.to_string(),
                        source,
                    });
                }
            };
            if active.load(Ordering::Acquire) >= self.options.max_connections {
                refuse_busy(stream, self.options);
                continue;
            }
            active.fetch_add(1, Ordering::AcqRel);
            let site = self.site.clone();
            let options = self.options;
            let counter = active.clone();
            let spawned = thread::Builder::new()
                .name("skylit-viewer-conn".into())
                .spawn(move || {
                    // errors of one connection (timeouts, resets) end only it
                    let _ = handle(stream, &site, options, loopback_only);
                    counter.fetch_sub(1, Ordering::AcqRel);
                });
            if spawned.is_err() {
                active.fetch_sub(1, Ordering::AcqRel);
            }
        }
        let until = Instant::now() + STOP_GRACE;
        while active.load(Ordering::Acquire) > 0 && Instant::now() < until {
            thread::sleep(POLL);
        }
        Ok(())
    }
}

fn is_transient(e: &io::Error) -> bool {
    // EMFILE / ENFILE / ENOBUFS / ENOMEM have no ErrorKind of their own
    matches!(e.raw_os_error(), Some(23 | 24 | 105 | 12)) || e.kind() == io::ErrorKind::OutOfMemory
}

/// Answers 503 to a connection over the limit, without reading it.
fn refuse_busy(mut stream: TcpStream, options: ServerOptions) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_write_timeout(Some(options.write_timeout));
    let r = Response::text(503, "Service Unavailable", "too many connections");
    let _ = r.write_to(&mut stream, true);
}

/// One connection: read the head, refuse or route, answer, close.
fn handle(
    mut stream: TcpStream,
    site: &Site,
    options: ServerOptions,
    loopback_only: bool,
) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_write_timeout(Some(options.write_timeout))?;
    let _ = stream.set_nodelay(true);
    let head = {
        let mut reader = Deadline {
            stream: &mut stream,
            until: Instant::now() + options.head_timeout,
        };
        match http::read_head(&mut reader)? {
            Some(head) => head,
            None => return Ok(()),
        }
    };
    let (response, with_body) = match head.and_then(|h| http::parse_head(&h)) {
        Err(refusal) => (refusal.response(), true),
        Ok(request) if !host_allowed(request.host.as_deref(), loopback_only) => (
            Response::text(421, "Misdirected Request", "not a loopback host name"),
            Site::sends_body(&request),
        ),
        Ok(request) => (site.respond(&request), Site::sends_body(&request)),
    };
    let mut writer = WriteDeadline {
        stream: &mut stream,
        until: Instant::now() + options.write_timeout,
    };
    response.write_to(&mut writer, with_body)?;
    stream.shutdown(std::net::Shutdown::Write)
}

/// A reader that fails with `TimedOut` once `until` has passed, however
/// slowly the bytes trickle in.
struct Deadline<'a> {
    stream: &'a mut TcpStream,
    until: Instant,
}

impl Read for Deadline<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let left = self.until.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        self.stream.set_read_timeout(Some(left))?;
        self.stream.read(buf)
    }
}

/// A writer that fails with `TimedOut` once `until` has passed, however
/// slowly the client reads.
struct WriteDeadline<'a> {
    stream: &'a mut TcpStream,
    until: Instant,
}

impl io::Write for WriteDeadline<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let left = self.until.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        self.stream.set_write_timeout(Some(left))?;
        io::Write::write(self.stream, buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        io::Write::flush(self.stream)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A server on a free loopback port, serving in a thread until dropped.
    pub(crate) struct Running {
        pub addr: SocketAddr,
        stop: Arc<AtomicBool>,
        thread: Option<thread::JoinHandle<()>>,
    }

    impl Running {
        pub fn start(options: ServerOptions) -> Running {
            let server = Server::bind("127.0.0.1", 0, Site::new(b"glTF...".to_vec()), options)
                .expect("bind a free loopback port");
            let addr = server.local_addr();
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            let thread = thread::spawn(move || server.serve(&flag).unwrap());
            Running {
                addr,
                stop,
                thread: Some(thread),
            }
        }

        /// Sends `raw` and returns everything the server answered.
        pub fn exchange(&self, raw: &[u8]) -> String {
            let mut s = TcpStream::connect(self.addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            s.write_all(raw).unwrap();
            let mut out = Vec::new();
            let _ = s.read_to_end(&mut out);
            String::from_utf8_lossy(&out).into_owned()
        }
    }

    impl Drop for Running {
        fn drop(&mut self) {
            self.stop.store(true, Ordering::Relaxed);
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }

    #[test]
    fn binds_a_free_loopback_port_and_prints_its_url() {
        let s = Server::bind("127.0.0.1", 0, Site::new(vec![]), ServerOptions::default()).unwrap();
        assert!(s.is_loopback());
        assert_ne!(s.local_addr().port(), 0);
        assert_eq!(
            s.url(),
            format!("http://127.0.0.1:{}/", s.local_addr().port())
        );
        let e = Server::bind(
            "no such host.invalid",
            0,
            Site::new(vec![]),
            ServerOptions::default(),
        );
        assert!(e.is_err());
    }

    #[test]
    fn answers_get_and_head_over_tcp() {
        let run = Running::start(ServerOptions::default());
        let get = run.exchange(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
        assert!(get.starts_with("HTTP/1.1 200 OK\r\n"), "{get}");
        assert!(get.contains("Content-Type: model/gltf-binary\r\n"), "{get}");
        assert!(get.ends_with("\r\n\r\nglTF..."), "{get}");
        let head = run.exchange(b"HEAD /model.glb HTTP/1.1\r\nHost: localhost\r\n\r\n");
        assert!(head.contains("Content-Length: 7\r\n"), "{head}");
        assert!(head.ends_with("\r\n\r\n"), "{head}");
        let post = run.exchange(b"POST / HTTP/1.1\r\n\r\n");
        assert!(post.starts_with("HTTP/1.1 405 "), "{post}");
        let rebound = run.exchange(b"GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n");
        assert!(rebound.starts_with("HTTP/1.1 421 "), "{rebound}");
    }

    #[test]
    fn traversal_over_tcp_is_404() {
        let run = Running::start(ServerOptions::default());
        for target in [
            "/../Cargo.toml",
            "/%2e%2e/%2e%2e/etc/passwd",
            "/..%2fsrc/lib.rs",
        ] {
            let raw = format!("GET {target} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
            let r = run.exchange(raw.as_bytes());
            assert!(r.starts_with("HTTP/1.1 404 "), "{target}: {r}");
        }
    }

    #[test]
    fn a_client_that_never_finishes_its_head_is_cut_off() {
        let run = Running::start(ServerOptions {
            head_timeout: Duration::from_millis(200),
            ..ServerOptions::default()
        });
        let mut s = TcpStream::connect(run.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.write_all(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            .unwrap();
        let mut out = Vec::new();
        // the server closes without an answer once the deadline passes
        let n = s.read_to_end(&mut out).unwrap_or(0);
        assert_eq!(n, 0, "{}", String::from_utf8_lossy(&out));
        // and still serves others
        assert!(run
            .exchange(b"GET / HTTP/1.1\r\n\r\n")
            .starts_with("HTTP/1.1 200"));
    }

    #[test]
    fn stops_when_the_flag_is_set_even_with_an_idle_connection_open() {
        let run = Running::start(ServerOptions::default());
        // a browser's preconnected socket that never sends a request
        let _idle = TcpStream::connect(run.addr).unwrap();
        thread::sleep(Duration::from_millis(100));
        let t = Instant::now();
        drop(run); // sets the flag and joins the serving thread
        assert!(t.elapsed() < ServerOptions::default().head_timeout);
    }

    #[test]
    fn issue_14_6_forty_idle_sockets_do_not_lock_the_viewer_out() {
        let run = Running::start(ServerOptions::default());
        let idle: Vec<TcpStream> = (0..40)
            .map(|_| TcpStream::connect(run.addr).unwrap())
            .collect();
        std::thread::sleep(Duration::from_millis(200));
        let get = run.exchange(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
        assert!(get.starts_with("HTTP/1.1 200 OK\r\n"), "{get}");
        drop(idle);
    }

    #[test]
    fn issue_14_6_a_request_with_lf_only_lines_gets_400_at_once() {
        let run = Running::start(ServerOptions {
            head_timeout: Duration::from_secs(60),
            ..ServerOptions::default()
        });
        // waiting for CR LF would end at the 60 s head deadline, not in a 400
        let answer = run.exchange(b"GET / HTTP/1.1\nHost: 127.0.0.1\n\n");
        assert!(answer.starts_with("HTTP/1.1 400 "), "{answer}");
    }
}
