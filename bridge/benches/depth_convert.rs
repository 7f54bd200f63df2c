//! ROS 2 depth images to depth frames, as the real-time depth thread converts them: one
//! 848 x 480 frame (a RealSense D435's depth mode) in `16UC1` millimetres and in `32FC1`
//! metres, with the holes (0, NaN) a real sensor leaves.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use semgeonav_bridge::transport::ros2::convert::depth_frame;
use semgeonav_bridge::transport::ros2::msg::{CameraInfo, Header, Image};
use semgeonav_core::geometry::CameraMount;

const W: u32 = 848;
const H: u32 = 480;

fn info() -> CameraInfo {
    CameraInfo {
        width: W,
        height: H,
        k: [421.0, 0.0, 424.0, 0.0, 421.0, 240.0, 0.0, 0.0, 1.0],
        ..CameraInfo::default()
    }
}

/// Depth in millimetres with a hole every 17 pixels.
fn depth_mm() -> Vec<u16> {
    (0..W * H)
        .map(|i| {
            if i % 17 == 0 {
                0
            } else {
                500 + (i % 4000) as u16
            }
        })
        .collect()
}

fn image<'a>(encoding: &str, bytes_per_px: u32, data: &'a [u8]) -> Image<'a> {
    Image {
        header: Header::default(),
        height: H,
        width: W,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: W * bytes_per_px,
        data,
    }
}

fn bench(c: &mut Criterion) {
    let mm = depth_mm();
    let u16_bytes: Vec<u8> = mm.iter().flat_map(|v| v.to_le_bytes()).collect();
    let f32_bytes: Vec<u8> = mm
        .iter()
        .map(|&v| {
            if v == 0 {
                f32::NAN
            } else {
                f32::from(v) / 1000.0
            }
        })
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let (info, mount) = (info(), CameraMount::default());
    let max_side = 4096;
    let u16_img = image("16UC1", 2, &u16_bytes);
    let f32_img = image("32FC1", 4, &f32_bytes);
    // Both give the same frame.
    assert_eq!(
        depth_frame(&u16_img, &info, &mount, max_side)
            .unwrap()
            .depth_mm(),
        depth_frame(&f32_img, &info, &mount, max_side)
            .unwrap()
            .depth_mm()
    );
    let mut g = c.benchmark_group("ros2_depth_848x480");
    g.bench_function("16UC1", |b| {
        b.iter(|| depth_frame(black_box(&u16_img), &info, &mount, max_side).unwrap())
    });
    g.bench_function("32FC1", |b| {
        b.iter(|| depth_frame(black_box(&f32_img), &info, &mount, max_side).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
