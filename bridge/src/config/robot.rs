//! `[robot]` with `[robot.go2]`, `[robot.rc_command]` and `[robot.health]`: where velocity
//! commands go, the settings of each kind of robot link, and the robot-health thresholds.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// Where velocity commands go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkKind {
    /// `velocity_command_t` on `lcm.channels.command` only.
    #[default]
    Lcm,
    /// Also the Go2's sport service over DDS (`[robot.go2]`), with odometry from its
    /// SportModeState.
    Go2,
    /// Also `rc_command_lcmt` on `[robot.rc_command] channel`, for LCM locomotion stacks in the
    /// style of walk-these-ways; odometry from `lcm.channels.state`.
    RcCommand,
    /// Also `geometry_msgs/Twist` (or `TwistStamped`) on `ros2.cmd_vel_topic`, for a ROS 2
    /// robot driver; odometry from `[inputs] state`.
    Ros2,
}

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// `lcm`, `go2`, `rc_command` or `ros2`.
    pub link: LinkKind,
    /// The Go2 DDS link.
    pub go2: Go2LinkConfig,
    /// The `rc_command_lcmt` output.
    pub rc_command: RcCommandConfig,
    /// Robot health thresholds (the Go2's `rt/lowstate`, with `link = "go2"`).
    pub health: HealthConfig,
}

/// `[robot.go2]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Go2LinkConfig {
    /// DDS domain (the Go2 uses 0).
    pub domain_id: u16,
    /// The local networks DDS may use, each an interface name (`eth0`) or one of this
    /// computer's IPv4 addresses (`192.168.123.99`): discovery and data go only through them.
    /// Empty: every interface.
    pub networks: Vec<String>,
}

/// `[robot.rc_command]`: joystick-style velocity for walk-these-ways style stacks, which
/// read forward speed as `left_stick[1] * forward_scale` and yaw rate as
/// `-right_stick[0] * yaw_scale`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RcCommandConfig {
    /// LCM channel.
    pub channel: String,
    /// Forward speed at full stick (the stack's own scale), m/s.
    pub forward_scale_mps: f64,
    /// Yaw rate at full stick, rad/s.
    pub yaw_scale_rps: f64,
}

impl Default for RcCommandConfig {
    fn default() -> Self {
        Self {
            channel: "rc_command".into(),
            forward_scale_mps: 1.0,
            yaw_scale_rps: 1.0,
        }
    }
}

/// `[robot.health]`: the thresholds of the robot-health checks
/// ([`crate::safety::robot_health`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HealthConfig {
    /// Low-battery warning at or below this state of charge, percent.
    pub battery_low_pct: f64,
    /// The robot is stopped at or below this state of charge, percent.
    pub battery_critical_pct: f64,
    /// Warm-motor warning at or above this temperature, degrees C.
    pub motor_warn_c: f64,
    /// The robot is stopped at or above this temperature, degrees C.
    pub motor_critical_c: f64,
}

impl Default for HealthConfig {
    fn default() -> Self {
        Self {
            battery_low_pct: 25.0,
            battery_critical_pct: 10.0,
            motor_warn_c: 70.0,
            motor_critical_c: 85.0,
        }
    }
}

impl HealthConfig {
    /// Checks the thresholds' ranges and order.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: &str, message: String| {
            ConfigError::invalid(&format!("robot.health.{key}"), message)
        };
        for (key, v) in [
            ("battery_low_pct", self.battery_low_pct),
            ("battery_critical_pct", self.battery_critical_pct),
        ] {
            if !(0.0..=100.0).contains(&v) {
                return Err(bad(key, format!("must be within 0 and 100 %, got {v}")));
            }
        }
        if self.battery_critical_pct > self.battery_low_pct {
            return Err(bad(
                "battery_critical_pct",
                format!(
                    "must not exceed battery_low_pct ({}), got {}",
                    self.battery_low_pct, self.battery_critical_pct
                ),
            ));
        }
        for (key, v) in [
            ("motor_warn_c", self.motor_warn_c),
            ("motor_critical_c", self.motor_critical_c),
        ] {
            if !(20.0..=150.0).contains(&v) {
                return Err(bad(key, format!("must be within 20 and 150 C, got {v}")));
            }
        }
        if self.motor_warn_c > self.motor_critical_c {
            return Err(bad(
                "motor_warn_c",
                format!(
                    "must not exceed motor_critical_c ({}), got {}",
                    self.motor_critical_c, self.motor_warn_c
                ),
            ));
        }
        Ok(())
    }
}

impl RobotConfig {
    /// Checks the section and its subsections.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        self.health.validate()?;
        let go2 = &self.go2;
        if go2.networks.len() > 16 {
            return Err(ConfigError::invalid(
                "robot.go2.networks",
                format!("at most 16 entries, got {}", go2.networks.len()),
            ));
        }
        let rc = &self.rc_command;
        for (key, scale) in [
            ("robot.rc_command.forward_scale_mps", rc.forward_scale_mps),
            ("robot.rc_command.yaw_scale_rps", rc.yaw_scale_rps),
        ] {
            if !(scale.is_finite() && scale > 0.0 && scale <= 10.0) {
                return Err(ConfigError::invalid(
                    key,
                    format!("must be within 0 and 10, got {scale}"),
                ));
            }
        }
        for (i, net) in go2.networks.iter().enumerate() {
            if net.trim().is_empty() || net.len() > 64 {
                return Err(ConfigError::invalid(
                    &format!("robot.go2.networks[{i}]"),
                    "must be an interface name or an IPv4 address",
                ));
            }
        }
        if go2.domain_id > 232 {
            return Err(ConfigError::invalid(
                "robot.go2.domain_id",
                format!("DDS domains are 0-232, got {}", go2.domain_id),
            ));
        }
        Ok(())
    }
}
