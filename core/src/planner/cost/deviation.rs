//! Deviation cost J_d (a term of paper eq. 10): how far the refined trajectory has moved
//! from the original semantic candidate. The paper names the term without a formula; we use
//! the squared distance `J_d(q) = sum_{i=1..M} ||q_i - q_i^0||^2`, gradient `2 (q_i - q_i^0)`.

use crate::Vec2;

/// J_d of `q` against the original candidate `q0`.
pub fn deviation_cost(q: &[Vec2], q0: &[Vec2]) -> f64 {
    q.iter().zip(q0).map(|(a, b)| (a - b).norm_squared()).sum()
}

/// Adds `scale * dJ_d/dq` to `grad`.
pub fn deviation_gradient(q: &[Vec2], q0: &[Vec2], scale: f64, grad: &mut [Vec2]) {
    for ((g, a), b) in grad.iter_mut().zip(q).zip(q0) {
        *g += 2.0 * scale * (a - b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// J_d of eq. 10 (our formula), by hand.
    #[test]
    fn deviation_of_known_pair() {
        // Offsets (0.3, 0.4) and (0, -1): 0.25 + 1 = 1.25; gradient 2 * offset.
        let q0 = [Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0)];
        let q = [Vec2::new(1.3, 0.4), Vec2::new(2.0, -1.0)];
        assert!((deviation_cost(&q, &q0) - 1.25).abs() < 1e-15);
        let mut g = vec![Vec2::zeros(); 2];
        deviation_gradient(&q, &q0, 1.0, &mut g);
        assert!((g[0] - Vec2::new(0.6, 0.8)).norm() < 1e-12);
        assert!((g[1] - Vec2::new(0.0, -2.0)).norm() < 1e-12);
    }
}
