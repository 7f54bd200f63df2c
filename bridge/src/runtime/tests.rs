//! The runtime's loops on a manual clock: every input goes in through the bus handlers, the
//! loops are woken exactly when their threads would wake, and the commands are read from an
//! in-memory publisher with the time they went out. No test sleeps.

use std::sync::Mutex;
use std::sync::mpsc::Receiver;
use std::time::Duration;

use semgeonav_core::Vec2;
use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics};
use semgeonav_core::planner::Trajectory;
use semgeonav_core::semantic::source::{Observation, SourceError};

use super::*;
use crate::config::LinkKind;
use crate::convert;
use crate::msgs::LcmMessage;
use crate::process::clock::ManualClock;
use crate::process::sync::lock;
use crate::safety::auth::{OperatorKey, Signer, Verifier};
use crate::safety::monitor::reason;
use crate::transport::estop::{EstopEvent, Trip};
use crate::transport::lcm::Outgoing;
use event::Input;

/// Eight straight candidates, no RGB needed.
struct Straight;

impl CandidateSource for Straight {
    fn name(&self) -> &str {
        "straight"
    }
    fn needs_rgb(&self) -> bool {
        false
    }
    fn reset(&mut self, _seed: u64) {}
    fn propose(&mut self, _obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        Ok((0..8)
            .map(|k| {
                (1..=8)
                    .map(|j| Vec2::new(0.2 * j as f64, 0.01 * (k as f64 - 3.5)))
                    .collect()
            })
            .collect())
    }
}

const FRAME: Duration = Duration::from_micros(33_333);

/// The operator key of the test runtimes.
const KEY: OperatorKey = OperatorKey::from_bytes([0x5a; crate::safety::auth::KEY_LEN]);

/// The small depth camera of the test frames.
const TEST_CAMERA: Intrinsics = semgeonav_hil::sim::render::SMALL_CAMERA;

/// The runtime's loops, stepped by hand on a manual clock.
struct Harness {
    clock: ManualClock,
    cfg: BridgeConfig,
    subs: Vec<Subscription>,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
    rx: Receiver<Event>,
    loops: Loops,
    hooks: Hooks,
    out: Receiver<Outgoing>,
    /// Everything published so far, with the clock's time when it went out.
    sent: Vec<(Outgoing, Duration)>,
    semantic_next: Instant,
    /// When the geometric loop's thread wakes next (without an event).
    geometric_next: Instant,
    seq: i64,
    /// The operator's signer (the console's side).
    signer: Signer,
}

impl Harness {
    fn new(require_start: bool) -> Self {
        let mut cfg = BridgeConfig::default();
        cfg.runtime.require_start = require_start;
        Self::with(cfg)
    }

    fn with(cfg: BridgeConfig) -> Self {
        Self::with_source(cfg, Box::new(Straight))
    }

    fn with_source(mut cfg: BridgeConfig, source: Box<dyn CandidateSource + Send>) -> Self {
        // The configured camera is the one the test frames come from.
        cfg.planner.camera.intrinsics = TEST_CAMERA;
        let clock = ManualClock::new(1_700_000_000_000_000);
        let rt = Runtime::with_clock(cfg.clone(), source, KEY, Arc::new(clock.clone())).unwrap();
        let subs = rt.subscriptions();
        let (publisher, out) = Publisher::in_memory();
        let Runtime {
            source,
            shared,
            tx,
            rx,
            clock: dyn_clock,
            epoch,
            ..
        } = rt;
        let mut loops =
            Runtime::loops(&cfg, source, publisher, &shared, &tx, &dyn_clock, epoch).unwrap();
        let mut hooks = Hooks::default();
        loops.geometric.begin(&mut hooks).unwrap();
        let semantic_next = clock.now();
        let mut h = Self {
            clock,
            cfg,
            subs,
            shared,
            tx,
            rx,
            loops,
            hooks,
            out,
            sent: Vec::new(),
            semantic_next,
            geometric_next: semantic_next,
            seq: 0,
            signer: Signer::new(KEY),
        };
        h.collect();
        h
    }

    fn now(&self) -> Duration {
        self.clock.elapsed()
    }

    fn collect(&mut self) {
        let t = self.now();
        self.sent.extend(self.out.try_iter().map(|o| (o, t)));
    }

    fn feed(&mut self, channel: &str, bytes: &[u8]) {
        let at = self.clock.now();
        let sub = self.subs.iter_mut().find(|s| s.channel == channel).unwrap();
        (sub.handler)(bytes, at);
    }

    /// What both loops' threads would do at the current time.
    fn pump(&mut self) {
        if self.clock.now() >= self.semantic_next {
            self.semantic_next = self.loops.semantic.poll();
        }
        let batch: Vec<Event> = self.rx.try_iter().collect();
        self.step(batch);
    }

    /// One step of the geometric loop; its thread then sleeps until its next wake-up.
    fn step(&mut self, batch: Vec<Event>) {
        self.loops.geometric.step(batch, &mut self.hooks).unwrap();
        self.geometric_next = self.loops.geometric.next_wake(self.clock.now());
        self.collect();
    }

    /// What the threads would do at a wake-up at the current time: the semantic loop if it is
    /// due; the geometric loop if its timer is due or its queue has events (a semantic wake-up
    /// alone does not wake it).
    fn wake(&mut self) {
        let now = self.clock.now();
        if now >= self.semantic_next {
            self.semantic_next = self.loops.semantic.poll();
        }
        let batch: Vec<Event> = self.rx.try_iter().collect();
        if !batch.is_empty() || self.geometric_next <= now {
            self.step(batch);
        }
        self.collect();
    }

    /// Moves the clock to `until` (since the start), waking the loops at every instant their
    /// threads would wake on the way.
    fn run_until(&mut self, until: Duration) {
        loop {
            let now = self.clock.now();
            let wake = self.geometric_next.min(self.semantic_next).max(now);
            let wake_at = wake - self.clock.start();
            if wake_at > until {
                break;
            }
            self.clock.set_elapsed(wake_at);
            self.wake();
            if wake == now
                && self.clock.now() == now
                && self.geometric_next <= now
                && self.semantic_next <= now
            {
                // Due now and done: the next wake-up is later.
                break;
            }
        }
        self.clock.set_elapsed(until);
        self.pump();
    }

    /// One depth frame (a far wall, 8 m: no obstacle in range) and one odometry state; the
    /// frame's capture time.
    fn frame(&mut self) -> i64 {
        self.frame_at(8000)
    }

    /// One frame of a wall `depth_mm` ahead (sloping 1 mm per column, as no real wall is
    /// flat to the millimetre, so the depth check finds it plausible), and one odometry
    /// state; 0 gives an all-zero frame (a covered camera).
    fn frame_at(&mut self, depth_mm: u16) -> i64 {
        let state = msgs::RobotState::default().encode().unwrap();
        let ch = self.cfg.lcm.channels.state.clone();
        self.feed(&ch, &state);
        self.seq += 1;
        let intr = TEST_CAMERA;
        let utime = 1_000_000 + self.seq * 33_333;
        let depth = (0..80 * 60)
            .map(|i| {
                if depth_mm == 0 {
                    0
                } else {
                    depth_mm + (i % 80) as u16
                }
            })
            .collect();
        let frame = DepthFrame::new(depth, intr, CameraMount::default(), 0.0).unwrap();
        let bytes = convert::depth_message(&frame, utime, self.seq)
            .encode()
            .unwrap();
        let ch = self.cfg.lcm.channels.depth.clone();
        self.feed(&ch, &bytes);
        self.pump();
        utime
    }

    /// One depth frame at exactly `depth_mm` everywhere (no odometry): a stuck image.
    fn feed_flat_frame(&mut self, depth_mm: u16) {
        self.seq += 1;
        let intr = TEST_CAMERA;
        let frame =
            DepthFrame::new(vec![depth_mm; 80 * 60], intr, CameraMount::default(), 0.0).unwrap();
        let bytes = convert::depth_message(&frame, 1_000_000 + self.seq * 33_333, self.seq)
            .encode()
            .unwrap();
        let ch = self.cfg.lcm.channels.depth.clone();
        self.feed(&ch, &bytes);
        self.pump();
    }

    /// 30 Hz frames for `secs`; the last frame's capture time.
    fn run_frames(&mut self, secs: f64) -> i64 {
        let end = self.now() + Duration::from_secs_f64(secs);
        let mut last = 0;
        while self.now() + FRAME <= end {
            let next = self.now() + FRAME;
            self.run_until(next);
            last = self.frame();
        }
        last
    }

    /// An operator command, signed with the operator key.
    fn operator(&mut self, command: i8) {
        let bytes = self.signed_operator(command, "test");
        let ch = self.cfg.lcm.channels.operator.clone();
        self.feed(&ch, &bytes);
    }

    /// The packet of an operator command from `source`, signed now with the operator key.
    fn signed_operator(&mut self, command: i8, source: &str) -> Vec<u8> {
        let mut msg = msgs::OperatorCommand {
            command,
            source: source.into(),
            ..Default::default()
        };
        let ch = self.cfg.lcm.channels.operator.clone();
        self.signer.sign(&ch, &mut msg, self.clock.utime()).unwrap()
    }

    /// An operator command without a signature, from someone else on the bus.
    fn unsigned_operator(&mut self, command: i8) {
        let msg = msgs::OperatorCommand {
            utime: self.clock.utime(),
            command,
            source: "intruder".into(),
            counter: i64::MAX,
            ..Default::default()
        };
        let ch = self.cfg.lcm.channels.operator.clone();
        self.feed(&ch, &msg.encode().unwrap());
    }

    /// `goal`, signed now with the operator key.
    fn signed_goal(&mut self, mut goal: msgs::GoalSelection) -> Vec<u8> {
        let ch = self.cfg.lcm.channels.goal.clone();
        self.signer
            .sign(&ch, &mut goal, self.clock.utime())
            .unwrap()
    }

    fn refused(&self, stream: Stream) -> u64 {
        self.shared.streams[stream as usize]
            .refused
            .load(Ordering::Relaxed)
    }

    /// The velocity commands sent since the last call, with when they went out.
    fn commands(&mut self) -> Vec<(msgs::VelocityCommand, Duration)> {
        let ch = self.cfg.lcm.channels.command.clone();
        std::mem::take(&mut self.sent)
            .into_iter()
            .filter(|(o, _)| o.channel == ch)
            .map(|(o, t)| (msgs::VelocityCommand::decode(&o.bytes).unwrap(), t))
            .collect()
    }

    fn moving(cmds: &[(msgs::VelocityCommand, Duration)]) -> bool {
        cmds.iter().any(|(c, _)| !c.stop && c.v > 0.05)
    }

    fn finish(mut self) -> RunSummary {
        self.loops.geometric.finish(&mut self.hooks).unwrap();
        self.collect();
        self.loops.geometric.summary()
    }
}

#[test]
fn stale_depth_stops_exactly_at_the_deadline_and_recovery_waits_for_a_fresh_plan() {
    let mut h = Harness::new(false);
    h.run_frames(1.5);
    assert!(Harness::moving(&h.commands()), "moving before the stall");
    let last_frame = h.now();
    h.run_until(last_frame + Duration::from_millis(600));
    let stalled = h.commands();
    let deadline = last_frame + Duration::from_secs_f64(h.cfg.safety.depth_timeout_s);
    // Re-sends at the command rate keep going until the deadline, then the stop goes out
    // the moment the loop wakes just past it.
    assert!(
        stalled
            .iter()
            .filter(|(_, t)| *t < deadline)
            .all(|(c, _)| !c.stop),
        "{stalled:?}"
    );
    let (first_stop, at) = stalled.iter().find(|(c, _)| c.stop).unwrap();
    assert!(first_stop.stop_reasons as u32 & reason::DEPTH_STALE != 0);
    let late = at.as_secs_f64() - deadline.as_secs_f64();
    assert!(
        (late - geometric::DEADLINE_MARGIN.as_secs_f64()).abs() < 2e-6,
        "the stop went out {late} s after the deadline"
    );
    // Between frames the command is re-sent at exactly runtime.command_hz.
    let before: Vec<Duration> = stalled
        .iter()
        .filter(|(_, t)| *t < deadline)
        .map(|(_, t)| *t)
        .collect();
    let period = 1.0 / h.cfg.runtime.command_hz;
    for pair in before.windows(2) {
        let gap = (pair[1] - pair[0]).as_secs_f64();
        assert!((gap - period).abs() < 1e-6, "re-send gap {gap}");
    }
    // Depth returns: no command planned before the stall goes out again; the first moving
    // command is planned on a frame sent after the stall.
    let first_fresh = h.frame();
    h.run_frames(0.5);
    let first_moving = h
        .commands()
        .into_iter()
        .find(|(c, _)| !c.stop && (c.v != 0.0 || c.w != 0.0))
        .map(|(c, _)| c)
        .expect("moving again");
    assert!(first_moving.depth_utime >= first_fresh, "{first_moving:?}");
    let summary = h.finish();
    assert_eq!(summary.stop_count, 1);
    assert_eq!(summary.stops[0], "depth stale");
}

/// Straight candidates for `good` cycles, then errors.
struct Failing {
    good: usize,
}

impl CandidateSource for Failing {
    fn name(&self) -> &str {
        "failing"
    }
    fn needs_rgb(&self) -> bool {
        false
    }
    fn reset(&mut self, _seed: u64) {}
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        if self.good == 0 {
            return Err(SourceError::MissingInput {
                source_name: "failing",
                input: "a working model",
            });
        }
        self.good -= 1;
        Straight.propose(obs)
    }
}

#[test]
fn candidates_go_stale_exactly_at_their_deadline() {
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    // 8 good cycles at 4 Hz, then errors; the depth and odometry keep coming.
    let mut h = Harness::with_source(cfg, Box::new(Failing { good: 8 }));
    h.run_frames(4.0);
    let cmds = h.commands();
    assert!(Harness::moving(&cmds));
    // No odometry before the first frame: the first good cycle is at 0.25 s, the 8th at 2 s.
    let last_good = Duration::from_secs(2);
    let deadline = last_good + Duration::from_secs_f64(h.cfg.safety.candidates_timeout_s);
    let moved = cmds.iter().position(|(c, _)| !c.stop).expect("moving");
    let (stop, at) = cmds[moved..].iter().find(|(c, _)| c.stop).expect("stopped");
    assert_eq!(
        stop.stop_reasons as u32,
        reason::CANDIDATES_STALE,
        "{stop:?}"
    );
    let late = at.as_secs_f64() - deadline.as_secs_f64();
    assert!(
        (late - geometric::DEADLINE_MARGIN.as_secs_f64()).abs() < 2e-6,
        "stopped {late} s after the deadline"
    );
    assert!(
        cmds[moved..]
            .iter()
            .filter(|(_, t)| *t < deadline)
            .all(|(c, _)| !c.stop),
        "running until the deadline"
    );
    let summary = h.finish();
    assert_eq!(summary.stops, ["candidates stale"]);
}

#[test]
fn estop_goes_out_with_the_next_command_and_latches_until_start() {
    let mut h = Harness::new(true);
    h.run_frames(0.5);
    assert!(h.commands().iter().all(|(c, _)| c.stop), "not started");
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    h.operator(msgs::OperatorCommand::ESTOP);
    h.pump();
    // The first command after the e-stop arrived is a stop that names it.
    let cmds = h.commands();
    let (first, _) = cmds.first().expect("a command at once");
    assert!(
        first.stop && first.stop_reasons as u32 & reason::ESTOP != 0,
        "{first:?}"
    );
    h.run_frames(0.5);
    assert!(h.commands().iter().all(|(c, _)| c.stop), "latched");
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()), "re-armed");
    let summary = h.finish();
    assert_eq!(summary.malformed, [0; 6]);
}

#[test]
fn the_serial_estop_stops_latches_and_rearms_only_while_healthy() {
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    cfg.estop.enabled = true;
    let mut h = Harness::with(cfg);
    h.run_frames(0.6);
    let before = h.commands();
    assert!(
        before.iter().all(|(c, _)| c.stop),
        "no motion before the first heartbeat"
    );
    assert!(
        before
            .iter()
            .any(|(c, _)| c.stop_reasons as u32 & reason::SERIAL_ESTOP != 0)
    );
    // The heartbeat arrives: the unhealthy start is not a latched trip.
    h.shared
        .serial_estop(EstopEvent::Healthy(true), &h.tx.clone());
    h.run_frames(1.2);
    assert!(Harness::moving(&h.commands()), "moving");
    // A trip stops the very next command.
    h.shared
        .serial_estop(EstopEvent::Tripped(Trip::HeartbeatLost), &h.tx.clone());
    h.shared
        .serial_estop(EstopEvent::Healthy(false), &h.tx.clone());
    h.pump();
    let cmds = h.commands();
    let (first, _) = cmds.first().expect("a command at once");
    assert!(first.stop && first.stop_reasons as u32 & reason::SERIAL_ESTOP != 0);
    // START while unhealthy does not re-arm.
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(0.3);
    assert!(
        h.commands().iter().all(|(c, _)| c.stop),
        "not re-armed while unhealthy"
    );
    // Healthy again, but the trip is latched until START.
    h.shared
        .serial_estop(EstopEvent::Healthy(true), &h.tx.clone());
    h.run_frames(0.6);
    assert!(h.commands().iter().all(|(c, _)| c.stop), "latched");
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()), "re-armed");
    h.finish();
}

#[test]
fn the_rc_command_link_mirrors_every_command_as_sticks() {
    let mut cfg = BridgeConfig::default();
    cfg.robot.link = LinkKind::RcCommand;
    cfg.robot.rc_command.forward_scale_mps = 0.8;
    cfg.robot.rc_command.yaw_scale_rps = 2.0;
    cfg.runtime.require_start = false;
    let mut h = Harness::with(cfg.clone());
    h.run_frames(1.5);
    let summary_sent = {
        let mut hh = h;
        hh.loops.geometric.finish(&mut hh.hooks).unwrap();
        hh.collect();
        hh.sent
    };
    let (command, rc) = (&cfg.lcm.channels.command, &cfg.robot.rc_command.channel);
    let out: Vec<Outgoing> = summary_sent
        .into_iter()
        .map(|(o, _)| o)
        .filter(|o| o.channel == *command || o.channel == *rc)
        .collect();
    // Each velocity command is followed by its rc_command_lcmt.
    assert!(out.len() > 40, "{}", out.len());
    assert_eq!(out.len() % 2, 0);
    let mut moving = 0;
    for pair in out.chunks(2) {
        assert_eq!((&pair[0].channel, &pair[1].channel), (command, rc));
        let c = msgs::VelocityCommand::decode(&pair[0].bytes).unwrap();
        let r = msgs::RcCommand::decode(&pair[1].bytes).unwrap();
        assert_eq!(r, msgs::RcCommand::velocity(c.v, c.w, 0.8, 2.0));
        assert!((f64::from(r.left_stick[1]) * 0.8 - c.v).abs() < 1e-6);
        assert!((-f64::from(r.right_stick[0]) * 2.0 - c.w).abs() < 1e-6);
        moving += usize::from(c.v > 0.05);
    }
    assert!(moving > 10, "the robot was driven: {moving}");
    // The exit stops are released sticks.
    let last = msgs::RcCommand::decode(&out[out.len() - 1].bytes).unwrap();
    assert_eq!(last, msgs::RcCommand::default());
}

#[test]
fn telemetry_goes_out_at_its_rate_and_at_every_change_of_the_stop_reasons() {
    let mut h = Harness::new(true);
    h.run_frames(2.0);
    let ch = h.cfg.lcm.channels.telemetry.clone();
    // From 0.5 s on the stop reasons no longer change (streams up, not started).
    let times: Vec<Duration> = h
        .sent
        .iter()
        .filter(|(o, t)| o.channel == ch && *t >= Duration::from_millis(500))
        .map(|(_, t)| *t)
        .collect();
    assert_eq!(times.len(), 15, "{times:?}");
    let period = 1.0 / h.cfg.runtime.telemetry_hz;
    // Stopped throughout (not started): only the rate, exactly.
    for pair in times.windows(2) {
        let gap = (pair[1] - pair[0]).as_secs_f64();
        assert!((gap - period).abs() < 1e-6, "gap {gap}: {times:?}");
    }
    h.sent.clear();
    h.operator(msgs::OperatorCommand::START);
    h.pump();
    let at_once = h.sent.iter().filter(|(o, _)| o.channel == ch).count();
    assert!(at_once >= 1, "telemetry at the change to running");
}

#[test]
fn percentiles_pick_nearest_ranks() {
    let v: Vec<f64> = (1..=100).map(f64::from).collect();
    assert_eq!(geometric::percentile(&v, 0.5), 51.0);
    assert_eq!(geometric::percentile(&v, 0.99), 99.0);
    assert_eq!(geometric::percentile(&[], 0.5), 0.0);
}

/// The robot's side of the sport service, in memory.
#[derive(Default)]
struct FakeSport {
    readers: i32,
    /// Readers of another type on the request topic (the type names they announced).
    others: Vec<String>,
    sent: Vec<crate::transport::go2::Request>,
    states: std::collections::VecDeque<crate::transport::go2::SportModeState>,
    low: std::collections::VecDeque<crate::transport::go2::LowState>,
}

impl link::SportTransport for FakeSport {
    fn request_readers(&mut self) -> crate::transport::go2::dds::Peers {
        crate::transport::go2::dds::Peers {
            ours: vec![rustdds::GUID::GUID_UNKNOWN; self.readers as usize],
            others: self
                .others
                .iter()
                .map(|n| (rustdds::GUID::GUID_UNKNOWN, n.clone()))
                .collect(),
        }
    }
    fn send(
        &mut self,
        request: &crate::transport::go2::Request,
        _to: &crate::transport::go2::dds::Destinations,
    ) -> Result<(), crate::transport::go2::Go2Error> {
        self.sent.push(request.clone());
        Ok(())
    }
    fn poll_state(&mut self) -> Option<crate::transport::go2::SportModeState> {
        self.states.pop_front()
    }
    fn poll_low_state(&mut self) -> Option<crate::transport::go2::LowState> {
        self.low.pop_front()
    }
}

impl FakeSport {
    fn calls(&mut self) -> Vec<crate::transport::go2::SportCall> {
        std::mem::take(&mut self.sent)
            .iter()
            .map(|r| crate::transport::go2::SportCall::from_request(r).unwrap())
            .collect()
    }
}

#[test]
fn the_go2_link_waits_for_the_robot_stands_then_moves_at_the_settle_time_and_stops_last() {
    use crate::transport::go2::SportCall;
    let clock = ManualClock::new(0);
    let period = Duration::from_millis(20);
    let mut cycle = link::Go2Cycle::new(clock.now(), period);
    let shared = Shared::new(Verifier::new(KEY, 5.0));
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let mut robot = FakeSport::default();
    let go = |at| Commanded {
        command: Command { v: 0.3, w: 0.1 },
        reasons: 0,
        at,
    };
    // Not matched yet: nothing is sent (requests are volatile).
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        false,
        &shared,
        &tx,
    );
    assert!(robot.sent.is_empty());
    robot.readers = 1;
    let mut calls = Vec::new();
    let mut first_move = None;
    for _ in 0..40 {
        cycle.run(
            &mut robot,
            clock.now(),
            Some(go(clock.now())),
            false,
            &shared,
            &tx,
        );
        let now_calls = robot.calls();
        if first_move.is_none()
            && now_calls
                .iter()
                .any(|c| matches!(c, SportCall::Move { .. }))
        {
            first_move = Some(clock.elapsed());
        }
        calls.extend(now_calls);
        clock.advance(period);
    }
    assert_eq!(calls[0], SportCall::BalanceStand, "{calls:?}");
    // BalanceStand went out at 0 s; the first Move exactly one settle time later.
    let settle = crate::runtime::link::go2_sequencer::SequencerConfig::default().settle_s;
    assert_eq!(
        first_move,
        Some(Duration::from_secs_f64(settle)),
        "{calls:?}"
    );
    assert!(calls.contains(&SportCall::forward(0.3, 0.1)));
    // A command older than three periods (a stalled geometric loop) is a stop.
    let stale = go(clock.now());
    clock.advance(period * 3 + Duration::from_millis(1));
    cycle.run(&mut robot, clock.now(), Some(stale), false, &shared, &tx);
    assert_eq!(robot.calls(), [SportCall::StopMove]);
    // On exit the last request is an explicit stop.
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        true,
        &shared,
        &tx,
    );
    assert_eq!(robot.calls().last(), Some(&SportCall::StopMove));
    drop(rx);
}

#[test]
fn the_go2_link_damps_on_an_estop_and_turns_states_into_odometry() {
    use crate::transport::go2::{SportCall, SportModeState};
    let clock = ManualClock::new(0);
    let mut cycle = link::Go2Cycle::new(clock.now(), Duration::from_millis(20));
    let shared = Shared::new(Verifier::new(KEY, 5.0));
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let mut robot = FakeSport {
        readers: 1,
        ..Default::default()
    };
    robot.states.push_back(SportModeState {
        position: [1.0, 2.0, 0.3],
        ..Default::default()
    });
    let estop = Commanded {
        command: Command::STOP,
        reasons: reason::ESTOP,
        at: clock.now(),
    };
    cycle.run(&mut robot, clock.now(), Some(estop), true, &shared, &tx);
    // Damp, and no StopMove after it on exit: a damped robot stays down.
    assert_eq!(robot.calls(), [SportCall::Damp]);
    let pose = (*crate::process::sync::lock(&shared.pose)).unwrap();
    assert_eq!((pose.x, pose.y), (1.0, 2.0));
    assert!(matches!(
        rx.try_recv(),
        Ok(Event::Input(event::Input::State(..)))
    ));
    assert_eq!(
        shared.streams[Stream::State as usize]
            .received
            .load(Ordering::Relaxed),
        1
    );
}

#[test]
fn the_go2_link_logs_each_state_as_the_robot_state_it_stands_for() {
    use crate::fieldlog::file::{EventLog, EventLogReader, LogSettings};
    use crate::transport::go2::SportModeState;
    let dir = std::env::temp_dir().join(format!("semgeonav-go2-state-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.lcmlog");
    let log = Arc::new(EventLog::start(LogSettings::small(path.clone())).unwrap());
    let clock = ManualClock::new(0);
    let mut cycle = link::Go2Cycle::new(clock.now(), Duration::from_millis(20));
    let mut shared = Shared::new(Verifier::new(KEY, 5.0));
    let channels = crate::config::Channels::default();
    shared.log = Some(journal::InputLog::new(&log, &channels));
    let (tx, _rx) = mpsc::sync_channel(QUEUE);
    let mut robot = FakeSport::default();
    // Heading 90 degrees, walking along the world's y at 0.5 m/s: 0.5 m/s forward in the
    // body frame; a second state with a NaN position is malformed and not logged.
    let mut state = SportModeState {
        position: [1.5, -2.0, 0.3],
        velocity: [0.0, 0.5, 0.0],
        yaw_speed: 0.25,
        mode: 3,
        error_code: 7,
        ..Default::default()
    };
    state.imu_state.rpy[2] = std::f32::consts::FRAC_PI_2;
    robot.states.push_back(state.clone());
    state.position[0] = f32::NAN;
    robot.states.push_back(state);
    cycle.run(&mut robot, clock.now(), None, false, &shared, &tx);
    log.close();
    let events: Vec<_> = EventLogReader::open(&path)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0].channel, channels.state);
    let m = msgs::RobotState::decode(&events[0].data).unwrap();
    assert_eq!((m.x, m.y), (1.5, -2.0));
    assert_eq!(m.yaw, f64::from(std::f32::consts::FRAC_PI_2));
    // Body frame: forward = cos(yaw) vx + sin(yaw) vy = 0.5, left = -sin vx + cos vy ~ 0.
    assert!((m.vx - 0.5).abs() < 1e-7 && m.vy.abs() < 1e-7, "{m:?}");
    assert_eq!((m.yaw_rate, m.mode, m.error_code), (0.25, 3, 7));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn telemetry_shows_emergency_mode_only_where_the_planner_applies_it() {
    for (mode, applied) in [
        (semgeonav_core::Mode::Full, true),
        (semgeonav_core::Mode::Raw, false),
    ] {
        let mut cfg = BridgeConfig::default();
        cfg.runtime.require_start = false;
        cfg.planner.mode = mode;
        let mut h = Harness::with(cfg);
        h.run_frames(1.0);
        // A wall 0.3 m ahead: closer than d_safe, so the risk estimate says emergency.
        for _ in 0..5 {
            let next = h.now() + FRAME;
            h.run_until(next);
            h.frame_at(300);
        }
        let ch = h.cfg.lcm.channels.telemetry.clone();
        let last = h
            .sent
            .iter()
            .rev()
            .find(|(o, _)| o.channel == ch)
            .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
            .unwrap();
        assert_eq!(last.emergency, applied, "{mode:?}");
        assert!(
            last.center_m > 0.0 && last.center_m < 0.5,
            "{}",
            last.center_m
        );
    }
}

#[test]
fn a_covered_camera_stops_the_robot_at_its_first_frame_and_a_seeing_one_releases_it() {
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    // The lens is covered: all-zero frames at 30 Hz.
    let next = h.now() + FRAME;
    h.run_until(next);
    h.commands();
    let covered_at = h.now();
    let utime = h.frame_at(0);
    let cmds = h.commands();
    let (first, at) = cmds.first().expect("a command for the covered frame");
    assert_eq!(*at, covered_at, "the stop goes out with the covered frame");
    assert!(
        first.stop && first.stop_reasons as u32 == reason::DEPTH_BLIND,
        "{first:?}"
    );
    let planned = cmds.iter().find(|(c, _)| c.depth_utime == utime).unwrap();
    assert!(planned.0.stop, "{planned:?}");
    for _ in 0..10 {
        let next = h.now() + FRAME;
        h.run_until(next);
        h.frame_at(0);
    }
    assert!(
        h.commands()
            .iter()
            .all(|(c, _)| c.stop && c.stop_reasons as u32 & reason::DEPTH_BLIND != 0)
    );
    // One flat frame (a stuck image) is implausible too.
    let next = h.now() + FRAME;
    h.run_until(next);
    h.feed_flat_frame(3000);
    assert!(h.commands().iter().all(|(c, _)| c.stop));
    // The camera sees again: released without START.
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()), "released");
    let summary = h.finish();
    assert_eq!(summary.stops, ["depth blind"]);
}

#[test]
fn a_robot_link_that_cannot_start_still_tells_the_robot_to_stop() {
    let mut cfg = BridgeConfig::default();
    cfg.robot.link = LinkKind::Go2;
    cfg.robot.go2.networks = vec!["no-such-interface0".into()];
    let rt = Runtime::new(cfg.clone(), Box::new(Straight), KEY).unwrap();
    let (publisher, out) = Publisher::in_memory();
    let err = rt
        .run(
            publisher,
            Arc::new(AtomicBool::new(false)),
            Hooks::default(),
        )
        .unwrap_err();
    assert!(matches!(err, RuntimeError::Go2(_)), "{err}");
    let stops: Vec<msgs::VelocityCommand> = out
        .try_iter()
        .filter(|o| o.channel == cfg.lcm.channels.command)
        .map(|o| msgs::VelocityCommand::decode(&o.bytes).unwrap())
        .collect();
    assert_eq!(stops.len(), cfg.runtime.exit_stop_repeats as usize);
    assert!(
        stops
            .iter()
            .all(|c| c.stop && c.stop_reasons as u32 & reason::SHUTDOWN != 0)
    );
}

#[test]
fn a_frame_whose_calibration_is_not_the_configured_camera_is_refused_and_counted() {
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    // A wall 0.4 m ahead, but the frame claims a mount 50 m up (its points would all be
    // "under the floor" and vanish): refused, never planned on.
    let mount = CameraMount {
        height_m: 50.0,
        ..CameraMount::default()
    };
    let frame = DepthFrame::new(vec![400; 80 * 60], TEST_CAMERA, mount, 0.0).unwrap();
    let bytes = convert::depth_message(&frame, 42, 1000).encode().unwrap();
    let ch = h.cfg.lcm.channels.depth.clone();
    h.feed(&ch, &bytes);
    h.pump();
    assert!(
        h.commands().iter().all(|(c, _)| c.depth_utime != 42),
        "never planned on"
    );
    assert_eq!(h.refused(Stream::Depth), 1, "counted as refused");
    assert_eq!(
        h.shared.streams[Stream::Depth as usize]
            .malformed
            .load(Ordering::Relaxed),
        0,
        "and nowhere else"
    );
    // Refused frames are no depth: the depth deadline still runs out.
    let last = h.now();
    h.run_until(last + Duration::from_millis(300));
    let cmds = h.commands();
    assert!(
        cmds.iter()
            .any(|(c, _)| c.stop && c.stop_reasons as u32 & reason::DEPTH_STALE != 0)
    );
}

/// Straight candidates, but only from an RGB frame and a goal image (as the model).
struct NeedsRgb;

impl CandidateSource for NeedsRgb {
    fn name(&self) -> &str {
        "needs-rgb"
    }
    fn needs_rgb(&self) -> bool {
        true
    }
    fn reset(&mut self, _seed: u64) {}
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        assert!(obs.rgb.is_some() && obs.goal_image.is_some());
        Straight.propose(obs)
    }
}

#[test]
fn rgb_frames_are_decoded_by_the_semantic_loop_and_a_bad_jpeg_is_counted_there() {
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    let mut h = Harness::with_source(cfg, Box::new(NeedsRgb));
    let rgb8 = |w: i32, h: i32| msgs::RgbImage {
        width: w,
        height: h,
        encoding: msgs::RgbImage::ENCODING_RGB8,
        data: vec![128; (w * h * 3) as usize],
        ..Default::default()
    };
    let goal = msgs::GoalSelection {
        goal_id: 1,
        name: "goal".into(),
        image: rgb8(16, 12),
        ..Default::default()
    };
    let (goal_ch, rgb_ch) = (
        h.cfg.lcm.channels.goal.clone(),
        h.cfg.lcm.channels.rgb.clone(),
    );
    let goal = h.signed_goal(goal);
    h.feed(&goal_ch, &goal);
    h.frame();
    // A JPEG that is not one: the bus thread only checks its size and encoding.
    let bad = msgs::RgbImage {
        width: 16,
        height: 12,
        encoding: msgs::RgbImage::ENCODING_JPEG,
        data: b"not a jpeg at all".to_vec(),
        ..Default::default()
    };
    h.feed(&rgb_ch, &bad.encode().unwrap());
    let rgb = &h.shared.streams[Stream::Rgb as usize];
    assert_eq!(rgb.received.load(Ordering::Relaxed), 1);
    assert_eq!(
        rgb.malformed.load(Ordering::Relaxed),
        0,
        "not decoded on the bus thread"
    );
    // The semantic loop decodes it when it uses it: malformed, no candidates.
    h.run_frames(0.3);
    let rgb = &h.shared.streams[Stream::Rgb as usize];
    assert_eq!(rgb.malformed.load(Ordering::Relaxed), 1, "counted once");
    assert!(
        h.commands().iter().all(|(c, _)| c.stop),
        "no candidates from a bad frame"
    );
    // A good frame: candidates, and the robot drives.
    h.feed(&rgb_ch, &rgb8(16, 12).encode().unwrap());
    h.run_frames(0.6);
    assert!(Harness::moving(&h.commands()));
    // A frame whose RGB8 byte count is wrong is refused on the bus thread already.
    let short = msgs::RgbImage {
        data: vec![0; 10],
        ..rgb8(16, 12)
    };
    let before = h.shared.streams[Stream::Rgb as usize]
        .malformed
        .load(Ordering::Relaxed);
    h.feed(&rgb_ch, &short.encode().unwrap());
    assert_eq!(
        h.shared.streams[Stream::Rgb as usize]
            .malformed
            .load(Ordering::Relaxed),
        before + 1
    );
    // Frames replaced in the slot before the semantic loop took them are dropped, each
    // counted, the corrupt ones too (they were never decoded); the one taken is not.
    let dropped = |h: &Harness| {
        h.shared.streams[Stream::Rgb as usize]
            .dropped
            .load(Ordering::Relaxed)
    };
    let d0 = dropped(&h);
    h.feed(&rgb_ch, &bad.encode().unwrap());
    h.feed(&rgb_ch, &rgb8(16, 12).encode().unwrap());
    h.feed(&rgb_ch, &bad.encode().unwrap());
    h.feed(&rgb_ch, &rgb8(16, 12).encode().unwrap());
    assert_eq!(dropped(&h), d0 + 3);
    h.run_frames(0.6);
    let d1 = dropped(&h);
    h.feed(&rgb_ch, &rgb8(16, 12).encode().unwrap());
    assert_eq!(
        dropped(&h),
        d1,
        "the frame taken is not dropped when the next comes"
    );
}

#[test]
fn a_flood_of_depth_packets_lands_in_exactly_one_counter_each() {
    let mut h = Harness::new(false);
    h.run_frames(0.2);
    let depth = &h.shared.streams[Stream::Depth as usize];
    let (r0, m0, d0) = (
        depth.received.load(Ordering::Relaxed),
        depth.malformed.load(Ordering::Relaxed),
        depth.dropped.load(Ordering::Relaxed),
    );
    let good = {
        let frame = DepthFrame::new(
            (0..80 * 60).map(|i| 8000 + (i % 80) as u16).collect(),
            TEST_CAMERA,
            CameraMount::default(),
            0.0,
        )
        .unwrap();
        convert::depth_message(&frame, 7, 7).encode().unwrap()
    };
    let ch = h.cfg.lcm.channels.depth.clone();
    // 200 good frames, 50 truncated, 30 over the size limit, 20 of the wrong type, all
    // before the geometric loop wakes up once.
    for _ in 0..200 {
        h.feed(&ch, &good);
    }
    for _ in 0..50 {
        h.feed(&ch, &good[..good.len() / 2]);
    }
    let oversized = vec![0u8; h.cfg.lcm.limits.depth_bytes + 1];
    for _ in 0..30 {
        h.feed(&ch, &oversized);
    }
    let state = msgs::RobotState::default().encode().unwrap();
    for _ in 0..20 {
        h.feed(&ch, &state);
    }
    let depth = &h.shared.streams[Stream::Depth as usize];
    let received = depth.received.load(Ordering::Relaxed) - r0;
    let malformed = depth.malformed.load(Ordering::Relaxed) - m0;
    let dropped = depth.dropped.load(Ordering::Relaxed) - d0;
    assert_eq!(received + malformed, 300, "every packet counted once");
    assert_eq!((received, malformed), (200, 100));
    // The queue takes QUEUE events; every frame beyond is counted as dropped.
    assert_eq!(dropped, 200 - QUEUE as u64);
    h.pump();
    let summary = h.finish();
    assert_eq!(summary.dropped, dropped);
    assert_eq!(summary.malformed[Stream::Depth as usize], m0 + 100);
}

#[test]
fn only_a_signed_start_starts_and_anyone_may_stop() {
    let mut h = Harness::new(true);
    h.run_frames(0.5);
    // Unsigned, foreign-keyed, replayed, stale: none starts the robot; each is refused.
    h.unsigned_operator(msgs::OperatorCommand::START);
    let mut foreign = Signer::new(OperatorKey::from_bytes([1; crate::safety::auth::KEY_LEN]));
    let mut msg = msgs::OperatorCommand {
        command: msgs::OperatorCommand::START,
        source: "test".into(),
        ..Default::default()
    };
    let ch = h.cfg.lcm.channels.operator.clone();
    let forged = foreign.sign(&ch, &mut msg, h.clock.utime()).unwrap();
    h.feed(&ch, &forged);
    let stale = h.signed_operator(msgs::OperatorCommand::START, "old");
    h.run_frames(0.5);
    assert!(
        !Harness::moving(&h.commands()),
        "an unsigned START moved the robot"
    );
    assert_eq!(h.refused(Stream::Operator), 2);
    // Held back past the skew window: refused as stale.
    h.run_until(h.now() + Duration::from_secs_f64(h.cfg.operator.max_skew_s));
    h.feed(&ch, &stale);
    h.run_frames(0.3);
    assert!(!Harness::moving(&h.commands()));
    assert_eq!(h.refused(Stream::Operator), 3);
    // The operator's START starts it.
    let start = h.signed_operator(msgs::OperatorCommand::START, "console@test");
    h.feed(&ch, &start);
    h.run_frames(1.0);
    assert!(
        Harness::moving(&h.commands()),
        "a signed START did not start"
    );
    // An unsigned STOP from anyone stops it at once.
    h.unsigned_operator(msgs::OperatorCommand::STOP);
    h.pump();
    let cmds = h.commands();
    let (first, _) = cmds.first().unwrap();
    assert!(
        first.stop && first.stop_reasons as u32 & reason::OPERATOR != 0,
        "{first:?}"
    );
    // The same signed START again is a replay: still stopped.
    h.feed(&ch, &start);
    h.run_frames(0.5);
    assert!(
        !Harness::moving(&h.commands()),
        "a replayed START moved the robot"
    );
    assert_eq!(h.refused(Stream::Operator), 4);
    // An unsigned e-stop latches; an unsigned START does not re-arm; a signed one does.
    h.unsigned_operator(msgs::OperatorCommand::ESTOP);
    h.pump();
    assert!(h.commands().iter().all(|(c, _)| c.stop));
    h.unsigned_operator(msgs::OperatorCommand::START);
    h.run_frames(0.5);
    assert!(
        !Harness::moving(&h.commands()),
        "an unsigned START re-armed the e-stop"
    );
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(1.0);
    assert!(
        Harness::moving(&h.commands()),
        "a signed START did not re-arm"
    );
    assert_eq!(h.refused(Stream::Operator), 5);
    // Refusals are counted in telemetry and nowhere else.
    let stat = h.shared.streams[Stream::Operator as usize].stat("operator", h.clock.now());
    assert_eq!((stat.refused, stat.malformed), (5, 0));
}

/// A goal image from the operator's console: 16 x 12, uniform grey 100, unsigned.
fn image_goal(id: i64, name: &str) -> msgs::GoalSelection {
    msgs::GoalSelection {
        goal_id: id,
        name: name.into(),
        source: "console@test".into(),
        image: msgs::RgbImage {
            width: 16,
            height: 12,
            encoding: msgs::RgbImage::ENCODING_RGB8,
            data: vec![100; 16 * 12 * 3],
            ..Default::default()
        },
        ..Default::default()
    }
}

#[test]
fn goals_are_checked_off_the_bus_thread_and_only_signed_ones_count() {
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    let mut h = Harness::with_source(cfg, Box::new(NeedsRgb));
    let goal = |id| image_goal(id, &format!("goal {id}"));
    let ch = h.cfg.lcm.channels.goal.clone();
    // Unsigned: received on the bus thread (size and type only), refused by the semantic
    // loop.
    h.feed(&ch, &goal(1).encode().unwrap());
    assert!(
        lock(&h.shared.goal).is_none(),
        "not looked at on the bus thread"
    );
    assert!(lock(&h.shared.goal_packet).is_some());
    h.run_frames(0.3);
    assert!(lock(&h.shared.goal).is_none());
    assert_eq!(h.refused(Stream::Goal), 1);
    assert!(!Harness::moving(&h.commands()), "no goal, no motion");
    // Signed: the goal.
    let signed = h.signed_goal(goal(2));
    h.feed(&ch, &signed);
    let rgb = msgs::RgbImage {
        width: 16,
        height: 12,
        encoding: msgs::RgbImage::ENCODING_RGB8,
        data: vec![128; 16 * 12 * 3],
        ..Default::default()
    };
    let rgb_ch = h.cfg.lcm.channels.rgb.clone();
    h.frame();
    h.feed(&rgb_ch, &rgb.encode().unwrap());
    h.run_frames(0.9);
    assert_eq!(lock(&h.shared.goal).as_ref().map(|g| g.id), Some(2));
    assert!(Harness::moving(&h.commands()));
    // The same packet again is a repeat of the current goal: nothing changes, nothing is
    // refused.
    h.feed(&ch, &signed);
    h.run_frames(0.1);
    assert_eq!(h.refused(Stream::Goal), 1);
    // A forged goal with a new id is refused and the goal stays.
    let mut forged = msgs::GoalSelection::decode(&signed).unwrap();
    forged.goal_id = 3;
    h.feed(&ch, &forged.encode().unwrap());
    h.run_frames(0.1);
    assert_eq!(lock(&h.shared.goal).as_ref().map(|g| g.id), Some(2));
    assert_eq!(h.refused(Stream::Goal), 2);
    // A packet of another type is malformed on the bus thread already.
    let wrong = msgs::RobotState::default().encode().unwrap();
    h.feed(&ch, &wrong);
    let stat = h.shared.streams[Stream::Goal as usize].stat("goal", h.clock.now());
    assert_eq!((stat.received, stat.malformed, stat.refused), (4, 1, 2));
}

/// Straight candidates; declares its destination reached from the `after`-th cycle on.
struct ReachesAfter {
    after: usize,
    cycles: usize,
}

impl CandidateSource for ReachesAfter {
    fn name(&self) -> &str {
        "reaches-after"
    }
    fn needs_rgb(&self) -> bool {
        false
    }
    fn reset(&mut self, _seed: u64) {
        self.cycles = 0;
    }
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        self.cycles += 1;
        Straight.propose(obs)
    }
    fn goal_reached(&self) -> bool {
        self.cycles >= self.after
    }
}

/// A running robot (no START needed) whose source declares its destination reached from
/// semantic cycle `after` on.
fn reaching_after(after: usize) -> Harness {
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    Harness::with_source(cfg, Box::new(ReachesAfter { after, cycles: 0 }))
}

#[test]
fn a_source_that_declares_its_destination_reached_stops_the_robot_until_start() {
    let mut h = reaching_after(6);
    // 4 Hz semantic cycles: moving during the first 5.
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()), "moving before the goal");
    h.run_frames(1.0);
    let cmds = h.commands();
    let (stop, _) = cmds
        .iter()
        .find(|(c, _)| c.stop)
        .expect("a stop once the goal is reached");
    assert!(
        stop.stop_reasons as u32 & reason::GOAL_REACHED != 0,
        "{stop:?}"
    );
    h.run_frames(1.0);
    assert!(h.commands().iter().all(|(c, _)| c.stop), "stays stopped");
    let summary = h.finish();
    assert!(
        summary.stops.iter().any(|s| s.contains("goal reached")),
        "{:?}",
        summary.stops
    );
}

#[test]
fn a_robot_at_its_goal_waits_for_the_next_goal_and_an_estop_outlasts_it() {
    let mut h = reaching_after(6);
    let ch = h.cfg.lcm.channels.goal.clone();
    let goal = |id| image_goal(id, &format!("goal {id}"));
    h.run_frames(2.0);
    let reached = |cmds: &[(msgs::VelocityCommand, Duration)]| {
        cmds.iter()
            .any(|(c, _)| c.stop && c.stop_reasons as u32 & reason::GOAL_REACHED != 0)
    };
    let cmds = h.commands();
    assert!(reached(&cmds), "the first goal is reached");
    h.run_frames(1.0);
    assert!(h.commands().iter().all(|(c, _)| c.stop), "waits");
    // The next goal, signed: the robot drives again without START, until the source
    // declares that one reached too (6 cycles of the new goal).
    let signed = h.signed_goal(goal(2));
    h.feed(&ch, &signed);
    h.run_frames(1.0);
    let cmds = h.commands();
    assert!(Harness::moving(&cmds), "moving for the next goal");
    assert!(!reached(&cmds), "{cmds:?}");
    h.run_frames(1.5);
    assert!(reached(&h.commands()), "the next goal is reached");
    // An unsigned goal changes nothing: still stopped.
    h.feed(&ch, &goal(3).encode().unwrap());
    h.run_frames(1.0);
    assert!(
        !Harness::moving(&h.commands()),
        "an unsigned goal does not re-arm"
    );
    // An e-stop while driving to a goal outlasts the next goal; START re-arms.
    let signed = h.signed_goal(goal(4));
    h.feed(&ch, &signed);
    h.run_frames(0.5);
    assert!(Harness::moving(&h.commands()));
    h.operator(msgs::OperatorCommand::ESTOP);
    h.run_frames(0.5);
    let signed = h.signed_goal(goal(5));
    h.feed(&ch, &signed);
    h.run_frames(1.0);
    let cmds = h.commands();
    assert!(
        !Harness::moving(&cmds),
        "the e-stop holds through a new goal"
    );
    assert!(
        cmds.iter()
            .all(|(c, _)| c.stop_reasons as u32 & reason::ESTOP != 0),
        "{cmds:?}"
    );
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(0.5);
    assert!(Harness::moving(&h.commands()), "START re-arms");
    let summary = h.finish();
    assert!(
        summary.stops.iter().any(|s| s.contains("goal reached")),
        "{:?}",
        summary.stops
    );
}

/// What [`FollowsRoutes`] was asked to follow: (nodes, destination) per `set_route(Some)`,
/// `None` per `set_route(None)`.
type RouteCalls = Arc<std::sync::Mutex<Vec<Option<(usize, Option<usize>)>>>>;

/// Straight candidates; follows routes as the learned source does (no goal image needed
/// while on a route), reporting node `cycles` as the closest.
struct FollowsRoutes {
    calls: RouteCalls,
    route: Option<(usize, usize)>,
    cycles: usize,
}

impl CandidateSource for FollowsRoutes {
    fn name(&self) -> &str {
        "follows-routes"
    }
    fn needs_rgb(&self) -> bool {
        false
    }
    fn needs_goal_image(&self) -> bool {
        self.route.is_none()
    }
    fn reset(&mut self, _seed: u64) {
        self.cycles = 0;
    }
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        self.cycles += 1;
        Straight.propose(obs)
    }
    fn route_status(&self) -> Option<semgeonav_core::semantic::source::RouteStatus> {
        let (nodes, destination) = self.route?;
        let closest = self.cycles.min(destination);
        Some(semgeonav_core::semantic::source::RouteStatus {
            nodes,
            destination,
            step: Some(semgeonav_core::semantic::topomap::TopoStep {
                closest,
                subgoal: (closest + 1).min(destination),
                distance: 2.5,
                in_reach: false,
            }),
            window_first: closest.saturating_sub(1),
            window_distances: vec![4.0, 2.5, 6.0],
        })
    }
    fn set_route(
        &mut self,
        route: Option<semgeonav_core::semantic::source::RouteGoal<'_>>,
    ) -> Result<(), SourceError> {
        lock(&self.calls).push(route.map(|r| (r.nodes.len(), r.destination)));
        self.route = route.map(|r| {
            let n = r.nodes.len();
            (n, r.destination.unwrap_or(n - 1))
        });
        Ok(())
    }
}

#[test]
fn a_signed_route_goal_names_a_route_of_the_route_root_and_telemetry_follows_it() {
    let root = std::env::temp_dir().join(format!("semgeonav-rt-routes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let node = |v: u8| semgeonav_core::image::RgbImage {
        width: 16,
        height: 12,
        data: vec![v; 16 * 12 * 3],
    };
    crate::route::Route::write(
        &root.join("lab"),
        &[node(10), node(20), node(30), node(40)],
        &Default::default(),
    )
    .unwrap();
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    cfg.semantic.route_root = root.clone();
    let calls = RouteCalls::default();
    let source = FollowsRoutes {
        calls: Arc::clone(&calls),
        route: None,
        cycles: 0,
    };
    let mut h = Harness::with_source(cfg, Box::new(source));
    let goal_ch = h.cfg.lcm.channels.goal.clone();
    let tel_ch = h.cfg.lcm.channels.telemetry.clone();
    let route_goal = |id: i64, route: &str, destination: i32| msgs::GoalSelection {
        goal_id: id,
        source: "console@test".into(),
        route: route.into(),
        destination,
        ..Default::default()
    };
    let last_telemetry = |h: &mut Harness| {
        let t = h
            .sent
            .iter()
            .rev()
            .find(|(o, _)| o.channel == tel_ch)
            .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
            .unwrap();
        h.sent.clear();
        t
    };
    h.run_frames(0.5);
    assert!(!Harness::moving(&h.commands()), "no goal, no motion");
    // Route `lab` to node 2: loaded from the route root and handed to the source.
    let signed = h.signed_goal(route_goal(5, "lab", 2));
    h.feed(&goal_ch, &signed);
    h.run_frames(1.0);
    assert_eq!(*lock(&calls), [Some((4, Some(2)))]);
    let t = last_telemetry(&mut h);
    assert_eq!(
        (t.goal_id, t.goal_name.as_str()),
        (5, "route lab to node 2")
    );
    assert_eq!(
        (t.route_name.as_str(), t.route_nodes, t.route_destination),
        ("lab", 4, 2)
    );
    assert_eq!(
        (t.route_closest, t.route_subgoal, t.window_first),
        (2, 2, 1)
    );
    assert_eq!(t.window_distances, [4.0, 2.5, 6.0]);
    h.run_frames(0.3);
    assert!(Harness::moving(&h.commands()), "follows the route");
    // Names that leave the route root, and routes that are not there, are refused and the
    // route stays.
    for (id, name) in [(6, "../lab"), (7, ".hidden"), (8, "a/b"), (9, "missing")] {
        let signed = h.signed_goal(route_goal(id, name, -1));
        h.feed(&goal_ch, &signed);
        h.run_frames(0.1);
    }
    assert_eq!(h.refused(Stream::Goal), 4);
    assert_eq!(lock(&calls).len(), 1);
    assert_eq!(lock(&h.shared.goal).as_ref().map(|g| g.id), Some(5));
    // A goal image takes the source back off the route.
    let image_goal = image_goal(10, "door.png");
    let signed = h.signed_goal(image_goal);
    h.feed(&goal_ch, &signed);
    h.run_frames(0.6);
    assert_eq!(lock(&calls).last(), Some(&None));
    let t = last_telemetry(&mut h);
    assert_eq!(
        (t.goal_id, t.route_name.as_str(), t.route_nodes),
        (10, "", 0)
    );
    assert_eq!((t.route_closest, t.window_first), (-1, -1));
    assert!(t.window_distances.is_empty());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_source_that_follows_no_routes_refuses_a_route_goal() {
    let root = std::env::temp_dir().join(format!("semgeonav-rt-noroute-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let node = semgeonav_core::image::RgbImage {
        width: 16,
        height: 12,
        data: vec![7; 16 * 12 * 3],
    };
    crate::route::Route::write(
        &root.join("lab"),
        &[node.clone(), node],
        &Default::default(),
    )
    .unwrap();
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    cfg.semantic.route_root = root.clone();
    let mut h = Harness::with_source(cfg, Box::new(NeedsRgb));
    let ch = h.cfg.lcm.channels.goal.clone();
    let signed = h.signed_goal(msgs::GoalSelection {
        goal_id: 3,
        source: "console@test".into(),
        route: "lab".into(),
        destination: -1,
        ..Default::default()
    });
    h.feed(&ch, &signed);
    h.run_frames(0.3);
    assert!(lock(&h.shared.goal).is_none());
    assert_eq!(h.refused(Stream::Goal), 1);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_signed_record_start_records_a_route_of_the_live_drive_and_record_stop_writes_it() {
    let root = std::env::temp_dir().join(format!("semgeonav-rt-record-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("taken")).unwrap();
    let mut cfg = BridgeConfig::default();
    cfg.semantic.route_root = root.clone();
    let mut h = Harness::with_source(cfg, Box::new(Straight));
    let (op, state, rgb, tel) = {
        let c = &h.cfg.lcm.channels;
        (
            c.operator.clone(),
            c.state.clone(),
            c.rgb.clone(),
            c.telemetry.clone(),
        )
    };
    let record = |h: &mut Harness, command: i8, route: &str, signed: bool| {
        let mut msg = msgs::OperatorCommand {
            utime: h.clock.utime(),
            command,
            route: route.into(),
            spacing_m: 0.5,
            source: "console@test".into(),
            ..Default::default()
        };
        let bytes = if signed {
            h.signer.sign(&op, &mut msg, h.clock.utime()).unwrap()
        } else {
            msg.encode().unwrap()
        };
        h.feed(&op, &bytes);
    };
    // The operator drives the robot (by remote) at 0.3 m/s along x; the camera sees a
    // grey level that changes with the distance.
    let mut x = 0.0f64;
    let mut drive = |h: &mut Harness, secs: f64| {
        let end = h.now() + Duration::from_secs_f64(secs);
        while h.now() + FRAME <= end {
            x += 0.3 * FRAME.as_secs_f64();
            let s = msgs::RobotState {
                x,
                ..Default::default()
            };
            h.feed(&state, &s.encode().unwrap());
            let image = msgs::RgbImage {
                width: 16,
                height: 12,
                encoding: msgs::RgbImage::ENCODING_RGB8,
                data: vec![(x * 50.0) as u8; 16 * 12 * 3],
                ..Default::default()
            };
            h.feed(&rgb, &image.encode().unwrap());
            let next = h.now() + FRAME;
            h.run_until(next);
        }
    };
    let recording = |h: &mut Harness| {
        let t = h
            .sent
            .iter()
            .rev()
            .find(|(o, _)| o.channel == tel)
            .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
            .unwrap();
        h.sent.clear();
        (t.recording, t.recorded_nodes)
    };
    // Unsigned: refused, nothing recorded. A name that exists, or leaves the route root:
    // refused too.
    record(&mut h, msgs::OperatorCommand::RECORD_START, "walk", false);
    record(&mut h, msgs::OperatorCommand::RECORD_START, "taken", true);
    drive(&mut h, 0.3);
    record(&mut h, msgs::OperatorCommand::RECORD_START, "../walk", true);
    drive(&mut h, 0.3);
    assert_eq!(recording(&mut h), (String::new(), 0));
    assert_eq!(h.refused(Stream::Operator), 3);
    // Signed: 4 s at 0.3 m/s is 1.2 m, a node every 0.5 m.
    record(&mut h, msgs::OperatorCommand::RECORD_START, "walk", true);
    drive(&mut h, 2.0);
    let (name, nodes) = recording(&mut h);
    assert_eq!(name, "walk");
    assert!((1..=3).contains(&nodes), "{nodes}");
    drive(&mut h, 2.0);
    // A second RECORD_START while recording is refused; the recording goes on.
    record(&mut h, msgs::OperatorCommand::RECORD_START, "other", true);
    drive(&mut h, 0.1);
    assert_eq!(h.refused(Stream::Operator), 4);
    record(&mut h, msgs::OperatorCommand::RECORD_STOP, "", true);
    drive(&mut h, 0.3);
    assert_eq!(recording(&mut h), (String::new(), 0));
    let route = crate::route::Route::load(&root.join("walk"), convert::SIZE_LIMIT).unwrap();
    // Nodes at 0, 0.5, 1.0 m and the last frame at about 1.2 m.
    assert_eq!(route.nodes.len(), 4, "{:?}", route.meta);
    assert_eq!(route.meta.spacing_m, Some(0.5));
    let xs: Vec<f64> = route.meta.poses.iter().map(|p| p[0]).collect();
    assert_eq!(xs.len(), 4);
    for pair in xs[..3].windows(2) {
        assert!((pair[1] - pair[0] - 0.5).abs() < 0.1, "{xs:?}");
    }
    assert!(!root.join("other").exists());
    let summary = h.finish();
    let _ = summary;
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_go2_link_passes_the_newest_low_state_on_as_robot_health() {
    use crate::transport::go2::LowState;
    let clock = ManualClock::new(0);
    let mut cycle = link::Go2Cycle::new(clock.now(), Duration::from_millis(20));
    let shared = Shared::new(Verifier::new(KEY, 5.0));
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let mut robot = FakeSport {
        readers: 1,
        ..Default::default()
    };
    let mut low = LowState::default();
    low.bms_state.soc = 33;
    low.power_v = 27.25;
    low.power_a = -4.5;
    low.motor_state[5].temperature = 61;
    low.foot_force = [5, 6, 7, 8];
    robot.low.push_back(low);
    cycle.run(&mut robot, clock.now(), None, false, &shared, &tx);
    let health: Vec<_> = rx
        .try_iter()
        .filter_map(|e| match e {
            Event::Input(Input::Health(h, at)) => Some((h, at)),
            _ => None,
        })
        .collect();
    assert_eq!(health.len(), 1);
    let (h, at) = health[0];
    assert_eq!(at, clock.now());
    assert_eq!((h.soc_pct, h.voltage_v, h.current_a), (33.0, 27.25, -4.5));
    assert_eq!((h.motor_max_index, h.motor_max_c), (5, 61.0));
    assert_eq!(h.foot_force, [5, 6, 7, 8]);
}

#[test]
fn a_critical_battery_or_a_hot_motor_stops_the_robot_with_its_own_reason() {
    use crate::safety::robot_health::Health;
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    let health = |soc: f64, motor: f64| Health {
        soc_pct: soc,
        voltage_v: 27.0,
        current_a: -4.0,
        motor_max_c: motor,
        motor_max_index: 2,
        foot_force: [1, 2, 3, 4],
    };
    let telemetry = |h: &Harness| -> Vec<msgs::Telemetry> {
        let ch = h.cfg.lcm.channels.telemetry.clone();
        h.sent
            .iter()
            .filter(|(o, _)| o.channel == ch)
            .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
            .collect()
    };
    // Low: a warning, the robot keeps going.
    let at = h.clock.now();
    h.tx.send(Input::Health(health(20.0, 50.0), at).into())
        .unwrap();
    h.run_frames(1.0);
    let t = telemetry(&h);
    let last = t.last().unwrap();
    assert_eq!(last.health_level, msgs::Telemetry::HEALTH_WARN);
    assert_eq!(
        (
            last.battery_soc_pct,
            last.battery_voltage_v,
            last.battery_current_a
        ),
        (20.0, 27.0, -4.0)
    );
    assert_eq!(
        (last.motor_temp_max_c, last.motor_temp_max_index),
        (50.0, 2)
    );
    assert_eq!(last.foot_force, [1, 2, 3, 4]);
    assert!(last.health_age_s >= 0.9, "{}", last.health_age_s);
    assert!(last.events.iter().any(|e| e.contains("battery low: 20 %")));
    assert!(Harness::moving(&h.commands()));
    // Critical: the very next command is a stop naming it.
    let at = h.clock.now();
    h.tx.send(Input::Health(health(9.0, 50.0), at).into())
        .unwrap();
    h.pump();
    let cmds = h.commands();
    let (first, when) = cmds.first().unwrap();
    assert!(first.stop && first.stop_reasons as u32 & reason::BATTERY_CRITICAL != 0);
    assert_eq!(*when, h.now(), "at once, not at the next tick");
    // START does not clear it while the charge is critical; the charge coming back does not
    // move the robot either: it waits for START.
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(0.5);
    assert!(h.commands().iter().all(|(c, _)| c.stop));
    let at = h.clock.now();
    h.tx.send(Input::Health(health(14.0, 50.0), at).into())
        .unwrap();
    h.run_frames(1.0);
    let cmds = h.commands();
    assert!(
        cmds.iter()
            .all(|(c, _)| c.stop && c.stop_reasons as u32 == reason::BATTERY_CRITICAL),
        "latched until START: {cmds:?}"
    );
    h.operator(msgs::OperatorCommand::START);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    // A motor at its critical temperature: its own reason.
    let at = h.clock.now();
    h.tx.send(Input::Health(health(14.0, 90.0), at).into())
        .unwrap();
    h.pump();
    let cmds = h.commands();
    assert!(
        cmds.iter()
            .any(|(c, _)| c.stop && c.stop_reasons as u32 & reason::MOTOR_OVERHEAT != 0),
        "{cmds:?}"
    );
    let summary = h.finish();
    assert!(
        summary.stops.iter().any(|s| s.contains("battery critical")),
        "{:?}",
        summary.stops
    );
    assert!(
        summary.stops.iter().any(|s| s.contains("motor overheat")),
        "{:?}",
        summary.stops
    );
}

/// A robot link whose robot's side the test decides; it keeps what it was handed.
struct ScriptedLink {
    delivery: Arc<Mutex<link::Delivery>>,
    handed: Arc<Mutex<Vec<link::Commanded>>>,
}

impl link::RobotLink for ScriptedLink {
    fn send(&mut self, cmd: link::Commanded) -> Result<(), RuntimeError> {
        lock(&self.handed).push(cmd);
        Ok(())
    }
    fn delivery(&mut self) -> link::Delivery {
        lock(&self.delivery).clone()
    }
}

#[test]
fn a_link_nobody_hears_holds_a_stop_of_its_own_until_the_robot_is_matched() {
    use link::{Delivery, LinkState};
    let mut h = Harness::new(false);
    let not_delivering = Delivery {
        state: LinkState::NotDelivering,
        detail: "no sport service reads unitree_api::msg::dds_::Request_ on \
                 rt/api/sport/request (1 announces unitree_api::msg::Request_: it gets nothing)"
            .into(),
    };
    let delivery = Arc::new(Mutex::new(not_delivering.clone()));
    let handed = Arc::new(Mutex::new(Vec::new()));
    h.loops.geometric.link = Box::new(ScriptedLink {
        delivery: Arc::clone(&delivery),
        handed: Arc::clone(&handed),
    });
    let ch = h.cfg.lcm.channels.telemetry.clone();
    let telemetry = |h: &mut Harness| -> Vec<msgs::Telemetry> {
        std::mem::take(&mut h.sent)
            .into_iter()
            .filter(|(o, _)| o.channel == ch)
            .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
            .collect()
    };
    telemetry(&mut h);
    // Everything else healthy, but nobody hears the commands: stops only, never RUNNING.
    h.run_frames(1.0);
    let shown = telemetry(&mut h);
    assert!(!shown.is_empty());
    for t in &shown {
        assert_ne!(t.state, msgs::Telemetry::STATE_RUNNING, "{t:?}");
        assert!(t.stop_reasons as u32 & reason::ROBOT_LINK != 0);
        assert_eq!((t.v, t.w), (0.0, 0.0));
        assert_eq!(t.link_state, msgs::Telemetry::LINK_NOT_DELIVERING);
        assert!(t.link_detail.contains("unitree_api::msg::Request_"));
    }
    assert!(
        shown
            .last()
            .unwrap()
            .events
            .iter()
            .any(|e| e.contains("robot link not delivering")),
        "{:?}",
        shown.last().unwrap().events
    );
    let stops_only = |handed: &Mutex<Vec<link::Commanded>>| {
        std::mem::take(&mut *lock(handed))
            .iter()
            .all(|c| c.reasons & reason::ROBOT_LINK != 0 && c.command == Command::STOP)
    };
    assert!(!lock(&handed).is_empty());
    assert!(stops_only(&handed));
    // The robot's reader appears late: the loop moves on its own (a held reason, not a latch).
    *lock(&delivery) = Delivery {
        state: LinkState::Delivering,
        detail: "1 sport service of unitree_api::msg::dds_::Request_".into(),
    };
    h.run_frames(1.0);
    let shown = telemetry(&mut h);
    let last = shown.last().unwrap();
    assert_eq!(last.state, msgs::Telemetry::STATE_RUNNING);
    assert_eq!(last.link_state, msgs::Telemetry::LINK_DELIVERING);
    assert!(
        lock(&handed)
            .iter()
            .any(|c| c.reasons == 0 && c.command.v > 0.05),
        "moving once matched"
    );
    // It goes away: the next step stops.
    *lock(&delivery) = not_delivering;
    lock(&handed).clear();
    let next = h.now() + FRAME;
    h.run_until(next);
    h.frame();
    let cmds = h.commands();
    assert!(
        !cmds.is_empty() && cmds.iter().all(|(c, _)| c.stop),
        "{cmds:?}"
    );
    assert!(stops_only(&handed));
    let summary = h.finish();
    assert_eq!(summary.stops, ["robot link not delivering"]);
    assert!(summary.link_delivered);
    assert!(
        summary.link.starts_with("not delivering: "),
        "{}",
        summary.link
    );
}

#[test]
fn an_lcm_link_says_it_cannot_know_and_does_not_stop() {
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    let ch = h.cfg.lcm.channels.telemetry.clone();
    let last = h
        .sent
        .iter()
        .rev()
        .find(|(o, _)| o.channel == ch)
        .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
        .unwrap();
    assert_eq!(last.state, msgs::Telemetry::STATE_RUNNING);
    assert_eq!(last.link_state, msgs::Telemetry::LINK_UNCONFIRMED);
    assert!(
        last.link_detail.contains("cannot tell"),
        "{}",
        last.link_detail
    );
    assert_eq!(last.checks_off, 0);
}

#[test]
fn the_go2_link_is_not_delivering_with_only_a_mistyped_reader_and_stands_again_after_a_loss() {
    use crate::transport::go2::SportCall;
    use link::LinkState;
    let clock = ManualClock::new(0);
    let period = Duration::from_millis(20);
    let mut cycle = link::Go2Cycle::new(clock.now(), period);
    let shared = Shared::new(Verifier::new(KEY, 5.0));
    let (tx, _rx) = mpsc::sync_channel(QUEUE);
    let mut robot = FakeSport {
        others: vec!["unitree_api::msg::Request_".into()],
        ..Default::default()
    };
    let go = |at| Commanded {
        command: Command { v: 0.3, w: 0.0 },
        reasons: 0,
        at,
    };
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        false,
        &shared,
        &tx,
    );
    assert!(robot.sent.is_empty());
    let d = cycle.delivery();
    assert_eq!(d.state, LinkState::NotDelivering);
    assert!(
        d.detail.contains("unitree_api::msg::dds_::Request_")
            && d.detail.contains("unitree_api::msg::Request_"),
        "both type names: {}",
        d.detail
    );
    // A reader of ours beside it in the same participant: no write could leave the other
    // out, so nothing is written.
    robot.readers = 1;
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        false,
        &shared,
        &tx,
    );
    assert!(robot.sent.is_empty());
    assert_eq!(cycle.delivery().state, LinkState::NotDelivering);
    assert!(cycle.delivery().detail.contains("shares a participant"));
    // The sport service alone: delivering; it goes: not delivering, and when it is back it
    // is balance-stood before the next Move.
    robot.others.clear();
    for _ in 0..40 {
        cycle.run(
            &mut robot,
            clock.now(),
            Some(go(clock.now())),
            false,
            &shared,
            &tx,
        );
        clock.advance(period);
    }
    assert_eq!(cycle.delivery().state, LinkState::Delivering);
    assert!(robot.calls().contains(&SportCall::forward(0.3, 0.0)));
    robot.readers = 0;
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        false,
        &shared,
        &tx,
    );
    assert_eq!(cycle.delivery().state, LinkState::NotDelivering);
    assert!(robot.calls().is_empty());
    robot.readers = 1;
    clock.advance(period);
    cycle.run(
        &mut robot,
        clock.now(),
        Some(go(clock.now())),
        false,
        &shared,
        &tx,
    );
    assert_eq!(robot.calls(), [SportCall::BalanceStand]);
}

#[test]
fn depth_at_the_command_rate_gives_one_command_per_frame_with_no_bursts() {
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    h.commands();
    // Two seconds of frames at 30 Hz, each up to 4 ms early or late.
    let start = h.now();
    for k in 0..60u32 {
        let jitter = Duration::from_millis(u64::from(k * 7 % 9));
        let at = start + FRAME * (k + 1) + jitter - Duration::from_millis(4);
        h.run_until(at);
        h.frame();
    }
    let end = h.now();
    let cmds = h.commands();
    let times: Vec<Duration> = cmds.iter().map(|(_, t)| *t).collect();
    let rate = (times.len() - 1) as f64 / (end - times[0]).as_secs_f64();
    assert!((rate - 30.0).abs() < 1.0, "{rate} Hz: {times:?}");
    let shortest = times
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64())
        .fold(f64::INFINITY, f64::min);
    assert!(
        shortest > 0.02,
        "a burst: {shortest} s between two commands"
    );
    assert!(
        cmds.iter().all(|(c, _)| c.depth_utime != 0),
        "a re-send between frames"
    );
    // Frames stop: the re-sends fill the gap, a period and a quarter after the last frame's
    // command, then every period.
    h.run_until(end + Duration::from_millis(200));
    let gaps: Vec<f64> = std::iter::once(end)
        .chain(
            h.commands()
                .iter()
                .filter(|(c, _)| !c.stop)
                .map(|(_, t)| *t),
        )
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64())
        .collect();
    let p = 1.0 / h.cfg.runtime.command_hz;
    assert!((gaps[0] - 1.25 * p).abs() < 1e-6, "{gaps:?}");
    assert!(gaps[1..].iter().all(|g| (g - p).abs() < 1e-6), "{gaps:?}");
}

#[test]
fn telemetry_flags_a_depth_check_switched_off() {
    let mut h = Harness::new(false);
    h.loops.geometric.cfg.safety.depth.enabled = false;
    h.run_frames(0.5);
    let ch = h.cfg.lcm.channels.telemetry.clone();
    let last = h
        .sent
        .iter()
        .rev()
        .find(|(o, _)| o.channel == ch)
        .map(|(o, _)| msgs::Telemetry::decode(&o.bytes).unwrap())
        .unwrap();
    assert_eq!(last.checks_off, msgs::Telemetry::CHECK_DEPTH);
}

#[test]
fn a_square_approach_to_a_wall_is_stopped_by_the_planner_not_by_the_depth_check() {
    let mut h = Harness::new(false);
    h.run_frames(1.0);
    assert!(Harness::moving(&h.commands()));
    let mount = CameraMount::default();
    let intr = TEST_CAMERA;
    let mut seed = 0x9e37_79b9_u32;
    let mut cmds = Vec::new();
    // From 1.2 m to 0.4 m, 1 cm a frame: each pixel sees the floor where it is nearer than
    // the wall, else the wall, with up to +-8 mm of noise. Below about 0.62 m the wall hides
    // the whole floor region of this camera and only the noise spreads the depths.
    for cm in (40..=120u16).rev() {
        let next = h.now() + FRAME;
        h.run_until(next);
        let state = msgs::RobotState::default().encode().unwrap();
        let ch = h.cfg.lcm.channels.state.clone();
        h.feed(&ch, &state);
        h.seq += 1;
        let wall_m = f64::from(cm) / 100.0;
        let depth = (0..intr.height)
            .flat_map(|v| (0..intr.width).map(move |u| (u, v)))
            .map(|(_, v)| {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                let noise = f64::from(seed % 17) - 8.0;
                let row = f64::from(v) + 0.5 - intr.cy;
                let floor = if row > 0.0 {
                    mount.height_m * intr.fy / row
                } else {
                    f64::INFINITY
                };
                (floor.min(wall_m) * 1000.0 + noise).round() as u16
            })
            .collect();
        let frame = DepthFrame::new(depth, intr, mount, 0.0).unwrap();
        let utime = 1_000_000 + h.seq * 33_333;
        let bytes = convert::depth_message(&frame, utime, h.seq)
            .encode()
            .unwrap();
        let ch = h.cfg.lcm.channels.depth.clone();
        h.feed(&ch, &bytes);
        h.pump();
        cmds.extend(h.commands().into_iter().map(|(c, _)| (cm, c)));
    }
    assert!(
        cmds.iter()
            .all(|(_, c)| c.stop_reasons as u32 & reason::DEPTH_BLIND == 0),
        "a depth-blind stop at the wall: {:?}",
        cmds.iter()
            .find(|(_, c)| c.stop_reasons as u32 & reason::DEPTH_BLIND != 0)
    );
    // Near the wall the planner itself has stopped driving forward, and no stop reason holds
    // the robot: it is free to turn away.
    let near: Vec<_> = cmds.iter().filter(|(cm, _)| *cm <= 45).collect();
    assert!(!near.is_empty());
    assert!(
        near.iter()
            .all(|(_, c)| c.stop_reasons == 0 && c.v.abs() < 0.05),
        "{near:?}"
    );
}
