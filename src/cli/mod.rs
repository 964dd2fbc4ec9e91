//! Subcommands of the `repose` CLI.

mod load;
mod quality;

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
    /// Mesh quality (pre-processor and Verdict conventions) and explicit time step.
    Quality(quality::QualityArgs),
    /// Quality over a range of one motion, in the form of the positioning paper's Table I.
    Sweep(quality::SweepArgs),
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
        Command::Quality(args) => {
            load::load(&args.model).and_then(|m| quality::run_quality(&args, &m.model))
        }
        Command::Sweep(args) => quality::run_sweep(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("repose: {e:#}");
            ExitCode::FAILURE
        }
    }
}
