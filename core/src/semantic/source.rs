//! Sources of semantic candidates: what the semantic loop runs every cycle.
//!
//! [`CandidateSource`] is the interface between the loops and a semantic module: given the
//! [`Observation`] of one cycle it returns N candidate trajectories of M waypoints in the
//! robot frame at the observation's pose (metres, x forward, y left). An observation holds
//! only what a robot has: its odometry pose, the current RGB frame and the goal image. A
//! source that knows more (the simulator's oracle knows the goal's position) is handed that
//! knowledge in its own constructor, on the simulator's side of the dependency graph.
//!
//! [`ModelSource`] is the learned policy (paper section 3.1, eq. 1-4): it preprocesses each
//! RGB frame and the goal image, keeps the context queue, computes the context c_t, runs the
//! distance head and samples N candidates with seeded noise. Loading a model directory from
//! disk is the caller's business (the bridge's `model_dir`).
//!
//! [`RouteSource`] is the same policy following a route of node images instead of one goal
//! image ([`super::topomap`]): each cycle it scores the observation against the nodes of the
//! window around the closest node with the distance head, conditions the candidates on the
//! subgoal, and reports the destination reached ([`CandidateSource::goal_reached`]).

use thiserror::Error;

use super::SemanticError;
use super::nomad::NomadModel;
use super::preprocess::{ContextQueue, preprocess};
use super::sampler::SeededNoise;
use super::topomap::{Arrival, TopoConfig, TopoError, TopoNav, TopoStep};
use crate::geometry::Pose2;
use crate::image::RgbImage;
use crate::planner::Trajectory;

/// What a candidate source sees at one semantic cycle.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Seconds since the source started.
    pub time_s: f64,
    /// The robot's odometry pose when the observation was taken; candidates are in the robot
    /// frame at this pose.
    pub pose: Pose2,
    /// The current RGB frame, when the source needs it.
    pub rgb: Option<&'a RgbImage>,
    /// The goal image, when the source needs it.
    pub goal_image: Option<&'a RgbImage>,
}

/// Why a source produced no candidates.
#[derive(Debug, Error)]
pub enum SourceError {
    /// The observation lacks an input the source needs.
    #[error("the {source_name} source needs {input}")]
    MissingInput {
        /// The source.
        source_name: &'static str,
        /// What is missing ("RGB frames", "the goal image").
        input: &'static str,
    },
    /// The model failed on this input.
    #[error(transparent)]
    Semantic(#[from] SemanticError),
    /// The source's noise settings are not usable.
    #[error("invalid noise settings")]
    Noise(#[from] rand_distr::NormalError),
    /// The route cannot be followed (a destination off the route, a bad distance).
    #[error(transparent)]
    Route(#[from] TopoError),
    /// The source cannot follow routes (only the learned policy does).
    #[error("the {source_name} candidate source does not follow routes")]
    NoRoutes {
        /// The source.
        source_name: String,
    },
    /// A failure as a field log recorded it (its cause chain as text), handed to the loop
    /// again by a replay.
    #[error("{0}")]
    Logged(String),
}

/// A route to follow: its node images (node 0 first) and the destination node (`None`: the
/// last).
#[derive(Debug, Clone, Copy)]
pub struct RouteGoal<'a> {
    /// Node images, node 0 first.
    pub nodes: &'a [RgbImage],
    /// The destination node (`None`: the last).
    pub destination: Option<usize>,
}

/// Where a route source stands: the route, and what the last cycle saw of it.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteStatus {
    /// Nodes on the route.
    pub nodes: usize,
    /// The destination node.
    pub destination: usize,
    /// The last cycle's decision (`None` before the first cycle).
    pub step: Option<TopoStep>,
    /// The first node of the last cycle's window.
    pub window_first: usize,
    /// The distance head's prediction for each node of that window, in order.
    pub window_distances: Vec<f64>,
}

/// A semantic module in the loop.
pub trait CandidateSource {
    /// Name for reports.
    fn name(&self) -> &str;
    /// Whether observations must carry RGB frames and the goal image.
    fn needs_rgb(&self) -> bool;
    /// Starts a new episode (a new goal): forgets the context, reseeds the noise.
    fn reset(&mut self, seed: u64);
    /// Candidates in the robot frame at `obs.pose`.
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError>;
    /// The predicted temporal distance to the goal at the last proposal, if the source
    /// predicts one.
    fn goal_distance(&self) -> Option<f64> {
        None
    }
    /// Whether observations must carry a goal image (a route source carries its goals).
    fn needs_goal_image(&self) -> bool {
        self.needs_rgb()
    }
    /// Whether the source declared its destination reached at the last proposal.
    fn goal_reached(&self) -> bool {
        false
    }
    /// Where a route source stands on its route after the last proposal.
    fn route_step(&self) -> Option<TopoStep> {
        None
    }
    /// The route followed, if any, and the last cycle's window.
    fn route_status(&self) -> Option<RouteStatus> {
        None
    }
    /// Follows `route` from the next proposal on (a new goal), or with `None` heads for goal
    /// images again. A source that cannot follow routes refuses one and keeps its goal.
    fn set_route(&mut self, route: Option<RouteGoal<'_>>) -> Result<(), SourceError> {
        match route {
            None => Ok(()),
            Some(_) => Err(SourceError::NoRoutes {
                source_name: self.name().to_owned(),
            }),
        }
    }
}

/// Preprocesses an RGB image for `model` (crop, resize, normalization).
pub fn model_input(model: &NomadModel, img: &RgbImage) -> Result<Vec<f32>, SemanticError> {
    let cfg = model.config();
    preprocess(
        &img.data,
        img.width as usize,
        img.height as usize,
        cfg.image_size[0],
        cfg.image_size[1],
        &cfg.normalization,
        cfg.resize,
    )
}

/// The learned policy as a candidate source.
pub struct ModelSource {
    model: NomadModel,
    queue: ContextQueue,
    goal: Option<Vec<f32>>,
    noise: SeededNoise,
    distance: Option<f64>,
    arrive: Option<(f64, Arrival)>,
    explore: bool,
}

impl std::fmt::Debug for ModelSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelSource")
            .field("model", &self.model)
            .field("distance", &self.distance)
            .finish_non_exhaustive()
    }
}

impl ModelSource {
    /// Wraps a loaded model.
    pub fn new(model: NomadModel) -> Self {
        let cfg = model.config();
        let queue = ContextQueue::new(cfg.context_size, cfg.context_spacing);
        Self {
            model,
            queue,
            goal: None,
            noise: SeededNoise::new(0),
            distance: None,
            arrive: None,
            explore: false,
        }
    }

    /// The policy without a goal (NoMaD's exploration, goal mask 1): it wanders where the
    /// training drives went, and never declares anything reached.
    pub fn explore(model: NomadModel) -> Self {
        Self {
            explore: true,
            ..Self::new(model)
        }
    }

    /// Declares the goal reached once the distance head predicts less than `threshold` (the
    /// model's distance units, as a route's arrival threshold) and the robot has covered the
    /// predicted distance ([`Arrival`]).
    pub fn with_arrival(mut self, threshold: f64) -> Self {
        let unit = self.model.config().waypoint_spacing_m;
        self.arrive = Some((threshold, Arrival::new(unit)));
        self
    }

    /// The model.
    pub fn model(&self) -> &NomadModel {
        &self.model
    }

    /// The model back, for another source.
    pub fn into_model(self) -> NomadModel {
        self.model
    }
}

impl CandidateSource for ModelSource {
    fn name(&self) -> &str {
        if self.explore { "explore" } else { "model" }
    }

    fn needs_rgb(&self) -> bool {
        true
    }

    fn needs_goal_image(&self) -> bool {
        !self.explore
    }

    fn reset(&mut self, seed: u64) {
        self.queue.clear();
        self.goal = None;
        self.distance = None;
        if let Some((_, a)) = self.arrive.as_mut() {
            a.reset();
        }
        self.noise = SeededNoise::new(seed ^ 0x006d_0de1);
    }

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        let missing = |input| SourceError::MissingInput {
            source_name: "model",
            input,
        };
        let rgb = obs.rgb.ok_or_else(|| missing("RGB frames"))?;
        if self.goal.is_none() && !self.explore {
            let g = obs.goal_image.ok_or_else(|| missing("the goal image"))?;
            self.goal = Some(model_input(&self.model, g)?);
        }
        let stacked = self.queue.push_current(model_input(&self.model, rgb)?);
        let ctx = match self.goal.as_deref() {
            Some(goal) => {
                let ctx = self.model.context(&stacked, goal)?;
                let d = f64::from(self.model.distance(&ctx)?);
                self.distance = Some(d);
                if let Some((threshold, a)) = self.arrive.as_mut() {
                    a.update(obs.time_s, obs.pose, d < *threshold, d);
                }
                ctx
            }
            None => self.model.explore_context(&stacked)?,
        };
        Ok(self.model.candidates(&ctx, &mut self.noise)?)
    }

    fn goal_distance(&self) -> Option<f64> {
        self.distance
    }

    fn goal_reached(&self) -> bool {
        self.arrive.as_ref().is_some_and(|(_, a)| a.arrived())
    }
}

/// The learned policy following a route: NoMaD's topological navigation
/// ([`super::topomap`]) over preprocessed node images.
pub struct RouteSource {
    model: NomadModel,
    queue: ContextQueue,
    nodes: Vec<Vec<f32>>,
    cfg: TopoConfig,
    destination: usize,
    nav: TopoNav,
    noise: SeededNoise,
    last: Option<TopoStep>,
    /// The last cycle's window: first node and predicted distances.
    window: (usize, Vec<f64>),
    arrival: Arrival,
}

impl std::fmt::Debug for RouteSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RouteSource")
            .field("nodes", &self.nodes.len())
            .field("destination", &self.destination)
            .field("last", &self.last)
            .finish_non_exhaustive()
    }
}

impl RouteSource {
    /// `model` following the route `nodes` (node 0 first) to `destination` (`None`: the last
    /// node).
    pub fn new(
        model: NomadModel,
        nodes: &[RgbImage],
        destination: Option<usize>,
        cfg: TopoConfig,
    ) -> Result<Self, SourceError> {
        Self::try_new(model, nodes, destination, cfg).map_err(|refused| refused.error)
    }

    /// As [`Self::new`], but a route that cannot be followed hands the model back with the
    /// reason.
    pub fn try_new(
        mut model: NomadModel,
        nodes: &[RgbImage],
        destination: Option<usize>,
        cfg: TopoConfig,
    ) -> Result<Self, Box<RouteRefused>> {
        let (destination, nav, inputs) = match prepare_route(&mut model, &cfg, nodes, destination) {
            Ok(p) => p,
            Err(error) => return Err(Box::new(RouteRefused { error, model })),
        };
        let mc = model.config();
        let queue = ContextQueue::new(mc.context_size, mc.context_spacing);
        let arrival = Arrival::new(mc.waypoint_spacing_m);
        Ok(Self {
            model,
            queue,
            nodes: inputs,
            cfg,
            destination,
            nav,
            noise: SeededNoise::new(0),
            last: None,
            window: (0, Vec::new()),
            arrival,
        })
    }

    /// What the last cycle decided: closest node, subgoal, distance, destination in reach.
    pub fn step(&self) -> Option<TopoStep> {
        self.last
    }

    /// Follows another route from the next proposal on (a new episode). A route that cannot
    /// be followed changes nothing.
    pub fn retarget(
        &mut self,
        nodes: &[RgbImage],
        destination: Option<usize>,
    ) -> Result<(), SourceError> {
        let (destination, nav, inputs) =
            prepare_route(&mut self.model, &self.cfg, nodes, destination)?;
        self.nodes = inputs;
        self.destination = destination;
        self.nav = nav;
        self.queue.clear();
        self.last = None;
        self.window = (0, Vec::new());
        self.arrival.reset();
        Ok(())
    }

    /// The model back, for another source (without its batched window graphs).
    pub fn into_model(self) -> NomadModel {
        let mut model = self.model;
        // Batch 1 only drops the batched graphs: it cannot fail.
        let _ = model.set_goal_batch(1);
        model
    }
}

/// What following `nodes` to `destination` (`None`: the last node) takes, checked: the
/// destination, the position on the route, the preprocessed nodes; `model` gets its batched
/// window graphs. The window is at most 2 r + 2 nodes (closest - r ..= closest + r + 1),
/// never past the destination: its goal fusions run as one batch. A failure leaves the
/// model's graphs as they were.
fn prepare_route(
    model: &mut NomadModel,
    cfg: &TopoConfig,
    nodes: &[RgbImage],
    destination: Option<usize>,
) -> Result<(usize, TopoNav, Vec<Vec<f32>>), SourceError> {
    let destination = destination.unwrap_or(nodes.len().saturating_sub(1));
    let nav = TopoNav::new(cfg.clone(), nodes.len(), destination)?;
    let inputs = nodes
        .iter()
        .map(|n| model_input(model, n))
        .collect::<Result<Vec<_>, _>>()?;
    model.set_goal_batch((2 * cfg.radius + 2).min(destination + 1))?;
    Ok((destination, nav, inputs))
}

/// A route [`RouteSource::try_new`] cannot follow, and the model it was given.
pub struct RouteRefused {
    /// Why.
    pub error: SourceError,
    /// The model, unchanged but for a batched window that may be loaded.
    pub model: NomadModel,
}

impl std::fmt::Debug for RouteRefused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RouteRefused")
            .field("error", &self.error)
            .finish_non_exhaustive()
    }
}

impl CandidateSource for RouteSource {
    fn name(&self) -> &str {
        "route"
    }

    fn needs_rgb(&self) -> bool {
        true
    }

    fn needs_goal_image(&self) -> bool {
        false
    }

    fn reset(&mut self, seed: u64) {
        self.queue.clear();
        self.last = None;
        self.window = (0, Vec::new());
        self.arrival.reset();
        self.noise = SeededNoise::new(seed ^ 0x0072_0a7e);
        // The destination was checked in `new`.
        if let Ok(nav) = TopoNav::new(self.cfg.clone(), self.nodes.len(), self.destination) {
            self.nav = nav;
        }
    }

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        let rgb = obs.rgb.ok_or(SourceError::MissingInput {
            source_name: "route",
            input: "RGB frames",
        })?;
        let stacked = self.queue.push_current(model_input(&self.model, rgb)?);
        let window = self.nav.window();
        let start = *window.start();
        let goals: Vec<&[f32]> = window.map(|i| self.nodes[i].as_slice()).collect();
        let (contexts, distances) = self.model.window_contexts(&stacked, &goals)?;
        let step = self.nav.update(&distances)?;
        self.window = (start, distances);
        self.arrival
            .update(obs.time_s, obs.pose, step.in_reach, step.distance);
        self.last = Some(step);
        let ctx = &contexts[step.subgoal - start];
        Ok(self.model.candidates(ctx, &mut self.noise)?)
    }

    fn goal_distance(&self) -> Option<f64> {
        self.last.map(|s| s.distance)
    }

    fn goal_reached(&self) -> bool {
        self.arrival.arrived()
    }

    fn route_step(&self) -> Option<TopoStep> {
        self.last
    }

    fn route_status(&self) -> Option<RouteStatus> {
        Some(RouteStatus {
            nodes: self.nodes.len(),
            destination: self.destination,
            step: self.last,
            window_first: self.window.0,
            window_distances: self.window.1.clone(),
        })
    }
}

/// The learned policy with a goal the operator can change at run time: a goal image
/// ([`ModelSource`], declaring it reached by its distance head) or a route
/// ([`RouteSource`], set with [`CandidateSource::set_route`]). One model serves both; a
/// route that cannot be followed is refused and the goal before it stays.
pub struct GoalSource {
    mode: Option<GoalMode>,
    topo: TopoConfig,
}

enum GoalMode {
    Image(Box<ModelSource>),
    Route(Box<RouteSource>),
}

impl std::fmt::Debug for GoalSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mode = match &self.mode {
            Some(GoalMode::Image(s)) => format!("{s:?}"),
            Some(GoalMode::Route(s)) => format!("{s:?}"),
            None => "none".into(),
        };
        f.debug_struct("GoalSource")
            .field("mode", &mode)
            .field("topo", &self.topo)
            .finish()
    }
}

impl GoalSource {
    /// `model` heading for goal images; routes are followed with `topo` (whose
    /// `arrive_threshold` also ends a goal image).
    pub fn new(model: NomadModel, topo: TopoConfig) -> Self {
        let image = ModelSource::new(model).with_arrival(topo.arrive_threshold);
        Self {
            mode: Some(GoalMode::Image(Box::new(image))),
            topo,
        }
    }

    /// Whether a route is being followed.
    pub fn follows_route(&self) -> bool {
        matches!(self.mode, Some(GoalMode::Route(_)))
    }

    fn source(&self) -> Option<&dyn CandidateSource> {
        match &self.mode {
            Some(GoalMode::Image(s)) => Some(s.as_ref()),
            Some(GoalMode::Route(s)) => Some(s.as_ref()),
            None => None,
        }
    }

    fn source_mut(&mut self) -> Option<&mut dyn CandidateSource> {
        match &mut self.mode {
            Some(GoalMode::Image(s)) => Some(s.as_mut()),
            Some(GoalMode::Route(s)) => Some(s.as_mut()),
            None => None,
        }
    }
}

/// What a [`GoalSource`] without its model says: only after a failure to hand the model
/// back, which cannot happen.
fn lost_model() -> SourceError {
    SourceError::MissingInput {
        source_name: "model",
        input: "a model",
    }
}

impl CandidateSource for GoalSource {
    fn name(&self) -> &str {
        if self.follows_route() {
            "route"
        } else {
            "model"
        }
    }

    fn needs_rgb(&self) -> bool {
        true
    }

    fn needs_goal_image(&self) -> bool {
        !self.follows_route()
    }

    fn reset(&mut self, seed: u64) {
        if let Some(s) = self.source_mut() {
            s.reset(seed);
        }
    }

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        match self.source_mut() {
            Some(s) => s.propose(obs),
            None => Err(lost_model()),
        }
    }

    fn goal_distance(&self) -> Option<f64> {
        self.source().and_then(|s| s.goal_distance())
    }

    fn goal_reached(&self) -> bool {
        self.source().is_some_and(|s| s.goal_reached())
    }

    fn route_step(&self) -> Option<TopoStep> {
        self.source().and_then(|s| s.route_step())
    }

    fn route_status(&self) -> Option<RouteStatus> {
        self.source().and_then(|s| s.route_status())
    }

    fn set_route(&mut self, route: Option<RouteGoal<'_>>) -> Result<(), SourceError> {
        let threshold = self.topo.arrive_threshold;
        let image =
            |model| GoalMode::Image(Box::new(ModelSource::new(model).with_arrival(threshold)));
        let (mode, result) = match (self.mode.take(), route) {
            (None, _) => return Err(lost_model()),
            (Some(GoalMode::Image(s)), None) => (GoalMode::Image(s), Ok(())),
            (Some(GoalMode::Route(s)), None) => (image(s.into_model()), Ok(())),
            (Some(GoalMode::Route(mut s)), Some(r)) => {
                let result = s.retarget(r.nodes, r.destination);
                (GoalMode::Route(s), result)
            }
            (Some(GoalMode::Image(s)), Some(r)) => {
                match RouteSource::try_new(
                    s.into_model(),
                    r.nodes,
                    r.destination,
                    self.topo.clone(),
                ) {
                    Ok(route) => (GoalMode::Route(Box::new(route)), Ok(())),
                    // The goal image stays; its encoding and context are rebuilt.
                    Err(refused) => {
                        let RouteRefused { error, model } = *refused;
                        (image(model), Err(error))
                    }
                }
            }
        };
        self.mode = Some(mode);
        result
    }
}
