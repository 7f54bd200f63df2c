//! Trajectory selection (paper eq. 14): `q*_t = argmin_q C(q)` over the scored candidates.
//!
//! [`select_argmin`] picks the candidate with the smallest total cost C(q) (eq. 10, as
//! computed by [`super::cost::Objective`]). The planner calls it in the modes that score
//! candidates (`full`, `gradient`, `ttc`, see [`crate::config`]) with the refined
//! candidates' totals; `apf` and `raw` take candidate 0 without scoring.
//!
//! Ordering: a NaN or infinite cost (including `-inf`) ranks after every finite cost, and
//! ties go to the lowest index. Costs are compared with [`f64::total_cmp`], so `-0.0` ranks
//! before `0.0`.

/// A non-finite cost ranks last.
fn finite_or_inf(c: f64) -> f64 {
    if c.is_finite() { c } else { f64::INFINITY }
}

/// Eq. 14: the index of the smallest cost in `costs` (candidate order).
///
/// - NaN, `inf` and `-inf` count as `+inf`: a candidate whose cost could not be evaluated
///   never beats one with a finite cost.
/// - Ties, including all costs non-finite, go to the first (lowest) index.
/// - Comparison is [`f64::total_cmp`] on the mapped values: `-0.0` is below `0.0`.
/// - No costs at all: 0 (the planner validates that there is at least one candidate).
pub fn select_argmin(costs: impl IntoIterator<Item = f64>) -> usize {
    costs
        .into_iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| finite_or_inf(*a).total_cmp(&finite_or_inf(*b)))
        .map_or(0, |(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq14_argmin_of_known_costs() {
        // C = 3.5, -1.25, 2.0: the minimum -1.25 is candidate 1.
        assert_eq!(select_argmin([3.5, -1.25, 2.0]), 1);
        // A single candidate is selected whatever its cost.
        assert_eq!(select_argmin([7.0]), 0);
    }

    #[test]
    fn eq14_ties_go_to_the_lowest_index() {
        // 2.0, 0.5, 0.5: two equal minima, the first (index 1) wins.
        assert_eq!(select_argmin([2.0, 0.5, 0.5]), 1);
        assert_eq!(select_argmin([4.0, 4.0, 4.0]), 0);
        // total_cmp: -0.0 is below 0.0.
        assert_eq!(select_argmin([0.0, -0.0]), 1);
    }

    #[test]
    fn eq14_non_finite_costs_rank_last() {
        // -inf would be the smallest number; it ranks as +inf, like NaN: 4.0 (index 1) wins.
        assert_eq!(
            select_argmin([f64::NAN, 4.0, f64::NEG_INFINITY, f64::INFINITY]),
            1
        );
        // The largest finite cost still beats every non-finite one.
        assert_eq!(select_argmin([f64::INFINITY, f64::MAX]), 1);
        // All non-finite: a tie, so the first.
        assert_eq!(
            select_argmin([f64::NAN, f64::NEG_INFINITY, f64::INFINITY]),
            0
        );
        assert_eq!(select_argmin(std::iter::empty()), 0);
    }
}
