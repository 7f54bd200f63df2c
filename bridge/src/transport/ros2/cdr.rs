//! OMG CDR (XCDR version 1, "plain CDR"), as ROS 2's DDS middlewares put messages on the
//! wire: primitives aligned to their size (8-byte types to 8) from the start of the payload
//! after the 4-byte encapsulation header, strings as a `u32` length that counts the closing
//! NUL, sequences as a `u32` element count, fixed arrays with no count.
//!
//! [`CdrReader`] reads both byte orders (the encapsulation header says which) and checks
//! every length against the bytes left before it allocates; [`CdrWriter`] writes little
//! endian, as every ROS 2 middleware does on x86 and ARM.

use thiserror::Error;

/// Encapsulation identifier of CDR big endian (`00 00`).
pub const CDR_BE: [u8; 2] = [0x00, 0x00];
/// Encapsulation identifier of CDR little endian (`00 01`).
pub const CDR_LE: [u8; 2] = [0x00, 0x01];

/// Why bytes are not a valid CDR encoding of the expected message.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum CdrError {
    /// The payload ended inside a field.
    #[error("truncated at byte {at}: {what} needs {need} more bytes, {left} left")]
    Truncated {
        /// Offset in the payload (after the encapsulation header).
        at: usize,
        /// The field being read.
        what: &'static str,
        /// Bytes the field needs.
        need: usize,
        /// Bytes left.
        left: usize,
    },
    /// An encapsulation this reader does not read (XCDR2, parameter lists).
    #[error("encapsulation {0:02x}{1:02x} is not plain CDR (00 00 or 00 01)")]
    Encapsulation(u8, u8),
    /// A string without its closing NUL or not UTF-8.
    #[error("string {what} at byte {at} is {why}")]
    BadString {
        /// The field.
        what: &'static str,
        /// Offset of its length.
        at: usize,
        /// `not NUL-terminated`, `not UTF-8`.
        why: &'static str,
    },
    /// Bytes left over after the message (a different type on the topic).
    #[error("{0} bytes left over after the message")]
    Trailing(usize),
}

/// Reads one CDR payload (after the encapsulation header).
#[derive(Debug)]
pub struct CdrReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader of `payload` (the bytes after the encapsulation header) in little-endian
    /// (`little`) or big-endian byte order.
    pub fn new(payload: &'a [u8], little: bool) -> Self {
        Self {
            bytes: payload,
            pos: 0,
            little,
        }
    }

    /// A reader of a whole serialized message: the 4-byte encapsulation header, then the
    /// payload.
    ///
    /// # Errors
    /// [`CdrError::Truncated`] for fewer than 4 bytes, [`CdrError::Encapsulation`] for
    /// anything but plain CDR.
    pub fn with_header(message: &'a [u8]) -> Result<Self, CdrError> {
        let Some((head, payload)) = message.split_first_chunk::<4>() else {
            return Err(CdrError::Truncated {
                at: 0,
                what: "encapsulation header",
                need: 4,
                left: message.len(),
            });
        };
        match [head[0], head[1]] {
            CDR_LE => Ok(Self::new(payload, true)),
            CDR_BE => Ok(Self::new(payload, false)),
            _ => Err(CdrError::Encapsulation(head[0], head[1])),
        }
    }

    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CdrError> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(CdrError::Truncated {
                at: self.pos,
                what,
                need: n,
                left,
            });
        }
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    fn align(&mut self, to: usize, what: &'static str) -> Result<(), CdrError> {
        let pad = (to - self.pos % to) % to;
        self.take(pad, what).map(|_| ())
    }

    fn fixed<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        self.align(N, what)?;
        let mut b = [0u8; N];
        b.copy_from_slice(self.take(N, what)?);
        if !self.little {
            b.reverse();
        }
        Ok(b)
    }

    /// A `uint8` (or `bool`, `octet`).
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn u8(&mut self, what: &'static str) -> Result<u8, CdrError> {
        Ok(self.take(1, what)?[0])
    }

    /// A `uint32`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn u32(&mut self, what: &'static str) -> Result<u32, CdrError> {
        self.fixed::<4>(what).map(u32::from_le_bytes)
    }

    /// An `int32`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn i32(&mut self, what: &'static str) -> Result<i32, CdrError> {
        self.fixed::<4>(what).map(i32::from_le_bytes)
    }

    /// A `float64`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn f64(&mut self, what: &'static str) -> Result<f64, CdrError> {
        self.fixed::<8>(what).map(f64::from_le_bytes)
    }

    /// A fixed array of `N` `float64`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`].
    pub fn f64_array<const N: usize>(&mut self, what: &'static str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(what)?;
        }
        Ok(out)
    }

    /// A `string`: its length (counting the NUL), its bytes and the NUL. A length of 0 (no
    /// NUL at all, which some writers send for an empty string) reads as empty.
    ///
    /// # Errors
    /// [`CdrError::Truncated`], [`CdrError::BadString`].
    pub fn string(&mut self, what: &'static str) -> Result<String, CdrError> {
        let at = self.pos;
        let n = self.u32(what)? as usize;
        if n == 0 {
            return Ok(String::new());
        }
        let raw = self.take(n, what)?;
        let Some((0, text)) = raw.split_last() else {
            return Err(CdrError::BadString {
                what,
                at,
                why: "not NUL-terminated",
            });
        };
        String::from_utf8(text.to_vec()).map_err(|_| CdrError::BadString {
            what,
            at,
            why: "not UTF-8",
        })
    }

    /// A `sequence<uint8>`, borrowed from the payload.
    ///
    /// # Errors
    /// [`CdrError::Truncated`] (also for a count beyond the bytes left).
    pub fn bytes(&mut self, what: &'static str) -> Result<&'a [u8], CdrError> {
        let n = self.u32(what)? as usize;
        self.take(n, what)
    }

    /// A `sequence<float64>`.
    ///
    /// # Errors
    /// [`CdrError::Truncated`] (also for a count beyond the bytes left).
    pub fn f64_seq(&mut self, what: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.u32(what)? as usize;
        let left = self.bytes.len() - self.pos;
        if n > left / 8 {
            return Err(CdrError::Truncated {
                at: self.pos,
                what,
                need: n.saturating_mul(8),
                left,
            });
        }
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// Ends the message: anything left but alignment padding (at most 7 bytes, as some
    /// writers pad the payload to a multiple of 4) is an error.
    ///
    /// # Errors
    /// [`CdrError::Trailing`].
    pub fn finish(self) -> Result<(), CdrError> {
        let left = self.bytes.len() - self.pos;
        if left > 7 || self.bytes[self.pos..].iter().any(|b| *b != 0) {
            return Err(CdrError::Trailing(left));
        }
        Ok(())
    }
}

/// Writes one little-endian CDR message, encapsulation header included.
#[derive(Debug)]
pub struct CdrWriter {
    out: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// An empty message: the encapsulation header `00 01 00 00`.
    pub fn new() -> Self {
        let mut out = Vec::with_capacity(64);
        out.extend_from_slice(&[CDR_LE[0], CDR_LE[1], 0, 0]);
        Self { out }
    }

    fn align(&mut self, to: usize) {
        // Alignment counts from the end of the header.
        let pos = self.out.len() - 4;
        let pad = (to - pos % to) % to;
        self.out.resize(self.out.len() + pad, 0);
    }

    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.out.push(v);
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// A `string` (its length counts the NUL written after it).
    pub fn string(&mut self, s: &str) {
        self.u32(u32::try_from(s.len() + 1).unwrap_or(u32::MAX));
        self.out.extend_from_slice(s.as_bytes());
        self.out.push(0);
    }

    /// A `sequence<uint8>`.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(u32::try_from(b.len()).unwrap_or(u32::MAX));
        self.out.extend_from_slice(b);
    }

    /// The message, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_the_payload_start() {
        let mut w = CdrWriter::new();
        w.u8(7);
        w.f64(1.0);
        w.string("ab");
        let b = w.into_bytes();
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        // u8, 7 bytes of padding, f64, u32 length 3, "ab\0".
        assert_eq!(b.len(), 4 + 1 + 7 + 8 + 4 + 3);
        let mut r = CdrReader::with_header(&b).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.0);
        assert_eq!(r.string("c").unwrap(), "ab");
        r.finish().unwrap();
    }

    #[test]
    fn big_endian_payloads_read_too() {
        let mut b = vec![0, 0, 0, 0];
        b.extend_from_slice(&258u32.to_be_bytes());
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&2.5f64.to_be_bytes());
        let mut r = CdrReader::with_header(&b).unwrap();
        assert_eq!(r.u32("n").unwrap(), 258);
        assert_eq!(r.f64("x").unwrap(), 2.5);
    }

    #[test]
    fn bad_lengths_and_strings_are_errors_not_allocations() {
        let mut b = vec![0, 1, 0, 0];
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            CdrReader::with_header(&b).unwrap().bytes("data"),
            Err(CdrError::Truncated { what: "data", .. })
        ));
        assert!(matches!(
            CdrReader::with_header(&b).unwrap().f64_seq("d"),
            Err(CdrError::Truncated { .. })
        ));
        let mut s = vec![0, 1, 0, 0];
        s.extend_from_slice(&2u32.to_le_bytes());
        s.extend_from_slice(b"ab");
        assert!(matches!(
            CdrReader::with_header(&s).unwrap().string("frame_id"),
            Err(CdrError::BadString {
                why: "not NUL-terminated",
                ..
            })
        ));
        assert_eq!(
            CdrReader::with_header(&[0, 2, 0, 0]).unwrap_err(),
            CdrError::Encapsulation(0, 2)
        );
        assert!(CdrReader::with_header(&[0, 1]).is_err());
        let mut extra = CdrWriter::new();
        extra.u32(1);
        extra.u32(2);
        let extra = extra.into_bytes();
        let mut r = CdrReader::with_header(&extra).unwrap();
        r.u32("a").unwrap();
        assert_eq!(r.finish(), Err(CdrError::Trailing(4)));
    }
}
