//! The operator over LCM: START, STOP and the latched ESTOP, signed and unsigned.

use super::*;

#[test]
fn operator_start_and_a_latched_estop_over_lcm() {
    let rig = Rig::new("operator", 5, "");
    rig.require_start();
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
    assert!(
        out["reasons_before_operator"].as_i64().unwrap() & stop_bit(Telemetry::STOP_OPERATOR) != 0
    );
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
    assert!(estop["first_stop_reasons"].as_i64().unwrap() & stop_bit(Telemetry::STOP_ESTOP) != 0);
    assert_eq!(estop["moving_commands"], 0, "latched: {estop:#}");
    assert!(
        restart["first_move_s"].as_f64().is_some(),
        "START re-armed: {restart:#}\n{logs}"
    );
    assert!(logs.contains("E-STOP"), "{logs}");
}

#[test]
fn only_a_signed_start_moves_the_robot_and_an_unsigned_stop_stops_it() {
    let rig = Rig::new("signed", 15, "");
    rig.require_start();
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
    assert!(stop["first_stop_reasons"].as_i64().unwrap() & stop_bit(Telemetry::STOP_OPERATOR) != 0);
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
