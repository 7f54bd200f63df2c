//! Smoothness cost (paper eq. 11): `J_s(q) = sum_{i=2..M-1} ||q_{i+1} - 2 q_i + q_{i-1}||^2`
//! over the trajectory's own waypoints q_1..q_M (1-based, as in the paper).
//!
//! Gradient: with `e_i = q_{i+1} - 2 q_i + q_{i-1}`, `e_i` adds `2 e_i` to q_{i+1} and
//! q_{i-1} and `-4 e_i` to q_i.

use crate::Vec2;

/// J_s (eq. 11) of `q`.
pub fn smoothness_cost(q: &[Vec2]) -> f64 {
    q.windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).norm_squared())
        .sum()
}

/// Adds `scale * dJ_s/dq` to `grad`.
pub fn smoothness_gradient(q: &[Vec2], scale: f64, grad: &mut [Vec2]) {
    if grad.len() < q.len() {
        return;
    }
    for i in 1..q.len().saturating_sub(1) {
        let e = q[i + 1] - 2.0 * q[i] + q[i - 1];
        grad[i + 1] += 2.0 * scale * e;
        grad[i] -= 4.0 * scale * e;
        grad[i - 1] += 2.0 * scale * e;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq11_smoothness_of_known_trajectory() {
        // (0,0) (1,0) (2,1) (3,1): e_2 = (0, 1), e_3 = (0, -1) -> J_s = 2.
        let q = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(3.0, 1.0),
        ];
        assert!((smoothness_cost(&q) - 2.0).abs() < 1e-15);
        let mut g = vec![Vec2::zeros(); 4];
        smoothness_gradient(&q, 1.0, &mut g);
        // q1: 2 e_2 = (0, 2); q2: -4 e_2 + 2 e_3 = (0, -6); q3: 2 e_2 - 4 e_3 = (0, 6);
        // q4: 2 e_3 = (0, -2).
        let want = [(0.0, 2.0), (0.0, -6.0), (0.0, 6.0), (0.0, -2.0)];
        for (g, w) in g.iter().zip(want) {
            assert!((g - Vec2::new(w.0, w.1)).norm() < 1e-15, "{g:?}");
        }
        // A straight line at constant spacing costs nothing; two points have no J_s.
        let line: Vec<Vec2> = (0..5).map(|i| Vec2::new(0.3 * i as f64, 0.1)).collect();
        assert!(smoothness_cost(&line) < 1e-24);
        assert_eq!(smoothness_cost(&q[..2]), 0.0);
    }
}
