//! The LCM message types, one per struct of `bridge/lcm/*.lcm` and
//! `bridge/lcm/external/*.lcm`: the Rust struct with the file's comments as its
//! documentation, the constants, the member [`Schema`] (from which the fingerprint is
//! computed) and the [`LcmMessage`] codec. They are generated at build time by
//! `bridge/build.rs` (the compiler is `bridge/build/lcm_types/`): a new member is one line
//! in a `.lcm` file.

use serde::{Deserialize, Serialize};

use super::schema::{Member, MemberType, Primitive, Schema};
use super::{CodecError, LcmMessage, Reader};

include!(concat!(env!("OUT_DIR"), "/lcm_types.rs"));

/// Bytes of the HMAC-SHA256 tag of [`GoalSelection::mac`] and [`OperatorCommand::mac`].
pub const MAC_LEN: usize = 32;

impl RcCommand {
    /// The sticks for forward speed `v` (m/s) and yaw rate `w` (rad/s, positive = left) on a
    /// stack whose full stick means `forward_scale` m/s and `yaw_scale` rad/s; each stick is
    /// clamped to [-1, 1], and anything not finite gives zero (a stop).
    pub fn velocity(v: f64, w: f64, forward_scale: f64, yaw_scale: f64) -> Self {
        let stick = |value: f64, scale: f64| {
            let s = value / scale;
            if s.is_finite() {
                s.clamp(-1.0, 1.0) as f32
            } else {
                0.0
            }
        };
        Self {
            left_stick: [0.0, stick(v, forward_scale)],
            right_stick: [-stick(w, yaw_scale), 0.0],
            ..Self::default()
        }
    }
}
