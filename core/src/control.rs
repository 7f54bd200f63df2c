//! Waypoint -> (v, w) with NoMaD's PD rule, then hard bounds.
//!
//! NoMaD's deployment controller (visualnav-transformer `pd_controller`), for a waypoint
//! `(dx, dy)` in the robot frame:
//!
//! ```text
//! |dx| < eps:  v = 0,        w = sign(dy) * pi / (2 DT)
//! otherwise:   v = dx / DT,  w = atan(dy / dx) / DT
//! v clipped to [0, max_v], w to [-max_w, max_w]
//! ```
//!
//! One deliberate change: the turn-in-place branch is taken for every `dx < eps`, not only
//! `|dx| < eps`. Upstream's `atan(dy / dx)` flips the turn direction for a waypoint just
//! behind the robot (dx = -0.003 m, dy > 0 turns right at full rate), which made the command
//! chatter between +max_w and -max_w when emergency mode holds waypoints at x = 0 and
//! refinement nudges them back. Waypoints ahead are controlled exactly as upstream. The bounds never exceed the paper's
//! 0.4 m/s and 0.8 rad/s ([`HARD_MAX_V`], [`HARD_MAX_W`]), whatever the configuration, and a
//! NaN or infinite waypoint gives (0, 0).
//!
//! # Configuration (`[control]`)
//! | key | default | why |
//! |---|---|---|
//! | `dt_s` | 0.25 | NoMaD's DT = 1 / RATE with RATE = 4 Hz |
//! | `max_v_mps` | 0.4 | the paper's bound; at most [`HARD_MAX_V`] |
//! | `max_w_radps` | 0.8 | the paper's bound; at most [`HARD_MAX_W`] |
//! | `waypoint_index` | 2 | NoMaD tracks waypoint index 2 (0-based) of the chosen trajectory |
//! | `eps` | 1e-8 | NoMaD's EPS |

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::error::ConfigError;

/// Largest forward speed ever commanded, m/s.
pub const HARD_MAX_V: f64 = 0.4;
/// Largest yaw rate ever commanded, rad/s.
pub const HARD_MAX_W: f64 = 0.8;

/// A velocity command: forward speed v (m/s) and yaw rate w (rad/s, positive = left).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Command {
    /// Forward speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
}

impl Command {
    /// The stop command (0, 0).
    pub const STOP: Command = Command { v: 0.0, w: 0.0 };
}

/// Controller settings (TOML section `[control]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlConfig {
    /// DT, seconds.
    pub dt_s: f64,
    /// Forward speed limit, m/s.
    pub max_v_mps: f64,
    /// Yaw rate limit, rad/s.
    pub max_w_radps: f64,
    /// Index of the tracked waypoint (clamped to the trajectory length).
    pub waypoint_index: usize,
    /// |dx| below which the robot turns in place.
    pub eps: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.25,
            max_v_mps: HARD_MAX_V,
            max_w_radps: HARD_MAX_W,
            waypoint_index: 2,
            eps: 1e-8,
        }
    }
}

impl ControlConfig {
    /// Checks DT and that the limits stay within the hard bounds.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.dt_s.is_finite() && self.dt_s > 0.0) {
            return Err(ConfigError::new("control.dt_s", "must be positive"));
        }
        if !(self.max_v_mps.is_finite() && (0.0..=HARD_MAX_V).contains(&self.max_v_mps)) {
            return Err(ConfigError::new(
                "control.max_v_mps",
                format!("must be in [0, {HARD_MAX_V}]"),
            ));
        }
        if !(self.max_w_radps.is_finite() && (0.0..=HARD_MAX_W).contains(&self.max_w_radps)) {
            return Err(ConfigError::new(
                "control.max_w_radps",
                format!("must be in [0, {HARD_MAX_W}]"),
            ));
        }
        if !(self.eps.is_finite() && self.eps >= 0.0) {
            return Err(ConfigError::new("control.eps", "must be non-negative"));
        }
        Ok(())
    }
}

/// numpy's `sign`: 0 for 0.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Clamps a command to the configured and hard bounds; NaN or infinite parts become 0.
pub fn bound(cmd: Command, cfg: &ControlConfig) -> Command {
    let max_v = cfg.max_v_mps.clamp(0.0, HARD_MAX_V);
    let max_w = cfg.max_w_radps.clamp(0.0, HARD_MAX_W);
    if !(cmd.v.is_finite() && cmd.w.is_finite()) {
        return Command::STOP;
    }
    Command {
        v: cmd.v.clamp(0.0, max_v),
        w: cmd.w.clamp(-max_w, max_w),
    }
}

/// NoMaD's PD rule for `waypoint`, bounded.
pub fn pd_control(waypoint: Vec2, cfg: &ControlConfig) -> Command {
    let (dx, dy) = (waypoint.x, waypoint.y);
    if !(dx.is_finite() && dy.is_finite()) {
        return Command::STOP;
    }
    let raw = if dx < cfg.eps {
        Command {
            v: 0.0,
            w: sign(dy) * std::f64::consts::PI / (2.0 * cfg.dt_s),
        }
    } else {
        Command {
            v: dx / cfg.dt_s,
            w: (dy / dx).atan() / cfg.dt_s,
        }
    };
    bound(raw, cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pd_rule_of_known_waypoints() {
        let cfg = ControlConfig::default();
        // (0.05, 0.02): v = 0.2, w = atan(0.4) / 0.25 = 1.5232... -> clipped 0.8.
        let c = pd_control(Vec2::new(0.05, 0.02), &cfg);
        assert!((c.v - 0.2).abs() < 1e-12);
        assert_eq!(c.w, 0.8);
        // (0.05, -0.005): w = atan(-0.1) / 0.25 = -0.398674...
        let c = pd_control(Vec2::new(0.05, -0.005), &cfg);
        assert!((c.w - (-0.1f64).atan() / 0.25).abs() < 1e-12);
        assert!((c.w + 0.398_674_609_964_648).abs() < 1e-9);
        // Far waypoint: v clipped to 0.4.
        assert_eq!(
            pd_control(Vec2::new(1.0, 0.0), &cfg),
            Command { v: 0.4, w: 0.0 }
        );
        // Behind: v = 0 and a turn toward the waypoint's side (upstream would turn away).
        assert_eq!(pd_control(Vec2::new(-0.1, 0.0), &cfg).v, 0.0);
        assert_eq!(
            pd_control(Vec2::new(-0.003, 0.2), &cfg),
            Command { v: 0.0, w: 0.8 }
        );
        assert_eq!(pd_control(Vec2::new(-0.003, -0.2), &cfg).w, -0.8);
        // dx = 0: turn in place toward dy, none when dy = 0.
        assert_eq!(
            pd_control(Vec2::new(0.0, -0.3), &cfg),
            Command { v: 0.0, w: -0.8 }
        );
        assert_eq!(pd_control(Vec2::new(0.0, 0.0), &cfg), Command::STOP);
    }

    #[test]
    fn non_finite_input_stops() {
        let cfg = ControlConfig::default();
        for w in [
            Vec2::new(f64::NAN, 0.0),
            Vec2::new(0.1, f64::INFINITY),
            Vec2::new(f64::NEG_INFINITY, f64::NAN),
        ] {
            assert_eq!(pd_control(w, &cfg), Command::STOP);
        }
        assert_eq!(
            bound(
                Command {
                    v: f64::NAN,
                    w: 0.3
                },
                &cfg
            ),
            Command::STOP
        );
    }

    #[test]
    fn configured_limits_cannot_exceed_hard_bounds() {
        let mut cfg = ControlConfig::default();
        assert!(cfg.validate().is_ok());
        cfg.max_v_mps = 0.5;
        assert_eq!(cfg.validate().unwrap_err().key, "control.max_v_mps");
        // Even unvalidated, the output is clamped to the hard bounds.
        let c = bound(Command { v: 3.0, w: -9.0 }, &cfg);
        assert_eq!(c, Command { v: 0.4, w: -0.8 });
    }
}
