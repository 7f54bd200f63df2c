//! Log: the bridge's recent events (from telemetry, each once) and the console's own, the
//! newest at the bottom; scrolled back with Up / PageUp, forward to the newest with End.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::block;
use crate::app::{App, LogSource};
use crate::theme;

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let title = if app.log_scroll == 0 {
        "Log: bridge events and console actions".to_owned()
    } else {
        format!("Log: {} lines back (End: newest)", app.log_scroll)
    };
    let outer = block(&title);
    let rows = usize::from(outer.inner(area).height);
    let end = app.log.len().saturating_sub(app.log_scroll);
    let skip = end.saturating_sub(rows);
    let lines: Vec<Line> = app
        .log
        .iter()
        .take(end)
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
