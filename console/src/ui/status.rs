//! Status: mode, state, stop reasons, goal, pose, robot and bridge health, and the streams
//! table.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Row, Table, Widget, Wrap};
use semgeonav_bridge::msgs::{StreamStat, Telemetry};

use super::{age, block, reasons, silence, state_label};
use crate::app::App;
use crate::theme;

/// Streams judged by their age (the others are sporadic by nature).
const PERIODIC: [&str; 5] = ["depth", "rgb", "state", "candidates", LINK];

/// The bridge's stream of commands handed to the robot.
const LINK: &str = "robot_link";

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let [left, right] =
        Layout::horizontal([Constraint::Min(34), Constraint::Length(44)]).areas(area);
    let left = if area.width < 80 { area } else { left };
    bridge(app, left, buf);
    if area.width >= 80 {
        streams(app, right, buf);
    }
}

fn row(label: &str, value: impl Into<Line<'static>>) -> Line<'static> {
    let mut line: Line<'static> = value.into();
    line.spans
        .insert(0, Span::styled(format!("{label:<10}"), theme::LABEL));
    line
}

/// The robot's health (the Go2's `rt/lowstate`): battery, hottest leg motor, feet; styled by
/// the bridge's verdict, red where a critical threshold stopped the robot.
fn health(t: &Telemetry, lines: &mut Vec<Line<'static>>) {
    if t.health_level == Telemetry::HEALTH_NONE {
        lines.push(row(
            "battery",
            Span::styled("- (no robot health)", theme::DIM),
        ));
        return;
    }
    let level = match t.health_level {
        Telemetry::HEALTH_CRITICAL => theme::BAD,
        Telemetry::HEALTH_WARN => theme::WARN,
        _ => theme::OK,
    };
    let style = |bit: i32| {
        if t.stop_reasons & bit != 0 {
            theme::BAD
        } else if level == theme::BAD {
            theme::OK
        } else {
            level
        }
    };
    let stale = if t.health_age_s > 1.0 {
        format!(" ({} ago)", age(t.health_age_s))
    } else {
        String::new()
    };
    lines.push(row(
        "battery",
        Span::styled(
            format!(
                "{:.0} % {:.1} V {:+.1} A{stale}",
                t.battery_soc_pct, t.battery_voltage_v, t.battery_current_a
            ),
            style(Telemetry::STOP_BATTERY_CRITICAL),
        ),
    ));
    lines.push(row(
        "motors",
        Span::styled(
            format!(
                "hottest #{} {:.0} \u{b0}C",
                t.motor_temp_max_index, t.motor_temp_max_c
            ),
            style(Telemetry::STOP_MOTOR_OVERHEAT),
        ),
    ));
    let [fr, fl, rr, rl] = t.foot_force;
    lines.push(row("feet", Span::raw(format!("{fr} {fl} {rr} {rl}"))));
}

fn bridge(app: &App, area: Rect, buf: &mut Buffer) {
    let mut lines = Vec::new();
    if let Some(text) = silence(app) {
        lines.push(Line::styled(text, theme::ALARM));
    }
    if let Some(l) = &app.latest {
        let t = &l.msg;
        let stale = app.fresh().is_none();
        let (name, style) = state_label(t);
        lines.push(row(
            "state",
            Span::styled(name, if stale { theme::DIM } else { style }),
        ));
        lines.push(row("mode", Span::raw(t.planner_mode.clone())));
        let stop_style = if t.stop_reasons == 0 {
            theme::OK
        } else {
            theme::WARN
        };
        lines.push(row(
            "stops",
            Span::styled(reasons(t.stop_reasons), stop_style),
        ));
        let latch_style = if t.latched_reasons == 0 {
            theme::OK
        } else {
            theme::BAD
        };
        lines.push(row(
            "latched",
            Span::styled(reasons(t.latched_reasons), latch_style),
        ));
        let goal = if t.goal_id < 0 {
            Span::styled("none", theme::WARN)
        } else {
            Span::raw(format!("{} (id {})", t.goal_name, t.goal_id))
        };
        lines.push(row("goal", goal));
        let dist = if t.goal_distance < 0.0 {
            "-".to_owned()
        } else {
            format!("{:.1}", t.goal_distance)
        };
        lines.push(row("distance", Span::raw(format!("{dist} (model)"))));
        lines.push(row(
            "pose",
            Span::raw(format!(
                "x {:+.2} y {:+.2} {:+.0}\u{b0}",
                t.x,
                t.y,
                t.yaw.to_degrees()
            )),
        ));
        lines.push(row(
            "command",
            Span::raw(format!("{:+.2} m/s {:+.2} rad/s", t.v, t.w)),
        ));
        lines.push(row(
            "latency",
            Span::raw(format!(
                "p50 {:.1} p99 {:.1} ms",
                t.latency_p50_ms, t.latency_p99_ms
            )),
        ));
        let sem = if t.semantic_cycle_ms < 0.0 {
            "-".to_owned()
        } else {
            format!("{:.0} ms a cycle", t.semantic_cycle_ms)
        };
        lines.push(row("semantic", Span::raw(sem)));
        let link = match t.link_state {
            Telemetry::LINK_DELIVERING if t.stop_reasons & Telemetry::STOP_ROBOT_LINK == 0 => {
                Span::styled("delivering", theme::OK)
            }
            // LCM: nothing to look at, said as such.
            Telemetry::LINK_UNCONFIRMED if t.stop_reasons & Telemetry::STOP_ROBOT_LINK == 0 => {
                Span::styled("unconfirmed (LCM)", theme::WARN)
            }
            _ => Span::styled(format!("NOT DELIVERING: {}", t.link_detail), theme::BAD),
        };
        lines.push(row("robot", link));
        health(t, &mut lines);
        // Well-formed messages the bridge refused: unsigned or replayed STARTs and goals, depth
        // frames from a camera that is not the configured one.
        let refused: Vec<String> = t
            .streams
            .iter()
            .filter(|s| s.refused > 0)
            .map(|s| format!("{} {}", stream_name(&s.name), s.refused))
            .collect();
        lines.push(row(
            "refused",
            if refused.is_empty() {
                Span::styled("none", theme::OK)
            } else {
                Span::styled(refused.join(", "), theme::WARN)
            },
        ));
        lines.push(row(
            "telemetry",
            Span::raw(format!(
                "#{} {} ago {} Hz",
                t.seq,
                age(app.telemetry_age().unwrap_or(-1.0)),
                app.telemetry_rate()
            )),
        ));
    }
    let bad = if app.malformed == 0 {
        Span::styled("0", theme::OK)
    } else {
        Span::styled(
            format!(
                "{} ({})",
                app.malformed,
                app.last_malformed.clone().unwrap_or_default()
            ),
            theme::BAD,
        )
    };
    lines.push(row("malformed", bad));
    lines.push(row(
        "LCM",
        Span::styled(app.settings.url.clone(), theme::DIM),
    ));
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(block("Bridge"))
        .render(area, buf);
}

fn stream_name(name: &str) -> &str {
    match name {
        "state" => "odometry",
        "rgb" => "RGB",
        LINK => "robot link",
        "lcm_socket" => "LCM socket",
        other => other,
    }
}

/// The bridge reports no age for a stream whose last message is older than its 5 s rate
/// window, even when it has had messages: that reads "> 5 s", not "never".
fn stream_age(s: &StreamStat) -> String {
    if s.age_s < 0.0 && s.received > 0 {
        "> 5 s".into()
    } else {
        age(s.age_s)
    }
}

fn stream_style(s: &StreamStat) -> Style {
    if !PERIODIC.contains(&s.name.as_str()) {
        return theme::TEXT;
    }
    if s.age_s < 0.0 || s.age_s > 2.0 {
        theme::BAD
    } else if s.age_s > 0.5 {
        theme::WARN
    } else {
        theme::OK
    }
}

fn streams(app: &App, area: Rect, buf: &mut Buffer) {
    let header = Row::new(["stream", "age", "rate", "good", "bad", "drop"]).style(theme::LABEL);
    let mut rows = Vec::new();
    let stale = app.fresh().is_none();
    if let Some(l) = &app.latest {
        for s in &l.msg.streams {
            let style = if stale { theme::DIM } else { stream_style(s) };
            rows.push(
                Row::new([
                    stream_name(&s.name).to_owned(),
                    stream_age(s),
                    format!("{:.1}", s.rate_hz),
                    s.received.to_string(),
                    s.malformed.to_string(),
                    s.dropped.to_string(),
                ])
                .style(style),
            );
        }
        let link_lost = l.msg.stop_reasons & Telemetry::STOP_ROBOT_LINK != 0
            || l.msg.link_state == Telemetry::LINK_NOT_DELIVERING;
        if let Some(row) = rows
            .iter_mut()
            .zip(&l.msg.streams)
            .find(|(_, s)| s.name == LINK)
        {
            if link_lost {
                *row.0 = row.0.clone().style(theme::BAD);
            }
        } else {
            // A bridge without the link stream: its stop bit alone.
            rows.push(
                Row::new([
                    "robot link".to_owned(),
                    if link_lost { "LOST" } else { "ok" }.to_owned(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                ])
                .style(if link_lost { theme::BAD } else { theme::OK }),
            );
        }
    }
    let tel_style = if stale { theme::BAD } else { theme::OK };
    rows.push(
        Row::new([
            "telemetry".to_owned(),
            age(app.telemetry_age().unwrap_or(-1.0)),
            format!("{}", app.telemetry_rate()),
            app.latest
                .as_ref()
                .map_or("0".into(), |l| l.msg.seq.to_string()),
            app.malformed.to_string(),
            String::new(),
        ])
        .style(tel_style),
    );
    Table::new(
        rows,
        [
            Constraint::Length(10),
            Constraint::Length(7),
            Constraint::Length(5),
            Constraint::Length(7),
            Constraint::Length(4),
            Constraint::Length(4),
        ],
    )
    .header(header)
    .block(block("Streams"))
    .render(area, buf);
}
