//! E-stop -> stop command while 4096 x 4096 JPEGs arrive at 10 Hz on the RGB channel, and the
//! bridge's resident memory before, during and after the flood.
//!
//! The bench is the camera, the robot and the operator: it starts `semgeonav-bridge run` as
//! its own process and publishes odometry and depth at 30 Hz, the simulator's RGB frames at
//! 10 Hz and a signed goal at 1 Hz, so the robot drives. Over and over it waits until the
//! commands move the robot, sends an (unsigned) ESTOP, times the first stop command naming the
//! e-stop that arrives after it, and re-arms with a signed START. In the flood phase it also
//! publishes a 4096 x 4096 JPEG on the RGB channel 10 times a second.
//!
//! Two configurations: the defaults (`lcm.limits.image_side = 1280`, `rgb_bytes` 4 MiB: the
//! flood is refused from its size fields on the bus thread), and `image_side = 4096` with
//! `rgb_bytes` 16 MiB (the flood is accepted and every frame the semantic loop uses is decoded
//! there, off the bus thread).
//!
//! ```text
//! bash scripts/bench.sh                          # builds, then runs this in a private netns
//! cargo bench -p semgeonav-hil --bench estop_flood    (needs multicast on lo)
//! ```
//! Without `--bench` (as `cargo test --all-targets` runs it) each phase lasts 2 s.

#![allow(missing_docs)]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use semgeonav_bridge::config::Channels;
use semgeonav_bridge::convert;
use semgeonav_bridge::msgs::{self, LcmMessage};
use semgeonav_bridge::process::clock::utime_now;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::transport::lcm::{LcmBus, Publisher, Subscription, URL_ENV};
use semgeonav_core::geometry::{DepthFrame, Pose2};
use semgeonav_hil::sim::render::Renderer;
use semgeonav_hil::sim::scenario::Scenario;

const URL: &str = "udpm://239.255.76.67:7703?ttl=0&recv_buf_size=4194304";
/// The flood's frame side, pixels.
const SIDE: u16 = 4096;

#[allow(unsafe_code)]
fn main() -> Result<()> {
    // SAFETY: first statement of main, before any thread exists.
    unsafe { std::env::set_var(URL_ENV, URL) };
    let full = std::env::args().any(|a| a == "--bench");
    let phase = Duration::from_secs(if full { 20 } else { 2 });
    let flood = flood_jpeg()?;
    println!(
        "flood frame: {SIDE} x {SIDE} JPEG, {:.2} MB, at 10 Hz",
        flood.len() as f64 / 1e6
    );
    for (label, limits) in [
        (
            "defaults (image_side 1280: refused from the size fields)",
            "",
        ),
        (
            "image_side 4096, rgb_bytes 16 MiB (decoded by the semantic loop)",
            "[lcm.limits]\nimage_side = 4096\nrgb_bytes = 16777216\n",
        ),
    ] {
        println!("{label}");
        run(limits, &flood, phase)?;
    }
    Ok(())
}

/// A 4096 x 4096 JPEG with detail (gradients and a hash pattern), so it neither compresses to
/// nothing nor decodes trivially.
fn flood_jpeg() -> Result<Vec<u8>> {
    let n = usize::from(SIDE);
    let mut rgb = vec![0u8; n * n * 3];
    for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
        let (x, y) = (i % n, i / n);
        let h = (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)) >> 7;
        px[0] = (x / 16) as u8;
        px[1] = (y / 16) as u8;
        px[2] = (h & 0x3f) as u8;
    }
    let mut out = Vec::new();
    jpeg_encoder::Encoder::new(&mut out, 90).encode(
        &rgb,
        SIDE,
        SIDE,
        jpeg_encoder::ColorType::Rgb,
    )?;
    Ok(out)
}

/// What the command subscription saw: (arrival, stop, reasons) of every command.
type Seen = Arc<Mutex<Vec<(Instant, bool, i32)>>>;

struct Scene {
    depth: Vec<DepthFrame>,
    rgb: Vec<u8>,
    goal: msgs::GoalSelection,
    pose: Pose2,
}

fn scene() -> Result<Scene> {
    let world = Scenario::Free.world(1000)?;
    let mut renderer = Renderer::new(Default::default(), 7)?;
    let pose = world.start;
    let depth = (0..30)
        .map(|i| renderer.depth(&world, &pose, i as f64 / 30.0))
        .collect::<Result<_>>()?;
    let rgb = convert::rgb_message(&renderer.rgb(&world, &pose), 0, 0).encode()?;
    let goal = msgs::GoalSelection {
        goal_id: 1,
        name: "bench goal".into(),
        image: convert::rgb_message(&renderer.rgb(&world, &world.goal), 0, 0),
        source: "estop bench".into(),
        ..Default::default()
    };
    Ok(Scene {
        depth,
        rgb,
        goal,
        pose,
    })
}

fn run(limits: &str, flood: &[u8], phase: Duration) -> Result<()> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = manifest.join("../models/sim-nomad");
    if !model.join("model.toml").is_file() {
        bail!("the bench needs the shipped model at {}", model.display());
    }
    let dir = std::env::temp_dir().join(format!("semgeonav-estop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)?;
    let key_file = dir.join("operator.key");
    let key = OperatorKey::generate()?;
    key.write_new(&key_file)?;
    let mut signer = Signer::new(key);
    let config = dir.join("bridge.toml");
    std::fs::write(
        &config,
        format!(
            "[lcm]\nurl = \"{URL}\"\n{limits}[runtime]\nrequire_start = false\n\
             [operator]\nkey_file = {key_file:?}\n[semantic]\nmodel_dir = {model:?}\n"
        ),
    )?;
    let channels = Channels::default();
    let seen: Seen = Arc::default();
    let subs = {
        let seen = Arc::clone(&seen);
        vec![Subscription::new(
            channels.command.clone(),
            move |b: &[u8], at| {
                if let Ok(c) = msgs::VelocityCommand::decode(b) {
                    lock(&seen).push((at, c.stop, c.stop_reasons));
                }
            },
        )]
    };
    let bus = LcmBus::start(Some(URL), subs)?;
    let publisher = bus.publisher();
    let bridge = Command::new(
        semgeonav_hil::bins::sibling_binary("semgeonav-bridge", "SEMGEONAV_BRIDGE")
            .map_err(anyhow::Error::msg)?,
    )
    .args(["run", "--config"])
    .arg(&config)
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .context("starting the bridge")?;
    let mut bridge = Killed(bridge);
    let scene = scene()?;
    let mut feed = Feed {
        publisher: &publisher,
        channels: &channels,
        scene,
        signer: &mut signer,
        tick: 0,
        start: Instant::now(),
        flood: None,
        cycle: Cycle::Moving {
            since: Instant::now(),
        },
    };
    let pid = bridge.0.id();
    // Warm-up: the robot starts and its memory settles.
    feed.run_for(phase.max(Duration::from_secs(4)), None)?;
    let quiet = feed.run_for(phase, Some(&seen))?;
    let rss_before = rss_kib(pid);
    feed.flood = Some(flood);
    let (flooded, rss_peak) = {
        let mut peak = 0;
        let mut lat = Vec::new();
        let end = Instant::now() + phase;
        while Instant::now() < end {
            lat.extend(feed.run_for(Duration::from_secs(1), Some(&seen))?);
            peak = peak.max(rss_kib(pid).unwrap_or(0));
        }
        (lat, peak)
    };
    feed.flood = None;
    let after = feed.run_for(phase, Some(&seen))?;
    let rss_after = rss_kib(pid);
    let _ = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
    let _ = bridge.0.wait();
    bus.shutdown();
    let _ = std::fs::remove_dir_all(&dir);
    for (name, lat) in [
        ("quiet", &quiet),
        ("during the flood", &flooded),
        ("after", &after),
    ] {
        print_latency(name, lat);
    }
    if let (Some(b), Some(a)) = (rss_before, rss_after) {
        println!(
            "  bridge resident memory: {:.1} MiB before, {:.1} MiB peak, {:.1} MiB {} s after \
             ({:+.1} % of before)",
            b as f64 / 1024.0,
            rss_peak as f64 / 1024.0,
            a as f64 / 1024.0,
            phase.as_secs(),
            (a as f64 / b as f64 - 1.0) * 100.0
        );
    }
    if flooded.is_empty() {
        bail!("no e-stop was timed during the flood");
    }
    Ok(())
}

fn print_latency(name: &str, lat: &[f64]) {
    if lat.is_empty() {
        println!("  e-stop -> stop command, {name}: no e-stop timed");
        return;
    }
    let mut v = lat.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    println!(
        "  e-stop -> stop command, {name}: {} e-stops, p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        v.len(),
        q(0.5),
        q(0.99),
        v[v.len() - 1]
    );
}

/// The bench's publishers at 30 Hz, and the e-stop cycle.
struct Feed<'a> {
    publisher: &'a Publisher,
    channels: &'a Channels,
    scene: Scene,
    signer: &'a mut Signer,
    tick: u64,
    start: Instant,
    flood: Option<&'a [u8]>,
    cycle: Cycle,
}

/// Where the e-stop cycle is.
enum Cycle {
    /// Waiting for a moving command after `since`.
    Moving { since: Instant },
    /// An e-stop went out at `sent`.
    Stopping { sent: Instant },
    /// Timed; the START goes out at `at`.
    Rearm { at: Instant },
}

impl Feed<'_> {
    /// Publishes for `d`; with `seen`, runs e-stop cycles and returns their latencies (ms).
    fn run_for(&mut self, d: Duration, seen: Option<&Seen>) -> Result<Vec<f64>> {
        let end = Instant::now() + d;
        let mut out = Vec::new();
        while Instant::now() < end {
            self.tick()?;
            let Some(seen) = seen else { continue };
            let now = Instant::now();
            let cycle = std::mem::replace(&mut self.cycle, Cycle::Moving { since: now });
            self.cycle = match cycle {
                Cycle::Moving { since } => {
                    let moving = lock(seen)
                        .iter()
                        .rev()
                        .take_while(|(at, ..)| *at > since)
                        .filter(|(_, stop, reasons)| !*stop && *reasons == 0)
                        .count();
                    if moving >= 10 {
                        let estop = msgs::OperatorCommand {
                            utime: utime_now(),
                            command: msgs::OperatorCommand::ESTOP,
                            source: "estop bench".into(),
                            ..Default::default()
                        };
                        let sent = Instant::now();
                        self.publisher
                            .publish(&self.channels.operator, estop.encode()?)?;
                        Cycle::Stopping { sent }
                    } else {
                        Cycle::Moving { since }
                    }
                }
                Cycle::Stopping { sent } => {
                    let stopped = lock(seen).iter().find_map(|(at, stop, reasons)| {
                        (*at > sent && *stop && reasons & msgs::Telemetry::STOP_ESTOP != 0)
                            .then_some(*at)
                    });
                    match stopped {
                        Some(at) => {
                            out.push((at - sent).as_secs_f64() * 1e3);
                            Cycle::Rearm {
                                at: now + Duration::from_millis(100),
                            }
                        }
                        None => Cycle::Stopping { sent },
                    }
                }
                Cycle::Rearm { at } if now >= at => {
                    let mut start = msgs::OperatorCommand {
                        command: msgs::OperatorCommand::START,
                        source: "estop bench".into(),
                        ..Default::default()
                    };
                    let bytes =
                        self.signer
                            .sign(&self.channels.operator, &mut start, utime_now())?;
                    self.publisher.publish(&self.channels.operator, bytes)?;
                    Cycle::Moving { since: now }
                }
                c => c,
            };
        }
        Ok(out)
    }

    /// One 30 Hz tick: odometry and depth; RGB (and the flood) at 10 Hz; the goal at 1 Hz.
    fn tick(&mut self) -> Result<()> {
        let ch = self.channels;
        let s = &self.scene;
        let state = msgs::RobotState {
            utime: utime_now(),
            x: s.pose.x,
            y: s.pose.y,
            yaw: s.pose.yaw,
            ..Default::default()
        };
        self.publisher.publish(&ch.state, state.encode()?)?;
        if self.tick.is_multiple_of(3) {
            self.publisher.publish(&ch.rgb, s.rgb.clone())?;
        }
        if self.tick % 3 == 1
            && let Some(jpeg) = self.flood
        {
            let m = msgs::RgbImage {
                utime: utime_now(),
                seq: self.tick as i64,
                width: i32::from(SIDE),
                height: i32::from(SIDE),
                encoding: msgs::RgbImage::ENCODING_JPEG,
                data: jpeg.to_vec(),
            };
            self.publisher.publish(&ch.rgb, m.encode()?)?;
        }
        if self.tick.is_multiple_of(30) {
            let mut goal = self.scene.goal.clone();
            let bytes = self.signer.sign(&ch.goal, &mut goal, utime_now())?;
            self.publisher.publish(&ch.goal, bytes)?;
        }
        let frame = &self.scene.depth[self.tick as usize % self.scene.depth.len()];
        let bytes = convert::depth_message(frame, utime_now(), self.tick as i64).encode()?;
        self.publisher.publish(&ch.depth, bytes)?;
        self.tick += 1;
        let due = self.start + Duration::from_secs_f64(self.tick as f64 / 30.0);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        Ok(())
    }
}

/// The bridge process, killed if the bench fails before it stops it.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}
