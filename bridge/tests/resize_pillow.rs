//! The model input resize against Pillow, the resize upstream's `transform_images` uses:
//! the same camera frame resized here (`preprocess::resize_u8`) and by Pillow's
//! `Image.resize` must agree to under one grey level on average, at 640 x 480 and
//! 160 x 120, for both filters a model may name (`resize` in `model.toml`).
//!
//! Needs a Python with Pillow (`SEMGEONAV_PYTHON`, else `$HOME/.cache/semgeonav/venv/bin/python`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use fast_image_resize::FilterType;
use semgeonav_core::semantic::preprocess::{Normalization, Resize, preprocess, resize_u8};

/// A frame with what a camera shows: smooth shading, hard edges and fine texture.
fn frame(w: usize, h: usize) -> Vec<u8> {
    let mut state = 0x2545_f491_u32;
    let mut out = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let noise = (state % 24) as usize;
            let block = ((x / 9 + y / 7) % 2) * 90;
            let shade = (x * 120 / w + y * 60 / h) % 256;
            let stripe = if (x * 3 + y) % 11 < 2 { 60 } else { 0 };
            for c in 0..3 {
                let v = (shade + block + stripe + noise + c * 40) % 256;
                out.push(v as u8);
            }
        }
    }
    out
}

fn pillow(src: &std::path::Path, w: usize, h: usize, out_w: usize, filter: &str) -> Vec<u8> {
    let dst = src.with_extension(format!("{out_w}.{filter}"));
    let script = format!(
        r#"
from PIL import Image
img = Image.frombytes("RGB", ({w}, {h}), open({src:?}, "rb").read())
img.resize(({out_w}, {out_w}), Image.{filter}).save({dst:?}, format="PPM")
"#,
        src = src.display().to_string(),
        dst = dst.display().to_string(),
    );
    common::run_script(&script);
    let ppm = std::fs::read(&dst).unwrap();
    // Binary PPM: "P6\n<w> <h>\n255\n" then the pixels.
    let header_end = ppm
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .nth(2)
        .unwrap()
        .0;
    ppm[header_end + 1..].to_vec()
}

fn mean_max(a: &[u8], b: &[u8]) -> (f64, u8) {
    assert_eq!(a.len(), b.len());
    let sum: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    let max = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
    (sum as f64 / a.len() as f64, max)
}

#[test]
fn model_input_resize_matches_pillow_at_640x480_and_160x120() {
    let dir = std::env::temp_dir().join(format!("semgeonav-resize-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut report = Vec::new();
    for (w, h) in [(640usize, 480usize), (160, 120)] {
        let img = frame(w, h);
        let src = dir.join(format!("frame{w}"));
        std::fs::write(&src, &img).unwrap();
        for out_w in [64usize, 96] {
            for (filter, name) in [
                (FilterType::CatmullRom, "BICUBIC"),
                (FilterType::Bilinear, "BILINEAR"),
            ] {
                let ours = resize_u8(&img, w, h, (0, 0, w, h), out_w, out_w, filter).unwrap();
                let theirs = pillow(&src, w, h, out_w, name);
                let (mean, max) = mean_max(&ours, &theirs);
                report.push(format!(
                    "{w}x{h} -> {out_w} {name}: mean {mean:.3}, max {max}"
                ));
                assert!(mean < 1.0, "{}", report.join("\n"));
            }
        }
        // The model input itself: normalization of Pillow's bytes.
        let n = Normalization {
            mean: [0.0; 3],
            std: [1.0; 3],
        };
        let input = preprocess(&img, w, h, 64, 64, &n, Resize::PillowBicubic).unwrap();
        let theirs = pillow(&src, w, h, 64, "BICUBIC");
        let worst = (0..64 * 64)
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .map(|(i, c)| (input[c * 64 * 64 + i] * 255.0 - f32::from(theirs[i * 3 + c])).abs())
            .fold(0.0f32, f32::max);
        report.push(format!(
            "{w}x{h} model input vs Pillow: max {worst:.2} grey levels"
        ));
        assert!(worst <= 16.0, "{}", report.join("\n"));
        // Sampling without antialiasing is what Pillow is not, from a large frame.
        if w == 640 {
            let plain = preprocess(&img, w, h, 64, 64, &n, Resize::Bilinear).unwrap();
            let diff: f32 = (0..64 * 64 * 3)
                .map(|k| {
                    let (c, i) = (k / (64 * 64), k % (64 * 64));
                    (plain[k] * 255.0 - f32::from(theirs[i * 3 + c])).abs()
                })
                .sum::<f32>()
                / (64.0 * 64.0 * 3.0);
            report.push(format!("640x480 plain bilinear vs Pillow: mean {diff:.1}"));
            assert!(diff > 2.0, "{}", report.join("\n"));
        }
    }
    println!("{}", report.join("\n"));
    let _ = std::fs::remove_dir_all(&dir);
}
