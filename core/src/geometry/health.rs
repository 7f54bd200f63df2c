//! Depth health: whether a depth frame shows the world (beyond the paper).
//!
//! The planner reads missing depth as free space: a pixel with no return adds no obstacle.
//! That is right for a healthy camera, whose lower image always sees the floor ahead, and
//! dangerous for a covered lens, a dead projector or a driver that sends zeros, which would
//! read as open space. So before a frame is planned on, [`assess`] checks the region the
//! planner relies on (the floor ahead: lower rows, centre columns) and reports a
//! [`DepthFault`] when:
//!
//! - **blind**: fewer than `min_valid_fraction` of its pixels have a return;
//! - **one depth**: it has returns, but all of them lie within `min_spread_m` of each other
//!   (a floor and noise never do; a stuck or synthetic image does), and they are not nearer
//!   than the nearest floor the mount lets the region see: a wall, door or cabinet square in
//!   front of the camera hides the whole floor region at that range and shows only its own
//!   flat face and the sensor's noise. That is an obstacle for the planner, which stops and
//!   turns away from it, not a fault (a fault there would hold the robot in front of every
//!   wall it approaches head-on);
//! - **beyond range**: more than `max_beyond_fraction` of its returns are farther than the
//!   sensor can measure (`sensor_max_m`).
//!
//! The bridge's safety monitor turns a fault into the stop reason `depth blind`, held while
//! the frames are faulty and released by the first healthy frame.
//!
//! # Configuration (`DepthCheckConfig`, `[safety.depth]` in the bridge)
//! | key | default | why |
//! |---|---|---|
//! | `enabled` | true | off only for test rigs whose frames have no floor |
//! | `rows` | [0.6, 1.0] | the lower 40 % of the image: the floor 0.5-3 m ahead of a level camera at the Go2's height |
//! | `columns` | [0.3, 0.7] | the centre 40 %: the corridor the robot drives into |
//! | `min_valid_fraction` | 0.3 | a healthy D435 returns most floor pixels; a covered one none |
//! | `min_spread_m` | 0.02 | the floor alone spans metres across these rows |
//! | `sensor_max_m` | 10.0 | the D435's range; farther readings are not measurements |
//! | `max_beyond_fraction` | 0.5 | more than half the region beyond range is not a floor |

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::frame::DepthFrame;
use crate::error::ConfigError;

/// Depth-health settings (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthCheckConfig {
    /// Check frames at all.
    pub enabled: bool,
    /// First and last row of the region, fractions of the image height.
    #[serde(deserialize_with = "crate::config::exact_array")]
    pub rows: [f64; 2],
    /// First and last column of the region, fractions of the image width.
    #[serde(deserialize_with = "crate::config::exact_array")]
    pub columns: [f64; 2],
    /// Fewer returns than this fraction of the region: blind.
    pub min_valid_fraction: f64,
    /// All returns within this many metres of each other: one depth, implausible.
    pub min_spread_m: f64,
    /// The sensor's range, metres.
    pub sensor_max_m: f64,
    /// More than this fraction of the returns beyond `sensor_max_m`: implausible.
    pub max_beyond_fraction: f64,
}

impl Default for DepthCheckConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            rows: [0.6, 1.0],
            columns: [0.3, 0.7],
            min_valid_fraction: 0.3,
            min_spread_m: 0.02,
            sensor_max_m: 10.0,
            max_beyond_fraction: 0.5,
        }
    }
}

impl DepthCheckConfig {
    /// Checks ranges; `key` is the section's dotted name.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        let k = |name: &str| format!("{key}.{name}");
        for (name, band) in [("rows", self.rows), ("columns", self.columns)] {
            if !(band[0].is_finite()
                && band[1].is_finite()
                && 0.0 <= band[0]
                && band[0] < band[1]
                && band[1] <= 1.0)
            {
                return Err(ConfigError::new(
                    k(name),
                    format!("must be [first, last] with 0 <= first < last <= 1, got {band:?}"),
                ));
            }
        }
        for (name, v) in [
            ("min_valid_fraction", self.min_valid_fraction),
            ("max_beyond_fraction", self.max_beyond_fraction),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(ConfigError::new(
                    k(name),
                    format!("must be in [0, 1], got {v}"),
                ));
            }
        }
        if !(self.min_spread_m.is_finite() && (0.0..=1.0).contains(&self.min_spread_m)) {
            return Err(ConfigError::new(
                k("min_spread_m"),
                format!("must be in [0, 1] m, got {}", self.min_spread_m),
            ));
        }
        if !(self.sensor_max_m.is_finite() && (0.5..=65.0).contains(&self.sensor_max_m)) {
            return Err(ConfigError::new(
                k("sensor_max_m"),
                format!("must be in [0.5, 65] m, got {}", self.sensor_max_m),
            ));
        }
        Ok(())
    }
}

/// Why a frame is not planned on.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum DepthFault {
    /// Too few returns where a healthy camera sees the floor.
    #[error("depth blind: {:.0} % of the floor region has a return", valid_fraction * 100.0)]
    Blind {
        /// Fraction of the region with a return.
        valid_fraction: f64,
    },
    /// Every return at one depth.
    #[error("implausible depth: every return within {spread_m:.3} m of {depth_m:.2} m")]
    OneDepth {
        /// The depth, metres.
        depth_m: f64,
        /// Nearest to farthest return, metres.
        spread_m: f64,
    },
    /// Most returns beyond the sensor's range.
    #[error("implausible depth: {:.0} % of the returns beyond the sensor's range", beyond_fraction * 100.0)]
    BeyondRange {
        /// Fraction of the returns beyond `sensor_max_m`.
        beyond_fraction: f64,
    },
}

/// The frame's health under `cfg`: `Ok` when it may be planned on.
pub fn assess(frame: &DepthFrame, cfg: &DepthCheckConfig) -> Result<(), DepthFault> {
    if !cfg.enabled {
        return Ok(());
    }
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let span = |band: [f64; 2], n: usize| {
        let first = ((band[0] * n as f64).floor() as usize).min(n.saturating_sub(1));
        let last = ((band[1] * n as f64).ceil() as usize).clamp(first + 1, n);
        first..last
    };
    let (rows, cols) = (span(cfg.rows, h), span(cfg.columns, w));
    let rows_end = rows.end;
    let depth = frame.depth_mm();
    let max_mm = cfg.sensor_max_m * 1000.0;
    let (mut total, mut valid, mut beyond) = (0usize, 0usize, 0usize);
    let (mut lo, mut hi) = (u16::MAX, 0u16);
    for v in rows {
        for &z in &depth[v * w + cols.start..v * w + cols.end] {
            total += 1;
            if z == 0 {
                continue;
            }
            valid += 1;
            if f64::from(z) > max_mm {
                beyond += 1;
            }
            lo = lo.min(z);
            hi = hi.max(z);
        }
    }
    let valid_fraction = valid as f64 / total.max(1) as f64;
    if valid_fraction < cfg.min_valid_fraction || valid == 0 {
        return Err(DepthFault::Blind { valid_fraction });
    }
    let beyond_fraction = beyond as f64 / valid as f64;
    if beyond_fraction > cfg.max_beyond_fraction {
        return Err(DepthFault::BeyondRange { beyond_fraction });
    }
    let spread_m = f64::from(hi - lo) / 1000.0;
    // A flat surface standing where the floor would begin: an obstacle, not a fault.
    let in_front = f64::from(lo) / 1000.0 < nearest_floor_m(frame, rows_end) + cfg.min_spread_m;
    if spread_m < cfg.min_spread_m && !in_front {
        return Err(DepthFault::OneDepth {
            depth_m: f64::from(lo) / 1000.0,
            spread_m,
        });
    }
    Ok(())
}

/// The depth (along the optical axis) at which the floor meets the centre of image row
/// `rows_end - 1`, the lowest row of the region: the nearest floor the region can see from
/// the frame's mount. For a level camera `h fy / (v - cy)`; with pitch `p` the ray at angle
/// `a = atan((v - cy) / fy)` below the axis meets the floor at range `h / sin(p + a)`, at
/// depth `h cos(a) / sin(p + a)`. Infinite when that row looks at or above the horizon.
pub fn nearest_floor_m(frame: &DepthFrame, rows_end: usize) -> f64 {
    let (intr, mount) = (frame.intrinsics(), frame.mount());
    let v = rows_end as f64 - 0.5;
    let a = ((v - intr.cy) / intr.fy).atan();
    let below = mount.pitch_rad + a;
    if below <= 0.0 {
        return f64::INFINITY;
    }
    mount.height_m * a.cos() / below.sin()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{CameraMount, Intrinsics};

    const W: u32 = 40;
    const H: u32 = 30;

    fn frame(depth: impl Fn(u32, u32) -> u16) -> DepthFrame {
        let intr = Intrinsics {
            width: W,
            height: H,
            fx: 24.0,
            fy: 24.0,
            cx: 20.0,
            cy: 15.0,
        };
        let data = (0..H)
            .flat_map(|v| (0..W).map(move |u| (u, v)))
            .map(|(u, v)| depth(u, v))
            .collect();
        DepthFrame::new(data, intr, CameraMount::default(), 0.0).unwrap()
    }

    /// Open space: nothing above the horizon, the floor nearer with every row below it.
    fn open_space() -> DepthFrame {
        frame(|_, v| {
            if v < 16 {
                0
            } else {
                (6000 - 200 * (v - 16)) as u16
            }
        })
    }

    #[test]
    fn open_space_is_healthy_and_a_covered_camera_is_blind() {
        let cfg = DepthCheckConfig::default();
        assert_eq!(assess(&open_space(), &cfg), Ok(()));
        let covered = frame(|_, _| 0);
        assert_eq!(
            assess(&covered, &cfg),
            Err(DepthFault::Blind {
                valid_fraction: 0.0
            })
        );
        // The region is rows 18..30 and columns 12..28 of 40 x 30: 12 x 16 = 192 pixels.
        // Returns in 57 of them (29.7 %) are blind, 58 (30.2 %) are not.
        let partly = |n: u32| {
            frame(move |u, v| {
                let i = (v.saturating_sub(18)) * 16 + u.saturating_sub(12);
                if v >= 18 && (12..28).contains(&u) && i < n {
                    1000 + 10 * i as u16
                } else {
                    0
                }
            })
        };
        assert!(matches!(
            assess(&partly(57), &cfg),
            Err(DepthFault::Blind { valid_fraction }) if (valid_fraction - 57.0 / 192.0).abs() < 1e-12
        ));
        assert_eq!(assess(&partly(58), &cfg), Ok(()));
    }

    #[test]
    fn one_depth_everywhere_and_returns_beyond_the_sensor_are_implausible() {
        let cfg = DepthCheckConfig::default();
        let flat = frame(|_, _| 1234);
        assert_eq!(
            assess(&flat, &cfg),
            Err(DepthFault::OneDepth {
                depth_m: 1.234,
                spread_m: 0.0
            })
        );
        // 19 mm of spread is still one depth; 20 mm is not.
        assert!(matches!(
            assess(&frame(|u, _| 1000 + (u % 2) as u16 * 19), &cfg),
            Err(DepthFault::OneDepth { .. })
        ));
        assert_eq!(
            assess(&frame(|u, _| 1000 + (u % 2) as u16 * 20), &cfg),
            Ok(())
        );
        let far = frame(|u, v| 20_000 + (u + v) as u16 * 10);
        assert!(matches!(
            assess(&far, &cfg),
            Err(DepthFault::BeyondRange { beyond_fraction }) if beyond_fraction == 1.0
        ));
        let off = DepthCheckConfig {
            enabled: false,
            ..cfg
        };
        assert_eq!(assess(&flat, &off), Ok(()));
    }

    /// A D435 at 848 x 480 on the Go2's mount (0.38 m, level) facing a flat wall `wall_m`
    /// ahead: each pixel sees the floor where it is nearer than the wall, else the wall, with
    /// up to +-`noise_mm` of sensor noise.
    fn facing_wall(wall_m: f64, noise_mm: i32) -> DepthFrame {
        let intr = Intrinsics {
            width: 848,
            height: 480,
            fx: 421.0,
            fy: 421.0,
            cx: 424.0,
            cy: 240.0,
        };
        let mount = CameraMount {
            height_m: 0.38,
            pitch_rad: 0.0,
            ..CameraMount::default()
        };
        let mut seed = 0x2545_f491_u32;
        let data = (0..480u32)
            .flat_map(|v| (0..848u32).map(move |u| (u, v)))
            .map(|(_, v)| {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                let noise = (seed % (2 * noise_mm as u32 + 1)) as i32 - noise_mm;
                let floor = if f64::from(v) + 0.5 > intr.cy {
                    0.38 * intr.fy / (f64::from(v) + 0.5 - intr.cy)
                } else {
                    f64::INFINITY
                };
                let z = floor.min(wall_m) * 1000.0;
                (z.round() as i32 + noise).clamp(1, 65_535) as u16
            })
            .collect();
        DepthFrame::new(data, intr, mount, 0.0).unwrap()
    }

    #[test]
    fn the_nearest_floor_is_where_the_lowest_row_meets_the_ground() {
        let f = facing_wall(3.0, 0);
        // Level: h fy / (v - cy) at the centre of the last row, 0.38 * 421 / 239.5.
        assert!((nearest_floor_m(&f, 480) - 0.38 * 421.0 / 239.5).abs() < 1e-12);
        // A row at the horizon sees no floor.
        assert_eq!(nearest_floor_m(&f, 240), f64::INFINITY);
        // Pitched down 0.1 rad: 0.38 cos(a) / sin(0.1 + a), a = atan(239.5 / 421).
        let pitched = DepthFrame::new(
            f.depth_mm().to_vec(),
            *f.intrinsics(),
            CameraMount {
                pitch_rad: 0.1,
                ..*f.mount()
            },
            0.0,
        )
        .unwrap();
        let a = (239.5f64 / 421.0).atan();
        let want = 0.38 * a.cos() / (0.1 + a).sin();
        assert!((nearest_floor_m(&pitched, 480) - want).abs() < 1e-12);
    }

    #[test]
    fn a_flat_wall_ahead_is_an_obstacle_and_a_flat_frame_where_the_floor_is_still_a_fault() {
        let cfg = DepthCheckConfig::default();
        // Walking square at a wall with D435-like noise: healthy at every range, including
        // those where the wall hides the whole floor region (nearer than 0.668 m).
        for mm in [2000, 1000, 700, 668, 650, 600, 480, 400, 300] {
            let f = facing_wall(f64::from(mm) / 1000.0, 8);
            assert_eq!(assess(&f, &cfg), Ok(()), "wall at {mm} mm");
        }
        // A frame at one depth where the region must see the floor is still implausible, a
        // covered camera still blind.
        let stuck = facing_wall(0.3, 0);
        let flat = DepthFrame::new(
            vec![1500; 848 * 480],
            *stuck.intrinsics(),
            *stuck.mount(),
            0.0,
        )
        .unwrap();
        assert!(matches!(
            assess(&flat, &cfg),
            Err(DepthFault::OneDepth { .. })
        ));
        let covered =
            DepthFrame::new(vec![0; 848 * 480], *stuck.intrinsics(), *stuck.mount(), 0.0).unwrap();
        assert!(matches!(
            assess(&covered, &cfg),
            Err(DepthFault::Blind { .. })
        ));
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = DepthCheckConfig {
            rows: [0.8, 0.2],
            ..Default::default()
        };
        assert!(bad.validate("safety.depth").unwrap_err().key == "safety.depth.rows");
        let bad = DepthCheckConfig {
            sensor_max_m: f64::NAN,
            ..Default::default()
        };
        assert_eq!(
            bad.validate("safety.depth").unwrap_err().key,
            "safety.depth.sensor_max_m"
        );
    }
}

/// How far a frame's own calibration may be from the configured camera.
///
/// # Configuration (`CalibrationTolerance`, `[safety.calibration]` in the bridge)
/// | key | default | why |
/// |---|---|---|
/// | `focal_fraction` | 0.01 | the same sensor mode reports the same focal length; 1 % is a different mode or camera |
/// | `center_px` | 2.0 | principal points differ by a pixel between calibrations of one unit |
/// | `mount_m` | 0.02 | a mount 2 cm off moves every obstacle point by as much |
/// | `pitch_rad` | 0.02 | about 1°: at 3 m the floor moves by 6 cm |
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationTolerance {
    /// Largest relative difference of fx and fy.
    pub focal_fraction: f64,
    /// Largest difference of cx and cy, pixels.
    pub center_px: f64,
    /// Largest difference of the mount's forward, lateral and height offsets, metres.
    pub mount_m: f64,
    /// Largest difference of the mount's pitch, radians.
    pub pitch_rad: f64,
}

impl Default for CalibrationTolerance {
    fn default() -> Self {
        Self {
            focal_fraction: 0.01,
            center_px: 2.0,
            mount_m: 0.02,
            pitch_rad: 0.02,
        }
    }
}

impl CalibrationTolerance {
    /// Checks ranges; `key` is the section's dotted name.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        for (name, v, max) in [
            ("focal_fraction", self.focal_fraction, 0.5),
            ("center_px", self.center_px, 100.0),
            ("mount_m", self.mount_m, 1.0),
            ("pitch_rad", self.pitch_rad, 0.5),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(ConfigError::new(
                    format!("{key}.{name}"),
                    format!("must be in [0, {max}], got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// A frame whose calibration is not the configured camera's.
#[derive(Debug, Clone, PartialEq, Error)]
#[error(
    "calibration mismatch: the frame's {what} is {frame}, the configured camera's {configured}"
)]
pub struct CalibrationMismatch {
    /// Which value (`width`, `fx`, `mount height_m`, ...).
    pub what: &'static str,
    /// The frame's value.
    pub frame: f64,
    /// The configured value.
    pub configured: f64,
}

/// Whether `frame`'s intrinsics and mount are the configured camera's (`intrinsics`,
/// `mount`) within `tol`. The configured camera is the truth: a frame that disagrees is not
/// planned on.
pub fn check_calibration(
    frame: &DepthFrame,
    intrinsics: &super::Intrinsics,
    mount: &super::CameraMount,
    tol: &CalibrationTolerance,
) -> Result<(), CalibrationMismatch> {
    let (fi, fm) = (frame.intrinsics(), frame.mount());
    let mismatch = |what, frame: f64, configured: f64| CalibrationMismatch {
        what,
        frame,
        configured,
    };
    for (what, a, b) in [
        ("width", fi.width, intrinsics.width),
        ("height", fi.height, intrinsics.height),
    ] {
        if a != b {
            return Err(mismatch(what, f64::from(a), f64::from(b)));
        }
    }
    let checks = [
        (
            "fx",
            fi.fx,
            intrinsics.fx,
            tol.focal_fraction * intrinsics.fx.abs(),
        ),
        (
            "fy",
            fi.fy,
            intrinsics.fy,
            tol.focal_fraction * intrinsics.fy.abs(),
        ),
        ("cx", fi.cx, intrinsics.cx, tol.center_px),
        ("cy", fi.cy, intrinsics.cy, tol.center_px),
        (
            "mount forward_m",
            fm.forward_m,
            mount.forward_m,
            tol.mount_m,
        ),
        (
            "mount lateral_m",
            fm.lateral_m,
            mount.lateral_m,
            tol.mount_m,
        ),
        ("mount height_m", fm.height_m, mount.height_m, tol.mount_m),
        (
            "mount pitch_rad",
            fm.pitch_rad,
            mount.pitch_rad,
            tol.pitch_rad,
        ),
    ];
    for (what, a, b, limit) in checks {
        let d = (a - b).abs();
        // NaN never passes.
        if d.is_nan() || d > limit {
            return Err(mismatch(what, a, b));
        }
    }
    Ok(())
}

#[cfg(test)]
mod calibration_tests {
    use super::*;
    use crate::geometry::{CameraMount, Intrinsics};

    fn frame(intr: Intrinsics, mount: CameraMount) -> DepthFrame {
        let n = (intr.width * intr.height) as usize;
        DepthFrame::new(vec![1000; n], intr, mount, 0.0).unwrap()
    }

    #[test]
    fn the_configured_camera_is_the_truth_within_its_tolerance() {
        let (intr, mount, tol) = (
            Intrinsics::default(),
            CameraMount::default(),
            CalibrationTolerance::default(),
        );
        assert_eq!(
            check_calibration(&frame(intr, mount), &intr, &mount, &tol),
            Ok(())
        );
        // fx 0.9 % off is within; 1.5 % is not.
        let near = Intrinsics {
            fx: intr.fx * 1.009,
            ..intr
        };
        assert_eq!(
            check_calibration(&frame(near, mount), &intr, &mount, &tol),
            Ok(())
        );
        let off = Intrinsics {
            fx: intr.fx * 1.015,
            ..intr
        };
        let e = check_calibration(&frame(off, mount), &intr, &mount, &tol).unwrap_err();
        assert_eq!(e.what, "fx");
        // A wall 0.4 m ahead sent with a 50 m mount must never be planned on.
        let high = CameraMount {
            height_m: 50.0,
            ..mount
        };
        let e = check_calibration(&frame(intr, high), &intr, &mount, &tol).unwrap_err();
        assert_eq!((e.what, e.frame), ("mount height_m", 50.0));
        assert!(e.to_string().contains("calibration mismatch"), "{e}");
        let small = Intrinsics {
            width: 320,
            height: 240,
            fx: intr.fx / 2.0,
            fy: intr.fy / 2.0,
            cx: intr.cx / 2.0,
            cy: intr.cy / 2.0,
        };
        assert_eq!(
            check_calibration(&frame(small, mount), &intr, &mount, &tol)
                .unwrap_err()
                .what,
            "width"
        );
    }
}
