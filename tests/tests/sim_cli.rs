//! The main job's path: `semgeonav-hil sim` runs the runtime and the simulated robot in
//! one process over liblcm's in-process provider (`memq://`, no network at all).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

/// `semgeonav-hil sim ARGS --quiet --json` in process: its summary and its stderr, after
/// checking it exited 0.
fn sim<I, S>(args: I) -> (serde_json::Value, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .arg("sim")
        .args(args)
        .args(["--quiet", "--json"])
        .env_remove("LCM_DEFAULT_URL")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}\n{stderr}"));
    (v, stderr)
}

#[test]
fn sim_runs_the_runtime_against_the_simulator_in_process() {
    let (v, stderr) = sim([
        "--scenario",
        "single",
        "--seed",
        "1000",
        "--time-limit",
        "6",
    ]);
    assert!(
        stderr.contains("candidates: learned model"),
        "the shipped model is used and said so: {stderr}"
    );
    let sim = &v["sim"];
    let bridge = &v["bridge"];
    assert_eq!(sim["collided"], false, "{v:#}");
    assert_eq!(
        sim["timed_out"], true,
        "6 s is too short for the goal: {v:#}"
    );
    assert!(sim["path_length_m"].as_f64().unwrap() > 1.5, "{v:#}");
    assert!(sim["max_abs_v"].as_f64().unwrap() <= 0.4 + 1e-9);
    assert!(sim["max_abs_w"].as_f64().unwrap() <= 0.8 + 1e-9);
    assert_eq!(bridge["planner_errors"], 0, "{v:#}");
    assert!(bridge["frames_planned"].as_u64().unwrap() > 60, "{v:#}");
    assert!(bridge["semantic_cycles"].as_u64().unwrap() > 10, "{v:#}");
    assert_eq!(bridge["malformed"], serde_json::json!([0, 0, 0, 0, 0, 0]));
}

/// Square to a flat wall inside the zone where the camera sees no floor, with D435-like depth
/// noise (the wall's depths spread over about 10 mm, under the depth check's 20 mm): the
/// planner holds the robot off the wall, it turns away and drives to the goal behind it,
/// and no depth-blind stop ever holds it.
#[test]
fn a_robot_square_to_a_wall_turns_away_and_goes_on() {
    let world = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/worlds/wall-ahead.toml");
    let (v, stderr) = sim([
        OsStr::new("--world"),
        world.as_os_str(),
        OsStr::new("--oracle"),
        OsStr::new("--depth-noise"),
        OsStr::new("0.004"),
        OsStr::new("--time-limit"),
        OsStr::new("40"),
    ]);
    let sim = &v["sim"];
    let stops: Vec<String> = serde_json::from_value(v["bridge"]["stops"].clone()).unwrap();
    assert!(
        !stops.iter().any(|s| s.contains("depth blind")),
        "a depth-blind stop at the wall: {stops:?}\n{stderr}"
    );
    assert_eq!(sim["collided"], false, "{v:#}");
    // Never nearer the wall than where it started (0.55 m of clearance).
    assert!(sim["min_clearance_m"].as_f64().unwrap() > 0.45, "{v:#}");
    assert_eq!(sim["success"], true, "{v:#}\n{stderr}");
    assert!(sim["path_length_m"].as_f64().unwrap() > 2.5, "{v:#}");
    assert!(
        sim["max_abs_v"].as_f64().unwrap() > 0.3,
        "it drove on: {v:#}"
    );
}

#[test]
fn sim_names_a_bad_scenario_file() {
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args(["sim", "--world", "/nonexistent/world.toml", "--quiet"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("/nonexistent/world.toml"), "{stderr}");
}

#[test]
fn sim_waits_for_the_operator_and_writes_the_goal_image_for_a_picker() {
    let dir = std::env::temp_dir().join(format!("semgeonav-goal-dir-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let key = dir.join("operator.key");
    semgeonav_bridge::safety::auth::OperatorKey::generate()
        .unwrap()
        .write_new(&key)
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args([
            "sim",
            "--scenario",
            "free",
            "--seed",
            "1000",
            "--time-limit",
            "2",
        ])
        .args(["--quiet", "--json", "--wait-operator", "--goal-dir"])
        .arg(&dir)
        .arg("--operator-key")
        .arg(&key)
        .env_remove("LCM_DEFAULT_URL")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Nobody sent START or a goal: the robot never moved.
    assert_eq!(v["sim"]["max_abs_v"], 0.0, "{v:#}");
    assert!(v["sim"]["path_length_m"].as_f64().unwrap() < 1e-6, "{v:#}");
    assert!(v["sim"]["commands"].as_u64().unwrap() > 10, "{v:#}");
    let reasons = v["sim"]["last_command"][1].as_i64().unwrap();
    assert_ne!(
        reasons & i64::from(semgeonav_bridge::msgs::Telemetry::STOP_OPERATOR),
        0,
        "stopped for the operator: {v:#}"
    );
    let goal = semgeonav_bridge::png_io::read_png_rgb(
        &dir.join("goal.png"),
        semgeonav_bridge::convert::SIZE_LIMIT,
    )
    .unwrap();
    assert_eq!(
        (goal.width, goal.height),
        (160, 120),
        "the renderer's RGB size"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `script` in a network namespace of its own with a LAN-like interface: one end of a
/// veth pair whose other end stays in the same namespace, with a documentation address (it
/// reaches nothing). That is what a double sees on a robot's LAN.
fn in_a_namespace_with_a_lan(script: &str) -> std::process::Output {
    Command::new("unshare")
        .args(["--net", "--", "bash", "-c"])
        .arg(format!(
            "set -e; ip link set lo up; ip link add lan0 type veth peer name lan1; \
             ip addr add 192.0.2.10/24 dev lan0; ip link set lan0 up; {script}"
        ))
        .output()
        .unwrap()
}

#[test]
fn the_doubles_refuse_a_network_that_could_reach_a_robot() {
    let hil = env!("CARGO_BIN_EXE_semgeonav-hil");
    let dir = std::env::temp_dir().join(format!("semgeonav-refuse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("bridge.toml");
    std::fs::write(
        &cfg,
        "[lcm]\nurl = \"udpm://239.255.76.67:7667?ttl=0\"\n[robot.go2]\nnetworks = []\n",
    )
    .unwrap();
    let cfg = cfg.display().to_string();
    for (cmd, setting) in [
        (format!("{hil} sim-robot --config {cfg}"), "lcm.url"),
        (
            format!("{hil} mock-go2 --config {cfg} --no-camera"),
            "robot.go2.networks",
        ),
        (
            format!("{hil} sim --quiet --lcm-url udpm://239.255.76.67:7667?ttl=0"),
            "--lcm-url",
        ),
    ] {
        let out = in_a_namespace_with_a_lan(&cmd);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd}: {stderr}");
        assert!(
            stderr.contains(setting)
                && stderr.contains("lan0 [192.0.2.10]")
                && stderr.contains("--allow-network"),
            "{cmd}: {stderr}"
        );
        assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    }
    // Loopback-only DDS is allowed even beside a LAN (the mock then runs until its time
    // limit: 0.5 s here).
    std::fs::write(
        dir.join("lo.toml"),
        "[lcm]\nurl = \"memq://\"\n[robot.go2]\nnetworks = [\"lo\"]\n",
    )
    .unwrap();
    let lo = dir.join("lo.toml").display().to_string();
    let out = in_a_namespace_with_a_lan(&format!(
        "{hil} mock-go2 --config {lo} --no-camera --time-limit 0.5"
    ));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bridge's own check: its LCM group routed to a LAN interface is refused, naming the
/// interface, unless `[lcm] allow_lan = true` (then a warning names it); a route to
/// loopback for the group passes.
#[test]
fn the_bridge_refuses_an_lcm_group_routed_to_the_lan_unless_allowed() {
    let dir = std::env::temp_dir().join(format!("semgeonav-lan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let key = dir.join("operator.key");
    semgeonav_bridge::safety::auth::OperatorKey::generate()
        .unwrap()
        .write_new(&key)
        .unwrap();
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let base = format!("[operator]\nkey_file = {key:?}\n[semantic]\nmodel_dir = {model:?}\n");
    let strict = dir.join("strict.toml");
    std::fs::write(&strict, format!("[lcm]\nallow_lan = false\n{base}")).unwrap();
    let lan = dir.join("lan.toml");
    std::fs::write(&lan, format!("[lcm]\nallow_lan = true\n{base}")).unwrap();
    let bridge = common::bridge_binary().display().to_string();
    let to_lan = "ip route add 224.0.0.0/4 dev lan0";
    let check = |route: &str, config: &std::path::Path| {
        in_a_namespace_with_a_lan(&format!(
            "{route}; {bridge} check-config {}",
            config.display()
        ))
    };
    let out = check(to_lan, &strict);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("routed to lan0") && stderr.contains("allow_lan = true"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    let out = check(to_lan, &lan);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("routed to lan0"), "a warning: {stderr}");
    let out = check(
        &format!("{to_lan}; ip link set lo multicast on; ip route add 239.255.76.67/32 dev lo"),
        &strict,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("routed"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `semgeonav-hil route` records a route that loads as one (and whose last node is at the
/// goal), with and without the obstacles; a bad spacing is refused in one line.
#[test]
fn route_records_a_loadable_route_to_the_goal() {
    use semgeonav_bridge::route::Route;
    let dir = std::env::temp_dir().join(format!("semgeonav-route-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for (name, extra) in [("clear", None), ("obstacles", Some("--with-obstacles"))] {
        let out_dir = dir.join(name);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"));
        cmd.args(["route", "--scenario", "single", "--seed", "1001", "--out"])
            .arg(&out_dir);
        if let Some(flag) = extra {
            cmd.arg(flag);
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let route = Route::load(&out_dir, semgeonav_bridge::convert::SIZE_LIMIT).unwrap();
        assert_eq!(v["nodes"].as_u64(), Some(route.nodes.len() as u64));
        assert_eq!(route.meta.poses.len(), route.nodes.len());
        let goal = (
            v["goal"][0].as_f64().unwrap(),
            v["goal"][1].as_f64().unwrap(),
        );
        let last = route.meta.poses.last().unwrap();
        let d = ((last[0] - goal.0).powi(2) + (last[1] - goal.1).powi(2)).sqrt();
        assert!(d < 0.3, "{name}: last node {d:.2} m from the goal");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args(["route", "--spacing-m", "0", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--spacing-m"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `sim --route`: the route is recorded first, then the learned model follows it through the
/// bridge's runtime (no goal image is sent), and the robot walks.
#[test]
fn sim_follows_a_route_through_the_runtime() {
    let (v, stderr) = sim([
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--route",
        "--time-limit",
        "6",
    ]);
    assert!(stderr.contains("following a route of"), "{stderr}");
    let (sim, bridge) = (&v["sim"], &v["bridge"]);
    assert_eq!(sim["collided"], false, "{v:#}");
    assert!(sim["path_length_m"].as_f64().unwrap() > 1.5, "{v:#}");
    assert!(bridge["semantic_cycles"].as_u64().unwrap() > 10, "{v:#}");
    assert_eq!(bridge["refused"][4], 0, "no goal was sent: {v:#}");
    // --route needs the learned model.
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args(["sim", "--route", "--oracle", "--quiet"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("--route needs"),
        "{stderr}"
    );
}

/// `semgeonav-bridge replay` with `args`, its JSON report.
fn replay(log: &Path, args: &[&str]) -> serde_json::Value {
    let out = Command::new(common::bridge_binary())
        .arg("replay")
        .arg(log)
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "replay {args:?}: {stderr}");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"))
}

#[test]
fn the_main_jobs_log_replays_with_no_difference_and_raw_mode_differs() {
    let dir = common::scratch("main-job-log");
    let log = dir.join("main.lcmlog");
    // The main job as scripts/demo.sh runs it, with its field log.
    let (v, _) = sim([
        OsStr::new("--scenario"),
        OsStr::new("multi"),
        OsStr::new("--route"),
        OsStr::new("--route-clear"),
        OsStr::new("--log"),
        log.as_os_str(),
    ]);
    let summary = &v["bridge"]["log"];
    assert_eq!(summary["path"], log.display().to_string(), "{v:#}");
    assert_eq!(summary["dropped"], 0, "{v:#}");
    let planned = v["bridge"]["frames_planned"].as_u64().unwrap();
    assert!(planned > 300, "{v:#}");

    // Its own configuration and model: the same commands on every frame.
    let same = replay(&log, &[]);
    eprintln!(
        "replay: {} frames, {} differ, {} commands, {:.2} s of log in {:.2} s",
        same["frames"],
        same["frames_differing"],
        same["commands_replayed"],
        same["duration_s"],
        same["wall_s"]
    );
    assert_eq!(same["config"], "recorded");
    assert!(same["frames"].as_u64().unwrap() >= planned, "{same:#}");
    assert_eq!(same["frames_differing"], 0, "{same:#}");
    assert_eq!(same["max_dv"], 0.0);
    assert_eq!(same["max_dw"], 0.0);
    assert_eq!(same["commands_differing"], 0);
    assert_eq!(same["commands_recorded"], same["commands_replayed"]);
    assert_eq!(same["missing_depth"], 0);
    assert_eq!(
        same["commands_recorded"].as_u64(),
        v["bridge"]["commands"].as_u64(),
        "every command the run sent is in the log"
    );

    // Raw mode on the same inputs: the comparison sees the difference.
    let raw_log = dir.join("raw.lcmlog");
    let plots = dir.join("plots");
    let raw = replay(
        &log,
        &[
            "--mode",
            "raw",
            "--out",
            raw_log.to_str().unwrap(),
            "--plot",
            plots.to_str().unwrap(),
        ],
    );
    for name in ["map.png", "timeline.png"] {
        let png = std::fs::read(plots.join(name)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(png.len() > 10_000, "{name}: {} bytes", png.len());
    }
    assert_eq!(raw["plots"].as_array().unwrap().len(), 3);
    eprintln!(
        "raw: {} of {} frames differ, {} selections changed, max |dv| {} |dw| {}",
        raw["frames_differing"],
        raw["frames"],
        raw["selection_changed"],
        raw["max_dv"],
        raw["max_dw"]
    );
    assert_eq!(raw["mode"], "raw");
    assert_eq!(raw["recorded_mode"], "full");
    assert!(
        raw["frames_differing"].as_u64().unwrap() > raw["frames"].as_u64().unwrap() / 2,
        "{raw:#}"
    );
    assert!(raw["selection_changed"].as_u64().unwrap() > 0);
    assert!(raw["max_dw"].as_f64().unwrap() > 0.1);
    // What --out wrote is a field log of its own: raw mode, replaying to itself.
    let again = replay(&raw_log, &[]);
    assert_eq!(again["recorded_mode"], "raw");
    assert_eq!(again["frames_differing"], 0, "{again:#}");
    assert_eq!(again["commands_differing"], 0);
    assert_eq!(again["frames"], raw["frames"]);

    // A window of the run: the loop still runs from the start, only the window is compared.
    let window = replay(&log, &["--from", "5", "--to", "10"]);
    let frames = window["frames"].as_u64().unwrap();
    assert!((120..=180).contains(&frames), "{frames} frames in 5 s");
    assert_eq!(window["frames_differing"], 0);
    let list = window["frame_list"].as_array().unwrap();
    assert!(list.iter().all(|f| {
        let t = f["t_s"].as_f64().unwrap();
        (5.0..=10.0).contains(&t)
    }));

    // The candidates recomputed by the recorded model on the logged observations: the same
    // candidates, hence the same commands.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let model_arg = model.to_str().unwrap();
    let again = replay(&log, &["--recompute-candidates", "--model", model_arg]);
    let r = &again["recompute"];
    eprintln!("recomputed: {r}");
    assert_eq!(again["candidates"], "recomputed");
    let cycles = v["bridge"]["semantic_cycles"].as_u64().unwrap();
    assert_eq!(r["cycles"].as_u64(), Some(cycles), "{r:#}");
    assert!(r["replaced"].as_u64().unwrap() + 2 >= cycles, "{r:#}");
    assert_eq!(r["differing"], 0, "{r:#}");
    assert_eq!(r["kept"], 0, "{r:#}");
    assert_eq!(r["rgb_missing"], 0, "{r:#}");
    assert_eq!(r["rgb_ambiguous"], 0, "{r:#}");
    assert_eq!(r["ops_missing"], 0, "{r:#}");
    assert_eq!(again["frames_differing"], 0, "{again:#}");
    assert_eq!(again["commands_differing"], 0);
    assert_eq!(again["frames"], same["frames"]);
    // Another diffusion seed for the same model: other candidates, other commands.
    let mut cfg = recorded_config(&log);
    cfg.semantic.seed ^= 0x5eed;
    let cfg_path = dir.join("other-seed.toml");
    std::fs::write(&cfg_path, toml::to_string(&cfg).unwrap()).unwrap();
    let other = replay(
        &log,
        &[
            "--recompute-candidates",
            "--model",
            model_arg,
            "--config",
            cfg_path.to_str().unwrap(),
        ],
    );
    let r = &other["recompute"];
    eprintln!(
        "another seed: {} of {} frames differ; {r}",
        other["frames_differing"], other["frames"]
    );
    assert!(
        r["differing"].as_u64().unwrap() * 10 > r["replaced"].as_u64().unwrap() * 9,
        "{r:#}"
    );
    assert!(r["max_waypoint_diff_m"].as_f64().unwrap() > 0.05, "{r:#}");
    assert!(
        other["selection_changed"].as_u64().unwrap() > 0,
        "{other:#}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The configuration a field log recorded (its `log_info_t`).
fn recorded_config(log: &Path) -> semgeonav_bridge::config::BridgeConfig {
    use semgeonav_bridge::msgs::LcmMessage;
    let info = semgeonav_bridge::fieldlog::file::EventLogReader::open(log)
        .unwrap()
        .map(Result::unwrap)
        .find(|e| e.channel == semgeonav_bridge::fieldlog::INFO_CHANNEL)
        .unwrap();
    let info = semgeonav_bridge::msgs::LogInfo::decode(&info.data).unwrap();
    semgeonav_bridge::config::BridgeConfig::from_toml_str(&info.config).unwrap()
}

#[test]
fn a_log_location_that_cannot_be_written_leaves_the_bridge_commanding() {
    let (v, stderr) = sim([
        "--scenario",
        "single",
        "--time-limit",
        "4",
        "--log",
        "/proc/semgeonav-no-such-folder/run.lcmlog",
    ]);
    let bridge = &v["bridge"];
    // It planned and commanded as ever ...
    assert!(bridge["frames_planned"].as_u64().unwrap() > 30, "{v:#}");
    assert!(v["sim"]["path_length_m"].as_f64().unwrap() > 0.5, "{v:#}");
    // ... counted every record it could not keep ...
    let log = &bridge["log"];
    assert_eq!(log["written"], 0, "{v:#}");
    assert!(
        log["dropped"].as_u64().unwrap() > bridge["commands"].as_u64().unwrap(),
        "{v:#}"
    );
    assert_eq!(log["files"], 0);
    // ... and said so once.
    let said = stderr.matches("records are dropped and counted").count();
    assert_eq!(said, 1, "{stderr}");
    assert!(
        stderr.contains("/proc/semgeonav-no-such-folder/run.lcmlog"),
        "{stderr}"
    );
}

/// A run past its log budget (`log.max_run_mb = 2`, about a tenth of a second of depth)
/// stops logging, says so once and counts every later record, and drives on.
#[test]
fn a_run_past_its_log_budget_stops_logging_and_drives_on() {
    let dir = common::scratch("log-budget");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/default.toml");
    let mut cfg = semgeonav_bridge::config::BridgeConfig::load(&shipped).unwrap();
    cfg.log.max_run_mb = 2;
    let cfg_path = dir.join("budget.toml");
    std::fs::write(&cfg_path, toml::to_string(&cfg).unwrap()).unwrap();
    let log_path = dir.join("run.lcmlog");
    let (v, stderr) = sim([
        OsStr::new("--scenario"),
        OsStr::new("single"),
        OsStr::new("--time-limit"),
        OsStr::new("4"),
        OsStr::new("--config"),
        cfg_path.as_os_str(),
        OsStr::new("--log"),
        log_path.as_os_str(),
    ]);
    let bridge = &v["bridge"];
    assert!(bridge["frames_planned"].as_u64().unwrap() > 30, "{v:#}");
    assert!(v["sim"]["path_length_m"].as_f64().unwrap() > 0.5, "{v:#}");
    let log = &bridge["log"];
    assert!(log["written"].as_u64().unwrap() > 0, "{v:#}");
    assert!(log["dropped"].as_u64().unwrap() > 0, "{v:#}");
    let size = std::fs::metadata(&log_path).unwrap().len();
    assert!(size <= 2 << 20, "{size} bytes for a 2 MiB budget");
    assert_eq!(stderr.matches("log.max_run_mb").count(), 1, "{stderr}");
}

/// A Foxglove WebSocket client (the `websockets` package, speaking `foxglove.sdk.v1` as
/// Foxglove's spec gives it): subscribes to every channel advertised, for `argv[2]` seconds,
/// decodes each message with the published schemas (protobuf: `foxglove-schemas-protobuf`;
/// JSON: validated against the advertised JSON schema) and prints what it got as JSON.
const FOXGLOVE_CLIENT: &str = r#"
import base64, importlib, json, struct, sys, time
import jsonschema
from google.protobuf import descriptor_pb2
from websockets.sync.client import connect

port, duration = int(sys.argv[1]), float(sys.argv[2])
out = {"subprotocol": None, "server": None, "channels": {}, "counts": {}, "first": {},
       "tf": [], "ttc": [], "cmd_v": []}
subs, validators, next_id = {}, {}, 1
with connect("ws://127.0.0.1:%d" % port, subprotocols=["foxglove.sdk.v1"],
             open_timeout=5, max_size=None) as ws:
    out["subprotocol"] = ws.subprotocol
    deadline = time.monotonic() + duration
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        try:
            msg = ws.recv(timeout=left)
        except TimeoutError:
            break
        if isinstance(msg, str):
            m = json.loads(msg)
            if m["op"] == "serverInfo":
                out["server"] = m["name"]
            elif m["op"] == "advertise":
                new = []
                for c in m["channels"]:
                    out["channels"][c["topic"]] = [c["encoding"], c["schemaName"],
                                                   c.get("schemaEncoding")]
                    if c["encoding"] == "protobuf":
                        fds = descriptor_pb2.FileDescriptorSet()
                        fds.ParseFromString(base64.b64decode(c["schema"]))
                        names = [f.package + "." + t.name for f in fds.file for t in f.message_type]
                        assert c["schemaName"] in names, (c["schemaName"], names)
                    else:
                        s = json.loads(c["schema"])
                        cls = jsonschema.validators.validator_for(s)
                        cls.check_schema(s)
                        validators[c["id"]] = cls(s)
                    subs[next_id] = c
                    new.append({"id": next_id, "channelId": c["id"]})
                    next_id += 1
                ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            continue
        if msg[0] != 1:
            continue
        sid, log_time = struct.unpack_from("<IQ", msg, 1)
        data, c = msg[13:], subs[sid]
        topic = c["topic"]
        out["counts"][topic] = out["counts"].get(topic, 0) + 1
        if c["encoding"] == "protobuf":
            name = c["schemaName"].split(".", 1)[1]
            cls = getattr(importlib.import_module("foxglove_schemas_protobuf.%s_pb2" % name), name)
            m = cls()
            m.ParseFromString(data)
            if name == "RawImage" and topic not in out["first"]:
                out["first"][topic] = [m.width, m.height, m.encoding, len(m.data), m.frame_id]
            elif name == "FrameTransform":
                out["tf"].append([m.parent_frame_id, m.child_frame_id, m.translation.x])
            elif name == "PointCloud" and topic not in out["first"]:
                out["first"][topic] = [m.frame_id, len(m.data) // max(m.point_stride, 1)]
        else:
            m = json.loads(data)
            validators[c["id"]].validate(m)
            if topic == "/planner/telemetry":
                out["ttc"].append(m["ttc_s"])
            elif topic == "/command":
                out["cmd_v"].append(m["v"])
print(json.dumps(out))
"#;

#[test]
fn a_foxglove_client_sees_the_run_live() {
    use std::io::BufRead;
    let dir = common::scratch("foxglove-live");
    // The shipped configuration with the live view on a port the system picks.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/default.toml");
    let mut cfg = semgeonav_bridge::config::BridgeConfig::load(&shipped).unwrap();
    cfg.foxglove.enabled = true;
    cfg.foxglove.port = 0;
    let cfg_path = dir.join("live.toml");
    std::fs::write(&cfg_path, toml::to_string(&cfg).unwrap()).unwrap();
    let mut sim = Command::new(env!("CARGO_BIN_EXE_semgeonav-hil"))
        .args([
            "sim",
            "--scenario",
            "single",
            "--time-limit",
            "10",
            "--quiet",
            "--json",
        ])
        .arg("--config")
        .arg(&cfg_path)
        .env_remove("LCM_DEFAULT_URL")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = sim.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr).lines() {
            let line = line.unwrap();
            if let Some(url) = line.strip_prefix("foxglove live view: ws://127.0.0.1:") {
                let _ = tx.send(url.trim().parse::<u16>().unwrap());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let port = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("the sim names the live view's port");
    // Three seconds of the run, seen through the server.
    let script = format!("import sys\nsys.argv = ['client', '{port}', '3']\n{FOXGLOVE_CLIENT}");
    let client = Command::new(common::python_interpreter())
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    let out = sim.wait_with_output().unwrap();
    let log = reader.join().unwrap();
    assert!(
        client.status.success(),
        "{}{}",
        String::from_utf8_lossy(&client.stderr),
        log
    );
    assert!(out.status.success(), "{log}");
    let seen: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    eprintln!("live: {}", seen["counts"]);
    assert_eq!(seen["subprotocol"], "foxglove.sdk.v1");
    assert!(
        seen["server"]
            .as_str()
            .unwrap()
            .starts_with("semgeonav-bridge"),
        "{seen:#}"
    );
    let counts = &seen["counts"];
    let n = |topic: &str| counts[topic].as_u64().unwrap_or(0);
    // The planner's topics at its rates (telemetry 10 Hz, commands 20 Hz) ...
    for topic in [
        "/planner/telemetry",
        "/planner/obstacles",
        "/planner/candidates",
        "/planner/refined",
        "/planner/selected",
    ] {
        assert!(n(topic) >= 15, "{topic}: {seen:#}");
    }
    assert!(n("/command") >= 30, "{seen:#}");
    assert!(n("/tf") >= 30, "{seen:#}");
    // ... and the cameras thinned to foxglove.image_hz (5 Hz: at most 16 in 3 s).
    for topic in ["/camera/depth", "/camera/rgb"] {
        assert!((5..=17).contains(&n(topic)), "{topic}: {seen:#}");
    }
    assert_eq!(seen["channels"]["/camera/depth"][1], "foxglove.RawImage");
    assert_eq!(seen["channels"]["/planner/telemetry"][0], "json");
    let depth = &seen["first"]["/camera/depth"];
    assert_eq!(depth[2], "16UC1");
    let (w, h) = (depth[0].as_u64().unwrap(), depth[1].as_u64().unwrap());
    assert_eq!(depth[3].as_u64().unwrap(), w * h * 2);
    assert!(
        seen["cmd_v"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v.as_f64().unwrap() > 0.1),
        "the robot drove: {seen:#}"
    );
    let tf = seen["tf"].as_array().unwrap();
    assert_eq!(tf[0][0], "odom");
    assert_eq!(tf[0][1], "base_link");
    // The run's summary names the server and what it dropped.
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["bridge"]["foxglove"]["port"].as_u64(),
        Some(u64::from(port))
    );
    assert_eq!(v["bridge"]["foxglove"]["dropped"], 0, "{v:#}");
    let _ = std::fs::remove_dir_all(&dir);
}
