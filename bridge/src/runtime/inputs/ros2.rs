//! The streams `[inputs]` takes from ROS 2: one thread per stream (depth with its camera
//! info, colour, odometry), each woken by its DDS readers, so a PNG being decoded on the
//! colour thread never delays a depth frame.
//!
//! Each sample goes through the same accounting as an LCM packet ([`super::inputs`]): the
//! stream's `[lcm.limits]` size limit, decoding ([`crate::transport::ros2::msg`]), conversion with its
//! checks ([`crate::transport::ros2::convert`]), the calibration check of depth frames against the
//! configured camera; what fails is counted as malformed (or refused) on its stream and is
//! never planned on. A depth frame waits for its camera's info: the newest one is held
//! until the first `CameraInfo` arrives (an older held frame counts as dropped); a
//! malformed camera info counts as a malformed depth message.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rustdds::mio1::{Events, Interest, Poll, Token};
use semgeonav_core::geometry::health::check_calibration;

use super::{Malformed, Rejected, RgbSlot, STREAM_NAMES, Shared, Stream};
use crate::config::{BridgeConfig, InputSource};
use crate::convert;
use crate::process::clock::Clock;
use crate::process::logging::LogLimit;
use crate::process::sync::lock;
use crate::runtime::RuntimeError;
use crate::runtime::event::{Event, Input};
use crate::transport::ros2::convert as ros2_convert;
use crate::transport::ros2::msg::{CameraInfo, CompressedImage, Image, Odometry, Ros2Message};
use crate::transport::ros2::node::{self, RawReader, RawSample, Ros2Error, Ros2Node};

/// How long a reader thread sleeps at most before it looks at the stop flag.
const WAKE: Duration = Duration::from_millis(50);
/// Samples taken from a reader per call.
const TAKE: usize = 64;

/// The running ROS 2 input threads.
pub(in crate::runtime) struct Ros2Inputs {
    threads: Vec<JoinHandle<()>>,
    // Dropped after the threads have ended: their readers belong to it.
    _node: Ros2Node,
}

impl Ros2Inputs {
    /// Waits for the threads (they end once `shared.stop` is set).
    pub(in crate::runtime) fn join(self) {
        for t in self.threads {
            let _ = t.join();
        }
    }
}

fn create(e: Ros2Error) -> RuntimeError {
    RuntimeError::Ros2(e)
}

/// Starts a thread for each stream `cfg` takes from ROS 2 (none: `Ok(None)`).
///
/// # Errors
/// [`RuntimeError::Ros2`] for a network not on this computer or an entity rustdds cannot
/// create; [`RuntimeError::Thread`].
pub(in crate::runtime) fn start(
    cfg: &BridgeConfig,
    shared: &Arc<Shared>,
    tx: &SyncSender<Event>,
    clock: &Arc<dyn Clock>,
) -> Result<Option<Ros2Inputs>, RuntimeError> {
    if !cfg.inputs.any_ros2() {
        return Ok(None);
    }
    let r = &cfg.ros2;
    let node = Ros2Node::new(r.domain_id, &r.networks).map_err(create)?;
    let sensor_qos = node::qos(r.sensor_reliability, r.history_depth);
    let mut threads = Vec::new();
    // `priority`: see crate::process::realtime (0: normal priority).
    let mut spawn = |name: &str, priority: u8, readers: Vec<RawReader>, handle: SampleHandler| {
        let (shared, clock) = (Arc::clone(shared), Arc::clone(clock));
        let what = name.to_owned();
        std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || {
                crate::process::realtime::promote(&what, priority);
                reader_loop(readers, handle, &shared, &*clock);
            })
            .map(|t| threads.push(t))
            .map_err(RuntimeError::Thread)
    };
    if cfg.inputs.depth == InputSource::Ros2 {
        let depth = node
            .reader(&r.depth_topic, Image::DDS_TYPE, sensor_qos.clone())
            .map_err(create)?;
        // Camera info is latched by some drivers (transient local) and best effort by
        // others: a reliable volatile reader matches both kinds of reliable writer, a
        // best-effort one every writer.
        let info = node
            .reader(
                &r.depth_info_topic,
                CameraInfo::DDS_TYPE,
                sensor_qos.clone(),
            )
            .map_err(create)?;
        let mut d = DepthStream::new(cfg, Arc::clone(shared), tx.clone());
        // The depth reader is on the frame path; colour and odometry are not.
        spawn(
            "ros2-depth",
            cfg.runtime.realtime_priority,
            vec![depth, info],
            Box::new(move |i, s, at| d.sample(i, &s, at)),
        )?;
    }
    if cfg.inputs.rgb == InputSource::Ros2 {
        let dds_type = if r.color_compressed {
            CompressedImage::DDS_TYPE
        } else {
            Image::DDS_TYPE
        };
        let colour = node
            .reader(&r.color_topic, dds_type, sensor_qos.clone())
            .map_err(create)?;
        let (compressed, max_side, limit) = (
            r.color_compressed,
            cfg.lcm.limits.image_side,
            cfg.lcm.limits.rgb_bytes,
        );
        let (shared2, mut logs, mut seq) = (Arc::clone(shared), logs(), 0i64);
        let tx2 = tx.clone();
        spawn(
            "ros2-rgb",
            0,
            vec![colour],
            Box::new(move |_, s, at| {
                seq += 1;
                let result = rgb_sample(&s, compressed, max_side, limit, seq);
                match result {
                    Ok(msg) => {
                        let msg = Arc::new(msg);
                        shared2.note_rgb(&msg);
                        let pose = *lock(&shared2.pose);
                        shared2.put_rgb(RgbSlot::new(msg, pose, at));
                        shared2.deliver(Stream::Rgb, at, None, &tx2);
                    }
                    Err(why) => shared2.streams[Stream::Rgb as usize].rejected(
                        STREAM_NAMES[Stream::Rgb as usize],
                        &why,
                        &mut logs,
                        at,
                    ),
                }
            }),
        )?;
    }
    if cfg.inputs.state == InputSource::Ros2 {
        let odom = node
            .reader(
                &r.odom_topic,
                Odometry::DDS_TYPE,
                node::qos(r.odom_reliability, r.history_depth),
            )
            .map_err(create)?;
        let limit = cfg.lcm.limits.small_bytes;
        let (shared2, tx2, mut logs) = (Arc::clone(shared), tx.clone(), logs());
        spawn(
            "ros2-odom",
            0,
            vec![odom],
            Box::new(move |_, s, at| match odom_sample(&s, limit) {
                Ok((pose, odom)) => {
                    if shared2.noting() {
                        shared2.note_state(&ros2_convert::odometry_state(&odom));
                    }
                    *lock(&shared2.pose) = Some(pose);
                    shared2.deliver(Stream::State, at, Some(Input::State(pose, at).into()), &tx2);
                }
                Err(why) => shared2.streams[Stream::State as usize].rejected(
                    STREAM_NAMES[Stream::State as usize],
                    &why,
                    &mut logs,
                    at,
                ),
            }),
        )?;
    }
    tracing::info!(
        domain = r.domain_id,
        depth = cfg.inputs.depth == InputSource::Ros2,
        rgb = cfg.inputs.rgb == InputSource::Ros2,
        odometry = cfg.inputs.state == InputSource::Ros2,
        "ROS 2 inputs started"
    );
    Ok(Some(Ros2Inputs {
        threads,
        _node: node,
    }))
}

/// What a reader thread does with a sample: the index of the reader it came from, the
/// sample, its arrival.
type SampleHandler = Box<dyn FnMut(usize, RawSample, Instant) + Send>;

fn logs() -> (LogLimit, LogLimit) {
    (
        LogLimit::new(Duration::from_secs(1)),
        LogLimit::new(Duration::from_secs(1)),
    )
}

/// Waits on `readers` and hands every sample to `handle` until `shared.stop`.
fn reader_loop(
    mut readers: Vec<RawReader>,
    mut handle: SampleHandler,
    shared: &Shared,
    clock: &dyn Clock,
) {
    let poll = match Poll::new() {
        Ok(p) => Some(p),
        Err(e) => {
            tracing::error!("ROS 2 inputs: no poller ({e}); polling every 5 ms instead");
            None
        }
    };
    let mut poll = poll.and_then(|p| {
        for (i, r) in readers.iter_mut().enumerate() {
            if let Err(e) = p.registry().register(r, Token(i), Interest::READABLE) {
                tracing::error!("ROS 2 inputs: cannot register a reader ({e}); polling instead");
                return None;
            }
        }
        Some(p)
    });
    let mut events = Events::with_capacity(8);
    while !shared.stop.load(Ordering::SeqCst) {
        match poll.as_mut() {
            Some(p) => {
                if let Err(e) = p.poll(&mut events, Some(WAKE))
                    && e.kind() != std::io::ErrorKind::Interrupted
                {
                    tracing::warn!("ROS 2 inputs: poll failed: {e}");
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
            None => std::thread::sleep(Duration::from_millis(5)),
        }
        // Every reader is drained on every wake: a notification never goes missing.
        for (i, r) in readers.iter_mut().enumerate() {
            loop {
                let batch = node::take(r, TAKE);
                let n = batch.len();
                for s in batch {
                    handle(i, s, clock.now());
                }
                if n < TAKE {
                    break;
                }
            }
        }
    }
}

/// A payload larger than `limit` is malformed before any decoding.
fn check_size(s: &RawSample, limit: usize) -> Result<(), Malformed> {
    if s.0.len() > limit {
        return Err(Malformed::TooLarge {
            size: s.0.len(),
            limit,
        });
    }
    Ok(())
}

/// A colour sample as the RGB slot's message.
fn rgb_sample(
    s: &RawSample,
    compressed: bool,
    max_side: usize,
    limit: usize,
    seq: i64,
) -> Result<crate::msgs::RgbImage, Rejected> {
    check_size(s, limit)?;
    let msg = if compressed {
        ros2_convert::compressed_rgb_message(&CompressedImage::decode(&s.0)?, max_side, seq)?
    } else {
        ros2_convert::rgb_message(&Image::decode(&s.0)?, max_side, seq)?
    };
    convert::check_rgb_message(&msg, max_side)?;
    Ok(msg)
}

/// An odometry sample's pose, and the message (for the field log and the live view).
fn odom_sample(
    s: &RawSample,
    limit: usize,
) -> Result<(semgeonav_core::geometry::Pose2, Odometry), Rejected> {
    check_size(s, limit)?;
    let odom = Odometry::decode(&s.0)?;
    let pose = ros2_convert::odometry_pose(&odom)?;
    Ok((pose, odom))
}

impl From<crate::transport::ros2::cdr::CdrError> for Rejected {
    fn from(e: crate::transport::ros2::cdr::CdrError) -> Self {
        Self::Malformed(e.into())
    }
}

/// The depth stream's state: the latest camera info and the frame waiting for the first.
struct DepthStream {
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
    camera: semgeonav_core::config::CameraConfig,
    tolerance: semgeonav_core::geometry::CalibrationTolerance,
    limit: usize,
    max_side: usize,
    info: Option<CameraInfo>,
    waiting: Option<(RawSample, Instant)>,
    logs: (LogLimit, LogLimit),
}

impl DepthStream {
    fn new(cfg: &BridgeConfig, shared: Arc<Shared>, tx: SyncSender<Event>) -> Self {
        Self {
            shared,
            tx,
            camera: cfg.planner.camera.clone(),
            tolerance: cfg.safety.calibration.clone(),
            limit: cfg.lcm.limits.depth_bytes,
            max_side: cfg.lcm.limits.image_side,
            info: None,
            waiting: None,
            logs: logs(),
        }
    }

    /// A sample of reader `i` (0: depth, 1: camera info).
    fn sample(&mut self, i: usize, s: &RawSample, at: Instant) {
        if i == 1 {
            match CameraInfo::decode(&s.0) {
                Ok(info) => {
                    let first = self.info.is_none();
                    self.info = Some(info);
                    if first {
                        tracing::info!("ROS 2 depth camera info received");
                    }
                    if let Some((frame, at)) = self.waiting.take() {
                        self.depth(&frame, at);
                    }
                }
                Err(e) => self.reject(&Rejected::Malformed(e.into()), at),
            }
            return;
        }
        if self.info.is_none() {
            if let Some((_, old_at)) = self.waiting.replace((s.clone(), at)) {
                // A newer frame took its place: received, then dropped.
                let counters = &self.shared.streams[Stream::Depth as usize];
                counters.good(old_at);
                counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
            return;
        }
        self.depth(s, at);
    }

    fn reject(&mut self, why: &Rejected, at: Instant) {
        self.shared.streams[Stream::Depth as usize].rejected(
            STREAM_NAMES[Stream::Depth as usize],
            why,
            &mut self.logs,
            at,
        );
    }

    fn depth(&mut self, s: &RawSample, at: Instant) {
        match self.convert(s, at) {
            Ok(event) => {
                if let Event::Depth(frame, utime, _) = &event {
                    self.shared.note_depth(frame, *utime);
                }
                self.shared
                    .deliver(Stream::Depth, at, Some(event), &self.tx);
            }
            Err(why) => self.reject(&why, at),
        }
    }

    fn convert(&self, s: &RawSample, at: Instant) -> Result<Event, Rejected> {
        check_size(s, self.limit)?;
        let Some(info) = &self.info else {
            // `sample` holds frames until the info is there.
            return Err(Malformed::Input(convert::InputError::Invalid(
                "no camera info yet".into(),
            ))
            .into());
        };
        let img = Image::decode(&s.0)?;
        let frame = ros2_convert::depth_frame(&img, info, &self.camera.mount, self.max_side)?;
        check_calibration(
            &frame,
            &self.camera.intrinsics,
            &self.camera.mount,
            &self.tolerance,
        )?;
        Ok(Event::Depth(Box::new(frame), img.header.stamp.utime(), at))
    }
}

#[cfg(test)]
mod tests {
    use std::sync::mpsc;

    use super::*;
    use crate::safety::auth::{OperatorKey, Verifier};
    use crate::transport::ros2::msg::Header;
    use semgeonav_core::geometry::Intrinsics;

    const CAMERA: Intrinsics = Intrinsics {
        width: 4,
        height: 2,
        fx: 3.0,
        fy: 3.0,
        cx: 2.0,
        cy: 1.0,
    };

    fn stream() -> (DepthStream, Arc<Shared>, mpsc::Receiver<Event>) {
        let mut cfg = BridgeConfig::default();
        cfg.planner.camera.intrinsics = CAMERA;
        let shared = Arc::new(Shared::new(Verifier::new(
            OperatorKey::from_bytes([1; 32]),
            5.0,
        )));
        let (tx, rx) = mpsc::sync_channel(8);
        (DepthStream::new(&cfg, Arc::clone(&shared), tx), shared, rx)
    }

    fn depth(mm: u16) -> RawSample {
        let data: Vec<u8> = (0..8u16).flat_map(|i| (mm + i).to_le_bytes()).collect();
        RawSample(
            Image {
                header: Header::default(),
                height: 2,
                width: 4,
                encoding: "16UC1".into(),
                is_bigendian: 0,
                step: 8,
                data: &data,
            }
            .encode(),
        )
    }

    fn info(fx: f64) -> RawSample {
        RawSample(
            CameraInfo {
                width: 4,
                height: 2,
                k: [fx, 0.0, 2.0, 0.0, 3.0, 1.0, 0.0, 0.0, 1.0],
                ..CameraInfo::default()
            }
            .encode(),
        )
    }

    fn count(shared: &Shared, f: impl Fn(&super::super::StreamCounters) -> u64) -> u64 {
        f(&shared.streams[Stream::Depth as usize])
    }

    #[test]
    fn depth_waits_for_its_camera_info_and_only_the_newest_frame_is_held() {
        let (mut d, shared, rx) = stream();
        let t0 = Instant::now();
        for mm in [1000, 2000, 3000] {
            d.sample(0, &depth(mm), t0);
        }
        assert!(rx.try_recv().is_err(), "nothing before the camera info");
        let dropped = |s: &super::super::StreamCounters| s.dropped.load(Ordering::Relaxed);
        assert_eq!(count(&shared, dropped), 2);
        d.sample(1, &info(3.0), t0 + Duration::from_millis(5));
        let Ok(Event::Depth(frame, _, at)) = rx.try_recv() else {
            panic!("the held frame is planned on once the info is there");
        };
        assert_eq!(frame.depth_mm()[0], 3000, "the newest");
        assert_eq!(at, t0, "with its own arrival time");
        assert_eq!(frame.intrinsics().fx, 3.0);
        // From now on every frame goes straight through.
        d.sample(0, &depth(4000), t0 + Duration::from_millis(33));
        assert!(matches!(rx.try_recv(), Ok(Event::Depth(..))));
        let received = |s: &super::super::StreamCounters| s.received.load(Ordering::Relaxed);
        // The two replaced ones were received and dropped; the held one and the next planned.
        assert_eq!(count(&shared, received), 4);
    }

    #[test]
    fn bad_camera_info_counts_on_the_depth_stream_and_a_wrong_one_refuses_frames() {
        let (mut d, shared, rx) = stream();
        let t0 = Instant::now();
        d.sample(1, &RawSample(vec![0, 1, 0, 0, 1]), t0);
        let malformed = |s: &super::super::StreamCounters| s.malformed.load(Ordering::Relaxed);
        assert_eq!(count(&shared, malformed), 1);
        // Intrinsics that are not the configured camera's: refused, never planned on.
        d.sample(1, &info(9.0), t0);
        d.sample(0, &depth(1000), t0);
        assert!(rx.try_recv().is_err());
        let refused = |s: &super::super::StreamCounters| s.refused.load(Ordering::Relaxed);
        assert_eq!(count(&shared, refused), 1);
    }
}
