//! ROS 2 messages to the bridge's inputs, with the checks a real driver's stream needs:
//! encodings the planner and the model can use, sizes that agree with `step` and the
//! payload, camera info that matches the depth image, finite odometry. What fails here is
//! counted as malformed on its stream and never planned on.
//!
//! | message | becomes |
//! |---|---|
//! | `Image` `16UC1` / `mono16` (mm), `32FC1` (m, NaN / inf / <= 0 invalid) + `CameraInfo` | [`DepthFrame`] in millimetres (0 = no depth), intrinsics from K |
//! | `Image` `rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`, `yuv422_yuy2` | RGB8 [`msgs::RgbImage`] |
//! | `CompressedImage` JPEG | [`msgs::RgbImage`] JPEG (decoded by the semantic loop, only the frame it uses) |
//! | `CompressedImage` PNG | RGB8 [`msgs::RgbImage`] (decoded here) |
//! | `Odometry` | [`Pose2`] (x, y, yaw of the quaternion) |

use semgeonav_core::geometry::{CameraMount, DepthFrame, Intrinsics, Pose2};

use super::msg::{CameraInfo, CompressedImage, Image, Odometry};
use crate::convert::{InputError, check_side, checked_pose};
use crate::image_codec::{self, SizeLimit};
use crate::msgs;

/// Bytes per pixel of a supported colour encoding.
fn colour_bpp(encoding: &str) -> Option<usize> {
    Some(match encoding {
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" => 4,
        "mono8" | "8UC1" => 1,
        "yuv422_yuy2" => 2,
        _ => return None,
    })
}

/// The colour encodings [`rgb_message`] reads.
pub const COLOUR_ENCODINGS: [&str; 6] = ["rgb8", "bgr8", "rgba8", "bgra8", "mono8", "yuv422_yuy2"];

/// Width and height within `max_side`, as `i32` for the error messages.
fn size(width: u32, height: u32, max_side: usize) -> Result<(usize, usize), InputError> {
    let w = i32::try_from(width).unwrap_or(i32::MAX);
    let h = i32::try_from(height).unwrap_or(i32::MAX);
    check_side(w, h, max_side)
}

/// The rows of `img` (`bpp` bytes a pixel) without `step`'s padding, after checking that
/// `step` and the payload agree with the size.
fn rows<'a>(
    img: &Image<'a>,
    bpp: usize,
    w: usize,
    h: usize,
    what: &'static str,
) -> Result<impl Iterator<Item = &'a [u8]>, InputError> {
    let row = w * bpp;
    let step = img.step as usize;
    let (wi, hi) = (img.width as i32, img.height as i32);
    if step < row {
        return Err(InputError::Invalid(format!(
            "{what}: step {step} is less than width {w} x {bpp} bytes"
        )));
    }
    let expected = step * h;
    if img.data.len() != expected {
        return Err(InputError::Payload {
            what,
            width: wi,
            height: hi,
            expected,
            got: img.data.len(),
        });
    }
    let data = img.data;
    Ok(data.chunks_exact(step).map(move |r| &r[..row]))
}

/// A depth image with its camera's info as a planner frame: millimetres as `u16`, 0 where
/// there is no depth; intrinsics from K, `mount` from the configuration.
///
/// # Errors
/// [`InputError`] for another encoding, sizes that disagree (the image's, `step`, the
/// payload, the camera info's), binning or a region of interest (not applied here), and
/// intrinsics the planner refuses.
pub fn depth_frame(
    img: &Image<'_>,
    info: &CameraInfo,
    mount: &CameraMount,
    max_side: usize,
) -> Result<DepthFrame, InputError> {
    let (w, h) = size(img.width, img.height, max_side)?;
    if (info.width, info.height) != (img.width, img.height) {
        return Err(InputError::Invalid(format!(
            "depth image is {}x{} but its camera info is {}x{}",
            img.width, img.height, info.width, info.height
        )));
    }
    if info.binning_x > 1 || info.binning_y > 1 || info.roi.width != 0 || info.roi.height != 0 {
        return Err(InputError::Invalid(format!(
            "camera info with binning {}x{} or a region of interest {}x{}: not supported \
             (publish the full-resolution depth image)",
            info.binning_x, info.binning_y, info.roi.width, info.roi.height
        )));
    }
    let big = img.is_bigendian != 0;
    // Zeroed at allocation (the pages come zeroed from the system: no pass of its own), then
    // each row written in place.
    let mut depth = vec![0u16; w * h];
    match img.encoding.as_str() {
        "16UC1" | "mono16" => {
            for (row, out) in rows(img, 2, w, h, "depth")?.zip(depth.chunks_exact_mut(w)) {
                let px = row.chunks_exact(2).map(|b| [b[0], b[1]]);
                if big {
                    for (o, b) in out.iter_mut().zip(px) {
                        *o = u16::from_be_bytes(b);
                    }
                } else {
                    for (o, b) in out.iter_mut().zip(px) {
                        *o = u16::from_le_bytes(b);
                    }
                }
            }
        }
        "32FC1" => float_depth(rows(img, 4, w, h, "depth")?, &mut depth, w, big),
        other => {
            return Err(InputError::Encoding(format!(
                "depth encoding {other:?} is not supported (16UC1 millimetres, 32FC1 metres)"
            )));
        }
    }
    let k = &info.k;
    let intrinsics = Intrinsics {
        width: img.width,
        height: img.height,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
    };
    DepthFrame::new(
        depth,
        intrinsics,
        *mount,
        img.header.stamp.utime() as f64 * 1e-6,
    )
    .map_err(|e| InputError::Invalid(e.to_string()))
}

/// `32FC1` rows into `depth`, `w` pixels a row: with AVX2 where the processor has it (eight
/// pixels an instruction, checked at run time), else the baseline vectors (SSE2 on x86-64,
/// NEON on aarch64). One code, compiled twice.
fn float_depth<'a>(rows: impl Iterator<Item = &'a [u8]>, depth: &mut [u16], w: usize, big: bool) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[allow(unsafe_code)]
        // SAFETY: the processor has AVX2 (checked just above), the one requirement of a
        // `target_feature(enable = "avx2")` function.
        unsafe {
            float_depth_avx2(rows, depth, w, big);
        }
        return;
    }
    float_depth_rows(rows, depth, w, big);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn float_depth_avx2<'a>(
    rows: impl Iterator<Item = &'a [u8]>,
    depth: &mut [u16],
    w: usize,
    big: bool,
) {
    float_depth_rows(rows, depth, w, big);
}

/// One loop per byte order, so the per-pixel work is a load and a branch-free conversion
/// the compiler vectorizes.
#[inline(always)]
fn float_depth_rows<'a>(
    rows: impl Iterator<Item = &'a [u8]>,
    depth: &mut [u16],
    w: usize,
    big: bool,
) {
    for (row, out) in rows.zip(depth.chunks_exact_mut(w)) {
        let px = row.chunks_exact(4).map(|b| [b[0], b[1], b[2], b[3]]);
        if big {
            for (o, b) in out.iter_mut().zip(px) {
                *o = metres_to_mm(f32::from_be_bytes(b));
            }
        } else {
            for (o, b) in out.iter_mut().zip(px) {
                *o = metres_to_mm(f32::from_le_bytes(b));
            }
        }
    }
}

/// Metres as the nearest millimetre in single precision, ties to even: what OpenCV's
/// `convertTo(CV_16U, 1000.0)` computes (`saturate_cast<ushort>(m * 1000.0f)`), the usual
/// way ROS code turns a `32FC1` image into `16UC1`. NaN, infinities and non-positive values
/// (no return, REP 117's too far and too near included) are 0; anything beyond the `u16`
/// range saturates.
///
/// Written for the vectorizer: the comparisons are selects that become min / max, and the
/// rounding adds 2^23, after which the integer part fills the low mantissa bits (the
/// hardware rounds to nearest, ties to even), instead of a saturating float-to-integer cast,
/// which stays scalar.
#[inline(always)]
fn metres_to_mm(m: f32) -> u16 {
    const SHIFT: f32 = 8_388_608.0; // 2^23
    let mm = m * 1000.0;
    let mm = if mm > 0.0 { mm } else { 0.0 }; // also NaN
    let mm = if mm < 65_535.0 { mm } else { 65_535.0 };
    let mm = if m == f32::INFINITY { 0.0 } else { mm };
    // `mm + 2^23` lies in [2^23, 2^23 + 2^16): its mantissa bits are the rounded integer.
    ((mm + SHIFT).to_bits() - SHIFT.to_bits()) as u16
}

/// A raw colour image as an RGB8 message (alpha dropped, BGR swapped, grey replicated,
/// YUYV converted with BT.601 coefficients).
///
/// # Errors
/// [`InputError`] for another encoding, or sizes that disagree.
pub fn rgb_message(
    img: &Image<'_>,
    max_side: usize,
    seq: i64,
) -> Result<msgs::RgbImage, InputError> {
    let (w, h) = size(img.width, img.height, max_side)?;
    let Some(bpp) = colour_bpp(&img.encoding) else {
        return Err(InputError::Encoding(format!(
            "colour encoding {:?} is not supported ({})",
            img.encoding,
            COLOUR_ENCODINGS.join(", ")
        )));
    };
    if img.encoding == "yuv422_yuy2" && w % 2 != 0 {
        return Err(InputError::Invalid(format!(
            "yuv422_yuy2 needs an even width, got {w}"
        )));
    }
    let mut out = Vec::with_capacity(w * h * 3);
    for row in rows(img, bpp, w, h, "rgb")? {
        match img.encoding.as_str() {
            "rgb8" => out.extend_from_slice(row),
            "bgr8" => row
                .chunks_exact(3)
                .for_each(|p| out.extend_from_slice(&[p[2], p[1], p[0]])),
            "rgba8" => row
                .chunks_exact(4)
                .for_each(|p| out.extend_from_slice(&p[..3])),
            "bgra8" => row
                .chunks_exact(4)
                .for_each(|p| out.extend_from_slice(&[p[2], p[1], p[0]])),
            "yuv422_yuy2" => row.chunks_exact(4).for_each(|p| {
                out.extend_from_slice(&yuv_to_rgb(p[0], p[1], p[3]));
                out.extend_from_slice(&yuv_to_rgb(p[2], p[1], p[3]));
            }),
            // mono8 / 8UC1
            _ => row
                .iter()
                .for_each(|g| out.extend_from_slice(&[*g, *g, *g])),
        }
    }
    Ok(msgs::RgbImage {
        utime: img.header.stamp.utime(),
        seq,
        width: w as i32,
        height: h as i32,
        encoding: msgs::RgbImage::ENCODING_RGB8,
        data: out,
    })
}

/// BT.601 limited-range YCbCr to RGB.
fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = f32::from(y) - 16.0;
    let d = f32::from(u) - 128.0;
    let e = f32::from(v) - 128.0;
    let clamp = |x: f32| x.round().clamp(0.0, 255.0) as u8;
    [
        clamp(1.164 * c + 1.596 * e),
        clamp(1.164 * c - 0.392 * d - 0.813 * e),
        clamp(1.164 * c + 2.017 * d),
    ]
}

/// A compressed colour image: a JPEG is passed on as it is (its size read from its header),
/// a PNG is decoded to RGB8; told apart by their first bytes, whatever `format` says.
///
/// # Errors
/// [`InputError`] for another format, an unreadable header, or a side beyond `max_side`.
pub fn compressed_rgb_message(
    img: &CompressedImage<'_>,
    max_side: usize,
    seq: i64,
) -> Result<msgs::RgbImage, InputError> {
    let limit = SizeLimit::new(max_side as u32, max_side as u32);
    let utime = img.header.stamp.utime();
    if img.data.starts_with(&[0xFF, 0xD8]) {
        let (w, h) = image_codec::jpeg_size(img.data)?;
        size(w, h, max_side)?;
        return Ok(msgs::RgbImage {
            utime,
            seq,
            width: w as i32,
            height: h as i32,
            encoding: msgs::RgbImage::ENCODING_JPEG,
            data: img.data.to_vec(),
        });
    }
    if img.data.starts_with(b"\x89PNG") {
        let rgb = image_codec::decode_png_rgb(img.data, limit)?;
        return Ok(msgs::RgbImage {
            utime,
            seq,
            width: rgb.width as i32,
            height: rgb.height as i32,
            encoding: msgs::RgbImage::ENCODING_RGB8,
            data: rgb.data,
        });
    }
    Err(InputError::Encoding(format!(
        "compressed image (format {:?}) is neither JPEG nor PNG",
        img.format
    )))
}

/// The odometry pose: position x, y and the quaternion's yaw; every pose and twist value
/// must be finite.
///
/// # Errors
/// [`InputError::Invalid`] for a non-finite value or a quaternion far from unit length.
pub fn odometry_pose(o: &Odometry) -> Result<Pose2, InputError> {
    let q = &o.orientation;
    let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(0.9..=1.1).contains(&norm) {
        return Err(InputError::Invalid(format!(
            "odometry orientation is not a unit quaternion (norm {norm})"
        )));
    }
    checked_pose(
        [o.position.x, o.position.y, o.yaw()],
        [o.linear.x, o.linear.y, o.angular.z],
    )
}

/// An odometry message as the `robot_state_t` it stands for (field logs): its stamp, pose,
/// and twist (in the child frame, the body).
pub fn odometry_state(o: &Odometry) -> msgs::RobotState {
    msgs::RobotState {
        utime: o.header.stamp.utime(),
        x: o.position.x,
        y: o.position.y,
        yaw: o.yaw(),
        vx: o.linear.x,
        vy: o.linear.y,
        yaw_rate: o.angular.z,
        mode: 0,
        error_code: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::msg::{Header, Time, Vector3, yaw_quaternion};
    use super::*;

    fn info(w: u32, h: u32) -> CameraInfo {
        CameraInfo {
            width: w,
            height: h,
            k: [100.0, 0.0, 1.5, 0.0, 101.0, 0.5, 0.0, 0.0, 1.0],
            ..CameraInfo::default()
        }
    }

    fn mount() -> CameraMount {
        CameraMount {
            forward_m: 0.3,
            lateral_m: 0.0,
            height_m: 0.4,
            pitch_rad: 0.0,
        }
    }

    fn image<'a>(encoding: &str, w: u32, h: u32, step: u32, data: &'a [u8]) -> Image<'a> {
        Image {
            header: Header {
                stamp: Time {
                    sec: 10,
                    nanosec: 500_000_000,
                },
                frame_id: "cam".into(),
            },
            height: h,
            width: w,
            encoding: encoding.into(),
            is_bigendian: 0,
            step,
            data,
        }
    }

    #[test]
    fn depth_in_millimetres_with_row_padding_and_either_byte_order() {
        // 3 x 2, step 8 (2 bytes of padding a row).
        let mut data = Vec::new();
        for row in [[1000u16, 0, 65535], [1, 2, 3]] {
            for v in row {
                data.extend_from_slice(&v.to_le_bytes());
            }
            data.extend_from_slice(&[0xAA, 0xBB]);
        }
        let f = depth_frame(&image("16UC1", 3, 2, 8, &data), &info(3, 2), &mount(), 64).unwrap();
        assert_eq!(f.depth_mm(), &[1000, 0, 65535, 1, 2, 3]);
        assert_eq!(f.intrinsics().fx, 100.0);
        assert_eq!(f.intrinsics().fy, 101.0);
        assert_eq!(f.intrinsics().cx, 1.5);
        assert_eq!(f.intrinsics().cy, 0.5);
        assert_eq!(f.stamp_s(), 10.5);
        let be: Vec<u8> = [0x03e8u16, 7]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let mut img = image("16UC1", 2, 1, 4, &be);
        img.is_bigendian = 1;
        let f = depth_frame(&img, &info(2, 1), &mount(), 64).unwrap();
        assert_eq!(f.depth_mm(), &[1000, 7]);
    }

    #[test]
    fn float_depth_in_metres_marks_nan_and_zero_as_no_depth() {
        let m = [1.2345f32, f32::NAN, 0.0, -1.0, f32::INFINITY, 70.0];
        let data: Vec<u8> = m.iter().flat_map(|v| v.to_le_bytes()).collect();
        let f = depth_frame(&image("32FC1", 6, 1, 24, &data), &info(6, 1), &mount(), 64).unwrap();
        assert_eq!(f.depth_mm(), &[1234, 0, 0, 0, 0, 65535]);
    }

    #[test]
    fn float_depth_converts_to_the_nearest_millimetre_as_opencv_does() {
        // OpenCV's convertTo(CV_16U, 1000.0): `saturate_cast<ushort>(m * 1000.0f)`, rounded
        // to nearest with ties to even, with what this bridge decides itself (NaN, infinities
        // and non-positive values are no depth) made explicit.
        let reference = |m: f32| -> u16 {
            if !m.is_finite() || m <= 0.0 {
                return 0;
            }
            let mm = (m * 1000.0f32).round_ties_even();
            if mm >= 65_535.0 { u16::MAX } else { mm as u16 }
        };
        let mut values = Vec::new();
        // A spread over every positive float, negatives and NaNs included by the sign bit.
        let mut bits = 0u32;
        while let Some(next) = bits.checked_add(4_099) {
            values.extend([f32::from_bits(bits), -f32::from_bits(bits)]);
            bits = next;
        }
        // Every half millimetre, where rounding decides, and its neighbours.
        for k in 0..=65_536u32 {
            let m = (k as f32 + 0.5) / 1000.0;
            values.extend([m, m.next_up(), m.next_down()]);
        }
        values.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            f32::MAX,
            65.5345,
            65.5355,
        ]);
        assert!(values.len() > 1_000_000);
        for &x in &values {
            assert_eq!(
                metres_to_mm(x),
                reference(x),
                "{x:e} m ({:#x})",
                x.to_bits()
            );
        }
        // The same through whole rows, as frames are converted (with AVX2 where this
        // processor has it) and through the baseline loop, in both byte orders.
        let w = 1000;
        values.resize(values.len().div_ceil(w) * w, 1.0);
        let want: Vec<u16> = values.iter().map(|&x| reference(x)).collect();
        for big in [false, true] {
            let bytes: Vec<u8> = values
                .iter()
                .flat_map(|v| {
                    if big {
                        v.to_be_bytes()
                    } else {
                        v.to_le_bytes()
                    }
                })
                .collect();
            for dispatch in [true, false] {
                let mut got = vec![0u16; values.len()];
                let rows = bytes.chunks_exact(4 * w);
                if dispatch {
                    float_depth(rows, &mut got, w, big);
                } else {
                    float_depth_rows(rows, &mut got, w, big);
                }
                let bad = got.iter().zip(&want).position(|(g, r)| g != r);
                assert_eq!(bad, None, "big-endian {big}, dispatched {dispatch}");
            }
        }
        // By hand (numpy: np.rint(np.float32(m) * np.float32(1000))): 1.2345 m times 1000
        // rounds to 1234.5 in single precision, a tie, to the even 1234; 0.0625 m is 62.5 mm
        // exactly (62), 0.1875 m 187.5 mm (188); 0.0635 m gives 63.500004 (64); 0.0004 m is 0.
        assert_eq!(metres_to_mm(1.2345), 1234);
        assert_eq!(metres_to_mm(0.0625), 62);
        assert_eq!(metres_to_mm(0.0635), 64);
        assert_eq!(metres_to_mm(0.1875), 188);
        assert_eq!(metres_to_mm(0.0004), 0);
        assert_eq!(metres_to_mm(2.0), 2000);
    }

    #[test]
    fn depth_that_disagrees_with_itself_or_its_camera_info_is_refused() {
        let data = [0u8; 12];
        let bad = [
            (image("16UC1", 3, 2, 6, &data[..10]), info(3, 2), "bytes"),
            (image("16UC1", 3, 2, 4, &data[..8]), info(3, 2), "step"),
            (image("16UC1", 3, 2, 6, &data), info(4, 2), "camera info"),
            (image("mono8", 3, 2, 6, &data), info(3, 2), "not supported"),
            (
                image("16UC1", 0, 2, 6, &data[..0]),
                info(0, 2),
                "out of range",
            ),
        ];
        for (img, info, want) in bad {
            let err = depth_frame(&img, &info, &mount(), 64).unwrap_err();
            assert!(err.to_string().contains(want), "{err} (wanted {want})");
        }
        let mut binned = info(3, 2);
        binned.binning_x = 2;
        assert!(depth_frame(&image("16UC1", 3, 2, 6, &data), &binned, &mount(), 64).is_err());
        // Too large for the configured side limit.
        assert!(depth_frame(&image("16UC1", 3, 2, 6, &data), &info(3, 2), &mount(), 2).is_err());
    }

    #[test]
    fn every_colour_encoding_becomes_rgb8() {
        let px = |enc: &str, data: &[u8]| {
            let bpp = colour_bpp(enc).unwrap() as u32;
            let w = if enc == "yuv422_yuy2" { 2 } else { 1 };
            rgb_message(&image(enc, w, 1, w * bpp, data), 64, 3)
                .unwrap()
                .data
        };
        assert_eq!(px("rgb8", &[1, 2, 3]), [1, 2, 3]);
        assert_eq!(px("bgr8", &[1, 2, 3]), [3, 2, 1]);
        assert_eq!(px("rgba8", &[1, 2, 3, 4]), [1, 2, 3]);
        assert_eq!(px("bgra8", &[1, 2, 3, 4]), [3, 2, 1]);
        assert_eq!(px("mono8", &[9]), [9, 9, 9]);
        // Y0 U Y1 V: black (16) and white (235) with neutral chroma.
        assert_eq!(
            px("yuv422_yuy2", &[16, 128, 235, 128]),
            [0, 0, 0, 255, 255, 255]
        );
        let m = rgb_message(&image("rgb8", 1, 1, 3, &[1, 2, 3]), 64, 3).unwrap();
        assert_eq!((m.width, m.height, m.seq, m.utime), (1, 1, 3, 10_500_000));
        assert_eq!(m.encoding, msgs::RgbImage::ENCODING_RGB8);
        for (enc, data) in [("rgb16", &[0u8; 6][..]), ("bayer_rggb8", &[0u8; 1][..])] {
            let err = rgb_message(&image(enc, 1, 1, 6, data), 64, 0).unwrap_err();
            assert!(err.to_string().contains("not supported"), "{err}");
        }
        assert!(rgb_message(&image("rgb8", 2, 1, 6, &[0; 5]), 64, 0).is_err());
    }

    #[test]
    fn compressed_images_by_their_magic() {
        let mut jpeg = Vec::new();
        jpeg_encoder::Encoder::new(&mut jpeg, 90)
            .encode(&[128; 24], 4, 2, jpeg_encoder::ColorType::Rgb)
            .unwrap();
        let c = CompressedImage {
            header: Header::default(),
            format: "rgb8; jpeg compressed bgr8".into(),
            data: &jpeg,
        };
        let m = compressed_rgb_message(&c, 64, 1).unwrap();
        assert_eq!((m.width, m.height), (4, 2));
        assert_eq!(m.encoding, msgs::RgbImage::ENCODING_JPEG);
        assert!(compressed_rgb_message(&c, 3, 1).is_err(), "side limit");
        let junk = CompressedImage {
            data: b"GIF89a",
            ..c.clone()
        };
        assert!(compressed_rgb_message(&junk, 64, 1).is_err());
    }

    #[test]
    fn odometry_gives_the_yaw_and_refuses_nan() {
        let mut o = Odometry {
            position: Vector3 {
                x: 1.0,
                y: -2.0,
                z: 0.0,
            },
            orientation: yaw_quaternion(-1.0),
            ..Odometry::default()
        };
        let p = odometry_pose(&o).unwrap();
        assert_eq!((p.x, p.y), (1.0, -2.0));
        assert!((p.yaw + 1.0).abs() < 1e-12);
        o.linear.x = f64::NAN;
        assert!(odometry_pose(&o).is_err());
        o.linear.x = 0.0;
        o.position.y = f64::INFINITY;
        assert!(odometry_pose(&o).is_err());
        o.position.y = 0.0;
        o.orientation.w = 0.0;
        o.orientation.z = 0.0;
        assert!(odometry_pose(&o).is_err(), "zero quaternion");
    }
}
