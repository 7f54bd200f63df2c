//! TTC-based reshaping of the semantic candidates before refinement (paper section 3.2,
//! "TTC-Based Risk Estimation").
//!
//! - Emergency mode: the forward (x) component of every waypoint ahead of the robot is
//!   multiplied by `emergency_forward_scale`; the optimizer then also drops the progress
//!   reward, so refinement cannot put the forward motion back (see [`super::Planner`]).
//! - Side suppression: when a side's free space is below d_side, every waypoint's lateral
//!   component toward that side is multiplied by `side_scale`.
//!
//! These are two of the effects of emergency mode and side suppression; all of them, with
//! their thresholds, are listed in [`super::emergency`].
//!
//! # Configuration (`[reshape]`)
//! | key | default | why |
//! |---|---|---|
//! | `emergency_forward_scale` | 0.0 | "strongly suppressed": no forward motion toward a near or closing obstacle; turning toward free space remains |
//! | `side_scale` | 0.0 | no lateral motion toward a blocked side |

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::error::ConfigError;
use crate::geometry::RiskEstimate;

/// Reshaping settings (TOML section `[reshape]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReshapeConfig {
    /// Factor on forward motion in emergency mode, [0, 1].
    pub emergency_forward_scale: f64,
    /// Factor on lateral motion toward a suppressed side, [0, 1].
    pub side_scale: f64,
}

impl Default for ReshapeConfig {
    fn default() -> Self {
        Self {
            emergency_forward_scale: 0.0,
            side_scale: 0.0,
        }
    }
}

impl ReshapeConfig {
    /// Checks both factors are in [0, 1].
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (n, v) in [
            ("emergency_forward_scale", self.emergency_forward_scale),
            ("side_scale", self.side_scale),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(ConfigError::new(
                    format!("reshape.{n}"),
                    "must be in [0, 1]",
                ));
            }
        }
        Ok(())
    }
}

/// Reshapes one candidate according to `risk`.
pub fn reshape(candidate: &[Vec2], risk: &RiskEstimate, cfg: &ReshapeConfig) -> Vec<Vec2> {
    candidate
        .iter()
        .map(|p| {
            let mut p = *p;
            if risk.emergency && p.x > 0.0 {
                p.x *= cfg.emergency_forward_scale;
            }
            if (risk.suppress_left && p.y > 0.0) || (risk.suppress_right && p.y < 0.0) {
                p.y *= cfg.side_scale;
            }
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emergency_and_side_suppression_scale_the_right_components() {
        let c = [
            Vec2::new(0.4, 0.2),
            Vec2::new(0.8, -0.3),
            Vec2::new(-0.1, 0.1),
        ];
        let cfg = ReshapeConfig {
            emergency_forward_scale: 0.25,
            side_scale: 0.5,
        };
        let calm = reshape(&c, &RiskEstimate::default(), &cfg);
        assert_eq!(calm, c.to_vec());
        let risk = RiskEstimate {
            emergency: true,
            suppress_left: true,
            ..RiskEstimate::default()
        };
        let r = reshape(&c, &risk, &cfg);
        assert_eq!(r[0], Vec2::new(0.1, 0.1));
        assert_eq!(r[1], Vec2::new(0.2, -0.3));
        // Backward motion is not forward motion: x stays; left motion halves.
        assert_eq!(r[2], Vec2::new(-0.1, 0.05));
        let right = RiskEstimate {
            suppress_right: true,
            ..RiskEstimate::default()
        };
        assert_eq!(reshape(&c, &right, &cfg)[1], Vec2::new(0.8, -0.15));
    }
}
