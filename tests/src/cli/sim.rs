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
//! robot and cameras over liblcm's in-process provider. The endpoints refuse to start where
//! a robot could hear them ([`semgeonav_hil::network`]) unless `--allow-network` is given.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use semgeonav_bridge::config::{BridgeConfig, SourceKind};
use semgeonav_bridge::model_dir::learned_source;
use semgeonav_bridge::msgs::Telemetry;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::runtime::{Hooks, RunSummary, Runtime};
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::safety::monitor::reason;
use semgeonav_bridge::transport::go2::{host_interfaces, resolve_networks};
use semgeonav_bridge::transport::lcm::{LcmBus, set_provider_url};
use semgeonav_core::Mode;
use semgeonav_core::semantic::source::CandidateSource;
use semgeonav_hil::candidates::OracleSource;
use semgeonav_hil::eval::EvalConfig;
use semgeonav_hil::go2_sport::{SportConfig, SportMode};
use semgeonav_hil::mock_go2::{Go2Faults, MockGo2, MockGo2Config};
use semgeonav_hil::network;
use semgeonav_hil::render::RenderConfig;
use semgeonav_hil::scenario::Scenario;
use semgeonav_hil::sim::{self, OperatorStep, SimConfig, SimOutcome};
use semgeonav_hil::sim_ros2::SimRos2;
use semgeonav_hil::world::World;

use crate::cli_args::ScenarioName;

/// The sport service's mode at power-on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InitialMode {
    /// A booted Go2, standing.
    Standing,
    /// Lying down, motors damped.
    Damping,
}

#[derive(Debug, Args)]
pub struct WorldArgs {
    /// Scenario.
    #[arg(long, value_enum, default_value_t = ScenarioName::Multi)]
    scenario: ScenarioName,
    /// A world file instead of a generated scenario.
    #[arg(long, value_name = "FILE", conflicts_with = "scenario")]
    world: Option<PathBuf>,
    /// Seed of the world and the sensor noise.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Time limit, seconds.
    #[arg(long, default_value_t = 60.0)]
    time_limit: f64,
    /// Depth noise: the standard deviation of a return at z metres is K z^2 metres. 0.004 is
    /// a RealSense D435's at 848 x 480 by Intel's RMS formula, z^2 x 0.08 px subpixel /
    /// (421 px focal x 0.05 m baseline): 1.4 mm at 0.6 m.
    #[arg(long, value_name = "K", default_value_t = RenderConfig::default().noise_per_m2)]
    depth_noise: f64,
}

impl WorldArgs {
    /// The evaluation settings these arguments choose (time limit, depth noise).
    fn eval(&self) -> Result<EvalConfig> {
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

#[derive(Debug, Args)]
pub struct SimRobotArgs {
    #[command(flatten)]
    world: WorldArgs,
    /// Configuration file (its LCM URL and channels are used).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Fault injection: stop the depth stream after this many seconds.
    #[arg(long, value_name = "SECONDS")]
    depth_stop_after: Option<f64>,
    /// Fault injection: all-zero depth frames (a covered camera) from this many seconds on.
    #[arg(long, value_name = "SECONDS")]
    blind_after: Option<f64>,
    /// Fault injection: depth frames claiming a camera mounted 50 m up from this many
    /// seconds on (a driver with the wrong calibration).
    #[arg(long, value_name = "SECONDS")]
    wrong_mount_after: Option<f64>,
    /// Fault injection: publish malformed packets at this time, seconds.
    #[arg(long, value_name = "SECONDS")]
    inject_malformed_at: Option<f64>,
    /// Operator commands to send, e.g. `2:start,5:estop,7:start`
    /// (seconds:start|stop|estop, signed with the operator key; `unsigned-start` and so on
    /// are sent unsigned, as anyone on the bus could).
    #[arg(long, value_name = "SCRIPT", value_parser = parse_operator_script)]
    operator: Option<OperatorScript>,
    /// Do not send the goal image.
    #[arg(long)]
    no_goal: bool,
    /// Send a route goal instead of the goal image: a route under the bridge's
    /// `semantic.route_root`, followed to its last node.
    #[arg(long, value_name = "NAME")]
    goal_route: Option<String>,
    /// Depth frame rate, Hz.
    #[arg(long, default_value_t = 30.0)]
    camera_hz: f64,
    /// Send the goal and the operator commands unsigned, as anyone else on the bus could
    /// (default: signed with the configuration's `operator.key_file`).
    #[arg(long)]
    unsigned: bool,
    /// Start even where the LCM (or DDS) traffic could reach a robot.
    #[arg(long)]
    allow_network: bool,
    /// Publish the cameras and odometry as ROS 2 topics and follow the ROS 2 twists (the
    /// configuration's `[ros2]` section), as a RealSense and a robot's ROS 2 driver would;
    /// the goal and the operator stay on LCM.
    #[arg(long)]
    ros2: bool,
}

/// Makes liblcm use `url`; called by each command before any thread starts.
#[allow(unsafe_code)]
fn set_lcm_url(url: &str) {
    // SAFETY: the commands run on `main`'s thread before the runtime, the bus, the signal
    // handling or any other thread is started (logging writes synchronously).
    unsafe { set_provider_url(url) };
}

fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    semgeonav_bridge::process::signals::shutdown_flag().context("cannot handle SIGINT / SIGTERM")
}

fn world_of(args: &WorldArgs) -> Result<World> {
    let scenario: Scenario = match &args.world {
        Some(path) => Scenario::File(path.clone()),
        None => args.scenario.into(),
    };
    scenario
        .world(args.seed)
        .with_context(|| format!("scenario {scenario}, seed {}", args.seed))
}

/// The shipped default configuration, with the model directory taken from this source tree.
fn shipped_config() -> Result<BridgeConfig> {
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
        let path = sim::write_goal_image(&world, &Default::default(), args.world.seed, dir)?;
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
        let options = semgeonav_hil::route_rec::RouteOptions {
            with_obstacles: !args.route_clear,
            ..Default::default()
        };
        let (nodes, _) = semgeonav_hil::route_rec::record_route(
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
    let (sim_subs, cmd_rx) = sim::subscriptions(&cfg.lcm.channels, false);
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
                let out = sim::run(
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

/// Timed operator commands for `sim-robot --operator`.
#[derive(Debug, Clone)]
struct OperatorScript(Vec<OperatorStep>);

fn parse_operator_script(text: &str) -> Result<OperatorScript, String> {
    use semgeonav_bridge::msgs::OperatorCommand as Op;
    let mut steps: Vec<OperatorStep> = Vec::new();
    for item in text.split(',') {
        let (at, what) = item
            .split_once(':')
            .ok_or_else(|| format!("{item:?}: expected SECONDS:[unsigned-]start|stop|estop"))?;
        let at: f64 = at
            .trim()
            .parse()
            .map_err(|e| format!("{item:?}: bad time: {e}"))?;
        let what = what.trim();
        let (signed, what) = match what.strip_prefix("unsigned-") {
            Some(rest) => (false, rest),
            None => (true, what),
        };
        let command = match what {
            "start" => Op::START,
            "stop" => Op::STOP,
            "estop" => Op::ESTOP,
            other => {
                return Err(format!(
                    "{other:?}: expected start, stop or estop (optionally unsigned-)"
                ));
            }
        };
        if steps.last().is_some_and(|s| at < s.at_s) {
            return Err(format!("{item:?}: times must not decrease"));
        }
        steps.push(OperatorStep {
            at_s: at,
            command,
            signed,
        });
    }
    Ok(OperatorScript(steps))
}

#[derive(Debug, Args)]
pub struct MockGo2Args {
    #[command(flatten)]
    robot: SimRobotArgs,
    /// Do not serve the camera over LCM (odometry over DDS only).
    #[arg(long)]
    no_camera: bool,
    /// The sport service's mode at power-on.
    #[arg(long, value_enum, default_value_t = InitialMode::Standing)]
    initial: InitialMode,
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
    /// The battery's state of charge at start, percent (`rt/lowstate`).
    #[arg(long, default_value_t = 80.0, value_name = "PERCENT")]
    battery_start: f64,
    /// The battery's drain, percent per second.
    #[arg(long, default_value_t = 0.0, value_name = "PERCENT_PER_S")]
    battery_drain: f64,
    /// Fault: this leg motor (0-11) overheats (10 C a second from 40 C) ...
    #[arg(long, value_name = "MOTOR")]
    overheat_motor: Option<usize>,
    /// ... from this time on, seconds.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    overheat_at: f64,
    /// Serve the camera's RGB frames as the Go2's front camera (a JPEG through the video
    /// service, `rt/api/videohub`) instead of on LCM; depth stays on LCM.
    #[arg(long)]
    go2_camera: bool,
}

impl MockGo2Args {
    fn mock_config(&self, cfg: &BridgeConfig) -> Result<MockGo2Config> {
        let networks = resolve_networks(&cfg.robot.go2.networks)?;
        if !self.robot.allow_network {
            network::check_dds_networks(
                "mocked Go2",
                "robot.go2.networks",
                &networks,
                &host_interfaces(),
            )?;
        }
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
        if !(0.0..=100.0).contains(&self.battery_start) {
            bail!(
                "--battery-start must be within 0 and 100 %, got {}",
                self.battery_start
            );
        }
        if !(0.0..=100.0).contains(&self.battery_drain) {
            bail!(
                "--battery-drain must be within 0 and 100 %/s, got {}",
                self.battery_drain
            );
        }
        if self.overheat_motor.is_some_and(|m| m >= 12) {
            bail!("--overheat-motor must be a leg motor, 0 to 11");
        }
        if !(1.0..=500.0).contains(&self.state_hz) {
            bail!("--state-hz must be within 1 and 500, got {}", self.state_hz);
        }
        let initial = match self.initial {
            InitialMode::Damping => SportMode::Damping,
            InitialMode::Standing => SportMode::Standing,
        };
        Ok(MockGo2Config {
            domain_id: cfg.robot.go2.domain_id,
            networks,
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
                overheat_motor: self.overheat_motor,
                overheat_at_s: self.overheat_at,
                silent_for_s: self.silent_for,
            },
            battery: semgeonav_hil::mock_go2::Battery {
                start_pct: self.battery_start,
                drain_pct_per_s: self.battery_drain,
            },
            seed: self.robot.world.seed,
        })
    }
}

/// `semgeonav-hil mock-go2`.
pub fn mock_go2(args: MockGo2Args) -> Result<ExitCode> {
    let cfg = BridgeConfig::load(&args.robot.config)?;
    let mock_cfg = args.mock_config(&cfg)?;
    let mock = MockGo2::start(mock_cfg, Instant::now()).context("starting the mocked Go2")?;
    tracing::info!(
        domain = cfg.robot.go2.domain_id,
        networks = ?cfg.robot.go2.networks,
        go2_camera = args.go2_camera,
        "mocked Go2 serving rt/api/sport/request, rt/sportmodestate, rt/lowstate and rt/api/videohub"
    );
    let (out, mock) = sim_robot_with(
        &args.robot,
        &cfg,
        !args.no_camera,
        args.go2_camera,
        Some(mock),
    )?;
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

/// `semgeonav-hil sim-robot`.
pub fn sim_robot(args: SimRobotArgs) -> Result<ExitCode> {
    let cfg = BridgeConfig::load(&args.config)?;
    let (out, _) = sim_robot_with(&args, &cfg, true, false, None)?;
    println!("{}", serde_json::to_string(&out)?);
    Ok(ExitCode::SUCCESS)
}

/// The simulated robot (and, with `cameras`, its cameras) over LCM; with `go2`, driven by the
/// mocked Go2 instead of the LCM commands.
fn sim_robot_with(
    args: &SimRobotArgs,
    cfg: &BridgeConfig,
    cameras: bool,
    go2_camera: bool,
    go2: Option<MockGo2>,
) -> Result<(SimOutcome, Option<MockGo2>)> {
    if !(1.0..=120.0).contains(&args.camera_hz) {
        bail!(
            "--camera-hz must be within 1 and 120, got {}",
            args.camera_hz
        );
    }
    if !args.allow_network {
        network::check_lcm_url(
            "simulated robot",
            "lcm.url",
            &cfg.lcm.url,
            &host_interfaces(),
        )?;
    }
    let world = world_of(&args.world)?;
    set_lcm_url(&cfg.lcm.url);
    let shutdown = shutdown_flag()?;
    // The operator's key signs what the simulated operator sends, where it sends anything.
    let sends = (cameras && !args.no_goal) || args.operator.is_some();
    let signer = if sends && !args.unsigned {
        let key = OperatorKey::load(&cfg.operator.key_file).context(
            "operator.key_file (the simulated operator signs its goal and commands; \
             --unsigned sends them unsigned)",
        )?;
        Some(Signer::new(key))
    } else {
        None
    };
    let (subs, cmd_rx) = sim::subscriptions(&cfg.lcm.channels, true);
    let bus = LcmBus::start(Some(&cfg.lcm.url), subs).context("opening LCM")?;
    let sim_cfg = SimConfig {
        eval: EvalConfig {
            camera_hz: args.camera_hz,
            ..args.world.eval()?
        },
        seed: args.world.seed,
        publish_goal: !args.no_goal,
        depth_stop_after_s: args.depth_stop_after,
        blind_after_s: args.blind_after,
        wrong_mount_after_s: args.wrong_mount_after,
        malformed_at_s: args.inject_malformed_at,
        operator: args
            .operator
            .as_ref()
            .map(|o| o.0.clone())
            .unwrap_or_default(),
        oversized_bytes: cfg.lcm.limits.depth_bytes + 1024,
        cameras,
        signer,
        goal_route: args.goal_route.clone(),
        go2_camera,
        ..SimConfig::default()
    };
    let mut ros2 = if args.ros2 {
        if !args.allow_network {
            let networks = resolve_networks(&cfg.ros2.networks)?;
            network::check_dds_networks(
                "simulated robot",
                "ros2.networks",
                &networks,
                &host_interfaces(),
            )?;
        }
        Some(SimRos2::new(&cfg.ros2)?)
    } else {
        None
    };
    tracing::info!(
        seed = args.world.seed,
        ros2 = args.ros2,
        "simulated robot serving"
    );
    let out = sim::run(
        &world,
        &sim_cfg,
        &cfg.lcm.channels,
        &bus.publisher(),
        &cmd_rx,
        &shutdown,
        go2.as_ref(),
        ros2.as_mut(),
        |_| {},
    );
    bus.shutdown();
    Ok((out?, go2))
}
