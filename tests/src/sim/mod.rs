//! The simulator: what stands in for the world, the cameras and the robot's body.
//!
//! - [`world`]: rooms, obstacles, textures, ray casting, collision and clearance.
//! - [`render`]: depth (u16 mm, noise, dropouts) and RGB frames from the robot's camera.
//! - [`robot`]: unicycle kinematics with limits, response lag and the Move timeout.
//! - [`scenario`]: `free`, `single`, `multi` (seeded, always feasible) or a world file.
//! - [`oracle`]: the goal-knowing oracle candidate source.
//! - [`episode`]: one episode's stepping and end conditions (goal, time limit, collision),
//!   shared by the evaluation and the real-time endpoint.
//! - [`endpoint`]: the simulated robot and cameras as an LCM endpoint
//!   (`semgeonav-hil sim-robot`, and in-process for the main job `semgeonav-hil sim`).
//! - [`ros2`]: the simulated robot's ROS 2 side (`sim-robot --ros2`).

pub mod endpoint;
pub mod episode;
pub mod oracle;
pub mod render;
pub mod robot;
pub mod ros2;
pub mod scenario;
pub mod world;
