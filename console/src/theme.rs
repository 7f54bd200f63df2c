//! Every colour and text style of the console, in one place.
//!
//! The palette keeps to the 16 ANSI colours for text and chrome, so the console reads the
//! same in any terminal an SSH session lands in; only the goal-image preview uses 24-bit
//! colour.

use ratatui::style::{Color, Modifier, Style};

/// Plain text.
pub const TEXT: Style = Style::new();
/// Secondary text: units, labels, hints.
pub const DIM: Style = Style::new().fg(Color::DarkGray);
/// Labels in front of values.
pub const LABEL: Style = Style::new().fg(Color::Gray);
/// Emphasised values.
pub const VALUE: Style = Style::new().add_modifier(Modifier::BOLD);
/// Block borders.
pub const BORDER: Style = Style::new().fg(Color::DarkGray);
/// Block titles.
pub const TITLE: Style = Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD);
/// The header bar.
pub const HEADER: Style = Style::new().bg(Color::Blue).fg(Color::White);
/// The active tab.
pub const TAB_ACTIVE: Style = Style::new()
    .fg(Color::Black)
    .bg(Color::Cyan)
    .add_modifier(Modifier::BOLD);
/// Inactive tabs.
pub const TAB: Style = Style::new().fg(Color::Gray);
/// Key names in hints and the help overlay.
pub const KEY: Style = Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD);

/// Good: running, fresh streams.
pub const OK: Style = Style::new().fg(Color::Green);
/// Needs attention: stopped, stale.
pub const WARN: Style = Style::new().fg(Color::Yellow);
/// Wrong: errors, lost links.
pub const BAD: Style = Style::new().fg(Color::Red).add_modifier(Modifier::BOLD);
/// Alarms that must be seen at a glance: emergency, e-stop, no telemetry.
pub const ALARM: Style = Style::new()
    .fg(Color::White)
    .bg(Color::Red)
    .add_modifier(Modifier::BOLD);
/// An alarm that has been acknowledged by the bridge.
pub const ACK: Style = Style::new()
    .fg(Color::Black)
    .bg(Color::Yellow)
    .add_modifier(Modifier::BOLD);

/// The selected row of a table or list.
pub const SELECTED: Style = Style::new()
    .fg(Color::Black)
    .bg(Color::Green)
    .add_modifier(Modifier::BOLD);
/// The cursor row of the goal list.
pub const CURSOR: Style = Style::new().add_modifier(Modifier::REVERSED);

/// Mini-map: obstacle points.
pub const MAP_POINTS: Color = Color::Yellow;
/// Mini-map: candidates before refinement.
pub const MAP_INPUT: Color = Color::DarkGray;
/// Mini-map: refined candidates.
pub const MAP_REFINED: Color = Color::Cyan;
/// Mini-map: the selected refined trajectory.
pub const MAP_SELECTED: Color = Color::Green;
/// Mini-map: the robot.
pub const MAP_ROBOT: Color = Color::White;

/// Command chart: forward speed.
pub const PLOT_V: Color = Color::Cyan;
/// Command chart: yaw rate.
pub const PLOT_W: Color = Color::Magenta;

/// A gauge or sparkline for a value judged good, marginal or bad.
pub fn level(level: Level) -> Style {
    match level {
        Level::Good => OK,
        Level::Marginal => WARN,
        Level::Bad => Style::new().fg(Color::Red),
        Level::Unknown => DIM,
    }
}

/// How a measured value stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Comfortably safe.
    Good,
    /// Close to a limit.
    Marginal,
    /// Past a limit.
    Bad,
    /// No value.
    Unknown,
}
