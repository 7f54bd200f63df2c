//! `semgeonav-hil sim-robot` and `mock-go2`: the simulated robot over LCM and the mocked Go2
//! over DDS, each as its own process for the hardware-in-the-loop tests. Both refuse to
//! start where a robot could hear them ([`semgeonav_hil::network`]) unless
//! `--allow-network` is given.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use semgeonav_bridge::config::BridgeConfig;
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::transport::go2::{host_interfaces, resolve_networks};
use semgeonav_bridge::transport::lcm::LcmBus;
use semgeonav_hil::eval::EvalConfig;
use semgeonav_hil::go2::mock::{Go2Faults, MockGo2, MockGo2Config};
use semgeonav_hil::go2::sport::{SportConfig, SportMode};
use semgeonav_hil::network;
use semgeonav_hil::sim::endpoint::{self, OperatorStep, SimConfig, SimOutcome};
use semgeonav_hil::sim::ros2::SimRos2;

use super::sim::{WorldArgs, set_lcm_url, shutdown_flag, world_of};

/// The sport service's mode at power-on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InitialMode {
    /// A booted Go2, standing.
    Standing,
    /// Lying down, motors damped.
    Damping,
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
            battery: semgeonav_hil::go2::mock::Battery {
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
    let (subs, cmd_rx) = endpoint::subscriptions(&cfg.lcm.channels, true);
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
    let out = endpoint::run(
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
