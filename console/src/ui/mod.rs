//! Rendering: `impl Widget for &App`, a pure function of the state.
//!
//! Layout, top to bottom: a header (state, mode, goal, telemetry age), a banner line when
//! there is an alarm (e-stop, emergency, link error), the view tabs, the view, and a footer
//! with key hints or the latest notice. Overlays (help, quit confirmation) are drawn last.
//! Below [`MIN_WIDTH`] x [`MIN_HEIGHT`] the console shows a compact summary instead, which
//! still carries the state, the telemetry age and the e-stop key.
//!
//! One panel per module: `status` (the header and the alarm banner), `risk` (TTC, centre
//! depth, emergency), `candidates` (the table of scores and the map), `command` (v, w and
//! the stop reasons), `log`, `goals` (the goal picker and preview), `routes` (the route
//! picker and its nodes), `help`.

mod candidates;
mod command;
mod goals;
mod help;
mod log;
mod risk;
mod routes;
mod status;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Tabs, Widget, Wrap};
use semgeonav_bridge::msgs::{OperatorCommand, Telemetry};
use semgeonav_bridge::safety::monitor::reason;

use crate::action::View;
use crate::app::{App, Severity};
use crate::theme;

pub use goals::HalfBlocks;

/// Smallest size for the full layout, columns.
pub const MIN_WIDTH: u16 = 60;
/// Smallest size for the full layout, rows.
pub const MIN_HEIGHT: u16 = 16;

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
            compact(self, area, buf);
            return;
        }
        let banner = banner(self);
        let [header, banner_area, tabs, body, footer] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Length(u16::from(banner.is_some())),
            Constraint::Length(1),
            Constraint::Fill(1),
            Constraint::Length(1),
        ])
        .areas(area);
        header_line(self).style(theme::HEADER).render(header, buf);
        if let Some(line) = banner {
            line.render(banner_area, buf);
        }
        Tabs::new(
            View::ALL
                .iter()
                .enumerate()
                .map(|(i, v)| format!("{} {}", i + 1, v.title())),
        )
        .select(self.view.index())
        .style(theme::TAB)
        .highlight_style(theme::TAB_ACTIVE)
        .render(tabs, buf);
        match self.view {
            View::Status => status::render(self, body, buf),
            View::Risk => risk::render(self, body, buf),
            View::Candidates => candidates::render(self, body, buf),
            View::Command => command::render(self, body, buf),
            View::Log => log::render(self, body, buf),
            View::Goals => goals::render(self, body, buf),
            View::Routes => routes::render(self, body, buf),
        }
        footer_line(self).render(footer, buf);
        if self.help {
            help::render(area, buf);
        }
        if self.confirm_quit {
            confirm_quit(self, area, buf);
        }
    }
}

/// A route node number from telemetry, `-` for none (negative).
fn node_label(n: i32) -> String {
    if n < 0 { "-".to_owned() } else { n.to_string() }
}

/// A bordered block with the console's title style.
fn block(title: &str) -> Block<'static> {
    Block::default()
        .borders(Borders::ALL)
        .border_style(theme::BORDER)
        .title(Span::styled(format!(" {title} "), theme::TITLE))
}

/// The bridge state's name and style.
pub fn state_label(t: &Telemetry) -> (&'static str, Style) {
    match t.state {
        Telemetry::STATE_IDLE => ("IDLE", theme::WARN),
        // Never RUNNING for a robot that hears nothing, whatever the state byte says.
        Telemetry::STATE_RUNNING if t.link_state == Telemetry::LINK_NOT_DELIVERING => {
            ("NOT DELIVERING", theme::BAD)
        }
        Telemetry::STATE_RUNNING => ("RUNNING", theme::OK),
        Telemetry::STATE_STOPPED => ("STOPPED", theme::WARN),
        Telemetry::STATE_ESTOP => ("E-STOP", theme::ALARM),
        _ => ("UNKNOWN", theme::BAD),
    }
}

/// Stop-reason bits in words ("none" for 0).
pub fn reasons(bits: i32) -> String {
    if bits == 0 {
        "none".into()
    } else {
        reason::describe(bits as u32)
    }
}

/// A distance in metres ("-" when negative: no value).
pub fn metres(v: f64) -> String {
    if v < 0.0 || !v.is_finite() {
        "-".into()
    } else {
        format!("{v:.2} m")
    }
}

/// A time to contact ("-" when negative: not approaching).
pub fn ttc(v: f64) -> String {
    if v < 0.0 || !v.is_finite() {
        "-".into()
    } else {
        format!("{v:.1} s")
    }
}

/// An age in seconds ("never" when negative).
pub fn age(v: f64) -> String {
    if v < 0.0 || !v.is_finite() {
        "never".into()
    } else if v < 10.0 {
        format!("{v:.2} s")
    } else {
        format!("{v:.0} s")
    }
}

/// A short delay: milliseconds below a second.
pub fn delay(v: f64) -> String {
    if v < 1.0 {
        format!("{:.0} ms", v * 1000.0)
    } else {
        age(v)
    }
}

/// "no telemetry" with its age, when the bridge is silent.
pub fn silence(app: &App) -> Option<String> {
    if app.fresh().is_some() {
        return None;
    }
    Some(match app.telemetry_age() {
        Some(a) => format!("no telemetry for {}", age(a)),
        None => format!("no telemetry yet ({} since start)", age(app.uptime())),
    })
}

/// Before the first telemetry, a view is its frame with the silence line in it:
/// `Some(latest)` when there is telemetry to show, `None` when that was drawn instead.
fn latest_or_silence<'a>(
    app: &'a App,
    frame: Block<'static>,
    area: Rect,
    buf: &mut Buffer,
) -> Option<&'a Telemetry> {
    match &app.latest {
        Some(latest) => Some(&latest.msg),
        None => {
            Paragraph::new(silence(app).unwrap_or_default())
                .style(theme::ALARM)
                .block(frame)
                .render(area, buf);
            None
        }
    }
}

fn header_line(app: &App) -> Line<'static> {
    let sep = || Span::raw(" | ");
    let mut spans = vec![Span::styled(" SemGeoNav", theme::VALUE), sep()];
    match (app.fresh(), silence(app)) {
        (Some(t), _) => {
            let (name, style) = state_label(t);
            spans.push(Span::styled(format!(" {name} "), style.patch(theme::VALUE)));
            spans.push(sep());
            spans.push(Span::raw(format!(
                "telemetry {} {} Hz",
                age(app.telemetry_age().unwrap_or(-1.0)),
                app.telemetry_rate()
            )));
            spans.push(sep());
            spans.push(Span::raw(t.planner_mode.clone()));
            spans.push(sep());
            let goal = if !t.route_name.is_empty() {
                format!(
                    "route {} node {}/{}",
                    t.route_name,
                    node_label(t.route_closest),
                    node_label(t.route_destination)
                )
            } else if t.goal_id < 0 {
                "no goal".to_owned()
            } else if t.goal_distance >= 0.0 {
                format!("goal {} d {:.1}", t.goal_name, t.goal_distance)
            } else {
                format!("goal {}", t.goal_name)
            };
            spans.push(Span::raw(goal));
        }
        (None, Some(text)) => spans.push(Span::styled(
            format!(" {} ", text.to_uppercase()),
            theme::ALARM,
        )),
        (None, None) => {}
    }
    Line::from(spans)
}

/// The alarm line: e-stop state first, then emergency and link errors.
fn banner(app: &App) -> Option<Line<'static>> {
    let mut spans = Vec::new();
    let estop_cmd = app
        .command
        .as_ref()
        .filter(|c| c.command == OperatorCommand::ESTOP);
    if let Some(c) = estop_cmd {
        let since = app.now.saturating_duration_since(c.sent_at).as_secs_f64();
        let span = match c.acked_at {
            Some(at) => Span::styled(
                format!(
                    " E-STOP ACKNOWLEDGED by the bridge after {} - s re-arms ",
                    delay(at.saturating_duration_since(c.sent_at).as_secs_f64())
                ),
                theme::ACK,
            ),
            None if app.now.saturating_duration_since(c.sent_at) < app.settings.give_up => {
                Span::styled(
                    format!(
                        " E-STOP SENT {} ago ({}x), waiting for the bridge ",
                        age(since),
                        c.sends
                    ),
                    theme::ALARM,
                )
            }
            None => Span::styled(
                format!(
                    " E-STOP NOT ACKNOWLEDGED after {} - use the hardware stop ",
                    age(since)
                ),
                theme::ALARM,
            ),
        };
        spans.push(span);
    } else if app.estop_latched() {
        spans.push(Span::styled(" E-STOP LATCHED - s re-arms ", theme::ACK));
    }
    if let Some(t) = app.fresh() {
        if t.emergency {
            gap(&mut spans);
            spans.push(Span::styled(
                format!(" EMERGENCY: TTC {} ", ttc(t.ttc_s)),
                theme::ALARM,
            ));
        }
        if t.stop_reasons & Telemetry::STOP_SERIAL_ESTOP != 0 {
            gap(&mut spans);
            spans.push(Span::styled(" SERIAL E-STOP ", theme::ALARM));
        }
        if t.link_state == Telemetry::LINK_NOT_DELIVERING {
            gap(&mut spans);
            spans.push(Span::styled(" ROBOT NOT LISTENING ", theme::ALARM));
        }
        if t.checks_off & Telemetry::CHECK_DEPTH != 0 {
            gap(&mut spans);
            spans.push(Span::styled(" DEPTH CHECK OFF ", theme::ALARM));
        }
        if t.latched_reasons & Telemetry::STOP_GOAL_REACHED != 0 {
            gap(&mut spans);
            spans.push(Span::styled(" GOAL REACHED ", theme::SELECTED));
        }
        if !t.recording.is_empty() {
            gap(&mut spans);
            spans.push(Span::styled(
                format!(" RECORDING {}: {} nodes ", t.recording, t.recorded_nodes),
                theme::ACK,
            ));
        }
    }
    if let Some(e) = &app.link_error {
        gap(&mut spans);
        spans.push(Span::styled(format!("link: {e}"), theme::BAD));
    }
    (!spans.is_empty()).then(|| Line::from(spans))
}

fn gap(spans: &mut Vec<Span<'static>>) {
    if !spans.is_empty() {
        spans.push(Span::raw(" "));
    }
}

fn footer_line(app: &App) -> Line<'static> {
    if let Some(n) = app.notice() {
        let style = match n.severity {
            Severity::Info => theme::OK,
            Severity::Error => theme::BAD,
        };
        return Line::from(Span::styled(format!(" {}", n.text), style));
    }
    let mut spans = Vec::new();
    for (key, what) in [
        ("SPACE", "e-stop"),
        ("s", "start"),
        ("x", "stop"),
        ("n/p", "goal"),
        ("1-7", "views"),
        ("?", "help"),
        ("q", "quit"),
    ] {
        spans.push(Span::styled(format!(" {key}"), theme::KEY));
        spans.push(Span::styled(format!(" {what} "), theme::DIM));
    }
    Line::from(spans)
}

/// The small-terminal summary.
fn compact(app: &App, area: Rect, buf: &mut Buffer) {
    Clear.render(area, buf);
    let mut lines = vec![header_line(app).style(theme::HEADER)];
    if let Some(b) = banner(app) {
        lines.push(b);
    }
    if let Some(t) = app.fresh() {
        lines.push(Line::from(format!(
            "v {:+.2} w {:+.2} TTC {}",
            t.v,
            t.w,
            ttc(t.ttc_s)
        )));
        if t.stop_reasons != 0 {
            lines.push(Line::styled(
                format!("stop: {}", reasons(t.stop_reasons)),
                theme::WARN,
            ));
        }
    }
    lines.push(Line::from(vec![
        Span::styled("SPACE", theme::KEY),
        Span::raw(" e-stop "),
        Span::styled("s", theme::KEY),
        Span::raw(" start "),
        Span::styled("x", theme::KEY),
        Span::raw(" stop "),
        Span::styled("q", theme::KEY),
        Span::raw(" quit"),
    ]));
    lines.push(Line::styled(
        format!(
            "{}x{}: enlarge to 80x24 for all views",
            area.width, area.height
        ),
        theme::DIM,
    ));
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .render(area, buf);
}

/// A centred rectangle of at most `w` x `h` inside `area`.
fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

fn confirm_quit(app: &App, area: Rect, buf: &mut Buffer) {
    let r = centered(area, 52, 6);
    Clear.render(r, buf);
    let running = app
        .fresh()
        .is_some_and(|t| t.state == Telemetry::STATE_RUNNING);
    let mut lines = vec![Line::from(vec![
        Span::raw("Quit the console? "),
        Span::styled("y", theme::KEY),
        Span::raw(" quits, any other key stays."),
    ])];
    if running {
        lines.push(Line::styled(
            "The robot is RUNNING and keeps running.",
            theme::BAD,
        ));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(block("Quit"))
        .render(r, buf);
}
