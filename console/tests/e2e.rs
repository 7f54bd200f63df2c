//! End to end: the console binary runs in tmux against `semgeonav-hil sim` (the bridge
//! and the simulated robot in one process) over liblcm's UDP multicast on loopback, and the
//! test drives it with keys as an operator would: pick the simulator's goal image, start,
//! watch the robot move in telemetry, e-stop, and see the bridge stop it.
//!
//! Needs tmux (`scripts/setup.sh` installs it) and the `semgeonav-hil` binary next to
//! this test's (any workspace build makes it; `SEMGEONAV_HIL` names another). The test
//! command runs the suite in a private network namespace with multicast routed on `lo`;
//! the test uses a multicast port of its own. Every wait has a timeout.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

const CONSOLE: &str = env!("CARGO_BIN_EXE_semgeonav-console");
const SESSION: &str = "e2e";

fn hil_binary() -> PathBuf {
    semgeonav_hil::bins::sibling_binary("semgeonav-hil", "SEMGEONAV_HIL").unwrap()
}

struct Rig {
    dir: PathBuf,
    socket: PathBuf,
    sim: Option<Child>,
}

impl Rig {
    /// A scratch folder and a tmux server of test `name`'s own.
    fn new(name: &str) -> Self {
        let tmux = Command::new("tmux").arg("-V").output();
        assert!(
            tmux.is_ok_and(|o| o.status.success()),
            "tmux is needed for this test (scripts/setup.sh installs it)"
        );
        let dir =
            std::env::temp_dir().join(format!("semgeonav-console-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("goals")).unwrap();
        let socket = dir.join("tmux.sock");
        Self {
            dir,
            socket,
            sim: None,
        }
    }

    /// Runs `command` (the console, then a marker with its exit status) in a detached tmux
    /// session of `width` x `height` cells.
    fn start_console(&self, width: u16, height: u16, command: &str) {
        let (w, h) = (width.to_string(), height.to_string());
        let out = self.tmux(&[
            "new-session",
            "-d",
            "-x",
            &w,
            "-y",
            &h,
            "-s",
            SESSION,
            command,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    fn tmux(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .arg("-f")
            .arg("/dev/null")
            .arg("-S")
            .arg(&self.socket)
            .args(args)
            .env_remove("TMUX")
            .env_remove("LCM_DEFAULT_URL")
            .output()
            .unwrap()
    }

    fn screen(&self) -> String {
        let out = self.tmux(&["capture-pane", "-p", "-t", SESSION]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", SESSION];
        args.extend_from_slice(keys);
        let out = self.tmux(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    fn log(&self, name: &str) -> String {
        let text = std::fs::read_to_string(self.dir.join(name)).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(30)..].join("\n")
    }

    /// Polls the screen until `done` holds; panics with the screen and the logs after
    /// `timeout`.
    fn wait_for(&self, what: &str, timeout: Duration, done: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let s = self.screen();
            if done(&s) {
                return s;
            }
            if Instant::now() > deadline {
                panic!(
                    "timed out waiting for {what}; screen:\n{s}\n--- sim.log\n{}",
                    self.log("sim.log")
                );
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.tmux(&["kill-server"]);
        if let Some(mut sim) = self.sim.take() {
            let _ = sim.kill();
            let _ = sim.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The odometry pose on the Status view's `pose` line.
fn pose(screen: &str) -> Option<(f64, f64)> {
    let line = screen.lines().find(|l| l.contains("pose "))?;
    let mut words = line.split_whitespace();
    words.find(|w| *w == "x")?;
    let x = words.next()?.parse().ok()?;
    words.find(|w| *w == "y")?;
    let y = words.next()?.parse().ok()?;
    Some((x, y))
}

/// The header's state word (IDLE, RUNNING, STOPPED, E-STOP).
fn state(screen: &str) -> Option<&str> {
    let header = screen.lines().next()?;
    header.split('|').nth(1).map(str::trim)
}

#[test]
fn operator_picks_the_goal_starts_sees_the_robot_move_and_estops() {
    let mut rig = Rig::new("e2e");
    let port = 24100 + (std::process::id() % 800) as u16;
    let url = format!("udpm://239.255.76.67:{port}?ttl=0");
    let goals = rig.dir.join("goals");
    // The operator key the console signs START and the goal with, and the bridge checks.
    let key = rig.dir.join("operator.key");
    semgeonav_bridge::safety::auth::OperatorKey::generate()
        .unwrap()
        .write_new(&key)
        .unwrap();

    let sim = Command::new(hil_binary())
        .args(["sim", "--scenario", "free", "--seed", "1000"])
        .args([
            "--time-limit",
            "300",
            "--quiet",
            "--json",
            "--wait-operator",
        ])
        .arg("--lcm-url")
        .arg(&url)
        .arg("--goal-dir")
        .arg(&goals)
        .arg("--operator-key")
        .arg(&key)
        .env_remove("LCM_DEFAULT_URL")
        .stdout(std::fs::File::create(rig.dir.join("sim.json")).unwrap())
        .stderr(std::fs::File::create(rig.dir.join("sim.log")).unwrap())
        .spawn()
        .unwrap();
    rig.sim = Some(sim);
    let deadline = Instant::now() + Duration::from_secs(60);
    while !goals.join("goal.png").is_file() {
        assert!(
            Instant::now() < deadline,
            "the simulator wrote no goal image: {}",
            rig.log("sim.log")
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    let command = format!(
        "{CONSOLE} --lcm-url '{url}' --goal-dir '{}' --source console@e2e \
         --operator-key '{}'; echo CONSOLE-EXITED $?; sleep 600",
        goals.display(),
        key.display()
    );
    rig.start_console(100, 30, &command);
    let long = Duration::from_secs(60);

    // Telemetry arrives: the bridge waits for the operator's goal and START.
    let s = rig.wait_for("telemetry", long, |s| state(s) == Some("IDLE"));
    assert!(!s.contains("NO TELEMETRY"), "{s}");
    rig.wait_for("the stop reasons", long, |s| {
        s.contains("operator stop") && s.contains("no goal")
    });

    // Pick the simulator's goal image and send it.
    rig.keys(&["6"]);
    rig.wait_for("the goal picker", long, |s| {
        s.contains("goal.png 160x120 RGB") && s.contains("Enter sends it")
    });
    rig.keys(&["Enter"]);
    rig.wait_for("the bridge to take the goal", long, |s| {
        s.contains("taken by the bridge")
    });

    // Start, and watch the robot move in telemetry.
    rig.keys(&["1"]);
    rig.wait_for("the status view", long, |s| pose(s).is_some());
    rig.keys(&["s"]);
    let s = rig.wait_for("running", long, |s| state(s) == Some("RUNNING"));
    let start = pose(&s).unwrap();
    rig.wait_for("the robot to move 0.3 m", long, |s| {
        pose(s).is_some_and(|(x, y)| (x - start.0).hypot(y - start.1) > 0.3)
    });

    // E-stop: acknowledged on screen, the bridge in E-STOP, commands zero.
    rig.keys(&["Space"]);
    let s = rig.wait_for("the e-stop acknowledgement", long, |s| {
        s.contains("E-STOP ACKNOWLEDGED") && state(s) == Some("E-STOP")
    });
    assert!(s.contains("latched   e-stop"), "{s}");
    rig.wait_for("zero commands", long, |s| {
        s.contains("+0.00 m/s +0.00 rad/s")
    });
    // The robot comes to rest: the pose stops changing.
    let deadline = Instant::now() + long;
    let mut last = pose(&rig.screen());
    loop {
        std::thread::sleep(Duration::from_millis(700));
        let now = pose(&rig.screen());
        if now.is_some() && now == last {
            break;
        }
        assert!(Instant::now() < deadline, "the robot kept moving: {now:?}");
        last = now;
    }

    // Quit: the console exits cleanly and gives the terminal back.
    rig.keys(&["q"]);
    rig.wait_for("the quit question", long, |s| {
        s.contains("Quit the console?")
    });
    rig.keys(&["y"]);
    rig.wait_for("the console to exit", long, |s| {
        s.contains("CONSOLE-EXITED 0")
    });
    let alt = rig.tmux(&["display-message", "-p", "-t", SESSION, "#{alternate_on}"]);
    assert_eq!(
        String::from_utf8_lossy(&alt.stdout).trim(),
        "0",
        "alternate screen left"
    );

    // The simulator's own account: the robot moved, did not collide, and was e-stopped by
    // this console.
    let mut sim = rig.sim.take().unwrap();
    let pid = sim.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let deadline = Instant::now() + long;
    while sim.try_wait().unwrap().is_none() {
        assert!(
            Instant::now() < deadline,
            "the simulator did not exit on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rig.dir.join("sim.json")).unwrap())
            .unwrap_or_else(|e| panic!("{e}: {}", rig.log("sim.log")));
    assert_eq!(report["sim"]["collided"], false, "{report:#}");
    assert!(
        report["sim"]["path_length_m"].as_f64().unwrap() > 0.3,
        "{report:#}"
    );
    let stops = report["bridge"]["stops"].to_string();
    assert!(stops.contains("e-stop"), "{report:#}");
    assert!(
        rig.log("sim.log").contains("console@e2e"),
        "{}",
        rig.log("sim.log")
    );
}

#[test]
fn a_silent_bridge_shows_no_telemetry_and_sigterm_restores_the_terminal() {
    let rig = Rig::new("silent");
    let port = 24100 + (std::process::id() % 800) as u16 + 1000;
    let command = format!(
        "{CONSOLE} --lcm-url 'udpm://239.255.76.67:{port}?ttl=0'; echo CONSOLE-EXITED $?; sleep 600"
    );
    rig.start_console(80, 24, &command);
    let long = Duration::from_secs(30);
    rig.wait_for("no telemetry with its age", long, |s| {
        s.contains("NO TELEMETRY YET") && s.contains("SINCE START")
    });
    let alt = rig.tmux(&["display-message", "-p", "-t", SESSION, "#{alternate_on}"]);
    assert_eq!(
        String::from_utf8_lossy(&alt.stdout).trim(),
        "1",
        "alternate screen in use"
    );
    // The console is the pane shell's child.
    let shell = rig.tmux(&["display-message", "-p", "-t", SESSION, "#{pane_pid}"]);
    let shell = String::from_utf8_lossy(&shell.stdout).trim().to_owned();
    let children = std::fs::read_to_string(format!("/proc/{shell}/task/{shell}/children")).unwrap();
    let console = children.split_whitespace().next().unwrap().to_owned();
    assert!(
        Command::new("kill")
            .args(["-TERM", &console])
            .status()
            .unwrap()
            .success()
    );
    rig.wait_for("the console to exit", long, |s| {
        s.contains("CONSOLE-EXITED 0")
    });
    let alt = rig.tmux(&["display-message", "-p", "-t", SESSION, "#{alternate_on}"]);
    assert_eq!(
        String::from_utf8_lossy(&alt.stdout).trim(),
        "0",
        "alternate screen left"
    );
}
