//! The server: a `TcpListener` polled for connections until a stop flag is
//! set, one thread per connection up to a bound, one request per
//! connection. Limits keep a slow or hostile client from holding it: the
//! request head must arrive within [`ServerOptions::head_timeout`] and
//! within [`crate::http::MAX_HEAD_BYTES`], and the whole response within
//! [`ServerOptions::write_timeout`] (one deadline per connection that a
//! slow reader cannot stretch). Far more connections than a page needs are
//! allowed, and when they are all taken a new one drops the oldest that is
//! still waiting for its request head (`Waiting`): idle or trickling
//! sockets cannot keep a real request out, and a stalled reader holds one
//! slot for at most the write deadline.

use std::collections::BTreeMap;
use std::io::{self, Read};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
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
    /// Connections served at once. One more drops the oldest connection
    /// still waiting for its request head; when none is waiting (all are
    /// being answered) it gets 503 at once.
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
        let waiting = Arc::new(Waiting::default());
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
            // full: the oldest idle connection makes room; its slot is free
            // at once (its thread only has to notice and end)
            if active.load(Ordering::Acquire) >= self.options.max_connections {
                if !waiting.drop_oldest() {
                    refuse_busy(stream, self.options);
                    continue;
                }
                active.fetch_sub(1, Ordering::AcqRel);
            }
            active.fetch_add(1, Ordering::AcqRel);
            // a request whose head has already arrived is never dropped
            let early = early_bytes(&stream);
            let id = if http::head_complete(&early) {
                None
            } else {
                waiting.add(&stream)
            };
            let site = self.site.clone();
            let options = self.options;
            let counter = active.clone();
            let queue = waiting.clone();
            let spawned = thread::Builder::new()
                .name("skylit-viewer-conn".into())
                .spawn(move || {
                    // errors of one connection (timeouts, resets) end only it
                    let head = read_request_head(&stream, early, options);
                    // dropped to make room meanwhile: the slot is already
                    // free, and there is no answer
                    if !queue.remove(id) {
                        return;
                    }
                    if let Ok(Some(head)) = head {
                        let _ = answer(stream, head, &site, options, loopback_only);
                    }
                    counter.fetch_sub(1, Ordering::AcqRel);
                });
            if spawned.is_err() && waiting.remove(id) {
                active.fetch_sub(1, Ordering::AcqRel);
            }
        }
        // idle sockets (a browser's preconnections) are not waited for
        waiting.drop_all();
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

/// What a new connection has sent by the time it is accepted, read without
/// waiting: a browser's request is usually all there.
fn early_bytes(stream: &TcpStream) -> Vec<u8> {
    let mut early = Vec::new();
    if stream.set_nonblocking(true).is_err() {
        return early;
    }
    let mut buf = [0u8; 2048];
    let mut s = stream;
    while early.len() <= http::MAX_HEAD_BYTES && !http::head_complete(&early) {
        match s.read(&mut buf) {
            Ok(n) if n > 0 => early.extend_from_slice(&buf[..n]),
            _ => break,
        }
    }
    let _ = stream.set_nonblocking(false);
    early
}

/// The connections still waiting for their request head, by age: a
/// handle (a clone of the socket) that shuts one down from the accept loop,
/// which ends its thread's blocking read at once.
#[derive(Debug, Default)]
struct Waiting {
    streams: Mutex<(u64, BTreeMap<u64, TcpStream>)>,
}

impl Waiting {
    /// Registers a new connection; returns its id (ids grow with age), or
    /// `None` when the socket has no second handle (then only its head
    /// deadline ends it).
    fn add(&self, stream: &TcpStream) -> Option<u64> {
        let handle = stream.try_clone().ok()?;
        let mut guard = self.streams.lock().unwrap_or_else(|e| e.into_inner());
        let (next, streams) = &mut *guard;
        let id = *next;
        *next += 1;
        streams.insert(id, handle);
        Some(id)
    }

    /// Takes connection `id` out once its head has arrived (or it ended);
    /// false if it was dropped meanwhile.
    fn remove(&self, id: Option<u64>) -> bool {
        let Some(id) = id else { return true };
        let mut guard = self.streams.lock().unwrap_or_else(|e| e.into_inner());
        guard.1.remove(&id).is_some()
    }

    /// Shuts the oldest waiting connection down; false if none waits.
    fn drop_oldest(&self) -> bool {
        let mut guard = self.streams.lock().unwrap_or_else(|e| e.into_inner());
        match guard.1.pop_first() {
            Some((_, stream)) => {
                let _ = stream.shutdown(Shutdown::Both);
                true
            }
            None => false,
        }
    }

    /// Shuts every waiting connection down (the server stops).
    fn drop_all(&self) {
        while self.drop_oldest() {}
    }
}

/// Answers 503 to a connection over the limit, without reading it.
fn refuse_busy(mut stream: TcpStream, options: ServerOptions) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_write_timeout(Some(options.write_timeout));
    let r = Response::text(503, "Service Unavailable", "too many connections");
    let _ = r.write_to(&mut stream, true);
}

/// A connection's request head: the bytes that came with the connection,
/// then what arrives before the head deadline. `Ok(None)`: the client
/// closed (or was shut down to make room) before sending anything.
fn read_request_head(
    stream: &TcpStream,
    early: Vec<u8>,
    options: ServerOptions,
) -> io::Result<Option<Result<Vec<u8>, http::Refusal>>> {
    stream.set_nonblocking(false)?;
    let mut reader = early.as_slice().chain(Deadline {
        stream,
        until: Instant::now() + options.head_timeout,
    });
    http::read_head(&mut reader)
}

/// Refuses or routes a request head, answers within the write deadline,
/// closes.
fn answer(
    mut stream: TcpStream,
    head: Result<Vec<u8>, http::Refusal>,
    site: &Site,
    options: ServerOptions,
    loopback_only: bool,
) -> io::Result<()> {
    stream.set_write_timeout(Some(options.write_timeout))?;
    let _ = stream.set_nodelay(true);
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
    stream: &'a TcpStream,
    until: Instant,
}

impl Read for Deadline<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let left = self.until.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        self.stream.set_read_timeout(Some(left))?;
        let mut s = self.stream;
        s.read(buf)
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
            Running::serving(b"glTF...".to_vec(), options)
        }

        /// A server of `model`.
        pub fn serving(model: Vec<u8>, options: ServerOptions) -> Running {
            let server = Server::bind("127.0.0.1", 0, Site::new(model), options)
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

    /// Whether the server closed `s` (end of file or reset), waiting at most
    /// `wait` for it.
    fn closed_by_server(s: &mut TcpStream, wait: Duration) -> bool {
        // no wait at all: look without blocking
        s.set_nonblocking(wait.is_zero()).unwrap();
        if !wait.is_zero() {
            s.set_read_timeout(Some(wait)).unwrap();
        }
        let mut b = [0u8; 64];
        let read = s.read(&mut b);
        s.set_nonblocking(false).unwrap();
        match read {
            Ok(0) => true,
            Ok(_) => false,
            Err(e) => !matches!(
                e.kind(),
                io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
            ),
        }
    }

    #[test]
    fn issue_14_6_when_full_the_oldest_idle_connection_makes_room() {
        let run = Running::start(ServerOptions {
            max_connections: 4,
            ..ServerOptions::default()
        });
        let mut idle: Vec<TcpStream> = (0..4)
            .map(|_| {
                let s = TcpStream::connect(run.addr).unwrap();
                // accepted in this order
                thread::sleep(Duration::from_millis(50));
                s
            })
            .collect();
        let get = run.exchange(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
        assert!(get.starts_with("HTTP/1.1 200 OK\r\n"), "{get}");
        // the first idle socket was dropped, the newer ones are still open
        assert!(closed_by_server(&mut idle[0], Duration::from_secs(2)));
        for s in &mut idle[1..] {
            assert!(!closed_by_server(s, Duration::from_millis(100)));
        }
    }

    #[test]
    fn issue_14_6_when_full_of_answers_being_written_a_new_connection_gets_503() {
        let run = Running::serving(
            vec![7u8; 16 << 20],
            ServerOptions {
                max_connections: 2,
                ..ServerOptions::default()
            },
        );
        // two readers that never read: their answers are being written
        let _stalled: Vec<TcpStream> = (0..2)
            .map(|_| {
                let mut s = TcpStream::connect(run.addr).unwrap();
                s.write_all(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
                    .unwrap();
                s
            })
            .collect();
        thread::sleep(Duration::from_millis(300));
        let busy = run.exchange(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
        assert!(busy.starts_with("HTTP/1.1 503 "), "{busy}");
    }

    #[test]
    fn issue_14_6_a_reconnecting_slowloris_lets_normal_requests_through() {
        let max = 16;
        let run = Running::start(ServerOptions {
            max_connections: max,
            ..ServerOptions::default()
        });
        let addr = run.addr;
        let stop = Arc::new(AtomicBool::new(false));
        let reconnects = Arc::new(AtomicUsize::new(0));
        // twice as many trickling sockets as the server has slots, each
        // sending one byte of a head that never ends every 200 ms and
        // reconnecting as soon as the server drops it
        let attackers: Vec<_> = (0..4)
            .map(|_| {
                let (stop, reconnects) = (stop.clone(), reconnects.clone());
                thread::spawn(move || {
                    let open = || {
                        let mut s = TcpStream::connect(addr).unwrap();
                        let _ = s.write_all(b"GET / HTTP/1.1\r\n");
                        s
                    };
                    let mut socks: Vec<TcpStream> = (0..max / 2).map(|_| open()).collect();
                    while !stop.load(Ordering::Relaxed) {
                        for s in &mut socks {
                            if s.write_all(b"X").is_err() || closed_by_server(s, Duration::ZERO) {
                                *s = open();
                                reconnects.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                        thread::sleep(Duration::from_millis(200));
                    }
                })
            })
            .collect();
        thread::sleep(Duration::from_millis(500));
        let mut served = 0;
        let mut other = Vec::new();
        for _ in 0..25 {
            let get = run.exchange(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
            if get.starts_with("HTTP/1.1 200 OK\r\n") {
                served += 1;
            } else {
                other.push(get);
            }
        }
        stop.store(true, Ordering::Relaxed);
        for a in attackers {
            a.join().unwrap();
        }
        assert!(
            reconnects.load(Ordering::Relaxed) > 0,
            "the attack never filled the server"
        );
        assert_eq!(
            served, 25,
            "answered among the slowloris; others: {other:?}"
        );
    }

    #[test]
    fn issue_14_6_forty_clients_that_never_read_a_5_mib_model_block_no_one() {
        let model: Vec<u8> = (0..5 << 20).map(|i: u32| (i % 251) as u8).collect();
        let run = Running::serving(model.clone(), ServerOptions::default());
        let stalled: Vec<TcpStream> = (0..40)
            .map(|_| {
                let mut s = TcpStream::connect(run.addr).unwrap();
                s.write_all(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
                    .unwrap();
                s
            })
            .collect();
        thread::sleep(Duration::from_millis(300));
        for _ in 0..5 {
            // exchange waits at most 10 s, a third of the write deadline
            // that the stalled clients hold their threads for
            let get = run.exchange(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
            assert!(
                get.starts_with("HTTP/1.1 200 OK\r\n"),
                "{}",
                &get[..get.len().min(200)]
            );
            let page = run.exchange(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
            assert!(page.starts_with("HTTP/1.1 200 OK\r\n"), "{page}");
        }
        let mut s = TcpStream::connect(run.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.write_all(b"GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            .unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        assert!(out.ends_with(&model), "the whole model arrives");
        drop(stalled);
    }
}
