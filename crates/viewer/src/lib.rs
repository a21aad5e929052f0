//! The interactive viewer: one baked GLB or a 3D Tiles tileset in, a
//! local web page out.
//!
//! A small HTTP/1.1 server on `std::net` answers exactly the page's own
//! assets (HTML, ES modules, CSS, embedded in the binary from `web/`) and
//! either `/model.glb`, the model it was started for, held in memory, or
//! the files of one tileset's folder below `/tileset/`, streamed from disk
//! under strict path rules ([`folder`]); every other path is 404. The page
//! is a WebGL2 viewer of its own (`web/*.js`, no build step) that shades as
//! `skylit render` does: `base × (ambient × A + sun × max(0, n·s))`; a
//! tileset it streams as a 3D Tiles client does (`web/tiles.js`).
//!
//! - [`site`]: [`Site`] — the route table: which path answers which bytes.
//! - [`folder`]: [`Folder`] — a tileset's folder, file by file.
//! - [`http`]: request heads parsed with limits, responses written.
//! - [`server`]: [`Server`] — bind, accept, one thread per connection
//!   (bounded), timeouts, stop on a flag.
//! - [`browser`]: [`open_browser`] — the platform's default browser.
//! - [`glb`]: [`check_glb`] — is a file a GLB at all, before it is served.
//! - [`tileset`]: [`check_tileset`] — is a file a tileset, and how big.

pub mod browser;
pub mod folder;
pub mod glb;
pub mod http;
pub mod server;
pub mod site;
pub mod tileset;

pub use browser::open_browser;
pub use folder::Folder;
pub use glb::check_glb;
pub use server::{Server, ServerOptions};
pub use site::Site;
pub use tileset::{check_tileset, TilesetFacts};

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
    /// The tileset's folder cannot be served.
    #[error("{dir}: {what}")]
    Folder {
        /// The folder.
        dir: String,
        /// What was wrong.
        what: String,
    },
    /// The file to serve as a tileset is not one.
    #[error("{file}: not a 3D Tiles tileset: {what}")]
    NotTileset {
        /// The file.
        file: String,
        /// What was wrong.
        what: String,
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
