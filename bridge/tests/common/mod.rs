//! Shared by the interop tests: a child process that speaks line by line (a Python script or
//! a C peer), the distinctive Go2 states the Cyclone peers publish, small helpers, and a
//! candidate source for runtime tests.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ffi::OsStr;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use semgeonav_bridge::transport::go2::{
    BmsState, FixedBytes, ImuState, LowState, MotorState, PathPoint, SportModeState, TimeSpec,
};

/// `SEMGEONAV_PYTHON`, else the set-up's venv.
pub fn python_interpreter() -> PathBuf {
    if let Some(p) = std::env::var_os("SEMGEONAV_PYTHON") {
        return PathBuf::from(p);
    }
    let home = std::env::var_os("HOME").expect("HOME or SEMGEONAV_PYTHON must be set");
    PathBuf::from(home).join(".cache/semgeonav/venv/bin/python")
}

/// Runs `python -c script` to its end; its stdout. Fails the test, with both outputs, when
/// the script does not succeed.
pub fn run_script(script: &str) -> String {
    let out = Command::new(python_interpreter())
        .arg("-c")
        .arg(script)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// A child process that speaks line by line (a Python script or a C peer): killed on drop
/// (so a failing test never leaves it behind).
pub struct Python {
    name: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    /// Every stdout line read so far.
    pub stdout: Vec<String>,
    stderr: Option<JoinHandle<String>>,
}

impl Python {
    /// Starts `bridge/tests/python/<script>` with `args`.
    pub fn spawn(script: &str, args: &[&OsStr]) -> Self {
        let python = python_interpreter();
        let mut cmd = Command::new(&python);
        cmd.arg(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/python")
                .join(script),
        )
        .args(args)
        .env("PYTHONUNBUFFERED", "1");
        Self::start(cmd, script)
    }

    /// Starts the program `exe` with `args` and the environment variables `env`.
    pub fn program(exe: &Path, args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut cmd = Command::new(exe);
        cmd.args(args);
        for (k, v) in env {
            cmd.env(k, v);
        }
        let name = exe.file_name().map_or_else(
            || exe.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        Self::start(cmd, &name)
    }

    fn start(mut cmd: Command, name: &str) -> Self {
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let stdout = child.stdout.take().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        Self {
            name: name.to_owned(),
            stdin: child.stdin.take(),
            child,
            lines,
            stdout: Vec::new(),
            stderr: Some(stderr),
        }
    }

    /// Kills the child and panics with its output.
    pub fn fail(&mut self, why: &str) -> ! {
        let _ = self.child.kill();
        let status = self.child.wait();
        let stderr = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        while let Ok(line) = self.lines.try_recv() {
            self.stdout.push(line);
        }
        panic!(
            "{why}\n{} exit: {status:?}\n--- stdout ---\n{}\n--- stderr ---\n{stderr}",
            self.name,
            self.stdout.join("\n")
        );
    }

    /// Fails if the child has exited.
    pub fn check_alive(&mut self) {
        if let Ok(Some(status)) = self.child.try_wait() {
            let name = self.name.clone();
            self.fail(&format!("{name} exited early ({status})"));
        }
    }

    /// The next stdout line starting with `prefix` (earlier lines are kept for the report).
    pub fn line_starting(&mut self, prefix: &str, until: Instant) -> String {
        loop {
            match self.lines.recv_timeout(Duration::from_millis(50)) {
                Ok(line) => {
                    self.stdout.push(line.clone());
                    if line.starts_with(prefix) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => self.check_alive(),
                Err(RecvTimeoutError::Disconnected) => {
                    let name = self.name.clone();
                    self.fail(&format!("{name} closed stdout before {prefix:?}"))
                }
            }
            if Instant::now() > until {
                let name = self.name.clone();
                self.fail(&format!("no {prefix:?} line from {name} in time"));
            }
        }
    }

    /// Waits for the stdout line `want` exactly.
    pub fn wait_for_line(&mut self, want: &str, until: Instant) {
        while self.line_starting(want, until) != want {}
    }

    /// Writes one line to the child's stdin.
    pub fn send_line(&mut self, line: &str) {
        let stdin = self.stdin.as_mut().unwrap();
        if let Err(e) = writeln!(stdin, "{line}").and_then(|()| stdin.flush()) {
            let name = self.name.clone();
            self.fail(&format!("cannot write to {name}: {e}"));
        }
    }

    /// Closes stdin (the child's signal to stop), waits, bounded, for a clean exit, and
    /// collects the rest of its stdout.
    pub fn finish(&mut self, until: Instant) {
        drop(self.stdin.take());
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) if status.success() => break,
                Ok(Some(status)) => {
                    let name = self.name.clone();
                    self.fail(&format!("{name} failed ({status})"))
                }
                Ok(None) if Instant::now() > until => {
                    let name = self.name.clone();
                    self.fail(&format!("{name} did not exit"))
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => self.fail(&format!("waiting for Python: {e}")),
            }
        }
        if let Some(h) = self.stderr.take() {
            let stderr = h.join().unwrap_or_default();
            if !stderr.trim().is_empty() {
                eprintln!("{} stderr:\n{stderr}", self.name);
            }
        }
        // The stdout thread ends with the child: collect every line.
        while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
            self.stdout.push(line);
        }
    }
}

impl Drop for Python {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Polls `f` every 2 ms until it gives `Some` or `until` passes.
pub fn poll<T>(until: Instant, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() > until {
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// A fresh, empty `semgeonav-{what}-{pid}` directory under the system's temporary one.
pub fn scratch(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("semgeonav-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Lower-case hexadecimal.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes of lower-case hexadecimal.
pub fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

/// Loopback only, for Cyclone DDS peers (`CYCLONEDDS_URI`): the interface "lo" (multicast
/// forced on, the test namespace routes 224.0.0.0/4 there), plus unicast discovery to
/// 127.0.0.1 at the well-known ports.
pub const CYCLONE_CONFIG: &str = r#"<?xml version="1.0" encoding="UTF-8" ?>
<CycloneDDS>
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" multicast="true"/>
      </Interfaces>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>"#;

/// The operator key of the runtime tests.
pub const KEY: semgeonav_bridge::safety::auth::OperatorKey =
    semgeonav_bridge::safety::auth::OperatorKey::from_bytes([0x5a; 32]);

/// The small depth camera of the ROS 2 runtime tests and their peers (ros2_cyclone.py too).
pub use semgeonav_hil::sim::render::SMALL_CAMERA;

/// A bridge on `memq://` that needs no START, with [`SMALL_CAMERA`], every sensor stream
/// from ROS 2 and Twist commands out, on DDS domain `domain` over loopback.
pub fn ros2_config(domain: u16) -> semgeonav_bridge::config::BridgeConfig {
    use semgeonav_bridge::config::{BridgeConfig, InputSource, InputsConfig, LinkKind};
    let mut cfg = BridgeConfig::default();
    cfg.lcm.url = "memq://".into();
    cfg.runtime.require_start = false;
    cfg.planner.camera.intrinsics = SMALL_CAMERA;
    cfg.inputs = InputsConfig {
        depth: InputSource::Ros2,
        rgb: InputSource::Ros2,
        state: InputSource::Ros2,
    };
    cfg.robot.link = LinkKind::Ros2;
    cfg.ros2.domain_id = domain;
    cfg.ros2.networks = vec!["lo".into()];
    cfg
}

/// Eight straight candidates, no RGB needed.
pub struct Straight;

impl semgeonav_core::semantic::source::CandidateSource for Straight {
    fn name(&self) -> &str {
        "straight"
    }
    fn needs_rgb(&self) -> bool {
        false
    }
    fn reset(&mut self, _seed: u64) {}
    fn propose(
        &mut self,
        _obs: &semgeonav_core::semantic::source::Observation<'_>,
    ) -> Result<
        Vec<semgeonav_core::planner::Trajectory>,
        semgeonav_core::semantic::source::SourceError,
    > {
        Ok((0..8)
            .map(|k| {
                (1..=8)
                    .map(|j| semgeonav_core::Vec2::new(0.2 * j as f64, 0.01 * (k as f64 - 3.5)))
                    .collect()
            })
            .collect())
    }
}

/// The state `go2_cyclone.py` publishes (every float exact in f32, no negative zero, so
/// the bytes agree too).
pub fn cyclone_state() -> SportModeState {
    SportModeState {
        stamp: TimeSpec {
            sec: 1_700_000_123,
            nanosec: 987_654_321,
        },
        error_code: 0xcafe_f00d,
        imu_state: ImuState {
            quaternion: [0.5, -0.5, 0.25, 0.75],
            gyroscope: [0.0625, -0.125, 0.1875],
            accelerometer: [0.25, 0.5, 9.75],
            rpy: [0.125, -0.25, 1.5],
            temperature: 41,
        },
        mode: 3,
        progress: 0.75,
        gait_type: 1,
        foot_raise_height: 0.09375,
        position: [1.25, -2.5, 0.3125],
        body_height: 0.28125,
        velocity: [0.375, -0.125, 0.0625],
        yaw_speed: -0.375,
        range_obstacle: [1.0, 2.0, 3.0, 4.0],
        foot_force: [10, -20, 30, -40],
        foot_position_body: std::array::from_fn(|i| i as f32 * 0.25),
        foot_speed_body: std::array::from_fn(|i| -(i as f32 + 1.0) * 0.5),
        path_point: std::array::from_fn(|k| {
            let k = k as f32;
            PathPoint {
                t_from_start: k * 0.5,
                x: k,
                y: -(k + 1.0),
                yaw: k * 0.25,
                vx: 0.5 + k,
                vy: -0.5 - k,
                vyaw: k * 0.125,
            }
        }),
    }
}

/// The low-level state `go2_cyclone.py` publishes (`distinctive_low_state`).
pub fn cyclone_low_state() -> LowState {
    let mut motors = [MotorState::default(); 20];
    for (k, m) in motors.iter_mut().enumerate() {
        let f = k as f32;
        *m = MotorState {
            mode: 1,
            q: f * 0.125,
            dq: 0.0 - f * 0.25, // no negative zero (Python writes 0.0)
            ddq: 0.0,
            tau_est: f * 0.5,
            q_raw: f * 0.125,
            dq_raw: 0.0,
            ddq_raw: 0.0,
            temperature: 30 + k as u8,
            lost: k as u32,
            reserve: [0, k as u32],
        };
    }
    let mut cells = [0u16; 15];
    for (k, c) in cells.iter_mut().enumerate() {
        *c = 3700 + k as u16;
    }
    let mut remote = [0u8; 40];
    for (k, b) in remote.iter_mut().enumerate() {
        *b = k as u8;
    }
    LowState {
        head: [0xFE, 0xEF],
        level_flag: 0xFF,
        frame_reserve: 0,
        sn: [11, 22],
        version: [33, 44],
        bandwidth: 0x3A4B,
        imu_state: ImuState {
            quaternion: [1.0, 0.0, 0.0, 0.0],
            gyroscope: [0.5, 0.25, -0.125],
            accelerometer: [0.0, 0.0, 9.75],
            rpy: [0.0, 0.0, 0.5],
            temperature: 38,
        },
        motor_state: motors,
        bms_state: BmsState {
            version_high: 1,
            version_low: 2,
            status: 8,
            soc: 67,
            current: -5250,
            cycle: 42,
            bq_ntc: [31, 32],
            mcu_ntc: [33, 34],
            cell_vol: cells,
        },
        foot_force: [101, 102, -103, 104],
        foot_force_est: [1, 2, 3, 4],
        tick: 123_456,
        wireless_remote: FixedBytes(remote),
        bit_flag: 0x36,
        adc_reel: 0.75,
        temperature_ntc1: 45,
        temperature_ntc2: 46,
        power_v: 28.75,
        power_a: -5.25,
        fan_frequency: [1000, 2000, 3000, 4000],
        reserve: 7,
        crc: 0xDEAD_BEEF,
    }
}
