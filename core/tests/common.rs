//! Shared builders for the integration tests: synthetic depth frames of boxes, and the tiny
//! fixture models.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, dead_code)]

use std::path::PathBuf;

use semgeonav_core::Vec2;
use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics};
use semgeonav_core::semantic::SemanticError;
use semgeonav_core::semantic::nomad::NomadModel;

/// An axis-aligned box face seen by the default camera: the face is at camera depth
/// `depth_m`, spans robot-frame lateral `[y0, y1]` (relative to the camera) and heights
/// `[0, top_m]` above the ground.
#[derive(Clone, Copy, Debug)]
pub struct Face {
    /// Camera depth of the face, metres.
    pub depth_m: f64,
    /// Right edge, metres left of the camera.
    pub y0: f64,
    /// Left edge, metres left of the camera.
    pub y1: f64,
    /// Top above the ground, metres.
    pub top_m: f64,
}

/// Renders faces (nearest wins) into a 640x480 depth frame at `stamp_s`.
pub fn render(faces: &[Face], stamp_s: f64) -> DepthFrame {
    render_scene(faces, false, stamp_s)
}

/// Like [`render`], with the ground plane visible below the horizon when `floor` is set.
pub fn render_scene(faces: &[Face], floor: bool, stamp_s: f64) -> DepthFrame {
    let intr = Intrinsics::default();
    let mount = CameraMount::default();
    let mut depth = vec![0u16; (intr.width * intr.height) as usize];
    for v in 0..intr.height {
        for u in 0..intr.width {
            let mut best = f64::INFINITY;
            if floor && v as f64 > intr.cy {
                best = mount.height_m * intr.fy / (v as f64 - intr.cy);
            }
            for f in faces {
                let y = -(u as f64 - intr.cx) * f.depth_m / intr.fx;
                let h = mount.height_m - (v as f64 - intr.cy) * f.depth_m / intr.fy;
                if y >= f.y0 && y <= f.y1 && h >= 0.0 && h <= f.top_m {
                    best = best.min(f.depth_m);
                }
            }
            if best.is_finite() && best < 65.0 {
                depth[(v * intr.width + u) as usize] = (best * 1000.0).round() as u16;
            }
        }
    }
    DepthFrame::new(depth, intr, mount, stamp_s).unwrap()
}

/// A straight candidate of `m` waypoints spaced `step` along +x.
pub fn straight(m: usize, step: f64) -> Vec<Vec2> {
    (1..=m).map(|i| Vec2::new(step * i as f64, 0.0)).collect()
}

/// `n` fanned, gently curving candidates of `m` waypoints spaced 0.25 m, like a diffusion
/// policy's samples.
pub fn fan(n: usize, m: usize) -> Vec<Vec<Vec2>> {
    (0..n)
        .map(|k| {
            let heading = -0.6 + 1.2 * k as f64 / (n.max(2) - 1) as f64;
            let mut p = Vec2::zeros();
            (0..m)
                .map(|i| {
                    let a = heading * (1.0 + 0.1 * i as f64);
                    p += 0.25 * Vec2::new(a.cos(), a.sin());
                    p
                })
                .collect()
        })
        .collect()
}

/// `models/fixtures/tiny`: random-weight models of both layouts and their PyTorch outputs.
pub fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/fixtures/tiny")
}

/// The tiny fixture model of `layout` (`nomad3` or `split`), for 8 candidates.
pub fn load_fixture(layout: &str) -> NomadModel {
    let dir = fixture_dir().join(layout);
    let toml = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    NomadModel::load(
        &toml,
        |name| {
            std::fs::read(dir.join(name)).map_err(|e| SemanticError::Model(format!("{name}: {e}")))
        },
        8,
    )
    .unwrap()
}
