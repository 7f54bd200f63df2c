//! The experts' global planner: a cost-to-goal field on a 0.1 m grid over the known map
//! that prefers clearance (and, for the route expert, the reference route).

use std::collections::BinaryHeap;

use semgeonav_core::Vec2;

use crate::sim::world::World;

/// Cost-to-goal over a grid of the known map: the expert's global planner.
#[derive(Debug, Clone)]
pub struct CostField {
    min: Vec2,
    res: f64,
    nx: usize,
    ny: usize,
    cost: Vec<f64>,
}

/// Cells closer than this to an obstacle or wall are not traversable, metres.
const HARD_CLEARANCE_M: f64 = 0.22;
/// Below this clearance each step costs more, metres.
const SOFT_CLEARANCE_M: f64 = 0.75;

#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.0.total_cmp(&self.0)
    }
}

impl CostField {
    /// Dijkstra from the goal over an 8-connected 0.1 m grid; steps near obstacles cost more.
    pub fn new(world: &World) -> Self {
        Self::with_extra(world, &|_| 0.0)
    }

    /// As [`Self::new`], with each step's cost per metre raised by `extra` at the cell it
    /// enters.
    pub fn with_extra(world: &World, extra: &dyn Fn(Vec2) -> f64) -> Self {
        let res = 0.1;
        let min = world.bounds_min;
        let size = world.bounds_max - world.bounds_min;
        let nx = (size.x / res).ceil().max(1.0) as usize;
        let ny = (size.y / res).ceil().max(1.0) as usize;
        let clearance: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let p = min + Vec2::new((k % nx) as f64 + 0.5, (k / nx) as f64 + 0.5) * res;
                let wall = (p.x - world.bounds_min.x)
                    .min(world.bounds_max.x - p.x)
                    .min(p.y - world.bounds_min.y)
                    .min(world.bounds_max.y - p.y);
                world
                    .obstacles
                    .iter()
                    .map(|o| o.shape.distance_to_point(p))
                    .fold(wall, f64::min)
            })
            .collect();
        let surcharge: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let p = min + Vec2::new((k % nx) as f64 + 0.5, (k / nx) as f64 + 0.5) * res;
                extra(p).max(0.0)
            })
            .collect();
        let mut field = Self {
            min,
            res,
            nx,
            ny,
            cost: vec![f64::INFINITY; nx * ny],
        };
        let Some(goal) = field.cell(world.goal.position()) else {
            return field;
        };
        let mut heap = BinaryHeap::from([Node(0.0, goal)]);
        field.cost[goal] = 0.0;
        while let Some(Node(c, k)) = heap.pop() {
            if c > field.cost[k] {
                continue;
            }
            let (i, j) = ((k % nx) as i64, (k / nx) as i64);
            for (di, dj) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                    continue;
                }
                let n = b as usize * nx + a as usize;
                if clearance[n] < HARD_CLEARANCE_M {
                    continue;
                }
                let len = res * if di != 0 && dj != 0 { 2f64.sqrt() } else { 1.0 };
                let penalty = 1.0 + 6.0 * (SOFT_CLEARANCE_M - clearance[n]).max(0.0) + surcharge[n];
                let nc = c + len * penalty;
                if nc < field.cost[n] {
                    field.cost[n] = nc;
                    heap.push(Node(nc, n));
                }
            }
        }
        field
    }

    /// Cells within `r` cells of cell `k` along both axes (`k` included), row by row.
    fn cells_around(&self, k: usize, r: usize) -> impl Iterator<Item = usize> + '_ {
        let (i, j) = (k % self.nx, k / self.nx);
        let cols = i.saturating_sub(r)..=(i + r).min(self.nx - 1);
        (j.saturating_sub(r)..=(j + r).min(self.ny - 1))
            .flat_map(move |b| cols.clone().map(move |a| b * self.nx + a))
    }

    fn cell(&self, p: Vec2) -> Option<usize> {
        let i = ((p.x - self.min.x) / self.res).floor();
        let j = ((p.y - self.min.y) / self.res).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    fn center(&self, k: usize) -> Vec2 {
        self.min + Vec2::new((k % self.nx) as f64 + 0.5, (k / self.nx) as f64 + 0.5) * self.res
    }

    /// Cost to the goal from `p` (infinite where unreachable or outside).
    pub fn cost_at(&self, p: Vec2) -> f64 {
        self.cell(p).map_or(f64::INFINITY, |k| self.cost[k])
    }

    /// The point `lookahead` metres down the descent path from `p`, or `None` where `p` has
    /// no path to the goal.
    pub fn lookahead(&self, p: Vec2, lookahead: f64) -> Option<Vec2> {
        let mut k = self.cell(p)?;
        if !self.cost[k].is_finite() {
            // Start from the cheapest reachable cell within 0.3 m (the first of equals).
            k = self
                .cells_around(k, 3)
                .filter(|&n| self.cost[n].is_finite())
                .min_by(|&a, &b| self.cost[a].total_cmp(&self.cost[b]))?;
        }
        let mut walked = 0.0;
        let mut at = self.center(k);
        while walked < lookahead && self.cost[k] > 0.0 {
            let mut next = k;
            for n in self.cells_around(k, 1) {
                if self.cost[n] < self.cost[next] {
                    next = n;
                }
            }
            if next == k {
                break;
            }
            let c = self.center(next);
            walked += (c - at).norm();
            at = c;
            k = next;
        }
        Some(at)
    }
}
