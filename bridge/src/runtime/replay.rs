//! Replay of a field log ([`super::journal`]): the recorded inputs fed through the same
//! geometric loop, step by step, on a clock that gives back the recorded readings, as fast
//! as the CPU allows; the commands it sends are compared with those the log recorded.
//!
//! With the recorded configuration (the log's `log_info_t`) and model the replay sends the
//! same commands (same inputs, same times, same code); with another configuration or mode
//! it answers "what would this have done on the same inputs" (open loop: the robot's motion
//! in the log stays what it was). Semantic candidates come from the log, as the loop
//! received them, or are recomputed by a model on the logged observations
//! ([`super::recompute`]).

use std::collections::VecDeque;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use semgeonav_core::config::Mode;
use semgeonav_core::geometry::DepthFrame;
use serde::Serialize;
use thiserror::Error;

use super::geometric::Geometric;
use super::inputs::Shared;
use super::journal::{self, EventError};
use super::link::{Commanded, Delivery, LinkState, RobotLink};
use super::{Hooks, RuntimeError};
use crate::config::{BridgeConfig, ConfigError};
use crate::fieldlog::file::{self, EventLogError, LogFiles};
use crate::fieldlog::{INFO_CHANNEL, LOOP_CHANNEL};
use crate::msgs::{self, CodecError, LcmMessage, LogInfo, LoopStep, VelocityCommand};
use crate::process::clock::{Clock, TapeClock};
use crate::process::sync::lock;
use crate::safety::auth::{KeyError, OperatorKey, Verifier};
use crate::transport::lcm::Publisher;

/// Depth frames kept for the steps that refer to them.
const DEPTH_KEPT: usize = 32;

/// What to replay, and how.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// The configuration to replay with (`None`: the one the log recorded).
    pub config: Option<BridgeConfig>,
    /// The planner mode instead of the configuration's.
    pub mode: Option<Mode>,
    /// Compare from this many seconds after the log's start (the loop still runs from the
    /// start, so its state is the run's).
    pub from_s: Option<f64>,
    /// End this many seconds after the log's start.
    pub to_s: Option<f64>,
    /// Write the replayed run here: a field log of the same layout (the recorded inputs,
    /// the replayed steps and outputs).
    pub out: Option<PathBuf>,
    /// Draw the run into this folder ([`crate::fieldlog::plot`]).
    pub plot: Option<PathBuf>,
    /// Recompute the semantic candidates with the model in this folder instead of taking
    /// them from the log ([`super::recompute`]).
    pub recompute: Option<PathBuf>,
}

/// Failures of a replay.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The log files.
    #[error(transparent)]
    Log(#[from] EventLogError),
    /// Not a bridge's field log.
    #[error("{0} is not a bridge field log: it has no {INFO_CHANNEL} message")]
    NotABridgeLog(PathBuf),
    /// The configuration the log recorded does not load.
    #[error("the configuration recorded in the log")]
    Config(#[source] ConfigError),
    /// A record of ours that does not decode.
    #[error("a {what} record of the log")]
    Codec {
        /// Which record.
        what: &'static str,
        /// Why.
        #[source]
        source: CodecError,
    },
    /// Records of ours in another layout: a log written by a bridge whose message types
    /// differ from this one's.
    #[error(
        "its {what} records are in another layout: the log was written by another bridge \
         (its version: {version}); replay it with that bridge"
    )]
    Layout {
        /// Which record.
        what: &'static str,
        /// The version the log recorded.
        version: String,
    },
    /// A logged input that cannot be handed to the loop.
    #[error("step {step}")]
    Event {
        /// The step's number.
        step: i64,
        /// Why.
        #[source]
        source: EventError,
    },
    /// The loop failed.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    /// The throwaway key of the replay's verifier.
    #[error("cannot make the replay's key")]
    Key(#[source] KeyError),
    /// A plot.
    #[error(transparent)]
    Plot(#[from] crate::fieldlog::plot::PlotError),
    /// Recomputing the candidates.
    #[error(transparent)]
    Recompute(#[from] super::recompute::RecomputeError),
    /// The output log.
    #[error("cannot write {path}")]
    Out {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// One planned frame, recorded and replayed.
#[derive(Debug, Clone, Serialize)]
pub struct FrameDiff {
    /// Seconds since the log's start.
    pub t_s: f64,
    /// The frame's capture time, µs.
    pub depth_utime: i64,
    /// The command the run sent for it.
    pub recorded_v: f64,
    /// (rad/s)
    pub recorded_w: f64,
    /// The candidate the run selected (-1: none).
    pub recorded_selected: i32,
    /// The run's stop reasons.
    pub recorded_reasons: u32,
    /// The command the replay sent for it.
    pub replayed_v: f64,
    /// (rad/s)
    pub replayed_w: f64,
    /// The candidate the replay selected (-1: none, or the replay did not plan on the
    /// frame).
    pub replayed_selected: i32,
    /// The replay's stop reasons.
    pub replayed_reasons: u32,
    /// The replay's time to collision (-1: none).
    pub ttc_s: f64,
    /// The odometry pose at the frame: x, y (m), yaw (rad).
    pub pose: [f64; 3],
}

impl FrameDiff {
    /// |dv|, m/s.
    pub fn dv(&self) -> f64 {
        (self.replayed_v - self.recorded_v).abs()
    }

    /// |dw|, rad/s.
    pub fn dw(&self) -> f64 {
        (self.replayed_w - self.recorded_w).abs()
    }

    /// Anything differs: the command, the selection or the stop reasons.
    pub fn differs(&self) -> bool {
        self.dv() != 0.0
            || self.dw() != 0.0
            || self.recorded_selected != self.replayed_selected
            || self.recorded_reasons != self.replayed_reasons
    }
}

/// What a replay found.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ReplayReport {
    /// The log's first file.
    pub log: PathBuf,
    /// Its files read (rotated ones included).
    pub files: usize,
    /// Bytes of a last event cut off (a crash before the last flush), in the last file.
    pub truncated_bytes: usize,
    /// `recorded` or `given`.
    pub config: String,
    /// The planner mode the run had.
    pub recorded_mode: String,
    /// The planner mode replayed.
    pub mode: String,
    /// Seconds of the log replayed.
    pub duration_s: f64,
    /// Steps replayed.
    pub steps: u64,
    /// Steps whose depth frame is not in the log (dropped by a full disk): replayed without
    /// it, so the comparison after them may differ.
    pub missing_depth: u64,
    /// Frames compared (planned on by the run within `--from` .. `--to`).
    pub frames: u64,
    /// Frames whose command, selection or stop reasons differ.
    pub frames_differing: u64,
    /// Frames whose selected candidate changed.
    pub selection_changed: u64,
    /// Frames whose stop reasons changed.
    pub reasons_changed: u64,
    /// Largest |dv| over the frames, m/s.
    pub max_dv: f64,
    /// 99th percentile of |dv|.
    pub p99_dv: f64,
    /// Largest |dw|, rad/s.
    pub max_dw: f64,
    /// 99th percentile of |dw|.
    pub p99_dw: f64,
    /// Velocity commands the run sent (within the replayed time).
    pub commands_recorded: u64,
    /// Velocity commands the replay sent.
    pub commands_replayed: u64,
    /// Commands that differ, compared in order (v, w, stop reasons).
    pub commands_differing: u64,
    /// `log`, or `recomputed` (`--recompute-candidates`).
    pub candidates: String,
    /// What recomputing the candidates did.
    pub recompute: Option<super::recompute::RecomputeReport>,
    /// Seconds the replay took.
    pub wall_s: f64,
    /// Every compared frame.
    pub frame_list: Vec<FrameDiff>,
    /// The plots written (`--plot`).
    pub plots: Vec<PathBuf>,
}

impl ReplayReport {
    /// Nothing differs (the check of a replay with the recorded configuration).
    pub fn identical(&self) -> bool {
        self.frames_differing == 0
            && self.commands_differing == 0
            && self.commands_recorded == self.commands_replayed
            && self
                .recompute
                .as_ref()
                .is_none_or(|r| r.differing == 0 && r.ops_missing == 0)
    }
}

/// The replay's robot link: the commands go nowhere (the publisher keeps them), and the
/// link says what the recorded step's link said.
struct TapeLink(Arc<Mutex<Delivery>>);

impl RobotLink for TapeLink {
    fn send(&mut self, _cmd: Commanded) -> Result<(), RuntimeError> {
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        lock(&self.0).clone()
    }
}

/// The link state a step recorded.
fn recorded_delivery(step: &LoopStep) -> Delivery {
    let state = match step.link_state {
        msgs::Telemetry::LINK_DELIVERING => LinkState::Delivering,
        msgs::Telemetry::LINK_NOT_DELIVERING => LinkState::NotDelivering,
        _ => LinkState::Unconfirmed,
    };
    Delivery {
        state,
        detail: step.link_detail.clone(),
    }
}

/// A log being written by the replay (`--out`), synchronously: nothing is dropped.
struct OutLog {
    path: PathBuf,
    file: BufWriter<std::fs::File>,
    number: i64,
    buf: Vec<u8>,
}

impl OutLog {
    fn create(path: &Path) -> Result<Self, ReplayError> {
        let file = std::fs::File::create(path).map_err(|source| ReplayError::Out {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self {
            path: path.to_owned(),
            file: BufWriter::new(file),
            number: 0,
            buf: Vec::new(),
        })
    }

    fn write(&mut self, utime: i64, channel: &str, data: &[u8]) -> Result<(), ReplayError> {
        self.buf.clear();
        let event = file::Event {
            number: self.number,
            utime,
            channel: channel.to_owned(),
            data: data.to_vec(),
        };
        file::encode(&event, &mut self.buf)?;
        self.number += 1;
        self.file
            .write_all(&self.buf)
            .map_err(|source| ReplayError::Out {
                path: self.path.clone(),
                source,
            })
    }

    fn finish(mut self) -> Result<(), ReplayError> {
        self.file.flush().map_err(|source| ReplayError::Out {
            path: self.path.clone(),
            source,
        })
    }
}

fn codec(what: &'static str) -> impl FnOnce(CodecError) -> ReplayError {
    move |source| ReplayError::Codec { what, source }
}

/// The log's `log_info_t` (written before anything else), read from `files`, which go on
/// after it.
fn read_info(path: &Path, files: &mut LogFiles) -> Result<LogInfo, ReplayError> {
    while let Some(e) = files.next_event()? {
        if e.channel == INFO_CHANNEL {
            return LogInfo::decode(&e.data).map_err(codec("log_info_t"));
        }
    }
    Err(ReplayError::NotABridgeLog(path.to_owned()))
}

/// The nearest-rank `q` quantile of `v` (0 for none).
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    super::geometric::percentile(&v, q)
}

/// Replays the field log `path` (its first file; rotated files follow on their own).
pub fn replay(path: &Path, options: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let wall = Instant::now();
    // One pass over the log: the header first, then everything after it.
    let mut files = LogFiles::open(path)?;
    let info = read_info(path, &mut files)?;
    let recorded = BridgeConfig::from_toml_str(&info.config).map_err(ReplayError::Config)?;
    let mut cfg = options.config.clone().unwrap_or_else(|| recorded.clone());
    if let Some(mode) = options.mode {
        cfg.planner.mode = mode;
    }
    let mut report = ReplayReport {
        log: path.to_owned(),
        config: if options.config.is_some() {
            "given"
        } else {
            "recorded"
        }
        .into(),
        recorded_mode: recorded.planner.mode.name().into(),
        mode: cfg.planner.mode.name().into(),
        candidates: if options.recompute.is_some() {
            "recomputed"
        } else {
            "log"
        }
        .into(),
        ..ReplayReport::default()
    };
    let mut recompute = match &options.recompute {
        Some(dir) => Some(super::recompute::Recompute::new(&cfg, &recorded, dir)?),
        None => None,
    };
    // What the run's channels were called.
    let ch = &recorded.lcm.channels;
    // The run's outputs, which `--out` replaces with the replay's (its steps are written
    // where the loop runs them, its header first).
    let outputs = [
        ch.command.as_str(),
        ch.telemetry.as_str(),
        recorded.robot.rc_command.channel.as_str(),
        INFO_CHANNEL,
        crate::fieldlog::LINK_CHANNEL,
    ];

    let key = OperatorKey::generate().map_err(ReplayError::Key)?;
    let shared = Arc::new(Shared::new(Verifier::new(key, cfg.operator.max_skew_s)));
    let tape = Arc::new(TapeClock::playing(Instant::now()));
    let clock: Arc<dyn Clock> = Arc::clone(&tape) as Arc<dyn Clock>;
    let (publisher, published) = Publisher::in_memory();
    let link = Arc::new(Mutex::new(Delivery {
        state: LinkState::Unconfirmed,
        detail: String::new(),
    }));
    let mut g = Geometric::new(
        &cfg,
        publisher,
        Box::new(TapeLink(Arc::clone(&link))),
        Arc::clone(&shared),
        clock,
        tape.epoch(),
        info.needs_goal,
    )?;
    let mut hooks = Hooks::default();
    let mut out = match &options.out {
        Some(p) => Some(OutLog::create(p)?),
        None => None,
    };
    if let Some(o) = out.as_mut() {
        let mine = journal::info(info.utime, &cfg, &info.source, info.needs_goal);
        let bytes = mine.encode().map_err(codec("log_info_t"))?;
        o.write(info.utime, INFO_CHANNEL, &bytes)?;
    }

    let mut depth: VecDeque<(i64, Box<DepthFrame>)> = VecDeque::with_capacity(DEPTH_KEPT);
    let mut recorded_cmds: Vec<VelocityCommand> = Vec::new();
    let mut replayed_cmds: Vec<VelocityCommand> = Vec::new();
    let (mut dvs, mut dws) = (Vec::new(), Vec::new());
    let since = |utime: i64| (utime - info.utime) as f64 * 1e-6;
    let mut last_s = 0.0f64;
    let mut plot = options.plot.as_ref().map(|_| Plotter::default());
    while let Some(e) = files.next_event()? {
        let t_s = since(e.utime);
        if options.to_s.is_some_and(|to| t_s > to) {
            break;
        }
        if e.channel == ch.depth {
            // As the handler decoded it; a packet it could not decode never became an event.
            let decoded = msgs::DepthImage::decode(&e.data).ok().and_then(|m| {
                let frame = crate::convert::depth_frame(&m).ok()?;
                Some((m.utime, Box::new(frame)))
            });
            if let Some(frame) = decoded {
                if depth.len() == DEPTH_KEPT {
                    depth.pop_front();
                }
                depth.push_back(frame);
            }
        } else if e.channel == ch.command {
            recorded_cmds.push(VelocityCommand::decode(&e.data).map_err(codec("command"))?);
        }
        if let Some(r) = recompute.as_mut() {
            r.observe(&e.channel, e.utime, &e.data)?;
        }
        if e.channel != LOOP_CHANNEL {
            if let Some(o) = out.as_mut()
                && !outputs.contains(&e.channel.as_str())
            {
                o.write(e.utime, &e.channel, &e.data)?;
            }
            continue;
        }
        let step = LoopStep::decode(&e.data).map_err(|source| match source {
            CodecError::Fingerprint { .. } => ReplayError::Layout {
                what: "loop_step_t",
                version: info.version.clone(),
            },
            source => ReplayError::Codec {
                what: "loop_step_t",
                source,
            },
        })?;
        last_s = t_s;
        let mut events = Vec::with_capacity(step.events.len());
        let mut lookup = |utime: i64| {
            let i = depth.iter().rposition(|(u, _)| *u == utime)?;
            depth.remove(i).map(|(_, f)| f)
        };
        let mut missing = false;
        // The events as handed to the loop, for `--out`.
        let mut handed: Vec<msgs::LoopEvent> = Vec::new();
        for le in &step.events {
            if let Some(ev) = recompute
                .as_mut()
                .and_then(|r| r.substitute(le, tape.epoch()))
            {
                if out.is_some() {
                    handed.push(journal::loop_event(&ev, tape.epoch()));
                }
                events.push(ev);
                continue;
            }
            if out.is_some() {
                handed.push(le.clone());
            }
            match journal::event_of(le, tape.epoch(), &mut lookup) {
                Ok(ev) => events.push(ev),
                Err(EventError::MissingDepth(_)) => missing = true,
                Err(source) => {
                    return Err(ReplayError::Event {
                        step: step.number,
                        source,
                    });
                }
            }
        }
        report.missing_depth += u64::from(missing);
        let _ = tape.take();
        tape.load(&step.readings_ns, &step.utimes);
        shared
            .estops
            .store(step.estops.max(0) as u64, Ordering::SeqCst);
        shared
            .serial_trips
            .store(step.serial_trips.max(0) as u64, Ordering::SeqCst);
        *lock(&link) = recorded_delivery(&step);
        match step.kind {
            LoopStep::BEGIN => g.begin(&mut hooks)?,
            LoopStep::FINISH => g.finish(&mut hooks)?,
            _ => g.step(events, &mut hooks)?,
        }
        report.steps += 1;
        for o in published.try_iter() {
            if o.channel == cfg.lcm.channels.command
                && let Ok(c) = VelocityCommand::decode(&o.bytes)
            {
                replayed_cmds.push(c);
            }
            if let Some(w) = out.as_mut() {
                w.write(e.utime, &o.channel, &o.bytes)?;
            }
        }
        if let Some(w) = out.as_mut() {
            let mut mine = journal::step_record(
                step.utime,
                step.number,
                step.kind,
                (step.readings_ns.clone(), step.utimes.clone()),
                handed,
                (step.estops.max(0) as u64, step.serial_trips.max(0) as u64),
                g.frame,
            );
            mine.link_state = g.delivery.state.wire();
            mine.link_detail.clone_from(&g.delivery.detail);
            let bytes = mine.encode().map_err(codec("loop_step_t"))?;
            w.write(e.utime, LOOP_CHANNEL, &bytes)?;
        }
        if step.depth_utime == 0 || options.from_s.is_some_and(|from| t_s < from) {
            continue;
        }
        let mine = g.frame.filter(|f| f.depth_utime == step.depth_utime);
        let pose = g.pose.unwrap_or_default();
        let d = FrameDiff {
            t_s,
            depth_utime: step.depth_utime,
            recorded_v: step.v,
            recorded_w: step.w,
            recorded_selected: step.selected,
            recorded_reasons: step.stop_reasons as u32,
            replayed_v: mine.map_or(0.0, |f| f.command.v),
            replayed_w: mine.map_or(0.0, |f| f.command.w),
            replayed_selected: mine.map_or(-1, |f| f.selected),
            replayed_reasons: mine.map_or(u32::MAX, |f| f.reasons),
            ttc_s: g.last.risk.ttc_s.unwrap_or(-1.0),
            pose: [pose.x, pose.y, pose.yaw],
        };
        if let Some(p) = plot.as_mut() {
            p.add(&g, &d, step.stop_reasons != 0);
        }
        report.frames += 1;
        report.frames_differing += u64::from(d.differs());
        report.selection_changed += u64::from(d.recorded_selected != d.replayed_selected);
        report.reasons_changed += u64::from(d.recorded_reasons != d.replayed_reasons);
        dvs.push(d.dv());
        dws.push(d.dw());
        report.frame_list.push(d);
    }
    report.truncated_bytes = files.truncated_bytes() as usize;
    report.files = files.files() as usize;
    report.duration_s = last_s;
    report.max_dv = dvs.iter().copied().fold(0.0, f64::max);
    report.max_dw = dws.iter().copied().fold(0.0, f64::max);
    report.p99_dv = quantile(dvs, 0.99);
    report.p99_dw = quantile(dws, 0.99);
    report.commands_recorded = recorded_cmds.len() as u64;
    report.commands_replayed = replayed_cmds.len() as u64;
    report.commands_differing = recorded_cmds
        .iter()
        .zip(&replayed_cmds)
        .filter(|(a, b)| a.v != b.v || a.w != b.w || a.stop_reasons != b.stop_reasons)
        .count() as u64;
    if let Some(o) = out {
        o.finish()?;
    }
    if let (Some(p), Some(dir)) = (plot, &options.plot) {
        report.plots = crate::fieldlog::plot::write(dir, &p.data)?;
    }
    report.recompute = recompute.map(|r| r.report);
    report.wall_s = wall.elapsed().as_secs_f64();
    Ok(report)
}

/// Seconds between the moments drawn in full on the map.
const MOMENT_EVERY_S: f64 = 4.0;
/// Every this many frames' obstacle points go on the map.
const POINTS_EVERY: usize = 5;

/// Collects what the plots show, frame by frame.
#[derive(Default)]
struct Plotter {
    data: crate::fieldlog::plot::PlotData,
    frames: usize,
    last_moment: Option<f64>,
    was_stopped: bool,
}

impl Plotter {
    fn add(&mut self, g: &Geometric, d: &FrameDiff, recorded_stop: bool) {
        use crate::fieldlog::plot::{Moment, Sample};
        let [x, y, yaw] = d.pose;
        let (s, c) = yaw.sin_cos();
        let world = |px: f64, py: f64| (x + c * px - s * py, y + s * px + c * py);
        if self.data.path.last() != Some(&(x, y)) {
            self.data.path.push((x, y));
        }
        if self.frames.is_multiple_of(POINTS_EVERY) {
            self.data
                .obstacles
                .extend(g.last.points.iter().map(|p| world(p[0], p[1])));
        }
        self.frames += 1;
        let stopped = d.replayed_reasons != 0;
        let due = self.last_moment.is_none_or(|t| d.t_s - t >= MOMENT_EVERY_S)
            || (stopped && !self.was_stopped);
        self.was_stopped = stopped;
        if due && let Some(out) = g.last.output.as_ref().filter(|_| d.replayed_selected >= 0) {
            let line = |t: &semgeonav_core::planner::Trajectory| {
                std::iter::once((x, y))
                    .chain(t.iter().map(|p| world(p.x, p.y)))
                    .collect::<Vec<_>>()
            };
            self.data.moments.push(Moment {
                t_s: d.t_s,
                candidates: out.candidates.iter().map(|k| line(&k.refined)).collect(),
                chosen: line(&out.trajectory),
            });
            self.last_moment = Some(d.t_s);
        }
        self.data.samples.push(Sample {
            t_s: d.t_s,
            recorded: (d.recorded_v, d.recorded_w),
            replayed: (d.replayed_v, d.replayed_w),
            ttc_s: (d.ttc_s >= 0.0).then_some(d.ttc_s),
            recorded_stop,
            replayed_stop: stopped,
        });
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]

    use super::*;

    #[test]
    fn a_log_of_another_layout_says_so() {
        let dir =
            std::env::temp_dir().join(format!("semgeonav-replay-layout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("old.lcmlog");
        let info = journal::info(1, &BridgeConfig::default(), "model", true);
        let mut step = journal::step_record(
            2,
            0,
            LoopStep::BEGIN,
            (vec![0], vec![2]),
            vec![],
            (0, 0),
            None,
        )
        .encode()
        .unwrap();
        // A loop_step_t of another layout: another fingerprint.
        step[0] ^= 0x5a;
        let mut bytes = Vec::new();
        for (number, (channel, data)) in
            [(INFO_CHANNEL, info.encode().unwrap()), (LOOP_CHANNEL, step)]
                .into_iter()
                .enumerate()
        {
            let event = file::Event {
                number: number as i64,
                utime: 1 + number as i64,
                channel: channel.to_owned(),
                data,
            };
            file::encode(&event, &mut bytes).unwrap();
        }
        std::fs::write(&path, &bytes).unwrap();
        let e = replay(&path, &ReplayOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                ReplayError::Layout {
                    what: "loop_step_t",
                    ..
                }
            ),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(
            text.contains("another layout") && text.contains(env!("CARGO_PKG_VERSION")),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
