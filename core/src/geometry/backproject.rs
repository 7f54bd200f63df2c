//! Depth back-projection into the robot frame (paper eq. 6) and reduction to a compact
//! obstacle set P_t (eq. 7).
//!
//! The paper's approximation for a pixel `(u, v)` with depth `z` is `x = z`,
//! `y = -(u - cx) z / fx`. We use the full pinhole model with the camera mount, which reduces
//! exactly to the paper's equation for a level camera at the base origin:
//!
//! ```text
//! camera:  f = z,  l = -(u - cx) z / fx,  up = -(v - cy) z / fy
//! robot:   x = forward + f cos(pitch) + up sin(pitch)
//!          y = lateral + l
//!          h = height  - f sin(pitch) + up cos(pitch)
//! ```
//!
//! A pixel becomes an obstacle candidate when its depth is inside the range limits and its
//! height `h` is inside the obstacle height band (floor and overhead structure are not
//! obstacles for a walking robot). Each band of `column_band_px` image columns is then
//! reduced to its nearest supported points, so P_t holds a few hundred points at most.
//!
//! # Configuration (`[backprojection]`)
//! | key | default | why |
//! |---|---|---|
//! | `min_range_m` | 0.2 | the D435's minimum depth at 640x480; closer readings are invalid |
//! | `max_range_m` | 5.0 | depth error grows with z^2 (about 2% of z at 2 m); 5 m is 12 s of travel at 0.4 m/s, beyond the 2 m candidate horizon |
//! | `min_height_m` | 0.05 | above floor noise (1-2 cm at 1-2 m) and below what the Go2 cannot step over |
//! | `max_height_m` | 0.60 | the Go2 stands about 0.40 m tall with a camera; 0.2 m margin, higher structure is passable |
//! | `stride` | 2 | every 2nd pixel in u and v (as EGO-Planner); 4x fewer pixels, still 2.6 cm per sample at 5 m |
//! | `column_band_px` | 4 | 160 bands at 640 px; a band is 5 cm wide at 5 m, well under the 0.25 m clearance d_s |
//! | `points_per_band` | 2 | the nearest surface and one farther layer (e.g. a wall behind a low box) |
//! | `bin_m` | 0.05 | range resolution of the per-band reduction |
//! | `min_support` | 3 | a kept point needs this many samples within two bins: rejects isolated flying pixels |
//! | `layer_gap_m` | 0.30 | a second point in a band must be at least this much farther than the first |

use serde::{Deserialize, Serialize};

use super::frame::{CameraMount, DepthFrame, Intrinsics};
use crate::error::ConfigError;

/// Back-projection and reduction settings (TOML section `[backprojection]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackProjectionConfig {
    /// Nearest valid depth, metres.
    pub min_range_m: f64,
    /// Farthest valid depth, metres.
    pub max_range_m: f64,
    /// Lowest obstacle height above the ground, metres.
    pub min_height_m: f64,
    /// Highest obstacle height above the ground, metres.
    pub max_height_m: f64,
    /// Pixel stride in both image axes.
    pub stride: u32,
    /// Width of a column band, pixels.
    pub column_band_px: u32,
    /// Points kept per column band.
    pub points_per_band: u32,
    /// Range bin width used by the reduction, metres.
    pub bin_m: f64,
    /// Samples needed within two bins for a point to be kept.
    pub min_support: u32,
    /// Minimum range gap between two points kept in one band, metres.
    pub layer_gap_m: f64,
}

impl Default for BackProjectionConfig {
    fn default() -> Self {
        Self {
            min_range_m: 0.2,
            max_range_m: 5.0,
            min_height_m: 0.05,
            max_height_m: 0.60,
            stride: 2,
            column_band_px: 4,
            points_per_band: 2,
            bin_m: 0.05,
            min_support: 3,
            layer_gap_m: 0.30,
        }
    }
}

impl BackProjectionConfig {
    /// Checks ranges and counts; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let k = |n: &str| format!("backprojection.{n}");
        if !(self.min_range_m.is_finite() && self.min_range_m > 0.0) {
            return Err(ConfigError::new(k("min_range_m"), "must be positive"));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return Err(ConfigError::new(
                k("max_range_m"),
                "must be finite and above min_range_m",
            ));
        }
        if self.max_range_m > 65.0 {
            return Err(ConfigError::new(
                k("max_range_m"),
                "must be at most 65 m (u16 millimetres)",
            ));
        }
        if !self.min_height_m.is_finite() {
            return Err(ConfigError::new(k("min_height_m"), "must be finite"));
        }
        if !(self.max_height_m.is_finite() && self.max_height_m > self.min_height_m) {
            return Err(ConfigError::new(
                k("max_height_m"),
                "must be finite and above min_height_m",
            ));
        }
        if self.stride == 0 {
            return Err(ConfigError::new(k("stride"), "must be at least 1"));
        }
        if self.column_band_px == 0 {
            return Err(ConfigError::new(k("column_band_px"), "must be at least 1"));
        }
        if self.points_per_band == 0 {
            return Err(ConfigError::new(k("points_per_band"), "must be at least 1"));
        }
        if !(self.bin_m.is_finite() && self.bin_m >= 0.001) {
            return Err(ConfigError::new(k("bin_m"), "must be at least 0.001 m"));
        }
        if (self.max_range_m - self.min_range_m) / self.bin_m > 100_000.0 {
            return Err(ConfigError::new(k("bin_m"), "too many range bins"));
        }
        if self.min_support == 0 {
            return Err(ConfigError::new(k("min_support"), "must be at least 1"));
        }
        if !(self.layer_gap_m.is_finite() && self.layer_gap_m >= 0.0) {
            return Err(ConfigError::new(k("layer_gap_m"), "must be non-negative"));
        }
        Ok(())
    }
}

/// A back-projected pixel in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotPoint {
    /// Forward, metres.
    pub x: f64,
    /// Left, metres.
    pub y: f64,
    /// Height above the ground, metres.
    pub height: f64,
}

/// Eq. 6: back-projects pixel `(u, v)` with depth `z_m` (metres along the optical axis),
/// with the full pinhole and mount model of the module docs.
pub fn back_project_pixel(
    u: f64,
    v: f64,
    z_m: f64,
    intrinsics: &Intrinsics,
    mount: &CameraMount,
) -> RobotPoint {
    let f = z_m;
    let l = -(u - intrinsics.cx) * z_m / intrinsics.fx;
    let up = -(v - intrinsics.cy) * z_m / intrinsics.fy;
    let (s, c) = mount.pitch_rad.sin_cos();
    RobotPoint {
        x: mount.forward_m + f * c + up * s,
        y: mount.lateral_m + l,
        height: mount.height_m - f * s + up * c,
    }
}

/// Per-row factors of the back-projection, so the per-pixel work is one integer range
/// check: row `v` holds an obstacle sample exactly when its depth in millimetres lies in
/// `[lo_mm[v], hi_mm[v]]` (the range limits intersected with the depths at which that row's
/// ray is inside the height band). Then `x = forward + z * forward_per_z[v]`.
#[derive(Debug, Clone)]
pub(crate) struct RowGeometry {
    forward_per_z: Vec<f64>,
    lo_mm: Vec<u16>,
    hi_mm: Vec<u16>,
    risk_lo_mm: Vec<u16>,
    risk_hi_mm: Vec<u16>,
    lateral_per_z_u: f64,
}

impl RowGeometry {
    pub(crate) fn new(frame: &DepthFrame, cfg: &BackProjectionConfig) -> Self {
        let intr = frame.intrinsics();
        let mount = frame.mount();
        let (s, c) = mount.pitch_rad.sin_cos();
        let rows = intr.height as usize;
        let min_dh = cfg.min_height_m - mount.height_m;
        let max_dh = cfg.max_height_m - mount.height_m;
        let mut forward_per_z = Vec::with_capacity(rows);
        let mut lo_mm = Vec::with_capacity(rows);
        let mut hi_mm = Vec::with_capacity(rows);
        let mut risk_lo_mm = Vec::with_capacity(rows);
        let mut risk_hi_mm = Vec::with_capacity(rows);
        // [z0, z1] in metres -> inclusive millimetre bounds; empty as (MAX, 0).
        let to_mm = |z0: f64, z1: f64| {
            let lo = (z0 * 1000.0).ceil().clamp(1.0, 65535.0);
            let hi = (z1 * 1000.0).floor();
            if hi < lo {
                (u16::MAX, 0)
            } else {
                (lo as u16, hi.min(65535.0) as u16)
            }
        };
        for v in 0..rows {
            let a = -(v as f64 - intr.cy) / intr.fy;
            forward_per_z.push(c + a * s);
            // Height above the camera is z * k; keep min_dh <= z k <= max_dh.
            let k = -s + a * c;
            let (mut z0, mut z1) = (0.0, f64::INFINITY);
            if k > 0.0 {
                z0 = min_dh / k;
                z1 = max_dh / k;
            } else if k < 0.0 {
                z0 = max_dh / k;
                z1 = min_dh / k;
            } else if !(min_dh <= 0.0 && 0.0 <= max_dh) {
                z1 = -1.0;
            }
            let (lo, hi) = to_mm(z0.max(cfg.min_range_m), z1.min(cfg.max_range_m));
            lo_mm.push(lo);
            hi_mm.push(hi);
            let (rlo, rhi) = to_mm(z0.max(0.0), z1.min(cfg.max_range_m));
            risk_lo_mm.push(rlo);
            risk_hi_mm.push(rhi);
        }
        Self {
            forward_per_z,
            lo_mm,
            hi_mm,
            risk_lo_mm,
            risk_hi_mm,
            lateral_per_z_u: 1.0 / intr.fx,
        }
    }

    /// Whether row `v` can hold an obstacle sample at all.
    #[inline]
    pub(crate) fn row_active(&self, v: usize) -> bool {
        self.lo_mm[v] <= self.hi_mm[v]
    }

    /// Whether depth `mm` in row `v` is a valid obstacle sample.
    #[inline]
    pub(crate) fn is_obstacle(&self, v: usize, mm: u16) -> bool {
        mm >= self.lo_mm[v] && mm <= self.hi_mm[v]
    }

    /// Whether depth `mm` in row `v` is a TTC risk sample: inside the height band at any
    /// depth up to the far range limit, including readings nearer than `min_range_m` (too
    /// near to plan around, never to be ignored).
    #[inline]
    pub(crate) fn is_risk_sample(&self, v: usize, mm: u16) -> bool {
        mm >= self.risk_lo_mm[v] && mm <= self.risk_hi_mm[v]
    }

    #[inline]
    fn point(&self, frame: &DepthFrame, u: usize, v: usize, z: f64) -> [f64; 2] {
        let intr = frame.intrinsics();
        let mount = frame.mount();
        [
            mount.forward_m + z * self.forward_per_z[v],
            mount.lateral_m - (u as f64 - intr.cx) * z * self.lateral_per_z_u,
        ]
    }
}

/// Back-projects a depth frame into the compact obstacle set P_t of eq. 7 (robot frame,
/// metres).
///
/// Invalid pixels (0), pixels outside the range limits and pixels outside the height band are
/// dropped; each column band keeps at most `points_per_band` nearest supported points.
pub fn back_project(frame: &DepthFrame, cfg: &BackProjectionConfig) -> Vec<[f64; 2]> {
    let rows = RowGeometry::new(frame, cfg);
    let width = frame.width() as usize;
    let height = frame.height() as usize;
    let stride = cfg.stride.max(1) as usize;
    let band = cfg.column_band_px.max(1) as usize;
    let min_mm = (cfg.min_range_m * 1000.0).ceil().clamp(1.0, 65535.0) as u32;
    let bin_mm = ((cfg.bin_m * 1000.0).round() as u32).max(1);
    let max_mm = (cfg.max_range_m * 1000.0).floor().clamp(1.0, 65535.0) as u32;
    let n_bins = (max_mm.saturating_sub(min_mm) / bin_mm) as usize + 2;
    let active: Vec<usize> = (0..height)
        .step_by(stride)
        .filter(|&v| rows.row_active(v))
        .collect();
    let mut counts = vec![0u32; n_bins];
    // Nearest sample per bin: (depth mm, u, v).
    let mut best = vec![(u16::MAX, 0u32, 0u32); n_bins];
    let depth = frame.depth_mm();
    let gap_mm = cfg.layer_gap_m * 1000.0;
    let mut points = Vec::new();

    let mut u0 = 0;
    while u0 < width {
        let u1 = (u0 + band).min(width);
        // Keep the sampling grid global (multiples of the stride), not per band.
        let first = u0.div_ceil(stride) * stride;
        counts.fill(0);
        let mut any = false;
        for &v in &active {
            let row = &depth[v * width..(v + 1) * width];
            for u in (first..u1).step_by(stride) {
                let mm = row[u];
                if !rows.is_obstacle(v, mm) {
                    continue;
                }
                let bin = ((u32::from(mm) - min_mm.min(u32::from(mm))) / bin_mm) as usize;
                let bin = bin.min(n_bins - 1);
                if counts[bin] == 0 || mm < best[bin].0 {
                    best[bin] = (mm, u as u32, v as u32);
                }
                counts[bin] += 1;
                any = true;
            }
        }
        if any {
            let mut kept = 0;
            let mut next_allowed_mm = 0.0;
            for bin in 0..n_bins {
                if counts[bin] == 0 {
                    continue;
                }
                let support = counts[bin] + counts.get(bin + 1).copied().unwrap_or(0);
                let (mm, u, v) = best[bin];
                if support < cfg.min_support || f64::from(mm) < next_allowed_mm {
                    continue;
                }
                let z = f64::from(mm) * 0.001;
                points.push(rows.point(frame, u as usize, v as usize, z));
                kept += 1;
                if kept >= cfg.points_per_band {
                    break;
                }
                next_allowed_mm = f64::from(mm) + gap_mm;
            }
        }
        u0 = u1;
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level_at_origin() -> CameraMount {
        CameraMount {
            forward_m: 0.0,
            lateral_m: 0.0,
            height_m: 0.0,
            pitch_rad: 0.0,
        }
    }

    #[test]
    fn eq6_pixel_matches_the_paper_for_a_level_camera_at_origin() {
        // u = 420, cx = 320, fx = 385, z = 2 m:
        // x = 2, y = -(420 - 320) * 2 / 385 = -0.519480..., h = -(300 - 240) * 2 / 385.
        let p = back_project_pixel(
            420.0,
            300.0,
            2.0,
            &Intrinsics::default(),
            &level_at_origin(),
        );
        assert!((p.x - 2.0).abs() < 1e-12);
        assert!((p.y - (-0.519_480_519_480_519_5)).abs() < 1e-12);
        assert!((p.height - (-0.311_688_311_688_311_7)).abs() < 1e-12);
    }

    #[test]
    fn pixel_uses_mount_offsets_and_pitch() {
        // Camera 0.3 m ahead, 0.1 m left, 0.4 m up, pitched down 0.1 rad; centre pixel, z = 1:
        // f = 1, up = 0 -> x = 0.3 + cos 0.1, y = 0.1, h = 0.4 - sin 0.1.
        let mount = CameraMount {
            forward_m: 0.3,
            lateral_m: 0.1,
            height_m: 0.4,
            pitch_rad: 0.1,
        };
        let p = back_project_pixel(320.0, 240.0, 1.0, &Intrinsics::default(), &mount);
        assert!((p.x - (0.3 + 0.995_004_165_278_025_8)).abs() < 1e-12);
        assert!((p.y - 0.1).abs() < 1e-12);
        assert!((p.height - (0.4 - 0.099_833_416_646_828_15)).abs() < 1e-12);
    }

    fn frame_with(
        fill: impl Fn(u32, u32) -> u16,
        intr: Intrinsics,
        mount: CameraMount,
    ) -> DepthFrame {
        let mut d = Vec::with_capacity((intr.width * intr.height) as usize);
        for v in 0..intr.height {
            for u in 0..intr.width {
                d.push(fill(u, v));
            }
        }
        DepthFrame::new(d, intr, mount, 0.0).unwrap()
    }

    #[test]
    fn wall_becomes_one_point_per_band_at_its_distance() {
        // A wall 2 m ahead filling the image; camera 0.38 m high, level.
        let f = frame_with(
            |_, _| 2000,
            Intrinsics::default(),
            CameraMount {
                forward_m: 0.3,
                ..CameraMount::default()
            },
        );
        let pts = back_project(&f, &BackProjectionConfig::default());
        // 640 / 4 = 160 bands, one surface each (no second layer behind the wall).
        assert_eq!(pts.len(), 160);
        for p in &pts {
            assert!((p[0] - 2.3).abs() < 1e-9, "{p:?}");
        }
        // The leftmost band is on the left (y > 0) at -(0 - 320) * 2 / 385.
        assert!((pts[0][1] - 640.0 / 385.0).abs() < 1e-9);
        assert!(pts[159][1] < 0.0);
    }

    #[test]
    fn floor_overhead_invalid_and_out_of_range_pixels_are_dropped() {
        let cfg = BackProjectionConfig::default();
        let mount = CameraMount::default();
        let intr = Intrinsics::default();
        // Floor: depth that puts each lower-half pixel exactly on the ground plane.
        let floor = frame_with(
            |_, v| {
                if v as f64 > intr.cy + 1.0 {
                    (mount.height_m * intr.fy / (v as f64 - intr.cy) * 1000.0) as u16
                } else {
                    0
                }
            },
            intr,
            mount,
        );
        assert!(back_project(&floor, &cfg).is_empty());
        // Too near, too far, invalid.
        for mm in [0u16, 150, 6000] {
            let f = frame_with(|_, _| mm, intr, mount);
            assert!(back_project(&f, &cfg).is_empty(), "{mm}");
        }
        // Only the top rows see something 1 m away: those pixels are far above 0.6 m.
        let overhead = frame_with(|_, v| if v < 40 { 1000 } else { 0 }, intr, mount);
        assert!(back_project(&overhead, &cfg).is_empty());
    }

    #[test]
    fn isolated_flying_pixels_are_rejected_and_layers_kept() {
        let cfg = BackProjectionConfig::default();
        let intr = Intrinsics::default();
        let mount = CameraMount::default();
        // One stray 1 m reading in front of a 3 m wall: not supported, wall wins.
        let f = frame_with(
            |u, v| if u == 100 && v == 240 { 1000 } else { 3000 },
            intr,
            mount,
        );
        let pts = back_project(&f, &cfg);
        assert_eq!(pts.len(), 160);
        assert!(pts.iter().all(|p| (p[0] - 3.3).abs() < 1e-9));
        // A low box at 1 m in rows 300.. of band 0 with the 3 m wall above: two layers.
        let f = frame_with(
            |u, v| if u < 4 && v >= 300 { 1000 } else { 3000 },
            intr,
            mount,
        );
        let pts = back_project(&f, &cfg);
        assert_eq!(pts.len(), 161);
        assert!((pts[0][0] - 1.3).abs() < 1e-9);
        assert!((pts[1][0] - 3.3).abs() < 1e-9);
    }
}
