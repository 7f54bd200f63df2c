//! The unified objective of the gradient-based optimizer (paper eq. 10):
//!
//! `C(q) = a_c J_c(q) + a_s J_s(q) + a_d J_d(q) - a_p R_p(q) - a_r R_c(q)`
//!
//! Each term lives in its own file with its value, its analytic gradient and an exact-number
//! test; each is enabled and weighted by configuration, and [`Objective`] sums whatever is
//! enabled. Ablations are configurations, not code forks.
//!
//! - [`collision`]: J_c (eq. 12) on the clearance profile delta_i.
//! - [`smoothness`]: J_s (eq. 11), second differences of the waypoints.
//! - [`deviation`]: J_d, the distance from the semantic candidate.
//! - [`progress`]: R_p, the end point's progress along the goal direction.
//! - [`clearance`]: R_c, the clearance earned up to its cap.
//!
//! # Configuration (`[cost.*]`)
//! | key | default | why |
//! |---|---|---|
//! | `collision.enabled`, `collision.weight` | true, 3000 | a_c: 0.25^3 = 0.016 at contact, so the weight must dominate; at 0.7 m of deviation the equilibrium penetration into d_s is under 2 cm |
//! | `collision.d_s_m` | 0.25 | the paper's d_s (footprint margin) |
//! | `smoothness.enabled`, `smoothness.weight` | true, 5 | a_s: couples neighbouring waypoints so a push on one moves the stretch around it |
//! | `deviation.enabled`, `deviation.weight` | true, 2 | a_d: keeps the semantic intent |
//! | `progress.enabled`, `progress.weight` | true, 0.5 | a_p: shifts the end point at most a_p / (2 a_d) = 0.125 m; separates candidates by heading |
//! | `clearance.enabled`, `clearance.weight` | true, 0.2 | a_r: prefers open space without overruling the goal |
//! | `clearance.cap_m` | 0.5 | c_max: clearance beyond this earns nothing more |
//! | `footprint.*` | see [`crate::planner::footprint`] | B(q_i) |

pub mod clearance;
pub mod collision;
pub mod deviation;
pub mod progress;
pub mod smoothness;

pub use clearance::{clearance_gradient, clearance_reward};
pub use collision::{collision_cost, collision_gradient};
pub use deviation::{deviation_cost, deviation_gradient};
pub use progress::{progress_gradient, progress_reward};
pub use smoothness::{smoothness_cost, smoothness_gradient};

use serde::{Deserialize, Serialize};

use super::footprint::{Footprint, FootprintConfig, WaypointClearance, clearance_profile};
use crate::Vec2;
use crate::error::ConfigError;
use crate::geometry::ObstacleSet;

/// Largest accepted term weight: keeps every weighted sum far from overflow.
pub const MAX_WEIGHT: f64 = 1e9;

/// Defines the settings struct of a term that has only an enable flag and a weight.
macro_rules! weighted_term {
    ($(#[$doc:meta])* $name:ident, $weight:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            /// Whether the term is part of C.
            pub enabled: bool,
            /// Its weight (alpha).
            pub weight: f64,
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    enabled: true,
                    weight: $weight,
                }
            }
        }
    };
}

weighted_term!(
    /// Smoothness term settings (a_s).
    SmoothnessConfig,
    5.0
);
weighted_term!(
    /// Deviation term settings (a_d).
    DeviationConfig,
    2.0
);
weighted_term!(
    /// Progress term settings (a_p).
    ProgressConfig,
    0.5
);

/// Collision term settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CollisionConfig {
    /// Whether J_c is part of C.
    pub enabled: bool,
    /// a_c.
    pub weight: f64,
    /// d_s, metres.
    pub d_s_m: f64,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 3000.0,
            d_s_m: 0.25,
        }
    }
}

/// Clearance term settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClearanceConfig {
    /// Whether R_c is part of C.
    pub enabled: bool,
    /// a_r.
    pub weight: f64,
    /// c_max, metres.
    pub cap_m: f64,
}

impl Default for ClearanceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight: 0.2,
            cap_m: 0.5,
        }
    }
}

/// All cost terms (TOML section `[cost]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostConfig {
    /// J_c.
    pub collision: CollisionConfig,
    /// J_s.
    pub smoothness: SmoothnessConfig,
    /// J_d.
    pub deviation: DeviationConfig,
    /// R_p.
    pub progress: ProgressConfig,
    /// R_c.
    pub clearance: ClearanceConfig,
    /// B(q_i).
    pub footprint: FootprintConfig,
}

impl CostConfig {
    /// Checks weights and distances; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, w) in [
            ("collision.weight", self.collision.weight),
            ("smoothness.weight", self.smoothness.weight),
            ("deviation.weight", self.deviation.weight),
            ("progress.weight", self.progress.weight),
            ("clearance.weight", self.clearance.weight),
        ] {
            if w > MAX_WEIGHT {
                return Err(ConfigError::new(
                    format!("cost.{name}"),
                    format!("must be at most {MAX_WEIGHT:e}"),
                ));
            }
        }
        ConfigError::require_non_negative(
            "cost",
            &[
                ("collision.weight", self.collision.weight),
                ("collision.d_s_m", self.collision.d_s_m),
                ("smoothness.weight", self.smoothness.weight),
                ("deviation.weight", self.deviation.weight),
                ("progress.weight", self.progress.weight),
                ("clearance.weight", self.clearance.weight),
                ("clearance.cap_m", self.clearance.cap_m),
            ],
        )?;
        self.footprint.validate()
    }

    /// The clearance beyond which no enabled term changes: collision is zero past d_s and the
    /// clearance reward is saturated past c_max.
    fn clearance_cutoff(&self) -> f64 {
        let mut cutoff: f64 = 0.0;
        if self.collision.enabled {
            cutoff = cutoff.max(self.collision.d_s_m);
        }
        if self.clearance.enabled {
            cutoff = cutoff.max(self.clearance.cap_m);
        }
        cutoff
    }

    fn needs_clearance(&self) -> bool {
        self.collision.enabled || self.clearance.enabled
    }
}

/// The value of every term for one trajectory, unweighted, and the weighted total C.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostBreakdown {
    /// J_c.
    pub collision: f64,
    /// J_s.
    pub smoothness: f64,
    /// J_d.
    pub deviation: f64,
    /// R_p.
    pub progress: f64,
    /// R_c.
    pub clearance: f64,
    /// C(q), with only the enabled terms.
    pub total: f64,
    /// min_i delta_i, metres (infinite with no obstacles).
    pub min_clearance_m: f64,
}

/// Adds `scale * d delta / dq` of one waypoint to `grad`.
pub(crate) fn add_delta_gradient(c: &WaypointClearance, scale: f64, grad: &mut [Vec2]) {
    for (i, g) in c.grad.iter().flatten() {
        if let Some(slot) = grad.get_mut(*i) {
            *slot += scale * g;
        }
    }
}

/// C(q) (eq. 10) for one candidate: the configured terms against one obstacle set, the
/// original candidate q^0 and the goal direction.
#[derive(Debug)]
pub struct Objective<'a> {
    /// Term settings.
    pub config: &'a CostConfig,
    /// Sampled body points.
    pub footprint: &'a Footprint,
    /// P_t.
    pub obstacles: &'a ObstacleSet,
    /// q^0, the candidate before refinement.
    pub original: &'a [Vec2],
    /// Unit goal direction for R_p.
    pub goal: Vec2,
    /// Whether R_p takes part (off in emergency mode, see [`crate::planner::emergency`]).
    pub progress_enabled: bool,
}

impl Objective<'_> {
    fn profile(&self, q: &[Vec2], exact: bool) -> Vec<WaypointClearance> {
        if !self.config.needs_clearance() && !exact {
            return Vec::new();
        }
        let cutoff = if exact {
            f64::INFINITY
        } else {
            self.config.clearance_cutoff()
        };
        clearance_profile(q, self.footprint, self.obstacles, cutoff)
    }

    fn progress_on(&self) -> bool {
        self.config.progress.enabled && self.progress_enabled
    }

    /// C(q) of eq. 10; when `grad` is given (and as long as `q`) it is overwritten with
    /// dC/dq.
    pub fn evaluate(&self, q: &[Vec2], grad: Option<&mut [Vec2]>) -> f64 {
        let profile = self.profile(q, false);
        let cfg = self.config;
        let mut total = 0.0;
        if cfg.collision.enabled {
            total += cfg.collision.weight * collision_cost(&profile, cfg.collision.d_s_m);
        }
        if cfg.smoothness.enabled {
            total += cfg.smoothness.weight * smoothness_cost(q);
        }
        if cfg.deviation.enabled {
            total += cfg.deviation.weight * deviation_cost(q, self.original);
        }
        if self.progress_on() {
            total -= cfg.progress.weight * progress_reward(q, &self.goal);
        }
        if cfg.clearance.enabled {
            total -= cfg.clearance.weight * clearance_reward(&profile, cfg.clearance.cap_m);
        }
        if let Some(grad) = grad.filter(|g| g.len() == q.len()) {
            grad.iter_mut().for_each(|g| *g = Vec2::zeros());
            if cfg.collision.enabled {
                collision_gradient(&profile, cfg.collision.d_s_m, cfg.collision.weight, grad);
            }
            if cfg.smoothness.enabled {
                smoothness_gradient(q, cfg.smoothness.weight, grad);
            }
            if cfg.deviation.enabled {
                deviation_gradient(q, self.original, cfg.deviation.weight, grad);
            }
            if self.progress_on() {
                progress_gradient(q, &self.goal, -cfg.progress.weight, grad);
            }
            if cfg.clearance.enabled {
                clearance_gradient(&profile, cfg.clearance.cap_m, -cfg.clearance.weight, grad);
            }
        }
        total
    }

    /// Every term's value, the total and the exact minimum clearance.
    pub fn breakdown(&self, q: &[Vec2]) -> CostBreakdown {
        let profile = self.profile(q, true);
        let cfg = self.config;
        CostBreakdown {
            collision: collision_cost(&profile, cfg.collision.d_s_m),
            smoothness: smoothness_cost(q),
            deviation: deviation_cost(q, self.original),
            progress: progress_reward(q, &self.goal),
            clearance: clearance_reward(&profile, cfg.clearance.cap_m),
            total: self.evaluate(q, None),
            min_clearance_m: profile
                .iter()
                .map(|c| c.delta)
                .fold(f64::INFINITY, f64::min),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finite_difference_check(obj: &Objective<'_>, q: &[Vec2]) {
        let mut grad = vec![Vec2::zeros(); q.len()];
        let f0 = obj.evaluate(q, Some(&mut grad));
        assert!(f0.is_finite());
        let h = 1e-6;
        for i in 0..q.len() {
            for axis in 0..2 {
                let mut qp = q.to_vec();
                let mut qm = q.to_vec();
                qp[i][axis] += h;
                qm[i][axis] -= h;
                let fd = (obj.evaluate(&qp, None) - obj.evaluate(&qm, None)) / (2.0 * h);
                let an = grad[i][axis];
                assert!(
                    (fd - an).abs() <= 1e-4 * (1.0 + an.abs()),
                    "waypoint {i} axis {axis}: analytic {an}, finite difference {fd}"
                );
            }
        }
    }

    fn trajectory() -> Vec<Vec2> {
        (1..=8)
            .map(|i| {
                let s = i as f64 * 0.25;
                Vec2::new(s, 0.15 * (s * 1.3).sin())
            })
            .collect()
    }

    fn only(term: &str) -> CostConfig {
        let mut c = CostConfig::default();
        c.collision.enabled = term == "collision";
        c.smoothness.enabled = term == "smoothness";
        c.deviation.enabled = term == "deviation";
        c.progress.enabled = term == "progress";
        c.clearance.enabled = term == "clearance";
        c
    }

    #[test]
    fn each_term_gradient_matches_finite_differences() {
        let fp = Footprint::new(&FootprintConfig::default());
        // Obstacles near the path so collision and clearance are active.
        let obs = ObstacleSet::new(vec![
            [1.03, 0.47],
            [1.61, -0.31],
            [2.2, 0.52],
            [0.4, -0.6],
            [1.56, 0.17],
        ])
        .unwrap();
        let q = trajectory();
        let q0: Vec<Vec2> = q.iter().map(|p| p + Vec2::new(0.05, -0.07)).collect();
        let goal = Vec2::new(0.8, 0.6);
        for term in [
            "collision",
            "smoothness",
            "deviation",
            "progress",
            "clearance",
        ] {
            let cfg = only(term);
            let obj = Objective {
                config: &cfg,
                footprint: &fp,
                obstacles: &obs,
                original: &q0,
                goal,
                progress_enabled: true,
            };
            finite_difference_check(&obj, &q);
        }
        let cfg = CostConfig::default();
        let obj = Objective {
            config: &cfg,
            footprint: &fp,
            obstacles: &obs,
            original: &q0,
            goal,
            progress_enabled: true,
        };
        finite_difference_check(&obj, &q);
        let b = obj.breakdown(&q);
        assert!(b.collision > 0.0, "collision must be active");
        assert!(
            b.min_clearance_m < 0.0,
            "a point must sit inside the footprint"
        );
    }

    #[test]
    fn eq10_total_is_the_weighted_sum_of_terms() {
        let fp = Footprint::new(&FootprintConfig::default());
        let obs = ObstacleSet::new(vec![[1.0, 0.45]]).unwrap();
        let q = trajectory();
        let q0 = q.clone();
        let cfg = CostConfig::default();
        let obj = Objective {
            config: &cfg,
            footprint: &fp,
            obstacles: &obs,
            original: &q0,
            goal: Vec2::new(1.0, 0.0),
            progress_enabled: true,
        };
        let b = obj.breakdown(&q);
        let want = 3000.0 * b.collision + 5.0 * b.smoothness + 2.0 * b.deviation
            - 0.5 * b.progress
            - 0.2 * b.clearance;
        assert!((b.total - want).abs() < 1e-9, "{} vs {want}", b.total);
        assert_eq!(b.deviation, 0.0);
        // Progress = x of the last waypoint along +x.
        assert!((b.progress - 2.0).abs() < 1e-12);
        assert!(b.min_clearance_m < 0.25);
    }
}
