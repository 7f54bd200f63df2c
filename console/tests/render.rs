//! Rendering to ratatui's `TestBackend`: a snapshot of every view at 80x24, of the alarms
//! and overlays, and of the smallest and a large terminal. Snapshots live in
//! `tests/snapshots/`; the fixtures are deterministic (fixed clock, fixed telemetry, the
//! checked-in goal images).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::time::Instant;

use common::{at, fed_app, settings, telemetry};
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use semgeonav_bridge::msgs::Telemetry;
use semgeonav_console::action::{Action, View};
use semgeonav_console::app::{App, Event};
use semgeonav_console::theme;

fn draw(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut terminal = Terminal::new(TestBackend::new(w, h)).unwrap();
    terminal.draw(|f| f.render_widget(app, f.area())).unwrap();
    terminal
}

fn text(buf: &Buffer) -> String {
    let w = usize::from(buf.area.width);
    buf.content
        .chunks(w)
        .map(|row| row.iter().map(|c| c.symbol()).collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}

fn shown(app: &App, w: u16, h: u16) -> String {
    text(draw(app, w, h).backend().buffer())
}

/// A console running for 6 s with 60 telemetry messages, showing `view`.
fn running(view: View) -> (App, Instant) {
    let (mut app, base) = fed_app(60, 6.0);
    app.apply(at(base, 6.0), Action::Show(view));
    (app, base)
}

fn key(c: KeyCode) -> Event {
    Event::Key(KeyEvent::new(c, KeyModifiers::NONE))
}

#[test]
fn status_view() {
    let (app, _) = running(View::Status);
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn risk_view() {
    let (app, _) = running(View::Risk);
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn candidates_view() {
    let (app, _) = running(View::Candidates);
    let terminal = draw(&app, 80, 24);
    let buf = terminal.backend().buffer();
    insta::assert_snapshot!(text(buf));
    // The selected candidate's row is highlighted (row 2 of the table body, below the
    // header line, the tabs, the block border and the column header).
    let row = (0..24u16)
        .find(|&y| (0..52u16).any(|x| buf[(x, y)].symbol() == ">"))
        .unwrap();
    assert_eq!(buf[(3, row)].style().bg, theme::SELECTED.bg);
}

#[test]
fn candidates_view_large() {
    let (app, _) = running(View::Candidates);
    insta::assert_snapshot!(shown(&app, 120, 40));
}

#[test]
fn command_view() {
    let (app, _) = running(View::Command);
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn log_view() {
    let (mut app, base) = running(View::Log);
    app.apply(at(base, 6.1), Action::Stop);
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn goals_view() {
    let (mut app, base) = running(View::Goals);
    app.handle(at(base, 6.1), key(KeyCode::Char('n')));
    app.handle(at(base, 6.2), key(KeyCode::Down));
    let terminal = draw(&app, 80, 24);
    let buf = terminal.backend().buffer();
    insta::assert_snapshot!(text(buf));
    // The preview is in colour: 2.png's top-left pixel is (0, 0, 128), its bottom-right
    // (248, 230, 128).
    let cells: Vec<_> = buf
        .content
        .iter()
        .filter(|c| c.symbol() == "\u{2580}")
        .collect();
    assert!(cells.len() > 100, "{}", cells.len());
    assert!(
        matches!(cells[0].fg, ratatui::style::Color::Rgb(r, _, 128) if r < 20),
        "{:?}",
        cells[0].fg
    );
    let last = cells[cells.len() - 1];
    assert!(
        matches!(last.bg, ratatui::style::Color::Rgb(r, g, 128) if r > 220 && g > 200),
        "{:?}",
        last.bg
    );
}

#[test]
fn goals_view_broken_image() {
    let (mut app, base) = running(View::Goals);
    app.handle(at(base, 6.1), key(KeyCode::End));
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn no_telemetry_yet() {
    let base = Instant::now();
    let mut app = App::new(settings(), at(base, 0.0));
    app.handle(at(base, 2.5), Event::Tick);
    let s = shown(&app, 80, 24);
    assert!(s.contains("NO TELEMETRY YET (2.50 S SINCE START)"), "{s}");
    insta::assert_snapshot!(s);
}

#[test]
fn bridge_went_silent() {
    let (mut app, base) = running(View::Status);
    app.handle(at(base, 9.25), Event::Tick);
    let s = shown(&app, 80, 24);
    assert!(s.contains("NO TELEMETRY FOR 3.25 S"), "{s}");
    insta::assert_snapshot!(s);
}

#[test]
fn estop_pending_then_acknowledged() {
    let (mut app, base) = running(View::Status);
    app.handle(at(base, 6.0), key(KeyCode::Char(' ')));
    app.handle(at(base, 6.3), Event::Tick);
    let terminal = draw(&app, 80, 24);
    let buf = terminal.backend().buffer();
    let pending = text(buf);
    assert!(pending.contains("E-STOP SENT 0.30 s ago (2x)"), "{pending}");
    assert_eq!(buf[(2, 1)].style().bg, theme::ALARM.bg, "red banner");
    insta::assert_snapshot!("estop_pending", pending);

    let mut stopped = telemetry(60);
    stopped.state = Telemetry::STATE_ESTOP;
    stopped.stop_reasons = Telemetry::STOP_ESTOP;
    stopped.latched_reasons = Telemetry::STOP_ESTOP;
    stopped.v = 0.0;
    stopped.w = 0.0;
    let c = at(base, 6.4);
    app.handle(c, Event::Telemetry(Box::new(stopped), c.now));
    let acked = shown(&app, 80, 24);
    assert!(
        acked.contains("E-STOP ACKNOWLEDGED by the bridge after 400 ms"),
        "{acked}"
    );
    insta::assert_snapshot!("estop_acknowledged", acked);
}

#[test]
fn emergency_and_suppression_at_a_glance() {
    let (mut app, base) = running(View::Risk);
    let mut t = telemetry(60);
    t.emergency = true;
    t.ttc_s = 0.6;
    t.center_m = 0.35;
    t.suppress_right = true;
    let c = at(base, 6.1);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn help_overlay() {
    let (mut app, base) = running(View::Status);
    app.handle(at(base, 6.0), key(KeyCode::Char('?')));
    insta::assert_snapshot!(shown(&app, 80, 24));
}

#[test]
fn quit_confirmation() {
    let (mut app, base) = running(View::Status);
    app.handle(at(base, 6.0), key(KeyCode::Char('q')));
    let s = shown(&app, 80, 24);
    assert!(s.contains("keeps running"), "{s}");
    insta::assert_snapshot!(s);
}

#[test]
fn small_terminal_keeps_state_and_estop() {
    let (app, _) = running(View::Candidates);
    let s = shown(&app, 40, 10);
    assert!(s.contains("RUNNING") && s.contains("SPACE e-stop"), "{s}");
    insta::assert_snapshot!(s);
    // Nothing breaks however small.
    for (w, h) in [(1, 1), (10, 3), (59, 15), (60, 16), (80, 5)] {
        for view in View::ALL {
            let (mut app, base) = running(view);
            app.handle(at(base, 6.0), key(KeyCode::Char('?')));
            draw(&app, w, h);
        }
    }
}

#[test]
fn every_view_renders_without_telemetry() {
    let base = Instant::now();
    for view in View::ALL {
        let mut app = App::new(settings(), at(base, 0.0));
        app.apply(at(base, 1.0), Action::Show(view));
        let s = shown(&app, 80, 24);
        assert!(s.contains("NO TELEMETRY YET"), "{view:?}: {s}");
    }
}

#[test]
fn a_bridge_without_the_link_stream_shows_the_link_from_its_stop_bit() {
    let (mut app, base) = fed_app(0, 0.0);
    let mut t = telemetry(1);
    t.streams.retain(|s| s.name != "robot_link");
    t.stop_reasons = Telemetry::STOP_ROBOT_LINK;
    let c = at(base, 0.1);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    let screen = shown(&app, 80, 24);
    let row = screen
        .lines()
        .find(|l| l.contains("││robot link"))
        .unwrap_or_else(|| panic!("{screen}"));
    assert!(row.contains("LOST"), "{row}");
}

#[test]
fn a_scrolled_log_shows_older_lines_and_says_so() {
    let (mut app, base) = running(View::Log);
    let newest = shown(&app, 80, 24);
    for _ in 0..2 {
        app.handle(at(base, 6.1), key(KeyCode::Up));
    }
    let back = shown(&app, 80, 24);
    assert!(back.contains("2 lines back (End: newest)"), "{back}");
    assert_ne!(back, newest);
    let last_newest = newest
        .lines()
        .rev()
        .find(|l| l.contains("bridge") || l.contains("console"));
    let last_back = back
        .lines()
        .rev()
        .find(|l| l.contains("bridge") || l.contains("console"));
    assert_ne!(last_newest, last_back, "the newest lines are off screen");
}

#[test]
fn routes_view_shows_the_nodes_the_window_and_goal_reached() {
    use semgeonav_bridge::route::{Route, RouteMeta};
    use semgeonav_core::image::RgbImage;
    let root = std::env::temp_dir().join(format!("semgeonav-render-routes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let nodes: Vec<RgbImage> = (0..12u8)
        .map(|k| RgbImage {
            width: 32,
            height: 24,
            data: (0..32 * 24)
                .flat_map(|_| [k * 20, 100, 200 - k * 10])
                .collect(),
        })
        .collect();
    let meta = RouteMeta {
        spacing_m: Some(0.5),
        ..RouteMeta::default()
    };
    Route::write(&root.join("corridor"), &nodes, &meta).unwrap();
    let base = Instant::now();
    let mut app = App::new(
        semgeonav_console::app::Settings {
            route_dir: Some(root.clone()),
            ..settings()
        },
        at(base, 0.0),
    );
    app.apply(at(base, 0.0), Action::Show(View::Routes));
    let mut t = telemetry(0);
    t.route_name = "corridor".into();
    t.route_nodes = 12;
    t.route_destination = 11;
    t.route_closest = 9;
    t.route_subgoal = 10;
    t.window_first = 5;
    t.window_distances = vec![9.0, 7.5, 5.25, 3.0, 1.5, 2.0, 4.0];
    t.goal_name = "route corridor to node 11".into();
    let c = at(base, 0.1);
    app.handle(c, Event::Telemetry(Box::new(t.clone()), c.now));
    let terminal = draw(&app, 100, 30);
    let buf = terminal.backend().buffer();
    let s = text(buf);
    for want in [
        "7 Routes",
        "corridor: 12 nodes of 32x24, a node every 0.50 m",
        "destination node 11",
        "closest 9",
        "subgoal 10",
        "destination 11",
        "9:1.5",
        "route corridor node 9/11",
        " 11 D",
        "  9 C",
        " 10 S",
    ] {
        assert!(s.contains(want), "{want:?} not in\n{s}");
    }
    assert!(!s.contains("GOAL REACHED"), "{s}");
    // Thumbnails in colour: node 11 is (220, 100, 90).
    assert!(
        buf.content
            .iter()
            .any(|c| c.symbol() == "\u{2580}" && c.fg == ratatui::style::Color::Rgb(220, 100, 90)),
        "{s}"
    );
    // Goal reached: said in the banner and in the route panel.
    t.latched_reasons = Telemetry::STOP_GOAL_REACHED;
    t.stop_reasons = Telemetry::STOP_GOAL_REACHED;
    t.state = Telemetry::STATE_STOPPED;
    let c = at(base, 0.2);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    let s = shown(&app, 100, 30);
    assert_eq!(s.matches("GOAL REACHED").count(), 2, "{s}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_robot_that_hears_nothing_is_never_shown_running() {
    let (mut app, base) = fed_app(0, 0.0);
    let mut t = telemetry(1);
    // Even a state byte that says running: the link says nobody listens.
    t.link_state = Telemetry::LINK_NOT_DELIVERING;
    t.link_detail = "no sport service reads unitree_api::msg::dds_::Request_ on \
                     rt/api/sport/request (1 announces unitree_api::msg::Request_)"
        .into();
    let c = at(base, 0.1);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    let screen = shown(&app, 120, 30);
    assert!(!screen.contains("RUNNING"), "{screen}");
    assert!(screen.contains("NOT DELIVERING"), "{screen}");
    assert!(screen.contains("ROBOT NOT LISTENING"), "{screen}");
    assert!(screen.contains("unitree_api::msg::Request_"), "{screen}");
}

#[test]
fn a_depth_check_switched_off_is_in_the_banner() {
    let (mut app, base) = fed_app(0, 0.0);
    let mut t = telemetry(1);
    let c = at(base, 0.1);
    app.handle(c, Event::Telemetry(Box::new(t.clone()), c.now));
    assert!(!shown(&app, 100, 24).contains("DEPTH CHECK OFF"));
    t.seq += 1;
    t.checks_off = Telemetry::CHECK_DEPTH;
    let c = at(base, 0.2);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    let screen = shown(&app, 100, 24);
    assert!(screen.contains("DEPTH CHECK OFF"), "{screen}");
}

#[test]
fn an_lcm_link_is_said_to_be_unconfirmed() {
    let (mut app, base) = fed_app(0, 0.0);
    let mut t = telemetry(1);
    t.link_state = Telemetry::LINK_UNCONFIRMED;
    let c = at(base, 0.1);
    app.handle(c, Event::Telemetry(Box::new(t), c.now));
    let screen = shown(&app, 80, 24);
    assert!(screen.contains("unconfirmed (LCM)"), "{screen}");
}
