//! The DDPM noise schedule and one reverse step, exactly as diffusers 0.11's
//! `DDPMScheduler` does it for NoMaD: `squaredcos_cap_v2` betas over T train steps,
//! epsilon prediction, `clip_sample` to [-1, 1], `fixed_small` variance.
//!
//! ```text
//! alpha_bar(t) = cos^2(((t / T) + 0.008) / 1.008 * pi / 2)
//! beta_i       = min(1 - alpha_bar((i + 1) / T) / alpha_bar(i / T), 0.999)
//! abar_t       = prod_{i <= t} (1 - beta_i)
//! x0           = clip((x - sqrt(1 - abar_t) eps) / sqrt(abar_t), -1, 1)
//! mean         = c0_t x0 + ct_t x
//!   c0_t = sqrt(abar_{t-1}) beta_t / (1 - abar_t),  ct_t = sqrt(1 - beta_t) (1 - abar_{t-1}) / (1 - abar_t)
//! x_{t-1}      = mean + sigma_t z,   sigma_t^2 = (1 - abar_{t-1}) / (1 - abar_t) beta_t  (t > 0)
//! ```
//! with `abar_{-1} = 1`. This is the paper's eq. 4 with `alpha_k`, `gamma_k`, `sigma_k` made
//! explicit.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Beta schedules understood by the sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BetaSchedule {
    /// diffusers' `squaredcos_cap_v2` (cosine schedule, betas capped at 0.999).
    SquaredcosCapV2,
}

/// Per-timestep constants of the reverse process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConstants {
    /// beta_t.
    pub beta: f64,
    /// abar_t.
    pub alpha_bar: f64,
    /// Coefficient of the predicted x0 in the posterior mean.
    pub c0: f64,
    /// Coefficient of x_t in the posterior mean.
    pub ct: f64,
    /// Standard deviation of the added noise (0 at t = 0).
    pub sigma: f64,
}

/// The schedule: constants for t = 0..T-1.
#[derive(Debug, Clone, PartialEq)]
pub struct DdpmSchedule {
    steps: Vec<StepConstants>,
    clip_sample: bool,
}

impl DdpmSchedule {
    /// Builds the schedule for `train_steps` timesteps.
    pub fn new(
        schedule: BetaSchedule,
        train_steps: usize,
        clip_sample: bool,
    ) -> Result<Self, ConfigError> {
        if !(1..=10_000).contains(&train_steps) {
            return Err(ConfigError::new(
                "diffusion.train_steps",
                "must be between 1 and 10000",
            ));
        }
        let t = train_steps as f64;
        let alpha_bar_fn = |x: f64| {
            ((x + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas: Vec<f64> = match schedule {
            BetaSchedule::SquaredcosCapV2 => (0..train_steps)
                .map(|i| {
                    let (t1, t2) = (i as f64 / t, (i + 1) as f64 / t);
                    (1.0 - alpha_bar_fn(t2) / alpha_bar_fn(t1)).min(0.999)
                })
                .collect(),
        };
        let mut steps = Vec::with_capacity(train_steps);
        let mut abar = 1.0;
        for &beta in &betas {
            let prev = abar;
            abar *= 1.0 - beta;
            let (bt, bprev) = (1.0 - abar, 1.0 - prev);
            let alpha_t = abar / prev;
            let beta_cur = 1.0 - alpha_t;
            let var = (bprev / bt * beta_cur).max(1e-20);
            steps.push(StepConstants {
                beta,
                alpha_bar: abar,
                c0: prev.sqrt() * beta_cur / bt,
                ct: alpha_t.sqrt() * bprev / bt,
                sigma: if steps.is_empty() { 0.0 } else { var.sqrt() },
            });
        }
        Ok(Self { steps, clip_sample })
    }

    /// Number of timesteps T.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// True for an empty schedule (never built by [`DdpmSchedule::new`]).
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Constants of timestep `t`.
    pub fn constants(&self, t: usize) -> Option<&StepConstants> {
        self.steps.get(t)
    }

    /// Eq. 4, one reverse step at timestep `t`: `x` (updated in place) from the predicted noise
    /// `eps` and standard normal noise `z` (ignored at t = 0). Slices must have equal length.
    pub fn step(&self, t: usize, x: &mut [f32], eps: &[f32], z: &[f32]) {
        let Some(k) = self.steps.get(t) else {
            return;
        };
        let (sa, sb) = (k.alpha_bar.sqrt(), (1.0 - k.alpha_bar).sqrt());
        for ((xi, &e), &zi) in x
            .iter_mut()
            .zip(eps)
            .zip(z.iter().chain(std::iter::repeat(&0.0)))
        {
            let xv = f64::from(*xi);
            let mut x0 = (xv - sb * f64::from(e)) / sa;
            if self.clip_sample {
                x0 = x0.clamp(-1.0, 1.0);
            }
            let mut next = k.c0 * x0 + k.ct * xv;
            if t > 0 {
                next += k.sigma * f64::from(zi);
            }
            *xi = next as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference table (float64) from diffusers for T = 10.
    const TABLE: [(f64, f64, f64, f64, f64); 10] = [
        (0.027907, 0.972093, 1.0, 0.0, 0.0),
        (0.075494, 0.898706, 0.734819, 0.264904, 0.144219),
        (0.124396, 0.786911, 0.553418, 0.444811, 0.243172),
        (0.177190, 0.647478, 0.445877, 0.548310, 0.327271),
        (0.237282, 0.493844, 0.377217, 0.608252, 0.406521),
        (0.309883, 0.340810, 0.330356, 0.637874, 0.487794),
        (0.404003, 0.203121, 0.295971, 0.638617, 0.578098),
        (0.536998, 0.094046, 0.267143, 0.598518, 0.687273),
        (0.743829, 0.024092, 0.233740, 0.469853, 0.830970),
        (0.999000, 2.4e-05, 0.155064, 0.030862, 0.987399),
    ];

    /// The constants behind eq. 4's alpha_k, gamma_k and sigma_k against diffusers.
    #[test]
    fn schedule_matches_the_reference_constants() {
        let s = DdpmSchedule::new(BetaSchedule::SquaredcosCapV2, 10, true).unwrap();
        assert_eq!(s.len(), 10);
        for (t, &(beta, abar, c0, ct, sigma)) in TABLE.iter().enumerate() {
            let k = s.constants(t).unwrap();
            assert!((k.beta - beta).abs() < 1e-6, "beta {t}: {}", k.beta);
            assert!(
                (k.alpha_bar - abar).abs() < 1e-6,
                "abar {t}: {}",
                k.alpha_bar
            );
            assert!((k.c0 - c0).abs() < 1e-6, "c0 {t}: {}", k.c0);
            assert!((k.ct - ct).abs() < 1e-6, "ct {t}: {}", k.ct);
            assert!((k.sigma - sigma).abs() < 1e-6, "sigma {t}: {}", k.sigma);
        }
    }

    #[test]
    fn eq4_one_step_by_hand() {
        let s = DdpmSchedule::new(BetaSchedule::SquaredcosCapV2, 10, true).unwrap();
        let k = *s.constants(5).unwrap();
        // x = 0.5, eps = 0.1, z = -1: x0 = (0.5 - sqrt(1 - abar) 0.1) / sqrt(abar).
        let x0 = ((0.5 - (1.0 - k.alpha_bar).sqrt() * 0.1) / k.alpha_bar.sqrt()).clamp(-1.0, 1.0);
        let want = k.c0 * x0 + k.ct * 0.5 - k.sigma;
        let mut x = [0.5f32];
        s.step(5, &mut x, &[0.1], &[-1.0]);
        assert!((f64::from(x[0]) - want).abs() < 1e-6);
        // At t = 0 no noise is added and x0 is clipped: x = 5 -> x0 = 1 -> c0 = 1, ct = 0.
        let mut x = [5.0f32];
        s.step(0, &mut x, &[0.0], &[100.0]);
        assert!((x[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_step_count_is_an_error() {
        assert!(DdpmSchedule::new(BetaSchedule::SquaredcosCapV2, 0, true).is_err());
    }
}
