//! Telemetry: the geometric loop's state as one `telemetry_t` (state, stop reasons, risk,
//! candidates with their cost terms, the command, pose, goal, stream statistics, latency and
//! the recent events), for the operator console and the logs.

use std::sync::atomic::Ordering;
use std::time::Instant;

use semgeonav_core::control::Command;

use super::geometric::Geometric;
use super::inputs::{LINK_STREAM, STREAM_NAMES};
use crate::msgs;
use crate::process::sync::lock;
use crate::safety::monitor::reason;
use crate::transport::kernel_drops::{KERNEL_STREAM, udp_drops};

/// How often the kernel's drop count is read (it is a walk over `/proc`).
const KERNEL_DROPS_PERIOD: std::time::Duration = std::time::Duration::from_secs(1);

impl Geometric {
    /// Datagrams the kernel dropped on this process's sockets, read at most once per
    /// [`KERNEL_DROPS_PERIOD`].
    pub(super) fn kernel_drops(&mut self, now: Instant) -> u64 {
        let due = self
            .kernel_drops
            .1
            .is_none_or(|t| now.saturating_duration_since(t) >= KERNEL_DROPS_PERIOD);
        if due {
            if let Some(n) = udp_drops() {
                self.kernel_drops.0 = n;
            }
            self.kernel_drops.1 = Some(now);
        }
        self.kernel_drops.0
    }

    /// The telemetry message at `now` (numbered: each call is one message).
    pub(super) fn telemetry(&mut self, now: Instant) -> msgs::Telemetry {
        self.telemetry_seq += 1;
        let kernel_dropped = self.kernel_drops(now);
        let bus = self.publisher.stats();
        let risk = &self.last.risk;
        let ttc_applies = self.cfg.planner.mode.uses_ttc();
        let state = if self.reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0 {
            msgs::Telemetry::STATE_ESTOP
        } else if self.reasons == 0 {
            msgs::Telemetry::STATE_RUNNING
        } else if self.was_running {
            msgs::Telemetry::STATE_STOPPED
        } else {
            msgs::Telemetry::STATE_IDLE
        };
        let f32s = |t: &[semgeonav_core::Vec2], x: bool| -> Vec<f32> {
            t.iter().map(|p| if x { p.x } else { p.y } as f32).collect()
        };
        let (candidates, selected) = match &self.last.output {
            Some(out) => (
                out.candidates
                    .iter()
                    .map(|c| msgs::Candidate {
                        index: c.index as i32,
                        input_x: f32s(&c.reshaped, true),
                        input_y: f32s(&c.reshaped, false),
                        refined_x: f32s(&c.refined, true),
                        refined_y: f32s(&c.refined, false),
                        collision: c.cost.collision,
                        smoothness: c.cost.smoothness,
                        deviation: c.cost.deviation,
                        progress: c.cost.progress,
                        clearance: c.cost.clearance,
                        total: c.cost.total,
                        min_clearance_m: if c.cost.min_clearance_m.is_finite() {
                            c.cost.min_clearance_m
                        } else {
                            -1.0
                        },
                        iterations: c.iterations as i32,
                    })
                    .collect(),
                out.selected as i32,
            ),
            None => (Vec::new(), -1),
        };
        let pose = self.pose.unwrap_or_default();
        let route = self.candidates.as_ref().and_then(|c| c.route.as_ref());
        // One look: the guard is dropped before the message is built.
        let (recording, recorded_nodes) = lock(&self.shared.recording).clone().unwrap_or_default();
        let node = |n: Option<usize>| n.map_or(-1, |n| n as i32);
        let (p50, p99) = self.latency();
        let health = self.health.map(|h| h.0).unwrap_or_default();
        let cmd = if self.reasons != 0 {
            Command::STOP
        } else {
            self.command
        };
        msgs::Telemetry {
            utime: self.clock.utime(),
            seq: self.telemetry_seq,
            state,
            planner_mode: self.cfg.planner.mode.name().to_owned(),
            stop_reasons: self.reasons as i32,
            latched_reasons: self.safety.latched() as i32,
            ttc_s: risk.ttc_s.unwrap_or(-1.0),
            center_m: risk.depths.center.unwrap_or(-1.0),
            left_m: risk.depths.left.unwrap_or(-1.0),
            right_m: risk.depths.right.unwrap_or(-1.0),
            approach_speed_mps: risk.approach_speed_mps.unwrap_or(0.0),
            // What the planner applied: the risk estimate is computed in every mode, but
            // only the modes that use TTC act on it.
            emergency: self
                .last
                .output
                .as_ref()
                .map_or(risk.emergency && ttc_applies, |o| o.emergency),
            suppress_left: risk.suppress_left && ttc_applies,
            suppress_right: risk.suppress_right && ttc_applies,
            blind: risk.blind,
            v: cmd.v,
            w: cmd.w,
            selected,
            candidates,
            points_x: self.last.points.iter().map(|p| p[0] as f32).collect(),
            points_y: self.last.points.iter().map(|p| p[1] as f32).collect(),
            x: pose.x,
            y: pose.y,
            yaw: pose.yaw,
            goal_id: self.goal.as_ref().map_or(-1, |g| g.0),
            goal_name: self.goal.as_ref().map(|g| g.1.clone()).unwrap_or_default(),
            goal_distance: self
                .candidates
                .as_ref()
                .and_then(|c| c.distance)
                .unwrap_or(-1.0),
            route_name: route.map(|r| r.0.clone()).unwrap_or_default(),
            route_nodes: route.map_or(0, |r| r.1.nodes as i32),
            route_destination: node(route.map(|r| r.1.destination)),
            route_closest: node(route.and_then(|r| r.1.step).map(|s| s.closest)),
            route_subgoal: node(route.and_then(|r| r.1.step).map(|s| s.subgoal)),
            window_first: node(
                route
                    .filter(|r| r.1.step.is_some())
                    .map(|r| r.1.window_first),
            ),
            window_distances: route
                .map(|r| r.1.window_distances.iter().map(|&d| d as f32).collect())
                .unwrap_or_default(),
            recording,
            recorded_nodes: recorded_nodes as i32,
            streams: STREAM_NAMES
                .iter()
                .zip(&self.shared.streams)
                .map(|(n, s)| s.stat(n, now))
                .chain(std::iter::once(self.shared.link.stat(LINK_STREAM, now)))
                .chain(std::iter::once(msgs::StreamStat {
                    name: KERNEL_STREAM.to_owned(),
                    age_s: -1.0,
                    malformed: bus.bad_packets.load(Ordering::Relaxed) as i64,
                    dropped: (kernel_dropped + bus.lost_messages.load(Ordering::Relaxed)) as i64,
                    ..msgs::StreamStat::default()
                }))
                .chain(self.journal.as_ref().map(|j| j.stream_stat()))
                .collect(),
            latency_p50_ms: p50,
            latency_p99_ms: p99,
            semantic_cycle_ms: self.candidates.as_ref().map_or(-1.0, |c| c.cycle_ms),
            health_level: self
                .health
                .as_ref()
                .map_or(msgs::Telemetry::HEALTH_NONE, |h| match h.2 {
                    crate::safety::robot_health::Level::Ok => msgs::Telemetry::HEALTH_OK,
                    crate::safety::robot_health::Level::Warn => msgs::Telemetry::HEALTH_WARN,
                    crate::safety::robot_health::Level::Critical => {
                        msgs::Telemetry::HEALTH_CRITICAL
                    }
                }),
            health_age_s: self
                .health
                .as_ref()
                .map_or(-1.0, |h| now.saturating_duration_since(h.1).as_secs_f64()),
            battery_soc_pct: health.soc_pct as f32,
            battery_voltage_v: health.voltage_v as f32,
            battery_current_a: health.current_a as f32,
            motor_temp_max_c: health.motor_max_c as f32,
            motor_temp_max_index: if self.health.is_some() {
                health.motor_max_index as i8
            } else {
                -1
            },
            foot_force: health.foot_force,
            link_state: self.delivery.state.wire(),
            link_detail: self.delivery.detail.clone(),
            checks_off: if self.cfg.safety.depth.enabled {
                0
            } else {
                msgs::Telemetry::CHECK_DEPTH
            },
            events: self.events.iter().cloned().collect(),
        }
    }
}
