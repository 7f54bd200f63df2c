//! Short-term obstacle memory: obstacle points of recent frames kept in the odometry frame,
//! so an obstacle the robot is passing still counts after it has left the camera's field of
//! view (the depth camera sees +-40 deg; a box beside the Go2 is invisible).
//!
//! Beyond the paper, whose P_t holds the current frame only. Points live in a 2D grid of
//! `cell_m` cells (one point per cell, the newest); each frame:
//! 1. cells older than `horizon_s` or farther than `radius_m` from the robot are dropped;
//! 2. cells inside the current field of view and depth range are dropped (the current frame
//!    sees that space: whatever is still there is in the frame), except those nearer than
//!    the camera's minimum range, which the camera cannot see;
//! 3. the current frame's points are inserted.
//!
//! P_t for planning is the current frame's points plus the remembered ones, in the current
//! robot frame. Without odometry (no pose given) the memory is not used.
//!
//! # Configuration (`[memory]`)
//! | key | default | why |
//! |---|---|---|
//! | `enabled` | true | |
//! | `horizon_s` | 3.0 | long enough to pass a 1 m obstacle at 0.4 m/s with margin; short enough for odometry drift to stay at centimetres |
//! | `radius_m` | 2.5 | the candidates' horizon (1.6-2 m) plus the footprint |
//! | `cell_m` | 0.05 | a fifth of d_s |

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::frame::{CameraMount, Intrinsics};
use super::pose::Pose2;
use crate::Vec2;
use crate::error::ConfigError;

/// Memory settings (TOML section `[memory]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MemoryConfig {
    /// Whether remembered points join P_t.
    pub enabled: bool,
    /// How long a point is kept, seconds.
    pub horizon_s: f64,
    /// Points farther than this from the robot are forgotten, metres.
    pub radius_m: f64,
    /// Grid cell size, metres.
    pub cell_m: f64,
}

impl Default for MemoryConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            horizon_s: 3.0,
            radius_m: 2.5,
            cell_m: 0.05,
        }
    }
}

impl MemoryConfig {
    /// Checks the values; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ConfigError::require_non_negative("memory", &[("horizon_s", self.horizon_s)])?;
        ConfigError::require_positive(
            "memory",
            &[("radius_m", self.radius_m), ("cell_m", self.cell_m)],
        )?;
        if self.cell_m < 0.005 {
            return Err(ConfigError::new(
                "memory.cell_m",
                "must be at least 0.005 m",
            ));
        }
        Ok(())
    }
}

/// The camera's view on the ground plane, for clearing remembered cells it can see.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Camera position and heading in the robot frame.
    pub mount: CameraMount,
    /// tan of the angle to the left image edge.
    pub tan_left: f64,
    /// tan of the angle to the right image edge.
    pub tan_right: f64,
    /// Nearest depth the camera measures, metres.
    pub min_range_m: f64,
    /// Farthest depth used, metres.
    pub max_range_m: f64,
}

impl View {
    /// The view of a level camera with `intrinsics` at `mount`.
    pub fn new(
        intrinsics: &Intrinsics,
        mount: &CameraMount,
        min_range_m: f64,
        max_range_m: f64,
    ) -> Self {
        Self {
            mount: *mount,
            tan_left: intrinsics.cx / intrinsics.fx,
            tan_right: (f64::from(intrinsics.width) - intrinsics.cx) / intrinsics.fx,
            min_range_m,
            max_range_m,
        }
    }

    /// Whether a robot-frame point is inside the view and its measurable depth range.
    pub fn sees(&self, p: Vec2) -> bool {
        let z = p.x - self.mount.forward_m;
        let l = p.y - self.mount.lateral_m;
        z >= self.min_range_m
            && z <= self.max_range_m
            && l <= z * self.tan_left
            && -l <= z * self.tan_right
    }
}

/// The memory: grid cell -> (stamp, odometry-frame point).
#[derive(Debug, Clone, Default)]
pub struct ObstacleMemory {
    cells: HashMap<(i64, i64), (f64, Vec2)>,
}

impl ObstacleMemory {
    /// Forgets everything.
    pub fn clear(&mut self) {
        self.cells.clear();
    }

    /// Number of remembered cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Updates with the current frame's points (robot frame at `pose`, time `stamp_s`) and
    /// returns the remembered points that are not in the current frame, in the robot frame.
    pub fn update(
        &mut self,
        cfg: &MemoryConfig,
        view: &View,
        stamp_s: f64,
        pose: &Pose2,
        current: &[[f64; 2]],
    ) -> Vec<[f64; 2]> {
        let r2 = cfg.radius_m * cfg.radius_m;
        self.cells.retain(|_, (t, p)| {
            let local = pose.to_local(*p);
            stamp_s - *t <= cfg.horizon_s
                && *t <= stamp_s
                && local.norm_squared() <= r2
                && !view.sees(local)
        });
        let remembered: Vec<[f64; 2]> = self
            .cells
            .values()
            .map(|(_, p)| {
                let l = pose.to_local(*p);
                [l.x, l.y]
            })
            .collect();
        for q in current {
            let w = pose.to_world(Vec2::new(q[0], q[1]));
            let key = (
                (w.x / cfg.cell_m).floor() as i64,
                (w.y / cfg.cell_m).floor() as i64,
            );
            self.cells.insert(key, (stamp_s, w));
        }
        remembered
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> View {
        View::new(&Intrinsics::default(), &CameraMount::default(), 0.2, 5.0)
    }

    #[test]
    fn view_wedge_of_the_default_camera() {
        let v = view();
        // Camera at x = 0.3; straight ahead 1 m: seen. 1 m ahead of the camera, 0.9 m left
        // (tan 0.9 > 320/385 = 0.83): outside. Beside the robot: outside. Too near: outside.
        assert!(v.sees(Vec2::new(1.3, 0.0)));
        assert!(!v.sees(Vec2::new(1.3, 0.9)));
        assert!(v.sees(Vec2::new(1.3, 0.8)));
        assert!(!v.sees(Vec2::new(0.0, 0.6)));
        assert!(!v.sees(Vec2::new(0.4, 0.0)));
    }

    #[test]
    fn points_leaving_the_view_are_remembered_then_expire() {
        let cfg = MemoryConfig::default();
        let v = view();
        let mut m = ObstacleMemory::default();
        // An obstacle 1.3 m ahead, 0.5 m left, seen at t = 0.
        let got = m.update(&cfg, &v, 0.0, &Pose2::new(0.0, 0.0, 0.0), &[[1.3, 0.5]]);
        assert!(got.is_empty());
        // The robot drives 1.3 m: the obstacle is beside it, out of view, and remembered in
        // the new robot frame.
        let got = m.update(&cfg, &v, 3.0, &Pose2::new(1.3, 0.0, 0.0), &[]);
        assert_eq!(got.len(), 1);
        assert!((got[0][0] - 0.0).abs() < 1e-9 && (got[0][1] - 0.5).abs() < 1e-9);
        // Past the horizon it is gone.
        let got = m.update(&cfg, &v, 3.1, &Pose2::new(1.3, 0.0, 0.0), &[]);
        assert!(got.is_empty());
    }

    #[test]
    fn space_the_camera_sees_empty_is_cleared() {
        let cfg = MemoryConfig::default();
        let v = view();
        let mut m = ObstacleMemory::default();
        m.update(&cfg, &v, 0.0, &Pose2::default(), &[[2.0, 0.0]]);
        // Still in view, not observed any more (it moved away): cleared.
        let got = m.update(&cfg, &v, 0.1, &Pose2::default(), &[]);
        assert!(got.is_empty());
        assert!(m.is_empty());
    }
}
