//! `semgeonav-console`: the operator console, in a terminal (over SSH) on the robot's
//! computer.
//!
//! ```text
//! semgeonav-console [--config FILE] [--lcm-url URL] [--goal-dir DIR] [--route-dir DIR]
//!                   [--source NAME] [--operator-key FILE]
//! ```
//!
//! From the bridge's configuration file (`--config`, default: the bridge's defaults) it
//! uses `lcm.url` (overridden by `--lcm-url`; must be `udpm://`, since `memq://` only
//! reaches the same process), `lcm.channels.telemetry`, `lcm.channels.goal`,
//! `lcm.channels.operator` and `lcm.limits.goal_bytes`. `--goal-dir` is the directory the
//! goal picker browses; `--route-dir` the routes the route picker lists (default the
//! configuration's `semantic.route_root`, where the bridge looks up the route a goal names); `--source` the name operator commands carry (default
//! `console@<hostname>`). START and goals are signed with the operator key
//! (`--operator-key`, default the configuration's `operator.key_file`); without a readable
//! key the console still shows telemetry and sends STOP and E-STOP, which the bridge obeys
//! from anyone, and says that START and goals will be refused.
//!
//! The terminal is restored on exit, on SIGTERM / SIGHUP / SIGINT and on a panic.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use ratatui::DefaultTerminal;
use semgeonav_bridge::config::BridgeConfig;
use semgeonav_bridge::safety::auth::{OperatorKey, Signer};
use semgeonav_bridge::transport::lcm::{LcmBus, set_provider_url};
use semgeonav_console::app::{App, Clock, Event, Settings};
use semgeonav_console::link::{self, Outbox};
use semgeonav_console::theme::Palette;

/// Tick period: ages on screen, re-sends of unacknowledged stops and goals.
const TICK: Duration = Duration::from_millis(250);
/// Events applied at most between two redraws.
const BATCH: usize = 256;

/// SemGeoNav operator console.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// The bridge's configuration file (its LCM URL, channels and goal size limit are used).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// LCM provider URL (overrides the configuration's `lcm.url`), e.g.
    /// `udpm://239.255.76.67:7667?ttl=0`.
    #[arg(long, value_name = "URL")]
    lcm_url: Option<String>,
    /// Directory of goal images (PNG, JPEG) for the goal picker.
    #[arg(long, value_name = "DIR")]
    goal_dir: Option<PathBuf>,
    /// Directory of routes (one directory of node images each) for the route picker
    /// (default: the configuration's `semantic.route_root`; the bridge follows a picked route
    /// from its own `semantic.route_root`, so both must be the same folder).
    #[arg(long, value_name = "DIR")]
    route_dir: Option<PathBuf>,
    /// Name put in operator commands (default: console@<hostname>).
    #[arg(long, value_name = "NAME")]
    source: Option<String>,
    /// The operator key that signs START and goals (default: the configuration's
    /// `operator.key_file`, /etc/semgeonav/operator.key).
    #[arg(long, value_name = "FILE")]
    operator_key: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("semgeonav-console: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Makes liblcm use `url` in this process.
#[allow(unsafe_code)]
fn set_lcm_url(url: &str) {
    // SAFETY: called from `main`'s thread before the bus, the input, tick or sender threads
    // are started, so no thread can read the environment concurrently.
    unsafe { set_provider_url(url) };
}

fn clock() -> Clock {
    Clock {
        now: Instant::now(),
        utime: semgeonav_bridge::process::clock::utime_now(),
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_owned())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

fn run(cli: Cli) -> Result<()> {
    let cfg = match &cli.config {
        Some(path) => BridgeConfig::load(path)?,
        None => BridgeConfig::default(),
    };
    let url = cli.lcm_url.clone().unwrap_or_else(|| cfg.lcm.url.clone());
    if !url.starts_with("udpm://") {
        bail!(
            "LCM URL {url:?}: the console needs a udpm:// provider (memq:// reaches only the \
             process that opens it)"
        );
    }
    if let Some(dir) = &cli.goal_dir
        && !dir.is_dir()
    {
        bail!("--goal-dir {}: not a directory", dir.display());
    }
    set_lcm_url(&url);

    let signal = Arc::new(AtomicBool::new(false));
    for sig in [
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
        signal_hook::consts::SIGINT,
    ] {
        signal_hook::flag::register(sig, Arc::clone(&signal))
            .with_context(|| format!("cannot handle signal {sig}"))?;
    }

    let (tx, rx) = mpsc::channel::<Event>();
    let key_file = cli
        .operator_key
        .clone()
        .unwrap_or_else(|| cfg.operator.key_file.clone());
    let signer = match OperatorKey::load(&key_file) {
        Ok(key) => Some(Signer::new(key)),
        Err(e) => {
            let _ = tx.send(Event::LinkError(format!(
                "{}: START and goals will be refused by the bridge (STOP and E-STOP work)",
                semgeonav_core::error::chain(&e)
            )));
            None
        }
    };
    let channels = cfg.lcm.channels.clone();
    let subscription = link::telemetry_subscription(&channels.telemetry, tx.clone());
    let (bus, outbox) = match LcmBus::start(Some(&url), vec![subscription]) {
        Ok(bus) => {
            let (outbox, _sender) = Outbox::start(bus.publisher(), &channels, signer, tx.clone())?;
            (Some(bus), Some(outbox))
        }
        Err(e) => {
            let _ = tx.send(Event::LinkError(e.to_string()));
            (None, None)
        }
    };
    let settings = Settings {
        goal_bytes: cfg.lcm.limits.goal_bytes,
        goal_side: cfg.lcm.limits.image_side,
        source: cli
            .source
            .clone()
            .unwrap_or_else(|| format!("console@{}", hostname())),
        url,
        goal_dir: cli.goal_dir.clone(),
        route_dir: Some(
            cli.route_dir
                .clone()
                .unwrap_or_else(|| cfg.semantic.route_root.clone()),
        ),
        palette: Palette::from_colorterm(std::env::var("COLORTERM").ok().as_deref()),
        ..Settings::default()
    };
    let mut app = App::new(settings, clock());

    let stop_input = Arc::new(AtomicBool::new(false));
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    let started = link::spawn_input(tx.clone(), Arc::clone(&stop_input))
        .and_then(|_| link::spawn_tick(tx.clone(), TICK, signal));
    drop(tx);
    let result = match started {
        Ok(_) => event_loop(&mut terminal, &mut app, &rx, outbox.as_ref()),
        Err(e) => Err(e.into()),
    };
    stop_input.store(true, Ordering::SeqCst);
    ratatui::restore();
    drop(outbox);
    if let Some(bus) = bus {
        bus.shutdown();
    }
    result
}

fn event_loop(
    terminal: &mut DefaultTerminal,
    app: &mut App,
    rx: &Receiver<Event>,
    outbox: Option<&Outbox>,
) -> Result<()> {
    loop {
        terminal
            .draw(|frame| frame.render_widget(&*app, frame.area()))
            .context("drawing the screen")?;
        let Ok(first) = rx.recv() else {
            return Ok(());
        };
        let mut events = vec![first];
        while events.len() < BATCH {
            match rx.try_recv() {
                Ok(e) => events.push(e),
                Err(_) => break,
            }
        }
        for event in events {
            for effect in app.handle(clock(), event) {
                let sent = outbox.is_some_and(|o| o.send(effect));
                if !sent {
                    app.handle(
                        clock(),
                        Event::LinkError("not connected to LCM: nothing can be sent".into()),
                    );
                }
            }
        }
        if app.quit {
            return Ok(());
        }
    }
}
