//! ROS 2 without a ROS installation: the messages the bridge reads and writes, their CDR
//! encoding, their conversion to the bridge's inputs, and DDS endpoints that follow ROS 2's
//! naming rules (topic `/camera/depth` as DDS topic `rt/camera/depth`, type
//! `sensor_msgs/msg/Image` as `sensor_msgs::msg::dds_::Image_`) on rustdds.
//!
//! | module | what |
//! |---|---|
//! | [`cdr`] | plain CDR (XCDR1) reader and writer |
//! | [`msg`] | `Image`, `CompressedImage`, `CameraInfo`, `Odometry`, `Twist`, `TwistStamped` |
//! | [`convert`] | images, camera info and odometry to depth frames, RGB messages and poses |
//! | [`node`] | the DDS participant, raw-sample readers and writers, ROS 2 topic names and QoS |

pub mod cdr;
pub mod convert;
pub mod msg;
pub mod node;
