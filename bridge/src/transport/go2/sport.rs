//! The Go2 sport service's vocabulary, defined once for the bridge's link and for the mocked
//! Go2: the calls ([`SportCall`], with the API ids of unitree_sdk2's `sport_api`,
//! [`api_id`]) and the modes `SportModeState.mode` reports ([`mode`]).

use serde::Serialize;
use thiserror::Error;

use super::Go2Error;
use super::types::{Request, api_id};

/// The `SportModeState.mode` numbers the Go2 reports (unitree_sdk2's sport mode states).
pub mod mode {
    /// Idle: standing with locked joints (at power-on, after StandUp settles).
    pub const IDLE: u8 = 0;
    /// BalanceStand: balancing on the spot, ready for Moves.
    pub const BALANCE_STAND: u8 = 1;
    /// Locomotion: walking.
    pub const LOCOMOTION: u8 = 3;
    /// Lying down (StandDown).
    pub const LIE_DOWN: u8 = 5;
    /// Joint lock: rising after StandUp.
    pub const JOINT_LOCK: u8 = 6;
    /// Damping: motors passive.
    pub const DAMPING: u8 = 7;
}

/// One call to the sport service.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum SportCall {
    /// Damp (1001): all motors passive, the robot sinks.
    Damp,
    /// BalanceStand (1002): stand and balance, ready to walk.
    BalanceStand,
    /// StopMove (1003): stop walking, keep standing.
    StopMove,
    /// StandUp (1004): stand up with locked joints.
    StandUp,
    /// Move (1008): body-frame velocity.
    Move {
        /// Forward, m/s.
        vx: f64,
        /// Left, m/s.
        vy: f64,
        /// Yaw rate, rad/s (positive = left).
        vyaw: f64,
    },
}

/// A request that is not one of the [`SportCall`]s: another API id, or a Move whose parameter
/// does not parse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("unsupported sport request (api_id {api_id})")]
pub struct UnknownCall {
    /// The request's API id.
    pub api_id: i64,
}

impl SportCall {
    /// A Move forward at `vx` turning at `vyaw`.
    pub fn forward(vx: f64, vyaw: f64) -> Self {
        Self::Move { vx, vy: 0.0, vyaw }
    }

    /// The call's API id.
    pub fn api_id(&self) -> i64 {
        match self {
            Self::Damp => api_id::DAMP,
            Self::BalanceStand => api_id::BALANCE_STAND,
            Self::StopMove => api_id::STOP_MOVE,
            Self::StandUp => api_id::STAND_UP,
            Self::Move { .. } => api_id::MOVE,
        }
    }

    /// The call's name in unitree_sdk2.
    pub fn name(&self) -> &'static str {
        api_name(self.api_id()).unwrap_or("?")
    }

    /// The `Request_` for this call with identity `id`.
    pub fn request(self, id: i64) -> Result<Request, Go2Error> {
        match self {
            Self::Move { vx, vy, vyaw } => Request::move_cmd(id, vx, vy, vyaw),
            other => Ok(Request::simple(id, other.api_id())),
        }
    }

    /// The call a received `Request_` makes.
    pub fn from_request(r: &Request) -> Result<Self, UnknownCall> {
        let api = r.header.identity.api_id;
        let unknown = UnknownCall { api_id: api };
        Ok(match api {
            api_id::DAMP => Self::Damp,
            api_id::BALANCE_STAND => Self::BalanceStand,
            api_id::STOP_MOVE => Self::StopMove,
            api_id::STAND_UP => Self::StandUp,
            api_id::MOVE => {
                let p = r.move_params().map_err(|_| unknown)?;
                Self::Move {
                    vx: p.x,
                    vy: p.y,
                    vyaw: p.z,
                }
            }
            _ => return Err(unknown),
        })
    }
}

/// The unitree_sdk2 name of the API ids this vocabulary knows.
pub fn api_name(api: i64) -> Option<&'static str> {
    Some(match api {
        api_id::DAMP => "Damp",
        api_id::BALANCE_STAND => "BalanceStand",
        api_id::STOP_MOVE => "StopMove",
        api_id::STAND_UP => "StandUp",
        api_id::STAND_DOWN => "StandDown",
        api_id::RECOVERY_STAND => "RecoveryStand",
        api_id::MOVE => "Move",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_call_round_trips_through_its_request() {
        for call in [
            SportCall::Damp,
            SportCall::BalanceStand,
            SportCall::StopMove,
            SportCall::StandUp,
            SportCall::Move {
                vx: 0.25,
                vy: -0.5,
                vyaw: 0.75,
            },
        ] {
            let r = call.request(7).unwrap();
            assert_eq!(r.header.identity.api_id, call.api_id());
            assert_eq!(SportCall::from_request(&r), Ok(call));
        }
        assert_eq!(SportCall::StopMove.name(), "StopMove");
    }

    #[test]
    fn unknown_ids_and_bad_moves_are_unknown_calls() {
        let other = Request::simple(1, 1015);
        assert_eq!(
            SportCall::from_request(&other),
            Err(UnknownCall { api_id: 1015 })
        );
        let mut bad = Request::simple(2, api_id::MOVE);
        bad.parameter = "not json".into();
        assert_eq!(
            SportCall::from_request(&bad),
            Err(UnknownCall {
                api_id: api_id::MOVE
            })
        );
        assert_eq!(api_name(1015), None);
    }
}
