//! `replay --recompute-candidates --model DIR`: the semantic loop's work done again by a
//! model on the logged observations, so that a replay answers "what would this model have
//! proposed, and what would the planner have done with it".
//!
//! The semantic loop logs what it did with its candidate source, in order
//! ([`super::journal::SemanticRecord`], `semantic_op_t` on
//! [`crate::fieldlog::SEMANTIC_CHANNEL`]): each reset and its seed, each route it was told to
//! follow (with the node images), each new goal (with its image), and each proposal with
//! the observation's time, pose and RGB frame (by its message's utime and seq on the RGB
//! channel, where the field log holds it as received). A [`Recompute`] gives the same calls
//! in the same order to the learned policy as the bridge runs it
//! ([`semgeonav_core::semantic::source::GoalSource`]) built from `DIR` and the replay's
//! `[semantic]` settings; each proposal's candidates, or its error, replace those the
//! geometric loop received from that cycle. With the recorded model and configuration the
//! candidates are the recorded ones (same inputs, same seeds); the seeds follow a changed
//! `semantic.seed` of the replay's configuration.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::time::Instant;

use semgeonav_core::image::RgbImage;
use semgeonav_core::semantic::source::{
    CandidateSource, GoalSource, Observation, RouteGoal, SourceError,
};
use serde::Serialize;

use super::event::{CandidateSet, Event, Input};
use super::journal::pose2;
use crate::config::BridgeConfig;
use crate::fieldlog::SEMANTIC_CHANNEL;
use crate::msgs::{self, LcmMessage, LoopEvent, SemanticOp};
use crate::process::clock::at_ns;

/// RGB messages are kept for the cycles that refer to them this long after they arrived,
/// µs: the semantic loop takes frames no older than [`super::RGB_MAX_AGE_S`] and logs the
/// cycle before its source answers; one second more for the log's queue.
const RGB_KEPT_US: i64 = (super::RGB_MAX_AGE_S * 1e6) as i64 + 1_000_000;
/// At most this many, whatever the camera's rate (memory).
const RGB_KEPT_MAX: usize = 512;

/// Failures of a recomputation.
#[derive(Debug, thiserror::Error)]
pub enum RecomputeError {
    /// The model did not load.
    #[error("the model of --recompute-candidates")]
    Model(#[source] crate::model_dir::SourceSetupError),
    /// A `semantic_op_t` of the log does not decode.
    #[error("a semantic_op_t record of the log")]
    Codec(#[source] msgs::CodecError),
}

/// What a recomputation did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RecomputeReport {
    /// The model's folder.
    pub model: PathBuf,
    /// Proposals recomputed.
    pub cycles: u64,
    /// Of them, proposals whose RGB frame is not in the log (dropped by a full queue or
    /// disk, or older than two seconds there): recomputed without it, so the source says
    /// what it lacks.
    pub rgb_missing: u64,
    /// Of them, proposals whose RGB frame's utime and seq more than one frame in the log
    /// had (a sender that does not count its frames): the newest was taken.
    pub rgb_ambiguous: u64,
    /// The semantic loop's operations the log lacks (dropped by a full queue: gaps in their
    /// `seq`) or that do not decode (a route or goal image): the recomputation after them
    /// may differ for that reason alone.
    pub ops_missing: u64,
    /// Candidate sets (or errors) the geometric loop received and that were replaced.
    pub replaced: u64,
    /// Those that differ from the recorded ones: other waypoints, another count, an error
    /// where candidates were or the other way round, another distance or arrival.
    pub differing: u64,
    /// The largest distance between a recorded waypoint and the recomputed one, over the
    /// candidate sets of the same shape, metres.
    pub max_waypoint_diff_m: f64,
    /// Candidate sets the loop received that no logged proposal made (a log without
    /// `semantic_op_t`, or records dropped): handed to the loop as recorded.
    pub kept: u64,
    /// Mean time of one recomputed proposal on this computer, ms.
    pub mean_cycle_ms: f64,
}

/// The semantic loop done again.
pub(super) struct Recompute {
    source: GoalSource,
    image_side: usize,
    /// The replay's seed against the recorded one (XOR): the logged seeds are the recorded
    /// seed, or it XOR a goal's id.
    seed_shift: u64,
    rgb_channel: String,
    /// RGB messages and when they were logged (µs), oldest first.
    rgb: VecDeque<(i64, msgs::RgbImage)>,
    /// The `seq` the next operation should have.
    next_seq: i64,
    goal_image: Option<RgbImage>,
    route_name: String,
    /// Each proposal's candidates (the loop's goal id and cycle time filled in from its
    /// event when it comes), or its error's cause chain.
    done: BTreeMap<i64, Result<CandidateSet, String>>,
    total_ms: f64,
    pub(super) report: RecomputeReport,
}

impl Recompute {
    /// The learned policy in `dir` with the replay's `[semantic]` settings (`cfg`); `recorded`
    /// is the configuration the log recorded.
    pub(super) fn new(
        cfg: &BridgeConfig,
        recorded: &BridgeConfig,
        dir: &Path,
    ) -> Result<Self, RecomputeError> {
        let mut sem = cfg.semantic.clone();
        sem.model_dir = dir.to_owned();
        let model = crate::model_dir::learned_model(&sem).map_err(RecomputeError::Model)?;
        Ok(Self {
            source: GoalSource::new(model, sem.topomap.clone()),
            image_side: cfg.lcm.limits.image_side,
            seed_shift: recorded.semantic.seed ^ cfg.semantic.seed,
            rgb_channel: recorded.lcm.channels.rgb.clone(),
            rgb: VecDeque::new(),
            next_seq: 0,
            goal_image: None,
            route_name: String::new(),
            done: BTreeMap::new(),
            total_ms: 0.0,
            report: RecomputeReport {
                model: dir.to_owned(),
                ..RecomputeReport::default()
            },
        })
    }

    /// Looks at an event of the log, logged at `utime` (µs): RGB frames are kept, the
    /// semantic loop's operations are done again.
    pub(super) fn observe(
        &mut self,
        channel: &str,
        utime: i64,
        data: &[u8],
    ) -> Result<(), RecomputeError> {
        if channel == self.rgb_channel {
            // As the handler decoded it; a packet it could not decode never was a frame.
            if let Ok(m) = msgs::RgbImage::decode(data) {
                while self.rgb.len() >= RGB_KEPT_MAX
                    || self
                        .rgb
                        .front()
                        .is_some_and(|(t, _)| utime.saturating_sub(*t) > RGB_KEPT_US)
                {
                    self.rgb.pop_front();
                }
                self.rgb.push_back((utime, m));
            }
        } else if channel == SEMANTIC_CHANNEL {
            let op = SemanticOp::decode(data).map_err(RecomputeError::Codec)?;
            if op.seq > self.next_seq {
                self.report.ops_missing += (op.seq - self.next_seq) as u64;
            }
            self.next_seq = op.seq.saturating_add(1);
            self.apply(&op);
        }
        Ok(())
    }

    /// The images of `op` decoded, or `None` (counted, said) when one does not decode.
    fn images(&mut self, op: &SemanticOp) -> Option<Vec<RgbImage>> {
        let decoded: Result<Vec<RgbImage>, _> = op
            .images
            .iter()
            .map(|m| crate::convert::rgb_image(m, usize::MAX))
            .collect();
        match decoded {
            Ok(images) => Some(images),
            Err(e) => {
                self.report.ops_missing += 1;
                tracing::warn!(
                    "replay: a logged {} image does not decode ({}); that operation is not done again",
                    if op.kind == SemanticOp::ROUTE {
                        "route"
                    } else {
                        "goal"
                    },
                    semgeonav_core::error::chain(&e)
                );
                None
            }
        }
    }

    fn apply(&mut self, op: &SemanticOp) {
        match op.kind {
            SemanticOp::RESET => self.source.reset(op.number as u64 ^ self.seed_shift),
            SemanticOp::ROUTE => {
                let Some(nodes) = self.images(op) else {
                    return;
                };
                let route = (!nodes.is_empty()).then(|| RouteGoal {
                    nodes: &nodes,
                    destination: usize::try_from(op.destination).ok(),
                });
                // As the run did: a route refused leaves the goal before it.
                match self.source.set_route(route) {
                    Ok(()) => self.route_name.clone_from(&op.text),
                    Err(e) => tracing::warn!(
                        "replay: route {} refused by the model: {}",
                        op.text,
                        semgeonav_core::error::chain(&e)
                    ),
                }
            }
            SemanticOp::GOAL => {
                if let Some(images) = self.images(op) {
                    self.goal_image = images.into_iter().next();
                }
            }
            SemanticOp::CYCLE => self.cycle(op),
            other => tracing::warn!("replay: unknown semantic_op_t kind {other}"),
        }
    }

    fn cycle(&mut self, op: &SemanticOp) {
        let rgb = if op.has_rgb {
            let key = (op.rgb_utime, op.rgb_seq);
            let mut matches = self
                .rgb
                .iter()
                .rev()
                .filter(|(_, m)| (m.utime, m.seq) == key);
            let newest = matches.next();
            self.report.rgb_ambiguous += u64::from(matches.next().is_some());
            let found =
                newest.and_then(|(_, m)| crate::convert::rgb_image(m, self.image_side).ok());
            self.report.rgb_missing += u64::from(found.is_none());
            found
        } else {
            None
        };
        let obs = Observation {
            time_s: op.time_s,
            pose: pose2(op.pose),
            rgb: rgb.as_ref(),
            goal_image: self.goal_image.as_ref(),
        };
        let t0 = Instant::now();
        let result = self.source.propose(&obs);
        self.total_ms += t0.elapsed().as_secs_f64() * 1e3;
        self.report.cycles += 1;
        self.report.mean_cycle_ms = self.total_ms / self.report.cycles as f64;
        let result = match result {
            Ok(trajectories) => Ok(CandidateSet::proposed(
                &self.source,
                trajectories,
                &self.route_name,
                pose2(op.pose),
                -1,
                0.0,
                op.number,
            )),
            Err(e) => Err(semgeonav_core::error::chain(&e)),
        };
        self.done.insert(op.number, result);
    }

    /// The event that replaces the logged candidates or semantic error `le`, if a logged
    /// proposal made it; `None` for any other event (handed to the loop as logged).
    pub(super) fn substitute(&mut self, le: &LoopEvent, epoch: Instant) -> Option<Event> {
        if le.kind != LoopEvent::CANDIDATES && le.kind != LoopEvent::SEMANTIC_ERROR {
            return None;
        }
        let Some(outcome) = self.done.remove(&le.cycle) else {
            self.report.kept += 1;
            return None;
        };
        // Proposals whose candidates never reached the loop (a full queue) are done with.
        self.done = self.done.split_off(&le.cycle);
        self.report.replaced += 1;
        let at = at_ns(epoch, le.at_ns);
        let event: Event = match outcome {
            Ok(mut set) => {
                // As the loop received it: the pose, goal and cycle time of the run's set, the
                // route named as the run's loop named it.
                set.pose = pose2(le.pose);
                set.goal_id = le.number;
                set.cycle_ms = le.cycle_ms;
                if let Some((name, _)) = set.route.as_mut()
                    && !le.route.is_empty()
                {
                    name.clone_from(&le.route);
                }
                Input::Candidates(Box::new(set), at).into()
            }
            Err(text) => Input::SemanticError(SourceError::Logged(text), le.cycle, at).into(),
        };
        let mine = super::journal::loop_event(&event, epoch);
        match waypoint_diff(le, &mine) {
            Some(d) => {
                self.report.max_waypoint_diff_m = self.report.max_waypoint_diff_m.max(d);
                let same = d == 0.0
                    && (le.has_distance, le.distance, le.reached)
                        == (mine.has_distance, mine.distance, mine.reached)
                    && le.text == mine.text;
                self.report.differing += u64::from(!same);
            }
            None => self.report.differing += 1,
        }
        Some(event)
    }
}

/// The largest distance between the waypoints of two candidate events of the same kind and
/// shape; `None` when their kinds or shapes differ.
fn waypoint_diff(a: &LoopEvent, b: &LoopEvent) -> Option<f64> {
    if a.kind != b.kind || a.candidate_len != b.candidate_len || a.x.len() != b.x.len() {
        return None;
    }
    Some(
        a.x.iter()
            .zip(&a.y)
            .zip(b.x.iter().zip(&b.y))
            .map(|((ax, ay), (bx, by))| (ax - bx).hypot(ay - by))
            .fold(0.0, f64::max),
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn gaps_in_the_semantic_ops_and_images_that_do_not_decode_are_counted() {
        let cfg = BridgeConfig::default();
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
        let mut r = Recompute::new(&cfg, &cfg, &dir).unwrap();
        let op = |seq: i64, kind: i8, images: Vec<msgs::RgbImage>| {
            SemanticOp {
                seq,
                kind,
                number: 7,
                images,
                ..SemanticOp::default()
            }
            .encode()
            .unwrap()
        };
        r.observe(SEMANTIC_CHANNEL, 1, &op(0, SemanticOp::RESET, vec![]))
            .unwrap();
        assert_eq!(r.report.ops_missing, 0);
        // Ops 1 and 2 were dropped.
        r.observe(SEMANTIC_CHANNEL, 2, &op(3, SemanticOp::RESET, vec![]))
            .unwrap();
        assert_eq!(r.report.ops_missing, 2);
        // A goal whose RGB8 image is a byte short: not done again, and counted.
        let bad = msgs::RgbImage {
            width: 2,
            height: 2,
            encoding: msgs::RgbImage::ENCODING_RGB8,
            data: vec![0; 11],
            ..msgs::RgbImage::default()
        };
        r.observe(
            SEMANTIC_CHANNEL,
            3,
            &op(4, SemanticOp::GOAL, vec![bad.clone()]),
        )
        .unwrap();
        assert_eq!(r.report.ops_missing, 3);
        assert!(r.goal_image.is_none());
        let mut good = bad;
        good.data.push(9);
        r.observe(SEMANTIC_CHANNEL, 4, &op(5, SemanticOp::GOAL, vec![good]))
            .unwrap();
        assert_eq!(r.report.ops_missing, 3);
        assert_eq!(r.goal_image.as_ref().map(|i| i.data[11]), Some(9));
        // A record that is not a semantic_op_t is an error naming it.
        let e = r.observe(SEMANTIC_CHANNEL, 5, &[1, 2, 3]).unwrap_err();
        assert!(e.to_string().contains("semantic_op_t"), "{e}");
    }
}
