//! Interop of `semgeonav_bridge::msgs` with the reference implementation: messages encoded
//! by our codec are published with real liblcm (the `lcm` crate), decoded by the classes
//! `lcm-gen -p` generates (official `lcm` Python package, `tests/python/lcm_interop.py`),
//! checked field by field against the JSON of the originals, re-encoded by Python and sent
//! back; the echoes must decode with our codec to the originals and be the same bytes. A
//! message with one fingerprint byte changed must be refused by both decoders.
//!
//! Needs `lcm-gen` on `PATH`, a Python with `lcm` (`SEMGEONAV_PYTHON`, else
//! `$HOME/.cache/semgeonav/venv/bin/python`) and multicast on loopback, for example:
//! `unshare --net bash -c 'ip link set lo up; ip link set lo multicast on;
//! ip route add 224.0.0.0/4 dev lo; cargo test -p semgeonav-bridge --test lcm_interop'`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::Python;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::rc::Rc;
use std::time::{Duration, Instant};

use semgeonav_bridge::msgs::{
    Candidate, CodecError, DepthImage, GoalSelection, LcmMessage, LinkRequest, LogInfo, LoopEvent,
    LoopStep, OperatorCommand, RcCommand, RgbImage, RobotState, SemanticOp, StreamStat, Telemetry,
    VelocityCommand,
};
use semgeonav_bridge::transport::lcm::RawBytes;
use serde::Serialize;

/// The whole exchange must be over by then (the test must finish in < 20 s).
const DEADLINE: Duration = Duration::from_secs(15);

/// A directory removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let dir =
            std::env::temp_dir().join(format!("semgeonav-{tag}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

type Check = Box<dyn Fn(&[u8]) -> Result<(), String>>;

/// One message: its JSON for Python, its bytes, and a check of an echo with our decoder.
struct Sample {
    short: &'static str,
    json: serde_json::Value,
    bytes: Vec<u8>,
    check: Check,
}

fn sample<T: LcmMessage + Serialize + PartialEq + Debug + 'static>(msg: T) -> Sample {
    let short = T::TYPE_NAME.strip_prefix("semgeonav.").unwrap();
    let json = serde_json::to_value(&msg).unwrap();
    let bytes = msg.encode().unwrap();
    let check = Box::new(move |echo: &[u8]| match T::decode(echo) {
        Ok(decoded) if decoded == msg => Ok(()),
        Ok(decoded) => Err(format!("decoded {decoded:?}, sent {msg:?}")),
        Err(e) => Err(format!("our decoder refused the echo: {e}")),
    });
    Sample {
        short,
        json,
        bytes,
        check,
    }
}

fn candidate(index: i32, waypoints: &[(f32, f32)]) -> Candidate {
    Candidate {
        index,
        input_x: waypoints.iter().map(|p| p.0).collect(),
        input_y: waypoints.iter().map(|p| p.1).collect(),
        refined_x: waypoints.iter().map(|p| p.0 * 1.5 + 0.1).collect(),
        refined_y: waypoints.iter().map(|p| -p.1 / 3.0).collect(),
        collision: 0.1,
        smoothness: -2.5e-300,
        deviation: std::f64::consts::E,
        progress: -7.75,
        clearance: 1e21,
        total: 123.456_789_012_345_67,
        min_clearance_m: -1.0,
        iterations: i32::MAX,
    }
}

fn stream(name: &str, received: i64) -> StreamStat {
    StreamStat {
        name: name.into(),
        age_s: -1.0,
        rate_hz: 29.97,
        received,
        malformed: -5,
        dropped: i64::MIN,
        refused: 12_345,
    }
}

fn samples() -> Vec<Sample> {
    let image = RgbImage {
        utime: -1,
        seq: i64::MAX,
        width: 640,
        height: -480,
        encoding: RgbImage::ENCODING_JPEG,
        data: vec![0xff, 0xd8, 0xff, 0xe0, 0x00, 0x10, 0x80, 0x7f],
    };
    vec![
        sample(DepthImage {
            utime: 1_700_000_000_000_001,
            seq: -3,
            width: 3,
            height: 2,
            fx: 386.123_456_789,
            fy: -0.000_001,
            cx: f64::MAX,
            cy: f64::MIN_POSITIVE,
            mount_forward_m: 0.3,
            mount_lateral_m: -0.0125,
            mount_height_m: 1.0 / 3.0,
            mount_pitch_rad: std::f64::consts::FRAC_PI_8,
            data: vec![0, 1, 2, 127, 128, 255, 0xde, 0xad, 0xbe, 0xef, 0, 0],
        }),
        sample(image.clone()),
        sample(RobotState {
            utime: i64::MIN,
            x: -12.5,
            y: 1e-10,
            yaw: -std::f64::consts::PI,
            vx: 0.4,
            vy: -0.05,
            yaw_rate: 0.8,
            mode: -7,
            error_code: i32::MIN,
        }),
        sample(VelocityCommand {
            utime: 42,
            seq: -42,
            depth_utime: 1_765_000_000_123_456,
            v: 0.399_999_999_999_999_97,
            w: -0.8,
            stop: true,
            stop_reasons: Telemetry::STOP_ESTOP | Telemetry::STOP_ROBOT_LINK,
        }),
        sample(GoalSelection {
            utime: 9,
            goal_id: -1_234_567_890_123,
            name: "cuisine_été_🍳.jpg".into(),
            image: RgbImage {
                data: Vec::new(),
                encoding: RgbImage::ENCODING_RGB8,
                ..image
            },
            route: "couloir-nord_2".into(),
            destination: -1,
            source: "pupitre@hôte".into(),
            counter: -7,
            mac: std::array::from_fn(|i| 255 - i as u8),
        }),
        sample(OperatorCommand {
            utime: 5,
            command: OperatorCommand::RECORD_START,
            route: "корридор".into(),
            spacing_m: 0.333_333_333_333_333_3,
            source: "консоль@хост".into(),
            counter: i64::MAX,
            mac: std::array::from_fn(|i| (i * 7) as u8),
        }),
        sample(candidate(
            -2,
            &[(0.1, -0.2), (1.0e-30, 3.0e30), (-0.0, 1.0)],
        )),
        sample(stream("depth ✓", 1 << 40)),
        sample(Telemetry {
            utime: 1,
            seq: 2,
            state: Telemetry::STATE_ESTOP,
            planner_mode: "gradient".into(),
            stop_reasons: Telemetry::STOP_ESTOP | Telemetry::STOP_GOAL_REACHED,
            latched_reasons: -1,
            ttc_s: -1.0,
            center_m: 2.25,
            left_m: -1.0,
            right_m: 0.1,
            approach_speed_mps: 0.333,
            emergency: true,
            suppress_left: false,
            suppress_right: true,
            blind: false,
            v: 0.0,
            w: -0.0,
            selected: 1,
            candidates: vec![candidate(0, &[]), candidate(1, &[(0.5, 0.25), (1.0, 0.7)])],
            points_x: vec![1.5, -2.0, 0.1],
            points_y: vec![0.0, 3.0e-8, -4.5],
            x: 100.5,
            y: -3.0,
            yaw: 1.0,
            goal_id: -1,
            goal_name: String::new(),
            goal_distance: -0.5,
            route_name: "étage 2".into(),
            route_nodes: 31,
            route_destination: 30,
            route_closest: -1,
            route_subgoal: i32::MAX,
            window_first: 0,
            window_distances: vec![12.5, -0.0, 1.0e-20, 3.5],
            recording: "salle 3 ✓".into(),
            recorded_nodes: -2,
            streams: vec![stream("rgb", 0), stream("", -1)],
            latency_p50_ms: 4.5,
            latency_p99_ms: 11.0,
            semantic_cycle_ms: 120.25,
            health_level: 3,
            health_age_s: -1.5,
            battery_soc_pct: 9.5,
            battery_voltage_v: 25.25,
            battery_current_a: -12.75,
            motor_temp_max_c: -4.0,
            motor_temp_max_index: -1,
            foot_force: [i16::MIN, -1, 0, i16::MAX],
            link_state: Telemetry::LINK_DELIVERING,
            link_detail: "1 sport service of unitree_api::msg::dds_::Request_ ✓".into(),
            checks_off: -1,
            events: vec![
                "started".into(),
                String::new(),
                "e-stop ⛔ by 操作员".into(),
            ],
        }),
        sample(LogInfo {
            utime: 1_700_000_000_000_000,
            version: "0.1.0".into(),
            config: "[planner]\nmode = \"full\"\n# ünïcode\n".into(),
            source: "route".into(),
            needs_goal: false,
        }),
        sample(loop_event()),
        sample(LoopStep {
            utime: 1_700_000_000_000_002,
            number: 41,
            kind: LoopStep::STEP,
            readings_ns: vec![0, 1, i64::MAX, -5],
            utimes: vec![1_700_000_000_000_001],
            estops: 2,
            serial_trips: 0,
            events: vec![loop_event(), LoopEvent::default()],
            depth_utime: 1_700_000_000_000_001,
            selected: -1,
            v: 0.4,
            w: -0.8,
            stop_reasons: 1024,
            link_state: Telemetry::LINK_NOT_DELIVERING,
            link_detail: "no subscriber reads geometry_msgs::msg::dds_::Twist_ on /cmd_vel".into(),
        }),
        sample(LinkRequest {
            utime: 3,
            link: "go2".into(),
            id: i64::MIN,
            api_id: 1008,
            parameter: "{\"x\":0.3,\"y\":0,\"z\":-0.25}".into(),
            v: 0.0,
            w: f64::MIN_POSITIVE,
        }),
        sample(SemanticOp {
            utime: 4,
            seq: i64::MAX - 1,
            kind: SemanticOp::ROUTE,
            number: -1,
            text: "коридор ✓".into(),
            destination: 2,
            images: vec![
                RgbImage {
                    utime: 1,
                    seq: -2,
                    width: 2,
                    height: 1,
                    encoding: RgbImage::ENCODING_RGB8,
                    data: vec![0, 255, 7, 128, 1, 2],
                },
                RgbImage::default(),
            ],
            time_s: 1.0 / 3.0,
            pose: [-0.5, 2.25, -std::f64::consts::PI],
            has_rgb: true,
            rgb_utime: 1_700_000_000_000_003,
            rgb_seq: i64::MIN,
        }),
    ]
}

/// A loop event with every member set (candidates of two lengths, a route, health).
fn loop_event() -> LoopEvent {
    LoopEvent {
        kind: LoopEvent::CANDIDATES,
        at_ns: -7,
        utime: 1_700_000_000_000_001,
        number: 12,
        cycle: i64::MAX,
        code: LoopEvent::ESTOP,
        text: "console@host".into(),
        pose: [1.0 / 3.0, -2.5, std::f64::consts::PI],
        candidate_len: vec![2, 1],
        x: vec![0.1, 0.2, 1.0e-300],
        y: vec![-0.1, 0.0, 7.25],
        has_distance: true,
        distance: 3.5,
        reached: false,
        route: "hall".into(),
        route_nodes: 20,
        route_destination: 19,
        route_closest: -1,
        route_subgoal: 4,
        route_distance: 0.75,
        route_in_reach: true,
        window_first: 2,
        window_distances: vec![1.0, 2.0],
        cycle_ms: 79.4,
        soc_pct: 55.5,
        voltage_v: 28.8,
        current_a: -3.25,
        motor_max_c: 61.0,
        motor_max_index: 11,
        foot_force: [-1, 2, 300, i16::MIN],
    }
}

/// Runs `lcm-gen -p` on `bridge/lcm/*.lcm` into `out`.
fn generate_python(lcm_dir: &Path, out: &Path) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(lcm_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "lcm"))
        .map(|p| PathBuf::from(p.file_name().unwrap()))
        .collect();
    files.sort();
    assert_eq!(files.len(), 14, "{files:?}");
    let output = Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(out)
        .args(&files)
        .current_dir(lcm_dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lcm-gen (Debian: liblcm-bin): {e}"));
    assert!(
        output.status.success(),
        "lcm-gen failed: {}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Dispatches LCM messages for `budget`, `handle_timeout` slice by slice.
fn pump(lcm: &mut lcm::Lcm, py: &mut Python, budget: Duration) {
    let end = Instant::now() + budget;
    while Instant::now() < end {
        if let Err(e) = lcm.handle_timeout(Duration::from_millis(20))
            && e.to_string() != "LCM Timeout"
        {
            py.fail(&format!("lcm handle: {e}"));
        }
    }
}

#[test]
fn python_lcm_gen_classes_agree_with_our_codec() {
    let start = Instant::now();
    let until = start + DEADLINE;
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm");
    let tmp = TempDir::new("lcm-interop");
    let gen_dir = tmp.0.join("gen");
    std::fs::create_dir_all(&gen_dir).unwrap();
    generate_python(&lcm_dir, &gen_dir);

    let samples = samples();
    let json: BTreeMap<&str, &serde_json::Value> =
        samples.iter().map(|s| (s.short, &s.json)).collect();
    assert_eq!(json.len(), 14);
    let json_path = tmp.0.join("samples.json");
    std::fs::write(&json_path, serde_json::to_vec_pretty(&json).unwrap()).unwrap();

    // The velocity command with one fingerprint byte changed.
    let velocity = samples
        .iter()
        .find(|s| s.short == "velocity_command_t")
        .unwrap();
    let mut tampered = velocity.bytes.clone();
    tampered[5] ^= 0x10;

    // Unique per process and run, so parallel tests on the same multicast group never mix.
    // (LCM channel names are at most 63 bytes: keep it short.)
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let prefix = format!("SGNIT_{}_{}", std::process::id(), nanos % 1_000_000);
    let mut lcm = lcm::Lcm::new().unwrap_or_else(|e| {
        panic!("liblcm: {e} (is multicast routed on loopback? see this file's docs)")
    });
    // Echoes (and our own tampered message) by channel.
    let received: Rc<RefCell<BTreeMap<String, Vec<u8>>>> = Rc::default();
    let mut channels: Vec<String> = samples
        .iter()
        .map(|s| format!("{prefix}_{}_ECHO", s.short))
        .collect();
    channels.push(format!("{prefix}_TAMPERED_ECHO"));
    channels.push(format!("{prefix}_TAMPERED"));
    for chan in &channels {
        let (received, chan_name) = (received.clone(), chan.clone());
        lcm.subscribe(chan, move |m: RawBytes| {
            received
                .borrow_mut()
                .entry(chan_name.clone())
                .or_insert(m.0);
        });
    }

    let python = common::python_interpreter();
    assert!(
        python.exists(),
        "no Python at {} (set SEMGEONAV_PYTHON, or create the venv with \
         scripts/python-test-requirements.txt)",
        python.display()
    );
    let mut py = Python::spawn(
        "lcm_interop.py",
        &[
            gen_dir.as_os_str(),
            lcm_dir.as_os_str(),
            json_path.as_os_str(),
            OsStr::new(&prefix),
            OsStr::new("17"),
        ],
    );
    py.wait_for_line("ready", until);

    // Publish whatever has not been echoed yet, until everything has (Python may miss the
    // first round while it starts, and UDP may drop).
    loop {
        let missing: Vec<&Sample> = {
            let got = received.borrow();
            samples
                .iter()
                .filter(|s| !got.contains_key(&format!("{prefix}_{}_ECHO", s.short)))
                .collect()
        };
        let tampered_missing = {
            let got = received.borrow();
            !got.contains_key(&format!("{prefix}_TAMPERED_ECHO"))
                || !got.contains_key(&format!("{prefix}_TAMPERED"))
        };
        if missing.is_empty() && !tampered_missing {
            break;
        }
        py.check_alive();
        if Instant::now() > until {
            let names: Vec<&str> = missing.iter().map(|s| s.short).collect();
            py.fail(&format!(
                "no echo in {DEADLINE:?} for {names:?} (tampered pending: {tampered_missing})"
            ));
        }
        for s in &missing {
            let chan = format!("{prefix}_{}", s.short);
            if let Err(e) = lcm.publish(&chan, &RawBytes(s.bytes.clone())) {
                py.fail(&format!("publish {chan}: {e}"));
            }
        }
        if tampered_missing {
            let chan = format!("{prefix}_TAMPERED");
            if let Err(e) = lcm.publish(&chan, &RawBytes(tampered.clone())) {
                py.fail(&format!("publish {chan}: {e}"));
            }
        }
        pump(&mut lcm, &mut py, Duration::from_millis(250));
    }

    // Every echo: the same bytes, and our decoder gives back the original.
    let got = received.borrow().clone();
    let mut problems = Vec::new();
    for s in &samples {
        let echo = &got[&format!("{prefix}_{}_ECHO", s.short)];
        if echo != &s.bytes {
            problems.push(format!(
                "{}: Python's re-encoding differs ({} bytes, sent {})",
                s.short,
                echo.len(),
                s.bytes.len()
            ));
        }
        if let Err(e) = (s.check)(echo) {
            problems.push(format!("{}: {e}", s.short));
        }
    }
    // The tampered message, as liblcm delivered it to us and as Python sent it back.
    for chan in ["TAMPERED", "TAMPERED_ECHO"] {
        let bytes = &got[&format!("{prefix}_{chan}")];
        if bytes != &tampered {
            problems.push(format!("{chan}: bytes changed in transit"));
        }
        match VelocityCommand::decode(bytes) {
            Err(CodecError::Fingerprint { expected, found }) => {
                assert_eq!(expected, VelocityCommand::fingerprint());
                assert_eq!(found.to_be_bytes()[..], tampered[..8]);
            }
            other => problems.push(format!("{chan}: our decoder gave {other:?}")),
        }
    }
    if !problems.is_empty() {
        py.fail(&problems.join("\n"));
    }

    py.finish(Instant::now() + Duration::from_secs(3));
    for s in &samples {
        assert!(
            py.stdout
                .iter()
                .any(|l| l.starts_with(&format!("ok semgeonav.{} ", s.short))),
            "Python did not report {}: {:?}",
            s.short,
            py.stdout
        );
    }
    assert!(
        py.stdout.iter().any(|l| l.starts_with("ok tampered")),
        "{:?}",
        py.stdout
    );
    for line in &py.stdout {
        eprintln!("python: {line}");
    }
    let elapsed = start.elapsed();
    eprintln!("interop exchange took {elapsed:?}");
    assert!(elapsed < Duration::from_secs(20), "{elapsed:?}");
}

/// `rc_command_lcmt` (`bridge/lcm/external/`) against what `lcm-gen -p` makes of the same
/// file: Python encodes the same joystick state to our bytes and decodes ours to it.
#[test]
fn rc_command_matches_lcm_gen_python() {
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm/external");
    let tmp = TempDir::new("rc-command");
    let output = Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(&tmp.0)
        .arg("rc_command_lcmt.lcm")
        .current_dir(&lcm_dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lcm-gen (Debian: liblcm-bin): {e}"));
    assert!(output.status.success(), "{output:?}");
    let ours = RcCommand::velocity(0.3, -0.45, 1.0, 1.5);
    let bytes = ours.encode().unwrap();
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let script = format!(
        r#"
import sys
sys.path.insert(0, {gen:?})
from rc_command_lcmt import rc_command_lcmt as T
print(hex(T._get_hash_recursive([])))
m = T()
m.left_stick = [0.0, {ly}]
m.right_stick = [{rx}, 0.0]
print(m.encode().hex())
d = T.decode(bytes.fromhex("{hex}"))
print(d.mode, list(d.left_stick), list(d.right_stick), list(d.knobs), d.right_lower_right_switch)
"#,
        gen = tmp.0.display().to_string(),
        ly = ours.left_stick[1],
        rx = ours.right_stick[0],
    );
    let stdout = common::run_script(&script);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines[0], "0x8ee4d605d87cfbc5",
        "the recursive hash of lcm-gen's class"
    );
    assert_eq!(lines[1], hex, "Python's encoding of the same sticks");
    assert_eq!(
        lines[2],
        format!(
            "0 [0.0, {}] [{}, 0.0] [0.0, 0.0] 0",
            f64::from(ours.left_stick[1]),
            f64::from(ours.right_stick[0])
        )
    );
}

/// The signatures of `semgeonav_bridge::safety::auth` against an independent implementation: Python's
/// `hmac` and `hashlib` over the bytes `lcm-gen`'s classes encode. Python checks the MACs of
/// messages our signer made, and signs messages of its own that our verifier must accept (and
/// refuse once a byte is changed).
#[test]
fn signatures_match_python_hmac_over_lcm_gen_encodings() {
    use semgeonav_bridge::safety::auth::{OperatorKey, Signer, Verifier};
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm");
    let tmp = TempDir::new("auth-interop");
    let gen_dir = tmp.0.join("gen");
    std::fs::create_dir_all(&gen_dir).unwrap();
    generate_python(&lcm_dir, &gen_dir);
    let key = OperatorKey::from_bytes(std::array::from_fn(|i| (i as u8).wrapping_mul(37)));
    let (op_ch, goal_ch) = ("SEMGEONAV_OPERATOR", "SEMGEONAV_GOAL");
    let now = 1_765_800_000_000_000i64;
    let mut signer = Signer::new(key.clone());
    let mut start = OperatorCommand {
        command: OperatorCommand::START,
        source: "console@robot".into(),
        ..OperatorCommand::default()
    };
    let start_bytes = signer.sign(op_ch, &mut start, now).unwrap();
    let mut goal = GoalSelection {
        goal_id: 42,
        name: "door.png".into(),
        source: "console@robot".into(),
        image: RgbImage {
            width: 2,
            height: 1,
            encoding: RgbImage::ENCODING_RGB8,
            data: vec![1, 2, 3, 4, 5, 6],
            ..RgbImage::default()
        },
        ..GoalSelection::default()
    };
    let goal_bytes = signer.sign(goal_ch, &mut goal, now + 1).unwrap();
    let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    let script = format!(
        r#"
import hashlib, hmac, sys
sys.path.insert(0, {gen:?})
from semgeonav.operator_command_t import operator_command_t as Op
from semgeonav.goal_selection_t import goal_selection_t as Goal
from semgeonav.rgb_image_t import rgb_image_t as Rgb
key = bytes.fromhex("{key}")

def mac(channel, packet):
    return hmac.new(key, b"semgeonav-auth-v1\0" + channel.encode() + b"\0" + packet[:-32],
                    hashlib.sha256).digest()

for cls, channel, packet in [(Op, "{op_ch}", "{start}"), (Goal, "{goal_ch}", "{goal}")]:
    packet = bytes.fromhex(packet)
    m = cls.decode(packet)
    assert m.encode() == packet
    assert hmac.compare_digest(m.mac, mac(channel, packet)), cls.__name__
    print("ok", cls.__name__, m.counter)

op = Op()
op.utime = {now}
op.command = Op.START
op.source = "python@peer"
op.counter = {now} + 5
op.mac = bytes(32)
op.mac = mac("{op_ch}", op.encode())
print(op.encode().hex())
g = Goal()
g.utime = {now}
g.goal_id = 7
g.name = "python goal"
g.image = Rgb()
g.image.width, g.image.height, g.image.encoding = 1, 1, Rgb.ENCODING_RGB8
g.image.data = bytes([9, 8, 7])
g.image.data_size = 3
g.source = "python@peer"
g.counter = {now} + 6
g.mac = bytes(32)
g.mac = mac("{goal_ch}", g.encode())
print(g.encode().hex())
"#,
        gen = gen_dir.display().to_string(),
        key = key.to_hex(),
        start = hex(&start_bytes),
        goal = hex(&goal_bytes),
    );
    let stdout = common::run_script(&script);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines[0], format!("ok operator_command_t {now}"));
    assert_eq!(lines[1], format!("ok goal_selection_t {}", now + 1));
    let unhex = |h: &str| -> Vec<u8> {
        (0..h.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&h[i..i + 2], 16).unwrap())
            .collect()
    };
    let mut verifier = Verifier::new(key, 5.0);
    let op = unhex(lines[2]);
    let op_msg = OperatorCommand::decode(&op).unwrap();
    assert_eq!(op_msg.source, "python@peer");
    verifier.verify(op_ch, &op, &op_msg, now).unwrap();
    let g = unhex(lines[3]);
    let g_msg = GoalSelection::decode(&g).unwrap();
    assert_eq!(g_msg.goal_id, 7);
    let mut tampered = g.clone();
    // From the end: mac, counter, source, destination, route (empty), the last pixel.
    let pixel = tampered.len() - 32 - 8 - (4 + "python@peer".len() + 1) - 4 - (4 + 1) - 1;
    tampered[pixel] ^= 1;
    let t_msg = GoalSelection::decode(&tampered).unwrap();
    assert_ne!(t_msg.image.data, g_msg.image.data, "a pixel was changed");
    assert!(verifier.verify(goal_ch, &tampered, &t_msg, now).is_err());
    verifier.verify(goal_ch, &g, &g_msg, now).unwrap();
}

/// The bus's own `udpm://` reader (`transport::udpm`) against liblcm as the sender: Python's
/// `lcm` publishes a small message and a 300 kB one (which liblcm sends as LC03 fragments),
/// and the bus hands both to their handlers byte for byte. UDP may lose a fragment when the
/// socket buffer (the kernel's default here) overflows under load, so each is sent five
/// times, 100 ms apart: at least one must arrive, every one that arrives must be exact, and
/// no more can be counted lost than did not arrive.
#[test]
fn our_udpm_reader_receives_what_liblcm_sends_whole_and_fragmented() {
    use semgeonav_bridge::transport::lcm::{
        LIBLCM_DEFAULT_URL, LcmBus, Subscription, effective_url,
    };
    use std::sync::mpsc;
    let url = effective_url().unwrap_or_else(|| LIBLCM_DEFAULT_URL.to_owned());
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let prefix = format!("SGNUDPM_{}_{}", std::process::id(), nanos % 1_000_000);
    let (small_ch, big_ch) = (format!("{prefix}_SMALL"), format!("{prefix}_BIG"));
    let (tx, rx) = mpsc::channel::<(String, Vec<u8>)>();
    let subs = [small_ch.clone(), big_ch.clone()]
        .into_iter()
        .map(|ch| {
            let tx = tx.clone();
            let name = ch.clone();
            Subscription::new(ch, move |b: &[u8], _| {
                let _ = tx.send((name.clone(), b.to_vec()));
            })
        })
        .collect();
    let bus = LcmBus::start(None, subs).unwrap();
    let script = format!(
        r#"
import lcm, time
lc = lcm.LCM("{url}")
big = bytes((i * 7 + i // 251) % 256 for i in range(300000))
for _ in range(5):
    lc.publish("{small_ch}", b"\x01\x02small")
    lc.publish("{big_ch}", big)
    time.sleep(0.1)
"#
    );
    common::run_script(&script);
    let mut got: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(3);
    while Instant::now() < deadline {
        if let Ok((ch, bytes)) = rx.recv_timeout(Duration::from_millis(100)) {
            got.entry(ch).or_default().push(bytes);
        }
    }
    let stats = bus.stats();
    bus.shutdown();
    let small = got.get(&small_ch).cloned().unwrap_or_default();
    assert!(!small.is_empty(), "no small message arrived");
    assert!(small.iter().all(|m| m == b"\x01\x02small"));
    let big: Vec<u8> = (0..300_000usize)
        .map(|i| ((i * 7 + i / 251) % 256) as u8)
        .collect();
    let bigs = got.get(&big_ch).cloned().unwrap_or_default();
    assert!(!bigs.is_empty(), "no fragmented message arrived of 5");
    assert!(bigs.iter().all(|m| *m == big), "reassembled byte for byte");
    // A fragmented message that did not arrive whole is counted as lost once the next one
    // from the same sender starts (the last one's loss shows only with a next message).
    let lost = stats
        .lost_messages
        .load(std::sync::atomic::Ordering::Relaxed) as usize;
    assert!(
        lost <= 5 - bigs.len(),
        "{lost} lost, {} arrived",
        bigs.len()
    );
}
