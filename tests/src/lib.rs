//! # semgeonav-hil
//!
//! Tools and tests that exercise the SemGeoNav stack without a robot: a simulated world and
//! camera renderer, Go2-like robot kinematics, the paper's scenarios, candidate sources and
//! the closed-loop evaluation that reproduces the paper's experiments.
//!
//! - [`world`]: rooms, obstacles, textures, ray casting, collision and clearance.
//! - [`render`]: depth (u16 mm, noise, dropouts) and RGB frames from the robot's camera.
//! - [`robot`]: unicycle kinematics with limits, response lag and the Move timeout.
//! - [`go2_sport`]: the Go2's sport service as a state machine (the mocked Go2 endpoint's
//!   robot side; `semgeonav-bridge mock-go2` carries it over DDS).
//! - [`scenario`]: `free`, `single`, `multi` (seeded, always feasible) or a world file.
//! - [`candidates`]: the candidate-source trait and the goal-knowing oracle.
//! - [`model_source`]: model directories on disk and the learned policy as a source.
//! - [`plan`]: the offline planner on a depth PNG (`semgeonav-hil plan`, `semgeonav-bridge plan`).
//! - [`png_io`]: PNG decoding for the command-line tools.
//! - [`dataset`]: the visualnav-transformer trajectory writer (JPEG frames + pickle).
//! - [`datagen`]: expert trajectories in randomized worlds for training.
//! - [`eval`]: closed-loop episodes, batch evaluation, the paper's tables.
//! - [`plot`]: top-down PNG maps of trials.

pub mod candidates;
pub mod datagen;
pub mod dataset;
pub mod eval;
pub mod go2_sport;
pub mod model_source;
pub mod plan;
pub mod plot;
pub mod png_io;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod world;
