//! Image preprocessing for the NoMaD encoders and the observation context queue.
//!
//! As visualnav-transformer's `transform_images`:
//! 1. Centre crop to a 4:3 aspect ratio.
//! 2. Resize to the model size, for example 96 x 96 (width x height).
//! 3. Scale to [0, 1], normalize with the ImageNet mean and std, and lay out as CHW.
//!
//! The resize is the model's (`resize` in `model.toml`, [`Resize`]): upstream resizes with
//! Pillow's default filter, bicubic, whose support widens with the downscale factor
//! (antialiasing). [`Resize::PillowBicubic`] and [`Resize::PillowBilinear`] do the same with
//! `fast_image_resize`'s convolution (the same separable filters and 8-bit rounding as
//! Pillow), checked against Pillow itself at 640 x 480 and 160 x 120. [`Resize::Bilinear`]
//! samples 2 x 2 pixels around each output centre with no antialiasing; models trained on
//! it (the first simulator model) need it.

use std::collections::VecDeque;

use fast_image_resize as fir;
use serde::{Deserialize, Serialize};

use super::SemanticError;

/// How camera frames are resized to the model's input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Resize {
    /// Pillow's `Image.resize(size, Image.BICUBIC)` (its default; upstream's
    /// `transform_images`).
    #[default]
    PillowBicubic,
    /// Pillow's `Image.resize(size, Image.BILINEAR)` (torchvision's `TF.resize` on a PIL
    /// image, upstream's training loader).
    PillowBilinear,
    /// Bilinear sampling at pixel centres without antialiasing (PyTorch's
    /// `interpolate(mode="bilinear", antialias=False)`).
    Bilinear,
}

/// Aspect ratio (width / height) the image is cropped to before resizing.
pub const IMAGE_ASPECT_RATIO: f64 = 4.0 / 3.0;

/// Per-channel normalization.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalization {
    /// Channel means (RGB).
    pub mean: [f32; 3],
    /// Channel standard deviations (RGB).
    pub std: [f32; 3],
}

impl Default for Normalization {
    fn default() -> Self {
        Self {
            mean: [0.485, 0.456, 0.406],
            std: [0.229, 0.224, 0.225],
        }
    }
}

/// RGB8 (row-major, `width x height x 3`) -> normalized CHW f32 of `out_w x out_h`.
pub fn preprocess(
    rgb: &[u8],
    width: usize,
    height: usize,
    out_w: usize,
    out_h: usize,
    norm: &Normalization,
    resize: Resize,
) -> Result<Vec<f32>, SemanticError> {
    if width == 0 || height == 0 || rgb.len() != width * height * 3 {
        return Err(SemanticError::Shape(format!(
            "RGB buffer of {} bytes for a {width}x{height} image",
            rgb.len()
        )));
    }
    if out_w == 0 || out_h == 0 {
        return Err(SemanticError::Shape("model image size is zero".into()));
    }
    if norm.std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(SemanticError::NonFinite("normalization std"));
    }
    // Centre crop to 4:3.
    let (cw, ch) = if width as f64 / height as f64 > IMAGE_ASPECT_RATIO {
        (
            ((height as f64) * IMAGE_ASPECT_RATIO).round() as usize,
            height,
        )
    } else {
        (
            width,
            ((width as f64) / IMAGE_ASPECT_RATIO).round() as usize,
        )
    };
    let (cw, ch) = (cw.clamp(1, width), ch.clamp(1, height));
    let (x0, y0) = ((width - cw) / 2, (height - ch) / 2);
    let filter = match resize {
        Resize::PillowBicubic => fir::FilterType::CatmullRom,
        Resize::PillowBilinear => fir::FilterType::Bilinear,
        Resize::Bilinear => {
            return Ok(sample_bilinear(
                rgb,
                width,
                (x0, y0, cw, ch),
                out_w,
                out_h,
                norm,
            ));
        }
    };
    let resized = resize_u8(rgb, width, height, (x0, y0, cw, ch), out_w, out_h, filter)?;
    Ok(normalize_chw(&resized, out_w, out_h, norm))
}

/// `rgb` cropped to `(x0, y0, cw, ch)` and resized to `out_w x out_h` RGB8 with `filter`'s
/// convolution, as Pillow does.
pub fn resize_u8(
    rgb: &[u8],
    width: usize,
    height: usize,
    (x0, y0, cw, ch): (usize, usize, usize, usize),
    out_w: usize,
    out_h: usize,
    filter: fir::FilterType,
) -> Result<Vec<u8>, SemanticError> {
    let dim = |v: usize, what: &str| {
        u32::try_from(v).map_err(|_| SemanticError::Shape(format!("{what} {v} is too large")))
    };
    let src = fir::images::ImageRef::new(
        dim(width, "image width")?,
        dim(height, "image height")?,
        rgb,
        fir::PixelType::U8x3,
    )
    .map_err(|e| SemanticError::Shape(format!("camera image: {e}")))?;
    let mut dst = fir::images::Image::new(
        dim(out_w, "model width")?,
        dim(out_h, "model height")?,
        fir::PixelType::U8x3,
    );
    let options = fir::ResizeOptions::new()
        .resize_alg(fir::ResizeAlg::Convolution(filter))
        .crop(x0 as f64, y0 as f64, cw as f64, ch as f64);
    fir::Resizer::new()
        .resize(&src, &mut dst, &options)
        .map_err(|e| SemanticError::Shape(format!("resize: {e}")))?;
    Ok(dst.into_vec())
}

/// RGB8 HWC -> normalized CHW f32.
fn normalize_chw(rgb: &[u8], w: usize, h: usize, norm: &Normalization) -> Vec<f32> {
    let mut out = vec![0.0f32; 3 * w * h];
    for (i, px) in rgb.chunks_exact(3).enumerate() {
        for c in 0..3 {
            out[c * w * h + i] = (f32::from(px[c]) / 255.0 - norm.mean[c]) / norm.std[c];
        }
    }
    out
}

/// [`Resize::Bilinear`]: 2 x 2 samples around each output pixel's centre.
fn sample_bilinear(
    rgb: &[u8],
    width: usize,
    (x0, y0, cw, ch): (usize, usize, usize, usize),
    out_w: usize,
    out_h: usize,
    norm: &Normalization,
) -> Vec<f32> {
    let sx = cw as f64 / out_w as f64;
    let sy = ch as f64 / out_h as f64;
    let px = |x: usize, y: usize, c: usize| f64::from(rgb[((y0 + y) * width + x0 + x) * 3 + c]);
    let mut out = vec![0.0f32; 3 * out_w * out_h];
    for oy in 0..out_h {
        let fy = ((oy as f64 + 0.5) * sy - 0.5).clamp(0.0, (ch - 1) as f64);
        let (y_lo, ty) = (fy.floor() as usize, fy - fy.floor());
        let y_hi = (y_lo + 1).min(ch - 1);
        for ox in 0..out_w {
            let fx = ((ox as f64 + 0.5) * sx - 0.5).clamp(0.0, (cw - 1) as f64);
            let (x_lo, tx) = (fx.floor() as usize, fx - fx.floor());
            let x_hi = (x_lo + 1).min(cw - 1);
            for c in 0..3 {
                let top = px(x_lo, y_lo, c) * (1.0 - tx) + px(x_hi, y_lo, c) * tx;
                let bottom = px(x_lo, y_hi, c) * (1.0 - tx) + px(x_hi, y_hi, c) * tx;
                let v = (top * (1.0 - ty) + bottom * ty) / 255.0;
                out[c * out_w * out_h + oy * out_w + ox] =
                    ((v as f32) - norm.mean[c]) / norm.std[c];
            }
        }
    }
    out
}

/// The last P + 1 observation frames, each frame kept every `spacing` pushes, oldest
/// first: the encoder input `[3 (P + 1), H, W]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContextQueue {
    frames: VecDeque<Vec<f32>>,
    size: usize,
    spacing: usize,
    pushes: usize,
}

impl ContextQueue {
    /// A queue for `context_size` past frames plus the current one.
    pub fn new(context_size: usize, spacing: usize) -> Self {
        Self {
            frames: VecDeque::with_capacity(context_size + 1),
            size: context_size + 1,
            spacing: spacing.max(1),
            pushes: 0,
        }
    }

    /// Offers a preprocessed frame; it is kept when it falls on the spacing.
    pub fn push(&mut self, frame: Vec<f32>) {
        if self.pushes.is_multiple_of(self.spacing) {
            if self.frames.len() == self.size {
                self.frames.pop_front();
            }
            self.frames.push_back(frame);
        }
        self.pushes += 1;
    }

    /// Offers the current frame and returns the stacked context ([`Self::stacked`]); until
    /// the queue is full, this first frame stands in for the missing past.
    pub fn push_current(&mut self, frame: Vec<f32>) -> Vec<f32> {
        while !self.is_full() {
            self.push(frame.clone());
        }
        self.push(frame);
        self.frames.iter().flat_map(|f| f.iter().copied()).collect()
    }

    /// Whether P + 1 frames are queued.
    pub fn is_full(&self) -> bool {
        self.frames.len() == self.size
    }

    /// Forgets every frame.
    pub fn clear(&mut self) {
        self.frames.clear();
        self.pushes = 0;
    }

    /// The frames stacked on the channel axis, oldest first; `None` until full.
    pub fn stacked(&self) -> Option<Vec<f32>> {
        self.is_full()
            .then(|| self.frames.iter().flat_map(|f| f.iter().copied()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_image_normalizes_to_known_values() {
        // Grey 128 everywhere: (128 / 255 - mean) / std per channel.
        let img = vec![128u8; 160 * 120 * 3];
        let n = Normalization::default();
        let out = preprocess(&img, 160, 120, 96, 96, &n, Resize::PillowBicubic).unwrap();
        assert_eq!(out.len(), 3 * 96 * 96);
        for c in 0..3 {
            let want = (128.0 / 255.0 - n.mean[c]) / n.std[c];
            assert!((out[c * 96 * 96 + 500] - want).abs() < 1e-5);
        }
    }

    #[test]
    fn crop_and_channel_layout() {
        // 8x3 image (wider than 4:3): cropped to the centre 4x3. Red = column index.
        let mut img = vec![0u8; 8 * 3 * 3];
        for y in 0..3 {
            for x in 0..8 {
                img[(y * 8 + x) * 3] = (x * 10) as u8;
                img[(y * 8 + x) * 3 + 2] = 200;
            }
        }
        let n = Normalization {
            mean: [0.0; 3],
            std: [1.0; 3],
        };
        let out = preprocess(&img, 8, 3, 4, 3, &n, Resize::Bilinear).unwrap();
        // Crop columns 2..6: red 20, 30, 40, 50; blue channel is the third plane.
        for (i, want) in [20.0, 30.0, 40.0, 50.0].iter().enumerate() {
            assert!((out[i] - want / 255.0).abs() < 1e-6, "{:?}", &out[..4]);
        }
        assert!((out[2 * 12] - 200.0 / 255.0).abs() < 1e-6);
        assert!(preprocess(&img, 8, 4, 4, 3, &n, Resize::Bilinear).is_err());
        assert!(preprocess(&img, 8, 4, 4, 3, &n, Resize::PillowBicubic).is_err());
        // A 1:1 resize of the crop is the crop itself with either filter.
        for r in [Resize::PillowBicubic, Resize::PillowBilinear] {
            let same = preprocess(&img, 8, 3, 4, 3, &n, r).unwrap();
            assert!(
                (same[1] - 30.0 / 255.0).abs() < 1e-6,
                "{r:?}: {:?}",
                &same[..4]
            );
        }
    }

    #[test]
    fn context_queue_keeps_spaced_frames_oldest_first() {
        let mut q = ContextQueue::new(2, 2);
        for i in 0..7 {
            q.push(vec![i as f32]);
        }
        // Kept pushes 0, 2, 4, 6 -> the last three: 2, 4, 6.
        assert_eq!(q.stacked(), Some(vec![2.0, 4.0, 6.0]));
        q.clear();
        assert_eq!(q.stacked(), None);
        // The first frame stands in for the missing past (pushes 0-5, kept 0, 2, 4, then
        // itself once more at 5, dropped); later ones are kept on the spacing (6 kept, 7 not).
        assert_eq!(q.push_current(vec![9.0]), vec![9.0, 9.0, 9.0]);
        assert_eq!(q.push_current(vec![10.0]), vec![9.0, 9.0, 10.0]);
        assert_eq!(q.push_current(vec![11.0]), vec![9.0, 9.0, 10.0]);
    }
}
