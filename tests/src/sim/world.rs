//! Simulated worlds: a bounded room (walls at the bounds), boxes and cylinders with heights
//! and procedural textures, a start and a goal pose. Loaded from TOML:
//!
//! ```toml
//! name = "example"
//! wall_height = 2.0                 # optional, metres (default 2.0)
//! palette = 0                       # optional, wall panel colours (default 0)
//! [start]
//! x = 0.0
//! y = 0.0
//! yaw = 0.0
//! [goal]
//! x = 11.0
//! y = 0.0
//! yaw = 0.0
//! [bounds]                          # the room: walls at these limits
//! min = [-1.5, -4.0]
//! max = [13.0, 4.0]
//! [[obstacle]]
//! kind = "box"                      # center, size = [x extent, y extent], yaw (rad), height (m)
//! center = [5.0, 0.0]
//! size = [0.6, 0.6]
//! yaw = 0.0
//! height = 1.0
//! color = [200, 60, 40]             # optional RGB; default from the obstacle's index
//! pattern = "stripes"               # optional: solid | stripes | checker | bands
//! [[obstacle]]
//! kind = "cylinder"                 # center, radius, height
//! center = [8.0, 1.0]
//! radius = 0.3
//! height = 1.0
//! ```
//!
//! Also the geometry the simulator needs: ray casting against shapes and walls, footprint
//! collision (separating axes for boxes, point distance for cylinders) and footprint
//! clearance.

use std::path::Path;

use semgeonav_core::Vec2;
use semgeonav_core::geometry::Pose2;
use semgeonav_core::planner::footprint::{GO2_LENGTH_M, GO2_WIDTH_M};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A world file that cannot be used.
#[derive(Debug, Error)]
#[error("world {file}: `{key}`: {message}")]
pub struct WorldError {
    /// The file (or `<generated>`).
    pub file: String,
    /// The offending key, e.g. `obstacle[2].kind`.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

/// Surface pattern of a textured object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    /// One colour.
    Solid,
    /// Vertical stripes.
    Stripes,
    /// Checkerboard.
    Checker,
    /// Horizontal bands.
    Bands,
}

impl Pattern {
    const ALL: [Pattern; 4] = [
        Pattern::Solid,
        Pattern::Stripes,
        Pattern::Checker,
        Pattern::Bands,
    ];
}

/// A procedural texture: a base colour, an accent colour and a pattern with its period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    /// Base colour.
    pub base: [u8; 3],
    /// Accent colour of the pattern.
    pub accent: [u8; 3],
    /// Pattern.
    pub pattern: Pattern,
    /// Pattern period, metres.
    pub period_m: f64,
}

impl Texture {
    /// Colour at surface coordinates `s` (along the surface) and `h` (height), metres.
    pub fn color(&self, s: f64, h: f64) -> [u8; 3] {
        let p = self.period_m.max(0.01);
        let odd = |x: f64| (x / p).floor().rem_euclid(2.0) >= 1.0;
        let accent = match self.pattern {
            Pattern::Solid => false,
            Pattern::Stripes => odd(s),
            Pattern::Bands => odd(h),
            Pattern::Checker => odd(s) ^ odd(h),
        };
        if accent { self.accent } else { self.base }
    }

    /// A distinct texture for index `i` (golden-ratio hues).
    pub fn for_index(i: usize) -> Self {
        let hue = (i as f64 * 0.618_033_988_75 + 0.11).fract();
        let base = hsv(hue, 0.65, 0.85);
        let accent = hsv((hue + 0.5).fract(), 0.5, 0.35);
        Self {
            base,
            accent,
            pattern: Pattern::ALL[i % Pattern::ALL.len()],
            period_m: 0.1 + 0.05 * (i % 3) as f64,
        }
    }
}

fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as i64 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// The footprint of an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// An oriented box.
    Box {
        /// Centre, metres.
        center: Vec2,
        /// Half extents along its own x and y.
        half: Vec2,
        /// Orientation, radians.
        yaw: f64,
    },
    /// A vertical cylinder.
    Cylinder {
        /// Centre, metres.
        center: Vec2,
        /// Radius, metres.
        radius: f64,
    },
}

/// An obstacle: footprint, height and texture.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// Footprint.
    pub shape: Shape,
    /// Height above the floor, metres.
    pub height: f64,
    /// Surface texture.
    pub texture: Texture,
}

/// A ray hit on a vertical surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter at entry (point = origin + s * direction).
    pub s_in: f64,
    /// Ray parameter at exit (equal to `s_in` for walls).
    pub s_out: f64,
    /// Height of the surface, metres.
    pub height: f64,
    /// Coordinate along the surface at entry, metres (for textures).
    pub surface: f64,
    /// Outward unit normal at entry.
    pub normal: Vec2,
    /// What was hit: obstacle index, or `usize::MAX - k` for wall k.
    pub what: usize,
}

/// An oriented rectangle (the robot footprint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Centre.
    pub center: Vec2,
    /// Half extents along its own axes.
    pub half: Vec2,
    /// Orientation, radians.
    pub yaw: f64,
}

impl Rect {
    /// The footprint `length x width` at `pose`.
    pub fn footprint(pose: &Pose2, length: f64, width: f64) -> Self {
        Self {
            center: pose.position(),
            half: Vec2::new(length / 2.0, width / 2.0),
            yaw: pose.yaw,
        }
    }

    fn axes(&self) -> [Vec2; 2] {
        let (s, c) = self.yaw.sin_cos();
        [Vec2::new(c, s), Vec2::new(-s, c)]
    }

    /// Corners, counter-clockwise.
    pub fn corners(&self) -> [Vec2; 4] {
        let [ax, ay] = self.axes();
        let (hx, hy) = (ax * self.half.x, ay * self.half.y);
        [
            self.center + hx + hy,
            self.center - hx + hy,
            self.center - hx - hy,
            self.center + hx - hy,
        ]
    }

    /// Distance from `p` to the rectangle (0 inside).
    pub fn distance_to_point(&self, p: Vec2) -> f64 {
        let [ax, ay] = self.axes();
        let d = p - self.center;
        let lx = (d.dot(&ax).abs() - self.half.x).max(0.0);
        let ly = (d.dot(&ay).abs() - self.half.y).max(0.0);
        (lx * lx + ly * ly).sqrt()
    }

    fn overlaps(&self, other: &Rect) -> bool {
        let a = self.corners();
        let b = other.corners();
        for axis in self.axes().into_iter().chain(other.axes()) {
            let pa = a.iter().map(|p| p.dot(&axis));
            let pb = b.iter().map(|p| p.dot(&axis));
            let (amin, amax) = pa.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            let (bmin, bmax) = pb.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            if amax < bmin || bmax < amin {
                return false;
            }
        }
        true
    }

    fn distance_to_rect(&self, other: &Rect) -> f64 {
        if self.overlaps(other) {
            return 0.0;
        }
        let a = self.corners();
        let b = other.corners();
        let mut d = f64::INFINITY;
        for i in 0..4 {
            let (a0, a1) = (a[i], a[(i + 1) % 4]);
            let (b0, b1) = (b[i], b[(i + 1) % 4]);
            for j in 0..4 {
                d = d
                    .min(segment_point_distance(a0, a1, b[j]))
                    .min(segment_point_distance(b0, b1, a[j]));
            }
        }
        d
    }
}

fn segment_point_distance(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let ab = b - a;
    let t = if ab.norm_squared() > 0.0 {
        ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * ab - p).norm()
}

impl Shape {
    fn as_rect(&self) -> Option<Rect> {
        match *self {
            Shape::Box { center, half, yaw } => Some(Rect { center, half, yaw }),
            Shape::Cylinder { .. } => None,
        }
    }

    /// Whether the footprint `r` overlaps this shape.
    pub fn overlaps(&self, r: &Rect) -> bool {
        self.distance_to_rect(r) <= 0.0
    }

    /// Distance between the footprint `r` and this shape (0 when they overlap).
    pub fn distance_to_rect(&self, r: &Rect) -> f64 {
        match *self {
            Shape::Cylinder { center, radius } => (r.distance_to_point(center) - radius).max(0.0),
            Shape::Box { .. } => self
                .as_rect()
                .map_or(f64::INFINITY, |b| b.distance_to_rect(r)),
        }
    }

    /// Distance from point `p` to the shape (0 inside).
    pub fn distance_to_point(&self, p: Vec2) -> f64 {
        match *self {
            Shape::Cylinder { center, radius } => ((p - center).norm() - radius).max(0.0),
            Shape::Box { center, half, yaw } => Rect { center, half, yaw }.distance_to_point(p),
        }
    }

    /// First intersection of the ray `o + s d` (s > 0) with the shape's boundary, with the
    /// exit parameter: `(s_in, s_out, surface coordinate, outward normal)`.
    pub fn intersect(&self, o: Vec2, d: Vec2) -> Option<(f64, f64, f64, Vec2)> {
        match *self {
            Shape::Cylinder { center, radius } => {
                let f = o - center;
                let a = d.norm_squared();
                let b = 2.0 * f.dot(&d);
                let c = f.norm_squared() - radius * radius;
                let disc = b * b - 4.0 * a * c;
                if disc < 0.0 || a <= 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                let (s0, s1) = ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a));
                if s1 <= 1e-9 {
                    return None;
                }
                let s_in = s0.max(0.0);
                let p = o + s_in * d;
                let n = (p - center) / radius;
                let angle = n.y.atan2(n.x);
                Some((s_in, s1, angle * radius, n))
            }
            Shape::Box { center, half, yaw } => {
                let (sn, cs) = yaw.sin_cos();
                let to_local = |v: Vec2| Vec2::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y);
                let lo = to_local(o - center);
                let ld = to_local(d);
                let mut t0 = f64::NEG_INFINITY;
                let mut t1 = f64::INFINITY;
                let mut axis_in = 0;
                for k in 0..2 {
                    if ld[k].abs() < 1e-15 {
                        if lo[k].abs() > half[k] {
                            return None;
                        }
                        continue;
                    }
                    let (mut a, mut b) = ((-half[k] - lo[k]) / ld[k], (half[k] - lo[k]) / ld[k]);
                    if a > b {
                        std::mem::swap(&mut a, &mut b);
                    }
                    if a > t0 {
                        t0 = a;
                        axis_in = k;
                    }
                    t1 = t1.min(b);
                }
                if t0 > t1 || t1 <= 1e-9 {
                    return None;
                }
                let s_in = t0.max(0.0);
                let lp = lo + s_in * ld;
                let mut ln = Vec2::zeros();
                ln[axis_in] = lp[axis_in].signum();
                let other = 1 - axis_in;
                // Surface coordinate: position along the face, offset per face.
                let surface =
                    lp[other] + 4.0 * axis_in as f64 + 2.0 * (ln[axis_in] > 0.0) as u8 as f64;
                let n = Vec2::new(cs * ln.x - sn * ln.y, sn * ln.x + cs * ln.y);
                Some((s_in, t1, surface, n))
            }
        }
    }
}

/// A world: room, obstacles, start and goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Name.
    pub name: String,
    /// Start pose.
    pub start: Pose2,
    /// Goal pose.
    pub goal: Pose2,
    /// Room corner with the smallest coordinates.
    pub bounds_min: Vec2,
    /// Room corner with the largest coordinates.
    pub bounds_max: Vec2,
    /// Wall height, metres.
    pub wall_height: f64,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Wall palette: 0 is the evaluation rooms' look; others recolour the wall panels
    /// (training data varies it).
    #[serde(default)]
    pub palette: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    x: f64,
    y: f64,
    #[serde(default)]
    yaw: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundsFile {
    min: [f64; 2],
    max: [f64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    kind: String,
    center: [f64; 2],
    size: Option<[f64; 2]>,
    #[serde(default)]
    yaw: f64,
    radius: Option<f64>,
    height: f64,
    color: Option<[u8; 3]>,
    pattern: Option<Pattern>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    name: String,
    start: PoseFile,
    goal: PoseFile,
    bounds: BoundsFile,
    wall_height: Option<f64>,
    palette: Option<usize>,
    #[serde(default)]
    obstacle: Vec<ObstacleFile>,
}

impl World {
    /// Reads and validates a world file.
    pub fn load(path: &Path) -> Result<Self, WorldError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| WorldError {
            file: file.clone(),
            key: "-".into(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Parses and validates world TOML; `file` names the source in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, WorldError> {
        let err = |key: &str, message: String| WorldError {
            file: file.to_string(),
            key: key.to_string(),
            message,
        };
        let raw: WorldFile = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let key = msg
                .split('`')
                .nth(1)
                .map_or_else(|| "-".to_string(), str::to_string);
            err(&key, msg)
        })?;
        let finite = |key: &str, v: f64| {
            if v.is_finite() {
                Ok(v)
            } else {
                Err(err(key, format!("must be finite, got {v}")))
            }
        };
        let pose = |key: &str, p: &PoseFile| -> Result<Pose2, WorldError> {
            Ok(Pose2::new(
                finite(&format!("{key}.x"), p.x)?,
                finite(&format!("{key}.y"), p.y)?,
                finite(&format!("{key}.yaw"), p.yaw)?,
            ))
        };
        let start = pose("start", &raw.start)?;
        let goal = pose("goal", &raw.goal)?;
        let bmin = Vec2::new(
            finite("bounds.min", raw.bounds.min[0])?,
            finite("bounds.min", raw.bounds.min[1])?,
        );
        let bmax = Vec2::new(
            finite("bounds.max", raw.bounds.max[0])?,
            finite("bounds.max", raw.bounds.max[1])?,
        );
        if !(bmax.x > bmin.x + 1.0 && bmax.y > bmin.y + 1.0) {
            return Err(err(
                "bounds",
                "max must exceed min by more than 1 m in x and y".into(),
            ));
        }
        let wall_height = finite("wall_height", raw.wall_height.unwrap_or(2.0))?;
        if wall_height <= 0.0 {
            return Err(err("wall_height", "must be positive".into()));
        }
        let mut obstacles = Vec::new();
        for (i, o) in raw.obstacle.iter().enumerate() {
            let k = |n: &str| format!("obstacle[{i}].{n}");
            let center = Vec2::new(
                finite(&k("center"), o.center[0])?,
                finite(&k("center"), o.center[1])?,
            );
            let height = finite(&k("height"), o.height)?;
            if height <= 0.0 {
                return Err(err(&k("height"), "must be positive".into()));
            }
            let shape = match o.kind.as_str() {
                "box" => {
                    let size = o
                        .size
                        .ok_or_else(|| err(&k("size"), "a box needs size = [x, y]".into()))?;
                    let (sx, sy) = (finite(&k("size"), size[0])?, finite(&k("size"), size[1])?);
                    if sx <= 0.0 || sy <= 0.0 {
                        return Err(err(&k("size"), "must be positive".into()));
                    }
                    Shape::Box {
                        center,
                        half: Vec2::new(sx / 2.0, sy / 2.0),
                        yaw: finite(&k("yaw"), o.yaw)?,
                    }
                }
                "cylinder" => {
                    let r = o
                        .radius
                        .ok_or_else(|| err(&k("radius"), "a cylinder needs radius".into()))?;
                    if finite(&k("radius"), r)? <= 0.0 {
                        return Err(err(&k("radius"), "must be positive".into()));
                    }
                    Shape::Cylinder { center, radius: r }
                }
                other => {
                    return Err(err(
                        &k("kind"),
                        format!("unknown kind `{other}`; expected box or cylinder"),
                    ));
                }
            };
            let mut texture = Texture::for_index(i);
            if let Some(c) = o.color {
                texture.base = c;
            }
            if let Some(p) = o.pattern {
                texture.pattern = p;
            }
            obstacles.push(Obstacle {
                shape,
                height,
                texture,
            });
        }
        let world = World {
            name: raw.name,
            start,
            goal,
            bounds_min: bmin,
            bounds_max: bmax,
            wall_height,
            obstacles,
            palette: raw.palette.unwrap_or(0),
        };
        world.check_free(file)?;
        Ok(world)
    }

    /// Checks that the start and goal footprints (the Go2's, [`GO2_LENGTH_M`] x
    /// [`GO2_WIDTH_M`]) are inside the room and clear of obstacles.
    pub fn check_free(&self, file: &str) -> Result<(), WorldError> {
        for (key, pose) in [("start", self.start), ("goal", self.goal)] {
            let r = Rect::footprint(&pose, GO2_LENGTH_M, GO2_WIDTH_M);
            if self.wall_clearance(&r) <= 0.0 {
                return Err(WorldError {
                    file: file.into(),
                    key: key.into(),
                    message: "the robot footprint there leaves the room".into(),
                });
            }
            if let Some(i) = self.obstacles.iter().position(|o| o.shape.overlaps(&r)) {
                return Err(WorldError {
                    file: file.into(),
                    key: key.into(),
                    message: format!("obstacle[{i}] covers the {key} pose"),
                });
            }
        }
        Ok(())
    }

    /// Smallest distance from the footprint's corners to the walls (<= 0 when outside).
    pub fn wall_clearance(&self, r: &Rect) -> f64 {
        r.corners()
            .iter()
            .map(|c| {
                (c.x - self.bounds_min.x)
                    .min(self.bounds_max.x - c.x)
                    .min(c.y - self.bounds_min.y)
                    .min(self.bounds_max.y - c.y)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the footprint hits a wall or an obstacle.
    pub fn collides(&self, r: &Rect) -> bool {
        self.wall_clearance(r) <= 0.0 || self.obstacles.iter().any(|o| o.shape.overlaps(r))
    }

    /// Distance from the footprint to the nearest obstacle or wall.
    pub fn clearance(&self, r: &Rect) -> f64 {
        self.obstacles
            .iter()
            .map(|o| o.shape.distance_to_rect(r))
            .fold(self.wall_clearance(r).max(0.0), f64::min)
    }

    /// Texture of wall `k` (0: x = min, 1: x = max, 2: y = min, 3: y = max).
    pub fn wall_texture(k: usize) -> Texture {
        Texture {
            pattern: Pattern::Bands,
            period_m: 0.25 + 0.1 * k as f64,
            ..Texture::for_index(7 + 3 * k)
        }
    }

    /// Every hit of the ray `o + s d` (s > 0): obstacles (entry and exit) and the wall where
    /// the ray leaves the room. Unsorted.
    pub fn cast(&self, o: Vec2, d: Vec2, hits: &mut Vec<Hit>) {
        hits.clear();
        for (i, ob) in self.obstacles.iter().enumerate() {
            if let Some((s_in, s_out, surface, normal)) = ob.shape.intersect(o, d) {
                hits.push(Hit {
                    s_in,
                    s_out,
                    height: ob.height,
                    surface,
                    normal,
                    what: i,
                });
            }
        }
        // Leaving the room through the nearest wall.
        let mut best: Option<(f64, usize)> = None;
        for (k, (axis, bound, positive)) in [
            (0, self.bounds_min.x, false),
            (0, self.bounds_max.x, true),
            (1, self.bounds_min.y, false),
            (1, self.bounds_max.y, true),
        ]
        .into_iter()
        .enumerate()
        {
            if (d[axis] > 0.0) == positive && d[axis] != 0.0 {
                let s = (bound - o[axis]) / d[axis];
                if s > 0.0 && best.is_none_or(|(b, _)| s < b) {
                    best = Some((s, k));
                }
            }
        }
        if let Some((s, k)) = best {
            let p = o + s * d;
            let along = if k < 2 { p.y } else { p.x };
            let mut normal = Vec2::zeros();
            normal[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
            hits.push(Hit {
                s_in: s,
                s_out: s,
                height: self.wall_height,
                surface: along,
                normal,
                what: usize::MAX - k,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
name = "example"
[start]
x = 0.0
y = 0.0
yaw = 0.0
[goal]
x = 11.0
y = 0.0
yaw = 0.0
[bounds]
min = [-1.5, -4.0]
max = [13.0, 4.0]
[[obstacle]]
kind = "box"
center = [5.0, 0.0]
size = [0.6, 0.6]
yaw = 0.0
height = 1.0
[[obstacle]]
kind = "cylinder"
center = [8.0, 1.0]
radius = 0.3
height = 1.0
"#;

    #[test]
    fn shipped_example_world_loads() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/worlds/example.toml"
        );
        let w = World::load(Path::new(path)).unwrap();
        assert_eq!(w.obstacles.len(), 2);
        assert_eq!(w.obstacles[0].texture.base, [200, 60, 40]);
        assert_eq!(w.obstacles[0].texture.pattern, Pattern::Stripes);
    }

    #[test]
    fn example_loads() {
        let w = World::from_toml_str(EXAMPLE, "example.toml").unwrap();
        assert_eq!(w.obstacles.len(), 2);
        assert_eq!(w.goal, Pose2::new(11.0, 0.0, 0.0));
        assert_eq!(w.wall_height, 2.0);
    }

    #[test]
    fn bad_worlds_name_file_and_key() {
        let cases = [
            (
                EXAMPLE.replace("kind = \"cylinder\"", "kind = \"sphere\""),
                "obstacle[1].kind",
            ),
            (
                EXAMPLE.replace("[goal]\nx = 11.0\ny = 0.0\nyaw = 0.0\n", ""),
                "goal",
            ),
            (
                EXAMPLE.replace("center = [5.0, 0.0]", "center = [0.2, 0.0]"),
                "start",
            ),
            (
                EXAMPLE.replace("center = [5.0, 0.0]", "center = [11.0, 0.1]"),
                "goal",
            ),
            (
                EXAMPLE.replace("radius = 0.3", "radius = nan"),
                "obstacle[1].radius",
            ),
            (EXAMPLE.replace("x = 11.0", "x = inf"), "goal.x"),
            (EXAMPLE.replace("x = 11.0", "x = 20.0"), "goal"),
            (
                EXAMPLE.replace("size = [0.6, 0.6]\n", ""),
                "obstacle[0].size",
            ),
        ];
        for (text, key) in cases {
            let e = World::from_toml_str(&text, "w.toml").unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert!(e.to_string().contains("w.toml"), "{e}");
        }
    }

    #[test]
    fn ray_hits_box_cylinder_and_wall() {
        let w = World::from_toml_str(EXAMPLE, "e").unwrap();
        let mut hits = Vec::new();
        w.cast(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), &mut hits);
        let mut s: Vec<f64> = hits.iter().map(|h| h.s_in).collect();
        s.sort_by(f64::total_cmp);
        // Box face at x = 4.7, wall at x = 13.
        assert!((s[0] - 4.7).abs() < 1e-12);
        assert!((s[1] - 13.0).abs() < 1e-12);
        // Toward the cylinder at (8, 1), r = 0.3.
        let d = Vec2::new(8.0, 1.0).normalize();
        w.cast(Vec2::zeros(), d, &mut hits);
        let c = hits.iter().find(|h| h.what == 1).unwrap();
        assert!((c.s_in - ((65.0f64).sqrt() - 0.3)).abs() < 1e-9);
        assert!((c.normal + d).norm() < 1e-9);
    }

    #[test]
    fn collision_and_clearance() {
        let w = World::from_toml_str(EXAMPLE, "e").unwrap();
        let at = |x: f64, y: f64, yaw: f64| {
            Rect::footprint(&Pose2::new(x, y, yaw), GO2_LENGTH_M, GO2_WIDTH_M)
        };
        // Nose 0.05 m before the box face at 4.7.
        assert!(!w.collides(&at(4.3, 0.0, 0.0)));
        assert!((w.clearance(&at(4.3, 0.0, 0.0)) - 0.05).abs() < 1e-9);
        assert!(w.collides(&at(4.4, 0.0, 0.0)));
        // Rotated 90 degrees: half length along y, so x extent is 0.155.
        assert!(!w.collides(&at(4.5, 0.0, std::f64::consts::FRAC_PI_2)));
        // Beside the cylinder: side 0.155 from centre line, cylinder edge at y = 0.7.
        assert!((w.clearance(&at(8.0, 0.0, 0.0)) - (0.7 - 0.155)).abs() < 1e-9);
        // Walls.
        assert!(w.collides(&at(12.8, 0.0, 0.0)));
        assert!((w.clearance(&at(-1.0, 0.0, 0.0)) - 0.15).abs() < 1e-9);
    }
}
