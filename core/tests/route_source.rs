//! The route source on the tiny fixture models (random weights, both layouts): each cycle
//! scores the window's nodes with the distance head, localizes to the best one and samples
//! candidates conditioned on the subgoal. Checked against the same model's context and
//! distance computed here node by node.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;
use semgeonav_core::semantic::nomad::NomadModel;
use semgeonav_core::semantic::preprocess::ContextQueue;
use semgeonav_core::semantic::source::{
    CandidateSource, Observation, RouteSource, SourceError, model_input,
};
use semgeonav_core::semantic::topomap::{TopoConfig, TopoError};

fn load(layout: &str) -> NomadModel {
    common::load_fixture(layout)
}

/// A 4:3 image with a pattern of its own per `k`.
fn image(k: u32) -> RgbImage {
    let (w, h) = (32u32, 24u32);
    RgbImage {
        width: w,
        height: h,
        data: (0..w * h * 3)
            .map(|i| ((i * (k + 3) + k * 41) % 251) as u8)
            .collect(),
    }
}

#[test]
fn the_route_source_localizes_in_its_window_and_conditions_on_the_subgoal() {
    for layout in ["nomad3", "split"] {
        let nodes: Vec<RgbImage> = (0..12).map(image).collect();
        let cfg = TopoConfig {
            radius: 2,
            close_threshold: 3.0,
            ..TopoConfig::default()
        };
        let mut source = RouteSource::new(load(layout), &nodes, None, cfg).unwrap();
        assert!(!source.needs_goal_image() && source.needs_rgb());
        let mut check = load(layout);
        let mc = check.config().clone();
        let mut queue = ContextQueue::new(mc.context_size, mc.context_spacing);
        let node_inputs: Vec<Vec<f32>> = nodes
            .iter()
            .map(|n| model_input(&check, n).unwrap())
            .collect();
        let mut closest = 0usize;
        for cycle in 0..6u32 {
            let rgb = image(100 + cycle);
            let obs = Observation {
                time_s: f64::from(cycle) * 0.25,
                pose: Pose2::default(),
                rgb: Some(&rgb),
                goal_image: None,
            };
            let candidates = source.propose(&obs).unwrap();
            assert_eq!(candidates.len(), 8, "{layout}");
            // The same window, scored here node by node.
            let frame = model_input(&check, &rgb).unwrap();
            while !queue.is_full() {
                queue.push(frame.clone());
            }
            queue.push(frame);
            let stacked = queue.stacked().unwrap();
            let start = closest.saturating_sub(2);
            let end = (closest + 3).min(11);
            let d: Vec<f64> = (start..=end)
                .map(|i| {
                    let ctx = check.context(&stacked, &node_inputs[i]).unwrap();
                    f64::from(check.distance(&ctx).unwrap())
                })
                .collect();
            let best = (0..d.len()).fold(0, |b, i| if d[i] < d[b] { i } else { b });
            let step = source.step().unwrap();
            closest = start + best;
            assert_eq!(step.closest, closest, "{layout} cycle {cycle}: {d:?}");
            assert!((step.distance - d[best]).abs() < 1e-6, "{layout}");
            let expected_subgoal = start + (best + usize::from(d[best] < 3.0)).min(d.len() - 1);
            assert_eq!(step.subgoal, expected_subgoal, "{layout}");
            assert_eq!(source.goal_distance(), Some(step.distance));
            // In reach is not yet arrived: the approach by odometry decides (and a robot
            // that stands still at its goal in reach arrives STALL_S later).
            assert!(!source.goal_reached() || step.in_reach, "{layout}");
        }
        // A new episode starts at node 0 again.
        source.reset(7);
        assert!(source.step().is_none());
    }
}

#[test]
fn a_destination_off_the_route_is_refused() {
    let nodes: Vec<RgbImage> = (0..3).map(image).collect();
    let e = RouteSource::new(load("split"), &nodes, Some(3), TopoConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            SourceError::Route(TopoError::Destination {
                destination: 3,
                nodes: 3
            })
        ),
        "{e}"
    );
    let e = RouteSource::new(load("split"), &[], None, TopoConfig::default()).unwrap_err();
    assert!(matches!(e, SourceError::Route(_)), "{e}");
}

#[test]
fn batched_window_contexts_match_one_goal_at_a_time() {
    let mut batched = load("split");
    batched.set_goal_batch(6).unwrap();
    let mut single = load("split");
    let mc = single.config().clone();
    let frames: Vec<Vec<f32>> = (0..=mc.context_size as u32)
        .map(|k| model_input(&single, &image(200 + k)).unwrap())
        .collect();
    let stacked: Vec<f32> = frames.concat();
    let nodes: Vec<Vec<f32>> = (0..7)
        .map(|k| model_input(&single, &image(k)).unwrap())
        .collect();
    for n in [1usize, 2, 5, 6, 7] {
        let goals: Vec<&[f32]> = nodes[..n].iter().map(Vec::as_slice).collect();
        let (cb, db) = batched.window_contexts(&stacked, &goals).unwrap();
        let (cs, ds) = single.window_contexts(&stacked, &goals).unwrap();
        assert_eq!((cb.len(), db.len()), (n, n));
        for (a, b) in cb.iter().zip(&cs) {
            let worst = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "{n} goals: context differs by {worst}");
        }
        for (a, b) in db.iter().zip(&ds) {
            assert!((a - b).abs() < 1e-4, "{n} goals: {db:?} vs {ds:?}");
        }
        // And node by node through the one-goal API.
        for (i, g) in goals.iter().enumerate() {
            let ctx = single.context(&stacked, g).unwrap();
            assert!((f64::from(single.distance(&ctx).unwrap()) - db[i]).abs() < 1e-4);
        }
    }
    assert!(batched.set_goal_batch(0).is_err());
    // A wrong-sized goal is refused, not padded.
    let short = vec![0.0f32; 5];
    let goals: Vec<&[f32]> = vec![&nodes[0], &short];
    assert!(batched.window_contexts(&stacked, &goals).is_err());
}

#[test]
fn the_goal_source_switches_between_goal_images_and_routes_and_keeps_its_goal_on_a_bad_route() {
    use semgeonav_core::semantic::source::{GoalSource, RouteGoal};
    let rgb = image(100);
    let goal = image(50);
    let with_goal = Observation {
        time_s: 0.0,
        pose: Pose2::default(),
        rgb: Some(&rgb),
        goal_image: Some(&goal),
    };
    let without_goal = Observation {
        goal_image: None,
        ..with_goal
    };
    let nodes: Vec<RgbImage> = (0..6).map(image).collect();
    for layout in ["nomad3", "split"] {
        let mut source = GoalSource::new(load(layout), TopoConfig::default());
        // Goal images first: the goal image is needed, and the distance head is reported.
        assert!(source.needs_goal_image() && source.route_status().is_none());
        assert!(source.propose(&without_goal).is_err());
        assert_eq!(source.propose(&with_goal).unwrap().len(), 8);
        assert!(source.goal_distance().is_some());
        // A destination off the route is refused, and the goal image stays.
        let e = source
            .set_route(Some(RouteGoal {
                nodes: &nodes,
                destination: Some(6),
            }))
            .unwrap_err();
        assert!(
            matches!(e, SourceError::Route(TopoError::Destination { .. })),
            "{e}"
        );
        assert!(source.needs_goal_image(), "{layout}");
        assert_eq!(source.propose(&with_goal).unwrap().len(), 8);
        // A route: no goal image needed, the status names the route and the window.
        source
            .set_route(Some(RouteGoal {
                nodes: &nodes,
                destination: Some(4),
            }))
            .unwrap();
        assert!(!source.needs_goal_image() && source.follows_route());
        let status = source.route_status().unwrap();
        assert_eq!(
            (status.nodes, status.destination, status.step),
            (6, 4, None)
        );
        assert_eq!(source.propose(&without_goal).unwrap().len(), 8);
        let status = source.route_status().unwrap();
        let step = status.step.unwrap();
        assert_eq!(status.window_first, 0, "{layout}");
        // The window around node 0 with radius 4, never past the destination: nodes 0-4.
        assert_eq!(status.window_distances.len(), 5, "{layout}");
        assert_eq!(
            status.window_distances[step.closest - status.window_first],
            step.distance
        );
        // Another route replaces it; a bad one leaves it as it was.
        source
            .set_route(Some(RouteGoal {
                nodes: &nodes[..3],
                destination: None,
            }))
            .unwrap();
        let status = source.route_status().unwrap();
        assert_eq!(
            (status.nodes, status.destination, status.step),
            (3, 2, None)
        );
        assert!(
            source
                .set_route(Some(RouteGoal {
                    nodes: &[],
                    destination: None,
                }))
                .is_err()
        );
        assert_eq!(source.route_status().unwrap().nodes, 3);
        assert_eq!(source.propose(&without_goal).unwrap().len(), 8);
        // Back to goal images.
        source.set_route(None).unwrap();
        assert!(source.needs_goal_image() && source.route_status().is_none());
        source.reset(3);
        assert_eq!(source.propose(&with_goal).unwrap().len(), 8);
    }
}

#[test]
fn a_source_that_follows_no_routes_says_so() {
    struct Fixed;
    impl CandidateSource for Fixed {
        fn name(&self) -> &str {
            "fixed"
        }
        fn needs_rgb(&self) -> bool {
            false
        }
        fn reset(&mut self, _seed: u64) {}
        fn propose(
            &mut self,
            _obs: &Observation<'_>,
        ) -> Result<Vec<semgeonav_core::planner::Trajectory>, SourceError> {
            Ok(Vec::new())
        }
    }
    let nodes: Vec<RgbImage> = (0..2).map(image).collect();
    let mut fixed = Fixed;
    assert!(fixed.set_route(None).is_ok());
    let e = fixed
        .set_route(Some(semgeonav_core::semantic::source::RouteGoal {
            nodes: &nodes,
            destination: None,
        }))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "the fixed candidate source does not follow routes"
    );
}

#[test]
fn the_profile_times_every_node_of_the_context_graphs_on_the_injected_clock() {
    use std::cell::Cell;
    use std::time::Duration;
    for (layout, graphs) in [
        ("nomad3", vec!["encoder.onnx", "noise_pred.onnx"]),
        (
            "split",
            vec![
                "obs_encoder.onnx",
                "goal_encoder.onnx",
                "fusion.onnx",
                "noise_pred.onnx",
            ],
        ),
    ] {
        let model = load(layout);
        // A clock that advances 1 ms each time it is read: every node evaluation counts
        // exactly 1 ms.
        let now = Cell::new(Duration::ZERO);
        let clock = || {
            now.set(now.get() + Duration::from_millis(1));
            now.get()
        };
        let profile = model.profile(3, &clock).unwrap();
        let names: Vec<&str> = profile.iter().map(|(g, _)| g.as_str()).collect();
        assert_eq!(names, graphs, "{layout}");
        for (graph, ops) in &profile {
            assert!(!ops.is_empty(), "{layout} {graph}");
            for op in ops {
                assert_eq!(
                    op.total,
                    Duration::from_millis(3 * op.nodes as u64),
                    "{layout} {graph} {op:?}"
                );
            }
            // Slowest first.
            assert!(ops.windows(2).all(|w| w[0].total >= w[1].total));
        }
        // The encoders are convolutions, which tract runs as im2col and matrix products.
        assert!(
            profile[0].1.iter().any(|o| o.op.contains("Im2col")),
            "{layout}: {:?}",
            profile[0].1
        );
    }
}
