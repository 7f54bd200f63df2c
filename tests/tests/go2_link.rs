//! The runtime's Go2 link against a robot-side DDS endpoint on loopback, in real time: the
//! runtime runs on its own thread with the system clock, depth frames go in through its bus
//! handlers, and the endpoint plays the robot (odometry out, requests in).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use semgeonav_bridge::config::{BridgeConfig, LinkKind};
use semgeonav_bridge::convert;
use semgeonav_bridge::msgs::{self, LcmMessage};
use semgeonav_bridge::process::clock::utime_now;
use semgeonav_bridge::runtime::{Hooks, RunSummary, Runtime, RuntimeError};
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::transport::lcm::{Outgoing, Publisher, Subscription};
use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics, Pose2};
use semgeonav_hil::sim::oracle::OracleSource;

/// The small depth camera of the test frames (and of the runtime's configuration).
const TEST_CAMERA: Intrinsics = semgeonav_hil::sim::render::SMALL_CAMERA;

/// The runtime on its own thread, fed through its bus handlers.
struct Harness {
    subs: Vec<Subscription>,
    out: Receiver<Outgoing>,
    shutdown: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<RunSummary, RuntimeError>>>,
    cfg: BridgeConfig,
    seq: i64,
    signer: Signer,
}

/// The operator key of the test runtime.
const KEY: OperatorKey = OperatorKey::from_bytes([0x42; semgeonav_bridge::safety::auth::KEY_LEN]);

impl Harness {
    fn with(cfg: BridgeConfig) -> Self {
        // The oracle heads for a goal 10 m ahead in the odometry frame.
        let oracle = OracleSource::new(Default::default(), 1, Pose2::new(10.0, 0.0, 0.0));
        let rt = Runtime::new(cfg.clone(), Box::new(oracle), KEY).unwrap();
        let subs = rt.subscriptions();
        let (publisher, out) = Publisher::in_memory();
        let shutdown = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&shutdown);
        let thread = std::thread::spawn(move || rt.run(publisher, flag, Hooks::default()));
        Self {
            subs,
            out,
            shutdown,
            thread: Some(thread),
            cfg,
            seq: 0,
            signer: Signer::new(KEY),
        }
    }

    fn feed(&mut self, channel: &str, bytes: &[u8]) {
        let sub = self.subs.iter_mut().find(|s| s.channel == channel).unwrap();
        (sub.handler)(bytes, Instant::now());
    }

    /// One depth frame without odometry (odometry comes over DDS).
    fn frame_depth_only(&mut self) {
        self.seq += 1;
        let intr = TEST_CAMERA;
        // A far wall, sloping 1 mm per column (the depth check refuses a perfectly flat one).
        let depth = (0..80 * 60).map(|i| 8000 + (i % 80) as u16).collect();
        let frame = DepthFrame::new(depth, intr, CameraMount::default(), 0.0).unwrap();
        let bytes = convert::depth_message(&frame, 1_000_000 + self.seq * 33_333, self.seq)
            .encode()
            .unwrap();
        let ch = self.cfg.lcm.channels.depth.clone();
        self.feed(&ch, &bytes);
    }

    /// An operator command signed with the operator key.
    fn operator(&mut self, command: i8) {
        let mut msg = msgs::OperatorCommand {
            command,
            source: "test".into(),
            ..Default::default()
        };
        let ch = self.cfg.lcm.channels.operator.clone();
        let bytes = self.signer.sign(&ch, &mut msg, utime_now()).unwrap();
        self.feed(&ch, &bytes);
    }

    /// The telemetry published since the last call.
    fn telemetry(&self) -> Vec<msgs::Telemetry> {
        self.out
            .try_iter()
            .filter(|o| o.channel == self.cfg.lcm.channels.telemetry)
            .map(|o| msgs::Telemetry::decode(&o.bytes).unwrap())
            .collect()
    }

    fn stop(mut self) -> RunSummary {
        self.shutdown.store(true, Ordering::SeqCst);
        self.thread.take().unwrap().join().unwrap().unwrap()
    }
}

#[test]
fn the_go2_link_stands_moves_stops_and_damps_over_dds() {
    use semgeonav_bridge::transport::go2::{LOOPBACK, SportModeState, api_id};
    use semgeonav_hil::go2::endpoint::Go2Endpoint;
    let domain = 71;
    let mut endpoint = Go2Endpoint::new(domain, &LOOPBACK).unwrap();
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    cfg.robot.link = LinkKind::Go2;
    cfg.robot.go2.domain_id = domain;
    cfg.robot.go2.networks = vec!["127.0.0.1".into()];
    // The configured camera is the one the test frames come from.
    cfg.planner.camera.intrinsics = TEST_CAMERA;
    let mut h = Harness::with(cfg);
    assert!(
        endpoint.wait_matched(Duration::from_secs(10)).unwrap(),
        "DDS match"
    );
    let mut requests = Vec::new();
    // The robot's odometry comes over DDS; the depth frames over the bus handlers.
    let run = |h: &mut Harness,
               endpoint: &mut Go2Endpoint,
               requests: &mut Vec<semgeonav_bridge::transport::go2::Request>,
               secs: f64,
               depth: bool| {
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < secs {
            let state = SportModeState {
                position: [1.0, 2.0, 0.3],
                ..Default::default()
            };
            endpoint.publish_state(&state).unwrap();
            if depth {
                h.frame_depth_only();
            }
            requests.extend(endpoint.take_requests());
            std::thread::sleep(Duration::from_millis(33));
        }
    };
    run(&mut h, &mut endpoint, &mut requests, 2.5, true);
    let ids: Vec<i64> = requests.iter().map(|r| r.header.identity.api_id).collect();
    let first_move = ids.iter().position(|&a| a == api_id::MOVE).expect("Moves");
    // Stopped at start (no streams yet): StopMove; then BalanceStand before any Move.
    let stand = ids
        .iter()
        .position(|&a| a == api_id::BALANCE_STAND)
        .expect("BalanceStand");
    assert!(stand < first_move, "no Move before BalanceStand: {ids:?}");
    assert!(
        ids[..stand].iter().all(|&a| a == api_id::STOP_MOVE),
        "{ids:?}"
    );
    let moving = requests[first_move..]
        .iter()
        .filter(|r| r.header.identity.api_id == api_id::MOVE)
        .filter_map(|r| r.move_params().ok())
        .any(|p| p.x > 0.05);
    assert!(moving, "{ids:?}");
    // Depth stalls: StopMove.
    let before = requests.len();
    run(&mut h, &mut endpoint, &mut requests, 0.6, false);
    assert!(
        requests[before..]
            .iter()
            .any(|r| r.header.identity.api_id == api_id::STOP_MOVE),
        "StopMove after the depth stall"
    );
    // E-stop: Damp.
    h.operator(msgs::OperatorCommand::ESTOP);
    let before = requests.len();
    run(&mut h, &mut endpoint, &mut requests, 0.5, true);
    let after: Vec<i64> = requests[before..]
        .iter()
        .map(|r| r.header.identity.api_id)
        .collect();
    assert!(after.contains(&api_id::DAMP), "{after:?}");
    assert!(!after.contains(&api_id::MOVE), "{after:?}");
    let summary = h.stop();
    assert_eq!(summary.malformed, [0; 6]);
}

#[test]
fn a_go2_whose_request_reader_announces_another_type_is_never_running_and_gets_nothing() {
    use semgeonav_bridge::transport::go2::{
        LOOPBACK, REQUEST_TOPIC, REQUEST_TYPE_NAME, Request, SPORT_MODE_STATE_TOPIC,
        SPORT_MODE_STATE_TYPE_NAME, SportModeState, api_id, dds,
    };
    use semgeonav_hil::go2::endpoint::Go2Endpoint;
    let domain = 72;
    const MISTYPED: &str = "unitree_api::msg::Request_";
    // A robot whose sport service announces another type name; its state is fine.
    let peer = dds::participant(domain, &LOOPBACK).unwrap();
    let mut wrong =
        dds::reader::<Request>(&peer, REQUEST_TOPIC, MISTYPED, dds::reliable_qos(64)).unwrap();
    let state_writer = dds::writer::<SportModeState>(
        &peer,
        SPORT_MODE_STATE_TOPIC,
        SPORT_MODE_STATE_TYPE_NAME,
        dds::reliable_qos(1),
    )
    .unwrap();
    let mut cfg = BridgeConfig::default();
    cfg.runtime.require_start = false;
    cfg.robot.link = LinkKind::Go2;
    cfg.robot.go2.domain_id = domain;
    cfg.robot.go2.networks = vec!["127.0.0.1".into()];
    cfg.planner.camera.intrinsics = TEST_CAMERA;
    let mut h = Harness::with(cfg);
    // Balance-standing: a robot that takes Moves.
    let state = SportModeState {
        position: [1.0, 2.0, 0.3],
        mode: semgeonav_bridge::transport::go2::mode::BALANCE_STAND,
        ..Default::default()
    };
    let (mut misdelivered, mut skipped) = (0, 0);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2) {
        state_writer
            .write(state.clone(), Some(rustdds::Timestamp::now()))
            .unwrap();
        h.frame_depth_only();
        misdelivered += dds::drain(&mut wrong, REQUEST_TOPIC, &mut skipped).len();
        std::thread::sleep(Duration::from_millis(33));
    }
    let shown = h.telemetry();
    assert!(shown.len() > 10, "{} telemetry messages", shown.len());
    for t in &shown {
        assert_ne!(t.state, msgs::Telemetry::STATE_RUNNING, "{t:?}");
        assert!(t.stop_reasons & msgs::Telemetry::STOP_ROBOT_LINK != 0);
        assert_eq!((t.v, t.w), (0.0, 0.0));
    }
    let last = shown.last().unwrap();
    assert_eq!(last.link_state, msgs::Telemetry::LINK_NOT_DELIVERING);
    assert!(
        last.link_detail.contains(REQUEST_TYPE_NAME) && last.link_detail.contains(MISTYPED),
        "both type names: {}",
        last.link_detail
    );
    assert_eq!(misdelivered, 0, "the mistyped reader got requests");

    // The real sport service comes late, beside the mistyped one: it stands, moves, and
    // the mistyped reader still gets nothing.
    let mut endpoint = Go2Endpoint::new(domain, &LOOPBACK).unwrap();
    let mut requests = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        endpoint.publish_state(&state).unwrap();
        h.frame_depth_only();
        requests.extend(endpoint.take_requests());
        misdelivered += dds::drain(&mut wrong, REQUEST_TOPIC, &mut skipped).len();
        std::thread::sleep(Duration::from_millis(33));
    }
    let ids: Vec<i64> = requests.iter().map(|r| r.header.identity.api_id).collect();
    assert!(ids.contains(&api_id::BALANCE_STAND), "{ids:?}");
    let moves = ids.iter().filter(|&&a| a == api_id::MOVE).count();
    assert!(moves > 20, "{ids:?}");
    let last = h.telemetry().pop().unwrap();
    assert_eq!(
        last.link_state,
        msgs::Telemetry::LINK_DELIVERING,
        "{}",
        last.link_detail
    );
    assert_eq!(last.state, msgs::Telemetry::STATE_RUNNING);
    std::thread::sleep(Duration::from_millis(300));
    misdelivered += dds::drain(&mut wrong, REQUEST_TOPIC, &mut skipped).len();
    eprintln!(
        "{} requests to the sport service ({moves} Moves), {misdelivered} to the reader of \
         another type",
        requests.len()
    );
    assert_eq!(misdelivered, 0, "the mistyped reader got requests");
    let summary = h.stop();
    assert!(summary.link_delivered);
}
