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
