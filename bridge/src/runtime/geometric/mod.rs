//! The geometric loop: the safety monitor and the planner on every depth frame.
//!
//! On each depth frame the latest candidates are moved by odometry into the current frame,
//! the planner refines and selects, and the command is published at once, then handed to the
//! robot link. A frame's command restarts the re-send period: re-sends go out only where
//! frames are late (a period and a quarter after a frame's command, then every period of
//! `runtime.command_hz`), so depth at the command rate gives the robot one command per frame
//! with no bursts; a stop goes out at once whatever the period. The loop
//! wakes at the safety monitor's next deadline, so a stale stream turns into a stop command
//! right when it expires. Telemetry goes out at `runtime.telemetry_hz` and on every change of
//! the stop reasons.
//!
//! [`Geometric::step`] handles a batch of events and does what is due at the clock's time;
//! [`Geometric::next_wake`] says when the loop must look again. The thread's loop
//! ([`Geometric::run`]) waits on the queue until then; unit tests call the two directly on a
//! manual clock. What the loop sends (each command, telemetry, the run's summary) is
//! [`output`]'s.

mod output;

use output::subsample;
pub(super) use output::{percentile, publish_velocity};

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use semgeonav_core::control::Command;
use semgeonav_core::geometry::{DepthFrame, ObstacleSet, Pose2, RiskEstimate, reframe};
use semgeonav_core::planner::{PlanOutput, Planner, Trajectory};

use super::event::CandidateSet;
use super::event::{Event, Input};
use super::inputs::{Shared, Stream};
use super::journal::{self, FrameOutcome, Journal};
use super::link::{Delivery, LinkState, RobotLink};
use super::{Hooks, RunSummary, RuntimeError, STOPS_KEPT};
use crate::config::BridgeConfig;
use crate::msgs::{LoopEvent, LoopStep};
use crate::process::clock::Clock;
use crate::process::logging::LogLimit;
use crate::safety::monitor::{OperatorInput, SafetyMonitor, reason};
use crate::transport::estop::EstopEvent;
use crate::transport::lcm::Publisher;

/// Latency samples kept for the percentiles.
const LATENCY_WINDOW: usize = 256;
/// Recent events kept for telemetry.
pub(super) const EVENTS_KEPT: usize = 16;
/// Obstacle points sent in telemetry at most.
const TELEMETRY_POINTS: usize = 400;
/// A deadline is looked at this long after it passes, so the check sees it expired.
pub(super) const DEADLINE_MARGIN: Duration = Duration::from_micros(200);
/// The least time between two log lines a sender can trigger per message.
const LOG_PERIOD: Duration = Duration::from_secs(1);
/// Pause between the exit stop commands.
const EXIT_STOP_GAP: Duration = Duration::from_millis(5);

/// The last planning cycle, for telemetry.
pub(super) struct LastPlan {
    pub(super) output: Option<PlanOutput>,
    pub(super) risk: RiskEstimate,
    pub(super) points: Vec<[f64; 2]>,
}

/// The loop's state.
pub(super) struct Geometric {
    pub(super) cfg: BridgeConfig,
    pub(super) planner: Planner,
    pub(super) safety: SafetyMonitor,
    pub(super) publisher: Publisher,
    pub(super) link: Box<dyn RobotLink>,
    pub(super) shared: Arc<Shared>,
    pub(super) clock: Arc<dyn Clock>,
    pub(super) epoch: Instant,
    pub(super) pose: Option<Pose2>,
    pub(super) candidates: Option<CandidateSet>,
    pub(super) command: Command,
    pub(super) reasons: u32,
    pub(super) was_running: bool,
    pub(super) last_command_at: Option<Instant>,
    /// Whether the last command was a frame's (the next re-send waits a little longer).
    last_command_was_frame: bool,
    pub(super) last_telemetry_at: Option<Instant>,
    pub(super) command_seq: i64,
    pub(super) telemetry_seq: i64,
    pub(super) latencies: VecDeque<f64>,
    pub(super) events: VecDeque<String>,
    pub(super) last: LastPlan,
    pub(super) goal: Option<(i64, String)>,
    pub(super) last_semantic_error: Option<Instant>,
    pub(super) estops_seen: u64,
    pub(super) serial_trips_seen: u64,
    pub(super) summary: RunSummary,
    /// Per-message log lines that a sender on the bus can trigger, each at most once a second.
    pub(super) operator_log: LogLimit,
    pub(super) goal_log: LogLimit,
    pub(super) reasons_log: LogLimit,
    /// Depth-check and planner-error lines (a sender alternating bad and good frames must not
    /// flood the log).
    pub(super) health_log: LogLimit,
    /// The kernel's drop count on this process's sockets, and when it was read.
    pub(super) kernel_drops: (u64, Option<Instant>),
    /// `[robot.health]` on the Go2's low-level state.
    pub(super) health_monitor: crate::safety::robot_health::HealthMonitor,
    /// The last robot health, when it came, and its level.
    pub(super) health: Option<(
        crate::safety::robot_health::Health,
        Instant,
        crate::safety::robot_health::Level,
    )>,
    /// What the current step decided on its frame (`None`: it planned on none).
    pub(super) frame: Option<FrameOutcome>,
    /// The candidate selected on the current frame (-1: none).
    frame_selected: i32,
    /// The field log's side of the loop (`[log]`).
    pub(super) journal: Option<Journal>,
    /// What the robot link last said about the robot's side.
    pub(super) delivery: Delivery,
    /// Whether the link ever delivered (or could not know).
    link_delivered: bool,
}

impl Geometric {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        cfg: &BridgeConfig,
        publisher: Publisher,
        link: Box<dyn RobotLink>,
        shared: Arc<Shared>,
        clock: Arc<dyn Clock>,
        epoch: Instant,
        needs_goal: bool,
    ) -> Result<Self, RuntimeError> {
        let planner = Planner::new(cfg.planner.clone())?;
        let mut safety =
            SafetyMonitor::new(cfg.safety.clone(), !cfg.runtime.require_start, needs_goal);
        if cfg.estop.enabled {
            // Unhealthy until the first heartbeat.
            safety.hold(reason::SERIAL_ESTOP, true);
        }
        Ok(Self {
            cfg: cfg.clone(),
            planner,
            safety,
            publisher,
            link,
            shared,
            clock,
            epoch,
            pose: None,
            candidates: None,
            command: Command::STOP,
            reasons: u32::MAX,
            was_running: false,
            last_command_at: None,
            last_command_was_frame: false,
            last_telemetry_at: None,
            command_seq: 0,
            telemetry_seq: 0,
            latencies: VecDeque::with_capacity(LATENCY_WINDOW),
            events: VecDeque::with_capacity(EVENTS_KEPT),
            last: LastPlan {
                output: None,
                risk: RiskEstimate::default(),
                points: Vec::new(),
            },
            goal: None,
            last_semantic_error: None,
            estops_seen: 0,
            serial_trips_seen: 0,
            summary: RunSummary::default(),
            operator_log: LogLimit::new(LOG_PERIOD),
            goal_log: LogLimit::new(LOG_PERIOD),
            reasons_log: LogLimit::new(LOG_PERIOD),
            health_log: LogLimit::new(LOG_PERIOD),
            kernel_drops: (0, None),
            health_monitor: crate::safety::robot_health::HealthMonitor::new(
                cfg.robot.health.clone(),
            ),
            health: None,
            frame: None,
            frame_selected: -1,
            journal: None,
            delivery: Delivery {
                state: LinkState::NotDelivering,
                detail: "not opened yet".into(),
            },
            link_delivered: false,
        })
    }

    /// Seconds since the runtime's start on the monotonic clock (the safety monitor's time).
    pub(super) fn secs(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.epoch).as_secs_f64()
    }

    fn command_period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.cfg.runtime.command_hz)
    }

    /// When the next re-send is due: a period after the last command, and a quarter period
    /// more after a frame's command, so that the next frame, due about a period later, is
    /// not preceded by a re-send a moment before it (with depth at the command rate the
    /// robot then hears the frames' commands alone, at the frame rate, with no bursts).
    fn resend_due(&self) -> Option<Instant> {
        self.last_command_at.map(|t| {
            let p = self.command_period();
            if self.last_command_was_frame {
                t + p + p / 4
            } else {
                t + p
            }
        })
    }

    fn telemetry_period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.cfg.runtime.telemetry_hz)
    }

    pub(super) fn event(&mut self, text: String) {
        let line = format!("{:8.3} s {text}", self.secs(self.clock.now()));
        if self.events.len() == EVENTS_KEPT {
            self.events.pop_front();
        }
        self.events.push_back(line);
    }

    /// When the loop must look again after `now`: the next command re-send, the next
    /// telemetry message, or just past the safety monitor's next deadline, whichever comes
    /// first.
    pub(super) fn next_wake(&self, now: Instant) -> Instant {
        let mut wake = self.resend_due().unwrap_or(now);
        if let Some(t) = self.last_telemetry_at {
            wake = wake.min(t + self.telemetry_period());
        }
        if let Some(d) = self.safety.next_deadline(self.secs(now)) {
            wake = wake.min(self.epoch + Duration::from_secs_f64(d) + DEADLINE_MARGIN);
        }
        wake
    }

    /// The first look at the inputs: the initial stop reasons, command and telemetry.
    pub(super) fn begin(&mut self, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        self.frame = None;
        self.look_at_link();
        let now = self.clock.now();
        self.update_reasons(now, hooks)
    }

    /// Asks the robot link whether the robot hears it: while it does not, `robot link` is
    /// held (every command a stop). A change is logged and shown as an event, naming what
    /// the link sees.
    fn look_at_link(&mut self) {
        let d = self.link.delivery();
        if d != self.delivery {
            let text = format!("robot link {}: {}", d.state.name(), d.detail);
            match d.state {
                LinkState::NotDelivering => tracing::warn!("{text}; commanding stops only"),
                LinkState::Delivering | LinkState::Unconfirmed => tracing::info!("{text}"),
            }
            if d.state != self.delivery.state {
                self.event(text);
            }
            self.delivery = d;
        }
        if self.delivery.state != LinkState::NotDelivering {
            self.link_delivered = true;
        }
        self.safety.hold(
            reason::ROBOT_LINK,
            self.delivery.state == LinkState::NotDelivering,
        );
    }

    /// Handles `events` (in order; only the newest depth frame is planned on), then does what
    /// is due at the clock's time: stop reasons, the command re-send and telemetry.
    pub(super) fn step(
        &mut self,
        events: impl IntoIterator<Item = Event>,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        self.frame = None;
        self.handle_all(events, hooks)?;
        self.look_at_link();
        let now = self.clock.now();
        self.update_reasons(now, hooks)?;
        if self.resend_due().is_none_or(|due| now >= due) {
            self.publish_command(now)?;
        }
        if self
            .last_telemetry_at
            .is_none_or(|t| now.saturating_duration_since(t) >= self.telemetry_period())
        {
            self.publish_telemetry(now, hooks)?;
        }
        Ok(())
    }

    /// The thread's loop until `shutdown`, then the exit stops, which are sent whatever ended
    /// the loop (a shutdown request, a closed queue or an error).
    pub(super) fn run(
        &mut self,
        rx: &Receiver<Event>,
        shutdown: &AtomicBool,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        crate::process::realtime::promote("geometric loop", self.cfg.runtime.realtime_priority);
        let result = self.run_loop(rx, shutdown, hooks);
        if let Err(e) = &result {
            tracing::error!("runtime error: {}", semgeonav_core::error::chain(e));
        }
        self.journal_discard();
        let finished = self.finish(hooks);
        self.journal_record(LoopStep::FINISH, Vec::new());
        result.and(finished)
    }

    /// Forgets the clock readings made outside a step (field log).
    fn journal_discard(&self) {
        if let Some(j) = &self.journal {
            j.discard();
        }
    }

    /// Logs the step just made (field log).
    fn journal_record(&mut self, kind: i8, events: Vec<LoopEvent>) {
        let counters = (
            self.shared.estops.load(Ordering::SeqCst),
            self.shared.serial_trips.load(Ordering::SeqCst),
        );
        let frame = self.frame;
        if let Some(j) = self.journal.as_mut() {
            j.record(kind, events, counters, frame, &self.delivery);
        }
    }

    fn run_loop(
        &mut self,
        rx: &Receiver<Event>,
        shutdown: &AtomicBool,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        self.journal_discard();
        self.begin(hooks)?;
        self.journal_record(LoopStep::BEGIN, Vec::new());
        loop {
            if shutdown.load(Ordering::SeqCst) {
                break;
            }
            let now = self.clock.now();
            let timeout = self.next_wake(now).saturating_duration_since(now);
            let mut batch = Vec::new();
            match rx.recv_timeout(timeout) {
                Ok(event) => {
                    batch.push(event);
                    batch.extend(rx.try_iter());
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            self.journal_discard();
            let logged: Vec<LoopEvent> = if self.journal.is_some() {
                batch
                    .iter()
                    .map(|e| journal::loop_event(e, self.epoch))
                    .collect()
            } else {
                Vec::new()
            };
            self.step(batch, hooks)?;
            self.journal_record(LoopStep::STEP, logged);
            if let Some(f) = hooks.on_tick.as_mut() {
                f();
            }
        }
        Ok(())
    }

    /// The exit: `runtime.exit_stop_repeats` explicit stops and a last telemetry message.
    pub(super) fn finish(&mut self, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        self.frame = None;
        self.safety.shutdown();
        self.event("shutting down: stop sent".into());
        tracing::info!("shutting down: sending stop");
        let now = self.clock.now();
        self.reasons_changed(self.safety.reasons(self.secs(now)));
        let mut sent = Ok(());
        for _ in 0..self.cfg.runtime.exit_stop_repeats.max(1) {
            sent = sent.and(self.publish_command(self.clock.now()));
            self.clock.sleep(EXIT_STOP_GAP);
        }
        let _ = self.publish_telemetry(self.clock.now(), hooks);
        sent
    }

    /// Handles `events` in order, except that only the newest depth frame is planned on:
    /// older ones count as received but are skipped, so a slow cycle never leaves the loop
    /// planning on a backlog of old frames.
    fn handle_all(
        &mut self,
        events: impl IntoIterator<Item = Event>,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let mut depth: Option<(Box<DepthFrame>, i64, Instant)> = None;
        for event in events {
            match event {
                Event::Depth(frame, utime, at) => {
                    self.summary.depth_frames += 1;
                    self.safety.depth(self.secs(at));
                    if depth.replace((frame, utime, at)).is_some() {
                        self.summary.depth_skipped += 1;
                    }
                }
                Event::Input(input) => self.handle(input, hooks)?,
            }
        }
        if let Some((frame, utime, at)) = depth {
            self.on_depth(&frame, utime, at, hooks)?;
        }
        Ok(())
    }

    /// Every input but depth frames (which [`Self::handle_all`] keeps for planning).
    fn handle(&mut self, input: Input, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        match input {
            Input::State(pose, at) => {
                self.safety.state(self.secs(at));
                self.pose = Some(pose);
            }
            Input::Candidates(set, at) => {
                let current_goal = self.goal.as_ref().map_or(-1, |g| g.0);
                if set.goal_id != current_goal {
                    // Made for the previous goal while the goal changed.
                    return Ok(());
                }
                self.shared.streams[Stream::Candidates as usize].good(at);
                self.safety.candidates(self.secs(at));
                if set.reached && self.safety.latched() & reason::GOAL_REACHED == 0 {
                    // The source says the destination is reached: stop, and stay stopped
                    // until the operator's next goal or START.
                    tracing::info!("goal reached");
                    self.event("goal reached".into());
                    self.safety.latch(reason::GOAL_REACHED);
                    let now = self.clock.now();
                    self.update_reasons(now, hooks)?;
                    self.publish_command(now)?;
                }
                self.candidates = Some(*set);
            }
            Input::Note(text) => {
                tracing::info!("{text}");
                self.event(text);
            }
            Input::SemanticError(e, ..) => {
                let now = self.clock.now();
                if self
                    .last_semantic_error
                    .is_none_or(|t| now.saturating_duration_since(t) > Duration::from_secs(1))
                {
                    let e = semgeonav_core::error::chain(&e);
                    tracing::error!("semantic module: {e}");
                    self.event(format!("semantic error: {e}"));
                    self.last_semantic_error = Some(now);
                }
            }
            Input::Operator(input, source, estop) => {
                let what = match input {
                    OperatorInput::Start => "start",
                    OperatorInput::Stop => "stop",
                    OperatorInput::Estop => "E-STOP",
                };
                if let Some(held) = self.operator_log.allow(self.clock.now()) {
                    tracing::warn!(source = %source, held_back = held, "operator {what}");
                }
                self.event(format!("operator {what} ({source})"));
                if input == OperatorInput::Estop {
                    // Already applied when the fast path saw it.
                    self.estops_seen = self.estops_seen.max(estop);
                }
                self.safety.operator(input);
                if input != OperatorInput::Start {
                    // Stop now, not at the next tick.
                    let now = self.clock.now();
                    self.update_reasons(now, hooks)?;
                    self.publish_command(now)?;
                }
            }
            Input::Estop(EstopEvent::Tripped(trip), n) => {
                tracing::error!("serial e-stop: {trip}");
                self.event(format!("SERIAL E-STOP: {trip}"));
                self.serial_trips_seen = self.serial_trips_seen.max(n);
                self.safety.latch(reason::SERIAL_ESTOP);
                let now = self.clock.now();
                self.update_reasons(now, hooks)?;
                self.publish_command(now)?;
            }
            Input::Health(h, at) => {
                let verdict = self.health_monitor.update(&h);
                self.health = Some((h, at, verdict.level));
                for text in &verdict.changes {
                    tracing::warn!("robot health: {text}");
                    self.event(format!("robot health: {text}"));
                }
                let before = self.safety.held();
                self.safety
                    .hold(reason::BATTERY_CRITICAL, verdict.battery_critical);
                self.safety
                    .hold(reason::MOTOR_OVERHEAT, verdict.motor_overheat);
                let new = self.safety.held() & !before;
                if new != 0 {
                    // Latched too: once the reading is back, the robot waits for START (a hot
                    // motor must not cycle between stopping and driving on its own).
                    self.safety.latch(new);
                    // A new critical condition: stop now, not at the next tick.
                    let now = self.clock.now();
                    self.update_reasons(now, hooks)?;
                    self.publish_command(now)?;
                }
            }
            Input::Estop(EstopEvent::Healthy(healthy), _) => {
                let text = if healthy {
                    "serial e-stop healthy (START re-arms)"
                } else {
                    "serial e-stop unhealthy"
                };
                tracing::warn!("{text}");
                self.event(text.into());
                self.safety.hold(reason::SERIAL_ESTOP, !healthy);
            }
            Input::Goal(id, name) => {
                if let Some(held) = self.goal_log.allow(self.clock.now()) {
                    tracing::info!(goal_id = id, name = %name, held_back = held, "new goal");
                }
                self.event(format!("goal {id}: {name}"));
                self.goal = Some((id, name));
                self.candidates = None;
                self.safety.goal(true);
                // The candidates for the new goal decide again whether it is reached.
                self.safety.new_goal();
            }
        }
        Ok(())
    }

    fn on_depth(
        &mut self,
        frame: &DepthFrame,
        utime: i64,
        received: Instant,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        self.frame_selected = -1;
        let health = semgeonav_core::geometry::health::assess(frame, &self.cfg.safety.depth);
        self.depth_health(health);
        let now = self.clock.now();
        self.update_reasons(now, hooks)?;
        let Some(pose) = self.pose.filter(|_| health.is_ok()) else {
            self.command = Command::STOP;
            return self.finish_frame(utime, received, hooks);
        };
        match self.planner.perceive(frame, Some(&pose)) {
            Ok((obstacles, risk)) => {
                self.last.risk = risk;
                self.last.points = subsample(&obstacles);
                self.command = self.plan_on(&obstacles, risk, frame.stamp_s(), &pose);
            }
            Err(e) => self.planner_failed(&e),
        }
        self.finish_frame(utime, received, hooks)
    }

    /// Holds `depth blind` while frames fail the depth check; logs the first of a run.
    fn depth_health(&mut self, health: Result<(), semgeonav_core::geometry::DepthFault>) {
        let was_blind = self.safety.held() & reason::DEPTH_BLIND != 0;
        match health {
            Err(fault) => {
                if !was_blind {
                    if let Some(held) = self.health_log.allow(self.clock.now()) {
                        tracing::error!(held_back = held, "{fault}");
                    }
                    self.event(fault.to_string());
                    // The TTC history and smoothing no longer describe what is ahead.
                    self.planner.reset();
                }
                self.safety.hold(reason::DEPTH_BLIND, true);
            }
            Ok(()) => {
                if was_blind {
                    if let Some(held) = self.health_log.allow(self.clock.now()) {
                        tracing::warn!(held_back = held, "depth camera sees again");
                    }
                    self.event("depth camera sees again".into());
                }
                self.safety.hold(reason::DEPTH_BLIND, false);
            }
        }
    }

    fn plan_on(
        &mut self,
        obstacles: &ObstacleSet,
        risk: RiskEstimate,
        stamp_s: f64,
        pose: &Pose2,
    ) -> Command {
        let Some(set) = self.candidates.as_ref() else {
            self.last.output = None;
            return Command::STOP;
        };
        let current: Vec<Trajectory> = set
            .trajectories
            .iter()
            .map(|c| reframe(c, &set.pose, pose))
            .collect();
        match self
            .planner
            .plan_on(obstacles, risk, stamp_s, &current, None)
        {
            Ok(out) => {
                self.safety.planner_result(true);
                self.summary.frames_planned += 1;
                self.frame_selected = i32::try_from(out.selected).unwrap_or(-1);
                let cmd = out.command;
                self.last.output = Some(out);
                cmd
            }
            Err(e) => {
                self.planner_failed(&e);
                Command::STOP
            }
        }
    }

    fn planner_failed(&mut self, why: &semgeonav_core::Error) {
        self.summary.planner_errors += 1;
        self.safety.planner_result(false);
        self.planner.reset();
        self.last.output = None;
        if self.reasons & reason::PLANNER_ERROR == 0 {
            if let Some(held) = self.health_log.allow(self.clock.now()) {
                tracing::error!(held_back = held, "planner error: {why}");
            }
            self.event(format!("planner error: {why}"));
        }
    }

    fn finish_frame(
        &mut self,
        utime: i64,
        received: Instant,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        // Deadlines are checked again after planning, which took time.
        let now = self.clock.now();
        self.update_reasons(now, hooks)?;
        self.publish(now, utime)?;
        let ms = self
            .clock
            .now()
            .saturating_duration_since(received)
            .as_secs_f64()
            * 1e3;
        if self.latencies.len() == LATENCY_WINDOW {
            self.latencies.pop_front();
        }
        self.latencies.push_back(ms);
        Ok(())
    }

    fn update_reasons(&mut self, now: Instant, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        let r = self.safety.reasons(self.secs(now));
        if r != self.reasons {
            self.reasons_changed(r);
            self.publish_command(now)?;
            self.publish_telemetry(now, hooks)?;
        }
        Ok(())
    }

    fn reasons_changed(&mut self, r: u32) {
        let old = self.reasons;
        self.reasons = r;
        let log = self.reasons_log.allow(self.clock.now());
        if r == 0 {
            if let Some(held) = log {
                tracing::info!(held_back = held, "running");
            }
            self.event("running".into());
            // Smoothing and TTC history from before the stop no longer describe the motion.
            self.planner.reset();
            self.was_running = true;
        } else {
            let text = reason::describe(r);
            match log {
                Some(held) if old == 0 || old == u32::MAX => {
                    tracing::warn!(reasons = %text, held_back = held, "stopped");
                }
                Some(held) => {
                    tracing::info!(reasons = %text, held_back = held, "stop reasons changed");
                }
                None => {}
            }
            self.event(format!("stop: {text}"));
            if old == 0 && self.was_running && r != reason::SHUTDOWN {
                self.summary.stop_count += 1;
                if self.summary.stops.len() < STOPS_KEPT {
                    self.summary.stops.push(text);
                }
            }
        }
    }
}
