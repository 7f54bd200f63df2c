//! # semgeonav-hil
//!
//! Every test double of SemGeoNav, and the tools that exercise the stack without a robot: a
//! simulated world and camera renderer, Go2-like robot kinematics, the paper's scenarios, the
//! goal-knowing oracle, the simulated robot as an LCM endpoint, the mocked Go2 over DDS, the
//! main job's wiring and the closed-loop evaluation that reproduces the paper's experiments.
//! It depends on the bridge and the core; neither depends on it.
//!
//! - [`world`]: rooms, obstacles, textures, ray casting, collision and clearance.
//! - [`render`]: depth (u16 mm, noise, dropouts) and RGB frames from the robot's camera.
//! - [`robot`]: unicycle kinematics with limits, response lag and the Move timeout.
//! - [`go2_sport`]: the Go2's sport service as a state machine (the mocked Go2's robot side).
//! - [`go2_endpoint`]: the robot's side of the sport service over DDS (the mock's endpoint).
//! - [`mock_go2`]: the mocked Go2: that state machine over DDS (`semgeonav-hil mock-go2`).
//! - [`sim`]: the simulated robot and cameras as an LCM endpoint (`semgeonav-hil sim-robot`,
//!   and in-process for the main job `semgeonav-hil sim`).
//! - [`network`]: the guard that keeps these doubles off any network that could reach a robot.
//! - [`scenario`]: `free`, `single`, `multi` (seeded, always feasible) or a world file.
//! - [`candidates`]: the goal-knowing oracle candidate source.
//! - [`datagen`]: expert trajectories in randomized worlds for training (the goal expert and
//!   the route expert).
//! - [`dagger`]: on-policy relabelling: the learned system drives, the route expert labels.
//! - [`route_rec`]: routes (node images for topological navigation) recorded by the expert.
//! - [`episode`]: one episode's stepping and end conditions (goal, time limit, collision).
//! - [`eval`]: closed-loop episodes, batch evaluation, the paper's tables.
//! - [`plot`]: top-down PNG maps of trials.
//! - [`bins`]: where the workspace's binaries are, for tests that run them.

pub mod bins;
pub mod candidates;
pub mod dagger;
pub mod datagen;
pub mod episode;
pub mod eval;
pub mod go2_endpoint;
pub mod go2_sport;
pub mod mock_go2;
pub mod network;
pub mod plot;
pub mod render;
pub mod robot;
pub mod route_rec;
pub mod scenario;
pub mod sim;
pub mod sim_ros2;
pub mod world;
