//! Routes recorded in simulation: the expert of [`crate::datagen`] drives from the world's
//! start to its goal (by default with the obstacles removed, as a route is recorded once on a
//! clear run), and a node is kept every `spacing_m` metres of odometry, plus the last pose,
//! where the robot stopped at the goal. Node images are rendered as the evaluation's camera
//! renders them, so a route recorded here is navigated under the same light.

use anyhow::{Result, bail};
use semgeonav_bridge::route::RouteMeta;
use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;

use crate::datagen::{DatagenConfig, Discard, expert_run};
use crate::eval::EvalConfig;
use crate::render::Renderer;
use crate::world::World;

/// How a route is recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteOptions {
    /// Odometry distance between two nodes, metres.
    pub spacing_m: f64,
    /// Keep the world's obstacles (default: removed).
    pub with_obstacles: bool,
}

impl Default for RouteOptions {
    fn default() -> Self {
        Self {
            spacing_m: 0.5,
            with_obstacles: false,
        }
    }
}

/// The poses, out of `path` (in order), one every `spacing_m` of travel from the first, and
/// the last.
pub fn select_nodes(path: &[Pose2], spacing_m: f64) -> Vec<Pose2> {
    let mut nodes: Vec<Pose2> = Vec::new();
    let mut travelled = 0.0;
    let mut last = None::<Pose2>;
    for p in path {
        if let Some(prev) = last {
            travelled += (p.position() - prev.position()).norm();
        }
        last = Some(*p);
        if nodes.is_empty() || travelled >= spacing_m {
            nodes.push(*p);
            travelled = 0.0;
        }
    }
    if let (Some(end), Some(kept)) = (last, nodes.last())
        && (end.position() - kept.position()).norm() > 1e-6
    {
        nodes.push(end);
    }
    nodes
}

/// Records the route from `world`'s start to its goal: node images and what is known of them.
pub fn record_route(
    world: &World,
    seed: u64,
    options: &RouteOptions,
    eval: &EvalConfig,
) -> Result<(Vec<RgbImage>, RouteMeta)> {
    if !(options.spacing_m.is_finite() && options.spacing_m > 0.0) {
        bail!("--spacing-m must be positive, got {}", options.spacing_m);
    }
    let mut world = world.clone();
    if !options.with_obstacles {
        world.obstacles.clear();
    }
    // A steady drive: no heading noise, no perturbations.
    let cfg = DatagenConfig {
        heading_noise_radps: 0.0,
        perturbation_per_s: 0.0,
        dwell_frames: 0,
        clear_views: false,
        ..DatagenConfig::default()
    };
    let run = match expert_run(&world, seed, &cfg)? {
        Ok(run) => run,
        Err(Discard::Collision) => bail!("the expert collided while recording the route"),
        Err(Discard::Timeout) => bail!(
            "the expert did not reach the goal in {} s",
            cfg.time_limit_s
        ),
    };
    let path: Vec<Pose2> = run.frames.iter().map(|(_, p)| *p).collect();
    let poses = select_nodes(&path, options.spacing_m);
    let mut renderer = Renderer::new(eval.render.clone(), seed ^ 0x7a0e_0000)?;
    let nodes = poses.iter().map(|p| renderer.rgb(&world, p)).collect();
    let meta = RouteMeta {
        spacing_m: Some(options.spacing_m),
        camera: Some("semgeonav-hil simulated RGB camera".into()),
        poses: poses.iter().map(|p| [p.x, p.y, p.yaw]).collect(),
        ..RouteMeta::default()
    };
    Ok((nodes, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_are_spaced_by_distance_and_end_at_the_last_pose() {
        // 0.1 m steps along x for 2.05 m.
        let path: Vec<Pose2> = (0..=20)
            .map(|i| Pose2::new(f64::from(i) * 0.1, 0.0, 0.0))
            .chain(std::iter::once(Pose2::new(2.05, 0.0, 0.0)))
            .collect();
        let nodes = select_nodes(&path, 0.5);
        let xs: Vec<f64> = nodes
            .iter()
            .map(|p| (p.x * 100.0).round() / 100.0)
            .collect();
        assert_eq!(xs, [0.0, 0.5, 1.0, 1.5, 2.0, 2.05]);
        // Standing still adds nothing.
        let still = vec![Pose2::new(1.0, 1.0, 0.0); 5];
        assert_eq!(select_nodes(&still, 0.5).len(), 1);
        assert!(select_nodes(&[], 0.5).is_empty());
    }

    #[test]
    fn a_route_through_the_multi_world_without_obstacles_reaches_its_goal() {
        let world = crate::scenario::Scenario::Multi.world(1000).unwrap();
        let (nodes, meta) = record_route(
            &world,
            1000,
            &RouteOptions::default(),
            &EvalConfig::default(),
        )
        .unwrap();
        assert_eq!(nodes.len(), meta.poses.len());
        // About 11 m at 0.5 m a node.
        assert!((18..=30).contains(&nodes.len()), "{} nodes", nodes.len());
        let last = meta.poses.last().unwrap();
        let to_goal = ((last[0] - world.goal.x).powi(2) + (last[1] - world.goal.y).powi(2)).sqrt();
        assert!(
            to_goal < 0.3,
            "the last node is {to_goal:.2} m from the goal"
        );
        let first = nodes.first().unwrap();
        assert!(
            nodes
                .iter()
                .all(|n| (n.width, n.height) == (first.width, first.height))
        );
    }
}
