//! A robot driving over LCM, and the faults that stop it: malformed packets, a covered camera,
//! a wrong mount, a flood, a stalled depth stream.

use super::*;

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
    // The bridge stopped at the goal (Telemetry::STOP_GOAL_REACHED); in this run the robot rests
    // 0.4-0.6 m from it.
    assert_declared_at_the_goal(&out, &logs);
    assert_eq!(
        out["last_command"],
        serde_json::json!([true, Telemetry::STOP_GOAL_REACHED]),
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

/// The seconds from the simulated robot's fault (`--blind-after`, `--wrong-mount-after`) to
/// the first stop command after it, which must name `bit`.
fn stop_after_fault(out: &Value, bit: i32, after: &str, logs: &str) -> f64 {
    let from = out["fault_from_s"]
        .as_f64()
        .expect("the fault was injected");
    let stop = out["stop_after_fault_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no stop after {after}\n{out:#}\n{logs}"));
    let reasons = out["stop_after_fault_reasons"].as_i64().unwrap();
    assert!(reasons & stop_bit(bit) != 0, "reasons {reasons}\n{logs}");
    stop - from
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
    let delay = stop_after_fault(
        &out,
        Telemetry::STOP_DEPTH_BLIND,
        "the camera was covered",
        &logs,
    );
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
    // Refused frames are no depth: the depth deadline stops the robot.
    let delay = stop_after_fault(&out, Telemetry::STOP_DEPTH_STALE, "the wrong mount", &logs);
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
        utime: semgeonav_bridge::process::clock::utime_now(),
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
    assert!(
        reasons & stop_bit(Telemetry::STOP_DEPTH_STALE) != 0,
        "reasons {reasons}"
    );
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
    assert!(
        last[1].as_i64().unwrap() & stop_bit(Telemetry::STOP_SHUTDOWN) != 0,
        "{last:?}"
    );
    assert!(logs.contains("depth stale"), "{logs}");
}
