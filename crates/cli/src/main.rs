//! The `skylit` command line: flags become typed options, the library runs,
//! the summary is printed and the exit code chosen.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use skylit::{Lod, LodChoice, ReadOptions};

#[derive(Parser)]
#[command(name = "skylit", version, about = "Bakes daylight into 3D city models")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a model file holds: format, CRS, extent, objects, surfaces,
    /// polygons, triangles, appearances and diagnostics.
    Info {
        /// CityGML (.gml, .xml, .gz, .zip) or CityJSON (.json, .jsonl) files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
}

/// Flags that choose what is read.
#[derive(clap::Args)]
struct ReadArgs {
    /// Level of detail to use (e.g. 2 or 2.2); default: each object's highest.
    #[arg(long, value_parser = parse_lod)]
    lod: Option<Lod>,
    /// Appearance theme to use; default: the first theme in the file.
    #[arg(long)]
    theme: Option<String>,
}

impl ReadArgs {
    fn options(&self) -> ReadOptions {
        ReadOptions {
            lod: self.lod.map_or(LodChoice::Highest, LodChoice::Exact),
            theme: self.theme.clone(),
        }
    }
}

fn parse_lod(s: &str) -> Result<Lod, String> {
    Lod::parse(s).ok_or_else(|| format!("'{s}' is not a LoD (0 to 4, optionally with .1 to .9)"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("skylit: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Info { files, json, read } => info(&files, json, &read.options()),
    }
}

fn info(files: &[PathBuf], json: bool, options: &ReadOptions) -> Result<ExitCode> {
    let mut reports = Vec::new();
    let mut failed = false;
    for file in files {
        match skylit::info::info_file(file, options) {
            Ok(r) => reports.push(r),
            Err(e) => {
                eprintln!("skylit: {e}");
                failed = true;
            }
        }
    }
    if json {
        let doc = if files.len() == 1 {
            serde_json::to_value(reports.first())?
        } else {
            serde_json::json!({ "files": reports, "total": skylit::info::total(&reports) })
        };
        println!("{}", serde_json::to_string_pretty(&doc).context("writing JSON")?);
    } else {
        for r in &reports {
            print!("{}", skylit::info::render_text(r));
        }
        if reports.len() > 1 {
            print!("{}", skylit::info::render_text(&skylit::info::total(&reports)));
        }
    }
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
