//! What the loops hand each other: the geometric loop's [`Event`]s (depth frames and every
//! other [`Input`]), the semantic loop's [`CandidateSet`], and the operator's [`Goal`].

use std::time::Instant;

use semgeonav_core::geometry::{DepthFrame, Pose2};
use semgeonav_core::image::RgbImage;
use semgeonav_core::planner::Trajectory;
use semgeonav_core::semantic::source::{CandidateSource, SourceError};

use crate::safety::monitor::OperatorInput;
use crate::transport::estop::EstopEvent;

/// What reaches the geometric loop: depth frames, which it plans on (only the newest of a
/// batch), and every other input, which it handles in order.
pub(super) enum Event {
    /// A depth frame, its capture time (µs) and its arrival.
    Depth(Box<DepthFrame>, i64, Instant),
    /// Anything else.
    Input(Input),
}

impl From<Input> for Event {
    fn from(i: Input) -> Self {
        Self::Input(i)
    }
}

/// The geometric loop's inputs other than depth frames.
pub(super) enum Input {
    /// Odometry and its arrival.
    State(Pose2, Instant),
    /// Operator input, who sent it (with `(unverified: why)` after the name of a STOP or
    /// e-stop whose signature did not check out); e-stops carry their number in
    /// `Shared::estops`.
    Operator(OperatorInput, String, u64),
    /// A new goal: id and name.
    Goal(i64, String),
    /// Candidates and when their input was taken.
    Candidates(Box<CandidateSet>, Instant),
    /// The semantic module failed on a cycle: its number, when its input was taken.
    SemanticError(SourceError, i64, Instant),
    /// The serial e-stop; trips carry their number in `Shared::serial_trips`.
    Estop(EstopEvent, u64),
    /// Something for the log and telemetry's events (a route recorded, a recording refused).
    Note(String),
    /// The robot's health (the Go2's low-level state) and its arrival.
    Health(crate::safety::robot_health::Health, Instant),
}

/// The operator's goal: a goal image, or a route (handed to the candidate source when it
/// came, so nothing of it is kept here).
#[derive(Debug, Clone)]
pub(super) struct Goal {
    pub(super) id: i64,
    /// The goal image (`None`: a route is the goal).
    pub(super) image: Option<RgbImage>,
}

/// Candidates from the semantic loop.
#[derive(Debug, Clone)]
pub(super) struct CandidateSet {
    pub(super) trajectories: Vec<Trajectory>,
    /// Odometry pose the candidates' frame is at (the pose when their RGB frame arrived).
    pub(super) pose: Pose2,
    /// The goal they head for (-1: a source without goal images).
    pub(super) goal_id: i64,
    pub(super) distance: Option<f64>,
    /// The source declared its destination reached (a route's last node).
    pub(super) reached: bool,
    /// The route followed (its name) and where the source stands on it.
    pub(super) route: Option<(String, semgeonav_core::semantic::source::RouteStatus)>,
    pub(super) cycle_ms: f64,
    /// The semantic cycle that made them (-1: not known).
    pub(super) cycle: i64,
}

impl CandidateSet {
    /// The `trajectories` `source` has just proposed at `pose` in `cycle` (which took
    /// `cycle_ms`), heading for goal `goal_id`, with what the source now says of its goal and
    /// of the route `route_name`.
    pub(super) fn proposed(
        source: &dyn CandidateSource,
        trajectories: Vec<Trajectory>,
        route_name: &str,
        pose: Pose2,
        goal_id: i64,
        cycle_ms: f64,
        cycle: i64,
    ) -> Self {
        Self {
            trajectories,
            pose,
            goal_id,
            distance: source.goal_distance(),
            reached: source.goal_reached(),
            route: source
                .route_status()
                .map(|status| (route_name.to_owned(), status)),
            cycle_ms,
            cycle,
        }
    }
}
