//! `skylit bake --format glb,citygml` (or `glb,cityjson`): one bake,
//! several outputs. The GLB as [`super::bake`] writes it, and the city
//! model itself with the light written back ([`crate::writeback`]) in the
//! input's own format, both from the same light maps; the light-map pages
//! (`<stem>_lightmap_<i>.png`) are written once beside them and both refer
//! to them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use skylit_export::{GreyImage, PngDepth};

use super::{checked_outputs, BakeOptions, BakeSummary, Mode};
use crate::progress::Progress;
use crate::writeback::{write_citygml, write_cityjson, Light};
use crate::Error;

/// What `skylit bake` writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Formats {
    /// The GLB (`--format glb`, the default).
    pub glb: bool,
    /// The CityGML input copied with the light inserted (`--format citygml`).
    pub citygml: bool,
    /// The CityJSON or CityJSONSeq input copied with the light inserted
    /// (`--format cityjson`).
    pub cityjson: bool,
    /// Theme of the written appearance (`--light-theme`, default `skylit`).
    pub theme: String,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            glb: true,
            citygml: false,
            cityjson: false,
            theme: "skylit".into(),
        }
    }
}

/// Bakes once and writes every format asked for. With `-o`, its name
/// (without extension) is the stem of every output; without, the first
/// input's (the CityGML copy then gets `_skylit` so it never is the input).
pub fn bake_to(
    options: &BakeOptions,
    formats: &Formats,
    progress: &dyn Progress,
) -> Result<BakeSummary, Error> {
    let kind = match (formats.citygml, formats.cityjson) {
        (false, false) => return super::bake(options, progress),
        (true, false) => ModelFormat::CityGml,
        (false, true) => ModelFormat::CityJson,
        (true, true) => {
            return Err(Error::InvalidOption {
                option: "--format",
                reason: "citygml and cityjson together: the light is written into the \
                         input's own format, one of them"
                    .into(),
            })
        }
    };
    let flag = kind.flag();
    let total = Instant::now();
    options.ao.check()?;

    // check everything that can fail before the long work
    if options.mode != Mode::Texels {
        return Err(Error::InvalidOption {
            option: flag,
            reason: "the light is written as light-map textures: needs --mode texels".into(),
        });
    }
    let [input] = options.inputs.as_slice() else {
        return Err(Error::InvalidOption {
            option: flag,
            reason: format!(
                "writes the light into one model file; {} inputs given",
                options.inputs.len()
            ),
        });
    };
    if theme_problem(&formats.theme) {
        return Err(Error::InvalidOption {
            option: "--light-theme",
            reason: format!("'{}' is empty or has control characters", formats.theme),
        });
    }
    let seq = match kind {
        ModelFormat::CityGml => {
            check_is_xml(input)?;
            false
        }
        ModelFormat::CityJson => is_cityjson_seq(input)?,
    };
    let (glb_path, model_path) = paths(options, input, kind, seq);
    let mut outputs = match kind {
        ModelFormat::CityGml => checked_outputs(
            &options.inputs,
            &model_path,
            &["gml", "xml"],
            "a CityGML file (.gml)",
        )?,
        ModelFormat::CityJson => checked_outputs(
            &options.inputs,
            &model_path,
            &["json", "jsonl"],
            "a CityJSON file (.city.json, .city.jsonl)",
        )?,
    };
    if formats.glb {
        outputs.check(&glb_path)?;
        skylit_export::check_extension(&glb_path, &["glb"], "a binary glTF (GLB)")?;
    }

    // one bake, kept in memory
    let loaded = crate::pipeline::load(&options.inputs, &options.read, progress)?;
    let stem = super::model_stem(&model_path);
    let (out, kept) = super::bake_scene_keeping(loaded, options, Some(&stem), progress)?;
    let super::BakeOutput {
        model,
        mut summary,
        beside,
    } = out;
    summary.warnings.extend(super::ignored_options(options));
    summary.inputs = vec![input.display().to_string()];
    let kept = kept.expect("a texel bake keeps its light maps");

    // the GLB with the pages beside, or the pages alone
    let t = Instant::now();
    progress.stage("writing", 0);
    let page_names: Vec<String> = (0..kept.bake.maps.pages.len())
        .map(|i| format!("{stem}_lightmap_{i}.png"))
        .collect();
    let dir = model_path.parent().unwrap_or(Path::new("")).to_path_buf();
    for (name, bytes) in &beside {
        outputs.write(&dir.join(name), bytes)?;
    }
    if formats.glb {
        skylit_export::add_glb(&mut outputs, &glb_path, &model)?;
    } else {
        let depth = if options.png16 {
            PngDepth::Sixteen
        } else {
            PngDepth::Eight
        };
        for (page, name) in kept.bake.maps.pages.iter().zip(&page_names) {
            let image = GreyImage {
                width: page.width,
                height: page.height,
                values: &page.values,
            };
            let bytes = skylit_export::encode_grey_png(image, depth)?;
            outputs.write(&skylit_export::path_inside(&dir, name)?, &bytes)?;
        }
    }
    drop(model);

    // the city model with the light
    let light = Light::new(&kept.scene, &kept.bake.atlas, &kept.bake.maps);
    let uris: Vec<String> = page_names
        .iter()
        .map(|n| crate::writeback::uri_escape(n))
        .collect();
    let file = outputs.create(&model_path)?;
    let mut writer = std::io::BufWriter::with_capacity(256 * 1024, file);
    match kind {
        ModelFormat::CityGml => {
            let report = write_citygml(input, 0, &light, &uris, &formats.theme, &mut writer)?;
            citygml_notes(&mut summary, &report, &formats.theme);
        }
        ModelFormat::CityJson => {
            let report = write_cityjson(input, 0, &light, &uris, &formats.theme, &mut writer)?;
            cityjson_notes(&mut summary, &report, &formats.theme);
        }
    }
    writer.flush().map_err(|source| Error::Io {
        file: model_path.display().to_string(),
        source,
    })?;
    drop(writer);
    if light.split_polygons > 0 {
        summary.model_notes.push(format!(
            "{} polygons lie in several light-map charts (large relief polygons): not textured, in the attributes only",
            light.split_polygons
        ));
    }

    super::commit_outputs(outputs, summary, t, total)
}

/// The model format the light is written back in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ModelFormat {
    CityGml,
    CityJson,
}

impl ModelFormat {
    fn flag(self) -> &'static str {
        match self {
            ModelFormat::CityGml => "--format citygml",
            ModelFormat::CityJson => "--format cityjson",
        }
    }
}

/// The summary lines of a CityGML copy.
fn citygml_notes(summary: &mut BakeSummary, report: &crate::writeback::CityGmlReport, theme: &str) {
    summary.model_notes.push(format!(
        "CityGML {}: theme '{theme}', {} polygons ({} rings) textured, {} surfaces and {} objects with {}",
        report.version,
        report.polygons,
        report.rings,
        report.surface_attributes,
        report.object_attributes,
        crate::writeback::ATTRIBUTE
    ));
    if report.polygon_ids_added + report.ring_ids_added > 0 {
        summary.model_notes.push(format!(
            "gml:id added to {} polygons and {} rings that had none (texture targets need them)",
            report.polygon_ids_added, report.ring_ids_added
        ));
    }
    if report.shared_polygons > 0 {
        summary.model_notes.push(format!(
            "{} polygons are used more than once (xlink, implicit geometry): one coordinate list each, the first use's light",
            report.shared_polygons
        ));
    }
    summary.model_notes.extend(report.notes.iter().cloned());
}

/// The summary lines of a CityJSON copy.
fn cityjson_notes(
    summary: &mut BakeSummary,
    report: &crate::writeback::CityJsonReport,
    theme: &str,
) {
    let what = if report.seq {
        format!(
            "CityJSONSeq {} ({} features, copied line by line)",
            report.version, report.features
        )
    } else {
        format!("CityJSON {}", report.version)
    };
    summary.model_notes.push(format!(
        "{what}: texture theme '{theme}', {} polygons ({} rings) textured, {} semantic surfaces and {} objects with {}",
        report.polygons,
        report.rings,
        report.surface_attributes,
        report.object_attributes,
        crate::writeback::ATTRIBUTE
    ));
    if report.replaced_attributes > 0 {
        summary.model_notes.push(format!(
            "{} {} values were there already and were replaced",
            report.replaced_attributes,
            crate::writeback::ATTRIBUTE
        ));
    }
    if report.instances > 0 {
        summary.model_notes.push(format!(
            "{} geometry instances not textured (their template is shared by every instance); their light is in the objects' attribute",
            report.instances
        ));
    }
    summary.model_notes.extend(report.notes.iter().cloned());
}

/// The GLB's and the model copy's paths: `-o` without its extension with
/// each format's, or beside the input (the copy with `_skylit`, so that it
/// never is the input).
fn paths(options: &BakeOptions, input: &Path, kind: ModelFormat, seq: bool) -> (PathBuf, PathBuf) {
    let model_ext = match (kind, seq) {
        (ModelFormat::CityGml, _) => "gml",
        (ModelFormat::CityJson, false) => "city.json",
        (ModelFormat::CityJson, true) => "city.jsonl",
    };
    match &options.output {
        Some(o) => {
            let name = o.file_name().and_then(|n| n.to_str()).unwrap_or("skylit");
            let mut stem = name;
            for ext in [".glb", ".gml", ".xml", ".jsonl", ".json", ".city"] {
                stem = stem.strip_suffix(ext).unwrap_or(stem);
            }
            (
                o.with_file_name(format!("{stem}.glb")),
                o.with_file_name(format!("{stem}.{model_ext}")),
            )
        }
        None => {
            let stem = super::model_stem(input);
            (
                input.with_file_name(format!("{stem}.glb")),
                input.with_file_name(format!("{stem}_skylit.{model_ext}")),
            )
        }
    }
}

/// `true` for a CityJSONSeq input, `false` for a CityJSON document;
/// refuses every other input before the bake.
fn is_cityjson_seq(input: &Path) -> Result<bool, Error> {
    match skylit_read::format_of(input).map_err(|source| Error::Read { source })? {
        skylit_read::Format::CityJson => Ok(false),
        skylit_read::Format::CityJsonSeq => Ok(true),
        other => Err(Error::InvalidOption {
            option: "--format cityjson",
            reason: format!(
                "{} is {}, no CityJSON file; the light is written into the input's own format",
                input.display(),
                other.name()
            ),
        }),
    }
}

/// Refuses inputs that are no XML before the bake (a CityJSON input
/// cannot become CityGML).
fn check_is_xml(input: &Path) -> Result<(), Error> {
    let mut text = skylit_read::open_text(input).map_err(|source| Error::Read { source })?;
    let mut first = [0u8; 64];
    let n = std::io::Read::read(&mut text, &mut first).map_err(|source| Error::Io {
        file: input.display().to_string(),
        source,
    })?;
    let starts_xml = first[..n]
        .iter()
        .find(|b| !b.is_ascii_whitespace() && **b != 0xEF && **b != 0xBB && **b != 0xBF)
        == Some(&b'<');
    if !starts_xml {
        return Err(Error::InvalidOption {
            option: "--format citygml",
            reason: format!(
                "{} is no CityGML (XML) file; the light is written into the input's own format",
                input.display()
            ),
        });
    }
    Ok(())
}

/// A theme name that would make a broken or misleading file.
fn theme_problem(theme: &str) -> bool {
    theme.trim().is_empty() || theme.chars().any(char::is_control)
}
