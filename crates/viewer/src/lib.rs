//! The interactive viewer: one baked GLB in, a local web page out.
//!
//! A small HTTP/1.1 server on `std::net` answers exactly the page's own
//! assets (HTML, ES modules, CSS, embedded in the binary from `web/`) and
//! `/model.glb`, the model it was started for; every other path is 404,
//! and nothing is ever read from disk. The page is a WebGL2 viewer of its
//! own (`web/*.js`, no build step) that shades as `skylit render` does:
//! `base × (ambient × A + sun × max(0, n·s))`.
//!
//! - [`site`]: [`Site`] — the route table: which path answers which bytes.
//! - [`http`]: request heads parsed with limits, responses written.
//! - [`server`]: [`Server`] — bind, accept, one thread per connection
//!   (bounded), timeouts, stop on a flag.
//! - [`browser`]: [`open_browser`] — the platform's default browser.
//! - [`glb`]: [`check_glb`] — is a file a GLB at all, before it is served.

pub mod browser;
pub mod glb;
pub mod http;
pub mod server;
pub mod site;

pub use browser::open_browser;
pub use glb::check_glb;
pub use server::{Server, ServerOptions};
pub use site::Site;

/// Why the viewer could not start or serve.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// The address could not be bound (in use, not an address of this machine, …).
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The host name did not resolve to any address.
    #[error("{host}: not an address to listen on")]
    NoAddress {
        /// The host asked for.
        host: String,
    },
    /// The listening socket failed after it was bound.
    #[error("serving on {addr}: {source}")]
    Accept {
        /// The bound address.
        addr: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The model to serve is not a GLB.
    #[error("{file}: not a GLB file: {what}")]
    NotGlb {
        /// The file (or a name for bytes made in memory).
        file: String,
        /// What was wrong.
        what: String,
    },
}
