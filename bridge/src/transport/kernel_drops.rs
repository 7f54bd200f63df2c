//! Datagrams the kernel dropped before the bridge could read them.
//!
//! When a UDP socket's receive buffer is full (a flood, or a reader that falls behind), the
//! kernel drops further datagrams and counts them per socket (the `drops` column of
//! `/proc/net/udp` and `/proc/net/udp6`). No handler ever sees those packets, so no stream
//! counter can: [`udp_drops`] sums the kernel's count over this process's own sockets (found
//! by the inodes of `/proc/self/fd`), and telemetry reports it as the stream
//! [`KERNEL_STREAM`].
//!
//! The same stream carries what the bus's own `udpm://` reader ([`super::udpm`]) could not
//! hand on: datagrams that are not LCM packets (`malformed`) and fragmented messages given up
//! (added to `dropped`).

use std::collections::HashSet;

/// The telemetry stream of datagrams the kernel dropped on the bridge's sockets.
pub const KERNEL_STREAM: &str = "lcm_socket";

/// The socket inodes in `links`, the targets of a process's `/proc/PID/fd` entries
/// (`socket:[12345]`).
pub fn socket_inodes<'a>(links: impl IntoIterator<Item = &'a str>) -> HashSet<u64> {
    links
        .into_iter()
        .filter_map(|l| l.strip_prefix("socket:[")?.strip_suffix(']')?.parse().ok())
        .collect()
}

/// The sum of the `drops` column of the `/proc/net/udp`-format `text` over the sockets whose
/// inode is in `inodes`.
pub fn parse_udp_drops(text: &str, inodes: &HashSet<u64>) -> u64 {
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split_whitespace().collect();
            // sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops
            let inode: u64 = f.get(9)?.parse().ok()?;
            let drops: u64 = f.get(12)?.parse().ok()?;
            inodes.contains(&inode).then_some(drops)
        })
        .sum()
}

/// Datagrams the kernel dropped on this process's UDP sockets so far (`None` where `/proc`
/// cannot tell).
pub fn udp_drops() -> Option<u64> {
    let links: Vec<String> = std::fs::read_dir("/proc/self/fd")
        .ok()?
        .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let inodes = socket_inodes(links.iter().map(String::as_str));
    let mut total = 0;
    for table in ["/proc/net/udp", "/proc/net/udp6"] {
        if let Ok(text) = std::fs::read_to_string(table) {
            total += parse_udp_drops(&text, &inodes);
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::UdpSocket;

    #[test]
    fn drops_are_summed_over_our_sockets_only() {
        let text = "   sl  local_address rem_address   st tx_queue rx_queue tr tm->when \
                    retrnsmt   uid  timeout inode ref pointer drops\n\
  1: 00000000:1DF3 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 4242 2 0000000000000000 17\n\
  2: 00000000:1DF4 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 4243 2 0000000000000000 5\n\
  3: 00000000:1DF5 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 9999 2 0000000000000000 1000\n";
        let inodes = socket_inodes(["socket:[4242]", "/dev/null", "socket:[4243]", "pipe:[7]"]);
        assert_eq!(inodes.len(), 2);
        assert_eq!(parse_udp_drops(text, &inodes), 22);
        assert_eq!(parse_udp_drops("header only\n", &inodes), 0);
    }

    /// A flood into a socket nobody reads: every datagram is either queued or counted by the
    /// kernel as dropped, and [`udp_drops`] reads that count.
    #[test]
    fn a_flood_is_queued_or_counted_as_dropped() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_nonblocking(true).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let before = udp_drops().unwrap();
        let sent = 20_000u64;
        let payload = [0u8; 1024];
        for _ in 0..sent {
            tx.send_to(&payload, rx.local_addr().unwrap()).unwrap();
        }
        let dropped = udp_drops().unwrap() - before;
        let mut queued = 0u64;
        let mut buf = [0u8; 2048];
        while rx.recv(&mut buf).is_ok() {
            queued += 1;
        }
        assert!(dropped > 0, "the buffer never filled ({queued} queued)");
        assert_eq!(
            queued + dropped,
            sent,
            "{queued} queued + {dropped} dropped"
        );
    }
}
