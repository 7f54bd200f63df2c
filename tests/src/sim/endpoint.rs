//! The simulated robot and cameras as an LCM endpoint: the `semgeonav-hil` world, renderer
//! and Go2 model, run in real time and spoken to only through the bridge's channels.
//!
//! Every camera period it takes the latest velocity command from the command channel,
//! advances the robot, checks for the goal and for collisions (the evaluation's [`Episode`]
//! bookkeeping, in real time), and publishes a depth frame, the odometry (ground truth) and,
//! at `rgb_hz`, an RGB frame; with `publish_goal` it sends the goal image (rendered at the
//! goal pose) once a second. The same code runs in the
//! bridge's process for `semgeonav-hil sim` (in-process `memq://` provider) and as its own
//! process (`semgeonav-hil sim-robot`) for the hardware-in-the-loop tests.
//!
//! | key | default | what |
//! |---|---|---|
//! | `rgb_hz` | 10 | RGB frame rate |
//! | `publish_goal` | true | send the goal image |
//! | `depth_stop_after_s` | none | fault injection: no depth frames after this time |
//! | `blind_after_s` | none | fault injection: all-zero depth frames (a covered camera) from this time |
//! | `wrong_mount_after_s` | none | fault injection: depth frames claiming a mount 50 m up from this time |
//! | `malformed_at_s` | none | fault injection: malformed packets on the input channels |
//! | `operator` | none | operator commands to send at given times |
//! | `eval` | `EvalConfig::default()` | camera rate, goal tolerance, time limit, renderer, robot |

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use crate::sim::episode::EvalConfig;
use crate::sim::episode::{End, Episode};
use crate::sim::render::Renderer;
use crate::sim::world::World;
use anyhow::{Context, Result};
use semgeonav_core::control::Command;
use semgeonav_core::geometry::DepthFrame;
use serde::Serialize;

use crate::go2::mock::{Body, MockGo2};
use crate::sim::ros2::SimRos2;
use semgeonav_bridge::config::Channels;
use semgeonav_bridge::convert;
use semgeonav_bridge::msgs::{self, LcmMessage};
use semgeonav_bridge::process::clock::utime_now;
use semgeonav_bridge::safety::auth::{Signed, Signer};
use semgeonav_bridge::transport::lcm::{Publisher, Subscription};

/// Endpoint settings.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Camera rate, goal tolerance, time limit, renderer, robot.
    pub eval: EvalConfig,
    /// RGB frame rate, Hz.
    pub rgb_hz: f64,
    /// Send the goal image once a second.
    pub publish_goal: bool,
    /// Fault injection: stop the depth stream after this many seconds.
    pub depth_stop_after_s: Option<f64>,
    /// Fault injection: from this time on, every depth frame is all zeros (a covered lens).
    pub blind_after_s: Option<f64>,
    /// Fault injection: from this time on, depth frames claim a camera mounted 50 m up (a
    /// driver with the wrong calibration: its points would all fall below the floor).
    pub wrong_mount_after_s: Option<f64>,
    /// Fault injection: at this time, publish malformed packets (wrong fingerprint,
    /// truncated, oversized, garbage) on the depth, state and operator channels.
    pub malformed_at_s: Option<f64>,
    /// Operator commands to send.
    pub operator: Vec<OperatorStep>,
    /// Size of the oversized depth packet, bytes (above the bridge's `lcm.limits.depth_bytes`).
    pub oversized_bytes: usize,
    /// Seed of the renderer's noise.
    pub seed: u64,
    /// Publish the camera streams (depth, RGB, goal); off for a robot-only endpoint.
    pub cameras: bool,
    /// Signs the goal and the operator commands with the operator key (`None`: sent
    /// unsigned, as anyone else on the bus could, which the bridge refuses).
    pub signer: Option<Signer>,
    /// Send a route goal instead of the goal image: the name of a route under the bridge's
    /// `semantic.route_root`, to its last node (as the console's route picker does).
    pub goal_route: Option<String>,
    /// With the mocked Go2: serve the RGB frames as the Go2's front camera (JPEG, through its
    /// video service) instead of publishing them on LCM.
    pub go2_camera: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            eval: EvalConfig::default(),
            rgb_hz: 10.0,
            publish_goal: true,
            depth_stop_after_s: None,
            blind_after_s: None,
            wrong_mount_after_s: None,
            malformed_at_s: None,
            operator: Vec::new(),
            oversized_bytes: 5 << 20,
            seed: 0,
            cameras: true,
            signer: None,
            goal_route: None,
            go2_camera: false,
        }
    }
}

/// How an episode ended.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SimOutcome {
    /// The bridge declared the goal reached (a stop with `STOP_GOAL_REACHED`) and the robot
    /// came to rest within the goal tolerance, without collision.
    pub success: bool,
    /// The bridge declared the goal reached and the robot came to rest outside the tolerance.
    pub stopped_short: bool,
    /// The robot entered the tolerance but the bridge never declared the goal reached.
    pub passed: bool,
    /// When the goal-reached stop arrived, seconds.
    pub declared_s: Option<f64>,
    /// When the robot centre first came within the tolerance, seconds.
    pub reached_s: Option<f64>,
    /// Hit an obstacle or a wall.
    pub collided: bool,
    /// Ran out of time.
    pub timed_out: bool,
    /// Stopped from outside before the end.
    pub interrupted: bool,
    /// Seconds from the start.
    pub time_s: f64,
    /// Smallest footprint clearance, metres.
    pub min_clearance_m: f64,
    /// Distance walked, metres.
    pub path_length_m: f64,
    /// Robot centre to goal at the end, metres.
    pub final_goal_distance_m: f64,
    /// The goal tolerance the episode was judged by, metres.
    pub goal_tolerance_m: f64,
    /// Robot centre at the end in the goal's frame: (ahead, left), metres.
    pub final_goal_offset_m: (f64, f64),
    /// Velocity commands received.
    pub commands: u64,
    /// Commands that could not be decoded.
    pub bad_commands: u64,
    /// Largest |v| commanded, m/s.
    pub max_abs_v: f64,
    /// Largest |w| commanded, rad/s.
    pub max_abs_w: f64,
    /// Depth frames published.
    pub depth_frames: u64,
    /// When the first faulty depth frame was published, seconds (with `blind_after_s` or
    /// `wrong_mount_after_s`).
    pub fault_from_s: Option<f64>,
    /// The first stop command received after that, seconds.
    pub stop_after_fault_s: Option<f64>,
    /// Its stop reasons.
    pub stop_after_fault_reasons: i32,
    /// When the last depth frame was published, seconds (with `depth_stop_after_s`).
    pub depth_stopped_at_s: Option<f64>,
    /// The first stop command received after that, seconds.
    pub stop_after_depth_s: Option<f64>,
    /// Its stop reasons.
    pub stop_after_depth_reasons: i32,
    /// Malformed packets published (with `malformed_at_s`).
    pub malformed_sent: u64,
    /// Whether a moving command arrived after the malformed packets.
    pub moving_after_malformed: bool,
    /// Per-stream malformed counters in the last telemetry received.
    pub telemetry_malformed: Vec<(String, i64)>,
    /// Telemetry messages received.
    pub telemetry: u64,
    /// The route the bridge's telemetry said it followed (empty: none), its nodes, and the
    /// closest node it reported, each change once.
    pub route_name: String,
    /// Nodes of that route.
    pub route_nodes: i32,
    /// The closest node, as it changed.
    pub route_closest: Vec<i32>,
    /// The last command received: (stop, stop reasons).
    pub last_command: Option<(bool, i32)>,
    /// Per operator command sent: what the bridge did after it.
    pub operator: Vec<OperatorResponse>,
    /// Moving commands before the first operator command (with an operator script), and the
    /// stop reasons of the last command before it.
    pub moving_before_operator: u64,
    /// Stop reasons of the last command before the first operator command.
    pub reasons_before_operator: i32,
}

/// One scripted operator command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorStep {
    /// When to send it, seconds from the start.
    pub at_s: f64,
    /// `OperatorCommand::START` / `STOP` / `ESTOP`.
    pub command: i8,
    /// Signed with the operator key (false: sent unsigned, as anyone on the bus could).
    pub signed: bool,
}

/// The bridge's commands after one operator command.
#[derive(Debug, Clone, Default, Serialize)]
pub struct OperatorResponse {
    /// `OperatorCommand::START` / `STOP` / `ESTOP`.
    pub command: i8,
    /// Whether it was signed.
    pub signed: bool,
    /// When it was sent, seconds.
    pub sent_s: f64,
    /// When the first stop command after it arrived, seconds.
    pub first_stop_s: Option<f64>,
    /// Its stop reasons.
    pub first_stop_reasons: i32,
    /// When the first moving command after it arrived, seconds.
    pub first_move_s: Option<f64>,
    /// Moving commands until the next operator command.
    pub moving_commands: u64,
}

/// Live state for a status line.
#[derive(Debug, Clone, Copy)]
pub struct SimStatus {
    /// Seconds from the start.
    pub time_s: f64,
    /// Distance from the robot to the goal, metres.
    pub goal_distance_m: f64,
    /// Current footprint clearance, metres.
    pub clearance_m: f64,
    /// The command the robot follows.
    pub command: Command,
}

/// What the endpoint receives from the bridge.
#[derive(Debug)]
pub enum Received {
    /// A velocity command and when it arrived.
    Command(msgs::VelocityCommand, Instant),
    /// A telemetry message.
    Telemetry(Box<msgs::Telemetry>),
    /// Something that did not decode.
    Bad(String),
}

/// The subscriptions that hand the bridge's commands (and, with `telemetry`, its telemetry)
/// to the endpoint, and their receiving end.
pub fn subscriptions(
    channels: &Channels,
    telemetry: bool,
) -> (Vec<Subscription>, Receiver<Received>) {
    let (tx, rx): (Sender<Received>, Receiver<Received>) = mpsc::channel();
    let cmd_tx = tx.clone();
    let mut subs = vec![Subscription::new(
        channels.command.clone(),
        move |bytes: &[u8], at| {
            let _ = cmd_tx.send(match msgs::VelocityCommand::decode(bytes) {
                Ok(c) => Received::Command(c, at),
                Err(e) => Received::Bad(e.to_string()),
            });
        },
    )];
    if telemetry {
        subs.push(Subscription::new(
            channels.telemetry.clone(),
            move |bytes: &[u8], _| {
                let _ = tx.send(match msgs::Telemetry::decode(bytes) {
                    Ok(t) => Received::Telemetry(Box::new(t)),
                    Err(e) => Received::Bad(e.to_string()),
                });
            },
        ));
    }
    (subs, rx)
}

/// Malformed packets for the bridge's inputs: `(channel, bytes)`.
fn malformed_packets(
    channels: &Channels,
    valid_depth: &[u8],
    oversized: usize,
) -> Vec<(String, Vec<u8>)> {
    let mut wrong_fingerprint = valid_depth.to_vec();
    if let Some(b) = wrong_fingerprint.first_mut() {
        *b ^= 0x5a;
    }
    let truncated = valid_depth[..valid_depth.len() / 2].to_vec();
    let mut big = valid_depth[..8.min(valid_depth.len())].to_vec();
    big.resize(oversized, 0x11);
    vec![
        (channels.depth.clone(), wrong_fingerprint),
        (channels.depth.clone(), truncated),
        (channels.depth.clone(), big),
        (channels.state.clone(), vec![0xff; 3]),
        (
            channels.operator.clone(),
            b"not an operator command".to_vec(),
        ),
    ]
}

/// The renderer of an episode with seed `seed` (the same noise as [`run`]'s).
fn episode_renderer(eval: &EvalConfig, seed: u64) -> Result<Renderer> {
    Renderer::new(eval.render.clone(), seed ^ 0xde97_4000)
}

/// Renders `world`'s goal image as [`run`] sends it and writes it to `dir/goal.png` (creating
/// `dir`); returns the file's path.
pub fn write_goal_image(
    world: &World,
    eval: &EvalConfig,
    seed: u64,
    dir: &std::path::Path,
) -> Result<std::path::PathBuf> {
    let mut renderer = episode_renderer(eval, seed)?;
    let image = renderer.rgb(world, &world.goal);
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join("goal.png");
    semgeonav_bridge::png_io::write_rgb_png(&path, image.width, image.height, &image.data)?;
    Ok(path)
}

/// `msg` signed for `channel` now with `signer`, or encoded as it is without one.
fn encode_signed<T: Signed>(
    signer: &mut Option<Signer>,
    channel: &str,
    msg: &mut T,
) -> Result<Vec<u8>> {
    Ok(match signer {
        Some(s) => s.sign(channel, msg, utime_now())?,
        None => msg.encode()?,
    })
}

/// `img` as a JPEG, as the Go2's front camera serves its frames.
fn jpeg(img: &semgeonav_core::image::RgbImage) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let (w, h) = (
        u16::try_from(img.width).context("image width")?,
        u16::try_from(img.height).context("image height")?,
    );
    jpeg_encoder::Encoder::new(&mut out, 90)
        .encode(&img.data, w, h, jpeg_encoder::ColorType::Rgb)
        .context("JPEG encoding")?;
    Ok(out)
}

fn utime(start_utime: i64, t: f64) -> i64 {
    start_utime + (t * 1e6) as i64
}

/// Runs one episode of `world` in real time until the goal, a collision, the time limit or
/// `shutdown`. With `go2`, the robot walks at the mocked Go2's velocity and reports its body
/// through it (SportModeState over DDS) instead of following the LCM commands and publishing
/// `robot_state_t`; the LCM commands are then only watched, and times count from the mock's
/// epoch. With `ros2`, the cameras and odometry go out as ROS 2 topics instead of LCM and the
/// robot follows the ROS 2 twists (the LCM commands are again only watched).
#[allow(clippy::too_many_arguments)]
pub fn run(
    world: &World,
    cfg: &SimConfig,
    channels: &Channels,
    publisher: &Publisher,
    commands: &Receiver<Received>,
    shutdown: &Arc<AtomicBool>,
    go2: Option<&MockGo2>,
    mut ros2: Option<&mut SimRos2>,
    mut status: impl FnMut(&SimStatus),
) -> Result<SimOutcome> {
    let eval = &cfg.eval;
    let mut renderer = episode_renderer(eval, cfg.seed)?;
    let mut episode = Episode::new(world, eval);
    let frame_dt = 1.0 / eval.camera_hz;
    let rgb_dt = 1.0 / cfg.rgb_hz;
    let start_utime = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64);
    let goal_image = renderer.rgb(world, &world.goal);
    let mut goal_msg = msgs::GoalSelection {
        utime: start_utime,
        goal_id: cfg.seed as i64 + 1,
        name: format!("simulated goal ({:.2}, {:.2})", world.goal.x, world.goal.y),
        image: convert::rgb_message(&goal_image, start_utime, 0),
        source: "sim-robot".into(),
        ..Default::default()
    };
    if let Some(route) = &cfg.goal_route {
        goal_msg.name = format!("route {route}");
        goal_msg.image = msgs::RgbImage {
            utime: start_utime,
            encoding: msgs::RgbImage::ENCODING_RGB8,
            ..Default::default()
        };
        goal_msg.route = route.clone();
        goal_msg.destination = -1;
    }
    // Signed at every send, so each is fresh for the bridge's skew window.
    let mut signer = cfg.signer.clone();
    let mut out = SimOutcome::default();
    let start = go2.map_or_else(Instant::now, MockGo2::epoch);
    let (mut next_rgb, mut next_goal) = (0.0, 0.0);
    let mut seq = 0i64;
    let mut tick = 0u64;
    let mut last_depth_s = 0.0;
    loop {
        let t = episode.time_s();
        for r in commands.try_iter() {
            match r {
                Received::Command(c, at) => {
                    out.commands += 1;
                    out.max_abs_v = out.max_abs_v.max(c.v.abs());
                    out.max_abs_w = out.max_abs_w.max(c.w.abs());
                    out.last_command = Some((c.stop, c.stop_reasons));
                    if c.stop && c.stop_reasons & msgs::Telemetry::STOP_GOAL_REACHED != 0 {
                        episode.declare();
                    }
                    let at_s = at.saturating_duration_since(start).as_secs_f64();
                    if let Some(stopped) = out.depth_stopped_at_s
                        && c.stop
                        && at_s > stopped
                        && out.stop_after_depth_s.is_none()
                    {
                        out.stop_after_depth_s = Some(at_s);
                        out.stop_after_depth_reasons = c.stop_reasons;
                    }
                    if let Some(fault) = out.fault_from_s
                        && c.stop
                        && at_s >= fault
                        && out.stop_after_fault_s.is_none()
                    {
                        out.stop_after_fault_s = Some(at_s);
                        out.stop_after_fault_reasons = c.stop_reasons;
                    }
                    if out.malformed_sent > 0 && !c.stop && c.v > 0.0 {
                        out.moving_after_malformed = true;
                    }
                    if !cfg.operator.is_empty() && out.operator.is_empty() {
                        out.moving_before_operator += u64::from(!c.stop);
                        out.reasons_before_operator = c.stop_reasons;
                    }
                    if let Some(r) = out.operator.last_mut().filter(|r| at_s > r.sent_s) {
                        if c.stop && r.first_stop_s.is_none() {
                            r.first_stop_s = Some(at_s);
                            r.first_stop_reasons = c.stop_reasons;
                        }
                        if !c.stop {
                            r.moving_commands += 1;
                            r.first_move_s.get_or_insert(at_s);
                        }
                    }
                    if go2.is_none() && ros2.is_none() {
                        episode.command(Command { v: c.v, w: c.w });
                    }
                }
                Received::Telemetry(tm) => {
                    out.telemetry += 1;
                    if !tm.route_name.is_empty() {
                        out.route_name = tm.route_name.clone();
                        out.route_nodes = tm.route_nodes;
                        if out.route_closest.last() != Some(&tm.route_closest) {
                            out.route_closest.push(tm.route_closest);
                        }
                    }
                    out.telemetry_malformed = tm
                        .streams
                        .iter()
                        .map(|s| (s.name.clone(), s.malformed))
                        .collect();
                }
                Received::Bad(_) => out.bad_commands += 1,
            }
        }
        let robot = episode.robot();
        let pose = robot.pose();
        let velocity = robot.velocity();
        status(&SimStatus {
            time_s: t,
            goal_distance_m: episode.goal_distance_m(),
            clearance_m: episode.clearance_m(),
            command: robot.active_command(),
        });
        if episode.check_end().is_some() {
            break;
        }
        if shutdown.load(Ordering::SeqCst) {
            out.interrupted = true;
            break;
        }
        for &OperatorStep {
            at_s: at,
            command,
            signed: sign,
        } in &cfg.operator[out.operator.len()..]
        {
            if t < at {
                break;
            }
            let mut msg = msgs::OperatorCommand {
                utime: utime(start_utime, t),
                command,
                source: "sim-robot".into(),
                ..Default::default()
            };
            let bytes = if sign {
                encode_signed(&mut signer, &channels.operator, &mut msg)?
            } else {
                msg.source = "someone on the bus".into();
                msg.encode()?
            };
            // Timed before the send: whatever the bridge does about it comes after.
            let sent_s = start.elapsed().as_secs_f64();
            publisher.publish(&channels.operator, bytes)?;
            out.operator.push(OperatorResponse {
                command,
                signed: sign,
                sent_s,
                ..OperatorResponse::default()
            });
        }
        seq += 1;
        if let Some(mock) = go2 {
            mock.set_body(Body {
                x: pose.x,
                y: pose.y,
                yaw: pose.yaw,
                v: velocity.v,
                w: velocity.w,
            });
        } else if let Some(r) = ros2.as_deref() {
            r.publish_odom(pose, velocity.v, velocity.w, utime(start_utime, t))?;
        } else {
            let state = msgs::RobotState {
                utime: utime(start_utime, t),
                x: pose.x,
                y: pose.y,
                yaw: pose.yaw,
                vx: velocity.v,
                vy: 0.0,
                yaw_rate: velocity.w,
                mode: 0,
                error_code: 0,
            };
            publisher.publish(&channels.state, state.encode()?)?;
        }
        if !cfg.cameras {
            // A robot without cameras: odometry only.
        } else if cfg.publish_goal && t + 1e-9 >= next_goal {
            let bytes = encode_signed(&mut signer, &channels.goal, &mut goal_msg)?;
            publisher.publish(&channels.goal, bytes)?;
            next_goal += 1.0;
        }
        if cfg.cameras && t + 1e-9 >= next_rgb {
            let img = renderer.rgb(world, &pose);
            if let Some(mock) = go2.filter(|_| cfg.go2_camera) {
                mock.set_image(jpeg(&img)?);
            } else if let Some(r) = ros2.as_deref() {
                r.publish_rgb(&img, utime(start_utime, t))?;
            } else {
                let m = convert::rgb_message(&img, utime(start_utime, t), seq);
                publisher.publish(&channels.rgb, m.encode()?)?;
            }
            next_rgb += rgb_dt;
        }
        if !cfg.cameras {
            // No depth stream to stop.
        } else if cfg.depth_stop_after_s.is_none_or(|s| t < s) {
            let frame = if cfg.blind_after_s.is_some_and(|b| t >= b) {
                // A covered lens: the camera's frame, every pixel without a return.
                if out.fault_from_s.is_none() {
                    out.fault_from_s = Some(start.elapsed().as_secs_f64());
                }
                let intr = cfg.eval.render.depth;
                let pixels = intr.width as usize * intr.height as usize;
                DepthFrame::new(vec![0; pixels], intr, cfg.eval.render.mount, t)?
            } else {
                renderer.depth(world, &pose, t)?
            };
            let mut m = convert::depth_message(&frame, utime(start_utime, t), seq);
            if cfg.wrong_mount_after_s.is_some_and(|w| t >= w) {
                if out.fault_from_s.is_none() {
                    out.fault_from_s = Some(start.elapsed().as_secs_f64());
                }
                m.mount_height_m = 50.0;
            }
            let bytes = m.encode()?;
            let inject = cfg.malformed_at_s.is_some_and(|at| t >= at) && out.malformed_sent == 0;
            if let Some(r) = ros2.as_deref() {
                if inject {
                    out.malformed_sent +=
                        r.publish_malformed(frame.intrinsics(), utime(start_utime, t))? as u64;
                }
                r.publish_depth(&frame, utime(start_utime, t))?;
            } else {
                if inject {
                    for (channel, packet) in
                        malformed_packets(channels, &bytes, cfg.oversized_bytes)
                    {
                        publisher.publish(&channel, packet)?;
                        out.malformed_sent += 1;
                    }
                }
                publisher.publish(&channels.depth, bytes)?;
            }
            out.depth_frames += 1;
        } else if out.depth_stopped_at_s.is_none() {
            out.depth_stopped_at_s = Some(last_depth_s);
        }
        if cfg.depth_stop_after_s.is_none_or(|s| t < s) {
            last_depth_s = start.elapsed().as_secs_f64();
        }
        // Real time: the robot advances by the wall-clock time of each tick.
        tick += 1;
        let due = start + Duration::from_secs_f64(tick as f64 * frame_dt);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let now_s = start.elapsed().as_secs_f64();
        let dt = (now_s - episode.time_s()).max(0.0);
        if let Some(mock) = go2 {
            episode.command(mock.velocity());
        }
        if let Some(c) = ros2.as_deref_mut().and_then(SimRos2::latest_command) {
            episode.command(c);
        }
        if episode.step(dt) == Some(End::Collision) {
            break;
        }
    }
    // Commands and telemetry that arrived during the last tick.
    std::thread::sleep(Duration::from_millis(50));
    for r in commands.try_iter() {
        if let Received::Command(c, _) = r {
            out.last_command = Some((c.stop, c.stop_reasons));
        }
    }
    out.success = episode.success();
    out.stopped_short = episode.stopped_short();
    out.passed = episode.passed();
    out.declared_s = episode.declared_s();
    out.reached_s = episode.reached_s();
    out.collided = episode.collided();
    out.timed_out = episode.timed_out();
    out.time_s = episode.time_s();
    out.min_clearance_m = episode.min_clearance_m();
    out.path_length_m = episode.path_length_m();
    out.final_goal_distance_m = episode.goal_distance_m();
    out.goal_tolerance_m = eval.goal_tolerance_m;
    out.final_goal_offset_m = episode.goal_offset_m();
    Ok(out)
}
