//! One episode's bookkeeping, the same in simulated time ([`crate::eval::run_episode`]) and
//! in real time ([`crate::sim::run`]): the simulated robot in its world, the end conditions
//! and what is measured on the way.
//!
//! The caller's loop, once per camera frame:
//!
//! 1. [`Episode::check_end`]: the goal (robot centre within `goal_tolerance_m` of the goal
//!    position), else the time limit (`time >= time_limit_s`);
//! 2. [`Episode::command`]: the velocity command (a Move), whenever one arrives;
//! 3. [`Episode::step`]: the robot advances by the frame's `dt` in `substeps` equal steps,
//!    with a collision check (footprint overlapping an obstacle or a wall) after each; then
//!    the clearance, the minimum clearance and the path are updated.
//!
//! An ended episode does not move any more. The keys come from [`EvalConfig`]:
//!
//! | key | default | what |
//! |---|---|---|
//! | `goal_tolerance_m` | 0.5 | reached when the robot centre is this close to the goal |
//! | `time_limit_s` | 60 | the episode ends at this simulated time |
//! | `substeps` | 2 | robot integration steps per frame (at least 1) |
//! | `robot` | `RobotConfig::default()` | kinematics and footprint |

use semgeonav_core::control::Command;
use semgeonav_core::geometry::Pose2;

use crate::eval::EvalConfig;
use crate::robot::Robot;
use crate::world::World;

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The robot centre came within the goal tolerance.
    Goal,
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
            robot,
        }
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

    /// Ends the episode at the goal or at the time limit (the goal first); returns how the
    /// episode ended, if it has.
    pub fn check_end(&mut self) -> Option<End> {
        if self.end.is_none() {
            if self.goal_distance_m() <= self.goal_tolerance_m {
                self.end = Some(End::Goal);
            } else if self.robot.time() >= self.time_limit_s {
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
        self.end
    }

    /// How the episode ended, if it has.
    pub fn end(&self) -> Option<End> {
        self.end
    }

    /// Ended at the goal.
    pub fn success(&self) -> bool {
        self.end == Some(End::Goal)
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
    use crate::robot::RobotConfig;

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
        let mut steps = 0;
        loop {
            if let Some(end) = e.check_end() {
                return (end, steps);
            }
            e.command(command);
            steps += 1;
            if let Some(end) = e.step(0.25) {
                return (end, steps);
            }
        }
    }

    #[test]
    fn a_straight_drive_reaches_the_goal() {
        // 0.1 m per frame; the goal at x = 1.45 is within 0.5 m from x = 0.95: after frame 10.
        let w = world("[goal]\nx = 1.45\ny = 0.0\nyaw = 0.0\n");
        let mut e = Episode::new(&w, &cfg(0.5, 60.0));
        // Tail 0.35 m from the rear wall at x = -1.
        assert!((e.min_clearance_m() - 0.65).abs() < 1e-12);
        assert_eq!(drive(&mut e, AHEAD), (End::Goal, 10));
        assert!(e.success() && !e.collided() && !e.timed_out());
        assert_eq!(e.time_s(), 2.5);
        assert!((e.path_length_m() - 1.0).abs() < 1e-12);
        assert!((e.goal_distance_m() - 0.45).abs() < 1e-12);
        assert_eq!(e.path().len(), 11);
        assert!((e.path()[10].x - 1.0).abs() < 1e-12 && e.path()[10].y == 0.0);
        // The rear wall stays the nearest thing: the tail at x = 0.65 is 1.65 m from it.
        assert!((e.min_clearance_m() - 0.65).abs() < 1e-12);
        assert!((e.clearance_m() - 1.65).abs() < 1e-12);
        // Ended: no more moving.
        assert_eq!(e.step(0.25), Some(End::Goal));
        assert_eq!(e.time_s(), 2.5);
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
    fn the_goal_wins_over_the_time_limit() {
        let w = world("[goal]\nx = 0.3\ny = 0.0\nyaw = 0.0\n");
        let mut e = Episode::new(&w, &cfg(0.5, 0.0));
        assert_eq!(e.check_end(), Some(End::Goal));
        assert_eq!(e.path().len(), 1);
    }
}
