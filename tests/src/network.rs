//! The guard that keeps test doubles off a robot's network.
//!
//! The simulated robot (`sim-robot`, `sim --lcm-url`) and the mocked Go2 (`mock-go2`) speak
//! the robot's own protocols: on a robot LAN they could stand in for the real robot's
//! odometry or camera. So they start only where nothing but this computer can hear them:
//!
//! - LCM: the in-process provider `memq://`; or `udpm://` inside a network namespace whose
//!   only interfaces are loopback (what the test command's `unshare --net` makes). liblcm
//!   joins its multicast group on whatever interface routes it, so a `ttl=0` URL alone does
//!   not keep a robot out.
//! - DDS: `[robot.go2] networks` naming loopback only (`["lo"]`, `["127.0.0.1"]`); or any
//!   setting inside such a namespace.
//!
//! Anything else is refused with an error naming the setting and the interfaces that could
//! reach a robot, unless the double is started with `--allow-network`.

use std::net::{IpAddr, Ipv4Addr};

use thiserror::Error;

/// A double refused to start.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "refusing to start the {double} with {setting} = {value}: {why}; a test double must not \
     reach a robot (use loopback, or run inside a private network namespace such as \
     `unshare --net`), or pass --allow-network"
)]
pub struct Refusal {
    /// Which double.
    pub double: &'static str,
    /// The configuration key or flag.
    pub setting: String,
    /// Its value.
    pub value: String,
    /// What could be reached.
    pub why: String,
}

/// The interfaces with a non-loopback IPv4 address, as `name [addresses]`.
fn outside(interfaces: &[(String, Vec<Ipv4Addr>)]) -> Vec<String> {
    interfaces
        .iter()
        .filter(|(_, ips)| ips.iter().any(|a| !a.is_loopback()))
        .map(|(name, ips)| {
            let ips: Vec<String> = ips.iter().map(ToString::to_string).collect();
            format!("{name} [{}]", ips.join(", "))
        })
        .collect()
}

/// Whether `url` keeps LCM traffic on this computer, given its `interfaces`.
pub fn check_lcm_url(
    double: &'static str,
    setting: &str,
    url: &str,
    interfaces: &[(String, Vec<Ipv4Addr>)],
) -> Result<(), Refusal> {
    if url == "memq://" || url.starts_with("memq://?") {
        return Ok(());
    }
    let refusal = |why: String| Refusal {
        double,
        setting: setting.to_owned(),
        value: format!("{url:?}"),
        why,
    };
    if !url.starts_with("udpm://") {
        return Err(refusal(
            "only memq:// and udpm:// providers are checked".into(),
        ));
    }
    let reach = outside(interfaces);
    if reach.is_empty() {
        Ok(())
    } else {
        Err(refusal(format!(
            "multicast can leave this computer through {}",
            reach.join(", ")
        )))
    }
}

/// Whether DDS restricted to `networks` (resolved addresses; empty: every interface) stays on
/// this computer, given its `interfaces`.
pub fn check_dds_networks(
    double: &'static str,
    setting: &str,
    networks: &[IpAddr],
    interfaces: &[(String, Vec<Ipv4Addr>)],
) -> Result<(), Refusal> {
    if !networks.is_empty() && networks.iter().all(IpAddr::is_loopback) {
        return Ok(());
    }
    let reach = outside(interfaces);
    if reach.is_empty() {
        return Ok(());
    }
    let value = if networks.is_empty() {
        "[] (every interface)".to_owned()
    } else {
        let v: Vec<String> = networks.iter().map(ToString::to_string).collect();
        format!("[{}]", v.join(", "))
    };
    Err(Refusal {
        double,
        setting: setting.to_owned(),
        value,
        why: format!("DDS can reach {}", reach.join(", ")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lo() -> (String, Vec<Ipv4Addr>) {
        ("lo".into(), vec![Ipv4Addr::LOCALHOST])
    }

    fn lan() -> (String, Vec<Ipv4Addr>) {
        ("eth0".into(), vec![Ipv4Addr::new(192, 0, 2, 7)])
    }

    #[test]
    fn lcm_memq_is_always_allowed_and_udpm_only_in_a_loopback_namespace() {
        let url = "udpm://239.255.76.67:7667?ttl=0";
        assert!(check_lcm_url("simulated robot", "lcm.url", "memq://", &[lo(), lan()]).is_ok());
        assert!(check_lcm_url("simulated robot", "lcm.url", url, &[lo()]).is_ok());
        let e = check_lcm_url("simulated robot", "lcm.url", url, &[lo(), lan()]).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("lcm.url") && text.contains("eth0 [192.0.2.7]"),
            "{text}"
        );
        assert!(text.contains("--allow-network"), "{text}");
        assert!(check_lcm_url("simulated robot", "lcm.url", "tcpq://x", &[lo()]).is_err());
    }

    #[test]
    fn dds_on_loopback_is_allowed_and_every_interface_only_in_a_loopback_namespace() {
        let loopback = [IpAddr::V4(Ipv4Addr::LOCALHOST)];
        let lan_ip = [IpAddr::V4(Ipv4Addr::new(192, 0, 2, 7))];
        let all = [lo(), lan()];
        assert!(check_dds_networks("mocked Go2", "robot.go2.networks", &loopback, &all).is_ok());
        assert!(check_dds_networks("mocked Go2", "robot.go2.networks", &[], &[lo()]).is_ok());
        let e = check_dds_networks("mocked Go2", "robot.go2.networks", &[], &all).unwrap_err();
        assert!(e.to_string().contains("every interface"), "{e}");
        let e = check_dds_networks("mocked Go2", "robot.go2.networks", &lan_ip, &all).unwrap_err();
        assert!(e.to_string().contains("[192.0.2.7]"), "{e}");
    }
}
