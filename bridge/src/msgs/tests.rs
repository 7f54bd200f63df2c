//! Unit tests of the codec: fingerprints against `lcm-gen`, exact bytes, errors, and
//! decoding arbitrary bytes without panicking.

use std::collections::BTreeSet;

use super::schema::{
    Dim, Member, MemberType, Primitive, Schema, base_hash, hash_string_update, hash_update,
    min_body_len, packed_fingerprint,
};
use super::*;

// ---------------------------------------------------------------------------------------
// Fingerprints
// ---------------------------------------------------------------------------------------

/// What `lcm-gen` 1.4 generates for `bridge/lcm/*.lcm`: the base hash (the constant in the
/// C `__semgeonav_X_hash_recursive` and the Python `_get_hash_recursive`) and the packed
/// fingerprint (the Python `_get_packed_fingerprint()`, big-endian).
const LCM_GEN: [(&str, u64, u64); 14] = [
    (
        "semgeonav.depth_image_t",
        0xdbc9_fd7a_3770_0fed,
        0xb793_faf4_6ee0_1fdb,
    ),
    (
        "semgeonav.rgb_image_t",
        0xb3d7_9963_b94f_58f1,
        0x67af_32c7_729e_b1e3,
    ),
    (
        "semgeonav.robot_state_t",
        0x206f_edb8_5284_1757,
        0x40df_db70_a508_2eae,
    ),
    (
        "semgeonav.velocity_command_t",
        0x215b_0686_5ef3_8b18,
        0x42b6_0d0c_bde7_1630,
    ),
    (
        "semgeonav.goal_selection_t",
        0xeb11_6e2a_d73f_29f9,
        0xa581_41e4_93bb_b7b8,
    ),
    (
        "semgeonav.operator_command_t",
        0xa9c2_9e5b_0f9e_0027,
        0x5385_3cb6_1f3c_004f,
    ),
    (
        "semgeonav.candidate_t",
        0x7b7a_84db_cb9f_b6f0,
        0xf6f5_09b7_973f_6de0,
    ),
    (
        "semgeonav.stream_stat_t",
        0xf024_26df_9323_c537,
        0xe048_4dbf_2647_8a6f,
    ),
    (
        "semgeonav.telemetry_t",
        0xbc5e_4e71_eaf4_5166,
        0x2737_4bd1_50f6_936b,
    ),
    (
        "semgeonav.log_info_t",
        0x6a06_8d67_5235_3099,
        0xd40d_1ace_a46a_6132,
    ),
    (
        "semgeonav.loop_event_t",
        0x9910_b4c9_f7b8_95cb,
        0x3221_6993_ef71_2b97,
    ),
    (
        "semgeonav.loop_step_t",
        0x15e7_9b78_6466_8f99,
        0x9012_0a18_a7af_7660,
    ),
    (
        "semgeonav.link_request_t",
        0x0b5f_7e77_80b3_34ba,
        0x16be_fcef_0166_6974,
    ),
    (
        "semgeonav.semantic_op_t",
        0x2cc0_ce23_0a48_0053,
        0x28e0_01d4_f9cd_646d,
    ),
];

/// (schema, packed fingerprint through the trait) of every type.
fn all_types() -> [(&'static Schema, u64); 14] {
    [
        (DepthImage::SCHEMA, DepthImage::fingerprint()),
        (RgbImage::SCHEMA, RgbImage::fingerprint()),
        (RobotState::SCHEMA, RobotState::fingerprint()),
        (VelocityCommand::SCHEMA, VelocityCommand::fingerprint()),
        (GoalSelection::SCHEMA, GoalSelection::fingerprint()),
        (OperatorCommand::SCHEMA, OperatorCommand::fingerprint()),
        (Candidate::SCHEMA, Candidate::fingerprint()),
        (StreamStat::SCHEMA, StreamStat::fingerprint()),
        (Telemetry::SCHEMA, Telemetry::fingerprint()),
        (LogInfo::SCHEMA, LogInfo::fingerprint()),
        (LoopEvent::SCHEMA, LoopEvent::fingerprint()),
        (LoopStep::SCHEMA, LoopStep::fingerprint()),
        (LinkRequest::SCHEMA, LinkRequest::fingerprint()),
        (SemanticOp::SCHEMA, SemanticOp::fingerprint()),
    ]
}

#[test]
fn fingerprints_match_lcm_gen() {
    for ((schema, fingerprint), (name, base, packed)) in all_types().into_iter().zip(LCM_GEN) {
        assert_eq!(schema.type_name, name);
        assert_eq!(base_hash(schema), base, "base hash of {name}");
        assert_eq!(
            fingerprint, packed,
            "fingerprint of {name}: {fingerprint:#018x}"
        );
        assert_eq!(packed_fingerprint(schema), packed, "{name}");
    }
    assert_eq!(DepthImage::TYPE_NAME, "semgeonav.depth_image_t");
    assert_eq!(Telemetry::TYPE_NAME, "semgeonav.telemetry_t");
}

#[test]
fn hash_update_shifts_arithmetically() {
    // `v >> 55` on C's signed int64_t copies the sign bit: for v = 0x8000_0000_0000_0000,
    // (v << 8) = 0 and (v >> 55) = -256 = 0xffff_ffff_ffff_ff00; + 'A' (0x41).
    assert_eq!(
        hash_update(i64::MIN, b'A' as i8) as u64,
        0xffff_ffff_ffff_ff41
    );
    // A logical shift would have given 0x100 + 0x41.
    assert_ne!(hash_update(i64::MIN, b'A' as i8) as u64, 0x141);
    // `char` is signed: a byte >= 0x80 is subtracted.
    assert_eq!(hash_update(0, 0xffu8 as i8), -1);
    // Overflow wraps.
    assert_eq!(
        hash_update(i64::MAX, 1),
        ((i64::MAX << 8) ^ (i64::MAX >> 55)) + 1
    );
}

#[test]
fn hash_of_a_tiny_struct_worked_by_hand() {
    // struct tiny_t { int8_t a; }, from v = 0x12345678, each step v = ((v<<8)^(v>>55)) + c
    // (v >> 55 is 0 until bit 55 is reached, so the first steps only shift in bytes):
    let steps: [(i8, u64); 10] = [
        (1, 0x0000_0012_3456_7801),          // strlen("a")
        (b'a' as i8, 0x0000_1234_5678_0161), // 'a' = 0x61
        (6, 0x0012_3456_7801_6106),          // strlen("int8_t")
        (b'i' as i8, 0x1234_5678_0161_0669), // 'i' = 0x69
        (b'n' as i8, 0x3456_7801_6106_6992), // (..6900 ^ 0x24) + 0x6e: the 0x12 wraps in
        (b't' as i8, 0x5678_0161_0669_92dc), // (..9200 ^ 0x68) + 0x74
        (b'8' as i8, 0x7801_6106_6992_dce4), // (..dc00 ^ 0xac) + 0x38
        (b'_' as i8, 0x0161_0669_92dc_e54f), // (..e400 ^ 0xf0) + 0x5f
        (b't' as i8, 0x6106_6992_dce5_4f76), // (..4f00 ^ 0x02) + 0x74
        (0, 0x0669_92dc_e54f_76c2),          // no dimensions: ndim = 0; (..7600 ^ 0xc2)
    ];
    let mut v: i64 = 0x1234_5678;
    for (c, want) in steps {
        v = hash_update(v, c);
        assert_eq!(v as u64, want, "after {c:#x}");
    }
    // The same through the string and struct functions.
    let v2 = hash_string_update(hash_string_update(0x1234_5678, "a"), "int8_t");
    assert_eq!(hash_update(v2, 0) as u64, 0x0669_92dc_e54f_76c2);
    const TINY: Schema = Schema {
        type_name: "t.tiny_t",
        members: &[Member::scalar("a", Primitive::Int8)],
    };
    // `lcm-gen -p` of that struct: `tmphash = (0x66992dce54f76c2)`, then rotated left by 1.
    assert_eq!(base_hash(&TINY), 0x0669_92dc_e54f_76c2);
    assert_eq!(packed_fingerprint(&TINY), 0x0cd3_25b9_ca9e_ed84);
}

#[test]
fn recursive_hash_adds_nested_types_and_stops_at_cycles() {
    // goal_selection_t = rotl(base + rotl(base(rgb_image_t), 1), 1).
    let rgb = base_hash(RgbImage::SCHEMA).rotate_left(1);
    assert_eq!(
        GoalSelection::fingerprint(),
        base_hash(GoalSelection::SCHEMA)
            .wrapping_add(rgb)
            .rotate_left(1)
    );
    // telemetry_t: one term per nested member.
    let expected = base_hash(Telemetry::SCHEMA)
        .wrapping_add(Candidate::fingerprint())
        .wrapping_add(StreamStat::fingerprint())
        .rotate_left(1);
    assert_eq!(Telemetry::fingerprint(), expected);

    // A type that nests itself counts 0 the second time (lcm-gen: `if X in parents:
    // return 0`). `struct node_t { int32_t n; node_t kids[n]; }` in lcm-gen -p:
    // `tmphash = (0x90afa2d13a5ee21c + node_t._get_hash_recursive(newparents))`, packed
    // 215f45a274bdc439.
    static NODE: Schema = Schema {
        type_name: "t.node_t",
        members: &[
            Member::scalar("n", Primitive::Int32),
            Member::array("kids", MemberType::Struct(&NODE), &[Dim::Var("n")]),
        ],
    };
    assert_eq!(base_hash(&NODE), 0x90af_a2d1_3a5e_e21c);
    assert_eq!(packed_fingerprint(&NODE), 0x215f_45a2_74bd_c439);
}

#[test]
fn minimum_body_lengths() {
    assert_eq!(DepthImage::MIN_BODY_LEN, 8 + 8 + 4 + 4 + 8 * 8 + 4);
    assert_eq!(RgbImage::MIN_BODY_LEN, 8 + 8 + 4 + 4 + 1 + 4);
    assert_eq!(
        GoalSelection::MIN_BODY_LEN,
        16 + 5 + RgbImage::MIN_BODY_LEN + 5 + 4 + 5 + 8 + 32
    );
    assert_eq!(Candidate::MIN_BODY_LEN, 4 + 4 + 7 * 8 + 4);
    assert_eq!(StreamStat::MIN_BODY_LEN, 5 + 6 * 8);
    const FIXED: Schema = Schema {
        type_name: "t.fixed_t",
        members: &[Member::array(
            "m",
            MemberType::Primitive(Primitive::Double),
            &[Dim::Const("3"), Dim::Const("4")],
        )],
    };
    assert_eq!(min_body_len(&FIXED), 96);
    for (m, encoded) in [
        (DepthImage::MIN_BODY_LEN, DepthImage::default().encode()),
        (Telemetry::MIN_BODY_LEN, Telemetry::default().encode()),
        (
            GoalSelection::MIN_BODY_LEN,
            GoalSelection::default().encode(),
        ),
    ] {
        assert_eq!(encoded.map(|b| b.len()), Ok(8 + m));
    }
}

// ---------------------------------------------------------------------------------------
// The schemas and constants against the .lcm files
// ---------------------------------------------------------------------------------------

/// A minimal `.lcm` reader: (struct name, members as (type, name, dims), constants as
/// (type, name, value)).
type Parsed = (
    String,
    Vec<(String, String, Vec<String>)>,
    Vec<(String, String, i64)>,
);

fn parse_lcm(text: &str) -> Parsed {
    let text: String = text
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let after_struct = text.split("struct").nth(1).unwrap();
    let (name, body) = after_struct.split_once('{').unwrap();
    let body = body.rsplit_once('}').unwrap().0;
    let (mut members, mut constants) = (Vec::new(), Vec::new());
    for decl in body.split(';').map(str::trim).filter(|d| !d.is_empty()) {
        if let Some(c) = decl.strip_prefix("const") {
            let (lhs, value) = c.split_once('=').unwrap();
            let mut words = lhs.split_whitespace();
            let (ty, name) = (words.next().unwrap(), words.next().unwrap());
            constants.push((ty.into(), name.into(), value.trim().parse().unwrap()));
        } else {
            let (ty, rest) = decl.split_once(char::is_whitespace).unwrap();
            let rest: String = rest.chars().filter(|c| !c.is_whitespace()).collect();
            let mut parts = rest.split('[');
            let name = parts.next().unwrap().to_string();
            let dims = parts.map(|d| d.trim_end_matches(']').to_string()).collect();
            members.push((ty.to_string(), name, dims));
        }
    }
    (name.trim().to_string(), members, constants)
}

#[test]
fn schemas_match_the_lcm_files() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm");
    let mut seen = BTreeSet::new();
    for (schema, _) in all_types() {
        let short = schema.type_name.strip_prefix("semgeonav.").unwrap();
        let text = std::fs::read_to_string(dir.join(format!("{short}.lcm"))).unwrap();
        assert!(text.contains("package semgeonav;"));
        let (name, members, _) = parse_lcm(&text);
        assert_eq!(name, short);
        let ours: Vec<(String, String, Vec<String>)> = schema
            .members
            .iter()
            .map(|m| {
                let ty = match m.ty {
                    MemberType::Primitive(p) => p.lcm_name().to_string(),
                    MemberType::Struct(s) => s.type_name.trim_start_matches("semgeonav.").into(),
                };
                let dims = m.dims.iter().map(|d| d.size().to_string()).collect();
                (ty, m.name.to_string(), dims)
            })
            .collect();
        assert_eq!(ours, members, "{short}");
        seen.insert(format!("{short}.lcm"));
    }
    let files: BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".lcm"))
        .collect();
    assert_eq!(files, seen, "every .lcm file has a Rust type");
}

#[test]
fn constants_match_the_lcm_files() {
    let ours: BTreeSet<(&str, &str, &str, i64)> = [
        (
            "rgb_image_t",
            "int8_t",
            "ENCODING_RGB8",
            RgbImage::ENCODING_RGB8.into(),
        ),
        (
            "rgb_image_t",
            "int8_t",
            "ENCODING_JPEG",
            RgbImage::ENCODING_JPEG.into(),
        ),
        (
            "operator_command_t",
            "int8_t",
            "START",
            OperatorCommand::START.into(),
        ),
        (
            "operator_command_t",
            "int8_t",
            "STOP",
            OperatorCommand::STOP.into(),
        ),
        (
            "operator_command_t",
            "int8_t",
            "ESTOP",
            OperatorCommand::ESTOP.into(),
        ),
        (
            "operator_command_t",
            "int8_t",
            "RECORD_START",
            OperatorCommand::RECORD_START.into(),
        ),
        (
            "operator_command_t",
            "int8_t",
            "RECORD_STOP",
            OperatorCommand::RECORD_STOP.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "STATE_IDLE",
            Telemetry::STATE_IDLE.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "STATE_RUNNING",
            Telemetry::STATE_RUNNING.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "STATE_STOPPED",
            Telemetry::STATE_STOPPED.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "STATE_ESTOP",
            Telemetry::STATE_ESTOP.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_DEPTH_STALE",
            Telemetry::STOP_DEPTH_STALE.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_CANDIDATES_STALE",
            Telemetry::STOP_CANDIDATES_STALE.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_STATE_STALE",
            Telemetry::STOP_STATE_STALE.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_ESTOP",
            Telemetry::STOP_ESTOP.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_PLANNER_ERROR",
            Telemetry::STOP_PLANNER_ERROR.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_OPERATOR",
            Telemetry::STOP_OPERATOR.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_NO_GOAL",
            Telemetry::STOP_NO_GOAL.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_SHUTDOWN",
            Telemetry::STOP_SHUTDOWN.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_ROBOT_LINK",
            Telemetry::STOP_ROBOT_LINK.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "CHECK_DEPTH",
            Telemetry::CHECK_DEPTH.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "LINK_UNCONFIRMED",
            Telemetry::LINK_UNCONFIRMED.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "LINK_DELIVERING",
            Telemetry::LINK_DELIVERING.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "LINK_NOT_DELIVERING",
            Telemetry::LINK_NOT_DELIVERING.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_SERIAL_ESTOP",
            Telemetry::STOP_SERIAL_ESTOP.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_GOAL_REACHED",
            Telemetry::STOP_GOAL_REACHED.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_DEPTH_BLIND",
            Telemetry::STOP_DEPTH_BLIND.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_BATTERY_CRITICAL",
            Telemetry::STOP_BATTERY_CRITICAL.into(),
        ),
        (
            "telemetry_t",
            "int32_t",
            "STOP_MOTOR_OVERHEAT",
            Telemetry::STOP_MOTOR_OVERHEAT.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "HEALTH_NONE",
            Telemetry::HEALTH_NONE.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "HEALTH_OK",
            Telemetry::HEALTH_OK.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "HEALTH_WARN",
            Telemetry::HEALTH_WARN.into(),
        ),
        (
            "telemetry_t",
            "int8_t",
            "HEALTH_CRITICAL",
            Telemetry::HEALTH_CRITICAL.into(),
        ),
        ("loop_event_t", "int8_t", "DEPTH", LoopEvent::DEPTH.into()),
        ("loop_event_t", "int8_t", "STATE", LoopEvent::STATE.into()),
        (
            "loop_event_t",
            "int8_t",
            "OPERATOR",
            LoopEvent::OPERATOR.into(),
        ),
        ("loop_event_t", "int8_t", "GOAL", LoopEvent::GOAL.into()),
        (
            "loop_event_t",
            "int8_t",
            "CANDIDATES",
            LoopEvent::CANDIDATES.into(),
        ),
        (
            "loop_event_t",
            "int8_t",
            "SEMANTIC_ERROR",
            LoopEvent::SEMANTIC_ERROR.into(),
        ),
        (
            "loop_event_t",
            "int8_t",
            "ESTOP_TRIPPED",
            LoopEvent::ESTOP_TRIPPED.into(),
        ),
        (
            "loop_event_t",
            "int8_t",
            "ESTOP_HEALTHY",
            LoopEvent::ESTOP_HEALTHY.into(),
        ),
        ("loop_event_t", "int8_t", "NOTE", LoopEvent::NOTE.into()),
        ("loop_event_t", "int8_t", "HEALTH", LoopEvent::HEALTH.into()),
        ("loop_event_t", "int8_t", "START", LoopEvent::START.into()),
        ("loop_event_t", "int8_t", "STOP", LoopEvent::STOP.into()),
        ("loop_event_t", "int8_t", "ESTOP", LoopEvent::ESTOP.into()),
        (
            "loop_event_t",
            "int8_t",
            "TRIP_STOP_PRESSED",
            LoopEvent::TRIP_STOP_PRESSED.into(),
        ),
        (
            "loop_event_t",
            "int8_t",
            "TRIP_HEARTBEAT_LOST",
            LoopEvent::TRIP_HEARTBEAT_LOST.into(),
        ),
        (
            "loop_event_t",
            "int8_t",
            "TRIP_PORT_LOST",
            LoopEvent::TRIP_PORT_LOST.into(),
        ),
        ("loop_step_t", "int8_t", "BEGIN", LoopStep::BEGIN.into()),
        ("loop_step_t", "int8_t", "STEP", LoopStep::STEP.into()),
        ("loop_step_t", "int8_t", "FINISH", LoopStep::FINISH.into()),
        ("semantic_op_t", "int8_t", "RESET", SemanticOp::RESET.into()),
        ("semantic_op_t", "int8_t", "ROUTE", SemanticOp::ROUTE.into()),
        ("semantic_op_t", "int8_t", "GOAL", SemanticOp::GOAL.into()),
        ("semantic_op_t", "int8_t", "CYCLE", SemanticOp::CYCLE.into()),
    ]
    .into_iter()
    .collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm");
    let mut theirs = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "lcm") {
            let (name, _, constants) = parse_lcm(&std::fs::read_to_string(&path).unwrap());
            for (ty, c, v) in constants {
                theirs.push((name.clone(), ty, c, v));
            }
        }
    }
    let theirs: BTreeSet<(&str, &str, &str, i64)> = theirs
        .iter()
        .map(|(s, t, c, v)| (s.as_str(), t.as_str(), c.as_str(), *v))
        .collect();
    assert_eq!(ours, theirs);
}

// ---------------------------------------------------------------------------------------
// Samples and round trips
// ---------------------------------------------------------------------------------------

fn candidate(index: i32, n: usize) -> Candidate {
    let f = |k: f32| (0..n).map(|i| k * i as f32 - 0.375).collect::<Vec<f32>>();
    Candidate {
        index,
        input_x: f(0.5),
        input_y: f(-0.25),
        refined_x: f(0.625),
        refined_y: f(-1.5),
        collision: 1.25,
        smoothness: -0.001,
        deviation: 3.0e-9,
        progress: -7.5,
        clearance: 0.1,
        total: 12.345_678_9,
        min_clearance_m: -1.0,
        iterations: -3,
    }
}

fn telemetry() -> Telemetry {
    Telemetry {
        utime: 1_700_000_000_123_456,
        seq: -42,
        state: Telemetry::STATE_ESTOP,
        planner_mode: "gradient ✓".into(),
        stop_reasons: Telemetry::STOP_ESTOP | Telemetry::STOP_NO_GOAL,
        latched_reasons: Telemetry::STOP_SERIAL_ESTOP,
        ttc_s: -1.0,
        center_m: 2.5,
        left_m: -1.0,
        right_m: 0.75,
        approach_speed_mps: 0.3,
        emergency: true,
        suppress_left: false,
        suppress_right: true,
        blind: false,
        v: 0.0,
        w: -0.8,
        selected: 1,
        candidates: vec![candidate(0, 0), candidate(7, 3)],
        points_x: vec![1.0, -2.5, 3.25],
        points_y: vec![0.0, 1e-7, -4.0],
        x: 10.5,
        y: -3.25,
        yaw: std::f64::consts::PI,
        goal_id: i64::MIN,
        goal_name: String::new(),
        goal_distance: -1.0,
        route_name: "lab-loop".into(),
        route_nodes: 25,
        route_destination: 24,
        route_closest: 7,
        route_subgoal: 8,
        window_first: 3,
        window_distances: vec![9.5, 7.25, 4.0, 1.5, 0.75, 2.5],
        recording: "hall-2".into(),
        recorded_nodes: 17,
        streams: vec![StreamStat {
            name: "depth".into(),
            age_s: 0.033,
            rate_hz: 30.0,
            received: 1 << 40,
            malformed: 2,
            dropped: 0,
            refused: 3,
        }],
        latency_p50_ms: 4.5,
        latency_p99_ms: 11.0,
        semantic_cycle_ms: 120.25,
        health_level: 2,
        health_age_s: 0.125,
        battery_soc_pct: 24.0,
        battery_voltage_v: 27.5,
        battery_current_a: -3.25,
        motor_temp_max_c: 71.0,
        motor_temp_max_index: 9,
        foot_force: [1, -2, 300, -400],
        link_state: Telemetry::LINK_NOT_DELIVERING,
        link_detail: "no sport service reads unitree_api::msg::dds_::Request_".into(),
        checks_off: Telemetry::CHECK_DEPTH,
        events: vec!["started".into(), String::new(), "e-stop ⛔".into()],
    }
}

fn goal() -> GoalSelection {
    GoalSelection {
        utime: 5,
        goal_id: -9,
        name: "kitchen.jpg".into(),
        image: RgbImage {
            utime: 1,
            seq: 2,
            width: 2,
            height: 1,
            encoding: RgbImage::ENCODING_RGB8,
            data: vec![255, 0, 0, 0, 255, 128],
        },
        route: "lab-loop".into(),
        destination: 12,
        source: "console@host".into(),
        counter: 1_765_000_000_000_001,
        mac: [0xa5; 32],
    }
}

fn depth(w: i32, h: i32) -> DepthImage {
    DepthImage {
        utime: 123,
        seq: 456,
        width: w,
        height: h,
        fx: 386.0,
        fy: 386.5,
        cx: 320.25,
        cy: 240.75,
        mount_forward_m: 0.3,
        mount_lateral_m: -0.01,
        mount_height_m: 0.25,
        mount_pitch_rad: 0.1,
        data: (0..(w * h * 2)).map(|i| (i * 7 % 251) as u8).collect(),
    }
}

/// Every type's sample, encoded.
fn samples() -> Vec<Vec<u8>> {
    vec![
        depth(4, 3).encode().unwrap(),
        goal().image.encode().unwrap(),
        RobotState {
            utime: 1,
            x: -1.5,
            y: 2.0,
            yaw: 0.5,
            vx: 0.25,
            vy: -0.125,
            yaw_rate: 0.75,
            mode: 3,
            error_code: -1,
        }
        .encode()
        .unwrap(),
        velocity(),
        goal().encode().unwrap(),
        OperatorCommand {
            utime: 77,
            command: OperatorCommand::START,
            route: String::new(),
            spacing_m: 0.0,
            source: "console@höst".into(),
            counter: 78,
            mac: [1; 32],
        }
        .encode()
        .unwrap(),
        candidate(3, 2).encode().unwrap(),
        telemetry().streams[0].encode().unwrap(),
        telemetry().encode().unwrap(),
    ]
}

fn velocity() -> Vec<u8> {
    VelocityCommand {
        utime: 1,
        seq: 2,
        depth_utime: 3,
        v: 0.25,
        w: -0.5,
        stop: true,
        stop_reasons: 9,
    }
    .encode()
    .unwrap()
}

fn round_trip<T: LcmMessage + PartialEq + std::fmt::Debug>(msg: &T) {
    let bytes = msg.encode().unwrap();
    assert_eq!(fingerprint_of(&bytes), Some(T::fingerprint()));
    assert_eq!(&T::decode(&bytes).unwrap(), msg);
    assert_eq!(T::decode(&bytes).unwrap().encode().unwrap(), bytes);
}

#[test]
fn round_trips() {
    round_trip(&depth(4, 3));
    round_trip(&depth(0, 0));
    round_trip(&goal());
    round_trip(&goal().image);
    round_trip(&telemetry());
    round_trip(&Telemetry::default());
    round_trip(&candidate(1, 5));
    round_trip(&telemetry().streams[0]);
    round_trip(&OperatorCommand {
        utime: -1,
        command: OperatorCommand::RECORD_START,
        route: "couloir 🤖".into(),
        spacing_m: 0.75,
        source: "🤖".into(),
        counter: i64::MIN,
        mac: std::array::from_fn(|i| i as u8),
    });
    round_trip(&RobotState::default());
    round_trip(&VelocityCommand::default());
}

#[test]
fn velocity_command_bytes() {
    let expected: Vec<u8> = [
        &0x42b6_0d0c_bde7_1630u64.to_be_bytes()[..],
        &[0, 0, 0, 0, 0, 0, 0, 1],       // utime = 1
        &[0, 0, 0, 0, 0, 0, 0, 2],       // seq = 2
        &[0, 0, 0, 0, 0, 0, 0, 3],       // depth_utime = 3
        &[0x3f, 0xd0, 0, 0, 0, 0, 0, 0], // v = 0.25
        &[0xbf, 0xe0, 0, 0, 0, 0, 0, 0], // w = -0.5
        &[1],                            // stop = true
        &[0, 0, 0, 9],                   // stop_reasons = 9
    ]
    .concat();
    assert_eq!(velocity(), expected);
    assert_eq!(expected.len(), 8 + VelocityCommand::MIN_BODY_LEN);
}

#[test]
fn operator_command_bytes() {
    let bytes = OperatorCommand {
        utime: -2,
        command: OperatorCommand::RECORD_START,
        route: "r".into(),
        spacing_m: 0.5,
        source: "é".into(),
        counter: 0x0102,
        mac: [0xee; 32],
    }
    .encode()
    .unwrap();
    // The fingerprint of `lcm-gen -p`: `tmphash = (0xa9c29e5b0f9e0027)`, rotated left by 1.
    let expected: Vec<u8> = [
        &0x5385_3cb6_1f3c_004fu64.to_be_bytes()[..],
        &[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xfe], // utime = -2
        &[4],                                              // command = RECORD_START
        &[0, 0, 0, 2, b'r', 0],                            // route "r": 1 byte + NUL
        &0.5f64.to_be_bytes()[..],                         // spacing_m
        &[0, 0, 0, 3, 0xc3, 0xa9, 0],                      // "é": 2 bytes + NUL
        &[0, 0, 0, 0, 0, 0, 1, 2],                         // counter = 0x0102
        &[0xee; 32],                                       // mac: 32 bytes, no length
    ]
    .concat();
    assert_eq!(bytes, expected);
}

#[test]
fn candidate_layout() {
    let bytes = candidate(1, 2).encode().unwrap();
    // fingerprint, index, num_waypoints = 2, four arrays of 2 floats, 7 doubles, int32.
    assert_eq!(bytes.len(), 8 + 4 + 4 + 4 * 2 * 4 + 7 * 8 + 4);
    assert_eq!(&bytes[12..16], &[0, 0, 0, 2]);
    assert_eq!(&bytes[16..20], &(-0.375f32).to_be_bytes());
}

#[test]
fn big_depth_frame() {
    let msg = depth(640, 480);
    assert_eq!(msg.data.len(), 614_400);
    let bytes = msg.encode().unwrap();
    assert_eq!(bytes.len(), 8 + DepthImage::MIN_BODY_LEN + 614_400);
    assert_eq!(bytes.capacity(), bytes.len(), "the buffer is sized once");
    assert_eq!(&bytes[bytes.len() - 614_400..], &msg.data[..]);
    assert_eq!(DepthImage::decode(&bytes).unwrap(), msg);
}

// ---------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------

#[test]
fn wrong_fingerprint() {
    let mut bytes = velocity();
    bytes[3] ^= 0x01;
    assert_eq!(
        VelocityCommand::decode(&bytes),
        Err(CodecError::Fingerprint {
            expected: 0x42b6_0d0c_bde7_1630,
            found: 0x42b6_0d0d_bde7_1630,
        })
    );
    // Another type's message.
    assert!(matches!(
        RobotState::decode(&velocity()),
        Err(CodecError::Fingerprint { .. })
    ));
}

#[test]
fn truncated() {
    let bytes = velocity();
    assert_eq!(
        VelocityCommand::decode(&bytes[..bytes.len() - 1]),
        Err(CodecError::Truncated {
            needed: 4,
            available: 3
        })
    );
    assert_eq!(
        VelocityCommand::decode(&bytes[..5]),
        Err(CodecError::Truncated {
            needed: 8,
            available: 5
        })
    );
    assert!(matches!(
        VelocityCommand::decode(&[]),
        Err(CodecError::Truncated { .. })
    ));
}

#[test]
fn trailing_bytes() {
    let mut bytes = velocity();
    bytes.extend_from_slice(&[0, 0, 0]);
    assert_eq!(
        VelocityCommand::decode(&bytes),
        Err(CodecError::TrailingBytes(3))
    );
}

#[test]
fn invalid_lengths() {
    let mut bytes = depth(2, 1).encode().unwrap();
    let at = 8 + DepthImage::MIN_BODY_LEN - 4; // data_size
    bytes[at..at + 4].copy_from_slice(&(-1i32).to_be_bytes());
    assert_eq!(
        DepthImage::decode(&bytes),
        Err(CodecError::InvalidLength {
            field: "data_size",
            value: -1
        })
    );
    // More than the bytes left: refused before allocating.
    bytes[at..at + 4].copy_from_slice(&i32::MAX.to_be_bytes());
    assert_eq!(
        DepthImage::decode(&bytes),
        Err(CodecError::InvalidLength {
            field: "data_size",
            value: i64::from(i32::MAX)
        })
    );
    // One more than there is.
    bytes[at..at + 4].copy_from_slice(&5i32.to_be_bytes());
    assert!(matches!(
        DepthImage::decode(&bytes),
        Err(CodecError::InvalidLength { value: 5, .. })
    ));

    // A string length of 0 (no room for the NUL) and a negative one.
    let mut op = OperatorCommand::default().encode().unwrap();
    let at = 8 + 8 + 1;
    for bad in [0i32, -7] {
        op[at..at + 4].copy_from_slice(&bad.to_be_bytes());
        assert_eq!(
            OperatorCommand::decode(&op),
            Err(CodecError::InvalidLength {
                field: "route",
                value: bad.into()
            })
        );
    }
    // A candidate count that the remaining bytes cannot hold.
    let mut t = Telemetry::default().encode().unwrap();
    let at = 8 + 8 + 8 + 1 + 5 + 4 + 4 + 5 * 8 + 4 + 2 * 8 + 4;
    assert_eq!(&t[at..at + 4], &[0, 0, 0, 0]);
    t[at..at + 4].copy_from_slice(&4i32.to_be_bytes());
    assert_eq!(
        Telemetry::decode(&t),
        Err(CodecError::InvalidLength {
            field: "num_candidates",
            value: 4
        })
    );
}

#[test]
fn invalid_bool_and_strings() {
    let mut bytes = velocity();
    let at = 8 + 40;
    bytes[at] = 2;
    assert_eq!(
        VelocityCommand::decode(&bytes),
        Err(CodecError::InvalidBool {
            field: "stop",
            value: 2
        })
    );

    let op = |source: &[u8]| {
        let mut b = OperatorCommand::default().encode().unwrap();
        b.truncate(8 + 9);
        b.extend_from_slice(&[0, 0, 0, 1, 0]); // route: ""
        b.extend_from_slice(&[0; 8]); // spacing_m
        b.extend_from_slice(&(source.len() as i32).to_be_bytes());
        b.extend_from_slice(source);
        b.extend_from_slice(&[0; 8 + 32]); // counter, mac
        OperatorCommand::decode(&b)
    };
    assert_eq!(op(b"ok\0").map(|m| m.source), Ok("ok".into()));
    for (bad, reason) in [
        (&b"ab"[..], "not NUL-terminated"),
        (b"a\0b\0", "NUL inside the string"),
        (b"\xff\xfe\0", "not UTF-8"),
    ] {
        assert_eq!(
            op(bad),
            Err(CodecError::InvalidString {
                field: "source",
                reason
            })
        );
    }
    let nul = OperatorCommand {
        source: "a\0b".into(),
        ..Default::default()
    };
    assert!(matches!(
        nul.encode(),
        Err(CodecError::InvalidString {
            field: "source",
            ..
        })
    ));
}

#[test]
fn mismatched_and_too_long() {
    let mut c = candidate(0, 3);
    c.refined_y.pop();
    assert_eq!(
        c.encode(),
        Err(CodecError::MismatchedLengths {
            field: "refined_y",
            expected: 3,
            found: 2
        })
    );
    let mut t = telemetry();
    t.points_y.push(1.0);
    assert_eq!(
        t.encode(),
        Err(CodecError::MismatchedLengths {
            field: "points_y",
            expected: 3,
            found: 4
        })
    );
    // A bad nested candidate fails the whole telemetry message.
    let mut t = telemetry();
    t.candidates[1].input_y.clear();
    assert!(matches!(
        t.encode(),
        Err(CodecError::MismatchedLengths {
            field: "input_y",
            ..
        })
    ));
    let len = i32::MAX as usize + 1;
    assert_eq!(
        wire::len_i32("data_size", len),
        Err(CodecError::TooLong {
            field: "data_size",
            len
        })
    );
    assert_eq!(wire::len_i32("data_size", len - 1), Ok(i32::MAX));
}

#[test]
fn errors_display() {
    let e = CodecError::Fingerprint {
        expected: 1,
        found: 2,
    };
    assert_eq!(
        e.to_string(),
        "fingerprint 0x0000000000000002 is not the expected 0x0000000000000001"
    );
}

// ---------------------------------------------------------------------------------------
// Arbitrary bytes never panic
// ---------------------------------------------------------------------------------------

/// Decodes `bytes` as every type (Ok or Err, never a panic); returns how many decoded.
fn decode_as_all(bytes: &[u8]) -> usize {
    [
        DepthImage::decode(bytes).is_ok(),
        RgbImage::decode(bytes).is_ok(),
        RobotState::decode(bytes).is_ok(),
        VelocityCommand::decode(bytes).is_ok(),
        GoalSelection::decode(bytes).is_ok(),
        OperatorCommand::decode(bytes).is_ok(),
        Candidate::decode(bytes).is_ok(),
        StreamStat::decode(bytes).is_ok(),
        Telemetry::decode(bytes).is_ok(),
    ]
    .into_iter()
    .filter(|ok| *ok)
    .count()
}

/// Also decode the body alone, so mutations past the fingerprint check are exercised.
fn decode_bodies(bytes: &[u8]) {
    let body = bytes.get(8..).unwrap_or(&[]);
    let _ = DepthImage::decode_body(&mut Reader::new(body));
    let _ = RgbImage::decode_body(&mut Reader::new(body));
    let _ = RobotState::decode_body(&mut Reader::new(body));
    let _ = VelocityCommand::decode_body(&mut Reader::new(body));
    let _ = GoalSelection::decode_body(&mut Reader::new(body));
    let _ = OperatorCommand::decode_body(&mut Reader::new(body));
    let _ = Candidate::decode_body(&mut Reader::new(body));
    let _ = StreamStat::decode_body(&mut Reader::new(body));
    let _ = Telemetry::decode_body(&mut Reader::new(body));
}

#[test]
fn every_truncation_fails_cleanly() {
    for bytes in samples() {
        assert_eq!(
            decode_as_all(&bytes),
            1,
            "a sample decodes as its own type only"
        );
        for cut in 0..bytes.len() {
            assert_eq!(decode_as_all(&bytes[..cut]), 0, "prefix of {cut} bytes");
            decode_bodies(&bytes[..cut]);
        }
    }
}

#[test]
fn random_byte_flips_never_panic() {
    // xorshift64*: deterministic, no dependency.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        state.wrapping_mul(0x2545_f491_4f6c_dd1d)
    };
    for bytes in samples() {
        for _ in 0..2000 {
            let mut m = bytes.clone();
            let flips = 1 + (next() % 4) as usize;
            for _ in 0..flips {
                let at = (next() % m.len() as u64) as usize;
                m[at] = match next() % 4 {
                    0 => 0xff,
                    1 => 0x80,
                    2 => 0,
                    _ => next() as u8,
                };
            }
            decode_as_all(&m);
            decode_bodies(&m);
            // A decode that succeeds re-encodes to the same bytes.
            if let Ok(t) = Telemetry::decode(&m) {
                assert_eq!(t.encode().unwrap(), m);
            }
        }
        // Random garbage of every length up to the sample's.
        for len in 0..bytes.len().min(300) {
            let m: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            decode_as_all(&m);
            decode_bodies(&m);
        }
    }
}

// ---------------------------------------------------------------------------------------
// rc_command_lcmt (walk-these-ways)
// ---------------------------------------------------------------------------------------

#[test]
fn rc_command_has_the_walk_these_ways_fingerprint_and_file() {
    // lcm-gen's base hash of their rc_command_lcmt.lcm, and its packed fingerprint
    // (REFERENCE.md section 3).
    assert_eq!(base_hash(RcCommand::SCHEMA), 0xc772_6b02_ec3e_7de2);
    assert_eq!(RcCommand::fingerprint(), 0x8ee4_d605_d87c_fbc5);
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm/external/rc_command_lcmt.lcm");
    let (name, members, constants) = parse_lcm(&std::fs::read_to_string(path).unwrap());
    assert_eq!(name, "rc_command_lcmt");
    assert!(constants.is_empty());
    let ours: Vec<(String, String, Vec<String>)> = RcCommand::SCHEMA
        .members
        .iter()
        .map(|m| {
            let MemberType::Primitive(p) = m.ty else {
                panic!("rc_command_lcmt has only primitives")
            };
            let dims = m.dims.iter().map(|d| d.size().to_string()).collect();
            (p.lcm_name().to_string(), m.name.to_string(), dims)
        })
        .collect();
    assert_eq!(ours, members);
}

#[test]
fn rc_command_sticks_carry_forward_speed_and_negated_yaw_rate() {
    // 0.3 m/s on a 1 m/s stick, 0.4 rad/s left on a 2 rad/s stick: right_stick[0] = -0.2.
    let c = RcCommand::velocity(0.3, 0.4, 1.0, 2.0);
    assert_eq!(c.left_stick, [0.0, 0.3]);
    assert_eq!(c.right_stick, [-0.2, 0.0]);
    assert_eq!((c.mode, c.knobs), (0, [0.0; 2]));
    let switches = [
        c.left_upper_switch,
        c.left_lower_left_switch,
        c.left_lower_right_switch,
        c.right_upper_switch,
        c.right_lower_left_switch,
        c.right_lower_right_switch,
    ];
    assert_eq!(switches, [0; 6]);
    // Clamped to the stick's range; non-finite is a stop.
    assert_eq!(RcCommand::velocity(5.0, -5.0, 1.0, 1.0).left_stick[1], 1.0);
    assert_eq!(RcCommand::velocity(5.0, -5.0, 1.0, 1.0).right_stick[0], 1.0);
    assert_eq!(
        RcCommand::velocity(f64::NAN, f64::INFINITY, 1.0, 1.0),
        RcCommand::default()
    );
}

#[test]
fn rc_command_bytes_worked_by_hand() {
    let c = RcCommand {
        mode: 1,
        left_stick: [0.0, 0.5],
        right_stick: [-0.25, 0.0],
        knobs: [0.0, 0.0],
        right_lower_right_switch: -1,
        ..RcCommand::default()
    };
    let bytes = c.encode().unwrap();
    let mut want = vec![0x8e, 0xe4, 0xd6, 0x05, 0xd8, 0x7c, 0xfb, 0xc5, 0x00, 0x01];
    want.extend([0, 0, 0, 0, 0x3f, 0x00, 0, 0]); // 0.0, 0.5
    want.extend([0xbe, 0x80, 0, 0, 0, 0, 0, 0]); // -0.25, 0.0
    want.extend([0; 8]);
    want.extend([0; 10]);
    want.extend([0xff, 0xff]);
    assert_eq!(bytes, want);
    assert_eq!(bytes.len(), 8 + 2 + 24 + 12);
    assert_eq!(RcCommand::decode(&bytes).unwrap(), c);
    for n in 0..bytes.len() {
        assert!(RcCommand::decode(&bytes[..n]).is_err(), "truncated to {n}");
    }
}

#[test]
fn every_stop_reason_is_a_telemetry_bit_of_the_lcm_file_and_back() {
    use crate::safety::monitor::reason;
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm/telemetry_t.lcm"),
    )
    .unwrap();
    let (_, _, constants) = parse_lcm(&text);
    let wire: BTreeSet<i64> = constants
        .iter()
        .filter(|(_, name, _)| name.starts_with("STOP_"))
        .map(|(_, _, v)| *v)
        .collect();
    let ours: BTreeSet<i64> = reason::NAMES.iter().map(|(b, _)| i64::from(*b)).collect();
    assert_eq!(
        ours, wire,
        "safety::reason::NAMES against telemetry_t.STOP_*"
    );
    assert_eq!(ours.len(), reason::NAMES.len(), "one name per bit");
    let all = reason::NAMES.iter().fold(0, |acc, (b, _)| acc | b);
    assert_eq!(
        all.count_ones() as usize,
        reason::NAMES.len(),
        "one bit each"
    );
    assert_eq!(
        reason::describe(reason::DEPTH_STALE | reason::ESTOP),
        "depth stale, e-stop"
    );
}

#[test]
fn field_log_records_round_trip_bit_for_bit() {
    let event = LoopEvent {
        kind: LoopEvent::CANDIDATES,
        at_ns: -1_250_000,
        utime: 1_700_000_000_000_001,
        number: 7,
        cycle: 31,
        code: LoopEvent::ESTOP,
        text: "console@host".into(),
        pose: [1.5, -0.25, std::f64::consts::PI],
        candidate_len: vec![2, 1],
        // Doubles, not floats: a replay plans on exactly these.
        x: vec![0.1, 0.2, 1.0 / 3.0],
        y: vec![-0.1, f64::MIN_POSITIVE, 2.5],
        has_distance: true,
        distance: 4.75,
        reached: true,
        route: "hall".into(),
        route_nodes: 12,
        route_destination: 11,
        route_closest: 3,
        route_subgoal: 4,
        route_distance: 1.5,
        route_in_reach: false,
        window_first: 2,
        window_distances: vec![3.0, 2.0],
        cycle_ms: 79.5,
        soc_pct: 55.0,
        voltage_v: 28.8,
        current_a: -3.5,
        motor_max_c: 61.0,
        motor_max_index: 11,
        foot_force: [-1, 2, 300, -32768],
    };
    let step = LoopStep {
        utime: 1_700_000_000_000_123,
        number: 42,
        kind: LoopStep::STEP,
        readings_ns: vec![10, 11, 12],
        utimes: vec![1_700_000_000_000_100],
        estops: 1,
        serial_trips: 2,
        events: vec![event.clone(), LoopEvent::default()],
        depth_utime: 1_700_000_000_000_001,
        selected: 3,
        v: 0.25,
        w: -0.125,
        stop_reasons: 0,
        link_state: 2,
        link_detail: "no subscriber reads geometry_msgs::msg::dds_::Twist_ on /cmd_vel".into(),
    };
    let bytes = step.encode().unwrap();
    assert_eq!(&bytes[..8], &LoopStep::fingerprint().to_be_bytes());
    assert_eq!(LoopStep::decode(&bytes).unwrap(), step);
    assert_eq!(LoopEvent::decode(&event.encode().unwrap()).unwrap(), event);
    // Arrays that share a length must agree.
    let mut bad = event.clone();
    bad.y.pop();
    assert!(bad.encode().is_err());
    let info = LogInfo {
        utime: 5,
        version: "0.1.0".into(),
        config: "[planner]\nmode = \"full\"\n".into(),
        source: "learned".into(),
        needs_goal: true,
    };
    assert_eq!(LogInfo::decode(&info.encode().unwrap()).unwrap(), info);
    let request = LinkRequest {
        utime: 7,
        link: "go2".into(),
        id: 1_700_000_000_000_000_123,
        api_id: 1008,
        parameter: "{\"x\":0.3,\"y\":0.0,\"z\":-0.1}".into(),
        v: 0.0,
        w: 0.0,
    };
    assert_eq!(
        LinkRequest::decode(&request.encode().unwrap()).unwrap(),
        request
    );
    let image = |v: u8| RgbImage {
        utime: 3,
        seq: 4,
        width: 2,
        height: 1,
        encoding: RgbImage::ENCODING_RGB8,
        data: vec![v; 6],
    };
    let route = SemanticOp {
        utime: 8,
        seq: 3,
        kind: SemanticOp::ROUTE,
        text: "hall".into(),
        destination: -1,
        images: vec![image(1), image(200)],
        ..SemanticOp::default()
    };
    let route_bytes = route.encode().unwrap();
    assert_eq!(SemanticOp::decode(&route_bytes).unwrap(), route);
    let cycle = SemanticOp {
        utime: 9,
        kind: SemanticOp::CYCLE,
        number: 12,
        time_s: 1.0 / 3.0,
        pose: [0.5, -1.25, 3.0],
        has_rgb: true,
        rgb_utime: 1_700_000_000_000_002,
        rgb_seq: -5,
        ..SemanticOp::default()
    };
    assert_eq!(SemanticOp::decode(&cycle.encode().unwrap()).unwrap(), cycle);
    // Every truncation is an error, never a panic.
    for n in 0..bytes.len() {
        assert!(LoopStep::decode(&bytes[..n]).is_err(), "{n}");
    }
    for n in 0..route_bytes.len() {
        assert!(SemanticOp::decode(&route_bytes[..n]).is_err(), "{n}");
    }
}
