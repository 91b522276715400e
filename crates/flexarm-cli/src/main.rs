#![doc = include_str!("../README.md")]
//!
//! ## In detail
//!
//! `flexarm`: the command-line tool for a user's own arm.
//!
//! - `flexarm inspect MODEL.ron`: the model summary, inertia checks, static deflection, modes.
//! - `flexarm run SCENARIO.ron`: any scenario; trace CSV, figures, summary.json.
//! - `flexarm analyze SCENARIO.ron`: the closed-loop eigen-analysis along the path.
//! - `flexarm compare A.ron B.ron ...`: one comparison table and overlaid error figures.
//! - `flexarm sweep SCENARIO.ron --factor NAME=LO:HI ...`: a seeded sweep, one row per run.
//! - `flexarm animate SCENARIO.ron`: an animated SVG (and GIF) of the arm.
//! - `flexarm linearize FILE.ron`: the linear model (ss.json), Bode and pole-zero figures; for a scenario, the loop's margins.
//!
//! Exit codes: 0 success, 1 a run diverged (outputs written up to the divergence), 2 bad input.

#![allow(clippy::print_stdout, clippy::print_stderr, non_snake_case, unreachable_pub)]
// The argument docs are clap's --help text, where `<scenario name>` is a placeholder, not HTML.
#![allow(rustdoc::invalid_html_tags)]

mod commands;
mod inspect;
mod linearize;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Why a command did not succeed.
#[derive(Debug)]
pub enum Failure {
    /// Bad input (a file, a field, an option): exit code 2.
    Input(String),
    /// A run diverged: exit code 1 (its outputs are written).
    Diverged(String),
}

impl From<String> for Failure {
    fn from(s: String) -> Failure {
        Failure::Input(s)
    }
}

#[derive(Parser)]
#[command(
    name = "flexarm",
    version,
    about = "Model, simulate, analyse and animate flexible-link manipulators (Bodur & Sezer 1993; Fu et al. ch. 5)",
    after_help = "Exit codes: 0 success, 1 a run diverged (outputs written up to the divergence), 2 bad input.\n\nExample:\n  flexarm inspect models/bodur_sezer_2link.ron\n  flexarm run models/scenarios/adaptive.ron --out out/adaptive"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The model summary: bodies, joints, springs, masses, end frame, checks, deflection, modes.
    #[command(
        after_help = "Example:\n  flexarm inspect models/bodur_sezer_2link.ron\n  flexarm inspect models/puma560_flex.ron --pose 0,-0.5,0.5 --json"
    )]
    Inspect {
        /// The model description (RON; it names its URDF).
        model: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// The actual joints `q` (comma-separated, rad or m) for the static deflection and the modes; default 0.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        pose: Option<Vec<f64>>,
    },
    /// Runs a scenario: trace CSV, tracking and deflection figures (SVG + PNG), summary.json.
    #[command(
        after_help = "Example:\n  flexarm run models/scenarios/adaptive.ron --out out/adaptive\n  flexarm run models/scenarios/adaptive.ron --set T=0.002 --set controller.forgetting=0.95"
    )]
    Run {
        /// The scenario (RON; it names its model).
        scenario: PathBuf,
        /// Output directory (default: flexarm-out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a scenario field (RON value), validated like the file; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
    /// The closed-loop eigen-analysis (sampled-data and (2.7)) along the path of a composite or adaptive scenario.
    #[command(
        after_help = "Example:\n  flexarm analyze models/scenarios/noncollocated.ron\n  flexarm analyze models/scenarios/adaptive.ron --at 0,1,2,3,4 --json"
    )]
    Analyze {
        /// The scenario (composite or adaptive controller).
        scenario: PathBuf,
        /// Times along the run (s, comma-separated); default 9 points over the path.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        at: Option<Vec<f64>>,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Also write analysis.json and a figure into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a scenario field; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
    /// The linear model of a model at a pose (open loop) or of a scenario at a time of its run (the plant, and the loop
    /// with its controller): ss.json, Bode and pole-zero figures (SVG + PNG); for a scenario, margins.json and margins.md.
    #[command(
        after_help = "Example:\n  flexarm linearize models/bodur_sezer_2link.ron --pose 0,1.2 --outputs q1,q2,end_point --out out/lin\n  flexarm linearize models/scenarios/noncollocated.ron --at 1.0 --out out/lin_nc\n\nA model is linearised at rest at --pose (the actual joints; the deflections at their static equilibrium, gravity held by its static torque). A scenario is run, and its plant linearised at the state of the run at --at t (default 0); its controller's linear form is read from the controller's own step. Outputs: a coordinate's name (q1, delta1, or its URDF joint name), with _dot for its rate, moment.<fictitious joint> (the bending moment K_s delta: a strain-gauge channel), end_point or end_point.x (default end_point)."
    )]
    Linearize {
        /// A model description (RON) or a scenario (RON).
        file: PathBuf,
        /// The actual joints `q` (comma-separated) of a model's operating point; default 0.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        pose: Option<Vec<f64>>,
        /// The time (s) of a scenario's run to linearise at; default 0.
        #[arg(long, allow_negative_numbers = true)]
        at: Option<f64>,
        /// The outputs (comma-separated); default end_point.
        #[arg(long, value_delimiter = ',')]
        outputs: Option<Vec<String>>,
        /// Output directory (default: flexarm-out/<name>_linear or flexarm-out/<model name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a scenario field; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
    /// Runs several scenarios: one comparison table (markdown, CSV, JSON) and overlaid error figures.
    #[command(
        after_help = "Example:\n  flexarm compare models/scenarios/collocated.ron models/scenarios/noncollocated.ron models/scenarios/adaptive.ron --out out/cmp"
    )]
    Compare {
        /// The scenarios.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Output directory (default: flexarm-out/compare).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a field of every scenario; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
    /// A seeded random sweep of a scenario over plant and scenario fields: one row of metrics per run (CSV, JSON).
    #[command(
        after_help = "Example:\n  flexarm sweep models/scenarios/adaptive.ron --factor stiffness_scale=0.7:1.3 --factor tip_payload_kg=0:0.5 --samples 200 --out out/sweep\n\nFactors: stiffness_scale, tip_payload_kg, inertia_error, sensor_noise_std, or any numeric scenario field by its RON path (e.g. controller.forgetting=0.7:0.99)."
    )]
    Sweep {
        /// The scenario.
        scenario: PathBuf,
        /// A factor and its range, NAME=LO:HI (uniform); repeatable.
        #[arg(long = "factor", value_name = "NAME=LO:HI", required = true)]
        factor: Vec<String>,
        /// Number of samples.
        #[arg(long, default_value_t = 100)]
        samples: usize,
        /// Seed of the draw.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory (default: flexarm-out/<scenario name>_sweep).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a scenario field first; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
    /// An animation of the arm following its path, deflections magnified: animated SVG, optionally GIF.
    #[command(
        after_help = "Example:\n  flexarm animate models/scenarios/adaptive.ron --exaggerate 20 --out out/anim\n  flexarm animate models/scenarios/puma560_flex_pd_servo.ron --view xz --gif"
    )]
    Animate {
        /// The scenario.
        scenario: PathBuf,
        /// Magnification of the deflections (default: chosen so they are visible).
        #[arg(long)]
        exaggerate: Option<f64>,
        /// Frames per simulated second.
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// The drawn plane of the base frame: xy, xz or yz (default: x-y for planar arms, else the widest).
        #[arg(long)]
        view: Option<String>,
        /// Also write a GIF.
        #[arg(long)]
        gif: bool,
        /// Also write every frame as an SVG (frames/frame_NNNN.svg).
        #[arg(long)]
        frames: bool,
        /// Output directory (default: flexarm-out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overrides a scenario field; repeatable.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { model, json, pose } => inspect::inspect(&model, json, pose.as_deref()),
        Command::Run { scenario, out, set } => commands::run(&scenario, out, &set),
        Command::Analyze { scenario, at, json, out, set } => commands::analyze(&scenario, at, json, out, &set),
        Command::Linearize { file, pose, at, outputs, out, set } => {
            linearize::linearize(&file, pose, at, outputs, out, &set)
        }
        Command::Compare { scenarios, out, set } => commands::compare(&scenarios, out, &set),
        Command::Sweep { scenario, factor, samples, seed, out, set } => {
            commands::sweep(&scenario, &factor, samples, seed, out, &set)
        }
        Command::Animate { scenario, exaggerate, fps, view, gif, frames, out, set } => {
            commands::animate(&scenario, exaggerate, fps, view.as_deref(), gif, frames, out, &set)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Diverged(msg)) => {
            eprintln!("flexarm: {msg}");
            ExitCode::from(1)
        }
        Err(Failure::Input(msg)) => {
            eprintln!("flexarm: error: {msg}");
            ExitCode::from(2)
        }
    }
}
