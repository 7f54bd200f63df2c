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
//!
//! | module | what it drives |
//! |---|---|
//! | [`driving`] | the goal over LCM; malformed packets, a covered camera, a wrong mount, a flood, a stalled depth stream |
//! | [`service`] | configuration errors, systemd readiness and watchdog, a corrupt model, `check-config`, stops when start-up fails |
//! | [`operator`] | START, STOP and the latched ESTOP, signed and unsigned |
//! | [`recording`] | a dataset, a route and a route goal, recorded live |
//! | [`go2`] | the mocked Go2: stand-up, Move and StopMove, e-stop, silent state, a lying Go2, lossy links, battery, motors, its front camera |
//! | [`sandbox`] | the shipped systemd unit's sandbox around the robot configuration |
//! | [`ros2`] | the robot over ROS 2 topics |
//! | [`field_log`] | field logs of a live bridge |
//!
//! This file holds what they share: the rig (a scratch folder and a configuration on a
//! multicast port of the test's own), process helpers and the summary checks.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use semgeonav_bridge::msgs::Telemetry;
use semgeonav_bridge::safety::auth::OperatorKey;
use serde_json::Value;

#[path = "../common/mod.rs"]
mod common;

mod driving;
mod field_log;
mod go2;
mod operator;
mod recording;
mod ros2;
mod sandbox;
mod service;

/// The simulated robot and the mocked Go2.
const HIL: &str = env!("CARGO_BIN_EXE_semgeonav-hil");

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

    /// The bridge of this rig moves only after an operator START (`runtime.require_start`).
    fn require_start(&self) {
        let text = std::fs::read_to_string(&self.config)
            .unwrap()
            .replace("require_start = false", "require_start = true");
        std::fs::write(&self.config, text).unwrap();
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

/// A stop-reason bit of telemetry_t as the JSON summaries carry it.
fn stop_bit(bit: i32) -> i64 {
    i64::from(bit)
}
