//! Goal and route picking: the goal directory's listing and preview, the route directory's
//! routes and their thumbnails, and the goals and routes sent to the bridge.

use std::path::PathBuf;
use std::sync::Arc;

use semgeonav_bridge::msgs::OperatorCommand;

use super::{App, Effect, SentGoal, Severity};
use crate::app::Clock;
use crate::goals::{self, GoalEntry, GoalImage};
use crate::routes::{self, RoutePreview};

/// The goal image picker.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Picker {
    /// The directory browsed.
    pub dir: Option<PathBuf>,
    /// Its image files.
    pub entries: Vec<GoalEntry>,
    /// The cursor.
    pub cursor: usize,
    /// Why the directory could not be listed.
    pub error: Option<String>,
    /// The decoded image under the cursor (index, image or why not).
    pub preview: Option<(usize, Result<Arc<GoalImage>, String>)>,
}

impl Picker {
    /// The preview of the entry under the cursor, if loaded.
    pub fn current(&self) -> Option<&Result<Arc<GoalImage>, String>> {
        match &self.preview {
            Some((i, r)) if *i == self.cursor => Some(r),
            _ => None,
        }
    }
}

/// The route picker: the routes of the route directory, the one under the cursor loaded as
/// thumbnails, and the destination node picked on it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RoutePicker {
    /// The directory browsed.
    pub dir: Option<PathBuf>,
    /// Its routes' names.
    pub names: Vec<String>,
    /// The route cursor.
    pub cursor: usize,
    /// The destination node cursor on that route.
    pub node: usize,
    /// Why the directory could not be listed.
    pub error: Option<String>,
    /// The route under the cursor, loaded (index, route or why not).
    pub preview: Option<(usize, Result<Arc<RoutePreview>, String>)>,
}

impl RoutePicker {
    /// The route under the cursor, if loaded.
    pub fn current(&self) -> Option<&Result<Arc<RoutePreview>, String>> {
        match &self.preview {
            Some((i, r)) if *i == self.cursor => Some(r),
            _ => None,
        }
    }
}

impl App {
    pub(super) fn rescan(&mut self) {
        let Some(dir) = self.picker.dir.clone() else {
            self.picker.error = Some("no goal directory (--goal-dir DIR)".into());
            return;
        };
        let selected = self
            .picker
            .entries
            .get(self.picker.cursor)
            .map(|e| e.name.clone());
        match goals::list_dir(&dir) {
            Ok(entries) => {
                self.picker.error = None;
                self.picker.cursor = selected
                    .and_then(|n| entries.iter().position(|e| e.name == n))
                    .unwrap_or(0);
                self.picker.entries = entries;
                if self.picker.entries.is_empty() {
                    self.picker.error = Some(format!("no PNG or JPEG images in {}", dir.display()));
                }
            }
            Err(e) => {
                self.picker.entries.clear();
                self.picker.cursor = 0;
                self.picker.error = Some(e.message());
            }
        }
        self.picker.preview = None;
        self.load_preview();
    }

    pub(super) fn rescan_routes(&mut self) {
        let Some(dir) = self.routes.dir.clone() else {
            self.routes.error = Some("no route directory (--route-dir DIR)".into());
            return;
        };
        let selected = self.routes.names.get(self.routes.cursor).cloned();
        match semgeonav_bridge::route::list(&dir) {
            Ok(names) => {
                self.routes.error = None;
                self.routes.cursor = selected
                    .and_then(|n| names.iter().position(|e| *e == n))
                    .unwrap_or(0);
                self.routes.names = names;
                if self.routes.names.is_empty() {
                    self.routes.error = Some(format!(
                        "no routes in {} (record one: semgeonav-bridge record-route)",
                        dir.display()
                    ));
                }
            }
            Err(e) => {
                self.routes.names.clear();
                self.routes.cursor = 0;
                self.routes.error = Some(semgeonav_core::error::chain(&e));
            }
        }
        self.routes.preview = None;
        self.load_route();
    }

    /// Loads the route under the cursor (its node thumbnails) and puts the node cursor on its
    /// last node.
    pub(super) fn load_route(&mut self) {
        let i = self.routes.cursor;
        if self.routes.current().is_some() {
            return;
        }
        let (Some(dir), Some(name)) = (&self.routes.dir, self.routes.names.get(i)) else {
            self.routes.preview = None;
            return;
        };
        let result = routes::load(dir, name).map_err(|e| semgeonav_core::error::chain(&e));
        self.routes.node = result
            .as_ref()
            .map_or(0, |r| r.nodes.len().saturating_sub(1));
        self.routes.preview = Some((i, result));
    }

    /// RECORD_STOP while the bridge reports a recording, else RECORD_START of a route named
    /// after the wall-clock time (`route-YYYYMMDD-HHMMSS`, UTC), a node every 0.5 m.
    pub(super) fn toggle_recording(&mut self, clock: Clock) -> Effect {
        let recording = self
            .fresh()
            .map(|t| t.recording.clone())
            .unwrap_or_default();
        let (command, route, text) = if recording.is_empty() {
            let name = routes::name_at(clock.utime);
            let text = format!("sent: record route {name}");
            (OperatorCommand::RECORD_START, name, text)
        } else {
            let text = format!("sent: stop recording {recording}");
            (OperatorCommand::RECORD_STOP, String::new(), text)
        };
        self.console_log(text.clone());
        self.notify(text, Severity::Info);
        Effect::Operator(OperatorCommand {
            utime: clock.utime,
            command,
            spacing_m: if route.is_empty() {
                0.0
            } else {
                semgeonav_bridge::route::record::DEFAULT_SPACING_M
            },
            route,
            source: self.settings.source.clone(),
            ..OperatorCommand::default()
        })
    }

    pub(super) fn send_route(&mut self, clock: Clock) -> Vec<Effect> {
        self.load_route();
        let route = match self.routes.current() {
            Some(Ok(r)) => Arc::clone(r),
            Some(Err(e)) => {
                let text = format!("not sent: {e}");
                self.notify(text, Severity::Error);
                return Vec::new();
            }
            None => {
                let why = self
                    .routes
                    .error
                    .clone()
                    .unwrap_or_else(|| "no route selected".into());
                self.notify(why, Severity::Error);
                return Vec::new();
            }
        };
        let node = self.routes.node.min(route.nodes.len().saturating_sub(1));
        let id = self.next_goal_id;
        self.next_goal_id += 1;
        let msg = Arc::new(route.selection(node, id, clock.utime, &self.settings.source));
        self.console_log(format!("sent goal {id} ({})", msg.name));
        self.notify(format!("{} sent", msg.name), Severity::Info);
        self.goal = Some(SentGoal {
            image: Arc::new(route.node_image(node)),
            msg: Arc::clone(&msg),
            index: None,
            sent_at: clock.now,
            last_sent: clock.now,
            acked_at: None,
        });
        vec![Effect::Goal(msg)]
    }

    pub(super) fn move_cursor(&mut self, to: usize) {
        if to < self.picker.entries.len() && to != self.picker.cursor {
            self.picker.cursor = to;
            self.load_preview();
        }
    }

    /// Decodes the entry under the cursor unless it is loaded already.
    pub(super) fn load_preview(&mut self) {
        let i = self.picker.cursor;
        if self.picker.current().is_some() {
            return;
        }
        let Some(entry) = self.picker.entries.get(i) else {
            self.picker.preview = None;
            return;
        };
        let result = goals::load(
            &entry.path,
            self.settings.goal_bytes,
            self.settings.goal_side,
        )
        .map_err(|e| e.message());
        self.picker.preview = Some((i, result));
    }

    pub(super) fn step_goal(&mut self, by: i64, clock: Clock) -> Vec<Effect> {
        let n = self.picker.entries.len() as i64;
        if n == 0 {
            let why = self
                .picker
                .error
                .clone()
                .unwrap_or_else(|| "no goal images".into());
            self.notify(why, Severity::Error);
            return Vec::new();
        }
        let from = self
            .goal
            .as_ref()
            .and_then(|g| g.index)
            .map_or(if by > 0 { -1 } else { n }, |i| i as i64);
        let to = from + by;
        if !(0..n).contains(&to) {
            let end = if by > 0 { "last" } else { "first" };
            self.notify(format!("already at the {end} goal image"), Severity::Info);
            return Vec::new();
        }
        self.move_cursor(to as usize);
        self.send_goal_at(to as usize, clock)
    }

    pub(super) fn send_goal_at(&mut self, index: usize, clock: Clock) -> Vec<Effect> {
        if self.picker.cursor != index {
            self.move_cursor(index);
        }
        self.load_preview();
        let image = match self.picker.current() {
            Some(Ok(img)) => Arc::clone(img),
            Some(Err(e)) => {
                let text = format!("not sent: {e}");
                self.notify(text, Severity::Error);
                return Vec::new();
            }
            None => {
                self.notify("no goal image selected".into(), Severity::Error);
                return Vec::new();
            }
        };
        let id = self.next_goal_id;
        self.next_goal_id += 1;
        let msg = Arc::new(image.selection(id, clock.utime, &self.settings.source));
        self.console_log(format!("sent goal {id} ({})", image.name));
        self.notify(format!("goal {} sent", image.name), Severity::Info);
        self.goal = Some(SentGoal {
            msg: Arc::clone(&msg),
            image,
            index: Some(index),
            sent_at: clock.now,
            last_sent: clock.now,
            acked_at: None,
        });
        vec![Effect::Goal(msg)]
    }
}
