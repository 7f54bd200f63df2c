//! `semgeonav-hil`: offline tools that exercise the SemGeoNav stack without a robot.
//!
//! - `plan`: runs the geometric planner on a depth PNG and a JSON file of candidates.
//! - `eval`: closed-loop evaluation of the planner modes in the paper's scenarios.
//! - `datagen`: expert trajectories for training, in the visualnav-transformer format.
//! - `infer`, `bench-model`: the semantic module (ONNX graphs on tract) on its own.
//! - `route`: records a route (topological-map node images) in simulation.
//! - `sim`: the main job (the bridge's runtime driving the simulated robot in this process).
//! - `sim-robot`, `mock-go2`: the simulated robot over LCM and the mocked Go2 over DDS, as
//!   their own processes for the hardware-in-the-loop tests.
//!
//! Each subcommand's arguments and `run` are in [`cli`].

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use cli::{datagen, endpoints, eval, model, route, sim};
use semgeonav_bridge::plan;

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
    Eval(eval::EvalArgs),
    /// Expert trajectories in randomized worlds, for training the semantic module.
    Datagen(datagen::DatagenArgs),
    /// Candidates and distance from a model directory for given images.
    Infer(model::InferArgs),
    /// Per-stage latency of a model directory.
    BenchModel(model::BenchArgs),
    /// Record a route (numbered node images) from a scenario's start to its goal.
    Route(route::RouteArgs),
    /// The main job: the bridge's runtime drives the simulated robot (in-process LCM).
    Sim(sim::SimArgs),
    /// Serve the simulated robot and cameras over LCM (hardware-in-the-loop tests).
    SimRobot(endpoints::SimRobotArgs),
    /// The mocked Go2: the sport service over DDS ([robot.go2] of the configuration) driving
    /// the simulated robot, with the simulated camera over LCM (hardware-in-the-loop tests).
    MockGo2(endpoints::MockGo2Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The simulation's status line and summary say what the log would.
    semgeonav_bridge::process::logging::init(if matches!(cli.command, Command::Sim(_)) {
        "warn"
    } else {
        "info"
    });
    let done = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match cli.command {
        Command::Plan(args) => done(plan::run(&args)),
        Command::Eval(args) => done(eval::run(&args)),
        Command::Datagen(args) => done(datagen::run(&args)),
        Command::Infer(args) => done(model::infer(&args)),
        Command::BenchModel(args) => done(model::bench(&args)),
        Command::Route(args) => done(route::run(&args)),
        Command::Sim(args) => sim::sim_main(args),
        Command::SimRobot(args) => endpoints::sim_robot(args),
        Command::MockGo2(args) => endpoints::mock_go2(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("semgeonav-hil: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
