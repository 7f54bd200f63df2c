//! The receiving side of LCM's UDP multicast provider (`udpm://`), read by the bus thread
//! itself.
//!
//! liblcm's own receiver drains the socket into buffers of its own on a thread of its own and,
//! when the handlers fall behind, discards buffered packets without telling anyone: in a flood
//! of 30,000 small packets, 3,899 reached the handlers, the kernel dropped 127 and liblcm
//! discarded the rest, counted nowhere. This receiver reads the socket on the bus thread, so a
//! packet is either read here or left in the socket, where the kernel counts what it drops
//! ([`super::kernel_drops`]). What it reads is a message for a subscribed channel (handed to
//! its handler, which counts it), a message for another channel (not ours: ignored), or
//! counted in [`UdpmStats`].
//!
//! Wire format (LCM's UDP multicast protocol, as liblcm writes it; all integers big-endian):
//!
//! - a message that fits one datagram: magic `0x4c433032` ("LC02"), sequence number (u32), the
//!   channel name and a NUL, the payload;
//! - a fragment: magic `0x4c433033` ("LC03"), sequence number (u32), the message's size (u32),
//!   this fragment's offset in it (u32), fragment number (u16), number of fragments (u16); the
//!   first fragment then has the channel name and a NUL; then the fragment's bytes.
//!
//! Fragments are reassembled per sender (address and port), at most [`MAX_PARTIALS`] messages
//! at a time and [`MAX_MESSAGE`] bytes each; a message whose fragments do not all arrive (a
//! newer message from the same sender, or a full table) is counted as lost.

use std::borrow::Cow;
use std::collections::HashMap;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use thiserror::Error;

/// "LC02": a whole message.
const MAGIC_SHORT: u32 = 0x4c43_3032;
/// "LC03": one fragment.
const MAGIC_FRAGMENT: u32 = 0x4c43_3033;
/// Longest channel name LCM allows, bytes.
const MAX_CHANNEL: usize = 63;
/// The largest message reassembled, bytes (the largest `[lcm.limits]` value).
pub const MAX_MESSAGE: usize = 64 << 20;
/// The receive buffer asked for when the URL gives no `recv_buf_size`, bytes (the kernel
/// caps it at `net.core.rmem_max`).
pub const DEFAULT_RECV_BUF: usize = 4 << 20;
/// Fragmented messages being reassembled at once.
pub const MAX_PARTIALS: usize = 4;

/// Counters of what the receiver read but could not hand to a handler.
#[derive(Debug, Default)]
pub struct UdpmStats {
    /// Datagrams that are not LCM packets (bad magic, truncated header, bad channel name,
    /// fragment outside its message, message over [`MAX_MESSAGE`]).
    pub bad_packets: AtomicU64,
    /// Fragmented messages discarded before all their fragments arrived.
    pub lost_messages: AtomicU64,
    /// Messages read on subscribed channels.
    pub delivered: AtomicU64,
}

/// A `udpm://` URL that cannot be opened.
#[derive(Debug, Error)]
pub enum UdpmError {
    /// Not `udpm://GROUP:PORT[?options]` with a multicast group.
    #[error("{0:?} is not a udpm://GROUP:PORT URL with a multicast group")]
    Url(String),
    /// The socket could not be set up.
    #[error("cannot open the LCM receive socket for {url}")]
    Socket {
        /// The URL.
        url: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Group, port and receive buffer size of a `udpm://` URL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UdpmUrl {
    /// Multicast group.
    pub group: Ipv4Addr,
    /// Port.
    pub port: u16,
    /// `recv_buf_size`, bytes, if given.
    pub recv_buf_size: Option<usize>,
}

impl UdpmUrl {
    /// Parses `udpm://GROUP:PORT[?ttl=N&recv_buf_size=N]`.
    pub fn parse(url: &str) -> Result<Self, UdpmError> {
        let bad = || UdpmError::Url(url.to_owned());
        let rest = url.strip_prefix("udpm://").ok_or_else(bad)?;
        let (addr, options) = rest.split_once('?').unwrap_or((rest, ""));
        let (group, port) = addr.rsplit_once(':').ok_or_else(bad)?;
        let group: Ipv4Addr = group.parse().map_err(|_| bad())?;
        let port: u16 = port.parse().map_err(|_| bad())?;
        if !group.is_multicast() || port == 0 {
            return Err(bad());
        }
        let recv_buf_size = options
            .split('&')
            .find_map(|o| o.strip_prefix("recv_buf_size="))
            .map(|v| v.parse().map_err(|_| bad()))
            .transpose()?;
        Ok(Self {
            group,
            port,
            recv_buf_size,
        })
    }
}

/// One packet, parsed.
#[derive(Debug, PartialEq, Eq)]
pub enum Packet<'a> {
    /// A whole message.
    Short {
        /// Channel.
        channel: &'a str,
        /// Payload.
        payload: &'a [u8],
    },
    /// A fragment.
    Fragment {
        /// The sender's sequence number of the message.
        seq: u32,
        /// The message's size.
        size: u32,
        /// This fragment's offset.
        offset: u32,
        /// This fragment's number.
        number: u16,
        /// The message's number of fragments.
        count: u16,
        /// The channel (first fragment only).
        channel: Option<&'a str>,
        /// The fragment's bytes.
        data: &'a [u8],
    },
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_be_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_be_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

/// A NUL-terminated channel name at the start of `b`, and what follows it.
fn channel(b: &[u8]) -> Option<(&str, &[u8])> {
    let nul = b.iter().take(MAX_CHANNEL + 1).position(|c| *c == 0)?;
    let name = std::str::from_utf8(&b[..nul]).ok()?;
    (!name.is_empty()).then_some((name, &b[nul + 1..]))
}

/// Parses one datagram; `None` if it is not a well-formed LCM packet.
pub fn parse(b: &[u8]) -> Option<Packet<'_>> {
    match u32_at(b, 0)? {
        MAGIC_SHORT => {
            let (channel, payload) = self::channel(b.get(8..)?)?;
            Some(Packet::Short { channel, payload })
        }
        MAGIC_FRAGMENT => {
            let seq = u32_at(b, 4)?;
            let size = u32_at(b, 8)?;
            let offset = u32_at(b, 12)?;
            let number = u16_at(b, 16)?;
            let count = u16_at(b, 18)?;
            let rest = b.get(20..)?;
            let (channel, data) = if number == 0 {
                let (c, d) = self::channel(rest)?;
                (Some(c), d)
            } else {
                (None, rest)
            };
            let end = u64::from(offset) + data.len() as u64;
            if count == 0 || number >= count || end > u64::from(size) {
                return None;
            }
            Some(Packet::Fragment {
                seq,
                size,
                offset,
                number,
                count,
                channel,
                data,
            })
        }
        _ => None,
    }
}

/// A fragmented message being put together.
#[derive(Debug)]
struct Partial {
    seq: u32,
    channel: Option<String>,
    data: Vec<u8>,
    seen: Vec<bool>,
    missing: usize,
    /// Order of arrival, for eviction.
    touched: u64,
}

/// Reassembles fragments per sender.
#[derive(Debug, Default)]
pub struct Reassembler {
    partials: HashMap<SocketAddr, Partial>,
    clock: u64,
}

/// What a datagram gave.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome<'a> {
    /// A whole message: channel and payload.
    Message(Cow<'a, str>, Cow<'a, [u8]>),
    /// A fragment that does not complete its message yet.
    Pending,
    /// Not an LCM packet (counted as bad).
    Bad,
}

impl Reassembler {
    /// Takes the datagram `b` from `from`; `lost` is bumped for every message given up.
    pub fn push<'a>(&mut self, from: SocketAddr, b: &'a [u8], lost: &AtomicU64) -> Outcome<'a> {
        self.clock += 1;
        let Some(packet) = parse(b) else {
            return Outcome::Bad;
        };
        let (seq, size, offset, number, count, channel, data) = match packet {
            Packet::Short { channel, payload } => {
                return Outcome::Message(Cow::Borrowed(channel), Cow::Borrowed(payload));
            }
            Packet::Fragment {
                seq,
                size,
                offset,
                number,
                count,
                channel,
                data,
            } => (seq, size, offset, number, count, channel, data),
        };
        if size as usize > MAX_MESSAGE {
            return Outcome::Bad;
        }
        // A newer message from this sender: the unfinished one is lost.
        if self
            .partials
            .get(&from)
            .is_some_and(|p| p.seq != seq || p.data.len() != size as usize)
        {
            self.partials.remove(&from);
            lost.fetch_add(1, Ordering::Relaxed);
        }
        if !self.partials.contains_key(&from) {
            if self.partials.len() >= MAX_PARTIALS
                && let Some(oldest) = self
                    .partials
                    .iter()
                    .min_by_key(|(_, p)| p.touched)
                    .map(|(k, _)| *k)
            {
                self.partials.remove(&oldest);
                lost.fetch_add(1, Ordering::Relaxed);
            }
            self.partials.insert(
                from,
                Partial {
                    seq,
                    channel: None,
                    data: vec![0; size as usize],
                    seen: vec![false; usize::from(count)],
                    missing: usize::from(count),
                    touched: self.clock,
                },
            );
        }
        let Some(p) = self.partials.get_mut(&from) else {
            return Outcome::Pending;
        };
        if p.seen.len() != usize::from(count) {
            return Outcome::Bad;
        }
        p.touched = self.clock;
        if let Some(c) = channel {
            p.channel = Some(c.to_owned());
        }
        let i = usize::from(number);
        if !p.seen[i] {
            p.seen[i] = true;
            p.missing -= 1;
            let at = offset as usize;
            p.data[at..at + data.len()].copy_from_slice(data);
        }
        if p.missing > 0 {
            return Outcome::Pending;
        }
        match self.partials.remove(&from) {
            // Every fragment came, the first (with the channel) among them.
            Some(Partial {
                channel: Some(channel),
                data,
                ..
            }) => Outcome::Message(Cow::Owned(channel), Cow::Owned(data)),
            _ => Outcome::Bad,
        }
    }
}

/// Opens the receive socket of `url`: bound to its port on every address with
/// `SO_REUSEADDR` (other LCM processes on this computer listen on the same port), the group
/// joined on the interface the kernel routes it to, the receive buffer `recv_buf_size` or
/// [`DEFAULT_RECV_BUF`] (as far as `net.core.rmem_max` allows), reads timing out after
/// `poll`.
pub fn open(url: &str, poll: Duration) -> Result<UdpSocket, UdpmError> {
    let u = UdpmUrl::parse(url)?;
    let io = |source| UdpmError::Socket {
        url: url.to_owned(),
        source,
    };
    let socket = socket2::Socket::new(
        socket2::Domain::IPV4,
        socket2::Type::DGRAM,
        Some(socket2::Protocol::UDP),
    )
    .map_err(io)?;
    socket.set_reuse_address(true).map_err(io)?;
    // A fragmented message arrives as a burst of 64 kB datagrams: the kernel's default buffer
    // (about 200 kB) loses the end of a 300 kB message before the reader wakes.
    socket
        .set_recv_buffer_size(u.recv_buf_size.unwrap_or(DEFAULT_RECV_BUF))
        .map_err(io)?;
    let addr = SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, u.port);
    socket.bind(&addr.into()).map_err(io)?;
    socket
        .join_multicast_v4(&u.group, &Ipv4Addr::UNSPECIFIED)
        .map_err(io)?;
    let socket: UdpSocket = socket.into();
    socket.set_read_timeout(Some(poll)).map_err(io)?;
    Ok(socket)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short(channel: &str, payload: &[u8]) -> Vec<u8> {
        let mut b = MAGIC_SHORT.to_be_bytes().to_vec();
        b.extend(7u32.to_be_bytes());
        b.extend(channel.as_bytes());
        b.push(0);
        b.extend(payload);
        b
    }

    fn fragment(
        seq: u32,
        size: u32,
        offset: u32,
        n: u16,
        count: u16,
        ch: &str,
        d: &[u8],
    ) -> Vec<u8> {
        let mut b = MAGIC_FRAGMENT.to_be_bytes().to_vec();
        b.extend(seq.to_be_bytes());
        b.extend(size.to_be_bytes());
        b.extend(offset.to_be_bytes());
        b.extend(n.to_be_bytes());
        b.extend(count.to_be_bytes());
        if n == 0 {
            b.extend(ch.as_bytes());
            b.push(0);
        }
        b.extend(d);
        b
    }

    fn from(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[test]
    fn urls_parse_with_their_buffer_size() {
        let u = UdpmUrl::parse("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304").unwrap();
        assert_eq!(u.group, Ipv4Addr::new(239, 255, 76, 67));
        assert_eq!((u.port, u.recv_buf_size), (7667, Some(4_194_304)));
        assert_eq!(
            UdpmUrl::parse("udpm://239.1.1.1:1").unwrap().recv_buf_size,
            None
        );
        for bad in [
            "memq://",
            "udpm://10.0.0.1:7667",
            "udpm://239.1.1.1:0",
            "udpm://x:1",
        ] {
            assert!(UdpmUrl::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn short_messages_and_bad_packets() {
        let lost = AtomicU64::new(0);
        let mut r = Reassembler::default();
        let b = short("DEPTH", b"\x01\x02");
        assert_eq!(
            r.push(from(1), &b, &lost),
            Outcome::Message(Cow::Borrowed("DEPTH"), Cow::Borrowed(&b"\x01\x02"[..]))
        );
        for bad in [
            b"garbage".to_vec(),
            MAGIC_SHORT.to_be_bytes().to_vec(),
            short("", b"x"),
            {
                let mut b = short("A", b"");
                b.truncate(9); // no NUL after the name
                b
            },
            fragment(1, 4, 2, 0, 1, "A", b"abc"), // past the message's end
            fragment(1, 4, 0, 1, 1, "A", b"ab"),  // fragment 1 of 1
        ] {
            assert_eq!(r.push(from(1), &bad, &lost), Outcome::Bad, "{bad:?}");
        }
        let huge = fragment(1, MAX_MESSAGE as u32 + 1, 0, 0, 2, "A", b"x");
        assert_eq!(r.push(from(1), &huge, &lost), Outcome::Bad);
    }

    #[test]
    fn fragments_reassemble_in_any_order_per_sender() {
        let lost = AtomicU64::new(0);
        let mut r = Reassembler::default();
        let msg: Vec<u8> = (0..10u8).collect();
        let f0 = fragment(5, 10, 0, 0, 3, "RGB", &msg[..4]);
        let f1 = fragment(5, 10, 4, 1, 3, "", &msg[4..8]);
        let f2 = fragment(5, 10, 8, 2, 3, "", &msg[8..]);
        // Another sender's fragments interleave.
        let g0 = fragment(9, 2, 0, 0, 2, "GOAL", b"a");
        assert_eq!(r.push(from(1), &f2, &lost), Outcome::Pending);
        assert_eq!(r.push(from(2), &g0, &lost), Outcome::Pending);
        assert_eq!(r.push(from(1), &f0, &lost), Outcome::Pending);
        // A duplicate changes nothing.
        assert_eq!(r.push(from(1), &f0, &lost), Outcome::Pending);
        match r.push(from(1), &f1, &lost) {
            Outcome::Message(ch, data) => {
                assert_eq!(ch, "RGB");
                assert_eq!(&data[..], &msg[..]);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(lost.load(Ordering::Relaxed), 0);
        // A newer message from sender 2 before its first one completed: that one is lost.
        let h0 = fragment(10, 2, 0, 0, 2, "GOAL", b"b");
        assert_eq!(r.push(from(2), &h0, &lost), Outcome::Pending);
        assert_eq!(lost.load(Ordering::Relaxed), 1);
        // A message whose first fragment (with the channel) never came is lost when the next
        // one starts.
        let k1 = fragment(11, 2, 1, 1, 2, "", b"y");
        assert_eq!(r.push(from(3), &k1, &lost), Outcome::Pending);
        let next = short("GOAL", b"q");
        assert!(matches!(
            r.push(from(3), &next, &lost),
            Outcome::Message(..)
        ));
        let m0 = fragment(12, 2, 0, 0, 2, "GOAL", b"c");
        assert_eq!(r.push(from(3), &m0, &lost), Outcome::Pending);
        assert_eq!(lost.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn the_table_of_partial_messages_is_bounded() {
        let lost = AtomicU64::new(0);
        let mut r = Reassembler::default();
        for port in 0..(MAX_PARTIALS as u16 + 3) {
            let f = fragment(1, 4, 0, 0, 2, "A", b"ab");
            assert_eq!(r.push(from(1000 + port), &f, &lost), Outcome::Pending);
        }
        assert_eq!(r.partials.len(), MAX_PARTIALS);
        assert_eq!(lost.load(Ordering::Relaxed), 3);
    }
}
