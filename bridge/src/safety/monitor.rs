//! The safety monitor: deadlines on every input, the operator's start / stop / e-stop, and
//! the planner-error latch. Pure logic: times come in as arguments (seconds on a monotonic
//! clock), so it is tested without threads or sockets.
//!
//! | reason | when | clears |
//! |---|---|---|
//! | `DEPTH_STALE` | no depth frame for `safety.depth_timeout_s` (or none yet) | a fresh frame |
//! | `CANDIDATES_STALE` | no candidates for `safety.candidates_timeout_s` | fresh candidates |
//! | `STATE_STALE` | no robot state for `safety.state_timeout_s` | a fresh state |
//! | `ESTOP` | operator e-stop | latched: operator START |
//! | `PLANNER_ERROR` | the planner failed on a frame | the next good frame; `planner_error_latch` in a row latch it until START |
//! | `OPERATOR` | not started (`runtime.require_start`) or operator STOP | operator START |
//! | `NO_GOAL` | the semantic module has no goal image | a goal |
//! | `SHUTDOWN` | the process is exiting | never |
//! | `DEPTH_BLIND` | the depth frame fails `[safety.depth]` (no floor where a healthy camera sees one, every return at one depth, or beyond the sensor's range; `semgeonav_core::geometry::health`) | the next healthy frame |
//! | `SERIAL_ESTOP` | the serial e-stop tripped (STOP, heartbeat lost, port lost) | latched: START, which cannot clear it while the e-stop is unhealthy (held) |
//! | `BATTERY_CRITICAL` | the Go2's battery at or below `robot.health.battery_critical_pct` (`crate::safety::robot_health`) | latched: START, which cannot clear it while the charge is still critical (held, with hysteresis) |
//! | `MOTOR_OVERHEAT` | a leg motor at or above `robot.health.motor_critical_c` | latched: START, which cannot clear it while the motor is still hot (held, with hysteresis) |
//!
//! The bits are the `telemetry_t.STOP_*` constants of `bridge/lcm/telemetry_t.lcm`: each
//! constant here is defined from the wire's ([`crate::msgs::Telemetry`]), and a test ties
//! [`reason::NAMES`] to the `.lcm` file, so a new bit cannot be added on one side only.

use crate::config::SafetyConfig;

/// Stop-reason bits (`telemetry_t.STOP_*`).
pub mod reason {
    use crate::msgs::Telemetry;

    /// Depth stream stale.
    pub const DEPTH_STALE: u32 = Telemetry::STOP_DEPTH_STALE as u32;
    /// Candidates stale.
    pub const CANDIDATES_STALE: u32 = Telemetry::STOP_CANDIDATES_STALE as u32;
    /// Robot state stale.
    pub const STATE_STALE: u32 = Telemetry::STOP_STATE_STALE as u32;
    /// Operator e-stop (latched).
    pub const ESTOP: u32 = Telemetry::STOP_ESTOP as u32;
    /// Planner error.
    pub const PLANNER_ERROR: u32 = Telemetry::STOP_PLANNER_ERROR as u32;
    /// Not started, or stopped by the operator.
    pub const OPERATOR: u32 = Telemetry::STOP_OPERATOR as u32;
    /// No goal image.
    pub const NO_GOAL: u32 = Telemetry::STOP_NO_GOAL as u32;
    /// Exiting.
    pub const SHUTDOWN: u32 = Telemetry::STOP_SHUTDOWN as u32;
    /// Nobody on the robot's side hears the commands (no matched reader of our type), or the
    /// commands stopped reaching the robot's link.
    pub const ROBOT_LINK: u32 = Telemetry::STOP_ROBOT_LINK as u32;
    /// Serial e-stop (latched).
    pub const SERIAL_ESTOP: u32 = Telemetry::STOP_SERIAL_ESTOP as u32;
    /// Goal reached.
    pub const GOAL_REACHED: u32 = Telemetry::STOP_GOAL_REACHED as u32;
    /// Depth frames that do not show the world (covered, dead or implausible camera).
    pub const DEPTH_BLIND: u32 = Telemetry::STOP_DEPTH_BLIND as u32;
    /// The robot's battery at its critical charge.
    pub const BATTERY_CRITICAL: u32 = Telemetry::STOP_BATTERY_CRITICAL as u32;
    /// A leg motor at its critical temperature.
    pub const MOTOR_OVERHEAT: u32 = Telemetry::STOP_MOTOR_OVERHEAT as u32;

    /// Every bit with its name.
    pub const NAMES: [(u32, &str); 14] = [
        (DEPTH_STALE, "depth stale"),
        (CANDIDATES_STALE, "candidates stale"),
        (STATE_STALE, "robot state stale"),
        (ESTOP, "e-stop"),
        (PLANNER_ERROR, "planner error"),
        (OPERATOR, "operator stop"),
        (NO_GOAL, "no goal"),
        (SHUTDOWN, "shutdown"),
        (ROBOT_LINK, "robot link not delivering"),
        (SERIAL_ESTOP, "serial e-stop"),
        (GOAL_REACHED, "goal reached"),
        (DEPTH_BLIND, "depth blind"),
        (BATTERY_CRITICAL, "battery critical"),
        (MOTOR_OVERHEAT, "motor overheat"),
    ];

    /// "depth stale, e-stop" (empty for 0).
    pub fn describe(bits: u32) -> String {
        NAMES
            .iter()
            .filter(|(b, _)| bits & b != 0)
            .map(|(_, n)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Operator input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorInput {
    /// Start (and re-arm after an e-stop or a latched planner failure).
    Start,
    /// Stop until the next start.
    Stop,
    /// Emergency stop, latched until the next start.
    Estop,
}

/// The monitor's state.
#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    cfg: SafetyConfig,
    last_depth: Option<f64>,
    last_candidates: Option<f64>,
    last_state: Option<f64>,
    started: bool,
    have_goal: bool,
    needs_goal: bool,
    planner_failed: bool,
    planner_errors_in_row: u32,
    latched: u32,
    held: u32,
    shutdown: bool,
}

impl SafetyMonitor {
    /// A monitor that starts stopped; `started` skips the operator's START, `needs_goal`
    /// stops while no goal image is set.
    pub fn new(cfg: SafetyConfig, started: bool, needs_goal: bool) -> Self {
        Self {
            cfg,
            last_depth: None,
            last_candidates: None,
            last_state: None,
            started,
            have_goal: false,
            needs_goal,
            planner_failed: false,
            planner_errors_in_row: 0,
            latched: 0,
            held: 0,
            shutdown: false,
        }
    }

    /// A depth frame arrived at `now`.
    pub fn depth(&mut self, now: f64) {
        self.last_depth = Some(now);
    }

    /// Candidates arrived at `now`.
    pub fn candidates(&mut self, now: f64) {
        self.last_candidates = Some(now);
    }

    /// A robot state arrived at `now`.
    pub fn state(&mut self, now: f64) {
        self.last_state = Some(now);
    }

    /// A goal image is (or is no longer) set.
    pub fn goal(&mut self, present: bool) {
        self.have_goal = present;
    }

    /// The planner succeeded (`true`) or failed on a frame.
    pub fn planner_result(&mut self, ok: bool) {
        if ok {
            self.planner_failed = false;
            self.planner_errors_in_row = 0;
        } else {
            self.planner_failed = true;
            self.planner_errors_in_row = self.planner_errors_in_row.saturating_add(1);
            if self.planner_errors_in_row >= self.cfg.planner_error_latch {
                self.latched |= reason::PLANNER_ERROR;
            }
        }
    }

    /// Operator input.
    pub fn operator(&mut self, input: OperatorInput) {
        match input {
            OperatorInput::Start => {
                self.started = true;
                // A latch whose condition still holds (an e-stop without heartbeat) stays.
                self.latched &= self.held;
                self.planner_errors_in_row = 0;
            }
            OperatorInput::Stop => self.started = false,
            OperatorInput::Estop => self.latched |= reason::ESTOP,
        }
    }

    /// The operator sent a new goal: the previous goal's [`reason::GOAL_REACHED`] no longer
    /// stops the robot (a robot that reached its goal waits for the next one). Every other
    /// latch, an e-stop among them, stays until START.
    pub fn new_goal(&mut self) {
        self.latched &= !reason::GOAL_REACHED;
    }

    /// An external latched stop (serial e-stop, robot link): `bits` stay until START.
    pub fn latch(&mut self, bits: u32) {
        self.latched |= bits;
    }

    /// Holds (`on`) or releases `bits` as an active condition: it stops the robot while held,
    /// and START does not clear it (a serial e-stop without heartbeat).
    pub fn hold(&mut self, bits: u32, on: bool) {
        if on {
            self.held |= bits;
        } else {
            self.held &= !bits;
        }
    }

    /// The process is exiting: stop for good.
    pub fn shutdown(&mut self) {
        self.shutdown = true;
    }

    /// The reasons held as active conditions ([`Self::hold`]).
    pub fn held(&self) -> u32 {
        self.held
    }

    /// Latched reasons (cleared only by START).
    pub fn latched(&self) -> u32 {
        self.latched
    }

    /// Every active reason at `now`; 0 means the robot may move.
    pub fn reasons(&self, now: f64) -> u32 {
        let stale = |last: Option<f64>, timeout: f64| match last {
            Some(t) => now - t > timeout,
            None => true,
        };
        let mut r = self.latched | self.held;
        if stale(self.last_depth, self.cfg.depth_timeout_s) {
            r |= reason::DEPTH_STALE;
        }
        if stale(self.last_candidates, self.cfg.candidates_timeout_s) {
            r |= reason::CANDIDATES_STALE;
        }
        if stale(self.last_state, self.cfg.state_timeout_s) {
            r |= reason::STATE_STALE;
        }
        if self.planner_failed {
            r |= reason::PLANNER_ERROR;
        }
        if !self.started {
            r |= reason::OPERATOR;
        }
        if self.needs_goal && !self.have_goal {
            r |= reason::NO_GOAL;
        }
        if self.shutdown {
            r |= reason::SHUTDOWN;
        }
        r
    }

    /// The earliest time after `now` at which a deadline that is met now expires (the
    /// runtime's watchdog wakes up then), if any.
    pub fn next_deadline(&self, now: f64) -> Option<f64> {
        [
            self.last_depth.map(|t| t + self.cfg.depth_timeout_s),
            self.last_candidates
                .map(|t| t + self.cfg.candidates_timeout_s),
            self.last_state.map(|t| t + self.cfg.state_timeout_s),
        ]
        .into_iter()
        .flatten()
        .filter(|&d| d >= now)
        .min_by(f64::total_cmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(m: &mut SafetyMonitor, t: f64) {
        m.depth(t);
        m.candidates(t);
        m.state(t);
    }

    #[test]
    fn everything_fresh_and_started_means_go() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), true, false);
        assert_eq!(
            m.reasons(0.0),
            reason::DEPTH_STALE | reason::CANDIDATES_STALE | reason::STATE_STALE
        );
        fresh(&mut m, 1.0);
        assert_eq!(m.reasons(1.0), 0);
    }

    #[test]
    fn each_deadline_trips_just_after_its_timeout() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), true, false);
        fresh(&mut m, 10.0);
        assert_eq!(m.reasons(10.2), 0);
        assert_eq!(m.reasons(10.201), reason::DEPTH_STALE);
        m.depth(10.4);
        assert_eq!(m.reasons(10.5), 0);
        assert_eq!(m.reasons(10.501), reason::STATE_STALE);
        m.state(10.6);
        m.depth(10.9);
        assert_eq!(m.reasons(11.0), 0);
        assert_eq!(m.reasons(11.001), reason::CANDIDATES_STALE);
        assert_eq!(m.next_deadline(10.9), Some(11.0));
    }

    #[test]
    fn estop_latches_until_start_and_stop_needs_start() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), false, true);
        fresh(&mut m, 0.0);
        assert_eq!(m.reasons(0.0), reason::OPERATOR | reason::NO_GOAL);
        m.goal(true);
        m.operator(OperatorInput::Start);
        assert_eq!(m.reasons(0.0), 0);
        m.operator(OperatorInput::Estop);
        fresh(&mut m, 0.1);
        assert_eq!(m.reasons(0.1), reason::ESTOP);
        assert_eq!(m.latched(), reason::ESTOP);
        m.operator(OperatorInput::Start);
        assert_eq!(m.reasons(0.1), 0);
        m.operator(OperatorInput::Stop);
        assert_eq!(m.reasons(0.1), reason::OPERATOR);
    }

    #[test]
    fn a_new_goal_clears_goal_reached_and_nothing_else() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), true, true);
        m.goal(true);
        fresh(&mut m, 0.0);
        m.latch(reason::GOAL_REACHED);
        assert_eq!(m.reasons(0.0), reason::GOAL_REACHED);
        m.new_goal();
        assert_eq!(m.reasons(0.0), 0);
        // An e-stop and a serial e-stop latch stay through a new goal.
        m.latch(reason::GOAL_REACHED | reason::SERIAL_ESTOP);
        m.operator(OperatorInput::Estop);
        m.new_goal();
        assert_eq!(m.latched(), reason::ESTOP | reason::SERIAL_ESTOP);
        assert_eq!(m.reasons(0.0), reason::ESTOP | reason::SERIAL_ESTOP);
        // An operator's STOP is not undone by a goal either.
        m.operator(OperatorInput::Start);
        m.operator(OperatorInput::Stop);
        m.new_goal();
        assert_eq!(m.reasons(0.0), reason::OPERATOR);
    }

    #[test]
    fn planner_errors_stop_and_latch_after_the_configured_run() {
        let cfg = SafetyConfig {
            planner_error_latch: 3,
            ..SafetyConfig::default()
        };
        let mut m = SafetyMonitor::new(cfg, true, false);
        fresh(&mut m, 0.0);
        m.planner_result(false);
        assert_eq!(m.reasons(0.0), reason::PLANNER_ERROR);
        m.planner_result(true);
        assert_eq!(m.reasons(0.0), 0);
        for _ in 0..3 {
            m.planner_result(false);
        }
        m.planner_result(true);
        assert_eq!(m.reasons(0.0), reason::PLANNER_ERROR, "latched");
        m.operator(OperatorInput::Start);
        assert_eq!(m.reasons(0.0), 0);
    }

    #[test]
    fn a_held_condition_survives_start_and_its_latch_needs_start_after_release() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), true, false);
        fresh(&mut m, 0.0);
        m.latch(reason::SERIAL_ESTOP);
        m.hold(reason::SERIAL_ESTOP, true);
        m.operator(OperatorInput::Start);
        assert_eq!(
            m.reasons(0.0),
            reason::SERIAL_ESTOP,
            "no re-arm while unhealthy"
        );
        m.hold(reason::SERIAL_ESTOP, false);
        assert_eq!(
            m.reasons(0.0),
            reason::SERIAL_ESTOP,
            "a START while unhealthy does not count"
        );
        m.operator(OperatorInput::Start);
        assert_eq!(m.reasons(0.0), 0);
    }

    #[test]
    fn shutdown_is_final_and_reasons_have_names() {
        let mut m = SafetyMonitor::new(SafetyConfig::default(), true, false);
        fresh(&mut m, 0.0);
        m.shutdown();
        m.operator(OperatorInput::Start);
        assert_eq!(m.reasons(0.0), reason::SHUTDOWN);
        assert_eq!(
            reason::describe(reason::DEPTH_STALE | reason::ESTOP),
            "depth stale, e-stop"
        );
        assert_eq!(reason::describe(0), "");
    }
}
