//! Go2-like robot kinematics: a unicycle with velocity limits, a first-order response lag
//! and the sport-mode Move behaviour of keeping the last command for about a second.
//!
//! # Configuration
//! | key | default | why |
//! |---|---|---|
//! | `max_v_mps` | 0.4 | the paper's forward limit |
//! | `max_w_radps` | 0.8 | the paper's yaw-rate limit |
//! | `tau_v_s` | 0.20 | forward response time constant of the Go2's gait controller |
//! | `tau_w_s` | 0.12 | yaw response time constant |
//! | `command_timeout_s` | 1.0 | a Move does not latch: the Go2 stops about 1 s after the last one |
//! | `length_m`, `width_m` | 0.70, 0.31 | footprint used for collisions (`GO2_LENGTH_M`, `GO2_WIDTH_M` of the core) |

use semgeonav_core::control::Command;
use semgeonav_core::geometry::{Pose2, wrap_angle};
use serde::{Deserialize, Serialize};

use semgeonav_core::planner::footprint::{GO2_LENGTH_M, GO2_WIDTH_M};

use crate::sim::world::Rect;

/// Robot settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Forward speed limit, m/s.
    pub max_v_mps: f64,
    /// Yaw-rate limit, rad/s.
    pub max_w_radps: f64,
    /// Forward time constant, seconds.
    pub tau_v_s: f64,
    /// Yaw time constant, seconds.
    pub tau_w_s: f64,
    /// Time after the last command at which the robot stops, seconds.
    pub command_timeout_s: f64,
    /// Footprint length, metres.
    pub length_m: f64,
    /// Footprint width, metres.
    pub width_m: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            max_v_mps: 0.4,
            max_w_radps: 0.8,
            tau_v_s: 0.20,
            tau_w_s: 0.12,
            command_timeout_s: 1.0,
            length_m: GO2_LENGTH_M,
            width_m: GO2_WIDTH_M,
        }
    }
}

/// The simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    config: RobotConfig,
    pose: Pose2,
    v: f64,
    w: f64,
    command: Command,
    command_time: Option<f64>,
    time: f64,
    odometer_m: f64,
}

impl Robot {
    /// A robot at rest at `pose`, time 0.
    pub fn new(config: RobotConfig, pose: Pose2) -> Self {
        Self {
            config,
            pose,
            v: 0.0,
            w: 0.0,
            command: Command::STOP,
            command_time: None,
            time: 0.0,
            odometer_m: 0.0,
        }
    }

    /// Current pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Current (v, w).
    pub fn velocity(&self) -> Command {
        Command {
            v: self.v,
            w: self.w,
        }
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Distance walked, metres.
    pub fn odometer_m(&self) -> f64 {
        self.odometer_m
    }

    /// The footprint at the current pose.
    pub fn footprint(&self) -> Rect {
        Rect::footprint(&self.pose, self.config.length_m, self.config.width_m)
    }

    /// A velocity command (a Move), received now. Non-finite parts are taken as 0.
    pub fn command(&mut self, cmd: Command) {
        let clean = |x: f64| if x.is_finite() { x } else { 0.0 };
        self.command = Command {
            v: clean(cmd.v),
            w: clean(cmd.w),
        };
        self.command_time = Some(self.time);
    }

    /// The command the robot is following now (zero after the timeout).
    pub fn active_command(&self) -> Command {
        match self.command_time {
            Some(t) if self.time - t <= self.config.command_timeout_s => self.command,
            _ => Command::STOP,
        }
    }

    /// Advances by `dt` seconds: lag toward the active command within the limits, then exact
    /// unicycle integration (arc) of the pose.
    pub fn step(&mut self, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let target = self.active_command();
        let cfg = &self.config;
        let tv = target.v.clamp(-cfg.max_v_mps, cfg.max_v_mps);
        let tw = target.w.clamp(-cfg.max_w_radps, cfg.max_w_radps);
        self.v += (tv - self.v) * (1.0 - (-dt / cfg.tau_v_s.max(1e-6)).exp());
        self.w += (tw - self.w) * (1.0 - (-dt / cfg.tau_w_s.max(1e-6)).exp());
        let (v, w) = (self.v, self.w);
        let yaw = self.pose.yaw;
        let (dx, dy) = if w.abs() < 1e-9 {
            (v * dt * yaw.cos(), v * dt * yaw.sin())
        } else {
            let r = v / w;
            let yaw1 = yaw + w * dt;
            (r * (yaw1.sin() - yaw.sin()), -r * (yaw1.cos() - yaw.cos()))
        };
        self.pose = Pose2::new(self.pose.x + dx, self.pose.y + dy, wrap_angle(yaw + w * dt));
        self.odometer_m += (v * dt).abs();
        self.time += dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_lag_and_limits() {
        let mut r = Robot::new(RobotConfig::default(), Pose2::default());
        r.command(Command { v: 1.0, w: 0.0 });
        r.step(0.2);
        // One time constant: 1 - e^-1 of the limited target 0.4.
        assert!((r.velocity().v - 0.4 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        for _ in 0..50 {
            r.command(Command { v: 1.0, w: 0.0 });
            r.step(0.02);
        }
        assert!((r.velocity().v - 0.4).abs() < 1e-3);
    }

    #[test]
    fn straight_and_arc_integration() {
        let mut r = Robot::new(
            RobotConfig {
                tau_v_s: 1e-9,
                tau_w_s: 1e-9,
                ..RobotConfig::default()
            },
            Pose2::default(),
        );
        r.command(Command { v: 0.4, w: 0.0 });
        r.step(0.5);
        assert!((r.pose().x - 0.2).abs() < 1e-9 && r.pose().y.abs() < 1e-12);
        // Quarter circle of radius 0.5 at v = 0.4, w = 0.8 in pi / 1.6 s.
        let mut r = Robot::new(
            RobotConfig {
                tau_v_s: 1e-9,
                tau_w_s: 1e-9,
                ..RobotConfig::default()
            },
            Pose2::default(),
        );
        r.command(Command { v: 0.4, w: 0.8 });
        r.step(std::f64::consts::PI / 1.6);
        let p = r.pose();
        assert!(
            (p.x - 0.5).abs() < 1e-9 && (p.y - 0.5).abs() < 1e-9,
            "{p:?}"
        );
        assert!((p.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn command_times_out_after_a_second() {
        let mut r = Robot::new(RobotConfig::default(), Pose2::default());
        r.command(Command { v: 0.3, w: 0.1 });
        for _ in 0..45 {
            r.step(0.02);
        }
        assert_eq!(r.active_command(), Command { v: 0.3, w: 0.1 });
        for _ in 0..10 {
            r.step(0.02);
        }
        assert_eq!(r.active_command(), Command::STOP);
        for _ in 0..100 {
            r.step(0.02);
        }
        assert!(r.velocity().v.abs() < 1e-3);
        r.command(Command {
            v: f64::NAN,
            w: 0.2,
        });
        assert_eq!(r.active_command().v, 0.0);
    }
}
