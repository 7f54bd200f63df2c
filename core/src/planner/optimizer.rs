//! Gradient-based refinement (paper section 3.2, "Gradient-Based Optimizer"): each candidate
//! is refined under C(q) of eq. 10 by limited-memory BFGS with a monotone Armijo backtracking
//! line search (EGO-Planner refines its trajectories with L-BFGS too).
//!
//! Every accepted step lowers C, so the refined trajectory never scores worse than its
//! input. A step is scaled so that no waypoint moves more than `max_step_m` per iteration:
//! the nearest-obstacle structure behind the gradient is local, and a long jump could pass
//! through a thin obstacle.
//!
//! # Configuration (`[optimizer]`)
//! | key | default | why |
//! |---|---|---|
//! | `max_iterations` | 12 | bounded work per candidate per frame; the 1 ms frame budget |
//! | `memory` | 5 | L-BFGS history pairs (16 unknowns for 8 waypoints) |
//! | `max_step_m` | 0.10 | largest waypoint move per iteration, below d_s |
//! | `armijo_c1` | 1e-4 | sufficient-decrease constant |
//! | `backtrack` | 0.5 | step shrink factor |
//! | `max_backtracks` | 8 | step can shrink to 1/256 of its first length |
//! | `gradient_tolerance` | 1e-3 | stop when every gradient component is below this |
//! | `cost_tolerance` | 1e-6 | stop when an iteration lowers C by less than this (relative) |

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::error::ConfigError;

/// Optimizer settings (TOML section `[optimizer]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OptimizerConfig {
    /// Iteration limit.
    pub max_iterations: usize,
    /// L-BFGS memory.
    pub memory: usize,
    /// Largest waypoint displacement per iteration, metres.
    pub max_step_m: f64,
    /// Armijo constant c1.
    pub armijo_c1: f64,
    /// Backtracking factor in (0, 1).
    pub backtrack: f64,
    /// Backtracking limit per iteration.
    pub max_backtracks: usize,
    /// Infinity-norm gradient tolerance.
    pub gradient_tolerance: f64,
    /// Relative cost decrease tolerance.
    pub cost_tolerance: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            max_iterations: 12,
            memory: 5,
            max_step_m: 0.10,
            armijo_c1: 1e-4,
            backtrack: 0.5,
            max_backtracks: 8,
            gradient_tolerance: 1e-3,
            cost_tolerance: 1e-6,
        }
    }
}

impl OptimizerConfig {
    /// Checks the settings; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let k = |n: &str| format!("optimizer.{n}");
        if self.max_iterations > 1000 {
            return Err(ConfigError::new(
                k("max_iterations"),
                "must be at most 1000",
            ));
        }
        if self.memory == 0 || self.memory > 50 {
            return Err(ConfigError::new(k("memory"), "must be between 1 and 50"));
        }
        ConfigError::require_positive("optimizer", &[("max_step_m", self.max_step_m)])?;
        if !(self.armijo_c1 > 0.0 && self.armijo_c1 < 1.0) {
            return Err(ConfigError::new(k("armijo_c1"), "must be in (0, 1)"));
        }
        if !(self.backtrack > 0.0 && self.backtrack < 1.0) {
            return Err(ConfigError::new(k("backtrack"), "must be in (0, 1)"));
        }
        ConfigError::require_non_negative(
            "optimizer",
            &[
                ("gradient_tolerance", self.gradient_tolerance),
                ("cost_tolerance", self.cost_tolerance),
            ],
        )
    }
}

/// Outcome of one refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct Refinement {
    /// The refined trajectory.
    pub trajectory: Vec<Vec2>,
    /// C before refinement.
    pub initial_cost: f64,
    /// C after refinement (<= `initial_cost`).
    pub cost: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
}

fn dot(a: &[Vec2], b: &[Vec2]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
}

/// Minimizes `f` from `x0`. `f(q, grad)` returns C(q) and writes dC/dq into `grad`.
pub fn minimize(
    x0: &[Vec2],
    cfg: &OptimizerConfig,
    mut f: impl FnMut(&[Vec2], &mut [Vec2]) -> f64,
) -> Refinement {
    let n = x0.len();
    let mut x = x0.to_vec();
    let mut g = vec![Vec2::zeros(); n];
    let mut fx = f(&x, &mut g);
    let mut evaluations = 1;
    let initial_cost = fx;
    let mut iterations = 0;
    if !fx.is_finite() || n == 0 {
        return Refinement {
            trajectory: x,
            initial_cost,
            cost: fx,
            iterations,
            evaluations,
        };
    }
    let mut history: VecDeque<(Vec<Vec2>, Vec<Vec2>, f64)> = VecDeque::new();
    let mut x_new = vec![Vec2::zeros(); n];
    let mut g_new = vec![Vec2::zeros(); n];
    let mut d = vec![Vec2::zeros(); n];
    let mut alpha_hist = Vec::with_capacity(cfg.memory);

    while iterations < cfg.max_iterations {
        let g_inf = g.iter().map(|v| v.amax()).fold(0.0, f64::max);
        if !g_inf.is_finite() || g_inf < cfg.gradient_tolerance {
            break;
        }
        iterations += 1;
        // Two-loop recursion: d = -H g.
        d.copy_from_slice(&g);
        alpha_hist.clear();
        for (s, y, rho) in history.iter().rev() {
            let a = rho * dot(s, &d);
            for (di, yi) in d.iter_mut().zip(y) {
                *di -= a * yi;
            }
            alpha_hist.push(a);
        }
        if let Some((s, y, _)) = history.back() {
            let gamma = dot(s, y) / dot(y, y);
            d.iter_mut().for_each(|v| *v *= gamma);
        }
        for ((s, y, rho), a) in history.iter().zip(alpha_hist.iter().rev()) {
            let b = rho * dot(y, &d);
            for (di, si) in d.iter_mut().zip(s) {
                *di += (a - b) * si;
            }
        }
        d.iter_mut().for_each(|v| *v = -*v);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 || !slope.is_finite() {
            history.clear();
            for (di, gi) in d.iter_mut().zip(&g) {
                *di = -gi;
            }
            slope = dot(&g, &d);
        }
        let longest = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let mut step = if longest > cfg.max_step_m {
            cfg.max_step_m / longest
        } else {
            1.0
        };
        let mut accepted = false;
        let mut f_new = fx;
        for _ in 0..=cfg.max_backtracks {
            for ((xn, xi), di) in x_new.iter_mut().zip(&x).zip(&d) {
                *xn = xi + step * di;
            }
            f_new = f(&x_new, &mut g_new);
            evaluations += 1;
            if f_new.is_finite() && f_new <= fx + cfg.armijo_c1 * step * slope {
                accepted = true;
                break;
            }
            step *= cfg.backtrack;
        }
        if !accepted || f_new >= fx {
            break;
        }
        let s: Vec<Vec2> = x_new.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<Vec2> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 {
            if history.len() == cfg.memory {
                history.pop_front();
            }
            history.push_back((s, y, 1.0 / sy));
        }
        let decrease = fx - f_new;
        std::mem::swap(&mut x, &mut x_new);
        std::mem::swap(&mut g, &mut g_new);
        fx = f_new;
        if decrease <= cfg.cost_tolerance * fx.abs().max(1.0) {
            break;
        }
    }
    Refinement {
        trajectory: x,
        initial_cost,
        cost: fx,
        iterations,
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimizes_a_quadratic_bowl() {
        // f = sum ||x_i - c_i||^2 * w_i, minimum at c.
        let c = [Vec2::new(1.0, -2.0), Vec2::new(0.5, 0.25)];
        let w = [1.0, 10.0];
        let cfg = OptimizerConfig {
            max_iterations: 200,
            max_step_m: 10.0,
            ..OptimizerConfig::default()
        };
        let r = minimize(&[Vec2::zeros(), Vec2::zeros()], &cfg, |x, g| {
            let mut f = 0.0;
            for i in 0..2 {
                let e = x[i] - c[i];
                f += w[i] * e.norm_squared();
                g[i] = 2.0 * w[i] * e;
            }
            f
        });
        assert!(r.cost < 1e-8, "{r:?}");
        assert!((r.trajectory[0] - c[0]).norm() < 1e-4);
        assert!(r.cost <= r.initial_cost);
    }

    #[test]
    fn steps_are_capped() {
        let cfg = OptimizerConfig {
            max_iterations: 1,
            ..OptimizerConfig::default()
        };
        let r = minimize(&[Vec2::zeros()], &cfg, |x, g| {
            g[0] = 2.0 * (x[0] - Vec2::new(5.0, 0.0));
            (x[0] - Vec2::new(5.0, 0.0)).norm_squared()
        });
        assert!((r.trajectory[0].norm() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn non_finite_objective_leaves_the_input() {
        let r = minimize(
            &[Vec2::new(1.0, 1.0)],
            &OptimizerConfig::default(),
            |_, _| f64::NAN,
        );
        assert_eq!(r.trajectory, vec![Vec2::new(1.0, 1.0)]);
        assert_eq!(r.iterations, 0);
    }
}
