//! The geometric planner (paper section 3.2): TTC reshaping, gradient-based refinement of
//! every semantic candidate under C(q) (eq. 10), argmin selection (eq. 14), temporal
//! smoothing (eq. 15), increment limits and the bounded (v, w) command, switched by [`Mode`]
//! for the ablations.
//!
//! One call of [`Planner::plan`] per depth frame:
//!
//! ```text
//! depth frame --back-projection--> P_t (KD-tree) ----------------------+
//!      |                                                               v
//!      +--TTC estimator--> risk --reshape--> candidates --refine--> C(q) --argmin--> q*
//!                                                                                  |
//!                 (v, w) <--bounds-- increment limits <-- PD rule <-- smoothing <--+ w_t
//! ```
//!
//! Submodules: [`footprint`] (B(q_i), delta_i: eq. 13), [`cost`] (the five terms of eq. 10),
//! [`optimizer`] (L-BFGS), [`reshape`] (TTC reshaping), [`selection`] (the argmin of
//! eq. 14), [`smoothing`] (eq. 15), [`emergency`] (every effect of emergency mode and side
//! suppression, with its keys), [`apf`] (the APF-Only baseline).

pub mod apf;
pub mod cost;
pub mod emergency;
pub mod footprint;
pub mod optimizer;
pub mod reshape;
pub mod selection;
pub mod smoothing;

use crate::Vec2;
use crate::config::{Config, Mode};
use crate::control::{Command, bound, pd_control};
use crate::error::Error;
use crate::geometry::{
    DepthFrame, ObstacleMemory, ObstacleSet, Pose2, RiskEstimate, TtcEstimator, View, back_project,
};
use cost::{CostBreakdown, Objective};
use footprint::Footprint;
use optimizer::minimize;
use selection::select_argmin;
use smoothing::Smoother;

/// A trajectory: M waypoints in the robot frame (x forward, y left), metres.
pub type Trajectory = Vec<Vec2>;

/// Largest coordinate accepted in a candidate, metres.
pub const MAX_CANDIDATE_COORDINATE_M: f64 = 1000.0;

/// What the planner did with one candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateReport {
    /// Index in the input.
    pub index: usize,
    /// The candidate after TTC reshaping (the input itself when reshaping is off): q^0.
    pub reshaped: Trajectory,
    /// The refined trajectory (q^0 when refinement is off).
    pub refined: Trajectory,
    /// C and its terms for the refined trajectory.
    pub cost: CostBreakdown,
    /// C of q^0 before refinement.
    pub initial_cost: f64,
    /// Optimizer iterations.
    pub iterations: usize,
}

/// The planner's output for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOutput {
    /// Mode that produced it.
    pub mode: Mode,
    /// The bounded velocity command.
    pub command: Command,
    /// TTC risk estimate of the frame (computed in every mode, applied where the mode says).
    pub risk: RiskEstimate,
    /// Whether emergency handling was applied.
    pub emergency: bool,
    /// Every candidate with its cost.
    pub candidates: Vec<CandidateReport>,
    /// Index of the selected candidate.
    pub selected: usize,
    /// The trajectory the command follows (refined q*, the raw candidate, or the APF path).
    pub trajectory: Trajectory,
    /// w_t: the tracked waypoint of `trajectory`.
    pub waypoint: Vec2,
    /// w^_t: after temporal smoothing.
    pub smoothed_waypoint: Vec2,
    /// Unit goal direction used by R_p.
    pub goal_direction: Vec2,
    /// |P_t|.
    pub obstacle_points: usize,
}

/// Checks that there is at least one candidate, all have the same non-zero length, and every
/// coordinate is finite and within [`MAX_CANDIDATE_COORDINATE_M`].
pub fn validate_candidates(candidates: &[Trajectory]) -> Result<usize, Error> {
    let first = candidates
        .first()
        .ok_or_else(|| Error::InvalidCandidates("no candidates".into()))?;
    let m = first.len();
    if m == 0 {
        return Err(Error::InvalidCandidates(
            "candidate 0 has no waypoints".into(),
        ));
    }
    for (i, c) in candidates.iter().enumerate() {
        if c.len() != m {
            return Err(Error::InvalidCandidates(format!(
                "candidate {i} has {} waypoints, candidate 0 has {m}",
                c.len()
            )));
        }
        for (j, p) in c.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite())
                || p.x.abs() > MAX_CANDIDATE_COORDINATE_M
                || p.y.abs() > MAX_CANDIDATE_COORDINATE_M
            {
                return Err(Error::InvalidCandidates(format!(
                    "candidate {i} waypoint {j} is ({}, {}): not finite or beyond {} m",
                    p.x, p.y, MAX_CANDIDATE_COORDINATE_M
                )));
            }
        }
    }
    Ok(m)
}

/// The semantic consensus direction: the normalized mean of the unit directions of the
/// candidates' end points; +x when they cancel out.
pub fn goal_direction(candidates: &[Trajectory]) -> Vec2 {
    let sum: Vec2 = candidates
        .iter()
        .filter_map(|c| c.last())
        .filter(|p| p.norm() > 1e-9)
        .map(|p| p / p.norm())
        .sum();
    if sum.norm() > 1e-9 {
        sum / sum.norm()
    } else {
        Vec2::new(1.0, 0.0)
    }
}

/// The geometric planner with its state (TTC history and smoothing filter).
#[derive(Debug, Clone)]
pub struct Planner {
    config: Config,
    footprint: Footprint,
    ttc: TtcEstimator,
    smoother: Smoother,
    memory: ObstacleMemory,
    turn: emergency::TurnDirection,
}

impl Planner {
    /// A planner for a validated configuration.
    pub fn new(config: Config) -> Result<Self, Error> {
        config.validate()?;
        Ok(Self {
            footprint: Footprint::new(&config.cost.footprint),
            ttc: TtcEstimator::new(config.ttc.clone()),
            smoother: Smoother::default(),
            memory: ObstacleMemory::default(),
            turn: emergency::TurnDirection::default(),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Forgets the TTC history and the smoothing state (after a stop or a pause).
    pub fn reset(&mut self) {
        self.ttc.reset();
        self.smoother.reset();
        self.memory.clear();
        self.turn.reset();
    }

    /// Back-projects `frame` into P_t and updates the TTC estimate. With the robot's
    /// odometry pose at the frame's time, P_t also holds the remembered obstacle points of
    /// recent frames (see [`crate::geometry::memory`]).
    pub fn perceive(
        &mut self,
        frame: &DepthFrame,
        pose: Option<&Pose2>,
    ) -> Result<(ObstacleSet, RiskEstimate), Error> {
        let mut points = back_project(frame, &self.config.backprojection);
        if let Some(pose) = pose.filter(|p| p.is_finite() && self.config.memory.enabled) {
            let bp = &self.config.backprojection;
            let view = View::new(
                frame.intrinsics(),
                frame.mount(),
                bp.min_range_m,
                bp.max_range_m,
            );
            let remembered =
                self.memory
                    .update(&self.config.memory, &view, frame.stamp_s(), pose, &points);
            points.extend(remembered);
        }
        let obstacles = ObstacleSet::new(points)?;
        let risk = self.ttc.update(frame, &self.config.backprojection);
        Ok((obstacles, risk))
    }

    /// Plans on one depth frame. `goal_direction` (robot frame, any length) overrides the
    /// candidates' consensus direction for R_p.
    pub fn plan(
        &mut self,
        frame: &DepthFrame,
        candidates: &[Trajectory],
        goal_direction: Option<Vec2>,
    ) -> Result<PlanOutput, Error> {
        self.plan_frame(frame, None, candidates, goal_direction)
    }

    /// [`Planner::plan`] with the robot's odometry pose at the frame's time, which enables
    /// the short-term obstacle memory.
    pub fn plan_with_pose(
        &mut self,
        frame: &DepthFrame,
        pose: &Pose2,
        candidates: &[Trajectory],
        goal_direction: Option<Vec2>,
    ) -> Result<PlanOutput, Error> {
        self.plan_frame(frame, Some(pose), candidates, goal_direction)
    }

    fn plan_frame(
        &mut self,
        frame: &DepthFrame,
        pose: Option<&Pose2>,
        candidates: &[Trajectory],
        goal_direction: Option<Vec2>,
    ) -> Result<PlanOutput, Error> {
        validate_candidates(candidates)?;
        let (obstacles, risk) = self.perceive(frame, pose)?;
        self.plan_on(
            &obstacles,
            risk,
            frame.stamp_s(),
            candidates,
            goal_direction,
        )
    }

    /// Plans on an already built obstacle set and risk estimate at time `stamp_s`.
    pub fn plan_on(
        &mut self,
        obstacles: &ObstacleSet,
        risk: RiskEstimate,
        stamp_s: f64,
        candidates: &[Trajectory],
        goal_direction: Option<Vec2>,
    ) -> Result<PlanOutput, Error> {
        let m = validate_candidates(candidates)?;
        let goal = match goal_direction {
            Some(g) if g.x.is_finite() && g.y.is_finite() && g.norm() > 1e-9 => g / g.norm(),
            Some(g) if !(g.x.is_finite() && g.y.is_finite()) => {
                return Err(Error::InvalidGoalDirection(g.x, g.y));
            }
            _ => self::goal_direction(candidates),
        };
        let cfg = &self.config;
        let mode = cfg.mode;
        let emergency = mode.uses_ttc() && risk.emergency;

        let mut reports = Vec::with_capacity(candidates.len());
        for (index, candidate) in candidates.iter().enumerate() {
            let reshaped = if mode.uses_ttc() {
                reshape::reshape(candidate, &risk, &cfg.reshape)
            } else {
                candidate.clone()
            };
            let objective = Objective {
                config: &cfg.cost,
                footprint: &self.footprint,
                obstacles,
                original: &reshaped,
                goal,
                progress_enabled: !emergency,
            };
            let (refined, initial_cost, iterations) = if mode.uses_refinement() {
                let r = minimize(&reshaped, &cfg.optimizer, |q, g| {
                    objective.evaluate(q, Some(g))
                });
                (r.trajectory, r.initial_cost, r.iterations)
            } else {
                (reshaped.clone(), objective.evaluate(&reshaped, None), 0)
            };
            let cost = objective.breakdown(&refined);
            reports.push(CandidateReport {
                index,
                reshaped,
                refined,
                cost,
                initial_cost,
                iterations,
            });
        }

        let (selected, trajectory) = match mode {
            Mode::Raw => (0, candidates[0].clone()),
            Mode::Apf => {
                let c = &candidates[0];
                let length: f64 = std::iter::once(Vec2::zeros())
                    .chain(c.iter().copied())
                    .collect::<Vec<_>>()
                    .windows(2)
                    .map(|w| (w[1] - w[0]).norm())
                    .sum();
                let path = apf::apf_trajectory(c[m - 1], m, length / m as f64, obstacles, &cfg.apf);
                (0, path)
            }
            Mode::Full | Mode::Gradient | Mode::Ttc => {
                let best = select_argmin(reports.iter().map(|r| r.cost.total));
                (best, reports[best].refined.clone())
            }
        };

        let k = cfg.control.waypoint_index.min(m - 1);
        let mut waypoint = trajectory[k];
        if emergency && let Some(r) = reports.get(selected) {
            waypoint = emergency::clamp_forward(waypoint, r.reshaped[k]);
        }
        let (smoothed_waypoint, command) = if mode.uses_smoothing() {
            let s = self
                .smoother
                .smooth_waypoint(waypoint, emergency, stamp_s, &cfg.smoothing);
            let mut cmd = pd_control(s, &cfg.control);
            if mode == Mode::Full {
                cmd = self.turn.direct(s, cmd, &risk, &cfg.control);
            }
            (s, self.smoother.limit_increments(cmd, &cfg.smoothing))
        } else {
            let cmd = pd_control(waypoint, &cfg.control);
            self.smoother.record(cmd);
            (waypoint, cmd)
        };

        Ok(PlanOutput {
            mode,
            command: bound(command, &cfg.control),
            risk,
            emergency,
            candidates: reports,
            selected,
            trajectory,
            waypoint,
            smoothed_waypoint,
            goal_direction: goal,
            obstacle_points: obstacles.len(),
        })
    }
}
