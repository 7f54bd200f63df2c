//! `semgeonav-hil sim`, `sim-robot` and `mock-go2`: the main job and the hardware-in-the-loop
//! endpoints.
//!
//! ```text
//! semgeonav-hil sim [--scenario free|single|multi] [--world FILE] [--seed N] [--config FILE]
//!                   [--mode MODE] [--oracle] [--json] [--expect-goal] [--lcm-url URL]
//!                                      the bridge's runtime driving the simulated robot
//! semgeonav-hil sim-robot --config FILE [--scenario S] [--seed N] [faults]
//!                                      the simulated robot and cameras alone, over LCM
//! semgeonav-hil mock-go2 --config FILE [--scenario S] [faults]
//!                                      the mocked Go2 over DDS driving the simulated robot
//! ```
//!
//! `sim` is the main job: the bridge's own [`Runtime`] in this process, with the simulator as
//! robot and cameras over liblcm's in-process provider. The two endpoints are
//! [`super::endpoints`]'; this module also holds what the three share (the world arguments,
//! the shipped configuration, the shutdown flag).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use semgeonav_bridge::config::{BridgeConfig, SourceKind};
use semgeonav_bridge::model_dir::learned_source;
use semgeonav_bridge::msgs::Telemetry;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::runtime::{Hooks, RunSummary, Runtime};
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::safety::monitor::reason;
use semgeonav_bridge::transport::go2::host_interfaces;
use semgeonav_bridge::transport::lcm::{LcmBus, set_provider_url};
use semgeonav_core::Mode;
use semgeonav_core::semantic::source::CandidateSource;
use semgeonav_hil::eval::EvalConfig;
use semgeonav_hil::network;
use semgeonav_hil::sim::endpoint::{self, SimConfig, SimOutcome};
use semgeonav_hil::sim::oracle::OracleSource;
use semgeonav_hil::sim::render::RenderConfig;
use semgeonav_hil::sim::scenario::Scenario;
use semgeonav_hil::sim::world::World;

use crate::cli::args::ScenarioName;

#[derive(Debug, Args)]
pub(super) struct WorldArgs {
    /// Scenario.
    #[arg(long, value_enum, default_value_t = ScenarioName::Multi)]
    pub(super) scenario: ScenarioName,
    /// A world file instead of a generated scenario.
    #[arg(long, value_name = "FILE", conflicts_with = "scenario")]
    pub(super) world: Option<PathBuf>,
    /// Seed of the world and the sensor noise.
    #[arg(long, default_value_t = 1000)]
    pub(super) seed: u64,
    /// Time limit, seconds.
    #[arg(long, default_value_t = 60.0)]
    pub(super) time_limit: f64,
    /// Depth noise: the standard deviation of a return at z metres is K z^2 metres. 0.004 is
    /// a RealSense D435's at 848 x 480 by Intel's RMS formula, z^2 x 0.08 px subpixel /
    /// (421 px focal x 0.05 m baseline): 1.4 mm at 0.6 m.
    #[arg(long, value_name = "K", default_value_t = RenderConfig::default().noise_per_m2)]
    pub(super) depth_noise: f64,
}

impl WorldArgs {
    /// The evaluation settings these arguments choose (time limit, depth noise).
    pub(super) fn eval(&self) -> Result<EvalConfig> {
        if !(self.depth_noise.is_finite() && self.depth_noise >= 0.0) {
            bail!(
                "--depth-noise must be finite and >= 0, got {}",
                self.depth_noise
            );
        }
        Ok(EvalConfig {
            time_limit_s: self.time_limit,
            render: RenderConfig {
                noise_per_m2: self.depth_noise,
                ..RenderConfig::default()
            },
            ..EvalConfig::default()
        })
    }
}

#[derive(Debug, Args)]
pub struct SimArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// Configuration file (default: bridge/config/default.toml as shipped).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Planner mode (overrides the configuration).
    #[arg(long, value_parser = semgeonav_bridge::cli::mode_parser())]
    mode: Option<Mode>,
    /// Use the simulator's oracle candidates even when the model is present.
    #[arg(long)]
    oracle: bool,
    /// Print the final summary as JSON.
    #[arg(long)]
    json: bool,
    /// No live status line.
    #[arg(long)]
    quiet: bool,
    /// Exit with status 2 unless the robot reaches the goal.
    #[arg(long)]
    expect_goal: bool,
    /// LCM URL instead of the in-process `memq://`, so an operator console on this machine
    /// can join, e.g. `udpm://239.255.76.67:7667?ttl=0` (inside a private network namespace).
    #[arg(long, value_name = "URL")]
    lcm_url: Option<String>,
    /// Wait for the operator: the bridge needs START, and the goal image comes from the
    /// operator (the simulator does not send it). Use with `--lcm-url` and a console that
    /// signs with the same operator key.
    #[arg(long)]
    wait_operator: bool,
    /// Follow a route instead of one goal image: recorded first in this world by the
    /// expert (`semgeonav-hil route`, with the obstacles in place unless --route-clear), then
    /// followed by the learned model; the robot stops when the model declares the last node
    /// reached.
    #[arg(long)]
    route: bool,
    /// With --route: record the route with the obstacles removed.
    #[arg(long, requires = "route")]
    route_clear: bool,
    /// The operator key the bridge checks START and goals against with `--wait-operator`
    /// (default: the configuration's `operator.key_file`).
    #[arg(long, value_name = "FILE")]
    operator_key: Option<PathBuf>,
    /// Write the episode's goal image (rendered at the goal pose) to DIR/goal.png at start,
    /// for an operator's goal picker.
    #[arg(long, value_name = "DIR")]
    goal_dir: Option<PathBuf>,
    /// Start even where the LCM traffic could leave this computer.
    #[arg(long)]
    allow_network: bool,
    /// Keep the bridge's field log in FILE (`semgeonav-bridge replay FILE` replays it).
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
}

/// Makes liblcm use `url`; called by each command before any thread starts.
#[allow(unsafe_code)]
pub(super) fn set_lcm_url(url: &str) {
    // SAFETY: the commands run on `main`'s thread before the runtime, the bus, the signal
    // handling or any other thread is started (logging writes synchronously).
    unsafe { set_provider_url(url) };
}

pub(super) fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    semgeonav_bridge::process::signals::shutdown_flag().context("cannot handle SIGINT / SIGTERM")
}

pub(super) fn world_of(args: &WorldArgs) -> Result<World> {
    let scenario: Scenario = match &args.world {
        Some(path) => Scenario::File(path.clone()),
        None => args.scenario.into(),
    };
    scenario
        .world(args.seed)
        .with_context(|| format!("scenario {scenario}, seed {}", args.seed))
}

/// The shipped default configuration, with the model directory taken from this source tree.
pub(super) fn shipped_config() -> Result<BridgeConfig> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/default.toml");
    let path = std::fs::canonicalize(&path).unwrap_or(path);
    Ok(BridgeConfig::load(&path)?)
}

/// `semgeonav-hil sim`.
pub fn sim_main(args: SimArgs) -> Result<ExitCode> {
    let mut cfg = match &args.config {
        Some(path) => BridgeConfig::load(path)?,
        None => shipped_config()?,
    };
    if let Some(mode) = args.mode {
        cfg.planner.mode = mode;
    }
    // One process: by default the in-process provider, no network at all, and the simulated
    // operator starts at once.
    cfg.lcm.url = args.lcm_url.clone().unwrap_or_else(|| "memq://".into());
    cfg.runtime.require_start = args.wait_operator;
    if let Some(file) = &args.log {
        cfg.log.enabled = true;
        cfg.log.file = file.clone();
    }
    if !args.allow_network {
        network::check_lcm_url("simulator", "--lcm-url", &cfg.lcm.url, &host_interfaces())?;
    }
    let world = world_of(&args.world)?;
    if let Some(dir) = &args.goal_dir {
        let path = endpoint::write_goal_image(&world, &Default::default(), args.world.seed, dir)?;
        eprintln!("goal image: {}", path.display());
    }
    set_lcm_url(&cfg.lcm.url);
    let shutdown = shutdown_flag()?;

    let use_model = !args.oracle
        && cfg.semantic.source == SourceKind::Model
        && cfg.semantic.model_dir.join("model.toml").is_file();
    if args.route && !use_model {
        bail!(
            "--route needs the learned model ({} has no model.toml, or --oracle was given)",
            cfg.semantic.model_dir.display()
        );
    }
    // The route the source follows from the start (--route), for the field log.
    let mut start_route = None;
    let source: Box<dyn CandidateSource + Send> = if args.route {
        let options = semgeonav_hil::eval::route_rec::RouteOptions {
            with_obstacles: !args.route_clear,
            ..Default::default()
        };
        let (nodes, _) = semgeonav_hil::eval::route_rec::record_route(
            &world,
            args.world.seed,
            &options,
            &Default::default(),
        )?;
        eprintln!(
            "candidates: learned model {} following a route of {} nodes ({})",
            cfg.semantic.model_dir.display(),
            nodes.len(),
            if args.route_clear {
                "recorded without obstacles"
            } else {
                "recorded with the obstacles"
            }
        );
        let model = semgeonav_bridge::model_dir::learned_model(&cfg.semantic)?;
        let source = semgeonav_core::semantic::source::RouteSource::new(
            model,
            &nodes,
            None,
            cfg.semantic.topomap.clone(),
        )?;
        start_route = Some(nodes);
        Box::new(source)
    } else if use_model {
        eprintln!(
            "candidates: learned model {} ({} samples at {} Hz)",
            cfg.semantic.model_dir.display(),
            cfg.semantic.samples,
            cfg.semantic.rate_hz
        );
        Box::new(learned_source(&cfg.semantic)?)
    } else {
        eprintln!(
            "candidates: the simulator's oracle ({})",
            if args.oracle {
                "--oracle".to_owned()
            } else {
                format!("no model at {}", cfg.semantic.model_dir.display())
            }
        );
        // The odometry frame is the world frame: the robot's odometry starts at its start
        // pose in the world, so the oracle's goal is the world's.
        Box::new(OracleSource::new(
            Default::default(),
            args.world.seed,
            world.goal,
        ))
    };
    eprintln!(
        "world: {} seed {}, planner mode {}, LCM {}{}",
        args.world.world.as_ref().map_or_else(
            || Scenario::from(args.world.scenario).to_string(),
            |p| p.display().to_string()
        ),
        args.world.seed,
        cfg.planner.mode.name(),
        cfg.lcm.url,
        if args.wait_operator {
            ", waiting for the operator's goal and START"
        } else {
            ""
        }
    );

    // The simulated operator and the bridge share a key: the configured one when a console
    // is to operate (`--wait-operator`), else one made for this run.
    let key = if args.wait_operator {
        let path = args.operator_key.as_ref().unwrap_or(&cfg.operator.key_file);
        OperatorKey::load(path)
            .context("operator.key_file (the console signs START and goals with it)")?
    } else {
        OperatorKey::generate()?
    };
    let signer = Signer::new(key.clone());
    let runtime = Runtime::new(cfg.clone(), source, key)?;
    if let Some(nodes) = &start_route {
        runtime.log_start_route("recorded", nodes, None);
    }
    if let Some(port) = runtime.foxglove_port() {
        eprintln!("foxglove live view: ws://{}:{port}", cfg.foxglove.host);
    }
    let (sim_subs, cmd_rx) = endpoint::subscriptions(&cfg.lcm.channels, false);
    let mut subs = runtime.subscriptions();
    subs.extend(sim_subs);
    let bus = LcmBus::start(Some(&cfg.lcm.url), subs).context("opening LCM")?;

    let sim_cfg = SimConfig {
        eval: args.world.eval()?,
        seed: args.world.seed,
        publish_goal: !args.wait_operator && !args.route,
        signer: Some(signer),
        ..SimConfig::default()
    };
    let latest: Arc<Mutex<Option<Telemetry>>> = Arc::new(Mutex::new(None));
    let stop_runtime = Arc::new(AtomicBool::new(false));
    let sim_thread = {
        let publisher = bus.publisher();
        let channels = cfg.lcm.channels.clone();
        let shutdown = Arc::clone(&shutdown);
        let stop_runtime = Arc::clone(&stop_runtime);
        let latest = Arc::clone(&latest);
        let quiet = args.quiet;
        let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
        let every = Duration::from_millis(if terminal { 200 } else { 5000 });
        std::thread::Builder::new()
            .name("simulator".into())
            .spawn(move || {
                let mut last_print = None::<Instant>;
                let out = endpoint::run(
                    &world,
                    &sim_cfg,
                    &channels,
                    &publisher,
                    &cmd_rx,
                    &shutdown,
                    None,
                    None,
                    |s| {
                        if quiet || last_print.is_some_and(|t| t.elapsed() < every) {
                            return;
                        }
                        last_print = Some(Instant::now());
                        status_line(s, lock(&latest).as_ref(), terminal);
                    },
                );
                if !quiet && terminal {
                    eprintln!();
                }
                stop_runtime.store(true, Ordering::SeqCst);
                out
            })
            .context("starting the simulator")?
    };
    let hooks = Hooks {
        on_telemetry: Some(Box::new(move |t: &Telemetry| {
            *lock(&latest) = Some(t.clone());
        })),
        ..Hooks::default()
    };
    let summary = runtime.run(bus.publisher(), Arc::clone(&stop_runtime), hooks);
    let outcome = match sim_thread.join() {
        Ok(r) => r,
        Err(_) => bail!("the simulator thread panicked"),
    };
    bus.shutdown();
    let summary = summary?;
    let outcome = outcome?;
    report(&outcome, &summary, args.json)?;
    Ok(if outcome.success || !args.expect_goal {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

fn status_line(s: &endpoint::SimStatus, t: Option<&Telemetry>, terminal: bool) {
    use std::io::Write;
    let (state, ttc) = match t {
        Some(t) => (
            if t.stop_reasons == 0 {
                "running".to_owned()
            } else {
                format!("stopped: {}", reason::describe(t.stop_reasons as u32))
            },
            if t.ttc_s >= 0.0 {
                format!("{:5.1} s", t.ttc_s)
            } else {
                "    -  ".to_owned()
            },
        ),
        None => ("starting".to_owned(), "    -  ".to_owned()),
    };
    let line = format!(
        "t {:5.1} s | goal {:5.2} m | v {:+.2} m/s w {:+.2} rad/s | clearance {:4.2} m | TTC {ttc} | {state}",
        s.time_s, s.goal_distance_m, s.command.v, s.command.w, s.clearance_m
    );
    let mut err = std::io::stderr().lock();
    let _ = if terminal {
        write!(err, "\r\x1b[K{line}")
    } else {
        writeln!(err, "{line}")
    };
    let _ = err.flush();
}

fn report(outcome: &SimOutcome, summary: &RunSummary, json: bool) -> Result<()> {
    if json {
        let v = serde_json::json!({ "sim": outcome, "bridge": summary });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let (ahead, left) = outcome.final_goal_offset_m;
    let result = if outcome.success {
        "reached the goal".to_string()
    } else if outcome.collided {
        "COLLISION".to_string()
    } else if outcome.stopped_short {
        format!(
            "declared the goal reached but stopped {:.2} m from it ({ahead:+.2} m ahead, \
             {left:+.2} m to its left)",
            outcome.final_goal_distance_m
        )
    } else if outcome.timed_out && outcome.passed {
        "timed out (passed through the goal without declaring it)".to_string()
    } else if outcome.timed_out {
        "timed out".to_string()
    } else {
        "interrupted".to_string()
    };
    println!("result:          {result}");
    println!(
        "goal distance:   {:.2} m at the end (tolerance {:.2} m)",
        outcome.final_goal_distance_m, outcome.goal_tolerance_m
    );
    println!("time:            {:.2} s", outcome.time_s);
    println!("path length:     {:.2} m", outcome.path_length_m);
    println!("min clearance:   {:.3} m", outcome.min_clearance_m);
    println!(
        "commands:        {} (max |v| {:.3} m/s, max |w| {:.3} rad/s)",
        outcome.commands, outcome.max_abs_v, outcome.max_abs_w
    );
    println!(
        "stops:           {}{}",
        summary.stop_count,
        if summary.stops.is_empty() {
            String::new()
        } else {
            format!(" ({})", summary.stops.join("; "))
        }
    );
    println!(
        "planning:        {} frames, {} planner errors, depth -> command p50 {:.2} ms p99 {:.2} ms",
        summary.frames_planned,
        summary.planner_errors,
        summary.latency_p50_ms,
        summary.latency_p99_ms
    );
    println!(
        "semantic:        {} cycles, {:.1} ms mean",
        summary.semantic_cycles, summary.semantic_mean_ms
    );
    if let Some(log) = &summary.log {
        println!(
            "field log:       {} ({} records, {} dropped, {:.1} MB in {} file{})",
            log.path.display(),
            log.written,
            log.dropped,
            log.bytes as f64 / 1e6,
            log.files,
            if log.files == 1 { "" } else { "s" }
        );
        println!(
            "                 replay: semgeonav-bridge replay {}",
            log.path.display()
        );
    }
    Ok(())
}
