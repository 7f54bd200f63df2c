//! The field log's own records: `log_info_t` (what ran, with which configuration),
//! `loop_step_t` and `loop_event_t` (one step of the geometric loop and the inputs it
//! handled, what a replay feeds the same loop again), `link_request_t` (a request written to
//! the robot over DDS or ROS 2), `semantic_op_t` (one thing the semantic loop did with its
//! candidate source, what a replay recomputing candidates does again).

use serde::{Deserialize, Serialize};

use super::schema::{Dim, Member, MemberType, Primitive as P, Schema};
use super::sensors::{RGB_IMAGE_SCHEMA, RgbImage};
use super::wire::{
    put_bool, put_f64, put_i8, put_i16, put_i32, put_i64, put_len, put_string, same_len,
};
use super::{CodecError, LcmMessage, Reader, decode_all, encode_all};

const fn doubles(name: &'static str, dims: &'static [Dim]) -> Member {
    Member::array(name, MemberType::Primitive(P::Double), dims)
}

const fn longs(name: &'static str, dims: &'static [Dim]) -> Member {
    Member::array(name, MemberType::Primitive(P::Int64), dims)
}

fn put_f64s(out: &mut Vec<u8>, values: &[f64]) {
    out.reserve(values.len().saturating_mul(8));
    for v in values {
        put_f64(out, *v);
    }
}

fn put_i64s(out: &mut Vec<u8>, values: &[i64]) {
    out.reserve(values.len().saturating_mul(8));
    for v in values {
        put_i64(out, *v);
    }
}

fn read_f64s(r: &mut Reader<'_>, len: usize) -> Result<Vec<f64>, CodecError> {
    let bytes = r.take(len.saturating_mul(8))?;
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

fn read_i64s(r: &mut Reader<'_>, len: usize) -> Result<Vec<i64>, CodecError> {
    let bytes = r.take(len.saturating_mul(8))?;
    Ok(bytes
        .chunks_exact(8)
        .map(|c| i64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

const LOG_INFO_SCHEMA: Schema = Schema {
    type_name: "semgeonav.log_info_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("version", P::String),
        Member::scalar("config", P::String),
        Member::scalar("source", P::String),
        Member::scalar("needs_goal", P::Boolean),
    ],
};

/// `semgeonav.log_info_t`: the first message of a field log.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LogInfo {
    /// When the runtime started, microseconds.
    pub utime: i64,
    /// The bridge's version.
    pub version: String,
    /// The configuration in effect, TOML.
    pub config: String,
    /// The candidate source's name.
    pub source: String,
    /// Whether the source needs the operator's goal image.
    pub needs_goal: bool,
}

impl LcmMessage for LogInfo {
    const SCHEMA: &'static Schema = &LOG_INFO_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(self.config.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_string(out, "version", &self.version)?;
        put_string(out, "config", &self.config)?;
        put_string(out, "source", &self.source)?;
        put_bool(out, self.needs_goal);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            version: r.read_string("version")?,
            config: r.read_string("config")?,
            source: r.read_string("source")?,
            needs_goal: r.read_bool("needs_goal")?,
        })
    }
}

pub(super) const LOOP_EVENT_SCHEMA: Schema = Schema {
    type_name: "semgeonav.loop_event_t",
    members: &[
        Member::scalar("kind", P::Int8),
        Member::scalar("at_ns", P::Int64),
        Member::scalar("utime", P::Int64),
        Member::scalar("number", P::Int64),
        Member::scalar("cycle", P::Int64),
        Member::scalar("code", P::Int8),
        Member::scalar("text", P::String),
        doubles("pose", &[Dim::Const("3")]),
        Member::scalar("num_candidates", P::Int32),
        Member::array(
            "candidate_len",
            MemberType::Primitive(P::Int32),
            &[Dim::Var("num_candidates")],
        ),
        Member::scalar("num_points", P::Int32),
        doubles("x", &[Dim::Var("num_points")]),
        doubles("y", &[Dim::Var("num_points")]),
        Member::scalar("has_distance", P::Boolean),
        Member::scalar("distance", P::Double),
        Member::scalar("reached", P::Boolean),
        Member::scalar("route", P::String),
        Member::scalar("route_nodes", P::Int32),
        Member::scalar("route_destination", P::Int32),
        Member::scalar("route_closest", P::Int32),
        Member::scalar("route_subgoal", P::Int32),
        Member::scalar("route_distance", P::Double),
        Member::scalar("route_in_reach", P::Boolean),
        Member::scalar("window_first", P::Int32),
        Member::scalar("num_window", P::Int32),
        doubles("window_distances", &[Dim::Var("num_window")]),
        Member::scalar("cycle_ms", P::Double),
        Member::scalar("soc_pct", P::Double),
        Member::scalar("voltage_v", P::Double),
        Member::scalar("current_a", P::Double),
        Member::scalar("motor_max_c", P::Double),
        Member::scalar("motor_max_index", P::Int32),
        Member::array(
            "foot_force",
            MemberType::Primitive(P::Int16),
            &[Dim::Const("4")],
        ),
    ],
};

/// `semgeonav.loop_event_t`: one input of the geometric loop. Which members mean something
/// depends on `kind` (see `bridge/lcm/loop_event_t.lcm`); the others are zero or empty.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopEvent {
    /// `LoopEvent::DEPTH`, ...
    pub kind: i8,
    /// Arrival, ns since the runtime started.
    pub at_ns: i64,
    /// A depth frame's capture time, µs.
    pub utime: i64,
    /// E-stop or trip number, goal id.
    pub number: i64,
    /// The semantic cycle of candidates or an error (-1: not known).
    pub cycle: i64,
    /// Operator input, trip kind, e-stop health.
    pub code: i8,
    /// Sender, goal name, note, error.
    pub text: String,
    /// x, y (m), yaw (rad).
    pub pose: [f64; 3],
    /// Waypoints per candidate.
    pub candidate_len: Vec<i32>,
    /// Waypoint x of every candidate back to back (shares `num_points` with `y`).
    pub x: Vec<f64>,
    /// Waypoint y.
    pub y: Vec<f64>,
    /// Whether `distance` is set.
    pub has_distance: bool,
    /// The distance head's prediction.
    pub distance: f64,
    /// The source declared the destination reached.
    pub reached: bool,
    /// The route followed (empty: none).
    pub route: String,
    /// Its nodes.
    pub route_nodes: i32,
    /// Its destination node.
    pub route_destination: i32,
    /// The closest node (-1: unknown).
    pub route_closest: i32,
    /// The subgoal node (-1: unknown).
    pub route_subgoal: i32,
    /// The predicted distance to the closest node.
    pub route_distance: f64,
    /// The destination is in reach.
    pub route_in_reach: bool,
    /// The first node of the window.
    pub window_first: i32,
    /// The window's predicted distances.
    pub window_distances: Vec<f64>,
    /// The semantic cycle, ms.
    pub cycle_ms: f64,
    /// Battery charge, percent.
    pub soc_pct: f64,
    /// Pack voltage, V.
    pub voltage_v: f64,
    /// Pack current, A.
    pub current_a: f64,
    /// The hottest leg motor, °C.
    pub motor_max_c: f64,
    /// Its index.
    pub motor_max_index: i32,
    /// Foot forces, raw.
    pub foot_force: [i16; 4],
}

impl LoopEvent {
    /// A depth frame.
    pub const DEPTH: i8 = 1;
    /// Odometry.
    pub const STATE: i8 = 2;
    /// Operator input.
    pub const OPERATOR: i8 = 3;
    /// A new goal.
    pub const GOAL: i8 = 4;
    /// Candidates of the semantic loop.
    pub const CANDIDATES: i8 = 5;
    /// The semantic module failed on a cycle.
    pub const SEMANTIC_ERROR: i8 = 6;
    /// The serial e-stop tripped.
    pub const ESTOP_TRIPPED: i8 = 7;
    /// The serial e-stop's health changed.
    pub const ESTOP_HEALTHY: i8 = 8;
    /// A note for the log.
    pub const NOTE: i8 = 9;
    /// Robot health.
    pub const HEALTH: i8 = 10;
    /// Operator START.
    pub const START: i8 = 0;
    /// Operator STOP.
    pub const STOP: i8 = 1;
    /// Operator E-STOP.
    pub const ESTOP: i8 = 2;
    /// The e-stop button.
    pub const TRIP_STOP_PRESSED: i8 = 0;
    /// The e-stop heartbeat was lost.
    pub const TRIP_HEARTBEAT_LOST: i8 = 1;
    /// The e-stop port failed.
    pub const TRIP_PORT_LOST: i8 = 2;
}

impl LcmMessage for LoopEvent {
    const SCHEMA: &'static Schema = &LOOP_EVENT_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN
            .saturating_add(self.x.len().saturating_mul(16))
            .saturating_add(self.text.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        same_len("y", self.x.len(), self.y.len())?;
        put_i8(out, self.kind);
        put_i64(out, self.at_ns);
        put_i64(out, self.utime);
        put_i64(out, self.number);
        put_i64(out, self.cycle);
        put_i8(out, self.code);
        put_string(out, "text", &self.text)?;
        put_f64s(out, &self.pose);
        put_len(out, "num_candidates", self.candidate_len.len())?;
        for n in &self.candidate_len {
            put_i32(out, *n);
        }
        put_len(out, "num_points", self.x.len())?;
        put_f64s(out, &self.x);
        put_f64s(out, &self.y);
        put_bool(out, self.has_distance);
        put_f64(out, self.distance);
        put_bool(out, self.reached);
        put_string(out, "route", &self.route)?;
        put_i32(out, self.route_nodes);
        put_i32(out, self.route_destination);
        put_i32(out, self.route_closest);
        put_i32(out, self.route_subgoal);
        put_f64(out, self.route_distance);
        put_bool(out, self.route_in_reach);
        put_i32(out, self.window_first);
        put_len(out, "num_window", self.window_distances.len())?;
        put_f64s(out, &self.window_distances);
        put_f64(out, self.cycle_ms);
        put_f64(out, self.soc_pct);
        put_f64(out, self.voltage_v);
        put_f64(out, self.current_a);
        put_f64(out, self.motor_max_c);
        put_i32(out, self.motor_max_index);
        for f in self.foot_force {
            put_i16(out, f);
        }
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let kind = r.read_i8()?;
        let at_ns = r.read_i64()?;
        let utime = r.read_i64()?;
        let number = r.read_i64()?;
        let cycle = r.read_i64()?;
        let code = r.read_i8()?;
        let text = r.read_string("text")?;
        let p = read_f64s(r, 3)?;
        let pose = [p[0], p[1], p[2]];
        let n = r.read_len("num_candidates", 4)?;
        let mut candidate_len = Vec::with_capacity(n);
        for _ in 0..n {
            candidate_len.push(r.read_i32()?);
        }
        let points = r.read_len("num_points", 16)?;
        let x = read_f64s(r, points)?;
        let y = read_f64s(r, points)?;
        let has_distance = r.read_bool("has_distance")?;
        let distance = r.read_f64()?;
        let reached = r.read_bool("reached")?;
        let route = r.read_string("route")?;
        let route_nodes = r.read_i32()?;
        let route_destination = r.read_i32()?;
        let route_closest = r.read_i32()?;
        let route_subgoal = r.read_i32()?;
        let route_distance = r.read_f64()?;
        let route_in_reach = r.read_bool("route_in_reach")?;
        let window_first = r.read_i32()?;
        let w = r.read_len("num_window", 8)?;
        let window_distances = read_f64s(r, w)?;
        Ok(Self {
            kind,
            at_ns,
            utime,
            number,
            cycle,
            code,
            text,
            pose,
            candidate_len,
            x,
            y,
            has_distance,
            distance,
            reached,
            route,
            route_nodes,
            route_destination,
            route_closest,
            route_subgoal,
            route_distance,
            route_in_reach,
            window_first,
            window_distances,
            cycle_ms: r.read_f64()?,
            soc_pct: r.read_f64()?,
            voltage_v: r.read_f64()?,
            current_a: r.read_f64()?,
            motor_max_c: r.read_f64()?,
            motor_max_index: r.read_i32()?,
            foot_force: [r.read_i16()?, r.read_i16()?, r.read_i16()?, r.read_i16()?],
        })
    }
}

const LOOP_STEP_SCHEMA: Schema = Schema {
    type_name: "semgeonav.loop_step_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("number", P::Int64),
        Member::scalar("kind", P::Int8),
        Member::scalar("num_readings", P::Int32),
        longs("readings_ns", &[Dim::Var("num_readings")]),
        Member::scalar("num_utimes", P::Int32),
        longs("utimes", &[Dim::Var("num_utimes")]),
        Member::scalar("estops", P::Int64),
        Member::scalar("serial_trips", P::Int64),
        Member::scalar("num_events", P::Int32),
        Member::array(
            "events",
            MemberType::Struct(&LOOP_EVENT_SCHEMA),
            &[Dim::Var("num_events")],
        ),
        Member::scalar("depth_utime", P::Int64),
        Member::scalar("selected", P::Int32),
        Member::scalar("v", P::Double),
        Member::scalar("w", P::Double),
        Member::scalar("stop_reasons", P::Int32),
        Member::scalar("link_state", P::Int8),
        Member::scalar("link_detail", P::String),
    ],
};

/// `semgeonav.loop_step_t`: one step of the geometric loop.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopStep {
    /// Wall clock when the step ended, µs.
    pub utime: i64,
    /// Steps before this one.
    pub number: i64,
    /// [`Self::BEGIN`], [`Self::STEP`], [`Self::FINISH`].
    pub kind: i8,
    /// The monotonic clock's readings, ns since the runtime started.
    pub readings_ns: Vec<i64>,
    /// The wall clock's readings, µs.
    pub utimes: Vec<i64>,
    /// The fast path's e-stop counter at the end of the step.
    pub estops: i64,
    /// The fast path's serial-trip counter at the end of the step.
    pub serial_trips: i64,
    /// The inputs handled, in order.
    pub events: Vec<LoopEvent>,
    /// The frame planned on (0: none).
    pub depth_utime: i64,
    /// The candidate selected for it (-1: none).
    pub selected: i32,
    /// The command sent for it: forward speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
    /// Its stop reasons.
    pub stop_reasons: i32,
    /// What the robot link said when the step looked (`Telemetry::LINK_*`).
    pub link_state: i8,
    /// The same in words.
    pub link_detail: String,
}

impl LoopStep {
    /// The loop's first look at its inputs.
    pub const BEGIN: i8 = 0;
    /// A step: a batch of inputs, then what is due.
    pub const STEP: i8 = 1;
    /// The exit stops.
    pub const FINISH: i8 = 2;
}

impl LcmMessage for LoopStep {
    const SCHEMA: &'static Schema = &LOOP_STEP_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN
            .saturating_add((self.readings_ns.len() + self.utimes.len()).saturating_mul(8))
            .saturating_add(self.events.len().saturating_mul(LoopEvent::MIN_BODY_LEN))
            .saturating_add(self.link_detail.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.number);
        put_i8(out, self.kind);
        put_len(out, "num_readings", self.readings_ns.len())?;
        put_i64s(out, &self.readings_ns);
        put_len(out, "num_utimes", self.utimes.len())?;
        put_i64s(out, &self.utimes);
        put_i64(out, self.estops);
        put_i64(out, self.serial_trips);
        put_len(out, "num_events", self.events.len())?;
        encode_all(out, &self.events)?;
        put_i64(out, self.depth_utime);
        put_i32(out, self.selected);
        put_f64(out, self.v);
        put_f64(out, self.w);
        put_i32(out, self.stop_reasons);
        put_i8(out, self.link_state);
        put_string(out, "link_detail", &self.link_detail)
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let utime = r.read_i64()?;
        let number = r.read_i64()?;
        let kind = r.read_i8()?;
        let n = r.read_len("num_readings", 8)?;
        let readings_ns = read_i64s(r, n)?;
        let n = r.read_len("num_utimes", 8)?;
        let utimes = read_i64s(r, n)?;
        let estops = r.read_i64()?;
        let serial_trips = r.read_i64()?;
        let n = r.read_len("num_events", LoopEvent::MIN_BODY_LEN)?;
        let events = decode_all(r, n)?;
        Ok(Self {
            utime,
            number,
            kind,
            readings_ns,
            utimes,
            estops,
            serial_trips,
            events,
            depth_utime: r.read_i64()?,
            selected: r.read_i32()?,
            v: r.read_f64()?,
            w: r.read_f64()?,
            stop_reasons: r.read_i32()?,
            link_state: r.read_i8()?,
            link_detail: r.read_string("link_detail")?,
        })
    }
}

const LINK_REQUEST_SCHEMA: Schema = Schema {
    type_name: "semgeonav.link_request_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("link", P::String),
        Member::scalar("id", P::Int64),
        Member::scalar("api_id", P::Int64),
        Member::scalar("parameter", P::String),
        Member::scalar("v", P::Double),
        Member::scalar("w", P::Double),
    ],
};

/// `semgeonav.link_request_t`: a request written to the robot over a link that is not LCM.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LinkRequest {
    /// When it was written, µs.
    pub utime: i64,
    /// `"go2"` or `"ros2"`.
    pub link: String,
    /// go2: the request's identity id.
    pub id: i64,
    /// go2: its API id.
    pub api_id: i64,
    /// go2: the JSON parameter; ros2: the topic.
    pub parameter: String,
    /// ros2: forward speed, m/s.
    pub v: f64,
    /// ros2: yaw rate, rad/s.
    pub w: f64,
}

impl LcmMessage for LinkRequest {
    const SCHEMA: &'static Schema = &LINK_REQUEST_SCHEMA;

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_string(out, "link", &self.link)?;
        put_i64(out, self.id);
        put_i64(out, self.api_id);
        put_string(out, "parameter", &self.parameter)?;
        put_f64(out, self.v);
        put_f64(out, self.w);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            link: r.read_string("link")?,
            id: r.read_i64()?,
            api_id: r.read_i64()?,
            parameter: r.read_string("parameter")?,
            v: r.read_f64()?,
            w: r.read_f64()?,
        })
    }
}

const SEMANTIC_OP_SCHEMA: Schema = Schema {
    type_name: "semgeonav.semantic_op_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("seq", P::Int64),
        Member::scalar("kind", P::Int8),
        Member::scalar("number", P::Int64),
        Member::scalar("text", P::String),
        Member::scalar("destination", P::Int32),
        Member::scalar("num_images", P::Int32),
        Member::array(
            "images",
            MemberType::Struct(&RGB_IMAGE_SCHEMA),
            &[Dim::Var("num_images")],
        ),
        Member::scalar("time_s", P::Double),
        doubles("pose", &[Dim::Const("3")]),
        Member::scalar("has_rgb", P::Boolean),
        Member::scalar("rgb_utime", P::Int64),
        Member::scalar("rgb_seq", P::Int64),
    ],
};

/// `semgeonav.semantic_op_t`: one thing the semantic loop did with its candidate source.
/// Which members mean something depends on `kind` (see `bridge/lcm/semantic_op_t.lcm`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SemanticOp {
    /// Wall clock, µs.
    pub utime: i64,
    /// The op's place in the run, from 0 (a gap: an op the log dropped).
    pub seq: i64,
    /// [`Self::RESET`], [`Self::ROUTE`], [`Self::GOAL`], [`Self::CYCLE`].
    pub kind: i8,
    /// RESET: the seed; GOAL: the goal id; CYCLE: the cycle's number.
    pub number: i64,
    /// ROUTE: the route's name.
    pub text: String,
    /// ROUTE: the destination node (-1: the last).
    pub destination: i32,
    /// ROUTE: the node images, node 0 first; GOAL: the goal image.
    pub images: Vec<RgbImage>,
    /// CYCLE: the observation's time, seconds since the source started.
    pub time_s: f64,
    /// CYCLE: the pose the candidates' frame is at: x, y (m), yaw (rad).
    pub pose: [f64; 3],
    /// CYCLE: whether an RGB frame was observed.
    pub has_rgb: bool,
    /// CYCLE: its `rgb_image_t`'s utime.
    pub rgb_utime: i64,
    /// CYCLE: its `rgb_image_t`'s seq.
    pub rgb_seq: i64,
}

impl SemanticOp {
    /// The source was reset.
    pub const RESET: i8 = 1;
    /// A route to follow (or none).
    pub const ROUTE: i8 = 2;
    /// A new goal.
    pub const GOAL: i8 = 3;
    /// A proposal asked for.
    pub const CYCLE: i8 = 4;
}

impl LcmMessage for SemanticOp {
    const SCHEMA: &'static Schema = &SEMANTIC_OP_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(
            self.images
                .iter()
                .map(|i| i.data.len().saturating_add(RgbImage::MIN_BODY_LEN))
                .sum(),
        )
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.seq);
        put_i8(out, self.kind);
        put_i64(out, self.number);
        put_string(out, "text", &self.text)?;
        put_i32(out, self.destination);
        put_len(out, "num_images", self.images.len())?;
        encode_all(out, &self.images)?;
        put_f64(out, self.time_s);
        put_f64s(out, &self.pose);
        put_bool(out, self.has_rgb);
        put_i64(out, self.rgb_utime);
        put_i64(out, self.rgb_seq);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let utime = r.read_i64()?;
        let seq = r.read_i64()?;
        let kind = r.read_i8()?;
        let number = r.read_i64()?;
        let text = r.read_string("text")?;
        let destination = r.read_i32()?;
        let n = r.read_len("num_images", RgbImage::MIN_BODY_LEN)?;
        let images = decode_all(r, n)?;
        let time_s = r.read_f64()?;
        let p = read_f64s(r, 3)?;
        Ok(Self {
            utime,
            seq,
            kind,
            number,
            text,
            destination,
            images,
            time_s,
            pose: [p[0], p[1], p[2]],
            has_rgb: r.read_bool("has_rgb")?,
            rgb_utime: r.read_i64()?,
            rgb_seq: r.read_i64()?,
        })
    }
}
