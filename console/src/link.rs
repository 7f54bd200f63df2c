//! The console's I/O threads, which all feed one channel of [`Event`]s to the UI thread:
//!
//! - telemetry: a handler on the LCM bus thread ([`telemetry_subscription`]) decodes every
//!   `telemetry_t` packet there and passes it on with its receive time (malformed packets are
//!   passed on as such, to be counted);
//! - input: [`spawn_input`] reads the terminal's key and resize events;
//! - tick: [`spawn_tick`] sends a tick every period (and a [`Event::Signal`] once the quit
//!   flag set by a signal handler is up).
//!
//! Going out, [`Outbox`] hands each [`Effect`] to a sender thread that signs it with the
//! operator key ([`semgeonav_bridge::safety::auth`]: the bridge obeys START and goals only when
//! signed), encodes and publishes it, so the UI thread never waits on a socket or a hash: a
//! slow or failing send is reported back as [`Event::LinkError`].
//!
//! Channels: the bridge configuration's `lcm.channels.telemetry`, `.goal` and `.operator`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use semgeonav_bridge::config::Channels;
use semgeonav_bridge::msgs::{CodecError, LcmMessage, Telemetry};
use semgeonav_bridge::process::clock::utime_now;
use semgeonav_bridge::safety::auth::{Signed, Signer};
use semgeonav_bridge::transport::lcm::{Publisher, Subscription};
use thiserror::Error;

use crate::app::{Effect, Event};

/// An I/O thread could not be started.
#[derive(Debug, Error)]
#[error("cannot start the {name} thread: {source}")]
pub struct SpawnError {
    /// The thread.
    pub name: &'static str,
    /// Why.
    pub source: std::io::Error,
}

fn spawn(
    name: &'static str,
    body: impl FnOnce() + Send + 'static,
) -> Result<JoinHandle<()>, SpawnError> {
    std::thread::Builder::new()
        .name(format!("console-{name}"))
        .spawn(body)
        .map_err(|source| SpawnError { name, source })
}

/// The subscription that turns telemetry packets on `channel` into events.
pub fn telemetry_subscription(channel: &str, events: Sender<Event>) -> Subscription {
    Subscription::new(channel, move |bytes: &[u8], at: Instant| {
        let event = match Telemetry::decode(bytes) {
            Ok(msg) => Event::Telemetry(Box::new(msg), at),
            Err(e) => Event::Malformed(e.to_string()),
        };
        // A closed channel means the console is exiting.
        let _ = events.send(event);
    })
}

/// Sends [`Effect`]s from a thread of its own.
#[derive(Debug)]
pub struct Outbox {
    tx: Sender<Effect>,
}

impl Outbox {
    /// Starts the sender thread: it signs each effect with `signer` (`None`: no operator key,
    /// sent unsigned, so the bridge obeys only STOP and E-STOP), encodes it and publishes it
    /// with `publisher` on the goal or operator channel of `channels`; errors come back on
    /// `events`. Each send is signed afresh (time and counter), re-sends included. The
    /// thread ends when the outbox is dropped.
    pub fn start(
        publisher: Publisher,
        channels: &Channels,
        mut signer: Option<Signer>,
        events: Sender<Event>,
    ) -> Result<(Self, JoinHandle<()>), SpawnError> {
        let (tx, rx) = mpsc::channel::<Effect>();
        let goal = channels.goal.clone();
        let operator = channels.operator.clone();
        let thread = spawn("send", move || {
            for effect in rx {
                let now = utime_now();
                let (channel, bytes) = match &effect {
                    Effect::Operator(m) => {
                        (&operator, sign(&mut signer, &operator, &mut m.clone(), now))
                    }
                    Effect::Goal(m) => (&goal, sign(&mut signer, &goal, &mut (**m).clone(), now)),
                };
                let result = match bytes {
                    Ok(bytes) => publisher
                        .publish(channel, bytes)
                        .map_err(|e| format!("cannot publish on {channel}: {e}")),
                    Err(e) => Err(format!("cannot encode for {channel}: {e}")),
                };
                if let Err(why) = result {
                    let _ = events.send(Event::LinkError(why));
                }
            }
        })?;
        Ok((Self { tx }, thread))
    }

    /// Queues `effect`; never blocks. False when the sender thread is gone.
    pub fn send(&self, effect: Effect) -> bool {
        self.tx.send(effect).is_ok()
    }
}

/// `msg` signed for `channel` at `now` (µs), or encoded as it is without a signer.
fn sign<T: Signed>(
    signer: &mut Option<Signer>,
    channel: &str,
    msg: &mut T,
    now: i64,
) -> Result<Vec<u8>, CodecError> {
    match signer {
        Some(s) => s.sign(channel, msg, now),
        None => msg.encode(),
    }
}

/// Reads terminal events until `stop` is set or the channel closes; a terminal that can no
/// longer be read (a closed SSH session) ends the console with [`Event::Signal`].
pub fn spawn_input(
    events: Sender<Event>,
    stop: Arc<AtomicBool>,
) -> Result<JoinHandle<()>, SpawnError> {
    use crossterm::event::{self, Event as Term};
    spawn("input", move || {
        while !stop.load(Ordering::SeqCst) {
            let read = match event::poll(Duration::from_millis(100)) {
                Ok(false) => continue,
                Ok(true) => event::read(),
                Err(e) => Err(e),
            };
            let event = match read {
                Ok(Term::Key(key)) => Event::Key(key),
                Ok(Term::Resize(..)) => Event::Resize,
                Ok(_) => continue,
                Err(_) => {
                    // The terminal is gone (the SSH session closed): without input the
                    // console is no use, so it quits; the bridge keeps its own state.
                    let _ = events.send(Event::Signal);
                    return;
                }
            };
            if events.send(event).is_err() {
                return;
            }
        }
    })
}

/// Sends [`Event::Tick`] every `period` until the channel closes, and [`Event::Signal`]
/// once `signal` is set.
pub fn spawn_tick(
    events: Sender<Event>,
    period: Duration,
    signal: Arc<AtomicBool>,
) -> Result<JoinHandle<()>, SpawnError> {
    spawn("tick", move || {
        let step = period.min(Duration::from_millis(50));
        let mut last = Instant::now();
        loop {
            std::thread::sleep(step);
            if signal.swap(false, Ordering::SeqCst) && events.send(Event::Signal).is_err() {
                return;
            }
            if last.elapsed() >= period {
                last = Instant::now();
                if events.send(Event::Tick).is_err() {
                    return;
                }
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use semgeonav_bridge::msgs::{GoalSelection, OperatorCommand};
    use semgeonav_bridge::safety::auth::{OperatorKey, Verifier};

    #[test]
    fn effects_go_out_encoded_on_their_channels() {
        let (publisher, out) = Publisher::in_memory();
        let (tx, _rx) = mpsc::channel();
        let channels = Channels::default();
        let key = OperatorKey::from_bytes([3; semgeonav_bridge::safety::auth::KEY_LEN]);
        let signer = Signer::new(key.clone());
        let (outbox, thread) = Outbox::start(publisher, &channels, Some(signer), tx).unwrap();
        let cmd = OperatorCommand {
            utime: 5,
            command: OperatorCommand::START,
            source: "console@test".into(),
            ..OperatorCommand::default()
        };
        assert!(outbox.send(Effect::Operator(cmd.clone())));
        let goal = GoalSelection {
            goal_id: 9,
            name: "goal.png".into(),
            source: "console@test".into(),
            ..GoalSelection::default()
        };
        assert!(outbox.send(Effect::Goal(Arc::new(goal.clone()))));
        // The same goal again (a re-send): signed afresh.
        assert!(outbox.send(Effect::Goal(Arc::new(goal.clone()))));
        // What the bridge's verifier accepts.
        let mut verifier = Verifier::new(key, 5.0);
        let a = out.recv_timeout(Duration::from_secs(5)).unwrap();
        assert_eq!(a.channel, channels.operator);
        let got = OperatorCommand::decode(&a.bytes).unwrap();
        assert_eq!(
            (got.command, got.source.as_str()),
            (cmd.command, "console@test")
        );
        verifier
            .verify(&channels.operator, &a.bytes, &got, utime_now())
            .unwrap();
        for _ in 0..2 {
            let b = out.recv_timeout(Duration::from_secs(5)).unwrap();
            assert_eq!(b.channel, channels.goal);
            let g = GoalSelection::decode(&b.bytes).unwrap();
            assert_eq!(g.goal_id, 9);
            verifier
                .verify(&channels.goal, &b.bytes, &g, utime_now())
                .unwrap();
        }
        drop(outbox);
        thread.join().unwrap();
    }

    #[test]
    fn telemetry_packets_become_events() {
        let (tx, rx) = mpsc::channel();
        let mut sub = telemetry_subscription("T", tx);
        let msg = Telemetry {
            seq: 7,
            ..Telemetry::default()
        };
        let at = Instant::now();
        (sub.handler)(&msg.encode().unwrap(), at);
        (sub.handler)(b"garbage", at);
        match rx.recv_timeout(Duration::from_secs(1)).unwrap() {
            Event::Telemetry(m, t) => {
                assert_eq!(m.seq, 7);
                assert_eq!(t, at);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            rx.recv_timeout(Duration::from_secs(1)).unwrap(),
            Event::Malformed(_)
        ));
    }

    #[test]
    fn ticks_and_signals_arrive() {
        let (tx, rx) = mpsc::channel();
        let signal = Arc::new(AtomicBool::new(false));
        let _t = spawn_tick(tx, Duration::from_millis(20), Arc::clone(&signal)).unwrap();
        assert!(matches!(
            rx.recv_timeout(Duration::from_secs(5)).unwrap(),
            Event::Tick
        ));
        signal.store(true, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left).unwrap() {
                Event::Signal => break,
                Event::Tick => continue,
                other => panic!("{other:?}"),
            }
        }
    }
}
