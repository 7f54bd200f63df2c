//! Temporal smoothing of the selected waypoint (paper eq. 15) and command increment limits.
//!
//! `w^_t = beta w^_{t-1} + (1 - beta) w_t`. In emergency mode, and for `emergency_hold_s`
//! after it, the lateral component is smoothed with the stronger `emergency_beta` (the
//! paper's "temporally smoothed over a short horizon"), while the forward component follows
//! a decrease at once: smoothing never delays braking. Every effect of emergency mode, here
//! and elsewhere, is listed in [`super::emergency`].
//!
//! After the controller, each step's change of (v, w) is limited: v may rise by at most
//! `max_dv_up` and fall by at most `max_dv_down` per step, w may change by at most `max_dw`.
//!
//! # Configuration (`[smoothing]`)
//! | key | default | why |
//! |---|---|---|
//! | `beta` | 0.6 | time constant of about 2 frames (65 ms) at 30 Hz: removes frame-to-frame jitter, adds little lag |
//! | `emergency_beta` | 0.85 | about 6 frames (0.2 s) on the lateral component while avoiding |
//! | `emergency_hold_s` | 0.5 | keeps the emergency smoothing briefly after the trigger clears, against on/off chatter |
//! | `max_dv_up` | 0.04 | m/s per step: 1.2 m/s^2 at 30 Hz, 0 -> 0.4 m/s in 0.33 s |
//! | `max_dv_down` | 0.4 | m/s per step: braking from full speed in one step |
//! | `max_dw` | 0.1 | rad/s per step: 3 rad/s^2 at 30 Hz, 0 -> 0.8 rad/s in 0.27 s |

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::control::Command;
use crate::error::ConfigError;

/// Smoothing settings (TOML section `[smoothing]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SmoothingConfig {
    /// beta in [0, 1).
    pub beta: f64,
    /// beta for the lateral component in and just after emergency mode, [0, 1).
    pub emergency_beta: f64,
    /// How long the emergency smoothing outlasts the emergency, seconds.
    pub emergency_hold_s: f64,
    /// Largest increase of v per step, m/s.
    pub max_dv_up: f64,
    /// Largest decrease of v per step, m/s.
    pub max_dv_down: f64,
    /// Largest change of w per step, rad/s.
    pub max_dw: f64,
}

impl Default for SmoothingConfig {
    fn default() -> Self {
        Self {
            beta: 0.6,
            emergency_beta: 0.85,
            emergency_hold_s: 0.5,
            max_dv_up: 0.04,
            max_dv_down: 0.4,
            max_dw: 0.1,
        }
    }
}

impl SmoothingConfig {
    /// Checks the factors and limits; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (n, v) in [("beta", self.beta), ("emergency_beta", self.emergency_beta)] {
            if !(0.0..1.0).contains(&v) {
                return Err(ConfigError::new(
                    format!("smoothing.{n}"),
                    "must be in [0, 1)",
                ));
            }
        }
        ConfigError::require_non_negative(
            "smoothing",
            &[
                ("emergency_hold_s", self.emergency_hold_s),
                ("max_dv_up", self.max_dv_up),
                ("max_dv_down", self.max_dv_down),
                ("max_dw", self.max_dw),
            ],
        )
    }
}

/// State of the smoothing filter and the increment limiter. A new or reset smoother limits
/// increments from a standing start (the previous command is taken as (0, 0)).
#[derive(Debug, Clone, PartialEq)]
pub struct Smoother {
    waypoint: Option<Vec2>,
    command: Option<Command>,
    emergency_until: Option<f64>,
}

impl Default for Smoother {
    fn default() -> Self {
        Self {
            waypoint: None,
            command: Some(Command::STOP),
            emergency_until: None,
        }
    }
}

impl Smoother {
    /// Forgets the history.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Eq. 15: smooths the selected waypoint `w` at time `stamp_s` (with the emergency
    /// handling of the module docs).
    pub fn smooth_waypoint(
        &mut self,
        w: Vec2,
        emergency: bool,
        stamp_s: f64,
        cfg: &SmoothingConfig,
    ) -> Vec2 {
        if emergency {
            self.emergency_until = Some(stamp_s + cfg.emergency_hold_s);
        }
        let holding = emergency || self.emergency_until.is_some_and(|t| stamp_s <= t);
        let out = match self.waypoint {
            None => w,
            Some(prev) => {
                let mut s = cfg.beta * prev + (1.0 - cfg.beta) * w;
                if holding {
                    s.y = cfg.emergency_beta * prev.y + (1.0 - cfg.emergency_beta) * w.y;
                    if emergency {
                        s.x = s.x.min(w.x);
                    }
                }
                s
            }
        };
        let out = if out.x.is_finite() && out.y.is_finite() {
            out
        } else {
            w
        };
        self.waypoint = Some(out);
        out
    }

    /// Limits the change of the command from the previous one.
    pub fn limit_increments(&mut self, cmd: Command, cfg: &SmoothingConfig) -> Command {
        let out = match self.command {
            None => cmd,
            Some(prev) => Command {
                v: cmd
                    .v
                    .clamp(prev.v - cfg.max_dv_down, prev.v + cfg.max_dv_up),
                w: cmd.w.clamp(prev.w - cfg.max_dw, prev.w + cfg.max_dw),
            },
        };
        self.command = Some(out);
        out
    }

    /// Records the command actually sent when smoothing was bypassed.
    pub fn record(&mut self, cmd: Command) {
        self.command = Some(cmd);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq15_exponential_smoothing_of_known_sequence() {
        let cfg = SmoothingConfig {
            beta: 0.5,
            ..SmoothingConfig::default()
        };
        let mut s = Smoother::default();
        // First sample passes; then 0.5 * 1 + 0.5 * 3 = 2; then 0.5 * 2 + 0.5 * 0 = 1.
        assert_eq!(
            s.smooth_waypoint(Vec2::new(1.0, 0.0), false, 0.0, &cfg),
            Vec2::new(1.0, 0.0)
        );
        assert_eq!(
            s.smooth_waypoint(Vec2::new(3.0, 2.0), false, 0.1, &cfg),
            Vec2::new(2.0, 1.0)
        );
        assert_eq!(
            s.smooth_waypoint(Vec2::new(0.0, 0.0), false, 0.2, &cfg),
            Vec2::new(1.0, 0.5)
        );
    }

    /// Eq. 15 with `emergency_beta` on y and the braking rule on x, by hand.
    #[test]
    fn emergency_brakes_at_once_and_smooths_lateral_harder() {
        let cfg = SmoothingConfig {
            beta: 0.5,
            emergency_beta: 0.75,
            emergency_hold_s: 0.5,
            ..SmoothingConfig::default()
        };
        let mut s = Smoother::default();
        s.smooth_waypoint(Vec2::new(1.0, 0.0), false, 0.0, &cfg);
        let w = s.smooth_waypoint(Vec2::new(0.0, 1.0), true, 0.1, &cfg);
        // x follows the drop to 0 at once; y = 0.75 * 0 + 0.25 * 1.
        assert_eq!(w, Vec2::new(0.0, 0.25));
        // Held after the emergency: y = 0.75 * 0.25 + 0.25 * 1 = 0.4375; x smoothed normally.
        let w = s.smooth_waypoint(Vec2::new(1.0, 1.0), false, 0.5, &cfg);
        assert_eq!(w, Vec2::new(0.5, 0.4375));
        // After the hold: normal beta on both.
        let w = s.smooth_waypoint(Vec2::new(1.0, 1.0), false, 0.7, &cfg);
        assert_eq!(w, Vec2::new(0.75, 0.71875));
    }

    #[test]
    fn increments_are_limited_but_braking_is_not() {
        let cfg = SmoothingConfig::default();
        let mut s = Smoother::default();
        // From a standing start, too.
        let c = s.limit_increments(Command { v: 0.4, w: 0.8 }, &cfg);
        assert!((c.v - 0.04).abs() < 1e-12 && (c.w - 0.1).abs() < 1e-12);
        s.reset();
        s.limit_increments(Command { v: 0.0, w: 0.0 }, &cfg);
        let c = s.limit_increments(Command { v: 0.4, w: -0.8 }, &cfg);
        assert!((c.v - 0.04).abs() < 1e-12 && (c.w + 0.1).abs() < 1e-12);
        s.record(Command { v: 0.4, w: 0.0 });
        let c = s.limit_increments(Command { v: 0.0, w: 0.0 }, &cfg);
        assert_eq!(c.v, 0.0);
    }
}
