//! The Go2 sport service against Eclipse Cyclone DDS 0.10.2's C library, the version the
//! Go2 and unitree_sdk2 run, through two small C peers (`tests/c/`) built at test time from
//! the unitree IDL in `idl/unitree/` with `idlc -l c` and `gcc -lddsc`:
//!
//! - the IDL gives the type names and the XTypes type hashes unitree_sdk2's generated
//!   headers carry (so it is field for field the robot's types);
//! - bridge -> C robot (`go2_robot.c`): [`Go2Dds`] sends BalanceStand, Move, StopMove and
//!   both of the robot's readers (strict, and robot-like: default QoS with a data-available
//!   listener) decode every field as sent, from the bytes we encode;
//! - C robot -> bridge: our readers decode its SportModeState and LowState field for
//!   field, and Cyclone's bytes are ours;
//! - C SDK client (`sdk_client.c`) -> mocked Go2 ([`MockGo2`]): the mock acts on the
//!   client's three requests and the client reads the mock's SportModeState as published;
//! - a C reader declaring another type on `rt/api/sport/request` does not count as the
//!   sport service for [`Go2Dds::request_readers`].
//!
//! Needs `idlc`, `gcc` and `libddsc` (`bash scripts/setup.sh` installs Debian's
//! `cyclonedds-tools` and `cyclonedds-dev`) and multicast on loopback, for example:
//! `unshare --net bash -c 'ip link set lo up; ip link set lo multicast on;
//! ip route add 224.0.0.0/4 dev lo; cargo test -p semgeonav-bridge --test go2_cyclone_c'`.
//! The peers get a loopback-only Cyclone configuration through `CYCLONEDDS_URI`. Each test
//! uses its own DDS domain, so they may run in parallel.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{CYCLONE_CONFIG, Python, cyclone_low_state, cyclone_state, hex, poll};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::str::FromStr;
use std::time::{Duration, Instant};

use semgeonav_bridge::process::clock::unix_nanos_now;
use semgeonav_bridge::transport::go2::types::encode_cdr_le;
use semgeonav_bridge::transport::go2::{
    Go2Dds, ImuState, LOOPBACK, PathPoint, REQUEST_TYPE_NAME, Request, RequestIds, SportModeState,
    TimeSpec, api_id, mode,
};
use semgeonav_core::control::Command as Velocity;
use semgeonav_hil::go2::mock::{Body, LoggedRequest, MockGo2, MockGo2Config, sport_state};
use semgeonav_hil::go2::sport::SportMode;

/// Each test must be over by then (the whole file must take well under a minute).
const DEADLINE: Duration = Duration::from_secs(25);
/// Bound of each single wait for discovery.
const MATCH_TIMEOUT: Duration = Duration::from_secs(10);

/// Domains, one per test (RTPS ports 7400 + 250 * domain + ...).
const DOMAIN_REQUESTS: u16 = 65;
const DOMAIN_STATE: u16 = 66;
const DOMAIN_SDK_CLIENT: u16 = 67;
const DOMAIN_TYPE_GATE: u16 = 68;

/// The XTypes type identifiers (EK_MINIMAL hash after 0xf1, EK_COMPLETE hash after 0xf2)
/// in unitree_sdk2's generated headers (`include/unitree/idl/go2/*.hpp` and
/// `internal_idl_decl/*.hpp`, `type_info_blob()`), as recorded from commit
/// 21d0a3b2c46ee48c8fdf2783becb6be3beb0a59b.
const UNITREE_TYPE_HASHES: [(&str, &str, &str, &str); 7] = [
    (
        "unitree_go",
        "LowState_",
        "853a99e23d0daa1610b65c526b40",
        "08f239c471d3a27e67e7c7723184",
    ),
    (
        "unitree_go",
        "SportModeState_",
        "9fa6ccdc5cafdeaab8a762e31044",
        "e59749630fff75cc170afb238783",
    ),
    (
        "unitree_go",
        "MotorState_",
        "42a2288b798af8db05e12736b1be",
        "d2bcfb97be37a8bc9c41e50ba1c9",
    ),
    (
        "unitree_go",
        "BmsState_",
        "e118af070ba20bc2e0370cec4cbb",
        "2ed857ecb6b30579808c15fd143d",
    ),
    (
        "unitree_go",
        "IMUState_",
        "4b1bf4af32e5bc6710efc8293115",
        "c4ecb49cd7b225d22628b6b764cc",
    ),
    (
        "unitree_api",
        "Request_",
        "cba4dc965d393ada76b4de081925",
        "c47a4429fcbf539486498753c48f",
    ),
    (
        "unitree_api",
        "Response_",
        "48c997d379c3e18c530b5f8fe946",
        "d1c32cc02214901a464a6c51325d",
    ),
];

// --- building the C peers ---

/// A directory removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!(
            "semgeonav-cyclone-c-{tag}-{}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `program` in `dir`; fails the test with its output, and with the set-up hint when
/// the program is missing.
fn run_tool(program: &str, args: &[&OsStr], dir: &Path, package: &str) {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run {program} ({e}): install {package} with `bash scripts/setup.sh`")
        });
    assert!(
        out.status.success(),
        "{program} {args:?} failed ({}); is {package} installed (`bash scripts/setup.sh`)?\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `idlc -l c` of both IDL files into `dir` (unitree_api.{c,h}, unitree_go.{c,h}).
fn generate_c_types(dir: &Path) {
    for idl in ["unitree_api.idl", "unitree_go.idl"] {
        let path = manifest_dir().join("idl/unitree").join(idl);
        run_tool(
            "idlc",
            &[OsStr::new("-l"), OsStr::new("c"), path.as_os_str()],
            dir,
            "cyclonedds-tools (idlc)",
        );
    }
}

/// Generates the types and compiles `tests/c/<name>.c` into `dir/<name>`.
fn build_peer(dir: &Path, name: &str) -> PathBuf {
    generate_c_types(dir);
    let sources = manifest_dir().join("tests/c");
    let exe = dir.join(name);
    let source = sources.join(format!("{name}.c"));
    let include = sources.clone();
    let args: Vec<&OsStr> = vec![
        OsStr::new("-std=gnu11"),
        OsStr::new("-O1"),
        OsStr::new("-Wall"),
        OsStr::new("-Wextra"),
        OsStr::new("-I"),
        dir.as_os_str(),
        OsStr::new("-I"),
        include.as_os_str(),
        OsStr::new("-o"),
        exe.as_os_str(),
        source.as_os_str(),
        OsStr::new("unitree_api.c"),
        OsStr::new("unitree_go.c"),
        OsStr::new("-lddsc"),
        OsStr::new("-lpthread"),
    ];
    run_tool("gcc", &args, dir, "cyclonedds-dev (dds/dds.h, libddsc)");
    exe
}

// --- a C peer that speaks line by line ---

/// Starts the C peer `exe` with `args` on the loopback-only Cyclone configuration.
fn peer(exe: &Path, args: &[&str]) -> Python {
    Python::program(exe, args, &[("CYCLONEDDS_URI", CYCLONE_CONFIG)])
}

/// The rest of the peer's next line that starts with `prefix` and a space.
fn field_line(peer: &mut Python, prefix: &str, until: Instant) -> String {
    let line = peer.line_starting(&format!("{prefix} "), until);
    line[prefix.len() + 1..].to_owned()
}

/// Says "done" to the peer, waits for "bye" and a clean exit (bounded).
fn finish(peer: &mut Python, until: Instant) {
    peer.send_line("done");
    peer.line_starting("bye", until);
    peer.finish(until);
}

// --- expectations and parsing ---

/// Whitespace-separated values read in order.
struct Tokens<'a>(std::str::SplitWhitespace<'a>);

impl<'a> Tokens<'a> {
    fn new(s: &'a str) -> Self {
        Self(s.split_whitespace())
    }

    fn next<T: FromStr>(&mut self) -> Result<T, String> {
        let token = self.0.next().ok_or("too few fields")?;
        token
            .parse()
            .map_err(|_| format!("bad field {token:?} ({})", std::any::type_name::<T>()))
    }

    fn array<T: FromStr + Copy + Default, const N: usize>(&mut self) -> Result<[T; N], String> {
        let mut out = [T::default(); N];
        for v in &mut out {
            *v = self.next()?;
        }
        Ok(out)
    }

    fn end(mut self) -> Result<(), String> {
        match self.0.next() {
            None => Ok(()),
            Some(t) => Err(format!("extra field {t:?}")),
        }
    }
}

/// A SportModeState as `print_sport_mode_state` (tests/c/peer.h) prints it: every field in
/// IDL order, floats with 9 significant digits (which read back as the same `f32`).
fn parse_sport_mode_state(line: &str) -> Result<SportModeState, String> {
    let mut t = Tokens::new(line);
    let stamp = TimeSpec {
        sec: t.next()?,
        nanosec: t.next()?,
    };
    let error_code = t.next()?;
    let quaternion = t.array()?;
    let gyroscope = t.array()?;
    let accelerometer = t.array()?;
    let rpy = t.array()?;
    let imu_state = ImuState {
        quaternion,
        gyroscope,
        accelerometer,
        rpy,
        temperature: t.next()?,
    };
    let mut s = SportModeState {
        stamp,
        error_code,
        imu_state,
        mode: t.next()?,
        progress: t.next()?,
        gait_type: t.next()?,
        foot_raise_height: t.next()?,
        position: t.array()?,
        body_height: t.next()?,
        velocity: t.array()?,
        yaw_speed: t.next()?,
        range_obstacle: t.array()?,
        foot_force: t.array()?,
        foot_position_body: t.array()?,
        foot_speed_body: t.array()?,
        ..SportModeState::default()
    };
    for p in &mut s.path_point {
        *p = PathPoint {
            t_from_start: t.next()?,
            x: t.next()?,
            y: t.next()?,
            yaw: t.next()?,
            vx: t.next()?,
            vy: t.next()?,
            vyaw: t.next()?,
        };
    }
    t.end()?;
    Ok(s)
}

/// A request as `print_request` (tests/c/peer.h) prints it, with the source timestamp.
fn parse_request(line: &str) -> Result<(Request, usize, i64), String> {
    let fields: Vec<&str> = line.splitn(8, ' ').collect();
    let [
        id,
        api,
        lease,
        priority,
        noreply,
        binary_len,
        stamp,
        parameter,
    ] = fields[..]
    else {
        return Err(format!("not a request line: {line:?}"));
    };
    let num = |s: &str| -> Result<i64, String> { s.parse().map_err(|_| format!("bad {s:?}")) };
    let mut r = Request::simple(num(id)?, num(api)?);
    r.header.lease.id = num(lease)?;
    r.header.policy.priority = num(priority)? as i32;
    r.header.policy.noreply = match noreply {
        "0" => false,
        "1" => true,
        other => return Err(format!("bad noreply {other:?}")),
    };
    r.parameter = parameter.to_owned();
    Ok((r, num(binary_len)? as usize, num(stamp)?))
}

/// BalanceStand, Move(0.3, 0, -0.2), StopMove with fresh ids.
fn command_sequence() -> Vec<Request> {
    let mut ids = RequestIds::new();
    vec![
        Request::simple(ids.next_id(), api_id::BALANCE_STAND),
        Request::move_cmd(ids.next_id(), 0.3, 0.0, -0.2).unwrap(),
        Request::simple(ids.next_id(), api_id::STOP_MOVE),
    ]
}

// --- the tests ---

/// The bytes of the `TYPE_INFO_CDR_<type>` macro in idlc's generated C.
fn type_info_bytes(generated: &str, c_name: &str) -> Vec<u8> {
    let start = format!("#define TYPE_INFO_CDR_{c_name} (unsigned char []){{");
    let at = generated
        .find(&start)
        .unwrap_or_else(|| panic!("idlc wrote no type information for {c_name}"));
    let body = &generated[at + start.len()..];
    let body = &body[..body.find('}').unwrap()];
    body.split(|c: char| !c.is_ascii_alphanumeric())
        .filter_map(|b| b.strip_prefix("0x"))
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

/// The 14-byte hash of the first TypeIdentifier of kind `kind` (0xf1 minimal, 0xf2
/// complete) that is a TypeIdentifierWithSize's (preceded by its DHEADER 20).
fn type_hash(info: &[u8], kind: u8) -> Option<String> {
    let marker = [0x14, 0, 0, 0, kind];
    let at = info.windows(5).position(|w| w == marker)?;
    info.get(at + 5..at + 19).map(hex)
}

#[test]
fn the_idl_is_unitree_sdk2s_types() {
    let dir = TempDir::new("idl");
    generate_c_types(&dir.0);
    let mut report = Vec::new();
    for (module, name, minimal, complete) in UNITREE_TYPE_HASHES {
        let generated = std::fs::read_to_string(dir.0.join(format!("{module}.c"))).unwrap();
        let c_name = format!("{module}_msg_dds__{name}");
        let type_name = format!("{module}::msg::dds_::{name}");
        assert!(
            generated.contains(&format!(".m_typename = \"{type_name}\",")),
            "idlc does not name {c_name} {type_name}"
        );
        let info = type_info_bytes(&generated, &c_name);
        let got = (type_hash(&info, 0xf1), type_hash(&info, 0xf2));
        assert_eq!(
            got,
            (Some(minimal.to_owned()), Some(complete.to_owned())),
            "{type_name}: the XTypes hashes (minimal, complete) differ from unitree_sdk2's"
        );
        report.push(type_name);
    }
    eprintln!("type hashes equal unitree_sdk2's: {}", report.join(", "));
}

#[test]
fn the_c_robot_gets_our_requests_field_for_field() {
    let until = Instant::now() + DEADLINE;
    let dir = TempDir::new("robot");
    let exe = build_peer(&dir.0, "go2_robot");
    let mut bridge = Go2Dds::new(DOMAIN_REQUESTS, &LOOPBACK).unwrap();
    let mut robot = peer(&exe, &[&DOMAIN_REQUESTS.to_string()]);

    let writer_type = field_line(&mut robot, "writer-type", until);
    if writer_type != REQUEST_TYPE_NAME {
        robot.fail(&format!("Cyclone saw our writer as {writer_type:?}"));
    }
    robot.line_starting("ready", until);
    if !bridge.wait_matched(MATCH_TIMEOUT).unwrap() {
        robot.fail("the C robot's request readers never matched (with our type name)");
    }

    let sent = command_sequence();
    robot.send_line(&format!("expect {}", sent.len()));
    for r in &sent {
        bridge.send(r).unwrap();
    }

    let now_ns = unix_nanos_now();
    for (i, want) in sent.iter().enumerate() {
        let line = field_line(&mut robot, "request", until);
        let (got, binary_len, stamp) = parse_request(&line).unwrap_or_else(|e| robot.fail(&e));
        if got != *want || binary_len != want.binary.len() {
            robot.fail(&format!(
                "request {i}: the C robot decoded {got:?} (binary {binary_len} bytes), we sent \
                 {want:?}"
            ));
        }
        // Our source timestamp (INFO_TS) reaches Cyclone.
        if (stamp - now_ns).abs() > 60_000_000_000 {
            robot.fail(&format!(
                "request {i}: source timestamp {stamp} ns is not now"
            ));
        }
        let bytes = field_line(&mut robot, "request-bytes", until);
        let ours = format!("00010000{}", hex(&encode_cdr_le(want).unwrap()));
        if bytes != ours {
            robot.fail(&format!(
                "request {i}: Cyclone received other bytes:\n{bytes}\n{ours}"
            ));
        }
    }
    // The robot-like reader (default QoS, data-available listener) saw every one of the
    // back-to-back burst too.
    for (i, want) in sent.iter().enumerate() {
        let line = field_line(&mut robot, "listened", until);
        let (got, binary_len, _) = parse_request(&line).unwrap_or_else(|e| robot.fail(&e));
        if got != *want || binary_len != 0 {
            robot.fail(&format!(
                "request {i}: the robot-like reader got {got:?}, we sent {want:?}"
            ));
        }
    }
    let m = sent[1].move_params().unwrap();
    assert_eq!((m.x, m.y, m.z), (0.3, 0.0, -0.2));
    if bridge.incompatible_qos() != 0 {
        robot.fail("rustdds reported incompatible QoS with Cyclone 0.10.2");
    }
    finish(&mut robot, until);
}

#[test]
fn we_decode_the_c_robots_state_field_for_field() {
    let until = Instant::now() + DEADLINE;
    let dir = TempDir::new("state");
    let exe = build_peer(&dir.0, "go2_robot");
    let mut bridge = Go2Dds::new(DOMAIN_STATE, &LOOPBACK).unwrap();
    let mut robot = peer(&exe, &[&DOMAIN_STATE.to_string()]);
    robot.line_starting("ready", until);
    robot.send_line("expect 0");

    // Cyclone's serialization is ours, byte for byte (XCDR1 little endian).
    let want = cyclone_state();
    let want_low = cyclone_low_state();
    for (what, theirs, ours) in [
        ("SportModeState", "state", encode_cdr_le(&want).unwrap()),
        ("LowState", "lowstate", encode_cdr_le(&want_low).unwrap()),
    ] {
        let theirs = field_line(&mut robot, theirs, until);
        let ours = format!("00010000{}", hex(&ours));
        if theirs != ours {
            robot.fail(&format!(
                "Cyclone 0.10.2 serializes {what} otherwise:\n{theirs}\n{ours}"
            ));
        }
    }

    let Some(got) = poll(until, || bridge.poll_state()) else {
        robot.fail("no SportModeState from the C robot reached our reader")
    };
    if got != want {
        robot.fail(&format!(
            "decoded SportModeState differs:\n{got:?}\n{want:?}"
        ));
    }
    let Some(got_low) = poll(until, || bridge.poll_low_state()) else {
        robot.fail("no LowState from the C robot reached our reader")
    };
    if got_low != want_low {
        robot.fail(&format!(
            "decoded LowState differs:\n{got_low:?}\n{want_low:?}"
        ));
    }
    // The writer announced SportModeState_'s type name, and nothing was refused.
    if bridge.state_writers() != 1 {
        robot.fail(&format!(
            "typed state writers: {}, expected 1",
            bridge.state_writers()
        ));
    }
    if bridge.incompatible_qos() != 0 || bridge.skipped_samples() != 0 {
        robot.fail(&format!(
            "incompatible QoS {}, skipped samples {}",
            bridge.incompatible_qos(),
            bridge.skipped_samples()
        ));
    }
    finish(&mut robot, until);
    // The robot is gone: whatever its writers' unregister gives is no state.
    let quiet = Instant::now() + Duration::from_millis(300);
    while Instant::now() < quiet {
        if let Some(s) = bridge.poll_state() {
            assert_eq!(s, want, "garbage state after the C robot left");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits until the mock has logged `n` requests; the `n`-th.
fn logged(mock: &MockGo2, n: usize, client: &mut Python, until: Instant) -> LoggedRequest {
    let got = poll(until, || {
        let log = mock.requests();
        (log.len() >= n && log[n - 1].acted_s.is_some()).then(|| log[n - 1].clone())
    });
    let Some(entry) = got else {
        client.fail(&format!(
            "the mock acted on {:?}, not {n} requests",
            mock.requests()
        ))
    };
    if mock.requests().len() != n {
        client.fail(&format!("the mock logged {:?}", mock.requests()));
    }
    entry
}

/// Sends `command` to the SDK client and checks the mock's log entry of the request
/// it wrote.
fn sdk_call(
    client: &mut Python,
    mock: &MockGo2,
    command: &str,
    n: usize,
    until: Instant,
) -> LoggedRequest {
    client.send_line(command);
    let sent = field_line(client, "sent", until);
    let fields: Vec<&str> = sent.splitn(3, ' ').collect();
    let [id, api, parameter] = fields[..] else {
        client.fail(&format!("bad sent line {sent:?}"))
    };
    let entry = logged(mock, n, client, until);
    let got = (
        entry.id.to_string(),
        entry.api_id.to_string(),
        entry.parameter.as_str(),
        entry.verdict.as_str(),
    );
    if got != (id.to_owned(), api.to_owned(), parameter, "accepted") {
        client.fail(&format!(
            "{command}: the client sent {sent:?}, the mock logged {entry:?}"
        ));
    }
    entry
}

#[test]
fn the_c_sdk_client_drives_the_mocked_go2() {
    let until = Instant::now() + DEADLINE;
    let dir = TempDir::new("sdk");
    let exe = build_peer(&dir.0, "sdk_client");
    let cfg = MockGo2Config {
        domain_id: DOMAIN_SDK_CLIENT,
        networks: LOOPBACK.to_vec(),
        ..MockGo2Config::default()
    };
    let mock = MockGo2::start(cfg, Instant::now()).unwrap();
    let body = Body {
        x: 1.25,
        y: -2.5,
        yaw: 0.5,
        v: 0.25,
        w: -0.125,
    };
    mock.set_body(body);
    let mut client = peer(&exe, &[&DOMAIN_SDK_CLIENT.to_string()]);
    client.line_starting("ready", until);

    let balance = sdk_call(&mut client, &mock, "balance", 1, until);
    let mv = sdk_call(&mut client, &mock, "move", 2, until);
    // The mock decoded the Move's velocities: it walks at them.
    let walking = poll(Instant::now() + Duration::from_secs(3), || {
        (mock.velocity() == Velocity { v: 0.3, w: -0.2 }).then_some(())
    });
    if walking.is_none() {
        client.fail(&format!(
            "the mock walks at {:?} after Move {:?}",
            mock.velocity(),
            mv.parameter
        ));
    }
    let mut as_request = Request::simple(mv.id, mv.api_id);
    as_request.parameter = mv.parameter.clone();
    let m = as_request.move_params().unwrap();
    assert_eq!((m.x, m.y, m.z), (0.3, 0.0, -0.2));
    let stop = sdk_call(&mut client, &mock, "stop", 3, until);
    if mock.velocity() != Velocity::STOP {
        client.fail(&format!(
            "the mock walks at {:?} after StopMove",
            mock.velocity()
        ));
    }
    assert_eq!(
        [balance.api_id, mv.api_id, stop.api_id],
        [api_id::BALANCE_STAND, api_id::MOVE, api_id::STOP_MOVE]
    );
    assert_eq!(
        [balance.name.as_str(), mv.name.as_str(), stop.name.as_str()],
        ["BalanceStand", "Move", "StopMove"]
    );
    assert!(
        balance.id < mv.id && mv.id < stop.id,
        "identity ids not distinct and increasing: {} {} {}",
        balance.id,
        mv.id,
        stop.id
    );

    // The client's reading of the mock's SportModeState is what the mock published for its
    // body, in BalanceStand, at the stamp it carries.
    client.send_line("state");
    let line = field_line(&mut client, "state", until);
    let got = parse_sport_mode_state(&line).unwrap_or_else(|e| client.fail(&e));
    let utime = i64::from(got.stamp.sec) * 1_000_000 + i64::from(got.stamp.nanosec) / 1000;
    let published = sport_state(&body, SportMode::BalanceStand, utime);
    if got.mode != mode::BALANCE_STAND || got != published {
        client.fail(&format!(
            "the client read\n{got:?}\nthe mock published\n{published:?}"
        ));
    }
    if utime < stop.utime {
        client.fail(&format!(
            "the state (utime {utime}) is older than StopMove ({})",
            stop.utime
        ));
    }
    finish(&mut client, until);
    let report = mock.finish();
    assert_eq!(report.requests.len(), 3, "{:?}", report.requests);
    assert_eq!(report.skipped_samples, 0);
    assert!(report.states_sent > 0);
}

#[test]
fn a_c_reader_of_another_type_on_the_request_topic_is_not_the_sport_service() {
    let until = Instant::now() + DEADLINE;
    let dir = TempDir::new("gate");
    let exe = build_peer(&dir.0, "go2_robot");
    let mut bridge = Go2Dds::new(DOMAIN_TYPE_GATE, &LOOPBACK).unwrap();
    let mut peer = peer(&exe, &[&DOMAIN_TYPE_GATE.to_string(), "gate"]);
    peer.line_starting("ready", until);

    // A LowState_ reader on rt/api/sport/request: rustdds may match it on the topic name,
    // but it must never count as the sport service.
    let watch = Instant::now() + Duration::from_secs(3);
    let mut raw = 0;
    while Instant::now() < watch {
        let typed = bridge.request_readers();
        if typed != 0 {
            peer.fail(&format!(
                "a reader of another type counted as matched ({typed})"
            ));
        }
        raw = raw.max(bridge.raw_request_readers());
        if raw > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    if raw != 1 {
        peer.fail(&format!(
            "rustdds matched the LowState_ reader {raw} times on the topic name (observed: 1): \
             the type-name gate is not exercised"
        ));
    }
    peer.send_line("status");
    let cyclone_side = field_line(&mut peer, "wrong-matched", until);
    eprintln!(
        "LowState_ reader on rt/api/sport/request: rustdds raw matches {raw}, Cyclone's \
         reader matched {cyclone_side} writer(s)"
    );
    assert_eq!(bridge.request_readers(), 0);
    assert!(!bridge.wait_matched(Duration::from_millis(200)).unwrap());

    // A reader of Request_ beside it: exactly one match.
    peer.send_line("right");
    let right = field_line(&mut peer, "right-matched", until);
    if !bridge.wait_matched(MATCH_TIMEOUT).unwrap() {
        peer.fail("the Request_ reader never matched");
    }
    let typed = bridge.request_readers();
    let raw_now = bridge.raw_request_readers();
    if typed != 1 || raw_now != raw + 1 {
        peer.fail(&format!(
            "with a right reader beside it: typed {typed}, raw {raw_now} (before: raw {raw})"
        ));
    }
    eprintln!("with a Request_ reader: typed {typed}, raw {raw_now}; Cyclone: {right}");
    finish(&mut peer, until);
}
