//! `skylit check`: the flags, the library's check, the report files, the
//! summary and the exit code (0: the check ran, findings or not; 1: it
//! could not run; 3: a finding of a `--fail-on` kind).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use skylit::check::{CheckOptions, FindingKind, DEFAULT_LIGHT_RAYS, DEFAULT_TOLERANCE_M};

/// The exit status when a finding of a `--fail-on` kind was found.
const EXIT_FINDINGS: u8 = 3;

/// Flags of `skylit check`.
#[derive(clap::Args)]
pub(crate) struct CheckArgs {
    /// Model files that form one scene: buildings and terrain (TINRelief,
    /// CityJSON LandUse), several files together.
    #[arg(required = true)]
    models: Vec<PathBuf>,
    /// Print the JSON report on standard output (the summary goes to
    /// standard error).
    #[arg(long)]
    json: bool,
    /// Write the JSON report to this file.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write the flagged footprints as GeoJSON (input CRS) to this file.
    #[arg(long)]
    geojson: Option<PathBuf>,
    /// Gaps within ± this many metres are well placed.
    #[arg(long, default_value_t = DEFAULT_TOLERANCE_M)]
    tolerance: f64,
    /// Exit with status 3 when a finding of one of these kinds is found
    /// (floating, sunk, no-terrain, intersecting, duplicate, far-outside).
    #[arg(long, value_delimiter = ',', value_parser = parse_kind)]
    fail_on: Vec<FindingKind>,
    /// Rays per probe point of the light evidence (the sky light at the
    /// foot of flagged buildings and of their well-placed neighbours).
    #[arg(long, default_value_t = DEFAULT_LIGHT_RAYS)]
    light_rays: u32,
    /// No light evidence (only the geometry checks).
    #[arg(long)]
    no_light: bool,
    #[command(flatten)]
    read: crate::ReadArgs,
    /// No summary and no progress.
    #[arg(short, long)]
    quiet: bool,
}

fn parse_kind(s: &str) -> Result<FindingKind, String> {
    FindingKind::parse(s).ok_or_else(|| {
        let names: Vec<&str> = FindingKind::ALL.iter().map(|k| k.name()).collect();
        format!("'{s}' is not one of {}", names.join(", "))
    })
}

/// Runs `skylit check`.
pub(crate) fn run(args: CheckArgs) -> Result<ExitCode> {
    let options = CheckOptions {
        read: args.read.options(),
        tolerance_m: args.tolerance,
        light_rays: (!args.no_light).then_some(args.light_rays),
        fail_on: args.fail_on,
        ..CheckOptions::new(args.models)
    };
    let progress = crate::bar::Bar::new(args.quiet);
    let result = skylit::check::check(&options, &progress)?;

    // the files
    let json =
        serde_json::to_string_pretty(&result.report).context("writing the JSON report")? + "\n";
    if let Some(path) = &args.output {
        skylit_export::write_atomic(path, json.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.geojson {
        let text =
            serde_json::to_string_pretty(&result.geojson()).context("writing the GeoJSON")? + "\n";
        skylit_export::write_atomic(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }

    // what the terminal shows
    if args.json {
        print!("{json}");
    }
    if !args.quiet {
        for w in &result.warnings {
            eprintln!("skylit: {w}");
        }
        let summary = result.summary();
        if args.json {
            eprint!("{summary}");
        } else {
            print!("{summary}");
        }
    }
    Ok(if result.failed() {
        ExitCode::from(EXIT_FINDINGS)
    } else {
        ExitCode::SUCCESS
    })
}
