//! The geometric loop's outputs: each command (a frame's, a re-send or a stop) published and
//! handed to the robot link, telemetry, and the run's summary and latencies.

use std::sync::atomic::Ordering;
use std::time::Instant;

use semgeonav_core::control::Command;
use semgeonav_core::geometry::ObstacleSet;

use super::{Geometric, TELEMETRY_POINTS};
use crate::config::BridgeConfig;
use crate::msgs::{self, LcmMessage};
use crate::runtime::Hooks;
use crate::runtime::journal::FrameOutcome;
use crate::runtime::link::Commanded;
use crate::runtime::{RunSummary, RuntimeError};
use crate::safety::monitor::OperatorInput;
use crate::safety::monitor::reason;
use crate::transport::lcm::Publisher;

impl Geometric {
    pub(super) fn publish_command(&mut self, now: Instant) -> Result<(), RuntimeError> {
        self.publish(now, 0)
    }

    /// Publishes the current command (a stop while any reason is active) and hands it to the
    /// robot link; `depth_utime` is the capture time of the frame it was planned on, 0
    /// between frames.
    pub(super) fn publish(&mut self, now: Instant, depth_utime: i64) -> Result<(), RuntimeError> {
        let estops = self.shared.estops.load(Ordering::SeqCst);
        if estops > self.estops_seen {
            // An e-stop still in the queue: apply it now.
            self.estops_seen = estops;
            self.safety.operator(OperatorInput::Estop);
            if self.operator_log.allow(self.clock.now()).is_some() {
                tracing::warn!("operator E-STOP");
            }
            self.reasons_changed(self.safety.reasons(self.secs(now)));
        }
        let trips = self.shared.serial_trips.load(Ordering::SeqCst);
        if trips > self.serial_trips_seen {
            self.serial_trips_seen = trips;
            self.safety.latch(reason::SERIAL_ESTOP);
            self.safety.hold(reason::SERIAL_ESTOP, true);
            tracing::error!("serial e-stop tripped");
            self.reasons_changed(self.safety.reasons(self.secs(now)));
        }
        let stop = self.reasons != 0;
        if stop {
            // What was planned before a stop must not go out when it ends.
            self.command = Command::STOP;
        }
        let cmd = if stop { Command::STOP } else { self.command };
        if depth_utime != 0 {
            self.frame = Some(FrameOutcome {
                depth_utime,
                selected: self.frame_selected,
                command: cmd,
                reasons: self.reasons,
            });
        }
        self.command_seq += 1;
        publish_velocity(
            &self.cfg,
            &self.publisher,
            self.clock.utime(),
            self.command_seq,
            depth_utime,
            cmd,
            self.reasons,
        )?;
        self.link.send(Commanded {
            command: cmd,
            reasons: self.reasons,
            at: now,
        })?;
        self.summary.commands += 1;
        self.last_command_at = Some(now);
        self.last_command_was_frame = depth_utime != 0;
        Ok(())
    }

    pub(super) fn publish_telemetry(
        &mut self,
        now: Instant,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let msg = self.telemetry(now);
        let bytes = msg.encode().map_err(|source| RuntimeError::Encode {
            what: "telemetry",
            source,
        })?;
        self.publisher
            .publish(&self.cfg.lcm.channels.telemetry, bytes)?;
        self.last_telemetry_at = Some(now);
        if let Some(f) = hooks.on_telemetry.as_mut() {
            f(&msg);
        }
        Ok(())
    }

    /// Median and 99th percentile of the recent depth -> command latencies, ms.
    pub(in crate::runtime) fn latency(&self) -> (f64, f64) {
        let mut v: Vec<f64> = self.latencies.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        (percentile(&v, 0.5), percentile(&v, 0.99))
    }

    /// What the run did so far.
    pub(in crate::runtime) fn summary(&self) -> RunSummary {
        let mut s = self.summary.clone();
        s.link_delivered = self.link_delivered;
        s.link = format!("{}: {}", self.delivery.state.name(), self.delivery.detail);
        let (p50, p99) = self.latency();
        s.latency_p50_ms = p50;
        s.latency_p99_ms = p99;
        for (i, c) in self.shared.streams.iter().enumerate() {
            s.received[i] = c.received.load(Ordering::Relaxed);
            s.malformed[i] = c.malformed.load(Ordering::Relaxed);
            s.refused[i] = c.refused.load(Ordering::Relaxed);
            s.dropped += c.dropped.load(Ordering::Relaxed);
        }
        let bus = self.publisher.stats();
        s.kernel_dropped =
            crate::transport::kernel_drops::udp_drops().unwrap_or(self.kernel_drops.0);
        s.bus_bad_packets = bus.bad_packets.load(Ordering::Relaxed);
        s.bus_lost_messages = bus.lost_messages.load(Ordering::Relaxed);
        s
    }
}

/// One `velocity_command_t` on `lcm.channels.command`.
pub(in crate::runtime) fn publish_velocity(
    cfg: &BridgeConfig,
    publisher: &Publisher,
    utime: i64,
    seq: i64,
    depth_utime: i64,
    cmd: Command,
    reasons: u32,
) -> Result<(), RuntimeError> {
    let msg = msgs::VelocityCommand {
        utime,
        seq,
        depth_utime,
        v: cmd.v,
        w: cmd.w,
        stop: reasons != 0,
        stop_reasons: reasons as i32,
    };
    let bytes = msg.encode().map_err(|source| RuntimeError::Encode {
        what: "velocity command",
        source,
    })?;
    publisher.publish(&cfg.lcm.channels.command, bytes)?;
    Ok(())
}

/// The nearest-rank `q` quantile of `sorted` (0 for none).
pub(in crate::runtime) fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// At most [`TELEMETRY_POINTS`] evenly strided obstacle points.
pub(super) fn subsample(obstacles: &ObstacleSet) -> Vec<[f64; 2]> {
    let pts = obstacles.points();
    let stride = pts.len().div_ceil(TELEMETRY_POINTS).max(1);
    pts.iter().step_by(stride).copied().collect()
}
