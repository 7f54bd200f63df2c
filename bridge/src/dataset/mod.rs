//! Datasets in visualnav-transformer's format, for training the semantic module.
//!
//! - [`writer`]: the trajectory writer (JPEG frames and `traj_data.pkl`), shared with the
//!   simulator's data generation.
//! - [`record`]: the recorder: live RGB frames and odometry from the bridge's channels
//!   (`semgeonav-bridge record`).
//!
//! May import [`crate::msgs`], [`crate::convert`], [`crate::image_codec`],
//! [`crate::config`], [`crate::process`] and the LCM subscriptions of [`crate::transport`];
//! never the runtime.

pub mod record;
pub mod writer;
