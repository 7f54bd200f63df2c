//! Routes: the route directory's routes, thumbnails of the nodes around the destination
//! cursor, and the route the bridge follows: closest node, subgoal, destination, the
//! window's predicted distances, and goal reached shown plainly.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, StatefulWidget, Widget, Wrap};
use semgeonav_bridge::msgs::Telemetry;

use super::goals::HalfBlocks;
use super::{block, node_label};
use crate::app::App;
use crate::routes::RoutePreview;
use crate::theme;

/// Columns of one node thumbnail (with its one-column gap).
const THUMB_COLS: u16 = 17;

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let [top, live] = Layout::vertical([Constraint::Fill(1), Constraint::Length(7)]).areas(area);
    let [list_area, nodes_area] =
        Layout::horizontal([Constraint::Length(24), Constraint::Fill(1)]).areas(top);
    list(app, list_area, buf);
    nodes(app, nodes_area, buf);
    following(app, live, buf);
}

fn list(app: &App, area: Rect, buf: &mut Buffer) {
    let r = &app.routes;
    let outer = block("Routes");
    if r.names.is_empty() {
        let why = r.error.clone().unwrap_or_else(|| "no routes".into());
        Paragraph::new(Line::styled(why, theme::WARN))
            .wrap(Wrap { trim: true })
            .block(outer)
            .render(area, buf);
        return;
    }
    let following = app
        .fresh()
        .map(|t| t.route_name.clone())
        .unwrap_or_default();
    let items: Vec<ListItem> = r
        .names
        .iter()
        .map(|name| {
            let mark = if *name == following {
                Span::styled("* ", theme::OK)
            } else {
                Span::raw("  ")
            };
            ListItem::new(Line::from(vec![mark, Span::raw(name.clone())]))
        })
        .collect();
    let mut state = ListState::default().with_selected(Some(r.cursor));
    StatefulWidget::render(
        List::new(items).block(outer).highlight_style(theme::CURSOR),
        area,
        buf,
        &mut state,
    );
}

fn nodes(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Nodes");
    let inner = outer.inner(area);
    outer.render(area, buf);
    let route = match app.routes.current() {
        Some(Ok(route)) => route,
        Some(Err(e)) => {
            Paragraph::new(Line::styled(
                format!("cannot use this route: {e}"),
                theme::BAD,
            ))
            .wrap(Wrap { trim: true })
            .render(inner, buf);
            return;
        }
        None => {
            Paragraph::new(Line::styled("no route selected", theme::DIM)).render(inner, buf);
            return;
        }
    };
    let [strip, info] = Layout::vertical([Constraint::Fill(1), Constraint::Length(2)]).areas(inner);
    let t = app
        .fresh()
        .filter(|t| t.route_name == route.name && t.route_nodes as usize == route.nodes.len());
    thumbnails(app, route, t, strip, buf);
    let node = app.routes.node;
    let spacing = match (route.spacing_m, route.spacing_s) {
        (Some(m), _) => format!(", a node every {m:.2} m"),
        (None, Some(s)) => format!(", a node every {s:.1} s"),
        _ => String::new(),
    };
    let lines = vec![
        Line::from(vec![
            Span::styled(route.name.clone(), theme::VALUE),
            Span::raw(format!(
                ": {} nodes of {}x{}{spacing}",
                route.nodes.len(),
                route.size.0,
                route.size.1
            )),
        ]),
        Line::from(vec![
            Span::styled("destination ", theme::LABEL),
            Span::styled(format!("node {node}"), theme::VALUE),
            Span::styled("  Left/Right", theme::KEY),
            Span::styled(" pick, ", theme::DIM),
            Span::styled("Enter", theme::KEY),
            Span::styled(" follows the route to it", theme::DIM),
        ]),
    ];
    Paragraph::new(lines).render(info, buf);
}

/// The thumbnails of the nodes around the destination cursor, each labelled with its number
/// and what the bridge says of it (C closest, S subgoal, D destination).
fn thumbnails(
    app: &App,
    route: &RoutePreview,
    t: Option<&Telemetry>,
    area: Rect,
    buf: &mut Buffer,
) {
    let n = route.nodes.len();
    let fits = usize::from((area.width / THUMB_COLS).max(1));
    let first = app
        .routes
        .node
        .saturating_sub(fits / 2)
        .min(n.saturating_sub(fits));
    for (slot, i) in (first..n.min(first + fits)).enumerate() {
        let x = area.x + slot as u16 * THUMB_COLS;
        let image_area = Rect::new(x, area.y, THUMB_COLS - 1, area.height.saturating_sub(1));
        HalfBlocks(&route.nodes[i], app.settings.palette).render(image_area, buf);
        let mut marks = String::new();
        if let Some(t) = t {
            for (what, node) in [
                ('C', t.route_closest),
                ('S', t.route_subgoal),
                ('D', t.route_destination),
            ] {
                if node >= 0 && node as usize == i {
                    marks.push(what);
                }
            }
        }
        let label = format!("{i:>3} {marks}");
        let style = if i == app.routes.node {
            theme::CURSOR
        } else if marks.is_empty() {
            theme::DIM
        } else {
            theme::OK
        };
        let label_area = Rect::new(x, area.y + area.height.saturating_sub(1), THUMB_COLS - 1, 1);
        Paragraph::new(Line::styled(label, style)).render(label_area, buf);
    }
}

/// What the bridge follows, live.
fn following(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Following");
    let Some(t) = app.fresh() else {
        Paragraph::new(Line::styled("no telemetry", theme::ALARM))
            .block(outer)
            .render(area, buf);
        return;
    };
    let mut lines = Vec::new();
    if !t.recording.is_empty() {
        lines.push(Line::from(vec![
            Span::styled(
                format!(" RECORDING {}: {} nodes ", t.recording, t.recorded_nodes),
                theme::ACK,
            ),
            Span::styled(" R", theme::KEY),
            Span::styled(" stops and writes it", theme::DIM),
        ]));
    }
    if t.latched_reasons & Telemetry::STOP_GOAL_REACHED != 0 {
        lines.push(Line::styled(
            format!(
                " GOAL REACHED: {} - stopped; pick the next goal, s starts ",
                t.goal_name
            ),
            theme::SELECTED,
        ));
    }
    if t.route_name.is_empty() {
        lines.push(Line::styled(
            if t.goal_id >= 0 {
                format!("no route: heading for the goal image {}", t.goal_name)
            } else {
                "no route and no goal".to_owned()
            },
            theme::DIM,
        ));
    } else {
        lines.push(Line::from(vec![
            Span::styled("route ", theme::LABEL),
            Span::styled(t.route_name.clone(), theme::VALUE),
            Span::raw(format!(" ({} nodes)  ", t.route_nodes)),
            Span::styled("closest ", theme::LABEL),
            Span::styled(node_label(t.route_closest), theme::VALUE),
            Span::styled("  subgoal ", theme::LABEL),
            Span::styled(node_label(t.route_subgoal), theme::VALUE),
            Span::styled("  destination ", theme::LABEL),
            Span::styled(node_label(t.route_destination), theme::VALUE),
        ]));
        let mut spans = vec![Span::styled("window ", theme::LABEL)];
        if t.window_distances.is_empty() {
            spans.push(Span::styled("not scored yet", theme::DIM));
        }
        for (k, d) in t.window_distances.iter().enumerate() {
            let i = t.window_first + k as i32;
            let style = if i == t.route_closest {
                theme::OK
            } else {
                theme::TEXT
            };
            spans.push(Span::styled(format!("{i}:{d:.1} "), style));
        }
        lines.push(Line::from(spans));
        lines.push(Line::from(vec![
            Span::styled("distance ", theme::LABEL),
            Span::raw(if t.goal_distance < 0.0 {
                "unknown".to_owned()
            } else {
                format!("{:.1} to the closest node", t.goal_distance)
            }),
        ]));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(outer)
        .render(area, buf);
}
