//! Command: the (v, w) of the last planning cycle and its history over the last minute.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph, Widget};

use super::{block, latest_or_silence, silence};
use crate::app::App;
use crate::theme;

/// History shown, seconds.
pub const WINDOW_S: f64 = 60.0;
/// The bridge's bound on |v|, m/s.
const V_MAX: f64 = 0.4;
/// The bridge's bound on |w|, rad/s.
const W_MAX: f64 = 0.8;

/// A bar of `width` cells for `value` in [-max, max], centred on zero.
pub fn bar(value: f64, max: f64, width: usize) -> String {
    let half = width / 2;
    let n = if max > 0.0 && value.is_finite() {
        ((value.abs() / max).min(1.0) * half as f64).round() as usize
    } else {
        0
    };
    let mut s = vec![' '; width];
    if let Some(c) = s.get_mut(half) {
        *c = '|';
    }
    for i in 0..n {
        let at = if value >= 0.0 {
            half + 1 + i
        } else {
            half - 1 - i
        };
        if let Some(c) = s.get_mut(at) {
            *c = '=';
        }
    }
    s.into_iter().collect()
}

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Command");
    let inner = outer.inner(area);
    let Some(t) = latest_or_silence(app, outer.clone(), area, buf) else {
        return;
    };
    outer.render(area, buf);
    let [now_area, chart_area] =
        Layout::vertical([Constraint::Length(3), Constraint::Fill(1)]).areas(inner);
    let stale = app.fresh().is_none();
    let style = if stale { theme::DIM } else { theme::VALUE };
    let bar_width = usize::from(inner.width.saturating_sub(26)).min(41);
    let mut lines = vec![
        Line::from(vec![
            Span::styled("v ", Style::new().fg(theme::PLOT_V)),
            Span::styled(format!("{:+.3} m/s   ", t.v), style),
            Span::styled(bar(t.v, V_MAX, bar_width), Style::new().fg(theme::PLOT_V)),
        ]),
        Line::from(vec![
            Span::styled("w ", Style::new().fg(theme::PLOT_W)),
            Span::styled(format!("{:+.3} rad/s ", t.w), style),
            Span::styled(bar(t.w, W_MAX, bar_width), Style::new().fg(theme::PLOT_W)),
        ]),
    ];
    let note = match silence(app) {
        Some(text) => Line::styled(text, theme::ALARM),
        None if t.stop_reasons != 0 => Line::styled(
            format!("stopped: {}", super::reasons(t.stop_reasons)),
            theme::WARN,
        ),
        None => Line::styled(format!("following candidate {}", t.selected), theme::DIM),
    };
    lines.push(note);
    Paragraph::new(lines).render(now_area, buf);

    let now = app.now;
    let series = |f: fn(&crate::app::Sample) -> f64| -> Vec<(f64, f64)> {
        app.history
            .iter()
            .map(|s| (-now.saturating_duration_since(s.at).as_secs_f64(), f(s)))
            .filter(|(t, _)| *t >= -WINDOW_S)
            .collect()
    };
    let v = series(|s| s.v);
    let w = series(|s| s.w);
    let datasets = vec![
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(theme::PLOT_V))
            .data(&v),
        Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::new().fg(theme::PLOT_W))
            .data(&w),
    ];
    Chart::new(datasets)
        .x_axis(
            Axis::default()
                .bounds([-WINDOW_S, 0.0])
                .labels(["-60 s", "-30 s", "now"])
                .style(theme::DIM),
        )
        .y_axis(
            Axis::default()
                .bounds([-W_MAX, W_MAX])
                .labels(["-0.8", "0", "+0.8"])
                .style(theme::DIM),
        )
        .render(chart_area, buf);
}

#[cfg(test)]
mod tests {
    use super::bar;

    #[test]
    fn bars_grow_from_the_centre() {
        assert_eq!(bar(0.0, 1.0, 9), "    |    ");
        assert_eq!(bar(1.0, 1.0, 9), "    |====");
        assert_eq!(bar(-0.5, 1.0, 9), "  ==|    ");
        assert_eq!(bar(9.0, 1.0, 5), "  |==");
        assert_eq!(bar(f64::NAN, 1.0, 5), "  |  ");
    }
}
