//! The Go2 doubles, for the hardware-in-the-loop tests of the bridge's Go2 link.
//!
//! - [`sport`]: the Go2's sport service as a state machine (the mocked Go2's robot side).
//! - [`endpoint`]: the robot's side of the sport service over DDS (requests in,
//!   SportModeState out), from the bridge's DDS building blocks.
//! - [`mock`]: the mocked Go2: that state machine over DDS, driving the simulator's body
//!   (`semgeonav-hil mock-go2`).

pub mod endpoint;
pub mod mock;
pub mod sport;
