//! The LCM message types of `bridge/lcm/*.lcm` (package `semgeonav`), encoded and decoded in
//! pure Rust, byte for byte as the code `lcm-gen` generates does.
//!
//! The bridge talks to the robot, the cameras, the semantic module and the operator console
//! over LCM. The transports ([`crate::transport`]) move opaque bytes; this module turns them
//! into typed messages and back:
//!
//! - `types` (generated from the `.lcm` files at build time by `bridge/build.rs`): one
//!   struct per `.lcm` type ([`DepthImage`], [`RgbImage`], [`RobotState`],
//!   [`VelocityCommand`], [`GoalSelection`], [`OperatorCommand`], [`Candidate`],
//!   [`StreamStat`], [`Telemetry`], the field log's [`LogInfo`], [`LoopStep`],
//!   [`LoopEvent`], [`LinkRequest`], [`SemanticOp`], and the walk-these-ways
//!   [`RcCommand`]) with the `.lcm` constants as associated constants, its schema and its
//!   codec. The length members (`data_size`, `num_waypoints`, ...) are not stored: they are
//!   the lengths of the `Vec`s, written on encode, and arrays that share one must have
//!   equal lengths;
//! - the [`LcmMessage`] trait: [`LcmMessage::encode`] writes the 8-byte fingerprint and the
//!   body, [`LcmMessage::decode`] checks the fingerprint, decodes and refuses trailing bytes;
//! - [`schema`]: the members of each type and `lcm-gen`'s fingerprint algorithm over them
//!   (the fingerprints are computed at compile time from these descriptions);
//! - [`wire`]: the primitive encodings, a bounds-checked [`Reader`] and `put_*` writers;
//! - `error`: [`CodecError`].
//!
//! Decoding never panics and never allocates from an unchecked length: every length is
//! checked against the bytes left first. `byte` arrays (the 614,400-byte depth frames) are
//! copied in one `memcpy` each way.

mod error;
pub mod schema;
mod types;
pub mod wire;

#[cfg(test)]
mod tests;

pub use error::CodecError;
pub use schema::Schema;
pub use types::{
    Candidate, DepthImage, GoalSelection, LinkRequest, LogInfo, LoopEvent, LoopStep, MAC_LEN,
    OperatorCommand, RcCommand, RgbImage, RobotState, SemanticOp, StreamStat, Telemetry,
    VelocityCommand,
};
pub use wire::Reader;

/// An LCM message type: its fingerprint and its body encoding.
///
/// Implementors provide [`SCHEMA`](Self::SCHEMA) (from which the fingerprint is computed),
/// [`encode_body`](Self::encode_body) and [`decode_body`](Self::decode_body); nested types
/// are encoded with `encode_body` alone, without their fingerprint, as LCM does.
pub trait LcmMessage: Sized {
    /// The full LCM type name, for example `"semgeonav.depth_image_t"`.
    const TYPE_NAME: &'static str = Self::SCHEMA.type_name;
    /// The type's members, in declaration order.
    const SCHEMA: &'static Schema;
    /// The packed fingerprint, computed at compile time from [`SCHEMA`](Self::SCHEMA).
    const FINGERPRINT: u64 = schema::packed_fingerprint(Self::SCHEMA);
    /// The fewest bytes a body takes (all variable arrays and strings empty).
    const MIN_BODY_LEN: usize = schema::min_body_len(Self::SCHEMA);

    /// The on-wire fingerprint (`lcm-gen`'s packed fingerprint).
    fn fingerprint() -> u64 {
        Self::FINGERPRINT
    }

    /// Appends the body (no fingerprint). On error `out` may hold part of the body.
    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError>;

    /// Reads a body (no fingerprint) from `r`.
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError>;

    /// About how many bytes the body takes (to size the output buffer once).
    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN
    }

    /// The whole message: fingerprint, then body.
    fn encode(&self) -> Result<Vec<u8>, CodecError> {
        let mut out = Vec::with_capacity(8usize.saturating_add(self.body_len_hint()));
        wire::put_u64(&mut out, Self::fingerprint());
        self.encode_body(&mut out)?;
        Ok(out)
    }

    /// Decodes a whole message: checks the fingerprint, decodes the body and refuses
    /// trailing bytes.
    fn decode(bytes: &[u8]) -> Result<Self, CodecError> {
        let mut r = Reader::new(bytes);
        Self::read_fingerprint(&mut r)?;
        let msg = Self::decode_body(&mut r)?;
        r.finish()?;
        Ok(msg)
    }

    /// Reads the 8-byte fingerprint at `r` and checks it is this type's; the body is left
    /// unread (a packet whose body is checked later, off the bus thread).
    fn read_fingerprint(r: &mut Reader<'_>) -> Result<(), CodecError> {
        let found = r.read_u64()?;
        let expected = Self::fingerprint();
        if found == expected {
            Ok(())
        } else {
            Err(CodecError::Fingerprint { expected, found })
        }
    }
}

/// The fingerprint a message starts with, or `None` if it is shorter than 8 bytes (to
/// dispatch a packet of unknown type).
pub fn fingerprint_of(bytes: &[u8]) -> Option<u64> {
    Reader::new(bytes).read_u64().ok()
}

/// Encodes nested structs back to back (an array of structs).
fn encode_all<T: LcmMessage>(out: &mut Vec<u8>, items: &[T]) -> Result<(), CodecError> {
    for item in items {
        item.encode_body(out)?;
    }
    Ok(())
}

/// Decodes `len` nested structs (`len` from [`Reader::read_len`] with `T::MIN_BODY_LEN`).
fn decode_all<T: LcmMessage>(r: &mut Reader<'_>, len: usize) -> Result<Vec<T>, CodecError> {
    // Never reserve more elements than there are bytes left, whatever `len` says.
    let mut out = Vec::with_capacity(len.min(r.remaining()));
    for _ in 0..len {
        out.push(T::decode_body(r)?);
    }
    Ok(out)
}
