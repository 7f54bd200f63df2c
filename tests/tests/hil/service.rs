//! The bridge as a service: configuration errors, systemd readiness and watchdog, a corrupt
//! model, `check-config`, stops sent when start-up fails.

use super::*;

#[test]
fn a_bad_configuration_exits_non_zero_naming_the_key() {
    let rig = Rig::new("config", 2, "[safety]\ndepth_timeout_s = -1\n");
    for cmd in ["run", "check-config"] {
        let mut c = Command::new(common::bridge_binary());
        c.arg(cmd);
        if cmd == "run" {
            c.arg("--config");
        }
        let out = c.arg(&rig.config).output().unwrap();
        assert!(!out.status.success(), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("safety.depth_timeout_s"), "{cmd}: {err}");
        // One prefix in every command: the file, then the key.
        let line = err
            .lines()
            .find(|l| l.contains("safety.depth_timeout_s"))
            .unwrap();
        let prefix = format!("error: {}: ", rig.config.display());
        let (at, key) = (line.find(&prefix), line.find("safety.depth_timeout_s"));
        assert!(
            at.is_some_and(|a| key.is_some_and(|k| a < k)),
            "{cmd}: {line:?} does not start with {prefix:?} before the key"
        );
    }
    let unknown = rig.dir.join("unknown.toml");
    std::fs::write(&unknown, "[runtime]\ncommand_rate = 30\n").unwrap();
    let out = Command::new(common::bridge_binary())
        .arg("check-config")
        .arg(&unknown)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("command_rate"));
    let no_model = rig.dir.join("no-model.toml");
    std::fs::write(
        &no_model,
        format!(
            "[operator]\nkey_file = {:?}\n[semantic]\nmodel_dir = \"/nonexistent/model\"\n",
            rig.dir.join("operator.key")
        ),
    )
    .unwrap();
    let out = Command::new(common::bridge_binary())
        .args(["run", "--config"])
        .arg(&no_model)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("semantic.model_dir"), "{err}");
    // The shipped defaults pass on a computer with the shipped model and an operator key.
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/default.toml"),
    )
    .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let defaults = shipped
        .replace(
            "\"/etc/semgeonav/operator.key\"",
            &format!("{:?}", rig.dir.join("operator.key")),
        )
        .replace("\"../../models/sim-nomad\"", &format!("{model:?}"));
    assert_ne!(defaults, shipped);
    let default_config = rig.dir.join("default.toml");
    std::fs::write(&default_config, defaults).unwrap();
    let ok = Command::new(common::bridge_binary())
        .arg("check-config")
        .arg(&default_config)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

#[test]
fn the_service_reports_readiness_watchdog_and_stopping_to_systemd() {
    use std::os::unix::net::UnixDatagram;
    let rig = Rig::new("notify", 3, "");
    let socket_path = rig.dir.join("notify.sock");
    let server = UnixDatagram::bind(&socket_path).unwrap();
    server
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let log = std::fs::File::create(rig.dir.join("bridge.log")).unwrap();
    let mut bridge = Kill(
        Command::new(common::bridge_binary())
            .args(["run", "--config"])
            .arg(&rig.config)
            .env("NOTIFY_SOCKET", &socket_path)
            .env("WATCHDOG_USEC", "400000")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap(),
    );
    let mut messages: Vec<String> = Vec::new();
    let mut buf = [0u8; 256];
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline
        && messages
            .iter()
            .filter(|m| m.as_str() == "WATCHDOG=1")
            .count()
            < 3
    {
        if let Ok(n) = server.recv(&mut buf) {
            messages.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    assert!(
        messages.first().is_some_and(|m| m.starts_with("READY=1")),
        "{messages:?}\n{}",
        rig.logs()
    );
    assert!(
        messages
            .iter()
            .filter(|m| m.as_str() == "WATCHDOG=1")
            .count()
            >= 3,
        "{messages:?}"
    );
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success());
    let mut stopping = false;
    while let Ok(n) = server.recv(&mut buf) {
        stopping |= &buf[..n] == b"STOPPING=1";
    }
    assert!(stopping, "no STOPPING=1 after SIGTERM");
}

#[test]
fn a_corrupt_model_is_refused_with_a_clear_error_and_stop_commands() {
    let rig = Rig::new("corrupt", 4, "");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let corrupt = rig.dir.join("model");
    std::fs::create_dir_all(&corrupt).unwrap();
    for entry in std::fs::read_dir(&model).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_owned();
        if path.extension().is_some_and(|e| e == "onnx") {
            std::fs::write(corrupt.join(&name), b"\x08\x07not a protobuf").unwrap();
        } else if path.extension().is_some_and(|e| e == "toml") {
            std::fs::copy(&path, corrupt.join(&name)).unwrap();
        }
    }
    let text = std::fs::read_to_string(&rig.config)
        .unwrap()
        .replace(&format!("{model:?}"), &format!("{corrupt:?}"));
    std::fs::write(&rig.config, text).unwrap();
    // The simulated robot listens for the bridge's commands.
    let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "4"]);
    std::thread::sleep(Duration::from_millis(800));
    let out = Command::new(common::bridge_binary())
        .args(["run", "--config"])
        .arg(&rig.config)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("semantic.model_dir") && err.contains(".onnx"),
        "{err}"
    );
    let result = outcome(&mut sim, Duration::from_secs(20), &rig);
    let last = result["last_command"]
        .as_array()
        .expect("stop commands arrived");
    assert_eq!(last[0], true, "{result:#}");
    assert!(
        last[1].as_i64().unwrap() & stop_bit(Telemetry::STOP_SHUTDOWN) != 0,
        "{result:#}"
    );
}

#[test]
fn check_config_refuses_what_run_refuses() {
    let rig = Rig::new("check", 15, "");
    let base = std::fs::read_to_string(&rig.config).unwrap();
    let cases = [
        (
            "oracle",
            base.replace("[semantic]\n", "[semantic]\nsource = \"oracle\"\n"),
            "oracle",
        ),
        (
            "no-model",
            base.replace(
                "[semantic]\n",
                "[semantic]\nmodel_dir = \"/nonexistent/model\"\n#",
            ),
            "semantic.model_dir",
        ),
        (
            "networks",
            format!("{base}[robot]\nlink = \"go2\"\n[robot.go2]\nnetworks = [\"no-such-nic0\"]\n"),
            "no-such-nic0",
        ),
        (
            "url",
            base.replace("udpm://239.255.76.67", "udpm://999.1.1.1"),
            "lcm.url",
        ),
        (
            "unicast",
            base.replace("udpm://239.255.76.67", "udpm://192.0.2.1"),
            "multicast",
        ),
        (
            "estop",
            format!("{base}[estop]\nenabled = true\ndevice = \"/dev/no-such-estop\"\n"),
            "estop.device",
        ),
        ("empty", String::new(), ""),
    ];
    for (name, text, says) in cases {
        let config = rig.dir.join(format!("{name}.toml"));
        std::fs::write(&config, &text).unwrap();
        let out = Command::new(common::bridge_binary())
            .arg("check-config")
            .arg(&config)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        if name == "empty" {
            // An empty file is the defaults: the shipped model from the default model_dir,
            // relative to the file, is not there.
            assert!(!out.status.success(), "{name}: {err}");
            continue;
        }
        assert!(!out.status.success(), "{name}: check-config said ok");
        assert!(err.contains(says), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line: {err}");
    }
}

#[test]
fn start_up_failures_send_stops_where_the_robot_listens() {
    // Each configuration fails before the loops start; each must still stop the robot on
    // the LCM URL and channel it names.
    let rig = Rig::new("startup", 14, "");
    let base = std::fs::read_to_string(&rig.config).unwrap();
    for (name, extra, says) in [
        (
            "invalid",
            "[safety]\nplanner_error_latch = 0\n",
            "safety.planner_error_latch",
        ),
        ("oracle", "", "oracle"),
        (
            "networks",
            "[robot]\nlink = \"go2\"\n[robot.go2]\nnetworks = [\"no-such-nic0\"]\n",
            "no-such-nic0",
        ),
    ] {
        let text = if name == "oracle" {
            base.replace("[semantic]\n", "[semantic]\nsource = \"oracle\"\n")
        } else {
            format!("{base}{extra}")
        };
        let config = rig.dir.join(format!("{name}.toml"));
        std::fs::write(&config, text).unwrap();
        let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "3"]);
        std::thread::sleep(Duration::from_millis(800));
        let out = Command::new(common::bridge_binary())
            .args(["run", "--config"])
            .arg(&config)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{name}: {err}");
        let result = outcome(&mut sim, Duration::from_secs(20), &rig);
        let last = result["last_command"]
            .as_array()
            .unwrap_or_else(|| panic!("{name}: no stop command arrived: {result:#}"));
        assert_eq!(last[0], true, "{name}: {result:#}");
        assert!(
            last[1].as_i64().unwrap() & stop_bit(Telemetry::STOP_SHUTDOWN) != 0,
            "{name}: {result:#}"
        );
    }
}
