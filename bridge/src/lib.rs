//! SemGeoNav's on-robot runtime. Nothing here simulates: the simulator, the mocked Go2 and
//! every other test double live in `semgeonav-hil`, which depends on this crate.
//!
//! - [`msgs`]: the LCM message types of `bridge/lcm/*.lcm`, encoded and decoded on bytes with
//!   the fingerprints `lcm-gen` computes.
//! - [`transport`]: the byte movers: LCM (liblcm and its UDP multicast), the Go2's DDS,
//!   ROS 2 without a ROS installation, the serial e-stop, the multicast route check.
//! - [`convert`]: wire messages to planner and simulator types, with their checks.
//! - [`image_codec`]: PNG and JPEG decoding to RGB (and 16-bit grey), size-limited.
//! - [`cli`]: command-line value parsers shared by the binaries.
//! - [`config`]: the TOML configuration (`bridge/config/default.toml`).
//! - [`process`]: the clock, the lock helper, real-time scheduling, signals, systemd
//!   notifications, logging.
//! - [`safety`]: the safety monitor (deadlines, operator stop and e-stop, latches), the
//!   operator key and signatures, robot health (battery, motors).
//! - [`runtime`]: the semantic and geometric loops.
//! - [`model_dir`]: model directories on disk (`model.toml` and its graphs).
//! - [`plan`], [`png_io`]: the offline planner on a depth PNG (`semgeonav-bridge plan`).
//! - [`dataset`]: visualnav-transformer datasets: the trajectory writer (JPEG frames +
//!   pickle) and the live recorder (`semgeonav-bridge record`).
//! - [`route`]: routes for topological navigation (numbered node images, `route.toml`), and
//!   recording one while the robot is driven (`semgeonav-bridge record-route`).
//! - [`fieldlog`]: field logs in the LCM log file format (writer thread, reader), their file
//!   names and retention, and the
//!   plots of a replayed one.
//! - [`foxglove`]: a field log as an MCAP file in Foxglove's schemas
//!   (`semgeonav-bridge export`), and the same topics live on a Foxglove WebSocket server
//!   (`[foxglove]`).
//!
//! Data flow: depth / RGB / odometry / goal / operator packets -> bus thread (size check,
//! decode, count malformed) -> geometric queue or latest-value slots -> semantic loop
//! (candidates at the model's rate) and geometric loop (per depth frame: TTC, refinement of the
//! odometry-moved candidates, selection, smoothing, bounded (v, w)) -> safety monitor ->
//! velocity command and telemetry out.

pub mod cli;
pub mod config;
pub mod convert;
pub mod dataset;
pub mod fieldlog;
pub mod foxglove;
pub mod image_codec;
pub mod model_dir;
pub mod msgs;
pub mod plan;
pub mod png_io;
pub mod process;
pub mod route;
pub mod runtime;
pub mod safety;
pub mod transport;
