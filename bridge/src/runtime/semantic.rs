//! The semantic loop: the candidate source at `semantic.rate_hz` on the latest RGB frame.
//!
//! Each cycle takes the newest RGB frame (no older than [`RGB_MAX_AGE_S`]) with the odometry
//! pose it arrived at, and the goal image; a new goal resets the source. Goal packets are
//! checked here too, off the bus thread, at every wake-up (at most [`NAP`] apart, or after a
//! cycle): decoded, their signature checked ([`crate::safety::auth`]), their image decoded; a good
//! one with a new id becomes the goal and is announced to the geometric loop. The candidates go
//! to the geometric loop with that pose, so they are moved by odometry into whatever frame
//! the robot is in when they are used. A slow model only makes candidates older: it never
//! holds a command. The loop's thread runs at niceness `semantic.nice`.
//!
//! [`SemanticLoop::poll`] is one step on the injected clock (what the unit tests drive);
//! [`SemanticLoop::run`] is the thread's loop around it.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{SyncSender, TrySendError};
use std::time::{Duration, Instant};

use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;
use semgeonav_core::semantic::source::{CandidateSource, Observation, RouteGoal};

use super::event::{CandidateSet, Event, Goal, Input};
use super::inputs::{
    Malformed, Refused, Rejected, RgbSlot, STREAM_NAMES, Shared, Stream, label, verify,
};
use super::journal::SemanticRecord;
use crate::config::BridgeConfig;
use crate::convert;
use crate::msgs::{self, LcmMessage};
use crate::process::clock::Clock;
use crate::process::logging::LogLimit;
use crate::process::sync::lock;
use crate::route::Route;
use crate::route::record::{RouteRecording, Spacing};

/// RGB frames older than this are not used, seconds.
pub const RGB_MAX_AGE_S: f64 = 1.0;
/// The longest the thread sleeps at once, so it sees the end of the run soon.
const NAP: Duration = Duration::from_millis(20);

/// The loop's state.
pub(super) struct SemanticLoop {
    source: Box<dyn CandidateSource + Send>,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
    clock: Arc<dyn Clock>,
    period: Duration,
    seed: u64,
    nice: i32,
    start: Instant,
    next: Instant,
    goal_id: Option<i64>,
    goal_image: Option<RgbImage>,
    cycles: u64,
    total_ms: f64,
    rgb_log: LogLimit,
    goal_channel: String,
    rgb_channel: String,
    goal_logs: (LogLimit, LogLimit),
    /// `lcm.limits.image_side`.
    image_side: usize,
    /// `semantic.route_root`: where the routes a goal can name are.
    route_root: std::path::PathBuf,
    /// The route being followed (empty: none).
    route_name: String,
    /// The route being recorded, if any.
    recording: Option<Recording>,
    /// When the next frame is offered to the recording.
    next_record: Instant,
}

/// A route recording started by the operator (`RECORD_START`).
struct Recording {
    name: String,
    dir: std::path::PathBuf,
    nodes: RouteRecording,
    started: Instant,
}

impl SemanticLoop {
    pub(super) fn new(
        mut source: Box<dyn CandidateSource + Send>,
        bridge: &BridgeConfig,
        shared: Arc<Shared>,
        tx: SyncSender<Event>,
        clock: Arc<dyn Clock>,
    ) -> Self {
        let now = clock.now();
        let cfg = &bridge.semantic;
        source.reset(cfg.seed);
        if let Some(log) = &shared.log {
            log.semantic(clock.utime(), SemanticRecord::Reset(cfg.seed));
        }
        // A route from the configuration is followed from the start.
        let route_name = if source.route_status().is_some() {
            cfg.route_name()
        } else {
            String::new()
        };
        Self {
            source,
            shared,
            tx,
            clock,
            period: Duration::from_secs_f64(1.0 / cfg.rate_hz),
            seed: cfg.seed,
            nice: cfg.nice,
            start: now,
            next: now,
            goal_id: None,
            goal_image: None,
            cycles: 0,
            total_ms: 0.0,
            rgb_log: LogLimit::new(Duration::from_secs(1)),
            goal_channel: bridge.lcm.channels.goal.clone(),
            rgb_channel: bridge.lcm.channels.rgb.clone(),
            image_side: bridge.lcm.limits.image_side,
            route_root: cfg.route_root.clone(),
            route_name,
            recording: None,
            next_record: now,
            goal_logs: (
                LogLimit::new(Duration::from_secs(1)),
                LogLimit::new(Duration::from_secs(1)),
            ),
        }
    }

    /// Looks at a new goal packet, and runs a cycle if one is due now; returns when to be
    /// woken next: the next cycle, or [`NAP`] from now for the next goal packet, if sooner.
    pub(super) fn poll(&mut self) -> Instant {
        let now = self.clock.now();
        self.take_goal(now);
        self.record(now);
        if now < self.next {
            return self.next.min(now + NAP);
        }
        self.next = (self.next + self.period).max(now);
        if let Some(event) = self.cycle(now)
            && let Err(TrySendError::Full(_)) = self.tx.try_send(event)
        {
            self.shared.streams[Stream::Candidates as usize]
                .dropped
                .fetch_add(1, Ordering::Relaxed);
        }
        self.next.min(self.clock.now() + NAP)
    }

    /// One cycle at `now`: the candidates (or the error) to post, none without inputs.
    fn cycle(&mut self, now: Instant) -> Option<Event> {
        let needs_rgb = self.source.needs_rgb();
        // The candidates' frame is the robot's pose when their input was taken, and their
        // age counts from then.
        let (rgb, pose, taken, rgb_ref) = if needs_rgb {
            let (image, pose, at, r) = self.take_rgb(now)?;
            (Some(image), pose, at, Some(r))
        } else {
            let pose = (*lock(&self.shared.pose))?;
            // For the field log: the frame a source that looks at RGB would have seen.
            let r = self.shared.log.as_ref().and_then(|_| self.fresh_rgb(now));
            (None, pose, now, r)
        };
        let current = lock(&self.shared.goal).as_ref().map(|g| g.id);
        if let Some(id) = current
            && self.goal_id != Some(id)
        {
            let seed = self.seed ^ id as u64;
            self.source.reset(seed);
            self.goal_id = Some(id);
            self.goal_image = lock(&self.shared.goal)
                .as_ref()
                .and_then(|g| g.image.clone());
            if let Some(log) = &self.shared.log {
                let utime = self.clock.utime();
                log.semantic(utime, SemanticRecord::Reset(seed));
                log.semantic(utime, SemanticRecord::Goal(id, self.goal_image.clone()));
            }
        }
        if self.source.needs_goal_image() && self.goal_image.is_none() {
            return None;
        }
        let obs = Observation {
            time_s: now.saturating_duration_since(self.start).as_secs_f64(),
            pose,
            rgb: rgb.as_ref(),
            goal_image: self.goal_image.as_ref(),
        };
        let number = self.cycles as i64;
        if let Some(log) = &self.shared.log {
            // Before the source answers: its RGB frame is then the newest in the log, or close.
            let record = SemanticRecord::Cycle {
                number,
                time_s: obs.time_s,
                pose,
                rgb: rgb_ref,
            };
            log.semantic(self.clock.utime(), record);
        }
        let t0 = self.clock.now();
        let result = self.source.propose(&obs);
        let cycle_ms = self.clock.now().saturating_duration_since(t0).as_secs_f64() * 1e3;
        self.cycles += 1;
        self.total_ms += cycle_ms;
        Some(match result {
            Ok(trajectories) => Event::Input(Input::Candidates(
                Box::new(CandidateSet::proposed(
                    self.source.as_ref(),
                    trajectories,
                    &self.route_name,
                    pose,
                    self.goal_id.unwrap_or(-1),
                    cycle_ms,
                    number,
                )),
                taken,
            )),
            Err(e) => Input::SemanticError(e, number, taken).into(),
        })
    }

    /// The newest RGB frame's message (utime, seq), if it is fresh, without decoding it.
    fn fresh_rgb(&self, now: Instant) -> Option<(i64, i64)> {
        let slot = lock(&self.shared.rgb);
        let s = slot.as_ref()?;
        (now.saturating_duration_since(s.at).as_secs_f64() <= RGB_MAX_AGE_S)
            .then(|| (s.msg.utime, s.msg.seq))
    }

    /// The latest RGB frame, decoded, with its pose, arrival and its message's (utime, seq),
    /// if it is fresh. A frame that does not decode was counted on arrival as received; it
    /// is now counted once as malformed and leaves the slot, unless a newer one took its
    /// place.
    fn take_rgb(&mut self, now: Instant) -> Option<(RgbImage, Pose2, Instant, (i64, i64))> {
        let RgbSlot { msg, pose, at, .. } = {
            let mut slot = lock(&self.shared.rgb);
            let s = slot.as_mut()?;
            s.used = true;
            s.clone()
        };
        let pose = pose?;
        if now.saturating_duration_since(at).as_secs_f64() > RGB_MAX_AGE_S {
            return None;
        }
        match convert::rgb_image(&msg, self.image_side) {
            Ok(image) => Some((image, pose, at, (msg.utime, msg.seq))),
            Err(e) => {
                {
                    let mut slot = lock(&self.shared.rgb);
                    if slot.as_ref().is_some_and(|s| Arc::ptr_eq(&s.msg, &msg)) {
                        *slot = None;
                    }
                }
                self.shared.streams[Stream::Rgb as usize].malformed(
                    STREAM_NAMES[Stream::Rgb as usize],
                    &e,
                    &mut self.rgb_log,
                    now,
                );
                None
            }
        }
    }

    /// Looks at the newest goal packet, if one came: a good, signed goal with a new id becomes
    /// the goal (a route goal once the source follows it); anything else is counted (malformed
    /// or refused) and changes nothing.
    fn take_goal(&mut self, now: Instant) {
        let Some(bytes) = lock(&self.shared.goal_packet).take() else {
            return;
        };
        let name = STREAM_NAMES[Stream::Goal as usize];
        match self.check_goal(&bytes) {
            Ok(None) => {}
            Ok(Some((goal, label))) => {
                let id = goal.id;
                *lock(&self.shared.goal) = Some(goal);
                // Rare and never to be lost: wait for room in the queue.
                let _ = self.tx.send(Input::Goal(id, label).into());
            }
            Err(why) => self.shared.streams[Stream::Goal as usize].rejected(
                name,
                &why,
                &mut self.goal_logs,
                now,
            ),
        }
    }

    /// The goal in `bytes` and its name, or `None` for a repeat of the current goal. A route
    /// goal is loaded from `route_root` and handed to the source here; an image goal takes
    /// the source back to goal images.
    fn check_goal(&mut self, bytes: &[u8]) -> Result<Option<(Goal, String)>, Rejected> {
        let msg = msgs::GoalSelection::decode(bytes)?;
        // Senders repeat the current goal: a repeat changes nothing, whoever sent it.
        if lock(&self.shared.goal)
            .as_ref()
            .is_some_and(|g| g.id == msg.goal_id)
        {
            return Ok(None);
        }
        verify(
            &self.shared,
            &self.goal_channel,
            bytes,
            &msg,
            self.clock.utime(),
        )?;
        if msg.route.is_empty() {
            let image = convert::rgb_image(&msg.image, self.image_side).map_err(Malformed::from)?;
            if let Some(log) = &self.shared.log {
                let record = SemanticRecord::Route(String::new(), Vec::new(), None);
                log.semantic(self.clock.utime(), record);
            }
            self.source
                .set_route(None)
                .map_err(|e| route_refused(&msg.route, &e))?;
            self.route_name.clear();
            return Ok(Some((
                Goal {
                    id: msg.goal_id,
                    image: Some(image),
                },
                label(msg.name),
            )));
        }
        let route = Route::load_named(&self.route_root, &msg.route, convert::SIZE_LIMIT)
            .map_err(|e| route_refused(&msg.route, &e))?;
        let destination = usize::try_from(msg.destination).ok();
        if let Some(log) = &self.shared.log {
            let record =
                SemanticRecord::Route(label(msg.route.clone()), route.nodes.clone(), destination);
            log.semantic(self.clock.utime(), record);
        }
        self.source
            .set_route(Some(RouteGoal {
                nodes: &route.nodes,
                destination,
            }))
            .map_err(|e| route_refused(&msg.route, &e))?;
        self.route_name = label(msg.route.clone());
        let text = match destination {
            Some(d) => format!("route {} to node {d}", msg.route),
            None => format!("route {} to its end", msg.route),
        };
        Ok(Some((
            Goal {
                id: msg.goal_id,
                image: None,
            },
            label(if msg.name.is_empty() { text } else { msg.name }),
        )))
    }

    /// Route recording: obeys a RECORD_START or RECORD_STOP that came, and offers the newest
    /// frame with its pose to a recording in progress once per semantic period.
    fn record(&mut self, now: Instant) {
        let request = lock(&self.shared.record_request).take();
        if let Some(request) = request {
            match request {
                Some((name, spacing_m)) => self.start_recording(now, name, spacing_m),
                None => self.finish_recording(),
            }
        }
        if self.recording.is_none() || now < self.next_record {
            return;
        }
        self.next_record = now + self.period;
        let frame = self.take_rgb(now);
        let Some(rec) = self.recording.as_mut() else {
            return;
        };
        let (rgb, pose) = match frame {
            Some((image, pose, ..)) => (Some(image), Some(pose)),
            None => (None, *lock(&self.shared.pose)),
        };
        let t = now.saturating_duration_since(rec.started).as_secs_f64();
        match rec.nodes.offer(t, rgb, pose) {
            Ok(_) => {
                *lock(&self.shared.recording) = Some((rec.name.clone(), rec.nodes.len()));
            }
            Err(e) => {
                let text = format!("route recording {} stopped: {e}", rec.name);
                self.recording = None;
                *lock(&self.shared.recording) = None;
                let _ = self.tx.send(Input::Note(text).into());
            }
        }
    }

    fn start_recording(&mut self, now: Instant, name: String, spacing_m: f64) {
        let spacing = if spacing_m > 0.0 {
            spacing_m
        } else {
            crate::route::record::DEFAULT_SPACING_M
        };
        let started = (|| {
            if let Some(r) = &self.recording {
                return Err(format!("{} is being recorded", r.name));
            }
            let dir = crate::route::named_dir(&self.route_root, &name)
                .map_err(|e| semgeonav_core::error::chain(&e))?;
            if dir.exists() {
                return Err(format!("{} exists; choose a new name", dir.display()));
            }
            let nodes = RouteRecording::new(Spacing::Metres(spacing)).map_err(|e| e.to_string())?;
            Ok(Recording {
                name: label(name.clone()),
                dir,
                nodes,
                started: now,
            })
        })();
        let text = match started {
            Ok(rec) => {
                let text = format!(
                    "recording route {} (a node every {spacing} m) into {}",
                    rec.name,
                    rec.dir.display()
                );
                *lock(&self.shared.recording) = Some((rec.name.clone(), 0));
                self.recording = Some(rec);
                self.next_record = now;
                text
            }
            Err(why) => {
                self.shared.streams[Stream::Operator as usize]
                    .refused
                    .fetch_add(1, Ordering::Relaxed);
                format!("route recording {} refused: {why}", label(name))
            }
        };
        let _ = self.tx.send(Input::Note(text).into());
    }

    /// Ends the recording in progress, if any, and writes its route.
    fn finish_recording(&mut self) {
        let Some(rec) = self.recording.take() else {
            return;
        };
        *lock(&self.shared.recording) = None;
        let camera = Some(format!("LCM channel {}", self.rgb_channel));
        let text = match rec.nodes.finish(camera) {
            Ok((nodes, meta)) => match Route::write(&rec.dir, &nodes, &meta) {
                Ok(()) => format!(
                    "route {} recorded: {} nodes in {}",
                    rec.name,
                    nodes.len(),
                    rec.dir.display()
                ),
                Err(e) => format!(
                    "route {} not written: {}",
                    rec.name,
                    semgeonav_core::error::chain(&e)
                ),
            },
            Err(e) => format!("route {} not written: {e}", rec.name),
        };
        let _ = self.tx.send(Input::Note(text).into());
    }

    /// The thread's loop, until the runtime ends: (cycles, mean cycle in ms).
    pub(super) fn run(mut self) -> (u64, f64) {
        // Linux niceness is per thread: this one yields to the geometric loop.
        if self.nice != 0 {
            let tid = rustix::thread::gettid();
            if let Err(e) = rustix::process::setpriority_process(Some(tid), self.nice) {
                tracing::warn!("cannot lower the semantic thread's priority: {e}");
            }
        }
        while !self.shared.stop.load(Ordering::SeqCst) {
            let next = self.poll();
            let now = self.clock.now();
            if next > now {
                self.clock.sleep(next - now);
            }
        }
        // A recording in progress is written when the bridge stops.
        self.finish_recording();
        self.stats()
    }

    /// (cycles, mean cycle in ms).
    pub(super) fn stats(&self) -> (u64, f64) {
        let mean = if self.cycles > 0 {
            self.total_ms / self.cycles as f64
        } else {
            0.0
        };
        (self.cycles, mean)
    }
}

/// A route goal refused, with the cause chain.
fn route_refused(name: &str, e: &dyn std::error::Error) -> Rejected {
    Rejected::Refused(Refused::Route {
        name: label(name.to_owned()),
        why: semgeonav_core::error::chain(e),
    })
}
