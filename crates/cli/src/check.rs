//! `skylit check`: the flags, the library's check (which writes the report
//! files), the summary and the exit code (0: the check ran, findings or
//! not; 1: it could not run; 2: `--strict` and the inputs have error-level
//! diagnostics; 3: a finding of a `--fail-on` kind).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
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
    /// Write the flagged footprints as GeoJSON to this file, in the input
    /// CRS (named in the GeoJSON 2008 `crs` member, which GDAL and QGIS read).
    #[arg(long)]
    geojson: Option<PathBuf>,
    /// The GeoJSON in WGS 84 longitude, latitude (RFC 7946) instead; needs
    /// an input CRS with an EPSG code.
    #[arg(long, requires = "geojson")]
    wgs84: bool,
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
        report: args.output,
        geojson: args.geojson,
        wgs84: args.wgs84,
        ..CheckOptions::new(args.models)
    };
    let progress = crate::bar::Bar::new(args.quiet);
    let result = skylit::check::check(&options, &progress)?;

    // the report on standard output, or the summary
    if args.json {
        crate::print_out(&result.json())?;
    }
    if !args.quiet {
        for w in &result.warnings {
            crate::say(&format!("skylit: {w}\n"));
        }
        let mut summary = result.summary();
        for o in &result.outputs {
            summary.push_str(&format!("  wrote        {o}\n"));
        }
        if args.json {
            crate::say(&summary);
        } else {
            crate::print_out(&skylit::escape_for_terminal(&summary))?;
        }
    }
    Ok(if result.failed() {
        ExitCode::from(EXIT_FINDINGS)
    } else {
        crate::strict_exit(args.read.strict, &result.warnings)
    })
}
