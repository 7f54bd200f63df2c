//! Routes for the route picker: a route directory of the bridge's `semantic.route_root`
//! loaded as node thumbnails, and the `goal_selection_t` that asks the bridge to follow it.
//!
//! The console runs on the robot's computer (over SSH), so it lists and loads the same
//! routes the bridge follows; a route goal carries only the route's name and the destination
//! node, and the bridge loads the route from its own `semantic.route_root`. Routes are read
//! with the bridge's own loader ([`semgeonav_bridge::route::Route::load`]), so a route the
//! picker shows is one the bridge accepts, and a bad one is refused here with the same
//! message naming the file.

use std::path::Path;

use semgeonav_bridge::msgs::{GoalSelection, RgbImage as RgbMessage};
use semgeonav_bridge::route::{Route, RouteError};
use semgeonav_core::image::RgbImage;

use crate::goals::{GoalImage, fit};

/// The name of a route recorded at `utime` (µs since the Unix epoch):
/// `route-YYYYMMDD-HHMMSS`, UTC.
pub fn name_at(utime: i64) -> String {
    format!(
        "route-{}",
        semgeonav_bridge::process::clock::utc_stamp(utime.div_euclid(1_000_000))
    )
}

/// Longest side of a node thumbnail, pixels (a terminal cell shows 1 x 2 of them).
pub const THUMB_SIDE: usize = 64;

/// A route loaded for the picker.
#[derive(Debug, Clone, PartialEq)]
pub struct RoutePreview {
    /// The route's name (its directory's name).
    pub name: String,
    /// Node thumbnails, node 0 first.
    pub nodes: Vec<RgbImage>,
    /// The node images' size, pixels.
    pub size: (u32, u32),
    /// Distance between nodes when recorded, metres (`route.toml`).
    pub spacing_m: Option<f64>,
    /// Time between nodes when recorded, seconds (`route.toml`).
    pub spacing_s: Option<f64>,
}

/// Loads route `name` of `root` as thumbnails.
pub fn load(root: &Path, name: &str) -> Result<std::sync::Arc<RoutePreview>, RouteError> {
    let route = Route::load_named(root, name, semgeonav_bridge::convert::SIZE_LIMIT)?;
    let size = route.nodes.first().map_or((0, 0), |n| (n.width, n.height));
    let nodes = route
        .nodes
        .into_iter()
        .map(|n| fit(n.clone(), name, usize::MAX, THUMB_SIDE).unwrap_or(n))
        .collect();
    Ok(std::sync::Arc::new(RoutePreview {
        name: name.to_owned(),
        nodes,
        size,
        spacing_m: route.meta.spacing_m,
        spacing_s: route.meta.spacing_s,
    }))
}

impl RoutePreview {
    /// The `goal_selection_t` asking the bridge to follow this route to `node` (unsigned: the
    /// outbox signs it at every send). It carries no image: the bridge has the route.
    pub fn selection(&self, node: usize, goal_id: i64, utime: i64, source: &str) -> GoalSelection {
        GoalSelection {
            utime,
            goal_id,
            name: format!("route {} to node {node}", self.name),
            image: RgbMessage {
                utime,
                encoding: RgbMessage::ENCODING_RGB8,
                ..RgbMessage::default()
            },
            route: self.name.clone(),
            destination: i32::try_from(node).unwrap_or(i32::MAX),
            source: source.to_owned(),
            ..GoalSelection::default()
        }
    }

    /// Node `node`'s thumbnail as the sent goal's preview.
    pub fn node_image(&self, node: usize) -> GoalImage {
        let image = self.nodes.get(node).cloned().unwrap_or(RgbImage {
            width: 0,
            height: 0,
            data: Vec::new(),
        });
        GoalImage {
            name: format!("{} node {node}", self.name),
            image,
            source_size: self.size,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recording_names_are_the_utc_time() {
        assert_eq!(name_at(0), "route-19700101-000000");
        // 2026-12-15 22:41:34 UTC.
        assert_eq!(name_at(1_797_374_494_000_000), "route-20261215-224134");
        // 2000-02-29 (a leap day) 23:59:59.
        assert_eq!(name_at(951_868_799_999_999), "route-20000229-235959");
    }
}
