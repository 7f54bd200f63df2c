//! The unitree IDL types the Go2 sport service speaks, as serde structs whose field order is
//! the IDL's, so that rustdds's CDR serializer writes exactly the XCDR1 bytes unitree_sdk2
//! (Cyclone DDS) writes: little endian, every primitive aligned to its own size (8 for the
//! `int64`s, relative to the start of the body after the 4-byte encapsulation header), no
//! alignment before a struct, fixed arrays without a length, strings as `u32` length (with the
//! NUL) + bytes + NUL, sequences as `u32` count + elements.
//!
//! Also the sport API ids and the [`Request`] builders, and [`RequestIds`] for the
//! `identity.id` stamps.

use rustdds::RepresentationIdentifier;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::Go2Error;

/// Topic the sport service reads its requests from.
pub const REQUEST_TOPIC: &str = "rt/api/sport/request";
/// DDS type name of [`Request`] on the wire (Cyclone's C++ scoped spelling).
pub const REQUEST_TYPE_NAME: &str = "unitree_api::msg::dds_::Request_";
/// Topic the robot publishes its high-level state on.
pub const SPORT_MODE_STATE_TOPIC: &str = "rt/sportmodestate";
/// DDS type name of [`SportModeState`] on the wire.
pub const SPORT_MODE_STATE_TYPE_NAME: &str = "unitree_go::msg::dds_::SportModeState_";
/// Topic the Go2's video service reads its requests from (unitree_sdk2's
/// `rt/api/<service>/request` for the `videohub` service).
pub const VIDEO_REQUEST_TOPIC: &str = "rt/api/videohub/request";
/// Topic the video service answers on.
pub const VIDEO_RESPONSE_TOPIC: &str = "rt/api/videohub/response";
/// DDS type name of [`Response`] on the wire.
pub const RESPONSE_TYPE_NAME: &str = "unitree_api::msg::dds_::Response_";
/// The video service's GetImageSample: the front camera's latest frame, a JPEG in the
/// response's `binary`.
pub const VIDEO_API_GET_IMAGE_SAMPLE: i64 = 1001;

/// Topic the robot publishes its low-level state on (500 Hz on a Go2).
pub const LOW_STATE_TOPIC: &str = "rt/lowstate";
/// DDS type name of [`LowState`] on the wire.
pub const LOW_STATE_TYPE_NAME: &str = "unitree_go::msg::dds_::LowState_";

/// Sport service API ids (`identity.api_id`), from unitree_sdk2's `sport_api`.
pub mod api_id {
    /// Damp: all motors passive (the robot sinks).
    pub const DAMP: i64 = 1001;
    /// BalanceStand: stand and balance, ready to walk.
    pub const BALANCE_STAND: i64 = 1002;
    /// StopMove: stop walking, keep standing.
    pub const STOP_MOVE: i64 = 1003;
    /// StandUp: stand up with locked joints.
    pub const STAND_UP: i64 = 1004;
    /// StandDown: lie down.
    pub const STAND_DOWN: i64 = 1005;
    /// RecoveryStand: get up from a fall or from lying.
    pub const RECOVERY_STAND: i64 = 1006;
    /// Move: body velocity command, parameter `{"x":vx,"y":vy,"z":vyaw}`.
    pub const MOVE: i64 = 1008;
}

/// `unitree_api::msg::dds_::RequestIdentity_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RequestIdentity {
    /// Request id: unique per client, the SDK uses a nanosecond clock stamp.
    pub id: i64,
    /// Which API is called ([`api_id`]).
    pub api_id: i64,
}

/// `unitree_api::msg::dds_::RequestLease_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RequestLease {
    /// Lease id, 0 without the lease service.
    pub id: i64,
}

/// `unitree_api::msg::dds_::RequestPolicy_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RequestPolicy {
    /// Priority, 0 in the SDK's calls.
    pub priority: i32,
    /// True: the service sends no response on `rt/api/sport/response`.
    pub noreply: bool,
}

/// `unitree_api::msg::dds_::RequestHeader_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RequestHeader {
    /// Id and API.
    pub identity: RequestIdentity,
    /// Lease.
    pub lease: RequestLease,
    /// Priority and reply policy.
    pub policy: RequestPolicy,
}

/// `unitree_api::msg::dds_::Request_` (keyless, `@final`), the message on
/// [`REQUEST_TOPIC`].
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Request {
    /// Header.
    pub header: RequestHeader,
    /// JSON parameter (`"{}"` for the calls without one).
    pub parameter: String,
    /// Binary parameter, empty for the sport calls used here.
    pub binary: Vec<u8>,
}

/// `unitree_api::msg::dds_::ResponseStatus_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ResponseStatus {
    /// 0 when the call succeeded; unitree_sdk2's error codes otherwise (3203: API not
    /// implemented, ...).
    pub code: i32,
}

/// `unitree_api::msg::dds_::ResponseHeader_`: the request's identity, copied by the
/// service, and the status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ResponseHeader {
    /// The identity of the request answered.
    pub identity: RequestIdentity,
    /// Status.
    pub status: ResponseStatus,
}

/// `unitree_api::msg::dds_::Response_` (keyless, `@final`), the message on
/// `rt/api/<service>/response`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Response {
    /// Header.
    pub header: ResponseHeader,
    /// JSON data (empty for GetImageSample).
    pub data: String,
    /// Binary data (GetImageSample: the JPEG).
    pub binary: Vec<u8>,
}

/// The velocities of a Move request, decoded from its JSON parameter.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct MoveParams {
    /// Forward speed, m/s.
    pub x: f64,
    /// Leftward speed, m/s.
    pub y: f64,
    /// Yaw rate (positive = left), rad/s.
    pub z: f64,
}

impl Request {
    /// A request for `api_id` without parameter, as the bridge sends them: parameter `"{}"`
    /// (what the SDK's `json.dumps({})` gives), empty binary, lease 0, priority 0 and
    /// `noreply = true` (the bridge does not read `rt/api/sport/response`; the SDK's own
    /// `Call`s set `false` and wait for the response). `id` should come from [`RequestIds`].
    pub fn simple(id: i64, api_id: i64) -> Self {
        Self {
            header: RequestHeader {
                identity: RequestIdentity { id, api_id },
                lease: RequestLease { id: 0 },
                policy: RequestPolicy {
                    priority: 0,
                    noreply: true,
                },
            },
            parameter: "{}".to_owned(),
            binary: Vec::new(),
        }
    }

    /// A Move (1008) request, `noreply = true` like the SDK's `Move`: body velocities `vx`
    /// (forward, m/s), `vy` (left, m/s) and `vyaw` (yaw rate, rad/s).
    ///
    /// The parameter is exactly `{"x":<vx>,"y":<vy>,"z":<vyaw>}` without spaces, each number
    /// written as Rust's `Display` writes an `f64`: the shortest decimal that parses back to
    /// the same `f64`, never an exponent, no trailing `.0` (`0.3` -> `0.3`, `0.0` -> `0`,
    /// `-0.2` -> `-0.2`, `1.0` -> `1`); negative zero is written as `0`. So
    /// `move_cmd(id, 0.3, 0.0, -0.2)` gives `{"x":0.3,"y":0,"z":-0.2}`.
    ///
    /// # Errors
    /// [`Go2Error::NonFinite`] for a NaN or infinite velocity (not representable in JSON).
    pub fn move_cmd(id: i64, vx: f64, vy: f64, vyaw: f64) -> Result<Self, Go2Error> {
        for (axis, value) in [("x", vx), ("y", vy), ("z", vyaw)] {
            if !value.is_finite() {
                return Err(Go2Error::NonFinite { axis, value });
            }
        }
        // `+ 0.0` turns -0.0 into 0.0 (so it prints "0", not "-0").
        let (vx, vy, vyaw) = (vx + 0.0, vy + 0.0, vyaw + 0.0);
        let mut request = Self::simple(id, api_id::MOVE);
        request.parameter = format!("{{\"x\":{vx},\"y\":{vy},\"z\":{vyaw}}}");
        Ok(request)
    }

    /// The velocities of a Move request.
    ///
    /// # Errors
    /// [`Go2Error::NotMove`] if `api_id` is not [`api_id::MOVE`], [`Go2Error::Parameter`] if
    /// the parameter is not a JSON object with numbers `x`, `y` and `z`.
    pub fn move_params(&self) -> Result<MoveParams, Go2Error> {
        if self.header.identity.api_id != api_id::MOVE {
            return Err(Go2Error::NotMove(self.header.identity.api_id));
        }
        serde_json::from_str(&self.parameter).map_err(|e| Go2Error::Parameter {
            parameter: self.parameter.clone(),
            reason: e.to_string(),
        })
    }
}

/// Source of `identity.id` stamps: nanoseconds since the Unix epoch, strictly increasing
/// (one more than the previous stamp when the clock has not advanced or went back).
#[derive(Debug, Default, Clone)]
pub struct RequestIds {
    last: i64,
}

impl RequestIds {
    /// A new source.
    pub fn new() -> Self {
        Self::default()
    }

    /// The next id: `max(now_ns, previous + 1)`.
    pub fn next_id(&mut self) -> i64 {
        let now = crate::process::clock::unix_nanos_now();
        self.last = now.max(self.last.saturating_add(1));
        self.last
    }
}

/// `unitree_go::msg::dds_::TimeSpec_`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TimeSpec {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `unitree_go::msg::dds_::IMUState_`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuState {
    /// Orientation quaternion (w, x, y, z).
    pub quaternion: [f32; 4],
    /// Angular rate, rad/s.
    pub gyroscope: [f32; 3],
    /// Acceleration, m/s^2.
    pub accelerometer: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f32; 3],
    /// Temperature, degrees C.
    pub temperature: u8,
}

/// `unitree_go::msg::dds_::PathPoint_`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PathPoint {
    /// Time from the start of the path, s.
    pub t_from_start: f32,
    /// Position x, m.
    pub x: f32,
    /// Position y, m.
    pub y: f32,
    /// Heading, rad.
    pub yaw: f32,
    /// Velocity x, m/s.
    pub vx: f32,
    /// Velocity y, m/s.
    pub vy: f32,
    /// Yaw rate, rad/s.
    pub vyaw: f32,
}

/// `unitree_go::msg::dds_::SportModeState_` (keyless, `@final`), the message on
/// [`SPORT_MODE_STATE_TOPIC`]: 512 bytes of XCDR1 body.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SportModeState {
    /// Time stamp.
    pub stamp: TimeSpec,
    /// Error code, 0 when fine.
    pub error_code: u32,
    /// IMU.
    pub imu_state: ImuState,
    /// Sport mode (0 idle, 1 balance stand, 3 locomotion, 5 lie down, 7 damping, ...).
    pub mode: u8,
    /// Progress of the current action.
    pub progress: f32,
    /// Gait type.
    pub gait_type: u8,
    /// Foot raise height, m.
    pub foot_raise_height: f32,
    /// Odometry position (x, y, z), m.
    pub position: [f32; 3],
    /// Body height, m.
    pub body_height: f32,
    /// Velocity (x, y, z), m/s.
    pub velocity: [f32; 3],
    /// Yaw rate, rad/s.
    pub yaw_speed: f32,
    /// Obstacle ranges.
    pub range_obstacle: [f32; 4],
    /// Foot forces.
    pub foot_force: [i16; 4],
    /// Foot positions in the body frame.
    pub foot_position_body: [f32; 12],
    /// Foot speeds in the body frame.
    pub foot_speed_body: [f32; 12],
    /// Planned path.
    pub path_point: [PathPoint; 10],
}

/// A fixed array of `N` bytes (serde's own array support stops at 32 elements): on the wire
/// `N` bytes, no length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FixedBytes<const N: usize>(pub [u8; N]);

impl<const N: usize> Default for FixedBytes<N> {
    fn default() -> Self {
        Self([0; N])
    }
}

impl<const N: usize> Serialize for FixedBytes<N> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(N)?;
        for b in &self.0 {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

impl<'de, const N: usize> Deserialize<'de> for FixedBytes<N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<const N: usize>;
        impl<'de, const N: usize> serde::de::Visitor<'de> for Visit<N> {
            type Value = FixedBytes<N>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{N} bytes")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Self::Value, A::Error> {
                let mut out = [0u8; N];
                for (i, b) in out.iter_mut().enumerate() {
                    *b = seq
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(FixedBytes(out))
            }
        }
        d.deserialize_tuple(N, Visit::<N>)
    }
}

/// `unitree_go::msg::dds_::MotorState_`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorState {
    /// Motor mode.
    pub mode: u8,
    /// Joint angle, rad.
    pub q: f32,
    /// Joint speed, rad/s.
    pub dq: f32,
    /// Joint acceleration, rad/s^2.
    pub ddq: f32,
    /// Estimated torque, N m.
    pub tau_est: f32,
    /// Raw joint angle.
    pub q_raw: f32,
    /// Raw joint speed.
    pub dq_raw: f32,
    /// Raw joint acceleration.
    pub ddq_raw: f32,
    /// Temperature, degrees C (an unsigned byte in the IDL; read as signed, as unitree's
    /// own structs and its CRC packing do).
    pub temperature: u8,
    /// Lost frames.
    pub lost: u32,
    /// Reserved.
    pub reserve: [u32; 2],
}

/// `unitree_go::msg::dds_::BmsState_`: the battery.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BmsState {
    /// Firmware version, high byte.
    pub version_high: u8,
    /// Firmware version, low byte.
    pub version_low: u8,
    /// Battery status code (undocumented).
    pub status: u8,
    /// State of charge, percent.
    pub soc: u8,
    /// Pack current, mA.
    pub current: i32,
    /// Charge cycles.
    pub cycle: u16,
    /// Pack temperatures (NTC), degrees C.
    pub bq_ntc: [u8; 2],
    /// BMS controller temperatures, degrees C.
    pub mcu_ntc: [u8; 2],
    /// Cell voltages, mV.
    pub cell_vol: [u16; 15],
}

/// `unitree_go::msg::dds_::LowState_` (keyless, `@final`), the message on
/// [`LOW_STATE_TOPIC`]: 1176 bytes of XCDR1 body. Field for field as unitree_sdk2's
/// generated `LowState_.hpp` and unitree_sdk2_python's `_LowState_.py`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LowState {
    /// Frame header.
    pub head: [u8; 2],
    /// Level flag.
    pub level_flag: u8,
    /// Reserved.
    pub frame_reserve: u8,
    /// Serial number.
    pub sn: [u32; 2],
    /// Version.
    pub version: [u32; 2],
    /// Bandwidth.
    pub bandwidth: u16,
    /// IMU.
    pub imu_state: ImuState,
    /// The 12 leg motors (and 8 spare slots).
    pub motor_state: [MotorState; 20],
    /// Battery.
    pub bms_state: BmsState,
    /// Foot contact forces (raw sensor counts).
    pub foot_force: [i16; 4],
    /// Estimated foot forces.
    pub foot_force_est: [i16; 4],
    /// Tick counter.
    pub tick: u32,
    /// The wireless remote's raw bytes.
    pub wireless_remote: FixedBytes<40>,
    /// Bit flags.
    pub bit_flag: u8,
    /// ADC reel.
    pub adc_reel: f32,
    /// Board temperature 1, degrees C.
    pub temperature_ntc1: u8,
    /// Board temperature 2, degrees C.
    pub temperature_ntc2: u8,
    /// Pack voltage, V.
    pub power_v: f32,
    /// Pack current, A.
    pub power_a: f32,
    /// Fan speeds.
    pub fan_frequency: [u16; 4],
    /// Reserved.
    pub reserve: u32,
    /// CRC32 of the packed state (unitree's own packing, not checked here).
    pub crc: u32,
}

/// The XCDR1 little-endian body of `value` (without the 4-byte encapsulation header
/// `00 01 00 00` that precedes it on the wire), from rustdds's CDR serializer.
///
/// # Errors
/// [`Go2Error::Cdr`] if the serializer refuses the value.
pub fn encode_cdr_le<T: Serialize>(value: &T) -> Result<Vec<u8>, Go2Error> {
    let mut bytes = Vec::new();
    rustdds::serialization::to_writer_with_rep_id(
        &mut bytes,
        value,
        RepresentationIdentifier::CDR_LE,
    )
    .map_err(|e| Go2Error::Cdr(e.to_string()))?;
    Ok(bytes)
}

/// Decodes an XCDR1 little-endian body (without the encapsulation header); trailing bytes
/// (padding) are ignored.
///
/// # Errors
/// [`Go2Error::Cdr`] if the bytes do not decode as `T`.
pub fn decode_cdr_le<T: DeserializeOwned>(body: &[u8]) -> Result<T, Go2Error> {
    rustdds::serialization::deserialize_from_cdr_with_rep_id(body, RepresentationIdentifier::CDR_LE)
        .map(|(value, _)| value)
        .map_err(|e| Go2Error::Cdr(e.to_string()))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn low_state_has_unitree_s_layout() {
        let mut s = LowState::default();
        s.bms_state.soc = 0x5a;
        s.bms_state.current = -1234;
        s.power_v = 28.5;
        s.motor_state[11].temperature = 71;
        s.wireless_remote.0[39] = 0xee;
        s.crc = 0xdead_beef;
        let b = encode_cdr_le(&s).unwrap();
        assert_eq!(b.len(), 1176);
        // Offsets from the generated headers' field order with XCDR1 alignment.
        assert_eq!(b[1039], 0x5a, "bms_state.soc");
        assert_eq!(
            &b[1040..1044],
            &(-1234i32).to_le_bytes(),
            "bms_state.current"
        );
        assert_eq!(b[108 + 48 * 11], 71, "motor_state[11].temperature");
        assert_eq!(b[1139], 0xee, "wireless_remote[39]");
        assert_eq!(&b[1152..1156], &28.5f32.to_le_bytes(), "power_v");
        assert_eq!(&b[1172..1176], &0xdead_beefu32.to_le_bytes(), "crc");
        assert_eq!(decode_cdr_le::<LowState>(&b).unwrap(), s);
    }

    #[test]
    fn move_parameter_formatting() {
        let r = Request::move_cmd(7, 0.3, 0.0, -0.2).unwrap();
        assert_eq!(r.parameter, r#"{"x":0.3,"y":0,"z":-0.2}"#);
        assert_eq!(
            r.header.identity,
            RequestIdentity {
                id: 7,
                api_id: 1008
            }
        );
        assert!(r.header.policy.noreply);
        let r = Request::move_cmd(7, 1.0, -0.0, 0.125).unwrap();
        assert_eq!(r.parameter, r#"{"x":1,"y":0,"z":0.125}"#);
        let p = Request::move_cmd(1, 0.1, -1.5e-7, 2.0 / 3.0)
            .unwrap()
            .move_params()
            .unwrap();
        assert_eq!((p.x, p.y, p.z), (0.1, -1.5e-7, 2.0 / 3.0));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(
                Request::move_cmd(1, 0.0, bad, 0.0),
                Err(Go2Error::NonFinite { axis: "y", .. })
            ));
        }
        assert!(matches!(
            Request::simple(1, api_id::STOP_MOVE).move_params(),
            Err(Go2Error::NotMove(1003))
        ));
    }

    #[test]
    fn simple_request_fields() {
        let r = Request::simple(42, api_id::BALANCE_STAND);
        assert_eq!(r.parameter, "{}");
        assert!(r.binary.is_empty());
        assert_eq!(r.header.lease.id, 0);
        assert_eq!(
            r.header.policy,
            RequestPolicy {
                priority: 0,
                noreply: true
            }
        );
        let ids = [1001, 1002, 1003, 1004, 1005, 1006, 1008];
        let ours = [
            api_id::DAMP,
            api_id::BALANCE_STAND,
            api_id::STOP_MOVE,
            api_id::STAND_UP,
            api_id::STAND_DOWN,
            api_id::RECOVERY_STAND,
            api_id::MOVE,
        ];
        assert_eq!(ids, ours);
    }

    #[test]
    fn request_ids_strictly_increase() {
        let mut ids = RequestIds::new();
        let mut last = ids.next_id();
        assert!(
            last > 1_600_000_000_000_000_000,
            "a nanosecond stamp: {last}"
        );
        for _ in 0..10_000 {
            let next = ids.next_id();
            assert!(next > last);
            last = next;
        }
    }

    #[test]
    fn move_request_xcdr1_bytes() {
        let r = Request::move_cmd(0x0102_0304_0506_0708, 0.3, 0.0, -0.2).unwrap();
        let param = br#"{"x":0.3,"y":0,"z":-0.2}"#;
        assert_eq!(param.len(), 24);
        #[rustfmt::skip]
        let mut want: Vec<u8> = vec![
            // 0: identity.id (int64, aligned 8)
            0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,
            // 8: identity.api_id = 1008 = 0x3f0
            0xf0, 0x03, 0, 0, 0, 0, 0, 0,
            // 16: lease.id
            0, 0, 0, 0, 0, 0, 0, 0,
            // 24: policy.priority (int32)
            0, 0, 0, 0,
            // 28: policy.noreply (boolean), then 3 bytes of padding for the string length
            1, 0, 0, 0,
            // 32: parameter length including the NUL = 25
            25, 0, 0, 0,
        ];
        want.extend_from_slice(param); // 36..60
        #[rustfmt::skip]
        want.extend_from_slice(&[
            0,       // 60: NUL
            0, 0, 0, // 61: padding to 64 for the sequence length
            0, 0, 0, 0, // 64: binary length 0
        ]);
        let got = encode_cdr_le(&r).unwrap();
        assert_eq!(got, want);
        assert_eq!(got.len(), 68);
        assert_eq!(decode_cdr_le::<Request>(&got).unwrap(), r);
    }

    #[test]
    fn request_with_binary_xcdr1_bytes() {
        let r = Request {
            header: RequestHeader {
                identity: RequestIdentity { id: -2, api_id: 1 },
                lease: RequestLease { id: 0x7fff },
                policy: RequestPolicy {
                    priority: -3,
                    noreply: false,
                },
            },
            parameter: String::new(),
            binary: vec![0xaa, 0xbb, 0xcc],
        };
        #[rustfmt::skip]
        let want: Vec<u8> = vec![
            0xfe, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, // id -2
            1, 0, 0, 0, 0, 0, 0, 0,                         // api_id 1
            0xff, 0x7f, 0, 0, 0, 0, 0, 0,                   // lease 0x7fff
            0xfd, 0xff, 0xff, 0xff,                         // priority -3
            0, 0, 0, 0,                                     // noreply false + padding
            1, 0, 0, 0,                                     // "" = length 1 (the NUL)
            0, 0, 0, 0,                                     // NUL + padding
            3, 0, 0, 0,                                     // binary count
            0xaa, 0xbb, 0xcc,
        ];
        let got = encode_cdr_le(&r).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode_cdr_le::<Request>(&got).unwrap(), r);
    }

    /// A state with a distinct value in every field.
    fn distinctive_state() -> SportModeState {
        let mut path_point = [PathPoint::default(); 10];
        for (k, p) in path_point.iter_mut().enumerate() {
            let k = k as f32;
            *p = PathPoint {
                t_from_start: k * 0.5,
                x: k,
                y: -k,
                yaw: k * 0.25,
                vx: 0.5 + k,
                vy: -0.5 - k,
                vyaw: k * 0.125,
            };
        }
        SportModeState {
            stamp: TimeSpec {
                sec: 1_700_000_000,
                nanosec: 123_456_789,
            },
            error_code: 0xdead_beef,
            imu_state: ImuState {
                quaternion: [0.5, -0.5, 0.25, 0.75],
                gyroscope: [0.0625, -0.125, 0.1875],
                accelerometer: [0.25, 0.5, 9.75],
                rpy: [0.125, -0.25, 1.5],
                temperature: 42,
            },
            mode: 3,
            progress: 0.5,
            gait_type: 2,
            foot_raise_height: 0.078125,
            position: [1.25, -2.5, 0.3125],
            body_height: 0.3125,
            velocity: [0.375, -0.125, 0.0625],
            yaw_speed: -0.375,
            range_obstacle: [1.0, 2.0, 3.0, 4.0],
            foot_force: [10, -20, 30, -40],
            foot_position_body: std::array::from_fn(|i| i as f32 * 0.25),
            foot_speed_body: std::array::from_fn(|i| -(i as f32) * 0.5),
            path_point,
        }
    }

    #[test]
    fn sport_mode_state_xcdr1_bytes() {
        let s = distinctive_state();
        fn f32s(out: &mut Vec<u8>, v: &[f32]) {
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        let mut want = Vec::new();
        want.extend_from_slice(&1_700_000_000i32.to_le_bytes()); // 0 stamp.sec
        want.extend_from_slice(&123_456_789u32.to_le_bytes()); // 4 stamp.nanosec
        want.extend_from_slice(&0xdead_beefu32.to_le_bytes()); // 8 error_code
        assert_eq!(want.len(), 12);
        f32s(&mut want, &[0.5, -0.5, 0.25, 0.75]); // 12 quaternion
        f32s(&mut want, &[0.0625, -0.125, 0.1875]); // 28 gyroscope
        f32s(&mut want, &[0.25, 0.5, 9.75]); // 40 accelerometer
        f32s(&mut want, &[0.125, -0.25, 1.5]); // 52 rpy
        assert_eq!(want.len(), 64);
        want.push(42); // 64 temperature
        want.push(3); // 65 mode
        want.extend_from_slice(&[0, 0]); // 66 padding
        f32s(&mut want, &[0.5]); // 68 progress
        want.push(2); // 72 gait_type
        want.extend_from_slice(&[0, 0, 0]); // 73 padding
        f32s(&mut want, &[0.078125]); // 76 foot_raise_height
        assert_eq!(want.len(), 80);
        f32s(&mut want, &[1.25, -2.5, 0.3125]); // 80 position
        f32s(&mut want, &[0.3125]); // 92 body_height
        f32s(&mut want, &[0.375, -0.125, 0.0625]); // 96 velocity
        f32s(&mut want, &[-0.375]); // 108 yaw_speed
        f32s(&mut want, &[1.0, 2.0, 3.0, 4.0]); // 112 range_obstacle
        assert_eq!(want.len(), 128);
        for f in [10i16, -20, 30, -40] {
            want.extend_from_slice(&f.to_le_bytes()); // 128 foot_force
        }
        let fp: Vec<f32> = (0..12).map(|i| i as f32 * 0.25).collect();
        f32s(&mut want, &fp); // 136 foot_position_body
        let fs: Vec<f32> = (0..12).map(|i| -(i as f32) * 0.5).collect();
        f32s(&mut want, &fs); // 184 foot_speed_body
        assert_eq!(want.len(), 232);
        for k in 0..10 {
            let k = k as f32;
            f32s(
                &mut want,
                &[k * 0.5, k, -k, k * 0.25, 0.5 + k, -0.5 - k, k * 0.125],
            );
        }
        assert_eq!(want.len(), 512);
        let got = encode_cdr_le(&s).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode_cdr_le::<SportModeState>(&got).unwrap(), s);
    }

    #[test]
    fn decode_refuses_truncated_bodies() {
        let got = encode_cdr_le(&distinctive_state()).unwrap();
        assert!(matches!(
            decode_cdr_le::<SportModeState>(&got[..511]),
            Err(Go2Error::Cdr(_))
        ));
        let r = encode_cdr_le(&Request::simple(1, 1002)).unwrap();
        assert!(decode_cdr_le::<Request>(&r[..r.len() - 1]).is_err());
    }
}
