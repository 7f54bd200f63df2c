//! Progress reward R_p (a term of paper eq. 10): forward progress toward the goal. The paper
//! names the term without a formula; we use the displacement of the trajectory along the unit
//! goal direction g, `R_p(q) = g . (q_M - q_0) = g . q_M` (q_0 is the robot at the origin),
//! gradient `g` on q_M.
//!
//! With an image goal there is no metric goal position: the planner takes g from the caller
//! when it has one, else from the semantic candidates' consensus (see
//! [`crate::planner::goal_direction`]).

use crate::Vec2;

/// R_p of `q` toward the unit direction `g`.
pub fn progress_reward(q: &[Vec2], g: &Vec2) -> f64 {
    q.last().map_or(0.0, |last| g.dot(last))
}

/// Adds `scale * dR_p/dq` to `grad`.
pub fn progress_gradient(q: &[Vec2], g: &Vec2, scale: f64, grad: &mut [Vec2]) {
    if let Some(last) = grad.get_mut(q.len().wrapping_sub(1)) {
        *last += scale * g;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// R_p of eq. 10 (our formula), by hand.
    #[test]
    fn progress_of_known_trajectory() {
        // Final waypoint (2, 1) along g = (0.6, 0.8): 1.2 + 0.8 = 2.0.
        let q = [Vec2::new(1.0, 0.0), Vec2::new(2.0, 1.0)];
        let g = Vec2::new(0.6, 0.8);
        assert!((progress_reward(&q, &g) - 2.0).abs() < 1e-15);
        let mut grad = vec![Vec2::zeros(); 2];
        progress_gradient(&q, &g, 1.0, &mut grad);
        assert_eq!(grad[0], Vec2::zeros());
        assert!((grad[1] - g).norm() < 1e-15);
        assert_eq!(progress_reward(&[], &g), 0.0);
    }
}
