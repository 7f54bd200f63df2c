//! `semgeonav-hil`: offline tools that exercise the SemGeoNav stack without a robot.
//!
//! - `plan`: runs the geometric planner on a depth PNG and a JSON file of candidates.

mod plan;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => plan::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
