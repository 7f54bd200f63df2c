//! Depth frames, pinhole intrinsics and the camera mount on the robot.
//!
//! Conventions: depth is `u16` millimetres per pixel, row-major, `0` = invalid (RealSense
//! convention). Pixel `(u, v)` has `u` to the right and `v` down. The robot base frame has
//! x forward, y left, z up, with its origin on the ground below the base centre.

use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, Error};

/// Pinhole intrinsics of a depth camera and the image size they belong to.
///
/// Default: a RealSense-D435-like depth stream at 640x480, `fx = fy = 385`, principal point
/// at the image centre `(320, 240)`. That is a horizontal field of view of
/// `2 atan(320 / 385) = 79.5 deg` and a vertical one of 63.9 deg, close to what the D435
/// reports for its 640x480 depth profile (fx, fy about 383-391 depending on the unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
}

impl Default for Intrinsics {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 385.0,
            fy: 385.0,
            cx: 320.0,
            cy: 240.0,
        }
    }
}

impl Intrinsics {
    /// Checks that the focal lengths are positive and finite, the principal point finite and
    /// the image non-empty. `key` prefixes the names in the error.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        if self.width == 0 || self.height == 0 {
            return Err(ConfigError::new(
                format!("{key}.width"),
                "image size must be non-zero",
            ));
        }
        for (name, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value >= 1.0) {
                return Err(ConfigError::new(
                    format!("{key}.{name}"),
                    format!("focal length must be finite and at least 1 px, got {value}"),
                ));
            }
        }
        for (name, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(ConfigError::new(
                    format!("{key}.{name}"),
                    format!("principal point must be finite, got {value}"),
                ));
            }
        }
        Ok(())
    }
}

/// Where the depth camera sits on the robot.
///
/// Default: a camera on the Go2's head mount, 0.30 m ahead of the base centre, on the
/// centre line, 0.38 m above the ground, level (pitch 0). Measure and configure these for
/// each robot: the height band filter in [`crate::geometry::backproject`] depends on them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraMount {
    /// Optical centre ahead of the base centre, metres.
    pub forward_m: f64,
    /// Optical centre left of the base centre, metres.
    pub lateral_m: f64,
    /// Optical centre above the ground, metres.
    pub height_m: f64,
    /// Downward pitch of the optical axis, radians (positive = looking down).
    pub pitch_rad: f64,
}

impl Default for CameraMount {
    fn default() -> Self {
        Self {
            forward_m: 0.30,
            lateral_m: 0.0,
            height_m: 0.38,
            pitch_rad: 0.0,
        }
    }
}

impl CameraMount {
    /// Checks that every value is finite and the pitch within +-90 degrees.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        for (name, value) in [
            ("forward_m", self.forward_m),
            ("lateral_m", self.lateral_m),
            ("height_m", self.height_m),
            ("pitch_rad", self.pitch_rad),
        ] {
            if !value.is_finite() {
                return Err(ConfigError::new(
                    format!("{key}.{name}"),
                    format!("must be finite, got {value}"),
                ));
            }
        }
        if self.pitch_rad.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(ConfigError::new(
                format!("{key}.pitch_rad"),
                "pitch must be within (-pi/2, pi/2)",
            ));
        }
        Ok(())
    }
}

/// One depth image with everything needed to interpret it.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    depth_mm: Vec<u16>,
    intrinsics: Intrinsics,
    mount: CameraMount,
    stamp_s: f64,
}

impl DepthFrame {
    /// Builds a frame; fails when the buffer does not hold `width * height` pixels, the
    /// intrinsics or mount are invalid, or the time stamp is not finite.
    pub fn new(
        depth_mm: Vec<u16>,
        intrinsics: Intrinsics,
        mount: CameraMount,
        stamp_s: f64,
    ) -> Result<Self, Error> {
        intrinsics
            .validate("intrinsics")
            .map_err(|e| Error::InvalidFrame(e.to_string()))?;
        mount
            .validate("mount")
            .map_err(|e| Error::InvalidFrame(e.to_string()))?;
        let expected = intrinsics.width as usize * intrinsics.height as usize;
        if depth_mm.len() != expected {
            return Err(Error::InvalidFrame(format!(
                "{} pixels given, intrinsics are for {}x{} = {expected}",
                depth_mm.len(),
                intrinsics.width,
                intrinsics.height
            )));
        }
        if !stamp_s.is_finite() {
            return Err(Error::InvalidFrame(format!(
                "time stamp must be finite, got {stamp_s}"
            )));
        }
        Ok(Self {
            depth_mm,
            intrinsics,
            mount,
            stamp_s,
        })
    }

    /// Depth in millimetres, row-major.
    pub fn depth_mm(&self) -> &[u16] {
        &self.depth_mm
    }

    /// Depth of pixel `(u, v)` in millimetres (`0` = invalid or outside the image).
    pub fn at(&self, u: u32, v: u32) -> u16 {
        if u >= self.intrinsics.width || v >= self.intrinsics.height {
            return 0;
        }
        self.depth_mm[(v as usize) * self.intrinsics.width as usize + u as usize]
    }

    /// Intrinsics of the image.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Camera mount on the robot.
    pub fn mount(&self) -> &CameraMount {
        &self.mount
    }

    /// Capture time, seconds (any monotonic clock; only differences are used).
    pub fn stamp_s(&self) -> f64 {
        self.stamp_s
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.intrinsics.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.intrinsics.height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_rejects_wrong_buffer_size() {
        let err = DepthFrame::new(
            vec![0; 10],
            Intrinsics::default(),
            CameraMount::default(),
            0.0,
        )
        .unwrap_err();
        assert!(err.to_string().contains("640x480"), "{err}");
    }

    #[test]
    fn frame_rejects_bad_intrinsics_and_stamp() {
        let bad = Intrinsics {
            fx: f64::NAN,
            ..Intrinsics::default()
        };
        assert!(DepthFrame::new(vec![0; 640 * 480], bad, CameraMount::default(), 0.0).is_err());
        assert!(
            DepthFrame::new(
                vec![0; 640 * 480],
                Intrinsics::default(),
                CameraMount::default(),
                f64::INFINITY
            )
            .is_err()
        );
    }

    #[test]
    fn pixel_access_is_row_major_and_bounds_checked() {
        let intr = Intrinsics {
            width: 3,
            height: 2,
            ..Intrinsics::default()
        };
        let f = DepthFrame::new(vec![1, 2, 3, 4, 5, 6], intr, CameraMount::default(), 0.0).unwrap();
        assert_eq!(f.at(2, 0), 3);
        assert_eq!(f.at(0, 1), 4);
        assert_eq!(f.at(3, 0), 0);
    }
}
