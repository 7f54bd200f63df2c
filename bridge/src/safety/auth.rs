//! Only the operator starts the robot; anyone may stop it.
//!
//! The messages that can make the robot move, a START (`operator_command_t`, which also
//! re-arms after an e-stop) and a goal (`goal_selection_t`), are obeyed only when signed with
//! the operator key. STOP and ESTOP are obeyed from anyone, signed or not.
//!
//! - **Key**: 32 random bytes, written as 64 hexadecimal digits on one line in a file that
//!   only its owner may write and nobody else may read or write except its group
//!   (`/etc/semgeonav/operator.key`, mode 0640, group `semgeonav`; made by
//!   `semgeonav-bridge keygen`, see `bridge/systemd/install.sh`). [`OperatorKey::load`]
//!   refuses anything else.
//! - **MAC**: HMAC-SHA256 under the key over `"semgeonav-auth-v1"`, NUL, the LCM channel name,
//!   NUL and the encoded message (its fingerprint included) up to its `mac` member, which is
//!   the last 32 bytes of the packet ([`mac`]). The channel and the fingerprint are covered, so
//!   a signed message is not accepted on another channel or as another type.
//! - **Replay**: each message carries the sender's `counter`, which must be strictly greater
//!   than the last one accepted from the same `source` for the same type ([`Verifier`]).
//!   [`Signer`] counts from the wall-clock time in microseconds, so a restarted console still
//!   counts up.
//! - **Freshness**: the message's `utime` must be within `[operator] max_skew_s` of the
//!   receiver's clock, and not before the receiver started ([`Verifier::not_before`]): a
//!   message recorded before a bridge restart is not accepted by the new bridge, whose
//!   counters start empty.
//!
//! Verification compares MACs in constant time ([`hmac::Mac::verify_slice`]).

use std::collections::HashMap;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use hmac::digest::KeyInit;
use hmac::{Hmac, Mac};
use sha2::Sha256;
use thiserror::Error;

use crate::msgs::{CodecError, GoalSelection, LcmMessage, MAC_LEN, OperatorCommand};

/// Bytes of an operator key.
pub const KEY_LEN: usize = 32;
/// The domain of the MAC: what a key signs for SemGeoNav and nothing else.
const DOMAIN: &[u8] = b"semgeonav-auth-v1";
/// Senders whose counters are remembered; past it the least recent is forgotten (only a
/// holder of the key can add one).
pub const SOURCES_KEPT: usize = 64;

type HmacSha256 = Hmac<Sha256>;

/// The operator key could not be loaded or written.
#[derive(Debug, Error)]
pub enum KeyError {
    /// The file could not be read or written.
    #[error("operator key {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Others may read or write the file, or its group may write it.
    #[error(
        "operator key {}: mode {mode:04o} lets others read or change it (use 0600 or 0640: \
         chmod 0640 {0})", path.display()
    )]
    Permissions {
        /// The file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// Not a regular file.
    #[error("operator key {}: not a regular file", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// Not 64 hexadecimal digits.
    #[error(
        "operator key {}: expected {} hexadecimal digits on one line ({why})",
        path.display(),
        2 * KEY_LEN
    )]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// No random bytes for a new key.
    #[error("cannot read random bytes from /dev/urandom")]
    Random(#[source] std::io::Error),
}

/// The operator key. Its `Debug` does not show the key.
#[derive(Clone, PartialEq, Eq)]
pub struct OperatorKey([u8; KEY_LEN]);

impl fmt::Debug for OperatorKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("OperatorKey(..)")
    }
}

impl OperatorKey {
    /// The key with these bytes.
    pub const fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// A new random key (from the kernel's generator).
    pub fn generate() -> Result<Self, KeyError> {
        let mut bytes = [0u8; KEY_LEN];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))
            .map_err(KeyError::Random)?;
        Ok(Self(bytes))
    }

    /// The key as the file holds it: 64 lowercase hexadecimal digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The key written as [`Self::to_hex`] (surrounding white space allowed).
    pub fn from_hex(text: &str) -> Result<Self, String> {
        let text = text.trim();
        if text.len() != 2 * KEY_LEN {
            return Err(format!("{} characters", text.chars().count()));
        }
        let mut bytes = [0u8; KEY_LEN];
        for (i, b) in bytes.iter_mut().enumerate() {
            let pair = text.get(2 * i..2 * i + 2).ok_or("not ASCII")?;
            *b =
                u8::from_str_radix(pair, 16).map_err(|_| format!("{pair:?} is not hexadecimal"))?;
        }
        Ok(Self(bytes))
    }

    /// Loads the key from `path`, refusing a file that others may read or write.
    pub fn load(path: &Path) -> Result<Self, KeyError> {
        use std::os::unix::fs::MetadataExt;
        let io = |source| KeyError::Io {
            path: path.to_owned(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(KeyError::NotAFile {
                path: path.to_owned(),
            });
        }
        let mode = meta.mode() & 0o7777;
        // Group read is allowed (the operators' group); group write and anything for others
        // are not.
        if mode & 0o037 != 0 {
            return Err(KeyError::Permissions {
                path: path.to_owned(),
                mode,
            });
        }
        let text = std::fs::read_to_string(path).map_err(io)?;
        Self::from_hex(&text).map_err(|why| KeyError::Format {
            path: path.to_owned(),
            why,
        })
    }

    /// Writes this key to a new file at `path` with mode 0600 (never over an existing file).
    pub fn write_new(&self, path: &Path) -> Result<(), KeyError> {
        use std::os::unix::fs::OpenOptionsExt;
        let io = |source| KeyError::Io {
            path: path.to_owned(),
            source,
        };
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(path)
            .map_err(io)?;
        writeln!(f, "{}", self.to_hex()).map_err(io)?;
        f.sync_all().map_err(io)
    }
}

/// HMAC-SHA256 of `signed` (an encoded message up to its `mac` member) on `channel`.
pub fn mac(key: &OperatorKey, channel: &str, signed: &[u8]) -> [u8; MAC_LEN] {
    let out = keyed(key, channel, signed).finalize().into_bytes();
    let mut mac = [0u8; MAC_LEN];
    mac.copy_from_slice(&out);
    mac
}

fn keyed(key: &OperatorKey, channel: &str, signed: &[u8]) -> HmacSha256 {
    // HMAC pads a key shorter than the hash's block with zeros (RFC 2104), so the 32-byte key
    // padded to SHA-256's 64-byte block is the same key, in the infallible constructor.
    let mut block = [0u8; 64];
    block[..KEY_LEN].copy_from_slice(&key.0);
    let mut m = <HmacSha256 as KeyInit>::new(&block.into());
    m.update(DOMAIN);
    m.update(&[0]);
    m.update(channel.as_bytes());
    m.update(&[0]);
    m.update(signed);
    m
}

/// A message type that carries `counter` and `mac` as its last members.
pub trait Signed: LcmMessage {
    /// For logs and the replay window: `"operator command"`, `"goal"`.
    const KIND: &'static str;
    /// Time of the message, microseconds.
    fn utime(&self) -> i64;
    /// The claimed sender.
    fn source(&self) -> &str;
    /// The sender's counter.
    fn counter(&self) -> i64;
    /// Sets time, counter and MAC.
    fn set_auth(&mut self, utime: i64, counter: i64, mac: [u8; MAC_LEN]);
}

/// [`Signed`] for a message type with the members `utime`, `source`, `counter` and `mac`.
macro_rules! signed {
    ($ty:ty, $kind:literal) => {
        impl Signed for $ty {
            const KIND: &'static str = $kind;
            fn utime(&self) -> i64 {
                self.utime
            }
            fn source(&self) -> &str {
                &self.source
            }
            fn counter(&self) -> i64 {
                self.counter
            }
            fn set_auth(&mut self, utime: i64, counter: i64, mac: [u8; MAC_LEN]) {
                (self.utime, self.counter, self.mac) = (utime, counter, mac);
            }
        }
    };
}

signed!(OperatorCommand, "operator command");
signed!(GoalSelection, "goal");

/// Signs outgoing messages: the console's and the simulator's side.
#[derive(Debug, Clone)]
pub struct Signer {
    key: OperatorKey,
    counter: i64,
}

impl Signer {
    /// A signer with `key`.
    pub fn new(key: OperatorKey) -> Self {
        Self { key, counter: 0 }
    }

    /// Stamps `msg` with `utime` (wall clock, µs) and the next counter (at least `utime`, so
    /// a restarted sender still counts up), signs it for `channel` and returns the packet.
    pub fn sign<T: Signed>(
        &mut self,
        channel: &str,
        msg: &mut T,
        utime: i64,
    ) -> Result<Vec<u8>, CodecError> {
        self.counter = self.counter.saturating_add(1).max(utime);
        msg.set_auth(utime, self.counter, [0; MAC_LEN]);
        let mut bytes = msg.encode()?;
        let split = bytes.len().saturating_sub(MAC_LEN);
        let tag = mac(&self.key, channel, &bytes[..split]);
        bytes[split..].copy_from_slice(&tag);
        msg.set_auth(utime, self.counter, tag);
        Ok(bytes)
    }
}

/// "stamped 60.1 s ago" / "stamped 2.0 s in the future": how far a stamp is from now.
fn stamp_age(age_s: f64) -> String {
    if age_s >= 0.0 {
        format!("stamped {age_s:.1} s ago")
    } else {
        format!("stamped {:.1} s in the future", -age_s)
    }
}

/// Why a signed-only message was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AuthError {
    /// No MAC at all.
    #[error("unsigned")]
    Unsigned,
    /// The MAC is not the operator key's over this message on this channel.
    #[error("bad signature")]
    BadMac,
    /// `utime` too far from the receiver's clock.
    #[error("{} by this computer's clock (at most {max_s} s either way)", stamp_age(*.age_s))]
    Stale {
        /// Receiver's time minus the message's, seconds.
        age_s: f64,
        /// `[operator] max_skew_s`.
        max_s: f64,
    },
    /// Stamped before the receiver started (recorded earlier, replayed after a restart).
    #[error("stamped before this bridge started")]
    BeforeStart,
    /// The counter is not above the last one accepted from this source.
    #[error("replayed: counter {counter} is not above {last}, the last accepted")]
    Replay {
        /// The message's counter.
        counter: i64,
        /// The last accepted.
        last: i64,
    },
}

/// Checks incoming signed messages: the bridge's side.
#[derive(Debug)]
pub struct Verifier {
    key: OperatorKey,
    max_skew_us: i64,
    /// Messages stamped before this (µs) are refused.
    not_before_us: i64,
    /// Last counter accepted per (type, source), and when (µs) for eviction.
    last: HashMap<(&'static str, String), (i64, i64)>,
}

impl Verifier {
    /// A verifier with `key` that accepts messages stamped within `max_skew_s` of its clock.
    pub fn new(key: OperatorKey, max_skew_s: f64) -> Self {
        Self {
            key,
            max_skew_us: (max_skew_s * 1e6) as i64,
            not_before_us: i64::MIN,
            last: HashMap::new(),
        }
    }

    /// The same, refusing messages stamped before `utime` (µs): the time the receiver
    /// started, so nothing recorded before a restart is accepted after it.
    pub fn not_before(self, utime: i64) -> Self {
        Self {
            not_before_us: utime,
            ..self
        }
    }

    /// Checks `packet` (the received bytes of `msg`) on `channel` at `now_utime` (µs) and, if
    /// it is good, remembers its counter.
    pub fn verify<T: Signed>(
        &mut self,
        channel: &str,
        packet: &[u8],
        msg: &T,
        now_utime: i64,
    ) -> Result<(), AuthError> {
        let split = packet.len().saturating_sub(MAC_LEN);
        let (signed, tag) = packet.split_at(split);
        if tag.iter().all(|b| *b == 0) {
            return Err(AuthError::Unsigned);
        }
        keyed(&self.key, channel, signed)
            .verify_slice(tag)
            .map_err(|_| AuthError::BadMac)?;
        let age_us = now_utime.saturating_sub(msg.utime());
        if age_us.saturating_abs() > self.max_skew_us {
            return Err(AuthError::Stale {
                age_s: age_us as f64 / 1e6,
                max_s: self.max_skew_us as f64 / 1e6,
            });
        }
        if msg.utime() < self.not_before_us {
            return Err(AuthError::BeforeStart);
        }
        let id = (T::KIND, msg.source().to_owned());
        if let Some(&(last, _)) = self.last.get(&id)
            && msg.counter() <= last
        {
            return Err(AuthError::Replay {
                counter: msg.counter(),
                last,
            });
        }
        if !self.last.contains_key(&id)
            && self.last.len() >= SOURCES_KEPT
            && let Some(oldest) = self
                .last
                .iter()
                .min_by_key(|(_, (_, at))| *at)
                .map(|(k, _)| k.clone())
        {
            self.last.remove(&oldest);
        }
        self.last.insert(id, (msg.counter(), now_utime));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: OperatorKey = OperatorKey::from_bytes([7; KEY_LEN]);
    const NOW: i64 = 1_765_000_000_000_000;

    fn start(source: &str) -> OperatorCommand {
        OperatorCommand {
            command: OperatorCommand::START,
            source: source.into(),
            ..OperatorCommand::default()
        }
    }

    #[test]
    fn hmac_sha256_matches_rfc_4231_case_2() {
        // RFC 4231 test case 2: key "Jefe", data "what do ya want for nothing?".
        let mut m = <HmacSha256 as Mac>::new_from_slice(b"Jefe").unwrap();
        m.update(b"what do ya want for nothing?");
        let hex: String = m
            .finalize()
            .into_bytes()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(
            hex,
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }

    #[test]
    fn the_mac_covers_domain_channel_and_bytes() {
        // By hand: HMAC(key, "semgeonav-auth-v1\0CH\0" ++ bytes) equals the streamed one.
        let mut m = <HmacSha256 as Mac>::new_from_slice(&[7; KEY_LEN]).unwrap();
        m.update(b"semgeonav-auth-v1\0CH\0abc");
        let want: [u8; 32] = m.finalize().into_bytes().into();
        assert_eq!(mac(&KEY, "CH", b"abc"), want);
        assert_ne!(mac(&KEY, "CH2", b"abc"), want);
        assert_ne!(mac(&KEY, "CH", b"abd"), want);
    }

    #[test]
    fn signed_messages_verify_once() {
        let mut signer = Signer::new(KEY);
        let mut verifier = Verifier::new(KEY, 2.0);
        let mut msg = start("console@a");
        let bytes = signer.sign("OP", &mut msg, NOW).unwrap();
        assert_eq!(OperatorCommand::decode(&bytes).unwrap(), msg);
        assert_eq!(msg.counter, NOW);
        assert_eq!(verifier.verify("OP", &bytes, &msg, NOW + 10), Ok(()));
        // The same packet again is a replay.
        assert_eq!(
            verifier.verify("OP", &bytes, &msg, NOW + 20),
            Err(AuthError::Replay {
                counter: NOW,
                last: NOW
            })
        );
        // The next one counts up even at the same time.
        let mut next = start("console@a");
        let bytes2 = signer.sign("OP", &mut next, NOW).unwrap();
        assert_eq!(next.counter, NOW + 1);
        assert_eq!(verifier.verify("OP", &bytes2, &next, NOW + 30), Ok(()));
    }

    #[test]
    fn unsigned_tampered_foreign_and_misdirected_messages_are_refused() {
        let mut verifier = Verifier::new(KEY, 2.0);
        let unsigned = start("anyone");
        let bytes = unsigned.encode().unwrap();
        assert_eq!(
            verifier.verify("OP", &bytes, &unsigned, NOW),
            Err(AuthError::Unsigned)
        );
        let mut msg = start("console@a");
        let good = Signer::new(KEY).sign("OP", &mut msg, NOW).unwrap();
        // Another channel, another key, one flipped bit.
        assert_eq!(
            verifier.verify("OP2", &good, &msg, NOW),
            Err(AuthError::BadMac)
        );
        let mut other = start("console@a");
        let foreign = Signer::new(OperatorKey::from_bytes([8; KEY_LEN]))
            .sign("OP", &mut other, NOW)
            .unwrap();
        assert_eq!(
            verifier.verify("OP", &foreign, &other, NOW),
            Err(AuthError::BadMac)
        );
        let mut flipped = good.clone();
        flipped[8 + 8] ^= 0x01; // the command byte
        let decoded = OperatorCommand::decode(&flipped).unwrap();
        assert_eq!(
            verifier.verify("OP", &flipped, &decoded, NOW),
            Err(AuthError::BadMac)
        );
        // The good one still passes: refusals remember nothing.
        assert_eq!(verifier.verify("OP", &good, &msg, NOW), Ok(()));
    }

    #[test]
    fn stale_and_future_messages_are_refused_at_the_window_edge() {
        let mut verifier = Verifier::new(KEY, 2.0);
        let mut signer = Signer::new(KEY);
        let mut msg = start("a");
        let bytes = signer.sign("OP", &mut msg, NOW).unwrap();
        assert_eq!(
            verifier.verify("OP", &bytes, &msg, NOW + 2_000_001),
            Err(AuthError::Stale {
                age_s: 2.000_001,
                max_s: 2.0
            })
        );
        assert!(matches!(
            verifier.verify("OP", &bytes, &msg, NOW - 2_000_001),
            Err(AuthError::Stale { .. })
        ));
        assert_eq!(verifier.verify("OP", &bytes, &msg, NOW + 2_000_000), Ok(()));
        // Said as an age or a lead, not as a signed offset.
        let old = AuthError::Stale {
            age_s: 60.099,
            max_s: 2.0,
        };
        assert_eq!(
            old.to_string(),
            "stamped 60.1 s ago by this computer's clock (at most 2 s either way)"
        );
        let ahead = AuthError::Stale {
            age_s: -3.04,
            max_s: 2.0,
        };
        assert_eq!(
            ahead.to_string(),
            "stamped 3.0 s in the future by this computer's clock (at most 2 s either way)"
        );
    }

    #[test]
    fn a_message_stamped_before_the_receiver_started_is_refused() {
        // Recorded 1 s before a restart, replayed 0.5 s after it: within the skew window, and
        // the new verifier has no counter for the source, but it predates the start.
        let mut signer = Signer::new(KEY);
        let mut msg = start("console@a");
        let recorded = signer.sign("OP", &mut msg, NOW - 1_000_000).unwrap();
        let mut restarted = Verifier::new(KEY, 5.0).not_before(NOW);
        assert_eq!(
            restarted.verify("OP", &recorded, &msg, NOW + 500_000),
            Err(AuthError::BeforeStart)
        );
        let mut fresh = start("console@a");
        let now = signer.sign("OP", &mut fresh, NOW + 400_000).unwrap();
        assert_eq!(restarted.verify("OP", &now, &fresh, NOW + 500_000), Ok(()));
    }

    #[test]
    fn counters_are_per_source_and_type() {
        let mut verifier = Verifier::new(KEY, 2.0);
        let mut a = Signer::new(KEY);
        let mut b = Signer::new(KEY);
        let mut ma = start("a");
        let pa = a.sign("OP", &mut ma, NOW + 100).unwrap();
        let mut mb = start("b");
        let pb = b.sign("OP", &mut mb, NOW).unwrap();
        assert_eq!(verifier.verify("OP", &pa, &ma, NOW), Ok(()));
        // b's counter is below a's, but b is another source.
        assert_eq!(verifier.verify("OP", &pb, &mb, NOW), Ok(()));
        // A goal from a with a lower counter than a's START: another type.
        let mut goal = GoalSelection {
            goal_id: 3,
            source: "a".into(),
            ..GoalSelection::default()
        };
        let pg = b.sign("GOAL", &mut goal, NOW).unwrap();
        assert_eq!(verifier.verify("GOAL", &pg, &goal, NOW), Ok(()));
    }

    #[test]
    fn remembered_sources_are_bounded() {
        let mut verifier = Verifier::new(KEY, 10.0);
        let mut signer = Signer::new(KEY);
        for i in 0..(SOURCES_KEPT + 10) {
            let mut m = start(&format!("s{i}"));
            let p = signer.sign("OP", &mut m, NOW + i as i64).unwrap();
            verifier.verify("OP", &p, &m, NOW + i as i64).unwrap();
        }
        assert_eq!(verifier.last.len(), SOURCES_KEPT);
        assert!(
            !verifier
                .last
                .contains_key(&("operator command", "s0".into()))
        );
    }

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "semgeonav-auth-{}-{name}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn key_files_round_trip_and_refuse_loose_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = temp("perm");
        let path = dir.join("operator.key");
        let key = OperatorKey::generate().unwrap();
        key.write_new(&path).unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(OperatorKey::load(&path).unwrap(), key);
        // Never over an existing key.
        assert!(matches!(key.write_new(&path), Err(KeyError::Io { .. })));
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        assert_eq!(OperatorKey::load(&path).unwrap(), key);
        for bad in [0o644, 0o660, 0o604, 0o602] {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(bad)).unwrap();
            let e = OperatorKey::load(&path).unwrap_err();
            assert!(
                matches!(e, KeyError::Permissions { mode, .. } if mode == bad),
                "{bad:o}: {e}"
            );
        }
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::write(&path, "abc\n").unwrap();
        let e = OperatorKey::load(&path).unwrap_err().to_string();
        assert!(e.contains("expected 64 hexadecimal digits"), "{e}");
        assert!(matches!(
            OperatorKey::load(&dir),
            Err(KeyError::NotAFile { .. })
        ));
        assert!(matches!(
            OperatorKey::load(&dir.join("missing")),
            Err(KeyError::Io { .. })
        ));
        assert!(format!("{key:?}").contains(".."));
        assert!(!format!("{key:?}").contains(&key.to_hex()[..8]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn hex_keys_parse_strictly() {
        let key = OperatorKey::from_bytes([0xab; KEY_LEN]);
        assert_eq!(
            OperatorKey::from_hex(&format!(" {}\n", key.to_hex())),
            Ok(key)
        );
        assert!(OperatorKey::from_hex(&"zz".repeat(KEY_LEN)).is_err());
        assert!(OperatorKey::from_hex(&"é".repeat(KEY_LEN)).is_err());
        assert!(OperatorKey::from_hex("").is_err());
    }
}
