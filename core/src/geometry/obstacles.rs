//! The local obstacle set P_t = {p_j} (paper eq. 7) in the robot frame, indexed by a kiddo
//! KD-tree for the nearest-obstacle queries of the collision and clearance terms.
//!
//! An empty set is valid and means "no obstacle": every distance is `f64::INFINITY`.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::Vec2;
use crate::error::Error;

/// The nearest obstacle point to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// The obstacle point, robot frame, metres.
    pub point: Vec2,
    /// Euclidean distance from the query, metres.
    pub distance: f64,
}

/// Obstacle points with a KD-tree over them.
pub struct ObstacleSet {
    points: Vec<[f64; 2]>,
    tree: Option<ImmutableKdTree<f64, 2>>,
}

impl std::fmt::Debug for ObstacleSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleSet")
            .field("points", &self.points.len())
            .finish()
    }
}

impl ObstacleSet {
    /// The empty set: no obstacles.
    pub fn empty() -> Self {
        Self {
            points: Vec::new(),
            tree: None,
        }
    }

    /// Builds the set and its KD-tree; every coordinate must be finite.
    pub fn new(points: Vec<[f64; 2]>) -> Result<Self, Error> {
        if let Some((index, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::InvalidObstacle {
                index,
                x: p[0],
                y: p[1],
            });
        }
        if points.is_empty() {
            return Ok(Self::empty());
        }
        let tree = ImmutableKdTree::new_from_slice(&points)
            .map_err(|e| Error::ObstacleIndex(format!("{e:?}")))?;
        Ok(Self {
            points,
            tree: Some(tree),
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points, robot frame, metres.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Nearest obstacle point to `q`, `None` when the set is empty.
    pub fn nearest(&self, q: &Vec2) -> Option<Nearest> {
        let tree = self.tree.as_ref()?;
        let r = tree
            .query(&[q.x, q.y])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let p = self.points.get(r.item as usize)?;
        Some(Nearest {
            point: Vec2::new(p[0], p[1]),
            distance: r.distance.sqrt(),
        })
    }

    /// Distance from `q` to the nearest obstacle; infinite when the set is empty.
    pub fn nearest_distance(&self, q: &Vec2) -> f64 {
        self.nearest(q).map_or(f64::INFINITY, |n| n.distance)
    }

    /// All points within `radius` of `q`, in no particular order.
    pub fn within(&self, q: &Vec2, radius: f64) -> Vec<Vec2> {
        let mut out = Vec::new();
        self.within_into(q, radius, &mut out);
        out
    }

    /// [`Self::within`] into `out` (cleared first), which keeps its allocation for the
    /// next query.
    pub fn within_into(&self, q: &Vec2, radius: f64, out: &mut Vec<Vec2>) {
        out.clear();
        let Some(tree) = self.tree.as_ref() else {
            return;
        };
        // Streamed: no result vector per query.
        tree.query(&[q.x, q.y])
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .with_points()
            .visit(|r| out.push(Vec2::new(r.point[0], r.point[1])));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_set_means_infinite_distance() {
        let s = ObstacleSet::new(Vec::new()).unwrap();
        assert!(s.is_empty());
        assert_eq!(s.nearest_distance(&Vec2::new(1.0, 2.0)), f64::INFINITY);
        assert!(s.nearest(&Vec2::zeros()).is_none());
        assert!(s.within(&Vec2::zeros(), 10.0).is_empty());
    }

    #[test]
    fn nearest_matches_brute_force() {
        let pts: Vec<[f64; 2]> = (0..200)
            .map(|i| {
                let a = i as f64 * 0.37;
                [3.0 * a.cos() + 0.01 * i as f64, 2.0 * a.sin()]
            })
            .collect();
        let s = ObstacleSet::new(pts.clone()).unwrap();
        for q in [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.5, -1.0),
            Vec2::new(-4.0, 3.0),
        ] {
            let brute = pts
                .iter()
                .map(|p| ((p[0] - q.x).powi(2) + (p[1] - q.y).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min);
            let n = s.nearest(&q).unwrap();
            assert!((n.distance - brute).abs() < 1e-12);
            assert!(((n.point - q).norm() - brute).abs() < 1e-12);
        }
        // (3, 0) is the first point; distance from (0, 0) of a 3-4-5 triangle.
        let s = ObstacleSet::new(vec![[3.0, 4.0], [10.0, 0.0]]).unwrap();
        assert!((s.nearest_distance(&Vec2::zeros()) - 5.0).abs() < 1e-12);
        assert_eq!(s.within(&Vec2::zeros(), 5.0).len(), 1);
    }

    #[test]
    fn non_finite_points_are_rejected() {
        let err = ObstacleSet::new(vec![[0.0, 0.0], [f64::NAN, 1.0]]).unwrap_err();
        assert!(matches!(err, Error::InvalidObstacle { index: 1, .. }));
    }
}
