//! The Go2 sport-service adapter (`semgeonav_bridge::transport::go2`) over real RTPS on
//! loopback: Rust to Rust ([`Go2Dds`] against the mock robot's [`Go2Endpoint`]), and against
//! Eclipse Cyclone DDS (what unitree_sdk2 runs on), through `tests/python/go2_cyclone.py`
//! with the PyPI `cyclonedds` binding: Cyclone must receive our BalanceStand, Move and
//! StopMove field for field and byte for byte, and we must decode its SportModeState.
//!
//! Needs a Python with `cyclonedds==11.0.1` (`SEMGEONAV_PYTHON`, else
//! `$HOME/.cache/semgeonav/venv/bin/python`) and multicast on loopback, for example:
//! `unshare --net bash -c 'ip link set lo up; ip link set lo multicast on;
//! ip route add 224.0.0.0/4 dev lo; cargo test -p semgeonav-bridge --test go2_dds'`.
//! Each test uses its own DDS domain, so they may run in parallel.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Python, cyclone_low_state, cyclone_state, hex, poll, unhex};
use std::ffi::OsStr;
use std::time::{Duration, Instant};

use semgeonav_bridge::transport::go2::types::encode_cdr_le;
use semgeonav_bridge::transport::go2::{
    Go2Dds, LOOPBACK, REQUEST_TYPE_NAME, Request, RequestIds, SportModeState, api_id,
};
use semgeonav_hil::go2::endpoint::Go2Endpoint;

/// Each test must be over by then (the whole file must take < 30 s).
const DEADLINE: Duration = Duration::from_secs(25);
/// Bound of each single wait for discovery.
const MATCH_TIMEOUT: Duration = Duration::from_secs(10);

/// Domains, one per test (RTPS ports 7400 + 250 * domain + ...).
const DOMAIN_RUST: u16 = 61;
const DOMAIN_ALONE: u16 = 62;
const DOMAIN_CYCLONE: u16 = 63;
const DOMAIN_TYPE_NAME: u16 = 64;

/// BalanceStand, Move(0.3, 0, -0.2), StopMove with fresh ids.
fn command_sequence() -> Vec<Request> {
    let mut ids = RequestIds::new();
    vec![
        Request::simple(ids.next_id(), api_id::BALANCE_STAND),
        Request::move_cmd(ids.next_id(), 0.3, 0.0, -0.2).unwrap(),
        Request::simple(ids.next_id(), api_id::STOP_MOVE),
    ]
}

#[test]
fn rust_bridge_and_rust_mock_robot_exchange_requests_and_state() {
    let until = Instant::now() + DEADLINE;
    let mut bridge = Go2Dds::new(DOMAIN_RUST, &LOOPBACK).unwrap();
    let mut robot = Go2Endpoint::new(DOMAIN_RUST, &LOOPBACK).unwrap();
    assert!(
        bridge.wait_matched(MATCH_TIMEOUT).unwrap(),
        "bridge: no request reader"
    );
    assert!(
        robot.wait_matched(MATCH_TIMEOUT).unwrap(),
        "robot: no bridge"
    );

    let sent = command_sequence();
    for r in &sent {
        bridge.send(r).unwrap();
    }
    let mut got = Vec::new();
    poll(until, || {
        got.extend(robot.take_requests());
        (got.len() >= sent.len()).then_some(())
    })
    .unwrap_or_else(|| panic!("the robot got {} of {} requests", got.len(), sent.len()));
    assert_eq!(got, sent);
    let m = got[1].move_params().unwrap();
    assert_eq!((m.x, m.y, m.z), (0.3, 0.0, -0.2));
    assert_eq!(robot.skipped_samples(), 0);

    // A state stream: the bridge sees the newest.
    let mut state = cyclone_state();
    let mut last = None;
    poll(until, || {
        state.stamp.nanosec += 1;
        robot.publish_state(&state).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        last = bridge.poll_state().or(last.take());
        last.as_ref()
            .filter(|s| s.stamp.nanosec > 987_654_325)
            .map(|_| ())
    })
    .expect("no state reached the bridge");
    let last = last.unwrap();
    assert_eq!(last.stamp.sec, state.stamp.sec);
    assert_eq!(
        SportModeState {
            stamp: state.stamp,
            ..last.clone()
        },
        state
    );
    assert_eq!(bridge.state_writers(), 1);
    assert_eq!(bridge.incompatible_qos(), 0);

    // The robot leaves: whatever the reader gets for that is no state.
    drop(robot);
    let quiet = Instant::now() + Duration::from_millis(300);
    while Instant::now() < quiet {
        if let Some(s) = bridge.poll_state() {
            assert_eq!(s.stamp.sec, state.stamp.sec, "garbage state {s:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn wait_matched_times_out_without_a_robot() {
    let mut bridge = Go2Dds::new(DOMAIN_ALONE, &LOOPBACK).unwrap();
    let start = Instant::now();
    assert!(!bridge.wait_matched(Duration::from_millis(300)).unwrap());
    assert!(start.elapsed() >= Duration::from_millis(300));
    assert!(start.elapsed() < Duration::from_secs(3));
    assert!(bridge.poll_state().is_none());
    assert_eq!(bridge.request_readers(), 0);
}

#[test]
fn a_reader_of_another_type_on_the_request_topic_is_not_a_match() {
    use semgeonav_bridge::transport::go2::dds;
    use semgeonav_bridge::transport::go2::{REQUEST_TOPIC, SPORT_MODE_STATE_TOPIC};
    let until = Instant::now() + DEADLINE;
    let mut bridge = Go2Dds::new(DOMAIN_TYPE_NAME, &LOOPBACK).unwrap();
    // A peer whose reader on our topic declares another type: rustdds matches it on the topic
    // name, and it would drop every request.
    let peer = dds::participant(DOMAIN_TYPE_NAME, &LOOPBACK).unwrap();
    let other = dds::participant(DOMAIN_TYPE_NAME, &LOOPBACK).unwrap();
    let mut wrong = dds::reader::<Request>(
        &other,
        REQUEST_TOPIC,
        "unitree_go::msg::dds_::WirelessController_",
        dds::reliable_qos(8),
    )
    .unwrap();
    // Its raw match shows on the writer's status events, but the gate does not count it.
    let seen = poll(until, || {
        let n = bridge.request_readers();
        assert_eq!(n, 0, "a reader of another type counted as matched");
        bridge.raw_request_readers().gt(&0).then_some(())
    });
    assert!(
        seen.is_some(),
        "the wrong-typed reader never matched at all"
    );
    assert_eq!(bridge.request_readers(), 0);
    assert!(!bridge.wait_matched(Duration::from_millis(200)).unwrap());

    // Nothing is written while only it is there.
    assert!(bridge.send(&command_sequence()[0]).is_err());
    // A reader with the request's type name next to it: exactly one match.
    let mut right = dds::reader::<Request>(
        &peer,
        REQUEST_TOPIC,
        REQUEST_TYPE_NAME,
        dds::reliable_qos(8),
    )
    .unwrap();
    assert!(bridge.wait_matched(MATCH_TIMEOUT).unwrap());
    assert_eq!(bridge.request_readers(), 1);
    assert_eq!(bridge.raw_request_readers(), 2);

    // Requests reach the right reader only: rustdds's own reader of another type, which
    // matches on the topic name alone and would take every sample of a plain write, gets
    // none (a GAP for each).
    let sent = command_sequence();
    for r in &sent {
        bridge.send(r).unwrap();
    }
    let (mut got, mut misdelivered, mut skipped) = (Vec::new(), 0, 0);
    poll(until, || {
        got.extend(dds::drain(&mut right, REQUEST_TOPIC, &mut skipped));
        misdelivered += dds::drain(&mut wrong, REQUEST_TOPIC, &mut skipped).len();
        (got.len() >= sent.len()).then_some(())
    })
    .unwrap_or_else(|| panic!("the right reader got {} of {}", got.len(), sent.len()));
    assert_eq!(got, sent);
    // Long enough for a stray copy or a repair to arrive.
    let quiet = Instant::now() + Duration::from_millis(500);
    while Instant::now() < quiet {
        misdelivered += dds::drain(&mut wrong, REQUEST_TOPIC, &mut skipped).len();
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!(
        "{} requests: {} to the Request_ reader, {misdelivered} to the reader of another type",
        sent.len(),
        got.len()
    );
    assert_eq!(misdelivered, 0, "a reader of another type got our requests");
    assert_eq!(skipped, 0);

    // A reader of another type in the right reader's own participant: no write could leave
    // it out, so nothing is written at all.
    let mut beside = dds::reader::<Request>(
        &peer,
        REQUEST_TOPIC,
        "unitree_api::msg::Request_",
        dds::reliable_qos(8),
    )
    .unwrap();
    poll(until, || {
        matches!(
            bridge.request_peers().destinations(),
            dds::Destinations::Nobody(_)
        )
        .then_some(())
    })
    .expect("the reader beside ours never matched");
    let late = Request::move_cmd(RequestIds::new().next_id() + 7, 0.1, 0.0, 0.0).unwrap();
    let err = bridge.send(&late).unwrap_err();
    assert!(err.to_string().contains("shares a participant"), "{err}");
    std::thread::sleep(Duration::from_millis(300));
    // (rustdds readers of one topic in one participant share its cache, so `beside` may show
    // the samples `right` got before it existed: only this one is looked for.)
    let id = late.header.identity.id;
    for (name, reader) in [
        ("ours", &mut right),
        ("beside", &mut beside),
        ("other", &mut wrong),
    ] {
        let got = dds::drain(reader, REQUEST_TOPIC, &mut skipped);
        assert!(
            got.iter().all(|r| r.header.identity.id != id),
            "{name} got a request written while a reader of another type shared the \
             participant"
        );
    }
    drop(beside);

    // The same for a state writer of another type.
    let _state = dds::writer::<SportModeState>(
        &peer,
        SPORT_MODE_STATE_TOPIC,
        "unitree_go::msg::dds_::LowState_",
        dds::reliable_qos(1),
    )
    .unwrap();
    let seen = poll(until, || {
        assert_eq!(
            bridge.state_writers(),
            0,
            "a writer of another type counted"
        );
        bridge.raw_state_writers().gt(&0).then_some(())
    });
    assert!(
        seen.is_some(),
        "the wrong-typed writer never matched at all"
    );
    drop((wrong, right));
}

// --- Cyclone DDS interop ---

#[test]
fn cyclone_dds_peer_gets_our_requests_and_we_decode_its_state() {
    let until = Instant::now() + DEADLINE;
    // Our endpoints first, so Cyclone can match them while it starts.
    let mut bridge = Go2Dds::new(DOMAIN_CYCLONE, &LOOPBACK).unwrap();
    let domain = DOMAIN_CYCLONE.to_string();
    let mut py = Python::spawn("go2_cyclone.py", &[OsStr::new(&domain)]);

    let writer_type = py.line_starting("writer-type ", until);
    if writer_type != format!("writer-type {REQUEST_TYPE_NAME}") {
        py.fail(&format!("Cyclone saw our writer as {writer_type:?}"));
    }
    py.line_starting("ready", until);
    if !bridge.wait_matched(MATCH_TIMEOUT).unwrap() {
        py.fail("Cyclone's request reader never matched our writer");
    }

    let sent = command_sequence();
    let expected: Vec<serde_json::Value> = sent
        .iter()
        .map(|r| {
            let mv = r
                .move_params()
                .ok()
                .map(|m| serde_json::json!([m.x, m.y, m.z]));
            serde_json::json!({
                "id": r.header.identity.id,
                "api_id": r.header.identity.api_id,
                "noreply": r.header.policy.noreply,
                "parameter": r.parameter,
                "move": mv,
            })
        })
        .collect();
    py.send_line(&serde_json::json!({ "requests": expected }).to_string());
    for r in &sent {
        bridge.send(r).unwrap();
    }

    // Cyclone decoded each one to the same values: its re-serialization is our body.
    for r in &sent {
        let line = py.line_starting("request ", until);
        let ours = format!(
            "request {} 00010000{}",
            r.header.identity.api_id,
            hex(&encode_cdr_le(r).unwrap())
        );
        if line != ours {
            py.fail(&format!("Cyclone's bytes differ:\n{line}\n{ours}"));
        }
    }

    // Its state: same bytes as ours, and decoded by the reader to the expected values.
    let want = cyclone_state();
    let state_line = py.line_starting("state ", until);
    let theirs = unhex(&state_line["state ".len()..]);
    if theirs.get(..4) != Some(&[0, 1, 0, 0][..]) {
        py.fail("Cyclone's encapsulation is not XCDR1 little endian (00 01 00 00)");
    }
    let ours = encode_cdr_le(&want).unwrap();
    if theirs[4..] != ours[..] {
        py.fail(&format!(
            "Cyclone's SportModeState bytes differ from ours:\n{}\n{}",
            hex(&theirs[4..]),
            hex(&ours)
        ));
    }

    // Its low-level state: same bytes as ours, decoded field for field.
    let want_low = cyclone_low_state();
    let low_line = py.line_starting("lowstate ", until);
    let theirs = unhex(&low_line["lowstate ".len()..]);
    let ours = encode_cdr_le(&want_low).unwrap();
    if theirs.get(..4) != Some(&[0, 1, 0, 0][..]) || theirs[4..] != ours[..] {
        py.fail(&format!(
            "Cyclone's LowState bytes differ from ours:\n{}\n{}",
            hex(&theirs),
            hex(&ours)
        ));
    }
    let Some(got_low) = poll(until, || bridge.poll_low_state()) else {
        py.fail("no LowState from Cyclone reached our reader")
    };
    if got_low != want_low {
        py.fail(&format!("decoded LowState differs: {got_low:?}"));
    }

    let Some(got) = poll(until, || bridge.poll_state()) else {
        py.fail("no SportModeState from Cyclone reached our reader")
    };
    let checks = [
        ("position", got.position == [1.25, -2.5, 0.3125]),
        ("velocity", got.velocity == [0.375, -0.125, 0.0625]),
        ("yaw_speed", got.yaw_speed == -0.375),
        ("mode", got.mode == 3),
        ("error_code", got.error_code == 0xcafe_f00d),
        ("imu rpy", got.imu_state.rpy == [0.125, -0.25, 1.5]),
        ("every field", got == want),
    ];
    for (what, ok) in checks {
        if !ok {
            py.fail(&format!("decoded state: wrong {what}: {got:?}"));
        }
    }
    if bridge.incompatible_qos() != 0 {
        py.fail("rustdds reported incompatible QoS with Cyclone");
    }

    py.send_line("done");
    py.line_starting("bye", until);
    py.finish(until);
    // Cyclone's writer is gone: its unregister / dispose must not surface as a state.
    let quiet = Instant::now() + Duration::from_millis(300);
    while Instant::now() < quiet {
        if let Some(s) = bridge.poll_state() {
            assert_eq!(s, want, "garbage state after Cyclone left");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!(
        "cyclone interop ok; samples skipped as invalid: {}",
        bridge.skipped_samples()
    );
}
