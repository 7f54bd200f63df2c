//! The visualnav-transformer dataset format, written from Rust.
//!
//! A dataset is a folder of trajectories. Each trajectory folder holds its frames as
//! `0.jpg .. T-1.jpg` and `traj_data.pkl`, a pickled dict `{"position": float64 [T, 2],
//! "yaw": float64 [T]}` in the odometry frame (metres, radians), with NumPy arrays as
//! upstream's loaders expect (`traj_data["position"][a:b:k]`, `.shape`). Frames are taken at a
//! fixed rate (4 Hz, NoMaD's); `data_config.yaml` beside the trajectories gives the dataset's
//! `metric_waypoint_spacing`, metres between consecutive frames at full speed.
//!
//! [`TrajectoryWriter`] is the one writer: `semgeonav-hil datagen` uses it for simulated
//! expert runs, and the bridge's recorder uses it for live RGB and odometry.
//!
//! The pickle is protocol 2 and built by hand: each array is stored as the call
//! `numpy.array(<nested list of floats>, "float64")`, which every NumPy since 1.0 unpickles
//! into an `ndarray` (no private NumPy reconstruct functions, so NumPy 1 and 2 both read it).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use jpeg_encoder::{ColorType, Encoder, SamplingFactor};
use semgeonav_core::geometry::Pose2;
use thiserror::Error;

use semgeonav_core::image::RgbImage;

/// Name of the per-trajectory pickle.
pub const TRAJ_DATA: &str = "traj_data.pkl";

/// Errors of the dataset writer.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// A file or folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// What was being written.
        path: PathBuf,
        /// Why it failed.
        source: std::io::Error,
    },
    /// A frame could not be JPEG-encoded.
    #[error("frame {index}: {message}")]
    Encode {
        /// Frame index.
        index: usize,
        /// Encoder message.
        message: String,
    },
    /// Bad input (wrong image size, non-finite pose, empty trajectory, existing output).
    #[error("{0}")]
    Invalid(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes one trajectory: frames as they arrive, the pickle on [`TrajectoryWriter::finish`].
#[derive(Debug)]
pub struct TrajectoryWriter {
    dir: PathBuf,
    quality: u8,
    size: Option<(u32, u32)>,
    positions: Vec<[f64; 2]>,
    yaws: Vec<f64>,
}

impl TrajectoryWriter {
    /// Starts trajectory folder `dir`; it must not exist yet (datasets are never overwritten
    /// in place). `quality` is the JPEG quality, 1-100.
    pub fn create(dir: &Path, quality: u8) -> Result<Self, DatasetError> {
        if dir.exists() {
            return Err(DatasetError::Invalid(format!(
                "{} already exists; refusing to overwrite a trajectory",
                dir.display()
            )));
        }
        if !(1..=100).contains(&quality) {
            return Err(DatasetError::Invalid(format!(
                "JPEG quality {quality} is outside 1-100"
            )));
        }
        fs::create_dir_all(dir).map_err(io(dir))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            quality,
            size: None,
            positions: Vec::new(),
            yaws: Vec::new(),
        })
    }

    /// The trajectory folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Frames written so far.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether no frame was written yet.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Appends a frame and the odometry pose it was taken at. Every frame of a trajectory
    /// has the first frame's size.
    pub fn push(&mut self, image: &RgbImage, pose: &Pose2) -> Result<(), DatasetError> {
        let index = self.positions.len();
        let (w, h) = (image.width, image.height);
        if w == 0 || h == 0 || w > u32::from(u16::MAX) || h > u32::from(u16::MAX) {
            return Err(DatasetError::Invalid(format!(
                "frame {index}: unsupported size {w}x{h}"
            )));
        }
        if image.data.len() != (w as usize) * (h as usize) * 3 {
            return Err(DatasetError::Invalid(format!(
                "frame {index}: {} bytes for a {w}x{h} RGB image",
                image.data.len()
            )));
        }
        if let Some(size) = self.size
            && size != (w, h)
        {
            return Err(DatasetError::Invalid(format!(
                "frame {index}: {w}x{h} differs from the trajectory's {}x{}",
                size.0, size.1
            )));
        }
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
            return Err(DatasetError::Invalid(format!(
                "frame {index}: non-finite pose"
            )));
        }
        let mut jpeg = Vec::new();
        let mut enc = Encoder::new(&mut jpeg, self.quality);
        enc.set_sampling_factor(SamplingFactor::R_4_4_4);
        enc.encode(&image.data, w as u16, h as u16, ColorType::Rgb)
            .map_err(|e| DatasetError::Encode {
                index,
                message: e.to_string(),
            })?;
        let path = self.dir.join(format!("{index}.jpg"));
        fs::write(&path, &jpeg).map_err(io(&path))?;
        self.size = Some((w, h));
        self.positions.push([pose.x, pose.y]);
        self.yaws.push(pose.yaw);
        Ok(())
    }

    /// Writes `traj_data.pkl` (through a temporary file, so a reader never sees half of it)
    /// and returns the folder.
    pub fn finish(self) -> Result<PathBuf, DatasetError> {
        if self.positions.is_empty() {
            return Err(DatasetError::Invalid(format!(
                "{}: a trajectory needs at least one frame",
                self.dir.display()
            )));
        }
        let bytes = traj_data_pickle(&self.positions, &self.yaws);
        let tmp = self.dir.join(format!("{TRAJ_DATA}.tmp"));
        let path = self.dir.join(TRAJ_DATA);
        let mut f = fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(&bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
        fs::rename(&tmp, &path).map_err(io(&path))?;
        Ok(self.dir)
    }
}

/// Writes `data_config.yaml` for dataset `name` in `root`: upstream's per-dataset entry.
pub fn write_data_config(
    root: &Path,
    name: &str,
    metric_waypoint_spacing: f64,
) -> Result<(), DatasetError> {
    let path = root.join("data_config.yaml");
    let text = format!(
        "# visualnav-transformer data_config.yaml entry for this dataset\n\
         {name}:\n  metric_waypoint_spacing: {metric_waypoint_spacing}\n"
    );
    fs::write(&path, text).map_err(io(&path))
}

// Pickle protocol 2 opcodes.
const PROTO: u8 = 0x80;
const EMPTY_DICT: u8 = b'}';
const EMPTY_LIST: u8 = b']';
const MARK: u8 = b'(';
const BINUNICODE: u8 = b'X';
const BINFLOAT: u8 = b'G';
const GLOBAL: u8 = b'c';
const TUPLE: u8 = b't';
const REDUCE: u8 = b'R';
const APPENDS: u8 = b'e';
const SETITEMS: u8 = b'u';
const STOP: u8 = b'.';

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.push(BINUNICODE);
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn put_float(out: &mut Vec<u8>, v: f64) {
    out.push(BINFLOAT);
    out.extend_from_slice(&v.to_be_bytes());
}

/// `numpy.array(<list built by body>, "float64")`.
fn put_array(out: &mut Vec<u8>, body: impl FnOnce(&mut Vec<u8>)) {
    out.push(GLOBAL);
    out.extend_from_slice(b"numpy\narray\n");
    out.push(MARK);
    body(out);
    put_str(out, "float64");
    out.push(TUPLE);
    out.push(REDUCE);
}

fn put_list(out: &mut Vec<u8>, items: impl Iterator<Item = f64>) {
    out.push(EMPTY_LIST);
    out.push(MARK);
    for v in items {
        put_float(out, v);
    }
    out.push(APPENDS);
}

/// The bytes of `traj_data.pkl`: `{"position": ndarray [T, 2], "yaw": ndarray [T]}`.
pub fn traj_data_pickle(positions: &[[f64; 2]], yaws: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(32 + 30 * positions.len());
    out.extend_from_slice(&[PROTO, 2, EMPTY_DICT, MARK]);
    put_str(&mut out, "position");
    put_array(&mut out, |out| {
        out.push(EMPTY_LIST);
        out.push(MARK);
        for p in positions {
            put_list(out, p.iter().copied());
        }
        out.push(APPENDS);
    });
    put_str(&mut out, "yaw");
    put_array(&mut out, |out| put_list(out, yaws.iter().copied()));
    out.push(SETITEMS);
    out.push(STOP);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pickle_bytes_are_the_hand_assembled_stream() {
        let got = traj_data_pickle(&[[1.0, -2.5]], &[0.5]);
        let mut want: Vec<u8> = vec![0x80, 2, b'}', b'('];
        let s = |w: &mut Vec<u8>, t: &str| {
            w.push(b'X');
            w.extend_from_slice(&(t.len() as u32).to_le_bytes());
            w.extend_from_slice(t.as_bytes());
        };
        s(&mut want, "position");
        want.extend_from_slice(b"cnumpy\narray\n(](](G");
        want.extend_from_slice(&1.0f64.to_be_bytes());
        want.push(b'G');
        want.extend_from_slice(&(-2.5f64).to_be_bytes());
        want.extend_from_slice(b"ee");
        s(&mut want, "float64");
        want.extend_from_slice(b"tR");
        s(&mut want, "yaw");
        want.extend_from_slice(b"cnumpy\narray\n(](G");
        want.extend_from_slice(&0.5f64.to_be_bytes());
        want.push(b'e');
        s(&mut want, "float64");
        want.extend_from_slice(b"tRu.");
        assert_eq!(got, want);
    }

    fn image(w: u32, h: u32) -> RgbImage {
        RgbImage {
            width: w,
            height: h,
            data: (0..w * h * 3).map(|i| (i % 251) as u8).collect(),
        }
    }

    #[test]
    fn writer_writes_numbered_jpegs_and_the_pickle() {
        let root = std::env::temp_dir().join(format!("semgeonav-ds-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let dir = root.join("traj_0");
        let mut w = TrajectoryWriter::create(&dir, 90).unwrap();
        for i in 0..3 {
            w.push(&image(16, 12), &Pose2::new(i as f64, 0.0, 0.1))
                .unwrap();
        }
        assert_eq!(w.len(), 3);
        let dir = w.finish().unwrap();
        for i in 0..3 {
            let b = fs::read(dir.join(format!("{i}.jpg"))).unwrap();
            assert_eq!(&b[..2], &[0xFF, 0xD8], "JPEG SOI marker");
        }
        assert!(!dir.join("3.jpg").exists());
        let pkl = fs::read(dir.join(TRAJ_DATA)).unwrap();
        assert_eq!(
            pkl,
            traj_data_pickle(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], &[0.1; 3])
        );
        // Refuses to overwrite, a wrong size, a NaN pose and an empty trajectory.
        assert!(TrajectoryWriter::create(&dir, 90).is_err());
        let mut w = TrajectoryWriter::create(&root.join("traj_1"), 90).unwrap();
        w.push(&image(16, 12), &Pose2::new(0.0, 0.0, 0.0)).unwrap();
        assert!(w.push(&image(8, 6), &Pose2::new(0.0, 0.0, 0.0)).is_err());
        let bad = RgbImage {
            data: vec![0; 5],
            ..image(16, 12)
        };
        assert!(w.push(&bad, &Pose2::new(0.0, 0.0, 0.0)).is_err());
        assert!(
            w.push(&image(16, 12), &Pose2::new(f64::NAN, 0.0, 0.0))
                .is_err()
        );
        assert_eq!(w.len(), 1);
        let empty = TrajectoryWriter::create(&root.join("traj_2"), 90).unwrap();
        assert!(empty.finish().is_err());
        let _ = fs::remove_dir_all(&root);
    }
}
