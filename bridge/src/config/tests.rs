//! The configuration's checks, each through the TOML text an operator would write.

use semgeonav_core::error::chain;

use super::*;

#[test]
fn the_shipped_default_file_is_the_default_configuration() {
    let text = include_str!("../../config/default.toml");
    let cfg = BridgeConfig::from_toml_str(text).unwrap();
    assert_eq!(cfg, BridgeConfig::default());
}

#[test]
fn a_fixed_length_array_of_another_length_is_refused_naming_its_key() {
    for (text, key) in [
        ("[safety.depth]\nrows = [0.1, 0.5, 0.9]\n", "rows"),
        ("[safety.depth]\ncolumns = [0.3]\n", "columns"),
        (
            "[planner.ttc]\nrow_band = [0.2, 0.4, 0.6, 0.8]\n",
            "row_band",
        ),
    ] {
        let err = BridgeConfig::from_toml_str(text).unwrap_err();
        let said = chain(&err);
        assert!(
            said.contains(key) && said.contains("invalid length") && said.contains("exactly 2"),
            "{text}: {said}"
        );
    }
    let ok = BridgeConfig::from_toml_str("[safety.depth]\nrows = [0.5, 0.9]\n").unwrap();
    assert_eq!(ok.safety.depth.rows, [0.5, 0.9]);
}

#[test]
fn a_depth_check_switched_off_is_said_loudly() {
    let text = include_str!("../../config/default.toml");
    let cfg = BridgeConfig::from_toml_str(text).unwrap();
    assert!(cfg.safety_warnings().is_empty());
    let off = BridgeConfig::from_toml_str("[safety.depth]\nenabled = false\n").unwrap();
    let w = off.safety_warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("safety.depth.enabled") && w[0].contains("blind"),
        "{w:?}"
    );
}

#[test]
fn log_and_foxglove_values_are_checked() {
    for (text, key) in [
        ("[log]\nflush_s = 0.0\n", "log.flush_s"),
        ("[log]\nqueue_mb = 0\n", "log.queue_mb"),
        ("[log]\nmax_file_mb = 0\n", "log.max_file_mb"),
        ("[log]\nmin_free_mb = 2000000\n", "log.min_free_mb"),
        ("[log]\nmax_run_mb = 2000000000\n", "log.max_run_mb"),
        ("[log]\nenabled = true\ndir = \"\"\n", "log.dir"),
        ("[foxglove]\nhost = \"localhost\"\n", "foxglove.host"),
        ("[foxglove]\nimage_hz = -1.0\n", "foxglove.image_hz"),
        ("[foxglove]\nqueue = 0\n", "foxglove.queue"),
    ] {
        let err = chain(&BridgeConfig::from_toml_str(text).unwrap_err());
        assert!(err.contains(key), "{text}: {err}");
    }
}

#[test]
fn only_rgb_comes_from_the_go2_and_ros2_topics_are_checked() {
    let ok = "[inputs]\nrgb = \"go2\"\ndepth = \"ros2\"\nstate = \"ros2\"\n";
    assert!(BridgeConfig::from_toml_str(ok).is_ok());
    for (text, key) in [
        ("[inputs]\ndepth = \"go2\"\n", "inputs.depth"),
        ("[inputs]\nstate = \"go2\"\n", "inputs.state"),
        ("[ros2]\ndepth_topic = \"/a//b\"\n", "ros2.depth_topic"),
        ("[ros2]\ncmd_vel_topic = \"~/cmd\"\n", "ros2.cmd_vel_topic"),
        ("[ros2]\nhistory_depth = 0\n", "ros2.history_depth"),
        ("[ros2]\ndomain_id = 233\n", "ros2.domain_id"),
        (
            "[robot.health]\nbattery_critical_pct = 40.0\n",
            "robot.health.battery_critical_pct",
        ),
        (
            "[robot]\nlink = \"go2\"\n[inputs]\nstate = \"ros2\"\n",
            "inputs.state",
        ),
    ] {
        let err = chain(&BridgeConfig::from_toml_str(text).unwrap_err());
        assert!(err.contains(key), "{text}: {err}");
    }
}

#[test]
fn lcm_urls_are_checked_before_liblcm_sees_them() {
    for (url, says) in [
        ("udpm://999.1.1.1:7667", "not an IPv4 address"),
        ("udpm://192.0.2.1:7667?ttl=0", "not a multicast group"),
        ("udpm://239.255.76.67", "GROUP:PORT"),
        ("udpm://239.255.76.67:0", "not a port"),
        ("udpm://239.255.76.67:7667?ttl=300", "ttl"),
    ] {
        let err = BridgeConfig::from_toml_str(&format!("[lcm]\nurl = \"{url}\"\n")).unwrap_err();
        let text = chain(&err);
        assert!(
            text.contains("lcm.url") && text.contains(says),
            "{url}: {text}"
        );
    }
    let ok = "[lcm]\nurl = \"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\"\n";
    assert!(BridgeConfig::from_toml_str(ok).is_ok());
}

#[test]
fn counts_have_upper_bounds() {
    for (text, key) in [
        (
            "[runtime]\nexit_stop_repeats = 4294967295\n",
            "runtime.exit_stop_repeats",
        ),
        (
            "[runtime]\nexit_stop_repeats = 0\n",
            "runtime.exit_stop_repeats",
        ),
        (
            "[safety]\nplanner_error_latch = 1001\n",
            "safety.planner_error_latch",
        ),
        (
            "[runtime]\nrealtime_priority = 90\n",
            "runtime.realtime_priority",
        ),
    ] {
        let err = BridgeConfig::from_toml_str(text).unwrap_err();
        assert!(chain(&err).contains(key), "{text}: {err}");
    }
    let many = format!(
        "[robot.go2]\nnetworks = [{}]\n",
        vec!["\"lo\""; 17].join(", ")
    );
    let err = BridgeConfig::from_toml_str(&many).unwrap_err();
    assert!(chain(&err).contains("robot.go2.networks"), "{err}");
}

#[test]
fn stops_of_a_file_that_does_not_load_go_where_its_lcm_section_says() {
    let dir = std::env::temp_dir().join(format!("semgeonav-stops-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "[lcm]\nurl = \"udpm://239.255.76.67:7999?ttl=0\"\n[lcm.channels]\ncommand = \"CMD\"\n\
         [robot]\nlink = \"rc_command\"\n[safety]\ndepth_timeout_s = -1\n",
    )
    .unwrap();
    assert!(BridgeConfig::load(&path).is_err());
    let stops = BridgeConfig::for_stops(&path);
    assert_eq!(stops.lcm.url, "udpm://239.255.76.67:7999?ttl=0");
    assert_eq!(stops.lcm.channels.command, "CMD");
    assert_eq!(stops.robot.link, LinkKind::RcCommand);
    // Not TOML at all, or a bad [lcm]: the defaults.
    std::fs::write(&path, "[lcm\n").unwrap();
    assert_eq!(BridgeConfig::for_stops(&path), BridgeConfig::default());
    std::fs::write(&path, "[lcm]\nurl = \"tcp://x\"\n").unwrap();
    assert_eq!(BridgeConfig::for_stops(&path).lcm, LcmConfig::default());
    // Only the limits are bad: the URL and the channels that parse still count.
    std::fs::write(
        &path,
        "[lcm]\nurl = \"udpm://239.255.76.67:7999?ttl=0\"\n[lcm.channels]\ncommand = \"CMD\"\n\
         [lcm.limits]\ndepth_bytes = \"many\"\n",
    )
    .unwrap();
    assert!(BridgeConfig::load(&path).is_err());
    let stops = BridgeConfig::for_stops(&path);
    assert_eq!(stops.lcm.url, "udpm://239.255.76.67:7999?ttl=0");
    assert_eq!(stops.lcm.channels.command, "CMD");
    assert_eq!(stops.lcm.limits, Limits::default());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn errors_name_the_key() {
    let err = BridgeConfig::from_toml_str("[safety]\ndepth_timeout_s = -1\n").unwrap_err();
    assert!(chain(&err).contains("safety.depth_timeout_s"), "{err}");
    let err = BridgeConfig::from_toml_str("[runtime]\ncommand_hz = 100\n").unwrap_err();
    assert!(chain(&err).contains("runtime.command_hz"), "{err}");
    let err = BridgeConfig::from_toml_str("[safety]\ndepth_timeout = 1\n").unwrap_err();
    assert!(chain(&err).contains("depth_timeout"), "{err}");
    let err = BridgeConfig::from_toml_str("[planner.ttc]\ntau_ttc_s = -1\n").unwrap_err();
    assert!(chain(&err).contains("planner.ttc.tau_ttc_s"), "{err}");
    let err =
        BridgeConfig::from_toml_str("[lcm.channels]\nrgb = \"SEMGEONAV_DEPTH\"\n").unwrap_err();
    assert!(chain(&err).contains("lcm.channels.rgb"), "{err}");
    let err = BridgeConfig::from_toml_str("[lcm]\nurl = \"tcp://x\"\n").unwrap_err();
    assert!(chain(&err).contains("lcm.url"), "{err}");
}

#[test]
fn prefixed_channels_stay_distinct() {
    let c = Channels::default().with_prefix("T1_");
    assert_eq!(c.depth, "T1_SEMGEONAV_DEPTH");
    let mut cfg = BridgeConfig::default();
    cfg.lcm.channels = c;
    cfg.validate().unwrap();
}

#[test]
fn thresholds_are_validated_naming_the_key() {
    assert!(HealthConfig::default().validate().is_ok());
    let bad = HealthConfig {
        battery_critical_pct: 30.0,
        ..HealthConfig::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("robot.health.battery_critical_pct"), "{e}");
    let bad = HealthConfig {
        motor_critical_c: 500.0,
        ..HealthConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("motor_critical_c")
    );
}
