//! `semgeonav-hil`: offline tools that exercise the SemGeoNav stack without a robot.
//!
//! - `plan`: runs the geometric planner on a depth PNG and a JSON file of candidates.
//! - `eval`: closed-loop evaluation of the planner modes in the paper's scenarios.
//! - `datagen`: expert trajectories for training, in the visualnav-transformer format.
//! - `infer`, `bench-model`: the semantic module (ONNX graphs on tract) on its own.

mod datagen_cli;
mod eval_cli;
mod model_cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use semgeonav_hil::plan;

/// SemGeoNav offline tools.
#[derive(Debug, Parser)]
#[command(name = "semgeonav-hil", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the geometric planner on one depth frame and a set of candidate trajectories.
    Plan(plan::PlanArgs),
    /// Closed-loop evaluation in simulation (the paper's Tables 1-4).
    Eval(eval_cli::EvalArgs),
    /// Expert trajectories in randomized worlds, for training the semantic module.
    Datagen(datagen_cli::DatagenArgs),
    /// Candidates and distance from a model directory for given images.
    Infer(model_cli::InferArgs),
    /// Per-stage latency of a model directory.
    BenchModel(model_cli::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => plan::run(&args),
        Command::Eval(args) => eval_cli::run(&args),
        Command::Datagen(args) => datagen_cli::run(&args),
        Command::Infer(args) => model_cli::infer(&args),
        Command::BenchModel(args) => model_cli::bench(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
