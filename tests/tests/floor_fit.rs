//! The floor fit (`semgeonav_core::geometry::fit_floor`) on the simulator's own depth frames,
//! with the renderer's D435-like noise and dropouts and the scenario's obstacles in view: the
//! camera's height is recovered within 1 cm and its level pitch and roll within 0.5 degrees,
//! so a mount 3 cm off the configured one is told apart. (The renderer draws level cameras
//! only; pitched and rolled mounts are checked on exact floors in the module's own tests.)

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use semgeonav_core::geometry::{CameraMount, FloorFitConfig, fit_floor};
use semgeonav_hil::sim::render::{RenderConfig, Renderer};
use semgeonav_hil::sim::scenario::Scenario;

#[test]
fn the_simulated_camera_height_is_recovered_from_its_own_frames() {
    let half_degree = 0.5_f64.to_radians();
    let (mut worst_h, mut worst_angle) = (0.0_f64, 0.0_f64);
    for height in [0.30, 0.35, 0.38, 0.41] {
        let cfg = RenderConfig {
            mount: CameraMount {
                height_m: height,
                ..CameraMount::default()
            },
            ..RenderConfig::default()
        };
        let mut renderer = Renderer::new(cfg, 7).unwrap();
        for seed in [1000, 1001, 1002] {
            let world = Scenario::Multi.world(seed).unwrap();
            let frame = renderer.depth(&world, &world.start, 0.0).unwrap();
            let f = fit_floor(&frame, &FloorFitConfig::default()).unwrap();
            let at = format!("height {height}, world {seed}: {f:?}");
            assert!((f.height_m - height).abs() < 0.01, "{at}");
            assert!(f.pitch_rad.abs() < half_degree, "{at}");
            assert!(f.roll_rad.abs() < half_degree, "{at}");
            assert!(f.inliers * 2 > f.samples, "{at}");
            worst_h = worst_h.max((f.height_m - height).abs());
            worst_angle = worst_angle.max(f.pitch_rad.abs()).max(f.roll_rad.abs());
        }
    }
    eprintln!(
        "worst of 12 frames: height off by {:.1} mm, pitch or roll by {:.3} deg",
        worst_h * 1000.0,
        worst_angle.to_degrees()
    );
}
