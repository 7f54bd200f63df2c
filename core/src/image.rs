//! Plain image types shared by the robot side and the simulator: camera frames, goal images
//! and the nodes of a route all travel as [`RgbImage`].

/// An RGB image, row-major, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixels, RGB.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// An image of `width` x `height` pixels from its RGB bytes; `None` when the byte count
    /// is not `3 * width * height`.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        let expected = (width as usize)
            .checked_mul(height as usize)?
            .checked_mul(3)?;
        (data.len() == expected).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// The pixel at column `x`, row `y`, if it is inside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([
            *self.data.get(i)?,
            *self.data.get(i + 1)?,
            *self.data.get(i + 2)?,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_checks_the_byte_count_and_pixel_reads_rgb() {
        assert!(RgbImage::new(2, 2, vec![0; 11]).is_none());
        let img = RgbImage::new(2, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(img.pixel(1, 0), Some([4, 5, 6]));
        assert_eq!(img.pixel(2, 0), None);
    }
}
