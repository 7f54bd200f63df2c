//! The Unitree Go2's sport service over DDS (RTPS/UDP, what unitree_sdk2 speaks through
//! Cyclone DDS), with rustdds.
//!
//! | topic | type name on the wire | who writes | QoS here |
//! | --- | --- | --- | --- |
//! | `rt/api/sport/request` | `unitree_api::msg::dds_::Request_` | the bridge ([`Go2Dds`]) | writer Reliable, Volatile, KeepLast(8); the mocked Go2's (`semgeonav_hil::go2::endpoint`) reader Reliable, Volatile, KeepLast(64) |
//! | `rt/sportmodestate` | `unitree_go::msg::dds_::SportModeState_` | the robot (`semgeonav_hil::go2::endpoint` in tests) | reader BestEffort, Volatile, KeepLast(4); the mock's writer Reliable, Volatile, KeepLast(1) |
//!
//! Both types are keyless and `@final`: plain XCDR1 (encapsulation `CDR_LE`, `00 01 00 00`),
//! no name mangling, the type names exactly as above (Cyclone matches endpoints by topic and
//! type name when the peer sends no XTypes type information, as rustdds does not). The QoS
//! match Cyclone's defaults, which unitree_sdk2 uses: its writers are Reliable, Volatile,
//! KeepLast(1), its readers BestEffort; a Reliable writer serves a BestEffort reader. No data
//! representation QoS is sent, which means XCDR1 to Cyclone; Cyclone writes `@final` types
//! in XCDR1 by default (rustdds reads only XCDR1 / `CDR_LE`, `CDR_BE`).
//!
//! - [`types`]: the IDL structs, the API ids, the request builders, CDR helpers.
//! - [`sport`]: the sport vocabulary ([`SportCall`], the reported [`mode`] numbers), shared
//!   by the bridge's link and the mocked Go2.
//! - [`dds`]: [`Go2Dds`] (the bridge's side: requests out, state in) and the DDS building
//!   blocks the mocked Go2's endpoint (in `semgeonav-hil`) is made of.
//! - [`video`]: the Go2's video service client (`rt/api/videohub`): one JPEG of the front
//!   camera per request.
//!
//! Volatile durability means a request written before the robot's reader is matched is lost:
//! call [`Go2Dds::wait_matched`] before the first command. Discovery and data use the networks
//! given (`[robot.go2] networks`, resolved by [`resolve_networks`]): the robot LAN's interface,
//! or 127.0.0.1 for tests and a bridge on the robot itself.
//!
//! Bursts: a reader with Cyclone's default QoS keeps one sample (BestEffort, KeepLast(1)).
//! unitree_sdk2 takes each request in a data-available listener, which sees every one of a
//! back-to-back burst (checked against Cyclone in `tests/go2_dds.rs`); a peer that polls such
//! a reader instead sees only the last (observed: of BalanceStand, Move, StopMove sent
//! together, only StopMove). Do not rely on discrete commands sent in the same instant all
//! being acted on by an unknown peer; leave time between them or check the state.

pub mod dds;
pub mod sport;
pub mod types;
pub mod video;

pub use dds::{Go2Dds, LOOPBACK, host_interfaces, resolve_networks};
pub use sport::{SportCall, UnknownCall, api_name, mode};
pub use types::{
    BmsState, FixedBytes, ImuState, LOW_STATE_TOPIC, LOW_STATE_TYPE_NAME, LowState, MotorState,
    MoveParams, PathPoint, REQUEST_TOPIC, REQUEST_TYPE_NAME, RESPONSE_TYPE_NAME, Request,
    RequestHeader, RequestIdentity, RequestIds, RequestLease, RequestPolicy, Response,
    ResponseHeader, ResponseStatus, SPORT_MODE_STATE_TOPIC, SPORT_MODE_STATE_TYPE_NAME,
    SportModeState, TimeSpec, VIDEO_API_GET_IMAGE_SAMPLE, VIDEO_REQUEST_TOPIC,
    VIDEO_RESPONSE_TOPIC, api_id,
};
pub use video::Go2Video;

use thiserror::Error;

/// Failures of the Go2 DDS adapter.
#[derive(Debug, Error)]
pub enum Go2Error {
    /// A Move velocity that JSON cannot carry.
    #[error("Move velocity {axis} is {value}, not a finite number")]
    NonFinite {
        /// `x`, `y` or `z`.
        axis: &'static str,
        /// The value.
        value: f64,
    },
    /// [`Request::move_params`] on a request that is not a Move.
    #[error("api_id {0} is not Move (1008)")]
    NotMove(i64),
    /// A Move parameter that is not `{"x":..,"y":..,"z":..}`.
    #[error("bad Move parameter {parameter:?}: {reason}")]
    Parameter {
        /// The parameter.
        parameter: String,
        /// serde_json's error.
        reason: String,
    },
    /// A `[robot.go2] networks` entry that is not a local interface or address.
    #[error("robot.go2.networks: {entry:?}: {reason}")]
    Network {
        /// The entry.
        entry: String,
        /// Why it was refused.
        reason: String,
    },
    /// CDR encoding or decoding failed.
    #[error("CDR: {0}")]
    Cdr(String),
    /// rustdds could not create a participant, topic, publisher, subscriber or endpoint.
    #[error("cannot create the DDS {what}: {source}")]
    Create {
        /// Which entity.
        what: &'static str,
        /// rustdds's error.
        source: rustdds::dds::CreateError,
    },
    /// rustdds refused a write.
    #[error("DDS write on {topic} failed: {reason}")]
    Write {
        /// The topic.
        topic: &'static str,
        /// rustdds's error.
        reason: String,
    },
}
