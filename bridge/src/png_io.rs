//! PNG decoding shared by the CLI commands: one place for opening, decoding and the error
//! messages naming the file.

use std::path::Path;

use anyhow::{Context, Result};

/// Decodes `path` with `transformations`; returns the frame info and its bytes.
pub fn decode_png(
    path: &Path,
    transformations: png::Transformations,
) -> Result<(png::OutputInfo, Vec<u8>)> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(transformations);
    let mut reader = decoder
        .read_info()
        .with_context(|| format!("{} is not a readable PNG", path.display()))?;
    let size = reader
        .output_buffer_size()
        .with_context(|| format!("{}: image too large", path.display()))?;
    let mut buf = vec![0u8; size];
    let info = reader
        .next_frame(&mut buf)
        .with_context(|| format!("{}: corrupt PNG data", path.display()))?;
    buf.truncate(info.buffer_size());
    Ok((info, buf))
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
        let (info, back) = decode_png(&path, png::Transformations::IDENTITY).unwrap();
        assert_eq!((info.width, info.height), (4, 3));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(back, data);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
