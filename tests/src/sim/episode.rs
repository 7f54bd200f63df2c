//! One episode's bookkeeping, the same in simulated time ([`crate::eval::run_episode`]) and
//! in real time ([`crate::sim::endpoint::run`]): the simulated robot in its world, the end conditions
//! and what is measured on the way.
//!
//! On a real robot nothing tells the robot it has arrived but its own model, so the robot
//! must say so: an episode succeeds when the navigation *declared* its goal reached
//! ([`Episode::declare`]: the candidate source's distance head, or the bridge's goal-reached
//! stop) and the robot then came to rest within `goal_tolerance_m` of the true goal. A
//! declaration elsewhere ends the episode as [`End::StoppedShort`]; an episode that entered
//! the tolerance but never declared is reported as *passed* ([`Episode::passed`]) and ends
//! at the time limit or a collision like any other.
//!
//! The caller's loop, once per camera frame:
//!
//! 1. [`Episode::check_end`]: after a declaration, once the robot is at rest (speed under
//!    `REST_MPS` and turn rate under `REST_RADPS`) or `SETTLE_S` after it, [`End::Goal`]
//!    within the tolerance, else [`End::StoppedShort`]; without one, the time limit
//!    (`time >= time_limit_s`);
//! 2. [`Episode::command`]: the velocity command (a Move), whenever one arrives;
//!    [`Episode::declare`] when the navigation declares its goal reached;
//! 3. [`Episode::step`]: the robot advances by the frame's `dt` in `substeps` equal steps,
//!    with a collision check (footprint overlapping an obstacle or a wall) after each; then
//!    the clearance, the minimum clearance, the path and the first time within the
//!    tolerance are updated.
//!
//! An ended episode does not move any more. The keys come from [`EvalConfig`]:
//!
//! | key | default | what |
//! |---|---|---|
//! | `goal_tolerance_m` | 0.5 | a declared stop counts when the robot centre is this close to the goal |
//! | `time_limit_s` | 60 | the episode ends at this simulated time |
//! | `substeps` | 2 | robot integration steps per frame (at least 1) |
//! | `robot` | `RobotConfig::default()` | kinematics and footprint |

use semgeonav_core::control::Command;
use semgeonav_core::geometry::Pose2;

use serde::{Deserialize, Serialize};

use crate::sim::oracle::OracleConfig;
use crate::sim::render::RenderConfig;
use crate::sim::robot::{Robot, RobotConfig};
use crate::sim::world::World;

/// Below this speed (m/s) a robot that declared its goal is at rest.
pub const REST_MPS: f64 = 0.02;
/// Below this turn rate (rad/s) a robot that declared its goal is at rest.
pub const REST_RADPS: f64 = 0.05;
/// A declared episode ends this long after the declaration even if the robot still moves.
pub const SETTLE_S: f64 = 2.0;

/// The settings of an episode, simulated ([`crate::eval`]) or in real time
/// ([`crate::sim::endpoint`]): rates, goal tolerance, time limit, renderer, robot, oracle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Depth frame rate, Hz.
    pub camera_hz: f64,
    /// Candidate rate, Hz.
    pub semantic_hz: f64,
    /// Goal tolerance, metres.
    pub goal_tolerance_m: f64,
    /// Time limit, seconds.
    pub time_limit_s: f64,
    /// Robot substeps per frame.
    pub substeps: usize,
    /// Renderer.
    pub render: RenderConfig,
    /// Robot.
    pub robot: RobotConfig,
    /// Oracle candidates.
    pub oracle: OracleConfig,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            camera_hz: 30.0,
            semantic_hz: 4.0,
            goal_tolerance_m: 0.5,
            time_limit_s: 60.0,
            substeps: 2,
            render: RenderConfig::default(),
            robot: RobotConfig::default(),
            oracle: OracleConfig::default(),
        }
    }
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The navigation declared its goal reached and the robot came to rest within the goal
    /// tolerance.
    Goal,
    /// The navigation declared its goal reached and the robot came to rest outside the
    /// tolerance.
    StoppedShort,
    /// The time limit passed.
    TimeLimit,
    /// The footprint overlapped an obstacle or a wall.
    Collision,
}

/// The robot of one episode in `world`, and its bookkeeping.
#[derive(Debug, Clone)]
pub struct Episode<'w> {
    world: &'w World,
    robot: Robot,
    goal_tolerance_m: f64,
    time_limit_s: f64,
    substeps: usize,
    clearance_m: f64,
    min_clearance_m: f64,
    path: Vec<Pose2>,
    end: Option<End>,
    declared_s: Option<f64>,
    reached_s: Option<f64>,
}

impl<'w> Episode<'w> {
    /// The robot at rest at `world`'s start, time 0, with `cfg`'s robot, goal tolerance, time
    /// limit and substeps.
    pub fn new(world: &'w World, cfg: &EvalConfig) -> Self {
        let robot = Robot::new(cfg.robot.clone(), world.start);
        let clearance_m = world.clearance(&robot.footprint());
        Self {
            world,
            goal_tolerance_m: cfg.goal_tolerance_m,
            time_limit_s: cfg.time_limit_s,
            substeps: cfg.substeps.max(1),
            clearance_m,
            min_clearance_m: clearance_m,
            path: vec![robot.pose()],
            end: None,
            declared_s: None,
            reached_s: None,
            robot,
        }
        .noting_the_tolerance()
    }

    fn noting_the_tolerance(mut self) -> Self {
        self.note_tolerance();
        self
    }

    fn note_tolerance(&mut self) {
        if self.reached_s.is_none() && self.goal_distance_m() <= self.goal_tolerance_m {
            self.reached_s = Some(self.robot.time());
        }
    }

    /// The navigation declares its goal reached now (the first declaration counts).
    pub fn declare(&mut self) {
        if self.end.is_none() && self.declared_s.is_none() {
            self.declared_s = Some(self.robot.time());
        }
    }

    /// When the navigation declared its goal reached, seconds.
    pub fn declared_s(&self) -> Option<f64> {
        self.declared_s
    }

    /// When the robot centre first came within the goal tolerance, seconds.
    pub fn reached_s(&self) -> Option<f64> {
        self.reached_s
    }

    /// The simulated robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.robot.time()
    }

    /// Distance from the robot centre to the goal position, metres.
    pub fn goal_distance_m(&self) -> f64 {
        (self.robot.pose().position() - self.world.goal.position()).norm()
    }

    /// Robot centre in the goal's frame, metres: (ahead of the goal along its heading, to
    /// its left). Tells an overshoot or a stop short on the way from a stop beside the goal.
    pub fn goal_offset_m(&self) -> (f64, f64) {
        let p = self.world.goal.to_local(self.robot.pose().position());
        (p.x, p.y)
    }

    /// Ends a declared episode once the robot is at rest (or [`SETTLE_S`] after the
    /// declaration), at the goal or short of it; else ends it at the time limit. Returns how
    /// the episode ended, if it has.
    pub fn check_end(&mut self) -> Option<End> {
        if self.end.is_none() {
            let t = self.robot.time();
            if let Some(declared) = self.declared_s {
                let v = self.robot.velocity();
                let at_rest = v.v.abs() < REST_MPS && v.w.abs() < REST_RADPS;
                if at_rest || t - declared >= SETTLE_S {
                    self.end = Some(if self.goal_distance_m() <= self.goal_tolerance_m {
                        End::Goal
                    } else {
                        End::StoppedShort
                    });
                }
            } else if t >= self.time_limit_s {
                self.end = Some(End::TimeLimit);
            }
        }
        self.end
    }

    /// A velocity command received now ([`Robot::command`]).
    pub fn command(&mut self, command: Command) {
        self.robot.command(command);
    }

    /// Advances the robot by `dt` seconds in `substeps` steps, stopping at the first one that
    /// collides; updates the clearance, the minimum clearance and the path. Returns how the
    /// episode ended, if it has (without moving once it has).
    pub fn step(&mut self, dt: f64) -> Option<End> {
        if self.end.is_some() {
            return self.end;
        }
        for _ in 0..self.substeps {
            self.robot.step(dt / self.substeps as f64);
            if self.world.collides(&self.robot.footprint()) {
                self.end = Some(End::Collision);
                break;
            }
        }
        self.clearance_m = self.world.clearance(&self.robot.footprint());
        self.min_clearance_m = self.min_clearance_m.min(self.clearance_m);
        self.path.push(self.robot.pose());
        self.note_tolerance();
        self.end
    }

    /// How the episode ended, if it has.
    pub fn end(&self) -> Option<End> {
        self.end
    }

    /// Declared, and at rest within the goal tolerance.
    pub fn success(&self) -> bool {
        self.end == Some(End::Goal)
    }

    /// Declared, and at rest outside the goal tolerance.
    pub fn stopped_short(&self) -> bool {
        self.end == Some(End::StoppedShort)
    }

    /// Entered the goal tolerance but never declared the goal reached.
    pub fn passed(&self) -> bool {
        self.reached_s.is_some() && self.declared_s.is_none()
    }

    /// Ended by a collision.
    pub fn collided(&self) -> bool {
        self.end == Some(End::Collision)
    }

    /// Ended by the time limit.
    pub fn timed_out(&self) -> bool {
        self.end == Some(End::TimeLimit)
    }

    /// The footprint's clearance now, metres.
    pub fn clearance_m(&self) -> f64 {
        self.clearance_m
    }

    /// The smallest footprint clearance so far, metres.
    pub fn min_clearance_m(&self) -> f64 {
        self.min_clearance_m
    }

    /// Distance walked, metres.
    pub fn path_length_m(&self) -> f64 {
        self.robot.odometer_m()
    }

    /// The robot poses: the start, then one per step.
    pub fn path(&self) -> &[Pose2] {
        &self.path
    }

    /// The robot poses, taken out of the episode.
    pub fn into_path(self) -> Vec<Pose2> {
        self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::robot::RobotConfig;

    /// A 5 m x 4 m room, start at the origin heading +x; `extra` adds the goal and obstacles.
    fn world(extra: &str) -> World {
        let text = format!(
            "name = \"episode\"\n[start]\nx = 0.0\ny = 0.0\nyaw = 0.0\n\
             [bounds]\nmin = [-1.0, -2.0]\nmax = [4.0, 2.0]\n{extra}"
        );
        World::from_toml_str(&text, "episode.toml").unwrap()
    }

    /// Instant response, so the robot walks exactly at the commanded speed.
    fn cfg(goal_tolerance_m: f64, time_limit_s: f64) -> EvalConfig {
        EvalConfig {
            goal_tolerance_m,
            time_limit_s,
            substeps: 2,
            robot: RobotConfig {
                tau_v_s: 1e-9,
                tau_w_s: 1e-9,
                ..RobotConfig::default()
            },
            ..EvalConfig::default()
        }
    }

    const AHEAD: Command = Command { v: 0.4, w: 0.0 };

    /// Runs frames of 0.25 s (two substeps of 0.125 s, exact in binary) driving `command`
    /// until the end; returns the end and the number of steps.
    fn drive(e: &mut Episode<'_>, command: Command) -> (End, usize) {
        drive_declaring(e, command, -1.0)
    }

    /// As [`drive`], declaring the goal reached (and stopping) once within `declare_m` of it.
    fn drive_declaring(e: &mut Episode<'_>, command: Command, declare_m: f64) -> (End, usize) {
        let mut steps = 0;
        loop {
            if let Some(end) = e.check_end() {
                return (end, steps);
            }
            if e.goal_distance_m() <= declare_m {
                e.declare();
            }
            e.command(if e.declared_s().is_some() {
                Command::STOP
            } else {
                command
            });
            steps += 1;
            if let Some(end) = e.step(0.25) {
                return (end, steps);
            }
        }
    }

    #[test]
    fn a_straight_drive_declared_at_the_goal_succeeds_once_at_rest() {
        // 0.1 m per frame; the goal at x = 1.45 is within 0.5 m from x = 0.95 (frame 10),
        // and declared within 0.45 m from x = 1.0 (after frame 10): one more frame stops
        // the instant-response robot, the next check ends the episode.
        let w = world("[goal]\nx = 1.45\ny = 0.0\nyaw = 0.0\n");
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        // Tail 0.35 m from the rear wall at x = -1.
        assert!((e.min_clearance_m() - 0.65).abs() < 1e-12);
        assert_eq!(drive_declaring(&mut e, AHEAD, 0.45 + 1e-9), (End::Goal, 11));
        assert!(e.success() && !e.collided() && !e.timed_out() && !e.passed());
        assert_eq!(e.reached_s(), Some(2.5));
        assert_eq!(e.declared_s(), Some(2.5));
        assert_eq!(e.time_s(), 2.75);
        assert!((e.path_length_m() - 1.0).abs() < 1e-12);
        assert!((e.goal_distance_m() - 0.45).abs() < 1e-12);
        // 0.45 m before the goal along its heading, on its line.
        let (ahead, left) = e.goal_offset_m();
        assert!((ahead + 0.45).abs() < 1e-12 && left.abs() < 1e-12);
        assert_eq!(e.path().len(), 12);
        assert!((e.path()[10].x - 1.0).abs() < 1e-12 && e.path()[10].y == 0.0);
        // The rear wall stays the nearest thing: the tail at x = 0.65 is 1.65 m from it.
        assert!((e.min_clearance_m() - 0.65).abs() < 1e-12);
        assert!((e.clearance_m() - 1.65).abs() < 1e-12);
        // Ended: no more moving.
        assert_eq!(e.step(0.25), Some(End::Goal));
        assert_eq!(e.time_s(), 2.75);
    }

    #[test]
    fn the_goal_offset_is_in_the_goals_own_frame() {
        // A goal at (1.45, 0.3) facing back along -x. Declared within 0.6 m: at x = 1.0
        // (after frame 10) it is sqrt(0.45^2 + 0.3^2) = 0.541 m away, at x = 0.9 0.626 m.
        // From the goal, the robot at (1.0, 0) is 0.45 m ahead (its heading points at the
        // robot) and 0.3 m to its left (the goal's left is -y).
        let w = world("[goal]\nx = 1.45\ny = 0.3\nyaw = 3.141592653589793\n");
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        let (end, _) = drive_declaring(&mut e, AHEAD, 0.6);
        assert_eq!(end, End::StoppedShort);
        let (ahead, left) = e.goal_offset_m();
        assert!((ahead - 0.45).abs() < 1e-12, "{ahead}");
        assert!((left - 0.3).abs() < 1e-12, "{left}");
    }

    #[test]
    fn driving_through_the_goal_without_declaring_is_passed_and_declaring_early_is_short() {
        let w = world("[goal]\nx = 1.45\ny = 0.0\nyaw = 0.0\n");
        // Never declared: through the tolerance (2.5 s) and on into the wall at x = 4.
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        let (end, _) = drive(&mut e, AHEAD);
        assert_eq!(end, End::Collision);
        assert!(e.passed() && !e.success() && !e.stopped_short());
        assert_eq!(e.reached_s(), Some(2.5));
        // Declared 1.45 m out (at the start): at rest at once, short of the goal.
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        assert_eq!(drive_declaring(&mut e, AHEAD, 2.0), (End::StoppedShort, 1));
        assert!(e.stopped_short() && !e.passed() && e.reached_s().is_none());
        // A robot that keeps moving after its declaration ends SETTLE_S later.
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        e.command(AHEAD);
        e.step(0.25);
        e.declare();
        let mut steps = 0;
        while e.check_end().is_none() {
            e.command(AHEAD);
            e.step(0.25);
            steps += 1;
        }
        assert_eq!(steps, 8);
        assert_eq!(e.end(), Some(End::StoppedShort));
        assert_eq!(e.declared_s(), Some(0.25));
    }

    #[test]
    fn a_collision_ends_the_episode_in_the_substep_that_hits() {
        // A box face at x = 1.88: the nose (x + 0.35) hits it at x = 1.55, the first
        // substep of frame 16 (0.05 m per substep), so at 31 x 0.125 s.
        let w = world(
            "[goal]\nx = 3.5\ny = 0.0\nyaw = 0.0\n\
             [[obstacle]]\nkind = \"box\"\ncenter = [2.0, 0.0]\nsize = [0.24, 1.0]\n\
             yaw = 0.0\nheight = 1.0\n",
        );
        let mut e = Episode::new(&w, &cfg(0.2, 60.0));
        assert_eq!(drive(&mut e, AHEAD), (End::Collision, 16));
        assert!(e.collided() && !e.success() && !e.timed_out());
        assert_eq!(e.time_s(), 3.875);
        assert!((e.path_length_m() - 1.55).abs() < 1e-12);
        assert_eq!(e.path().len(), 17);
        assert_eq!(e.min_clearance_m(), 0.0);
        assert_eq!(e.check_end(), Some(End::Collision));
    }

    #[test]
    fn the_time_limit_ends_a_standing_robot() {
        let w = world("[goal]\nx = 3.0\ny = 0.0\nyaw = 0.0\n");
        let mut e = Episode::new(&w, &cfg(0.5, 1.0));
        assert_eq!(drive(&mut e, Command::STOP), (End::TimeLimit, 4));
        assert!(e.timed_out() && !e.success() && !e.collided());
        assert_eq!(e.time_s(), 1.0);
        assert_eq!(e.path_length_m(), 0.0);
        assert_eq!(e.path().len(), 5);
        assert!((e.min_clearance_m() - 0.65).abs() < 1e-12);
    }

    #[test]
    fn a_declaration_wins_over_the_time_limit() {
        let w = world("[goal]\nx = 0.3\ny = 0.0\nyaw = 0.0\n");
        let mut e = Episode::new(&w, &cfg(0.5, 0.0));
        assert_eq!(e.reached_s(), Some(0.0));
        e.declare();
        assert_eq!(e.check_end(), Some(End::Goal));
        assert_eq!(e.path().len(), 1);
        // Undeclared, the same start is only passed, at the time limit.
        let mut e = Episode::new(&w, &cfg(0.5, 0.0));
        assert_eq!(e.check_end(), Some(End::TimeLimit));
        assert!(e.passed());
    }
}
