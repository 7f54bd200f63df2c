//! Field logs written by a live bridge.

use super::*;

/// Every event of the LCM log `path` (rotated files too), read with the bridge's reader:
/// (channel, utime, data), and the bytes of a cut-off last event.
fn read_log(path: &Path) -> (Vec<(String, i64, Vec<u8>)>, u64) {
    let mut files = semgeonav_bridge::fieldlog::file::LogFiles::open(path).unwrap();
    let mut events = Vec::new();
    while let Some(e) = files.next_event().unwrap() {
        events.push((e.channel, e.utime, e.data));
    }
    (events, files.truncated_bytes())
}

fn count(events: &[(String, i64, Vec<u8>)], channel: &str) -> usize {
    events.iter().filter(|e| e.0 == channel).count()
}

/// Waits until `file` holds at least `bytes`.
fn wait_for_size(file: &Path, bytes: u64, timeout: Duration, rig: &Rig) {
    let deadline = Instant::now() + timeout;
    while std::fs::metadata(file).map_or(0, |m| m.len()) < bytes {
        assert!(
            Instant::now() < deadline,
            "{} did not reach {bytes} bytes\n{}",
            file.display(),
            rig.logs()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits until the bridge's log says it runs.
fn wait_running(rig: &Rig, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while !std::fs::read_to_string(rig.dir.join("bridge.log"))
        .unwrap_or_default()
        .contains("bridge running")
    {
        assert!(
            Instant::now() < deadline,
            "the bridge did not start\n{}",
            rig.logs()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_logged_run_killed_with_sigkill_reads_back_to_its_last_flush() {
    let dir = common::scratch("hil-kill9-log");
    let log = dir.join("run.lcmlog");
    let rig = Rig::new(
        "kill9",
        27,
        &format!("[log]\nenabled = true\nfile = {log:?}\nflush_s = 0.25\n"),
    );
    let mut bridge = Kill(rig.bridge());
    let sim = Kill(rig.sim_robot(&["--scenario", "free", "--seed", "1000", "--time-limit", "60"]));
    // A few seconds of driving: 30 depth frames a second, 600 kB each.
    wait_for_size(&log, 40 << 20, Duration::from_secs(40), &rig);
    bridge.0.kill().unwrap();
    let status = bridge.0.wait().unwrap();
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9)
    );
    drop(sim);
    let size = std::fs::metadata(&log).unwrap().len();

    // Everything up to the last flush reads back, with no error; at most a last event is
    // cut off.
    let (events, truncated) = read_log(&log);
    eprintln!(
        "{} events in {size} bytes after kill -9, {truncated} bytes of a cut-off event",
        events.len()
    );
    assert_eq!(
        events[0].0,
        semgeonav_bridge::fieldlog::INFO_CHANNEL,
        "the log's first message says what ran"
    );
    let depth = count(&events, "SEMGEONAV_DEPTH");
    let steps = count(&events, semgeonav_bridge::fieldlog::LOOP_CHANNEL);
    assert!(depth > 40 && steps > depth, "{depth} frames, {steps} steps");
    assert!(count(&events, "SEMGEONAV_COMMAND") > 40);
    // The official reader agrees on every event.
    let script = format!(
        "import lcm\nprint(sum(1 for _ in lcm.EventLog({:?}, 'r')))\n",
        log.display().to_string()
    );
    let theirs: usize = python_run(&script).trim().parse().unwrap();
    assert_eq!(theirs, events.len());
    // And what it holds replays, frame for frame the same (the run ended without its exit
    // stops: there is no last step to compare).
    let out = Command::new(common::bridge_binary())
        .arg("replay")
        .arg(&log)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["frames"].as_u64().unwrap() > 40, "{r:#}");
    assert_eq!(r["frames_differing"], 0, "{r:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `python -c script` (the test set-up's interpreter), its stdout.
fn python_run(script: &str) -> String {
    let out = Command::new(common::python_interpreter())
        .arg("-c")
        .arg(script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The URL of a rig's bus (its configuration's `lcm.url`).
fn rig_url(rig: &Rig) -> String {
    semgeonav_bridge::config::BridgeConfig::load(&rig.config)
        .unwrap()
        .lcm
        .url
}

#[test]
fn lcm_logger_records_a_run_and_lcm_logplayer_feeds_it_to_a_fresh_bridge() {
    // A route to follow, so the bridges need no goal image (a goal signed before a bridge
    // started is refused by it, as a replayed message should be).
    let route =
        std::env::temp_dir().join(format!("semgeonav-hil-played-route-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&route);
    record_route(&route);
    let recorded = route.with_extension("lcmlog");

    // 1. A simulated run, recorded by lcm-logger on the namespace's bus.
    let first = Rig::new("logger", 28, &format!("route_dir = {route:?}\n"));
    let mut bridge = Kill(first.bridge());
    let mut logger = Kill(
        Command::new("lcm-logger")
            .arg(format!("--lcm-url={}", rig_url(&first)))
            .args(["--quiet", "--force"])
            .arg(&recorded)
            .spawn()
            .expect("lcm-logger (Debian's liblcm-bin) on PATH"),
    );
    let mut sim = first.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "8",
        "--no-goal",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(40), &first);
    assert!(out["path_length_m"].as_f64().unwrap() > 1.0, "{out:#}");
    let _ = Command::new("kill")
        .args(["-INT", &logger.0.id().to_string()])
        .status();
    assert!(wait(&mut logger.0, Duration::from_secs(10)).is_some());
    let _ = terminate(&mut bridge.0);
    let (theirs, _) = read_log(&recorded);
    let frames = count(&theirs, "SEMGEONAV_DEPTH");
    assert!(frames > 150, "lcm-logger recorded {frames} depth frames");

    // 2. lcm-logplayer plays it to a fresh bridge that keeps its own field log.
    let log = first.dir.join("fresh.lcmlog");
    let fresh = Rig::new(
        "logplayer",
        29,
        &format!("route_dir = {route:?}\n[log]\nenabled = true\nfile = {log:?}\n"),
    );
    let mut bridge = Kill(fresh.bridge());
    wait_running(&fresh, Duration::from_secs(30));
    let played = Command::new("lcm-logplayer")
        .arg(format!("--lcm-url={}", rig_url(&fresh)))
        .arg(&recorded)
        .status()
        .unwrap();
    assert!(played.success());
    std::thread::sleep(Duration::from_millis(500));
    let status = terminate(&mut bridge.0).expect("the bridge exits on SIGTERM");
    assert!(status.success(), "{}", fresh.logs());

    // Every replayed frame reached it, and it planned on every one from its first
    // candidates on.
    let (mine, truncated) = read_log(&log);
    assert_eq!(truncated, 0, "closed cleanly");
    assert_eq!(count(&mine, "SEMGEONAV_DEPTH"), frames, "{}", fresh.logs());
    use semgeonav_bridge::msgs::{LcmMessage, LoopEvent, LoopStep, SemanticOp};
    let (mut seen_candidates, mut planned, mut unplanned) = (false, 0, 0);
    for (channel, _, data) in &mine {
        if channel != semgeonav_bridge::fieldlog::LOOP_CHANNEL {
            continue;
        }
        let step = LoopStep::decode(data).unwrap();
        seen_candidates |= step.events.iter().any(|e| e.kind == LoopEvent::CANDIDATES);
        if step.depth_utime != 0 && seen_candidates {
            if step.selected >= 0 {
                planned += 1;
            } else {
                unplanned += 1;
            }
        }
    }
    eprintln!("{frames} frames played: {planned} planned on, {unplanned} not");
    assert!(
        planned > frames - 30,
        "{planned} of {frames}\n{}",
        fresh.logs()
    );
    assert_eq!(unplanned, 0, "{}", fresh.logs());
    // The route of semantic.route_dir, followed from the start, is in the log once with its
    // nodes (a replay recomputing the candidates follows it too).
    let nodes = semgeonav_bridge::route::Route::load(
        &route,
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap()
    .nodes
    .len();
    let routes: Vec<SemanticOp> = mine
        .iter()
        .filter(|(channel, ..)| channel == semgeonav_bridge::fieldlog::SEMANTIC_CHANNEL)
        .map(|(_, _, data)| SemanticOp::decode(data).unwrap())
        .filter(|op| op.kind == SemanticOp::ROUTE)
        .collect();
    assert_eq!(routes.len(), 1, "{}", fresh.logs());
    assert_eq!(routes[0].images.len(), nodes);
    assert_eq!(routes[0].text, route.file_name().unwrap().to_string_lossy());

    // Python's lcm.EventLog reads the bridge's own log, every message decoded by the classes
    // lcm-gen generates from bridge/lcm (matched by fingerprint).
    let classes = first.dir.join("lcmtypes");
    std::fs::create_dir_all(&classes).unwrap();
    let lcm_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bridge/lcm");
    let files: Vec<PathBuf> = std::fs::read_dir(&lcm_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        .collect();
    let gen_out = Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(&classes)
        .args(&files)
        .output()
        .unwrap();
    assert!(
        gen_out.status.success(),
        "{}",
        String::from_utf8_lossy(&gen_out.stderr)
    );
    let script = format!(
        "import sys, collections, inspect\n\
         sys.path.insert(0, {classes:?})\n\
         import lcm, semgeonav\n\
         types = {{c._get_packed_fingerprint(): c for _, c in inspect.getmembers(semgeonav, inspect.isclass)}}\n\
         counts = collections.Counter()\n\
         for e in lcm.EventLog({log:?}, 'r'):\n\
         \x20   msg = types[e.data[:8]].decode(e.data)\n\
         \x20   counts[(e.channel, type(msg).__name__)] += 1\n\
         for (ch, t), n in sorted(counts.items()):\n\
         \x20   print(ch, t, n)\n",
        classes = classes.display().to_string(),
        log = log.display().to_string()
    );
    let decoded = python_run(&script);
    eprintln!("{decoded}");
    let per_channel: Vec<(String, String, usize)> = decoded
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f[0].to_owned(), f[1].to_owned(), f[2].parse().unwrap())
        })
        .collect();
    let total: usize = per_channel.iter().map(|c| c.2).sum();
    assert_eq!(total, mine.len(), "every event decoded");
    for (channel, ty) in [
        ("SEMGEONAV_DEPTH", "depth_image_t"),
        ("SEMGEONAV_RGB", "rgb_image_t"),
        ("SEMGEONAV_STATE", "robot_state_t"),
        ("SEMGEONAV_COMMAND", "velocity_command_t"),
        ("SEMGEONAV_TELEMETRY", "telemetry_t"),
        ("SEMGEONAV_LOOP", "loop_step_t"),
        ("SEMGEONAV_LOG_INFO", "log_info_t"),
    ] {
        let n = per_channel.iter().find(|c| c.0 == channel).map_or(0, |c| {
            assert_eq!(c.1, ty, "{channel}");
            c.2
        });
        assert_eq!(n, count(&mine, channel), "{channel}");
        assert!(n > 0, "{channel}");
    }
    let _ = std::fs::remove_dir_all(&route);
    let _ = std::fs::remove_file(&recorded);
}
