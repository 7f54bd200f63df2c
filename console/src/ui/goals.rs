//! Goals: the goal directory's images, a half-block colour preview of the one under the
//! cursor, and the current goal with the model's predicted distance.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, StatefulWidget, Widget, Wrap};
use semgeonav_core::image::RgbImage;

use super::{age, block};
use crate::app::App;
use crate::goals::sample;
use crate::theme::{self, Palette};

/// An RGB image drawn with `▀` cells: the foreground colours the upper half of a cell, the
/// background the lower, so each cell shows two pixels. The image is scaled to fit the
/// area with its aspect ratio kept and centred, its colours in the given palette.
#[derive(Debug, Clone, Copy)]
pub struct HalfBlocks<'a>(pub &'a RgbImage, pub Palette);

impl HalfBlocks<'_> {
    /// The cells `(columns, rows)` the image takes in an area of `width` x `height` cells.
    pub fn size(&self, width: u16, height: u16) -> (u16, u16) {
        let (w, h) = (f64::from(self.0.width), f64::from(self.0.height));
        if w <= 0.0 || h <= 0.0 || width == 0 || height == 0 {
            return (0, 0);
        }
        let scale = (w / f64::from(width)).max(h / (2.0 * f64::from(height)));
        let cols = (w / scale).round().clamp(1.0, f64::from(width)) as u16;
        let half_rows = (h / scale).round().clamp(1.0, 2.0 * f64::from(height));
        (cols, (half_rows / 2.0).ceil() as u16)
    }
}

impl Widget for HalfBlocks<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (cols, rows) = self.size(area.width, area.height);
        if cols == 0 || rows == 0 {
            return;
        }
        let (w, h) = (f64::from(self.0.width), f64::from(self.0.height));
        // Source pixels per cell column and per cell half.
        let sx = w / f64::from(cols);
        let half_rows = (h / (w / f64::from(cols))).round().max(1.0);
        let sy = h / half_rows;
        let x0 = area.x + (area.width - cols) / 2;
        let y0 = area.y + (area.height - rows) / 2;
        let rgb = |c: [u8; 3]| self.1.color(c);
        for row in 0..rows {
            let top = f64::from(row) * 2.0;
            for col in 0..cols {
                let xa = f64::from(col) * sx;
                let upper = sample(self.0, xa, top * sy, xa + sx, (top + 1.0) * sy);
                let style = if top + 1.0 < half_rows {
                    let lower = sample(self.0, xa, (top + 1.0) * sy, xa + sx, (top + 2.0) * sy);
                    Style::new().fg(rgb(upper)).bg(rgb(lower))
                } else {
                    Style::new().fg(rgb(upper))
                };
                if let Some(cell) = buf.cell_mut((x0 + col, y0 + row)) {
                    cell.set_symbol("▀").set_style(style);
                }
            }
        }
    }
}

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let [top, current] = Layout::vertical([Constraint::Fill(1), Constraint::Length(4)]).areas(area);
    let [list_area, preview_area] =
        Layout::horizontal([Constraint::Percentage(40), Constraint::Fill(1)]).areas(top);
    list(app, list_area, buf);
    preview(app, preview_area, buf);
    current_goal(app, current, buf);
}

fn list(app: &App, area: Rect, buf: &mut Buffer) {
    let p = &app.picker;
    let title = match &p.dir {
        Some(d) => tail(
            &d.display().to_string(),
            usize::from(area.width).saturating_sub(4),
        ),
        None => "Goal images".into(),
    };
    let outer = block(&title);
    if p.entries.is_empty() {
        let why = p.error.clone().unwrap_or_else(|| "no images".into());
        Paragraph::new(Line::styled(why, theme::WARN))
            .wrap(Wrap { trim: true })
            .block(outer)
            .render(area, buf);
        return;
    }
    let sent = app.goal.as_ref().and_then(|g| g.index);
    let items: Vec<ListItem> = p
        .entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let mark = if sent == Some(i) {
                Span::styled("* ", theme::OK)
            } else {
                Span::raw("  ")
            };
            ListItem::new(Line::from(vec![mark, Span::raw(e.name.clone())]))
        })
        .collect();
    let mut state = ListState::default().with_selected(Some(p.cursor));
    StatefulWidget::render(
        List::new(items).block(outer).highlight_style(theme::CURSOR),
        area,
        buf,
        &mut state,
    );
}

/// The last `max` characters of `s`, with an ellipsis when cut.
fn tail(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_owned();
    }
    let keep = max.saturating_sub(1);
    std::iter::once('\u{2026}')
        .chain(s.chars().skip(n - keep))
        .collect()
}

fn preview(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Preview");
    let inner = outer.inner(area);
    outer.render(area, buf);
    let [image_area, info_area] =
        Layout::vertical([Constraint::Fill(1), Constraint::Length(2)]).areas(inner);
    match app.picker.current() {
        Some(Ok(img)) => {
            HalfBlocks(&img.image, app.settings.palette).render(image_area, buf);
            let (w, h) = (img.image.width, img.image.height);
            let mut lines = vec![Line::from(vec![
                Span::styled(img.name.clone(), theme::VALUE),
                Span::raw(format!(
                    " {w}x{h} RGB, {:.0} kB",
                    (w * h * 3) as f64 / 1000.0
                )),
            ])];
            if img.scaled() {
                let (sw, sh) = img.source_size;
                lines.push(Line::styled(
                    format!("scaled from {sw}x{sh} to fit the bridge's limits"),
                    theme::WARN,
                ));
            } else {
                lines.push(Line::from(vec![
                    Span::styled("Enter", theme::KEY),
                    Span::styled(" sends it as the goal", theme::DIM),
                ]));
            }
            Paragraph::new(lines).render(info_area, buf);
        }
        Some(Err(e)) => {
            Paragraph::new(Line::styled(
                format!("cannot use this image: {e}"),
                theme::BAD,
            ))
            .wrap(Wrap { trim: true })
            .render(inner, buf);
        }
        None => {
            Paragraph::new(Line::styled("no image selected", theme::DIM)).render(inner, buf);
        }
    }
}

fn current_goal(app: &App, area: Rect, buf: &mut Buffer) {
    let mut lines = Vec::new();
    match &app.goal {
        Some(g) => {
            let status = match g.acked_at {
                Some(_) => Span::styled("taken by the bridge", theme::OK),
                None => Span::styled(
                    format!(
                        "waiting for the bridge ({})",
                        age(app.now.saturating_duration_since(g.sent_at).as_secs_f64())
                    ),
                    theme::WARN,
                ),
            };
            lines.push(Line::from(vec![
                Span::styled("sent      ", theme::LABEL),
                Span::styled(g.msg.name.clone(), theme::VALUE),
                Span::raw(": "),
                status,
            ]));
        }
        None => lines.push(Line::from(vec![
            Span::styled("sent      ", theme::LABEL),
            Span::styled("no goal sent by this console", theme::DIM),
        ])),
    }
    let bridge = match &app.latest {
        Some(l) if l.msg.goal_id >= 0 => {
            let d = if l.msg.goal_distance < 0.0 {
                "unknown".to_owned()
            } else {
                format!("{:.1}", l.msg.goal_distance)
            };
            Line::from(vec![
                Span::styled("bridge    ", theme::LABEL),
                Span::raw(format!("{} (id {}), ", l.msg.goal_name, l.msg.goal_id)),
                Span::styled("predicted distance ", theme::LABEL),
                Span::styled(d, theme::VALUE),
            ])
        }
        Some(_) => Line::from(vec![
            Span::styled("bridge    ", theme::LABEL),
            Span::styled("no goal", theme::WARN),
        ]),
        None => Line::from(vec![
            Span::styled("bridge    ", theme::LABEL),
            Span::styled("no telemetry", theme::ALARM),
        ]),
    };
    lines.push(bridge);
    Paragraph::new(lines)
        .block(block("Current goal"))
        .render(area, buf);
}
