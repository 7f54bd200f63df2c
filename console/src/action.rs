//! Everything the operator can do, as one [`Action`] enum, and the key map.
//!
//! | key | action | where |
//! |---|---|---|
//! | `Space` | e-stop | always, also under overlays |
//! | `s` | start (re-arms after an e-stop) | everywhere |
//! | `x` | stop | everywhere |
//! | `n` / `p` | send the next / previous goal image of the directory | everywhere |
//! | `Enter` | send the goal image under the cursor | Goals view |
//! | `Up` `Down` `k` `j` `PageUp` `PageDown` `Home` `End` | move the goal cursor | Goals view |
//! | `Up` `Down` `k` `j` `PageUp` `PageDown` `Home` `End` | scroll back / to the newest | Log view |
//! | `Enter` | send the route under the cursor, to the node under the node cursor | Routes view |
//! | `Up` `Down` `k` `j` | pick the route | Routes view |
//! | `Left` `Right` `PageUp` `PageDown` `Home` `End` | pick the destination node | Routes view |
//! | `R` | start recording a new route (named by the time) / stop and write it | Routes view |
//! | `r` | rescan the goal and route directories | everywhere |
//! | `1`..`7`, `Tab`, `Shift-Tab` | switch views | everywhere |
//! | `?`, `h`, `F1` | help overlay | everywhere |
//! | `Esc` | close the overlay | overlays |
//! | `q` then `y` | quit | everywhere |
//! | `Ctrl-C` | quit at once | always |
//!
//! [`key_action`] is a pure function of the key and the [`KeyContext`] (which view is shown,
//! which overlay is open), so the whole map is tested without a terminal.

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// The console's views, in tab order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum View {
    /// Mode, state, stop reasons, streams, bridge health.
    #[default]
    Status,
    /// TTC and region distances with history.
    Risk,
    /// Candidate cost table and the top-down mini-map.
    Candidates,
    /// (v, w) now and its history.
    Command,
    /// The bridge's recent events and the console's own.
    Log,
    /// The goal image picker.
    Goals,
    /// The route picker and where the robot is on its route.
    Routes,
}

impl View {
    /// Every view, in tab order.
    pub const ALL: [View; 7] = [
        View::Status,
        View::Risk,
        View::Candidates,
        View::Command,
        View::Log,
        View::Goals,
        View::Routes,
    ];

    /// The tab title.
    pub fn title(self) -> &'static str {
        match self {
            View::Status => "Status",
            View::Risk => "Risk",
            View::Candidates => "Candidates",
            View::Command => "Command",
            View::Log => "Log",
            View::Goals => "Goals",
            View::Routes => "Routes",
        }
    }

    /// Position in [`Self::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|v| *v == self).unwrap_or(0)
    }

    /// The next view, wrapping around.
    pub fn next(self) -> Self {
        Self::ALL[(self.index() + 1) % Self::ALL.len()]
    }

    /// The previous view, wrapping around.
    pub fn previous(self) -> Self {
        Self::ALL[(self.index() + Self::ALL.len() - 1) % Self::ALL.len()]
    }
}

/// What the operator asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Emergency stop (latched by the bridge until the next start).
    Estop,
    /// Start, or re-arm after an e-stop.
    Start,
    /// Stop until the next start.
    Stop,
    /// Send the goal after the current one.
    NextGoal,
    /// Send the goal before the current one.
    PreviousGoal,
    /// Send the goal under the picker's cursor.
    ConfirmGoal,
    /// Move the picker's cursor by this many entries.
    MoveCursor(i32),
    /// Move the picker's cursor to the first entry.
    CursorFirst,
    /// Move the picker's cursor to the last entry.
    CursorLast,
    /// Move the route picker's cursor by this many routes.
    MoveRoute(i32),
    /// Move the destination node cursor by this many nodes (clamped to the route).
    MoveNode(i32),
    /// Send the route under the cursor, to the node under the node cursor.
    ConfirmRoute,
    /// Start recording a new route, or stop the one being recorded.
    ToggleRecording,
    /// Scroll the log back (positive) or forward by this many lines.
    ScrollLog(i32),
    /// Scroll the log to its oldest line.
    LogOldest,
    /// Scroll the log to its newest line (and follow it).
    LogNewest,
    /// Read the goal directory again.
    RescanGoals,
    /// Show a view.
    Show(View),
    /// The next view.
    NextView,
    /// The previous view.
    PreviousView,
    /// Open or close the help overlay.
    ToggleHelp,
    /// Close whatever overlay is open.
    CloseOverlay,
    /// Ask to quit (opens the confirmation).
    Quit,
    /// Quit now.
    ConfirmQuit,
}

/// What decides a key's meaning besides the key itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KeyContext {
    /// The view shown.
    pub view: View,
    /// The help overlay is open.
    pub help: bool,
    /// The quit confirmation is open.
    pub confirm_quit: bool,
}

/// Steps the picker cursor moves on `PageUp` / `PageDown`.
pub const PAGE: i32 = 10;

/// The action of `key` in `ctx`, if any. Key releases and repeats of non-movement keys are
/// ignored (terminals that report them would otherwise send commands twice).
pub fn key_action(key: KeyEvent, ctx: KeyContext) -> Option<Action> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
    // Always available, whatever is open.
    match key.code {
        KeyCode::Char(' ') => return Some(Action::Estop),
        KeyCode::Char('c') if ctrl => return Some(Action::ConfirmQuit),
        _ => {}
    }
    if ctrl {
        return None;
    }
    if ctx.confirm_quit {
        return match key.code {
            KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Char('q') => {
                Some(Action::ConfirmQuit)
            }
            _ => Some(Action::CloseOverlay),
        };
    }
    if ctx.help {
        // Commands keep working under the help overlay; view keys close it.
        if let KeyCode::Esc | KeyCode::Char('?') | KeyCode::Char('h') | KeyCode::F(1) = key.code {
            return Some(Action::CloseOverlay);
        }
    }
    let repeat = key.kind == KeyEventKind::Repeat;
    let goals = ctx.view == View::Goals;
    let log = ctx.view == View::Log;
    let routes = ctx.view == View::Routes;
    let action = match key.code {
        KeyCode::Char('s') => Action::Start,
        KeyCode::Char('x') => Action::Stop,
        KeyCode::Char('n') => Action::NextGoal,
        KeyCode::Char('p') => Action::PreviousGoal,
        KeyCode::Char('r') => Action::RescanGoals,
        KeyCode::Char('q') => Action::Quit,
        KeyCode::Char('?') | KeyCode::Char('h') | KeyCode::F(1) => Action::ToggleHelp,
        KeyCode::Esc => Action::CloseOverlay,
        KeyCode::Tab => Action::NextView,
        KeyCode::BackTab => Action::PreviousView,
        KeyCode::Char(c @ '1'..='7') => {
            let i = usize::from(c as u8 - b'1');
            Action::Show(View::ALL[i])
        }
        KeyCode::Enter if goals => Action::ConfirmGoal,
        KeyCode::Down | KeyCode::Char('j') if goals => return Some(Action::MoveCursor(1)),
        KeyCode::Up | KeyCode::Char('k') if goals => return Some(Action::MoveCursor(-1)),
        KeyCode::PageDown if goals => return Some(Action::MoveCursor(PAGE)),
        KeyCode::PageUp if goals => return Some(Action::MoveCursor(-PAGE)),
        KeyCode::Home if goals => return Some(Action::CursorFirst),
        KeyCode::End if goals => return Some(Action::CursorLast),
        KeyCode::Enter if routes => Action::ConfirmRoute,
        KeyCode::Char('R') if routes => Action::ToggleRecording,
        KeyCode::Down | KeyCode::Char('j') if routes => return Some(Action::MoveRoute(1)),
        KeyCode::Up | KeyCode::Char('k') if routes => return Some(Action::MoveRoute(-1)),
        KeyCode::Right if routes => return Some(Action::MoveNode(1)),
        KeyCode::Left if routes => return Some(Action::MoveNode(-1)),
        KeyCode::PageDown if routes => return Some(Action::MoveNode(PAGE)),
        KeyCode::PageUp if routes => return Some(Action::MoveNode(-PAGE)),
        KeyCode::Home if routes => return Some(Action::MoveNode(i32::MIN)),
        KeyCode::End if routes => return Some(Action::MoveNode(i32::MAX)),
        KeyCode::Up | KeyCode::Char('k') if log => return Some(Action::ScrollLog(1)),
        KeyCode::Down | KeyCode::Char('j') if log => return Some(Action::ScrollLog(-1)),
        KeyCode::PageUp if log => return Some(Action::ScrollLog(PAGE)),
        KeyCode::PageDown if log => return Some(Action::ScrollLog(-PAGE)),
        KeyCode::Home if log => return Some(Action::LogOldest),
        KeyCode::End if log => return Some(Action::LogNewest),
        _ => return None,
    };
    if repeat { None } else { Some(action) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    fn in_view(view: View) -> KeyContext {
        KeyContext {
            view,
            ..KeyContext::default()
        }
    }

    #[test]
    fn space_is_the_estop_in_every_context() {
        for view in View::ALL {
            for (help, confirm_quit) in [(false, false), (true, false), (false, true)] {
                let ctx = KeyContext {
                    view,
                    help,
                    confirm_quit,
                };
                assert_eq!(
                    key_action(key(KeyCode::Char(' ')), ctx),
                    Some(Action::Estop),
                    "{ctx:?}"
                );
            }
        }
        // Even a held key keeps e-stopping.
        let mut held = key(KeyCode::Char(' '));
        held.kind = KeyEventKind::Repeat;
        assert_eq!(key_action(held, KeyContext::default()), Some(Action::Estop));
    }

    #[test]
    fn commands_and_views() {
        let ctx = KeyContext::default();
        let cases = [
            (KeyCode::Char('s'), Action::Start),
            (KeyCode::Char('x'), Action::Stop),
            (KeyCode::Char('n'), Action::NextGoal),
            (KeyCode::Char('p'), Action::PreviousGoal),
            (KeyCode::Char('r'), Action::RescanGoals),
            (KeyCode::Char('q'), Action::Quit),
            (KeyCode::Char('?'), Action::ToggleHelp),
            (KeyCode::F(1), Action::ToggleHelp),
            (KeyCode::Tab, Action::NextView),
            (KeyCode::BackTab, Action::PreviousView),
            (KeyCode::Char('1'), Action::Show(View::Status)),
            (KeyCode::Char('2'), Action::Show(View::Risk)),
            (KeyCode::Char('3'), Action::Show(View::Candidates)),
            (KeyCode::Char('4'), Action::Show(View::Command)),
            (KeyCode::Char('5'), Action::Show(View::Log)),
            (KeyCode::Char('6'), Action::Show(View::Goals)),
            (KeyCode::Char('7'), Action::Show(View::Routes)),
        ];
        for (code, action) in cases {
            assert_eq!(key_action(key(code), ctx), Some(action), "{code:?}");
        }
        assert_eq!(key_action(key(KeyCode::Char('8')), ctx), None);
        assert_eq!(key_action(key(KeyCode::Char('z')), ctx), None);
    }

    #[test]
    fn picker_keys_only_in_the_goals_view() {
        let goals = in_view(View::Goals);
        let cases = [
            (KeyCode::Enter, Action::ConfirmGoal),
            (KeyCode::Down, Action::MoveCursor(1)),
            (KeyCode::Char('j'), Action::MoveCursor(1)),
            (KeyCode::Up, Action::MoveCursor(-1)),
            (KeyCode::Char('k'), Action::MoveCursor(-1)),
            (KeyCode::PageDown, Action::MoveCursor(PAGE)),
            (KeyCode::PageUp, Action::MoveCursor(-PAGE)),
            (KeyCode::Home, Action::CursorFirst),
            (KeyCode::End, Action::CursorLast),
        ];
        for (code, action) in cases {
            assert_eq!(key_action(key(code), goals), Some(action), "{code:?}");
            assert_eq!(
                key_action(key(code), in_view(View::Status)),
                None,
                "{code:?}"
            );
        }
    }

    #[test]
    fn route_picker_keys_only_in_the_routes_view() {
        let routes = in_view(View::Routes);
        let cases = [
            (KeyCode::Enter, Action::ConfirmRoute),
            (KeyCode::Down, Action::MoveRoute(1)),
            (KeyCode::Char('j'), Action::MoveRoute(1)),
            (KeyCode::Up, Action::MoveRoute(-1)),
            (KeyCode::Char('k'), Action::MoveRoute(-1)),
            (KeyCode::Right, Action::MoveNode(1)),
            (KeyCode::Left, Action::MoveNode(-1)),
            (KeyCode::PageDown, Action::MoveNode(PAGE)),
            (KeyCode::PageUp, Action::MoveNode(-PAGE)),
            (KeyCode::Home, Action::MoveNode(i32::MIN)),
            (KeyCode::End, Action::MoveNode(i32::MAX)),
            (KeyCode::Char('R'), Action::ToggleRecording),
        ];
        for (code, action) in cases {
            assert_eq!(key_action(key(code), routes), Some(action), "{code:?}");
            for other in [View::Status, View::Goals, View::Log] {
                assert_ne!(
                    key_action(key(code), in_view(other)),
                    Some(action),
                    "{code:?} in {other:?}"
                );
            }
        }
        // Commands work in the Routes view too.
        assert_eq!(
            key_action(key(KeyCode::Char('s')), routes),
            Some(Action::Start)
        );
    }

    #[test]
    fn quit_needs_confirmation_and_ctrl_c_does_not() {
        let confirm = KeyContext {
            confirm_quit: true,
            ..KeyContext::default()
        };
        assert_eq!(
            key_action(key(KeyCode::Char('y')), confirm),
            Some(Action::ConfirmQuit)
        );
        assert_eq!(
            key_action(key(KeyCode::Char('q')), confirm),
            Some(Action::ConfirmQuit)
        );
        assert_eq!(
            key_action(key(KeyCode::Char('s')), confirm),
            Some(Action::CloseOverlay)
        );
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(
            key_action(ctrl_c, KeyContext::default()),
            Some(Action::ConfirmQuit)
        );
        let ctrl_s = KeyEvent::new(KeyCode::Char('s'), KeyModifiers::CONTROL);
        assert_eq!(key_action(ctrl_s, KeyContext::default()), None);
    }

    #[test]
    fn help_overlay_closes_and_commands_still_work() {
        let help = KeyContext {
            help: true,
            ..KeyContext::default()
        };
        assert_eq!(
            key_action(key(KeyCode::Esc), help),
            Some(Action::CloseOverlay)
        );
        assert_eq!(
            key_action(key(KeyCode::Char('?')), help),
            Some(Action::CloseOverlay)
        );
        assert_eq!(
            key_action(key(KeyCode::Char('x')), help),
            Some(Action::Stop)
        );
    }

    #[test]
    fn releases_and_repeats_send_nothing_twice() {
        let mut release = key(KeyCode::Char('s'));
        release.kind = KeyEventKind::Release;
        assert_eq!(key_action(release, KeyContext::default()), None);
        let mut repeat = key(KeyCode::Char('n'));
        repeat.kind = KeyEventKind::Repeat;
        assert_eq!(key_action(repeat, KeyContext::default()), None);
        let mut scroll = key(KeyCode::Down);
        scroll.kind = KeyEventKind::Repeat;
        assert_eq!(
            key_action(scroll, in_view(View::Goals)),
            Some(Action::MoveCursor(1))
        );
    }

    #[test]
    fn views_cycle() {
        assert_eq!(View::Status.next(), View::Risk);
        assert_eq!(View::Goals.next(), View::Routes);
        assert_eq!(View::Routes.next(), View::Status);
        assert_eq!(View::Status.previous(), View::Routes);
        for v in View::ALL {
            assert_eq!(v.next().previous(), v);
        }
    }

    #[test]
    fn movement_keys_scroll_the_log_in_the_log_view_only() {
        let log = in_view(View::Log);
        let k = |c| key_action(key(c), log);
        assert_eq!(k(KeyCode::Up), Some(Action::ScrollLog(1)));
        assert_eq!(k(KeyCode::Char('j')), Some(Action::ScrollLog(-1)));
        assert_eq!(k(KeyCode::PageUp), Some(Action::ScrollLog(PAGE)));
        assert_eq!(k(KeyCode::PageDown), Some(Action::ScrollLog(-PAGE)));
        assert_eq!(k(KeyCode::Home), Some(Action::LogOldest));
        assert_eq!(k(KeyCode::End), Some(Action::LogNewest));
        assert_eq!(key_action(key(KeyCode::Up), in_view(View::Status)), None);
        assert_eq!(
            key_action(key(KeyCode::Up), in_view(View::Goals)),
            Some(Action::MoveCursor(-1))
        );
    }
}
