//! `semgeonav-bridge export --mcap`: a field log written by [`EventLog`] (rotated into
//! several files) exported to MCAP, then read back by the official Python `mcap` reader:
//! every message of every channel is decoded with the published schemas (protobuf through
//! `mcap_protobuf`'s decoder on the file's own descriptors, and again with the published
//! `foxglove_schemas_protobuf` classes, which must agree; JSON validated against the
//! channel's JSON schema with `jsonschema`), and the counts per topic, the times and a few
//! values are checked against what was logged.
//!
//! Needs a Python with `mcap`, `mcap-protobuf-support`, `foxglove-schemas-protobuf`,
//! `jsonschema` and `pillow` (`SEMGEONAV_PYTHON`, else `$HOME/.cache/semgeonav/venv/bin/python`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::Path;
use std::time::Duration;

use semgeonav_bridge::config::BridgeConfig;
use semgeonav_bridge::fieldlog::file::{EventLog, LogSettings, rotated_path};
use semgeonav_bridge::fieldlog::{INFO_CHANNEL, LOOP_CHANNEL};
use semgeonav_bridge::foxglove::mcap::{ChannelNames, ExportError, export_mcap};
use semgeonav_bridge::foxglove::topics::{
    CANDIDATES_TOPIC, COMMAND_TOPIC, DEPTH_TOPIC, OBSTACLES_TOPIC, REFINED_TOPIC, RGB_JPEG_TOPIC,
    RGB_TOPIC, SELECTED_TOPIC, TELEMETRY_TOPIC, TF_TOPIC,
};
use semgeonav_bridge::msgs::{
    Candidate, DepthImage, LcmMessage, LogInfo, RgbImage, RobotState, Telemetry, VelocityCommand,
};
use serde_json::Value;

const T0: i64 = 1_800_000_000_000_000;

/// Writes `events` (utime, channel, bytes) as a field log at `first`, rotated every few KiB.
fn write_log(first: &Path, events: &[(i64, String, Vec<u8>)]) {
    let log = EventLog::start(LogSettings {
        path: first.to_owned(),
        max_file_bytes: 3 * 1024,
        max_files: 0,
        queue: 256,
        queue_bytes: 0,
        flush_interval: Duration::from_millis(10),
        budget_bytes: 0,
        min_free_bytes: 0,
    })
    .unwrap();
    for (utime, channel, data) in events {
        log.record(channel, *utime, data);
    }
    log.close();
    let stats = log.stats();
    assert_eq!(
        stats.dropped.load(std::sync::atomic::Ordering::Relaxed),
        0,
        "the test log lost records"
    );
}

fn candidate(k: i32) -> Candidate {
    let n = 5;
    let kf = k as f32;
    Candidate {
        index: k,
        input_x: (1..=n).map(|j| 0.25 * j as f32).collect(),
        input_y: vec![0.125 * kf; n],
        refined_x: (1..=n).map(|j| 0.25 * j as f32).collect(),
        refined_y: vec![0.125 * kf + 0.0625; n],
        collision: 0.5 + f64::from(k),
        smoothness: 0.25,
        deviation: 0.125,
        progress: -1.5,
        clearance: 0.75,
        total: 2.0 + f64::from(k),
        min_clearance_m: 0.875,
        iterations: 12,
    }
}

/// The Python side: reads the MCAP, decodes and validates everything, prints one JSON
/// object with what the Rust side checks.
const READ_BACK: &str = r#"
import io, json, sys
import jsonschema
from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
import foxglove_schemas_protobuf as fsp
import importlib
from PIL import Image

factory = DecoderFactory()
decoders = {}
validators = {}
out = {"topics": {}, "schemas": {}, "encodings": {}, "times": {}, "metadata": {}}
first = {}
values = {"ttc": [], "cmd_v": [], "cmd_text": [], "points": [], "selected_lines": [],
          "selected_meta": [], "selected_cost": [], "candidate_lines": [], "tf": [], "stop_text": []}

with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    summary = reader.get_summary()
    for m in reader.iter_metadata():
        out["metadata"][m.name] = dict(m.metadata)
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        topic = channel.topic
        out["topics"][topic] = out["topics"].get(topic, 0) + 1
        out["schemas"][topic] = schema.name
        out["encodings"][topic] = [schema.encoding, channel.message_encoding]
        out["times"].setdefault(topic, []).append([message.log_time, message.publish_time])
        if channel.message_encoding == "protobuf":
            assert schema.encoding == "protobuf", schema.encoding
            assert schema.name.startswith("foxglove."), schema.name
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            dynamic = decoders[channel.id](message.data)
            # The published schema package decodes the same bytes to the same message.
            cls_name = schema.name.split(".", 1)[1]
            module = importlib.import_module("foxglove_schemas_protobuf.%s_pb2" % cls_name)
            published = getattr(module, cls_name)()
            published.ParseFromString(message.data)
            a = MessageToDict(published, preserving_proto_field_name=True)
            b = MessageToDict(dynamic, preserving_proto_field_name=True)
            assert a == b, (topic, a, b)
            msg = published
        elif channel.message_encoding == "json":
            assert schema.encoding == "jsonschema", schema.encoding
            if channel.id not in validators:
                s = json.loads(schema.data)
                cls = jsonschema.validators.validator_for(s)
                cls.check_schema(s)
                validators[channel.id] = cls(s)
            msg = json.loads(message.data)
            validators[channel.id].validate(msg)
        else:
            raise SystemExit("unexpected message encoding %r on %s" % (channel.message_encoding, topic))

        if schema.name == "foxglove.RawImage" and topic not in first:
            first[topic] = {"width": msg.width, "height": msg.height, "encoding": msg.encoding,
                            "step": msg.step, "frame_id": msg.frame_id, "len": len(msg.data),
                            "head": list(msg.data[:6]),
                            "stamp": [msg.timestamp.seconds, msg.timestamp.nanos]}
        elif schema.name == "foxglove.CompressedImage" and topic not in first:
            img = Image.open(io.BytesIO(msg.data))
            first[topic] = {"format": msg.format, "frame_id": msg.frame_id,
                            "size": list(img.size), "mode": img.mode}
        elif schema.name == "foxglove.FrameTransform":
            values["tf"].append([msg.parent_frame_id, msg.child_frame_id,
                                 msg.translation.x, msg.translation.y, msg.translation.z,
                                 msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w])
        elif schema.name == "foxglove.PointCloud":
            assert msg.frame_id == "base_link"
            names = [f.name for f in msg.fields]
            assert names == ["x", "y", "z"], names
            n = len(msg.data) // msg.point_stride
            import struct
            pts = [struct.unpack_from("<fff", msg.data, i * msg.point_stride) for i in range(n)]
            values["points"].append([n, list(pts[0]) if pts else None])
        elif schema.name == "foxglove.SceneUpdate":
            (e,) = msg.entities
            assert e.frame_id == "base_link", e.frame_id
            if topic == "/planner/selected":
                values["selected_lines"].append([len(e.lines)] + [l.thickness for l in e.lines]
                                                + [len(l.points) for l in e.lines])
                values["selected_meta"].append({kv.key: kv.value for kv in e.metadata}.get("total"))
            elif topic == "/planner/candidates":
                values["candidate_lines"].append([len(e.lines)] + [len(l.points) for l in e.lines]
                                                 + [l.thickness for l in e.lines[:1]])
        elif topic == "/planner/telemetry":
            values["ttc"].append(msg["ttc_s"])
            values["stop_text"].append(msg["stop_reasons_text"])
            values["selected_cost"].append(
                None if msg["selected_cost"] is None else msg["selected_cost"]["total"])
        elif topic == "/command":
            values["cmd_v"].append(msg["v"])
            values["cmd_text"].append(msg["stop_reasons_text"])

    stats = summary.statistics
    out["statistics"] = {"messages": stats.message_count, "channels": stats.channel_count}
    out["compression"] = sorted({c.compression for c in summary.chunk_indexes})
out["first"] = first
out["values"] = values
print(json.dumps(out))
"#;

fn read_back(mcap: &Path) -> Value {
    let script = format!(
        "import sys\nsys.argv = ['read_back', {path:?}]\n{READ_BACK}",
        path = mcap.display().to_string()
    );
    serde_json::from_str(common::run_script(&script).trim()).unwrap()
}

#[test]
fn the_export_reads_back_with_the_published_schemas() {
    let dir = common::scratch("mcap-export");
    let first = dir.join("run.lcmlog");
    let cfg = BridgeConfig::default();
    let ch = &cfg.lcm.channels;
    let mut events: Vec<(i64, String, Vec<u8>)> = Vec::new();
    let mut push = |dt_ms: i64, channel: &str, data: Vec<u8>| {
        events.push((T0 + dt_ms * 1000, channel.to_owned(), data));
    };
    let info = LogInfo {
        utime: T0,
        version: "0.1.0-test".into(),
        config: toml::to_string(&cfg).unwrap(),
        source: "straight".into(),
        needs_goal: false,
    };
    push(0, INFO_CHANNEL, info.encode().unwrap());
    // Depth 32 x 24: pixel i holds 1000 + i millimetres.
    let (dw, dh) = (32usize, 24usize);
    for k in 0..3i64 {
        let data: Vec<u8> = (0..dw * dh)
            .flat_map(|i| (1000 + i as u16 + k as u16).to_le_bytes())
            .collect();
        let d = DepthImage {
            utime: T0 + (10 + 33 * k) * 1000 - 500,
            seq: k,
            width: dw as i32,
            height: dh as i32,
            fx: 20.0,
            fy: 20.0,
            cx: 16.0,
            cy: 12.0,
            data,
            ..Default::default()
        };
        push(10 + 33 * k, &ch.depth, d.encode().unwrap());
    }
    // A depth message that does not decode: skipped, counted.
    push(120, &ch.depth, vec![0xde, 0xad, 0xbe, 0xef]);
    // RGB8 16 x 12, twice, and JPEG 16 x 12, twice.
    let (rw, rh) = (16usize, 12usize);
    let rgb: Vec<u8> = (0..rw * rh * 3).map(|i| (i % 251) as u8).collect();
    for k in 0..2i64 {
        let m = RgbImage {
            utime: T0 + (20 + 50 * k) * 1000,
            seq: k,
            width: rw as i32,
            height: rh as i32,
            encoding: RgbImage::ENCODING_RGB8,
            data: rgb.clone(),
        };
        push(20 + 50 * k, &ch.rgb, m.encode().unwrap());
    }
    let mut jpeg = Vec::new();
    jpeg_encoder::Encoder::new(&mut jpeg, 90)
        .encode(&rgb, rw as u16, rh as u16, jpeg_encoder::ColorType::Rgb)
        .unwrap();
    for k in 0..2i64 {
        let m = RgbImage {
            utime: T0 + (30 + 50 * k) * 1000,
            seq: 2 + k,
            width: rw as i32,
            height: rh as i32,
            encoding: RgbImage::ENCODING_JPEG,
            data: jpeg.clone(),
        };
        push(30 + 50 * k, &ch.rgb, m.encode().unwrap());
    }
    // Odometry, four times.
    let poses = [
        (0.0, 0.0, 0.0),
        (0.5, 0.25, 0.5),
        (1.0, -0.5, -1.0),
        (1.5, 2.0, 3.0),
    ];
    for (k, (x, y, yaw)) in poses.iter().enumerate() {
        let s = RobotState {
            utime: T0 + (5 + 25 * k as i64) * 1000,
            x: *x,
            y: *y,
            yaw: *yaw,
            ..Default::default()
        };
        push(5 + 25 * k as i64, &ch.state, s.encode().unwrap());
    }
    // Commands, three times; the last an explicit stop.
    let stop_bits = Telemetry::STOP_OPERATOR | Telemetry::STOP_NO_GOAL;
    for k in 0..3i64 {
        let c = VelocityCommand {
            utime: T0 + (15 + 33 * k) * 1000,
            seq: k,
            depth_utime: T0,
            v: if k == 2 { 0.0 } else { 0.125 * (k + 1) as f64 },
            w: -0.0625 * k as f64,
            stop: k == 2,
            stop_reasons: if k == 2 { stop_bits } else { 0 },
        };
        push(15 + 33 * k, &ch.command, c.encode().unwrap());
    }
    // Telemetry: three candidates and seven points, the second selected; then a stop with
    // none selected and no points.
    let t1 = Telemetry {
        utime: T0 + 50_000,
        seq: 1,
        state: Telemetry::STATE_RUNNING,
        planner_mode: "full".into(),
        ttc_s: 1.25,
        center_m: 2.5,
        left_m: 3.0,
        right_m: -1.0,
        approach_speed_mps: 0.375,
        v: 0.25,
        w: 0.125,
        selected: 1,
        candidates: (0..3).map(candidate).collect(),
        points_x: (0..7).map(|i| 1.0 + 0.5 * i as f32).collect(),
        points_y: (0..7).map(|i| -0.25 * i as f32).collect(),
        goal_id: -1,
        ..Default::default()
    };
    let t2 = Telemetry {
        utime: T0 + 100_000,
        seq: 2,
        state: Telemetry::STATE_STOPPED,
        planner_mode: "full".into(),
        stop_reasons: stop_bits,
        ttc_s: -1.0,
        selected: -1,
        candidates: vec![candidate(0)],
        goal_id: -1,
        ..Default::default()
    };
    push(50, &ch.telemetry, t1.encode().unwrap());
    push(100, &ch.telemetry, t2.encode().unwrap());
    // Not exported: the loop's own records, and a channel nobody configured.
    push(101, LOOP_CHANNEL, vec![1, 2, 3]);
    push(102, "SOMEONE_ELSE", vec![4, 5]);
    events.sort_by_key(|e| e.0);
    let total_events = events.len() as u64;
    write_log(&first, &events);
    assert!(
        rotated_path(&first, 2).exists(),
        "the test log should span several files"
    );

    let out = dir.join("run.mcap");
    let s = export_mcap(&first, &out).unwrap();
    assert_eq!(s.channel_names, ChannelNames::Recorded);
    assert_eq!(s.version.as_deref(), Some("0.1.0-test"));
    assert_eq!(s.events, total_events);
    assert!(s.files >= 3, "{s:?}");
    assert_eq!(s.skipped[&ch.depth].count, 1, "{s:?}");
    assert_eq!(s.ignored[LOOP_CHANNEL], 1);
    assert_eq!(s.ignored["SOMEONE_ELSE"], 1);
    assert_eq!(s.bytes, std::fs::metadata(&out).unwrap().len());
    assert!(!dir.join("run.mcap.part").exists());
    let want_counts = [
        (DEPTH_TOPIC, 3u64),
        (RGB_TOPIC, 2),
        (RGB_JPEG_TOPIC, 2),
        (TF_TOPIC, 4),
        (COMMAND_TOPIC, 3),
        (TELEMETRY_TOPIC, 2),
        (OBSTACLES_TOPIC, 2),
        (CANDIDATES_TOPIC, 2),
        (REFINED_TOPIC, 2),
        (SELECTED_TOPIC, 2),
    ];
    let want_schemas = [
        (DEPTH_TOPIC, "foxglove.RawImage"),
        (RGB_TOPIC, "foxglove.RawImage"),
        (RGB_JPEG_TOPIC, "foxglove.CompressedImage"),
        (TF_TOPIC, "foxglove.FrameTransform"),
        (COMMAND_TOPIC, "semgeonav.VelocityCommand"),
        (TELEMETRY_TOPIC, "semgeonav.Telemetry"),
        (OBSTACLES_TOPIC, "foxglove.PointCloud"),
        (CANDIDATES_TOPIC, "foxglove.SceneUpdate"),
        (REFINED_TOPIC, "foxglove.SceneUpdate"),
        (SELECTED_TOPIC, "foxglove.SceneUpdate"),
    ];
    for (topic, n) in want_counts {
        assert_eq!(s.topics[topic].messages, n, "{topic} in the summary");
    }

    // What the official reader finds.
    let py = read_back(&out);
    let topics = py["topics"].as_object().unwrap();
    assert_eq!(topics.len(), want_counts.len(), "{topics:?}");
    for (topic, n) in want_counts {
        assert_eq!(py["topics"][topic], n, "{topic} read back");
    }
    for (topic, schema) in want_schemas {
        assert_eq!(py["schemas"][topic], schema, "{topic}'s schema");
    }
    assert_eq!(
        py["encodings"][TF_TOPIC],
        serde_json::json!(["protobuf", "protobuf"])
    );
    assert_eq!(
        py["encodings"][COMMAND_TOPIC],
        serde_json::json!(["jsonschema", "json"])
    );
    assert_eq!(py["statistics"]["messages"], 24);
    assert_eq!(py["compression"], serde_json::json!(["zstd"]));

    // Log time = publish time = the event's utime in nanoseconds.
    let utimes = |channel: &str| -> Vec<i64> {
        events
            .iter()
            .filter(|e| e.1 == channel)
            .map(|e| e.0)
            .collect()
    };
    let times = |topic: &str| -> Vec<i64> {
        py["times"][topic]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                assert_eq!(t[0], t[1], "publish time = log time");
                t[0].as_i64().unwrap()
            })
            .collect()
    };
    let ns = |v: Vec<i64>| v.into_iter().map(|u| u * 1000).collect::<Vec<_>>();
    assert_eq!(times(TF_TOPIC), ns(utimes(&ch.state)));
    assert_eq!(times(COMMAND_TOPIC), ns(utimes(&ch.command)));
    assert_eq!(times(TELEMETRY_TOPIC), ns(utimes(&ch.telemetry)));
    assert_eq!(times(SELECTED_TOPIC), ns(utimes(&ch.telemetry)));
    let mut depth_times = utimes(&ch.depth);
    depth_times.pop(); // the one that does not decode
    assert_eq!(times(DEPTH_TOPIC), ns(depth_times));

    // Images.
    let d = &py["first"][DEPTH_TOPIC];
    assert_eq!(
        (&d["width"], &d["height"], &d["encoding"], &d["step"]),
        (
            &Value::from(32),
            &Value::from(24),
            &Value::from("16UC1"),
            &Value::from(64)
        )
    );
    assert_eq!(d["frame_id"], "camera");
    assert_eq!(d["len"], 32 * 24 * 2);
    // 1000, 1001, 1002 mm, little-endian.
    assert_eq!(
        d["head"],
        serde_json::json!([0xe8, 0x03, 0xe9, 0x03, 0xea, 0x03])
    );
    // The message's own capture time, 0.5 ms before the event.
    let capture = T0 + 10_000 - 500;
    assert_eq!(
        d["stamp"],
        serde_json::json!([capture / 1_000_000, (capture % 1_000_000) * 1000])
    );
    let r = &py["first"][RGB_TOPIC];
    assert_eq!(
        (
            &r["width"],
            &r["height"],
            &r["encoding"],
            &r["step"],
            &r["len"]
        ),
        (
            &Value::from(16),
            &Value::from(12),
            &Value::from("rgb8"),
            &Value::from(48),
            &Value::from(16 * 12 * 3)
        )
    );
    assert_eq!(r["head"], serde_json::json!([0, 1, 2, 3, 4, 5]));
    let j = &py["first"][RGB_JPEG_TOPIC];
    assert_eq!(j["format"], "jpeg");
    assert_eq!(j["size"], serde_json::json!([16, 12]));
    assert_eq!(j["frame_id"], "camera");

    // Transforms: odom -> base_link at each pose, yaw as a quaternion about z.
    let tf = py["values"]["tf"].as_array().unwrap();
    for (t, (x, y, yaw)) in tf.iter().zip(poses) {
        assert_eq!(
            (&t[0], &t[1]),
            (&Value::from("odom"), &Value::from("base_link"))
        );
        let f = |i: usize| t[i].as_f64().unwrap();
        assert_eq!((f(2), f(3), f(4)), (x, y, 0.0));
        assert_eq!((f(5), f(6)), (0.0, 0.0));
        assert!((f(7) - (yaw / 2.0_f64).sin()).abs() < 1e-12, "{t:?}");
        assert!((f(8) - (yaw / 2.0_f64).cos()).abs() < 1e-12, "{t:?}");
    }

    // The planner: points, trajectories, plottable values.
    let v = &py["values"];
    assert_eq!(v["points"][0][0], 7);
    assert_eq!(v["points"][0][1], serde_json::json!([1.0, 0.0, 0.0]));
    assert_eq!(v["points"][1], serde_json::json!([0, null]));
    assert_eq!(
        v["candidate_lines"][0],
        serde_json::json!([3, 5, 5, 5, 0.01])
    );
    assert_eq!(v["candidate_lines"][1], serde_json::json!([1, 5, 0.01]));
    assert_eq!(v["selected_lines"][0], serde_json::json!([1, 0.06, 5]));
    assert_eq!(v["selected_lines"][1], serde_json::json!([0]));
    assert_eq!(v["ttc"], serde_json::json!([1.25, -1.0]));
    assert_eq!(
        v["stop_text"],
        serde_json::json!(["none", "operator stop, no goal"])
    );
    // The selected candidate's total cost: the entity's metadata, the telemetry's JSON.
    assert_eq!(v["selected_meta"], serde_json::json!(["3", null]));
    assert_eq!(v["selected_cost"], serde_json::json!([3.0, null]));
    assert_eq!(v["cmd_v"], serde_json::json!([0.125, 0.25, 0.0]));
    assert_eq!(
        v["cmd_text"],
        serde_json::json!(["none", "none", "operator stop, no goal"])
    );

    // The log's header as metadata.
    let meta = &py["metadata"]["semgeonav.log_info"];
    assert_eq!(meta["version"], "0.1.0-test");
    assert_eq!(meta["source"], "straight");
    assert!(
        BridgeConfig::from_toml_str(meta["config"].as_str().unwrap()).is_ok(),
        "{meta}"
    );

    // Exporting again replaces the file.
    let again = export_mcap(&first, &out).unwrap();
    assert_eq!(again.topics, s.topics);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_without_its_header_is_read_with_the_default_channels() {
    let dir = common::scratch("mcap-export-plain");
    let first = dir.join("plain.lcmlog");
    let ch = BridgeConfig::default().lcm.channels;
    let s = RobotState {
        utime: T0,
        x: 1.0,
        ..Default::default()
    };
    write_log(
        &first,
        &[
            (T0, ch.state.clone(), s.encode().unwrap()),
            (T0 + 1, ch.command.clone(), vec![0; 3]),
        ],
    );
    let out = dir.join("plain.mcap");
    let summary = export_mcap(&first, &out).unwrap();
    assert!(
        matches!(summary.channel_names, ChannelNames::Defaults { .. }),
        "{summary:?}"
    );
    assert_eq!(summary.version, None);
    assert_eq!(summary.topics[TF_TOPIC].messages, 1);
    assert_eq!(summary.skipped[&ch.command].count, 1);
    assert_eq!(summary.messages(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_or_corrupt_log_is_an_error_naming_the_file() {
    let dir = common::scratch("mcap-export-bad");
    let out = dir.join("out.mcap");
    let missing = dir.join("missing.lcmlog");
    let err = export_mcap(&missing, &out).unwrap_err();
    assert!(matches!(err, ExportError::Log(_)), "{err:?}");
    let text = semgeonav_core::error::chain(&err);
    assert!(text.contains("missing.lcmlog"), "{text}");

    let corrupt = dir.join("corrupt.lcmlog");
    std::fs::write(&corrupt, vec![0x55; 64]).unwrap();
    let err = export_mcap(&corrupt, &out).unwrap_err();
    let text = semgeonav_core::error::chain(&err);
    assert!(
        text.contains("corrupt.lcmlog") && text.contains("sync word"),
        "{text}"
    );
    // Nothing is left behind.
    assert!(!out.exists());
    assert!(!dir.join("out.mcap.part").exists());
    // Nor is the log replaced by its own export.
    let err = export_mcap(&corrupt, &corrupt).unwrap_err();
    assert!(matches!(err, ExportError::OutputIsLog(_)), "{err:?}");
    assert_eq!(std::fs::read(&corrupt).unwrap(), vec![0x55; 64]);
    let _ = std::fs::remove_dir_all(&dir);
}
