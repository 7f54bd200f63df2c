//! The field log's file format against the official `lcm` Python package's `lcm.EventLog`
//! (the reader behind `lcm-logplayer`'s Python counterpart and most analysis scripts): a log
//! written by [`EventLog`] (real LCM messages, rotated into several files) reads back there
//! event for event, and a log `lcm.EventLog` writes reads back here.
//!
//! Needs a Python with `lcm` (`SEMGEONAV_PYTHON`, else `$HOME/.cache/semgeonav/venv/bin/python`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use semgeonav_bridge::fieldlog::file::{EventLog, EventLogReader, LogSettings, rotated_path};
use semgeonav_bridge::msgs::{LcmMessage, RobotState, VelocityCommand};

fn scratch(name: &str) -> PathBuf {
    common::scratch(&format!("eventlog-{name}"))
}

/// `lcm.EventLog` over `path`: one line per event, "eventnum timestamp channel hex(data)".
fn python_read(path: &Path) -> Vec<String> {
    let script = format!(
        "import lcm\n\
         log = lcm.EventLog({path:?}, 'r')\n\
         for e in log:\n    print(e.eventnum, e.timestamp, e.channel, e.data.hex())\n",
        path = path.display().to_string()
    );
    common::run_script(&script)
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn lcm_event_log_reads_the_bridge_log_event_for_event() {
    let dir = scratch("py-read");
    let first = dir.join("run.lcmlog");
    // Commands and states as the bridge encodes them; about 3 per file.
    let mut sent = Vec::new();
    for i in 0..9i64 {
        let (channel, data) = if i % 2 == 0 {
            let c = VelocityCommand {
                utime: 1_700_000_000_000_000 + i,
                seq: i,
                v: 0.1 * i as f64,
                w: -0.05 * i as f64,
                ..Default::default()
            };
            ("SEMGEONAV_CMD", c.encode().unwrap())
        } else {
            let s = RobotState {
                utime: 1_700_000_000_000_000 + i,
                x: i as f64,
                y: -(i as f64),
                yaw: 0.25,
                ..Default::default()
            };
            ("SEMGEONAV_STATE", s.encode().unwrap())
        };
        sent.push((1_700_000_000_000_000 + 10 * i, channel.to_owned(), data));
    }
    let per_event = 28 + 15 + sent[0].2.len() as u64;
    let log = EventLog::start(LogSettings {
        path: first.clone(),
        max_file_bytes: 3 * per_event,
        max_files: 0,
        queue: 64,
        queue_bytes: 0,
        flush_interval: Duration::from_millis(10),
        budget_bytes: 0,
        min_free_bytes: 0,
    })
    .unwrap();
    for (utime, channel, data) in &sent {
        log.record(channel, *utime, data);
    }
    log.close();

    let mut lines = Vec::new();
    for k in 0.. {
        let path = rotated_path(&first, k);
        if !path.exists() {
            break;
        }
        lines.extend(python_read(&path));
    }
    let want: Vec<String> = sent
        .iter()
        .map(|(utime, channel, data)| format!("{utime} {channel} {}", common::hex(data)))
        .collect();
    let got: Vec<String> = lines
        .iter()
        .map(|l| l.split_once(' ').unwrap().1.to_owned())
        .collect();
    assert_eq!(got, want);
    // Rotated into several files, each numbered from 0 like lcm-logger's.
    let numbers: Vec<i64> = lines
        .iter()
        .map(|l| l.split_once(' ').unwrap().0.parse().unwrap())
        .collect();
    assert!(
        numbers.iter().filter(|&&n| n == 0).count() >= 2,
        "{numbers:?}"
    );
    for w in numbers.windows(2) {
        assert!(w[1] == w[0] + 1 || w[1] == 0, "{numbers:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_bridge_reads_a_log_written_by_lcm_event_log() {
    let dir = scratch("py-write");
    let path = dir.join("py.lcmlog");
    let script = format!(
        "import lcm\n\
         log = lcm.EventLog({path:?}, 'w', overwrite=True)\n\
         for i in range(5):\n    log.write_event(1000 + i, 'CH_%d' % i, bytes(range(i * 7)))\n\
         log.close()\n",
        path = path.display().to_string()
    );
    common::run_script(&script);
    let events: Vec<_> = EventLogReader::open(&path)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(events.len(), 5);
    for (i, e) in events.iter().enumerate() {
        assert_eq!(e.number, i as i64);
        assert_eq!(e.utime, 1000 + i as i64);
        assert_eq!(e.channel, format!("CH_{i}"));
        assert_eq!(e.data, (0..(i * 7) as u8).collect::<Vec<u8>>());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
