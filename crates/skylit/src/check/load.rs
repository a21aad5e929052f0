//! Reading for the check: the scene as every command reads it, plus what
//! the scene does not keep — each object's source line and each file's
//! header (declared envelope, CRS) — gathered by a sink that hands
//! everything on to the [`SceneBuilder`].

use std::path::PathBuf;

use skylit_read::{
    CityObject, Envelope, Header, LateAppearance, Material, ModelSink, ReadOptions, Texture,
};
use skylit_scene::{Scene, SceneBuilder, SceneError};

/// One input file's header.
#[derive(Debug, Clone)]
pub struct InputFile {
    /// The path as given.
    pub path: PathBuf,
    /// Its header (`None` when the reader gave none, which readers do not).
    pub header: Option<Header>,
    /// The declared envelope in source coordinates, if any.
    pub envelope: Option<Envelope>,
}

/// The scene and what the check needs besides.
#[derive(Debug)]
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// Source line of each scene object (parallel to `scene.objects`).
    pub lines: Vec<u32>,
    /// The inputs, in the order given (parallel to `scene.inputs`).
    pub files: Vec<InputFile>,
}

/// Reads every file into one scene (as [`skylit_scene::load`] does),
/// keeping object lines and file headers.
pub fn load(paths: &[PathBuf], options: &ReadOptions) -> Result<Loaded, SceneError> {
    if paths.is_empty() {
        return Err(SceneError::NoInputs);
    }
    let mut tee = Tee {
        builder: SceneBuilder::new(),
        lines: Vec::new(),
        files: Vec::new(),
    };
    for path in paths {
        tee.builder.begin_input(path);
        tee.files.push(InputFile {
            path: path.clone(),
            header: None,
            envelope: None,
        });
        let report =
            skylit_read::read_path(path, options, &mut tee).map_err(|source| SceneError::Read {
                file: path.clone(),
                source,
            })?;
        tee.builder.merge_diagnostics(report.diagnostics);
    }
    let Tee {
        builder,
        lines,
        files,
    } = tee;
    Ok(Loaded {
        scene: builder.build(),
        lines,
        files,
    })
}

/// Hands everything on to the builder and notes lines and headers.
struct Tee {
    builder: SceneBuilder,
    lines: Vec<u32>,
    files: Vec<InputFile>,
}

impl ModelSink for Tee {
    fn header(&mut self, header: &Header) {
        if let Some(f) = self.files.last_mut() {
            f.header = Some(header.clone());
            f.envelope = header.envelope;
        }
        self.builder.header(header);
    }

    fn material(&mut self, material: Material) -> u32 {
        self.builder.material(material)
    }

    fn texture(&mut self, texture: Texture) -> u32 {
        self.builder.texture(texture)
    }

    fn object(&mut self, object: CityObject) {
        let line = object.line;
        let before = self.builder.object_count();
        self.builder.object(object);
        // objects of a file in another CRS are skipped by the builder
        if self.builder.object_count() > before {
            self.lines.push(line);
        }
    }

    fn late_appearance(&mut self, appearance: LateAppearance) {
        self.builder.late_appearance(appearance);
    }

    fn finish(&mut self) {
        self.builder.finish();
    }
}
