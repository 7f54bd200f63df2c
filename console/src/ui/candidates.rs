//! Candidates: every candidate's cost terms (the selected one highlighted) and a top-down
//! mini-map of the candidate (before refinement) and refined trajectories with the obstacle
//! points, robot frame: forward is up, left is left.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as CanvasLine, Points};
use ratatui::widgets::{Row, Table, Widget};
use semgeonav_bridge::msgs::{Candidate, Telemetry};

use super::{block, latest_or_silence};
use crate::app::App;
use crate::theme;

/// Shortest forward extent of the mini-map, metres.
const MIN_RANGE_M: f64 = 3.0;
/// Longest forward extent of the mini-map, metres.
const MAX_RANGE_M: f64 = 10.0;

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let Some(t) = latest_or_silence(app, block("Candidates"), area, buf) else {
        return;
    };
    let (table_area, map_area) = if area.width >= 80 {
        let [a, b] = Layout::horizontal([Constraint::Length(52), Constraint::Fill(1)]).areas(area);
        (a, b)
    } else {
        let [a, b] =
            Layout::vertical([Constraint::Percentage(50), Constraint::Fill(1)]).areas(area);
        (a, b)
    };
    table(app, t, table_area, buf);
    map(t, map_area, buf);
}

/// A cost in at most 5 characters (6 with a sign past 10^4).
pub fn cost(v: f64) -> String {
    if !v.is_finite() {
        "-".into()
    } else if v.abs() >= 1e4 {
        format!("{v:.0e}")
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn table(app: &App, t: &Telemetry, area: Rect, buf: &mut Buffer) {
    let header = Row::new([
        " ", "#", "total", "coll", "smth", "dev", "prog", "clr", "minc", "it",
    ])
    .style(theme::LABEL);
    let selected = usize::try_from(t.selected).ok();
    let rows = t.candidates.iter().enumerate().map(|(i, c)| {
        let is_sel = selected == Some(i);
        let row = Row::new([
            if is_sel { ">" } else { " " }.to_owned(),
            c.index.to_string(),
            cost(c.total),
            cost(c.collision),
            cost(c.smoothness),
            cost(c.deviation),
            cost(c.progress),
            cost(c.clearance),
            if c.min_clearance_m < 0.0 {
                "-".into()
            } else {
                format!("{:.2}", c.min_clearance_m)
            },
            c.iterations.to_string(),
        ]);
        if is_sel {
            row.style(theme::SELECTED)
        } else {
            row
        }
    });
    let title = if app.fresh().is_some() {
        format!("Candidates ({})", t.candidates.len())
    } else {
        format!("Candidates ({}, stale)", t.candidates.len())
    };
    Table::new(
        rows,
        [
            Constraint::Length(1),
            Constraint::Length(2),
            Constraint::Length(6),
            Constraint::Length(5),
            Constraint::Length(5),
            Constraint::Length(5),
            Constraint::Length(5),
            Constraint::Length(5),
            Constraint::Length(4),
            Constraint::Length(2),
        ],
    )
    .column_spacing(1)
    .header(header)
    .block(block(&title))
    .render(area, buf);
}

/// Forward extent of the map: everything drawn, within [MIN_RANGE_M, MAX_RANGE_M].
fn forward_range(t: &Telemetry) -> f64 {
    let waypoints = t
        .candidates
        .iter()
        .flat_map(|c| c.refined_x.iter().chain(&c.input_x));
    waypoints
        .map(|x| f64::from(*x))
        .filter(|x| x.is_finite())
        .fold(MIN_RANGE_M, f64::max)
        .min(MAX_RANGE_M)
        * 1.1
}

fn path(c: &Candidate, refined: bool) -> Vec<(f64, f64)> {
    let (xs, ys) = if refined {
        (&c.refined_x, &c.refined_y)
    } else {
        (&c.input_x, &c.input_y)
    };
    // Screen x is the robot's right (-y), screen y its forward (x); the path starts at the
    // robot.
    std::iter::once((0.0, 0.0))
        .chain(
            xs.iter()
                .zip(ys)
                .map(|(x, y)| (-f64::from(*y), f64::from(*x))),
        )
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect()
}

fn map(t: &Telemetry, area: Rect, buf: &mut Buffer) {
    let forward = forward_range(t);
    let legend = Line::from(vec![
        Span::styled(" pts", Style::new().fg(theme::MAP_POINTS)),
        Span::styled(" cand", Style::new().fg(theme::MAP_INPUT)),
        Span::styled(" ref", Style::new().fg(theme::MAP_REFINED)),
        Span::styled(" sel ", Style::new().fg(theme::MAP_SELECTED)),
    ]);
    let outer = block(&format!("Map {forward:.0} m")).title_bottom(legend);
    let inner = outer.inner(area);
    // Equal metres per dot both ways: a braille cell is 2 dots wide and 4 high, and about
    // twice as high as it is wide on screen.
    let (cols, rows) = (
        f64::from(inner.width.max(1)),
        f64::from(inner.height.max(1)),
    );
    let back = 0.5;
    let half_width = (forward + back) * cols / (2.0 * rows) / 2.0;
    let points: Vec<(f64, f64)> = t
        .points_x
        .iter()
        .zip(&t.points_y)
        .map(|(x, y)| (-f64::from(*y), f64::from(*x)))
        .collect();
    let selected = usize::try_from(t.selected).ok();
    Canvas::default()
        .block(outer)
        .marker(Marker::Braille)
        .x_bounds([-half_width, half_width])
        .y_bounds([-back, forward])
        .paint(|ctx| {
            ctx.draw(&Points {
                coords: &points,
                color: theme::MAP_POINTS,
            });
            ctx.layer();
            for c in &t.candidates {
                draw_path(ctx, &path(c, false), theme::MAP_INPUT);
            }
            ctx.layer();
            for (i, c) in t.candidates.iter().enumerate() {
                if selected != Some(i) {
                    draw_path(ctx, &path(c, true), theme::MAP_REFINED);
                }
            }
            ctx.layer();
            if let Some(c) = selected.and_then(|i| t.candidates.get(i)) {
                draw_path(ctx, &path(c, true), theme::MAP_SELECTED);
            }
            // The robot: a small triangle pointing forward.
            for (a, b) in [
                ((-0.15, -0.1), (0.15, -0.1)),
                ((0.15, -0.1), (0.0, 0.2)),
                ((0.0, 0.2), (-0.15, -0.1)),
            ] {
                ctx.draw(&CanvasLine {
                    x1: a.0,
                    y1: a.1,
                    x2: b.0,
                    y2: b.1,
                    color: theme::MAP_ROBOT,
                });
            }
        })
        .render(area, buf);
}

fn draw_path(
    ctx: &mut ratatui::widgets::canvas::Context<'_>,
    p: &[(f64, f64)],
    color: ratatui::style::Color,
) {
    for w in p.windows(2) {
        ctx.draw(&CanvasLine {
            x1: w[0].0,
            y1: w[0].1,
            x2: w[1].0,
            y2: w[1].1,
            color,
        });
    }
}
