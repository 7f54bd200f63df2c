//! Depth frame received -> velocity command published, over LCM on loopback, with the
//! semantic loop busy on the shipped model; then the same with the sensors over ROS 2
//! (depth with its camera info, colour and odometry as ROS 2 topics, `[inputs]` = `ros2`).
//! Both run the bridge as `bridge/config/robot.toml` does, with the frame path at real-time
//! priority 40 (`runtime.realtime_priority`); a last run repeats ROS 2 at normal priority.
//!
//! The field log's cost: each source at priority 40 runs twice back to back, first with the
//! field log off, then with `[log] enabled = true` writing every input, output and loop step
//! to a file in the bench's temp folder, otherwise the same. After each pair a line compares
//! the inside-bridge p99 (median over the 256-frame windows, and the worst window) and p50,
//! log on vs off, against the target (the p99 changes by less than 0.5 ms), with the log's size,
//! its disk write rate and the records written and dropped (the bridge's exit line, read from
//! its stderr); the log file is removed after its run. The ROS 2 pair (whose depth path also
//! encodes every frame as an LCM message for the log) runs only with `--bench`.
//!
//! The live Foxglove view's cost: after the LCM pair, LCM at priority 40 runs once more with
//! `[foxglove] enabled = true` (the log off) and a Foxglove WebSocket client in this process
//! (`foxglove.sdk.v1`, subscribed to every channel the bridge advertises, reading as fast as
//! they come), and is compared with the log-off run the same way.
//!
//! The bench is the camera and the robot: it starts `semgeonav-bridge run` as its own process,
//! publishes odometry and depth frames at 30 Hz, RGB at 10 Hz and the goal image at 1 Hz
//! (pre-rendered simulator frames of a multi-obstacle scene, so the planner has
//! obstacles to refine around), and matches every velocity command to the depth frame it was
//! planned on by its `depth_utime`. The latency is depth frame published -> command received,
//! both in this process, so it includes two trips through liblcm and the kernel.
//!
//! ```text
//! bash scripts/bench.sh                      # builds, then runs this in a private netns
//! cargo bench -p semgeonav-hil --bench latency   (needs multicast on lo)
//! ```
//! Without `--bench` (as `cargo test --all-targets` runs it) it measures for 2 s per run only
//! (no 256-frame window: the pair is compared on the bridge's last telemetry figures);
//! `SEMGEONAV_BENCH_SECONDS` sets the measurement time (a soak for the memory figures). It also
//! times the bridge's per-frame work in-process (packet decode, planner) to split the total.

#![allow(missing_docs)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use semgeonav_bridge::convert;
use semgeonav_bridge::msgs::{self, LcmMessage};
use semgeonav_bridge::process::clock::utime_now;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::transport::lcm::{LcmBus, Subscription, URL_ENV};
use semgeonav_core::geometry::Pose2;
use semgeonav_hil::sim::render::Renderer;
use semgeonav_hil::sim::scenario::Scenario;

const URL: &str = "udpm://239.255.76.67:7701?ttl=0&recv_buf_size=4194304";

#[allow(unsafe_code)]
fn main() -> Result<()> {
    // SAFETY: first statement of main, before any thread exists.
    unsafe { std::env::set_var(URL_ENV, URL) };
    let full = std::env::args().any(|a| a == "--bench");
    let (warmup, mut measure) = if full { (4, 30) } else { (3, 2) };
    // A longer soak: SEMGEONAV_BENCH_SECONDS=600 cargo bench ... (memory stays flat).
    if let Some(s) = std::env::var("SEMGEONAV_BENCH_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        measure = s;
    }
    let (warmup, measure) = (Duration::from_secs(warmup), Duration::from_secs(measure));
    // As robot.toml runs it: the frame path at real-time priority 40 (SCHED_FIFO, which
    // needs root or an RLIMIT_RTPRIO of 40; without, the bridge runs at normal priority and
    // the bench says so). Each source with the field log off, then at once on, otherwise the
    // same, and the pair compared. Then ROS 2 once more at normal priority, for comparison.
    let off = run(warmup, measure, false, ROBOT_PRIORITY, false, false)?;
    let on = run(warmup, measure, false, ROBOT_PRIORITY, true, false)?;
    compare("field log", &off, &on);
    let live = run(warmup, measure, false, ROBOT_PRIORITY, false, true)?;
    compare("live Foxglove view with a client", &off, &live);
    let off = run(warmup, measure, true, ROBOT_PRIORITY, false, false)?;
    if full {
        let on = run(warmup, measure, true, ROBOT_PRIORITY, true, false)?;
        compare("field log", &off, &on);
    }
    run(warmup, measure, true, 0, false, false)?;
    Ok(())
}

/// What one run measured, for comparing log on with log off.
struct Pass {
    /// Sensors over which transport, at which priority.
    label: String,
    /// The bridge's (p50, p99) per 256-frame window after warm-up, ms; in a run too short for
    /// one window, its last telemetry message's.
    inside: Vec<(f64, f64)>,
    /// Depth published -> command received in the bench: (p50, p99), ms.
    end_to_end: (f64, f64),
    /// The field log, when the run kept one.
    log: Option<LogStats>,
    /// Messages the live view's client received per topic, when the view ran.
    live: Option<std::collections::BTreeMap<String, u64>>,
}

/// The field log of a run, measured on disk before it is removed.
struct LogStats {
    /// The first file.
    path: PathBuf,
    /// Files on disk (the first and any rotated ones).
    files: u32,
    /// Their total size.
    bytes: u64,
    /// How long the bench fed the bridge (what the log records), seconds.
    secs: f64,
    /// The bridge's own count at exit (`written=`, `dropped=`, `bytes=` of its `field log:`
    /// line on stderr), when it printed one.
    reported: Option<(u64, u64, u64)>,
}

impl std::fmt::Display for LogStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.1} MB in {} file(s) ({}), {:.1} MB/s to disk over the {:.0} s fed; ",
            self.bytes as f64 / 1e6,
            self.files,
            self.path.display(),
            self.bytes as f64 / 1e6 / self.secs,
            self.secs
        )?;
        match self.reported {
            Some((written, dropped, bytes)) => write!(
                f,
                "the bridge wrote {written} records ({:.1} MB), dropped {dropped}",
                bytes as f64 / 1e6
            ),
            None => write!(
                f,
                "the bridge printed no field log line (RUST_LOG below info?)"
            ),
        }
    }
}

/// The bridge's field log line at exit (`INFO ... field log: PATH files=.. written=..
/// dropped=.. bytes=..`): (written, dropped, bytes).
fn reported_log(stderr: &str) -> Option<(u64, u64, u64)> {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.contains("field log:") && l.contains("written="))?;
    let field = |key: &str| {
        line.split_whitespace()
            .find_map(|t| t.strip_prefix(key))
            .and_then(|v| v.parse().ok())
    };
    Some((field("written=")?, field("dropped=")?, field("bytes=")?))
}

/// One line on the cost of `what` (the field log, the live view): the inside-bridge p99
/// (median over windows, worst window) and p50 of the run with it `on` against the same run
/// with it `off`.
fn compare(what: &str, off: &Pass, on: &Pass) {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => v[n / 2],
            n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
        }
    };
    let p99 = |p: &Pass| median(p.inside.iter().map(|w| w.1).collect());
    let p50 = |p: &Pass| median(p.inside.iter().map(|w| w.0).collect());
    let worst = |p: &Pass| p.inside.iter().map(|w| w.1).fold(f64::NAN, f64::max);
    let d99 = p99(on) - p99(off);
    println!(
        "{what} on vs off ({}), inside the bridge: p99 {:.3} vs {:.3} ms ({d99:+.3} ms, \
         median of {} / {} windows), worst window {:.3} vs {:.3} ms ({:+.3} ms); \
         p50 {:.3} vs {:.3} ms ({:+.3} ms)",
        on.label,
        p99(on),
        p99(off),
        on.inside.len(),
        off.inside.len(),
        worst(on),
        worst(off),
        worst(on) - worst(off),
        p50(on),
        p50(off),
        p50(on) - p50(off)
    );
    println!(
        "  end to end: p99 {:.3} vs {:.3} ms ({:+.3} ms), p50 {:.3} vs {:.3} ms ({:+.3} ms)",
        on.end_to_end.1,
        off.end_to_end.1,
        on.end_to_end.1 - off.end_to_end.1,
        on.end_to_end.0,
        off.end_to_end.0,
        on.end_to_end.0 - off.end_to_end.0
    );
    println!(
        "  target ({what} changes the depth-to-command p99 by less than 0.5 ms): {}",
        if d99.abs() < 0.5 { "met" } else { "NOT met" }
    );
    if let Some(log) = &on.log {
        println!("  field log: {log}");
    }
    if let Some(live) = &on.live {
        let total: u64 = live.values().sum();
        println!("  live view: the client received {total} messages: {live:?}");
    }
}

/// The live view's port in the bench (its own network namespace).
const LIVE_PORT: u16 = 18765;

/// A Foxglove WebSocket client on its own thread: connects (retrying while the bridge
/// starts), subscribes to every channel advertised and counts what comes per topic until
/// `stop`.
fn live_client(
    stop: Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<Result<std::collections::BTreeMap<String, u64>>> {
    use std::sync::atomic::Ordering;
    use tungstenite::Message;
    use tungstenite::client::IntoClientRequest;
    std::thread::spawn(move || {
        let mut request = format!("ws://127.0.0.1:{LIVE_PORT}").into_client_request()?;
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            tungstenite::http::HeaderValue::from_static("foxglove.sdk.v1"),
        );
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut ws = loop {
            match tungstenite::connect(request.clone()) {
                Ok((ws, _)) => break ws,
                Err(e) if Instant::now() > deadline => bail!("no live view on {LIVE_PORT}: {e}"),
                Err(_) => std::thread::sleep(Duration::from_millis(100)),
            }
        };
        if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
            s.set_read_timeout(Some(Duration::from_millis(200)))?;
        }
        let mut topics: HashMap<u32, String> = HashMap::new();
        let mut counts = std::collections::BTreeMap::new();
        let mut next = 1u32;
        while !stop.load(Ordering::Relaxed) {
            match ws.read() {
                Ok(Message::Text(text)) => {
                    let m: serde_json::Value = serde_json::from_str(text.as_str())?;
                    if m["op"] != "advertise" {
                        continue;
                    }
                    let mut subs = Vec::new();
                    for c in m["channels"].as_array().into_iter().flatten() {
                        topics.insert(next, c["topic"].as_str().unwrap_or("?").to_owned());
                        subs.push(serde_json::json!({"id": next, "channelId": c["id"]}));
                        next += 1;
                    }
                    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(Message::text(subscribe.to_string()))?;
                }
                Ok(Message::Binary(b)) if b.len() >= 13 && b[0] == 1 => {
                    let sid = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                    let topic = topics.get(&sid).cloned().unwrap_or_default();
                    *counts.entry(topic).or_insert(0u64) += 1;
                }
                // The bridge stopping closes the connection: the count is complete.
                Ok(Message::Close(_))
                | Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                    break;
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(e) => bail!("live view client: {e}"),
            }
        }
        Ok(counts)
    })
}

/// `runtime.realtime_priority` in bridge/config/robot.toml.
const ROBOT_PRIORITY: u8 = 40;

/// One run; with `ros2`, the sensors go out as ROS 2 topics (the goal stays on LCM and the
/// commands are read from LCM, matched by their `depth_utime` as before); `priority` is the
/// bridge's `runtime.realtime_priority`; with `log`, the bridge keeps its field log (`[log]`)
/// in this bench's temp folder, measured and removed after the run; with `live`, the live
/// Foxglove view runs with a client here ([`live_client`]).
fn run(
    warmup: Duration,
    measure: Duration,
    ros2: bool,
    priority: u8,
    log: bool,
    live: bool,
) -> Result<Pass> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = manifest.join("../models/sim-nomad");
    if !model.join("model.toml").is_file() {
        bail!("the bench needs the shipped model at {}", model.display());
    }
    let dir = std::env::temp_dir().join(format!("semgeonav-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let config = dir.join("bridge.toml");
    let key_file = dir.join("operator.key");
    let key = OperatorKey::generate()?;
    key.write_new(&key_file)?;
    let mut signer = Signer::new(key);
    let ros2_text = if ros2 {
        "[inputs]\ndepth = \"ros2\"\nrgb = \"ros2\"\nstate = \"ros2\"\n\
         [ros2]\ndomain_id = 77\nnetworks = [\"lo\"]\n"
    } else {
        ""
    };
    let log_file = dir.join("field.lcmlog");
    let mut log_text = if log {
        format!("[log]\nenabled = true\nfile = {log_file:?}\n")
    } else {
        String::new()
    };
    if live {
        log_text.push_str(&format!("[foxglove]\nenabled = true\nport = {LIVE_PORT}\n"));
    }
    std::fs::write(
        &config,
        format!(
            "[lcm]\nurl = \"{URL}\"\n[runtime]\nrequire_start = false\nrealtime_priority = {priority}\n\
             [operator]\nkey_file = {key_file:?}\n[semantic]\nmodel_dir = {model:?}\n{ros2_text}{log_text}"
        ),
    )?;
    let feed = if ros2 {
        let cfg = semgeonav_bridge::config::Ros2Config {
            domain_id: 77,
            networks: vec!["lo".into()],
            ..Default::default()
        };
        Some(semgeonav_hil::sim::ros2::SimRos2::new(&cfg)?)
    } else {
        None
    };
    let channels = semgeonav_bridge::config::Channels::default();

    // Frames: the robot standing 1.5 m before the first obstacle of a multi-obstacle world.
    let world = Scenario::Multi.world(1000)?;
    let mut renderer = Renderer::new(Default::default(), 7)?;
    let pose = Pose2::new(world.start.x + 1.5, world.start.y, world.start.yaw);
    let depth_frames: Vec<_> = (0..30)
        .map(|i| renderer.depth(&world, &pose, i as f64 / 30.0))
        .collect::<Result<_>>()?;
    let rgb_image = renderer.rgb(&world, &pose);
    let rgb = convert::rgb_message(&rgb_image, 0, 0).encode()?;
    let mut goal = msgs::GoalSelection {
        utime: utime_now(),
        goal_id: 1,
        name: "bench goal".into(),
        image: convert::rgb_message(&renderer.rgb(&world, &world.goal), 0, 0),
        source: "latency bench".into(),
        ..Default::default()
    };

    let received: Arc<Mutex<HashMap<i64, Instant>>> = Arc::default();
    let semantic: Arc<Mutex<Vec<f64>>> = Arc::default();
    let running: Arc<Mutex<(u64, u64)>> = Arc::default();
    // Every telemetry message's (arrival, p50, p99 over the bridge's last 256 frames).
    let inside: Arc<Mutex<Vec<(Instant, f64, f64)>>> = Arc::default();
    let subs = {
        let received = Arc::clone(&received);
        let semantic = Arc::clone(&semantic);
        let running = Arc::clone(&running);
        let inside = Arc::clone(&inside);
        vec![
            Subscription::new(channels.command.clone(), move |b: &[u8], at| {
                if let Ok(c) = msgs::VelocityCommand::decode(b)
                    && c.depth_utime != 0
                {
                    let mut r = lock(&received);
                    r.entry(c.depth_utime).or_insert(at);
                }
            }),
            Subscription::new(channels.telemetry.clone(), move |b: &[u8], _| {
                if let Ok(t) = msgs::Telemetry::decode(b) {
                    let mut r = lock(&running);
                    r.1 += 1;
                    lock(&inside).push((Instant::now(), t.latency_p50_ms, t.latency_p99_ms));
                    if t.state == msgs::Telemetry::STATE_RUNNING {
                        r.0 += 1;
                    }
                    if t.semantic_cycle_ms > 0.0 {
                        lock(&semantic).push(t.semantic_cycle_ms);
                    }
                }
            }),
        ]
    };
    let bus = LcmBus::start(Some(URL), subs)?;
    let publisher = bus.publisher();
    // The bridge's log lines (its field log's count at exit among them).
    let stderr_file = dir.join("bridge.stderr");
    let mut bridge = Command::new(
        semgeonav_hil::bins::sibling_binary("semgeonav-bridge", "SEMGEONAV_BRIDGE")
            .map_err(anyhow::Error::msg)?,
    )
    .args(["run", "--config"])
    .arg(&config)
    .stdout(Stdio::null())
    .stderr(std::fs::File::create(&stderr_file)?)
    .spawn()
    .context("starting the bridge")?;

    let client_stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let client = live.then(|| live_client(Arc::clone(&client_stop)));
    let start = Instant::now();
    let probe = Probe::start(start + warmup, start + warmup + measure);
    let mut published: Vec<(i64, Instant)> = Vec::new();
    let mut rss_start = None;
    let mut realtime = Vec::new();
    let mut rss_series: Vec<(u64, u64)> = Vec::new();
    let (mut tick, mut seq) = (0u64, 0i64);
    while start.elapsed() < warmup + measure {
        let t = start.elapsed();
        seq += 1;
        let state = msgs::RobotState {
            utime: utime_now(),
            x: pose.x,
            y: pose.y,
            yaw: pose.yaw,
            ..Default::default()
        };
        match &feed {
            Some(f) => f.publish_odom(pose, 0.0, 0.0, state.utime)?,
            None => publisher.publish(&channels.state, state.encode()?)?,
        }
        if tick % 3 == 0 {
            match &feed {
                Some(f) => f.publish_rgb(&rgb_image, utime_now())?,
                None => publisher.publish(&channels.rgb, rgb.clone())?,
            }
        }
        if tick % 30 == 0 {
            let signed = signer.sign(&channels.goal, &mut goal, utime_now())?;
            publisher.publish(&channels.goal, signed)?;
        }
        let frame = &depth_frames[tick as usize % depth_frames.len()];
        let utime = utime_now();
        let sent = match &feed {
            Some(f) => {
                let sent = Instant::now();
                f.publish_depth(frame, utime)?;
                sent
            }
            None => {
                let bytes = convert::depth_message(frame, utime, seq).encode()?;
                let sent = Instant::now();
                publisher.publish(&channels.depth, bytes)?;
                sent
            }
        };
        if t >= warmup {
            published.push((utime, sent));
            if rss_start.is_none() {
                rss_start = rss_kib(bridge.id());
                realtime = realtime_threads(bridge.id());
            }
            if tick % 1800 == 0
                && let Some(r) = rss_kib(bridge.id())
            {
                rss_series.push((t.as_secs(), r));
            }
        }
        tick += 1;
        let due = start + Duration::from_secs_f64(tick as f64 / 30.0);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let fed = start.elapsed();
    std::thread::sleep(Duration::from_millis(200));
    let rss_end = rss_kib(bridge.id());
    let _ = Command::new("kill")
        .args(["-TERM", &bridge.id().to_string()])
        .status();
    let _ = bridge.wait();
    client_stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let live_counts = match client {
        Some(c) => Some(
            c.join()
                .map_err(|_| anyhow::anyhow!("the live view client panicked"))??,
        ),
        None => None,
    };
    bus.shutdown();
    let stderr = std::fs::read_to_string(&stderr_file).unwrap_or_default();
    let log_stats = if log {
        // The first file and any rotated ones, removed once measured (tens of MB a second).
        let (mut files, mut bytes) = (0u32, 0u64);
        while let Ok(m) = std::fs::metadata(semgeonav_bridge::fieldlog::file::rotated_path(
            &log_file, files,
        )) {
            let _ = std::fs::remove_file(semgeonav_bridge::fieldlog::file::rotated_path(
                &log_file, files,
            ));
            files += 1;
            bytes += m.len();
        }
        if files == 0 {
            let _ = std::fs::remove_dir_all(&dir);
            bail!(
                "the bridge wrote no field log at {}; its last lines:\n{}",
                log_file.display(),
                tail(&stderr)
            );
        }
        Some(LogStats {
            path: log_file.clone(),
            files,
            bytes,
            secs: fed.as_secs_f64(),
            reported: reported_log(&stderr),
        })
    } else {
        None
    };
    let _ = std::fs::remove_dir_all(&dir);

    let received = lock(&received).clone();
    let mut ms: Vec<f64> = published
        .iter()
        .filter_map(|(u, sent)| {
            received
                .get(u)
                .map(|at| at.saturating_duration_since(*sent).as_secs_f64() * 1e3)
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let pick = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    if ms.is_empty() {
        bail!(
            "no command matched a depth frame ({} frames); the bridge's last lines:\n{}",
            published.len(),
            tail(&stderr)
        );
    }
    let sem = lock(&semantic).clone();
    let sem_mean = sem.iter().sum::<f64>() / sem.len().max(1) as f64;
    let (run, tele) = *lock(&running);
    println!(
        "depth published -> command received, sensors over {} on loopback, field log {}{} \
         ({} of {} frames matched)",
        if ros2 { "ROS 2 (DDS)" } else { "LCM" },
        if log { "on" } else { "off" },
        if live {
            ", live view on with a client"
        } else {
            ""
        },
        ms.len(),
        published.len()
    );
    println!(
        "  runtime.realtime_priority = {priority}: {}",
        match (priority, realtime.is_empty()) {
            (0, _) => "every thread at normal priority".to_owned(),
            (_, true) => "not granted (no root, no RLIMIT_RTPRIO): normal priority".to_owned(),
            (_, false) => format!("SCHED_FIFO threads {}", realtime.join(", ")),
        }
    );
    println!(
        "  p50 {:.3} ms   p99 {:.3} ms   max {:.3} ms",
        pick(0.5),
        pick(0.99),
        ms[ms.len() - 1]
    );
    println!(
        "  semantic loop busy: {} cycles seen, {sem_mean:.1} ms mean cycle; running in {run} of {tele} telemetry messages",
        sem.len()
    );
    let inside = lock(&inside).clone();
    let mut windows = windows(&inside, start + warmup, start + warmup + measure);
    if windows.is_empty() {
        let (_, in50, in99) = inside
            .last()
            .copied()
            .unwrap_or((start, f64::NAN, f64::NAN));
        println!(
            "  inside the bridge (packet received -> command sent, last 256 frames): p50 {in50:.3} ms   p99 {in99:.3} ms"
        );
        if inside.last().is_some() {
            windows.push((in50, in99));
        }
    } else {
        let p99s: Vec<String> = windows.iter().map(|(_, p99)| format!("{p99:.3}")).collect();
        let p50s: Vec<String> = windows.iter().map(|(p50, _)| format!("{p50:.3}")).collect();
        let worst = windows.iter().map(|w| w.1).fold(0.0, f64::max);
        println!(
            "  inside the bridge (packet received -> command sent), {} windows of 256 frames \
             after warm-up: p99 {} ms (worst {worst:.3}); p50 {} ms",
            windows.len(),
            p99s.join(" / "),
            p50s.join(" / ")
        );
    }
    println!("  {}", probe.finish());
    if let (Some(a), Some(b)) = (rss_start, rss_end) {
        println!(
            "  bridge resident memory: {:.1} MiB after warm-up, {:.1} MiB at the end",
            a as f64 / 1024.0,
            b as f64 / 1024.0
        );
    }
    if rss_series.len() > 2 {
        let series: Vec<String> = rss_series
            .iter()
            .map(|(t, r)| format!("{t} s {:.1}", *r as f64 / 1024.0))
            .collect();
        println!("  resident memory over time (MiB): {}", series.join(", "));
    }
    if let Some(stats) = &log_stats {
        println!("  field log: {stats}");
    }
    if !ros2 && !log {
        stages(&depth_frames)?;
    }
    drop(feed);
    if ms.len() * 10 < published.len() * 9 {
        bail!("fewer than 90 % of the depth frames got a command");
    }
    Ok(Pass {
        label: format!(
            "{}, priority {priority}",
            if ros2 { "ROS 2" } else { "LCM" }
        ),
        inside: windows,
        end_to_end: (pick(0.5), pick(0.99)),
        log: log_stats,
        live: live_counts,
    })
}

/// The last lines of the bridge's stderr, for an error.
fn tail(stderr: &str) -> String {
    let lines: Vec<&str> = stderr.lines().collect();
    lines[lines.len().saturating_sub(8)..].join("\n")
}

/// The bridge's per-frame work without transport, in this process: decoding the packet into
/// a planner frame, and the planner (perception + refinement + selection) on fan-shaped
/// candidates.
fn stages(frames: &[semgeonav_core::geometry::DepthFrame]) -> Result<()> {
    use semgeonav_core::planner::Planner;
    use semgeonav_core::{Config, Vec2};
    let packets: Vec<Vec<u8>> = frames
        .iter()
        .enumerate()
        .map(|(i, f)| convert::depth_message(f, i as i64, i as i64).encode())
        .collect::<Result<_, _>>()?;
    let candidates: Vec<Vec<Vec2>> = (0..8)
        .map(|k| {
            let a = (k as f64 - 3.5) * 0.12;
            (1..=8)
                .map(|j| Vec2::new(a.cos(), a.sin()) * (0.2 * j as f64))
                .collect()
        })
        .collect();
    let mut planner = Planner::new(Config::default())?;
    let pose = Pose2::default();
    let (mut decode, mut plan) = (Vec::new(), Vec::new());
    for round in 0..10 {
        for p in &packets {
            let t0 = Instant::now();
            let frame = convert::depth_frame(&msgs::DepthImage::decode(p)?)?;
            let t1 = Instant::now();
            let (obstacles, risk) = planner.perceive(&frame, Some(&pose))?;
            planner.plan_on(
                &obstacles,
                risk,
                frame.stamp_s() + round as f64,
                &candidates,
                None,
            )?;
            let t2 = Instant::now();
            decode.push((t1 - t0).as_secs_f64() * 1e3);
            plan.push((t2 - t1).as_secs_f64() * 1e3);
        }
    }
    for v in [&mut decode, &mut plan] {
        v.sort_by(f64::total_cmp);
    }
    let q = |v: &[f64], q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    println!(
        "  per-frame work in-process: decode {:.3} / {:.3} ms, planner (full) {:.3} / {:.3} ms (p50 / p99)",
        q(&decode, 0.5),
        q(&decode, 0.99),
        q(&plan, 0.5),
        q(&plan, 0.99)
    );
    Ok(())
}

/// The machine's own scheduling noise during a run, cyclictest-style: a thread above the
/// bridge's frame path (SCHED_FIFO 41 where allowed) sleeps to 1 ms deadlines and records
/// how late it wakes. Nothing in this system preempts it but interrupts and whatever runs
/// the machine itself (a virtual machine's host), so a late wake-up here is a stall that no
/// priority in the bridge can avoid.
struct Probe {
    thread: std::thread::JoinHandle<(bool, Vec<u32>)>,
}

impl Probe {
    fn start(from: Instant, to: Instant) -> Self {
        let thread = std::thread::spawn(move || {
            let fifo =
                semgeonav_bridge::process::realtime::promote("latency probe", ROBOT_PRIORITY + 1);
            if let Some(wait) = from.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            let mut late_us = Vec::new();
            let mut due = from;
            while due < to {
                due += Duration::from_millis(1);
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                late_us.push(Instant::now().saturating_duration_since(due).as_micros() as u32);
            }
            (fifo, late_us)
        });
        Self { thread }
    }

    fn finish(self) -> String {
        let Ok((fifo, mut late)) = self.thread.join() else {
            return "scheduling probe: failed".into();
        };
        if late.is_empty() {
            return "scheduling probe: no measurement".into();
        }
        late.sort_unstable();
        let q = |f: f64| f64::from(late[((late.len() - 1) as f64 * f).round() as usize]) / 1e3;
        let over = |ms: u32| late.iter().filter(|&&u| u > ms * 1000).count();
        format!(
            "scheduling probe ({}, 1 ms deadlines, {} wake-ups): late p50 {:.3} ms, p99 {:.3} ms, \
             max {:.3} ms; {} over 2 ms, {} over 5 ms",
            if fifo {
                "SCHED_FIFO 41"
            } else {
                "normal priority"
            },
            late.len(),
            q(0.5),
            q(0.99),
            q(1.0),
            over(2),
            over(5)
        )
    }
}

/// The bridge's (p50, p99) over back-to-back windows of its last 256 frames (8.5 s at
/// 30 Hz) within `[from, to]`: the first telemetry message after each window's end.
fn windows(telemetry: &[(Instant, f64, f64)], from: Instant, to: Instant) -> Vec<(f64, f64)> {
    let span = Duration::from_secs_f64(256.0 / 30.0);
    let mut out = Vec::new();
    let mut end = from + span;
    while end <= to {
        if let Some(&(_, p50, p99)) = telemetry.iter().find(|(at, _, _)| *at >= end) {
            out.push((p50, p99));
        }
        end += span;
    }
    out
}

/// Names of process `pid`'s threads that run under SCHED_FIFO (policy 1, field 41 of
/// `/proc/PID/task/TID/stat`).
fn realtime_threads(pid: u32) -> Vec<String> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    let mut names: Vec<String> = tasks
        .flatten()
        .filter_map(|t| {
            let stat = std::fs::read_to_string(t.path().join("stat")).ok()?;
            // The name is in parentheses and may hold spaces: fields count after the last ')'.
            let (head, rest) = stat.rsplit_once(')')?;
            let name = head.split_once('(')?.1.to_owned();
            let policy: u32 = rest.split_whitespace().nth(38)?.parse().ok()?;
            (policy == 1).then_some(name)
        })
        .collect();
    names.sort();
    names
}

/// Resident set size of process `pid`, KiB.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}
