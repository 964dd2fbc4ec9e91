//! Subcommands of the `repose` CLI.

mod body;
mod load;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "repose",
    version,
    about = "Reposition human body finite-element models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Convert a model: LS-DYNA deck (.k/.key/.dyn) to FE-glTF (.glb) and back, or deck to deck.
    Convert {
        /// Input model (.k, .key, .dyn or .glb).
        input: PathBuf,
        /// Output file (.glb, .k, .key or .dyn).
        #[arg(short, long)]
        output: PathBuf,
        /// Write the whole model as one self-contained deck, even when the input was a deck with includes.
        #[arg(long)]
        single: bool,
        /// Write only a `*NODE` include with the model's node ids.
        #[arg(long, conflicts_with = "single")]
        nodes_only: bool,
    },
    /// Print counts, parts by kind, bounding box and validation findings of a model.
    Info {
        /// Input model (.k, .key, .dyn or .glb).
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Do not read `*INCLUDE` files (report the main file alone).
        #[arg(long)]
        no_includes: bool,
    },
    /// Build the reference body from the Anny skin and rig (fetch them with scripts/fetch-anny.sh).
    Body {
        /// Mesh resolution: coarse (~30k nodes), standard (~150k), fine (~1M).
        #[arg(long, default_value = "standard")]
        level: String,
        /// The Anny data: a folder holding anny/data/... or the anny-0.6.2 wheel (default: the cache of
        /// scripts/fetch-anny.sh).
        #[arg(long)]
        anny: Option<PathBuf>,
        /// Output: .glb (binding inside) or .k (binding beside it as OUT.binding.json).
        #[arg(short, long)]
        output: PathBuf,
        /// Print the quality report (JSON).
        #[arg(long)]
        report: bool,
    },
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Convert {
            input,
            output,
            single,
            nodes_only,
        } => load::convert(&input, &output, single, nodes_only),
        Command::Info {
            file,
            json,
            no_includes,
        } => load::info(&file, json, !no_includes),
        Command::Body {
            level,
            anny,
            output,
            report,
        } => body::run(&level, anny.as_deref(), &output, report),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("repose: {e:#}");
            ExitCode::FAILURE
        }
    }
}
