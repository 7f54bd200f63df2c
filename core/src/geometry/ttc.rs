//! TTC-based risk estimation (paper eq. 8-9).
//!
//! The image is split into a centre region and two side regions. For each, the first decile
//! of the valid obstacle depth samples is the robust distance statistic `z`. From two frames
//! the approach speed is `v_t = (z_{t-1} - z_t) / dt` (eq. 8) and, for `v_t > 0`,
//! `TTC_t = z_t / v_t` (eq. 9). The planner enters emergency mode when `TTC_t < tau_ttc` or the
//! centre decile is below `d_safe`, and suppresses lateral motion toward a side whose decile
//! is below `d_side`. What the planner does in emergency mode and with side suppression, and
//! where, is listed in [`crate::planner::emergency`].
//!
//! Beyond the paper: a sample is valid when it passes the same range and height-band filter
//! as back-projection (the floor is not an obstacle), a region needs `min_samples` samples to
//! report a decile (a few flying pixels cannot trigger an emergency), and the approach speed
//! is low-pass filtered, since one frame at 30 Hz moves the robot only 13 mm, less than the
//! depth noise.
//!
//! # Configuration (`[ttc]`)
//! | key | default | why |
//! |---|---|---|
//! | `center_width` | 0.40 | fraction of the image width; at 385 px focal length it covers the Go2's 0.81 m swept corridor (0.31 m body + 2 x 0.25 m d_s) from 1.2 m on |
//! | `side_width` | 0.25 | fraction of the width at each edge: bearings 23-40 deg off axis |
//! | `row_band` | [0.1, 0.9] | rows used, as fractions of the height; the outermost rows carry lens-edge artefacts |
//! | `quantile` | 0.1 | the paper's first decile |
//! | `min_samples` | 20 | samples needed in a region for a decile (about 9 x 9 px at stride 2) |
//! | `tau_ttc_s` | 1.5 | EGO-Planner stops at 1.0 s; +0.5 s covers the ~170 ms perception-to-brake chain and the Go2's gait deceleration at 0.4 m/s |
//! | `d_safe_m` | 0.50 | depth from the camera: 0.05 m camera-to-nose + 0.25 m d_s + 0.2 m stopping distance from 0.4 m/s |
//! | `d_side_m` | 0.60 | at the side regions' 23-40 deg bearings, 0.6 m depth is 0.25-0.5 m lateral: half width 0.155 m + d_s 0.25 m |
//! | `speed_filter` | 0.3 | weight of the newest approach-speed sample (EMA); time constant about 3 frames at 30 Hz |
//! | `max_dt_s` | 0.5 | frames further apart than this (or out of order) reset the speed estimate |
//! | `blind_fraction` | 0.8 | centre region this empty (depth 0) while ... |
//! | `blind_latch_m` | 1.0 | ... the last centre depth was nearer than this: emergency (blind) |
//!
//! Too-near readings (inside the height band, nearer than the back-projection's
//! `min_range_m`) count as centre and side samples: an obstacle that close must stop the
//! robot, not vanish. A stereo camera returns no depth at all below its minimum range, so an
//! obstacle that was near and then fills the view leaves the centre region empty: that is
//! the blind latch. Open space never looks like it, because the floor stays valid.

use serde::{Deserialize, Serialize};

use super::backproject::{BackProjectionConfig, RowGeometry};
use super::frame::DepthFrame;
use crate::error::ConfigError;

/// TTC estimator settings (TOML section `[ttc]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TtcConfig {
    /// Width of the centre region, fraction of the image width.
    pub center_width: f64,
    /// Width of each side region, fraction of the image width.
    pub side_width: f64,
    /// First and last row used, fractions of the image height.
    #[serde(deserialize_with = "crate::config::exact_array")]
    pub row_band: [f64; 2],
    /// Quantile used as the region's depth statistic (0.1 = first decile).
    pub quantile: f64,
    /// Samples needed for a region to report a depth.
    pub min_samples: usize,
    /// TTC threshold tau_ttc, seconds.
    pub tau_ttc_s: f64,
    /// Centre safety distance d_safe, metres.
    pub d_safe_m: f64,
    /// Side suppression distance d_side, metres.
    pub d_side_m: f64,
    /// Weight of the newest approach-speed sample in its exponential filter, (0, 1].
    pub speed_filter: f64,
    /// Largest frame interval used for the approach speed, seconds.
    pub max_dt_s: f64,
    /// Invalid fraction of the centre region that counts as blind, (0, 1].
    pub blind_fraction: f64,
    /// Blindness is an emergency when the last centre depth was below this, metres.
    pub blind_latch_m: f64,
}

impl Default for TtcConfig {
    fn default() -> Self {
        Self {
            center_width: 0.40,
            side_width: 0.25,
            row_band: [0.1, 0.9],
            quantile: 0.1,
            min_samples: 20,
            tau_ttc_s: 1.5,
            d_safe_m: 0.50,
            d_side_m: 0.60,
            speed_filter: 0.3,
            max_dt_s: 0.5,
            blind_fraction: 0.8,
            blind_latch_m: 1.0,
        }
    }
}

impl TtcConfig {
    /// Checks fractions, thresholds and the filter weight; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let k = |n: &str| format!("ttc.{n}");
        let frac = |v: f64| v.is_finite() && v > 0.0 && v <= 1.0;
        if !frac(self.center_width) {
            return Err(ConfigError::new(k("center_width"), "must be in (0, 1]"));
        }
        if !(frac(self.side_width) && self.side_width <= 0.5) {
            return Err(ConfigError::new(k("side_width"), "must be in (0, 0.5]"));
        }
        let [r0, r1] = self.row_band;
        if !(r0.is_finite() && r1.is_finite() && 0.0 <= r0 && r0 < r1 && r1 <= 1.0) {
            return Err(ConfigError::new(
                k("row_band"),
                "must be [start, end] with 0 <= start < end <= 1",
            ));
        }
        if !(self.quantile.is_finite() && (0.0..=1.0).contains(&self.quantile)) {
            return Err(ConfigError::new(k("quantile"), "must be in [0, 1]"));
        }
        if self.min_samples == 0 {
            return Err(ConfigError::new(k("min_samples"), "must be at least 1"));
        }
        ConfigError::require_non_negative(
            "ttc",
            &[
                ("tau_ttc_s", self.tau_ttc_s),
                ("d_safe_m", self.d_safe_m),
                ("d_side_m", self.d_side_m),
                ("max_dt_s", self.max_dt_s),
                ("blind_latch_m", self.blind_latch_m),
            ],
        )?;
        if !frac(self.blind_fraction) {
            return Err(ConfigError::new(k("blind_fraction"), "must be in (0, 1]"));
        }
        if !frac(self.speed_filter) {
            return Err(ConfigError::new(k("speed_filter"), "must be in (0, 1]"));
        }
        Ok(())
    }
}

/// Robust depth statistic (the configured quantile) of each region, metres; `None` when the
/// region has too few valid obstacle samples (nothing there).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RegionDepths {
    /// Centre region.
    pub center: Option<f64>,
    /// Left region (image columns at small u; robot +y).
    pub left: Option<f64>,
    /// Right region (image columns at large u; robot -y).
    pub right: Option<f64>,
    /// Fraction of the centre region's sampled pixels with no depth (0).
    pub center_invalid_fraction: f64,
}

/// The risk estimate for one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RiskEstimate {
    /// Region depths.
    pub depths: RegionDepths,
    /// Filtered approach speed toward the centre obstacle, m/s (positive = approaching).
    pub approach_speed_mps: Option<f64>,
    /// Time to contact, seconds; `None` when not approaching.
    pub ttc_s: Option<f64>,
    /// TTC below tau_ttc.
    pub ttc_triggered: bool,
    /// Centre depth below d_safe.
    pub distance_triggered: bool,
    /// Emergency mode (either trigger).
    pub emergency: bool,
    /// Left free space below d_side: suppress motion to the left.
    pub suppress_left: bool,
    /// Right free space below d_side: suppress motion to the right.
    pub suppress_right: bool,
    /// The centre went blind right after an obstacle was near (an emergency).
    pub blind: bool,
}

/// First-quantile statistic: the value at sorted index `floor(q * (n - 1))` (nearest rank,
/// rounding down, so it never interpolates toward a farther sample). Reorders `values`.
pub fn quantile(values: &mut [f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let idx =
        ((q.clamp(0.0, 1.0) * (values.len() - 1) as f64).floor() as usize).min(values.len() - 1);
    let (_, v, _) = values.select_nth_unstable_by(idx, f64::total_cmp);
    Some(*v)
}

/// Stateful TTC estimator: keeps the previous centre depth, its time stamp and the filtered
/// approach speed.
#[derive(Debug, Clone)]
pub struct TtcEstimator {
    config: TtcConfig,
    previous: Option<(f64, f64)>,
    speed: Option<f64>,
    last_center: Option<f64>,
    scratch: [Vec<f64>; 3],
}

impl TtcEstimator {
    /// A new estimator with no history.
    pub fn new(config: TtcConfig) -> Self {
        Self {
            config,
            previous: None,
            speed: None,
            last_center: None,
            scratch: [Vec::new(), Vec::new(), Vec::new()],
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TtcConfig {
        &self.config
    }

    /// Forgets the history (after a pause or a mode change).
    pub fn reset(&mut self) {
        self.previous = None;
        self.speed = None;
        self.last_center = None;
    }

    /// Region depths of `frame`, using `bp`'s range limits, height band and stride to decide
    /// which pixels are obstacle samples.
    pub fn region_depths(&mut self, frame: &DepthFrame, bp: &BackProjectionConfig) -> RegionDepths {
        let rows = RowGeometry::new(frame, bp);
        let w = frame.width() as usize;
        let h = frame.height() as usize;
        let stride = bp.stride.max(1) as usize;
        let cfg = &self.config;
        let col = |f: f64| ((f * w as f64).round() as usize).min(w);
        let side = col(cfg.side_width);
        let c0 = col(0.5 - cfg.center_width / 2.0);
        let c1 = col(0.5 + cfg.center_width / 2.0);
        let regions = [(c0, c1), (0, side), (w - side, w)];
        let r0 = ((cfg.row_band[0] * h as f64).round() as usize).min(h);
        let r1 = ((cfg.row_band[1] * h as f64).round() as usize).min(h);
        for s in &mut self.scratch {
            s.clear();
        }
        let depth = frame.depth_mm();
        let (mut center_pixels, mut center_invalid) = (0usize, 0usize);
        for v in (r0.div_ceil(stride) * stride..r1).step_by(stride) {
            let row = &depth[v * w..(v + 1) * w];
            for (i, &(a, b)) in regions.iter().enumerate() {
                let end = b.max(a);
                let start = (a.div_ceil(stride) * stride).min(end);
                for &mm in row[start..end].iter().step_by(stride) {
                    if i == 0 {
                        center_pixels += 1;
                        center_invalid += usize::from(mm == 0);
                    }
                    if rows.is_risk_sample(v, mm) {
                        self.scratch[i].push(f64::from(mm) * 0.001);
                    }
                }
            }
        }
        let min = cfg.min_samples;
        let q = cfg.quantile;
        let [c, l, r] = &mut self.scratch;
        let stat = |s: &mut Vec<f64>| {
            if s.len() >= min { quantile(s, q) } else { None }
        };
        RegionDepths {
            center: stat(c),
            left: stat(l),
            right: stat(r),
            center_invalid_fraction: if center_pixels == 0 {
                0.0
            } else {
                center_invalid as f64 / center_pixels as f64
            },
        }
    }

    /// Region depths of `frame`, then [`TtcEstimator::assess`] at the frame's time stamp.
    pub fn update(&mut self, frame: &DepthFrame, bp: &BackProjectionConfig) -> RiskEstimate {
        let depths = self.region_depths(frame, bp);
        self.assess(frame.stamp_s(), depths)
    }

    /// Updates the approach speed (eq. 8, filtered) with the centre depth at `stamp_s` and
    /// evaluates TTC (eq. 9), emergency mode and side suppression.
    pub fn assess(&mut self, stamp_s: f64, depths: RegionDepths) -> RiskEstimate {
        let cfg = &self.config;
        let blind = depths.center.is_none()
            && depths.center_invalid_fraction >= cfg.blind_fraction
            && self.last_center.is_some_and(|z| z < cfg.blind_latch_m);
        if blind {
            // Keep the history: the obstacle is still there, only unseen.
            return RiskEstimate {
                depths,
                approach_speed_mps: self.speed,
                ttc_s: None,
                ttc_triggered: false,
                distance_triggered: false,
                emergency: true,
                suppress_left: depths.left.is_some_and(|z| z < cfg.d_side_m),
                suppress_right: depths.right.is_some_and(|z| z < cfg.d_side_m),
                blind: true,
            };
        }
        self.last_center = depths.center;
        let mut speed = None;
        if let (Some((t_prev, z_prev)), Some(z)) = (self.previous, depths.center) {
            let dt = stamp_s - t_prev;
            if dt > 0.0 && dt <= cfg.max_dt_s {
                let raw = (z_prev - z) / dt;
                speed = Some(match self.speed {
                    Some(s) => cfg.speed_filter * raw + (1.0 - cfg.speed_filter) * s,
                    None => raw,
                });
            }
        }
        self.speed = speed;
        self.previous = depths.center.map(|z| (stamp_s, z));

        let ttc_s = match (speed, depths.center) {
            (Some(v), Some(z)) if v > 0.0 => Some(z / v),
            _ => None,
        };
        let ttc_triggered = ttc_s.is_some_and(|t| t < cfg.tau_ttc_s);
        let distance_triggered = depths.center.is_some_and(|z| z < cfg.d_safe_m);
        RiskEstimate {
            depths,
            approach_speed_mps: speed,
            ttc_s,
            ttc_triggered,
            distance_triggered,
            emergency: ttc_triggered || distance_triggered,
            suppress_left: depths.left.is_some_and(|z| z < cfg.d_side_m),
            suppress_right: depths.right.is_some_and(|z| z < cfg.d_side_m),
            blind: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::frame::{CameraMount, Intrinsics};

    #[test]
    fn decile_of_known_values() {
        // 1..=10: floor(0.1 * 9) = 0 -> 1; 1..=21: floor(0.1 * 20) = 2 -> 3.
        let mut a: Vec<f64> = (1..=10).rev().map(f64::from).collect();
        assert_eq!(quantile(&mut a, 0.1), Some(1.0));
        let mut b: Vec<f64> = (1..=21).rev().map(f64::from).collect();
        assert_eq!(quantile(&mut b, 0.1), Some(3.0));
        assert_eq!(quantile(&mut [], 0.1), None);
    }

    fn frame(fill: impl Fn(u32, u32) -> u16, stamp: f64) -> DepthFrame {
        let intr = Intrinsics::default();
        let mut d = Vec::new();
        for v in 0..intr.height {
            for u in 0..intr.width {
                d.push(fill(u, v));
            }
        }
        DepthFrame::new(d, intr, CameraMount::default(), stamp).unwrap()
    }

    #[test]
    fn region_decile_of_known_image() {
        // Centre columns 192..448: left half of them at 1.0 m, right half at 2.0 m
        // -> decile 1.0. Left edge region at 0.5 m, right edge region empty.
        let f = frame(
            |u, _| match u {
                0..160 => 500,
                192..320 => 1000,
                320..448 => 2000,
                _ => 0,
            },
            0.0,
        );
        let mut est = TtcEstimator::new(TtcConfig::default());
        let d = est.region_depths(&f, &BackProjectionConfig::default());
        assert_eq!(d.center, Some(1.0));
        assert_eq!(d.left, Some(0.5));
        assert_eq!(d.right, None);
    }

    #[test]
    fn eq8_eq9_ttc_of_known_frame_pair() {
        // z: 2.0 m at t = 0, 1.9 m at t = 0.1 s -> v = 1.0 m/s, TTC = 1.9 s.
        let mut est = TtcEstimator::new(TtcConfig::default());
        let a = est.update(&frame(|_, _| 2000, 0.0), &BackProjectionConfig::default());
        assert_eq!(a.ttc_s, None);
        let b = est.update(&frame(|_, _| 1900, 0.1), &BackProjectionConfig::default());
        assert!((b.approach_speed_mps.unwrap() - 1.0).abs() < 1e-9);
        assert!((b.ttc_s.unwrap() - 1.9).abs() < 1e-9);
        assert!(!b.emergency);
        // Next: 1.8 m at 0.2 s, raw 1.0, filtered 1.0 -> TTC 1.8 s; 1.7 at 0.3 -> 1.7 s.
        let _ = est.assess(
            0.2,
            RegionDepths {
                center: Some(1.8),
                ..Default::default()
            },
        );
        let c = est.assess(
            0.3,
            RegionDepths {
                center: Some(1.4),
                ..Default::default()
            },
        );
        // raw = 4.0, filtered = 0.3 * 4 + 0.7 * 1 = 1.9 -> TTC = 1.4 / 1.9.
        assert!((c.approach_speed_mps.unwrap() - 1.9).abs() < 1e-9);
        assert!((c.ttc_s.unwrap() - 1.4 / 1.9).abs() < 1e-9);
        assert!(c.ttc_triggered && c.emergency && !c.distance_triggered);
    }

    /// Eq. 9 holds only for `v_t > 0`; the d_safe trigger.
    #[test]
    fn receding_or_stale_gives_no_ttc_and_near_gives_emergency() {
        let cfg = TtcConfig::default();
        let mut est = TtcEstimator::new(cfg.clone());
        let at = |z: f64| RegionDepths {
            center: Some(z),
            ..Default::default()
        };
        est.assess(0.0, at(1.0));
        let r = est.assess(0.1, at(1.2));
        assert_eq!(r.ttc_s, None);
        assert!(r.approach_speed_mps.unwrap() < 0.0);
        // A gap longer than max_dt resets the estimate.
        let r = est.assess(5.0, at(1.0));
        assert_eq!(r.approach_speed_mps, None);
        // Out-of-order stamps too.
        let r = est.assess(4.0, at(0.9));
        assert_eq!(r.approach_speed_mps, None);
        let r = est.assess(4.1, at(0.45));
        assert!(r.distance_triggered && r.emergency);
        let r = est.assess(
            4.2,
            RegionDepths {
                center: None,
                left: Some(0.59),
                right: Some(0.61),
                ..Default::default()
            },
        );
        assert!(!r.emergency && r.suppress_left && !r.suppress_right);
    }

    #[test]
    fn too_near_readings_trigger_and_blindness_after_near_latches() {
        let bp = BackProjectionConfig::default();
        let mut est = TtcEstimator::new(TtcConfig::default());
        // A wall at 0.15 m: below min_range_m, still an emergency.
        let r = est.update(&frame(|_, _| 150, 0.0), &bp);
        assert_eq!(r.depths.center, Some(0.15));
        assert!(r.distance_triggered && r.emergency && !r.blind);
        // Then the camera returns nothing: blind, still an emergency.
        let r = est.update(&frame(|_, _| 0, 0.1), &bp);
        assert!(r.blind && r.emergency, "{r:?}");
        assert!((r.depths.center_invalid_fraction - 1.0).abs() < 1e-12);
        // Far from everything, an empty view is not blindness.
        let mut est = TtcEstimator::new(TtcConfig::default());
        est.update(&frame(|_, _| 3000, 0.0), &bp);
        let r = est.update(&frame(|_, _| 0, 0.1), &bp);
        assert!(!r.blind && !r.emergency);
    }

    #[test]
    fn narrow_regions_with_a_coarse_stride_do_not_panic() {
        let cfg = TtcConfig {
            center_width: 0.001,
            side_width: 0.001,
            ..TtcConfig::default()
        };
        let bp = BackProjectionConfig {
            stride: 7,
            ..BackProjectionConfig::default()
        };
        let mut est = TtcEstimator::new(cfg);
        let d = est.region_depths(&frame(|_, _| 1000, 0.0), &bp);
        assert_eq!(d.center, None);
    }

    #[test]
    fn floor_is_not_an_obstacle_for_ttc() {
        let intr = Intrinsics::default();
        let h = CameraMount::default().height_m;
        let f = frame(
            |_, v| {
                if v as f64 > intr.cy + 1.0 {
                    (h * intr.fy / (v as f64 - intr.cy) * 1000.0).min(65535.0) as u16
                } else {
                    0
                }
            },
            0.0,
        );
        let mut est = TtcEstimator::new(TtcConfig::default());
        let d = est.region_depths(&f, &BackProjectionConfig::default());
        assert_eq!((d.center, d.left, d.right), (None, None, None));
        // The upper half has no return, the floor half is valid: not blind.
        assert!(d.center_invalid_fraction < TtcConfig::default().blind_fraction);
    }
}
