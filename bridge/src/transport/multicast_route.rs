//! Where this computer routes an LCM multicast group, and whether that keeps other computers
//! out.
//!
//! liblcm joins its `udpm://` group on whatever interface the kernel routes the group to, and
//! the URL's `ttl=0` limits only what the bridge sends, not what it receives. When the group
//! is routed to an Ethernet or Wi-Fi interface, every computer on that network can send the
//! bridge depth frames, odometry and operator messages. [`check_lcm_route`] finds the route
//! (longest prefix, then lowest metric, among the up routes of the main table in
//! `/proc/net/route`) and refuses anything but a loopback interface unless
//! `[lcm] allow_lan = true`, in which case it warns.

use std::net::Ipv4Addr;

use thiserror::Error;

/// One IPv4 route of `/proc/net/route`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Route {
    /// Interface.
    pub interface: String,
    /// Destination network.
    pub destination: Ipv4Addr,
    /// Network mask.
    pub mask: Ipv4Addr,
    /// Metric.
    pub metric: u32,
}

/// The LCM group is not kept on this computer.
#[derive(Debug, Error)]
pub enum RouteError {
    /// `/proc/net/route` could not be read.
    #[error("cannot read /proc/net/route")]
    Read(#[source] std::io::Error),
    /// No route to the group at all (liblcm could not join it).
    #[error(
        "lcm.url: no route for the multicast group {group}; route it to loopback \
         (`ip route add {group}/32 dev lo`)"
    )]
    NoRoute {
        /// The group.
        group: Ipv4Addr,
    },
    /// Routed to an interface other computers can reach.
    #[error(
        "lcm.url: the multicast group {group} is routed to {interface}, so other computers on \
         that network can send this bridge depth, odometry and operator messages; route it to \
         loopback (`ip route add {group}/32 dev lo`) or set [lcm] allow_lan = true"
    )]
    Lan {
        /// The group.
        group: Ipv4Addr,
        /// Where it goes.
        interface: String,
    },
}

/// The routes in the text of `/proc/net/route` (addresses in the kernel's byte order, which
/// is this computer's).
pub fn parse_routes(text: &str) -> Vec<Route> {
    let addr = |hex: &str| {
        u32::from_str_radix(hex, 16)
            .ok()
            .map(|v| Ipv4Addr::from(v.to_ne_bytes()))
    };
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split_whitespace().collect();
            let flags = u32::from_str_radix(f.get(3)?, 16).ok()?;
            // RTF_UP.
            if flags & 1 == 0 {
                return None;
            }
            Some(Route {
                interface: (*f.first()?).to_owned(),
                destination: addr(f.get(1)?)?,
                mask: addr(f.get(7)?)?,
                metric: f.get(6)?.parse().ok()?,
            })
        })
        .collect()
}

/// The route the kernel takes to `to`: the longest matching prefix, then the lowest metric.
pub fn lookup(routes: &[Route], to: Ipv4Addr) -> Option<&Route> {
    let to = u32::from(to);
    routes
        .iter()
        .filter(|r| to & u32::from(r.mask) == u32::from(r.destination) & u32::from(r.mask))
        .min_by_key(|r| (std::cmp::Reverse(u32::from(r.mask).count_ones()), r.metric))
}

/// Whether `interface` is a loopback interface (its `IFF_LOOPBACK` flag in sysfs; `lo` if
/// sysfs cannot tell).
pub fn is_loopback(interface: &str) -> bool {
    std::fs::read_to_string(format!("/sys/class/net/{interface}/flags"))
        .ok()
        .and_then(|t| u32::from_str_radix(t.trim().trim_start_matches("0x"), 16).ok())
        .map_or(interface == "lo", |flags| flags & 0x8 != 0)
}

/// The multicast group of a `udpm://GROUP:PORT...` URL (`None` for other providers).
pub fn udpm_group(url: &str) -> Option<Ipv4Addr> {
    let rest = url.strip_prefix("udpm://")?;
    let addr = rest.split('?').next()?;
    addr.rsplit_once(':')?.0.parse().ok()
}

/// Checks where `url`'s group is routed, given `routes`: `Ok(None)` on loopback (or for a
/// provider that is not `udpm://`), `Ok(Some(interface))` when it is not but `allow_lan` is
/// set (the caller warns), an error otherwise.
pub fn check_route(
    url: &str,
    routes: &[Route],
    allow_lan: bool,
    loopback: impl Fn(&str) -> bool,
) -> Result<Option<String>, RouteError> {
    let Some(group) = udpm_group(url) else {
        return Ok(None);
    };
    let route = lookup(routes, group).ok_or(RouteError::NoRoute { group })?;
    if loopback(&route.interface) {
        return Ok(None);
    }
    if allow_lan {
        Ok(Some(route.interface.clone()))
    } else {
        Err(RouteError::Lan {
            group,
            interface: route.interface.clone(),
        })
    }
}

/// [`check_route`] with this computer's routes and interfaces.
pub fn check_lcm_route(url: &str, allow_lan: bool) -> Result<Option<String>, RouteError> {
    if udpm_group(url).is_none() {
        return Ok(None);
    }
    let text = std::fs::read_to_string("/proc/net/route").map_err(RouteError::Read)?;
    check_route(url, &parse_routes(&text), allow_lan, is_loopback)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot computer: default route and the robot LAN on eth0, no multicast route.
    fn robot() -> String {
        // Written as the kernel does on a little- or big-endian computer.
        let hex = |a: [u8; 4]| format!("{:08X}", u32::from_ne_bytes(a));
        let mut t = String::from(
            "Iface\tDestination\tGateway \tFlags\tRefCnt\tUse\tMetric\tMask\t\tMTU\tWindow\tIRTT\n",
        );
        for (iface, dest, flags, metric, mask) in [
            ("eth0", [0, 0, 0, 0], "0003", 100, [0, 0, 0, 0]),
            ("eth0", [192, 168, 123, 0], "0001", 100, [255, 255, 255, 0]),
            ("wlan0", [10, 0, 0, 0], "0001", 600, [255, 0, 0, 0]),
            ("down0", [239, 255, 76, 67], "0000", 0, [255, 255, 255, 255]),
        ] {
            t += &format!(
                "{iface}\t{}\t00000000\t{flags}\t0\t0\t{metric}\t{}\t0\t0\t0\n",
                hex(dest),
                hex(mask)
            );
        }
        t
    }

    const URL: &str = "udpm://239.255.76.67:7667?ttl=0";

    #[test]
    fn routes_parse_in_the_kernels_byte_order_and_skip_down_ones() {
        let routes = parse_routes(&robot());
        assert_eq!(routes.len(), 3);
        assert_eq!(routes[1].destination, Ipv4Addr::new(192, 168, 123, 0));
        assert_eq!(routes[1].mask, Ipv4Addr::new(255, 255, 255, 0));
        assert_eq!(routes[2].metric, 600);
    }

    #[test]
    fn the_longest_prefix_then_the_lowest_metric_wins() {
        let mut routes = parse_routes(&robot());
        let r = lookup(&routes, Ipv4Addr::new(239, 255, 76, 67)).unwrap();
        assert_eq!(r.interface, "eth0");
        routes.push(Route {
            interface: "lo".into(),
            destination: Ipv4Addr::new(224, 0, 0, 0),
            mask: Ipv4Addr::new(240, 0, 0, 0),
            metric: 0,
        });
        assert_eq!(
            lookup(&routes, Ipv4Addr::new(239, 255, 76, 67))
                .unwrap()
                .interface,
            "lo"
        );
        routes.push(Route {
            interface: "eth1".into(),
            destination: Ipv4Addr::new(224, 0, 0, 0),
            mask: Ipv4Addr::new(240, 0, 0, 0),
            metric: 5,
        });
        assert_eq!(
            lookup(&routes, Ipv4Addr::new(239, 1, 1, 1))
                .unwrap()
                .interface,
            "lo"
        );
        assert!(lookup(&routes[1..2], Ipv4Addr::new(8, 8, 8, 8)).is_none());
    }

    #[test]
    fn a_group_routed_to_the_lan_is_refused_unless_allowed() {
        let routes = parse_routes(&robot());
        let lo = |i: &str| i == "lo";
        let e = check_route(URL, &routes, false, lo)
            .unwrap_err()
            .to_string();
        assert!(e.contains("routed to eth0"), "{e}");
        assert!(e.contains("allow_lan = true"), "{e}");
        assert!(e.contains("ip route add 239.255.76.67/32 dev lo"), "{e}");
        assert_eq!(
            check_route(URL, &routes, true, lo).unwrap(),
            Some("eth0".into())
        );
        let mut on_lo = routes.clone();
        on_lo.push(Route {
            interface: "lo".into(),
            destination: Ipv4Addr::new(239, 255, 76, 67),
            mask: Ipv4Addr::new(255, 255, 255, 255),
            metric: 0,
        });
        assert_eq!(check_route(URL, &on_lo, false, lo).unwrap(), None);
        assert!(matches!(
            check_route(URL, &[], true, lo),
            Err(RouteError::NoRoute { .. })
        ));
        assert_eq!(check_route("memq://", &[], false, lo).unwrap(), None);
    }

    #[test]
    fn groups_are_read_from_udpm_urls() {
        assert_eq!(udpm_group(URL), Some(Ipv4Addr::new(239, 255, 76, 67)));
        assert_eq!(
            udpm_group("udpm://239.1.2.3:1"),
            Some(Ipv4Addr::new(239, 1, 2, 3))
        );
        assert_eq!(udpm_group("memq://"), None);
    }

    #[test]
    fn loopback_is_told_by_the_interfaces_flags() {
        assert!(is_loopback("lo"));
        assert!(!is_loopback("no-such-interface0"));
    }
}
