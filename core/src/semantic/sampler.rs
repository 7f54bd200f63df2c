//! The diffusion head's inference loop (paper eq. 4, drawing the samples of p(w_t | c_t),
//! eq. 3) and NoMaD's action decoding.
//!
//! Sampling: `x_K ~ N(0, I)` of shape [N, T, 2]; for t = K-1 .. 0 the noise network
//! predicts eps from (x_t, t, context) and [`DdpmSchedule::step`] gives x_{t-1}. The network
//! sits behind [`NoisePredictor`] (the ONNX graph in deployment, anything else in tests) and
//! the Gaussian draws behind [`NoiseSource`], so runs are reproducible and parity fixtures can
//! inject the exact noise of a reference run.
//!
//! Decoding: the network's output is normalized deltas in [-1, 1]; unnormalize with the
//! action stats, `d = (n + 1) / 2 * (max - min) + min`, take the cumulative sum over time
//! (waypoints in units of one waypoint spacing, robot frame: x forward, y left), and scale by
//! the model's metric waypoint spacing.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

use super::SemanticError;
use super::schedule::DdpmSchedule;
use crate::Vec2;
use crate::planner::Trajectory;

/// The noise network: eps = f(x_t, t, context) for a batch of N samples.
pub trait NoisePredictor {
    /// `sample` is [N, T, 2] row-major, `context` [D] (shared by the batch); returns eps of
    /// the same shape as `sample`.
    fn predict(
        &mut self,
        sample: &[f32],
        n: usize,
        timestep: i64,
        context: &[f32],
    ) -> Result<Vec<f32>, SemanticError>;
}

/// Standard normal draws.
pub trait NoiseSource {
    /// Fills `out` with independent N(0, 1) samples.
    fn fill(&mut self, out: &mut [f32]);
}

/// A seeded PCG generator of standard normal samples.
#[derive(Debug, Clone)]
pub struct SeededNoise(Pcg64Mcg);

impl SeededNoise {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(Pcg64Mcg::seed_from_u64(seed))
    }
}

impl NoiseSource for SeededNoise {
    fn fill(&mut self, out: &mut [f32]) {
        for o in out {
            *o = StandardNormal.sample(&mut self.0);
        }
    }
}

/// Runs the reverse process, eq. 4 from `w^K ~ N(0, I)` down to `w^0`: N samples of
/// p(w_t | c_t) (eq. 3), T waypoints each, normalized deltas in [-1, 1] (row-major
/// [N, T, 2]).
pub fn sample(
    predictor: &mut dyn NoisePredictor,
    schedule: &DdpmSchedule,
    context: &[f32],
    n: usize,
    horizon: usize,
    noise: &mut dyn NoiseSource,
) -> Result<Vec<f32>, SemanticError> {
    let len = n * horizon * 2;
    let mut x = vec![0.0f32; len];
    noise.fill(&mut x);
    let mut z = vec![0.0f32; len];
    for t in (0..schedule.len()).rev() {
        let eps = predictor.predict(&x, n, t as i64, context)?;
        if eps.len() != len {
            return Err(SemanticError::Shape(format!(
                "noise prediction has {} values, expected {len} ({n} x {horizon} x 2)",
                eps.len()
            )));
        }
        if eps.iter().any(|v| !v.is_finite()) {
            return Err(SemanticError::NonFinite("noise prediction"));
        }
        if t > 0 {
            noise.fill(&mut z);
        }
        schedule.step(t, &mut x, &eps, &z);
    }
    Ok(x)
}

/// Action statistics for unnormalization (NoMaD's ACTION_STATS).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionStats {
    /// Per-axis minimum (x, y).
    #[serde(deserialize_with = "crate::config::exact_array")]
    pub min: [f64; 2],
    /// Per-axis maximum (x, y).
    #[serde(deserialize_with = "crate::config::exact_array")]
    pub max: [f64; 2],
}

impl Default for ActionStats {
    fn default() -> Self {
        Self {
            min: [-2.5, -4.0],
            max: [5.0, 4.0],
        }
    }
}

/// Normalized deltas [N, T, 2] -> N trajectories of T waypoints in metres.
pub fn decode_actions(
    normalized: &[f32],
    n: usize,
    horizon: usize,
    stats: &ActionStats,
    waypoint_spacing_m: f64,
) -> Result<Vec<Trajectory>, SemanticError> {
    if normalized.len() != n * horizon * 2 {
        return Err(SemanticError::Shape(format!(
            "{} action values for {n} x {horizon} x 2",
            normalized.len()
        )));
    }
    let un = |v: f32, axis: usize| {
        (f64::from(v) + 1.0) / 2.0 * (stats.max[axis] - stats.min[axis]) + stats.min[axis]
    };
    Ok(normalized
        .chunks_exact(horizon * 2)
        .map(|sample| {
            let mut p = Vec2::zeros();
            sample
                .chunks_exact(2)
                .map(|d| {
                    p += Vec2::new(un(d[0], 0), un(d[1], 1));
                    p * waypoint_spacing_m
                })
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semantic::schedule::BetaSchedule;

    /// A network that predicts eps = a * x (a linear toy with a closed-form reverse step).
    struct Linear(f32, usize);

    impl NoisePredictor for Linear {
        fn predict(
            &mut self,
            sample: &[f32],
            _n: usize,
            _t: i64,
            _c: &[f32],
        ) -> Result<Vec<f32>, SemanticError> {
            self.1 += 1;
            Ok(sample.iter().map(|v| self.0 * v).collect())
        }
    }

    /// Zero noise (deterministic).
    struct Zeros;

    impl NoiseSource for Zeros {
        fn fill(&mut self, out: &mut [f32]) {
            out.fill(0.0);
        }
    }

    #[test]
    fn decode_of_known_deltas() {
        // n = (0, 0) -> d = (1.25, 0); n = (1, -1) -> d = (5, -4). Spacing 0.1 m.
        let t = decode_actions(&[0.0, 0.0, 1.0, -1.0], 1, 2, &ActionStats::default(), 0.1).unwrap();
        assert!((t[0][0] - Vec2::new(0.125, 0.0)).norm() < 1e-9);
        assert!((t[0][1] - Vec2::new(0.625, -0.4)).norm() < 1e-9);
        assert!(decode_actions(&[0.0; 3], 1, 2, &ActionStats::default(), 0.1).is_err());
    }

    /// Eq. 4 iterated over all K steps.
    #[test]
    fn sampler_runs_every_step_and_follows_the_schedule() {
        let s = DdpmSchedule::new(BetaSchedule::SquaredcosCapV2, 10, true).unwrap();
        // With zero initial noise and eps = a x, x stays 0 through every step.
        let mut net = Linear(0.5, 0);
        let x = sample(&mut net, &s, &[0.0; 4], 3, 8, &mut Zeros).unwrap();
        assert_eq!(net.1, 10);
        assert_eq!(x.len(), 48);
        assert!(x.iter().all(|v| *v == 0.0));
        // Seeded noise: same seed, same samples; values end inside the clip range's reach.
        let a = sample(&mut Linear(0.0, 0), &s, &[], 2, 8, &mut SeededNoise::new(1)).unwrap();
        let b = sample(&mut Linear(0.0, 0), &s, &[], 2, 8, &mut SeededNoise::new(1)).unwrap();
        assert_eq!(a, b);
        assert!(a.iter().all(|v| v.abs() <= 1.0 + 1e-6), "{a:?}");
    }

    #[test]
    fn bad_predictions_are_errors() {
        struct Bad(bool);
        impl NoisePredictor for Bad {
            fn predict(
                &mut self,
                sample: &[f32],
                _n: usize,
                _t: i64,
                _c: &[f32],
            ) -> Result<Vec<f32>, SemanticError> {
                Ok(if self.0 {
                    vec![0.0; 3]
                } else {
                    vec![f32::NAN; sample.len()]
                })
            }
        }
        let s = DdpmSchedule::new(BetaSchedule::SquaredcosCapV2, 10, true).unwrap();
        assert!(matches!(
            sample(&mut Bad(true), &s, &[], 1, 8, &mut Zeros),
            Err(SemanticError::Shape(_))
        ));
        assert!(matches!(
            sample(&mut Bad(false), &s, &[], 1, 8, &mut Zeros),
            Err(SemanticError::NonFinite(_))
        ));
    }
}
