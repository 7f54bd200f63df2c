//! `semgeonav-hil infer`, `bench-model` and `eval --candidates model` on the tiny fixture
//! model (real ONNX graphs run by tract).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::{Path, PathBuf};

use common::hil;

fn fixture(layout: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../models/fixtures/tiny")
        .join(layout)
        .to_str()
        .unwrap()
        .to_string()
}

fn write_rgb(path: &Path, w: u32, h: u32, seed: u8) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let data: Vec<u8> = (0..w * h * 3)
        .map(|i| (i as u8).wrapping_mul(seed))
        .collect();
    enc.write_header().unwrap().write_image_data(&data).unwrap();
}

#[test]
fn infer_prints_candidates_distance_and_timing() {
    let dir = std::env::temp_dir().join(format!("semgeonav-infer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b, g) = (dir.join("a.png"), dir.join("b.png"), dir.join("g.png"));
    write_rgb(&a, 64, 48, 3);
    write_rgb(&b, 64, 48, 5);
    write_rgb(&g, 64, 48, 7);
    for layout in ["nomad3", "split"] {
        let (code, out, err) = hil(&[
            "infer",
            "--model",
            &fixture(layout),
            "--obs",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--goal",
            g.to_str().unwrap(),
            "--samples",
            "4",
            "--seed",
            "2",
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let c = v["candidates"].as_array().unwrap();
        assert_eq!(c.len(), 4);
        assert_eq!(c[0].as_array().unwrap().len(), 8);
        assert!(v["distance"].as_f64().unwrap().is_finite());
        for k in ["load", "context", "diffusion", "cycle"] {
            assert!(v["timing_ms"][k].as_f64().unwrap() >= 0.0);
        }
    }
    // Errors: missing directory, too many frames, not an image.
    let (code, _, err) = hil(&[
        "infer",
        "--model",
        "/nonexistent",
        "--obs",
        a.to_str().unwrap(),
        "--goal",
        g.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("does not exist"), "{err}");
    let five: Vec<&str> = std::iter::repeat_n(a.to_str().unwrap(), 5).collect();
    let m = fixture("nomad3");
    let mut args = vec!["infer", "--model", m.as_str(), "--obs"];
    args.extend(five);
    args.extend(["--goal", g.to_str().unwrap()]);
    let (code, _, err) = hil(&args);
    assert_ne!(code, 0);
    assert!(err.contains("at most 4"), "{err}");
    std::fs::write(dir.join("junk.png"), b"junk").unwrap();
    let (code, _, err) = hil(&[
        "infer",
        "--model",
        &m,
        "--obs",
        dir.join("junk.png").to_str().unwrap(),
        "--goal",
        g.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("not a readable PNG"), "{err}");
}

#[test]
fn bench_model_reports_medians() {
    let (code, out, err) = hil(&["bench-model", "--model", &fixture("split"), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in ["encoder_ms", "step_ms", "cycle_ms"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
    assert_eq!(v["steps"], 10);
    assert_eq!(v["samples"], 8);
}

#[test]
fn closed_loop_runs_with_the_learned_source() {
    // The tiny fixture has random weights: this checks the plumbing (RGB rendering, the
    // goal image, the context queue, the model, the planner), not navigation skill.
    let (code, out, err) = hil(&[
        "eval",
        "--scenario",
        "free",
        "--method",
        "full",
        "--trials",
        "1",
        "--candidates",
        "model",
        "--model",
        &fixture("split"),
        "--time-limit",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["trials"].as_array().unwrap().len(), 1);
    assert_eq!(v["trials"][0]["planner_errors"], 0);
}
