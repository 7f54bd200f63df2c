//! # semgeonav-hil
//!
//! Tools and tests that exercise the SemGeoNav stack without a robot: a simulated world and
//! camera renderer, Go2-like robot kinematics, the paper's scenarios, candidate sources and
//! the closed-loop evaluation that reproduces the paper's experiments.
//!
//! - [`world`]: rooms, obstacles, textures, ray casting, collision and clearance.
//! - [`render`]: depth (u16 mm, noise, dropouts) and RGB frames from the robot's camera.

pub mod render;
pub mod world;
