//! The `semgeonav-hil` subcommands, each its arguments and its `run`.
//!
//! - [`args`]: the enumerations several subcommands take (`ScenarioName`, `--method`).
//! - [`eval`]: `eval`, the paper's experiments.
//! - [`datagen`]: `datagen`, training data from the experts (and `--dagger`).
//! - [`model`]: `infer` and `bench-model`.
//! - [`route`]: `route`, a route recorded in simulation.
//! - [`sim`]: `sim`, the main job (and what the three simulator commands share).
//! - [`endpoints`]: `sim-robot` and `mock-go2`, the hardware-in-the-loop endpoints.

pub mod args;
pub mod datagen;
pub mod endpoints;
pub mod eval;
pub mod model;
pub mod route;
pub mod sim;
