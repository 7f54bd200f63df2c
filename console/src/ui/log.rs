//! Log: the bridge's recent events (from telemetry, each once) and the console's own, the
//! newest at the bottom.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::block;
use crate::app::{App, LogSource};
use crate::theme;

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Log: bridge events and console actions");
    let rows = usize::from(outer.inner(area).height);
    let skip = app.log.len().saturating_sub(rows);
    let lines: Vec<Line> = app
        .log
        .iter()
        .skip(skip)
        .map(|l| {
            let lower = l.text.to_lowercase();
            let alarm = lower.contains("e-stop") || lower.contains("error");
            let (tag, style) = match l.source {
                LogSource::Bridge => ("bridge  ", theme::TEXT),
                LogSource::Console => ("console ", theme::TITLE),
            };
            let text_style = if alarm { theme::BAD } else { theme::TEXT };
            Line::from(vec![
                Span::styled(tag, style),
                Span::styled(l.text.clone(), text_style),
            ])
        })
        .collect();
    let body = if lines.is_empty() {
        Paragraph::new(Line::styled("no events yet", theme::DIM))
    } else {
        Paragraph::new(lines)
    };
    body.block(outer).render(area, buf);
}
