//! `semgeonav-hil route`: records a route in simulation ([`semgeonav_hil::eval::route_rec`]).
//!
//! ```text
//! semgeonav-hil route --scenario multi --seed 1000 --out DIR [--spacing-m 0.5] [--with-obstacles]
//! ```

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use semgeonav_bridge::route::Route;
use semgeonav_hil::eval::EvalConfig;
use semgeonav_hil::eval::route_rec::{RouteOptions, record_route};
use semgeonav_hil::sim::scenario::Scenario;

use crate::cli::args::ScenarioName;

/// Arguments of `route`.
#[derive(Debug, Args)]
pub struct RouteArgs {
    /// Scenario whose start and goal the route joins.
    #[arg(long, value_enum, default_value_t = ScenarioName::Multi)]
    scenario: ScenarioName,
    /// A world file instead of a generated scenario.
    #[arg(long, value_name = "FILE", conflicts_with = "scenario")]
    world: Option<PathBuf>,
    /// Seed of the world.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Output route folder (node images 0.png ... and route.toml).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Odometry distance between two nodes, metres.
    #[arg(long, default_value_t = 0.5)]
    spacing_m: f64,
    /// Record with the world's obstacles in place (default: removed, a clear first drive).
    #[arg(long)]
    with_obstacles: bool,
}

/// Runs `route`.
pub fn run(args: &RouteArgs) -> Result<()> {
    let scenario: Scenario = match &args.world {
        Some(path) => Scenario::File(path.clone()),
        None => args.scenario.into(),
    };
    let world = scenario
        .world(args.seed)
        .with_context(|| format!("scenario {scenario}, seed {}", args.seed))?;
    let options = RouteOptions {
        spacing_m: args.spacing_m,
        with_obstacles: args.with_obstacles,
        return_start: None,
    };
    let (nodes, meta) = record_route(&world, args.seed, &options, &EvalConfig::default())?;
    Route::write(&args.out, &nodes, &meta)?;
    let summary = serde_json::json!({
        "route": args.out,
        "nodes": nodes.len(),
        "spacing_m": args.spacing_m,
        "with_obstacles": args.with_obstacles,
        "start": [world.start.x, world.start.y],
        "goal": [world.goal.x, world.goal.y],
    });
    println!("{summary}");
    Ok(())
}
