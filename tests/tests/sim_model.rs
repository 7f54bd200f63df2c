//! The shipped simulator model (`models/sim-nomad`) drives the closed loop: a short `free`
//! episode with the learned policy's candidates and the full planner reaches the goal within
//! the time limit. This is the learned model's end-to-end check in CI (the tiny fixture
//! model in `src/cli/model.rs` only checks the plumbing).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use semgeonav_core::{Config, Mode};
use semgeonav_hil::eval::{CandidateKind, EvalConfig, run_trial};
use semgeonav_hil::sim::scenario::Scenario;

fn shipped_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad")
}

#[test]
fn shipped_model_reaches_the_goal_in_free() {
    let dir = shipped_model();
    assert!(
        dir.join("model.toml").is_file(),
        "{} is missing: the shipped model is part of the repository",
        dir.display()
    );
    let cfg = EvalConfig::default();
    let t = run_trial(
        &Scenario::Free,
        Mode::Full,
        &CandidateKind::Model(dir, 3.0),
        &Config::default(),
        1000,
        &cfg,
    )
    .unwrap();
    assert!(t.success, "{t:?}");
    assert!(!t.collided && t.planner_errors == 0);
    let time = t.time_s.unwrap();
    assert!(time < cfg.time_limit_s, "{time}");
    // The goal is 11 m ahead with a 0.5 m tolerance: 10.5 m at no more than 0.4 m/s takes
    // at least 26.25 s. The model's path is no detour either.
    assert!(time >= 26.25, "{time}");
    assert!(t.path_length_m < 16.0, "{}", t.path_length_m);
}

#[test]
fn shipped_model_stays_under_30_mb_and_keeps_its_weights() {
    // The shipped model (graphs, model card, the state dict training continues
    // from) stays under 30 MB.
    let dir = shipped_model();
    let mut total = 0u64;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let entry = entry.unwrap();
        total += entry.metadata().unwrap().len();
    }
    assert!(total < 30_000_000, "{} holds {total} bytes", dir.display());
    let weights = std::fs::metadata(dir.join("weights.pt")).unwrap();
    assert!(
        weights.len() > 1_000_000,
        "weights.pt is {} bytes",
        weights.len()
    );
}

#[test]
fn route_return_starts_beside_the_route_and_reports_where_it_came_to_rest() {
    use semgeonav_core::semantic::topomap::TopoConfig;
    use semgeonav_hil::eval::route_rec::RouteOptions;
    use semgeonav_hil::eval::{evaluate_return, return_starts};

    // Trial i alternates left and right and walks through the headings every two trials.
    let h = [0.0, 0.3, -0.3];
    let starts = return_starts(0.5, &h, 5.0, 5);
    let got: Vec<(f64, f64)> = starts.iter().map(|r| (r.offset_m, r.heading_rad)).collect();
    assert_eq!(
        got,
        [
            (0.5, 0.0),
            (-0.5, 0.0),
            (0.5, 0.3),
            (-0.5, 0.3),
            (0.5, -0.3)
        ]
    );

    let kind = CandidateKind::Route(
        shipped_model(),
        RouteOptions::default(),
        TopoConfig::default(),
    );
    let cfg = EvalConfig {
        time_limit_s: 25.0,
        ..EvalConfig::default()
    };
    let out = evaluate_return(
        &[1.0],
        &[20f64.to_radians()],
        4.0,
        Mode::Full,
        &kind,
        &Config::default(),
        2,
        1000,
        2,
        &cfg,
        &|| (),
    )
    .unwrap();
    assert_eq!(out.len(), 1);
    let s = &out[0];
    assert_eq!((s.offset_m, s.trials.len()), (1.0, 2));
    for (k, (start, t)) in s.trials.iter().enumerate() {
        let side = if k == 0 { 1.0 } else { -1.0 };
        assert_eq!(start.offset_m, side);
        // The robot starts 1 m beside (7, 0), the first node of a 4 m route to (11, 0),
        // turned 20 degrees left, and the route is 4 m at 0.5 m a node.
        let p0 = t.path[0];
        assert!(
            (p0.x - 7.0).abs() < 1e-9 && (p0.y - side).abs() < 1e-9,
            "{p0:?}"
        );
        assert!((p0.yaw - 20f64.to_radians()).abs() < 1e-9);
        assert!((8..=10).contains(&t.nodes.unwrap()), "{:?}", t.nodes);
        // The lateral error is where the robot came to rest, in the goal's frame.
        let end = *t.path.last().unwrap();
        assert!((t.final_goal_offset_m.1 - end.y).abs() < 1e-9);
        assert!((t.final_goal_offset_m.0 - (end.x - 11.0)).abs() < 1e-9);
        assert!(!t.collided);
    }
    let lat = s.lateral_errors();
    assert_eq!(lat.len(), 2);
    let v = s.to_json();
    assert_eq!(v["trial_count"], 2);
    assert_eq!(v["trials"][1]["start_offset_m"], -1.0);
}

#[test]
fn relabelling_forks_the_policys_drive_and_labels_it_with_the_route_expert() {
    use semgeonav_hil::eval::dagger::{DaggerConfig, relabel_episode, write_fork};
    use semgeonav_hil::eval::datagen::{DatagenConfig, Expert};

    let cfg = DatagenConfig {
        expert: Expert::Route,
        ..DatagenConfig::default()
    };
    // 8 s of the policy's drive: about 32 semantic cycles, a fork every 8.
    let eval = EvalConfig {
        time_limit_s: 8.0,
        ..EvalConfig::default()
    };
    let dagger = DaggerConfig {
        fork_every: 8,
        fork_frames: 24,
        ..DaggerConfig::default()
    };
    let (stats, forks) = relabel_episode(
        500_000,
        &shipped_model(),
        &Config::default(),
        &cfg,
        &dagger,
        &eval,
    )
    .unwrap()
    .unwrap();
    assert!((30..=33).contains(&stats.cycles), "{stats:?}");
    assert!(stats.timed_out && !stats.collided, "{stats:?}");
    assert_eq!(stats.forks + stats.forks_dropped, stats.cycles.div_ceil(8));
    assert!(stats.forks >= 3, "{stats:?}");
    let step_max = cfg.max_speed_mps / cfg.rate_hz + 1e-6;
    for f in &forks {
        assert_eq!(f.cycle % 8, 0);
        let r = &f.run;
        let n = r.poses.len();
        assert_eq!(
            (r.frames.len(), r.route_frames.len(), r.route_poses.len()),
            (n, n, n)
        );
        // The policy's own frames before the fork (at most the context), then the expert's
        // 24 frames from the fork; the labelled states leave 16 expert frames after them.
        assert_eq!(f.sample_from, f.cycle.min(3));
        assert_eq!(n, f.sample_from + 24);
        assert_eq!(f.sample_to, n - 16);
        // The expert drives on from where the policy was, at no more than cruise speed.
        for pair in r.poses[f.sample_from..].windows(2) {
            let step = (pair[1].position() - pair[0].position()).norm();
            assert!(step <= step_max, "{step}");
        }
        // The route's views are taken on the route, never going back along it.
        for pair in r.route_poses.windows(2) {
            let back = (pair[1].position() - pair[0].position()).dot(&semgeonav_core::Vec2::new(
                pair[0].yaw.cos(),
                pair[0].yaw.sin(),
            ));
            assert!(back > -0.05, "route views go back by {back}");
        }
    }
    let b = &forks[1];
    let dir = std::env::temp_dir().join(format!("semgeonav-dagger-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_fork(&dir, 500_000, b, 90).unwrap();
    let folder = dir.join(format!("dag_0500000_{:03}", b.cycle));
    let labels: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("labels.json")).unwrap())
            .unwrap();
    assert_eq!(labels["sample_from"], b.sample_from);
    assert_eq!(labels["sample_to"], b.sample_to);
    assert!(folder.join("route").join("0.jpg").is_file());
    assert!(
        folder
            .join(format!("{}.jpg", b.run.poses.len() - 1))
            .is_file()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
