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
//! ([`crate::sim::scenario::Scenario::world`]) are never in the training set.
//!
//! Modules: [`world`] (the training worlds), [`field`] (the experts' cost-to-goal field),
//! [`expert`] (the drives and runs of both experts); this one holds the configuration and
//! the generation of a dataset.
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

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::sim::render::RenderConfig;
use crate::sim::robot::RobotConfig;
use semgeonav_bridge::dataset::writer::{DatasetError, TrajectoryWriter, write_data_config};

mod expert;
mod field;
mod world;

pub use expert::{
    Discard, DriveSpec, ExpertRun, RefRoute, TrajectoryStats, drive, expert_run, goal_drive,
    offset_pose, reference_route, route_field, world_render,
};
pub use field::CostField;
pub use world::training_world;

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
    use semgeonav_core::Vec2;
    use semgeonav_core::geometry::Pose2;

    use super::*;
    use crate::sim::render::Renderer;
    use crate::sim::robot::Robot;
    use crate::sim::scenario::{FEASIBILITY_INFLATION_M, feasible};
    use crate::sim::world::{Obstacle, Shape, World};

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
            texture: crate::sim::world::Texture::for_index(0),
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
        let mut w = crate::sim::scenario::Scenario::Free.world(0).unwrap();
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
