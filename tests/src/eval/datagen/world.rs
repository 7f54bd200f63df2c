//! The randomized training worlds: their own generator and seed stream, so no evaluation
//! world is ever in the training set.

use anyhow::{Result, bail};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Vec2;
use semgeonav_core::geometry::{Pose2, wrap_angle};

use crate::sim::scenario::{FEASIBILITY_INFLATION_M, feasible, random_obstacle};
use crate::sim::world::{Obstacle, Shape, World};

fn obstacle_center(o: &Obstacle) -> Vec2 {
    match o.shape {
        Shape::Box { center, .. } | Shape::Cylinder { center, .. } => center,
    }
}

/// The randomized training world of `seed` (see the module docs).
pub fn training_world(seed: u64) -> Result<World> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7a41_d47a_0000_0000);
    for _ in 0..200 {
        let length = rng.random_range(7.0..16.0);
        let width = rng.random_range(4.5..9.0);
        let bmin = Vec2::new(-1.5, -width / 2.0);
        let bmax = Vec2::new(length - 1.5, width / 2.0);
        let margin = 0.9;
        let eval_like = rng.random_bool(0.5);
        let (start, goal) = if eval_like {
            let y0 = rng.random_range(-0.8..0.8);
            let s = Vec2::new(rng.random_range(-0.3..0.5), y0);
            let g = Vec2::new(
                bmax.x - rng.random_range(1.6..2.6),
                y0 + rng.random_range(-0.8..0.8),
            );
            (s, g)
        } else {
            let pick = |rng: &mut Pcg64Mcg| {
                Vec2::new(
                    rng.random_range(bmin.x + margin..bmax.x - margin),
                    rng.random_range(bmin.y + margin..bmax.y - margin),
                )
            };
            let s = pick(&mut rng);
            let g = pick(&mut rng);
            (s, g)
        };
        let separation = (goal - start).norm();
        if separation < 3.0 {
            continue;
        }
        let bearing = (goal.y - start.y).atan2(goal.x - start.x);
        let start_yaw = wrap_angle(
            bearing
                + if eval_like {
                    rng.random_range(-0.25..0.25)
                } else {
                    rng.random_range(-0.9..0.9)
                },
        );
        let mut w = World {
            name: format!("train-{seed}"),
            start: Pose2::new(start.x, start.y, start_yaw),
            goal: Pose2::new(goal.x, goal.y, bearing),
            bounds_min: bmin,
            bounds_max: bmax,
            wall_height: rng.random_range(1.5..3.0),
            obstacles: Vec::new(),
            palette: if rng.random_bool(0.2) {
                0
            } else {
                rng.random_range(1..10_000usize)
            },
        };
        let n = if rng.random_bool(0.2) {
            0
        } else {
            rng.random_range(1..=7usize)
        };
        let dir = (goal - start) / separation;
        let normal = Vec2::new(-dir.y, dir.x);
        let mut tries = 0;
        while w.obstacles.len() < n && tries < 100 {
            tries += 1;
            let c = if rng.random_bool(0.4) {
                start
                    + dir * rng.random_range(1.5..(separation - 1.0).max(1.6))
                    + normal * rng.random_range(-0.4..0.4)
            } else {
                Vec2::new(
                    rng.random_range(bmin.x + 0.5..bmax.x - 0.5),
                    rng.random_range(bmin.y + 0.5..bmax.y - 0.5),
                )
            };
            let near_ends = (c - start).norm() < 1.3 || (c - goal).norm() < 1.3;
            let crowded = w
                .obstacles
                .iter()
                .any(|o| (obstacle_center(o) - c).norm() < 1.2);
            if near_ends || crowded {
                continue;
            }
            let i = w.obstacles.len();
            w.obstacles
                .push(random_obstacle(&mut rng, c, i + 3 * w.palette));
        }
        if w.check_free("<training world>").is_err() || !feasible(&w, FEASIBILITY_INFLATION_M) {
            continue;
        }
        return Ok(w);
    }
    bail!("no feasible training world for seed {seed}")
}
