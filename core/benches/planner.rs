//! Per-stage benchmarks of the geometric module on a 640x480 depth frame with a floor and a
//! few obstacles, 8 candidates x 8 waypoints: back-projection, KD-tree build, TTC, refinement
//! + selection, and the whole frame.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

#[path = "../tests/common.rs"]
mod common;

use std::hint::black_box;

use common::{Face, fan, render_scene};
use criterion::{Criterion, criterion_group, criterion_main};
use semgeonav_core::geometry::{
    BackProjectionConfig, ObstacleSet, TtcConfig, TtcEstimator, back_project,
};
use semgeonav_core::planner::Planner;
use semgeonav_core::{Config, Mode};

fn scene(stamp_s: f64) -> semgeonav_core::geometry::DepthFrame {
    render_scene(
        &[
            Face {
                depth_m: 1.4,
                y0: -0.5,
                y1: 0.1,
                top_m: 0.6,
            },
            Face {
                depth_m: 2.2,
                y0: 0.4,
                y1: 0.9,
                top_m: 1.0,
            },
            Face {
                depth_m: 3.0,
                y0: -1.4,
                y1: -0.8,
                top_m: 0.4,
            },
            Face {
                depth_m: 4.5,
                y0: -3.0,
                y1: 3.0,
                top_m: 2.0,
            },
        ],
        true,
        stamp_s,
    )
}

fn benches(c: &mut Criterion) {
    let frame = scene(0.0);
    let bp = BackProjectionConfig::default();
    let points = back_project(&frame, &bp);
    let candidates = fan(8, 8);

    c.bench_function("back_projection_640x480", |b| {
        b.iter(|| back_project(black_box(&frame), &bp))
    });
    c.bench_function("kd_tree_build", |b| {
        b.iter(|| ObstacleSet::new(black_box(points.clone())).unwrap())
    });
    c.bench_function("ttc_regions", |b| {
        let mut est = TtcEstimator::new(TtcConfig::default());
        b.iter(|| est.update(black_box(&frame), &bp))
    });
    let obstacles = ObstacleSet::new(points.clone()).unwrap();
    let mut planner = Planner::new(Config::default()).unwrap();
    let (_, risk) = planner.perceive(&frame, None).unwrap();
    c.bench_function("refine_and_select_8x8", |b| {
        b.iter(|| {
            planner
                .plan_on(black_box(&obstacles), risk, 0.0, &candidates, None)
                .unwrap()
        })
    });
    for mode in [Mode::Full, Mode::Ttc, Mode::Raw] {
        let mut planner = Planner::new(Config::default().with_mode(mode)).unwrap();
        let mut t = 0.0;
        let frames = [scene(0.0), scene(1.0 / 30.0)];
        c.bench_function(&format!("whole_frame_{mode}"), |b| {
            b.iter(|| {
                t += 1.0 / 30.0;
                let f = &frames[(t * 30.0) as usize % 2];
                planner.plan(black_box(f), &candidates, None).unwrap()
            })
        });
    }
}

criterion_group!(planner_benches, benches);
criterion_main!(planner_benches);
