//! The help overlay: every key.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph, Widget};

use super::{block, centered};
use crate::theme;

/// Keys and what they do, as shown.
pub const KEYS: [(&str, &str); 14] = [
    ("SPACE", "E-STOP (always; latched until start)"),
    ("s", "start / re-arm after an e-stop"),
    ("x", "stop"),
    ("n / p", "send the next / previous goal image"),
    ("Enter", "send the goal (Goals) or the route (Routes)"),
    ("Up Down j k", "goal / route cursor, scroll back (Log)"),
    ("Left Right", "destination node (Routes)"),
    ("R", "record a new route / stop and write it (Routes)"),
    ("r", "rescan the goal and route directories"),
    ("1-7 Tab", "views"),
    ("? h F1", "this help"),
    ("Esc", "close overlays"),
    ("q y", "quit (asks first)"),
    ("Ctrl-C", "quit at once"),
];

pub(super) fn render(area: Rect, buf: &mut Buffer) {
    let r = centered(area, 58, KEYS.len() as u16 + 4);
    Clear.render(r, buf);
    let mut lines: Vec<Line> = KEYS
        .iter()
        .map(|(k, what)| {
            Line::from(vec![
                Span::styled(format!(" {k:<12}"), theme::KEY),
                Span::raw(*what),
            ])
        })
        .collect();
    lines.push(Line::styled(
        " Commands keep working while this is open.",
        theme::DIM,
    ));
    Paragraph::new(lines).block(block("Help")).render(r, buf);
}
