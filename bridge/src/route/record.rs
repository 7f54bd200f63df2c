//! Recording a route on the robot (`semgeonav-bridge record-route`): while the operator
//! drives (the Go2's remote, the console), the newest RGB frame becomes a node every
//! `spacing` of odometry distance, or every so many seconds, and the route is written in
//! [`crate::route`]'s layout when the recording stops, with the last frame as the
//! destination node. This is visualnav-transformer's `create_topomap.py` (one image per
//! second of a recorded drive) with distance spacing added, which keeps node density even
//! when the robot waits.
//!
//! [`RouteRecording`] is the pure part: it is offered one look at the live feed per tick,
//! with the time of the tick (an injected clock), and decides which frames are nodes.

use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;
use thiserror::Error;

use crate::route::RouteMeta;

/// Odometry distance between nodes unless the operator says otherwise, metres
/// (`record-route --spacing-m`, a RECORD_START without a spacing, the console's recordings).
pub const DEFAULT_SPACING_M: f64 = 0.5;

/// When a new node is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spacing {
    /// Every so many metres of odometry (needs odometry).
    Metres(f64),
    /// Every so many seconds (odometry optional: poses are stored when every node has one).
    Seconds(f64),
}

/// A recording that cannot go on.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RouteRecordError {
    /// The spacing is not a positive number.
    #[error("the node spacing must be positive, got {0}")]
    Spacing(f64),
    /// The camera changed its image size mid-route (a route's nodes are of one size).
    #[error("the camera's frames changed from {was:?} to {now:?} during the recording")]
    SizeChanged {
        /// The first node's size.
        was: (u32, u32),
        /// The new frame's size.
        now: (u32, u32),
    },
    /// Nothing was recorded.
    #[error(
        "no node was recorded: no fresh RGB frame{} arrived",
        if *.0 { " with odometry" } else { "" }
    )]
    Empty(bool),
}

/// The nodes of a route being recorded.
#[derive(Debug, Clone)]
pub struct RouteRecording {
    spacing: Spacing,
    nodes: Vec<RgbImage>,
    poses: Vec<Option<Pose2>>,
    travelled_m: f64,
    last_pose: Option<Pose2>,
    last_node_s: f64,
    latest: Option<(RgbImage, Option<Pose2>, f64)>,
    skipped: u64,
}

/// Below this odometry distance (m) since the last node, the last frame adds no node.
const END_MIN_M: f64 = 0.05;

impl RouteRecording {
    /// An empty recording.
    pub fn new(spacing: Spacing) -> Result<Self, RouteRecordError> {
        let v = match spacing {
            Spacing::Metres(v) | Spacing::Seconds(v) => v,
        };
        if !(v.is_finite() && v > 0.0) {
            return Err(RouteRecordError::Spacing(v));
        }
        Ok(Self {
            spacing,
            nodes: Vec::new(),
            poses: Vec::new(),
            travelled_m: 0.0,
            last_pose: None,
            last_node_s: f64::NEG_INFINITY,
            latest: None,
            skipped: 0,
        })
    }

    /// One look at the feed at `now_s`: the fresh frame and pose, if any. Returns whether
    /// the frame became a node.
    pub fn offer(
        &mut self,
        now_s: f64,
        rgb: Option<RgbImage>,
        pose: Option<Pose2>,
    ) -> Result<bool, RouteRecordError> {
        if let (Some(p), Some(prev)) = (pose, self.last_pose) {
            self.travelled_m += (p.position() - prev.position()).norm();
        }
        if pose.is_some() {
            self.last_pose = pose;
        }
        let needs_pose = matches!(self.spacing, Spacing::Metres(_));
        let Some(img) = rgb.filter(|_| pose.is_some() || !needs_pose) else {
            self.skipped += 1;
            return Ok(false);
        };
        if let Some(first) = self.nodes.first()
            && (first.width, first.height) != (img.width, img.height)
        {
            return Err(RouteRecordError::SizeChanged {
                was: (first.width, first.height),
                now: (img.width, img.height),
            });
        }
        let due = self.nodes.is_empty()
            || match self.spacing {
                Spacing::Metres(m) => self.travelled_m >= m,
                Spacing::Seconds(s) => now_s - self.last_node_s >= s,
            };
        if due {
            self.nodes.push(img);
            self.poses.push(pose);
            self.travelled_m = 0.0;
            self.last_node_s = now_s;
            self.latest = None;
        } else {
            self.latest = Some((img, pose, now_s));
        }
        Ok(due)
    }

    /// Nodes so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether no node was taken yet.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Looks skipped for a missing or stale stream.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Ends the recording: the newest frame becomes the destination node when the robot
    /// moved on since the last node (by odometry, or half a spacing in time without it).
    /// Poses go into the metadata when every node has one.
    pub fn finish(
        mut self,
        camera: Option<String>,
    ) -> Result<(Vec<RgbImage>, RouteMeta), RouteRecordError> {
        if let Some((img, pose, at)) = self.latest.take() {
            let moved = match (self.spacing, pose) {
                (_, Some(_)) => self.travelled_m >= END_MIN_M,
                (Spacing::Seconds(s), None) => at - self.last_node_s >= s / 2.0,
                (Spacing::Metres(_), None) => false,
            };
            if moved {
                self.nodes.push(img);
                self.poses.push(pose);
            }
        }
        if self.nodes.is_empty() {
            return Err(RouteRecordError::Empty(matches!(
                self.spacing,
                Spacing::Metres(_)
            )));
        }
        let poses = if self.poses.iter().all(Option::is_some) {
            self.poses
                .iter()
                .flatten()
                .map(|p| [p.x, p.y, p.yaw])
                .collect()
        } else {
            Vec::new()
        };
        let meta = RouteMeta {
            spacing_m: match self.spacing {
                Spacing::Metres(m) => Some(m),
                Spacing::Seconds(_) => None,
            },
            spacing_s: match self.spacing {
                Spacing::Seconds(s) => Some(s),
                Spacing::Metres(_) => None,
            },
            camera,
            poses,
        };
        Ok((self.nodes, meta))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(v: u8) -> RgbImage {
        RgbImage {
            width: 8,
            height: 6,
            data: vec![v; 8 * 6 * 3],
        }
    }

    #[test]
    fn distance_spacing_takes_a_node_every_half_metre_and_the_last_frame() {
        let mut r = RouteRecording::new(Spacing::Metres(0.5)).unwrap();
        // 20 Hz looks at 0.4 m/s: 0.02 m per look; a node every 25 looks.
        let mut kept = Vec::new();
        for i in 0..60u32 {
            let x = f64::from(i) * 0.02;
            let t = f64::from(i) * 0.05;
            if r.offer(t, Some(frame(i as u8)), Some(Pose2::new(x, 0.0, 0.0)))
                .unwrap()
            {
                kept.push(i);
            }
        }
        assert_eq!(kept, [0, 25, 50]);
        // Without odometry nothing is taken in distance mode.
        assert!(!r.offer(3.0, Some(frame(99)), None).unwrap());
        assert_eq!(r.skipped(), 1);
        let (nodes, meta) = r.finish(Some("front".into())).unwrap();
        // Looks 51..59 moved 0.18 m past node 2: the last one (59) is the destination.
        assert_eq!(nodes.len(), 4);
        assert_eq!(nodes[3].data[0], 59);
        assert_eq!(meta.spacing_m, Some(0.5));
        assert_eq!(meta.spacing_s, None);
        assert_eq!(meta.poses.len(), 4);
        assert!((meta.poses[1][0] - 0.5).abs() < 1e-9);
        assert!((meta.poses[3][0] - 1.18).abs() < 1e-9);
        assert_eq!(meta.camera.as_deref(), Some("front"));
    }

    #[test]
    fn standing_still_adds_nothing_and_time_spacing_works_without_odometry() {
        let mut r = RouteRecording::new(Spacing::Metres(0.5)).unwrap();
        for i in 0..100u32 {
            r.offer(
                f64::from(i) * 0.05,
                Some(frame(1)),
                Some(Pose2::new(1.0, 2.0, 0.3)),
            )
            .unwrap();
        }
        let (nodes, _) = r.finish(None).unwrap();
        assert_eq!(
            nodes.len(),
            1,
            "a robot that never moved has a one-node route"
        );

        let mut r = RouteRecording::new(Spacing::Seconds(1.0)).unwrap();
        let mut kept = 0;
        for i in 0..=70u32 {
            kept += usize::from(r.offer(f64::from(i) / 20.0, Some(frame(2)), None).unwrap());
        }
        // Nodes at 0, 1, 2, 3 s; the last look (3.5 s) is half a spacing on: a fifth node.
        assert_eq!(kept, 4);
        let (nodes, meta) = r.finish(None).unwrap();
        assert_eq!(nodes.len(), 5);
        assert_eq!(meta.spacing_s, Some(1.0));
        assert!(meta.poses.is_empty(), "no odometry, no poses");
    }

    #[test]
    fn bad_spacing_a_size_change_and_an_empty_recording_are_refused() {
        assert_eq!(
            RouteRecording::new(Spacing::Metres(0.0)).unwrap_err(),
            RouteRecordError::Spacing(0.0)
        );
        assert!(RouteRecording::new(Spacing::Seconds(f64::NAN)).is_err());
        let mut r = RouteRecording::new(Spacing::Seconds(0.5)).unwrap();
        r.offer(0.0, Some(frame(1)), None).unwrap();
        let other = RgbImage {
            width: 4,
            height: 3,
            data: vec![0; 36],
        };
        let e = r.offer(1.0, Some(other), None).unwrap_err();
        assert!(e.to_string().contains("(8, 6) to (4, 3)"), "{e}");
        let r = RouteRecording::new(Spacing::Metres(0.5)).unwrap();
        let e = r.finish(None).unwrap_err();
        assert!(e.to_string().contains("with odometry"), "{e}");
    }
}
