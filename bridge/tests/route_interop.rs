//! Routes against visualnav-transformer's topological maps, with Pillow as the independent
//! peer: `create_topomap.py` saves each node with Pillow as `{i}.png`; such a directory must
//! load here pixel for pixel, and a route written here must open in Pillow as the same images.
//!
//! Needs a Python with Pillow (`SEMGEONAV_PYTHON`, else `$HOME/.cache/semgeonav/venv/bin/python`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use semgeonav_bridge::image_codec::SizeLimit;
use semgeonav_bridge::route::{Route, RouteMeta};
use semgeonav_core::image::RgbImage;

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch(&format!("route-{name}"))
}

/// The pixel both sides draw: node `n`, column `x`, row `y`, channel `c`.
fn pixel(n: usize, x: usize, y: usize, c: usize) -> u8 {
    ((n * 37 + x * 5 + y * 11 + c * 70) % 256) as u8
}

const DRAW: &str = r#"
def pixel(n, x, y, c):
    return (n * 37 + x * 5 + y * 11 + c * 70) % 256
"#;

#[test]
fn a_topomap_saved_by_pillow_loads_and_a_route_written_here_opens_in_pillow() {
    let (w, h, count) = (40usize, 30usize, 11usize);
    // Pillow writes the nodes as create_topomap.py does.
    let upstream = scratch("pillow");
    common::run_script(&format!(
        r#"
import os
from PIL import Image
{DRAW}
for n in range({count}):
    img = Image.new("RGB", ({w}, {h}))
    img.putdata([tuple(pixel(n, x, y, c) for c in range(3)) for y in range({h}) for x in range({w})])
    img.save(os.path.join({dir:?}, f"{{n}}.png"))
"#,
        dir = upstream.display().to_string()
    ));
    let route = Route::load(&upstream, SizeLimit::new(4096, 4096)).unwrap();
    assert_eq!(route.nodes.len(), count);
    for (n, node) in route.nodes.iter().enumerate() {
        assert_eq!((node.width, node.height), (w as u32, h as u32));
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    assert_eq!(
                        node.data[(y * w + x) * 3 + c],
                        pixel(n, x, y, c),
                        "node {n}"
                    );
                }
            }
        }
    }
    assert_eq!(route.meta, RouteMeta::default());

    // A route written here: Pillow opens every node as the same image.
    let ours = scratch("ours");
    let nodes: Vec<RgbImage> = (0..count)
        .map(|n| RgbImage {
            width: w as u32,
            height: h as u32,
            data: (0..w * h * 3)
                .map(|i| pixel(n, (i / 3) % w, i / 3 / w, i % 3))
                .collect(),
        })
        .collect();
    let meta = RouteMeta {
        spacing_s: Some(1.0),
        ..RouteMeta::default()
    };
    Route::write(&ours, &nodes, &meta).unwrap();
    let said = common::run_script(&format!(
        r#"
import os
from PIL import Image
{DRAW}
bad = 0
for n in range({count}):
    img = Image.open(os.path.join({dir:?}, f"{{n}}.png"))
    assert img.mode == "RGB" and img.size == ({w}, {h}), (img.mode, img.size)
    px = img.load()
    bad += sum(px[x, y] != tuple(pixel(n, x, y, c) for c in range(3)) for y in range({h}) for x in range({w}))
print("differing pixels", bad)
"#,
        dir = ours.display().to_string()
    ));
    assert_eq!(said.trim(), "differing pixels 0");
    std::fs::remove_dir_all(&upstream).unwrap();
    std::fs::remove_dir_all(&ours).unwrap();
}
