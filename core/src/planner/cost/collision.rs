//! Collision cost (paper eq. 12): `J_c(q) = sum_{i=1..M} max(0, d_s - delta_i)^3`.
//!
//! Gradient: `dJ_c/dq = sum_i -3 max(0, d_s - delta_i)^2 d delta_i / dq`. The cubic is zero
//! with zero slope and curvature at `delta_i = d_s`, so the cost switches on smoothly.

use super::add_delta_gradient;
use crate::Vec2;
use crate::planner::footprint::WaypointClearance;

/// J_c (eq. 12) for a clearance profile.
pub fn collision_cost(profile: &[WaypointClearance], d_s: f64) -> f64 {
    profile
        .iter()
        .map(|c| (d_s - c.delta).max(0.0).powi(3))
        .sum()
}

/// Adds `scale * dJ_c/dq` to `grad`.
pub fn collision_gradient(profile: &[WaypointClearance], d_s: f64, scale: f64, grad: &mut [Vec2]) {
    for c in profile {
        let pen = (d_s - c.delta).max(0.0);
        if pen > 0.0 {
            add_delta_gradient(c, -3.0 * pen * pen * scale, grad);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq12_collision_cost_of_known_clearances() {
        // d_s = 0.25; deltas 0.05, 0.25, 1.0 -> 0.2^3 + 0 + 0 = 0.008.
        let p: Vec<WaypointClearance> = [0.05, 0.25, 1.0]
            .iter()
            .map(|&delta| WaypointClearance {
                delta,
                grad: [Some((0, Vec2::new(1.0, 0.0))), None, None],
            })
            .collect();
        assert!((collision_cost(&p, 0.25) - 0.008).abs() < 1e-15);
        let mut g = vec![Vec2::zeros(); 1];
        collision_gradient(&p, 0.25, 1.0, &mut g);
        // -3 * 0.2^2 * (1, 0) = (-0.12, 0).
        assert!((g[0] - Vec2::new(-0.12, 0.0)).norm() < 1e-15);
    }
}
