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

/// How image colours reach the terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Palette {
    /// 24-bit colour (`COLORTERM=truecolor` or `24bit`).
    #[default]
    TrueColor,
    /// The xterm 256-colour palette: its 6x6x6 cube and grey ramp, nearest colour.
    Xterm256,
}

/// The xterm-256 cube's channel levels.
const CUBE: [u8; 6] = [0, 95, 135, 175, 215, 255];

impl Palette {
    /// From the terminal's `COLORTERM` (as SSH and tmux pass it on).
    pub fn from_colorterm(colorterm: Option<&str>) -> Self {
        match colorterm {
            Some("truecolor" | "24bit") => Self::TrueColor,
            _ => Self::Xterm256,
        }
    }

    /// `rgb` in this palette.
    pub fn color(self, rgb: [u8; 3]) -> Color {
        match self {
            Self::TrueColor => Color::Rgb(rgb[0], rgb[1], rgb[2]),
            Self::Xterm256 => Color::Indexed(xterm256(rgb)),
        }
    }
}

/// The nearest xterm-256 colour (cube 16-231 or grey 232-255) to `rgb`.
pub fn xterm256(rgb: [u8; 3]) -> u8 {
    let d2 = |a: [u8; 3], b: [u8; 3]| -> u32 {
        (0..3)
            .map(|i| (i32::from(a[i]) - i32::from(b[i])).unsigned_abs().pow(2))
            .sum()
    };
    let level = |v: u8| -> usize {
        (0..6)
            .min_by_key(|&i| (i32::from(CUBE[i]) - i32::from(v)).unsigned_abs())
            .unwrap_or(0)
    };
    let (r, g, b) = (level(rgb[0]), level(rgb[1]), level(rgb[2]));
    let cube = [CUBE[r], CUBE[g], CUBE[b]];
    let cube_index = 16 + 36 * r + 6 * g + b;
    let mean = (u32::from(rgb[0]) + u32::from(rgb[1]) + u32::from(rgb[2])) / 3;
    // Grey ramp 232-255: 8, 18, ..., 238.
    let step = (mean.saturating_sub(3) / 10).min(23);
    let grey_level = (8 + 10 * step) as u8;
    let grey = [grey_level; 3];
    if d2(grey, rgb) < d2(cube, rgb) {
        232 + step as u8
    } else {
        cube_index as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xterm256_picks_the_cube_or_the_grey_ramp() {
        assert_eq!(xterm256([0, 0, 0]), 16);
        assert_eq!(xterm256([255, 255, 255]), 231);
        assert_eq!(xterm256([255, 0, 0]), 196);
        assert_eq!(xterm256([0, 95, 135]), 16 + 6 + 2);
        // (128, 128, 128) is nearer grey 128 (index 244) than cube 135 (index 145).
        assert_eq!(xterm256([128, 128, 128]), 244);
        assert_eq!(xterm256([8, 8, 8]), 232);
    }

    #[test]
    fn the_palette_follows_colorterm() {
        assert_eq!(
            Palette::from_colorterm(Some("truecolor")),
            Palette::TrueColor
        );
        assert_eq!(Palette::from_colorterm(Some("24bit")), Palette::TrueColor);
        assert_eq!(Palette::from_colorterm(None), Palette::Xterm256);
        assert_eq!(Palette::TrueColor.color([1, 2, 3]), Color::Rgb(1, 2, 3));
        assert_eq!(Palette::Xterm256.color([255, 0, 0]), Color::Indexed(196));
    }
}
