//! `[inputs] rgb = "go2"`: the Go2's front camera through its video service, on a thread of
//! its own. One GetImageSample request at a time, at `semantic.rate_hz` (the rate the
//! semantic loop takes frames); the reply's JPEG goes into the RGB slot as it is (the semantic
//! loop decodes the one frame it uses), with the same checks and accounting as any RGB
//! message. A reply with an error code or a frame that is not a usable image counts as
//! malformed; a request unanswered within [`REPLY_TIMEOUT`] counts as dropped and the next is
//! sent.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{Malformed, Rejected, RgbSlot, STREAM_NAMES, Shared, Stream};
use crate::config::{BridgeConfig, InputSource};
use crate::convert::{self, InputError};
use crate::process::clock::Clock;
use crate::process::logging::LogLimit;
use crate::process::sync::lock;
use crate::runtime::RuntimeError;
use crate::runtime::event::Event;
use crate::transport::go2::video::VideoReply;
use crate::transport::go2::{Go2Video, RequestIds, resolve_networks};
use crate::transport::ros2::convert::compressed_rgb_message;
use crate::transport::ros2::msg::{CompressedImage, Header, Time};

/// How long a request may go unanswered before the next is sent.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(1);
/// Poll period for replies.
const POLL: Duration = Duration::from_millis(5);
/// How often the service's match is looked up until it is there.
const MATCH_CHECK: Duration = Duration::from_millis(100);

/// The running video thread.
pub(in crate::runtime) struct Go2VideoInput {
    thread: JoinHandle<()>,
}

impl Go2VideoInput {
    /// Waits for the thread (it ends once `shared.stop` is set).
    pub(in crate::runtime) fn join(self) {
        let _ = self.thread.join();
    }
}

/// Starts the thread when `cfg` takes RGB from the Go2.
///
/// # Errors
/// [`RuntimeError::Go2`] for a network not on this computer; [`RuntimeError::Thread`].
pub(in crate::runtime) fn start(
    cfg: &BridgeConfig,
    shared: &Arc<Shared>,
    tx: &SyncSender<Event>,
    clock: &Arc<dyn Clock>,
) -> Result<Option<Go2VideoInput>, RuntimeError> {
    if cfg.inputs.rgb != InputSource::Go2 {
        return Ok(None);
    }
    let networks = resolve_networks(&cfg.robot.go2.networks)?;
    let domain = cfg.robot.go2.domain_id;
    let period = Duration::from_secs_f64(1.0 / cfg.semantic.rate_hz);
    let limits = (cfg.lcm.limits.image_side, cfg.lcm.limits.rgb_bytes);
    let (shared, tx, clock) = (Arc::clone(shared), tx.clone(), Arc::clone(clock));
    let thread = std::thread::Builder::new()
        .name("go2-video".into())
        .spawn(move || {
            let mut frames = Frames::new(limits.0, limits.1);
            let mut video: Option<Go2Video> = None;
            let mut next_create = clock.now();
            let mut matched = false;
            let mut next_match_check = clock.now();
            let mut ids = RequestIds::new();
            let mut outstanding: Option<(i64, Instant)> = None;
            let mut next = clock.now();
            let mut errors = LogLimit::new(Duration::from_secs(5));
            while !shared.stop.load(Ordering::SeqCst) {
                let now = clock.now();
                if video.is_none() && now >= next_create {
                    next_create = now + Duration::from_secs(1);
                    match Go2Video::new(domain, &networks) {
                        Ok(v) => video = Some(v),
                        Err(e) => {
                            if errors.allow(now).is_some() {
                                tracing::error!("Go2 video: {}", semgeonav_core::error::chain(&e));
                            }
                        }
                    }
                }
                if let Some(v) = video.as_mut() {
                    if let Some((id, sent)) = outstanding {
                        if let Some(reply) = v.reply(id) {
                            outstanding = None;
                            frames.reply(reply, clock.now(), clock.utime(), &shared, &tx);
                        } else if now.saturating_duration_since(sent) > REPLY_TIMEOUT {
                            outstanding = None;
                            shared.streams[Stream::Rgb as usize]
                                .dropped
                                .fetch_add(1, Ordering::Relaxed);
                            if errors.allow(now).is_some() {
                                tracing::warn!(
                                    "Go2 video: no reply to GetImageSample within {REPLY_TIMEOUT:?}"
                                );
                            }
                        }
                    }
                    // Discovery data is walked at most 10 times a second.
                    if !matched && now >= next_match_check {
                        next_match_check = now + MATCH_CHECK;
                        if v.service_readers() > 0 {
                            matched = true;
                            tracing::info!("Go2 video service matched");
                        }
                    }
                    if matched && outstanding.is_none() && now >= next {
                        let id = ids.next_id();
                        match v.request(id) {
                            Ok(()) => outstanding = Some((id, now)),
                            Err(e) => tracing::warn!("Go2 video: {e}"),
                        }
                        next = (next + period).max(now);
                    }
                }
                clock.sleep(POLL);
            }
        })
        .map_err(RuntimeError::Thread)?;
    Ok(Some(Go2VideoInput { thread }))
}

/// The replies' conversion and accounting (pure but for the shared state).
struct Frames {
    max_side: usize,
    limit: usize,
    seq: i64,
    logs: (LogLimit, LogLimit),
}

impl Frames {
    fn new(max_side: usize, limit: usize) -> Self {
        Self {
            max_side,
            limit,
            seq: 0,
            logs: (
                LogLimit::new(Duration::from_secs(1)),
                LogLimit::new(Duration::from_secs(1)),
            ),
        }
    }

    /// The RGB message of a reply that arrived at `at` (`utime` on the wall clock).
    fn message(
        &mut self,
        reply: VideoReply,
        utime: i64,
    ) -> Result<crate::msgs::RgbImage, Rejected> {
        let jpeg = match reply {
            VideoReply::Frame(bytes) => bytes,
            VideoReply::Error(code) => {
                return Err(Malformed::Input(InputError::Invalid(format!(
                    "the Go2's video service answered with error {code}"
                )))
                .into());
            }
        };
        if jpeg.len() > self.limit {
            return Err(Malformed::TooLarge {
                size: jpeg.len(),
                limit: self.limit,
            }
            .into());
        }
        self.seq += 1;
        let img = CompressedImage {
            header: Header {
                stamp: Time::from_utime(utime),
                frame_id: "go2_front_camera".into(),
            },
            format: "jpeg".into(),
            data: &jpeg,
        };
        let msg = compressed_rgb_message(&img, self.max_side, self.seq)?;
        convert::check_rgb_message(&msg, self.max_side)?;
        Ok(msg)
    }

    fn reply(
        &mut self,
        reply: VideoReply,
        at: Instant,
        utime: i64,
        shared: &Shared,
        tx: &SyncSender<Event>,
    ) {
        match self.message(reply, utime) {
            Ok(msg) => {
                let msg = Arc::new(msg);
                shared.note_rgb(&msg);
                let pose = *lock(&shared.pose);
                shared.put_rgb(RgbSlot::new(msg, pose, at));
                shared.deliver(Stream::Rgb, at, None, tx);
            }
            Err(why) => shared.streams[Stream::Rgb as usize].rejected(
                STREAM_NAMES[Stream::Rgb as usize],
                &why,
                &mut self.logs,
                at,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg(w: u16, h: u16) -> Vec<u8> {
        let mut out = Vec::new();
        jpeg_encoder::Encoder::new(&mut out, 80)
            .encode(
                &vec![90u8; usize::from(w) * usize::from(h) * 3],
                w,
                h,
                jpeg_encoder::ColorType::Rgb,
            )
            .unwrap();
        out
    }

    #[test]
    fn a_frame_becomes_a_jpeg_rgb_message_and_errors_are_malformed() {
        let mut f = Frames::new(1280, 1 << 20);
        let m = f
            .message(VideoReply::Frame(jpeg(64, 48)), 1_700_000_000_000_000)
            .unwrap();
        assert_eq!((m.width, m.height, m.seq), (64, 48, 1));
        assert_eq!(m.encoding, crate::msgs::RgbImage::ENCODING_JPEG);
        assert_eq!(m.utime, 1_700_000_000_000_000);
        let e = f.message(VideoReply::Error(3203), 0).unwrap_err();
        assert!(e.to_string().contains("error 3203"), "{e}");
        assert!(
            f.message(VideoReply::Frame(b"not an image".to_vec()), 0)
                .is_err()
        );
        assert!(matches!(
            Frames::new(1280, 16).message(VideoReply::Frame(jpeg(8, 8)), 0),
            Err(Rejected::Malformed(Malformed::TooLarge { .. }))
        ));
        assert!(
            Frames::new(32, 1 << 20)
                .message(VideoReply::Frame(jpeg(64, 48)), 0)
                .is_err(),
            "side limit"
        );
    }
}
