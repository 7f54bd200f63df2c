//! The experts' drives: the lookahead controller on a cost field through the simulator's Go2
//! model, with heading noise and perturbations, the goal expert's and the route expert's
//! runs, and the reference route.

use anyhow::{Context, Result, bail};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::control::Command;
use semgeonav_core::geometry::{Pose2, wrap_angle};
use serde::{Deserialize, Serialize};

use super::{CostField, DatagenConfig, Expert, RouteExpertConfig};
use crate::sim::render::{RenderConfig, Renderer};
use crate::sim::robot::Robot;
use crate::sim::world::World;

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
    pub frames: Vec<crate::sim::render::RgbImage>,
    /// The same poses seen in the world without obstacles (`DatagenConfig::clear_views`;
    /// empty otherwise).
    pub clear_frames: Vec<crate::sim::render::RgbImage>,
    /// Route drives: per frame, the pose on the reference route the robot has progressed to
    /// (its projection on the route, with the route's heading there)...
    pub route_poses: Vec<Pose2>,
    /// ... and the view from that pose without the obstacles: what a route recorded on a
    /// clear run shows of the place the robot is at (empty for other drives).
    pub route_frames: Vec<crate::sim::render::RgbImage>,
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
