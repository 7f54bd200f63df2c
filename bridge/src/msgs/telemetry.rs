//! Telemetry: `telemetry_t` and the structs it nests, `candidate_t` and `stream_stat_t`.

use serde::{Deserialize, Serialize};

use super::schema::{Dim, Member, MemberType, Primitive as P, Schema};
use super::wire::{
    put_bool, put_f32, put_f32s, put_f64, put_i8, put_i16, put_i32, put_i64, put_len, put_string,
    put_strings, same_len,
};
use super::{CodecError, LcmMessage, Reader, decode_all, encode_all};

const fn floats(name: &'static str, dims: &'static [Dim]) -> Member {
    Member::array(name, MemberType::Primitive(P::Float), dims)
}

const CANDIDATE_SCHEMA: Schema = Schema {
    type_name: "semgeonav.candidate_t",
    members: &[
        Member::scalar("index", P::Int32),
        Member::scalar("num_waypoints", P::Int32),
        floats("input_x", &[Dim::Var("num_waypoints")]),
        floats("input_y", &[Dim::Var("num_waypoints")]),
        floats("refined_x", &[Dim::Var("num_waypoints")]),
        floats("refined_y", &[Dim::Var("num_waypoints")]),
        Member::scalar("collision", P::Double),
        Member::scalar("smoothness", P::Double),
        Member::scalar("deviation", P::Double),
        Member::scalar("progress", P::Double),
        Member::scalar("clearance", P::Double),
        Member::scalar("total", P::Double),
        Member::scalar("min_clearance_m", P::Double),
        Member::scalar("iterations", P::Int32),
    ],
};

/// `semgeonav.candidate_t`: one candidate trajectory of a planning cycle and its cost terms
/// (robot frame, metres). The four waypoint arrays share `num_waypoints` on the wire and
/// must have equal lengths.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Candidate {
    /// Index in the semantic module's output.
    pub index: i32,
    /// The candidate before refinement (after TTC reshaping, q^0): x of each waypoint.
    pub input_x: Vec<f32>,
    /// The candidate before refinement: y of each waypoint.
    pub input_y: Vec<f32>,
    /// The refined trajectory: x of each waypoint.
    pub refined_x: Vec<f32>,
    /// The refined trajectory: y of each waypoint.
    pub refined_y: Vec<f32>,
    /// Collision cost of the refined trajectory.
    pub collision: f64,
    /// Smoothness cost.
    pub smoothness: f64,
    /// Deviation cost.
    pub deviation: f64,
    /// Progress cost.
    pub progress: f64,
    /// Clearance cost.
    pub clearance: f64,
    /// The weighted sum C(q) of the five terms.
    pub total: f64,
    /// `min_i delta_i`, metres (negative when no obstacle is in range).
    pub min_clearance_m: f64,
    /// Optimizer iterations.
    pub iterations: i32,
}

impl LcmMessage for Candidate {
    const SCHEMA: &'static Schema = &CANDIDATE_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(self.input_x.len().saturating_mul(16))
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        let n = self.input_x.len();
        same_len("input_y", n, self.input_y.len())?;
        same_len("refined_x", n, self.refined_x.len())?;
        same_len("refined_y", n, self.refined_y.len())?;
        put_i32(out, self.index);
        put_len(out, "num_waypoints", n)?;
        put_f32s(out, &self.input_x);
        put_f32s(out, &self.input_y);
        put_f32s(out, &self.refined_x);
        put_f32s(out, &self.refined_y);
        put_f64(out, self.collision);
        put_f64(out, self.smoothness);
        put_f64(out, self.deviation);
        put_f64(out, self.progress);
        put_f64(out, self.clearance);
        put_f64(out, self.total);
        put_f64(out, self.min_clearance_m);
        put_i32(out, self.iterations);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let index = r.read_i32()?;
        // Four float arrays of this length follow: 16 bytes per waypoint.
        let n = r.read_len("num_waypoints", 16)?;
        Ok(Self {
            index,
            input_x: r.read_f32s(n)?,
            input_y: r.read_f32s(n)?,
            refined_x: r.read_f32s(n)?,
            refined_y: r.read_f32s(n)?,
            collision: r.read_f64()?,
            smoothness: r.read_f64()?,
            deviation: r.read_f64()?,
            progress: r.read_f64()?,
            clearance: r.read_f64()?,
            total: r.read_f64()?,
            min_clearance_m: r.read_f64()?,
            iterations: r.read_i32()?,
        })
    }
}

const STREAM_STAT_SCHEMA: Schema = Schema {
    type_name: "semgeonav.stream_stat_t",
    members: &[
        Member::scalar("name", P::String),
        Member::scalar("age_s", P::Double),
        Member::scalar("rate_hz", P::Double),
        Member::scalar("received", P::Int64),
        Member::scalar("malformed", P::Int64),
        Member::scalar("dropped", P::Int64),
        Member::scalar("refused", P::Int64),
    ],
};

/// `semgeonav.stream_stat_t`: health of one input stream of the bridge.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StreamStat {
    /// Stream name: `"depth"`, `"rgb"`, `"state"`, `"candidates"`, `"goal"`, `"operator"`.
    pub name: String,
    /// Seconds since the last good message (negative: none yet).
    pub age_s: f64,
    /// Messages per second over the last second.
    pub rate_hz: f64,
    /// Good messages so far.
    pub received: i64,
    /// Malformed messages dropped (wrong fingerprint, truncated, oversized, invalid).
    pub malformed: i64,
    /// Good messages dropped because the consumer was behind.
    pub dropped: i64,
    /// Well-formed messages refused: a depth frame whose calibration is not the configured
    /// camera's; a START or goal without a valid signature, stale or replayed.
    pub refused: i64,
}

impl LcmMessage for StreamStat {
    const SCHEMA: &'static Schema = &STREAM_STAT_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(self.name.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_string(out, "name", &self.name)?;
        put_f64(out, self.age_s);
        put_f64(out, self.rate_hz);
        put_i64(out, self.received);
        put_i64(out, self.malformed);
        put_i64(out, self.dropped);
        put_i64(out, self.refused);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            name: r.read_string("name")?,
            age_s: r.read_f64()?,
            rate_hz: r.read_f64()?,
            received: r.read_i64()?,
            malformed: r.read_i64()?,
            dropped: r.read_i64()?,
            refused: r.read_i64()?,
        })
    }
}

const TELEMETRY_SCHEMA: Schema = Schema {
    type_name: "semgeonav.telemetry_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("seq", P::Int64),
        Member::scalar("state", P::Int8),
        Member::scalar("planner_mode", P::String),
        Member::scalar("stop_reasons", P::Int32),
        Member::scalar("latched_reasons", P::Int32),
        Member::scalar("ttc_s", P::Double),
        Member::scalar("center_m", P::Double),
        Member::scalar("left_m", P::Double),
        Member::scalar("right_m", P::Double),
        Member::scalar("approach_speed_mps", P::Double),
        Member::scalar("emergency", P::Boolean),
        Member::scalar("suppress_left", P::Boolean),
        Member::scalar("suppress_right", P::Boolean),
        Member::scalar("blind", P::Boolean),
        Member::scalar("v", P::Double),
        Member::scalar("w", P::Double),
        Member::scalar("selected", P::Int32),
        Member::scalar("num_candidates", P::Int32),
        Member::array(
            "candidates",
            MemberType::Struct(&CANDIDATE_SCHEMA),
            &[Dim::Var("num_candidates")],
        ),
        Member::scalar("num_points", P::Int32),
        floats("points_x", &[Dim::Var("num_points")]),
        floats("points_y", &[Dim::Var("num_points")]),
        Member::scalar("x", P::Double),
        Member::scalar("y", P::Double),
        Member::scalar("yaw", P::Double),
        Member::scalar("goal_id", P::Int64),
        Member::scalar("goal_name", P::String),
        Member::scalar("goal_distance", P::Double),
        Member::scalar("route_name", P::String),
        Member::scalar("route_nodes", P::Int32),
        Member::scalar("route_destination", P::Int32),
        Member::scalar("route_closest", P::Int32),
        Member::scalar("route_subgoal", P::Int32),
        Member::scalar("window_first", P::Int32),
        Member::scalar("num_window", P::Int32),
        floats("window_distances", &[Dim::Var("num_window")]),
        Member::scalar("recording", P::String),
        Member::scalar("recorded_nodes", P::Int32),
        Member::scalar("num_streams", P::Int32),
        Member::array(
            "streams",
            MemberType::Struct(&STREAM_STAT_SCHEMA),
            &[Dim::Var("num_streams")],
        ),
        Member::scalar("latency_p50_ms", P::Double),
        Member::scalar("latency_p99_ms", P::Double),
        Member::scalar("semantic_cycle_ms", P::Double),
        Member::scalar("health_level", P::Int8),
        Member::scalar("health_age_s", P::Double),
        Member::scalar("battery_soc_pct", P::Float),
        Member::scalar("battery_voltage_v", P::Float),
        Member::scalar("battery_current_a", P::Float),
        Member::scalar("motor_temp_max_c", P::Float),
        Member::scalar("motor_temp_max_index", P::Int8),
        Member::array(
            "foot_force",
            MemberType::Primitive(P::Int16),
            &[Dim::Const("4")],
        ),
        Member::scalar("link_state", P::Int8),
        Member::scalar("link_detail", P::String),
        Member::scalar("checks_off", P::Int32),
        Member::scalar("num_events", P::Int32),
        Member::array(
            "events",
            MemberType::Primitive(P::String),
            &[Dim::Var("num_events")],
        ),
    ],
};

/// `semgeonav.telemetry_t`: the bridge's state after each planning cycle and on every
/// watchdog tick. `points_x` and `points_y` share `num_points` on the wire and must have
/// equal lengths.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Telemetry {
    /// Time of publication, microseconds.
    pub utime: i64,
    /// Publication counter.
    pub seq: i64,
    /// `STATE_*`.
    pub state: i8,
    /// The planner mode: `"full"`, `"gradient"`, `"ttc"`, `"apf"` or `"raw"`.
    pub planner_mode: String,
    /// Active stop reasons (`STOP_*` bits).
    pub stop_reasons: i32,
    /// Latched stop reasons (cleared only by the operator's START).
    pub latched_reasons: i32,
    /// TTC risk: time to contact, seconds (negative: not approaching).
    pub ttc_s: f64,
    /// Centre region depth, metres (negative: no depth).
    pub center_m: f64,
    /// Left region depth, metres (negative: no depth).
    pub left_m: f64,
    /// Right region depth, metres (negative: no depth).
    pub right_m: f64,
    /// Approach speed, m/s.
    pub approach_speed_mps: f64,
    /// TTC emergency flag.
    pub emergency: bool,
    /// Left turns suppressed.
    pub suppress_left: bool,
    /// Right turns suppressed.
    pub suppress_right: bool,
    /// No usable depth.
    pub blind: bool,
    /// Forward speed commanded this cycle, m/s.
    pub v: f64,
    /// Yaw rate commanded this cycle, rad/s.
    pub w: f64,
    /// Index into `candidates` of the selected one (-1: none).
    pub selected: i32,
    /// Candidates of the last planning cycle (`num_candidates` on the wire).
    pub candidates: Vec<Candidate>,
    /// Obstacle points of the last cycle in the robot frame, x, metres (subsampled;
    /// `num_points` on the wire).
    pub points_x: Vec<f32>,
    /// Obstacle points, y, metres (as long as `points_x`).
    pub points_y: Vec<f32>,
    /// Odometry x, metres.
    pub x: f64,
    /// Odometry y, metres.
    pub y: f64,
    /// Odometry yaw, radians.
    pub yaw: f64,
    /// Current goal (-1: none).
    pub goal_id: i64,
    /// The current goal's name.
    pub goal_name: String,
    /// The model's predicted temporal distance to the goal (negative: unknown).
    pub goal_distance: f64,
    /// The route being followed (empty: none).
    pub route_name: String,
    /// Nodes on that route (0: none).
    pub route_nodes: i32,
    /// Its destination node (-1: none).
    pub route_destination: i32,
    /// The closest node after the last semantic cycle (-1: none yet).
    pub route_closest: i32,
    /// The subgoal the candidates head for (-1: none yet).
    pub route_subgoal: i32,
    /// The first node of the last cycle's window (-1: none).
    pub window_first: i32,
    /// The distance head's prediction for each node of that window, in order
    /// (`num_window` on the wire).
    pub window_distances: Vec<f32>,
    /// The route being recorded (empty: none).
    pub recording: String,
    /// Nodes recorded so far.
    pub recorded_nodes: i32,
    /// Input streams (`num_streams` on the wire).
    pub streams: Vec<StreamStat>,
    /// Depth frame received -> command published, milliseconds, median over the last 256
    /// frames.
    pub latency_p50_ms: f64,
    /// The same latency, 99th percentile.
    pub latency_p99_ms: f64,
    /// The last semantic cycle's duration, milliseconds.
    pub semantic_cycle_ms: f64,
    /// Robot health level (`HEALTH_*`; `HEALTH_NONE`: no `rt/lowstate` received).
    pub health_level: i8,
    /// Age of the robot health, seconds (negative: none).
    pub health_age_s: f64,
    /// Battery state of charge, percent.
    pub battery_soc_pct: f32,
    /// Pack voltage, V.
    pub battery_voltage_v: f32,
    /// Pack current, A.
    pub battery_current_a: f32,
    /// The hottest leg motor's temperature, degrees C.
    pub motor_temp_max_c: f32,
    /// Its index (0-11; -1: none).
    pub motor_temp_max_index: i8,
    /// Foot contact forces (raw sensor counts; front right, front left, rear right, rear left).
    pub foot_force: [i16; 4],
    /// The robot link's state (`LINK_*`).
    pub link_state: i8,
    /// What the robot link knows, in words.
    pub link_detail: String,
    /// Safety checks switched off by the configuration (`CHECK_*` bits).
    pub checks_off: i32,
    /// Recent log events, oldest first (`num_events` on the wire).
    pub events: Vec<String>,
}

impl Telemetry {
    /// `state`: idle (not started).
    pub const STATE_IDLE: i8 = 0;
    /// `state`: running.
    pub const STATE_RUNNING: i8 = 1;
    /// `state`: stopped.
    pub const STATE_STOPPED: i8 = 2;
    /// `state`: emergency-stopped.
    pub const STATE_ESTOP: i8 = 3;

    /// Stop reason bit: the depth stream is stale.
    pub const STOP_DEPTH_STALE: i32 = 1;
    /// Stop reason bit: the candidates are stale.
    pub const STOP_CANDIDATES_STALE: i32 = 2;
    /// Stop reason bit: the robot state is stale.
    pub const STOP_STATE_STALE: i32 = 4;
    /// Stop reason bit: emergency stop.
    pub const STOP_ESTOP: i32 = 8;
    /// Stop reason bit: the planner failed.
    pub const STOP_PLANNER_ERROR: i32 = 16;
    /// Stop reason bit: the operator stopped the robot.
    pub const STOP_OPERATOR: i32 = 32;
    /// Stop reason bit: no goal.
    pub const STOP_NO_GOAL: i32 = 64;
    /// Stop reason bit: shutting down.
    pub const STOP_SHUTDOWN: i32 = 128;
    /// Stop reason bit: the link to the robot is down.
    pub const STOP_ROBOT_LINK: i32 = 256;
    /// Stop reason bit: the serial e-stop is pressed.
    pub const STOP_SERIAL_ESTOP: i32 = 512;
    /// Stop reason bit: the goal is reached.
    pub const STOP_GOAL_REACHED: i32 = 1024;
    /// Stop reason bit: the depth camera sees nothing where it must see the floor, or frames
    /// that are physically implausible.
    pub const STOP_DEPTH_BLIND: i32 = 2048;
    /// Stop reason bit: the robot's battery is at or below its critical charge.
    pub const STOP_BATTERY_CRITICAL: i32 = 4096;
    /// Stop reason bit: a leg motor is at or above its critical temperature.
    pub const STOP_MOTOR_OVERHEAT: i32 = 8192;

    /// `health_level`: no robot health received.
    pub const HEALTH_NONE: i8 = 0;
    /// `health_level`: within every threshold.
    pub const HEALTH_OK: i8 = 1;
    /// `health_level`: a warning threshold crossed (low battery, warm motor).
    pub const HEALTH_WARN: i8 = 2;
    /// `health_level`: a critical threshold crossed (the robot is stopped).
    pub const HEALTH_CRITICAL: i8 = 3;

    /// `link_state`: the link cannot know whether the robot hears it (LCM).
    pub const LINK_UNCONFIRMED: i8 = 0;
    /// `link_state`: the robot's side is matched with our type.
    pub const LINK_DELIVERING: i8 = 1;
    /// `link_state`: nobody on the robot's side hears the commands (`STOP_ROBOT_LINK`).
    pub const LINK_NOT_DELIVERING: i8 = 2;

    /// `checks_off` bit: the depth health check (`[safety.depth] enabled = false`).
    pub const CHECK_DEPTH: i32 = 1;
}

impl LcmMessage for Telemetry {
    const SCHEMA: &'static Schema = &TELEMETRY_SCHEMA;

    fn body_len_hint(&self) -> usize {
        let candidates: usize = self.candidates.iter().map(|c| c.body_len_hint()).sum();
        let streams: usize = self.streams.iter().map(|s| s.body_len_hint()).sum();
        let events: usize = self.events.iter().map(|e| e.len() + 5).sum();
        // The health block: 1 + 8 + 4 * 4 + 1 + 4 * 2 bytes; the link detail.
        let events = events + 34 + self.link_detail.len();
        Self::MIN_BODY_LEN
            .saturating_add(self.planner_mode.len())
            .saturating_add(self.goal_name.len())
            .saturating_add(self.route_name.len())
            .saturating_add(self.recording.len())
            .saturating_add(self.window_distances.len().saturating_mul(4))
            .saturating_add(candidates)
            .saturating_add(self.points_x.len().saturating_mul(8))
            .saturating_add(streams)
            .saturating_add(events)
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        same_len("points_y", self.points_x.len(), self.points_y.len())?;
        put_i64(out, self.utime);
        put_i64(out, self.seq);
        put_i8(out, self.state);
        put_string(out, "planner_mode", &self.planner_mode)?;
        put_i32(out, self.stop_reasons);
        put_i32(out, self.latched_reasons);
        put_f64(out, self.ttc_s);
        put_f64(out, self.center_m);
        put_f64(out, self.left_m);
        put_f64(out, self.right_m);
        put_f64(out, self.approach_speed_mps);
        put_bool(out, self.emergency);
        put_bool(out, self.suppress_left);
        put_bool(out, self.suppress_right);
        put_bool(out, self.blind);
        put_f64(out, self.v);
        put_f64(out, self.w);
        put_i32(out, self.selected);
        put_len(out, "num_candidates", self.candidates.len())?;
        encode_all(out, &self.candidates)?;
        put_len(out, "num_points", self.points_x.len())?;
        put_f32s(out, &self.points_x);
        put_f32s(out, &self.points_y);
        put_f64(out, self.x);
        put_f64(out, self.y);
        put_f64(out, self.yaw);
        put_i64(out, self.goal_id);
        put_string(out, "goal_name", &self.goal_name)?;
        put_f64(out, self.goal_distance);
        put_string(out, "route_name", &self.route_name)?;
        put_i32(out, self.route_nodes);
        put_i32(out, self.route_destination);
        put_i32(out, self.route_closest);
        put_i32(out, self.route_subgoal);
        put_i32(out, self.window_first);
        put_len(out, "num_window", self.window_distances.len())?;
        put_f32s(out, &self.window_distances);
        put_string(out, "recording", &self.recording)?;
        put_i32(out, self.recorded_nodes);
        put_len(out, "num_streams", self.streams.len())?;
        encode_all(out, &self.streams)?;
        put_f64(out, self.latency_p50_ms);
        put_f64(out, self.latency_p99_ms);
        put_f64(out, self.semantic_cycle_ms);
        put_i8(out, self.health_level);
        put_f64(out, self.health_age_s);
        put_f32(out, self.battery_soc_pct);
        put_f32(out, self.battery_voltage_v);
        put_f32(out, self.battery_current_a);
        put_f32(out, self.motor_temp_max_c);
        put_i8(out, self.motor_temp_max_index);
        for f in self.foot_force {
            put_i16(out, f);
        }
        put_i8(out, self.link_state);
        put_string(out, "link_detail", &self.link_detail)?;
        put_i32(out, self.checks_off);
        put_len(out, "num_events", self.events.len())?;
        put_strings(out, "events", &self.events)
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let utime = r.read_i64()?;
        let seq = r.read_i64()?;
        let state = r.read_i8()?;
        let planner_mode = r.read_string("planner_mode")?;
        let stop_reasons = r.read_i32()?;
        let latched_reasons = r.read_i32()?;
        let ttc_s = r.read_f64()?;
        let center_m = r.read_f64()?;
        let left_m = r.read_f64()?;
        let right_m = r.read_f64()?;
        let approach_speed_mps = r.read_f64()?;
        let emergency = r.read_bool("emergency")?;
        let suppress_left = r.read_bool("suppress_left")?;
        let suppress_right = r.read_bool("suppress_right")?;
        let blind = r.read_bool("blind")?;
        let v = r.read_f64()?;
        let w = r.read_f64()?;
        let selected = r.read_i32()?;
        let n = r.read_len("num_candidates", Candidate::MIN_BODY_LEN)?;
        let candidates = decode_all(r, n)?;
        // Two float arrays of this length follow: 8 bytes per point.
        let n = r.read_len("num_points", 8)?;
        let points_x = r.read_f32s(n)?;
        let points_y = r.read_f32s(n)?;
        let x = r.read_f64()?;
        let y = r.read_f64()?;
        let yaw = r.read_f64()?;
        let goal_id = r.read_i64()?;
        let goal_name = r.read_string("goal_name")?;
        let goal_distance = r.read_f64()?;
        let route_name = r.read_string("route_name")?;
        let route_nodes = r.read_i32()?;
        let route_destination = r.read_i32()?;
        let route_closest = r.read_i32()?;
        let route_subgoal = r.read_i32()?;
        let window_first = r.read_i32()?;
        let n = r.read_len("num_window", 4)?;
        let window_distances = r.read_f32s(n)?;
        let recording = r.read_string("recording")?;
        let recorded_nodes = r.read_i32()?;
        let n = r.read_len("num_streams", StreamStat::MIN_BODY_LEN)?;
        let streams = decode_all(r, n)?;
        let latency_p50_ms = r.read_f64()?;
        let latency_p99_ms = r.read_f64()?;
        let semantic_cycle_ms = r.read_f64()?;
        let health_level = r.read_i8()?;
        let health_age_s = r.read_f64()?;
        let battery_soc_pct = r.read_f32()?;
        let battery_voltage_v = r.read_f32()?;
        let battery_current_a = r.read_f32()?;
        let motor_temp_max_c = r.read_f32()?;
        let motor_temp_max_index = r.read_i8()?;
        let mut foot_force = [0i16; 4];
        for f in &mut foot_force {
            *f = r.read_i16()?;
        }
        let link_state = r.read_i8()?;
        let link_detail = r.read_string("link_detail")?;
        let checks_off = r.read_i32()?;
        // An empty string takes 5 bytes.
        let n = r.read_len("num_events", 5)?;
        let events = r.read_strings("events", n)?;
        Ok(Self {
            utime,
            seq,
            state,
            planner_mode,
            stop_reasons,
            latched_reasons,
            ttc_s,
            center_m,
            left_m,
            right_m,
            approach_speed_mps,
            emergency,
            suppress_left,
            suppress_right,
            blind,
            v,
            w,
            selected,
            candidates,
            points_x,
            points_y,
            x,
            y,
            yaw,
            goal_id,
            goal_name,
            goal_distance,
            route_name,
            route_nodes,
            route_destination,
            route_closest,
            route_subgoal,
            window_first,
            window_distances,
            recording,
            recorded_nodes,
            streams,
            latency_p50_ms,
            latency_p99_ms,
            semantic_cycle_ms,
            health_level,
            health_age_s,
            battery_soc_pct,
            battery_voltage_v,
            battery_current_a,
            motor_temp_max_c,
            motor_temp_max_index,
            foot_force,
            link_state,
            link_detail,
            checks_off,
            events,
        })
    }
}
