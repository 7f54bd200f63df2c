//! The plottable JSON messages of [`super::TELEMETRY_TOPIC`] and [`super::COMMAND_TOPIC`], and their JSON
//! schemas (draft 2020-12), made from the `.lcm` types: each property that is an LCM member
//! takes its type and its description from the member's schema and documentation.

use serde::Serialize;
use serde_json::{Value, json};

use super::{COMMAND_SCHEMA_NAME, TELEMETRY_SCHEMA_NAME, selected, state_text, stop_reason_text};
use crate::msgs::schema::{MemberType, Primitive, Schema};
use crate::msgs::{Candidate, LcmMessage, Telemetry, VelocityCommand};

/// The cost terms of the selected candidate (JSON).
#[derive(Debug, Serialize)]
pub(super) struct CostJson {
    index: i32,
    collision: f64,
    smoothness: f64,
    deviation: f64,
    progress: f64,
    clearance: f64,
    total: f64,
    min_clearance_m: f64,
    iterations: i32,
}

/// The plottable values of a telemetry message ([`TELEMETRY_TOPIC`]).
#[derive(Debug, Serialize)]
pub(super) struct TelemetryJson<'a> {
    seq: i64,
    state: i8,
    state_text: &'static str,
    planner_mode: &'a str,
    ttc_s: f64,
    center_m: f64,
    left_m: f64,
    right_m: f64,
    approach_speed_mps: f64,
    emergency: bool,
    suppress_left: bool,
    suppress_right: bool,
    blind: bool,
    v: f64,
    w: f64,
    stop_reasons: i32,
    stop_reasons_text: String,
    latched_reasons: i32,
    latched_reasons_text: String,
    selected: i32,
    num_candidates: usize,
    num_points: usize,
    selected_cost: Option<CostJson>,
    x: f64,
    y: f64,
    yaw: f64,
    goal_id: i64,
    goal_distance: f64,
    latency_p50_ms: f64,
    latency_p99_ms: f64,
    semantic_cycle_ms: f64,
}

pub(super) fn telemetry_json(m: &Telemetry) -> TelemetryJson<'_> {
    TelemetryJson {
        seq: m.seq,
        state: m.state,
        state_text: state_text(m.state),
        planner_mode: &m.planner_mode,
        ttc_s: m.ttc_s,
        center_m: m.center_m,
        left_m: m.left_m,
        right_m: m.right_m,
        approach_speed_mps: m.approach_speed_mps,
        emergency: m.emergency,
        suppress_left: m.suppress_left,
        suppress_right: m.suppress_right,
        blind: m.blind,
        v: m.v,
        w: m.w,
        stop_reasons: m.stop_reasons,
        stop_reasons_text: stop_reason_text(m.stop_reasons),
        latched_reasons: m.latched_reasons,
        latched_reasons_text: stop_reason_text(m.latched_reasons),
        selected: m.selected,
        num_candidates: m.candidates.len(),
        num_points: m.points_x.len(),
        selected_cost: selected(m).map(|c| CostJson {
            index: c.index,
            collision: c.collision,
            smoothness: c.smoothness,
            deviation: c.deviation,
            progress: c.progress,
            clearance: c.clearance,
            total: c.total,
            min_clearance_m: c.min_clearance_m,
            iterations: c.iterations,
        }),
        x: m.x,
        y: m.y,
        yaw: m.yaw,
        goal_id: m.goal_id,
        goal_distance: m.goal_distance,
        latency_p50_ms: m.latency_p50_ms,
        latency_p99_ms: m.latency_p99_ms,
        semantic_cycle_ms: m.semantic_cycle_ms,
    }
}

/// A velocity command ([`COMMAND_TOPIC`]).
#[derive(Debug, Serialize)]
pub(super) struct CommandJson {
    seq: i64,
    depth_utime: i64,
    v: f64,
    w: f64,
    stop: bool,
    stop_reasons: i32,
    stop_reasons_text: String,
}

pub(super) fn command_json(m: &VelocityCommand) -> CommandJson {
    CommandJson {
        seq: m.seq,
        depth_utime: m.depth_utime,
        v: m.v,
        w: m.w,
        stop: m.stop,
        stop_reasons: m.stop_reasons,
        stop_reasons_text: stop_reason_text(m.stop_reasons),
    }
}

/// A JSON schema (draft 2020-12) of an object with exactly `properties`, all required.
fn object_schema(title: &str, properties: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = properties.iter().map(|(k, _)| *k).collect();
    let props: serde_json::Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false,
    })
}

fn json_schema(name: &str, schema: &Value) -> foxglove::Schema {
    foxglove::Schema::new(name, "jsonschema", schema.to_string().into_bytes())
}

/// The JSON schema of the LCM member `name` of `schema`: its type (a float may be `null`:
/// JSON has no NaN nor infinity) and, as its description, the member's documentation from
/// its `.lcm` file. `None` if `schema` has no such member.
fn lcm_property(schema: &Schema, name: &str) -> Option<Value> {
    let member = schema.members.iter().find(|m| m.name == name)?;
    let ty = match member.ty {
        // Only scalars are plotted; an array member stands for its length.
        MemberType::Primitive(_) if !member.dims.is_empty() => json!("integer"),
        MemberType::Primitive(Primitive::Float | Primitive::Double) => json!(["number", "null"]),
        MemberType::Primitive(Primitive::Boolean) => json!("boolean"),
        MemberType::Primitive(Primitive::String) => json!("string"),
        MemberType::Primitive(_) => json!("integer"),
        MemberType::Struct(_) => json!("object"),
    };
    let description = member
        .doc
        .split("\n\n")
        .next()
        .unwrap_or("")
        .replace('\n', " ");
    Some(json!({"type": ty, "description": description}))
}

/// The properties `names`, each the LCM member of the same name of `schema`.
fn lcm_properties<'a>(schema: &Schema, names: &[&'a str]) -> Vec<(&'a str, Value)> {
    names
        .iter()
        .map(|n| (*n, lcm_property(schema, n).unwrap_or_else(|| json!({}))))
        .collect()
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

/// The members of [`CostJson`], all of `candidate_t`.
const COST_MEMBERS: [&str; 9] = [
    "index",
    "collision",
    "smoothness",
    "deviation",
    "progress",
    "clearance",
    "total",
    "min_clearance_m",
    "iterations",
];

/// The members of `telemetry_t` in [`TelemetryJson`]; `num_candidates` and `num_points`
/// are the lengths of their arrays, as on the wire.
const TELEMETRY_MEMBERS: [&str; 27] = [
    "seq",
    "state",
    "planner_mode",
    "ttc_s",
    "center_m",
    "left_m",
    "right_m",
    "approach_speed_mps",
    "emergency",
    "suppress_left",
    "suppress_right",
    "blind",
    "v",
    "w",
    "stop_reasons",
    "latched_reasons",
    "selected",
    "num_candidates",
    "num_points",
    "x",
    "y",
    "yaw",
    "goal_id",
    "goal_distance",
    "latency_p50_ms",
    "latency_p99_ms",
    "semantic_cycle_ms",
];

/// The members of `velocity_command_t` in [`CommandJson`].
const COMMAND_MEMBERS: [&str; 6] = ["seq", "depth_utime", "v", "w", "stop", "stop_reasons"];

/// The JSON schema of [`TELEMETRY_TOPIC`]: the `telemetry_t` members as the `.lcm` file
/// documents them, the texts made from them, and the selected candidate's cost terms.
pub(super) fn telemetry_schema() -> foxglove::Schema {
    let mut cost = object_schema(
        "the selected candidate's cost terms (null: none selected)",
        lcm_properties(Candidate::SCHEMA, &COST_MEMBERS),
    );
    if let Some(o) = cost.as_object_mut() {
        o.remove("$schema");
        o.insert("type".to_owned(), json!(["object", "null"]));
    }
    let mut properties = lcm_properties(Telemetry::SCHEMA, &TELEMETRY_MEMBERS);
    properties.extend([
        ("state_text", string("the state as text")),
        ("stop_reasons_text", string("active stop reasons")),
        ("latched_reasons_text", string("latched stop reasons")),
        ("selected_cost", cost),
    ]);
    json_schema(
        TELEMETRY_SCHEMA_NAME,
        &object_schema(TELEMETRY_SCHEMA_NAME, properties),
    )
}

/// The JSON schema of [`COMMAND_TOPIC`]: the `velocity_command_t` members as the `.lcm`
/// file documents them, and the stop reasons as text.
pub(super) fn command_schema() -> foxglove::Schema {
    let mut properties = lcm_properties(VelocityCommand::SCHEMA, &COMMAND_MEMBERS);
    properties.push(("stop_reasons_text", string("stop reasons")));
    json_schema(
        COMMAND_SCHEMA_NAME,
        &object_schema(COMMAND_SCHEMA_NAME, properties),
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn every_json_property_is_documented_by_its_lcm_member() {
        for (schema, names) in [
            (Candidate::SCHEMA, &COST_MEMBERS[..]),
            (Telemetry::SCHEMA, &TELEMETRY_MEMBERS[..]),
            (VelocityCommand::SCHEMA, &COMMAND_MEMBERS[..]),
        ] {
            for name in names {
                let p = lcm_property(schema, name).unwrap();
                assert!(
                    !p["description"].as_str().unwrap().is_empty(),
                    "{}.{name}",
                    schema.type_name
                );
            }
        }
        assert!(lcm_property(Telemetry::SCHEMA, "no_such_member").is_none());
        let ttc = lcm_property(Telemetry::SCHEMA, "ttc_s").unwrap();
        assert_eq!(ttc["type"], json!(["number", "null"]));
        assert_eq!(
            lcm_property(Telemetry::SCHEMA, "num_points").unwrap()["type"],
            "integer"
        );
        assert_eq!(
            lcm_property(VelocityCommand::SCHEMA, "stop").unwrap()["type"],
            "boolean"
        );
    }

    #[test]
    fn json_messages_have_every_schema_property() {
        let m = Telemetry {
            candidates: vec![Candidate::default()],
            selected: 0,
            ..Default::default()
        };
        let check = |schema: &foxglove::Schema, value: Value| {
            let schema: Value = serde_json::from_slice(&schema.data).unwrap();
            let props = schema["properties"].as_object().unwrap();
            let obj = value.as_object().unwrap();
            let mut a: Vec<_> = props.keys().collect();
            let mut b: Vec<_> = obj.keys().collect();
            a.sort();
            b.sort();
            assert_eq!(a, b);
        };
        check(
            &telemetry_schema(),
            serde_json::to_value(telemetry_json(&m)).unwrap(),
        );
        check(
            &command_schema(),
            serde_json::to_value(command_json(&VelocityCommand::default())).unwrap(),
        );
    }
}
