//! Depth and RGB rendering of a [`World`] from the robot's camera.
//!
//! The camera is a level pinhole (pitch 0) at the configured mount. For a level camera every
//! image column is a vertical plane, so a frame costs one 2D ray cast per column (against
//! every obstacle and the walls) and a few comparisons per pixel: the ray of pixel
//! `(u, v)` is `o + s (f + l_u left)` horizontally with `l_u = -(u - cx) / fx`, at height
//! `h = h_cam + s a_v` with `a_v = -(v - cy) / fy`, and `s` is exactly the pinhole depth z.
//! It hits the first vertical surface whose height covers `h`, the top of a box or cylinder
//! it passes over, or the floor at `s = h_cam / -a_v`.
//!
//! Depth noise follows a stereo camera: Gaussian with `sigma = noise_per_m2 * z^2`, plus
//! random dropouts (0 = invalid), drawn from a seeded table so frames are reproducible and
//! cheap.
//!
//! # Configuration
//! | key | default | why |
//! |---|---|---|
//! | `depth` | 640x480, fx = fy = 385 | the planner's default camera (RealSense-D435-like) |
//! | `mount` | 0.30 m ahead, 0.38 m up, level | the planner's default mount |
//! | `rgb` | 160x120, fx = fy = 96.25 | same field of view as the depth camera, enough for 96x96 model inputs |
//! | `noise_per_m2` | 0.002 | 2 mm at 1 m, 18 mm at 3 m (D435: under 2 % at 2 m) |
//! | `dropout` | 0.01 | fraction of invalid pixels |
//! | `max_range_m` | 10.0 | beyond this the camera returns 0 |

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics, Pose2};
use serde::{Deserialize, Serialize};

use crate::sim::world::{Hit, Texture, World};

/// The small depth camera of the runtime tests (80 x 60, the default camera's field of view):
/// frames cheap enough to plan on by the hundred; the one camera of the bridge's runtime
/// tests, its ROS 2 tests and their Python peer (`ros2_cyclone.py`), and the Go2 link tests.
pub const SMALL_CAMERA: Intrinsics = Intrinsics {
    width: 80,
    height: 60,
    fx: 48.0,
    fy: 48.0,
    cx: 40.0,
    cy: 30.0,
};

/// Renderer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Depth camera intrinsics.
    pub depth: Intrinsics,
    /// Camera mount (shared by depth and RGB).
    pub mount: CameraMount,
    /// RGB camera intrinsics.
    pub rgb: Intrinsics,
    /// Depth noise: sigma = noise_per_m2 * z^2.
    pub noise_per_m2: f64,
    /// Fraction of pixels dropped (depth 0).
    pub dropout: f64,
    /// Largest depth returned, metres.
    pub max_range_m: f64,
    /// RGB exposure: every colour is scaled by this.
    pub brightness: f64,
    /// Direction of the light in the horizontal plane, radians from +x.
    pub light_azimuth_rad: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            depth: Intrinsics::default(),
            mount: CameraMount::default(),
            rgb: Intrinsics {
                width: 160,
                height: 120,
                fx: 96.25,
                fy: 96.25,
                cx: 80.0,
                cy: 60.0,
            },
            noise_per_m2: 0.002,
            dropout: 0.01,
            max_range_m: 10.0,
            brightness: 1.0,
            light_azimuth_rad: 0.8_f64.atan2(0.6),
        }
    }
}

pub use semgeonav_core::image::RgbImage;

const NOISE_TABLE: usize = 1 << 18;

/// Renders depth and RGB frames of one world.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: RenderConfig,
    normals: Vec<f32>,
    uniforms: Vec<f32>,
    rng: Pcg64Mcg,
    hits: Vec<Hit>,
}

/// What a pixel sees.
enum Surface {
    /// A vertical face of obstacle/wall `hit` at height `h`.
    Face { hit: Hit, h: f64 },
    /// The top of an obstacle at depth `s`.
    Top { what: usize, s: f64 },
    /// The floor at depth `s`.
    Floor { s: f64 },
    /// Nothing in range.
    Sky,
}

impl Renderer {
    /// A renderer whose noise is drawn from `seed`. Fails for a pitched camera, invalid
    /// intrinsics, a negative or non-finite brightness or a non-finite light direction.
    pub fn new(config: RenderConfig, seed: u64) -> anyhow::Result<Self> {
        if config.mount.pitch_rad != 0.0 {
            anyhow::bail!("the simulator renders level cameras only (mount.pitch_rad = 0)");
        }
        config.depth.validate("render.depth")?;
        config.rgb.validate("render.rgb")?;
        config.mount.validate("render.mount")?;
        if !(config.brightness.is_finite() && config.brightness >= 0.0) {
            anyhow::bail!("render.brightness must be finite and >= 0");
        }
        if !config.light_azimuth_rad.is_finite() {
            anyhow::bail!("render.light_azimuth_rad must be finite");
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let normals = (0..NOISE_TABLE)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let uniforms = (0..NOISE_TABLE).map(|_| rng.random::<f32>()).collect();
        Ok(Self {
            config,
            normals,
            uniforms,
            rng,
            hits: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    fn camera(&self, pose: &Pose2) -> (Vec2, Vec2, Vec2) {
        let m = &self.config.mount;
        let o = pose.to_world(Vec2::new(m.forward_m, m.lateral_m));
        let f = pose.heading();
        (o, f, Vec2::new(-f.y, f.x))
    }

    /// Casts column ray `d` from `o`, sorting the hits by entry.
    fn cast(&mut self, world: &World, o: Vec2, d: Vec2) {
        world.cast(o, d, &mut self.hits);
        self.hits.sort_by(|a, b| a.s_in.total_cmp(&b.s_in));
    }

    fn surface(hits: &[Hit], h_cam: f64, a: f64) -> Surface {
        let floor = if a < 0.0 { h_cam / -a } else { f64::INFINITY };
        for hit in hits {
            if hit.s_in >= floor {
                break;
            }
            let h = h_cam + hit.s_in * a;
            if h <= hit.height {
                return Surface::Face { hit: *hit, h };
            }
            if a < 0.0 {
                let s_top = (hit.height - h_cam) / a;
                if s_top >= hit.s_in && s_top <= hit.s_out && s_top < floor {
                    return Surface::Top {
                        what: hit.what,
                        s: s_top,
                    };
                }
            }
        }
        if floor.is_finite() {
            Surface::Floor { s: floor }
        } else {
            Surface::Sky
        }
    }

    /// Depth of one image column in metres (0 = no return), given the column's sorted hits
    /// and the floor depth of every row (`floor[v]`, 0 above the horizon).
    ///
    /// Works on row ranges instead of pixels: a face at depth s with height H is visible in
    /// rows `cy - fy (H - h) / s <= v < cy + fy h / s` (below its top edge, above the point
    /// where the floor comes first), the top of an obstacle lower than the camera in rows
    /// `cy + fy (h - H) / s_out <= v < cy + fy (h - H) / s_in`; the nearest surface claims a
    /// row first, and the remaining rows see the floor.
    fn depth_column(hits: &[Hit], intr: &Intrinsics, h_cam: f64, floor: &[f32], col: &mut [f32]) {
        let rows = col.len();
        col.fill(f32::NAN);
        let row_at = |x: f64| -> usize { x.ceil().clamp(0.0, rows as f64) as usize };
        for hit in hits {
            let s = hit.s_in;
            if s <= 0.0 {
                continue;
            }
            let top = row_at(intr.cy - intr.fy * (hit.height - h_cam) / s);
            let bottom = row_at(intr.cy + intr.fy * h_cam / s);
            for z in &mut col[top..bottom.max(top)] {
                if z.is_nan() {
                    *z = s as f32;
                }
            }
            if hit.height < h_cam && hit.s_out > s {
                let k = intr.fy * (h_cam - hit.height);
                let first = row_at(intr.cy + k / hit.s_out);
                let end = top.min(rows).max(first);
                for (v, z) in col.iter_mut().enumerate().take(end).skip(first) {
                    let dv = v as f64 - intr.cy;
                    if dv > 0.0 && z.is_nan() {
                        *z = (k / dv) as f32;
                    }
                }
            }
        }
        for (z, f) in col.iter_mut().zip(floor) {
            if z.is_nan() {
                *z = *f;
            }
        }
    }

    /// Floor depth per depth-image row (0 where the row is at or above the horizon).
    fn floor_depths(&self) -> Vec<f32> {
        let intr = self.config.depth;
        let h_cam = self.config.mount.height_m;
        (0..intr.height)
            .map(|v| {
                let dv = f64::from(v) - intr.cy;
                if dv > 0.0 {
                    (h_cam * intr.fy / dv) as f32
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Noise-free depth in metres of every pixel (0 = no return).
    pub fn depth_exact(&mut self, world: &World, pose: &Pose2) -> Vec<f64> {
        let intr = self.config.depth;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let mut out = vec![0.0; w * h];
        let max = self.config.max_range_m;
        self.for_each_column(world, pose, |u, col| {
            for (v, z) in col.iter().enumerate() {
                let z = f64::from(*z);
                out[v * w + u] = if z <= max { z } else { 0.0 };
            }
        });
        out
    }

    fn for_each_column(&mut self, world: &World, pose: &Pose2, mut f: impl FnMut(usize, &[f32])) {
        let intr = self.config.depth;
        let (o, fwd, left) = self.camera(pose);
        let h_cam = self.config.mount.height_m;
        let floor = self.floor_depths();
        let mut col = vec![0.0f32; intr.height as usize];
        for u in 0..intr.width as usize {
            let l = -(u as f64 - intr.cx) / intr.fx;
            self.cast(world, o, fwd + l * left);
            Self::depth_column(&self.hits, &intr, h_cam, &floor, &mut col);
            f(u, &col);
        }
    }

    /// A depth frame (u16 millimetres with noise and dropouts) at `pose`, stamped `stamp_s`.
    pub fn depth(
        &mut self,
        world: &World,
        pose: &Pose2,
        stamp_s: f64,
    ) -> anyhow::Result<DepthFrame> {
        let intr = self.config.depth;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let offset = self.rng.random_range(0..NOISE_TABLE);
        let k = self.config.noise_per_m2 as f32;
        let p = self.config.dropout as f32;
        let max = self.config.max_range_m as f32;
        let mut mm = vec![0u16; w * h];
        let normals = std::mem::take(&mut self.normals);
        let uniforms = std::mem::take(&mut self.uniforms);
        // Columns arrive one by one; a block of BLOCK columns is collected column-major and
        // written out row by row, so the row-major image is written a cache line at a time.
        const BLOCK: usize = 32;
        let mut block = vec![0u16; BLOCK * h];
        let flush = |mm: &mut [u16], block: &[u16], u0: usize, n: usize| {
            for v in 0..h {
                let row = &mut mm[v * w + u0..v * w + u0 + n];
                for (k, px) in row.iter_mut().enumerate() {
                    *px = block[k * h + v];
                }
            }
        };
        self.for_each_column(world, pose, |u, col| {
            // Noise drawn sequentially from the tables (column-major), cache-friendly.
            let base = offset + u * h;
            let out = &mut block[(u % BLOCK) * h..(u % BLOCK + 1) * h];
            for (v, (o, &z)) in out.iter_mut().zip(col).enumerate() {
                let j = (base + v) & (NOISE_TABLE - 1);
                *o = if z > 0.0 && z <= max && uniforms[j] >= p {
                    let noisy = z + k * z * z * normals[j];
                    // Saturating float-to-int cast: negative or NaN -> 0, large -> 65535.
                    (noisy * 1000.0 + 0.5) as u16
                } else {
                    0
                };
            }
            if u % BLOCK == BLOCK - 1 || u + 1 == w {
                let u0 = u - u % BLOCK;
                flush(&mut mm, &block, u0, u - u0 + 1);
            }
        });
        self.normals = normals;
        self.uniforms = uniforms;
        Ok(DepthFrame::new(mm, intr, self.config.mount, stamp_s)?)
    }

    /// An RGB image at `pose`: textured faces with Lambert shading, a checkered floor and a
    /// plain ceiling colour where nothing is hit.
    pub fn rgb(&mut self, world: &World, pose: &Pose2) -> RgbImage {
        let intr = self.config.rgb;
        let (o, f, left) = self.camera(pose);
        let h_cam = self.config.mount.height_m;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let mut data = vec![0u8; w * h * 3];
        let light = Vec2::new(
            self.config.light_azimuth_rad.cos(),
            self.config.light_azimuth_rad.sin(),
        );
        let brightness = self.config.brightness;
        for u in 0..w {
            let l = -(u as f64 - intr.cx) / intr.fx;
            let d = f + l * left;
            self.cast(world, o, d);
            for v in 0..h {
                let a = -(v as f64 - intr.cy) / intr.fy;
                let (color, shade) = match Self::surface(&self.hits, h_cam, a) {
                    Surface::Face { hit, h, .. } => {
                        let tex = texture_at(world, hit.what, hit.surface);
                        let lambert = 0.55 + 0.45 * hit.normal.dot(&light).abs();
                        (tex.color(hit.surface, h), lambert)
                    }
                    Surface::Top { what, s } => {
                        let p = o + s * d;
                        (texture_of(world, what).color(p.x, p.y), 1.0)
                    }
                    Surface::Floor { s } => {
                        let p = o + s * d;
                        let odd =
                            ((p.x / 0.5).floor() + (p.y / 0.5).floor()).rem_euclid(2.0) >= 1.0;
                        let c = if odd {
                            [120, 112, 100]
                        } else {
                            [165, 160, 150]
                        };
                        (c, (1.0 - 0.03 * s).max(0.6))
                    }
                    Surface::Sky => ([200, 205, 215], 1.0),
                };
                let px = &mut data[(v * w + u) * 3..(v * w + u) * 3 + 3];
                for (dst, c) in px.iter_mut().zip(color) {
                    *dst = (f64::from(c) * shade * brightness).clamp(0.0, 255.0) as u8;
                }
            }
        }
        RgbImage {
            width: intr.width,
            height: intr.height,
            data,
        }
    }
}

fn texture_of(world: &World, what: usize) -> Texture {
    texture_at(world, what, 0.0)
}

/// Obstacles have one texture; walls change texture every 1.5 m panel, so views along a wall
/// differ (landmarks for a learned policy).
fn texture_at(world: &World, what: usize, surface: f64) -> Texture {
    match world.obstacles.get(what) {
        Some(o) => o.texture,
        None => {
            let wall = usize::MAX - what;
            let panel = (surface / 1.5).floor().rem_euclid(64.0) as usize;
            let mut t = World::wall_texture(wall);
            t.base = Texture::for_index(7 + 3 * wall + 5 * panel + 13 * world.palette).base;
            t
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use semgeonav_core::geometry::back_project_pixel;

    #[test]
    fn bad_lighting_is_rejected_when_the_renderer_is_made() {
        for (brightness, azimuth) in [(f64::NAN, 0.0), (-0.1, 0.0), (1.0, f64::INFINITY)] {
            let cfg = RenderConfig {
                brightness,
                light_azimuth_rad: azimuth,
                ..RenderConfig::default()
            };
            assert!(Renderer::new(cfg, 0).is_err());
        }
        assert!(Renderer::new(RenderConfig::default(), 0).is_ok());
    }

    fn room(extra: &str) -> World {
        World::from_toml_str(
            &format!(
                "name = \"t\"\n[start]\nx = 0.0\ny = 0.0\n[goal]\nx = 5.0\ny = 0.0\n\
                 [bounds]\nmin = [-1.0, -3.0]\nmax = [6.0, 3.0]\n{extra}"
            ),
            "t",
        )
        .unwrap()
    }

    #[test]
    fn wall_at_known_distance_gives_that_depth_at_the_right_pixels() {
        let w = room("");
        let mut r = Renderer::new(RenderConfig::default(), 1).unwrap();
        let d = r.depth_exact(&w, &Pose2::new(0.0, 0.0, 0.0));
        // Depth is rendered in f32: 1e-5 m is far below the 1 mm quantization.
        // Camera at x = 0.3; far wall at x = 6: depth 5.7 m at the centre pixel.
        let c = d[240 * 640 + 320];
        assert!((c - 5.7).abs() < 1e-5, "{c}");
        // Column 0 looks left at l = 320/385: the ray meets the side wall y = 3 at
        // s = 3 / (320 / 385) = 3.609 < 5.7.
        let s = d[200 * 640];
        assert!((s - 3.0 * 385.0 / 320.0).abs() < 1e-5, "{s}");
        // Bottom row sees the floor at 0.38 * 385 / 239.
        let f = d[479 * 640 + 320];
        assert!((f - 0.38 * 385.0 / 239.0).abs() < 1e-5, "{f}");
    }

    #[test]
    fn obstacle_pixels_back_project_to_its_true_position() {
        let w = room(
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [2.5, 0.4]\nradius = 0.2\nheight = 0.5\n",
        );
        let cfg = RenderConfig::default();
        let mut r = Renderer::new(cfg.clone(), 1).unwrap();
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let frame = r.depth(&w, &pose, 0.0).unwrap();
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for v in (0..480).step_by(4) {
            for u in (0..640).step_by(2) {
                let mm = frame.at(u, v);
                if mm == 0 {
                    continue;
                }
                let p = back_project_pixel(
                    u as f64,
                    v as f64,
                    f64::from(mm) / 1000.0,
                    &cfg.depth,
                    &cfg.mount,
                );
                if p.height > 0.05 && p.height < 0.45 && p.x < 4.0 && p.y.abs() < 1.0 {
                    let dist = ((p.x - 2.5).powi(2) + (p.y - 0.4).powi(2)).sqrt();
                    worst = worst.max((dist - 0.2).abs());
                    n += 1;
                }
            }
        }
        assert!(n > 50, "{n}");
        assert!(worst < 0.04, "worst {worst}");
    }

    #[test]
    fn low_box_shows_its_top_and_rgb_has_texture() {
        let w = room(
            "[[obstacle]]\nkind = \"box\"\ncenter = [2.0, 0.0]\nsize = [1.0, 1.0]\nheight = 0.2\n",
        );
        let mut r = Renderer::new(RenderConfig::default(), 1).unwrap();
        let d = r.depth_exact(&w, &Pose2::new(0.0, 0.0, 0.0));
        // Row where the ray passes over the front face (x = 1.5) and lands on the top:
        // h = 0.38 - s (v - 240) / 385 = 0.2 at s in (1.2, 2.2).
        let v = 240 + (0.18 * 385.0 / 1.6) as usize;
        let s = d[v * 640 + 320];
        assert!(s > 1.2 && s < 2.2, "{s}");
        let img = r.rgb(&w, &Pose2::new(0.0, 0.0, 0.0));
        assert_eq!(img.data.len(), 160 * 120 * 3);
        let distinct: std::collections::HashSet<&[u8]> = img.data.chunks(3).collect();
        assert!(distinct.len() > 20);
    }

    #[test]
    fn noise_is_reproducible() {
        let w = room("");
        let pose = Pose2::new(0.5, 0.1, 0.2);
        let a = Renderer::new(RenderConfig::default(), 7)
            .unwrap()
            .depth(&w, &pose, 0.0)
            .unwrap();
        let b = Renderer::new(RenderConfig::default(), 7)
            .unwrap()
            .depth(&w, &pose, 0.0)
            .unwrap();
        let c = Renderer::new(RenderConfig::default(), 8)
            .unwrap()
            .depth(&w, &pose, 0.0)
            .unwrap();
        assert_eq!(a, b);
        assert_ne!(a.depth_mm(), c.depth_mm());
    }
}
