//! Property tests: bounded commands for arbitrary input, and refinement never increases C.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics, ObstacleSet};
use semgeonav_core::planner::cost::{CostConfig, Objective};
use semgeonav_core::planner::footprint::{Footprint, FootprintConfig};
use semgeonav_core::planner::optimizer::{OptimizerConfig, minimize};
use semgeonav_core::planner::{Planner, Trajectory};
use semgeonav_core::{Config, Mode, Vec2};

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -3.0..3.0f64,
        1 => Just(0.0),
        1 => -1000.0..1000.0f64,
    ]
}

fn candidates() -> impl Strategy<Value = Vec<Trajectory>> {
    (1usize..6, 1usize..10).prop_flat_map(|(n, m)| {
        prop::collection::vec(
            prop::collection::vec((coord(), coord()).prop_map(|(x, y)| Vec2::new(x, y)), m),
            n,
        )
    })
}

fn small_frame() -> impl Strategy<Value = (Vec<u16>, f64)> {
    (
        prop::collection::vec(
            prop_oneof![3 => Just(0u16), 3 => 150u16..3000, 1 => any::<u16>()],
            48 * 36,
        ),
        0.0..1.0f64,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn commands_are_finite_and_bounded(
        cands in candidates(),
        (depth, stamp) in small_frame(),
        (depth2, dt) in small_frame(),
        mode_index in 0usize..5,
    ) {
        let intr = Intrinsics { width: 48, height: 36, fx: 29.0, fy: 29.0, cx: 24.0, cy: 18.0 };
        let mount = CameraMount::default();
        let mode = Mode::ALL[mode_index];
        let mut planner = Planner::new(Config::default().with_mode(mode)).unwrap();
        for (d, t) in [(depth, stamp), (depth2, stamp + 0.01 + dt / 10.0)] {
            let frame = DepthFrame::new(d, intr, mount, t).unwrap();
            let out = planner.plan(&frame, &cands, None).unwrap();
            prop_assert!(out.command.v.is_finite() && out.command.w.is_finite());
            prop_assert!((0.0..=0.4).contains(&out.command.v), "{:?}", out.command);
            prop_assert!(out.command.w.abs() <= 0.8, "{:?}", out.command);
            prop_assert!(out.selected < cands.len());
        }
    }

    #[test]
    fn refinement_never_increases_cost(
        cand in prop::collection::vec((-1.0..3.0f64, -1.5..1.5f64), 1..10),
        points in prop::collection::vec((-1.0..4.0f64, -2.0..2.0f64), 0..60),
        goal in (-1.0..1.0f64, -1.0..1.0f64),
    ) {
        let q0: Vec<Vec2> = cand.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let obstacles = ObstacleSet::new(points.iter().map(|&(x, y)| [x, y]).collect()).unwrap();
        let cfg = CostConfig::default();
        let fp = Footprint::new(&FootprintConfig::default());
        let g = Vec2::new(goal.0, goal.1);
        let g = if g.norm() > 1e-6 { g / g.norm() } else { Vec2::new(1.0, 0.0) };
        let objective = Objective {
            config: &cfg,
            footprint: &fp,
            obstacles: &obstacles,
            original: &q0,
            goal: g,
            progress_enabled: true,
        };
        let r = minimize(&q0, &OptimizerConfig::default(), |q, grad| objective.evaluate(q, Some(grad)));
        let before = objective.breakdown(&q0).total;
        let after = objective.breakdown(&r.trajectory).total;
        prop_assert!(r.cost <= r.initial_cost);
        prop_assert!(after <= before, "before {before}, after {after}");
        prop_assert!((after - r.cost).abs() <= 1e-9 * (1.0 + after.abs()));
    }

    #[test]
    fn any_valid_geometry_configuration_is_safe(
        cands in candidates(),
        (depth, stamp) in small_frame(),
        stride in 1u32..9,
        band in 1u32..9,
        center in 0.001..1.0f64,
        side in 0.001..0.5f64,
        rows in (0.0..0.5f64, 0.5..1.0f64),
        per_band in 1u32..4,
        support in 1u32..6,
    ) {
        let mut cfg = Config::default();
        cfg.backprojection.stride = stride;
        cfg.backprojection.column_band_px = band;
        cfg.backprojection.points_per_band = per_band;
        cfg.backprojection.min_support = support;
        cfg.ttc.center_width = center;
        cfg.ttc.side_width = side;
        cfg.ttc.row_band = [rows.0, rows.1];
        let intr = Intrinsics { width: 48, height: 36, fx: 29.0, fy: 29.0, cx: 24.0, cy: 18.0 };
        let frame = DepthFrame::new(depth, intr, CameraMount::default(), stamp).unwrap();
        let mut planner = Planner::new(cfg).unwrap();
        let out = planner.plan(&frame, &cands, None).unwrap();
        prop_assert!((0.0..=0.4).contains(&out.command.v));
        prop_assert!(out.command.w.abs() <= 0.8);
    }
}
