//! The shipped systemd unit and the example robot configuration.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

fn unit() -> HashMap<String, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("systemd/semgeonav-bridge.service");
    let text = std::fs::read_to_string(path).unwrap();
    let mut section = String::new();
    let mut keys = HashMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            assert!(
                ["Unit", "Service", "Install"].contains(&name),
                "line {}: unknown section {name}",
                n + 1
            );
            section = name.to_owned();
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("line {}: not KEY=VALUE: {line}", n + 1));
        assert!(!section.is_empty(), "line {}: key outside a section", n + 1);
        keys.insert(format!("{section}.{}", k.trim()), v.trim().to_owned());
    }
    keys
}

#[test]
fn the_sandbox_allows_every_address_family_the_bridge_uses() {
    let u = unit();
    let families: Vec<&str> = u["Service.RestrictAddressFamilies"]
        .split_whitespace()
        .collect();
    // sd_notify, LCM and DDS, and the interface list that resolves [robot.go2] networks.
    for needed in ["AF_UNIX", "AF_INET", "AF_NETLINK"] {
        assert!(families.contains(&needed), "{needed} missing: {families:?}");
    }
    assert_eq!(u["Service.NoNewPrivileges"], "yes");
}

#[test]
fn the_unit_is_a_notify_service_with_watchdog_and_restart() {
    let u = unit();
    assert_eq!(u["Service.Type"], "notify");
    assert_eq!(u["Service.Restart"], "on-failure");
    assert_eq!(u["Service.KillSignal"], "SIGTERM");
    assert!(u["Service.WatchdogSec"].ends_with('s'));
    assert_eq!(u["Install.WantedBy"], "multi-user.target");
    let exec = &u["Service.ExecStart"];
    assert!(
        exec.ends_with("semgeonav-bridge run --config /etc/semgeonav/bridge.toml"),
        "{exec}"
    );
}

#[test]
fn the_example_robot_configuration_is_valid() {
    // Its keys and values are valid anywhere.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robot.toml");
    semgeonav_bridge::config::BridgeConfig::load(&path).unwrap();
    // `check-config` also checks this computer, as `run` would: here the robot's model
    // directory is not installed, and it says so in one line.
    let out = Command::new(env!("CARGO_BIN_EXE_semgeonav-bridge"))
        .arg("check-config")
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("semantic.model_dir"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
