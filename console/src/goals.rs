//! Goal images: the picker's directory listing, decoding (PNG, JPEG), the checks and
//! scaling that make an image acceptable to the bridge, and the `goal_selection_t` built
//! from it.
//!
//! The bridge accepts a goal image of any size up to [`MAX_SIDE`] pixels a side whose
//! message fits `lcm.limits.goal_bytes` (default 4 MiB): the model centre-crops it to 4:3
//! and resizes it to its input size itself. An image larger than either limit is scaled
//! down here (area averaging, aspect ratio kept) and the picker says so; an image that
//! cannot be read says why. Files are decoded by the bridge's `image_codec`, up to
//! [`DECODE_LIMIT`] (checked on the file's header before decoding). Nothing here panics on a
//! bad file.
//!
//! Files are listed in natural order (`2.jpg` before `10.jpg`), so a route recorded by
//! `semgeonav-bridge record` (numbered frames) reads in driving order.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use semgeonav_bridge::convert::{MAX_SIDE, rgb_message};
use semgeonav_bridge::image_codec::{self, ImageError, SizeLimit};
use semgeonav_bridge::msgs::{GoalSelection, LcmMessage};
use semgeonav_core::image::RgbImage;
use thiserror::Error;

/// Largest image file the console decodes (before any scaling), pixels: 256 MiB as RGBA.
pub const DECODE_LIMIT: SizeLimit = SizeLimit::new(8192, 8192);

/// File extensions listed by the picker (compared case-insensitively).
pub const EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// Why a goal image cannot be used. [`GoalError::message`] is the text for the operator,
/// with the causes.
#[derive(Debug, Error)]
pub enum GoalError {
    /// The directory cannot be listed.
    #[error("cannot list {path}")]
    Directory {
        /// The directory.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The file cannot be read (the cause says why).
    #[error("{path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The file cannot be decoded (the cause says why).
    #[error("{path}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: ImageError,
    },
    /// The image cannot be made to fit the bridge's limits.
    #[error("{path}: {message}")]
    Limit {
        /// The file.
        path: PathBuf,
        /// What limit.
        message: String,
    },
}

impl GoalError {
    /// The error and its causes on one line, `: `-separated.
    pub fn message(&self) -> String {
        let mut text = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(e) = cause {
            text.push_str(": ");
            text.push_str(&e.to_string());
            cause = e.source();
        }
        text
    }
}

/// One file of the goal directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GoalEntry {
    /// Full path.
    pub path: PathBuf,
    /// File name, as shown and sent as the goal's name.
    pub name: String,
}

/// The image files of `dir`, in natural order of their names.
pub fn list_dir(dir: &Path) -> Result<Vec<GoalEntry>, GoalError> {
    let err = |source: std::io::Error| GoalError::Directory {
        path: dir.to_owned(),
        source,
    };
    let mut entries = Vec::new();
    for item in std::fs::read_dir(dir).map_err(err)? {
        let item = item.map_err(err)?;
        let path = item.path();
        let Some(ext) = path.extension().and_then(|e| e.to_str()) else {
            continue;
        };
        if !EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(ext)) || !path.is_file() {
            continue;
        }
        let name = item.file_name().to_string_lossy().into_owned();
        entries.push(GoalEntry { path, name });
    }
    entries.sort_by(|a, b| natural_cmp(&a.name, &b.name));
    Ok(entries)
}

/// Compares names with runs of digits compared as numbers: `"2.jpg" < "10.jpg"`.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (trim_zeros(&a[..da]), trim_zeros(&b[..db]));
                let order = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                if order != Ordering::Equal {
                    return order;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn trim_zeros(digits: &[u8]) -> &[u8] {
    let zeros = digits.iter().take_while(|c| **c == b'0').count();
    &digits[zeros.min(digits.len().saturating_sub(1))..]
}

/// A goal image ready to send.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalImage {
    /// The file's name.
    pub name: String,
    /// The image as it will be sent (RGB8).
    pub image: RgbImage,
    /// The size of the file's image, pixels (differs from `image` when it was scaled).
    pub source_size: (u32, u32),
}

impl GoalImage {
    /// True when the file's image was scaled down to fit the bridge's limits.
    pub fn scaled(&self) -> bool {
        self.source_size != (self.image.width, self.image.height)
    }

    /// The `goal_selection_t` for this image, from `source` (unsigned: the outbox signs it
    /// at every send).
    pub fn selection(&self, goal_id: i64, utime: i64, source: &str) -> GoalSelection {
        GoalSelection {
            utime,
            goal_id,
            name: self.name.clone(),
            image: rgb_message(&self.image, utime, 0),
            source: source.to_owned(),
            ..GoalSelection::default()
        }
    }
}

/// Reads `path` and makes it fit a `goal_selection_t` of at most `goal_bytes` bytes.
pub fn load(path: &Path, goal_bytes: usize, max_side: usize) -> Result<Arc<GoalImage>, GoalError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let image = decode(path)?;
    let source_size = (image.width, image.height);
    let image = fit(image, &name, goal_bytes, max_side).map_err(|message| GoalError::Limit {
        path: path.to_owned(),
        message,
    })?;
    Ok(Arc::new(GoalImage {
        name,
        image,
        source_size,
    }))
}

/// Decodes a PNG or JPEG file (by its content, not its name) to RGB8, at most
/// [`DECODE_LIMIT`].
pub fn decode(path: &Path) -> Result<RgbImage, GoalError> {
    let bytes = std::fs::read(path).map_err(|source| GoalError::Read {
        path: path.to_owned(),
        source,
    })?;
    image_codec::decode_rgb(&bytes, DECODE_LIMIT).map_err(|source| GoalError::Decode {
        path: path.to_owned(),
        source,
    })
}

/// The longest sender name a goal's size budget allows for, bytes.
const SOURCE_ALLOWANCE: usize = 255;

/// Bytes a `goal_selection_t` named `name` takes besides its pixels (with room for a sender
/// name of up to [`SOURCE_ALLOWANCE`] bytes).
fn overhead(name: &str) -> usize {
    let empty = GoalSelection {
        name: name.to_owned(),
        source: "s".repeat(SOURCE_ALLOWANCE),
        ..GoalSelection::default()
    };
    // Encoding an empty selection cannot fail but for a name too long for LCM.
    empty.encode().map_or(usize::MAX, |b| b.len())
}

/// `image`, scaled down (aspect ratio kept) if a side is longer than `max_side` (the bridge's
/// `lcm.limits.image_side`, at most [`MAX_SIDE`]) or its message would exceed `goal_bytes`.
pub fn fit(
    image: RgbImage,
    name: &str,
    goal_bytes: usize,
    max_side: usize,
) -> Result<RgbImage, String> {
    let (w, h) = (image.width as usize, image.height as usize);
    if w == 0 || h == 0 || image.data.len() != w * h * 3 {
        return Err(format!(
            "{w}x{h} image with {} bytes of pixels",
            image.data.len()
        ));
    }
    let budget = goal_bytes.saturating_sub(overhead(name));
    let max_pixels = budget / 3;
    let max_side = max_side.clamp(1, MAX_SIDE as usize);
    if w <= max_side && h <= max_side && w * h <= max_pixels {
        return Ok(image);
    }
    // The largest scale s <= 1 with both sides within max_side and w*h*s^2 within budget.
    let by_side = max_side as f64 / w.max(h) as f64;
    let by_bytes = (max_pixels as f64 / (w * h) as f64).sqrt();
    let s = by_side.min(by_bytes).min(1.0);
    let (mut nw, mut nh) = (
        ((w as f64 * s).floor() as usize).max(1),
        ((h as f64 * s).floor() as usize).max(1),
    );
    while nw * nh > max_pixels && (nw > 1 || nh > 1) {
        nw = (nw - 1).max(1);
        nh = (h * nw / w).max(1);
    }
    if nw * nh > max_pixels {
        return Err(format!(
            "lcm.limits.goal_bytes = {goal_bytes} leaves no room for pixels"
        ));
    }
    Ok(resize_area(&image, nw, nh))
}

/// Area-averaging downscale to `nw x nh`.
fn resize_area(image: &RgbImage, nw: usize, nh: usize) -> RgbImage {
    let (w, h) = (image.width as usize, image.height as usize);
    let mut data = Vec::with_capacity(nw * nh * 3);
    for oy in 0..nh {
        let (y0, y1) = span(oy, nh, h);
        for ox in 0..nw {
            let (x0, x1) = span(ox, nw, w);
            let mut sum = [0u64; 3];
            for y in y0..y1 {
                let row = &image.data[(y * w + x0) * 3..(y * w + x1) * 3];
                for p in row.chunks_exact(3) {
                    for (acc, v) in sum.iter_mut().zip(p) {
                        *acc += u64::from(*v);
                    }
                }
            }
            let n = ((y1 - y0) * (x1 - x0)).max(1) as u64;
            data.extend(sum.iter().map(|s| ((s + n / 2) / n) as u8));
        }
    }
    RgbImage {
        width: nw as u32,
        height: nh as u32,
        data,
    }
}

/// The source pixels `[lo, hi)` that output pixel `i` of `n` covers out of `len`.
fn span(i: usize, n: usize, len: usize) -> (usize, usize) {
    let lo = i * len / n;
    let hi = ((i + 1) * len / n).max(lo + 1).min(len);
    (lo, hi)
}

/// The mean colour of the source pixels under one preview pixel: the picker's half-block
/// rendering samples the image with this at every terminal cell half.
pub fn sample(image: &RgbImage, x0: f64, y0: f64, x1: f64, y1: f64) -> [u8; 3] {
    let (w, h) = (image.width as usize, image.height as usize);
    if w == 0 || h == 0 || image.data.len() != w * h * 3 {
        return [0, 0, 0];
    }
    let clamp = |v: f64, len: usize| (v.max(0.0) as usize).min(len - 1);
    let (xa, ya) = (clamp(x0, w), clamp(y0, h));
    let (xb, yb) = (
        clamp(x1.ceil() - 1.0, w).max(xa),
        clamp(y1.ceil() - 1.0, h).max(ya),
    );
    // A preview pixel covers few source pixels in practice; cap the work for huge images.
    let step_x = ((xb - xa) / 8).max(1);
    let step_y = ((yb - ya) / 8).max(1);
    let mut sum = [0u64; 3];
    let mut n = 0u64;
    for y in (ya..=yb).step_by(step_y) {
        for x in (xa..=xb).step_by(step_x) {
            let i = (y * w + x) * 3;
            for (acc, v) in sum.iter_mut().zip(&image.data[i..i + 3]) {
                *acc += u64::from(*v);
            }
            n += 1;
        }
    }
    let n = n.max(1);
    [(sum[0] / n) as u8, (sum[1] / n) as u8, (sum[2] / n) as u8]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "semgeonav-console-goals-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn gradient(w: u32, h: u32) -> Vec<u8> {
        (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| [x as u8, y as u8, 7]))
            .collect()
    }

    fn write_png(path: &Path, w: u32, h: u32, color: png::ColorType, data: &[u8]) {
        let file = std::fs::File::create(path).unwrap();
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
        enc.set_color(color);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(data).unwrap();
    }

    #[test]
    fn natural_order_reads_numbered_frames_in_sequence() {
        let mut names = vec![
            "10.jpg", "2.jpg", "1.jpg", "goal.png", "a02.png", "a1.png", "007.jpg",
        ];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            [
                "1.jpg", "2.jpg", "007.jpg", "10.jpg", "a1.png", "a02.png", "goal.png"
            ]
        );
    }

    #[test]
    fn listing_keeps_images_only() {
        let dir = scratch("list");
        for n in ["3.png", "12.JPG", "b.jpeg", "notes.txt", "c.PNG"] {
            std::fs::write(dir.join(n), b"x").unwrap();
        }
        std::fs::create_dir(dir.join("sub.png")).unwrap();
        let names: Vec<_> = list_dir(&dir)
            .unwrap()
            .into_iter()
            .map(|e| e.name)
            .collect();
        assert_eq!(names, ["3.png", "12.JPG", "b.jpeg", "c.PNG"]);
        let missing = list_dir(&dir.join("nope")).unwrap_err();
        assert!(missing.to_string().contains("nope"), "{missing}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_and_jpeg_decode_to_rgb() {
        let dir = scratch("decode");
        write_png(
            &dir.join("rgb.png"),
            4,
            3,
            png::ColorType::Rgb,
            &gradient(4, 3),
        );
        let img = decode(&dir.join("rgb.png")).unwrap();
        assert_eq!((img.width, img.height), (4, 3));
        assert_eq!(img.data, gradient(4, 3));

        write_png(
            &dir.join("grey.png"),
            2,
            1,
            png::ColorType::Grayscale,
            &[10, 200],
        );
        assert_eq!(
            decode(&dir.join("grey.png")).unwrap().data,
            [10, 10, 10, 200, 200, 200]
        );

        write_png(
            &dir.join("rgba.png"),
            1,
            1,
            png::ColorType::Rgba,
            &[1, 2, 3, 4],
        );
        assert_eq!(decode(&dir.join("rgba.png")).unwrap().data, [1, 2, 3]);

        let mut jpeg = Vec::new();
        let pixels: Vec<u8> = (0..16 * 8).flat_map(|_| [200u8, 40, 40]).collect();
        jpeg_encoder::Encoder::new(&mut jpeg, 95)
            .encode(&pixels, 16, 8, jpeg_encoder::ColorType::Rgb)
            .unwrap();
        std::fs::write(dir.join("red.jpg"), &jpeg).unwrap();
        let img = decode(&dir.join("red.jpg")).unwrap();
        assert_eq!((img.width, img.height, img.data.len()), (16, 8, 16 * 8 * 3));
        assert!(img.data[0] > 180 && img.data[1] < 70);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_files_say_why() {
        let dir = scratch("bad");
        std::fs::write(dir.join("text.png"), b"hello").unwrap();
        std::fs::write(dir.join("trunc.png"), b"\x89PNG\r\n\x1a\n\0\0").unwrap();
        std::fs::write(dir.join("trunc.jpg"), [0xFF, 0xD8, 0xFF]).unwrap();
        for (file, words) in [
            ("text.png", "not a PNG or JPEG"),
            ("trunc.png", "not a readable PNG"),
            ("trunc.jpg", "JPEG"),
            ("missing.png", "missing.png"),
        ] {
            let e = load(&dir.join(file), 4 << 20, MAX_SIDE as usize)
                .unwrap_err()
                .message();
            assert!(e.contains(words) && e.contains(file), "{file}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_image_above_the_decode_limit_is_refused_from_its_header() {
        let dir = scratch("limit");
        let wide = dir.join("wide.png");
        write_png(&wide, 9000, 1, png::ColorType::Grayscale, &[0; 9000]);
        let e = load(&wide, 4 << 20, MAX_SIDE as usize).unwrap_err();
        assert!(
            matches!(
                e,
                GoalError::Decode {
                    source: ImageError::Size { width: 9000, .. },
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.message()
                .ends_with("wide.png: image size 9000x1 is out of range (1..=8192 x 1..=8192)"),
            "{}",
            e.message()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_small_image_is_sent_as_it_is() {
        let img = RgbImage {
            width: 160,
            height: 120,
            data: gradient(160, 120),
        };
        let fitted = fit(img.clone(), "goal.png", 4 << 20, MAX_SIDE as usize).unwrap();
        assert_eq!(fitted, img);
    }

    #[test]
    fn a_large_image_is_scaled_to_fit_the_bridge_limit() {
        let img = RgbImage {
            width: 400,
            height: 300,
            data: gradient(400, 300),
        };
        let limit = 100_000;
        let fitted = fit(img, "big.png", limit, MAX_SIDE as usize).unwrap();
        assert!(fitted.width < 400 && fitted.height < 300);
        // The aspect ratio is kept within a pixel.
        let expected_h = fitted.width as f64 * 0.75;
        assert!(
            (fitted.height as f64 - expected_h).abs() <= 1.0,
            "{}x{}",
            fitted.width,
            fitted.height
        );
        let goal = GoalImage {
            name: "big.png".into(),
            image: fitted,
            source_size: (400, 300),
        };
        assert!(goal.scaled());
        let bytes = goal.selection(5, 1, "console@test").encode().unwrap();
        assert!(bytes.len() <= limit, "{} > {limit}", bytes.len());
        // The bridge's own checks accept it.
        let decoded = GoalSelection::decode(&bytes).unwrap();
        semgeonav_bridge::convert::rgb_image(&decoded.image, MAX_SIDE as usize).unwrap();

        let wide = RgbImage {
            width: 5000,
            height: 10,
            data: vec![0; 5000 * 10 * 3],
        };
        let fitted = fit(wide, "wide.png", 4 << 20, MAX_SIDE as usize).unwrap();
        assert_eq!(fitted.width, 4096);
        // The bridge's configured side limit.
        let wide = RgbImage {
            width: 5000,
            height: 10,
            data: vec![0; 5000 * 10 * 3],
        };
        assert_eq!(fit(wide, "wide.png", 4 << 20, 1280).unwrap().width, 1280);
        assert!(
            fit(
                RgbImage {
                    width: 2,
                    height: 2,
                    data: vec![0; 12]
                },
                "x.png",
                10,
                MAX_SIDE as usize
            )
            .unwrap_err()
            .contains("goal_bytes")
        );
    }

    #[test]
    fn area_averaging_keeps_flat_colours_and_averages_blocks() {
        let img = RgbImage {
            width: 2,
            height: 2,
            data: vec![0, 0, 0, 100, 100, 100, 200, 200, 200, 100, 100, 100],
        };
        let one = resize_area(&img, 1, 1);
        assert_eq!(one.data, [100, 100, 100]);
        assert_eq!(sample(&img, 0.0, 0.0, 2.0, 2.0), [100, 100, 100]);
        assert_eq!(sample(&img, 1.0, 0.0, 2.0, 1.0), [100, 100, 100]);
        assert_eq!(sample(&img, 0.0, 1.0, 1.0, 2.0), [200, 200, 200]);
    }
}
