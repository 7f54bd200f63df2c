//! Errors of encoding and decoding.

/// Why a message could not be encoded or decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    /// The message starts with another type's fingerprint.
    #[error("fingerprint {found:#018x} is not the expected {expected:#018x}")]
    Fingerprint {
        /// The fingerprint of the type being decoded.
        expected: u64,
        /// The first 8 bytes of the message.
        found: u64,
    },
    /// The message ends inside a fixed-size field.
    #[error("message truncated: {needed} more bytes needed, {available} left")]
    Truncated {
        /// The size of the field being read.
        needed: usize,
        /// The bytes left in the message.
        available: usize,
    },
    /// A length field (array length or string length) is negative, zero for a string, or
    /// asks for more bytes than the message has left.
    #[error("invalid length {value} in `{field}`")]
    InvalidLength {
        /// The length member (or the string member).
        field: &'static str,
        /// The length as read.
        value: i64,
    },
    /// A `boolean` is neither 0 nor 1.
    #[error("invalid boolean {value} in `{field}`")]
    InvalidBool {
        /// The member.
        field: &'static str,
        /// The byte as read.
        value: i8,
    },
    /// A string is not NUL-terminated, holds a NUL before its end, or is not UTF-8.
    #[error("invalid string in `{field}`: {reason}")]
    InvalidString {
        /// The member.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Bytes are left after the message (a message must fill its packet exactly).
    #[error("{0} trailing bytes after the message")]
    TrailingBytes(usize),
    /// Two arrays that share a length member have different lengths (on encode).
    #[error("`{field}` has {found} elements, its length member says {expected}")]
    MismatchedLengths {
        /// The array whose length differs from the first array of its length member.
        field: &'static str,
        /// The length of the first array.
        expected: usize,
        /// The length of this one.
        found: usize,
    },
    /// An array or string is longer than an `int32_t` length can say (on encode).
    #[error("`{field}` is too long for LCM ({len} elements or bytes)")]
    TooLong {
        /// The member.
        field: &'static str,
        /// Its length.
        len: usize,
    },
}
