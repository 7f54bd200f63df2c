//! Routes recorded in simulation: the expert of [`crate::eval::datagen`] drives from the world's
//! start to its goal (by default with the obstacles removed, as a route is recorded once on a
//! clear run), and a node is kept every `spacing_m` metres of odometry, plus the last pose,
//! where the robot stopped at the goal. Node images are rendered as the evaluation's camera
//! renders them, so a route recorded here is navigated under the same light.

use anyhow::{Result, bail};
use semgeonav_bridge::route::RouteMeta;
use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;

use crate::eval::EvalConfig;
use crate::eval::datagen::{DatagenConfig, Discard, goal_drive};
use crate::sim::render::Renderer;
use crate::sim::world::World;

/// How a route is recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteOptions {
    /// Odometry distance between two nodes, metres.
    pub spacing_m: f64,
    /// Keep the world's obstacles (default: removed).
    pub with_obstacles: bool,
    /// Route return: the route is recorded over the last `length_m` before the world's
    /// goal, and the robot starts beside the route's first node instead of on it.
    pub return_start: Option<ReturnStart>,
}

impl Default for RouteOptions {
    fn default() -> Self {
        Self {
            spacing_m: 0.5,
            with_obstacles: false,
            return_start: None,
        }
    }
}

/// Where a route-return trial starts, from the route's first node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReturnStart {
    /// Route length: the route begins this far before the goal, straight towards it, metres.
    pub length_m: f64,
    /// The robot starts this far to the left of the first node (negative: right), metres.
    pub offset_m: f64,
    /// ... turned this much from the route's heading (positive: left), radians.
    pub heading_rad: f64,
}

impl ReturnStart {
    /// `world` with its start where the route begins: `length_m` before the goal on the
    /// line from the world's start, facing the goal.
    pub fn route_world(&self, world: &World) -> World {
        let mut w = world.clone();
        let (s, g) = (world.start.position(), world.goal.position());
        let dir = (g - s) / (g - s).norm().max(1e-9);
        let p = g - dir * self.length_m.min((g - s).norm());
        w.start = Pose2::new(p.x, p.y, dir.y.atan2(dir.x));
        w
    }

    /// Where the robot starts in `route_world`: beside its start.
    pub fn robot_start(&self, route_world: &World) -> Pose2 {
        let s = route_world.start;
        let left = semgeonav_core::Vec2::new(-s.yaw.sin(), s.yaw.cos());
        let p = s.position() + left * self.offset_m;
        Pose2::new(
            p.x,
            p.y,
            semgeonav_core::geometry::wrap_angle(s.yaw + self.heading_rad),
        )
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
    let cfg = DatagenConfig::default().steady();
    let run = match goal_drive(&world, seed, &cfg, false)? {
        Ok(run) => run,
        Err(Discard::Collision) => bail!("the expert collided while recording the route"),
        Err(Discard::Timeout) => bail!(
            "the expert did not reach the goal in {} s",
            cfg.time_limit_s
        ),
    };
    let path = run.poses;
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
        let world = crate::sim::scenario::Scenario::Multi.world(1000).unwrap();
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

    #[test]
    fn a_return_start_is_beside_the_first_node_of_the_last_metres_before_the_goal() {
        let world = crate::sim::scenario::Scenario::Free.world(0).unwrap();
        // The free room: start (0, 0), goal (11, 0). A 5 m route begins at (6, 0) facing +x.
        let r = ReturnStart {
            length_m: 5.0,
            offset_m: -1.0,
            heading_rad: 20f64.to_radians(),
        };
        let rw = r.route_world(&world);
        assert_eq!(rw.start, Pose2::new(6.0, 0.0, 0.0));
        assert_eq!(rw.goal, world.goal);
        assert_eq!(rw.obstacles, world.obstacles);
        // 1 m to the right of (6, 0) facing +x is (6, -1), turned 20 degrees left.
        let s = r.robot_start(&rw);
        assert!((s.x - 6.0).abs() < 1e-12 && (s.y + 1.0).abs() < 1e-12);
        assert!((s.yaw - 20f64.to_radians()).abs() < 1e-12);
        // A route longer than start-to-goal begins at the start.
        let long = ReturnStart {
            length_m: 30.0,
            ..r
        };
        assert_eq!(
            long.route_world(&world).start.position(),
            world.start.position()
        );
        // The route is recorded from there: 5 m at 0.5 m a node, ending at the goal.
        let (nodes, meta) =
            record_route(&rw, 7, &RouteOptions::default(), &EvalConfig::default()).unwrap();
        assert!((10..=12).contains(&nodes.len()), "{} nodes", nodes.len());
        assert!((meta.poses[0][0] - 6.0).abs() < 1e-9);
    }
}
