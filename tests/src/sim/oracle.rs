//! The simulator's oracle candidate source.
//!
//! [`OracleSource`] implements the core's [`CandidateSource`] for simulated worlds whose goal
//! is known. It is an oracle: it is given the goal's true position (in the odometry frame)
//! in its constructor, and samples NoMaD-like candidates toward it: multimodal (a left, a
//! straight and a right mode), curved (each starts off the goal bearing and bends toward
//! it), noisy, and blind to obstacles. Sample 0 is as random as the others, so executing it
//! (NoMaD's behaviour) is a fair baseline.
//!
//! # Configuration (`OracleConfig`)
//! | key | default | why |
//! |---|---|---|
//! | `samples` | 8 | NoMaD deploys 8 samples |
//! | `waypoints` | 8 | NoMaD's trajectory length |
//! | `spacing_m` | 0.20 | 1.6 m horizon: 4 s at 0.4 m/s |
//! | `mode_offset_rad` | 0.45 | heading offset of the left and right modes |
//! | `mode_probability` | 0.5 | probability of a side mode (split evenly left/right) |
//! | `heading_noise_rad` | 0.12 | per-sample heading noise |
//! | `bend_waypoints` | 3.0 | waypoints over which the offset decays toward the goal bearing |
//! | `jitter_m` | 0.01 | per-waypoint position noise |
//! | `arrive_m` | 0.3 | declares the goal reached within this distance of the true goal |

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::geometry::{Pose2, wrap_angle};
use semgeonav_core::planner::Trajectory;
use semgeonav_core::semantic::source::{CandidateSource, Observation, SourceError};
use serde::{Deserialize, Serialize};

/// Oracle settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleConfig {
    /// N.
    pub samples: usize,
    /// M.
    pub waypoints: usize,
    /// Distance between waypoints, metres.
    pub spacing_m: f64,
    /// Heading offset of the side modes, radians.
    pub mode_offset_rad: f64,
    /// Probability that a sample takes a side mode.
    pub mode_probability: f64,
    /// Gaussian heading noise, radians.
    pub heading_noise_rad: f64,
    /// Decay length of the initial offset, in waypoints.
    pub bend_waypoints: f64,
    /// Gaussian position noise per waypoint, metres.
    pub jitter_m: f64,
    /// The oracle declares its goal reached at the last proposal made within this distance
    /// of the true goal, metres.
    pub arrive_m: f64,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            samples: 8,
            waypoints: 8,
            spacing_m: 0.20,
            mode_offset_rad: 0.45,
            mode_probability: 0.5,
            heading_noise_rad: 0.12,
            bend_waypoints: 3.0,
            jitter_m: 0.01,
            arrive_m: 0.3,
        }
    }
}

/// The goal-knowing oracle described in the module docs.
#[derive(Debug, Clone)]
pub struct OracleSource {
    config: OracleConfig,
    rng: Pcg64Mcg,
    goal: Pose2,
    distance: Option<f64>,
}

impl OracleSource {
    /// An oracle heading for `goal` (the goal pose in the odometry frame) with its own seeded
    /// noise.
    pub fn new(config: OracleConfig, seed: u64, goal: Pose2) -> Self {
        Self {
            config,
            rng: Pcg64Mcg::seed_from_u64(seed),
            goal,
            distance: None,
        }
    }
}

impl CandidateSource for OracleSource {
    fn name(&self) -> &str {
        "oracle"
    }

    fn needs_rgb(&self) -> bool {
        false
    }

    fn reset(&mut self, seed: u64) {
        self.rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0ac1_e000);
        self.distance = None;
    }

    fn goal_distance(&self) -> Option<f64> {
        self.distance
    }

    fn goal_reached(&self) -> bool {
        self.distance.is_some_and(|d| d <= self.config.arrive_m)
    }

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        let cfg = &self.config;
        let goal = obs.pose.to_local(self.goal.position());
        let bearing = goal.y.atan2(goal.x);
        let distance = goal.norm();
        self.distance = Some(distance);
        let m = cfg.waypoints.max(1);
        let step = cfg.spacing_m.min(distance / m as f64).max(0.0);
        let heading_noise = Normal::new(0.0, cfg.heading_noise_rad.max(0.0))?;
        let jitter = Normal::new(0.0, cfg.jitter_m.max(0.0))?;
        let mut out = Vec::with_capacity(cfg.samples);
        for _ in 0..cfg.samples.max(1) {
            let mode = if self.rng.random_bool(cfg.mode_probability.clamp(0.0, 1.0)) {
                if self.rng.random_bool(0.5) {
                    cfg.mode_offset_rad
                } else {
                    -cfg.mode_offset_rad
                }
            } else {
                0.0
            };
            let offset = mode + heading_noise.sample(&mut self.rng);
            let mut p = Vec2::zeros();
            let mut traj = Vec::with_capacity(m);
            for i in 0..m {
                let decay = (-(i as f64) / cfg.bend_waypoints.max(1e-3)).exp();
                let h = wrap_angle(bearing + offset * decay);
                p += step * Vec2::new(h.cos(), h.sin());
                traj.push(
                    p + Vec2::new(jitter.sample(&mut self.rng), jitter.sample(&mut self.rng)),
                );
            }
            out.push(traj);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOAL: Pose2 = Pose2 {
        x: 11.0,
        y: 0.0,
        yaw: 0.0,
    };

    fn obs(pose: Pose2) -> Observation<'static> {
        Observation {
            time_s: 0.0,
            pose,
            rgb: None,
            goal_image: None,
        }
    }

    #[test]
    fn candidates_have_the_configured_shape_and_head_for_the_goal() {
        let mut o = OracleSource::new(OracleConfig::default(), 3, GOAL);
        let c = o.propose(&obs(Pose2::new(0.0, 0.0, 0.0))).unwrap();
        assert_eq!(c.len(), 8);
        assert!(c.iter().all(|t| t.len() == 8));
        // Mean end point roughly ahead; every candidate ends within the horizon.
        let mean: Vec2 = c.iter().map(|t| t[7]).sum::<Vec2>() / 8.0;
        assert!(mean.x > 1.2 && mean.y.abs() < 0.5, "{mean:?}");
        assert!(c.iter().all(|t| t[7].norm() < 1.7));
        // Facing away from the goal, candidates point back toward it.
        let c = o
            .propose(&obs(Pose2::new(0.0, 0.0, std::f64::consts::PI)))
            .unwrap();
        let mean: Vec2 = c.iter().map(|t| t[7]).sum::<Vec2>() / 8.0;
        assert!(mean.x < -1.0, "{mean:?}");
    }

    #[test]
    fn same_seed_same_candidates_and_short_near_the_goal() {
        let mut a = OracleSource::new(OracleConfig::default(), 9, GOAL);
        let mut b = OracleSource::new(OracleConfig::default(), 9, GOAL);
        let p = Pose2::new(1.0, 0.5, 0.1);
        assert_eq!(a.propose(&obs(p)).unwrap(), b.propose(&obs(p)).unwrap());
        let c = a.propose(&obs(Pose2::new(10.6, 0.0, 0.0))).unwrap();
        assert!(c.iter().all(|t| t[7].norm() < 0.5));
        assert!(!a.goal_reached(), "0.4 m out");
        a.propose(&obs(Pose2::new(10.75, 0.0, 0.0))).unwrap();
        assert!(a.goal_reached(), "0.25 m out");
        a.reset(9);
        assert!(!a.goal_reached());
    }
}
