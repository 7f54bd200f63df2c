//! `semgeonav-hil plan` end to end: real PNG and JSON files through the binary.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;

use common::hil as run;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "semgeonav-plan-cli-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_png(path: &Path, w: u32, h: u32, depth: png::BitDepth, data: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(depth);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

fn write_png16(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u16) {
    let data: Vec<u8> = (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .flat_map(|(u, v)| f(u, v).to_be_bytes())
        .collect();
    write_png(path, w, h, png::BitDepth::Sixteen, &data);
}

fn write_png8(path: &Path, w: u32, h: u32) {
    write_png(
        path,
        w,
        h,
        png::BitDepth::Eight,
        &vec![7u8; (w * h) as usize],
    );
}

/// A 0.6 m wide box face `depth_mm` ahead (rows 200..400 of the default 640x480 camera).
fn box_ahead(depth_mm: u16) -> impl Fn(u32, u32) -> u16 {
    move |u, v| {
        let y = -(u as f64 - 320.0) * depth_mm as f64 / 1000.0 / 385.0;
        if y.abs() <= 0.3 && (200..400).contains(&v) {
            depth_mm
        } else {
            0
        }
    }
}

const CANDIDATES: &str = "[[[0.25,0],[0.5,0],[0.75,0],[1.0,0],[1.25,0],[1.5,0],[1.75,0],[2.0,0]],\
[[0.25,0.3],[0.5,0.6],[0.75,0.9],[1.0,0.9],[1.25,0.9],[1.5,0.9],[1.75,0.9],[2.0,0.9]]]";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn json_output_has_the_documented_fields() {
    let dir = scratch();
    let depth = dir.join("d.png");
    let prev = dir.join("p.png");
    let cands = dir.join("c.json");
    write_png16(&depth, 640, 480, box_ahead(1100));
    write_png16(&prev, 640, 480, box_ahead(1200));
    std::fs::write(&cands, CANDIDATES).unwrap();
    let (code, stdout, stderr) = run(&[
        "plan",
        "--depth",
        s(&depth),
        "--prev-depth",
        s(&prev),
        "--dt",
        "0.1",
        "--candidates",
        s(&cands),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let cmd = &v["command"];
    assert!(cmd["v"].as_f64().unwrap() >= 0.0 && cmd["v"].as_f64().unwrap() <= 0.4);
    assert!(cmd["w"].as_f64().unwrap().abs() <= 0.8);
    // 1.2 m -> 1.1 m in 0.1 s: TTC 1.1 s, emergency.
    let ttc = v["risk"]["ttc_s"].as_f64().unwrap();
    assert!((ttc - 1.1).abs() < 0.01, "{ttc}");
    assert_eq!(v["risk"]["emergency"], true);
    assert!((v["risk"]["center_m"].as_f64().unwrap() - 1.1).abs() < 1e-9);
    assert!(v["risk"]["left_m"].is_null());
    let c = v["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 2);
    for key in [
        "index",
        "cost",
        "collision",
        "smoothness",
        "deviation",
        "progress",
        "clearance",
        "min_clearance_m",
        "refined",
    ] {
        assert!(c[0].get(key).is_some(), "missing {key}");
    }
    assert_eq!(c[0]["refined"].as_array().unwrap().len(), 8);
    assert!(v["selected"].as_u64().unwrap() < 2);
    assert!(v["obstacle_points"].as_u64().unwrap() > 0);
    assert_eq!(v["command"]["v"], 0.0);
}

#[test]
fn table_output_and_modes() {
    let dir = scratch();
    let depth = dir.join("d.png");
    let cands = dir.join("c.json");
    write_png16(&depth, 640, 480, box_ahead(1000));
    std::fs::write(&cands, CANDIDATES).unwrap();
    let (code, stdout, stderr) = run(&["plan", "--depth", s(&depth), "--candidates", s(&cands)]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("command: v = "), "{stdout}");
    assert!(stdout.contains("idx"), "{stdout}");
    // The straight candidate hits the box: full mode selects the detour, raw the first.
    let sel = |mode: &str| {
        let (code, out, err) = run(&[
            "plan",
            "--depth",
            s(&depth),
            "--candidates",
            s(&cands),
            "--mode",
            mode,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["selected"].as_u64().unwrap()
    };
    assert_eq!(sel("full"), 1);
    assert_eq!(sel("raw"), 0);
    // Config file and intrinsics override.
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "mode = \"gradient\"\n[cost.collision]\nd_s_m = 0.3\n").unwrap();
    let (code, out, err) = run(&[
        "plan",
        "--depth",
        s(&depth),
        "--candidates",
        s(&cands),
        "--config",
        s(&cfg),
        "--intrinsics",
        "380,380,320,240",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["mode"], "gradient");
}

fn expect_error(args: &[&str], needle: &str) {
    let (code, stdout, stderr) = run(args);
    assert_ne!(code, 0, "expected failure for {args:?}, got {stdout}");
    assert!(
        stderr.contains(needle),
        "stderr for {args:?} lacks `{needle}`: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "error must be one line: {stderr}"
    );
}

#[test]
fn bad_input_gives_one_line_errors() {
    let dir = scratch();
    let good = dir.join("good.png");
    let small = dir.join("small.png");
    let eight = dir.join("eight.png");
    let junk = dir.join("junk.png");
    write_png16(&good, 640, 480, |_, _| 2000);
    write_png16(&small, 320, 240, |_, _| 2000);
    write_png8(&eight, 640, 480);
    std::fs::write(&junk, b"not a png").unwrap();
    let cands = dir.join("c.json");
    std::fs::write(&cands, CANDIDATES).unwrap();
    let bad_json = dir.join("bad.json");
    std::fs::write(&bad_json, "[[[0.1, 0.2], [0.3]]").unwrap();
    let ragged = dir.join("ragged.json");
    std::fs::write(&ragged, "[[[0.1,0],[0.2,0]],[[0.1,0]]]").unwrap();
    let nan = dir.join("nan.json");
    std::fs::write(&nan, "[[[NaN, 0.0]]]").unwrap();
    let empty = dir.join("empty.json");
    std::fs::write(&empty, "[]").unwrap();
    let bad_cfg = dir.join("bad.toml");
    std::fs::write(&bad_cfg, "[ttc]\ntau_ttc_s = -2\n").unwrap();
    let missing = dir.join("missing.png");

    let p = |depth: &Path, c: &Path| {
        vec![
            "plan".to_string(),
            "--depth".into(),
            s(depth).into(),
            "--candidates".into(),
            s(c).into(),
        ]
    };
    let call = |v: Vec<String>, needle: &str| {
        let refs: Vec<&str> = v.iter().map(String::as_str).collect();
        expect_error(&refs, needle);
    };
    call(p(&missing, &cands), "cannot open");
    call(p(&eight, &cands), "16-bit grayscale");
    call(p(&junk, &cands), "not a readable PNG");
    call(p(&small, &cands), "320x240");
    call(p(&good, &bad_json), "malformed candidates");
    call(p(&good, &ragged), "candidate 1 has 1 waypoints");
    call(p(&good, &nan), "malformed candidates");
    call(p(&good, &empty), "no candidates");
    let mut v = p(&good, &cands);
    v.extend(["--config".into(), s(&bad_cfg).into()]);
    call(v, "ttc.tau_ttc_s");
    // Too many candidates or waypoints: refused by count, before planning.
    let many = dir.join("many.json");
    let one = "[[0.2, 0.0], [0.4, 0.0]]";
    std::fs::write(&many, format!("[{}]", vec![one; 65].join(","))).unwrap();
    call(p(&good, &many), "65 candidates, at most 64");
    let long = dir.join("long.json");
    let pts: Vec<String> = (1..=65)
        .map(|i| format!("[{}, 0.0]", i as f64 * 0.01))
        .collect();
    std::fs::write(&long, format!("[[{}]]", pts.join(","))).unwrap();
    call(p(&good, &long), "65 waypoints, at most 64");
    // An unknown mode is a usage error from the argument parser, which lists the modes.
    let (code, _, stderr) = run(&[
        "plan",
        "--depth",
        s(&good),
        "--candidates",
        s(&cands),
        "--mode",
        "fast",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("invalid value 'fast' for '--mode")
            && stderr.contains("full, gradient, ttc, apf, raw"),
        "{stderr}"
    );
    let mut v = p(&good, &cands);
    v.extend(["--intrinsics".into(), "1,2,3".into()]);
    call(v, "--intrinsics");
    let mut v = p(&good, &cands);
    v.extend(["--intrinsics".into(), "0,385,320,240".into()]);
    call(v, "fx");
    let mut v = p(&good, &cands);
    v.extend(["--prev-depth".into(), s(&good).into(), "--dt=-1".into()]);
    call(v, "--dt");
    let mut v = p(&good, &cands);
    v.extend(["--prev-depth".into(), s(&good).into(), "--dt=2".into()]);
    call(v, "ttc.max_dt_s");
}
