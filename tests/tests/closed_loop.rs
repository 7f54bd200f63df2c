//! Short closed-loop episodes of every scenario, determinism, and the `eval` CLI.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::hil;
use semgeonav_core::{Config, Mode};
use semgeonav_hil::eval::{CandidateKind, EvalConfig, run_trial};
use semgeonav_hil::sim::scenario::Scenario;

fn trial(s: Scenario, mode: Mode, seed: u64) -> semgeonav_hil::eval::TrialResult {
    run_trial(
        &s,
        mode,
        &CandidateKind::Oracle,
        &Config::default(),
        seed,
        &EvalConfig::default(),
    )
    .unwrap()
}

#[test]
fn full_method_reaches_the_goal_in_every_scenario() {
    for s in [Scenario::Free, Scenario::Single, Scenario::Multi] {
        let t = trial(s.clone(), Mode::Full, 1);
        assert!(t.success, "{s}: {t:?}");
        assert!(!t.collided);
        let time = t.time_s.unwrap();
        assert!(time > 20.0 && time < 60.0, "{s}: {time}");
        assert!(t.path_length_m > 10.0);
        assert!(t.min_clearance_m > 0.0);
    }
}

#[test]
fn nomad_baseline_drives_into_the_single_obstacle() {
    // The oracle's candidates ignore obstacles and the obstacle sits on the line.
    let t = trial(Scenario::Single, Mode::Raw, 1);
    assert!(t.collided && !t.success, "{t:?}");
}

#[test]
fn same_seed_same_result() {
    let a = trial(Scenario::Multi, Mode::Full, 4);
    let b = trial(Scenario::Multi, Mode::Full, 4);
    assert_eq!(a, b);
    let c = trial(Scenario::Multi, Mode::Full, 5);
    assert_ne!(a.path, c.path);
}

#[test]
fn eval_cli_json_table_plots_and_errors() {
    let dir = std::env::temp_dir().join(format!("semgeonav-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let world = dir.join("w.toml");
    std::fs::write(
        &world,
        "name = \"short\"\n[start]\nx = 0.0\ny = 0.0\n[goal]\nx = 4.0\ny = 0.0\n\
         [bounds]\nmin = [-1.0, -2.0]\nmax = [5.5, 2.0]\n\
         [[obstacle]]\nkind = \"cylinder\"\ncenter = [2.0, 0.1]\nradius = 0.25\nheight = 0.8\n",
    )
    .unwrap();
    let plots = dir.join("plots");
    let (code, out, err) = hil(&[
        "eval",
        "--world",
        world.to_str().unwrap(),
        "--method",
        "full",
        "--trials",
        "2",
        "--seed",
        "3",
        "--json",
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["method"], "full");
    assert_eq!(v["trials"].as_array().unwrap().len(), 2);
    assert_eq!(v["success_rate"], 1.0, "{v}");
    for key in [
        "seed",
        "success",
        "time_s",
        "collided",
        "min_clearance_m",
        "path_length_m",
    ] {
        assert!(v["trials"][0].get(key).is_some(), "missing {key}");
    }
    for key in ["mean_time_s", "collisions", "timeouts", "scenario"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let pngs: Vec<_> = std::fs::read_dir(&plots).unwrap().collect();
    assert_eq!(pngs.len(), 3, "two trial maps and an overview");
    // The paper's table layout for two methods.
    let (code, out, err) = hil(&[
        "eval",
        "--world",
        world.to_str().unwrap(),
        "--method",
        "all",
        "--trials",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("SR (success rate)") && out.contains("TTC-Only"),
        "{out}"
    );
    // Errors.
    std::fs::write(dir.join("bad.toml"), "name = \"x\"\n").unwrap();
    let (code, _, err) = hil(&["eval", "--world", dir.join("bad.toml").to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("bad.toml") && err.contains("start"), "{err}");
    let (code, _, err) = hil(&["eval", "--scenario", "free", "--candidates", "model"]);
    assert_ne!(code, 0);
    assert!(err.contains("--model DIR"), "{err}");
    let (code, _, err) = hil(&[
        "eval",
        "--scenario",
        "free",
        "--candidates",
        "model",
        "--model",
        "/nonexistent",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("does not exist"), "{err}");
    let (code, _, err) = hil(&["eval", "--scenario", "free", "--method", "fast"]);
    assert_ne!(code, 0);
    assert!(err.contains("fast"), "{err}");
}

/// `--goal route` in the library: the learned model follows a route recorded in the trial's
/// world (with its obstacles), declares the goal of `multi` seed 1005 reached and stops
/// within the tolerance. (Seed 1005 is one of the 6 in 1000-1009 where the shipped model
/// did before the rising-reading arrival rule; with it, seed 1000 succeeds too, coming to
/// rest 0.16 m from the goal where it used to overshoot to 0.55 m.)
#[test]
fn the_learned_model_follows_a_route_to_the_goal() {
    use semgeonav_core::semantic::topomap::TopoConfig;
    use semgeonav_hil::eval::route_rec::RouteOptions;
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let kind = CandidateKind::Route(
        model,
        RouteOptions {
            with_obstacles: true,
            ..RouteOptions::default()
        },
        TopoConfig::default(),
    );
    let run = || {
        run_trial(
            &Scenario::Multi,
            Mode::Full,
            &kind,
            &Config::default(),
            1005,
            &EvalConfig::default(),
        )
        .unwrap()
    };
    let r = run();
    assert!(
        r.success && !r.collided && r.declared_s.is_some(),
        "{:?}",
        (r.success, r.collided, r.timed_out, r.path_length_m)
    );
    assert!(
        r.final_goal_distance_m <= 0.5,
        "{}",
        r.final_goal_distance_m
    );
    assert_eq!(r.nodes, Some(r.closest_trace.iter().max().unwrap() + 1));
    // One head reading per cycle, beside the true distance, which starts at the start's.
    assert_eq!(r.distance_trace.len(), r.closest_trace.len());
    let world = Scenario::Multi.world(1005).unwrap();
    let start_m = (world.start.position() - world.goal.position()).norm();
    assert!((r.distance_trace[0].0 - start_m).abs() < 1e-9);
    assert!(
        r.distance_trace
            .iter()
            .all(|(m, u)| m.is_finite() && u.is_finite())
    );
    // Rerun: recording and navigation are seeded.
    let again = run();
    assert_eq!(r.path_length_m, again.path_length_m);
}
