//! The shipped simulator model (`models/sim-nomad`) drives the closed loop: a short `free`
//! episode with the learned policy's candidates and the full planner reaches the goal within
//! the time limit. This is the learned model's end-to-end check in CI (the tiny fixture
//! model in `model_cli.rs` only checks the plumbing).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use semgeonav_core::{Config, Mode};
use semgeonav_hil::eval::{CandidateKind, EvalConfig, run_trial};
use semgeonav_hil::scenario::Scenario;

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
    // Issue 16: the shipped model (graphs, model card, the state dict training continues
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
