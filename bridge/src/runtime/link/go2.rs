//! `[robot] link = "go2"`: the Go2's sport service over DDS, on a thread of its own that
//! sequences each command ([`super::go2_sequencer`]) into sport requests, written only to
//! the robot's matched request readers, with SportModeState and LowState back.

use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use semgeonav_core::control::Command;

use super::go2_sequencer::{Go2Sequencer, SequencerConfig, SportCall};
use super::{Commanded, Delivery, LinkState, RobotLink};
use crate::config::Go2LinkConfig;
use crate::convert;
use crate::process::clock::Clock;
use crate::process::sync::lock;
use crate::runtime::RuntimeError;
use crate::runtime::event::{Event, Input};
use crate::runtime::inputs::{Shared, Stream};
use crate::safety::monitor::reason;
use crate::transport::go2::dds::{Destinations, Peers};
use crate::transport::go2::{
    Go2Dds, Go2Error, LowState, REQUEST_TOPIC, REQUEST_TYPE_NAME, Request, RequestIds,
    SportModeState, resolve_networks,
};

/// The latest command for the Go2 thread, and a wake-up for every new one.
#[derive(Debug, Default)]
struct CommandSlot {
    latest: Mutex<Option<Commanded>>,
    changed: Condvar,
}

/// `[robot] link = "go2"`: the Go2's sport service over DDS.
///
/// Every command period the sequencer's sport calls for the latest command go out over DDS,
/// and SportModeState comes back as odometry (same checks and stream accounting as LCM
/// odometry). Before the robot's request reader is matched nothing is sent (requests are
/// volatile: they would be lost). A new stop wakes the thread at once. A command older than
/// three periods (a stalled geometric loop) counts as a stop. On exit the last command (the
/// exit stop) is sequenced once more, so StopMove is the final request.
pub struct Go2Link {
    slot: Arc<CommandSlot>,
    /// What the link's thread last saw of the sport service.
    delivery: Arc<Mutex<Delivery>>,
    thread: Option<JoinHandle<()>>,
}

impl Go2Link {
    pub(super) fn start(
        cfg: &Go2LinkConfig,
        command_hz: f64,
        realtime_priority: u8,
        shared: Arc<Shared>,
        tx: SyncSender<Event>,
        clock: Arc<dyn Clock>,
    ) -> Result<Self, RuntimeError> {
        // A network that is not on this computer is a configuration error: refuse to start.
        let networks = resolve_networks(&cfg.networks)?;
        let domain = cfg.domain_id;
        let period = Duration::from_secs_f64(1.0 / command_hz);
        let slot = Arc::new(CommandSlot::default());
        let thread_slot = Arc::clone(&slot);
        let delivery = Arc::new(Mutex::new(Delivery::new(
            LinkState::NotDelivering,
            "joining the Go2's DDS domain".into(),
        )));
        let thread_delivery = Arc::clone(&delivery);
        let thread = std::thread::Builder::new()
            .name("go2-link".into())
            .spawn(move || {
                crate::process::realtime::promote("Go2 link", realtime_priority);
                go2_loop(
                    domain,
                    &networks,
                    period,
                    &shared,
                    &tx,
                    (&thread_slot, &thread_delivery),
                    &*clock,
                );
            })
            .map_err(RuntimeError::Thread)?;
        Ok(Self {
            slot,
            delivery,
            thread: Some(thread),
        })
    }
}

impl RobotLink for Go2Link {
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError> {
        *lock(&self.slot.latest) = Some(cmd);
        self.slot.changed.notify_all();
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        lock(&self.delivery).clone()
    }

    fn close(&mut self) {
        self.slot.changed.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What the Go2 link needs of the sport service's transport ([`Go2Dds`] on the robot).
pub(in crate::runtime) trait SportTransport {
    /// Matched request readers, by announced type name (ours: the robot's sport service).
    fn request_readers(&mut self) -> Peers;
    /// Writes one request to `to` (the period's destinations, from [`Self::request_readers`]).
    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error>;
    /// The next SportModeState received, if any.
    fn poll_state(&mut self) -> Option<SportModeState>;
    /// The newest low-level state received since the last call, if any.
    fn poll_low_state(&mut self) -> Option<LowState>;
}

impl SportTransport for Go2Dds {
    fn request_readers(&mut self) -> Peers {
        Go2Dds::request_peers(self)
    }

    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error> {
        Go2Dds::send_to(self, request, to)
    }

    fn poll_state(&mut self) -> Option<SportModeState> {
        Go2Dds::poll_state(self)
    }

    fn poll_low_state(&mut self) -> Option<LowState> {
        Go2Dds::poll_low_state(self)
    }
}

/// A transport whose every request written is also logged (`link_request_t`).
pub(super) struct LoggedRequests<'a> {
    pub(super) inner: &'a mut dyn SportTransport,
    pub(super) log: &'a crate::runtime::journal::InputLog,
}

impl SportTransport for LoggedRequests<'_> {
    fn request_readers(&mut self) -> Peers {
        self.inner.request_readers()
    }

    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error> {
        let sent = self.inner.send(request, to);
        if sent.is_ok() {
            self.log.link_request(crate::msgs::LinkRequest {
                utime: crate::process::clock::utime_now(),
                link: "go2".into(),
                id: request.header.identity.id,
                api_id: request.header.identity.api_id,
                parameter: request.parameter.clone(),
                ..Default::default()
            });
        }
        sent
    }

    fn poll_state(&mut self) -> Option<SportModeState> {
        self.inner.poll_state()
    }

    fn poll_low_state(&mut self) -> Option<LowState> {
        self.inner.poll_low_state()
    }
}

/// One period of the Go2 link: the sequencer's calls for the latest command, and the robot's
/// states back as odometry. Pure but for the transport, on the injected clock.
pub(in crate::runtime) struct Go2Cycle {
    start: Instant,
    period: Duration,
    matched: bool,
    ids: RequestIds,
    seq: Go2Sequencer,
    /// The stop reasons of the command last acted on.
    last_reasons: u32,
    /// What the last period saw of the sport service.
    delivery: Delivery,
}

impl Go2Cycle {
    pub(in crate::runtime) fn new(start: Instant, period: Duration) -> Self {
        Self {
            start,
            period,
            matched: false,
            ids: RequestIds::new(),
            seq: Go2Sequencer::new(SequencerConfig::default()),
            last_reasons: reason::SHUTDOWN,
            delivery: Delivery::new(
                LinkState::NotDelivering,
                "waiting for the Go2's sport service".into(),
            ),
        }
    }

    /// What the last period saw of the sport service.
    pub(in crate::runtime) fn delivery(&self) -> &Delivery {
        &self.delivery
    }

    /// Acts at `now` on `latest` (none yet: a stop); with `stopping`, the last request is an
    /// explicit stop.
    pub(in crate::runtime) fn run(
        &mut self,
        transport: &mut dyn SportTransport,
        now: Instant,
        latest: Option<Commanded>,
        stopping: bool,
        shared: &Shared,
        tx: &SyncSender<Event>,
    ) {
        let peers = transport.request_readers();
        // Looked up once a period: every request of the period goes there.
        let to = peers.destinations();
        self.delivery = Delivery::dds(&peers, "sport service", REQUEST_TOPIC, REQUEST_TYPE_NAME);
        match (self.matched, self.delivery.state != LinkState::Delivering) {
            (false, false) => {
                self.matched = true;
                tracing::info!("Go2 sport service matched");
            }
            (true, true) => {
                // Gone (the robot rebooted, the cable came out): requests written now reach
                // nobody, and a robot that comes back is stood up again before it moves.
                self.matched = false;
                self.seq = Go2Sequencer::new(SequencerConfig::default());
                tracing::warn!("Go2 sport service lost: {}", self.delivery.detail);
            }
            _ => {}
        }
        let latest = latest.unwrap_or(Commanded {
            command: Command::STOP,
            reasons: reason::SHUTDOWN,
            at: now,
        });
        let mut reasons = latest.reasons;
        self.last_reasons = reasons;
        if now.saturating_duration_since(latest.at) > self.period * 3 {
            reasons |= reason::ROBOT_LINK;
        }
        let t = now.saturating_duration_since(self.start).as_secs_f64();
        if self.matched {
            let mut calls = self.seq.step(t, latest.command, reasons);
            let estop = reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0;
            if stopping && !estop && !calls.contains(&SportCall::StopMove) {
                // The last request on exit is always an explicit stop.
                calls.push(SportCall::StopMove);
            }
            for call in calls {
                match call
                    .request(self.ids.next_id())
                    .and_then(|r| transport.send(&r, &to))
                {
                    Ok(()) => shared.link.good(now),
                    Err(e) => {
                        shared.link.malformed.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!(
                            "Go2 request {call:?}: {}",
                            semgeonav_core::error::chain(&e)
                        );
                    }
                }
            }
        }
        while let Some(state) = transport.poll_state() {
            self.seq.observe(t, state.mode);
            let Ok(pose) = convert::sport_state_pose(&state) else {
                shared.streams[Stream::State as usize]
                    .malformed
                    .fetch_add(1, Ordering::Relaxed);
                continue;
            };
            if shared.noting() {
                shared.note_state(&convert::sport_state_message(
                    &state,
                    crate::process::clock::utime_now(),
                ));
            }
            *lock(&shared.pose) = Some(pose);
            shared.deliver(Stream::State, now, Some(Input::State(pose, now).into()), tx);
        }
        if let Some(low) = transport.poll_low_state() {
            // Newest only: the Go2 publishes it at 500 Hz. A full queue drops it (the next
            // period brings another).
            let health = crate::safety::robot_health::Health::from_low_state(&low);
            let _ = tx.try_send(Input::Health(health, now).into());
        }
    }

    /// Whether a new stop in `reasons` must go out before the next period.
    fn stop_is_new(&self, reasons: u32) -> bool {
        self.matched && reasons != self.last_reasons && reasons != 0
    }
}

#[allow(clippy::too_many_arguments)]
fn go2_loop(
    domain: u16,
    networks: &[std::net::IpAddr],
    period: Duration,
    shared: &Shared,
    tx: &SyncSender<Event>,
    (slot, delivery): (&CommandSlot, &Mutex<Delivery>),
    clock: &dyn Clock,
) {
    let start = clock.now();
    let mut dds: Option<Go2Dds> = None;
    let mut cycle = Go2Cycle::new(start, period);
    let mut next = start;
    let mut last_error: Option<Instant> = None;
    let mut next_create = start;
    loop {
        let stopping = shared.stop.load(Ordering::SeqCst);
        let now = clock.now();
        if dds.is_none() && now >= next_create {
            // A failed participant is retried once a second, not every period.
            next_create = now + Duration::from_secs(1);
            match Go2Dds::new(domain, networks) {
                Ok(d) => dds = Some(d),
                Err(e) => {
                    *lock(delivery) = Delivery::new(
                        LinkState::NotDelivering,
                        format!(
                            "cannot join the Go2's DDS domain: {}",
                            semgeonav_core::error::chain(&e)
                        ),
                    );
                    if last_error
                        .is_none_or(|t| now.saturating_duration_since(t) > Duration::from_secs(5))
                    {
                        tracing::error!("Go2 DDS link: {}", semgeonav_core::error::chain(&e));
                        last_error = Some(now);
                    }
                }
            }
        }
        if let Some(d) = dds.as_mut() {
            let latest = *lock(&slot.latest);
            let now = clock.now();
            match &shared.log {
                // Every request written goes into the field log too.
                Some(log) => cycle.run(
                    &mut LoggedRequests { inner: d, log },
                    now,
                    latest,
                    stopping,
                    shared,
                    tx,
                ),
                None => cycle.run(d, now, latest, stopping, shared, tx),
            }
            let seen = cycle.delivery();
            let mut guard = lock(delivery);
            if *guard != *seen {
                guard.clone_from(seen);
            }
        }
        if stopping {
            break;
        }
        next += period;
        let now = clock.now();
        if next <= now {
            next = now;
            continue;
        }
        // Sleep to the next period, but wake for a new stop reason: a stop goes out as soon
        // as the geometric loop decides it, not a period later.
        let mut guard = lock(&slot.latest);
        loop {
            let now = clock.now();
            if now >= next || shared.stop.load(Ordering::SeqCst) {
                break;
            }
            let reasons = guard.as_ref().map_or(reason::SHUTDOWN, |c| c.reasons);
            if cycle.stop_is_new(reasons) {
                next = now;
                break;
            }
            guard = match slot.changed.wait_timeout(guard, next - now) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
    }
}
