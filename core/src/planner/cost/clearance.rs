//! Clearance reward R_c (a term of paper eq. 10): encourages larger clearance from nearby
//! obstacles.
//!
//! The paper names the term without a formula; we use the saturated sum
//! `R_c(q) = sum_{i=1..M} min(delta_i, c_max)`, so a waypoint gains by moving away from an
//! obstacle only while it is nearer than `c_max`, and open space is not chased forever.
//! Gradient: `d delta_i / dq` where `delta_i < c_max`, zero elsewhere.

use super::add_delta_gradient;
use crate::Vec2;
use crate::planner::footprint::WaypointClearance;

/// R_c for a clearance profile.
pub fn clearance_reward(profile: &[WaypointClearance], cap: f64) -> f64 {
    profile.iter().map(|c| c.delta.min(cap)).sum()
}

/// Adds `scale * dR_c/dq` to `grad`.
pub fn clearance_gradient(profile: &[WaypointClearance], cap: f64, scale: f64, grad: &mut [Vec2]) {
    for c in profile {
        if c.delta < cap {
            add_delta_gradient(c, scale, grad);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// R_c of eq. 10 (our formula), by hand.
    #[test]
    fn clearance_reward_of_known_clearances() {
        // cap 0.5: deltas 0.1, 0.7, inf -> 0.1 + 0.5 + 0.5 = 1.1.
        let p: Vec<WaypointClearance> = [0.1, 0.7, f64::INFINITY]
            .iter()
            .map(|&delta| WaypointClearance {
                delta,
                grad: [Some((0, Vec2::new(0.0, 2.0))), None, None],
            })
            .collect();
        assert!((clearance_reward(&p, 0.5) - 1.1).abs() < 1e-15);
        let mut g = vec![Vec2::zeros(); 1];
        clearance_gradient(&p, 0.5, 1.0, &mut g);
        assert!((g[0] - Vec2::new(0.0, 2.0)).norm() < 1e-15);
    }
}
