//! `skylit view`: the flags, the in-memory bake of a city model (or a GLB
//! read as it is, or a tileset served from its folder), then the viewer's
//! server until Ctrl-C.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use skylit::bake::BakeOptions;
use skylit::options::AtlasOptions;
use skylit_viewer::{Server, ServerOptions, Site};

/// Flags of `skylit view`.
#[derive(clap::Args)]
pub(crate) struct ViewArgs {
    /// A GLB from `skylit bake` (served as it is), a 3D Tiles tileset
    /// (`DIR/tileset.json` or `DIR`, streamed from its folder), or model
    /// files that form one scene (baked first, in memory, with the bake's
    /// defaults).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Address to listen on; anything but loopback exposes the model to
    /// the network.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    /// Port to listen on; 0 picks a free one.
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// Do not open a browser; only print the URL.
    #[arg(long)]
    no_open: bool,
    /// Texel size of the light maps in metres; default: automatic, with a
    /// quarter of skylit bake's texels.
    #[arg(long)]
    texel_size: Option<f32>,
    #[command(flatten)]
    sky: crate::SkyArgs,
    #[command(flatten)]
    read: crate::ReadArgs,
    /// No progress bar and no bake summary.
    #[arg(short, long)]
    quiet: bool,
}

/// Runs `skylit view`.
pub(crate) fn run(args: ViewArgs) -> Result<ExitCode> {
    // Ctrl-C: stops the server, or, during the bake, removes its folder and exits
    let interrupt = Arc::new(Interrupt::default());
    let handler = interrupt.clone();
    ctrlc::set_handler(move || handler.fire()).context("installing the Ctrl-C handler")?;

    // what is shown: a tileset from its folder, a GLB as it is, or a bake of the inputs
    let (name, site) = match args.files.as_slice() {
        [one] if tileset_file(one).is_some() => {
            let file = tileset_file(one).expect("checked");
            let facts = skylit_viewer::check_tileset(&file)?;
            let dir = file.parent().unwrap_or(Path::new("."));
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            let entry = file
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default();
            let shown = file.display().to_string();
            let site = Site::tileset(skylit_viewer::Folder::new(dir)?, entry, &shown)?;
            let name = format!(
                "{shown} (3D Tiles {}, {} tiles, {} with content)",
                facts.version, facts.tiles, facts.contents
            );
            (name, site)
        }
        [one] if is_glb(one) => {
            let bytes = std::fs::read(one).with_context(|| format!("reading {}", one.display()))?;
            skylit_viewer::check_glb(&one.display().to_string(), &bytes)?;
            (one.display().to_string(), Site::new(bytes))
        }
        files => {
            if let Some(glb) = files.iter().find(|f| is_glb(f)) {
                anyhow::bail!(
                    "{}: a GLB is viewed alone, not together with model files",
                    glb.display()
                );
            }
            if let Some(tileset) = files.iter().find(|f| tileset_file(f).is_some()) {
                anyhow::bail!(
                    "{}: a tileset is viewed alone, not together with other files",
                    tileset.display()
                );
            }
            let joined = files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ");
            (joined, Site::new(bake_in_memory(&args)?))
        }
    };

    // the server
    let server = Server::bind(&args.host, args.port, site, ServerOptions::default())?;
    // from here Ctrl-C only stops the server (set before the URL line, which
    // scripts wait for and may answer with a signal at once)
    interrupt.serving.store(true, Ordering::SeqCst);
    let url = server.url();
    println!(
        "skylit view: {} at {url}",
        skylit::escape_for_terminal(&name)
    );
    if !server.is_loopback() {
        println!(
            "skylit view: listening on {} — reachable from other machines",
            server.local_addr()
        );
    }
    println!("skylit view: press Ctrl-C to stop");
    // the URL line is what scripts wait for
    use std::io::Write;
    std::io::stdout().flush().ok();
    if !args.no_open {
        if let Err(why) = skylit_viewer::open_browser(&url) {
            eprintln!("skylit view: no browser opened ({why}); open {url} yourself");
        }
    }

    // serve until Ctrl-C (or SIGTERM)
    server.serve(&interrupt.stop)?;
    println!("skylit view: stopped");
    Ok(ExitCode::SUCCESS)
}

/// What Ctrl-C does, which depends on how far `run` got.
#[derive(Default)]
struct Interrupt {
    /// Set by Ctrl-C; the server stops when it sees it.
    stop: AtomicBool,
    /// The server is running: Ctrl-C only sets `stop`.
    serving: AtomicBool,
}

impl Interrupt {
    fn fire(&self) {
        self.stop.store(true, Ordering::SeqCst);
        if self.serving.load(Ordering::SeqCst) {
            return;
        }
        // still baking in memory: nothing to leave behind
        eprintln!("skylit view: interrupted");
        std::process::exit(130);
    }
}

/// The tileset document `path` names: a folder's `tileset.json`, or a file
/// whose name ends in `tileset.json` (`tileset.json`, `city.tileset.json`);
/// other `.json` files are city models (CityJSON).
fn tileset_file(path: &Path) -> Option<PathBuf> {
    if path.is_dir() {
        let file = path.join("tileset.json");
        return file.is_file().then_some(file);
    }
    let name = path.file_name()?.to_str()?.to_ascii_lowercase();
    name.ends_with("tileset.json").then(|| path.to_path_buf())
}

fn is_glb(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
}

/// Bakes the inputs as `skylit bake` would, in memory, and returns the
/// GLB's bytes (every image embedded; nothing is written).
fn bake_in_memory(args: &ViewArgs) -> Result<Vec<u8>> {
    let options = BakeOptions {
        inputs: args.files.clone(),
        output: None,
        read: args.read.options(),
        atlas: AtlasOptions {
            texel_size_m: args.texel_size,
            max_texels: args.read.max_texels(),
            texel_budget: skylit::pipeline::PREVIEW_TEXEL_BUDGET,
            ..AtlasOptions::default()
        },
        ao: args.sky.settings(true),
        mode: Default::default(),
        max_edge_m: None,
        occlusion: Default::default(),
        png16: false,
        look: Default::default(),
        visibility: Default::default(),
        sun: Default::default(),
        facade: Some(Default::default()),
    };
    let progress = crate::bar::Bar::new(args.quiet);
    let baked = skylit::bake::bake_in_memory(&options, &progress)?;
    if !args.quiet {
        crate::say(&skylit::bake::render_summary(&baked.summary));
    }
    Ok(skylit::output::encode_glb(&baked.model)?)
}
