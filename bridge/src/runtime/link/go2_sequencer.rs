//! What the bridge asks of the Go2's sport service, command by command: the request
//! sequence around the velocity commands. Pure logic (times in seconds, commands and stop
//! reasons in, sport calls out), so the sequence is tested without DDS; the Go2 transport
//! (`transport::go2`) turns each [`SportCall`] into a `Request_`.
//!
//! The rules (from the Go2's sport service, `REFERENCE.md` section 2):
//! - **BalanceStand before the first Move**, and `settle_s` (0.5 s) between them: a Move right
//!   after a stand request may be ignored.
//! - **Move at every call while running**: a Move does not latch, the robot keeps walking about
//!   1 s after the last one, so the caller calls [`Go2Sequencer::step`] at the command rate.
//! - **StopMove on every safety stop**, at once, then again every `stop_repeat_s` (1 s) while
//!   stopped, in case one was lost.
//! - **Damp on an e-stop** (operator or serial): the highest-priority stop. The robot lies down,
//!   so before it may move again it is stood up: StandUp, `stand_s` (2 s), BalanceStand,
//!   `settle_s`, then Moves.
//! - **The robot's reported mode wins** ([`Go2Sequencer::observe`], SportModeState `mode`):
//!   a robot found lying (damping 7, lie-down 5: e-stopped by its own remote, or booted
//!   lying) is stood up before anything else, and a robot found in a plain or locked stand
//!   (0, 6) while Moves were going out is balance-stood again, since it ignores Moves there.

use semgeonav_core::control::Command;

use crate::safety::monitor::reason;
pub use crate::transport::go2::SportCall;

/// Timing of the sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequencerConfig {
    /// BalanceStand -> first Move, seconds.
    pub settle_s: f64,
    /// StandUp -> BalanceStand after a Damp, seconds.
    pub stand_s: f64,
    /// StopMove repeat period while stopped, seconds.
    pub stop_repeat_s: f64,
}

impl Default for SequencerConfig {
    fn default() -> Self {
        Self {
            settle_s: 0.5,
            stand_s: 2.0,
            stop_repeat_s: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Posture {
    /// Unknown at start: balance-stand before moving.
    Unknown,
    /// Damped (lying): stand up first.
    Damped,
    /// StandUp sent at this time.
    StandingUp(f64),
    /// BalanceStand sent at this time.
    Balancing(f64),
    /// Ready for Moves.
    Ready,
}

/// The request sequence (see the module docs).
#[derive(Debug, Clone)]
pub struct Go2Sequencer {
    cfg: SequencerConfig,
    posture: Posture,
    last_stop: Option<f64>,
}

impl Go2Sequencer {
    /// A sequencer that has sent nothing yet.
    pub fn new(cfg: SequencerConfig) -> Self {
        Self {
            cfg,
            posture: Posture::Unknown,
            last_stop: None,
        }
    }

    /// The robot's SportModeState `mode` at `now` (see the module docs); call it with every
    /// state received.
    pub fn observe(&mut self, now: f64, mode: u8) {
        use crate::transport::go2::mode::{DAMPING, IDLE, JOINT_LOCK, LIE_DOWN};
        match (self.posture, mode) {
            (Posture::Damped | Posture::StandingUp(_), _) => {}
            (_, DAMPING | LIE_DOWN) => {
                self.posture = Posture::Damped;
                self.last_stop = Some(now);
            }
            (Posture::Ready, IDLE | JOINT_LOCK) => self.posture = Posture::Unknown,
            _ => {}
        }
    }

    /// The calls to make at `now` for the bridge's `command` under `reasons` (0: running).
    pub fn step(&mut self, now: f64, command: Command, reasons: u32) -> Vec<SportCall> {
        if reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0 {
            if self.posture == Posture::Damped {
                return Vec::new();
            }
            self.posture = Posture::Damped;
            self.last_stop = Some(now);
            return vec![SportCall::Damp];
        }
        if reasons != 0 {
            let due = self
                .last_stop
                .is_none_or(|t| now - t >= self.cfg.stop_repeat_s);
            if !due || self.posture == Posture::Damped {
                return Vec::new();
            }
            self.last_stop = Some(now);
            return vec![SportCall::StopMove];
        }
        self.last_stop = None;
        match self.posture {
            Posture::Unknown => {
                self.posture = Posture::Balancing(now);
                vec![SportCall::BalanceStand]
            }
            Posture::Damped => {
                self.posture = Posture::StandingUp(now);
                vec![SportCall::StandUp]
            }
            Posture::StandingUp(t) if now - t >= self.cfg.stand_s => {
                self.posture = Posture::Balancing(now);
                vec![SportCall::BalanceStand]
            }
            Posture::Balancing(t) if now - t >= self.cfg.settle_s => {
                self.posture = Posture::Ready;
                vec![SportCall::forward(command.v, command.w)]
            }
            Posture::StandingUp(_) | Posture::Balancing(_) => Vec::new(),
            Posture::Ready => vec![SportCall::forward(command.v, command.w)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GO: Command = Command { v: 0.3, w: -0.1 };

    fn mv() -> SportCall {
        SportCall::forward(GO.v, GO.w)
    }

    #[test]
    fn balance_stand_comes_before_the_first_move_and_moves_repeat() {
        let mut s = Go2Sequencer::new(SequencerConfig::default());
        assert_eq!(s.step(0.0, GO, 0), vec![SportCall::BalanceStand]);
        assert_eq!(s.step(0.2, GO, 0), vec![], "settling");
        assert_eq!(s.step(0.5, GO, 0), vec![mv()]);
        assert_eq!(s.step(0.53, GO, 0), vec![mv()]);
        assert_eq!(s.step(0.56, GO, 0), vec![mv()]);
    }

    #[test]
    fn every_stop_sends_stop_move_at_once_and_repeats_it() {
        let mut s = Go2Sequencer::new(SequencerConfig::default());
        s.step(0.0, GO, 0);
        s.step(0.5, GO, 0);
        let r = reason::DEPTH_STALE;
        assert_eq!(s.step(1.0, Command::STOP, r), vec![SportCall::StopMove]);
        assert_eq!(s.step(1.03, Command::STOP, r), vec![]);
        assert_eq!(s.step(2.0, Command::STOP, r), vec![SportCall::StopMove]);
        // Running again: no new stand needed.
        assert_eq!(s.step(2.1, GO, 0), vec![mv()]);
        assert_eq!(
            s.step(2.2, Command::STOP, r),
            vec![SportCall::StopMove],
            "a new stop"
        );
    }

    #[test]
    fn an_estop_damps_once_and_re_arming_stands_up_first() {
        let mut s = Go2Sequencer::new(SequencerConfig::default());
        s.step(0.0, GO, 0);
        s.step(0.5, GO, 0);
        for bits in [reason::ESTOP, reason::SERIAL_ESTOP | reason::DEPTH_STALE] {
            let mut t = s.clone();
            assert_eq!(t.step(1.0, Command::STOP, bits), vec![SportCall::Damp]);
            assert_eq!(t.step(1.1, Command::STOP, bits), vec![]);
            assert_eq!(
                t.step(3.0, Command::STOP, reason::OPERATOR),
                vec![],
                "lying"
            );
        }
        s.step(1.0, Command::STOP, reason::ESTOP);
        assert_eq!(s.step(5.0, GO, 0), vec![SportCall::StandUp]);
        s.observe(5.1, 7);
        assert_eq!(
            s.step(5.2, GO, 0),
            vec![],
            "rising: the damping report is old news"
        );
        assert_eq!(s.step(6.0, GO, 0), vec![]);
        assert_eq!(s.step(7.0, GO, 0), vec![SportCall::BalanceStand]);
        assert_eq!(s.step(7.2, GO, 0), vec![]);
        assert_eq!(s.step(7.5, GO, 0), vec![mv()]);
    }

    #[test]
    fn a_robot_reported_lying_is_stood_up_first() {
        let mut s = Go2Sequencer::new(SequencerConfig::default());
        s.observe(0.0, 7);
        assert_eq!(s.step(0.1, GO, 0), vec![SportCall::StandUp]);
        assert_eq!(s.step(1.0, GO, 0), vec![]);
        assert_eq!(s.step(2.1, GO, 0), vec![SportCall::BalanceStand]);
        assert_eq!(s.step(2.6, GO, 0), vec![mv()]);
        // Damped by its own remote while walking: stand up again; no Moves meanwhile.
        s.observe(3.0, 7);
        assert_eq!(s.step(3.03, GO, 0), vec![SportCall::StandUp]);
        s.observe(3.1, 5);
        assert_eq!(s.step(3.2, GO, 0), vec![]);
    }

    #[test]
    fn a_robot_found_standing_while_moving_is_balance_stood_again() {
        let mut s = Go2Sequencer::new(SequencerConfig::default());
        s.step(0.0, GO, 0);
        s.observe(0.3, 0);
        assert_eq!(
            s.step(0.5, GO, 0),
            vec![mv()],
            "settling: the stand may lag"
        );
        s.observe(0.6, 3);
        assert_eq!(s.step(0.63, GO, 0), vec![mv()]);
        s.observe(0.7, 1);
        assert_eq!(
            s.step(0.73, GO, 0),
            vec![mv()],
            "balance stand between Moves"
        );
        s.observe(0.8, 0);
        assert_eq!(s.step(0.83, GO, 0), vec![SportCall::BalanceStand]);
        assert_eq!(s.step(1.33, GO, 0), vec![mv()]);
    }
}
