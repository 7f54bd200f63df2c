//! The shipped systemd unit's sandbox, run around the robot configuration on loopback.

use super::*;

/// `KEY=VALUE` of the `[Service]` section of the shipped unit.
fn unit_service_key(key: &str) -> Option<String> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/systemd/semgeonav-bridge.service");
    let text = std::fs::read_to_string(path).unwrap();
    let mut in_service = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_service = line == "[Service]";
        } else if in_service
            && let Some((k, v)) = line.split_once('=')
            && k.trim() == key
        {
            return Some(v.trim().to_owned());
        }
    }
    None
}

fn address_family(name: &str) -> i32 {
    match name {
        "AF_UNIX" => libc::AF_UNIX,
        "AF_INET" => libc::AF_INET,
        "AF_INET6" => libc::AF_INET6,
        "AF_NETLINK" => libc::AF_NETLINK,
        "AF_PACKET" => libc::AF_PACKET,
        other => panic!("address family {other} not known to this test"),
    }
}

/// A seccomp filter as systemd's `RestrictAddressFamilies=` makes it: `socket()` of any
/// other family fails with `EAFNOSUPPORT`; every other call is allowed.
fn socket_filter(families: &[i32]) -> Vec<libc::sock_filter> {
    // BPF_LD | BPF_W | BPF_ABS and BPF_JMP | BPF_JEQ | BPF_K (BPF_LD, BPF_W, BPF_K are 0).
    const LD_W_ABS: u16 = 0x20;
    const JEQ_K: u16 = 0x15;
    const RET_K: u16 = 0x06;
    const RET_ALLOW: u32 = 0x7fff_0000;
    const RET_ERRNO: u32 = 0x0005_0000;
    const RET_KILL_PROCESS: u32 = 0x8000_0000;
    #[cfg(target_arch = "x86_64")]
    const ARCH: u32 = 0xc000_003e;
    #[cfg(target_arch = "aarch64")]
    const ARCH: u32 = 0xc000_00b7;
    // seccomp_data: nr at 0, arch at 4, args[0] at 16 (its low half first, little-endian).
    let stmt = |code, k| libc::sock_filter {
        code,
        jt: 0,
        jf: 0,
        k,
    };
    let jeq = |k, jt, jf| libc::sock_filter {
        code: JEQ_K,
        jt,
        jf,
        k,
    };
    let n = families.len() as u8;
    let mut f = vec![
        stmt(LD_W_ABS, 4),
        jeq(ARCH, 1, 0),
        stmt(RET_K, RET_KILL_PROCESS),
        stmt(LD_W_ABS, 0),
        jeq(libc::SYS_socket as u32, 0, 2 + n),
        stmt(LD_W_ABS, 16),
    ];
    for (i, fam) in families.iter().enumerate() {
        f.push(jeq(*fam as u32, n - i as u8, 0));
    }
    f.push(stmt(RET_K, RET_ERRNO | libc::EAFNOSUPPORT as u32));
    f.push(stmt(RET_K, RET_ALLOW));
    f
}

/// `cmd` under `NoNewPrivileges` and the socket filter of `families`, installed in the child
/// between fork and exec, as systemd does.
#[allow(unsafe_code)]
fn sandboxed(cmd: &mut Command, families: Vec<i32>) {
    use std::os::unix::process::CommandExt;
    let filter = socket_filter(&families);
    // SAFETY: the closure only calls prctl (async-signal-safe) on memory made before the fork.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let prog = libc::sock_fprog {
                len: filter.len() as u16,
                filter: filter.as_ptr().cast_mut(),
            };
            if libc::prctl(
                libc::PR_SET_SECCOMP,
                libc::SECCOMP_MODE_FILTER,
                &raw const prog as libc::c_ulong,
                0,
                0,
            ) != 0
            {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[test]
fn the_shipped_unit_sandbox_runs_the_robot_configuration_on_loopback() {
    use std::os::unix::net::UnixDatagram;
    assert_eq!(unit_service_key("NoNewPrivileges").as_deref(), Some("yes"));
    let families: Vec<i32> = unit_service_key("RestrictAddressFamilies")
        .expect("the unit restricts address families")
        .split_whitespace()
        .map(address_family)
        .collect();
    // The shipped robot configuration, on loopback: this test's LCM port and DDS domain, the
    // shipped model, the rig's operator key.
    let rig = Rig::new("sandbox", 16, "");
    let port = std::fs::read_to_string(&rig.config)
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("url = ").map(str::to_owned))
        .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/config/robot.toml"),
    )
    .unwrap();
    let replace = |text: String, from: &str, to: &str| {
        assert!(text.contains(from), "robot.toml has no {from:?}");
        text.replace(from, to)
    };
    let mut text = replace(
        shipped,
        "url = \"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\"",
        &format!("url = {port}"),
    );
    text = replace(
        text,
        "\"/etc/semgeonav/operator.key\"",
        &format!("{:?}", rig.dir.join("operator.key")),
    );
    text = replace(
        text,
        "\"/opt/semgeonav/models/sim-nomad\"",
        &format!("{model:?}"),
    );
    text = replace(text, "[\"192.168.123.99\"]", "[\"lo\"]");
    text = replace(text, "domain_id = 0", "domain_id = 97");
    std::fs::write(&rig.config, text).unwrap();

    let run = |families: Vec<i32>, name: &str| {
        let socket_path = rig.dir.join(format!("{name}.sock"));
        let server = UnixDatagram::bind(&socket_path).unwrap();
        server
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let log = std::fs::File::create(rig.dir.join("bridge.log")).unwrap();
        let mut cmd = Command::new(common::bridge_binary());
        cmd.args(["run", "--config"])
            .arg(&rig.config)
            .env("NOTIFY_SOCKET", &socket_path)
            .stdout(Stdio::null())
            .stderr(log);
        sandboxed(&mut cmd, families);
        (Kill(cmd.spawn().unwrap()), server)
    };

    // Control: without AF_NETLINK the filter bites, as the issue found.
    let without: Vec<i32> = families
        .iter()
        .copied()
        .filter(|f| *f != libc::AF_NETLINK)
        .collect();
    let (mut bridge, _server) = run(without, "control");
    let status = wait(&mut bridge.0, Duration::from_secs(30)).expect("the bridge exits");
    assert!(!status.success());
    let log = std::fs::read_to_string(rig.dir.join("bridge.log")).unwrap();
    assert!(log.contains("robot.go2.networks"), "{log}");

    // The unit's own families: READY, then the mocked Go2 is walked (START from the
    // simulated operator, signed).
    let mut mock = rig.mock_go2(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "10",
        "--operator",
        "2:start",
    ]);
    let (mut bridge, server) = run(families, "notify");
    let mut ready = false;
    let mut buf = [0u8; 256];
    let deadline = Instant::now() + Duration::from_secs(15);
    while !ready && Instant::now() < deadline {
        if let Ok(n) = server.recv(&mut buf) {
            ready = buf[..n].starts_with(b"READY=1");
        }
    }
    assert!(ready, "no READY=1 under the sandbox\n{}", rig.logs());
    let out = outcome(&mut mock, Duration::from_secs(40), &rig);
    let _ = terminate(&mut bridge.0);
    let moves = out["go2"]["requests"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["name"] == "Move")
        .count();
    assert!(
        moves > 10 && out["sim"]["path_length_m"].as_f64().unwrap() > 0.5,
        "the bridge did not plan and walk under the sandbox: {moves} Move requests\n{out:#}\n{}",
        rig.logs()
    );
}
