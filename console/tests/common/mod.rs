//! Shared fixtures: a deterministic clock, telemetry like the bridge's, and an App fed with
//! a few seconds of it.

#![allow(dead_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use semgeonav_bridge::msgs::{Candidate, StreamStat, Telemetry};
use semgeonav_console::app::{App, Clock, Event, Settings};

/// Wall-clock time of the fixtures' start, microseconds.
pub const UTIME0: i64 = 1_700_000_000_000_000;

/// A clock `t` seconds after `base`.
pub fn at(base: Instant, t: f64) -> Clock {
    Clock {
        now: base + Duration::from_secs_f64(t),
        utime: UTIME0 + (t * 1e6) as i64,
    }
}

/// The checked-in goal images (relative to the package, as the tests run there).
pub fn goal_dir() -> PathBuf {
    PathBuf::from("tests/fixtures/goals")
}

/// Console settings for the tests.
pub fn settings() -> Settings {
    Settings {
        source: "console@test".into(),
        url: "udpm://239.255.76.67:7667?ttl=0".into(),
        goal_dir: Some(goal_dir()),
        ..Settings::default()
    }
}

fn candidate(index: i32, turn: f32, total: f64) -> Candidate {
    let n = 8;
    let input_x: Vec<f32> = (1..=n).map(|i| i as f32 * 0.3).collect();
    let input_y: Vec<f32> = input_x.iter().map(|x| turn * x * x * 0.15).collect();
    let refined_y: Vec<f32> = input_y.iter().map(|y| y * 0.8 + 0.02).collect();
    Candidate {
        index,
        refined_x: input_x.clone(),
        input_x,
        input_y,
        refined_y,
        collision: total * 0.5,
        smoothness: 0.12,
        deviation: 0.31,
        progress: -1.25,
        clearance: 0.08,
        total,
        min_clearance_m: 0.42 + f64::from(index) * 0.1,
        iterations: 12 + index,
    }
}

fn stream(name: &str, age_s: f64, rate_hz: f64, received: i64) -> StreamStat {
    StreamStat {
        name: name.into(),
        age_s,
        rate_hz,
        received,
        malformed: 0,
        dropped: 0,
        refused: 0,
    }
}

/// Telemetry of a running bridge, `k` cycles in.
pub fn telemetry(k: i64) -> Telemetry {
    let phase = k as f64 * 0.2;
    let points: Vec<(f32, f32)> = (0..24)
        .map(|i| (2.0 + (i % 6) as f32 * 0.05, -0.6 + (i / 6) as f32 * 0.1))
        .chain((0..10).map(|i| (0.5 + i as f32 * 0.3, 1.2)))
        .collect();
    Telemetry {
        utime: UTIME0 + k * 100_000,
        seq: 400 + k,
        state: Telemetry::STATE_RUNNING,
        planner_mode: "full".into(),
        stop_reasons: 0,
        latched_reasons: 0,
        ttc_s: 2.0 + phase.sin(),
        center_m: 1.8 + 0.5 * phase.cos(),
        left_m: 0.9,
        right_m: if k % 10 == 0 { -1.0 } else { 3.2 },
        approach_speed_mps: 0.25,
        emergency: false,
        suppress_left: true,
        suppress_right: false,
        blind: false,
        v: 0.28 + 0.05 * phase.sin(),
        w: -0.12 + 0.1 * phase.cos(),
        selected: 1,
        candidates: vec![
            candidate(0, 1.0, 3.75),
            candidate(1, 0.2, 1.5),
            candidate(2, -1.0, 2.25),
            candidate(3, -0.3, 1250.0),
        ],
        points_x: points.iter().map(|p| p.0).collect(),
        points_y: points.iter().map(|p| p.1).collect(),
        x: 1.25,
        y: -0.4,
        yaw: 0.2,
        goal_id: 1000,
        goal_name: "goal.png".into(),
        goal_distance: 7.5,
        route_name: String::new(),
        route_nodes: 0,
        route_destination: -1,
        route_closest: -1,
        route_subgoal: -1,
        window_first: -1,
        window_distances: Vec::new(),
        recording: String::new(),
        recorded_nodes: 0,
        streams: vec![
            stream("depth", 0.02, 30.0, 9000),
            stream("rgb", 0.1, 15.0, 4500),
            stream("state", 0.01, 50.0, 15000),
            stream("candidates", 0.6, 4.0, 1200),
            stream("goal", 12.0, 1.0, 3),
            StreamStat {
                refused: 2,
                ..stream("operator", -1.0, 0.0, 1)
            },
            stream("robot_link", 0.01, 30.0, 9100),
        ],
        latency_p50_ms: 1.8,
        latency_p99_ms: 4.2,
        semantic_cycle_ms: 180.0,
        health_level: Telemetry::HEALTH_WARN,
        health_age_s: 0.02,
        battery_soc_pct: 23.0,
        battery_voltage_v: 27.4,
        battery_current_a: -6.5,
        motor_temp_max_c: 58.0,
        motor_temp_max_index: 4,
        foot_force: [120, 118, 0, 131],
        link_state: Telemetry::LINK_DELIVERING,
        link_detail: "1 sport service of unitree_api::msg::dds_::Request_ on rt/api/sport/request"
            .into(),
        checks_off: 0,
        events: vec![
            "   0.412 s goal 1000: goal.png".into(),
            "   2.101 s operator start (console@robot)".into(),
            "   2.150 s running".into(),
        ],
    }
}

/// A console that has received `n` telemetry messages at 10 Hz, the last at `t` seconds.
pub fn fed_app(n: i64, t: f64) -> (App, Instant) {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    for k in 0..n {
        let s = t - (n - 1 - k) as f64 * 0.1;
        let c = at(base, s);
        app.handle(c, Event::Telemetry(Box::new(telemetry(k)), c.now));
    }
    app.handle(at(base, t), Event::Tick);
    (app, base)
}
