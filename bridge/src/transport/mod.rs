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
//! - [`ros2`]: ROS 2 messages, their CDR encoding and conversion, and the DDS node, without
//!   a ROS installation.
//!
//! May import [`crate::msgs`], [`crate::config`], [`crate::process::clock`], [`crate::process::realtime`],
//! [`crate::process::sync`], and for the ROS 2 conversions [`crate::convert`] and
//! [`crate::image_codec`]; never the runtime.

pub mod estop;
pub mod go2;
pub mod kernel_drops;
pub mod lcm;
pub mod multicast_route;
pub mod ros2;
pub mod udpm;
