//! The dataset recorder: live RGB frames and odometry from the bridge's LCM channels,
//! written in the visualnav-transformer format by the same writer as `semgeonav-hil
//! datagen` ([`crate::dataset::writer::TrajectoryWriter`]), for fine-tuning a platform model
//! (the paper fine-tuned ViNT on Go2 data).
//!
//! Every `1 / rate_hz` seconds the newest RGB frame and the newest odometry pose are written
//! as one sample. When either stream is older than `max_gap_s` (a camera hiccup, the robot
//! link down) the current trajectory is closed and the next fresh sample starts a new one,
//! so a trajectory never spans a gap. Trajectories are named `rec_<start unix time>_<n>`;
//! `traj_names.txt` and `data_config.yaml` (`metric_waypoint_spacing` = `max_speed_mps /
//! rate_hz`) are kept up to date in the output folder, so recordings of several sessions can
//! share it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::dataset::writer::{DatasetError, TrajectoryWriter, write_data_config};
use crate::process::sync::lock;
use semgeonav_core::geometry::Pose2;
use semgeonav_core::image::RgbImage;
use serde::Serialize;
use thiserror::Error;

use crate::config::Channels;
use crate::convert;
use crate::msgs::{self, LcmMessage};
use crate::transport::lcm::Subscription;

/// Recorder settings.
#[derive(Debug, Clone)]
pub struct RecordConfig {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Samples per second (4 Hz: NoMaD's data rate).
    pub rate_hz: f64,
    /// A stream older than this closes the trajectory, seconds.
    pub max_gap_s: f64,
    /// JPEG quality.
    pub quality: u8,
    /// Dataset name in `data_config.yaml`.
    pub name: String,
    /// Top speed of the robot while recording, m/s (for `metric_waypoint_spacing`).
    pub max_speed_mps: f64,
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self {
            out: PathBuf::from("recordings"),
            rate_hz: 4.0,
            max_gap_s: 0.5,
            quality: 90,
            name: "semgeonav_go2".into(),
            max_speed_mps: semgeonav_core::control::HARD_MAX_V,
        }
    }
}

/// Recorder failures.
#[derive(Debug, Error)]
pub enum RecordError {
    /// Writing the dataset failed.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A setting is out of range.
    #[error("{0}")]
    Invalid(String),
    /// A file beside the trajectories could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// What a recording wrote.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RecordSummary {
    /// Trajectory folders written.
    pub trajectories: Vec<String>,
    /// Samples written.
    pub frames: usize,
    /// Ticks skipped because a stream was missing or stale.
    pub skipped: u64,
    /// RGB or state messages that did not decode.
    pub malformed: u64,
}

#[derive(Default)]
struct Latest {
    rgb: Option<(RgbImage, Instant)>,
    pose: Option<(Pose2, Instant)>,
    malformed: u64,
}

/// The newest RGB frame and odometry pose on the bridge's channels, with their arrival
/// times: what the dataset and route recorders sample.
#[derive(Clone, Default)]
pub struct LiveFeed {
    latest: Arc<Mutex<Latest>>,
}

/// One look at a [`LiveFeed`].
#[derive(Debug, Clone, Default)]
pub struct LiveSample {
    /// The newest frame, if it arrived within the gap limit.
    pub rgb: Option<RgbImage>,
    /// The newest pose, if it arrived within the gap limit.
    pub pose: Option<Pose2>,
    /// RGB or state messages that did not decode so far.
    pub malformed: u64,
}

impl LiveFeed {
    /// Subscriptions for the RGB and state channels of `channels`.
    pub fn subscriptions(&self, channels: &Channels) -> Vec<Subscription> {
        let rgb = Arc::clone(&self.latest);
        let state = Arc::clone(&self.latest);
        vec![
            Subscription::new(channels.rgb.clone(), move |bytes: &[u8], at| {
                let decoded = msgs::RgbImage::decode(bytes)
                    .ok()
                    .and_then(|m| convert::rgb_image(&m, convert::MAX_SIDE as usize).ok());
                let mut l = lock(&rgb);
                match decoded {
                    Some(img) => l.rgb = Some((img, at)),
                    None => l.malformed += 1,
                }
            }),
            Subscription::new(channels.state.clone(), move |bytes: &[u8], at| {
                let decoded = msgs::RobotState::decode(bytes)
                    .ok()
                    .and_then(|m| convert::pose(&m).ok());
                let mut l = lock(&state);
                match decoded {
                    Some(p) => l.pose = Some((p, at)),
                    None => l.malformed += 1,
                }
            }),
        ]
    }

    /// The frame and pose that arrived within `gap` before `now`.
    pub fn sample(&self, now: Instant, gap: Duration) -> LiveSample {
        let l = lock(&self.latest);
        let fresh = |at: &Instant| now.saturating_duration_since(*at) <= gap;
        LiveSample {
            rgb: l
                .rgb
                .as_ref()
                .filter(|(_, a)| fresh(a))
                .map(|(i, _)| i.clone()),
            pose: l.pose.as_ref().filter(|(_, a)| fresh(a)).map(|(p, _)| *p),
            malformed: l.malformed,
        }
    }
}

/// The recorder's view of the channels.
pub struct Recorder {
    cfg: RecordConfig,
    feed: LiveFeed,
}

impl Recorder {
    /// A recorder for `cfg`.
    pub fn new(cfg: RecordConfig) -> Result<Self, RecordError> {
        if !(0.5..=30.0).contains(&cfg.rate_hz) {
            return Err(RecordError::Invalid(format!(
                "--rate must be within 0.5 and 30 Hz, got {}",
                cfg.rate_hz
            )));
        }
        if !(cfg.max_gap_s > 0.0 && cfg.max_gap_s.is_finite()) {
            return Err(RecordError::Invalid(format!(
                "the gap limit must be positive, got {}",
                cfg.max_gap_s
            )));
        }
        Ok(Self {
            cfg,
            feed: LiveFeed::default(),
        })
    }

    /// Subscriptions for the RGB and state channels of `channels`.
    pub fn subscriptions(&self, channels: &Channels) -> Vec<Subscription> {
        self.feed.subscriptions(channels)
    }

    /// Records until `stop` is set; `progress` is called after every sample written.
    pub fn run(
        &self,
        stop: &AtomicBool,
        mut progress: impl FnMut(&RecordSummary),
    ) -> Result<RecordSummary, RecordError> {
        let cfg = &self.cfg;
        std::fs::create_dir_all(&cfg.out).map_err(|source| RecordError::Io {
            path: cfg.out.clone(),
            source,
        })?;
        write_data_config(&cfg.out, &cfg.name, cfg.max_speed_mps / cfg.rate_hz)?;
        let session = crate::process::clock::utime_now() / 1_000_000;
        let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
        let gap = Duration::from_secs_f64(cfg.max_gap_s);
        let mut summary = RecordSummary::default();
        let mut writer: Option<TrajectoryWriter> = None;
        let mut next = Instant::now();
        while !stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now < next {
                std::thread::sleep((next - now).min(Duration::from_millis(20)));
                continue;
            }
            next += period;
            let live = self.feed.sample(now, gap);
            summary.malformed = live.malformed;
            let sample = live.rgb.zip(live.pose);
            match sample {
                Some((img, pose)) => {
                    if writer.is_none() {
                        let name = format!("rec_{session}_{}", summary.trajectories.len());
                        writer = Some(TrajectoryWriter::create(&cfg.out.join(&name), cfg.quality)?);
                        summary.trajectories.push(name);
                    }
                    if let Some(w) = writer.as_mut() {
                        w.push(&img, &pose)?;
                        summary.frames += 1;
                    }
                    progress(&summary);
                }
                None => {
                    summary.skipped += 1;
                    if let Some(w) = writer.take() {
                        self.close(w)?;
                    }
                }
            }
        }
        if let Some(w) = writer.take() {
            self.close(w)?;
        }
        Ok(summary)
    }

    /// Writes the trajectory's pickle and lists it in `traj_names.txt`.
    fn close(&self, w: TrajectoryWriter) -> Result<(), RecordError> {
        let dir = w.finish()?;
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        tracing::info!(trajectory = %name, "trajectory written");
        append_line(&self.cfg.out.join("traj_names.txt"), &name).map_err(|source| {
            RecordError::Io {
                path: self.cfg.out.join("traj_names.txt"),
                source,
            }
        })?;
        Ok(())
    }
}

fn append_line(path: &Path, line: &str) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    writeln!(f, "{line}")
}
