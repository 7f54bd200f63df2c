//! Emergency mode and side suppression (paper section 3.2, "TTC-Based Risk Estimation"): every
//! effect in one place, with where it lives and what configures it.
//!
//! The paper: when `TTC_t < tau_ttc` (eq. 8-9) or the centre depth is below `d_safe`, "the
//! high-risk components of the candidate motion are strongly suppressed, and the control
//! command is temporally smoothed over a short horizon"; when the free space on one side is
//! small, "the motion component along that direction is also suppressed". The code spreads
//! this over the TTC estimator, the reshaping, the objective, this module's clamp, the
//! smoother and the controller; the tables below list each piece. Defaults are those of
//! [`crate::Config::default`].
//!
//! # Which modes
//!
//! The risk estimate is computed on every frame in every mode ([`super::PlanOutput::risk`];
//! the bridge's telemetry reports `risk.emergency`, i.e. detected). Emergency handling and
//! side suppression are *applied* only where [`crate::Mode::uses_ttc`] holds (`full`, `ttc`):
//! [`super::Planner::plan_on`] sets `emergency = mode.uses_ttc() && risk.emergency`, reported
//! as [`super::PlanOutput::emergency`]. `gradient`, `apf` and `raw` ignore both.
//!
//! # Entry: [`crate::geometry::ttc`], `TtcEstimator::assess`
//!
//! Region depths come from `TtcEstimator::region_depths`: the configured quantile of the
//! valid samples in the centre and the two side regions; a region with fewer than
//! `min_samples` samples reports none. A sample is valid when it is inside the height band
//! at any depth up to `max_range_m`, including readings nearer than `min_range_m`
//! (`RowGeometry::is_risk_sample` in [`crate::geometry::backproject`]).
//!
//! | trigger | condition | keys (defaults) |
//! |---|---|---|
//! | `ttc_triggered` | `TTC_t = z_c / v_t < tau_ttc_s` (eq. 9), only for `v_t > 0`; `v_t` is the approach speed of eq. 8 from consecutive centre depths, EMA-filtered, and none when either centre depth is missing or the frames are more than `max_dt_s` apart or out of order | `[ttc] tau_ttc_s` (1.5 s), `speed_filter` (0.3), `max_dt_s` (0.5 s) |
//! | `distance_triggered` | centre depth `z_c < d_safe_m` | `[ttc] d_safe_m` (0.50 m) |
//! | `blind` (beyond the paper) | the centre region reports no depth, at least `blind_fraction` of its sampled pixels are 0, and the previous non-blind frame's centre depth was below `blind_latch_m` | `[ttc] blind_fraction` (0.8), `blind_latch_m` (1.0 m) |
//! | region statistic | `z` = quantile of the region's samples, `min_samples` needed | `[ttc] quantile` (0.1), `min_samples` (20), `center_width` (0.40), `side_width` (0.25), `row_band` ([0.1, 0.9]); `[backprojection] min_height_m` (0.05 m), `max_height_m` (0.60 m), `max_range_m` (5.0 m), `stride` (2) |
//!
//! `RiskEstimate::emergency` is `ttc_triggered || distance_triggered`, or `true` on a blind
//! frame. Side suppression is computed on every frame (blind ones too), independently of
//! emergency: `suppress_left` when the left region's depth is below `d_side_m`,
//! `suppress_right` likewise (`[ttc] d_side_m`, 0.60 m).
//!
//! # Effects, in pipeline order
//!
//! | # | effect | where | keys (defaults) |
//! |---|---|---|---|
//! | 1 | Forward suppression of the candidates: the x component of every waypoint with `x > 0` is multiplied by `emergency_forward_scale`; waypoints behind the robot keep their x | `planner/reshape.rs`, [`super::reshape::reshape`] | `[reshape] emergency_forward_scale` (0.0: no forward motion) |
//! | 2 | Side suppression (emergency or not): the y component of every waypoint toward a suppressed side (`y > 0` for left, `y < 0` for right) is multiplied by `side_scale` | `planner/reshape.rs`, [`super::reshape::reshape`] | `[reshape] side_scale` (0.0), `[ttc] d_side_m` (0.60 m) |
//! | 3 | The progress reward R_p leaves C(q) for refinement and for selection, so neither can pull the trajectory forward again (the other four terms stay; `CostBreakdown::progress` is still reported) | `planner/mod.rs`, [`super::Planner::plan_on`] (`progress_enabled: !emergency`); `planner/cost/mod.rs`, `Objective::progress_on` | `[cost.progress] enabled` (true), `weight` (0.5) when not in emergency |
//! | 4 | Forward clamp on the tracked waypoint: after refinement and selection, `w_t.x` is at most the reshaped (pre-refinement) candidate's x at the same index, so refinement never restores forward motion; y is left to refinement | this module, [`clamp_forward`], called from [`super::Planner::plan_on`] | `[control] waypoint_index` (2, clamped to M - 1) |
//! | 5 | Emergency smoothing (eq. 15 with a second factor): the lateral component is smoothed with `emergency_beta` instead of `beta`; on emergency frames the forward component is `min(smoothed, w_t.x)`, so braking passes at once (the first sample after a reset passes unfiltered, as always) | `planner/smoothing.rs`, `Smoother::smooth_waypoint` | `[smoothing] emergency_beta` (0.85), `beta` (0.6) |
//! | 6 | The PD rule turns in place: a smoothed waypoint with `x < eps` (every waypoint once forward motion is suppressed) gives `v = 0`, `w = sign(y) pi / (2 dt_s)`, bounded to `max_w_radps` | `control.rs`, [`crate::control::pd_control`] | `[control] eps` (1e-8), `dt_s` (0.25 s), `max_w_radps` (0.8 rad/s) |
//! | 6a | One turning direction (beyond the paper, `full` only, emergency or not): while the PD rule turns in place, the direction of the first in-place frame holds until the smoothed waypoint is ahead again (`x >= eps`), so a turn is completed instead of reversed by the next frame's noise or a side suppression that comes and goes; a first frame with no lateral component (both sides suppressed in front of a flat wall) turns toward the side region with more depth (left on a tie) | this module, [`TurnDirection`], called from [`super::Planner::plan_on`] | `[control] eps` (1e-8), `dt_s`, `max_w_radps` |
//! | 7 | Increment limits (always on in `full` and `ttc`, not emergency specific): v falls by at most `max_dv_down` per step, so with the defaults (smoothed `x <= 0`, hence `v = 0` from the PD rule) the first emergency frame commands `v = 0` from any speed up to 0.4 m/s; w changes by at most `max_dw` per step, also while turning in place | `planner/smoothing.rs`, `Smoother::limit_increments` | `[smoothing] max_dv_down` (0.4 m/s), `max_dv_up` (0.04 m/s), `max_dw` (0.1 rad/s) |
//! | 8 | Hard bounds, as on every frame | `control.rs`, [`crate::control::bound`] | `[control] max_v_mps` (0.4), `max_w_radps` (0.8) |
//!
//! # Release
//!
//! - There is no hysteresis on the triggers: emergency ends on the first frame on which TTC
//!   is not below `tau_ttc_s` (or there is no TTC: not approaching, no speed estimate yet),
//!   the centre depth is not below `d_safe_m` (or there is none), and the frame is not
//!   blind. A blind latch ends when the centre reports a depth again or less than
//!   `blind_fraction` of it is empty; while blind, the estimator keeps its history (the last
//!   centre depth and the approach speed), so the latch holds for as long as the view stays
//!   blind. Side suppression likewise ends as soon as the side's depth is not below
//!   `d_side_m` (or the side reports none).
//! - Effects 1, 3, 4 and the forward part of 5 stop on that frame.
//! - The lateral emergency smoothing of 5 outlasts the emergency: every emergency frame sets
//!   the hold to its stamp plus `emergency_hold_s` (`[smoothing]`, 0.5 s), and frames stamped
//!   up to then still use `emergency_beta` on y; x is smoothed with `beta` again at once.
//! - Forward speed comes back through the smoothing (`beta` on x) and the increment limit
//!   `max_dv_up` (0 to 0.4 m/s in 10 steps, 0.33 s at 30 Hz).
//! - The turning direction of 6a is released on the first frame whose smoothed waypoint is
//!   ahead (`x >= eps`), or is not finite.
//! - [`super::Planner::reset`] forgets the TTC history, the blind latch, the smoothing hold
//!   and the turning direction.

use crate::Vec2;
use crate::control::{Command, ControlConfig, pd_control};
use crate::geometry::RiskEstimate;

/// Effect 4: the tracked waypoint `waypoint` of the selected (refined) trajectory with its
/// forward component clamped to at most `reshaped`'s, the same waypoint of the candidate
/// after TTC reshaping and before refinement. The lateral component is kept.
pub fn clamp_forward(waypoint: Vec2, reshaped: Vec2) -> Vec2 {
    let mut w = waypoint;
    w.x = w.x.min(reshaped.x);
    w
}

/// Effect 6a: the direction of a turn in place, held from its first frame until the robot
/// tracks a waypoint ahead again.
///
/// Without it, a robot facing a flat wall turns whichever way the lateral component of the
/// frame's waypoint points; in front of a wall that component is noise, or is zeroed by side
/// suppression on one frame and not on the next, and the robot swings left and right in
/// place without ever turning away.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TurnDirection {
    /// +1 left, -1 right, while turning in place.
    side: Option<f64>,
}

impl TurnDirection {
    /// `command`, the PD rule's command for the smoothed waypoint `waypoint`, turning in
    /// place the held way. Ahead (`x >= eps`) or not finite: `command` unchanged, and the
    /// direction is released.
    pub fn direct(
        &mut self,
        waypoint: Vec2,
        command: Command,
        risk: &RiskEstimate,
        cfg: &ControlConfig,
    ) -> Command {
        if !(waypoint.x.is_finite() && waypoint.y.is_finite()) || waypoint.x >= cfg.eps {
            self.side = None;
            return command;
        }
        let side = *self
            .side
            .get_or_insert_with(|| first_side(waypoint.y, risk));
        // The PD rule's own turn in place (dx < eps), toward the held side.
        pd_control(Vec2::new(waypoint.x, side), cfg)
    }

    /// The held direction: +1 left, -1 right, none while not turning in place.
    pub fn side(&self) -> Option<f64> {
        self.side
    }

    /// Forgets the held direction.
    pub fn reset(&mut self) {
        self.side = None;
    }
}

/// The way a turn in place starts: toward the waypoint's side, or with no lateral component
/// toward the side region with more depth (a side with no depth reading counts as open),
/// left on a tie.
fn first_side(y: f64, risk: &RiskEstimate) -> f64 {
    if y > 0.0 {
        1.0
    } else if y < 0.0 {
        -1.0
    } else {
        let room = |d: Option<f64>| d.unwrap_or(f64::INFINITY);
        if room(risk.depths.right) > room(risk.depths.left) {
            -1.0
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::RegionDepths;

    #[test]
    fn a_turn_in_place_keeps_its_first_direction_until_the_waypoint_is_ahead() {
        let cfg = ControlConfig::default();
        let risk = RiskEstimate::default();
        let mut turn = TurnDirection::default();
        let pd = |w: Vec2| crate::control::pd_control(w, &cfg);
        // First in-place frame: toward the waypoint's side, right; pi / (2 * 0.25) = 6.28
        // rad/s bounded to 0.8.
        let behind_right = Vec2::new(-0.3, -0.01);
        let c = turn.direct(behind_right, pd(behind_right), &risk, &cfg);
        assert_eq!(c, Command { v: 0.0, w: -0.8 });
        assert_eq!(turn.side(), Some(-1.0));
        // The waypoint swings left (noise, a side suppression released): still right.
        for w in [
            Vec2::new(-0.3, 0.2),
            Vec2::new(0.0, 0.05),
            Vec2::new(-0.5, 0.0),
        ] {
            assert_eq!(
                turn.direct(w, pd(w), &risk, &cfg),
                Command { v: 0.0, w: -0.8 }
            );
        }
        // Ahead again: the PD rule's own command, and the direction is released.
        let ahead = Vec2::new(0.1, 0.02);
        assert_eq!(turn.direct(ahead, pd(ahead), &risk, &cfg), pd(ahead));
        assert_eq!(turn.side(), None);
        // The next turn starts afresh: left.
        let left = Vec2::new(-0.2, 0.3);
        assert_eq!(turn.direct(left, pd(left), &risk, &cfg).w, 0.8);
        // Not finite: unchanged (the PD rule's stop) and released.
        let bad = Vec2::new(f64::NAN, 0.0);
        assert_eq!(turn.direct(bad, pd(bad), &risk, &cfg), Command::STOP);
        assert_eq!(turn.side(), None);
    }

    #[test]
    fn with_no_lateral_component_a_turn_starts_toward_the_side_with_more_depth() {
        let cfg = ControlConfig::default();
        let flat = Vec2::new(0.0, 0.0);
        let depths = |left, right| RiskEstimate {
            depths: RegionDepths {
                left,
                right,
                ..RegionDepths::default()
            },
            ..RiskEstimate::default()
        };
        let first = |risk: &RiskEstimate| {
            let mut turn = TurnDirection::default();
            turn.direct(flat, crate::control::pd_control(flat, &cfg), risk, &cfg)
                .w
        };
        // The PD rule alone would not turn at all (sign(0) = 0).
        assert_eq!(crate::control::pd_control(flat, &cfg), Command::STOP);
        assert_eq!(first(&depths(Some(0.55), Some(0.58))), -0.8);
        assert_eq!(first(&depths(Some(0.58), Some(0.55))), 0.8);
        assert_eq!(first(&depths(Some(0.55), Some(0.55))), 0.8);
        assert_eq!(first(&depths(Some(0.55), None)), -0.8);
        assert_eq!(first(&depths(None, None)), 0.8);
    }

    #[test]
    fn forward_clamp_keeps_the_lateral_component() {
        // Refinement moved (0, 0.3) to (0.12, 0.25): x back to 0, y stays 0.25.
        assert_eq!(
            clamp_forward(Vec2::new(0.12, 0.25), Vec2::new(0.0, 0.3)),
            Vec2::new(0.0, 0.25)
        );
        // Already behind the reshaped waypoint: unchanged.
        assert_eq!(
            clamp_forward(Vec2::new(-0.05, -0.1), Vec2::new(0.0, 0.0)),
            Vec2::new(-0.05, -0.1)
        );
        // A backward reshaped waypoint (reshaping keeps x <= 0) bounds x at its own x.
        assert_eq!(
            clamp_forward(Vec2::new(0.02, 0.0), Vec2::new(-0.1, 0.1)),
            Vec2::new(-0.1, 0.0)
        );
    }
}
