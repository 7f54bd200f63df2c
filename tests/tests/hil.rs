//! Hardware-in-the-loop tests over real LCM: the `semgeonav-bridge` binary and the simulated
//! camera + robot (`semgeonav-hil sim-robot`) run as separate processes and talk only
//! through liblcm's UDP multicast on loopback (the test command runs the suite in a private
//! network namespace with multicast routed on `lo`). Each test uses its own multicast port,
//! so tests run in parallel without hearing each other. Every wait has a timeout.
//!
//! The `go2_*` tests drive the robot through the mocked Go2 (`semgeonav-hil mock-go2`):
//! the bridge runs with `[robot] link = "go2"` on DDS over loopback (each test its own DDS
//! domain), the mock's sport service moves the simulated robot and reports SportModeState,
//! and the camera still comes over LCM. The request log the mock prints is checked against
//! the bridge's LCM commands.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use semgeonav_bridge::auth::OperatorKey;
use serde_json::Value;

mod common;

/// The simulated robot and the mocked Go2.
const HIL: &str = env!("CARGO_BIN_EXE_semgeonav-hil");

/// Stop-reason bits (telemetry_t.STOP_*).
const STOP_DEPTH_STALE: i64 = 1;
const STOP_SHUTDOWN: i64 = 128;
const STOP_DEPTH_BLIND: i64 = 2048;
const STOP_BATTERY_CRITICAL: i64 = 4096;
const STOP_MOTOR_OVERHEAT: i64 = 8192;

struct Rig {
    dir: PathBuf,
    config: PathBuf,
}

impl Rig {
    /// A scratch folder and a configuration on a multicast port of this test's own.
    fn new(name: &str, port_offset: u16, extra: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("semgeonav-hil-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let port = 17000 + (std::process::id() % 500) as u16 * 10 + port_offset;
        let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
        // The operator key the bridge checks START and goals against, and the simulated
        // robot signs with.
        let key = dir.join("operator.key");
        OperatorKey::generate().unwrap().write_new(&key).unwrap();
        let text = format!(
            "[lcm]\nurl = \"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304\"\n\
             [operator]\nkey_file = {key:?}\n\
             [runtime]\nrequire_start = false\n\
             [semantic]\nmodel_dir = {model:?}\n{extra}"
        );
        let config = dir.join("bridge.toml");
        std::fs::write(&config, text).unwrap();
        Self { dir, config }
    }

    fn bridge(&self) -> Child {
        let log = std::fs::File::create(self.dir.join("bridge.log")).unwrap();
        Command::new(common::bridge_binary())
            .args(["run", "--config"])
            .arg(&self.config)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap()
    }

    fn sim_robot(&self, args: &[&str]) -> Child {
        self.endpoint("sim-robot", args)
    }

    /// The mocked Go2 (DDS sport service + simulated camera over LCM); its log goes where
    /// the simulated robot's would.
    fn mock_go2(&self, args: &[&str]) -> Child {
        self.endpoint("mock-go2", args)
    }

    fn endpoint(&self, command: &str, args: &[&str]) -> Child {
        let log = std::fs::File::create(self.dir.join("sim-robot.log")).unwrap();
        Command::new(HIL)
            .args([command, "--config"])
            .arg(&self.config)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .unwrap()
    }

    fn logs(&self) -> String {
        let read = |n: &str| std::fs::read_to_string(self.dir.join(n)).unwrap_or_default();
        format!(
            "--- bridge.log\n{}\n--- sim-robot.log\n{}",
            tail(&read("bridge.log")),
            tail(&read("sim-robot.log"))
        )
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn tail(s: &str) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[lines.len().saturating_sub(40)..].join("\n")
}

fn wait(child: &mut Child, timeout: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

fn terminate(child: &mut Child) -> Option<ExitStatus> {
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill -TERM failed");
    wait(child, Duration::from_secs(10))
}

/// Waits for the simulated robot's outcome (its JSON line on stdout).
fn outcome(sim: &mut Child, timeout: Duration, rig: &Rig) -> Value {
    // Read while waiting: a report larger than the pipe's buffer would block the child.
    let mut stdout = sim.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut out = String::new();
        stdout.read_to_string(&mut out).map(|_| out)
    });
    let status = wait(sim, timeout);
    if status.is_none() {
        let _ = sim.kill();
        panic!(
            "the simulated robot did not finish in {timeout:?}\n{}",
            rig.logs()
        );
    }
    let out = reader.join().unwrap().unwrap();
    assert!(
        status.unwrap().success(),
        "sim-robot failed\n{}",
        rig.logs()
    );
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out:?}\n{}", rig.logs()))
}

struct Kill(Child);

impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A simulated run that reached the goal: the robot entered the tolerance, the bridge
/// declared the goal reached with its own model and the robot came to rest, without a
/// collision. Whether it rests inside the 0.5 m tolerance (`success`) or just outside it
/// (`stopped_short`) is the model's accuracy, which the evaluation measures.
fn assert_declared_at_the_goal(sim: &Value, logs: &str) {
    assert!(sim["reached_s"].is_number(), "{sim:#}\n{logs}");
    assert!(sim["declared_s"].is_number(), "{sim:#}\n{logs}");
    assert!(
        sim["success"] == true || sim["stopped_short"] == true,
        "{sim:#}\n{logs}"
    );
    assert_eq!(sim["collided"], false, "{sim:#}");
}

/// Commands within the hard bounds (0.4 m/s, 0.8 rad/s), and the robot walked at speed.
fn assert_bounded_at_speed(sim: &Value) {
    let (v, w) = (
        sim["max_abs_v"].as_f64().unwrap(),
        sim["max_abs_w"].as_f64().unwrap(),
    );
    assert!(v <= 0.4 + 1e-9 && w <= 0.8 + 1e-9, "v {v} w {w}");
    assert!(v > 0.3, "the robot walked at speed: {v}");
}

/// The malformed count of stream `name` in the last telemetry the simulated robot saw.
fn malformed_count(sim: &Value, name: &str) -> i64 {
    let malformed: Vec<(String, i64)> =
        serde_json::from_value(sim["telemetry_malformed"].clone()).unwrap();
    malformed
        .iter()
        .find(|(n, _)| n == name)
        .map_or(0, |(_, c)| *c)
}

#[test]
fn bridge_drives_the_simulated_robot_to_the_goal_and_survives_malformed_packets() {
    let rig = Rig::new("goal", 0, "");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--inject-malformed-at",
        "3",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(90), &rig);
    let logs = rig.logs();
    // The bridge stopped at the goal (STOP_GOAL_REACHED); in this run the robot rests
    // 0.4-0.6 m from it.
    assert_declared_at_the_goal(&out, &logs);
    assert_eq!(
        out["last_command"],
        serde_json::json!([true, 1024]),
        "{out:#}"
    );
    eprintln!(
        "declared at {:.2} s (in the tolerance from {:.2} s), success {}, min clearance {:.3} m",
        out["declared_s"].as_f64().unwrap(),
        out["reached_s"].as_f64().unwrap(),
        out["success"],
        out["min_clearance_m"].as_f64().unwrap()
    );
    // Commands never exceed the hard bounds.
    assert_bounded_at_speed(&out);
    assert_eq!(out["bad_commands"], 0);
    // Malformed packets were counted per stream and dropped, and the bridge kept driving.
    assert_eq!(out["malformed_sent"], 5);
    let count = |name: &str| malformed_count(&out, name);
    let malformed = &out["telemetry_malformed"];
    assert_eq!(count("depth"), 3, "{malformed}\n{logs}");
    assert_eq!(count("state"), 1, "{malformed}");
    assert_eq!(count("operator"), 1, "{malformed}");
    assert_eq!(out["moving_after_malformed"], true);
    assert!(
        logs.contains("malformed"),
        "the bridge logged the drops\n{logs}"
    );
    // Still alive; SIGTERM ends it cleanly.
    assert!(
        bridge.0.try_wait().unwrap().is_none(),
        "bridge exited\n{logs}"
    );
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{}", rig.logs());
}

#[test]
fn a_covered_camera_stops_the_robot_within_one_deadline_naming_depth_blind() {
    let rig = Rig::new("blind", 13, "");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1002",
        "--time-limit",
        "9",
        "--blind-after",
        "6",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(30), &rig);
    let logs = rig.logs();
    assert!(
        out["max_abs_v"].as_f64().unwrap() > 0.3,
        "the robot was walking in open space before the camera was covered: {out:#}\n{logs}"
    );
    let covered = out["fault_from_s"].as_f64().expect("covered");
    let stop = out["stop_after_fault_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no stop after the camera was covered\n{out:#}\n{logs}"));
    let reasons = out["stop_after_fault_reasons"].as_i64().unwrap();
    assert!(reasons & STOP_DEPTH_BLIND != 0, "reasons {reasons}\n{logs}");
    let delay = stop - covered;
    eprintln!("first covered frame -> stop command: {:.1} ms", delay * 1e3);
    // Within one depth deadline (200 ms): the first covered frame is itself the stop.
    assert!(
        delay <= 0.2,
        "stop {delay:.3} s after the camera was covered\n{logs}"
    );
    // Covered to the end: the robot never moved again.
    let last = out["last_command"]
        .as_array()
        .expect("a last command")
        .clone();
    assert_eq!(last[0], true, "{last:?}");
    assert!(logs.contains("depth blind"), "{logs}");
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{logs}");
}

#[test]
fn a_frame_claiming_a_wrong_mount_is_refused_and_the_robot_stops() {
    let rig = Rig::new("mount", 17, "");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1002",
        "--time-limit",
        "9",
        "--wrong-mount-after",
        "6",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(30), &rig);
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    let logs = rig.logs();
    assert!(status.success(), "{status:?}\n{logs}");
    assert!(
        out["max_abs_v"].as_f64().unwrap() > 0.3,
        "the robot was walking before the calibration changed: {out:#}\n{logs}"
    );
    let from = out["fault_from_s"].as_f64().expect("wrong mount sent");
    let stop = out["stop_after_fault_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no stop after the wrong mount\n{out:#}\n{logs}"));
    let reasons = out["stop_after_fault_reasons"].as_i64().unwrap();
    // Refused frames are no depth: the depth deadline stops the robot.
    assert!(reasons & STOP_DEPTH_STALE != 0, "reasons {reasons}\n{logs}");
    let delay = stop - from;
    eprintln!(
        "first wrong-mount frame -> stop command: {:.1} ms",
        delay * 1e3
    );
    assert!(
        delay <= 0.3,
        "stop {delay:.3} s after the wrong mount\n{logs}"
    );
    let last = out["last_command"]
        .as_array()
        .expect("a last command")
        .clone();
    assert_eq!(last[0], true, "never planned on again: {last:?}");
    assert!(
        logs.contains("refused a message") && logs.contains("mount"),
        "refused and logged: {logs}"
    );
}

/// `[a, b, ...]` after `key=` in a log line.
fn logged_array(line: &str, key: &str) -> Vec<u64> {
    let rest = line
        .split(&format!(" {key}=["))
        .nth(1)
        .unwrap_or_else(|| panic!("no {key} in {line}"));
    let inner = rest.split(']').next().unwrap();
    inner
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect()
}

fn logged_number(line: &str, key: &str) -> u64 {
    let rest = line
        .split(&format!(" {key}="))
        .nth(1)
        .unwrap_or_else(|| panic!("no {key} in {line}"));
    rest.split_whitespace().next().unwrap().parse().unwrap()
}

/// A flood of operator packets from another process (STOPs, unsigned STARTs and garbage
/// payloads, as fast as Python's liblcm sends them): each is received, refused or malformed
/// by its handler, or dropped by the kernel on the bridge's socket; none vanishes uncounted.
/// (The kernel's count can also hold some of the bridge's own commands and telemetry, which
/// loop back to its socket, so the sum may exceed what was sent, by no more than those.)
#[test]
fn a_flood_lands_in_a_counter_every_packet() {
    use semgeonav_bridge::msgs::{LcmMessage, OperatorCommand};
    const OPERATOR: usize = 5;
    let rig = Rig::new("flood", 18, "");
    let url = std::fs::read_to_string(&rig.config)
        .unwrap()
        .lines()
        .find_map(|l| {
            l.strip_prefix("url = ")
                .map(|u| u.trim_matches('"').to_owned())
        })
        .unwrap();
    let mut bridge = Kill(rig.bridge());
    std::thread::sleep(Duration::from_secs(2));
    let hex = |b: Vec<u8>| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    let stop = hex(OperatorCommand {
        command: OperatorCommand::STOP,
        source: "flood".into(),
        ..Default::default()
    }
    .encode()
    .unwrap());
    let start = hex(OperatorCommand {
        utime: semgeonav_bridge::clock::utime_now(),
        command: OperatorCommand::START,
        source: "flood".into(),
        ..Default::default()
    }
    .encode()
    .unwrap());
    let per_kind = 10_000;
    let script = format!(
        r#"
import lcm
lc = lcm.LCM("{url}")
packets = [bytes.fromhex("{stop}"), bytes.fromhex("{start}"), b"garbage, not a message"]
for i in range({per_kind}):
    for p in packets:
        lc.publish("SEMGEONAV_OPERATOR", p)
"#
    );
    let out = Command::new(common::python_interpreter())
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sent = 3 * per_kind as u64;
    std::thread::sleep(Duration::from_secs(2));
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    let logs = rig.logs();
    assert!(status.success(), "{status:?}\n{logs}");
    let line = logs
        .lines()
        .find(|l| l.contains("bridge stopped"))
        .unwrap_or_else(|| panic!("no summary\n{logs}"));
    let (received, malformed, refused) = (
        logged_array(line, "received")[OPERATOR],
        logged_array(line, "malformed")[OPERATOR],
        logged_array(line, "refused")[OPERATOR],
    );
    let kernel = logged_number(line, "kernel_dropped");
    let commands = logged_number(line, "commands");
    eprintln!(
        "sent {sent}: received {received}, refused {refused}, malformed {malformed}, dropped by \
         the kernel {kernel}"
    );
    let handled = received + refused + malformed;
    assert!(handled <= sent, "{line}");
    assert!(
        handled + kernel >= sent,
        "{} packets counted nowhere: {line}",
        sent - handled - kernel
    );
    assert!(handled + kernel <= sent + commands + 1000, "{line}");
    assert!(received > 0 && refused > 0 && malformed > 0, "{line}");
}

#[test]
fn stop_follows_a_stalled_depth_stream_and_sigterm_sends_an_explicit_stop() {
    let rig = Rig::new("depth", 1, "");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1001",
        "--time-limit",
        "14",
        "--depth-stop-after",
        "10",
    ]);
    // Well after the depth stop, while the simulated robot still listens: terminate the bridge.
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(12) {
        if sim.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{}", rig.logs());
    let out = outcome(&mut sim, Duration::from_secs(30), &rig);
    let logs = rig.logs();
    assert!(
        out["max_abs_v"].as_f64().unwrap() > 0.3,
        "the robot was walking before the depth stream stopped: {out:#}\n{logs}"
    );
    let stopped = out["depth_stopped_at_s"].as_f64().expect("depth stopped");
    let stop = out["stop_after_depth_s"].as_f64().unwrap_or_else(|| {
        panic!("no stop command after the depth stream stopped\n{out:#}\n{logs}")
    });
    let reasons = out["stop_after_depth_reasons"].as_i64().unwrap();
    assert!(reasons & STOP_DEPTH_STALE != 0, "reasons {reasons}");
    // The depth deadline is 200 ms; the stop command must follow within 100 ms of it.
    let delay = stop - stopped;
    eprintln!("last depth frame -> stop command: {:.1} ms", delay * 1e3);
    assert!(
        delay > 0.15 && delay <= 0.2 + 0.1,
        "stop {delay:.3} s after the last depth frame\n{logs}"
    );
    // The last command the robot heard is the bridge's explicit stop on exit.
    let last = out["last_command"]
        .as_array()
        .expect("a last command")
        .clone();
    assert_eq!(last[0], true, "{last:?}");
    assert!(last[1].as_i64().unwrap() & STOP_SHUTDOWN != 0, "{last:?}");
    assert!(logs.contains("depth stale"), "{logs}");
}

#[test]
fn a_bad_configuration_exits_non_zero_naming_the_key() {
    let rig = Rig::new("config", 2, "[safety]\ndepth_timeout_s = -1\n");
    for cmd in ["run", "check-config"] {
        let mut c = Command::new(common::bridge_binary());
        c.arg(cmd);
        if cmd == "run" {
            c.arg("--config");
        }
        let out = c.arg(&rig.config).output().unwrap();
        assert!(!out.status.success(), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("safety.depth_timeout_s"), "{cmd}: {err}");
        // One prefix in every command: the file, then the key.
        let line = err
            .lines()
            .find(|l| l.contains("safety.depth_timeout_s"))
            .unwrap();
        let prefix = format!("error: {}: ", rig.config.display());
        let (at, key) = (line.find(&prefix), line.find("safety.depth_timeout_s"));
        assert!(
            at.is_some_and(|a| key.is_some_and(|k| a < k)),
            "{cmd}: {line:?} does not start with {prefix:?} before the key"
        );
    }
    let unknown = rig.dir.join("unknown.toml");
    std::fs::write(&unknown, "[runtime]\ncommand_rate = 30\n").unwrap();
    let out = Command::new(common::bridge_binary())
        .arg("check-config")
        .arg(&unknown)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("command_rate"));
    let no_model = rig.dir.join("no-model.toml");
    std::fs::write(
        &no_model,
        format!(
            "[operator]\nkey_file = {:?}\n[semantic]\nmodel_dir = \"/nonexistent/model\"\n",
            rig.dir.join("operator.key")
        ),
    )
    .unwrap();
    let out = Command::new(common::bridge_binary())
        .args(["run", "--config"])
        .arg(&no_model)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("semantic.model_dir"), "{err}");
    // The shipped defaults pass on a computer with the shipped model and an operator key.
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/default.toml"),
    )
    .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let defaults = shipped
        .replace(
            "\"/etc/semgeonav/operator.key\"",
            &format!("{:?}", rig.dir.join("operator.key")),
        )
        .replace("\"../../models/sim-nomad\"", &format!("{model:?}"));
    assert_ne!(defaults, shipped);
    let default_config = rig.dir.join("default.toml");
    std::fs::write(&default_config, defaults).unwrap();
    let ok = Command::new(common::bridge_binary())
        .arg("check-config")
        .arg(&default_config)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

#[test]
fn the_service_reports_readiness_watchdog_and_stopping_to_systemd() {
    use std::os::unix::net::UnixDatagram;
    let rig = Rig::new("notify", 3, "");
    let socket_path = rig.dir.join("notify.sock");
    let server = UnixDatagram::bind(&socket_path).unwrap();
    server
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let log = std::fs::File::create(rig.dir.join("bridge.log")).unwrap();
    let mut bridge = Kill(
        Command::new(common::bridge_binary())
            .args(["run", "--config"])
            .arg(&rig.config)
            .env("NOTIFY_SOCKET", &socket_path)
            .env("WATCHDOG_USEC", "400000")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap(),
    );
    let mut messages: Vec<String> = Vec::new();
    let mut buf = [0u8; 256];
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline
        && messages
            .iter()
            .filter(|m| m.as_str() == "WATCHDOG=1")
            .count()
            < 3
    {
        if let Ok(n) = server.recv(&mut buf) {
            messages.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    assert!(
        messages.first().is_some_and(|m| m.starts_with("READY=1")),
        "{messages:?}\n{}",
        rig.logs()
    );
    assert!(
        messages
            .iter()
            .filter(|m| m.as_str() == "WATCHDOG=1")
            .count()
            >= 3,
        "{messages:?}"
    );
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success());
    let mut stopping = false;
    while let Ok(n) = server.recv(&mut buf) {
        stopping |= &buf[..n] == b"STOPPING=1";
    }
    assert!(stopping, "no STOPPING=1 after SIGTERM");
}

#[test]
fn a_corrupt_model_is_refused_with_a_clear_error_and_stop_commands() {
    let rig = Rig::new("corrupt", 4, "");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let corrupt = rig.dir.join("model");
    std::fs::create_dir_all(&corrupt).unwrap();
    for entry in std::fs::read_dir(&model).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_owned();
        if path.extension().is_some_and(|e| e == "onnx") {
            std::fs::write(corrupt.join(&name), b"\x08\x07not a protobuf").unwrap();
        } else if path.extension().is_some_and(|e| e == "toml") {
            std::fs::copy(&path, corrupt.join(&name)).unwrap();
        }
    }
    let text = std::fs::read_to_string(&rig.config)
        .unwrap()
        .replace(&format!("{model:?}"), &format!("{corrupt:?}"));
    std::fs::write(&rig.config, text).unwrap();
    // The simulated robot listens for the bridge's commands.
    let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "4"]);
    std::thread::sleep(Duration::from_millis(800));
    let out = Command::new(common::bridge_binary())
        .args(["run", "--config"])
        .arg(&rig.config)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("semantic.model_dir") && err.contains(".onnx"),
        "{err}"
    );
    let result = outcome(&mut sim, Duration::from_secs(20), &rig);
    let last = result["last_command"]
        .as_array()
        .expect("stop commands arrived");
    assert_eq!(last[0], true, "{result:#}");
    assert!(last[1].as_i64().unwrap() & STOP_SHUTDOWN != 0, "{result:#}");
}

#[test]
fn check_config_refuses_what_run_refuses() {
    let rig = Rig::new("check", 15, "");
    let base = std::fs::read_to_string(&rig.config).unwrap();
    let cases = [
        (
            "oracle",
            base.replace("[semantic]\n", "[semantic]\nsource = \"oracle\"\n"),
            "oracle",
        ),
        (
            "no-model",
            base.replace(
                "[semantic]\n",
                "[semantic]\nmodel_dir = \"/nonexistent/model\"\n#",
            ),
            "semantic.model_dir",
        ),
        (
            "networks",
            format!("{base}[robot]\nlink = \"go2\"\n[robot.go2]\nnetworks = [\"no-such-nic0\"]\n"),
            "no-such-nic0",
        ),
        (
            "url",
            base.replace("udpm://239.255.76.67", "udpm://999.1.1.1"),
            "lcm.url",
        ),
        (
            "unicast",
            base.replace("udpm://239.255.76.67", "udpm://192.0.2.1"),
            "multicast",
        ),
        (
            "estop",
            format!("{base}[estop]\nenabled = true\ndevice = \"/dev/no-such-estop\"\n"),
            "estop.device",
        ),
        ("empty", String::new(), ""),
    ];
    for (name, text, says) in cases {
        let config = rig.dir.join(format!("{name}.toml"));
        std::fs::write(&config, &text).unwrap();
        let out = Command::new(common::bridge_binary())
            .arg("check-config")
            .arg(&config)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        if name == "empty" {
            // An empty file is the defaults: the shipped model from the default model_dir,
            // relative to the file, is not there.
            assert!(!out.status.success(), "{name}: {err}");
            continue;
        }
        assert!(!out.status.success(), "{name}: check-config said ok");
        assert!(err.contains(says), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
    }
}

#[test]
fn start_up_failures_send_stops_where_the_robot_listens() {
    // Each configuration fails before the loops start; each must still stop the robot on
    // the LCM URL and channel it names.
    let rig = Rig::new("startup", 14, "");
    let base = std::fs::read_to_string(&rig.config).unwrap();
    for (name, extra, says) in [
        (
            "invalid",
            "[safety]\nplanner_error_latch = 0\n",
            "safety.planner_error_latch",
        ),
        ("oracle", "", "oracle"),
        (
            "networks",
            "[robot]\nlink = \"go2\"\n[robot.go2]\nnetworks = [\"no-such-nic0\"]\n",
            "no-such-nic0",
        ),
    ] {
        let text = if name == "oracle" {
            base.replace("[semantic]\n", "[semantic]\nsource = \"oracle\"\n")
        } else {
            format!("{base}{extra}")
        };
        let config = rig.dir.join(format!("{name}.toml"));
        std::fs::write(&config, text).unwrap();
        let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "3"]);
        std::thread::sleep(Duration::from_millis(800));
        let out = Command::new(common::bridge_binary())
            .args(["run", "--config"])
            .arg(&config)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{name}: {err}");
        let result = outcome(&mut sim, Duration::from_secs(20), &rig);
        let last = result["last_command"]
            .as_array()
            .unwrap_or_else(|| panic!("{name}: no stop command arrived: {result:#}"));
        assert_eq!(last[0], true, "{name}: {result:#}");
        assert!(
            last[1].as_i64().unwrap() & STOP_SHUTDOWN != 0,
            "{name}: {result:#}"
        );
    }
}

#[test]
fn operator_start_and_a_latched_estop_over_lcm() {
    const STOP_ESTOP: i64 = 8;
    const STOP_OPERATOR: i64 = 32;
    let rig = Rig::new("operator", 5, "");
    let text = std::fs::read_to_string(&rig.config)
        .unwrap()
        .replace("require_start = false", "require_start = true");
    std::fs::write(&rig.config, text).unwrap();
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1002",
        "--time-limit",
        "11",
        "--operator",
        "4:start,7:estop,9:start",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(40), &rig);
    let _ = terminate(&mut bridge.0);
    let logs = rig.logs();
    let ops = out["operator"].as_array().unwrap();
    assert_eq!(ops.len(), 3, "{out:#}");
    // Before the first START every command was a stop naming the operator.
    assert!(out["commands"].as_u64().unwrap() > 50, "{out:#}");
    assert_eq!(out["moving_before_operator"], 0, "{out:#}");
    assert!(out["reasons_before_operator"].as_i64().unwrap() & STOP_OPERATOR != 0);
    let (start, estop, restart) = (&ops[0], &ops[1], &ops[2]);
    assert!(
        start["first_move_s"].as_f64().is_some() && start["moving_commands"].as_u64().unwrap() > 20,
        "the robot moved after START: {start:#}\n{logs}"
    );
    // E-stop: a stop naming it follows at once, and nothing moves until the next START.
    let sent = estop["sent_s"].as_f64().unwrap();
    let stop = estop["first_stop_s"]
        .as_f64()
        .expect("a stop after the e-stop");
    assert!(stop - sent < 0.1, "e-stop -> stop {:.3} s", stop - sent);
    assert!(estop["first_stop_reasons"].as_i64().unwrap() & STOP_ESTOP != 0);
    assert_eq!(estop["moving_commands"], 0, "latched: {estop:#}");
    assert!(
        restart["first_move_s"].as_f64().is_some(),
        "START re-armed: {restart:#}\n{logs}"
    );
    assert!(logs.contains("E-STOP"), "{logs}");
}

#[test]
fn only_a_signed_start_moves_the_robot_and_an_unsigned_stop_stops_it() {
    const STOP_OPERATOR: i64 = 32;
    let rig = Rig::new("signed", 15, "");
    let text = std::fs::read_to_string(&rig.config)
        .unwrap()
        .replace("require_start = false", "require_start = true");
    std::fs::write(&rig.config, text).unwrap();
    let mut bridge = Kill(rig.bridge());
    // The goal is signed; the operator commands are signed or, with `unsigned-`, sent by
    // someone else on the bus.
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1002",
        "--time-limit",
        "13",
        "--operator",
        "3:unsigned-start,6:start,9:unsigned-stop,11:unsigned-start",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(45), &rig);
    let _ = terminate(&mut bridge.0);
    let logs = rig.logs();
    let ops = out["operator"].as_array().unwrap();
    assert_eq!(ops.len(), 4, "{out:#}");
    let (forged, start, stop, forged_again) = (&ops[0], &ops[1], &ops[2], &ops[3]);
    assert_eq!(out["moving_before_operator"], 0, "{out:#}");
    assert_eq!(
        forged["moving_commands"], 0,
        "an unsigned START moved the robot: {forged:#}\n{logs}"
    );
    assert!(
        start["first_move_s"].as_f64().is_some() && start["moving_commands"].as_u64().unwrap() > 20,
        "the signed START did not start: {start:#}\n{logs}"
    );
    let sent = stop["sent_s"].as_f64().unwrap();
    let stopped = stop["first_stop_s"]
        .as_f64()
        .expect("a stop after the STOP");
    assert!(
        stopped - sent < 0.1,
        "unsigned STOP -> stop {:.3} s",
        stopped - sent
    );
    assert!(stop["first_stop_reasons"].as_i64().unwrap() & STOP_OPERATOR != 0);
    assert_eq!(stop["moving_commands"], 0, "{stop:#}");
    assert_eq!(
        forged_again["moving_commands"], 0,
        "an unsigned START moved the robot: {forged_again:#}\n{logs}"
    );
    // Refused, rate-limited, with the claimed sender.
    assert!(
        logs.contains("refused a message") && logs.contains("someone on the bus"),
        "{logs}"
    );
}

#[test]
fn the_recorder_writes_live_rgb_and_odometry_as_a_dataset() {
    let rig = Rig::new("record", 6, "");
    let out_dir = rig.dir.join("dataset");
    // The simulated robot stands at the start and serves its cameras for 2.5 s.
    let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "2.5"]);
    let rec = Command::new(common::bridge_binary())
        .args(["record", "--config"])
        .arg(&rig.config)
        .arg("--out")
        .arg(&out_dir)
        .args(["--rate", "4", "--duration", "4"])
        .output()
        .unwrap();
    let _ = outcome(&mut sim, Duration::from_secs(20), &rig);
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let summary: Value = serde_json::from_slice(&rec.stdout).unwrap();
    let trajectories = summary["trajectories"].as_array().unwrap();
    assert_eq!(trajectories.len(), 1, "{summary:#}");
    let frames = summary["frames"].as_u64().unwrap() as usize;
    assert!(
        (7..=11).contains(&frames),
        "about 2.5 s at 4 Hz: {summary:#}"
    );
    assert!(
        summary["skipped"].as_u64().unwrap() >= 3,
        "the gap after the robot left"
    );
    let name = trajectories[0].as_str().unwrap();
    let traj = out_dir.join(name);
    for i in 0..frames {
        let jpg = std::fs::read(traj.join(format!("{i}.jpg"))).unwrap();
        assert_eq!(&jpg[..2], &[0xff, 0xd8], "frame {i} is a JPEG");
    }
    assert!(!traj.join(format!("{frames}.jpg")).exists());
    // The pickle is the writer's, with the robot's (standing) odometry pose in every row.
    let world = semgeonav_hil::scenario::Scenario::Free.world(1000).unwrap();
    let pickle = std::fs::read(traj.join("traj_data.pkl")).unwrap();
    let expected = semgeonav_bridge::dataset::traj_data_pickle(
        &vec![[world.start.x, world.start.y]; frames],
        &vec![world.start.yaw; frames],
    );
    assert_eq!(pickle, expected);
    let names = std::fs::read_to_string(out_dir.join("traj_names.txt")).unwrap();
    assert_eq!(names.trim(), name);
    let config = std::fs::read_to_string(out_dir.join("data_config.yaml")).unwrap();
    assert!(
        config.contains("semgeonav_go2:") && config.contains("metric_waypoint_spacing: 0.1"),
        "{config}"
    );
}

#[test]
fn record_route_writes_a_node_every_half_metre_of_a_live_drive() {
    let rig = Rig::new("record-route", 19, "");
    let route_dir = rig.dir.join("route");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&["--scenario", "free", "--seed", "1000", "--time-limit", "9"]);
    let rec = Command::new(common::bridge_binary())
        .args(["record-route", "--config"])
        .arg(&rig.config)
        .arg("--out")
        .arg(&route_dir)
        .args(["--spacing-m", "0.5", "--duration", "8"])
        .output()
        .unwrap();
    let out = outcome(&mut sim, Duration::from_secs(30), &rig);
    let _ = terminate(&mut bridge.0);
    assert!(
        rec.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&rec.stderr),
        rig.logs()
    );
    let summary: Value = serde_json::from_slice(&rec.stdout).unwrap();
    let route = semgeonav_bridge::route::Route::load(
        &route_dir,
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap();
    let n = route.nodes.len();
    assert_eq!(summary["nodes"].as_u64(), Some(n as u64), "{summary:#}");
    assert_eq!(route.meta.spacing_m, Some(0.5));
    assert_eq!(route.meta.poses.len(), n);
    // The robot walked most of 8 s at up to 0.4 m/s: a node each 0.5 m, plus the last.
    let walked = out["path_length_m"].as_f64().unwrap();
    assert!(walked > 1.5, "{out:#}");
    let expected = (walked / 0.5).floor() as usize + 1;
    assert!(
        n.abs_diff(expected) <= 2,
        "{n} nodes for {walked:.2} m walked: {summary:#}"
    );
    // Consecutive nodes are about 0.5 m apart along the drive (the last one may be closer).
    for pair in route.meta.poses.windows(2).take(n.saturating_sub(2)) {
        let d = ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt();
        assert!(
            (0.45..=0.65).contains(&d),
            "{d:.3} m between nodes: {:?}",
            route.meta.poses
        );
    }
}

/// Records the expert's route through `free`, seed 1000, into `out` (`semgeonav-hil route`).
fn record_route(out: &Path) {
    let rec = Command::new(HIL)
        .args(["route", "--scenario", "free", "--seed", "1000", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
}

#[test]
fn a_route_goal_is_followed_from_the_route_root_to_its_last_node() {
    // The route the operator picks: recorded in simulation in the same world.
    let routes = std::env::temp_dir().join(format!("semgeonav-hil-routes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&routes);
    record_route(&routes.join("free-1000"));
    let nodes = semgeonav_bridge::route::Route::load(
        &routes.join("free-1000"),
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap()
    .nodes
    .len() as i64;
    let rig = Rig::new("route-goal", 22, &format!("route_root = {routes:?}\n"));
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--goal-route",
        "free-1000",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(90), &rig);
    let _ = terminate(&mut bridge.0);
    let _ = std::fs::remove_dir_all(&routes);
    let logs = rig.logs();
    // The bridge loaded the route the goal named and reported where it was on it.
    assert_eq!(out["route_name"], "free-1000", "{out:#}\n{logs}");
    assert_eq!(out["route_nodes"].as_i64(), Some(nodes), "{out:#}");
    let trace: Vec<i64> = serde_json::from_value(out["route_closest"].clone()).unwrap();
    eprintln!("closest nodes: {trace:?} of {nodes}");
    assert!(
        trace.last().is_some_and(|&c| c >= nodes - 2),
        "localized near the end: {trace:?} of {nodes}\n{logs}"
    );
    // ... and declared the destination reached with its own model, as the goal-image run
    // does.
    assert!(out["declared_s"].is_number(), "{out:#}\n{logs}");
    assert_eq!(
        out["last_command"],
        serde_json::json!([true, 1024]),
        "{out:#}"
    );
    assert_eq!(out["collided"], false);
}

// ---------------------------------------------------------------------------------------
// Through the mocked Go2
// ---------------------------------------------------------------------------------------

const STOP_STATE_STALE: i64 = 4;
const STOP_ESTOP: i64 = 8;

/// A rig whose bridge drives the Go2 over DDS on loopback, domain `domain`.
fn go2_rig(name: &str, port_offset: u16, domain: u16) -> Rig {
    Rig::new(
        name,
        port_offset,
        &format!(
            "[robot]\nlink = \"go2\"\n[robot.go2]\ndomain_id = {domain}\nnetworks = [\"lo\"]\n"
        ),
    )
}

/// One run of the bridge against the mocked Go2 in `free`, until the mock's time limit: its
/// report, both logs, its requests (name, arrival s, verdict); the rig keeps the request log
/// (`requests.jsonl`).
struct Go2Run {
    out: Value,
    logs: String,
    reqs: Vec<(String, f64, String)>,
    rig: Rig,
}

fn go2_run(name: &str, port_offset: u16, domain: u16, timeout_s: u64, args: &[&str]) -> Go2Run {
    let rig = go2_rig(name, port_offset, domain);
    let mut bridge = Kill(rig.bridge());
    let log = rig.dir.join("requests.jsonl");
    let mut all = vec!["--scenario", "free", "--log", log.to_str().unwrap()];
    all.extend_from_slice(args);
    let mut mock = rig.mock_go2(&all);
    let out = outcome(&mut mock, Duration::from_secs(timeout_s), &rig);
    let _ = terminate(&mut bridge.0);
    let logs = rig.logs();
    let reqs = requests(&out);
    Go2Run {
        out,
        logs,
        reqs,
        rig,
    }
}

/// The mock's requests: (name, arrival s, verdict).
fn requests(out: &Value) -> Vec<(String, f64, String)> {
    out["go2"]["requests"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["name"].as_str().unwrap().to_owned(),
                r["t_s"].as_f64().unwrap(),
                r["verdict"].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

/// The first request named `name` that arrived after `after` seconds.
fn first_after(reqs: &[(String, f64, String)], name: &str, after: f64) -> Option<f64> {
    reqs.iter()
        .find(|(n, t, _)| n == name && *t > after)
        .map(|r| r.1)
}

#[test]
fn go2_bridge_walks_the_mocked_go2_to_the_goal_balance_standing_first() {
    let run = go2_run(
        "go2-goal",
        7,
        81,
        90,
        &["--seed", "1000", "--time-limit", "60"],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    let sim = &out["sim"];
    // Into the goal tolerance, declared with the bridge's own model, and stopped there;
    // resting inside the tolerance is the model's accuracy (0.4-0.6 m from the goal here).
    assert_declared_at_the_goal(sim, logs);
    let declared = sim["declared_s"].as_f64().unwrap();
    assert!(
        first_after(reqs, "StopMove", declared - 0.5).is_some(),
        "StopMove after the goal was declared: {reqs:?}"
    );
    let stand = reqs
        .iter()
        .position(|(n, _, v)| n == "BalanceStand" && v == "accepted")
        .unwrap_or_else(|| panic!("BalanceStand: {reqs:?}"));
    let first_move = reqs.iter().position(|(n, _, _)| n == "Move").unwrap();
    assert!(stand < first_move, "no Move before BalanceStand: {reqs:?}");
    assert!(
        reqs[first_move].1 - reqs[stand].1 >= 0.45,
        "BalanceStand settles before the first Move"
    );
    // Every Move was acted on: none came in the wrong mode.
    let moves: Vec<_> = reqs.iter().filter(|(n, _, _)| n == "Move").collect();
    assert!(
        moves.len() > 300,
        "Moves at the command rate: {}",
        moves.len()
    );
    assert!(moves.iter().all(|(_, _, v)| v == "accepted"), "{moves:?}");
    // Re-sent at the command rate (30 Hz): no gap near the Move timeout while walking.
    let gaps = moves.windows(2).map(|w| w[1].1 - w[0].1);
    assert!(
        gaps.clone().all(|g| g < 0.5),
        "longest gap {:?}",
        gaps.fold(0.0, f64::max)
    );
    // Odometry came from SportModeState at 50 Hz.
    let states = out["go2"]["states_sent"].as_u64().unwrap();
    let t = sim["time_s"].as_f64().unwrap();
    assert!(states as f64 > 45.0 * t, "{states} states in {t:.1} s");
    assert!(sim["max_abs_v"].as_f64().unwrap() <= 0.4 + 1e-9);
    // Telemetry counts the requests handed to the robot as its own stream.
    let streams = sim["telemetry_malformed"].as_array().unwrap();
    assert!(
        streams.iter().any(|s| s[0] == "robot_link"),
        "robot_link in telemetry: {streams:?}"
    );
    // The request log on disk has a line per request.
    let log = run.rig.dir.join("requests.jsonl");
    let lines = std::fs::read_to_string(log).unwrap().lines().count();
    assert_eq!(lines, reqs.len());
}

#[test]
fn go2_a_safety_stop_sends_stop_move_within_100_ms() {
    let run = go2_run(
        "go2-stop",
        8,
        82,
        40,
        &[
            "--seed",
            "1001",
            "--time-limit",
            "9",
            "--depth-stop-after",
            "6",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    let sim = &out["sim"];
    let last_depth = sim["depth_stopped_at_s"].as_f64().unwrap();
    // The bridge's own stop (on LCM) names the stale depth...
    let lcm_stop = sim["stop_after_depth_s"].as_f64().unwrap();
    assert!(sim["stop_after_depth_reasons"].as_i64().unwrap() & STOP_DEPTH_STALE != 0);
    // ... and the Go2 gets StopMove within 100 ms of it.
    let stop_move = first_after(reqs, "StopMove", last_depth)
        .unwrap_or_else(|| panic!("StopMove after the stall: {reqs:?}\n{logs}"));
    assert!(
        (stop_move - lcm_stop).abs() < 0.1,
        "StopMove {stop_move:.3} s, safety stop {lcm_stop:.3} s\n{logs}"
    );
    assert!(
        stop_move - last_depth < 0.3,
        "depth deadline 0.2 s + 100 ms"
    );
    let moved_before = reqs
        .iter()
        .any(|(n, t, v)| n == "Move" && *t < last_depth && v == "accepted");
    assert!(moved_before, "walking before the stall: {reqs:?}");
    // Nothing moves the robot afterwards; the stop is repeated.
    assert!(
        !reqs.iter().any(|(n, t, _)| n == "Move" && *t > stop_move),
        "{reqs:?}"
    );
    let stops = reqs
        .iter()
        .filter(|(n, t, _)| n == "StopMove" && *t >= stop_move)
        .count();
    assert!(stops >= 2, "StopMove repeated each second: {reqs:?}");
}

#[test]
fn go2_an_estop_damps_the_go2_and_re_arming_stands_it_up_again() {
    let run = go2_run(
        "go2-estop",
        9,
        83,
        40,
        &[
            "--seed",
            "1002",
            "--time-limit",
            "12",
            "--operator",
            "4:estop,6:start",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    let sim = &out["sim"];
    let ops = sim["operator"].as_array().unwrap();
    let estop_sent = ops[0]["sent_s"].as_f64().unwrap();
    assert!(ops[0]["first_stop_reasons"].as_i64().unwrap() & STOP_ESTOP != 0);
    let damp = first_after(reqs, "Damp", estop_sent)
        .unwrap_or_else(|| panic!("Damp after the e-stop: {reqs:?}\n{logs}"));
    assert!(
        damp - estop_sent < 0.1,
        "e-stop -> Damp {:.3} s",
        damp - estop_sent
    );
    let start_sent = ops[1]["sent_s"].as_f64().unwrap();
    // While e-stopped: no Move at all, and Damp once.
    let latched: Vec<_> = reqs
        .iter()
        .filter(|(_, t, _)| *t > damp && *t < start_sent)
        .collect();
    assert!(latched.iter().all(|(n, _, _)| n != "Move"), "{latched:?}");
    // Re-armed: StandUp, BalanceStand, then Moves, each accepted by the service.
    let after: Vec<_> = reqs
        .iter()
        .filter(|(_, t, _)| *t > start_sent)
        .map(|(n, _, v)| (n.as_str(), v.as_str()))
        .collect();
    let pos = |name: &str| after.iter().position(|(n, _)| *n == name);
    let (up, stand, mv) = (pos("StandUp"), pos("BalanceStand"), pos("Move"));
    assert!(
        up.is_some() && up < stand && stand < mv,
        "StandUp, BalanceStand, Move: {after:?}\n{logs}"
    );
    assert!(
        after.iter().all(|(_, v)| *v == "accepted"),
        "the service acted on each: {after:?}"
    );
}

#[test]
fn go2_the_bridge_stops_when_sport_mode_state_goes_silent() {
    let run = go2_run(
        "go2-silent",
        10,
        84,
        40,
        &["--seed", "1003", "--time-limit", "9", "--silent-after", "5"],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    assert!(out["go2"]["states_withheld"].as_u64().unwrap() > 150);
    let moved = reqs
        .iter()
        .any(|(n, t, v)| n == "Move" && *t < 5.0 && v == "accepted");
    assert!(moved, "walking before the silence: {reqs:?}\n{logs}");
    // The state deadline (0.5 s) passes, the bridge stops and says why.
    let stop_move = first_after(reqs, "StopMove", 5.0)
        .unwrap_or_else(|| panic!("StopMove after the silence: {reqs:?}\n{logs}"));
    assert!(
        (0.45..0.7).contains(&(stop_move - 5.0)),
        "StopMove {:.3} s after the last state",
        stop_move - 5.0
    );
    assert!(!reqs.iter().any(|(n, t, _)| n == "Move" && *t > stop_move));
    let reasons = out["sim"]["last_command"][1].as_i64().unwrap();
    assert!(
        reasons & STOP_STATE_STALE != 0,
        "stopped for stale state: {reasons}"
    );
}

#[test]
fn go2_a_go2_found_lying_is_stood_up_before_it_walks() {
    let run = go2_run(
        "go2-lying",
        11,
        85,
        40,
        &[
            "--seed",
            "1004",
            "--time-limit",
            "8",
            "--initial",
            "damping",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    let accepted: Vec<&str> = reqs
        .iter()
        .filter(|(_, _, v)| v == "accepted")
        .map(|(n, _, _)| n.as_str())
        .collect();
    let pos = |name: &str| accepted.iter().position(|n| *n == name);
    let (up, stand, mv) = (pos("StandUp"), pos("BalanceStand"), pos("Move"));
    assert!(
        up == Some(0) && up < stand && stand < mv,
        "StandUp, BalanceStand, then Moves: {reqs:?}\n{logs}"
    );
    assert!(
        !reqs.iter().any(|(n, _, v)| n == "Move" && v != "accepted"),
        "no Move while lying: {reqs:?}"
    );
    assert!(
        out["sim"]["path_length_m"].as_f64().unwrap() > 0.5,
        "{out:#}"
    );
}

#[test]
fn go2_the_link_rides_out_lost_duplicated_and_late_packets() {
    let run = go2_run(
        "go2-faults",
        12,
        86,
        40,
        &[
            "--seed",
            "1005",
            "--time-limit",
            "8",
            "--drop-requests",
            "0.3",
            "--duplicate-requests",
            "--delay-requests",
            "0.05",
            "--delay-state",
            "0.1",
            "--drop-state",
            "0.2",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    let received = reqs
        .iter()
        .filter(|(_, _, v)| !v.starts_with("duplicate"))
        .count();
    let dropped = reqs.iter().filter(|(_, _, v)| v == "dropped").count();
    let duplicates = reqs
        .iter()
        .filter(|(_, _, v)| v.starts_with("duplicate"))
        .count();
    let share = dropped as f64 / received as f64;
    assert!(
        (0.2..0.4).contains(&share),
        "{dropped} of {received} dropped"
    );
    assert_eq!(
        duplicates,
        received - dropped,
        "every delivered request twice"
    );
    let withheld = out["go2"]["states_withheld"].as_u64().unwrap() as f64;
    let sent = out["go2"]["states_sent"].as_u64().unwrap() as f64;
    assert!(
        (0.1..0.3).contains(&(withheld / (withheld + sent))),
        "{withheld} {sent}"
    );
    // Moves at the command rate make single losses harmless: the robot walks.
    assert!(
        out["sim"]["path_length_m"].as_f64().unwrap() > 1.0,
        "{out:#}\n{logs}"
    );
    assert_eq!(out["sim"]["collided"], false);
}

// ---------------------------------------------------------------------------------------
// The shipped service's sandbox
// ---------------------------------------------------------------------------------------

/// `KEY=VALUE` of the `[Service]` section of the shipped unit.
fn unit_service_key(key: &str) -> Option<String> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/systemd/semgeonav-bridge.service");
    let text = std::fs::read_to_string(path).unwrap();
    let mut in_service = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_service = line == "[Service]";
        } else if in_service
            && let Some((k, v)) = line.split_once('=')
            && k.trim() == key
        {
            return Some(v.trim().to_owned());
        }
    }
    None
}

fn address_family(name: &str) -> i32 {
    match name {
        "AF_UNIX" => libc::AF_UNIX,
        "AF_INET" => libc::AF_INET,
        "AF_INET6" => libc::AF_INET6,
        "AF_NETLINK" => libc::AF_NETLINK,
        "AF_PACKET" => libc::AF_PACKET,
        other => panic!("address family {other} not known to this test"),
    }
}

/// A seccomp filter as systemd's `RestrictAddressFamilies=` makes it: `socket()` of any
/// other family fails with `EAFNOSUPPORT`; every other call is allowed.
fn socket_filter(families: &[i32]) -> Vec<libc::sock_filter> {
    // BPF_LD | BPF_W | BPF_ABS and BPF_JMP | BPF_JEQ | BPF_K (BPF_LD, BPF_W, BPF_K are 0).
    const LD_W_ABS: u16 = 0x20;
    const JEQ_K: u16 = 0x15;
    const RET_K: u16 = 0x06;
    const RET_ALLOW: u32 = 0x7fff_0000;
    const RET_ERRNO: u32 = 0x0005_0000;
    const RET_KILL_PROCESS: u32 = 0x8000_0000;
    #[cfg(target_arch = "x86_64")]
    const ARCH: u32 = 0xc000_003e;
    #[cfg(target_arch = "aarch64")]
    const ARCH: u32 = 0xc000_00b7;
    // seccomp_data: nr at 0, arch at 4, args[0] at 16 (its low half first, little-endian).
    let stmt = |code, k| libc::sock_filter {
        code,
        jt: 0,
        jf: 0,
        k,
    };
    let jeq = |k, jt, jf| libc::sock_filter {
        code: JEQ_K,
        jt,
        jf,
        k,
    };
    let n = families.len() as u8;
    let mut f = vec![
        stmt(LD_W_ABS, 4),
        jeq(ARCH, 1, 0),
        stmt(RET_K, RET_KILL_PROCESS),
        stmt(LD_W_ABS, 0),
        jeq(libc::SYS_socket as u32, 0, 2 + n),
        stmt(LD_W_ABS, 16),
    ];
    for (i, fam) in families.iter().enumerate() {
        f.push(jeq(*fam as u32, n - i as u8, 0));
    }
    f.push(stmt(RET_K, RET_ERRNO | libc::EAFNOSUPPORT as u32));
    f.push(stmt(RET_K, RET_ALLOW));
    f
}

/// `cmd` under `NoNewPrivileges` and the socket filter of `families`, installed in the child
/// between fork and exec, as systemd does.
#[allow(unsafe_code)]
fn sandboxed(cmd: &mut Command, families: Vec<i32>) {
    use std::os::unix::process::CommandExt;
    let filter = socket_filter(&families);
    // SAFETY: the closure only calls prctl (async-signal-safe) on memory made before the fork.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let prog = libc::sock_fprog {
                len: filter.len() as u16,
                filter: filter.as_ptr().cast_mut(),
            };
            if libc::prctl(
                libc::PR_SET_SECCOMP,
                libc::SECCOMP_MODE_FILTER,
                &raw const prog as libc::c_ulong,
                0,
                0,
            ) != 0
            {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[test]
fn the_shipped_unit_sandbox_runs_the_robot_configuration_on_loopback() {
    use std::os::unix::net::UnixDatagram;
    assert_eq!(unit_service_key("NoNewPrivileges").as_deref(), Some("yes"));
    let families: Vec<i32> = unit_service_key("RestrictAddressFamilies")
        .expect("the unit restricts address families")
        .split_whitespace()
        .map(address_family)
        .collect();
    // The shipped robot configuration, on loopback: this test's LCM port and DDS domain, the
    // shipped model, the rig's operator key.
    let rig = Rig::new("sandbox", 16, "");
    let port = std::fs::read_to_string(&rig.config)
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("url = ").map(str::to_owned))
        .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/robot.toml"),
    )
    .unwrap();
    let replace = |text: String, from: &str, to: &str| {
        assert!(text.contains(from), "robot.toml has no {from:?}");
        text.replace(from, to)
    };
    let mut text = replace(
        shipped,
        "url = \"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\"",
        &format!("url = {port}"),
    );
    text = replace(
        text,
        "\"/etc/semgeonav/operator.key\"",
        &format!("{:?}", rig.dir.join("operator.key")),
    );
    text = replace(
        text,
        "\"/opt/semgeonav/models/sim-nomad\"",
        &format!("{model:?}"),
    );
    text = replace(text, "[\"192.168.123.99\"]", "[\"lo\"]");
    text = replace(text, "domain_id = 0", "domain_id = 97");
    std::fs::write(&rig.config, text).unwrap();

    let run = |families: Vec<i32>, name: &str| {
        let socket_path = rig.dir.join(format!("{name}.sock"));
        let server = UnixDatagram::bind(&socket_path).unwrap();
        server
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let log = std::fs::File::create(rig.dir.join("bridge.log")).unwrap();
        let mut cmd = Command::new(common::bridge_binary());
        cmd.args(["run", "--config"])
            .arg(&rig.config)
            .env("NOTIFY_SOCKET", &socket_path)
            .stdout(Stdio::null())
            .stderr(log);
        sandboxed(&mut cmd, families);
        (Kill(cmd.spawn().unwrap()), server)
    };

    // Control: without AF_NETLINK the filter bites, as the issue found.
    let without: Vec<i32> = families
        .iter()
        .copied()
        .filter(|f| *f != libc::AF_NETLINK)
        .collect();
    let (mut bridge, _server) = run(without, "control");
    let status = wait(&mut bridge.0, Duration::from_secs(30)).expect("the bridge exits");
    assert!(!status.success());
    let log = std::fs::read_to_string(rig.dir.join("bridge.log")).unwrap();
    assert!(log.contains("robot.go2.networks"), "{log}");

    // The unit's own families: READY, then the mocked Go2 is walked (START from the
    // simulated operator, signed).
    let mut mock = rig.mock_go2(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "10",
        "--operator",
        "2:start",
    ]);
    let (mut bridge, server) = run(families, "notify");
    let mut ready = false;
    let mut buf = [0u8; 256];
    let deadline = Instant::now() + Duration::from_secs(15);
    while !ready && Instant::now() < deadline {
        if let Ok(n) = server.recv(&mut buf) {
            ready = buf[..n].starts_with(b"READY=1");
        }
    }
    assert!(ready, "no READY=1 under the sandbox\n{}", rig.logs());
    let out = outcome(&mut mock, Duration::from_secs(40), &rig);
    let _ = terminate(&mut bridge.0);
    let moves = out["go2"]["requests"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["name"] == "Move")
        .count();
    assert!(
        moves > 10 && out["sim"]["path_length_m"].as_f64().unwrap() > 0.5,
        "the bridge did not plan and walk under the sandbox: {moves} Move requests\n{out:#}\n{}",
        rig.logs()
    );
}

#[test]
fn go2_a_draining_battery_warns_then_stops_the_robot_naming_it() {
    // 40 % draining 5 %/s: low (25 %) at 3 s, critical (10 %) at 6 s.
    let run = go2_run(
        "go2-battery",
        24,
        88,
        40,
        &[
            "--seed",
            "1003",
            "--time-limit",
            "9",
            "--battery-start",
            "40",
            "--battery-drain",
            "5",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    assert!(
        out["go2"]["low_states_sent"].as_u64().unwrap() > 300,
        "{out:#}"
    );
    let moved = reqs
        .iter()
        .any(|(n, t, v)| n == "Move" && *t < 5.5 && v == "accepted");
    assert!(moved, "walking on a low battery: {reqs:?}\n{logs}");
    assert!(logs.contains("battery low: 25 %"), "{logs}");
    // Critical at 6 s: StopMove within a link period or two, and no Move after it.
    let stop_move = first_after(reqs, "StopMove", 5.9)
        .unwrap_or_else(|| panic!("StopMove at the critical charge: {reqs:?}\n{logs}"));
    assert!(
        stop_move - 6.0 < 0.25,
        "StopMove {:.3} s after the charge reached 10 %",
        stop_move - 6.0
    );
    assert!(
        !reqs
            .iter()
            .any(|(n, t, _)| n == "Move" && *t > stop_move + 0.05)
    );
    assert!(logs.contains("battery critical: 10 %"), "{logs}");
    let reasons = out["sim"]["last_command"][1].as_i64().unwrap();
    assert!(
        reasons & STOP_BATTERY_CRITICAL != 0,
        "stopped for the battery: {reasons}"
    );
}

#[test]
fn go2_an_overheating_motor_stops_the_robot_naming_it() {
    // Motor 7 from 40 C at 4 s, 10 C a second: 70 C (warn) at 7 s, 85 C (stop) at 8.5 s.
    let run = go2_run(
        "go2-overheat",
        25,
        89,
        40,
        &[
            "--seed",
            "1003",
            "--time-limit",
            "11",
            "--overheat-motor",
            "7",
            "--overheat-at",
            "4",
        ],
    );
    let (out, logs, reqs) = (&run.out, &run.logs, &run.reqs);
    assert!(logs.contains("motor 7 warm"), "{logs}");
    let stop_move = first_after(reqs, "StopMove", 8.4)
        .unwrap_or_else(|| panic!("StopMove at the critical temperature: {reqs:?}\n{logs}"));
    assert!(stop_move - 8.5 < 0.25, "StopMove at {stop_move:.3} s");
    let moved = reqs
        .iter()
        .any(|(n, t, v)| n == "Move" && *t > 7.0 && *t < 8.4 && v == "accepted");
    assert!(moved, "walking with a warm motor: {reqs:?}\n{logs}");
    assert!(logs.contains("motor 7 overheating"), "{logs}");
    let reasons = out["sim"]["last_command"][1].as_i64().unwrap();
    assert!(reasons & STOP_MOTOR_OVERHEAT != 0, "{reasons}");
}

#[test]
fn go2_the_front_camera_through_the_video_service_feeds_the_model_to_the_goal() {
    // RGB only from the Go2's video service (depth stays on LCM).
    let rig = Rig::new(
        "go2-camera",
        26,
        "[robot]\nlink = \"go2\"\n[robot.go2]\ndomain_id = 90\nnetworks = [\"lo\"]\n\
         [inputs]\nrgb = \"go2\"\n",
    );
    let mut bridge = Kill(rig.bridge());
    let mut mock = rig.mock_go2(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--go2-camera",
    ]);
    let out = outcome(&mut mock, Duration::from_secs(90), &rig);
    let logs = rig.logs();
    let sim = &out["sim"];
    // The video service fed the model: it drove the robot from 11 m to within 2 m of the goal
    // without a collision. Whether it then declares the goal is the model's accuracy (one CI
    // run in five timed out 1.3 m from it after passing beside it), which the evaluation
    // measures; the LCM goal test asserts the declaration.
    assert_eq!(sim["collided"], false, "{sim:#}\n{logs}");
    let distance = sim["final_goal_distance_m"].as_f64().unwrap();
    assert!(
        distance < 2.0,
        "{distance} m from the goal\n{sim:#}\n{logs}"
    );
    assert_bounded_at_speed(sim);
    // One GetImageSample at the semantic rate (4 Hz) the whole way.
    let served = out["go2"]["video_frames_served"].as_u64().unwrap();
    let secs = sim["time_s"].as_f64().unwrap();
    assert!(
        served as f64 >= 3.0 * secs,
        "{served} frames in {secs:.1} s\n{logs}"
    );
    assert!(logs.contains("Go2 video service matched"), "{logs}");
    assert_eq!(malformed_count(sim, "rgb"), 0, "{sim:#}");
    eprintln!(
        "over the Go2's video service: {served} frames in {secs:.2} s, declared at {}, \
         {distance:.2} m from the goal",
        sim["declared_s"]
    );
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{}", rig.logs());
}

/// A rig whose bridge takes depth, colour and odometry from ROS 2 topics and drives the robot
/// with ROS 2 twists, on loopback, domain `domain` (the simulated robot runs with `--ros2`).
fn ros2_rig(name: &str, port_offset: u16, domain: u16) -> Rig {
    Rig::new(
        name,
        port_offset,
        &format!(
            "[robot]\nlink = \"ros2\"\n\
             [inputs]\ndepth = \"ros2\"\nrgb = \"ros2\"\nstate = \"ros2\"\n\
             [ros2]\ndomain_id = {domain}\nnetworks = [\"lo\"]\n"
        ),
    )
}

#[test]
fn ros2_the_bridge_drives_the_robot_over_ros2_topics_and_drops_malformed_images() {
    let rig = ros2_rig("ros2-goal", 23, 87);
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--ros2",
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--inject-malformed-at",
        "3",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(90), &rig);
    let logs = rig.logs();
    // Only ROS 2 carried the sensors and the commands (the goal image stays on LCM).
    assert_declared_at_the_goal(&out, &logs);
    eprintln!(
        "over ROS 2: declared at {:.2} s (in the tolerance from {:.2} s), success {}, {:.2} m \
         from the goal, min clearance {:.3} m",
        out["declared_s"].as_f64().unwrap(),
        out["reached_s"].as_f64().unwrap(),
        out["success"],
        out["final_goal_distance_m"].as_f64().unwrap(),
        out["min_clearance_m"].as_f64().unwrap()
    );
    assert_bounded_at_speed(&out);
    // Malformed ROS 2 messages: counted per stream, never planned on, and the robot kept
    // driving.
    assert_eq!(out["malformed_sent"], 5, "{out:#}");
    let count = |name: &str| malformed_count(&out, name);
    let malformed = &out["telemetry_malformed"];
    assert_eq!(count("depth"), 2, "{malformed}\n{logs}");
    assert_eq!(count("rgb"), 2, "{malformed}\n{logs}");
    assert_eq!(count("state"), 1, "{malformed}\n{logs}");
    assert_eq!(out["moving_after_malformed"], true, "{out:#}");
    assert!(logs.contains("ROS 2 inputs started"), "{logs}");
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{}", rig.logs());
}

// ---------------------------------------------------------------------------------------
// Field logs
// ---------------------------------------------------------------------------------------

/// Every event of the LCM log `path` (rotated files too), read with the bridge's reader:
/// (channel, utime, data), and the bytes of a cut-off last event.
fn read_log(path: &Path) -> (Vec<(String, i64, Vec<u8>)>, u64) {
    let mut files = semgeonav_bridge::eventlog::LogFiles::open(path).unwrap();
    let mut events = Vec::new();
    while let Some(e) = files.next_event().unwrap() {
        events.push((e.channel, e.utime, e.data));
    }
    (events, files.truncated_bytes())
}

fn count(events: &[(String, i64, Vec<u8>)], channel: &str) -> usize {
    events.iter().filter(|e| e.0 == channel).count()
}

/// Waits until `file` holds at least `bytes`.
fn wait_for_size(file: &Path, bytes: u64, timeout: Duration, rig: &Rig) {
    let deadline = Instant::now() + timeout;
    while std::fs::metadata(file).map_or(0, |m| m.len()) < bytes {
        assert!(
            Instant::now() < deadline,
            "{} did not reach {bytes} bytes\n{}",
            file.display(),
            rig.logs()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits until the bridge's log says it runs.
fn wait_running(rig: &Rig, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while !std::fs::read_to_string(rig.dir.join("bridge.log"))
        .unwrap_or_default()
        .contains("bridge running")
    {
        assert!(
            Instant::now() < deadline,
            "the bridge did not start\n{}",
            rig.logs()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_logged_run_killed_with_sigkill_reads_back_to_its_last_flush() {
    let dir = common::scratch("hil-kill9-log");
    let log = dir.join("run.lcmlog");
    let rig = Rig::new(
        "kill9",
        27,
        &format!("[log]\nenabled = true\nfile = {log:?}\nflush_s = 0.25\n"),
    );
    let mut bridge = Kill(rig.bridge());
    let sim = Kill(rig.sim_robot(&["--scenario", "free", "--seed", "1000", "--time-limit", "60"]));
    // A few seconds of driving: 30 depth frames a second, 600 kB each.
    wait_for_size(&log, 40 << 20, Duration::from_secs(40), &rig);
    bridge.0.kill().unwrap();
    let status = bridge.0.wait().unwrap();
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9)
    );
    drop(sim);
    let size = std::fs::metadata(&log).unwrap().len();

    // Everything up to the last flush reads back, with no error; at most a last event is
    // cut off.
    let (events, truncated) = read_log(&log);
    eprintln!(
        "{} events in {size} bytes after kill -9, {truncated} bytes of a cut-off event",
        events.len()
    );
    assert_eq!(
        events[0].0,
        semgeonav_bridge::runtime::INFO_CHANNEL,
        "the log's first message says what ran"
    );
    let depth = count(&events, "SEMGEONAV_DEPTH");
    let steps = count(&events, semgeonav_bridge::runtime::LOOP_CHANNEL);
    assert!(depth > 40 && steps > depth, "{depth} frames, {steps} steps");
    assert!(count(&events, "SEMGEONAV_COMMAND") > 40);
    // The official reader agrees on every event.
    let script = format!(
        "import lcm\nprint(sum(1 for _ in lcm.EventLog({:?}, 'r')))\n",
        log.display().to_string()
    );
    let theirs: usize = python_run(&script).trim().parse().unwrap();
    assert_eq!(theirs, events.len());
    // And what it holds replays, frame for frame the same (the run ended without its exit
    // stops: there is no last step to compare).
    let out = Command::new(common::bridge_binary())
        .arg("replay")
        .arg(&log)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["frames"].as_u64().unwrap() > 40, "{r:#}");
    assert_eq!(r["frames_differing"], 0, "{r:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `python -c script` (the test set-up's interpreter), its stdout.
fn python_run(script: &str) -> String {
    let out = Command::new(common::python_interpreter())
        .arg("-c")
        .arg(script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The URL of a rig's bus (its configuration's `lcm.url`).
fn rig_url(rig: &Rig) -> String {
    semgeonav_bridge::config::BridgeConfig::load(&rig.config)
        .unwrap()
        .lcm
        .url
}

#[test]
fn lcm_logger_records_a_run_and_lcm_logplayer_feeds_it_to_a_fresh_bridge() {
    // A route to follow, so the bridges need no goal image (a goal signed before a bridge
    // started is refused by it, as a replayed message should be).
    let route =
        std::env::temp_dir().join(format!("semgeonav-hil-played-route-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&route);
    record_route(&route);
    let recorded = route.with_extension("lcmlog");

    // 1. A simulated run, recorded by lcm-logger on the namespace's bus.
    let first = Rig::new("logger", 28, &format!("route_dir = {route:?}\n"));
    let mut bridge = Kill(first.bridge());
    let mut logger = Kill(
        Command::new("lcm-logger")
            .arg(format!("--lcm-url={}", rig_url(&first)))
            .args(["--quiet", "--force"])
            .arg(&recorded)
            .spawn()
            .expect("lcm-logger (Debian's liblcm-bin) on PATH"),
    );
    let mut sim = first.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "8",
        "--no-goal",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(40), &first);
    assert!(out["path_length_m"].as_f64().unwrap() > 1.0, "{out:#}");
    let _ = Command::new("kill")
        .args(["-INT", &logger.0.id().to_string()])
        .status();
    assert!(wait(&mut logger.0, Duration::from_secs(10)).is_some());
    let _ = terminate(&mut bridge.0);
    let (theirs, _) = read_log(&recorded);
    let frames = count(&theirs, "SEMGEONAV_DEPTH");
    assert!(frames > 150, "lcm-logger recorded {frames} depth frames");

    // 2. lcm-logplayer plays it to a fresh bridge that keeps its own field log.
    let log = first.dir.join("fresh.lcmlog");
    let fresh = Rig::new(
        "logplayer",
        29,
        &format!("route_dir = {route:?}\n[log]\nenabled = true\nfile = {log:?}\n"),
    );
    let mut bridge = Kill(fresh.bridge());
    wait_running(&fresh, Duration::from_secs(30));
    let played = Command::new("lcm-logplayer")
        .arg(format!("--lcm-url={}", rig_url(&fresh)))
        .arg(&recorded)
        .status()
        .unwrap();
    assert!(played.success());
    std::thread::sleep(Duration::from_millis(500));
    let status = terminate(&mut bridge.0).expect("the bridge exits on SIGTERM");
    assert!(status.success(), "{}", fresh.logs());

    // Every replayed frame reached it, and it planned on every one from its first
    // candidates on.
    let (mine, truncated) = read_log(&log);
    assert_eq!(truncated, 0, "closed cleanly");
    assert_eq!(count(&mine, "SEMGEONAV_DEPTH"), frames, "{}", fresh.logs());
    use semgeonav_bridge::msgs::{LcmMessage, LoopEvent, LoopStep, SemanticOp};
    let (mut seen_candidates, mut planned, mut unplanned) = (false, 0, 0);
    for (channel, _, data) in &mine {
        if channel != semgeonav_bridge::runtime::LOOP_CHANNEL {
            continue;
        }
        let step = LoopStep::decode(data).unwrap();
        seen_candidates |= step.events.iter().any(|e| e.kind == LoopEvent::CANDIDATES);
        if step.depth_utime != 0 && seen_candidates {
            if step.selected >= 0 {
                planned += 1;
            } else {
                unplanned += 1;
            }
        }
    }
    eprintln!("{frames} frames played: {planned} planned on, {unplanned} not");
    assert!(
        planned > frames - 30,
        "{planned} of {frames}\n{}",
        fresh.logs()
    );
    assert_eq!(unplanned, 0, "{}", fresh.logs());
    // The route of semantic.route_dir, followed from the start, is in the log once with its
    // nodes (a replay recomputing the candidates follows it too).
    let nodes = semgeonav_bridge::route::Route::load(
        &route,
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap()
    .nodes
    .len();
    let routes: Vec<SemanticOp> = mine
        .iter()
        .filter(|(channel, ..)| channel == semgeonav_bridge::runtime::SEMANTIC_CHANNEL)
        .map(|(_, _, data)| SemanticOp::decode(data).unwrap())
        .filter(|op| op.kind == SemanticOp::ROUTE)
        .collect();
    assert_eq!(routes.len(), 1, "{}", fresh.logs());
    assert_eq!(routes[0].images.len(), nodes);
    assert_eq!(routes[0].text, route.file_name().unwrap().to_string_lossy());

    // Python's lcm.EventLog reads the bridge's own log, every message decoded by the classes
    // lcm-gen generates from bridge/lcm (matched by fingerprint).
    let classes = first.dir.join("lcmtypes");
    std::fs::create_dir_all(&classes).unwrap();
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/lcm");
    let files: Vec<PathBuf> = std::fs::read_dir(&lcm_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        .collect();
    let gen_out = Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(&classes)
        .args(&files)
        .output()
        .unwrap();
    assert!(
        gen_out.status.success(),
        "{}",
        String::from_utf8_lossy(&gen_out.stderr)
    );
    let script = format!(
        "import sys, collections, inspect\n\
         sys.path.insert(0, {classes:?})\n\
         import lcm, semgeonav\n\
         types = {{c._get_packed_fingerprint(): c for _, c in inspect.getmembers(semgeonav, inspect.isclass)}}\n\
         counts = collections.Counter()\n\
         for e in lcm.EventLog({log:?}, 'r'):\n\
         \x20   msg = types[e.data[:8]].decode(e.data)\n\
         \x20   counts[(e.channel, type(msg).__name__)] += 1\n\
         for (ch, t), n in sorted(counts.items()):\n\
         \x20   print(ch, t, n)\n",
        classes = classes.display().to_string(),
        log = log.display().to_string()
    );
    let decoded = python_run(&script);
    eprintln!("{decoded}");
    let per_channel: Vec<(String, String, usize)> = decoded
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f[0].to_owned(), f[1].to_owned(), f[2].parse().unwrap())
        })
        .collect();
    let total: usize = per_channel.iter().map(|c| c.2).sum();
    assert_eq!(total, mine.len(), "every event decoded");
    for (channel, ty) in [
        ("SEMGEONAV_DEPTH", "depth_image_t"),
        ("SEMGEONAV_RGB", "rgb_image_t"),
        ("SEMGEONAV_STATE", "robot_state_t"),
        ("SEMGEONAV_COMMAND", "velocity_command_t"),
        ("SEMGEONAV_TELEMETRY", "telemetry_t"),
        ("SEMGEONAV_LOOP", "loop_step_t"),
        ("SEMGEONAV_LOG_INFO", "log_info_t"),
    ] {
        let n = per_channel.iter().find(|c| c.0 == channel).map_or(0, |c| {
            assert_eq!(c.1, ty, "{channel}");
            c.2
        });
        assert_eq!(n, count(&mine, channel), "{channel}");
        assert!(n > 0, "{channel}");
    }
    let _ = std::fs::remove_dir_all(&route);
    let _ = std::fs::remove_file(&recorded);
}
