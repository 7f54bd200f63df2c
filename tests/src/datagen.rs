//! Expert trajectories for training the semantic module in simulation.
//!
//! Each trajectory is one randomized world ([`training_world`]) driven by an expert: a global
//! planner over the known map (a cost-to-goal field on a 0.1 m grid that prefers clearance)
//! followed with a lookahead controller through the simulator's Go2 model, with heading
//! noise and occasional perturbations it recovers from, so the data holds corrections and
//! curves, not only straight lines. Frames (the simulated RGB camera) and odometry poses are
//! recorded at 4 Hz with [`semgeonav_bridge::dataset::TrajectoryWriter`].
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
//! | `goal_radius_m` | 0.25 | the expert stops here |
//! | `dwell_frames` | 3 | frames recorded standing at the goal |
//! | `time_limit_s` | 90 | an expert run that takes longer is discarded |
//! | `jpeg_quality` | 92 | frames stay close to the raw render the policy sees live |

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
use semgeonav_bridge::dataset::{DatasetError, TrajectoryWriter, write_data_config};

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
    /// Renderer (lighting is randomized per world on top of this).
    pub render: RenderConfig,
    /// Robot model.
    pub robot: RobotConfig,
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
            goal_radius_m: 0.25,
            dwell_frames: 3,
            time_limit_s: 90.0,
            jpeg_quality: 92,
            clear_views: true,
            render: RenderConfig::default(),
            robot: RobotConfig::default(),
        }
    }
}

impl DatagenConfig {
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
                let penalty = 1.0 + 6.0 * (SOFT_CLEARANCE_M - clearance[n]).max(0.0);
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
    /// Frames with the odometry pose each was taken at.
    pub frames: Vec<(crate::render::RgbImage, Pose2)>,
    /// The same poses seen in the world without obstacles (`DatagenConfig::clear_views`;
    /// empty otherwise).
    pub clear_frames: Vec<crate::render::RgbImage>,
    /// Summary.
    pub stats: TrajectoryStats,
}

/// Drives the expert through `world` and records frames at `cfg.rate_hz`.
pub fn expert_run(
    world: &World,
    seed: u64,
    cfg: &DatagenConfig,
) -> Result<std::result::Result<ExpertRun, Discard>> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0e8e_4700);
    let mut render = cfg.render.clone();
    render.brightness = rng.random_range(0.7..1.25);
    render.light_azimuth_rad = rng.random_range(0.0..std::f64::consts::TAU);
    let mut clear = cfg
        .clear_views
        .then(|| -> Result<(Renderer, World)> {
            let mut w = world.clone();
            w.obstacles.clear();
            Ok((Renderer::new(render.clone(), seed)?, w))
        })
        .transpose()?;
    let mut renderer = Renderer::new(render, seed)?;
    let field = CostField::new(world);
    if !field.cost_at(world.start.position()).is_finite() {
        bail!("training world {seed}: the start has no path to the goal");
    }
    let mut robot = Robot::new(cfg.robot.clone(), world.start);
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
    let mut frames = Vec::new();
    let mut clear_frames = Vec::new();
    let mut dwell = 0usize;
    for tick in 0usize.. {
        let t = robot.time();
        let pose = robot.pose();
        let to_goal = (world.goal.position() - pose.position()).norm();
        let arrived = to_goal <= cfg.goal_radius_m;
        if tick % ticks_per_frame == 0 {
            frames.push((renderer.rgb(world, &pose), pose));
            if let Some((r, w)) = clear.as_mut() {
                clear_frames.push(r.rgb(w, &pose));
            }
            if arrived {
                dwell += 1;
                if dwell > cfg.dwell_frames {
                    break;
                }
            }
        }
        if t > cfg.time_limit_s {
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
            if t > 2.0 && to_goal > 1.5 && rng.random_bool((cfg.perturbation_per_s * dt).min(1.0)) {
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
            seed,
            frames: frames.len(),
            path_length_m: robot.odometer_m(),
            duration_s: robot.time(),
            perturbations,
        },
        frames,
        clear_frames,
    }))
}

/// Subfolder of a trajectory with its obstacle-free views (a trajectory itself: same poses).
pub const CLEAR_VIEWS: &str = "clear";

/// Writes `run` as trajectory folder `dir` (and its clear views as `dir/clear`).
pub fn write_run(run: &ExpertRun, dir: &Path, quality: u8) -> Result<PathBuf, DatasetError> {
    let mut w = TrajectoryWriter::create(dir, quality)?;
    for (img, pose) in &run.frames {
        w.push(img, pose)?;
    }
    let dir = w.finish()?;
    if !run.clear_frames.is_empty() {
        let mut c = TrajectoryWriter::create(&dir.join(CLEAR_VIEWS), quality)?;
        for (img, (_, pose)) in run.clear_frames.iter().zip(&run.frames) {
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
            let last = run.frames.last().unwrap().1;
            assert!((last.position() - w.goal.position()).norm() <= cfg.goal_radius_m);
            // 4 Hz: frames = duration * 4 (+1 for t = 0).
            let expect = (run.stats.duration_s * cfg.rate_hz).floor() as usize + 1;
            assert!(
                run.frames.len().abs_diff(expect) <= 1,
                "{} vs {expect}",
                run.frames.len()
            );
            assert_eq!(run.frames[0].1, w.start);
            // Poses advance no faster than max speed.
            for pair in run.frames.windows(2) {
                let step = (pair[1].1.position() - pair[0].1.position()).norm();
                assert!(step <= cfg.max_speed_mps / cfg.rate_hz + 1e-6, "{step}");
            }
        }
        assert!(done >= 5, "expert succeeded in {done} of 6 worlds");
    }

    #[test]
    fn clear_views_show_the_same_pose_without_the_obstacles() {
        let cfg = DatagenConfig::default();
        // A world with obstacles whose expert run succeeds.
        let (seed, w, run) = (0..20)
            .find_map(|s| {
                let w = training_world(s).unwrap();
                if w.obstacles.is_empty() {
                    return None;
                }
                expert_run(&w, s, &cfg).unwrap().ok().map(|r| (s, w, r))
            })
            .unwrap();
        assert_eq!(run.clear_frames.len(), run.frames.len());
        let mut clear_world = w.clone();
        clear_world.obstacles.clear();
        let mut r = Renderer::new(cfg.render.clone(), seed).unwrap();
        // Lighting is drawn per world in expert_run; compare against a frame by image
        // difference instead: some frame sees an obstacle, so views differ somewhere, and
        // the clear view of the first frame equals a fresh clear render's size.
        let first = r.rgb(&clear_world, &run.frames[0].1);
        assert_eq!(
            (first.width, first.height),
            (run.clear_frames[0].width, run.clear_frames[0].height)
        );
        let differs = run
            .frames
            .iter()
            .zip(&run.clear_frames)
            .filter(|((a, _), b)| a.data != b.data)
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
}
