//! The paper's three scenarios (section 4.1), generated from a seed, or a world file.
//!
//! All share the room of the paper's setting: start (0, 0) facing +x, goal 11 m ahead at
//! (11, 0), walls at x in [-1.5, 13], y in [-4, 4].
//!
//! - `free`: no obstacles.
//! - `single`: one box or cylinder on the straight line between start and goal, 4.5-6.5 m out.
//! - `multi`: 4-6 boxes and cylinders between 2.5 and 9.5 m, at least two of them on the line.
//!
//! Every generated world keeps a feasible path: a 0.1 m grid search from start to goal with
//! obstacles and walls inflated by 0.40 m (the Go2's half width 0.155 m plus the planner's
//! clearance d_s 0.25 m) must succeed, else the layout is drawn again.

use std::collections::VecDeque;
use std::fmt;
use std::path::PathBuf;

use anyhow::{Result, bail};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::geometry::Pose2;

use crate::sim::world::{Obstacle, Shape, Texture, World};

/// Inflation used by the feasibility check, metres.
pub const FEASIBILITY_INFLATION_M: f64 = 0.40;

/// A scenario: generated from a seed, or read from a world file.
#[derive(Debug, Clone, PartialEq)]
pub enum Scenario {
    /// Obstacle-free.
    Free,
    /// One static obstacle.
    Single,
    /// Several static obstacles.
    Multi,
    /// A world file (the same world for every seed).
    File(PathBuf),
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scenario::Free => f.write_str("free"),
            Scenario::Single => f.write_str("single"),
            Scenario::Multi => f.write_str("multi"),
            Scenario::File(p) => write!(f, "{}", p.display()),
        }
    }
}

fn room(name: &str) -> World {
    World {
        name: name.to_string(),
        start: Pose2::new(0.0, 0.0, 0.0),
        goal: Pose2::new(11.0, 0.0, 0.0),
        bounds_min: Vec2::new(-1.5, -4.0),
        bounds_max: Vec2::new(13.0, 4.0),
        wall_height: 2.0,
        obstacles: Vec::new(),
        palette: 0,
    }
}

pub(crate) fn random_obstacle(rng: &mut Pcg64Mcg, center: Vec2, index: usize) -> Obstacle {
    let height = rng.random_range(0.5..1.2);
    let shape = if rng.random_bool(0.5) {
        Shape::Box {
            center,
            half: Vec2::new(rng.random_range(0.2..0.45), rng.random_range(0.2..0.45)),
            yaw: rng.random_range(0.0..std::f64::consts::PI),
        }
    } else {
        Shape::Cylinder {
            center,
            radius: rng.random_range(0.2..0.4),
        }
    };
    Obstacle {
        shape,
        height,
        texture: Texture::for_index(index + rng.random_range(0..5usize)),
    }
}

/// Whether a path exists from start to goal with everything inflated by `inflation`.
pub fn feasible(world: &World, inflation: f64) -> bool {
    let res = 0.1;
    let (min, max) = (world.bounds_min, world.bounds_max);
    let nx = ((max.x - min.x) / res).ceil() as usize;
    let ny = ((max.y - min.y) / res).ceil() as usize;
    let cell = |p: Vec2| -> Option<(usize, usize)> {
        let i = ((p.x - min.x) / res).floor();
        let j = ((p.y - min.y) / res).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny)
            .then_some((i as usize, j as usize))
    };
    let free = |i: usize, j: usize| {
        let p = Vec2::new(
            min.x + (i as f64 + 0.5) * res,
            min.y + (j as f64 + 0.5) * res,
        );
        let wall = (p.x - min.x)
            .min(max.x - p.x)
            .min(p.y - min.y)
            .min(max.y - p.y);
        wall > inflation
            && world
                .obstacles
                .iter()
                .all(|o| o.shape.distance_to_point(p) > inflation)
    };
    let (Some(s), Some(g)) = (cell(world.start.position()), cell(world.goal.position())) else {
        return false;
    };
    if !free(s.0, s.1) || !free(g.0, g.1) {
        return false;
    }
    let mut seen = vec![false; nx * ny];
    let mut queue = VecDeque::from([s]);
    seen[s.1 * nx + s.0] = true;
    while let Some((i, j)) = queue.pop_front() {
        if (i, j) == g {
            return true;
        }
        let nbrs = [
            (i.wrapping_sub(1), j),
            (i + 1, j),
            (i, j.wrapping_sub(1)),
            (i, j + 1),
        ];
        for (a, b) in nbrs {
            if a < nx && b < ny && !seen[b * nx + a] && free(a, b) {
                seen[b * nx + a] = true;
                queue.push_back((a, b));
            }
        }
    }
    false
}

impl Scenario {
    /// The world of trial `seed`.
    pub fn world(&self, seed: u64) -> Result<World> {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5c3e_a410_0000_0000);
        match self {
            Scenario::Free => Ok(room("free")),
            Scenario::File(path) => Ok(World::load(path)?),
            Scenario::Single => {
                for _ in 0..100 {
                    let mut w = room("single");
                    let c = Vec2::new(rng.random_range(4.5..6.5), rng.random_range(-0.25..0.25));
                    w.obstacles.push(random_obstacle(&mut rng, c, 0));
                    if feasible(&w, FEASIBILITY_INFLATION_M) {
                        return Ok(w);
                    }
                }
                bail!("no feasible single-obstacle layout for seed {seed}")
            }
            Scenario::Multi => {
                'layout: for _ in 0..200 {
                    let mut w = room("multi");
                    let n = rng.random_range(4..=6usize);
                    while w.obstacles.len() < n {
                        let on_line = w.obstacles.len() < 2;
                        let c = Vec2::new(
                            rng.random_range(2.5..9.5),
                            if on_line {
                                rng.random_range(-0.3..0.3)
                            } else {
                                rng.random_range(-2.0..2.0)
                            },
                        );
                        let crowded = w.obstacles.iter().any(|o| {
                            let oc = match o.shape {
                                Shape::Box { center, .. } | Shape::Cylinder { center, .. } => {
                                    center
                                }
                            };
                            (oc - c).norm() < 1.4
                        });
                        if crowded {
                            continue;
                        }
                        let i = w.obstacles.len();
                        w.obstacles.push(random_obstacle(&mut rng, c, i));
                    }
                    if w.check_free("<generated>").is_err() {
                        continue 'layout;
                    }
                    if feasible(&w, FEASIBILITY_INFLATION_M) {
                        return Ok(w);
                    }
                }
                bail!("no feasible multi-obstacle layout for seed {seed}")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_worlds_are_deterministic_feasible_and_shaped() {
        for seed in 0..20 {
            let s = Scenario::Single.world(seed).unwrap();
            assert_eq!(s, Scenario::Single.world(seed).unwrap());
            assert_eq!(s.obstacles.len(), 1);
            assert!(feasible(&s, FEASIBILITY_INFLATION_M));
            let m = Scenario::Multi.world(seed).unwrap();
            assert!((4..=6).contains(&m.obstacles.len()));
            assert!(feasible(&m, FEASIBILITY_INFLATION_M));
            assert!(m.check_free("m").is_ok());
        }
        assert_ne!(
            Scenario::Multi.world(1).unwrap(),
            Scenario::Multi.world(2).unwrap()
        );
        assert!(Scenario::Free.world(3).unwrap().obstacles.is_empty());
    }

    #[test]
    fn a_blocking_wall_is_infeasible() {
        let mut w = room("blocked");
        w.obstacles.push(Obstacle {
            shape: Shape::Box {
                center: Vec2::new(5.0, 0.0),
                half: Vec2::new(0.2, 4.0),
                yaw: 0.0,
            },
            height: 1.0,
            texture: Texture::for_index(0),
        });
        assert!(!feasible(&w, 0.4));
        assert!(feasible(&room("free"), 0.4));
    }
}
