//! End-to-end planner behaviour on synthetic depth frames.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Face, render, straight};
use semgeonav_core::control::{ControlConfig, pd_control};
use semgeonav_core::planner::Planner;
use semgeonav_core::{Config, Error, Mode, Vec2};

fn planner(mode: Mode) -> Planner {
    Planner::new(Config::default().with_mode(mode)).unwrap()
}

/// Exact minimum distance from any obstacle point to any footprint sample of `q`.
fn clearance_to_points(out: &semgeonav_core::planner::PlanOutput) -> f64 {
    out.candidates[out.selected].cost.min_clearance_m
}

/// The argmin of eq. 14 over refined candidates keeps the d_s of eq. 12.
#[test]
fn selected_trajectory_keeps_d_s_when_a_candidate_crosses_an_obstacle() {
    // A 0.6 m wide box 1.0 m in front of the camera (1.3 m from the base centre).
    let frame = render(
        &[Face {
            depth_m: 1.0,
            y0: -0.3,
            y1: 0.3,
            top_m: 0.5,
        }],
        0.0,
    );
    let through = straight(8, 0.25);
    let around: Vec<Vec2> = (1..=8)
        .map(|i| Vec2::new(0.25 * i as f64, (0.3 * i as f64).min(0.9)))
        .collect();
    for mode in [Mode::Full, Mode::Gradient, Mode::Ttc] {
        let mut p = planner(mode);
        let out = p
            .plan(&frame, &[through.clone(), around.clone()], None)
            .unwrap();
        assert!(out.obstacle_points > 0);
        // The straight candidate collides; whatever is selected keeps d_s = 0.25 m.
        assert!(out.candidates[0].cost.collision > 0.0);
        let c = clearance_to_points(&out);
        assert!(c >= 0.25, "{mode}: selected {} clearance {c}", out.selected);
        assert!(out.command.v >= 0.0 && out.command.v <= 0.4);
        assert!(out.command.w.abs() <= 0.8);
    }
    // NoMaD's behaviour executes the first candidate straight into the box.
    let out = planner(Mode::Raw)
        .plan(&frame, &[through.clone(), around], None)
        .unwrap();
    assert_eq!(out.selected, 0);
    assert!(clearance_to_points(&out) < 0.25);
}

#[test]
fn refinement_pushes_a_colliding_candidate_away_from_the_obstacle() {
    // A box offset to the right, so the straight candidate grazes it.
    let frame = render(
        &[Face {
            depth_m: 1.2,
            y0: -0.6,
            y1: -0.1,
            top_m: 0.5,
        }],
        0.0,
    );
    let mut p = planner(Mode::Gradient);
    let out = p.plan(&frame, &[straight(8, 0.25)], None).unwrap();
    let r = &out.candidates[0];
    assert!(r.iterations > 0);
    assert!(r.cost.total < r.initial_cost);
    // Moved left (away from the box) where it passes it.
    assert!(r.refined[4].y > 0.02, "{:?}", r.refined);
    assert!(r.cost.min_clearance_m > 0.2, "{}", r.cost.min_clearance_m);
}

/// Emergency mode's d_safe trigger (see `planner::emergency`).
#[test]
fn emergency_suppresses_forward_motion() {
    // A wall 0.45 m ahead: centre decile below d_safe = 0.5 m.
    let wall = [Face {
        depth_m: 0.45,
        y0: -2.0,
        y1: 2.0,
        top_m: 1.0,
    }];
    let frame = render(&wall, 0.0);
    let cands = vec![straight(8, 0.25), straight(8, 0.2)];
    let out = planner(Mode::Full).plan(&frame, &cands, None).unwrap();
    assert!(out.risk.distance_triggered && out.emergency);
    assert_eq!(out.command.v, 0.0, "{:?}", out.command);
    // Gradient-Only has no TTC filter and NoMaD none at all: both keep walking.
    let out = planner(Mode::Raw).plan(&frame, &cands, None).unwrap();
    assert!(!out.emergency);
    assert!(out.command.v > 0.3);
}

/// Eq. 8-9 on rendered frames: 1.2 m -> 1.1 m in 0.1 s is 1 m/s and TTC 1.1 s.
#[test]
fn closing_in_triggers_ttc_emergency() {
    let at = |d: f64, t: f64| {
        render(
            &[Face {
                depth_m: d,
                y0: -1.0,
                y1: 1.0,
                top_m: 1.0,
            }],
            t,
        )
    };
    let mut p = planner(Mode::Full);
    let cands = vec![straight(8, 0.25)];
    let first = p.plan(&at(1.2, 0.0), &cands, None).unwrap();
    assert!(!first.emergency);
    // 1.2 m -> 1.1 m in 0.1 s: 1 m/s, TTC 1.1 s < 1.5 s.
    let second = p.plan(&at(1.1, 0.1), &cands, None).unwrap();
    let ttc = second.risk.ttc_s.unwrap();
    assert!((ttc - 1.1).abs() < 0.01, "{ttc}");
    assert!(second.emergency && second.risk.ttc_triggered);
    assert_eq!(second.command.v, 0.0);
}

#[test]
fn side_suppression_blocks_turning_toward_a_near_side() {
    // Something 0.5 m away in the left side region only.
    let frame = render(
        &[Face {
            depth_m: 0.5,
            y0: 0.25,
            y1: 1.0,
            top_m: 1.0,
        }],
        0.0,
    );
    let left: Vec<Vec2> = (1..=8)
        .map(|i| Vec2::new(0.25 * i as f64, 0.1 * i as f64))
        .collect();
    for mode in [Mode::Full, Mode::Ttc] {
        let out = planner(mode)
            .plan(&frame, std::slice::from_ref(&left), None)
            .unwrap();
        assert!(
            out.risk.suppress_left && !out.risk.emergency,
            "{:?}",
            out.risk
        );
        assert!(out.command.w <= 1e-9, "{mode}: {:?}", out.command);
    }
    let out = planner(Mode::Raw).plan(&frame, &[left], None).unwrap();
    assert!(out.command.w > 0.5);
}

#[test]
fn raw_mode_is_nomad_pd_on_the_first_candidate() {
    let frame = render(&[], 0.0);
    let c0: Vec<Vec2> = (1..=8)
        .map(|i| Vec2::new(0.02 * i as f64, 0.004 * i as f64))
        .collect();
    let c1 = straight(8, 0.3);
    let out = planner(Mode::Raw)
        .plan(&frame, &[c0.clone(), c1], None)
        .unwrap();
    assert_eq!(out.command, pd_control(c0[2], &ControlConfig::default()));
    assert_eq!(out.obstacle_points, 0);
}

#[test]
fn apf_mode_follows_the_potential_field() {
    let frame = render(
        &[Face {
            depth_m: 1.0,
            y0: -0.1,
            y1: 0.2,
            top_m: 0.5,
        }],
        0.0,
    );
    let out = planner(Mode::Apf)
        .plan(&frame, &[straight(8, 0.25)], None)
        .unwrap();
    assert_eq!(out.trajectory.len(), 8);
    // Pushed off the straight line to the right (the box sits a little to the left).
    assert!(out.trajectory[7].y < -0.01, "{:?}", out.trajectory);
}

/// Eq. 15 and the increment limits through the whole planner.
#[test]
fn temporal_smoothing_and_increment_limits_shape_the_command() {
    let frame = render(&[], 0.0);
    let mut p = planner(Mode::Full);
    let slow: Vec<Vec2> = (1..=8).map(|i| Vec2::new(0.005 * i as f64, 0.0)).collect();
    let first = p.plan(&frame, &[slow], None).unwrap();
    let fast = straight(8, 0.25);
    let second = p
        .plan(&render(&[], 1.0 / 30.0), std::slice::from_ref(&fast), None)
        .unwrap();
    // v rises by at most max_dv_up = 0.04 per step.
    assert!(second.command.v - first.command.v <= 0.04 + 1e-12);
    assert!(second.command.v > first.command.v);
    // The smoothed waypoint lies between the previous one and the new one.
    assert!(second.smoothed_waypoint.x < second.waypoint.x);
    assert!(second.smoothed_waypoint.x > first.smoothed_waypoint.x);
}

#[test]
fn bad_candidates_are_errors_not_panics() {
    let frame = render(&[], 0.0);
    let mut p = planner(Mode::Full);
    assert!(matches!(
        p.plan(&frame, &[], None),
        Err(Error::InvalidCandidates(_))
    ));
    assert!(p.plan(&frame, &[vec![]], None).is_err());
    assert!(
        p.plan(&frame, &[straight(8, 0.2), straight(7, 0.2)], None)
            .is_err()
    );
    assert!(
        p.plan(&frame, &[vec![Vec2::new(f64::NAN, 0.0)]], None)
            .is_err()
    );
    assert!(
        p.plan(
            &frame,
            &[straight(8, 0.2)],
            Some(Vec2::new(f64::INFINITY, 0.0))
        )
        .is_err()
    );
}

#[test]
fn emergency_turn_does_not_flip_toward_a_blocked_side() {
    // A wall 0.35 m ahead on the right half only: emergency, right side suppressed; the
    // candidates turn left. Refinement nudging waypoints behind the robot must not flip
    // the turn to the right.
    let left: Vec<Vec2> = (1..=8)
        .map(|i| Vec2::new(0.2 * i as f64, 0.08 * i as f64))
        .collect();
    let mut p = planner(Mode::Full);
    for step in 0..10 {
        let f = render(
            &[Face {
                depth_m: 0.35,
                y0: -2.0,
                y1: 0.05,
                top_m: 1.0,
            }],
            step as f64 / 30.0,
        );
        let out = p.plan(&f, std::slice::from_ref(&left), None).unwrap();
        assert!(out.emergency);
        assert_eq!(out.command.v, 0.0);
        assert!(out.command.w >= 0.0, "step {step}: {:?}", out.command);
    }
}

#[test]
fn an_obstacle_nearer_than_the_range_limit_still_stops_the_robot() {
    let wall = |d: f64, t: f64| {
        render(
            &[Face {
                depth_m: d,
                y0: -2.0,
                y1: 2.0,
                top_m: 1.0,
            }],
            t,
        )
    };
    let cands = vec![straight(8, 0.25)];
    // A fresh planner facing a wall 0.19 m away.
    let out = planner(Mode::Full)
        .plan(&wall(0.19, 0.0), &cands, None)
        .unwrap();
    assert!(out.emergency);
    assert_eq!(out.command.v, 0.0);
    // Near, then the camera goes blind (no depth at all): still stopped.
    let mut p = planner(Mode::Full);
    p.plan(&wall(0.4, 0.0), &cands, None).unwrap();
    for i in 1..10 {
        let blind = render(&[], i as f64 / 30.0);
        let blank = semgeonav_core::geometry::DepthFrame::new(
            vec![0; blind.depth_mm().len()],
            *blind.intrinsics(),
            *blind.mount(),
            blind.stamp_s(),
        )
        .unwrap();
        let out = p.plan(&blank, &cands, None).unwrap();
        assert!(out.risk.blind && out.emergency);
        assert_eq!(out.command.v, 0.0);
    }
}

#[test]
fn increments_are_limited_from_a_standing_start() {
    let out = planner(Mode::Full)
        .plan(&render(&[], 0.0), &[straight(8, 0.25)], None)
        .unwrap();
    assert!(out.command.v <= 0.04 + 1e-12, "{:?}", out.command);
}
