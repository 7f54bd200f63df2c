//! Risk: TTC and the centre / left / right region distances as gauges over their
//! sparkline history, with the emergency and side-suppression flags on top.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Gauge, Sparkline, Widget};

use super::{block, latest_or_silence, metres, silence, ttc};
use crate::app::{App, Sample};
use crate::theme::{self, Level};

/// Full scale of the TTC gauge, seconds.
pub const TTC_FULL_S: f64 = 5.0;
/// Full scale of the distance gauges, metres.
pub const DISTANCE_FULL_M: f64 = 5.0;
/// TTC below this is bad, seconds.
const TTC_BAD_S: f64 = 1.0;
/// TTC below this is marginal, seconds.
const TTC_MARGINAL_S: f64 = 2.5;
/// A region closer than this is bad, metres.
const DISTANCE_BAD_M: f64 = 0.5;
/// A region closer than this is marginal, metres.
const DISTANCE_MARGINAL_M: f64 = 1.0;

/// How a TTC stands (not approaching is good).
pub fn ttc_level(v: f64) -> Level {
    if !v.is_finite() {
        Level::Unknown
    } else if !(0.0..TTC_MARGINAL_S).contains(&v) {
        Level::Good
    } else if v >= TTC_BAD_S {
        Level::Marginal
    } else {
        Level::Bad
    }
}

/// How a region distance stands (negative: no depth).
pub fn distance_level(v: f64) -> Level {
    if v < 0.0 || !v.is_finite() {
        Level::Unknown
    } else if v < DISTANCE_BAD_M {
        Level::Bad
    } else if v < DISTANCE_MARGINAL_M {
        Level::Marginal
    } else {
        Level::Good
    }
}

/// What a gauge shows: a TTC (negative: not approaching) or a region distance (negative:
/// no depth).
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Ttc,
    Distance,
}

impl Kind {
    fn full(self) -> f64 {
        match self {
            Self::Ttc => TTC_FULL_S,
            Self::Distance => DISTANCE_FULL_M,
        }
    }

    /// A history sample as a sparkline bar (hundredths of the unit; none: no depth).
    fn bar(self, v: f64) -> Option<u64> {
        match self {
            Self::Ttc if v < 0.0 => Some((TTC_FULL_S * 100.0) as u64),
            Self::Ttc => Some((v.clamp(0.0, TTC_FULL_S) * 100.0).round() as u64),
            Self::Distance => (v >= 0.0).then(|| (v.min(DISTANCE_FULL_M) * 100.0) as u64),
        }
    }
}

struct Metric {
    name: &'static str,
    kind: Kind,
    value: f64,
    text: String,
    level: Level,
    ratio: f64,
    /// The metric in a history sample.
    pick: fn(&Sample) -> f64,
}

impl Metric {
    fn distance(name: &'static str, value: f64, pick: fn(&Sample) -> f64) -> Self {
        Self {
            name,
            kind: Kind::Distance,
            value,
            text: metres(value),
            level: distance_level(value),
            ratio: value / DISTANCE_FULL_M,
            pick,
        }
    }
}

pub(super) fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let outer = block("Risk");
    let inner = outer.inner(area);
    let Some(t) = latest_or_silence(app, outer.clone(), area, buf) else {
        return;
    };
    outer.render(area, buf);
    let stale = app.fresh().is_none();
    let [flags, rest] = Layout::vertical([Constraint::Length(1), Constraint::Fill(1)]).areas(inner);
    let flag = |on: bool, text: &str| {
        if on {
            Span::styled(format!(" {text} "), theme::ALARM)
        } else {
            Span::styled(format!(" {} ", text.to_lowercase()), theme::DIM)
        }
    };
    let mut spans = vec![
        flag(t.emergency, "EMERGENCY"),
        Span::raw(" "),
        flag(t.suppress_left, "NO LEFT TURN"),
        Span::raw(" "),
        flag(t.suppress_right, "NO RIGHT TURN"),
        Span::raw(" "),
        flag(t.blind, "BLIND"),
        Span::styled(
            format!("  approach {:.2} m/s", t.approach_speed_mps),
            theme::LABEL,
        ),
    ];
    if let Some(text) = silence(app) {
        spans.insert(0, Span::styled(format!(" {text} "), theme::ALARM));
        spans.insert(1, Span::raw(" "));
    }
    Line::from(spans).render(flags, buf);

    let metrics = [
        Metric {
            name: "TTC",
            kind: Kind::Ttc,
            value: t.ttc_s,
            text: if t.ttc_s < 0.0 {
                "- (not approaching)".into()
            } else {
                ttc(t.ttc_s)
            },
            level: ttc_level(t.ttc_s),
            ratio: if t.ttc_s < 0.0 {
                1.0
            } else {
                t.ttc_s / TTC_FULL_S
            },
            pick: |s| s.ttc_s,
        },
        Metric::distance("left", t.left_m, |s| s.left_m),
        Metric::distance("center", t.center_m, |s| s.center_m),
        Metric::distance("right", t.right_m, |s| s.right_m),
    ];
    let rows = Layout::vertical([Constraint::Ratio(1, 4); 4]).split(rest);
    for (m, r) in metrics.iter().zip(rows.iter()) {
        metric(app, m, stale, *r, buf);
    }
}

fn metric(app: &App, m: &Metric, stale: bool, area: Rect, buf: &mut Buffer) {
    if area.height == 0 {
        return;
    }
    let [gauge_row, spark] =
        Layout::vertical([Constraint::Length(1), Constraint::Fill(1)]).areas(area);
    let [label, gauge] =
        Layout::horizontal([Constraint::Length(8), Constraint::Fill(1)]).areas(gauge_row);
    Span::styled(m.name, theme::LABEL).render(label, buf);
    let style = if stale {
        theme::DIM
    } else {
        theme::level(m.level)
    };
    let ratio = if m.value.is_finite() {
        m.ratio.clamp(0.0, 1.0)
    } else {
        0.0
    };
    Gauge::default()
        .ratio(ratio)
        .label(Span::styled(m.text.clone(), theme::VALUE))
        .gauge_style(style)
        .use_unicode(true)
        .render(gauge, buf);
    if spark.height == 0 {
        return;
    }
    let [_, spark] = Layout::horizontal([Constraint::Length(8), Constraint::Fill(1)]).areas(spark);
    let n = usize::from(spark.width);
    let skip = app.history.len().saturating_sub(n);
    let data: Vec<Option<u64>> = app
        .history
        .iter()
        .skip(skip)
        .map(|s| m.kind.bar((m.pick)(s)))
        .collect();
    Sparkline::default()
        .data(data)
        .max((m.kind.full() * 100.0) as u64)
        .style(style)
        .absent_value_symbol("·")
        .absent_value_style(theme::DIM)
        .render(spark, buf);
}
