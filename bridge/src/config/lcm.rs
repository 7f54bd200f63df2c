//! `[lcm]`, `[lcm.channels]` and `[lcm.limits]`: the LCM provider, the channel names and
//! the largest payload each input stream may carry.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// `[lcm]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LcmConfig {
    /// liblcm provider URL: `udpm://group:port?ttl=0...` or `memq://` (in-process).
    pub url: String,
    /// Channel names.
    pub channels: Channels,
    /// Payload limits.
    pub limits: Limits,
    /// Run even when the `udpm://` group is routed to an interface other than loopback, where
    /// other computers can send depth, odometry and operator messages (false: refuse).
    pub allow_lan: bool,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304".into(),
            channels: Channels::default(),
            limits: Limits::default(),
            allow_lan: false,
        }
    }
}

/// `[lcm.channels]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channels {
    /// Depth frames in (`depth_image_t`).
    pub depth: String,
    /// Colour frames in (`rgb_image_t`).
    pub rgb: String,
    /// Odometry in (`robot_state_t`).
    pub state: String,
    /// Goal images in (`goal_selection_t`).
    pub goal: String,
    /// Operator commands in (`operator_command_t`).
    pub operator: String,
    /// Velocity commands out (`velocity_command_t`).
    pub command: String,
    /// Telemetry out (`telemetry_t`).
    pub telemetry: String,
}

impl Default for Channels {
    fn default() -> Self {
        Self {
            depth: "SEMGEONAV_DEPTH".into(),
            rgb: "SEMGEONAV_RGB".into(),
            state: "SEMGEONAV_STATE".into(),
            goal: "SEMGEONAV_GOAL".into(),
            operator: "SEMGEONAV_OPERATOR".into(),
            command: "SEMGEONAV_COMMAND".into(),
            telemetry: "SEMGEONAV_TELEMETRY".into(),
        }
    }
}

impl Channels {
    /// `(key, name)` of every channel.
    pub fn all(&self) -> [(&'static str, &str); 7] {
        [
            ("depth", &self.depth),
            ("rgb", &self.rgb),
            ("state", &self.state),
            ("goal", &self.goal),
            ("operator", &self.operator),
            ("command", &self.command),
            ("telemetry", &self.telemetry),
        ]
    }

    /// The same channels with `prefix` in front of every name.
    pub fn with_prefix(&self, prefix: &str) -> Self {
        let p = |s: &str| format!("{prefix}{s}");
        Self {
            depth: p(&self.depth),
            rgb: p(&self.rgb),
            state: p(&self.state),
            goal: p(&self.goal),
            operator: p(&self.operator),
            command: p(&self.command),
            telemetry: p(&self.telemetry),
        }
    }
}

/// `[lcm.limits]`: payloads above these are counted as malformed and dropped undecoded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Depth frame, bytes (1280 x 720 Z16 is 1.8 MB).
    pub depth_bytes: usize,
    /// Colour frame, bytes.
    pub rgb_bytes: usize,
    /// Goal selection, bytes.
    pub goal_bytes: usize,
    /// Robot state and operator commands, bytes.
    pub small_bytes: usize,
    /// Longest side of an RGB frame or goal image, pixels: checked from the message (and a
    /// JPEG's header) before anything is decoded.
    pub image_side: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            depth_bytes: 4 << 20,
            rgb_bytes: 4 << 20,
            goal_bytes: 4 << 20,
            small_bytes: 4096,
            image_side: DEFAULT_IMAGE_SIDE,
        }
    }
}

/// Default of `lcm.limits.image_side`: the Go2's front camera and the usual RealSense colour
/// modes are 1280 x 720 at most (the model itself takes 96 x 96 after a 4:3 crop).
pub const DEFAULT_IMAGE_SIDE: usize = 1280;

/// LCM's channel-name limit.
pub const MAX_CHANNEL_LEN: usize = 63;

fn check_channel(key: &str, name: &str) -> Result<(), ConfigError> {
    if name.is_empty() || name.len() > MAX_CHANNEL_LEN {
        return Err(ConfigError::invalid(
            key,
            format!("channel names have 1 to {MAX_CHANNEL_LEN} characters"),
        ));
    }
    if name.contains('\0') {
        return Err(ConfigError::invalid(key, "channel name contains NUL"));
    }
    Ok(())
}

/// Checks the part of a `udpm://` URL after the scheme: `GROUP:PORT[?options]` with a
/// multicast IPv4 group, a port 1-65535 and, if given, `ttl` 0-255 (liblcm only says
/// "Failed to initialize LCM." for any of these).
fn check_udpm(rest: &str) -> Result<(), String> {
    let (addr, options) = rest.split_once('?').unwrap_or((rest, ""));
    let (group, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| "expected udpm://GROUP:PORT".to_owned())?;
    let group: std::net::Ipv4Addr = group
        .parse()
        .map_err(|_| format!("{group:?} is not an IPv4 address"))?;
    if !group.is_multicast() {
        return Err(format!(
            "{group} is not a multicast group (224.0.0.0-239.255.255.255)"
        ));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => {}
        _ => return Err(format!("{port:?} is not a port (1-65535)")),
    }
    for option in options.split('&').filter(|o| !o.is_empty()) {
        if let Some(ttl) = option.strip_prefix("ttl=")
            && ttl.parse::<u8>().is_err()
        {
            return Err(format!("ttl {ttl:?} is not 0-255"));
        }
    }
    Ok(())
}

impl LcmConfig {
    /// Checks the section. `robot_channel` is the robot link's own LCM channel
    /// (`robot.rc_command.channel`): no two channels may share a name.
    pub(super) fn validate(&self, robot_channel: &str) -> Result<(), ConfigError> {
        let url = &self.url;
        if let Some(rest) = url.strip_prefix("udpm://") {
            check_udpm(rest)
                .map_err(|why| ConfigError::invalid("lcm.url", format!("{url:?}: {why}")))?;
        } else if !url.starts_with("memq://") {
            return Err(ConfigError::invalid(
                "lcm.url",
                format!("must be a udpm:// or memq:// URL, got {url:?}"),
            ));
        }
        let mut seen: Vec<&str> = Vec::new();
        let rc = ("robot.rc_command.channel".to_owned(), robot_channel);
        let channels = self
            .channels
            .all()
            .into_iter()
            .map(|(key, name)| (format!("lcm.channels.{key}"), name));
        for (key, name) in channels.chain(std::iter::once(rc)) {
            check_channel(&key, name)?;
            if seen.contains(&name) {
                return Err(ConfigError::invalid(
                    &key,
                    format!("channel {name:?} is used twice"),
                ));
            }
            seen.push(name);
        }
        let limits = &self.limits;
        for (key, value) in [
            ("depth_bytes", limits.depth_bytes),
            ("rgb_bytes", limits.rgb_bytes),
            ("goal_bytes", limits.goal_bytes),
            ("small_bytes", limits.small_bytes),
        ] {
            if !(64..=(64 << 20)).contains(&value) {
                return Err(ConfigError::invalid(
                    &format!("lcm.limits.{key}"),
                    format!("must be within 64 B and 64 MiB, got {value}"),
                ));
            }
        }
        let side = limits.image_side;
        let max_side = crate::convert::MAX_SIDE as usize;
        if !(16..=max_side).contains(&side) {
            return Err(ConfigError::invalid(
                "lcm.limits.image_side",
                format!("must be within 16 and {max_side} pixels, got {side}"),
            ));
        }
        Ok(())
    }
}
