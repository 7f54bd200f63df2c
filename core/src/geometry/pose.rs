//! Planar poses (x, y, yaw) and moving robot-frame points between two poses, e.g. semantic
//! candidates computed at one pose and planned on at a later one (odometry compensation).

use serde::{Deserialize, Serialize};

use crate::Vec2;

/// A planar pose in a fixed frame: position in metres, yaw in radians (counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Yaw, radians.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// Position.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Unit heading vector.
    pub fn heading(&self) -> Vec2 {
        Vec2::new(self.yaw.cos(), self.yaw.sin())
    }

    /// A point given in this pose's frame, in the fixed frame.
    pub fn to_world(&self, local: Vec2) -> Vec2 {
        let (s, c) = self.yaw.sin_cos();
        Vec2::new(
            self.x + c * local.x - s * local.y,
            self.y + s * local.x + c * local.y,
        )
    }

    /// A fixed-frame point, in this pose's frame.
    pub fn to_local(&self, world: Vec2) -> Vec2 {
        let (s, c) = self.yaw.sin_cos();
        let d = world - self.position();
        Vec2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let t = a.rem_euclid(std::f64::consts::TAU);
    if t > std::f64::consts::PI {
        t - std::f64::consts::TAU
    } else {
        t
    }
}

/// Moves points expressed in the robot frame at pose `from` into the robot frame at `to`.
pub fn reframe(points: &[Vec2], from: &Pose2, to: &Pose2) -> Vec<Vec2> {
    points
        .iter()
        .map(|p| to.to_local(from.to_world(*p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_known_transform() {
        let p = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        // One metre ahead of a robot at (1, 2) facing +y is (1, 3).
        let w = p.to_world(Vec2::new(1.0, 0.0));
        assert!((w - Vec2::new(1.0, 3.0)).norm() < 1e-12);
        assert!((p.to_local(w) - Vec2::new(1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn reframe_after_driving_forward() {
        // A point 2 m ahead; after driving 0.5 m forward it is 1.5 m ahead.
        let a = Pose2::new(0.0, 0.0, 0.3);
        let b = Pose2::new(0.5 * 0.3f64.cos(), 0.5 * 0.3f64.sin(), 0.3);
        let r = reframe(&[Vec2::new(2.0, 0.0)], &a, &b);
        assert!((r[0] - Vec2::new(1.5, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}
