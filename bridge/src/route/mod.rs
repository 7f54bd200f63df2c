//! Routes for topological navigation: a directory of numbered images `0.png ... N.png`, in
//! order, as visualnav-transformer's topological maps are laid out (`create_topomap.py`
//! writes `{i}.png`), so a route recorded for NoMaD loads here and one written here loads
//! there; plus an optional `route.toml` with what was known when it was recorded.
//!
//! ```toml
//! spacing_m = 0.5            # distance travelled between two nodes (or:)
//! spacing_s = 1.0            # time between two nodes
//! camera = "go2-front"       # which camera took the images
//! poses = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.02]]   # odometry x, y (m), yaw (rad) per node
//! ```
//!
//! Poses are for display and evaluation only; navigation uses the images alone. A route is
//! refused, with a message naming the file, when it is empty, when its numbering has a gap,
//! when an image is unreadable or of another size than node 0, when `route.toml` is not
//! valid, or when it gives poses for another number of nodes. Files that are not nodes
//! (`route.toml`, thumbnails, notes) are left alone; `00.png` or `1.jpg` are not nodes.
//!
//! - [`record`]: recording a route on the robot while it is driven
//!   (`semgeonav-bridge record-route`).

pub mod record;

use std::path::{Path, PathBuf};

use semgeonav_core::image::RgbImage;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::image_codec::{self, ImageError, SizeLimit};

/// The metadata file's name.
pub const META_FILE: &str = "route.toml";
/// The most nodes a route may have (an hour of recording at one node a second).
pub const MAX_NODES: usize = 3600;

/// A route that cannot be loaded or written.
#[derive(Debug, Error)]
pub enum RouteError {
    /// A file or the directory could not be read or written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// No node at all.
    #[error("route {}: no node images (expected 0.png, 1.png, ...)", dir.display())]
    Empty {
        /// The directory.
        dir: PathBuf,
    },
    /// A number is missing.
    #[error("route {}: {missing}.png is missing, but {last}.png is there", dir.display())]
    Gap {
        /// The directory.
        dir: PathBuf,
        /// The first missing number.
        missing: usize,
        /// The highest number present.
        last: usize,
    },
    /// More nodes than [`MAX_NODES`].
    #[error("route {}: {nodes} nodes, at most {MAX_NODES}", dir.display())]
    TooMany {
        /// The directory.
        dir: PathBuf,
        /// Nodes found.
        nodes: usize,
    },
    /// A node image that does not decode.
    #[error("{}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ImageError,
    },
    /// A node of another size than node 0.
    #[error("{}: {width}x{height}, but node 0 is {}x{}", path.display(), expected.0, expected.1)]
    Size {
        /// The file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// Node 0's size.
        expected: (u32, u32),
    },
    /// `route.toml` is not valid.
    #[error("{}", path.display())]
    Meta {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: toml::de::Error,
    },
    /// `route.toml` is valid TOML, but its values are not.
    #[error("{}: {why}", path.display())]
    MetaValue {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A route name that is not one plain directory name.
    #[error("{name:?} is not a route name (one directory name under the route folder)")]
    Name {
        /// The name given.
        name: String,
    },
    /// A node that could not be encoded.
    #[error("{}: cannot encode the PNG", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: png::EncodingError,
    },
}

/// `route.toml`: what was known when the route was recorded.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteMeta {
    /// Distance travelled between two nodes, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<f64>,
    /// Time between two nodes, seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing_s: Option<f64>,
    /// The camera that took the images.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<String>,
    /// Odometry pose of each node, `[x, y, yaw]` (m, m, rad); empty when not known.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub poses: Vec<[f64; 3]>,
}

/// A loaded route.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Where it was loaded from.
    pub dir: PathBuf,
    /// Node images, node 0 first; all of one size.
    pub nodes: Vec<RgbImage>,
    /// `route.toml`, or the defaults where there is none.
    pub meta: RouteMeta,
}

/// The node number of a file named `name`, if it is a node (`N.png`, no leading zeros).
fn node_number(name: &str) -> Option<usize> {
    let digits = name.strip_suffix(".png")?;
    let plain = !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
        && (digits == "0" || !digits.starts_with('0'));
    if plain { digits.parse().ok() } else { None }
}

impl RouteMeta {
    fn check(&self, path: &Path, nodes: usize) -> Result<(), RouteError> {
        let bad = |why: String| RouteError::MetaValue {
            path: path.to_owned(),
            why,
        };
        for (key, v) in [("spacing_m", self.spacing_m), ("spacing_s", self.spacing_s)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(bad(format!("{key} must be positive, got {v}")));
            }
        }
        if !self.poses.is_empty() && self.poses.len() != nodes {
            return Err(bad(format!("{} poses for {nodes} nodes", self.poses.len())));
        }
        if let Some(i) = self
            .poses
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(bad(format!("pose {i} is not finite")));
        }
        Ok(())
    }
}

/// The directory of the route `name` under `root`: `name` must be one plain directory name
/// (no separator, not `.` or `..`, not hidden, printable), so a goal from the bus can only
/// name a route in the route folder.
pub fn named_dir(root: &Path, name: &str) -> Result<PathBuf, RouteError> {
    let plain = !name.is_empty()
        && name.len() <= 255
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| !c.is_control() && c != '/' && c != '\\');
    if !plain {
        return Err(RouteError::Name {
            name: name.to_owned(),
        });
    }
    Ok(root.join(name))
}

/// The routes under `root`: the names of its directories that hold a node 0 (`0.png`),
/// sorted; an unreadable entry is skipped.
pub fn list(root: &Path) -> Result<Vec<String>, RouteError> {
    let entries = std::fs::read_dir(root).map_err(|source| RouteError::Io {
        path: root.to_owned(),
        source,
    })?;
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|name| named_dir(root, name).is_ok_and(|dir| dir.join("0.png").is_file()))
        .collect();
    names.sort();
    Ok(names)
}

impl Route {
    /// Loads the route named `name` under `root` ([`named_dir`]), each image at most
    /// `limit`.
    pub fn load_named(root: &Path, name: &str, limit: SizeLimit) -> Result<Self, RouteError> {
        Self::load(&named_dir(root, name)?, limit)
    }

    /// Loads the route in `dir`, each image at most `limit`.
    pub fn load(dir: &Path, limit: SizeLimit) -> Result<Self, RouteError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| RouteError::Io { path, source }
        };
        let mut numbers = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io(dir))? {
            let entry = entry.map_err(io(dir))?;
            if let Some(n) = entry.file_name().to_str().and_then(node_number) {
                numbers.push(n);
            }
        }
        numbers.sort_unstable();
        let Some(&last) = numbers.last() else {
            return Err(RouteError::Empty {
                dir: dir.to_owned(),
            });
        };
        if numbers.len() > MAX_NODES {
            return Err(RouteError::TooMany {
                dir: dir.to_owned(),
                nodes: numbers.len(),
            });
        }
        if let Some(missing) = (0..=last)
            .zip(&numbers)
            .find(|(i, n)| i != *n)
            .map(|(i, _)| i)
        {
            return Err(RouteError::Gap {
                dir: dir.to_owned(),
                missing,
                last,
            });
        }
        let mut nodes: Vec<RgbImage> = Vec::with_capacity(numbers.len());
        for n in numbers {
            let path = dir.join(format!("{n}.png"));
            let bytes = std::fs::read(&path).map_err(io(&path))?;
            let image =
                image_codec::decode_png_rgb(&bytes, limit).map_err(|source| RouteError::Image {
                    path: path.clone(),
                    source,
                })?;
            if let Some(first) = nodes.first()
                && (image.width, image.height) != (first.width, first.height)
            {
                return Err(RouteError::Size {
                    path,
                    width: image.width,
                    height: image.height,
                    expected: (first.width, first.height),
                });
            }
            nodes.push(image);
        }
        let meta_path = dir.join(META_FILE);
        let meta = match std::fs::read_to_string(&meta_path) {
            Ok(text) => {
                let meta: RouteMeta = toml::from_str(&text).map_err(|source| RouteError::Meta {
                    path: meta_path.clone(),
                    source,
                })?;
                meta.check(&meta_path, nodes.len())?;
                meta
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => RouteMeta::default(),
            Err(e) => return Err(io(&meta_path)(e)),
        };
        Ok(Self {
            dir: dir.to_owned(),
            nodes,
            meta,
        })
    }

    /// Writes `nodes` and `meta` as a route into `dir` (created if missing; an existing node
    /// file is overwritten).
    pub fn write(dir: &Path, nodes: &[RgbImage], meta: &RouteMeta) -> Result<(), RouteError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| RouteError::Io { path, source }
        };
        let meta_path = dir.join(META_FILE);
        meta.check(&meta_path, nodes.len())?;
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        for (i, node) in nodes.iter().enumerate() {
            let path = dir.join(format!("{i}.png"));
            let file = std::fs::File::create(&path).map_err(io(&path))?;
            let mut encoder =
                png::Encoder::new(std::io::BufWriter::new(file), node.width, node.height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let encode = |source| RouteError::Encode {
                path: path.clone(),
                source,
            };
            let mut writer = encoder.write_header().map_err(encode)?;
            writer.write_image_data(&node.data).map_err(encode)?;
            writer.finish().map_err(encode)?;
        }
        let text = toml::to_string(meta).map_err(|e| RouteError::MetaValue {
            path: meta_path.clone(),
            why: e.to_string(),
        })?;
        std::fs::write(&meta_path, text).map_err(io(&meta_path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMIT: SizeLimit = SizeLimit::new(4096, 4096);

    fn image(w: u32, h: u32, v: u8) -> RgbImage {
        RgbImage {
            width: w,
            height: h,
            data: vec![v; (w * h * 3) as usize],
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "semgeonav-route-{name}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn node_files_are_plain_numbers() {
        assert_eq!(node_number("0.png"), Some(0));
        assert_eq!(node_number("17.png"), Some(17));
        for not in [
            "00.png",
            "01.png",
            "1.jpg",
            "a.png",
            ".png",
            "1.png.bak",
            "-1.png",
        ] {
            assert_eq!(node_number(not), None, "{not}");
        }
    }

    #[test]
    fn a_route_round_trips_with_its_metadata() {
        let dir = scratch("round");
        let nodes: Vec<RgbImage> = (0..12).map(|i| image(8, 6, i * 20)).collect();
        let meta = RouteMeta {
            spacing_m: Some(0.5),
            camera: Some("sim".into()),
            poses: (0..12).map(|i| [f64::from(i) * 0.5, 0.0, 0.0]).collect(),
            ..RouteMeta::default()
        };
        Route::write(&dir, &nodes, &meta).unwrap();
        // Not nodes: left alone.
        std::fs::write(dir.join("notes.txt"), "lab, second floor").unwrap();
        std::fs::write(dir.join("01.png"), "not a node").unwrap();
        let route = Route::load(&dir, LIMIT).unwrap();
        assert_eq!(
            route.nodes, nodes,
            "12 nodes in order (10 after 9, not after 1)"
        );
        assert_eq!(route.meta, meta);
        // Without route.toml: the defaults.
        std::fs::remove_file(dir.join(META_FILE)).unwrap();
        assert_eq!(Route::load(&dir, LIMIT).unwrap().meta, RouteMeta::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_routes_are_refused_naming_the_file() {
        let dir = scratch("bad");
        std::fs::create_dir_all(&dir).unwrap();
        let e = Route::load(&dir, LIMIT).unwrap_err().to_string();
        assert!(e.contains("no node images"), "{e}");
        Route::write(
            &dir,
            &[image(8, 6, 1), image(8, 6, 2), image(8, 6, 3)],
            &RouteMeta::default(),
        )
        .unwrap();
        // A gap.
        std::fs::rename(dir.join("1.png"), dir.join("5.png")).unwrap();
        let e = Route::load(&dir, LIMIT).unwrap_err().to_string();
        assert!(e.contains("1.png is missing, but 5.png is there"), "{e}");
        std::fs::rename(dir.join("5.png"), dir.join("1.png")).unwrap();
        // Another size.
        Route::write(
            &dir,
            &[image(8, 6, 1), image(8, 6, 2), image(4, 6, 3)],
            &RouteMeta::default(),
        )
        .unwrap();
        let e = Route::load(&dir, LIMIT).unwrap_err().to_string();
        assert!(e.contains("2.png: 4x6, but node 0 is 8x6"), "{e}");
        // Unreadable.
        std::fs::write(dir.join("2.png"), b"\x89PNG not really").unwrap();
        let e = Route::load(&dir, LIMIT).unwrap_err();
        assert!(
            matches!(e, RouteError::Image { ref path, .. } if path.ends_with("2.png")),
            "{e}"
        );
        Route::write(
            &dir,
            &[image(8, 6, 1), image(8, 6, 2), image(8, 6, 3)],
            &RouteMeta::default(),
        )
        .unwrap();
        // Metadata: not TOML, an unknown key, poses for another count, a bad spacing.
        for (text, says) in [
            ("spacing_m = [", "route.toml"),
            ("spacing = 1.0\n", "route.toml"),
            ("poses = [[0.0, 0.0, 0.0]]\n", "1 poses for 3 nodes"),
            ("spacing_m = -1.0\n", "spacing_m must be positive"),
        ] {
            std::fs::write(dir.join(META_FILE), text).unwrap();
            let e = Route::load(&dir, LIMIT).unwrap_err();
            let chain = semgeonav_core::error::chain(&e);
            assert!(chain.contains(says), "{text}: {chain}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
