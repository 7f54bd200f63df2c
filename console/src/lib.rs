//! SemGeoNav's operator console: a terminal UI, run over SSH on the robot's computer, that
//! shows the bridge's telemetry and sends the operator's goal and start / stop / e-stop.
//!
//! - [`app`]: the state ([`app::App`]), the events that reach it and the messages it sends.
//! - [`action`]: the operator's actions and the key map.
//! - [`goals`]: goal images: listing, decoding, fitting the bridge's limits.
//! - [`routes`]: routes: loading one as thumbnails and the goal that follows it.
//! - [`link`]: the I/O threads (LCM telemetry, terminal input, tick) and the sender.
//! - [`ui`]: rendering, `impl Widget for &App`.
//! - [`theme`]: every style.
//!
//! Data flow: LCM bus thread (decode telemetry) + input thread (keys) + tick thread -> one
//! channel of [`app::Event`]s -> UI thread: [`app::App::handle`] -> [`app::Effect`]s ->
//! sender thread (encode, publish on the goal and operator channels); the screen is redrawn
//! from the state after each batch of events. The UI thread never touches a socket.

pub mod action;
pub mod app;
pub mod goals;
pub mod link;
pub mod routes;
pub mod theme;
pub mod ui;
