//! The Go2's sport service as a state machine: the robot side of the mocked Go2 endpoint
//! (`semgeonav-hil mock-go2` moves the requests in and the state out over DDS). Pure
//! logic: times in seconds, requests in, a velocity and a mode out.
//!
//! | request | accepted in | goes to |
//! |---|---|---|
//! | Damp | any mode | `Damping` (motors soft, the robot lies down; velocity zero at once) |
//! | StandUp | any mode | `StandingUp`, then `Standing` after `stand_up_s` |
//! | BalanceStand | `Standing`, `BalanceStand`, `Moving` | `BalanceStand` (velocity zero) |
//! | Move | `BalanceStand`, `Moving` | `Moving` at the velocity, for `move_timeout_s` |
//! | StopMove | `BalanceStand`, `Moving` | `BalanceStand` (velocity zero) |
//!
//! Anything else is ignored and says why: a Move while lying or in the locked stand after
//! StandUp (the real robot ignores a Move right after StandUp: BalanceStand first), a stand
//! request while still rising, unknown api ids. A Move does not latch: without a newer one the
//! robot stops `move_timeout_s` (about 1 s) after the last (back to `BalanceStand`).
//!
//! | key | default | what |
//! |---|---|---|
//! | `stand_up_s` | 1.0 | StandUp -> standing, seconds |
//! | `move_timeout_s` | 1.0 | a Move's lifetime, seconds |
//! | `initial` | `Standing` | the mode at power-on (a Go2 boots into a locked stand) |

use semgeonav_bridge::transport::go2::{SportCall, UnknownCall, mode};
use semgeonav_core::control::Command;
use serde::Serialize;

/// The sport service's modes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum SportMode {
    /// Damp: motors soft, lying down.
    Damping,
    /// Rising after StandUp, since this time.
    StandingUp(f64),
    /// Standing with locked joints (after StandUp, and at power-on).
    Standing,
    /// Balancing on the spot: ready for Moves.
    BalanceStand,
    /// Walking at the last Move's velocity.
    Moving,
}

impl SportMode {
    /// The `SportModeState.mode` number the Go2 reports ([`mode`]).
    pub fn code(self) -> u8 {
        match self {
            Self::Standing => mode::IDLE,
            Self::BalanceStand => mode::BALANCE_STAND,
            Self::Moving => mode::LOCOMOTION,
            Self::StandingUp(_) => mode::JOINT_LOCK,
            Self::Damping => mode::DAMPING,
        }
    }

    /// A short name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Damping => "damping",
            Self::StandingUp(_) => "standing-up",
            Self::Standing => "standing",
            Self::BalanceStand => "balance-stand",
            Self::Moving => "moving",
        }
    }
}

/// What the service did with a request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Verdict {
    /// Acted on.
    Accepted,
    /// Ignored, and why.
    Ignored(&'static str),
}

/// Timing of the service (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SportConfig {
    /// StandUp -> standing, seconds.
    pub stand_up_s: f64,
    /// A Move's lifetime, seconds.
    pub move_timeout_s: f64,
    /// The mode at power-on.
    pub initial: SportMode,
}

impl Default for SportConfig {
    fn default() -> Self {
        Self {
            stand_up_s: 1.0,
            move_timeout_s: 1.0,
            initial: SportMode::Standing,
        }
    }
}

/// The sport service's state machine.
#[derive(Debug, Clone)]
pub struct SportService {
    cfg: SportConfig,
    mode: SportMode,
    velocity: Command,
    move_until: f64,
}

impl SportService {
    /// The service at power-on.
    pub fn new(cfg: SportConfig) -> Self {
        Self {
            mode: cfg.initial,
            cfg,
            velocity: Command::STOP,
            move_until: f64::NEG_INFINITY,
        }
    }

    /// The mode at `now` (a finished StandUp or an expired Move take effect here).
    pub fn mode(&mut self, now: f64) -> SportMode {
        self.advance(now);
        self.mode
    }

    /// The velocity the robot walks at `now`.
    pub fn velocity(&mut self, now: f64) -> Command {
        self.advance(now);
        self.velocity
    }

    fn advance(&mut self, now: f64) {
        match self.mode {
            SportMode::StandingUp(since) if now - since >= self.cfg.stand_up_s => {
                self.mode = SportMode::Standing;
            }
            SportMode::Moving if now > self.move_until => {
                self.mode = SportMode::BalanceStand;
                self.velocity = Command::STOP;
            }
            _ => {}
        }
    }

    /// Handles `request` arriving at `now`.
    pub fn request(&mut self, now: f64, request: Result<SportCall, UnknownCall>) -> Verdict {
        self.advance(now);
        let ready = matches!(self.mode, SportMode::BalanceStand | SportMode::Moving);
        match request {
            Ok(SportCall::Damp) => {
                self.mode = SportMode::Damping;
                self.velocity = Command::STOP;
                Verdict::Accepted
            }
            Ok(SportCall::StandUp) => {
                if matches!(self.mode, SportMode::StandingUp(_)) {
                    return Verdict::Ignored("already standing up");
                }
                self.mode = SportMode::StandingUp(now);
                self.velocity = Command::STOP;
                Verdict::Accepted
            }
            Ok(SportCall::BalanceStand) => match self.mode {
                SportMode::Damping => Verdict::Ignored("lying down: StandUp first"),
                SportMode::StandingUp(_) => Verdict::Ignored("still standing up"),
                _ => {
                    self.mode = SportMode::BalanceStand;
                    self.velocity = Command::STOP;
                    Verdict::Accepted
                }
            },
            Ok(SportCall::StopMove) if ready => {
                self.mode = SportMode::BalanceStand;
                self.velocity = Command::STOP;
                Verdict::Accepted
            }
            Ok(SportCall::StopMove) => Verdict::Ignored("not walking"),
            Ok(SportCall::Move { vx, vyaw, .. }) => {
                if !ready {
                    return Verdict::Ignored(match self.mode {
                        SportMode::Damping => "lying down",
                        SportMode::StandingUp(_) => "still standing up",
                        _ => "not in BalanceStand",
                    });
                }
                if !(vx.is_finite() && vyaw.is_finite()) {
                    return Verdict::Ignored("non-finite velocity");
                }
                self.mode = SportMode::Moving;
                self.velocity = Command { v: vx, w: vyaw };
                self.move_until = now + self.cfg.move_timeout_s;
                Verdict::Accepted
            }
            Err(UnknownCall { .. }) => Verdict::Ignored("unsupported api_id"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MV: SportCall = SportCall::Move {
        vx: 0.3,
        vy: 0.0,
        vyaw: -0.2,
    };

    #[test]
    fn a_move_is_ignored_until_balance_stand() {
        let mut s = SportService::new(SportConfig::default());
        assert_eq!(s.mode(0.0), SportMode::Standing);
        assert_eq!(
            s.request(0.0, Ok(MV)),
            Verdict::Ignored("not in BalanceStand")
        );
        assert_eq!(s.velocity(0.0), Command::STOP);
        assert_eq!(
            s.request(0.1, Ok(SportCall::BalanceStand)),
            Verdict::Accepted
        );
        assert_eq!(s.request(0.6, Ok(MV)), Verdict::Accepted);
        assert_eq!(s.mode(0.6), SportMode::Moving);
        assert_eq!(s.velocity(0.7), Command { v: 0.3, w: -0.2 });
    }

    #[test]
    fn a_move_expires_after_its_timeout() {
        let mut s = SportService::new(SportConfig::default());
        s.request(0.0, Ok(SportCall::BalanceStand));
        s.request(1.0, Ok(MV));
        assert_eq!(s.velocity(1.99), Command { v: 0.3, w: -0.2 });
        assert_eq!(s.velocity(2.01), Command::STOP);
        assert_eq!(s.mode(2.01), SportMode::BalanceStand);
        // A newer Move renews it.
        s.request(3.0, Ok(MV));
        s.request(3.9, Ok(MV));
        assert_eq!(s.velocity(4.5), Command { v: 0.3, w: -0.2 });
    }

    #[test]
    fn stop_move_stops_at_once_and_keeps_the_balance_stand() {
        let mut s = SportService::new(SportConfig::default());
        s.request(0.0, Ok(SportCall::BalanceStand));
        s.request(0.5, Ok(MV));
        assert_eq!(s.request(0.6, Ok(SportCall::StopMove)), Verdict::Accepted);
        assert_eq!(s.velocity(0.6), Command::STOP);
        assert_eq!(s.mode(0.6), SportMode::BalanceStand);
        assert_eq!(
            s.request(0.7, Ok(MV)),
            Verdict::Accepted,
            "no new stand needed"
        );
    }

    #[test]
    fn damp_lies_down_and_only_stand_up_then_balance_stand_walks_again() {
        let mut s = SportService::new(SportConfig::default());
        s.request(0.0, Ok(SportCall::BalanceStand));
        s.request(0.5, Ok(MV));
        assert_eq!(s.request(0.6, Ok(SportCall::Damp)), Verdict::Accepted);
        assert_eq!(s.velocity(0.6), Command::STOP);
        assert_eq!(s.mode(0.6).code(), 7);
        assert_eq!(s.request(0.7, Ok(MV)), Verdict::Ignored("lying down"));
        assert_eq!(
            s.request(0.8, Ok(SportCall::BalanceStand)),
            Verdict::Ignored("lying down: StandUp first")
        );
        assert_eq!(s.request(1.0, Ok(SportCall::StandUp)), Verdict::Accepted);
        assert_eq!(
            s.request(1.5, Ok(SportCall::BalanceStand)),
            Verdict::Ignored("still standing up")
        );
        assert_eq!(s.mode(2.0), SportMode::Standing, "risen after 1 s");
        assert_eq!(
            s.request(2.1, Ok(MV)),
            Verdict::Ignored("not in BalanceStand")
        );
        assert_eq!(
            s.request(2.2, Ok(SportCall::BalanceStand)),
            Verdict::Accepted
        );
        assert_eq!(s.request(2.7, Ok(MV)), Verdict::Accepted);
    }

    #[test]
    fn unknown_requests_and_bad_moves_change_nothing() {
        let mut s = SportService::new(SportConfig::default());
        s.request(0.0, Ok(SportCall::BalanceStand));
        assert_eq!(
            s.request(0.1, Err(UnknownCall { api_id: 1015 })),
            Verdict::Ignored("unsupported api_id")
        );
        let bad = SportCall::Move {
            vx: f64::NAN,
            vy: 0.0,
            vyaw: 0.0,
        };
        assert_eq!(
            s.request(0.2, Ok(bad)),
            Verdict::Ignored("non-finite velocity")
        );
        assert_eq!(s.mode(0.2), SportMode::BalanceStand);
        assert_eq!(s.request(0.3, Ok(SportCall::StopMove)), Verdict::Accepted);
        s.request(0.4, Ok(SportCall::Damp));
        assert_eq!(
            s.request(0.5, Ok(SportCall::StopMove)),
            Verdict::Ignored("not walking")
        );
    }
}
