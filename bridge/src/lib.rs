//! SemGeoNav's on-robot runtime.
//!
//! - [`msgs`]: the LCM message types of `bridge/lcm/*.lcm`, encoded and decoded on bytes with
//!   the fingerprints `lcm-gen` computes.
//! - [`transport`]: the byte movers (LCM through liblcm).
//! - [`convert`]: wire messages to planner and simulator types, with their checks.
//! - [`go2link`]: the Go2 sport-request sequence around the velocity commands (pure).
//! - [`config`]: the TOML configuration (`bridge/config/default.toml`).
//! - [`safety`]: the safety monitor (deadlines, operator stop and e-stop, latches).
//! - [`runtime`]: the semantic and geometric loops.
//! - [`sim`]: the simulated robot and cameras as an LCM endpoint.
//! - [`mock_go2`]: the mocked Go2 (the sport service over DDS) that can drive the simulator's
//!   robot in place of LCM commands.
//! - [`notify`]: systemd readiness and watchdog notifications.
//! - [`record`]: the dataset recorder (visualnav-transformer format, the datagen writer).
//!
//! Data flow: depth / RGB / odometry / goal / operator packets -> bus thread (size check,
//! decode, count malformed) -> geometric queue or latest-value slots -> semantic loop
//! (candidates at the model's rate) and geometric loop (per depth frame: TTC, refinement of the
//! odometry-moved candidates, selection, smoothing, bounded (v, w)) -> safety monitor ->
//! velocity command and telemetry out.

pub mod config;
pub mod convert;
pub mod go2link;
pub mod mock_go2;
pub mod msgs;
pub mod notify;
pub mod record;
pub mod runtime;
pub mod safety;
pub mod sim;
pub mod transport;
