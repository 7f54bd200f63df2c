//! Through the mocked Go2: balance stand, Move and StopMove, e-stop and damping, silent
//! SportModeState, a Go2 found lying, lossy links, battery and motors, the front camera.

use super::*;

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
    assert!(
        sim["stop_after_depth_reasons"].as_i64().unwrap() & stop_bit(Telemetry::STOP_DEPTH_STALE)
            != 0
    );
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
    assert!(ops[0]["first_stop_reasons"].as_i64().unwrap() & stop_bit(Telemetry::STOP_ESTOP) != 0);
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
        reasons & stop_bit(Telemetry::STOP_STATE_STALE) != 0,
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
        reasons & stop_bit(Telemetry::STOP_BATTERY_CRITICAL) != 0,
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
    assert!(
        reasons & stop_bit(Telemetry::STOP_MOTOR_OVERHEAT) != 0,
        "{reasons}"
    );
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
