//! Transports: thin adapters that move encoded bytes; the wire formats live in
//! [`crate::msgs`].

pub mod estop;
pub mod go2;
pub mod kernel_drops;
pub mod lcm;
pub mod route;
pub mod udpm;
