//! The console's state machine: keys to actions to messages for the bridge, the
//! acknowledgements read back from telemetry, re-sends, and the goal picker.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::time::Instant;

use common::{at, fed_app, settings, telemetry};
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use semgeonav_bridge::msgs::{LcmMessage, OperatorCommand, Telemetry};
use semgeonav_console::action::View;
use semgeonav_console::app::{App, Effect, Event, LogSource};

fn key(c: KeyCode) -> Event {
    Event::Key(KeyEvent::new(c, KeyModifiers::NONE))
}

fn commands(effects: &[Effect]) -> Vec<i8> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Operator(m) => Some(m.command),
            Effect::Goal(_) => None,
        })
        .collect()
}

fn goal_names(effects: &[Effect]) -> Vec<(i64, String)> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Goal(g) => Some((g.goal_id, g.name.clone())),
            Effect::Operator(_) => None,
        })
        .collect()
}

fn telem_at(app: &mut App, base: Instant, t: f64, msg: Telemetry) {
    let c = at(base, t);
    app.handle(c, Event::Telemetry(Box::new(msg), c.now));
}

#[test]
fn estop_is_sent_resent_until_acknowledged_and_then_quiet() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    let out = app.handle(at(base, 1.0), key(KeyCode::Char(' ')));
    assert_eq!(commands(&out), [OperatorCommand::ESTOP]);
    let Effect::Operator(m) = &out[0] else {
        unreachable!()
    };
    assert_eq!(m.source, "console@test");
    assert_eq!(m.utime, common::UTIME0 + 1_000_000);
    // Not acknowledged yet: re-sent on the ticks, at most every 0.25 s.
    assert!(app.handle(at(base, 1.1), Event::Tick).is_empty());
    assert_eq!(
        commands(&app.handle(at(base, 1.3), Event::Tick)),
        [OperatorCommand::ESTOP]
    );
    assert_eq!(app.command.unwrap().sends, 2);
    // Telemetry from before the e-stop does not count; the latched e-stop does.
    let mut before = telemetry(0);
    before.latched_reasons = Telemetry::STOP_ESTOP;
    app.handle(
        at(base, 1.4),
        Event::Telemetry(Box::new(before), at(base, 0.9).now),
    );
    assert!(app.command.unwrap().acked_at.is_none());
    let mut stopped = telemetry(1);
    stopped.state = Telemetry::STATE_ESTOP;
    stopped.stop_reasons = Telemetry::STOP_ESTOP;
    stopped.latched_reasons = Telemetry::STOP_ESTOP;
    telem_at(&mut app, base, 1.45, stopped);
    assert_eq!(app.command.unwrap().acked_at, Some(at(base, 1.45).now));
    assert!(app.handle(at(base, 2.0), Event::Tick).is_empty());
    assert!(app.estop_latched());
    assert!(
        app.log
            .iter()
            .any(|l| l.source == LogSource::Console && l.text.contains("acknowledged e-stop")),
        "{:?}",
        app.log
    );
}

#[test]
fn an_unanswered_estop_is_resent_for_the_give_up_time_only() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 0.0), key(KeyCode::Char(' ')));
    let mut sends = 1;
    let mut t = 0.0;
    while t < 15.0 {
        t += 0.25;
        sends += commands(&app.handle(at(base, t), Event::Tick)).len();
    }
    // 10 s of re-sends at 4 Hz, then none.
    assert!((38..=41).contains(&sends), "{sends}");
}

#[test]
fn start_is_sent_once_and_stop_until_acknowledged() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    assert_eq!(
        commands(&app.handle(at(base, 0.1), key(KeyCode::Char('s')))),
        [OperatorCommand::START]
    );
    assert!(app.handle(at(base, 1.0), Event::Tick).is_empty());
    telem_at(&mut app, base, 1.1, telemetry(0));
    assert!(
        app.command.unwrap().acked_at.is_some(),
        "running = start took effect"
    );

    assert_eq!(
        commands(&app.handle(at(base, 2.0), key(KeyCode::Char('x')))),
        [OperatorCommand::STOP]
    );
    assert_eq!(
        commands(&app.handle(at(base, 2.3), Event::Tick)),
        [OperatorCommand::STOP]
    );
    let mut stopped = telemetry(1);
    stopped.state = Telemetry::STATE_STOPPED;
    stopped.stop_reasons = Telemetry::STOP_OPERATOR;
    telem_at(&mut app, base, 2.4, stopped);
    assert!(app.handle(at(base, 2.7), Event::Tick).is_empty());
}

#[test]
fn the_picker_lists_the_directory_in_natural_order_and_previews_the_cursor() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    let names: Vec<_> = app.picker.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["01.png", "2.png", "10.jpg", "broken.png"]);
    let first = app.picker.current().unwrap().as_ref().unwrap();
    assert_eq!((first.image.width, first.image.height), (32, 24));
    app.handle(at(base, 0.1), key(KeyCode::Char('6')));
    assert_eq!(app.view, View::Goals);
    app.handle(at(base, 0.2), key(KeyCode::End));
    let err = app.picker.current().unwrap().as_ref().unwrap_err();
    assert!(
        err.contains("broken.png") && err.contains("not a PNG or JPEG"),
        "{err}"
    );
    // A broken image is not sent, and the footer says why.
    assert!(app.handle(at(base, 0.3), key(KeyCode::Enter)).is_empty());
    assert!(app.notice().unwrap().text.contains("not sent"));
    app.handle(at(base, 0.4), key(KeyCode::Up));
    let jpeg = app.picker.current().unwrap().as_ref().unwrap();
    assert_eq!(jpeg.name, "10.jpg");
}

#[test]
fn a_confirmed_goal_is_sent_resent_until_the_bridge_reports_it() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 0.0), key(KeyCode::Char('6')));
    app.handle(at(base, 0.0), key(KeyCode::Down));
    let out = app.handle(at(base, 0.5), key(KeyCode::Enter));
    let sent = goal_names(&out);
    assert_eq!(sent, [(common::UTIME0, "2.png".to_owned())]);
    let Effect::Goal(g) = &out[0] else {
        unreachable!()
    };
    assert_eq!((g.image.width, g.image.height), (32, 24));
    assert_eq!(g.image.data.len(), 32 * 24 * 3);
    assert!(g.encode().is_ok());
    // Re-sent (same id) while the bridge reports another goal.
    assert!(app.handle(at(base, 1.0), Event::Tick).is_empty());
    assert_eq!(goal_names(&app.handle(at(base, 1.6), Event::Tick)), sent);
    let mut took = telemetry(0);
    took.goal_id = common::UTIME0;
    took.goal_name = "2.png".into();
    telem_at(&mut app, base, 1.7, took.clone());
    assert!(app.handle(at(base, 3.0), Event::Tick).is_empty());
    // The bridge restarted without a goal: sent again.
    let mut lost = took;
    lost.goal_id = -1;
    telem_at(&mut app, base, 4.0, lost);
    assert_eq!(goal_names(&app.handle(at(base, 4.1), Event::Tick)), sent);
}

#[test]
fn next_and_previous_goal_walk_the_directory() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    let step = |app: &mut App, c: char| {
        goal_names(&app.handle(at(base, 1.0), key(KeyCode::Char(c))))
            .into_iter()
            .map(|(_, n)| n)
            .collect::<Vec<_>>()
    };
    assert_eq!(step(&mut app, 'n'), ["01.png"]);
    assert_eq!(step(&mut app, 'n'), ["2.png"]);
    assert_eq!(step(&mut app, 'n'), ["10.jpg"]);
    assert_eq!(step(&mut app, 'p'), ["2.png"]);
    assert_eq!(step(&mut app, 'p'), ["01.png"]);
    assert!(step(&mut app, 'p').is_empty());
    assert!(app.notice().unwrap().text.contains("first goal"));
    // Each goal has a new id.
    let ids = app.goal.as_ref().unwrap().msg.goal_id;
    assert_eq!(ids, common::UTIME0 + 4);
}

#[test]
fn a_goal_larger_than_the_bridge_limit_is_scaled_and_fits() {
    let base = Instant::now();
    let mut s = settings();
    s.goal_bytes = 1500;
    let mut app = App::new(s, at(base, 0.0));
    let img = app.picker.current().unwrap().as_ref().unwrap().clone();
    assert!(img.scaled());
    let out = app.handle(at(base, 0.1), key(KeyCode::Char('n')));
    let Effect::Goal(g) = &out[0] else {
        panic!("{out:?}")
    };
    assert!(g.encode().unwrap().len() <= 1500);
}

#[test]
fn bridge_events_are_logged_once_as_the_window_slides() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    let mut t = telemetry(0);
    t.events = vec!["a".into(), "b".into()];
    telem_at(&mut app, base, 0.1, t.clone());
    telem_at(&mut app, base, 0.2, t.clone());
    t.events = vec!["b".into(), "c".into(), "d".into()];
    telem_at(&mut app, base, 0.3, t.clone());
    let bridge: Vec<_> = app
        .log
        .iter()
        .filter(|l| l.source == LogSource::Bridge)
        .map(|l| l.text.as_str())
        .collect();
    assert_eq!(bridge, ["a", "b", "c", "d"]);
}

#[test]
fn silence_is_no_telemetry_with_its_age() {
    let (mut app, base) = fed_app(30, 3.0);
    assert!(app.fresh().is_some());
    // 10 Hz, give or take the message at the window's edge.
    assert!(
        (10..=11).contains(&app.telemetry_rate()),
        "{}",
        app.telemetry_rate()
    );
    app.handle(at(base, 6.5), Event::Tick);
    assert!(app.fresh().is_none());
    assert!((app.telemetry_age().unwrap() - 3.5).abs() < 1e-9);
    let fresh = App::new(settings(), at(base, 0.0));
    assert!(fresh.latest.is_none() && fresh.telemetry_age().is_none());
}

#[test]
fn quit_asks_first_and_the_estop_still_works_meanwhile() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 0.1), key(KeyCode::Char('q')));
    assert!(app.confirm_quit && !app.quit);
    let out = app.handle(at(base, 0.2), key(KeyCode::Char(' ')));
    assert_eq!(commands(&out), [OperatorCommand::ESTOP]);
    assert!(!app.confirm_quit, "the e-stop closes the question");
    app.handle(at(base, 0.3), key(KeyCode::Char('q')));
    app.handle(at(base, 0.4), key(KeyCode::Char('n')));
    assert!(!app.confirm_quit && !app.quit, "any other key stays");
    app.handle(at(base, 0.5), key(KeyCode::Char('q')));
    app.handle(at(base, 0.6), key(KeyCode::Char('y')));
    assert!(app.quit);
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 0.1), Event::Signal);
    assert!(app.quit);
}

#[test]
fn malformed_packets_and_link_errors_are_counted_and_shown() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 0.1), Event::Malformed("fingerprint".into()));
    app.handle(at(base, 0.2), Event::LinkError("cannot open LCM".into()));
    assert_eq!(app.malformed, 1);
    assert_eq!(app.link_error.as_deref(), Some("cannot open LCM"));
}

#[test]
fn without_a_goal_directory_the_picker_says_so() {
    let base = Instant::now();
    let mut s = settings();
    s.goal_dir = None;
    let mut app = App::new(s, at(base, 0.0));
    assert!(app.picker.error.as_deref().unwrap().contains("--goal-dir"));
    assert!(
        app.handle(at(base, 0.1), key(KeyCode::Char('n')))
            .is_empty()
    );
    let mut s = settings();
    s.goal_dir = Some("/nonexistent/goals".into());
    let app = App::new(s, at(base, 0.0));
    assert!(
        app.picker
            .error
            .as_deref()
            .unwrap()
            .contains("/nonexistent/goals")
    );
}

#[test]
fn the_log_scrolls_back_and_holds_its_place_as_lines_arrive() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    let mut t = telemetry(0);
    t.events = (0..30).map(|i| format!("event {i}")).collect();
    telem_at(&mut app, base, 0.1, t.clone());
    let n = app.log.len();
    app.handle(at(base, 0.2), key(KeyCode::Char('5')));
    assert_eq!(app.view, View::Log);
    app.handle(at(base, 0.3), key(KeyCode::PageUp));
    assert_eq!(app.log_scroll, 10);
    app.handle(at(base, 0.4), key(KeyCode::Down));
    assert_eq!(app.log_scroll, 9);
    // New lines while scrolled back: the same lines stay on screen.
    t.events.push("event 30".into());
    telem_at(&mut app, base, 0.5, t.clone());
    assert_eq!(app.log.len(), n + 1);
    assert_eq!(app.log_scroll, 10);
    app.handle(at(base, 0.6), key(KeyCode::Home));
    assert_eq!(app.log_scroll, app.log.len() - 1);
    app.handle(at(base, 0.7), key(KeyCode::PageUp));
    assert_eq!(
        app.log_scroll,
        app.log.len() - 1,
        "no further than the oldest"
    );
    app.handle(at(base, 0.8), key(KeyCode::End));
    assert_eq!(app.log_scroll, 0, "following the newest again");
}

/// A route directory in a fresh temporary folder: `lab` (5 nodes of 32 x 24, each one
/// grey level), `hall` (3 nodes), `broken` (0.png and 2.png) and `empty` (no node).
fn route_root(tag: &str) -> std::path::PathBuf {
    use semgeonav_bridge::route::{Route, RouteMeta};
    use semgeonav_core::image::RgbImage;
    let root = std::env::temp_dir().join(format!(
        "semgeonav-console-routes-{tag}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&root);
    let node = |v: u8| RgbImage {
        width: 32,
        height: 24,
        data: vec![v; 32 * 24 * 3],
    };
    let meta = RouteMeta {
        spacing_m: Some(0.5),
        ..RouteMeta::default()
    };
    Route::write(
        &root.join("lab"),
        &(0..5).map(|k| node(k * 40)).collect::<Vec<_>>(),
        &meta,
    )
    .unwrap();
    Route::write(
        &root.join("hall"),
        &(0..3).map(|k| node(k * 80)).collect::<Vec<_>>(),
        &meta,
    )
    .unwrap();
    Route::write(&root.join("broken"), &[node(1), node(2), node(3)], &meta).unwrap();
    std::fs::remove_file(root.join("broken/1.png")).unwrap();
    std::fs::create_dir_all(root.join("empty")).unwrap();
    root
}

#[test]
fn the_route_picker_sends_the_route_and_its_destination_node_until_the_bridge_follows_it() {
    let base = Instant::now();
    let root = route_root("send");
    let mut app = App::new(
        semgeonav_console::app::Settings {
            route_dir: Some(root.clone()),
            ..settings()
        },
        at(base, 0.0),
    );
    app.handle(at(base, 0.0), key(KeyCode::Char('7')));
    assert_eq!(app.view, View::Routes);
    // Directories with a node 0, sorted; `empty` is not a route.
    assert_eq!(app.routes.names, ["broken", "hall", "lab"]);
    // The broken route is refused with the loader's message, and nothing is sent.
    let Some(Err(why)) = app.routes.current() else {
        panic!("{:?}", app.routes.preview)
    };
    assert!(why.contains("1.png is missing"), "{why}");
    assert!(goal_names(&app.handle(at(base, 0.1), key(KeyCode::Enter))).is_empty());
    // `lab`: the node cursor starts on the last node and stays on the route.
    app.handle(at(base, 0.2), key(KeyCode::Down));
    app.handle(at(base, 0.2), key(KeyCode::Down));
    let Some(Ok(lab)) = app.routes.current() else {
        panic!("{:?}", app.routes.preview)
    };
    assert_eq!((lab.name.as_str(), lab.nodes.len()), ("lab", 5));
    assert_eq!(lab.spacing_m, Some(0.5));
    assert_eq!(app.routes.node, 4);
    app.handle(at(base, 0.2), key(KeyCode::Right));
    assert_eq!(app.routes.node, 4);
    app.handle(at(base, 0.2), key(KeyCode::Home));
    assert_eq!(app.routes.node, 0);
    app.handle(at(base, 0.2), key(KeyCode::Right));
    app.handle(at(base, 0.2), key(KeyCode::Right));
    assert_eq!(app.routes.node, 2);
    let out = app.handle(at(base, 0.5), key(KeyCode::Enter));
    let sent = goal_names(&out);
    assert_eq!(sent, [(common::UTIME0, "route lab to node 2".to_owned())]);
    let Effect::Goal(g) = &out[0] else {
        unreachable!()
    };
    assert_eq!((g.route.as_str(), g.destination), ("lab", 2));
    assert_eq!(
        (g.image.width, g.image.height, g.image.data.len()),
        (0, 0, 0)
    );
    assert!(g.encode().is_ok());
    // The sent goal's preview is the destination node.
    let preview = &app.goal.as_ref().unwrap().image;
    assert_eq!(preview.image.data[0], 80);
    // Re-sent until telemetry shows the bridge took it.
    assert_eq!(goal_names(&app.handle(at(base, 1.6), Event::Tick)), sent);
    let mut took = telemetry(0);
    took.goal_id = common::UTIME0;
    took.route_name = "lab".into();
    telem_at(&mut app, base, 1.7, took);
    assert!(app.handle(at(base, 3.0), Event::Tick).is_empty());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn without_a_route_directory_the_route_picker_says_so_and_sends_nothing() {
    let base = Instant::now();
    let missing = std::env::temp_dir().join(format!("semgeonav-no-routes-{}", std::process::id()));
    let mut app = App::new(
        semgeonav_console::app::Settings {
            route_dir: Some(missing),
            ..settings()
        },
        at(base, 0.0),
    );
    app.handle(at(base, 0.0), key(KeyCode::Char('7')));
    assert!(app.routes.names.is_empty());
    assert!(
        app.routes
            .error
            .as_deref()
            .unwrap_or("")
            .contains("semgeonav-no-routes")
    );
    assert!(goal_names(&app.handle(at(base, 0.1), key(KeyCode::Enter))).is_empty());
    let mut app = App::new(settings(), at(base, 0.0));
    assert_eq!(
        app.routes.error.as_deref(),
        Some("no route directory (--route-dir DIR)")
    );
    app.handle(at(base, 0.0), key(KeyCode::Char('7')));
    assert!(goal_names(&app.handle(at(base, 0.1), key(KeyCode::Enter))).is_empty());
}

#[test]
fn shift_r_in_the_routes_view_starts_a_recording_and_stops_the_one_the_bridge_reports() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    // Not in the other views.
    assert!(
        app.handle(at(base, 0.0), key(KeyCode::Char('R')))
            .is_empty()
    );
    app.handle(at(base, 0.0), key(KeyCode::Char('7')));
    let out = app.handle(at(base, 0.1), key(KeyCode::Char('R')));
    let [Effect::Operator(start)] = out.as_slice() else {
        panic!("{out:?}")
    };
    assert_eq!(start.command, OperatorCommand::RECORD_START);
    // UTIME0 + 0.1 s is 2023-11-14 22:13:20 UTC.
    assert_eq!(start.route, "route-20231114-221320");
    assert_eq!(start.spacing_m, 0.5);
    assert!(start.encode().is_ok());
    // The bridge reports the recording: R stops it.
    let mut t = telemetry(0);
    t.recording = start.route.clone();
    t.recorded_nodes = 3;
    telem_at(&mut app, base, 0.5, t);
    let out = app.handle(at(base, 0.6), key(KeyCode::Char('R')));
    let [Effect::Operator(stop)] = out.as_slice() else {
        panic!("{out:?}")
    };
    assert_eq!(
        (stop.command, stop.route.as_str()),
        (OperatorCommand::RECORD_STOP, "")
    );
}
