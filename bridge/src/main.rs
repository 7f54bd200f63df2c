//! `semgeonav-bridge`: the on-robot process.
//!
//! ```text
//! semgeonav-bridge run --config FILE          the runtime against live LCM streams
//! semgeonav-bridge sim [--scenario S] [--world FILE] [--seed N] [--config FILE]
//!                                             the runtime driving the simulated robot
//! semgeonav-bridge sim-robot --config FILE [--scenario S] [--seed N]
//!                                             the simulated robot and cameras alone
//! semgeonav-bridge check-config FILE [--print] validate a configuration
//! semgeonav-bridge plan ...                   the offline planner on a depth PNG
//! ```
//!
//! Logs go to stderr through `tracing` (`RUST_LOG` filters them); under systemd
//! (`$JOURNAL_STREAM` set) without timestamps or colours, since journald adds its own.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use semgeonav_bridge::config::{BridgeConfig, SourceKind};
use semgeonav_bridge::mock_go2::{Go2Faults, MockGo2, MockGo2Config};
use semgeonav_bridge::msgs::Telemetry;
use semgeonav_bridge::notify::Notifier;
use semgeonav_bridge::runtime::{Hooks, RunSummary, Runtime, send_stops};
use semgeonav_bridge::safety::reason;
use semgeonav_bridge::sim::{self, SimConfig, SimOutcome};
use semgeonav_bridge::transport::go2::resolve_networks;
use semgeonav_bridge::transport::lcm::{LcmBus, URL_ENV};
use semgeonav_core::Mode;
use semgeonav_hil::candidates::{CandidateSource, OracleSource};
use semgeonav_hil::go2_sport::{SportConfig, SportMode};
use semgeonav_hil::model_source::{ModelSource, load_model_dir};
use semgeonav_hil::scenario::Scenario;
use semgeonav_hil::world::World;

/// SemGeoNav navigation bridge.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the bridge against live LCM streams (on the robot).
    Run {
        /// Configuration file.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
    },
    /// Run the bridge with the built-in simulator as robot and cameras (in-process LCM).
    Sim(SimArgs),
    /// Serve the simulated robot and cameras over LCM (for hardware-in-the-loop tests).
    SimRobot(SimRobotArgs),
    /// The mocked Go2: the sport service over DDS ([robot.go2] of the configuration) driving
    /// the simulated robot, with the simulated camera over LCM (hardware-in-the-loop tests).
    MockGo2(MockGo2Args),
    /// Record live RGB and odometry as a visualnav-transformer dataset.
    Record(RecordArgs),
    /// Validate a configuration file.
    CheckConfig {
        /// Configuration file.
        file: PathBuf,
        /// Print the effective configuration, every key included.
        #[arg(long)]
        print: bool,
    },
    /// The geometric planner on a depth PNG and candidate trajectories.
    Plan(semgeonav_hil::plan::PlanArgs),
}

#[derive(Debug, Args)]
struct WorldArgs {
    /// Scenario: free, single, multi.
    #[arg(long, default_value = "multi")]
    scenario: String,
    /// A world file instead of a generated scenario.
    #[arg(long, value_name = "FILE", conflicts_with = "scenario")]
    world: Option<PathBuf>,
    /// Seed of the world and the sensor noise.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Time limit, seconds.
    #[arg(long, default_value_t = 60.0)]
    time_limit: f64,
}

#[derive(Debug, Args)]
struct SimArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// Configuration file (default: bridge/config/default.toml as shipped).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Planner mode (overrides the configuration).
    #[arg(long)]
    mode: Option<String>,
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
    /// can join, e.g. `udpm://239.255.76.67:7667?ttl=0`.
    #[arg(long, value_name = "URL")]
    lcm_url: Option<String>,
    /// Wait for the operator: the bridge needs START, and the goal image comes from the
    /// operator (the simulator does not send it). Use with `--lcm-url` and a console.
    #[arg(long)]
    wait_operator: bool,
    /// Write the episode's goal image (rendered at the goal pose) to DIR/goal.png at start,
    /// for an operator's goal picker.
    #[arg(long, value_name = "DIR")]
    goal_dir: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct RecordArgs {
    /// Configuration file (its LCM URL and channels are used).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Samples per second.
    #[arg(long, default_value_t = 4.0)]
    rate: f64,
    /// A stream older than this many seconds closes the trajectory.
    #[arg(long, default_value_t = 0.5)]
    max_gap: f64,
    /// Dataset name in data_config.yaml.
    #[arg(long, default_value = "semgeonav_go2")]
    name: String,
    /// Stop after this many seconds (default: until SIGINT / SIGTERM).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
}

#[derive(Debug, Args)]
struct SimRobotArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// Configuration file (its LCM URL and channels are used).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Fault injection: stop the depth stream after this many seconds.
    #[arg(long, value_name = "SECONDS")]
    depth_stop_after: Option<f64>,
    /// Fault injection: publish malformed packets at this time, seconds.
    #[arg(long, value_name = "SECONDS")]
    inject_malformed_at: Option<f64>,
    /// Operator commands to send, e.g. `2:start,5:estop,7:start` (seconds:start|stop|estop).
    #[arg(long, value_name = "SCRIPT", value_parser = parse_operator_script)]
    operator: Option<OperatorScript>,
    /// Do not send the goal image.
    #[arg(long)]
    no_goal: bool,
    /// Depth frame rate, Hz.
    #[arg(long, default_value_t = 30.0)]
    camera_hz: f64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The simulation's status line and summary say what the log would.
    init_logging(if matches!(cli.command, Command::Sim(_)) {
        "warn"
    } else {
        "info"
    });
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("semgeonav-bridge: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn init_logging(default_level: &str) {
    use tracing_subscriber::EnvFilter;
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    if std::env::var_os("JOURNAL_STREAM").is_some() {
        builder.without_time().with_ansi(false).init();
    } else {
        builder.init();
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run { config } => {
            let cfg = BridgeConfig::load(&config)?;
            run(cfg)
        }
        Command::Sim(args) => sim_main(args),
        Command::SimRobot(args) => sim_robot(args),
        Command::MockGo2(args) => mock_go2(args),
        Command::Record(args) => record(args),
        Command::CheckConfig { file, print } => {
            let cfg = BridgeConfig::load(&file)?;
            if print {
                print!(
                    "{}",
                    toml::to_string(&cfg).context("printing the configuration")?
                );
            } else {
                println!("{}: ok", file.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Plan(args) => {
            semgeonav_hil::plan::run(&args)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Makes liblcm use `url` in this process.
///
/// The `lcm` crate opens liblcm's default provider, which liblcm reads from
/// `LCM_DEFAULT_URL`; this is the one place the process changes its environment.
#[allow(unsafe_code)]
fn set_lcm_url(url: &str) {
    if std::env::var(URL_ENV).ok().as_deref() == Some(url) {
        return;
    }
    // SAFETY: called from `main`'s thread before the runtime, the bus or any other thread
    // is started (logging writes synchronously and starts none), so no thread can read
    // the environment concurrently.
    unsafe { std::env::set_var(URL_ENV, url) };
}

fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&flag))
            .with_context(|| format!("cannot handle signal {sig}"))?;
    }
    Ok(flag)
}

fn model_source(cfg: &BridgeConfig) -> Result<Box<dyn CandidateSource + Send>> {
    let dir = &cfg.semantic.model_dir;
    let mut model = load_model_dir(dir, cfg.semantic.samples)
        .with_context(|| format!("semantic.model_dir = {}", dir.display()))?;
    model
        .set_threads(cfg.semantic.threads)
        .context("semantic.threads")?;
    tracing::info!(model = %dir.display(), "semantic module: learned model");
    Ok(Box::new(ModelSource::new(model)))
}

fn run(cfg: BridgeConfig) -> Result<ExitCode> {
    if cfg.semantic.source == SourceKind::Oracle {
        bail!(
            "semantic.source = \"oracle\" needs the simulator's world: use `semgeonav-bridge sim`"
        );
    }
    set_lcm_url(&cfg.lcm.url);
    let shutdown = shutdown_flag()?;
    let source = match model_source(&cfg) {
        Ok(s) => s,
        Err(e) => {
            fail_safe(&cfg);
            return Err(e);
        }
    };
    let runtime = match Runtime::new(cfg.clone(), source, None) {
        Ok(r) => r,
        Err(e) => {
            fail_safe(&cfg);
            return Err(e.into());
        }
    };
    let bus = LcmBus::start(Some(&cfg.lcm.url), runtime.subscriptions()).context("opening LCM")?;
    let notifier = Notifier::from_env().map(|n| Arc::new(Mutex::new(n)));
    let hooks = Hooks {
        on_ready: notifier
            .clone()
            .map(|n| Box::new(move || lock(&n).ready()) as Box<dyn FnMut() + Send>),
        on_tick: notifier
            .clone()
            .map(|n| Box::new(move || lock(&n).watchdog()) as Box<dyn FnMut() + Send>),
        on_telemetry: None,
    };
    let result = runtime.run(bus.publisher(), shutdown, hooks);
    if let Some(n) = &notifier {
        lock(n).stopping();
    }
    bus.shutdown();
    let summary = result?;
    tracing::info!(
        frames = summary.frames_planned,
        commands = summary.commands,
        p50_ms = summary.latency_p50_ms,
        p99_ms = summary.latency_p99_ms,
        "bridge stopped"
    );
    Ok(ExitCode::SUCCESS)
}

/// Tells the robot to stop when the bridge cannot start (best effort: the error that made it
/// fail is what gets reported).
fn fail_safe(cfg: &BridgeConfig) {
    match LcmBus::start(Some(&cfg.lcm.url), Vec::new()) {
        Ok(bus) => {
            let reasons = reason::PLANNER_ERROR | reason::SHUTDOWN;
            if let Err(e) = send_stops(
                cfg,
                &bus.publisher(),
                reasons,
                cfg.runtime.exit_stop_repeats,
            ) {
                tracing::error!("could not send the stop commands: {e}");
            }
            bus.shutdown();
        }
        Err(e) => tracing::error!("could not open LCM to send a stop: {e}"),
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn world_of(args: &WorldArgs) -> Result<World> {
    let scenario: Scenario = match &args.world {
        Some(path) => Scenario::File(path.clone()),
        None => args.scenario.parse()?,
    };
    scenario
        .world(args.seed)
        .with_context(|| format!("scenario {scenario}, seed {}", args.seed))
}

/// The shipped default configuration, with the model directory taken from this source tree.
fn shipped_config() -> Result<BridgeConfig> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/default.toml");
    Ok(BridgeConfig::load(&path)?)
}

fn sim_main(args: SimArgs) -> Result<ExitCode> {
    let mut cfg = match &args.config {
        Some(path) => BridgeConfig::load(path)?,
        None => shipped_config()?,
    };
    if let Some(mode) = &args.mode {
        cfg.planner.mode = mode
            .parse::<Mode>()
            .map_err(|e| anyhow::anyhow!("--mode: {e}"))?;
    }
    // One process: by default the in-process provider, no network at all, and the simulated
    // operator starts at once.
    cfg.lcm.url = args.lcm_url.clone().unwrap_or_else(|| "memq://".into());
    cfg.runtime.require_start = args.wait_operator;
    let world = world_of(&args.world)?;
    if let Some(dir) = &args.goal_dir {
        let path = sim::write_goal_image(&world, &Default::default(), args.world.seed, dir)?;
        eprintln!("goal image: {}", path.display());
    }
    set_lcm_url(&cfg.lcm.url);
    let shutdown = shutdown_flag()?;

    let use_model = !args.oracle
        && cfg.semantic.source == SourceKind::Model
        && cfg.semantic.model_dir.join("model.toml").is_file();
    let (source, oracle_goal): (Box<dyn CandidateSource + Send>, _) = if use_model {
        eprintln!(
            "candidates: learned model {} ({} samples at {} Hz)",
            cfg.semantic.model_dir.display(),
            cfg.semantic.samples,
            cfg.semantic.rate_hz
        );
        (model_source(&cfg)?, None)
    } else {
        eprintln!(
            "candidates: the simulator's oracle ({})",
            if args.oracle {
                "--oracle".to_owned()
            } else {
                format!("no model at {}", cfg.semantic.model_dir.display())
            }
        );
        let oracle = OracleSource::new(Default::default(), args.world.seed);
        (
            Box::new(oracle) as Box<dyn CandidateSource + Send>,
            Some(world.goal),
        )
    };
    eprintln!(
        "world: {} seed {}, planner mode {}, LCM {}{}",
        args.world
            .world
            .as_ref()
            .map_or(args.world.scenario.clone(), |p| p.display().to_string()),
        args.world.seed,
        cfg.planner.mode.name(),
        cfg.lcm.url,
        if args.wait_operator {
            ", waiting for the operator's goal and START"
        } else {
            ""
        }
    );

    let runtime = Runtime::new(cfg.clone(), source, oracle_goal)?;
    let (sim_subs, cmd_rx) = sim::subscriptions(&cfg.lcm.channels, false);
    let mut subs = runtime.subscriptions();
    subs.extend(sim_subs);
    let bus = LcmBus::start(Some(&cfg.lcm.url), subs).context("opening LCM")?;

    let sim_cfg = SimConfig {
        eval: semgeonav_hil::eval::EvalConfig {
            time_limit_s: args.world.time_limit,
            ..Default::default()
        },
        seed: args.world.seed,
        publish_goal: !args.wait_operator,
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
                let out = sim::run(
                    &world,
                    &sim_cfg,
                    &channels,
                    &publisher,
                    &cmd_rx,
                    &shutdown,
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

fn status_line(s: &sim::SimStatus, t: Option<&Telemetry>, terminal: bool) {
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
    let result = if outcome.success {
        "reached the goal"
    } else if outcome.collided {
        "COLLISION"
    } else if outcome.timed_out {
        "timed out"
    } else {
        "interrupted"
    };
    println!("result:          {result}");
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
    Ok(())
}

fn record(args: RecordArgs) -> Result<ExitCode> {
    use semgeonav_bridge::record::{RecordConfig, Recorder};
    let cfg = BridgeConfig::load(&args.config)?;
    let recorder = Recorder::new(RecordConfig {
        out: args.out.clone(),
        rate_hz: args.rate,
        max_gap_s: args.max_gap,
        name: args.name,
        ..RecordConfig::default()
    })?;
    set_lcm_url(&cfg.lcm.url);
    let stop = shutdown_flag()?;
    let bus = LcmBus::start(
        Some(&cfg.lcm.url),
        recorder.subscriptions(&cfg.lcm.channels),
    )
    .context("opening LCM")?;
    if let Some(secs) = args.duration {
        let stop = Arc::clone(&stop);
        std::thread::Builder::new()
            .name("record-timer".into())
            .spawn(move || {
                std::thread::sleep(Duration::from_secs_f64(secs.max(0.0)));
                stop.store(true, Ordering::SeqCst);
            })
            .context("starting the timer")?;
    }
    tracing::info!(out = %args.out.display(), rate_hz = args.rate, "recording");
    let mut last_log = Instant::now();
    let summary = recorder.run(&stop, |s| {
        if last_log.elapsed() >= Duration::from_secs(10) {
            tracing::info!(
                frames = s.frames,
                trajectories = s.trajectories.len(),
                "recording"
            );
            last_log = Instant::now();
        }
    });
    bus.shutdown();
    let summary = summary?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(ExitCode::SUCCESS)
}

/// Timed operator commands for `sim-robot --operator`.
#[derive(Debug, Clone)]
struct OperatorScript(Vec<(f64, i8)>);

fn parse_operator_script(text: &str) -> Result<OperatorScript, String> {
    use semgeonav_bridge::msgs::OperatorCommand as Op;
    let mut steps = Vec::new();
    for item in text.split(',') {
        let (at, what) = item
            .split_once(':')
            .ok_or_else(|| format!("{item:?}: expected SECONDS:start|stop|estop"))?;
        let at: f64 = at
            .trim()
            .parse()
            .map_err(|e| format!("{item:?}: bad time: {e}"))?;
        let command = match what.trim() {
            "start" => Op::START,
            "stop" => Op::STOP,
            "estop" => Op::ESTOP,
            other => return Err(format!("{other:?}: expected start, stop or estop")),
        };
        if steps.last().is_some_and(|&(t, _)| at < t) {
            return Err(format!("{item:?}: times must not decrease"));
        }
        steps.push((at, command));
    }
    Ok(OperatorScript(steps))
}

#[derive(Debug, Args)]
struct MockGo2Args {
    #[command(flatten)]
    robot: SimRobotArgs,
    /// Do not serve the camera over LCM (odometry over DDS only).
    #[arg(long)]
    no_camera: bool,
    /// The sport service's mode at power-on: standing (a booted Go2) or damping.
    #[arg(long, default_value = "standing", value_parser = ["standing", "damping"])]
    initial: String,
    /// Write every request, one JSON object per line, to FILE.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// SportModeState rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    state_hz: f64,
    /// Fault: fraction of requests lost (0-1).
    #[arg(long, default_value_t = 0.0, value_name = "FRACTION")]
    drop_requests: f64,
    /// Fault: act on every request this many seconds late.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    delay_requests: f64,
    /// Fault: act on every request twice.
    #[arg(long)]
    duplicate_requests: bool,
    /// Fault: fraction of SportModeState samples not sent (0-1).
    #[arg(long, default_value_t = 0.0, value_name = "FRACTION")]
    drop_state: f64,
    /// Fault: send every SportModeState this many seconds late.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    delay_state: f64,
    /// Fault: send every SportModeState twice.
    #[arg(long)]
    duplicate_state: bool,
    /// Fault: no SportModeState from this time on, seconds.
    #[arg(long, value_name = "SECONDS")]
    silent_after: Option<f64>,
    /// Fault: ... for this long (default: for good), seconds.
    #[arg(long, value_name = "SECONDS")]
    silent_for: Option<f64>,
}

impl MockGo2Args {
    fn mock_config(&self, cfg: &BridgeConfig) -> Result<MockGo2Config> {
        for (flag, p) in [
            ("--drop-requests", self.drop_requests),
            ("--drop-state", self.drop_state),
        ] {
            if !(0.0..=1.0).contains(&p) {
                bail!("{flag} must be within 0 and 1, got {p}");
            }
        }
        for (flag, d) in [
            ("--delay-requests", self.delay_requests),
            ("--delay-state", self.delay_state),
        ] {
            if !(0.0..=10.0).contains(&d) {
                bail!("{flag} must be within 0 and 10 s, got {d}");
            }
        }
        if !(1.0..=500.0).contains(&self.state_hz) {
            bail!("--state-hz must be within 1 and 500, got {}", self.state_hz);
        }
        let initial = if self.initial == "damping" {
            SportMode::Damping
        } else {
            SportMode::Standing
        };
        Ok(MockGo2Config {
            domain_id: cfg.robot.go2.domain_id,
            networks: resolve_networks(&cfg.robot.go2.networks)?,
            sport: SportConfig {
                initial,
                ..SportConfig::default()
            },
            state_hz: self.state_hz,
            faults: Go2Faults {
                drop_requests: self.drop_requests,
                delay_requests_s: self.delay_requests,
                duplicate_requests: self.duplicate_requests,
                drop_state: self.drop_state,
                delay_state_s: self.delay_state,
                duplicate_state: self.duplicate_state,
                silent_after_s: self.silent_after,
                silent_for_s: self.silent_for,
            },
            seed: self.robot.world.seed,
        })
    }
}

fn mock_go2(args: MockGo2Args) -> Result<ExitCode> {
    let cfg = BridgeConfig::load(&args.robot.config)?;
    let mock_cfg = args.mock_config(&cfg)?;
    let mock = MockGo2::start(mock_cfg, Instant::now()).context("starting the mocked Go2")?;
    tracing::info!(
        domain = cfg.robot.go2.domain_id,
        networks = ?cfg.robot.go2.networks,
        "mocked Go2 serving rt/api/sport/request and rt/sportmodestate"
    );
    let (out, mock) = sim_robot_with(&args.robot, &cfg, !args.no_camera, Some(mock))?;
    let report = mock.map(MockGo2::finish).unwrap_or_default();
    if let Some(path) = &args.log {
        let mut text = String::new();
        for r in &report.requests {
            text.push_str(&serde_json::to_string(r)?);
            text.push('\n');
        }
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    let v = serde_json::json!({ "sim": out, "go2": report });
    println!("{}", serde_json::to_string(&v)?);
    Ok(ExitCode::SUCCESS)
}

fn sim_robot(args: SimRobotArgs) -> Result<ExitCode> {
    let cfg = BridgeConfig::load(&args.config)?;
    let (out, _) = sim_robot_with(&args, &cfg, true, None)?;
    println!("{}", serde_json::to_string(&out)?);
    Ok(ExitCode::SUCCESS)
}

/// The simulated robot (and, with `cameras`, its cameras) over LCM; with `go2`, driven by the
/// mocked Go2 instead of the LCM commands.
fn sim_robot_with(
    args: &SimRobotArgs,
    cfg: &BridgeConfig,
    cameras: bool,
    go2: Option<MockGo2>,
) -> Result<(SimOutcome, Option<MockGo2>)> {
    if !(1.0..=120.0).contains(&args.camera_hz) {
        bail!(
            "--camera-hz must be within 1 and 120, got {}",
            args.camera_hz
        );
    }
    let world = world_of(&args.world)?;
    set_lcm_url(&cfg.lcm.url);
    let shutdown = shutdown_flag()?;
    let (subs, cmd_rx) = sim::subscriptions(&cfg.lcm.channels, true);
    let bus = LcmBus::start(Some(&cfg.lcm.url), subs).context("opening LCM")?;
    let sim_cfg = SimConfig {
        eval: semgeonav_hil::eval::EvalConfig {
            time_limit_s: args.world.time_limit,
            camera_hz: args.camera_hz,
            ..Default::default()
        },
        seed: args.world.seed,
        publish_goal: !args.no_goal,
        depth_stop_after_s: args.depth_stop_after,
        malformed_at_s: args.inject_malformed_at,
        operator: args
            .operator
            .as_ref()
            .map(|o| o.0.clone())
            .unwrap_or_default(),
        oversized_bytes: cfg.lcm.limits.depth_bytes + 1024,
        cameras,
        ..SimConfig::default()
    };
    tracing::info!(seed = args.world.seed, "simulated robot serving");
    let out = sim::run(
        &world,
        &sim_cfg,
        &cfg.lcm.channels,
        &bus.publisher(),
        &cmd_rx,
        &shutdown,
        go2.as_ref(),
        |_| {},
    );
    bus.shutdown();
    Ok((out?, go2))
}
