//! `semgeonav-hil eval`: closed-loop evaluation of the planner modes in the paper's
//! scenarios.
//!
//! ```text
//! semgeonav-hil eval (--scenario free|single|multi | --world FILE.toml)
//!     --method full|gradient|ttc|apf|raw|all --trials N --seed S
//!     [--candidates oracle|model [--model DIR] [--goal image|route|explore]]
//!     [--route-return [--return-offsets 0.25,0.5,1.0,1.5] [--return-headings 0,20,-20]
//!      [--return-length 5]]
//!     [--config FILE.toml]
//!     [--goal-tolerance M]
//!     [--time-limit S] [--workers K] [--json] [--plot DIR]
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use semgeonav_bridge::config::SourceKind;
use semgeonav_core::Config;

use semgeonav_hil::eval::plot;
use semgeonav_hil::eval::{
    CandidateKind, EvalConfig, evaluate, evaluate_return, explore_table, return_table, table,
};
use semgeonav_hil::sim::scenario::Scenario;

use crate::cli::args::{Methods, ScenarioName, methods_parser};

/// `eval --goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GoalMode {
    /// One goal image.
    Image,
    /// A route of node images.
    Route,
    /// No goal (NoMaD's goal mask 1): the robot wanders, the geometric module keeps it safe.
    Explore,
}

impl GoalMode {
    fn name(self) -> &'static str {
        match self {
            GoalMode::Image => "image",
            GoalMode::Route => "route",
            GoalMode::Explore => "explore",
        }
    }
}

/// Arguments of `eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Generated scenario.
    #[arg(long, value_enum, required_unless_present_any = ["world", "route_return"])]
    scenario: Option<ScenarioName>,
    /// A world file instead of a generated scenario (the same world for every seed).
    #[arg(long, value_name = "FILE.toml", conflicts_with = "scenario")]
    world: Option<PathBuf>,
    /// Planner mode, or `all` for every mode side by side.
    #[arg(long, value_parser = methods_parser(), default_value = "all")]
    method: Methods,
    /// Trials per method (seeds S, S+1, ...).
    #[arg(long, default_value_t = 10)]
    trials: usize,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Candidate source.
    #[arg(long, value_enum, default_value_t = SourceKind::Oracle)]
    candidates: SourceKind,
    /// Model directory for --candidates model.
    #[arg(long, value_name = "DIR")]
    model: Option<PathBuf>,
    /// What the model is given: the goal `image`, a `route` of node images recorded per
    /// trial in the same world without obstacles (`semgeonav-hil route`), navigated with
    /// them, or nothing (`explore`: collision-free time and distance walked are measured).
    #[arg(long, value_enum, default_value_t = GoalMode::Image)]
    goal: GoalMode,
    /// `--goal route`: odometry distance between the route's nodes, metres.
    #[arg(long, default_value_t = 0.5)]
    route_spacing: f64,
    /// `--goal route`: record the route with the obstacles in place.
    #[arg(long)]
    route_with_obstacles: bool,
    /// `--goal route`: route return. A clear route of --return-length metres ends at the
    /// free room's goal; each trial starts beside its first node (alternately left and
    /// right, at each of --return-headings in turn) and must end within the goal tolerance
    /// of its destination. --trials is per offset; the table gives per offset the success
    /// rate and the lateral error at rest.
    #[arg(long, conflicts_with_all = ["world", "route_with_obstacles"])]
    route_return: bool,
    /// `--route-return`: lateral offsets from the route, metres.
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1.0,1.5")]
    return_offsets: Vec<f64>,
    /// `--route-return`: headings from the route's, degrees (positive: turned left).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,20,-20",
        allow_negative_numbers = true
    )]
    return_headings: Vec<f64>,
    /// `--route-return`: route length, metres.
    #[arg(long, default_value_t = 5.0)]
    return_length: f64,
    /// `--goal route`: nodes scored on each side of the closest.
    #[arg(long, default_value_t = 4)]
    route_radius: usize,
    /// `--goal route`: predicted distance under which a node counts as passed (the next
    /// one becomes the subgoal).
    #[arg(long, default_value_t = 3.0)]
    close_threshold: f64,
    /// Predicted distance to the destination (or the goal image) under which the goal is in
    /// reach: the robot covers the predicted distance by odometry, then declares the goal
    /// reached and stops.
    #[arg(long, default_value_t = 3.0)]
    arrive_threshold: f64,
    /// Planner configuration (TOML); the mode comes from --method.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Goal tolerance: reached when the robot centre is this close, metres.
    #[arg(long, default_value_t = 0.5)]
    goal_tolerance: f64,
    /// Time limit per trial, seconds.
    #[arg(long, default_value_t = 60.0)]
    time_limit: f64,
    /// Worker threads (trials run in parallel; results do not depend on it).
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Write a PNG map per trial and an overview figure into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Runs `eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    let methods = args.method.modes();
    let kind = match args.candidates {
        SourceKind::Oracle => CandidateKind::Oracle,
        SourceKind::Model => {
            let dir = args
                .model
                .clone()
                .context("--candidates model needs --model DIR (a model directory)")?;
            // Fail early with the loader's own message.
            semgeonav_bridge::model_dir::load_model_dir(&dir, 8)?;
            if !(args.arrive_threshold.is_finite() && args.arrive_threshold > 0.0) {
                bail!("--arrive-threshold must be positive");
            }
            match args.goal {
                GoalMode::Image => CandidateKind::Model(dir, args.arrive_threshold),
                GoalMode::Explore => CandidateKind::Explore(dir),
                GoalMode::Route => {
                    let topo = semgeonav_core::semantic::topomap::TopoConfig {
                        radius: args.route_radius,
                        close_threshold: args.close_threshold,
                        arrive_threshold: args.arrive_threshold,
                    };
                    topo.validate("--route")
                        .map_err(|e| anyhow::anyhow!("{}: {}", e.key, e.message))?;
                    CandidateKind::Route(
                        dir,
                        semgeonav_hil::eval::route_rec::RouteOptions {
                            spacing_m: args.route_spacing,
                            with_obstacles: args.route_with_obstacles,
                            return_start: None,
                        },
                        topo,
                    )
                }
            }
        }
    };
    if args.goal != GoalMode::Image && args.candidates != SourceKind::Model {
        bail!("--goal {} needs --candidates model", args.goal.name());
    }
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let planner = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            Config::from_toml_str(&text).with_context(|| format!("{}", p.display()))?
        }
        None => Config::default(),
    };
    if args.route_return {
        if args.goal != GoalMode::Route || args.candidates != SourceKind::Model {
            bail!("--route-return needs --candidates model --goal route");
        }
        if args.scenario.is_some_and(|s| s != ScenarioName::Free) {
            bail!("--route-return runs in the free room; leave out --scenario or give free");
        }
    }
    let scenario = match (&args.world, args.scenario) {
        (Some(path), _) => Scenario::File(path.clone()),
        (None, Some(name)) => name.into(),
        (None, None) if args.route_return => Scenario::Free,
        (None, None) => bail!("give --scenario NAME or --world FILE"),
    };
    // Fail early on a bad world file, with its own message.
    scenario.world(args.seed)?;
    if !(args.goal_tolerance.is_finite() && args.goal_tolerance > 0.0) {
        bail!("--goal-tolerance must be a positive number of metres");
    }
    if !(args.time_limit.is_finite() && args.time_limit > 0.0) {
        bail!("--time-limit must be a positive number of seconds");
    }
    let cfg = EvalConfig {
        goal_tolerance_m: args.goal_tolerance,
        time_limit_s: args.time_limit,
        ..EvalConfig::default()
    };
    if args.route_return {
        return run_return(args, &methods, &kind, &planner, &cfg);
    }
    let total = (methods.len() * args.trials) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trials  {elapsed_precise} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let summaries = evaluate(
        &scenario,
        &methods,
        &kind,
        &planner,
        args.trials,
        args.seed,
        args.workers,
        &cfg,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let simulated: f64 = summaries
        .iter()
        .flat_map(|s| &s.trials)
        .map(|t| t.simulated_s)
        .sum();
    eprintln!(
        "simulated {simulated:.0} s in {wall:.1} s on {} worker(s): {:.0}x real time per worker",
        args.workers.max(1),
        simulated / wall.max(1e-9) / args.workers.max(1) as f64
    );
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let tag = scenario.to_string().replace(['/', '\\', '.'], "_");
        for s in &summaries {
            for (i, t) in s.trials.iter().enumerate() {
                plot::trial_map(&dir.join(format!("{tag}_{}_{:03}.png", s.method, i + 1)), t)?;
            }
        }
        plot::overview(&dir.join(format!("{tag}_overview.png")), &summaries, 10)?;
    }
    if args.json {
        let v: Vec<serde_json::Value> = summaries
            .iter()
            .map(|s| s.to_json(args.goal.name()))
            .collect();
        let out = if v.len() == 1 {
            v.into_iter().next().unwrap_or_default()
        } else {
            serde_json::Value::Array(v)
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "scenario {scenario}, goal mode {}, {} trials per method, seeds {}..",
            args.goal.name(),
            args.trials,
            args.seed
        );
        if args.goal == GoalMode::Explore {
            print!("{}", explore_table(&summaries, args.time_limit));
        } else {
            print!("{}", table(&summaries));
        }
    }
    Ok(())
}

/// `eval --route-return`: one table per method.
fn run_return(
    args: &EvalArgs,
    methods: &[semgeonav_core::Mode],
    kind: &CandidateKind,
    planner: &Config,
    cfg: &EvalConfig,
) -> Result<()> {
    if args.return_offsets.is_empty()
        || args
            .return_offsets
            .iter()
            .any(|o| !(o.is_finite() && *o >= 0.0 && *o <= 3.0))
    {
        bail!("--return-offsets must be distances within 0 and 3 m");
    }
    if args
        .return_headings
        .iter()
        .any(|h| !(h.is_finite() && h.abs() <= 90.0))
    {
        bail!("--return-headings must be within -90 and 90 degrees");
    }
    if !(args.return_length.is_finite() && (1.0..=11.0).contains(&args.return_length)) {
        bail!("--return-length must be within 1 and 11 m (the free room's route)");
    }
    let headings: Vec<f64> = args
        .return_headings
        .iter()
        .map(|h| h.to_radians())
        .collect();
    let total = (methods.len() * args.trials * args.return_offsets.len()) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trials  {elapsed_precise} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let mut all = Vec::new();
    for &method in methods {
        all.push(evaluate_return(
            &args.return_offsets,
            &headings,
            args.return_length,
            method,
            kind,
            planner,
            args.trials,
            args.seed,
            args.workers,
            cfg,
            &|| bar.inc(1),
        )?);
    }
    bar.finish_and_clear();
    eprintln!(
        "{total} trials in {:.1} s on {} worker(s)",
        started.elapsed().as_secs_f64(),
        args.workers.max(1)
    );
    if args.json {
        let v: Vec<serde_json::Value> = all.iter().flatten().map(|s| s.to_json()).collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    for (method, summaries) in methods.iter().zip(&all) {
        println!(
            "route return, method {}, a {:.1} m clear route, {} trials per offset (left and right, headings {:?} deg), seeds {}..",
            method.name(),
            args.return_length,
            args.trials,
            args.return_headings,
            args.seed
        );
        print!("{}", return_table(summaries));
    }
    Ok(())
}
