//! The console's state ([`App`]) and how events and actions change it.
//!
//! Everything the screen shows is in [`App`]; [`App::handle`] is the only way it changes.
//! Commands for the bridge come out of it as [`Effect`]s, which the event loop hands to the
//! link ([`crate::link`]); nothing here touches the network, the terminal or the clock:
//! time comes in with every event as a [`Clock`]. Goal and route picking (the directories,
//! previews and the goals sent) is [`picking`]'s.
//!
//! Settings ([`Settings`], defaults in brackets): `stale_after` (1 s) telemetry older than
//! this counts as "no telemetry"; `resend` (0.25 s) period at which an unacknowledged stop or
//! e-stop is sent again; `give_up` (10 s) how long that goes on; `goal_resend` (1 s) period at
//! which a goal the bridge has not reported yet is sent again; `goal_bytes` (4 MiB, the
//! bridge's `lcm.limits.goal_bytes`) the largest goal message; `source` the name put in
//! operator commands; `palette` (24-bit) the goal preview's colours (`main` picks the
//! 256-colour palette unless `COLORTERM` says `truecolor` or `24bit`).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use semgeonav_bridge::msgs::{GoalSelection, OperatorCommand, Telemetry};

use crate::action::{Action, KeyContext, View, key_action};
use crate::goals::GoalImage;
use crate::theme::Palette;

mod picking;

pub use picking::{Picker, RoutePicker};

/// History samples kept for sparklines and the command chart (60 s at 10 Hz).
pub const HISTORY: usize = 600;
/// Log lines kept.
pub const LOG_LINES: usize = 500;
/// How long a notice stays in the footer.
pub const NOTICE_FOR: Duration = Duration::from_secs(6);

/// Time as the event loop saw it when an event arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// Monotonic time.
    pub now: Instant,
    /// Wall-clock time, microseconds since the Unix epoch (for message `utime`s).
    pub utime: i64,
}

/// Everything that reaches the UI thread, on one channel.
#[derive(Debug)]
pub enum Event {
    /// A key press.
    Key(crossterm::event::KeyEvent),
    /// The terminal was resized.
    Resize,
    /// The periodic tick (ages, re-sends).
    Tick,
    /// A telemetry message, decoded in the LCM thread, with its receive time.
    Telemetry(Box<Telemetry>, Instant),
    /// A telemetry packet that did not decode.
    Malformed(String),
    /// The LCM link failed (opening the provider, publishing).
    LinkError(String),
    /// SIGTERM, SIGHUP or SIGINT, or the terminal is gone: quit.
    Signal,
}

/// A message for the bridge.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Publish on the operator channel.
    Operator(OperatorCommand),
    /// Publish on the goal channel.
    Goal(Arc<GoalSelection>),
}

/// Console settings (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Telemetry older than this is "no telemetry".
    pub stale_after: Duration,
    /// Re-send period of an unacknowledged stop or e-stop.
    pub resend: Duration,
    /// How long an unacknowledged stop or e-stop is re-sent.
    pub give_up: Duration,
    /// Re-send period of a goal the bridge does not report yet.
    pub goal_resend: Duration,
    /// Largest goal message, bytes (the bridge's `lcm.limits.goal_bytes`).
    pub goal_bytes: usize,
    /// Longest side of a goal image, pixels (the bridge's `lcm.limits.image_side`).
    pub goal_side: usize,
    /// `source` of operator commands.
    pub source: String,
    /// The LCM provider, for the status view.
    pub url: String,
    /// The goal image directory.
    pub goal_dir: Option<PathBuf>,
    /// The route directory (the bridge's `semantic.route_root`).
    pub route_dir: Option<PathBuf>,
    /// How the goal preview's colours reach the terminal.
    pub palette: Palette,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            stale_after: Duration::from_secs(1),
            resend: Duration::from_millis(250),
            give_up: Duration::from_secs(10),
            goal_resend: Duration::from_secs(1),
            goal_bytes: 4 << 20,
            goal_side: semgeonav_bridge::config::Limits::default().image_side,
            source: "console".into(),
            url: String::new(),
            goal_dir: None,
            route_dir: None,
            palette: Palette::TrueColor,
        }
    }
}

/// The latest telemetry and when it arrived.
#[derive(Debug, Clone, PartialEq)]
pub struct Latest {
    /// The message.
    pub msg: Telemetry,
    /// Receive time.
    pub at: Instant,
}

/// One history sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Receive time.
    pub at: Instant,
    /// TTC, seconds (negative: not approaching).
    pub ttc_s: f64,
    /// Centre depth, metres (negative: none).
    pub center_m: f64,
    /// Left depth, metres (negative: none).
    pub left_m: f64,
    /// Right depth, metres (negative: none).
    pub right_m: f64,
    /// Forward speed, m/s.
    pub v: f64,
    /// Yaw rate, rad/s.
    pub w: f64,
}

/// Who wrote a log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogSource {
    /// An event from the bridge's telemetry.
    Bridge,
    /// The console itself.
    Console,
}

/// One log line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// Who wrote it.
    pub source: LogSource,
    /// The text (bridge lines carry the bridge's own time stamp).
    pub text: String,
}

/// How serious a notice is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Information.
    Info,
    /// Something did not work.
    Error,
}

/// A transient message in the footer.
#[derive(Debug, Clone, PartialEq)]
pub struct Notice {
    /// The text.
    pub text: String,
    /// How serious.
    pub severity: Severity,
    /// When it was posted.
    pub at: Instant,
}

/// An operator command the console sent, and whether the bridge shows it took effect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SentCommand {
    /// `OperatorCommand::START`, `STOP` or `ESTOP`.
    pub command: i8,
    /// First sent.
    pub sent_at: Instant,
    /// Last (re-)sent.
    pub last_sent: Instant,
    /// Times sent.
    pub sends: u32,
    /// When telemetry first showed it in effect.
    pub acked_at: Option<Instant>,
}

impl SentCommand {
    /// The command's name.
    pub fn name(&self) -> &'static str {
        command_name(self.command)
    }
}

/// The name of an operator command.
pub fn command_name(command: i8) -> &'static str {
    match command {
        OperatorCommand::START => "start",
        OperatorCommand::STOP => "stop",
        OperatorCommand::ESTOP => "e-stop",
        _ => "unknown",
    }
}

/// The goal the console sent.
#[derive(Debug, Clone, PartialEq)]
pub struct SentGoal {
    /// The message (re-sent as it is).
    pub msg: Arc<GoalSelection>,
    /// Its image, for the preview.
    pub image: Arc<GoalImage>,
    /// Its position in the goal directory.
    pub index: Option<usize>,
    /// First sent.
    pub sent_at: Instant,
    /// Last (re-)sent.
    pub last_sent: Instant,
    /// When telemetry first reported it as the bridge's goal.
    pub acked_at: Option<Instant>,
}

/// The whole console state; the screen is a pure function of it (`impl Widget for &App`).
#[derive(Debug, Clone)]
pub struct App {
    /// Settings.
    pub settings: Settings,
    /// When the console started.
    pub started: Instant,
    /// The time of the last event.
    pub now: Instant,
    /// The view shown.
    pub view: View,
    /// The help overlay is open.
    pub help: bool,
    /// The quit confirmation is open.
    pub confirm_quit: bool,
    /// The event loop should end.
    pub quit: bool,
    /// The latest telemetry.
    pub latest: Option<Latest>,
    /// Telemetry receive times over the last seconds (for the rate).
    pub arrivals: VecDeque<Instant>,
    /// Telemetry history.
    pub history: VecDeque<Sample>,
    /// Malformed telemetry packets.
    pub malformed: u64,
    /// The last decode error of a telemetry packet.
    pub last_malformed: Option<String>,
    /// The LCM link's last error.
    pub link_error: Option<String>,
    /// The log.
    pub log: VecDeque<LogLine>,
    /// Lines the Log view is scrolled back from the newest (0: following the newest).
    pub log_scroll: usize,
    /// The bridge's event window of the last telemetry (to append only new events).
    pub bridge_events: Vec<String>,
    /// The last operator command sent.
    pub command: Option<SentCommand>,
    /// The goal sent.
    pub goal: Option<SentGoal>,
    /// The goal picker.
    pub picker: Picker,
    /// The route picker.
    pub routes: RoutePicker,
    /// The footer notice.
    pub notice: Option<Notice>,
    /// The next goal id.
    pub next_goal_id: i64,
}

impl App {
    /// A console started at `clock`, with goal ids from `clock.utime` on (so they grow
    /// across restarts of the console), reading `settings.goal_dir`.
    pub fn new(settings: Settings, clock: Clock) -> Self {
        let mut app = Self {
            picker: Picker {
                dir: settings.goal_dir.clone(),
                ..Picker::default()
            },
            routes: RoutePicker {
                dir: settings.route_dir.clone(),
                ..RoutePicker::default()
            },
            settings,
            started: clock.now,
            now: clock.now,
            view: View::Status,
            help: false,
            confirm_quit: false,
            quit: false,
            latest: None,
            arrivals: VecDeque::new(),
            history: VecDeque::new(),
            malformed: 0,
            last_malformed: None,
            link_error: None,
            log: VecDeque::new(),
            log_scroll: 0,
            bridge_events: Vec::new(),
            command: None,
            goal: None,
            notice: None,
            next_goal_id: clock.utime.max(1),
        };
        app.rescan();
        app.rescan_routes();
        app
    }

    /// The key context for the key map.
    pub fn key_context(&self) -> KeyContext {
        KeyContext {
            view: self.view,
            help: self.help,
            confirm_quit: self.confirm_quit,
        }
    }

    /// Applies one event; returns the messages to send.
    pub fn handle(&mut self, clock: Clock, event: Event) -> Vec<Effect> {
        self.now = clock.now;
        match event {
            Event::Key(key) => match key_action(key, self.key_context()) {
                Some(action) => self.apply(clock, action),
                None => Vec::new(),
            },
            Event::Resize => Vec::new(),
            Event::Tick => self.tick(clock),
            Event::Telemetry(msg, at) => {
                self.telemetry(*msg, at);
                Vec::new()
            }
            Event::Malformed(why) => {
                self.malformed += 1;
                self.last_malformed = Some(why);
                Vec::new()
            }
            Event::LinkError(why) => {
                self.console_log(format!("link: {why}"));
                self.link_error = Some(why);
                Vec::new()
            }
            Event::Signal => {
                self.quit = true;
                Vec::new()
            }
        }
    }

    /// Applies one operator action; returns the messages to send.
    pub fn apply(&mut self, clock: Clock, action: Action) -> Vec<Effect> {
        self.now = clock.now;
        match action {
            Action::Estop => {
                self.confirm_quit = false;
                return vec![self.send_command(OperatorCommand::ESTOP, clock)];
            }
            Action::Start => return vec![self.send_command(OperatorCommand::START, clock)],
            Action::Stop => return vec![self.send_command(OperatorCommand::STOP, clock)],
            Action::NextGoal => return self.step_goal(1, clock),
            Action::PreviousGoal => return self.step_goal(-1, clock),
            Action::ConfirmGoal => return self.send_goal_at(self.picker.cursor, clock),
            Action::MoveCursor(by) => {
                let n = self.picker.entries.len() as i64;
                if n > 0 {
                    let c = (self.picker.cursor as i64 + i64::from(by)).clamp(0, n - 1);
                    self.move_cursor(c as usize);
                }
            }
            Action::ScrollLog(by) => {
                let back = self.log_scroll as i64 + i64::from(by);
                self.log_scroll = back.clamp(0, self.log.len().saturating_sub(1) as i64) as usize;
            }
            Action::LogOldest => self.log_scroll = self.log.len().saturating_sub(1),
            Action::LogNewest => self.log_scroll = 0,
            Action::CursorFirst => self.move_cursor(0),
            Action::CursorLast => {
                self.move_cursor(self.picker.entries.len().saturating_sub(1));
            }
            Action::RescanGoals => {
                self.rescan();
                self.rescan_routes();
                let text = match (&self.picker.error, &self.routes.error) {
                    (Some(e), _) if self.view != View::Routes => e.clone(),
                    (_, Some(e)) if self.view == View::Routes => e.clone(),
                    _ => format!(
                        "{} goal images, {} routes",
                        self.picker.entries.len(),
                        self.routes.names.len()
                    ),
                };
                self.notify(text, Severity::Info);
            }
            Action::MoveRoute(by) => {
                let n = self.routes.names.len() as i64;
                if n > 0 {
                    let c = (self.routes.cursor as i64 + i64::from(by)).clamp(0, n - 1) as usize;
                    if c != self.routes.cursor {
                        self.routes.cursor = c;
                        self.load_route();
                    }
                }
            }
            Action::MoveNode(by) => {
                if let Some(Ok(route)) = self.routes.current() {
                    let last = route.nodes.len().saturating_sub(1) as i64;
                    let to = (self.routes.node as i64).saturating_add(i64::from(by));
                    self.routes.node = to.clamp(0, last) as usize;
                }
            }
            Action::ConfirmRoute => return self.send_route(clock),
            Action::ToggleRecording => return vec![self.toggle_recording(clock)],
            Action::Show(view) => {
                self.view = view;
                self.help = false;
            }
            Action::NextView => self.view = self.view.next(),
            Action::PreviousView => self.view = self.view.previous(),
            Action::ToggleHelp => self.help = !self.help,
            Action::CloseOverlay => {
                self.help = false;
                self.confirm_quit = false;
            }
            Action::Quit => self.confirm_quit = true,
            Action::ConfirmQuit => self.quit = true,
        }
        Vec::new()
    }

    fn tick(&mut self, clock: Clock) -> Vec<Effect> {
        let now = clock.now;
        let mut out = Vec::new();
        if let Some(c) = &mut self.command
            && c.command != OperatorCommand::START
            && c.acked_at.is_none()
            && now.duration_since(c.sent_at) < self.settings.give_up
            && now.duration_since(c.last_sent) >= self.settings.resend
        {
            c.last_sent = now;
            c.sends += 1;
            out.push(Effect::Operator(OperatorCommand {
                utime: clock.utime,
                command: c.command,
                source: self.settings.source.clone(),
                ..OperatorCommand::default()
            }));
        }
        if let Some(g) = &mut self.goal
            && g.acked_at.is_none()
            && now.duration_since(g.last_sent) >= self.settings.goal_resend
        {
            g.last_sent = now;
            out.push(Effect::Goal(Arc::clone(&g.msg)));
        }
        if self
            .notice
            .as_ref()
            .is_some_and(|n| now.duration_since(n.at) >= NOTICE_FOR)
        {
            self.notice = None;
        }
        out
    }

    fn telemetry(&mut self, msg: Telemetry, at: Instant) {
        // Stop and e-stop count as acknowledged when the bridge shows them in effect.
        if let Some(c) = &mut self.command
            && c.acked_at.is_none()
            && at >= c.sent_at
        {
            let estop = msg.latched_reasons & Telemetry::STOP_ESTOP != 0
                || msg.state == Telemetry::STATE_ESTOP;
            let operator = msg.stop_reasons & Telemetry::STOP_OPERATOR != 0;
            let done = match c.command {
                OperatorCommand::ESTOP => estop,
                OperatorCommand::STOP => operator || estop,
                _ => !operator && !estop,
            };
            if done {
                c.acked_at = Some(at);
                let text = format!(
                    "bridge acknowledged {} after {:.0} ms",
                    c.name(),
                    at.duration_since(c.sent_at).as_secs_f64() * 1000.0
                );
                self.console_log(text);
            }
        }
        if let Some(g) = &mut self.goal {
            if msg.goal_id == g.msg.goal_id {
                if g.acked_at.is_none() {
                    g.acked_at = Some(at);
                    let text = format!("bridge took goal {} ({})", g.msg.goal_id, g.msg.name);
                    self.console_log(text);
                }
            } else if msg.goal_id < 0 && g.acked_at.is_some() {
                // The bridge lost its goal (restarted): send ours again.
                g.acked_at = None;
            }
        }
        self.merge_events(&msg.events);
        self.arrivals.push_back(at);
        while self
            .arrivals
            .front()
            .is_some_and(|t| at.duration_since(*t) > Duration::from_secs(2))
        {
            self.arrivals.pop_front();
        }
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(Sample {
            at,
            ttc_s: msg.ttc_s,
            center_m: msg.center_m,
            left_m: msg.left_m,
            right_m: msg.right_m,
            v: msg.v,
            w: msg.w,
        });
        self.latest = Some(Latest { msg, at });
    }

    /// Appends the events of a telemetry window that follow the ones already logged.
    fn merge_events(&mut self, events: &[String]) {
        let prev = &self.bridge_events;
        let overlap = (0..=prev.len().min(events.len()))
            .rev()
            .find(|&k| prev[prev.len() - k..] == events[..k])
            .unwrap_or(0);
        let new: Vec<String> = events[overlap..].to_vec();
        for text in new {
            self.push_log(LogLine {
                source: LogSource::Bridge,
                text,
            });
        }
        self.bridge_events = events.to_vec();
    }

    fn push_log(&mut self, line: LogLine) {
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        } else if self.log_scroll > 0 {
            // Scrolled back: the lines on screen stay where they are.
            self.log_scroll += 1;
        }
        self.log.push_back(line);
    }

    fn console_log(&mut self, text: String) {
        let t = self.now.duration_since(self.started).as_secs_f64();
        self.push_log(LogLine {
            source: LogSource::Console,
            text: format!("{t:8.3} s {text}"),
        });
    }

    fn notify(&mut self, text: String, severity: Severity) {
        self.notice = Some(Notice {
            text,
            severity,
            at: self.now,
        });
    }

    fn send_command(&mut self, command: i8, clock: Clock) -> Effect {
        self.command = Some(SentCommand {
            command,
            sent_at: clock.now,
            last_sent: clock.now,
            sends: 1,
            acked_at: None,
        });
        let name = command_name(command);
        self.console_log(format!("sent {name}"));
        self.notify(format!("{name} sent"), Severity::Info);
        Effect::Operator(OperatorCommand {
            utime: clock.utime,
            command,
            source: self.settings.source.clone(),
            ..OperatorCommand::default()
        })
    }

    /// The latest telemetry if it is fresh (`settings.stale_after`).
    pub fn fresh(&self) -> Option<&Telemetry> {
        self.latest
            .as_ref()
            .filter(|l| self.now.saturating_duration_since(l.at) <= self.settings.stale_after)
            .map(|l| &l.msg)
    }

    /// Seconds since the last telemetry (`None`: none yet).
    pub fn telemetry_age(&self) -> Option<f64> {
        self.latest
            .as_ref()
            .map(|l| self.now.saturating_duration_since(l.at).as_secs_f64())
    }

    /// Telemetry messages received over the last second.
    pub fn telemetry_rate(&self) -> usize {
        self.arrivals
            .iter()
            .filter(|t| self.now.saturating_duration_since(**t) <= Duration::from_secs(1))
            .count()
    }

    /// Seconds since the console started.
    pub fn uptime(&self) -> f64 {
        self.now
            .saturating_duration_since(self.started)
            .as_secs_f64()
    }

    /// The e-stop as the bridge reports it: latched, or in the state.
    pub fn estop_latched(&self) -> bool {
        self.latest.as_ref().is_some_and(|l| {
            l.msg.latched_reasons & Telemetry::STOP_ESTOP != 0
                || l.msg.state == Telemetry::STATE_ESTOP
        })
    }

    /// The notice to show, if still current.
    pub fn notice(&self) -> Option<&Notice> {
        self.notice
            .as_ref()
            .filter(|n| self.now.saturating_duration_since(n.at) < NOTICE_FOR)
    }
}
