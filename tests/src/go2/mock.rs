//! The mocked Go2: a DDS participant that plays the robot's sport service for
//! hardware-in-the-loop tests (`semgeonav-hil mock-go2`). It takes `rt/api/sport/request`
//! through [`Go2Endpoint`] (the same DDS types and QoS the bridge's link uses against the
//! real robot), runs each request through the sport service's state machine
//! ([`crate::go2::sport::SportService`]), hands the resulting velocity to the
//! simulator's robot, and publishes `rt/sportmodestate` from the robot's pose at `state_hz`.
//! Every request is logged with its arrival time, what the service did with it and the mode
//! before and after. The simulator (`sim::run`) can serve the camera over LCM beside it.
//!
//! Fault injection ([`Go2Faults`]), for the bridge's watchdogs:
//!
//! | key | default | what |
//! |---|---|---|
//! | `drop_requests` | 0 | fraction of requests lost before the service sees them |
//! | `delay_requests_s` | 0 | every request acted on this much later |
//! | `duplicate_requests` | false | every request acted on twice |
//! | `drop_state` | 0 | fraction of SportModeState samples not sent |
//! | `delay_state_s` | 0 | every SportModeState sent this much later |
//! | `duplicate_state` | false | every SportModeState sent twice |
//! | `silent_after_s` | none | no SportModeState from this time on ... |
//! | `silent_for_s` | none | ... for this long (none: for good) |
//!
//! Drops are drawn from a generator seeded with `seed`, so a run is repeatable.

use std::collections::VecDeque;
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::go2::sport::{SportConfig, SportMode, SportService, Verdict};
use semgeonav_core::control::Command;
use serde::Serialize;

use crate::go2::endpoint::Go2Endpoint;
use semgeonav_bridge::process::sync::lock;
use semgeonav_bridge::transport::go2::{
    Go2Error, LowState, Request, Response, ResponseHeader, ResponseStatus, SportCall,
    SportModeState, TimeSpec, VIDEO_API_GET_IMAGE_SAMPLE, api_name,
};

/// Faults to inject (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Go2Faults {
    /// Fraction of requests lost, 0-1.
    pub drop_requests: f64,
    /// Delay before a request is acted on, seconds.
    pub delay_requests_s: f64,
    /// Act on every request twice.
    pub duplicate_requests: bool,
    /// Fraction of SportModeState samples not sent, 0-1.
    pub drop_state: f64,
    /// Delay of every SportModeState, seconds.
    pub delay_state_s: f64,
    /// Send every SportModeState twice.
    pub duplicate_state: bool,
    /// No SportModeState from this time on, seconds.
    pub silent_after_s: Option<f64>,
    /// For this long (none: for good), seconds.
    pub silent_for_s: Option<f64>,
    /// A leg motor (0-11) that overheats: from `overheat_at_s` its temperature climbs
    /// [`OVERHEAT_RATE_C_PER_S`] from 40 C to 100 C.
    pub overheat_motor: Option<usize>,
    /// When it starts to, seconds.
    pub overheat_at_s: f64,
}

/// How fast an overheating motor warms, degrees C per second.
pub const OVERHEAT_RATE_C_PER_S: f64 = 10.0;

/// The battery the mock reports on `rt/lowstate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// State of charge at the mock's epoch, percent.
    pub start_pct: f64,
    /// Drain, percent per second.
    pub drain_pct_per_s: f64,
}

impl Default for Battery {
    fn default() -> Self {
        Self {
            start_pct: 80.0,
            drain_pct_per_s: 0.0,
        }
    }
}

impl Go2Faults {
    fn silent(&self, t: f64) -> bool {
        self.silent_after_s
            .is_some_and(|from| t >= from && self.silent_for_s.is_none_or(|d| t < from + d))
    }
}

/// Settings of the mocked Go2.
#[derive(Debug, Clone)]
pub struct MockGo2Config {
    /// DDS domain.
    pub domain_id: u16,
    /// Networks DDS may use (resolved addresses; empty: every interface).
    pub networks: Vec<IpAddr>,
    /// The sport service's timing and power-on mode.
    pub sport: SportConfig,
    /// SportModeState rate, Hz (the Go2 sends 50 Hz... and more; 50 here).
    pub state_hz: f64,
    /// Faults to inject.
    pub faults: Go2Faults,
    /// The battery on `rt/lowstate`.
    pub battery: Battery,
    /// Seed of the drop draws.
    pub seed: u64,
}

impl Default for MockGo2Config {
    fn default() -> Self {
        Self {
            domain_id: 0,
            networks: Vec::new(),
            sport: SportConfig::default(),
            state_hz: 50.0,
            faults: Go2Faults::default(),
            battery: Battery::default(),
            seed: 0,
        }
    }
}

/// The simulated body the state reports: world-frame pose and body-frame velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Body {
    /// Position, metres.
    pub x: f64,
    /// Position, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
    /// Forward speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
}

/// One request as the mock received it.
#[derive(Debug, Clone, Serialize)]
pub struct LoggedRequest {
    /// Arrival, seconds from the mock's epoch.
    pub t_s: f64,
    /// Arrival, microseconds since the Unix epoch.
    pub utime: i64,
    /// When the service acted on it (after an injected delay), seconds; none if dropped.
    pub acted_s: Option<f64>,
    /// `header.identity.id`.
    pub id: i64,
    /// `header.identity.api_id`.
    pub api_id: i64,
    /// Damp, BalanceStand, StopMove, StandUp, Move or the number.
    pub name: String,
    /// The parameter (Move's JSON).
    pub parameter: String,
    /// Accepted, `ignored: why`, `dropped` (fault), or `duplicate` (its fault copy).
    pub verdict: String,
    /// Mode before.
    pub mode_before: &'static str,
    /// Mode after.
    pub mode_after: &'static str,
}

/// What the mock did, for a report.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MockGo2Report {
    /// Every request, in arrival order (a duplicated one twice).
    pub requests: Vec<LoggedRequest>,
    /// SportModeState samples sent.
    pub states_sent: u64,
    /// LowState samples sent (at the SportModeState rate, never withheld).
    pub low_states_sent: u64,
    /// GetImageSample requests answered with a frame.
    pub video_frames_served: u64,
    /// Video-service requests answered with an error (no frame yet, another API).
    pub video_errors: u64,
    /// Samples held back by `drop_state` or silence.
    pub states_withheld: u64,
    /// Undecodable request samples skipped.
    pub skipped_samples: u64,
}

#[derive(Debug, Default)]
struct Shared {
    body: Body,
    velocity: Command,
    report: MockGo2Report,
    /// The front camera's latest frame, a JPEG, for the video service.
    image: Option<Vec<u8>>,
}

/// The mocked Go2, running on its own thread until [`MockGo2::finish`].
pub struct MockGo2 {
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    epoch: Instant,
}

/// splitmix64: enough for repeatable drop draws.
#[derive(Debug, Clone)]
struct Draws(u64);

impl Draws {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The SportModeState the Go2 would send for `body` in `mode` at wall time `utime`.
pub fn sport_state(body: &Body, mode: SportMode, utime: i64) -> SportModeState {
    let (s, c) = (body.yaw.sin(), body.yaw.cos());
    let (half_s, half_c) = ((body.yaw / 2.0).sin(), (body.yaw / 2.0).cos());
    let mut state = SportModeState {
        stamp: TimeSpec {
            sec: (utime / 1_000_000) as i32,
            nanosec: ((utime % 1_000_000) * 1000) as u32,
        },
        mode: mode.code(),
        position: [body.x as f32, body.y as f32, 0.3],
        body_height: 0.3,
        // World-frame velocity, as the Go2 reports it.
        velocity: [(body.v * c) as f32, (body.v * s) as f32, 0.0],
        yaw_speed: body.w as f32,
        ..Default::default()
    };
    state.imu_state.rpy = [0.0, 0.0, body.yaw as f32];
    state.imu_state.quaternion = [half_c as f32, 0.0, 0.0, half_s as f32];
    state.imu_state.gyroscope = [0.0, 0.0, body.w as f32];
    state.imu_state.accelerometer = [0.0, 0.0, 9.81];
    state
}

/// The low-level state at `t` seconds from the epoch: the battery draining from its start
/// charge (pack voltage from 25 V empty to 33.6 V full, a discharge current growing with the
/// speed), leg motors at 38-40 C but for an overheating one, and the foot forces of a robot
/// on its feet (none while damping).
pub fn low_state(cfg: &MockGo2Config, t: f64, body: &Body, mode: SportMode) -> LowState {
    let soc = (cfg.battery.start_pct - cfg.battery.drain_pct_per_s * t).clamp(0.0, 100.0);
    let mut s = LowState::default();
    s.bms_state.soc = soc.round() as u8;
    s.bms_state.current = -((2.0 + 10.0 * body.v.abs()) * 1000.0) as i32;
    s.power_v = (25.0 + 8.6 * soc / 100.0) as f32;
    s.power_a = -(2.0 + 10.0 * body.v.abs()) as f32;
    for (i, m) in s.motor_state.iter_mut().take(12).enumerate() {
        m.temperature = 38 + (i % 3) as u8;
    }
    if let Some(i) = cfg.faults.overheat_motor.filter(|&i| i < 12)
        && t >= cfg.faults.overheat_at_s
    {
        let c = 40.0 + OVERHEAT_RATE_C_PER_S * (t - cfg.faults.overheat_at_s);
        s.motor_state[i].temperature = c.min(100.0) as u8;
    }
    let on_feet = !matches!(mode, SportMode::Damping);
    s.foot_force = if on_feet {
        [120, 118, 131, 125]
    } else {
        [0; 4]
    };
    s
}

/// Poll period of the request reader.
const POLL: Duration = Duration::from_millis(2);

impl MockGo2 {
    /// Joins the DDS domain and starts the service. Times in the report count from `epoch`.
    ///
    /// # Errors
    /// [`Go2Error::Create`] if the DDS participant or its endpoints cannot be created.
    pub fn start(cfg: MockGo2Config, epoch: Instant) -> Result<Self, Go2Error> {
        let mut endpoint = Go2Endpoint::new(cfg.domain_id, &cfg.networks)?;
        let shared = Arc::new(Mutex::new(Shared::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (shared, stop) = (Arc::clone(&shared), Arc::clone(&stop));
            std::thread::Builder::new()
                .name("mock-go2".into())
                .spawn(move || serve(&cfg, &mut endpoint, &shared, &stop, epoch))
                .map_err(|e| Go2Error::Cdr(format!("cannot start the mock's thread: {e}")))?
        };
        Ok(Self {
            shared,
            stop,
            thread: Some(thread),
            epoch,
        })
    }

    /// The time base of the report.
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    /// The simulated body now (reported in the next SportModeState).
    pub fn set_body(&self, body: Body) {
        lock(&self.shared).body = body;
    }

    /// The front camera's latest frame (a JPEG), served to GetImageSample requests on
    /// `rt/api/videohub/request`.
    pub fn set_image(&self, jpeg: Vec<u8>) {
        lock(&self.shared).image = Some(jpeg);
    }

    /// The velocity the sport service walks at now.
    pub fn velocity(&self) -> Command {
        lock(&self.shared).velocity
    }

    /// The requests so far.
    pub fn requests(&self) -> Vec<LoggedRequest> {
        lock(&self.shared).report.requests.clone()
    }

    /// Stops the service and returns its report.
    pub fn finish(mut self) -> MockGo2Report {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        std::mem::take(&mut lock(&self.shared).report)
    }
}

impl Drop for MockGo2 {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A request waiting for its (delayed) turn: due time, the request, its log index.
type Pending = (f64, Request, usize);

fn serve(
    cfg: &MockGo2Config,
    endpoint: &mut Go2Endpoint,
    shared: &Mutex<Shared>,
    stop: &AtomicBool,
    epoch: Instant,
) {
    let faults = &cfg.faults;
    let mut service = SportService::new(cfg.sport.clone());
    let mut draws = Draws(cfg.seed ^ 0x6f32_6d6f_636b);
    let mut pending: VecDeque<Pending> = VecDeque::new();
    let mut states: VecDeque<(f64, SportModeState)> = VecDeque::new();
    let state_dt = 1.0 / cfg.state_hz.max(1.0);
    let mut next_state = 0.0;
    let mut next_low = 0.0;
    while !stop.load(Ordering::SeqCst) {
        let t = epoch.elapsed().as_secs_f64();
        for r in endpoint.take_requests() {
            let mut g = lock(shared);
            let mode = service.mode(t).name();
            let entry = LoggedRequest {
                t_s: t,
                utime: semgeonav_bridge::process::clock::utime_now(),
                acted_s: None,
                id: r.header.identity.id,
                api_id: r.header.identity.api_id,
                name: api_name(r.header.identity.api_id)
                    .map_or_else(|| r.header.identity.api_id.to_string(), str::to_owned),
                parameter: r.parameter.clone(),
                verdict: String::new(),
                mode_before: mode,
                mode_after: mode,
            };
            if faults.drop_requests > 0.0 && draws.unit() < faults.drop_requests {
                g.report.requests.push(LoggedRequest {
                    verdict: "dropped".into(),
                    ..entry
                });
                continue;
            }
            let copies = if faults.duplicate_requests { 2 } else { 1 };
            for copy in 0..copies {
                let index = g.report.requests.len();
                let mut e = entry.clone();
                if copy > 0 {
                    e.verdict = "duplicate".into();
                }
                g.report.requests.push(e);
                pending.push_back((t + faults.delay_requests_s, r.clone(), index));
            }
        }
        while pending.front().is_some_and(|p| p.0 <= t) {
            let Some((_, r, index)) = pending.pop_front() else {
                break;
            };
            let before = service.mode(t).name();
            let verdict = service.request(t, SportCall::from_request(&r));
            let after = service.mode(t).name();
            let mut g = lock(shared);
            if let Some(e) = g.report.requests.get_mut(index) {
                e.acted_s = Some(t);
                e.mode_before = before;
                e.mode_after = after;
                let text = match verdict {
                    Verdict::Accepted => "accepted".to_owned(),
                    Verdict::Ignored(why) => format!("ignored: {why}"),
                };
                e.verdict = if e.verdict == "duplicate" {
                    format!("duplicate, {text}")
                } else {
                    text
                };
            }
        }
        for r in endpoint.take_video_requests() {
            if r.header.policy.noreply {
                continue;
            }
            let image = lock(shared).image.clone();
            let (code, binary) = match (r.header.identity.api_id, image) {
                (VIDEO_API_GET_IMAGE_SAMPLE, Some(jpeg)) => (0, jpeg),
                // unitree_sdk2's RPC_ERR_SERVER_INTERNAL: no frame yet.
                (VIDEO_API_GET_IMAGE_SAMPLE, None) => (3202, Vec::new()),
                // RPC_ERR_SERVER_API_NOT_IMPL.
                _ => (3203, Vec::new()),
            };
            let response = Response {
                header: ResponseHeader {
                    identity: r.header.identity,
                    status: ResponseStatus { code },
                },
                data: String::new(),
                binary,
            };
            match endpoint.respond_video(response) {
                Ok(()) if code == 0 => lock(shared).report.video_frames_served += 1,
                Ok(()) => lock(shared).report.video_errors += 1,
                Err(e) => tracing::warn!("mock Go2: video response: {e}"),
            }
        }
        let velocity = service.velocity(t);
        let body = {
            let mut g = lock(shared);
            g.velocity = velocity;
            g.body
        };
        if t >= next_state {
            next_state += state_dt;
            if next_state < t {
                next_state = t + state_dt;
            }
            let withheld =
                faults.silent(t) || (faults.drop_state > 0.0 && draws.unit() < faults.drop_state);
            if withheld {
                lock(shared).report.states_withheld += 1;
            } else {
                let state = sport_state(
                    &body,
                    service.mode(t),
                    semgeonav_bridge::process::clock::utime_now(),
                );
                let copies = if faults.duplicate_state { 2 } else { 1 };
                for _ in 0..copies {
                    states.push_back((t + faults.delay_state_s, state.clone()));
                }
            }
        }
        while states.front().is_some_and(|s| s.0 <= t) {
            let Some((_, state)) = states.pop_front() else {
                break;
            };
            match endpoint.publish_state(&state) {
                Ok(()) => lock(shared).report.states_sent += 1,
                Err(e) => tracing::warn!("mock Go2: SportModeState: {e}"),
            }
        }
        if t >= next_low {
            next_low = (next_low + state_dt).max(t);
            let low = low_state(cfg, t, &body, service.mode(t));
            match endpoint.publish_low_state(&low) {
                Ok(()) => lock(shared).report.low_states_sent += 1,
                Err(e) => tracing::warn!("mock Go2: LowState: {e}"),
            }
        }
        std::thread::sleep(POLL);
    }
    lock(shared).report.skipped_samples = endpoint.skipped_samples();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_state_carries_the_body_as_the_bridge_reads_it() {
        let body = Body {
            x: 3.5,
            y: -1.25,
            yaw: 0.5,
            v: 0.4,
            w: -0.2,
        };
        let s = sport_state(&body, SportMode::Moving, 1_700_000_000_250_000);
        assert_eq!(s.mode, 3);
        assert_eq!((s.stamp.sec, s.stamp.nanosec), (1_700_000_000, 250_000_000));
        let pose = semgeonav_bridge::convert::sport_state_pose(&s).unwrap();
        assert!((pose.x - 3.5).abs() < 1e-6 && (pose.y + 1.25).abs() < 1e-6);
        assert!((pose.yaw - 0.5).abs() < 1e-6);
        // World-frame velocity: 0.4 m/s along a heading of 0.5 rad.
        assert!((f64::from(s.velocity[0]) - 0.4 * 0.5f64.cos()).abs() < 1e-6);
        assert!((f64::from(s.velocity[1]) - 0.4 * 0.5f64.sin()).abs() < 1e-6);
        assert_eq!(s.yaw_speed, -0.2);
        // The quaternion (w, x, y, z) turns by the heading.
        let q = s.imu_state.quaternion;
        assert!((2.0 * f64::from(q[3]).atan2(f64::from(q[0])) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_low_state_drains_the_battery_and_overheats_the_chosen_motor() {
        let cfg = MockGo2Config {
            battery: Battery {
                start_pct: 40.0,
                drain_pct_per_s: 5.0,
            },
            faults: Go2Faults {
                overheat_motor: Some(7),
                overheat_at_s: 4.0,
                ..Go2Faults::default()
            },
            ..MockGo2Config::default()
        };
        let body = Body {
            v: 0.4,
            ..Body::default()
        };
        let s = low_state(&cfg, 6.0, &body, SportMode::Moving);
        assert_eq!(s.bms_state.soc, 10);
        assert!((f64::from(s.power_v) - 25.86).abs() < 1e-4);
        assert_eq!(s.power_a, -6.0);
        assert_eq!(s.motor_state[7].temperature, 60);
        assert_eq!(s.motor_state[6].temperature, 38);
        assert_eq!(
            low_state(&cfg, 3.9, &body, SportMode::Moving).motor_state[7].temperature,
            39
        );
        assert_eq!(
            low_state(&cfg, 60.0, &body, SportMode::Moving).motor_state[7].temperature,
            100
        );
        assert_eq!(
            low_state(&cfg, 60.0, &body, SportMode::Moving)
                .bms_state
                .soc,
            0
        );
        assert_eq!(
            low_state(&cfg, 0.0, &body, SportMode::Damping).foot_force,
            [0; 4]
        );
        let h = semgeonav_bridge::safety::robot_health::Health::from_low_state(&s);
        assert_eq!(
            (h.motor_max_index, h.motor_max_c, h.soc_pct),
            (7, 60.0, 10.0)
        );
    }

    #[test]
    fn silence_covers_its_window_only() {
        let f = Go2Faults {
            silent_after_s: Some(2.0),
            silent_for_s: Some(1.5),
            ..Go2Faults::default()
        };
        assert!(!f.silent(1.99) && f.silent(2.0) && f.silent(3.49) && !f.silent(3.5));
        let forever = Go2Faults {
            silent_after_s: Some(2.0),
            ..Go2Faults::default()
        };
        assert!(forever.silent(1e6));
        assert!(!Go2Faults::default().silent(5.0));
    }

    #[test]
    fn drop_draws_are_uniform_and_repeatable() {
        let mut a = Draws(7);
        let mut b = Draws(7);
        let xs: Vec<f64> = (0..10_000).map(|_| a.unit()).collect();
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert_eq!(xs[..5], (0..5).map(|_| b.unit()).collect::<Vec<_>>()[..]);
    }

    #[test]
    fn the_mock_walks_only_after_balance_stand_over_dds() {
        use semgeonav_bridge::transport::go2::{Go2Dds, LOOPBACK};
        let domain = 72;
        let cfg = MockGo2Config {
            domain_id: domain,
            networks: LOOPBACK.to_vec(),
            ..MockGo2Config::default()
        };
        let mock = MockGo2::start(cfg, Instant::now()).unwrap();
        let mut bridge = Go2Dds::new(domain, &LOOPBACK).unwrap();
        assert!(bridge.wait_matched(Duration::from_secs(10)).unwrap());
        let mv = |id| Request::move_cmd(id, 0.3, 0.0, 0.1).unwrap();
        bridge.send(&mv(1)).unwrap();
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(mock.velocity(), Command::STOP, "Move before BalanceStand");
        bridge
            .send(&SportCall::BalanceStand.request(2).unwrap())
            .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        bridge.send(&mv(3)).unwrap();
        let until = Instant::now() + Duration::from_secs(3);
        while mock.velocity() == Command::STOP && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(mock.velocity(), Command { v: 0.3, w: 0.1 });
        mock.set_body(Body {
            x: 1.0,
            y: 2.0,
            ..Body::default()
        });
        let until = Instant::now() + Duration::from_secs(3);
        let mut state = None;
        while state.is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
            state = bridge.poll_state().filter(|s| s.position[0] == 1.0);
        }
        let state = state.expect("SportModeState with the body's position");
        assert_eq!(state.mode, 3, "moving");
        let report = mock.finish();
        let verdicts: Vec<(&str, &str)> = report
            .requests
            .iter()
            .map(|r| (r.name.as_str(), r.verdict.as_str()))
            .collect();
        assert_eq!(
            verdicts,
            [
                ("Move", "ignored: not in BalanceStand"),
                ("BalanceStand", "accepted"),
                ("Move", "accepted")
            ]
        );
        assert!(report.states_sent > 10);
    }
}
