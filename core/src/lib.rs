//! # semgeonav-core
//!
//! Pure logic of SemGeoNav's geometric planning module (section 3.2 of the paper): depth
//! back-projection into a 2D obstacle set indexed by a KD-tree, TTC-based risk estimation
//! with emergency mode and side suppression, gradient-based refinement of the semantic
//! candidates under the five-term cost, argmin selection, temporal smoothing with increment
//! limits, and the waypoint -> (v, w) controller bounded by 0.4 m/s and 0.8 rad/s. Items are
//! tagged with the paper's equation numbers (eq. 1-15); `ARCHITECTURE.md` maps each equation
//! to its file and function.
//!
//! It also holds the model-independent parts of the semantic module (section 3.1): the DDPM
//! schedule and sampler, NoMaD's action decoding and image preprocessing ([`semantic`]).
//!
//! The crate does no I/O: frames, time stamps, candidates and configuration come in as
//! arguments, so the same code runs on the robot, in the simulator and in tests.
//!
//! Entry point: [`planner::Planner`], configured by [`config::Config`] (TOML, see
//! [`config`] for every key and its default).
//!
//! - [`config`]: `Config` (every section, TOML, validation naming the key) and `Mode`.
//! - [`geometry`]: depth frames, back-projection, the obstacle set and memory, TTC, depth
//!   health, poses.
//! - [`planner`]: one call per frame: reshaping, refinement under C(q), selection,
//!   smoothing.
//! - [`control`]: NoMaD's PD rule and the hard (v, w) bounds.
//! - [`semantic`]: the semantic module's model-independent parts and NoMaD on tract.
//! - [`image`]: the RGB image type, `RgbImage`.
//! - [`error`]: the crate's errors.

pub mod config;
pub mod control;
pub mod error;
pub mod geometry;
pub mod image;
pub mod planner;
pub mod semantic;

pub use config::{Config, Mode};
pub use error::{ConfigError, Error};
pub use image::RgbImage;

/// A 2D vector in the robot base frame: x forward, y left, metres.
pub type Vec2 = nalgebra::Vector2<f64>;
