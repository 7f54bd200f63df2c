//! # semgeonav-hil
//!
//! Every test double of SemGeoNav, and the tools that exercise the stack without a robot: a
//! simulated world and camera renderer, Go2-like robot kinematics, the paper's scenarios, the
//! goal-knowing oracle, the simulated robot as an LCM endpoint, the mocked Go2 over DDS, the
//! main job's wiring and the closed-loop evaluation that reproduces the paper's experiments.
//! It depends on the bridge and the core; neither depends on it.
//!
//! - [`sim`]: the simulator: worlds, rendering, robot kinematics, scenarios, the oracle, one
//!   episode's bookkeeping, and the simulated robot as an LCM (and ROS 2) endpoint.
//! - [`go2`]: the Go2 doubles: its sport service as a state machine, the robot's side of the
//!   sport service over DDS, and the mocked Go2 made of the two.
//! - [`eval`]: closed-loop evaluation and the paper's tables, training data (the experts,
//!   DAgger relabelling, recorded routes) and the trial plots.
//! - [`network`]: the guard that keeps these doubles off any network that could reach a robot.
//! - [`bins`]: where the workspace's binaries are, for tests that run them.
//!
//! The command line (`semgeonav-hil`, `src/main.rs` and `src/cli/`) is the binary's own.
//! `sim` may import `go2` (the endpoint drives the mocked Go2's body) and `network`; `eval`
//! imports `sim`; `go2` imports no other module of this crate.

pub mod bins;
pub mod eval;
pub mod go2;
pub mod network;
pub mod sim;
