//! Expert trajectories for training the semantic module in simulation.
//!
//! Each trajectory is one randomized world ([`training_world`]) driven by an expert: a global
//! planner over the known map (a cost-to-goal field on a 0.1 m grid that prefers clearance)
//! followed with a lookahead controller through the simulator's Go2 model, with heading
//! noise and occasional perturbations it recovers from, so the data holds corrections and
//! curves, not only straight lines. Frames (the simulated RGB camera) and odometry poses are
//! recorded at 4 Hz with [`semgeonav_bridge::dataset::writer::TrajectoryWriter`].
//!
//! What varies between worlds: room size, wall height, wall colours, obstacle count, shapes,
//! sizes, textures and layout, lighting (exposure and light direction), start, start heading
//! and goal. Half the worlds follow the evaluation's layout (start near one end, goal near the
//! other, obstacles on the line); the rest put start and goal anywhere. Training worlds come
//! from their own generator and seed stream, so the evaluation's worlds
//! ([`crate::scenario::Scenario::world`]) are never in the training set.
//!
//! # Configuration (`DatagenConfig`)
//! | key | default | why |
//! |---|---|---|
//! | `rate_hz` | 4 | NoMaD's frame rate |
//! | `control_hz` | 40 | expert control rate, a whole multiple of `rate_hz` |
//! | `max_speed_mps` | 0.4 | the paper's bound |
//! | `max_turn_radps` | 0.8 | the paper's bound |
//! | `lookahead_m` | 0.8 | smooth pursuit of the planned path |
//! | `heading_noise_radps` | 0.12 | Ornstein-Uhlenbeck noise on the turn rate |
//! | `perturbation_per_s` | 0.06 | rate of off-course perturbations |
//! | `perturb_min_goal_m` | 1.5 | no perturbation starts closer to the goal (0.4 puts them in the last 1.5 m too) |
//! | `goal_radius_m` | 0.25 | the expert stops here |
//! | `dwell_frames` | 3 | frames recorded standing at the goal |
//! | `time_limit_s` | 90 | an expert run that takes longer is discarded |
//! | `jpeg_quality` | 92 | frames stay close to the raw render the policy sees live |
//! | `clear_views` | true | goal images of routes recorded before the obstacles were placed |
//! | `expert` | `goal` | `goal` steers to the goal point; `route` follows a route (below) |
//! | `route_expert.weight` | 1.5 | cost per metre driven per metre off the route: the pull back onto the line |
//! | `route_expert.cap_m` | 2 | the charge stops growing this far off the route |
//! | `route_expert.offset_start_prob` | 0.5 | share of route drives that begin beside the route |
//! | `route_expert.offset_min_m`, `offset_max_m` | 0.25, 1.5 | lateral offset of those starts, either side |
//! | `route_expert.heading_max_rad` | 20 degrees | their heading off the route's, either way |
//! | `route_expert.offset_goal_min_m` | 1.5 | they start at least this far (along the route) before the goal |
//!
//! # The route expert (`expert = "route"`)
//! Routes are recorded once on a clear run and followed later with obstacles in the way; the
//! goal expert never shows that. The route expert first drives the world's reference route:
//! the steady goal expert (no noise, no perturbations) from start to goal with the obstacles
//! removed ([`reference_route`]). It then drives the world with its obstacles on a plan that
//! charges every step for its distance from that route ([`route_field`]), so it tracks the
//! route's line and heading, detours around the obstacles placed on it and merges back onto
//! the line after each. Half of these drives begin beside the route ([`offset_pose`]: a
//! lateral offset and a heading off the route's, anywhere up to 1.5 m before the goal) and
//! merge onto it. Every frame also gets the route's view of the place the robot has
//! progressed to (its projection on the route, with the route's heading there), rendered
//! without the obstacles, in `route/`: what a route's node shows of that place. Training
//! takes a route drive's goals from these views, so a goal 1 m beside the robot's line of
//! sight, labelled with the expert's merging actions and the time it takes to get there,
//! is common in the data instead of absent.

use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::control::Command;
use semgeonav_core::geometry::{Pose2, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::render::{RenderConfig, Renderer};
use crate::robot::{Robot, RobotConfig};
use crate::scenario::{FEASIBILITY_INFLATION_M, feasible, random_obstacle};
use crate::world::{Obstacle, Shape, World};
use semgeonav_bridge::dataset::writer::{DatasetError, TrajectoryWriter, write_data_config};

/// Dataset name in `data_config.yaml`.
pub const DATASET_NAME: &str = "semgeonav_sim";

/// Expert and recording settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatagenConfig {
    /// Recording rate, Hz.
    pub rate_hz: f64,
    /// Control rate, Hz.
    pub control_hz: f64,
    /// Cruise speed, m/s.
    pub max_speed_mps: f64,
    /// Turn-rate bound, rad/s.
    pub max_turn_radps: f64,
    /// Lookahead along the planned path, metres.
    pub lookahead_m: f64,
    /// Stationary standard deviation of the turn-rate noise, rad/s.
    pub heading_noise_radps: f64,
    /// Perturbations per second of driving.
    pub perturbation_per_s: f64,
    /// No perturbation starts closer to the goal than this, metres.
    pub perturb_min_goal_m: f64,
    /// Stop radius around the goal, metres.
    pub goal_radius_m: f64,
    /// Frames recorded standing at the goal.
    pub dwell_frames: usize,
    /// Longest expert run, seconds.
    pub time_limit_s: f64,
    /// JPEG quality, 1-100.
    pub jpeg_quality: u8,
    /// Also render every frame from the same pose in the world without its obstacles
    /// (`clear/` in each trajectory): goal images for training routes recorded before the
    /// obstacles were there.
    pub clear_views: bool,
    /// The expert: `goal` steers to the goal point; `route` follows a route recorded on a
    /// clear run ([`RouteExpertConfig`]).
    pub expert: Expert,
    /// The route expert's settings.
    pub route_expert: RouteExpertConfig,
    /// Renderer (lighting is randomized per world on top of this).
    pub render: RenderConfig,
    /// Robot model.
    pub robot: RobotConfig,
}

/// Which expert drives (`DatagenConfig::expert`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Expert {
    /// Descends the cost-to-goal field to the goal point from wherever it is.
    #[default]
    Goal,
    /// Follows the world's reference route: the steady drive from start to goal with the
    /// obstacles removed ([`reference_route`]), as a route is recorded before obstacles are
    /// placed on it. Its plan charges every step for its distance from the route, so the
    /// expert tracks the route's line and heading, detours around the obstacles on it and
    /// returns onto the line after them. Each frame also gets the route's view at the
    /// robot's progress along it (`route/`): the goals of route following.
    Route,
}

/// Settings of the route expert (`[route_expert]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteExpertConfig {
    /// Extra cost per metre driven, per metre off the route (up to `cap_m`): how hard the
    /// expert pulls back onto the line.
    pub weight: f64,
    /// Distance off the route beyond which the charge grows no more, metres.
    pub cap_m: f64,
    /// Share of drives that begin beside the route instead of at its start.
    pub offset_start_prob: f64,
    /// Smallest lateral offset of such a start, metres (either side).
    pub offset_min_m: f64,
    /// Largest lateral offset, metres.
    pub offset_max_m: f64,
    /// Largest heading offset from the route's heading, radians (either way).
    pub heading_max_rad: f64,
    /// An offset start is at least this far (along the route) before the goal, metres.
    pub offset_goal_min_m: f64,
}

impl Default for RouteExpertConfig {
    fn default() -> Self {
        Self {
            weight: 1.5,
            cap_m: 2.0,
            offset_start_prob: 0.5,
            offset_min_m: 0.25,
            offset_max_m: 1.5,
            heading_max_rad: 20f64.to_radians(),
            offset_goal_min_m: 1.5,
        }
    }
}

impl Default for DatagenConfig {
    fn default() -> Self {
        Self {
            rate_hz: 4.0,
            control_hz: 40.0,
            max_speed_mps: 0.4,
            max_turn_radps: 0.8,
            lookahead_m: 0.8,
            heading_noise_radps: 0.12,
            perturbation_per_s: 0.06,
            perturb_min_goal_m: 1.5,
            goal_radius_m: 0.25,
            dwell_frames: 3,
            time_limit_s: 90.0,
            jpeg_quality: 92,
            clear_views: true,
            expert: Expert::Goal,
            route_expert: RouteExpertConfig::default(),
            render: RenderConfig::default(),
            robot: RobotConfig::default(),
        }
    }
}

impl DatagenConfig {
    /// The steady goal expert a route is recorded with: no heading noise, no
    /// perturbations, no dwell at the goal, no clear views.
    pub fn steady(&self) -> Self {
        Self {
            heading_noise_radps: 0.0,
            perturbation_per_s: 0.0,
            dwell_frames: 0,
            clear_views: false,
            expert: Expert::Goal,
            ..self.clone()
        }
    }

    /// Metres between consecutive frames at cruise speed (`metric_waypoint_spacing`).
    pub fn metric_waypoint_spacing(&self) -> f64 {
        self.max_speed_mps / self.rate_hz
    }
}

fn obstacle_center(o: &Obstacle) -> Vec2 {
    match o.shape {
        Shape::Box { center, .. } | Shape::Cylinder { center, .. } => center,
    }
}

/// The randomized training world of `seed` (see the module docs).
pub fn training_world(seed: u64) -> Result<World> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7a41_d47a_0000_0000);
    for _ in 0..200 {
        let length = rng.random_range(7.0..16.0);
        let width = rng.random_range(4.5..9.0);
        let bmin = Vec2::new(-1.5, -width / 2.0);
        let bmax = Vec2::new(length - 1.5, width / 2.0);
        let margin = 0.9;
        let eval_like = rng.random_bool(0.5);
        let (start, goal) = if eval_like {
            let y0 = rng.random_range(-0.8..0.8);
            let s = Vec2::new(rng.random_range(-0.3..0.5), y0);
            let g = Vec2::new(
                bmax.x - rng.random_range(1.6..2.6),
                y0 + rng.random_range(-0.8..0.8),
            );
            (s, g)
        } else {
            let pick = |rng: &mut Pcg64Mcg| {
                Vec2::new(
                    rng.random_range(bmin.x + margin..bmax.x - margin),
                    rng.random_range(bmin.y + margin..bmax.y - margin),
                )
            };
            let s = pick(&mut rng);
            let g = pick(&mut rng);
            (s, g)
        };
        let separation = (goal - start).norm();
        if separation < 3.0 {
            continue;
        }
        let bearing = (goal.y - start.y).atan2(goal.x - start.x);
        let start_yaw = wrap_angle(
            bearing
                + if eval_like {
                    rng.random_range(-0.25..0.25)
                } else {
                    rng.random_range(-0.9..0.9)
                },
        );
        let mut w = World {
            name: format!("train-{seed}"),
            start: Pose2::new(start.x, start.y, start_yaw),
            goal: Pose2::new(goal.x, goal.y, bearing),
            bounds_min: bmin,
            bounds_max: bmax,
            wall_height: rng.random_range(1.5..3.0),
            obstacles: Vec::new(),
            palette: if rng.random_bool(0.2) {
                0
            } else {
                rng.random_range(1..10_000usize)
            },
        };
        let n = if rng.random_bool(0.2) {
            0
        } else {
            rng.random_range(1..=7usize)
        };
        let dir = (goal - start) / separation;
        let normal = Vec2::new(-dir.y, dir.x);
        let mut tries = 0;
        while w.obstacles.len() < n && tries < 100 {
            tries += 1;
            let c = if rng.random_bool(0.4) {
                start
                    + dir * rng.random_range(1.5..(separation - 1.0).max(1.6))
                    + normal * rng.random_range(-0.4..0.4)
            } else {
                Vec2::new(
                    rng.random_range(bmin.x + 0.5..bmax.x - 0.5),
                    rng.random_range(bmin.y + 0.5..bmax.y - 0.5),
                )
            };
            let near_ends = (c - start).norm() < 1.3 || (c - goal).norm() < 1.3;
            let crowded = w
                .obstacles
                .iter()
                .any(|o| (obstacle_center(o) - c).norm() < 1.2);
            if near_ends || crowded {
                continue;
            }
            let i = w.obstacles.len();
            w.obstacles
                .push(random_obstacle(&mut rng, c, i + 3 * w.palette));
        }
        if w.check_free("<training world>").is_err() || !feasible(&w, FEASIBILITY_INFLATION_M) {
            continue;
        }
        return Ok(w);
    }
    bail!("no feasible training world for seed {seed}")
}

/// Cost-to-goal over a grid of the known map: the expert's global planner.
#[derive(Debug, Clone)]
pub struct CostField {
    min: Vec2,
    res: f64,
    nx: usize,
    ny: usize,
    cost: Vec<f64>,
}

/// Cells closer than this to an obstacle or wall are not traversable, metres.
const HARD_CLEARANCE_M: f64 = 0.22;
/// Below this clearance each step costs more, metres.
const SOFT_CLEARANCE_M: f64 = 0.75;

#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.0.total_cmp(&self.0)
    }
}

impl CostField {
    /// Dijkstra from the goal over an 8-connected 0.1 m grid; steps near obstacles cost more.
    pub fn new(world: &World) -> Self {
        Self::with_extra(world, &|_| 0.0)
    }

    /// As [`Self::new`], with each step's cost per metre raised by `extra` at the cell it
    /// enters.
    pub fn with_extra(world: &World, extra: &dyn Fn(Vec2) -> f64) -> Self {
        let res = 0.1;
        let min = world.bounds_min;
        let size = world.bounds_max - world.bounds_min;
        let nx = (size.x / res).ceil().max(1.0) as usize;
        let ny = (size.y / res).ceil().max(1.0) as usize;
        let clearance: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let p = min + Vec2::new((k % nx) as f64 + 0.5, (k / nx) as f64 + 0.5) * res;
                let wall = (p.x - world.bounds_min.x)
                    .min(world.bounds_max.x - p.x)
                    .min(p.y - world.bounds_min.y)
                    .min(world.bounds_max.y - p.y);
                world
                    .obstacles
                    .iter()
                    .map(|o| o.shape.distance_to_point(p))
                    .fold(wall, f64::min)
            })
            .collect();
        let surcharge: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let p = min + Vec2::new((k % nx) as f64 + 0.5, (k / nx) as f64 + 0.5) * res;
                extra(p).max(0.0)
            })
            .collect();
        let mut field = Self {
            min,
            res,
            nx,
            ny,
            cost: vec![f64::INFINITY; nx * ny],
        };
        let Some(goal) = field.cell(world.goal.position()) else {
            return field;
        };
        let mut heap = BinaryHeap::from([Node(0.0, goal)]);
        field.cost[goal] = 0.0;
        while let Some(Node(c, k)) = heap.pop() {
            if c > field.cost[k] {
                continue;
            }
            let (i, j) = ((k % nx) as i64, (k / nx) as i64);
            for (di, dj) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                    continue;
                }
                let n = b as usize * nx + a as usize;
                if clearance[n] < HARD_CLEARANCE_M {
                    continue;
                }
                let len = res * if di != 0 && dj != 0 { 2f64.sqrt() } else { 1.0 };
                let penalty = 1.0 + 6.0 * (SOFT_CLEARANCE_M - clearance[n]).max(0.0) + surcharge[n];
                let nc = c + len * penalty;
                if nc < field.cost[n] {
                    field.cost[n] = nc;
                    heap.push(Node(nc, n));
                }
            }
        }
        field
    }

    /// Cells within `r` cells of cell `k` along both axes (`k` included), row by row.
    fn cells_around(&self, k: usize, r: usize) -> impl Iterator<Item = usize> + '_ {
        let (i, j) = (k % self.nx, k / self.nx);
        let cols = i.saturating_sub(r)..=(i + r).min(self.nx - 1);
        (j.saturating_sub(r)..=(j + r).min(self.ny - 1))
            .flat_map(move |b| cols.clone().map(move |a| b * self.nx + a))
    }

    fn cell(&self, p: Vec2) -> Option<usize> {
        let i = ((p.x - self.min.x) / self.res).floor();
        let j = ((p.y - self.min.y) / self.res).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    fn center(&self, k: usize) -> Vec2 {
        self.min + Vec2::new((k % self.nx) as f64 + 0.5, (k / self.nx) as f64 + 0.5) * self.res
    }

    /// Cost to the goal from `p` (infinite where unreachable or outside).
    pub fn cost_at(&self, p: Vec2) -> f64 {
        self.cell(p).map_or(f64::INFINITY, |k| self.cost[k])
    }

    /// The point `lookahead` metres down the descent path from `p`, or `None` where `p` has
    /// no path to the goal.
    pub fn lookahead(&self, p: Vec2, lookahead: f64) -> Option<Vec2> {
        let mut k = self.cell(p)?;
        if !self.cost[k].is_finite() {
            // Start from the cheapest reachable cell within 0.3 m (the first of equals).
            k = self
                .cells_around(k, 3)
                .filter(|&n| self.cost[n].is_finite())
                .min_by(|&a, &b| self.cost[a].total_cmp(&self.cost[b]))?;
        }
        let mut walked = 0.0;
        let mut at = self.center(k);
        while walked < lookahead && self.cost[k] > 0.0 {
            let mut next = k;
            for n in self.cells_around(k, 1) {
                if self.cost[n] < self.cost[next] {
                    next = n;
                }
            }
            if next == k {
                break;
            }
            let c = self.center(next);
            walked += (c - at).norm();
            at = c;
            k = next;
        }
        Some(at)
    }
}

/// What one expert run produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryStats {
    /// Trajectory folder name.
    pub name: String,
    /// World seed.
    pub seed: u64,
    /// Frames recorded.
    pub frames: usize,
    /// Distance walked, metres.
    pub path_length_m: f64,
    /// Simulated seconds.
    pub duration_s: f64,
    /// Perturbations injected.
    pub perturbations: usize,
    /// The drive began beside its route (route expert, [`RouteExpertConfig`]): lateral
    /// offset (metres, left positive) and heading (radians) from the route's pose there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_start: Option<(f64, f64)>,
}

/// Why an expert run was discarded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Discard {
    /// The robot touched an obstacle or wall.
    Collision,
    /// The goal was not reached in time.
    Timeout,
}

/// One recorded expert run: every frame with its pose, in order.
pub struct ExpertRun {
    /// Odometry poses, one per frame.
    pub poses: Vec<Pose2>,
    /// The frames at `poses` (empty for a drive that renders nothing).
    pub frames: Vec<crate::render::RgbImage>,
    /// The same poses seen in the world without obstacles (`DatagenConfig::clear_views`;
    /// empty otherwise).
    pub clear_frames: Vec<crate::render::RgbImage>,
    /// Route drives: per frame, the pose on the reference route the robot has progressed to
    /// (its projection on the route, with the route's heading there)...
    pub route_poses: Vec<Pose2>,
    /// ... and the view from that pose without the obstacles: what a route recorded on a
    /// clear run shows of the place the robot is at (empty for other drives).
    pub route_frames: Vec<crate::render::RgbImage>,
    /// Summary.
    pub stats: TrajectoryStats,
}

/// A reference route: the poses of a drive, by arc length.
#[derive(Debug, Clone, PartialEq)]
pub struct RefRoute {
    poses: Vec<Pose2>,
    s: Vec<f64>,
}

impl RefRoute {
    /// The route through `poses` in order (repeated positions are dropped). `None` for fewer
    /// than two distinct positions.
    pub fn new(poses: &[Pose2]) -> Option<Self> {
        let mut kept: Vec<Pose2> = Vec::new();
        let mut s = Vec::new();
        for p in poses {
            match kept.last() {
                None => {
                    kept.push(*p);
                    s.push(0.0);
                }
                Some(last) => {
                    let d = (p.position() - last.position()).norm();
                    if d > 1e-6 {
                        s.push(s[s.len() - 1] + d);
                        kept.push(*p);
                    }
                }
            }
        }
        (kept.len() >= 2).then_some(Self { poses: kept, s })
    }

    /// Length, metres.
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// The pose `s` metres along the route (clamped to its ends): position interpolated
    /// along the segment, heading interpolated between the recorded headings.
    pub fn at(&self, s: f64) -> Pose2 {
        let s = s.clamp(0.0, self.length());
        let i = self
            .s
            .partition_point(|&x| x <= s)
            .clamp(1, self.s.len() - 1);
        let (a, b) = (self.poses[i - 1], self.poses[i]);
        let f = ((s - self.s[i - 1]) / (self.s[i] - self.s[i - 1])).clamp(0.0, 1.0);
        let p = a.position() + (b.position() - a.position()) * f;
        Pose2::new(p.x, p.y, wrap_angle(a.yaw + f * wrap_angle(b.yaw - a.yaw)))
    }

    /// The nearest point of the route to `p` at or after `from` metres: (arc length,
    /// distance).
    pub fn project(&self, p: Vec2, from: f64) -> (f64, f64) {
        let mut best = (from.clamp(0.0, self.length()), f64::INFINITY);
        for i in 1..self.poses.len() {
            if self.s[i] < from {
                continue;
            }
            let (a, b) = (self.poses[i - 1].position(), self.poses[i].position());
            let ab = b - a;
            let len2 = ab.norm_squared();
            let f = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
            let s = (self.s[i - 1] + f * (self.s[i] - self.s[i - 1])).max(from);
            let d = (p - self.at(s).position()).norm();
            if d < best.1 {
                best = (s, d);
            }
        }
        best
    }

    /// Distance from `p` to the route, metres.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.project(p, 0.0).1
    }
}

/// How the expert is set off on one drive.
pub struct DriveSpec<'a> {
    /// The world driven (obstacles included).
    pub world: &'a World,
    /// The expert's global plan.
    pub field: &'a CostField,
    /// The robot as the drive begins (pose, velocity, clock).
    pub robot: Robot,
    /// Lighting and cameras.
    pub render: &'a RenderConfig,
    /// Renderer seed.
    pub render_seed: u64,
    /// Render the frames (else poses only).
    pub record: bool,
    /// Also render the view of the reference route at the robot's progress along it.
    pub route: Option<&'a RefRoute>,
    /// Stop after this many frames, short of the goal (no time-limit discard then).
    pub max_frames: Option<usize>,
    /// The heading noise and perturbations.
    pub noise: Pcg64Mcg,
}

/// Drives the expert: pursues `field`'s descent path with the configured noise and
/// perturbations, recording a frame every `1 / cfg.rate_hz` s, until it has stood at the
/// goal for `cfg.dwell_frames` frames (or `max_frames` are recorded).
pub fn drive(
    spec: DriveSpec<'_>,
    cfg: &DatagenConfig,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    let world = spec.world;
    let field = spec.field;
    let mut rng = spec.noise;
    let clear_world = || {
        let mut w = world.clone();
        w.obstacles.clear();
        w
    };
    let mut clear = (spec.record && cfg.clear_views)
        .then(|| -> Result<(Renderer, World)> {
            Ok((
                Renderer::new(spec.render.clone(), spec.render_seed)?,
                clear_world(),
            ))
        })
        .transpose()?;
    let mut route_view = match spec.route {
        Some(route) if spec.record => Some((
            Renderer::new(spec.render.clone(), spec.render_seed)?,
            clear_world(),
            route,
        )),
        _ => None,
    };
    let mut renderer = Renderer::new(spec.render.clone(), spec.render_seed)?;
    let mut robot = spec.robot;
    let t0 = robot.time();
    let odo0 = robot.odometer_m();
    if !field.cost_at(robot.pose().position()).is_finite() {
        bail!("{}: the start has no path to the goal", world.name);
    }
    let ratio = cfg.control_hz / cfg.rate_hz;
    if !(ratio.is_finite() && ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
        bail!(
            "control_hz ({}) must be a whole multiple of rate_hz ({})",
            cfg.control_hz,
            cfg.rate_hz
        );
    }
    let ticks_per_frame = ratio.round() as usize;
    let dt = 1.0 / cfg.control_hz;
    let theta = 1.0 / 1.5; // OU mean reversion, 1/s
    let kick = Normal::new(
        0.0,
        cfg.heading_noise_radps.max(0.0) * (2.0 * theta * dt).sqrt(),
    )?;
    let mut noise = 0.0;
    let mut perturb_until = -1.0;
    let mut perturb_w = 0.0;
    let mut perturbations = 0;
    let mut poses = Vec::new();
    let mut frames = Vec::new();
    let mut clear_frames = Vec::new();
    let mut route_poses = Vec::new();
    let mut route_frames = Vec::new();
    let mut progress = 0.0;
    let mut dwell = 0usize;
    for tick in 0usize.. {
        let t = robot.time() - t0;
        let pose = robot.pose();
        let to_goal = (world.goal.position() - pose.position()).norm();
        let arrived = to_goal <= cfg.goal_radius_m;
        if tick % ticks_per_frame == 0 {
            if spec.max_frames.is_some_and(|m| poses.len() >= m) {
                break;
            }
            poses.push(pose);
            if spec.record {
                frames.push(renderer.rgb(world, &pose));
            }
            if let Some((r, w)) = clear.as_mut() {
                clear_frames.push(r.rgb(w, &pose));
            }
            if let Some((r, w, route)) = route_view.as_mut() {
                progress = route.project(pose.position(), progress).0;
                let at = route.at(progress);
                route_poses.push(at);
                route_frames.push(r.rgb(w, &at));
            }
            if arrived {
                dwell += 1;
                if dwell > cfg.dwell_frames {
                    break;
                }
            }
        }
        if t > cfg.time_limit_s {
            if spec.max_frames.is_some() {
                break;
            }
            return Ok(Err(Discard::Timeout));
        }
        noise += -theta * noise * dt + kick.sample(&mut rng);
        let command = if arrived {
            Command::STOP
        } else if t < perturb_until {
            Command {
                v: 0.6 * cfg.max_speed_mps,
                w: perturb_w,
            }
        } else {
            if t > 2.0
                && to_goal > cfg.perturb_min_goal_m
                && rng.random_bool((cfg.perturbation_per_s * dt).min(1.0))
            {
                perturb_until = t + rng.random_range(0.6..1.4);
                perturb_w =
                    rng.random_range(0.35..0.7) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                perturbations += 1;
            }
            let target = field
                .lookahead(pose.position(), cfg.lookahead_m)
                .context("the expert left the planned map")?;
            let local = pose.to_local(target);
            let err = if to_goal < 0.3 {
                0.0
            } else {
                local.y.atan2(local.x)
            };
            let w = (1.6 * err + noise).clamp(-cfg.max_turn_radps, cfg.max_turn_radps);
            let align = if err.abs() > 1.1 {
                0.0
            } else {
                err.cos().max(0.0).powi(2)
            };
            let slow = (to_goal / 0.8).clamp(0.3, 1.0);
            Command {
                v: cfg.max_speed_mps * align * slow,
                w,
            }
        };
        robot.command(command);
        for _ in 0..2 {
            robot.step(dt / 2.0);
            if world.collides(&robot.footprint()) {
                return Ok(Err(Discard::Collision));
            }
        }
    }
    Ok(Ok(ExpertRun {
        stats: TrajectoryStats {
            name: String::new(),
            seed: 0,
            frames: poses.len(),
            path_length_m: robot.odometer_m() - odo0,
            duration_s: robot.time() - t0,
            perturbations,
            offset_start: None,
        },
        poses,
        frames,
        clear_frames,
        route_poses,
        route_frames,
    }))
}

/// The lighting of training world `seed`'s drives (exposure and light direction drawn per
/// world on top of `cfg.render`) and the generator of the expert's noise that follows it.
pub fn world_render(seed: u64, cfg: &DatagenConfig) -> (RenderConfig, Pcg64Mcg) {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0e8e_4700);
    let mut render = cfg.render.clone();
    render.brightness = rng.random_range(0.7..1.25);
    render.light_azimuth_rad = rng.random_range(0.0..std::f64::consts::TAU);
    (render, rng)
}

/// Drives the expert through `world` from its start to its goal with
/// [`DatagenConfig::expert`]'s expert and records frames at `cfg.rate_hz`.
pub fn expert_run(
    world: &World,
    seed: u64,
    cfg: &DatagenConfig,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    match cfg.expert {
        Expert::Goal => goal_drive(world, seed, cfg, true),
        Expert::Route => route_run(world, seed, cfg),
    }
}

/// The goal expert's drive from `world`'s start ([`Expert::Goal`]); `record` renders its
/// frames (poses only otherwise, with the same drive).
pub fn goal_drive(
    world: &World,
    seed: u64,
    cfg: &DatagenConfig,
    record: bool,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    let field = CostField::new(world);
    world_drive(world, seed, cfg, &field, world.start, record, None)
}

/// A whole drive of training world `seed` from `start` under the world's lighting and noise
/// (see [`drive`]).
fn world_drive(
    world: &World,
    seed: u64,
    cfg: &DatagenConfig,
    field: &CostField,
    start: Pose2,
    record: bool,
    route: Option<&RefRoute>,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    let (render, noise) = world_render(seed, cfg);
    let mut run = drive(
        DriveSpec {
            world,
            field,
            robot: Robot::new(cfg.robot.clone(), start),
            render: &render,
            render_seed: seed,
            record,
            route,
            max_frames: None,
            noise,
        },
        cfg,
    )
    .with_context(|| format!("training world {seed}"))?;
    if let Ok(r) = run.as_mut() {
        r.stats.seed = seed;
    }
    Ok(run)
}

/// The reference route of `world`: the expert's steady drive (no noise, no perturbations)
/// from the start to the goal with the obstacles removed, as a route is recorded once on a
/// clear run. `None` when that drive fails.
pub fn reference_route(world: &World, seed: u64, cfg: &DatagenConfig) -> Result<Option<RefRoute>> {
    let mut clear = world.clone();
    clear.obstacles.clear();
    Ok(match goal_drive(&clear, seed, &cfg.steady(), false)? {
        Ok(run) => RefRoute::new(&run.poses),
        Err(_) => None,
    })
}

/// The route expert's plan in `world`: descend to the goal, each step charged for its
/// distance from `route` (see [`RouteExpertConfig`]).
pub fn route_field(world: &World, route: &RefRoute, cfg: &RouteExpertConfig) -> CostField {
    let (weight, cap) = (cfg.weight, cfg.cap_m);
    CostField::with_extra(world, &|p| weight * route.distance(p).min(cap))
}

/// Where a drive that begins beside the route starts: a pose `offset` metres to the left of
/// the route's pose `s` metres along it, turned by `heading` radians.
pub fn offset_pose(route: &RefRoute, s: f64, offset: f64, heading: f64) -> Pose2 {
    let at = route.at(s);
    let left = Vec2::new(-at.yaw.sin(), at.yaw.cos());
    let p = at.position() + left * offset;
    Pose2::new(p.x, p.y, wrap_angle(at.yaw + heading))
}

fn route_run(
    world: &World,
    seed: u64,
    cfg: &DatagenConfig,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    let Some(route) = reference_route(world, seed, cfg)? else {
        return Ok(Err(Discard::Timeout));
    };
    let rc = &cfg.route_expert;
    let field = route_field(world, &route, rc);
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5e7_0ff5);
    let mut start = world.start;
    let mut offset_start = None;
    if rng.random_bool(rc.offset_start_prob.clamp(0.0, 1.0)) {
        let robot_cfg = &cfg.robot;
        let last = (route.length() - rc.offset_goal_min_m).max(0.0);
        for _ in 0..20 {
            let s = rng.random_range(0.0..=last);
            let offset = rng.random_range(rc.offset_min_m..=rc.offset_max_m.max(rc.offset_min_m))
                * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let heading = rng.random_range(-rc.heading_max_rad..=rc.heading_max_rad);
            let pose = offset_pose(&route, s, offset, heading);
            let footprint = Robot::new(robot_cfg.clone(), pose).footprint();
            if world.clearance(&footprint) > 0.25 && field.cost_at(pose.position()).is_finite() {
                start = pose;
                offset_start = Some((offset, heading));
                break;
            }
        }
    }
    let mut run = world_drive(world, seed, cfg, &field, start, true, Some(&route))?;
    if let Ok(r) = run.as_mut() {
        r.stats.offset_start = offset_start;
    }
    Ok(run)
}

/// Subfolder of a trajectory with its obstacle-free views (a trajectory itself: same poses).
pub const CLEAR_VIEWS: &str = "clear";

/// Subfolder of a route drive with the route's views at the robot's progress along it (a
/// trajectory itself: the poses are the route's).
pub const ROUTE_VIEWS: &str = "route";

/// Writes `run` as trajectory folder `dir` (its clear views as `dir/clear`, its route views
/// as `dir/route`).
pub fn write_run(run: &ExpertRun, dir: &Path, quality: u8) -> Result<PathBuf, DatasetError> {
    if run.frames.len() != run.poses.len() {
        return Err(DatasetError::Invalid(format!(
            "{} frames for {} poses",
            run.frames.len(),
            run.poses.len()
        )));
    }
    let mut w = TrajectoryWriter::create(dir, quality)?;
    for (img, pose) in run.frames.iter().zip(&run.poses) {
        w.push(img, pose)?;
    }
    let dir = w.finish()?;
    if !run.clear_frames.is_empty() {
        let mut c = TrajectoryWriter::create(&dir.join(CLEAR_VIEWS), quality)?;
        for (img, pose) in run.clear_frames.iter().zip(&run.poses) {
            c.push(img, pose)?;
        }
        c.finish()?;
    }
    if !run.route_frames.is_empty() {
        let mut c = TrajectoryWriter::create(&dir.join(ROUTE_VIEWS), quality)?;
        for (img, pose) in run.route_frames.iter().zip(&run.route_poses) {
            c.push(img, pose)?;
        }
        c.finish()?;
    }
    Ok(dir)
}

/// A finished dataset.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DatasetSummary {
    /// Trajectories written, by folder name order.
    pub trajectories: Vec<TrajectoryStats>,
    /// Expert runs discarded for a collision.
    pub discarded_collision: usize,
    /// Expert runs discarded for the time limit.
    pub discarded_timeout: usize,
}

/// Generates `count` trajectories from seeds `seed, seed + 1, ...` into `out` with `workers`
/// threads. A seed whose expert run is discarded is replaced by the next unused seed, so the
/// dataset is the same for any worker count. Calls `progress` after each trajectory.
pub fn generate(
    out: &Path,
    count: usize,
    seed: u64,
    workers: usize,
    cfg: &DatagenConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<DatasetSummary> {
    if out.exists() && std::fs::read_dir(out)?.next().is_some() {
        bail!(
            "{} exists and is not empty; choose a new output folder",
            out.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    // Runs are made for candidate seeds in order; slot k of the dataset takes the k-th
    // successful seed. Workers claim candidate seeds from a shared counter.
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(u64, std::result::Result<TrajectoryStats, Discard>)>> =
        Mutex::new(Vec::new());
    let written = AtomicUsize::new(0);
    let max_candidates = count * 3 + 10;
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                loop {
                    if written.load(Ordering::SeqCst) >= count {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= max_candidates {
                        break;
                    }
                    let s = seed + i as u64;
                    let step = || -> Result<std::result::Result<TrajectoryStats, Discard>> {
                        let world = training_world(s)?;
                        Ok(match expert_run(&world, s, cfg)? {
                            Ok(mut run) => {
                                let name = format!("traj_{s:07}");
                                write_run(&run, &out.join(&name), cfg.jpeg_quality)?;
                                run.stats.name = name;
                                Ok(run.stats)
                            }
                            Err(d) => Err(d),
                        })
                    };
                    match step() {
                        Ok(r) => {
                            if r.is_ok() {
                                written.fetch_add(1, Ordering::SeqCst);
                                progress();
                            }
                            if let Ok(mut v) = results.lock() {
                                v.push((s, r));
                            }
                        }
                        Err(e) => {
                            if let Ok(mut f) = failure.lock() {
                                f.get_or_insert(e);
                            }
                            written.fetch_add(count, Ordering::SeqCst);
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a datagen worker panicked"))?;
    results.sort_by_key(|(s, _)| *s);
    let mut summary = DatasetSummary {
        trajectories: Vec::new(),
        discarded_collision: 0,
        discarded_timeout: 0,
    };
    for (_, r) in results {
        match r {
            Ok(stats) if summary.trajectories.len() < count => summary.trajectories.push(stats),
            // Extra runs finished by other workers after the count was reached.
            Ok(stats) => {
                let _ = std::fs::remove_dir_all(out.join(&stats.name));
            }
            Err(Discard::Collision) => summary.discarded_collision += 1,
            Err(Discard::Timeout) => summary.discarded_timeout += 1,
        }
    }
    if summary.trajectories.len() < count {
        bail!(
            "only {} of {count} expert runs succeeded ({} collisions, {} timeouts)",
            summary.trajectories.len(),
            summary.discarded_collision,
            summary.discarded_timeout
        );
    }
    write_data_config(out, DATASET_NAME, cfg.metric_waypoint_spacing())?;
    let names: String = summary
        .trajectories
        .iter()
        .map(|t| format!("{}\n", t.name))
        .collect();
    std::fs::write(out.join("traj_names.txt"), names)?;
    std::fs::write(
        out.join("datagen.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_route_recipe_of_the_shipped_model_parses() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/training/route.toml");
        let cfg: DatagenConfig = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        assert_eq!(cfg.expert, Expert::Route);
        assert_eq!(cfg.perturb_min_goal_m, 0.4);
        assert!(!cfg.clear_views);
        assert_eq!(cfg.route_expert, RouteExpertConfig::default());
    }

    #[test]
    fn training_worlds_are_deterministic_feasible_and_varied() {
        let worlds: Vec<World> = (0..30).map(|s| training_world(s).unwrap()).collect();
        assert_eq!(worlds[3], training_world(3).unwrap());
        for w in &worlds {
            assert!(feasible(w, FEASIBILITY_INFLATION_M));
            assert!(w.check_free("t").is_ok());
        }
        let lengths: Vec<f64> = worlds.iter().map(|w| w.bounds_max.x).collect();
        let spread = lengths.iter().cloned().fold(f64::MIN, f64::max)
            - lengths.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread > 4.0, "room lengths vary: {lengths:?}");
        assert!(worlds.iter().any(|w| w.obstacles.is_empty()));
        assert!(worlds.iter().any(|w| w.obstacles.len() >= 4));
        assert!(worlds.iter().any(|w| w.palette != 0));
    }

    #[test]
    fn cost_field_descends_to_the_goal_around_an_obstacle() {
        let mut w = training_world(0).unwrap();
        w.obstacles.clear();
        w.start = Pose2::new(0.0, 0.0, 0.0);
        w.goal = Pose2::new(5.0, 0.0, 0.0);
        w.bounds_min = Vec2::new(-1.5, -3.0);
        w.bounds_max = Vec2::new(7.0, 3.0);
        w.obstacles.push(Obstacle {
            shape: Shape::Cylinder {
                center: Vec2::new(2.5, 0.0),
                radius: 0.4,
            },
            height: 1.0,
            texture: crate::world::Texture::for_index(0),
        });
        let f = CostField::new(&w);
        // Straight-line distance is 5 m; the detour costs more but is finite.
        let c = f.cost_at(Vec2::new(0.0, 0.0));
        assert!(c.is_finite() && c > 5.0, "{c}");
        assert!(f.cost_at(Vec2::new(5.0, 0.0)) < 0.2);
        // The obstacle's cells are not traversable.
        assert!(f.cost_at(Vec2::new(2.5, 0.0)).is_infinite());
        // Lookahead from just before the obstacle steps sideways, not through it.
        let p = f.lookahead(Vec2::new(1.6, 0.0), 0.8).unwrap();
        assert!(p.y.abs() > 0.25, "{p:?}");
    }

    #[test]
    fn dataset_does_not_depend_on_the_worker_count_and_is_never_overwritten() {
        let root = std::env::temp_dir().join(format!("semgeonav-gen-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let cfg = DatagenConfig::default();
        let a = generate(&root.join("a"), 3, 40, 1, &cfg, &|| ()).unwrap();
        let b = generate(&root.join("b"), 3, 40, 2, &cfg, &|| ()).unwrap();
        assert_eq!(a.trajectories, b.trajectories);
        for t in &a.trajectories {
            let pa = std::fs::read(root.join("a").join(&t.name).join("traj_data.pkl")).unwrap();
            let pb = std::fs::read(root.join("b").join(&t.name).join("traj_data.pkl")).unwrap();
            assert_eq!(pa, pb);
        }
        let dirs = std::fs::read_dir(root.join("b"))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().is_dir())
            .count();
        assert_eq!(dirs, 3, "no extra trajectories left behind");
        assert!(generate(&root.join("a"), 3, 40, 1, &cfg, &|| ()).is_err());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn expert_reaches_the_goal_and_records_at_4_hz() {
        let cfg = DatagenConfig::default();
        let mut done = 0;
        for seed in 0..6 {
            let w = training_world(seed).unwrap();
            let Ok(run) = expert_run(&w, seed, &cfg).unwrap() else {
                continue;
            };
            done += 1;
            let last = *run.poses.last().unwrap();
            assert!((last.position() - w.goal.position()).norm() <= cfg.goal_radius_m);
            // 4 Hz: frames = duration * 4 (+1 for t = 0).
            let expect = (run.stats.duration_s * cfg.rate_hz).floor() as usize + 1;
            assert!(
                run.frames.len().abs_diff(expect) <= 1,
                "{} vs {expect}",
                run.frames.len()
            );
            assert_eq!(run.poses[0], w.start);
            // Poses advance no faster than max speed.
            for pair in run.poses.windows(2) {
                let step = (pair[1].position() - pair[0].position()).norm();
                assert!(step <= cfg.max_speed_mps / cfg.rate_hz + 1e-6, "{step}");
            }
        }
        assert!(done >= 5, "expert succeeded in {done} of 6 worlds");
    }

    /// The first of the training worlds 0..tries with obstacles whose expert run succeeds.
    fn run_with_obstacles(cfg: &DatagenConfig, tries: u64) -> (u64, World, ExpertRun) {
        (0..tries)
            .find_map(|s| {
                let w = training_world(s).unwrap();
                if w.obstacles.is_empty() {
                    return None;
                }
                expert_run(&w, s, cfg).unwrap().ok().map(|r| (s, w, r))
            })
            .unwrap()
    }

    #[test]
    fn clear_views_show_the_same_pose_without_the_obstacles() {
        let cfg = DatagenConfig::default();
        let (seed, w, run) = run_with_obstacles(&cfg, 20);
        assert_eq!(run.clear_frames.len(), run.frames.len());
        let mut clear_world = w.clone();
        clear_world.obstacles.clear();
        let mut r = Renderer::new(cfg.render.clone(), seed).unwrap();
        // Lighting is drawn per world in expert_run; compare against a frame by image
        // difference instead: some frame sees an obstacle, so views differ somewhere, and
        // the clear view of the first frame equals a fresh clear render's size.
        let first = r.rgb(&clear_world, &run.poses[0]);
        assert_eq!(
            (first.width, first.height),
            (run.clear_frames[0].width, run.clear_frames[0].height)
        );
        let differs = run
            .frames
            .iter()
            .zip(&run.clear_frames)
            .filter(|(a, b)| a.data != b.data)
            .count();
        assert!(differs > 0, "no frame of seed {seed} sees an obstacle");
        // Written as a trajectory of its own beside the frames.
        let dir = std::env::temp_dir().join(format!("semgeonav-clear-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        write_run(&run, &dir, 90).unwrap();
        let n = run.frames.len();
        assert!(
            dir.join(CLEAR_VIEWS)
                .join(format!("{}.jpg", n - 1))
                .is_file()
        );
        assert_eq!(
            std::fs::read(dir.join("traj_data.pkl")).unwrap(),
            std::fs::read(dir.join(CLEAR_VIEWS).join("traj_data.pkl")).unwrap()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn straight_room() -> World {
        let mut w = crate::scenario::Scenario::Free.world(0).unwrap();
        w.start = Pose2::new(0.0, 0.0, 0.0);
        w.goal = Pose2::new(11.0, 0.0, 0.0);
        w
    }

    #[test]
    fn the_reference_route_is_the_clear_steady_drive_and_projects_monotonically() {
        let w = straight_room();
        let route = reference_route(&w, 3, &DatagenConfig::default())
            .unwrap()
            .unwrap();
        // Start to within the goal radius of the goal, on the line y = 0.
        assert!(
            route.length() > 10.5 && route.length() < 11.0,
            "{}",
            route.length()
        );
        for k in 0..=20 {
            let p = route.at(f64::from(k) * 0.5);
            assert!(p.y.abs() < 0.08 && p.yaw.abs() < 0.08, "{p:?}");
        }
        // By hand on an L: 5 m along +x, then 5 m along +y.
        let l = RefRoute::new(&[
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(5.0, 0.0, 0.0),
            Pose2::new(5.0, 5.0, std::f64::consts::FRAC_PI_2),
        ])
        .unwrap();
        assert_eq!(l.length(), 10.0);
        // s = 7: 2 m up the second leg, heading 2/5 of the way from 0 to pi/2.
        let p = l.at(7.0);
        assert!((p.x - 5.0).abs() < 1e-12 && (p.y - 2.0).abs() < 1e-12);
        assert!((p.yaw - 0.4 * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(l.at(-1.0), Pose2::new(0.0, 0.0, 0.0));
        assert_eq!(l.at(11.0).position(), Vec2::new(5.0, 5.0));
        // (3, 0.8) projects onto the first leg at s = 3, 0.8 m away; (5.5, 3) onto the
        // second at s = 8, 0.5 m away.
        let (s3, d3) = l.project(Vec2::new(3.0, 0.8), 0.0);
        assert!(
            (s3 - 3.0).abs() < 1e-12 && (d3 - 0.8).abs() < 1e-12,
            "{s3} {d3}"
        );
        let (s8, d8) = l.project(Vec2::new(5.5, 3.0), 0.0);
        assert!(
            (s8 - 8.0).abs() < 1e-12 && (d8 - 0.5).abs() < 1e-12,
            "{s8} {d8}"
        );
        // Never behind `from`: from s = 6, (3, 0.8)'s nearest point is (5, 1).
        let (s6, d6) = l.project(Vec2::new(3.0, 0.8), 6.0);
        assert!((s6 - 6.0).abs() < 1e-12 && (d6 - 2.0f64.hypot(0.2)).abs() < 1e-12);
        assert!(RefRoute::new(&[Pose2::new(1.0, 1.0, 0.0); 3]).is_none());
        // The pose beside it: 1 m to the left, turned 20 degrees right.
        let o = offset_pose(&l, 2.0, 1.0, -20f64.to_radians());
        assert!((o.x - 2.0).abs() < 1e-12 && (o.y - 1.0).abs() < 1e-12);
        assert!((o.yaw + 20f64.to_radians()).abs() < 1e-12);
        // On the second leg, left is -x.
        let o = offset_pose(&l, 10.0, 0.5, 0.0);
        assert!((o.x - 4.5).abs() < 1e-12 && (o.y - 5.0).abs() < 1e-12);
    }

    #[test]
    fn the_route_expert_merges_back_onto_the_line_from_beside_it() {
        let w = straight_room();
        let cfg = DatagenConfig {
            heading_noise_radps: 0.0,
            perturbation_per_s: 0.0,
            ..DatagenConfig::default()
        };
        let route = reference_route(&w, 3, &cfg).unwrap().unwrap();
        let field = route_field(&w, &route, &cfg.route_expert);
        for (offset, heading) in [(1.0, 0.0), (-1.5, 0.0), (0.5, 0.35), (-1.0, -0.35)] {
            let start = offset_pose(&route, 2.0, offset, heading);
            let (render, noise) = world_render(3, &cfg);
            let run = drive(
                DriveSpec {
                    world: &w,
                    field: &field,
                    robot: Robot::new(cfg.robot.clone(), start),
                    render: &render,
                    render_seed: 3,
                    record: false,
                    route: None,
                    max_frames: None,
                    noise,
                },
                &cfg,
            )
            .unwrap()
            .unwrap();
            // On the line (within 0.1 m) within 3 m of travel along it, and on it after.
            let merged = run
                .poses
                .iter()
                .position(|p| p.y.abs() < 0.1)
                .map(|i| run.poses[i].x - start.x)
                .unwrap();
            assert!(merged < 3.0, "offset {offset}: merged after {merged:.2} m");
            let i = run.poses.iter().position(|p| p.y.abs() < 0.1).unwrap();
            let worst = run.poses[i..].iter().map(|p| p.y.abs()).fold(0.0, f64::max);
            assert!(
                worst < 0.15,
                "offset {offset}: {worst:.2} m off after merging"
            );
            let end = *run.poses.last().unwrap();
            assert!((end.position() - w.goal.position()).norm() <= cfg.goal_radius_m);
        }
    }

    #[test]
    fn route_drives_write_the_routes_view_of_each_frame() {
        let cfg = DatagenConfig {
            expert: Expert::Route,
            clear_views: false,
            ..DatagenConfig::default()
        };
        let (seed, w, run) = run_with_obstacles(&cfg, 30);
        let n = run.poses.len();
        assert_eq!(
            (
                run.frames.len(),
                run.route_frames.len(),
                run.route_poses.len()
            ),
            (n, n, n)
        );
        assert!(run.clear_frames.is_empty());
        let route = reference_route(&w, seed, &cfg).unwrap().unwrap();
        let mut last = 0.0;
        for (p, r) in run.poses.iter().zip(&run.route_poses) {
            // The route's pose, at or after the last one, nearest to the robot from there.
            let (s, _) = route.project(r.position(), 0.0);
            assert!(s + 1e-6 >= last, "route views go back: {s} < {last}");
            last = s;
            assert!(route.distance(r.position()) < 1e-6);
            let _ = p;
        }
        let dir = std::env::temp_dir().join(format!("semgeonav-route-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        write_run(&run, &dir, 90).unwrap();
        assert!(
            dir.join(ROUTE_VIEWS)
                .join(format!("{}.jpg", n - 1))
                .is_file()
        );
        assert!(!dir.join(CLEAR_VIEWS).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
