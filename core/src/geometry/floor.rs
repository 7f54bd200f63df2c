//! The camera's mount measured from the floor (beyond the paper): the floor plane fitted in
//! one depth frame gives the optical centre's height above it, the optical axis' pitch and
//! the image's roll, which the back-projection takes from `[camera.mount]`.
//!
//! Pixels of the lower image (rows from [`FloorFitConfig::first_row`] down, every
//! `stride`-th pixel, depths within the range) are back-projected into the camera's own
//! frame (forward f, left l, up u, metres; as [`super::back_project_pixel`] before the mount
//! is applied). A RANSAC search over planes through three samples, drawn from a fixed seed,
//! keeps the plane that holds the most samples within `inlier_m` (plus 1 % of the depth,
//! for the sensor's noise at range) among the planes that could be a floor under the camera
//! (normal within `max_tilt_rad` of the camera's up axis); a least-squares fit to its
//! inliers then gives the plane. With its normal `n` (unit, pointing from the floor toward
//! the camera) and a point `p` on it:
//!
//! - height `h = n . p` taken with the sign that puts the camera above the floor,
//! - pitch `atan2(-n_f, n_u)` (positive: looking down, as [`super::CameraMount::pitch_rad`]),
//! - roll `asin(-n_l)` (positive: the camera's left side lower).
//!
//! Obstacles in view only lower the inlier count; a frame with too few floor samples is an
//! error, not a guess.
//!
//! | key | default | why |
//! |---|---|---|
//! | `first_row` | 0.5 | the lower half of the image: the floor ahead of a level camera |
//! | `stride` | 4 | about 4,800 samples at 640 x 480, a few milliseconds |
//! | `min_m`, `max_m` | 0.2, 4.0 | a D435's usable range; farther floor returns are noisy |
//! | `inlier_m` | 0.015 | a D435's depth noise at 1-2 m is a few millimetres |
//! | `max_tilt_rad` | 0.6 | 34 degrees: any plausible mount, never a wall |
//! | `iterations` | 200 | finds a floor holding a third of the samples with certainty |
//! | `min_inliers` | 300 | enough samples to fix three angles and a distance well |

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::frame::DepthFrame;

/// Settings of the floor fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FloorFitConfig {
    /// First image row sampled, a fraction of the height (the rows below it are sampled).
    pub first_row: f64,
    /// Every `stride`-th pixel of every `stride`-th row.
    pub stride: usize,
    /// Depths sampled, metres.
    pub min_m: f64,
    /// Depths sampled, metres.
    pub max_m: f64,
    /// A sample within this distance of the plane (plus 1 % of its depth) is on it, metres.
    pub inlier_m: f64,
    /// Largest angle between a floor's normal and the camera's up axis, radians.
    pub max_tilt_rad: f64,
    /// Planes tried.
    pub iterations: usize,
    /// Fewest samples on the plane for a fit.
    pub min_inliers: usize,
}

impl Default for FloorFitConfig {
    fn default() -> Self {
        Self {
            first_row: 0.5,
            stride: 4,
            min_m: 0.2,
            max_m: 4.0,
            inlier_m: 0.015,
            max_tilt_rad: 0.6,
            iterations: 200,
            min_inliers: 300,
        }
    }
}

/// The floor as one frame shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorFit {
    /// The optical centre's height above the floor, metres.
    pub height_m: f64,
    /// The optical axis' downward pitch, radians (positive: looking down).
    pub pitch_rad: f64,
    /// The camera's roll about its optical axis, radians (positive: its left side lower).
    pub roll_rad: f64,
    /// Samples on the floor.
    pub inliers: usize,
    /// Samples in all.
    pub samples: usize,
    /// Root-mean-square distance of the inliers from the plane, metres.
    pub rms_m: f64,
}

/// Why a frame gave no floor.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FloorFitError {
    /// Too few valid depths in the sampled rows.
    #[error("only {found} valid depths in the lower image, {needed} needed for a floor")]
    TooFewSamples {
        /// Valid samples.
        found: usize,
        /// Needed.
        needed: usize,
    },
    /// No plane under the camera holds enough samples (an obstacle or a wall fills the view,
    /// or the camera does not see the floor).
    #[error("no floor in view: the best plane holds {best} of {samples} samples, {needed} needed")]
    NoFloor {
        /// Samples on the best plane found.
        best: usize,
        /// Samples in all.
        samples: usize,
        /// Needed.
        needed: usize,
    },
}

/// Fits the floor plane in `frame` (see the module docs).
pub fn fit_floor(frame: &DepthFrame, cfg: &FloorFitConfig) -> Result<FloorFit, FloorFitError> {
    let points = samples(frame, cfg);
    let needed = cfg.min_inliers.max(3);
    if points.len() < needed {
        return Err(FloorFitError::TooFewSamples {
            found: points.len(),
            needed,
        });
    }
    let cos_tilt = cfg.max_tilt_rad.cos();
    let mut rng = Pcg64Mcg::seed_from_u64(0x0f10_0f17);
    let mut best: Option<(usize, Vector3<f64>, f64)> = None;
    for _ in 0..cfg.iterations {
        let pick = |rng: &mut Pcg64Mcg| points[rng.random_range(0..points.len())];
        let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
        let Some((n, h)) = plane_through(a, b, c) else {
            continue;
        };
        if n.z < cos_tilt {
            continue;
        }
        let count = points
            .iter()
            .filter(|p| on_plane(p, &n, h, cfg.inlier_m))
            .count();
        if best.as_ref().is_none_or(|(k, ..)| count > *k) {
            best = Some((count, n, h));
        }
    }
    let (count, n, h) = best.unwrap_or((0, Vector3::z(), 0.0));
    if count < needed {
        return Err(FloorFitError::NoFloor {
            best: count,
            samples: points.len(),
            needed,
        });
    }
    let inliers: Vec<Vector3<f64>> = points
        .iter()
        .filter(|p| on_plane(p, &n, h, cfg.inlier_m))
        .copied()
        .collect();
    let (n, h) = least_squares(&inliers).unwrap_or((n, h));
    let rms_m =
        (inliers.iter().map(|p| (n.dot(p) + h).powi(2)).sum::<f64>() / inliers.len() as f64).sqrt();
    Ok(FloorFit {
        height_m: h,
        pitch_rad: (-n.x).atan2(n.z),
        roll_rad: (-n.y).clamp(-1.0, 1.0).asin(),
        inliers: inliers.len(),
        samples: points.len(),
        rms_m,
    })
}

/// The sampled pixels in the camera's frame: (forward, left, up), metres.
fn samples(frame: &DepthFrame, cfg: &FloorFitConfig) -> Vec<Vector3<f64>> {
    let k = frame.intrinsics();
    let (w, hgt) = (frame.width(), frame.height());
    let stride = cfg.stride.max(1);
    let first = ((cfg.first_row.clamp(0.0, 1.0) * f64::from(hgt)) as u32).min(hgt);
    let mut out = Vec::new();
    for v in (first..hgt).step_by(stride) {
        for u in (0..w).step_by(stride) {
            let z = f64::from(frame.at(u, v)) / 1000.0;
            if z < cfg.min_m || z > cfg.max_m {
                continue;
            }
            out.push(Vector3::new(
                z,
                -(f64::from(u) - k.cx) * z / k.fx,
                -(f64::from(v) - k.cy) * z / k.fy,
            ));
        }
    }
    out
}

/// Whether `p` lies on the plane `n . p + h = 0` within `tol` plus 1 % of its depth.
fn on_plane(p: &Vector3<f64>, n: &Vector3<f64>, h: f64, tol: f64) -> bool {
    (n.dot(p) + h).abs() <= tol + 0.01 * p.x
}

/// The plane `n . p + h = 0` through three points, `n` a unit vector oriented so that the
/// camera (the origin) is above it (`h > 0`); `None` for collinear points.
fn plane_through(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>) -> Option<(Vector3<f64>, f64)> {
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    if len < 1e-9 {
        return None;
    }
    oriented(n / len, a)
}

/// `n` (unit) with the sign that puts the origin above the plane through `p`.
fn oriented(n: Vector3<f64>, p: Vector3<f64>) -> Option<(Vector3<f64>, f64)> {
    let h = -n.dot(&p);
    if h.abs() < 1e-9 {
        return None;
    }
    Some(if h > 0.0 { (n, h) } else { (-n, -h) })
}

/// The least-squares plane of `points`: through their centroid, normal to their direction
/// of least spread.
fn least_squares(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, f64)> {
    if points.len() < 3 {
        return None;
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - centroid;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let i = eig.eigenvalues.imin();
    let n: Vector3<f64> = eig.eigenvectors.column(i).into_owned();
    oriented(n.normalize(), centroid)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use crate::geometry::{CameraMount, Intrinsics};

    /// A frame of a flat floor seen by a camera at `height` with `pitch` and `roll`, worked
    /// out ray by ray: a ray (1, l, u) in the camera frame meets the floor `n . p = -h` at
    /// depth `z = -h / (n . ray)`; `noise_mm` alternates +- on the pixels, and pixels of
    /// columns `obstacle` read 0.9 m (a box in view).
    fn floor_frame(
        height: f64,
        pitch: f64,
        roll: f64,
        noise_mm: f64,
        obstacle: std::ops::Range<u32>,
    ) -> DepthFrame {
        let k = Intrinsics::default();
        // World up in the camera's frame.
        let n = Vector3::new(
            -pitch.sin() * roll.cos(),
            -roll.sin(),
            pitch.cos() * roll.cos(),
        );
        let mut depth = vec![0_u16; (k.width * k.height) as usize];
        for v in 0..k.height {
            for u in 0..k.width {
                let ray = Vector3::new(
                    1.0,
                    -(f64::from(u) - k.cx) / k.fx,
                    -(f64::from(v) - k.cy) / k.fy,
                );
                let along = n.dot(&ray);
                let mut z = if along < 0.0 { -height / along } else { 0.0 };
                if obstacle.contains(&u) && z > 0.9 {
                    z = 0.9;
                }
                if z > 0.0 && z < 10.0 {
                    let sign = if (u + v) % 2 == 0 { 1.0 } else { -1.0 };
                    depth[(v * k.width + u) as usize] = (z * 1000.0 + sign * noise_mm) as u16;
                }
            }
        }
        DepthFrame::new(depth, k, CameraMount::default(), 0.0).unwrap()
    }

    #[test]
    fn a_level_camera_at_the_default_mount_is_measured_where_it_is() {
        let f = fit_floor(
            &floor_frame(0.38, 0.0, 0.0, 0.0, 0..0),
            &FloorFitConfig::default(),
        )
        .unwrap();
        assert!((f.height_m - 0.38).abs() < 2e-3, "{f:?}");
        assert!(f.pitch_rad.abs() < 2e-3 && f.roll_rad.abs() < 2e-3, "{f:?}");
        assert!(f.inliers as f64 > 0.95 * f.samples as f64, "{f:?}");
    }

    #[test]
    fn height_pitch_and_roll_off_by_known_amounts_are_recovered() {
        for (h, pitch, roll) in [
            (0.35, 0.0, 0.0),
            (0.38, 4_f64.to_radians(), 0.0),
            (0.41, -2_f64.to_radians(), 3_f64.to_radians()),
            (0.30, 10_f64.to_radians(), -2_f64.to_radians()),
        ] {
            let frame = floor_frame(h, pitch, roll, 2.0, 0..0);
            let f = fit_floor(&frame, &FloorFitConfig::default()).unwrap();
            assert!((f.height_m - h).abs() < 0.01, "{h} {pitch} {roll}: {f:?}");
            assert!(
                (f.pitch_rad - pitch).abs() < 0.5_f64.to_radians(),
                "{h} {pitch} {roll}: {f:?}"
            );
            assert!(
                (f.roll_rad - roll).abs() < 0.5_f64.to_radians(),
                "{h} {pitch} {roll}: {f:?}"
            );
        }
    }

    #[test]
    fn an_obstacle_in_view_does_not_move_the_floor() {
        // A box across the middle third of the image.
        let frame = floor_frame(0.38, 2_f64.to_radians(), 0.0, 2.0, 213..426);
        let f = fit_floor(&frame, &FloorFitConfig::default()).unwrap();
        assert!((f.height_m - 0.38).abs() < 0.01, "{f:?}");
        assert!((f.pitch_rad - 2_f64.to_radians()).abs() < 0.5_f64.to_radians());
        assert!(f.inliers < f.samples, "{f:?}");
    }

    #[test]
    fn a_frame_without_a_floor_is_an_error_not_a_guess() {
        let k = Intrinsics::default();
        // A wall 0.6 m ahead, square to the camera: nothing under the camera.
        let wall = DepthFrame::new(
            vec![600; (k.width * k.height) as usize],
            k,
            CameraMount::default(),
            0.0,
        )
        .unwrap();
        let e = fit_floor(&wall, &FloorFitConfig::default()).unwrap_err();
        assert!(matches!(e, FloorFitError::NoFloor { best: 0, .. }), "{e}");
        // A covered camera.
        let dark = DepthFrame::new(
            vec![0; (k.width * k.height) as usize],
            k,
            CameraMount::default(),
            0.0,
        )
        .unwrap();
        let e = fit_floor(&dark, &FloorFitConfig::default()).unwrap_err();
        assert_eq!(
            e,
            FloorFitError::TooFewSamples {
                found: 0,
                needed: 300
            }
        );
    }
}
