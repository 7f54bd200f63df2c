//! `semgeonav-bridge`: the on-robot process.
//!
//! ```text
//! semgeonav-bridge run --config FILE          the runtime against live LCM streams
//! semgeonav-bridge record --config FILE --out DIR
//!                                             live RGB + odometry -> training dataset
//! semgeonav-bridge record-route --config FILE --out DIR [--spacing-m M | --every-s S]
//!                                             live RGB + odometry -> a route to follow
//! semgeonav-bridge check-config FILE [--print] validate a configuration
//! semgeonav-bridge keygen FILE                a new operator key (mode 0600)
//! semgeonav-bridge plan ...                   the offline planner on a depth PNG
//! semgeonav-bridge replay LOG [--config FILE] [--mode MODE] [--from S --to S] [--out LOG2]
//!                             [--json] [--plot DIR] [--recompute-candidates --model DIR]
//!                                             a field log through the same loop again
//! semgeonav-bridge export --mcap OUT.mcap LOG a field log as MCAP for Foxglove
//! ```
//!
//! The simulator, the mocked Go2 and the main job are `semgeonav-hil`'s: this binary contains
//! nothing that simulates.
//!
//! Logs go to stderr through `tracing` (`RUST_LOG` filters them, see
//! [`semgeonav_bridge::process::logging`]); a fatal error is printed once, as one `error:` line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use semgeonav_bridge::config::{BridgeConfig, LinkKind, SourceKind};
use semgeonav_bridge::model_dir::{SemanticSource, semantic_source};
use semgeonav_bridge::process::notify::Notifier;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::runtime::{Hooks, Runtime, send_stops};
use semgeonav_bridge::safety::auth::OperatorKey;
use semgeonav_bridge::safety::monitor::reason;
use semgeonav_bridge::transport::go2::resolve_networks;
use semgeonav_bridge::transport::lcm::{LcmBus, set_provider_url};
use semgeonav_bridge::transport::multicast_route::check_lcm_route;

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
        /// Keep a field log in FILE (whatever `[log]` says).
        #[arg(long, value_name = "FILE")]
        log: Option<PathBuf>,
    },
    /// Replay a field log through the same geometric loop, on the recorded times, and
    /// compare the commands with the recorded ones.
    Replay(ReplayArgs),
    /// Convert a field log to an MCAP file that Foxglove opens (its well-known schemas).
    Export(ExportArgs),
    /// Record live RGB and odometry as a visualnav-transformer dataset.
    Record(RecordArgs),
    /// Record a route (numbered node images and route.toml) while the robot is driven.
    RecordRoute(RecordRouteArgs),
    /// Validate a configuration file.
    CheckConfig {
        /// Configuration file.
        file: PathBuf,
        /// Print the effective configuration, every key included.
        #[arg(long)]
        print: bool,
    },
    /// The geometric planner on a depth PNG and candidate trajectories.
    Plan(semgeonav_bridge::plan::PlanArgs),
    /// Write a new random operator key to FILE (mode 0600; never over an existing file).
    Keygen {
        /// The key file, for example /etc/semgeonav/operator.key.
        file: PathBuf,
    },
}

#[derive(Debug, Args)]
struct ReplayArgs {
    /// The log's first file (`NAME.lcmlog`; `NAME.1.lcmlog`, ... follow).
    log: PathBuf,
    /// Replay with this configuration instead of the one the log recorded.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Replay in this planner mode.
    #[arg(long, value_parser = semgeonav_bridge::cli::mode_parser())]
    mode: Option<semgeonav_core::config::Mode>,
    /// Compare from this many seconds after the log's start.
    #[arg(long, value_name = "S")]
    from: Option<f64>,
    /// End this many seconds after the log's start.
    #[arg(long, value_name = "S")]
    to: Option<f64>,
    /// Write the replayed run as a field log.
    #[arg(long, value_name = "LOG2")]
    out: Option<PathBuf>,
    /// Draw the run into DIR: a top-down map and time plots of v, w, TTC and the stop state
    /// (PNG).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Recompute the semantic candidates with a model (--model) on the logged observations
    /// instead of taking them from the log.
    #[arg(long, requires = "model")]
    recompute_candidates: bool,
    /// The model folder for --recompute-candidates (for the recorded one, the run's
    /// `semantic.model_dir`).
    #[arg(long, value_name = "DIR", requires = "recompute_candidates")]
    model: Option<PathBuf>,
    /// The report as JSON on stdout, every frame included.
    #[arg(long)]
    json: bool,
    /// Exit with status 3 when any command (or recomputed candidate set) differs (a
    /// regression check).
    #[arg(long)]
    expect_identical: bool,
}

#[derive(Debug, Args)]
struct ExportArgs {
    /// The MCAP file to write (replaced if it exists).
    #[arg(long, value_name = "OUT.mcap")]
    mcap: PathBuf,
    /// The log's first file (`NAME.lcmlog`; `NAME.1.lcmlog`, ... follow).
    log: PathBuf,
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
struct RecordRouteArgs {
    /// Configuration file (its LCM URL and channels are used).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// The route directory to write (new or empty).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// A node every this many metres of odometry.
    #[arg(long, default_value_t = semgeonav_bridge::route::record::DEFAULT_SPACING_M, conflicts_with = "every_s")]
    spacing_m: f64,
    /// A node every this many seconds instead (create_topomap.py's 1 s; odometry optional).
    #[arg(long, value_name = "SECONDS")]
    every_s: Option<f64>,
    /// A stream older than this many seconds is not sampled.
    #[arg(long, default_value_t = 0.5)]
    max_gap: f64,
    /// Stop after this many seconds (default: until SIGINT / SIGTERM).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
}

fn main() -> ExitCode {
    tune_allocator();
    let cli = Cli::parse();
    semgeonav_bridge::process::logging::init("info");
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("semgeonav-bridge: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Replay(args) => replay(&args),
        Command::Export(args) => export(&args),
        Command::Run { config, log } => {
            let mut cfg = match BridgeConfig::load(&config) {
                Ok(cfg) => cfg,
                Err(e) => {
                    // Tell the robot to stop, where the file still says it listens.
                    let stops = BridgeConfig::for_stops(&config);
                    set_lcm_url(&stops.lcm.url);
                    fail_safe(&stops);
                    return Err(config_error(&config, e));
                }
            };
            if let Some(file) = log {
                cfg.log.enabled = true;
                cfg.log.file = file;
            }
            run(cfg, &config)
        }
        Command::Record(args) => record(args),
        Command::RecordRoute(args) => record_route(args),
        Command::CheckConfig { file, print } => {
            let cfg = load_config(&file)?;
            // Everything `run` checks before it moves the robot.
            preflight(&cfg).with_context(|| file.display().to_string())?;
            for w in cfg.safety_warnings() {
                eprintln!("{}: WARNING: {w}", file.display());
            }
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
            semgeonav_bridge::plan::run(&args)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Keygen { file } => {
            OperatorKey::generate()?.write_new(&file)?;
            println!("{}: new operator key", file.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Sets glibc's allocator for a frame-rate loop: blocks up to [`HEAP_BLOCK_MAX`] (a depth
/// or colour frame up to 1280 x 720, its decoded pixels, a ROS 2 sample) come from the heap
/// and stay there for the next frame, so a frame costs no page faults and no munmap (whose
/// TLB shootdown stalls every core); larger ones (a flood of 4096 x 4096 JPEGs) are mapped
/// and given back to the system when freed, and free heap beyond [`HEAP_TRIM`] (a few frames) is given
/// back, so after a burst the bridge's resident memory returns to its level before (`cargo
/// bench --bench estop_flood`). Without the first, every frame's buffers are mapped and
/// unmapped (glibc's mmap threshold starts at 128 KiB); without the second, glibc raises
/// the threshold to the largest block ever freed and keeps a flood's memory.
#[allow(unsafe_code)]
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called first thing in `main`, before
    // any thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_BLOCK_MAX);
        libc::mallopt(libc::M_TRIM_THRESHOLD, HEAP_TRIM);
    }
}

/// Largest block the allocator takes from the heap (see [`tune_allocator`]): a 1280 x 720
/// RGB frame is 2.6 MiB.
const HEAP_BLOCK_MAX: libc::c_int = 4 << 20;
/// Free heap the allocator keeps for the next frames (see [`tune_allocator`]).
const HEAP_TRIM: libc::c_int = 8 << 20;

/// Makes liblcm use `url`; called first thing in each command, before any thread starts.
#[allow(unsafe_code)]
fn set_lcm_url(url: &str) {
    // SAFETY: `dispatch` runs on `main`'s thread before the runtime, the bus, the signal
    // handling or any other thread is started (logging writes synchronously).
    unsafe { set_provider_url(url) };
}

fn shutdown_flag() -> Result<Arc<AtomicBool>> {
    semgeonav_bridge::process::signals::shutdown_flag().context("cannot handle SIGINT / SIGTERM")
}

/// What `preflight` found ready.
struct Ready {
    source: SemanticSource,
    key: OperatorKey,
}

/// Everything `run` checks before it moves the robot, without starting anything: the
/// candidate source (the model loads and its graphs have the shapes `model.toml` says), the
/// operator key (present, private, well-formed), the LCM group's route (loopback unless
/// `lcm.allow_lan`), the Go2 networks are on this computer, the serial e-stop's device
/// exists. `check-config` runs the same.
fn preflight(cfg: &BridgeConfig) -> Result<Ready> {
    if cfg.semantic.source == SourceKind::Oracle {
        bail!("semantic.source = \"oracle\" needs the simulator's world: use `semgeonav-hil sim`");
    }
    let key = OperatorKey::load(&cfg.operator.key_file).context("operator.key_file")?;
    if let Some(interface) = check_lcm_route(&cfg.lcm.url, cfg.lcm.allow_lan)? {
        tracing::warn!(
            interface = %interface,
            "lcm.url: the multicast group is routed to {interface} (lcm.allow_lan = true): other \
             computers on that network can send this bridge depth, odometry and operator \
             messages; only signed STARTs and goals are obeyed"
        );
    }
    let source = semantic_source(&cfg.semantic)?;
    if cfg.robot.link == LinkKind::Go2
        || cfg.inputs.rgb == semgeonav_bridge::config::InputSource::Go2
    {
        resolve_networks(&cfg.robot.go2.networks)?;
    }
    if cfg.robot.link == LinkKind::Ros2 || cfg.inputs.any_ros2() {
        resolve_networks(&cfg.ros2.networks).context("ros2.networks")?;
    }
    if cfg.estop.enabled && !std::path::Path::new(&cfg.estop.device).exists() {
        bail!("estop.device = {:?}: no such device", cfg.estop.device);
    }
    Ok(Ready { source, key })
}

/// A configuration error as every command says it: the file, then the key and why (a file
/// that cannot be read names itself already).
fn config_error(path: &Path, e: semgeonav_bridge::config::ConfigError) -> anyhow::Error {
    match e {
        e @ semgeonav_bridge::config::ConfigError::Read { .. } => e.into(),
        e => anyhow::Error::new(e).context(path.display().to_string()),
    }
}

/// [`BridgeConfig::load`] with its errors said as [`config_error`] says them.
fn load_config(path: &Path) -> Result<BridgeConfig> {
    BridgeConfig::load(path).map_err(|e| config_error(path, e))
}

fn run(cfg: BridgeConfig, path: &Path) -> Result<ExitCode> {
    set_lcm_url(&cfg.lcm.url);
    let Ready { source, key } = match preflight(&cfg) {
        Ok(s) => s,
        Err(e) => {
            fail_safe(&cfg);
            return Err(e.context(path.display().to_string()));
        }
    };
    for w in cfg.safety_warnings() {
        tracing::warn!("{w}");
    }
    tracing::info!(model = %cfg.semantic.model_dir.display(), "semantic module: learned model");
    let shutdown = shutdown_flag()?;
    let SemanticSource {
        source,
        start_route,
    } = source;
    let runtime = match Runtime::new(cfg.clone(), source, key) {
        Ok(r) => r,
        Err(e) => {
            fail_safe(&cfg);
            return Err(e.into());
        }
    };
    if let Some(route) = &start_route {
        let destination = usize::try_from(cfg.semantic.route_destination).ok();
        runtime.log_start_route(&cfg.semantic.route_name(), &route.nodes, destination);
    }
    // Its images went to the field log: not held for the whole run.
    drop(start_route);
    let bus = LcmBus::start_with_priority(
        Some(&cfg.lcm.url),
        runtime.subscriptions(),
        cfg.runtime.realtime_priority,
    )
    .context("opening LCM")?;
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
    if let Some(log) = &summary.log {
        tracing::info!(
            files = log.files,
            written = log.written,
            dropped = log.dropped,
            bytes = log.bytes,
            "field log: {}",
            log.path.display()
        );
    }
    // Every packet that reached the bridge's socket, in exactly one of these (per stream:
    // depth, rgb, state, candidates, goal, operator), plus the kernel's drops.
    tracing::info!(
        frames = summary.frames_planned,
        commands = summary.commands,
        p50_ms = summary.latency_p50_ms,
        p99_ms = summary.latency_p99_ms,
        received = ?summary.received,
        malformed = ?summary.malformed,
        refused = ?summary.refused,
        queue_dropped = summary.dropped,
        kernel_dropped = summary.kernel_dropped,
        bad_packets = summary.bus_bad_packets,
        lost_messages = summary.bus_lost_messages,
        "bridge stopped"
    );
    Ok(ExitCode::SUCCESS)
}

fn replay(args: &ReplayArgs) -> Result<ExitCode> {
    use semgeonav_bridge::runtime::{ReplayOptions, replay};
    let config = match &args.config {
        Some(p) => Some(load_config(p)?),
        None => None,
    };
    let options = ReplayOptions {
        config,
        mode: args.mode,
        from_s: args.from,
        to_s: args.to,
        out: args.out.clone(),
        plot: args.plot.clone(),
        recompute: args.model.clone().filter(|_| args.recompute_candidates),
    };
    let r = replay(&args.log, &options).with_context(|| args.log.display().to_string())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "log:             {} ({} file{})",
            r.log.display(),
            r.files,
            if r.files == 1 { "" } else { "s" }
        );
        if r.truncated_bytes > 0 {
            println!(
                "                 its last {} bytes are a cut-off event (not flushed before the end)",
                r.truncated_bytes
            );
        }
        println!(
            "replayed:        {:.2} s, {} steps in {:.2} s ({:.0}x real time)",
            r.duration_s,
            r.steps,
            r.wall_s,
            r.duration_s / r.wall_s.max(1e-9)
        );
        println!(
            "configuration:   {} (mode {}; the run's mode {})",
            r.config, r.mode, r.recorded_mode
        );
        println!(
            "frames:          {} compared, {} differ ({} selected another candidate, {} other stop reasons)",
            r.frames, r.frames_differing, r.selection_changed, r.reasons_changed
        );
        println!(
            "|dv|:            max {:.4} m/s, p99 {:.4} m/s",
            r.max_dv, r.p99_dv
        );
        println!(
            "|dw|:            max {:.4} rad/s, p99 {:.4} rad/s",
            r.max_dw, r.p99_dw
        );
        println!(
            "commands:        {} recorded, {} replayed, {} differ",
            r.commands_recorded, r.commands_replayed, r.commands_differing
        );
        if let Some(c) = &r.recompute {
            println!(
                "candidates:      recomputed by {}: {} proposals ({:.1} ms each); {} sets replaced, {} differ (max waypoint change {:.4} m), {} kept from the log",
                c.model.display(),
                c.cycles,
                c.mean_cycle_ms,
                c.replaced,
                c.differing,
                c.max_waypoint_diff_m,
                c.kept
            );
            if c.rgb_missing > 0 {
                println!(
                    "                 {} proposals refer to an RGB frame the log does not hold",
                    c.rgb_missing
                );
            }
        }
        if r.missing_depth > 0 {
            println!(
                "missing:         {} steps refer to a depth frame the log does not hold",
                r.missing_depth
            );
        }
        if let Some(out) = &args.out {
            println!("written:         {}", out.display());
        }
        for p in &r.plots {
            println!("plot:            {}", p.display());
        }
    }
    Ok(if args.expect_identical && !r.identical() {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    })
}

fn export(args: &ExportArgs) -> Result<ExitCode> {
    use semgeonav_bridge::foxglove::mcap::{ChannelNames, export_mcap};
    let started = Instant::now();
    let s = export_mcap(&args.log, &args.mcap)?;
    println!(
        "{}: {} messages on {} topics, {} bytes, from {} events in {} log file{} ({:.1} s)",
        s.out.display(),
        s.messages(),
        s.topics.len(),
        s.bytes,
        s.events,
        s.files,
        if s.files == 1 { "" } else { "s" },
        started.elapsed().as_secs_f64()
    );
    match &s.channel_names {
        ChannelNames::Recorded => {}
        ChannelNames::RecordedChannelsOnly { why } => {
            println!("channel names: the log's [lcm.channels] only ({why})");
        }
        ChannelNames::Defaults { why } => println!("channel names: the defaults ({why})"),
    }
    for (topic, t) in &s.topics {
        println!("  {topic:<24} {:>8}  {}", t.messages, t.schema);
    }
    for (channel, k) in &s.skipped {
        println!(
            "skipped: {channel}: {} message{} (first: {})",
            k.count,
            if k.count == 1 { "" } else { "s" },
            k.first
        );
    }
    for (channel, n) in &s.ignored {
        println!("not exported: {channel}: {n}");
    }
    if s.truncated_bytes > 0 {
        println!(
            "the log ends in a cut-off event ({} bytes not read)",
            s.truncated_bytes
        );
    }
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
                tracing::error!(
                    "could not send the stop commands: {}",
                    semgeonav_core::error::chain(&e)
                );
            }
            bus.shutdown();
        }
        Err(e) => tracing::error!(
            "could not open LCM to send a stop: {}",
            semgeonav_core::error::chain(&e)
        ),
    }
}

fn record_route(args: RecordRouteArgs) -> Result<ExitCode> {
    use semgeonav_bridge::dataset::record::LiveFeed;
    use semgeonav_bridge::route::Route;
    use semgeonav_bridge::route::record::{RouteRecording, Spacing};
    let cfg = load_config(&args.config)?;
    if args.out.exists()
        && std::fs::read_dir(&args.out)
            .with_context(|| args.out.display().to_string())?
            .next()
            .is_some()
    {
        bail!(
            "{} exists and is not empty; choose a new route directory",
            args.out.display()
        );
    }
    if !(args.max_gap.is_finite() && args.max_gap > 0.0) {
        bail!("--max-gap must be a positive number of seconds");
    }
    let spacing = match args.every_s {
        Some(s) => Spacing::Seconds(s),
        None => Spacing::Metres(args.spacing_m),
    };
    let mut recording = RouteRecording::new(spacing)?;
    set_lcm_url(&cfg.lcm.url);
    let stop = shutdown_flag()?;
    let feed = LiveFeed::default();
    let bus = LcmBus::start(Some(&cfg.lcm.url), feed.subscriptions(&cfg.lcm.channels))
        .context("opening LCM")?;
    tracing::info!(out = %args.out.display(), ?spacing, "recording a route");
    let started = Instant::now();
    let gap = Duration::from_secs_f64(args.max_gap);
    let tick = Duration::from_millis(50);
    let mut next = started;
    let outcome = (|| -> Result<()> {
        while !stop.load(Ordering::SeqCst)
            && args
                .duration
                .is_none_or(|d| started.elapsed().as_secs_f64() < d)
        {
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
                continue;
            }
            next += tick;
            let live = feed.sample(now, gap);
            let t = now.duration_since(started).as_secs_f64();
            if recording.offer(t, live.rgb, live.pose)? {
                tracing::info!(node = recording.len() - 1, "route node");
            }
        }
        Ok(())
    })();
    bus.shutdown();
    outcome?;
    let skipped = recording.skipped();
    let (nodes, meta) = recording.finish(Some(format!("LCM channel {}", cfg.lcm.channels.rgb)))?;
    Route::write(&args.out, &nodes, &meta)?;
    println!(
        "{}",
        serde_json::json!({
            "route": args.out.display().to_string(),
            "nodes": nodes.len(),
            "poses": meta.poses.len(),
            "skipped": skipped,
        })
    );
    Ok(ExitCode::SUCCESS)
}

fn record(args: RecordArgs) -> Result<ExitCode> {
    use semgeonav_bridge::dataset::record::{RecordConfig, Recorder};
    let cfg = load_config(&args.config)?;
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
