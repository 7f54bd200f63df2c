//! Local geometric representation from depth (paper section 3.2, "Depth Back-Projection" and
//! "TTC-Based Risk Estimation").
//!
//! - [`frame`]: depth frames (u16 millimetres, 0 = invalid), pinhole intrinsics, camera mount.
//! - [`backproject`]: pixels -> robot-frame ground-plane obstacle points P_t (eq. 6-7).
//! - [`floor`]: the camera's height, pitch and roll measured from the floor plane in a frame
//!   (beyond the paper).
//! - [`health`]: whether a frame shows the world (blind, one depth, beyond range) and carries
//!   the configured camera's calibration (beyond the paper).
//! - [`memory`]: short-term obstacle memory in the odometry frame (beyond the paper).
//! - [`obstacles`]: P_t (eq. 7) indexed by a kiddo KD-tree for nearest-point queries.
//! - [`pose`]: planar poses and moving robot-frame points between poses.
//! - [`ttc`]: region deciles, approach speed (eq. 8), TTC (eq. 9), emergency mode and side
//!   suppression.

pub mod backproject;
pub mod floor;
pub mod frame;
pub mod health;
pub mod memory;
pub mod obstacles;
pub mod pose;
pub mod ttc;

pub use backproject::{BackProjectionConfig, RobotPoint, back_project, back_project_pixel};
pub use floor::{FloorFit, FloorFitConfig, FloorFitError, fit_floor};
pub use frame::{CameraMount, DepthFrame, Intrinsics};
pub use health::{CalibrationMismatch, CalibrationTolerance, DepthCheckConfig, DepthFault};
pub use memory::{MemoryConfig, ObstacleMemory, View};
pub use obstacles::{Nearest, ObstacleSet};
pub use pose::{Pose2, reframe, wrap_angle};
pub use ttc::{RegionDepths, RiskEstimate, TtcConfig, TtcEstimator};
