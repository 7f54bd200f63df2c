//! Transports: thin adapters that move encoded bytes; the wire formats live in
//! [`crate::msgs`].
//!
//! - [`lcm`]: publishing through liblcm, receiving through liblcm (`memq://`) or [`udpm`].
//! - [`udpm`]: the receiving side of LCM's UDP multicast provider, read by the bus thread.
//! - [`kernel_drops`]: datagrams the kernel dropped before the bridge could read them.
//! - [`multicast_route`]: where this computer routes an LCM multicast group, and whether
//!   that keeps other computers out.
//! - [`estop`]: the wireless e-stop on a USB serial adapter.
//! - [`go2`]: the Go2's sport service, state and video over DDS.
//!
//! May import [`crate::msgs`], [`crate::config`], [`crate::clock`], [`crate::realtime`] and
//! [`crate::sync`]; never the runtime.

pub mod estop;
pub mod go2;
pub mod kernel_drops;
pub mod lcm;
pub mod multicast_route;
pub mod udpm;
