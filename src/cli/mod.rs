//! Subcommands of the `repose` CLI.

mod body;
mod load;
mod pose;
mod quality;
mod reference;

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
    /// List every motion of joints/: its axis landmarks, normal range and source.
    Joints,
    /// Postures: JSON files and URL fragments.
    Posture {
        #[command(subcommand)]
        command: PostureCommand,
    },
    /// Move a model to a posture: bones rigidly, soft tissue of the joint regions by local dual
    /// kriging (angles in degrees, relative to the model's reference posture).
    Pose {
        /// Input model (.k, .key, .dyn or .glb; default: the standard reference body).
        model: Option<PathBuf>,
        /// One angle, MOTION=DEGREES (repeatable), e.g. --set knee_r.flexion=30.
        #[arg(long, value_name = "MOTION=DEG")]
        set: Vec<String>,
        /// A posture file (or a `#pose=...` URL fragment); --set values override it.
        #[arg(long, value_name = "FILE")]
        posture: Option<String>,
        /// Mirror the posture left to right first.
        #[arg(long)]
        mirror: bool,
        /// Move only the bone segments' nodes rigidly; soft tissue stays where it is.
        #[arg(long)]
        rigid_only: bool,
        /// Merge joint node pairs that were coincident in the reference (nodes of two bones) back
        /// together when the pose separates them.
        #[arg(long)]
        merge_joints: bool,
        /// Turn the region tissue with the joint (kriged segment weights applied to the joint
        /// rotation) instead of the plain kriging blend: keeps tissue volume at large angles.
        #[arg(long, conflicts_with = "rigid_only")]
        rotation_aware: bool,
        /// With a .k output: write the whole deck (every file of a deck input, only node coordinates
        /// changed) instead of the `*NODE` include.
        #[arg(long)]
        deck: bool,
        /// The binding file (default: NAME.binding.json beside a deck, extras.repose.binding in .glb).
        #[arg(long, value_name = "FILE")]
        binding: Option<PathBuf>,
        /// Output file: .glb, or .k/.key/.dyn (the `*NODE` include with the original ids; see --deck).
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        smoothing: pose::SmoothingArgs,
        #[command(flatten)]
        steps: pose::StepArgs,
    },
    /// Write one joint region's kriging problem and repose's answer as JSON, for independent
    /// checking (scripts/explain_check.py compares it with scipy).
    Explain {
        /// Input model (.k, .key, .dyn or .glb; default: the standard reference body).
        model: Option<PathBuf>,
        /// The joint whose region to explain, e.g. knee_r.
        #[arg(long)]
        joint: String,
        /// One angle, MOTION=DEGREES (repeatable).
        #[arg(long, value_name = "MOTION=DEG")]
        set: Vec<String>,
        /// A posture file (or a `#pose=...` URL fragment); --set values override it.
        #[arg(long, value_name = "FILE")]
        posture: Option<String>,
        /// The binding file (default: the model's own).
        #[arg(long, value_name = "FILE")]
        binding: Option<PathBuf>,
        /// Output JSON file.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        smoothing: pose::SmoothingArgs,
    },
    /// Prepare a model's blend table once and write the model as FE-glTF with the table cached inside,
    /// so that `repose pose` and the browser page open it ready to pose.
    Prepare {
        /// Input model (.k, .key, .dyn or .glb; default: the standard reference body).
        model: Option<PathBuf>,
        /// The binding file (default: NAME.binding.json beside a deck, extras.repose.binding in .glb).
        #[arg(long)]
        binding: Option<PathBuf>,
        /// Output file (.glb).
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        smoothing: pose::SmoothingArgs,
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

#[derive(Subcommand)]
enum PostureCommand {
    /// Validate a posture file (or URL fragment): print it, warn about angles beyond the normal
    /// range, exit 1 on an error.
    Check {
        /// Posture JSON file, or a `#pose=...` URL fragment.
        file: String,
    },
    /// Read a model's angles from its landmarks: its anatomical angles (its reference posture) and,
    /// with --reference, the posture that takes the reference model to it.
    Read {
        /// The model to read (.k, .key, .dyn or .glb).
        model: PathBuf,
        /// The same model in its reference posture (same node ids).
        #[arg(long, value_name = "MODEL")]
        reference: Option<PathBuf>,
        /// The binding file (default: the model's own).
        #[arg(long, value_name = "FILE")]
        binding: Option<PathBuf>,
    },
}

pub fn main() -> ExitCode {
    // One line, never a backtrace: a closed pipe (`repose ... | head`) ends quietly, any other panic
    // (a bug) is reported as one.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("unknown");
        if msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        eprintln!("repose: internal error (please report it): {msg}");
    }));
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
        Command::Joints => pose::joints(),
        Command::Posture {
            command: PostureCommand::Check { file },
        } => pose::posture_check(&file),
        Command::Posture {
            command:
                PostureCommand::Read {
                    model,
                    reference,
                    binding,
                },
        } => pose::posture_read(&model, reference.as_deref(), binding.as_deref()),
        Command::Pose {
            model,
            set,
            posture,
            mirror,
            rigid_only,
            merge_joints,
            rotation_aware,
            deck,
            binding,
            output,
            smoothing,
            steps,
        } => pose::pose(pose::PoseArgs {
            model,
            set,
            posture,
            mirror,
            rigid_only,
            merge_joints,
            rotation_aware,
            deck,
            binding,
            output,
            smoothing,
            steps,
        }),
        Command::Explain {
            model,
            joint,
            set,
            posture,
            binding,
            output,
            smoothing,
        } => pose::explain(pose::ExplainArgs {
            model,
            joint,
            set,
            posture,
            binding,
            output,
            smoothing,
        }),
        Command::Prepare {
            model,
            binding,
            output,
            smoothing,
        } => pose::prepare(model.as_deref(), binding.as_deref(), &output, &smoothing),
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
