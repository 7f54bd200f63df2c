//! PNG files for the CLI commands: one place for opening them, decoding them with
//! [`crate::image_codec`] and the error messages naming the file.

use std::path::Path;

use anyhow::{Context, Result};
use semgeonav_core::image::RgbImage;

use crate::image_codec::{self, Grey16Image, SizeLimit};

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot open {}", path.display()))
}

/// Reads the PNG `path` as RGB ([`image_codec::decode_png_rgb`]): any colour type, at most
/// `limit`.
pub fn read_png_rgb(path: &Path, limit: SizeLimit) -> Result<RgbImage> {
    image_codec::decode_png_rgb(&read(path)?, limit).with_context(|| path.display().to_string())
}

/// Reads the 16-bit grey PNG `path` ([`image_codec::decode_png_grey16`]), at most `limit`.
pub fn read_png_grey16(path: &Path, limit: SizeLimit) -> Result<Grey16Image> {
    image_codec::decode_png_grey16(&read(path)?, limit).with_context(|| path.display().to_string())
}

/// Writes an 8-bit RGB image (`data` row-major, 3 bytes per pixel) to `path` as PNG.
pub fn write_rgb_png(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("{}: cannot write the PNG header", path.display()))?;
    writer
        .write_image_data(data)
        .with_context(|| format!("{}: cannot write the PNG data", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("{}: cannot finish the PNG", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_rgb_png_reads_back_pixel_for_pixel() {
        let dir = std::env::temp_dir().join(format!("semgeonav-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rgb.png");
        let data: Vec<u8> = (0..4 * 3 * 3).map(|i| (i * 7) as u8).collect();
        write_rgb_png(&path, 4, 3, &data).unwrap();
        let back = read_png_rgb(&path, SizeLimit::new(4, 3)).unwrap();
        assert_eq!((back.width, back.height), (4, 3));
        assert_eq!(back.data, data);
        let e = read_png_rgb(&path, SizeLimit::new(3, 3)).unwrap_err();
        assert!(
            format!("{e:#}").contains("rgb.png: image size 4x3"),
            "{e:#}"
        );
        let e = read_png_grey16(&path, SizeLimit::new(4, 3)).unwrap_err();
        assert!(
            format!("{e:#}").contains("expected a 16-bit grayscale PNG"),
            "{e:#}"
        );
        let e = read_png_rgb(&dir.join("missing.png"), SizeLimit::new(4, 3)).unwrap_err();
        assert!(e.to_string().starts_with("cannot open"), "{e:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
