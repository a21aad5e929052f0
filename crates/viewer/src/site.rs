//! The route table: the page's assets, embedded from `web/` at compile
//! time, `/view.json` (what the page is to show), and either `/model.glb`
//! (one GLB held in memory) or a tileset's folder under
//! [`TILESET_PREFIX`]. A request target is matched exactly (after the query
//! string is cut off) against the fixed list, so nothing a client sends —
//! `/../`, `%2e%2e`, `//`, backslashes, absolute URLs — can reach anything
//! else; below the tileset prefix [`Folder`] applies its own rules (plain
//! names only, nothing outside the folder, never a decoded path).

use std::sync::Arc;

use crate::folder::{plain_name, Folder, TILESET_PREFIX};
use crate::http::{Body, FileBody, Method, Request, Response};

/// One embedded file of the page.
#[derive(Debug, Clone, Copy)]
pub struct Asset {
    /// The exact request path.
    pub path: &'static str,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its bytes.
    pub bytes: &'static [u8],
}

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
const JSON: &str = "application/json";

/// The path the page fetches the model from.
pub const MODEL_PATH: &str = "/model.glb";

/// The path that tells the page what to show: `{"kind": "glb", "url":
/// "/model.glb"}` or `{"kind": "tileset", "url": "/tileset/NAME.json",
/// "name": "…"}`.
pub const VIEW_PATH: &str = "/view.json";

/// `Content-Type` of the model (RFC of the glTF media types).
pub const GLB_TYPE: &str = "model/gltf-binary";

/// Every file of the page.
pub const ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        content_type: HTML,
        bytes: include_bytes!("../web/index.html"),
    },
    Asset {
        path: "/style.css",
        content_type: CSS,
        bytes: include_bytes!("../web/style.css"),
    },
    Asset {
        path: "/main.js",
        content_type: JS,
        bytes: include_bytes!("../web/main.js"),
    },
    Asset {
        path: "/glb.js",
        content_type: JS,
        bytes: include_bytes!("../web/glb.js"),
    },
    Asset {
        path: "/mat.js",
        content_type: JS,
        bytes: include_bytes!("../web/mat.js"),
    },
    Asset {
        path: "/camera.js",
        content_type: JS,
        bytes: include_bytes!("../web/camera.js"),
    },
    Asset {
        path: "/renderer.js",
        content_type: JS,
        bytes: include_bytes!("../web/renderer.js"),
    },
    Asset {
        path: "/controls.js",
        content_type: JS,
        bytes: include_bytes!("../web/controls.js"),
    },
    Asset {
        path: "/tiles.js",
        content_type: JS,
        bytes: include_bytes!("../web/tiles.js"),
    },
    Asset {
        path: "/geo.js",
        content_type: JS,
        bytes: include_bytes!("../web/geo.js"),
    },
];

/// The page's policy: its own scripts, styles and model only; images from
/// blobs (the GLB's embedded textures); no frames, plugins or other hosts.
const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; \
     style-src 'self'; connect-src 'self'; img-src 'self' blob: data:; \
     base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// What the server answers: the page and one model or one tileset.
#[derive(Debug, Clone)]
pub struct Site {
    shown: Shown,
    /// The answer to [`VIEW_PATH`].
    view: Arc<[u8]>,
}

/// What the page shows.
#[derive(Debug, Clone)]
enum Shown {
    /// One GLB, held in memory.
    Model(Arc<[u8]>),
    /// A tileset, read file by file from its folder.
    Tileset(Arc<Folder>),
}

impl Site {
    /// A site serving `model` (the bytes of a GLB) at [`MODEL_PATH`].
    pub fn new(model: Vec<u8>) -> Site {
        Site {
            shown: Shown::Model(model.into()),
            view: format!(r#"{{"kind":"glb","url":"{MODEL_PATH}"}}"#)
                .into_bytes()
                .into(),
        }
    }

    /// A site serving the tileset `entry` (a file name such as
    /// `tileset.json`) of `folder`, and the folder's other files below
    /// [`TILESET_PREFIX`]; `name` is shown on the page.
    pub fn tileset(folder: Folder, entry: &str, name: &str) -> Result<Site, crate::ViewerError> {
        if !plain_name(entry) || !entry.ends_with(".json") {
            return Err(crate::ViewerError::Folder {
                dir: folder.root().display().to_string(),
                what: format!(
                    "{entry:?}: a tileset is served by a plain name ending in .json (A-Z a-z 0-9 . _ -)"
                ),
            });
        }
        let view = format!(
            r#"{{"kind":"tileset","url":"{TILESET_PREFIX}{entry}","name":{}}}"#,
            serde_json::to_string(name).expect("a string serialises")
        );
        Ok(Site {
            shown: Shown::Tileset(Arc::new(folder)),
            view: view.into_bytes().into(),
        })
    }

    /// The answer to `request`: the asset, view, model or tileset file
    /// whose path equals the target without its query, else 404.
    pub fn respond(&self, request: &Request) -> Response {
        let path = request
            .target
            .split_once('?')
            .map_or(request.target.as_str(), |(p, _)| p);
        let (content_type, body) = match (&self.shown, path) {
            (_, VIEW_PATH) => (JSON, Body::Shared(self.view.clone())),
            (Shown::Model(model), MODEL_PATH) => (GLB_TYPE, Body::Shared(model.clone())),
            (Shown::Tileset(folder), p) if p.starts_with(TILESET_PREFIX) => {
                match folder.open(&p[TILESET_PREFIX.len()..]) {
                    Some(f) => (
                        f.content_type,
                        Body::File(Arc::new(FileBody {
                            file: f.file,
                            len: f.len,
                        })),
                    ),
                    None => return Response::not_found(),
                }
            }
            (_, p) => match ASSETS.iter().find(|a| a.path == p) {
                Some(a) => (a.content_type, Body::Static(a.bytes)),
                None => return Response::not_found(),
            },
        };
        Response {
            status: 200,
            reason: "OK",
            headers: vec![
                ("Content-Type", content_type.into()),
                // the model differs from run to run on the same port
                ("Cache-Control", "no-store".into()),
                ("X-Content-Type-Options", "nosniff".into()),
                ("Referrer-Policy", "no-referrer".into()),
                ("Cross-Origin-Resource-Policy", "same-origin".into()),
                ("Content-Security-Policy", CONTENT_SECURITY_POLICY.into()),
            ],
            body,
        }
    }

    /// Whether the body of `request`'s answer is sent (not for HEAD).
    pub fn sends_body(request: &Request) -> bool {
        request.method == Method::Get
    }
}

/// Whether a request's `Host` header may be answered. A server bound to
/// loopback answers only loopback names, so a web page elsewhere cannot
/// read the model through a DNS name that points at 127.0.0.1 (DNS
/// rebinding). Requests without `Host` (HTTP/1.0) come from local tools.
pub fn host_allowed(host: Option<&str>, loopback_only: bool) -> bool {
    let Some(host) = host else {
        return true;
    };
    if !loopback_only {
        return true;
    }
    // strip the port: "[::1]:80" -> "[::1]", "localhost:80" -> "localhost"
    let name = match host.rsplit_once(':') {
        Some((name, port)) if !name.is_empty() && port.bytes().all(|b| b.is_ascii_digit()) => name,
        _ => host,
    };
    let name = name.to_ascii_lowercase();
    name == "localhost"
        || name == "[::1]"
        || name
            .parse::<std::net::Ipv4Addr>()
            .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(target: &str) -> Response {
        let site = Site::new(b"glTF-model".to_vec());
        site.respond(&Request {
            method: Method::Get,
            target: target.into(),
            host: None,
        })
    }

    #[test]
    fn the_page_and_the_model_are_served_with_their_content_types() {
        let want = [
            ("/", HTML),
            ("/main.js", JS),
            ("/glb.js", JS),
            ("/style.css", CSS),
            ("/model.glb", GLB_TYPE),
            ("/model.glb?t=1", GLB_TYPE),
        ];
        for (path, ty) in want {
            let r = get(path);
            assert_eq!(r.status, 200, "{path}");
            assert_eq!(r.header("content-type"), Some(ty), "{path}");
            assert_eq!(r.header("x-content-type-options"), Some("nosniff"));
        }
        assert_eq!(get("/model.glb").body.bytes(), b"glTF-model");
    }

    #[test]
    fn every_module_the_page_imports_is_served() {
        // a module missing from ASSETS would break the page only in a browser
        for a in ASSETS
            .iter()
            .filter(|a| a.content_type == JS || a.path == "/")
        {
            let text = std::str::from_utf8(a.bytes).unwrap();
            for quote in ["'./", "\"./", "\"/"] {
                for part in text.split(quote).skip(1) {
                    let name = part.split(['\'', '"']).next().unwrap_or_default();
                    if name.ends_with(".js") || name.ends_with(".css") {
                        let path = format!("/{}", name.trim_start_matches('/'));
                        assert_eq!(get(&path).status, 200, "{} refers to {path}", a.path);
                    }
                }
            }
        }
    }

    #[test]
    fn traversal_and_unknown_paths_are_404() {
        for target in [
            "/../Cargo.toml",
            "/..",
            "/%2e%2e/%2e%2e/etc/passwd",
            "/%2E%2E%2Fetc%2Fpasswd",
            "/..%2f..%2fetc/passwd",
            "/%252e%252e/etc/passwd",
            "/..\\..\\Cargo.toml",
            "//etc/passwd",
            "/etc/passwd",
            "/./main.js",
            "/main.js/",
            "/web/main.js",
            "/src/lib.rs",
            "/index.html/..",
            "/Model.glb",
            "http://127.0.0.1/main.js",
            "http://example.com/../../etc/passwd",
            "*",
            "/%00",
            "/favicon.ico",
        ] {
            let r = get(target);
            assert_eq!(r.status, 404, "{target}");
            assert!(!r.body.bytes().starts_with(b"glTF"), "{target}");
        }
    }

    #[test]
    fn the_view_names_the_model_or_the_tileset() {
        let r = get("/view.json");
        assert_eq!(r.header("content-type"), Some(JSON));
        assert_eq!(r.body.bytes(), br#"{"kind":"glb","url":"/model.glb"}"#);
        let dir = std::env::temp_dir().join(format!("skylit-site-view-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let site = Site::tileset(Folder::new(&dir).unwrap(), "tileset.json", "out/\"t\"").unwrap();
        let r = site.respond(&Request {
            method: Method::Get,
            target: "/view.json".into(),
            host: None,
        });
        assert_eq!(
            std::str::from_utf8(r.body.bytes()).unwrap(),
            r#"{"kind":"tileset","url":"/tileset/tileset.json","name":"out/\"t\""}"#
        );
        for bad in [
            "../tileset.json",
            "tileset.glb",
            ".tileset.json",
            "a/tileset.json",
        ] {
            assert!(
                Site::tileset(Folder::new(&dir).unwrap(), bad, "x").is_err(),
                "{bad}"
            );
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_tileset_site_serves_its_folder_and_the_page_but_no_model() {
        let dir = std::env::temp_dir().join(format!("skylit-site-tiles-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("tiles/content/0/0")).unwrap();
        std::fs::write(dir.join("tiles/tileset.json"), r#"{"asset":{}}"#).unwrap();
        std::fs::write(dir.join("tiles/content/0/0/0.glb"), "glTF-tile").unwrap();
        std::fs::write(dir.join("other.json"), "secret").unwrap();
        let site = Site::tileset(
            Folder::new(&dir.join("tiles")).unwrap(),
            "tileset.json",
            "t",
        )
        .unwrap();
        let get = |target: &str| {
            site.respond(&Request {
                method: Method::Get,
                target: target.into(),
                host: None,
            })
        };
        let r = get("/tileset/tileset.json");
        assert_eq!((r.status, r.header("content-type")), (200, Some(JSON)));
        assert_eq!(r.body.len(), 12);
        let r = get("/tileset/content/0/0/0.glb?x=1");
        assert_eq!((r.status, r.header("content-type")), (200, Some(GLB_TYPE)));
        assert_eq!(r.header("cache-control"), Some("no-store"));
        let mut sent = Vec::new();
        r.write_to(&mut sent, true).unwrap();
        assert!(sent.ends_with(b"\r\n\r\nglTF-tile"));
        assert_eq!(get("/main.js").status, 200);
        for target in [
            "/model.glb",
            "/tileset/../other.json",
            "/tileset/%2e%2e/other.json",
            "/tileset/..%2fother.json",
            "/tileset//tileset.json",
            "/tileset/",
            "/tileset",
            "/tileset/content/0/0",
            "/other.json",
            "/tileset.json",
        ] {
            assert_eq!(get(target).status, 404, "{target}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn loopback_servers_answer_loopback_host_names_only() {
        for host in [
            "127.0.0.1:8080",
            "localhost:1",
            "LOCALHOST",
            "[::1]:9",
            "127.1.2.3",
        ] {
            assert!(host_allowed(Some(host), true), "{host}");
        }
        for host in [
            "evil.example:8080",
            "192.168.1.2:80",
            "127.0.0.1.evil.example",
            "",
        ] {
            assert!(!host_allowed(Some(host), true), "{host}");
            assert!(host_allowed(Some(host), false), "{host}");
        }
        assert!(host_allowed(None, true));
    }
}
