//! The robot footprint and the clearance profile delta_i of a trajectory (paper eq. 13):
//! `delta_i = min_{b in B(q_i)} min_{p in P_t} ||b - p||`, with B(q_i) the sampled body points
//! of the footprint placed at waypoint q_i along the local heading.
//!
//! The heading at q_i is the direction of `q_{i+1} - q_{i-1}` (central difference, with
//! q_0 = the robot's current position, the origin), and `q_M - q_{M-1}` at the last waypoint.
//! When that difference vanishes the previous heading is kept (0 at the origin).
//!
//! Beyond the paper: an obstacle point *inside* the footprint rectangle has no useful
//! distance to the perimeter samples (the nearest sample would pull the body further over
//! it), so delta_i is extended to a signed distance: `delta_i = -(depth of the deepest point
//! inside the rectangle)`, the distance from that point to the rectangle's nearest side.
//! Outside the rectangle delta_i is exactly the paper's sampled-point distance.
//!
//! Gradients: with b* and p* the closest body/obstacle pair and `n = (b* - p*) / delta`,
//! `d delta / d q_i = n` (translation) and, through the heading theta,
//! `d delta / d theta = n . R'(theta) o*` with `d theta / d d = (-d_y, d_x) / |d|^2`, which
//! lands on the two waypoints that define the heading. The nearest obstacle point is
//! piecewise constant, so the gradient is exact almost everywhere.
//!
//! # Configuration (`[cost.footprint]`)
//! | key | default | why |
//! |---|---|---|
//! | `length_m` | 0.70 | Go2 body length with head ([`GO2_LENGTH_M`]) |
//! | `width_m` | 0.31 | Go2 body width at the hips ([`GO2_WIDTH_M`]) |
//! | `samples_length` | 5 | points along each long side: 0.175 m spacing |
//! | `samples_width` | 3 | points along each short side: 0.155 m spacing |

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::error::ConfigError;
use crate::geometry::ObstacleSet;

/// The Go2's body length with the head, metres: the footprint's default length, and the
/// simulated robot's.
pub const GO2_LENGTH_M: f64 = 0.70;
/// The Go2's body width at the hips, metres: the footprint's default width, and the
/// simulated robot's.
pub const GO2_WIDTH_M: f64 = 0.31;

/// Footprint settings (TOML section `[cost.footprint]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FootprintConfig {
    /// Rectangle length along the heading, metres.
    pub length_m: f64,
    /// Rectangle width, metres.
    pub width_m: f64,
    /// Sample points along each long side (corners included), at least 2.
    pub samples_length: usize,
    /// Sample points along each short side (corners included), at least 2.
    pub samples_width: usize,
}

impl Default for FootprintConfig {
    fn default() -> Self {
        Self {
            length_m: GO2_LENGTH_M,
            width_m: GO2_WIDTH_M,
            samples_length: 5,
            samples_width: 3,
        }
    }
}

impl FootprintConfig {
    /// Checks sizes and sample counts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let k = |n: &str| format!("cost.footprint.{n}");
        ConfigError::require_non_negative(
            "cost.footprint",
            &[("length_m", self.length_m), ("width_m", self.width_m)],
        )?;
        for (n, v) in [
            ("samples_length", self.samples_length),
            ("samples_width", self.samples_width),
        ] {
            if !(2..=64).contains(&v) {
                return Err(ConfigError::new(k(n), "must be between 2 and 64"));
            }
        }
        Ok(())
    }
}

/// Sampled body points B of the footprint, in the body frame (x along the heading).
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    offsets: Vec<Vec2>,
    radius: f64,
    half_length: f64,
    half_width: f64,
}

impl Footprint {
    /// Perimeter samples of the `length x width` rectangle centred on the waypoint.
    pub fn new(cfg: &FootprintConfig) -> Self {
        let hl = cfg.length_m / 2.0;
        let hw = cfg.width_m / 2.0;
        let nl = cfg.samples_length.max(2);
        let nw = cfg.samples_width.max(2);
        let mut offsets = Vec::new();
        let mut push = |p: Vec2| {
            if !offsets.iter().any(|q: &Vec2| (q - p).norm() < 1e-12) {
                offsets.push(p);
            }
        };
        for i in 0..nl {
            let x = -hl + cfg.length_m * i as f64 / (nl - 1) as f64;
            push(Vec2::new(x, hw));
            push(Vec2::new(x, -hw));
        }
        for j in 0..nw {
            let y = -hw + cfg.width_m * j as f64 / (nw - 1) as f64;
            push(Vec2::new(hl, y));
            push(Vec2::new(-hl, y));
        }
        let radius = offsets.iter().map(|o| o.norm()).fold(0.0, f64::max);
        Self {
            offsets,
            radius,
            half_length: hl,
            half_width: hw,
        }
    }

    /// Body-frame sample points.
    pub fn offsets(&self) -> &[Vec2] {
        &self.offsets
    }

    /// Largest distance of a sample from the centre, metres.
    pub fn radius(&self) -> f64 {
        self.radius
    }
}

/// delta_i (eq. 13) of one waypoint and its gradient with respect to the waypoints it
/// depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointClearance {
    /// delta_i, metres (infinite when there are no obstacles). When the profile was built
    /// with a cutoff and delta_i is beyond it, this is a lower bound that is at least the
    /// cutoff, and the gradient is zero.
    pub delta: f64,
    /// Gradient entries `(waypoint index, d delta / d q_index)`; unused slots are `None`.
    pub grad: [Option<(usize, Vec2)>; 3],
}

/// Headings of every waypoint (see the module docs).
pub fn headings(q: &[Vec2]) -> Vec<(f64, Vec2)> {
    let m = q.len();
    let mut out = Vec::with_capacity(m);
    let mut last = 0.0;
    for i in 0..m {
        let prev = if i == 0 { Vec2::zeros() } else { q[i - 1] };
        let d = if i + 1 < m {
            q[i + 1] - prev
        } else {
            q[i] - prev
        };
        if d.norm_squared() > 1e-18 {
            last = d.y.atan2(d.x);
        }
        out.push((last, d));
    }
    out
}

/// The clearance profile of `q` against `obstacles`: delta_i of eq. 13 for every waypoint.
///
/// `cutoff`: a waypoint with no obstacle point within `cutoff + radius` of its centre gets
/// `delta = cutoff` (a lower bound) and zero gradient; no enabled term changes past the
/// cutoff, so the cost is exact. Pass `f64::INFINITY` for exact values everywhere.
///
/// Every obstacle point that can be nearest to a body point lies within `r + radius` of the
/// centre (`r` = cutoff) or within `r0 + 2 radius` (`r0` = the centre's nearest distance),
/// so one radius query per waypoint and a brute-force pass over its few points give
/// delta_i exactly.
pub fn clearance_profile(
    q: &[Vec2],
    footprint: &Footprint,
    obstacles: &ObstacleSet,
    cutoff: f64,
) -> Vec<WaypointClearance> {
    let m = q.len();
    let heads = headings(q);
    let mut out = Vec::with_capacity(m);
    let mut body = Vec::with_capacity(footprint.offsets.len());
    let mut near = Vec::new();
    for i in 0..m {
        let radius = if cutoff.is_finite() {
            cutoff + footprint.radius
        } else {
            match obstacles.nearest(&q[i]) {
                Some(n) => n.distance + 2.0 * footprint.radius,
                None => {
                    out.push(WaypointClearance {
                        delta: f64::INFINITY,
                        grad: [None; 3],
                    });
                    continue;
                }
            }
        };
        obstacles.within_into(&q[i], radius, &mut near);
        if near.is_empty() {
            out.push(WaypointClearance {
                delta: cutoff,
                grad: [None; 3],
            });
            continue;
        }
        let (theta, d) = heads[i];
        let (s, c) = theta.sin_cos();
        // (delta, d delta / d q_i, d delta / d theta)
        let (delta, normal, g_theta) = match deepest_inside(q[i], s, c, footprint, &near) {
            Some(v) => v,
            None => {
                body.clear();
                body.extend(
                    footprint
                        .offsets
                        .iter()
                        .map(|o| (q[i] + Vec2::new(c * o.x - s * o.y, s * o.x + c * o.y), *o)),
                );
                let mut best = (f64::INFINITY, Vec2::zeros(), Vec2::zeros(), Vec2::zeros());
                for p in &near {
                    // No body sample is nearer to p than the rectangle they lie on: a point
                    // whose distance to it is not below the best so far cannot be nearer
                    // (the bound is shrunk well past rounding, so the pair found is the same
                    // as without it).
                    if rectangle_distance_squared(*p - q[i], s, c, footprint) * BOUND_SHRINK
                        >= best.0
                    {
                        continue;
                    }
                    for (b, o) in &body {
                        let d2 = (b - p).norm_squared();
                        if d2 < best.0 {
                            best = (d2, *b, *p, *o);
                        }
                    }
                }
                let (d2, b, p, o) = best;
                let delta = d2.sqrt();
                let normal = if delta > 1e-12 {
                    (b - p) / delta
                } else {
                    Vec2::zeros()
                };
                // d R(theta) o / d theta
                let dr = Vec2::new(-s * o.x - c * o.y, c * o.x - s * o.y);
                (delta, normal, normal.dot(&dr))
            }
        };
        let mut grad = [Some((i, normal)), None, None];
        let dd2 = d.norm_squared();
        if dd2 > 1e-18 {
            // theta is the direction of d = q[plus] - q[minus] (minus = the origin at i = 0).
            let g = Vec2::new(-d.y, d.x) / dd2 * g_theta;
            let minus = i.checked_sub(1);
            if i + 1 < m {
                grad[1] = Some((i + 1, g));
            } else {
                grad[0] = Some((i, normal + g));
            }
            if let Some(mi) = minus {
                grad[2] = Some((mi, -g));
            }
        }
        out.push(WaypointClearance { delta, grad });
    }
    out
}

/// Factor below 1 applied to [`rectangle_distance_squared`] before it prunes a point: far
/// beyond the few ulps of rounding between it and the body samples' distances.
const BOUND_SHRINK: f64 = 1.0 - 1e-9;

/// Squared distance from a point at `d` from the centre to the solid footprint rectangle
/// with heading (sin, cos) `(s, c)`: 0 inside, a lower bound of its distance to every body
/// sample.
fn rectangle_distance_squared(d: Vec2, s: f64, c: f64, footprint: &Footprint) -> f64 {
    let lx = (c * d.x + s * d.y).abs() - footprint.half_length;
    let ly = (-s * d.x + c * d.y).abs() - footprint.half_width;
    let (ex, ey) = (lx.max(0.0), ly.max(0.0));
    ex * ex + ey * ey
}

/// The deepest of `points` inside the footprint at `center` with heading (sin, cos)
/// `(s, c)`: `(delta < 0, d delta / d center, d delta / d theta)`.
fn deepest_inside(
    center: Vec2,
    s: f64,
    c: f64,
    footprint: &Footprint,
    points: &[Vec2],
) -> Option<(f64, Vec2, f64)> {
    let (hl, hw) = (footprint.half_length, footprint.half_width);
    let mut best: Option<(f64, Vec2, f64)> = None;
    for p in points {
        let d = p - center;
        let lx = c * d.x + s * d.y;
        let ly = -s * d.x + c * d.y;
        if lx.abs() >= hl || ly.abs() >= hw {
            continue;
        }
        let (sx, sy) = (lx.signum(), ly.signum());
        let cand = if hw - ly.abs() <= hl - lx.abs() {
            // Nearest side is a long side: delta = |ly| - hw.
            (ly.abs() - hw, sy * Vec2::new(s, -c), -sy * lx)
        } else {
            // Nearest side is the front or the back: delta = |lx| - hl.
            (lx.abs() - hl, sx * Vec2::new(-c, -s), sx * ly)
        };
        if best.is_none_or(|b| cand.0 < b.0) {
            best = Some(cand);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_footprint_samples_the_perimeter() {
        let f = Footprint::new(&FootprintConfig::default());
        // 5 per long side x 2 + 1 interior point per short side x 2 = 12.
        assert_eq!(f.offsets().len(), 12);
        assert!((f.radius() - (0.35f64.powi(2) + 0.155f64.powi(2)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn eq13_delta_of_known_layout() {
        // One waypoint heading +x at (1, 0): footprint corners at x = 1.35, y = +-0.155.
        // Obstacle at (2, 0): nearest body point is the front mid point (1.35, 0) -> 0.65.
        let f = Footprint::new(&FootprintConfig::default());
        let obs = ObstacleSet::new(vec![[2.0, 0.0]]).unwrap();
        let p = clearance_profile(&[Vec2::new(1.0, 0.0)], &f, &obs, f64::INFINITY);
        assert!((p[0].delta - 0.65).abs() < 1e-12);
        // Obstacle beside the robot at (1.0, 0.5): side mid point (1, 0.155) -> 0.345.
        let obs = ObstacleSet::new(vec![[1.0, 0.5]]).unwrap();
        let p = clearance_profile(&[Vec2::new(1.0, 0.0)], &f, &obs, f64::INFINITY);
        assert!((p[0].delta - 0.345).abs() < 1e-12);
        // Cutoff: centre distance 0.5 - radius 0.3827 = 0.117 < 0.25 -> exact path.
        let p2 = clearance_profile(&[Vec2::new(1.0, 0.0)], &f, &obs, 0.25);
        assert_eq!(p, p2);
        // Far obstacle with a small cutoff -> the cutoff as lower bound, no gradient.
        let p3 = clearance_profile(&[Vec2::new(-3.0, 0.0)], &f, &obs, 0.25);
        assert_eq!(p3[0].delta, 0.25);
        assert!(p3[0].grad.iter().all(Option::is_none));
        // Exact mode agrees with brute force over every body point.
        let pts = [[1.2, 0.4], [0.7, -0.3], [1.9, 0.05]];
        let obs = ObstacleSet::new(pts.to_vec()).unwrap();
        for q in [
            Vec2::new(1.0, 0.0),
            Vec2::new(0.2, 0.9),
            Vec2::new(2.5, -0.7),
        ] {
            let got = clearance_profile(&[q], &f, &obs, f64::INFINITY)[0].delta;
            let (s, c) = q.y.atan2(q.x).sin_cos();
            let want = f
                .offsets()
                .iter()
                .map(|o| q + Vec2::new(c * o.x - s * o.y, s * o.x + c * o.y))
                .flat_map(|b| pts.iter().map(move |p| (b - Vec2::new(p[0], p[1])).norm()))
                .fold(f64::INFINITY, f64::min);
            assert!((got - want).abs() < 1e-12, "{q:?}: {got} vs {want}");
        }
    }

    /// The rectangle bound only skips points that cannot be nearer: on scattered
    /// obstacles around bent trajectories, every waypoint's delta and gradient equal those
    /// of the full search over every (body sample, point) pair, bit for bit.
    #[test]
    fn pruned_search_finds_the_same_pair_as_the_full_one() {
        let f = Footprint::new(&FootprintConfig::default());
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for _ in 0..200 {
            let pts: Vec<[f64; 2]> = (0..40).map(|_| [3.0 * rnd(), 3.0 * rnd() - 1.5]).collect();
            let obs = ObstacleSet::new(pts.clone()).unwrap();
            let bend = rnd() - 0.5;
            let q: Vec<Vec2> = (1..=8)
                .map(|j| {
                    let a = bend * j as f64 / 8.0;
                    Vec2::new(a.cos(), a.sin()) * (0.25 * j as f64)
                })
                .collect();
            let heads = headings(&q);
            for (cutoff, profile) in [
                (
                    f64::INFINITY,
                    clearance_profile(&q, &f, &obs, f64::INFINITY),
                ),
                (0.25, clearance_profile(&q, &f, &obs, 0.25)),
            ] {
                for (i, got) in profile.iter().enumerate() {
                    let (s, c) = heads[i].0.sin_cos();
                    let inside = pts.iter().any(|p| {
                        let d = Vec2::new(p[0], p[1]) - q[i];
                        (c * d.x + s * d.y).abs() < f.half_length
                            && (-s * d.x + c * d.y).abs() < f.half_width
                    });
                    let radius = match obs.nearest(&q[i]) {
                        _ if cutoff.is_finite() => cutoff + f.radius,
                        Some(n) => n.distance + 2.0 * f.radius,
                        None => unreachable!(),
                    };
                    let near = obs.within(&q[i], radius);
                    if inside || near.is_empty() {
                        continue;
                    }
                    // The full search, in the same order, no bound.
                    let mut best = (f64::INFINITY, Vec2::zeros(), Vec2::zeros());
                    for p in &near {
                        for o in f.offsets() {
                            let b = q[i] + Vec2::new(c * o.x - s * o.y, s * o.x + c * o.y);
                            let d2 = (b - p).norm_squared();
                            if d2 < best.0 {
                                best = (d2, b, *p);
                            }
                        }
                    }
                    assert_eq!(got.delta, best.0.sqrt(), "waypoint {i}");
                    let normal = (best.1 - best.2) / best.0.sqrt();
                    let (_, g) = got.grad[0].unwrap();
                    if i + 1 < q.len() {
                        assert_eq!(g, normal, "waypoint {i}");
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000, "{checked} waypoints compared");
    }

    /// The signed extension of eq. 13 (beyond the paper), by hand.
    #[test]
    fn obstacle_inside_the_footprint_gives_negative_delta_pushing_it_out() {
        // Waypoint (1, 0) heading +x, point at (1.1, -0.1): 0.055 m from the right side,
        // 0.25 m from the front -> delta = -0.055; moving the robot left (+y) takes the point
        // out through the right side: d delta / d q = (0, 1) by translation. With one waypoint
        // the heading is that of q itself, d theta / d q_y = 1 / |q| = 1, and
        // d delta / d theta = -sign(ly) lx = 0.1: in all (0, 1.1).
        let f = Footprint::new(&FootprintConfig::default());
        let obs = ObstacleSet::new(vec![[1.1, -0.1]]).unwrap();
        let p = clearance_profile(&[Vec2::new(1.0, 0.0)], &f, &obs, f64::INFINITY);
        assert!((p[0].delta + 0.055).abs() < 1e-12, "{p:?}");
        let (i, g) = p[0].grad[0].unwrap();
        assert_eq!(i, 0);
        assert!((g - Vec2::new(0.0, 1.1)).norm() < 1e-12, "{g:?}");
    }

    #[test]
    fn headings_use_central_differences_from_the_origin() {
        let q = [
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 1.0),
        ];
        let h = headings(&q);
        // i=0: q1 - origin = (1, 1) -> pi/4; i=1: q2 - q0 = (0, 1) -> pi/2; i=2: zero -> keep.
        assert!((h[0].0 - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!((h[1].0 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((h[2].0 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
