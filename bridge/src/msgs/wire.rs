//! The primitive encodings of LCM: a bounds-checked [`Reader`] and `put_*` writers.
//!
//! All numbers are big-endian. A `boolean` is an `int8_t` 0 or 1. A `string` is an `int32_t`
//! length that counts the terminating NUL, the UTF-8 bytes, then the NUL. Arrays are their
//! elements back to back; a variable-size array's length is its own, earlier, `int32_t`
//! member. `byte` arrays are copied whole (one `memcpy`), never byte by byte.

use super::CodecError;

/// A cursor over an encoded message. Every read is bounds-checked and returns an error
/// instead of panicking; lengths read from the wire are checked against the bytes left
/// before anything is allocated.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    rest: &'a [u8],
    consumed: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self {
            rest: bytes,
            consumed: 0,
        }
    }

    /// The bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.rest.len()
    }

    /// The bytes read so far.
    pub fn position(&self) -> usize {
        self.consumed
    }

    /// Fails with [`CodecError::TrailingBytes`] unless everything was read.
    pub fn finish(self) -> Result<(), CodecError> {
        match self.rest.len() {
            0 => Ok(()),
            n => Err(CodecError::TrailingBytes(n)),
        }
    }

    /// The next `n` bytes, borrowed.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], CodecError> {
        match self.rest.split_at_checked(n) {
            Some((head, tail)) => {
                self.rest = tail;
                self.consumed += n;
                Ok(head)
            }
            None => Err(CodecError::Truncated {
                needed: n,
                available: self.rest.len(),
            }),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CodecError> {
        match self.rest.split_first_chunk::<N>() {
            Some((head, tail)) => {
                self.rest = tail;
                self.consumed += N;
                Ok(*head)
            }
            None => Err(CodecError::Truncated {
                needed: N,
                available: self.rest.len(),
            }),
        }
    }

    /// 8 bytes as an unsigned number (a fingerprint).
    pub fn read_u64(&mut self) -> Result<u64, CodecError> {
        self.array::<8>().map(u64::from_be_bytes)
    }

    /// A `boolean`: 0 or 1, anything else is [`CodecError::InvalidBool`].
    pub fn read_bool(&mut self, field: &'static str) -> Result<bool, CodecError> {
        match self.read_number::<i8>()? {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(CodecError::InvalidBool { field, value }),
        }
    }

    /// An `int32_t` length member, checked: not negative, and `len * min_elem_len` bytes
    /// must still be left (`min_elem_len` is the fewest bytes all the arrays that use this
    /// length take per element together).
    pub fn read_len(
        &mut self,
        field: &'static str,
        min_elem_len: usize,
    ) -> Result<usize, CodecError> {
        let value = self.read_number::<i32>()?;
        let invalid = CodecError::InvalidLength {
            field,
            value: i64::from(value),
        };
        let Ok(len) = usize::try_from(value) else {
            return Err(invalid);
        };
        match len.checked_mul(min_elem_len) {
            Some(bytes) if bytes <= self.remaining() => Ok(len),
            _ => Err(invalid),
        }
    }

    /// A `string`. Its length must count a NUL that ends it, and the bytes before must be
    /// UTF-8 without NUL (C readers would cut the string at an inner NUL).
    pub fn read_string(&mut self, field: &'static str) -> Result<String, CodecError> {
        let value = self.read_number::<i32>()?;
        let len = match usize::try_from(value) {
            Ok(len) if len >= 1 && len <= self.remaining() => len,
            _ => {
                return Err(CodecError::InvalidLength {
                    field,
                    value: i64::from(value),
                });
            }
        };
        let bytes = self.take(len)?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err(CodecError::InvalidString {
                field,
                reason: "not NUL-terminated",
            });
        };
        if text.contains(&0) {
            return Err(CodecError::InvalidString {
                field,
                reason: "NUL inside the string",
            });
        }
        match std::str::from_utf8(text) {
            Ok(s) => Ok(s.to_owned()),
            Err(_) => Err(CodecError::InvalidString {
                field,
                reason: "not UTF-8",
            }),
        }
    }

    /// A fixed-size `byte` array (`byte mac[32]`).
    pub fn read_array<const N: usize>(&mut self) -> Result<[u8; N], CodecError> {
        self.array::<N>()
    }

    /// `len` raw bytes (a `byte` array), copied in one go.
    pub fn read_bytes(&mut self, len: usize) -> Result<Vec<u8>, CodecError> {
        self.take(len).map(<[u8]>::to_vec)
    }

    /// One number.
    pub fn read_number<T: Number>(&mut self) -> Result<T, CodecError> {
        self.take(T::SIZE).map(T::from_be_slice)
    }

    /// `len` numbers, from one bounds check.
    pub fn read_numbers<T: Number>(&mut self, len: usize) -> Result<Vec<T>, CodecError> {
        let bytes = self.take(len.saturating_mul(T::SIZE))?;
        Ok(bytes.chunks_exact(T::SIZE).map(T::from_be_slice).collect())
    }

    /// `len` `string`s.
    pub fn read_strings(
        &mut self,
        field: &'static str,
        len: usize,
    ) -> Result<Vec<String>, CodecError> {
        // `len` was bounded by the bytes left (5 per string at least) by `read_len`.
        let mut out = Vec::with_capacity(len);
        for _ in 0..len {
            out.push(self.read_string(field)?);
        }
        Ok(out)
    }
}

/// Appends 8 bytes of an unsigned number (a fingerprint).
pub fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_be_bytes());
}

/// Appends a `boolean` (1 or 0).
pub fn put_bool(out: &mut Vec<u8>, v: bool) {
    out.push(u8::from(v));
}

/// The `int32_t` that says `len`, or [`CodecError::TooLong`].
pub fn len_i32(field: &'static str, len: usize) -> Result<i32, CodecError> {
    i32::try_from(len).map_err(|_| CodecError::TooLong { field, len })
}

/// Appends a length member.
pub fn put_len(out: &mut Vec<u8>, field: &'static str, len: usize) -> Result<(), CodecError> {
    len_i32(field, len)?.put(out);
    Ok(())
}

/// [`CodecError::MismatchedLengths`] unless `found == expected` (arrays sharing a length
/// member must have the same length).
pub fn same_len(field: &'static str, expected: usize, found: usize) -> Result<(), CodecError> {
    if expected == found {
        Ok(())
    } else {
        Err(CodecError::MismatchedLengths {
            field,
            expected,
            found,
        })
    }
}

/// Appends a `string`. A string with a NUL inside is refused (C readers would cut it).
pub fn put_string(out: &mut Vec<u8>, field: &'static str, s: &str) -> Result<(), CodecError> {
    if s.as_bytes().contains(&0) {
        return Err(CodecError::InvalidString {
            field,
            reason: "NUL inside the string",
        });
    }
    let len = s.len().saturating_add(1);
    len_i32(field, len)?.put(out);
    out.reserve(len);
    out.extend_from_slice(s.as_bytes());
    out.push(0);
    Ok(())
}

/// Appends raw bytes (a `byte` array) in one copy.
pub fn put_bytes(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(bytes);
}

/// Appends `string`s.
pub fn put_strings(
    out: &mut Vec<u8>,
    field: &'static str,
    values: &[String],
) -> Result<(), CodecError> {
    for s in values {
        put_string(out, field, s)?;
    }
    Ok(())
}

/// A number of the LCM type language (`int8_t` to `int64_t`, `float`, `double`): its size
/// on the wire and its big-endian encoding.
pub trait Number: Copy {
    /// Bytes per value.
    const SIZE: usize;
    /// Appends the value.
    fn put(self, out: &mut Vec<u8>);
    /// The value of `bytes` (exactly [`SIZE`](Self::SIZE) of them).
    fn from_be_slice(bytes: &[u8]) -> Self;
}

macro_rules! number {
    ($($t:ty),*) => {$(
        impl Number for $t {
            const SIZE: usize = std::mem::size_of::<$t>();

            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_be_bytes());
            }

            fn from_be_slice(bytes: &[u8]) -> Self {
                let mut be = [0u8; std::mem::size_of::<$t>()];
                be.copy_from_slice(bytes);
                <$t>::from_be_bytes(be)
            }
        }
    )*};
}

number!(i8, i16, i32, i64, f32, f64);

/// Appends numbers back to back.
pub fn put_numbers<T: Number>(out: &mut Vec<u8>, values: &[T]) {
    out.reserve(values.len().saturating_mul(T::SIZE));
    for v in values {
        v.put(out);
    }
}
