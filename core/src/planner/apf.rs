//! Artificial potential field planner: the paper's APF-Only ablation, which replaces the
//! geometric module.
//!
//! The attractive goal is the end point of the first semantic candidate (the intent NoMaD
//! would execute). From the robot at the origin, M steps of fixed length follow the force
//!
//! ```text
//! F(x) = k_att (g - x) / |g - x|
//!      + sum_{p : rho < rho_0} k_rep (1/rho - 1/rho_0) / rho^2 * (x - p) / |x - p|
//! rho  = max(|x - p| - r_body, rho_min)
//! ```
//!
//! (Khatib's repulsion with a unit-length attraction), so it shows APF's known failure modes:
//! local minima in front of wide obstacles, no passage between close obstacles and
//! oscillation in narrow passages.
//!
//! # Configuration (`[apf]`)
//! | key | default | why |
//! |---|---|---|
//! | `attractive_gain` | 1.0 | unit attraction |
//! | `repulsive_gain` | 0.05 | repulsion equals attraction at about 0.3 m from a single point |
//! | `influence_m` | 1.0 | rho_0: obstacles beyond 1 m of the body do not push |
//! | `body_radius_m` | 0.155 | r_body: half the Go2's width (`GO2_WIDTH_M / 2`) |
//! | `min_distance_m` | 0.02 | rho_min: bounds the force at contact |

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::error::ConfigError;
use crate::geometry::ObstacleSet;
use crate::planner::footprint::GO2_WIDTH_M;

/// APF settings (TOML section `[apf]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ApfConfig {
    /// k_att.
    pub attractive_gain: f64,
    /// k_rep.
    pub repulsive_gain: f64,
    /// rho_0, metres.
    pub influence_m: f64,
    /// r_body, metres.
    pub body_radius_m: f64,
    /// rho_min, metres.
    pub min_distance_m: f64,
}

impl Default for ApfConfig {
    fn default() -> Self {
        Self {
            attractive_gain: 1.0,
            repulsive_gain: 0.05,
            influence_m: 1.0,
            body_radius_m: GO2_WIDTH_M / 2.0,
            min_distance_m: 0.02,
        }
    }
}

impl ApfConfig {
    /// Checks every value is finite and positive where it must be.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ConfigError::require_non_negative(
            "apf",
            &[
                ("attractive_gain", self.attractive_gain),
                ("repulsive_gain", self.repulsive_gain),
                ("body_radius_m", self.body_radius_m),
            ],
        )?;
        ConfigError::require_positive(
            "apf",
            &[
                ("influence_m", self.influence_m),
                ("min_distance_m", self.min_distance_m),
            ],
        )
    }
}

/// The APF force at `x` toward `goal`.
pub fn apf_force(x: Vec2, goal: Vec2, obstacles: &ObstacleSet, cfg: &ApfConfig) -> Vec2 {
    let to_goal = goal - x;
    let mut f = if to_goal.norm() > 1e-9 {
        cfg.attractive_gain * to_goal / to_goal.norm()
    } else {
        Vec2::zeros()
    };
    for p in obstacles.within(&x, cfg.influence_m + cfg.body_radius_m) {
        let away = x - p;
        let dist = away.norm();
        if dist < 1e-12 {
            continue;
        }
        let rho = (dist - cfg.body_radius_m).max(cfg.min_distance_m);
        if rho < cfg.influence_m {
            f += cfg.repulsive_gain * (1.0 / rho - 1.0 / cfg.influence_m) / (rho * rho) * away
                / dist;
        }
    }
    f
}

/// Rolls out the APF path: `steps` steps of `step_m` from the origin toward `goal`.
pub fn apf_trajectory(
    goal: Vec2,
    steps: usize,
    step_m: f64,
    obstacles: &ObstacleSet,
    cfg: &ApfConfig,
) -> Vec<Vec2> {
    let mut x = Vec2::zeros();
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        let f = apf_force(x, goal, obstacles, cfg);
        let n = f.norm();
        if n.is_finite() && n > 1e-9 {
            x += step_m * f / n;
        }
        out.push(x);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_of_known_layout() {
        let cfg = ApfConfig::default();
        // No obstacles: unit attraction toward the goal.
        let f = apf_force(
            Vec2::zeros(),
            Vec2::new(3.0, 4.0),
            &ObstacleSet::empty(),
            &cfg,
        );
        assert!((f - Vec2::new(0.6, 0.8)).norm() < 1e-12);
        // One obstacle 0.655 m ahead: rho = 0.5, repulsion = 0.05 (2 - 1) / 0.25 = 0.2 backward.
        let obs = ObstacleSet::new(vec![[0.655, 0.0]]).unwrap();
        let f = apf_force(Vec2::zeros(), Vec2::new(2.0, 0.0), &obs, &cfg);
        assert!((f - Vec2::new(0.8, 0.0)).norm() < 1e-12, "{f:?}");
    }

    #[test]
    fn path_goes_around_an_offset_obstacle_and_stalls_in_front_of_a_wall() {
        let cfg = ApfConfig::default();
        let obs = ObstacleSet::new(vec![[1.0, 0.1]]).unwrap();
        let path = apf_trajectory(Vec2::new(2.0, 0.0), 20, 0.1, &obs, &cfg);
        assert_eq!(path.len(), 20);
        assert!(
            path.iter()
                .all(|p| (p - Vec2::new(1.0, 0.1)).norm() > 0.155)
        );
        // A wall across the path: local minimum, the robot cannot get through.
        let wall: Vec<[f64; 2]> = (-20..=20).map(|i| [1.0, i as f64 * 0.05]).collect();
        let obs = ObstacleSet::new(wall).unwrap();
        let path = apf_trajectory(Vec2::new(2.0, 0.0), 40, 0.1, &obs, &cfg);
        assert!(path.iter().all(|p| p.x < 1.0 - 0.155));
    }
}
