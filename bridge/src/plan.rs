//! `semgeonav-hil plan`: the geometric planner on a depth PNG and candidate trajectories.
//!
//! ```text
//! semgeonav-hil plan --depth FILE.png [--prev-depth FILE.png --dt SECONDS]
//!     --candidates FILE.json [--intrinsics fx,fy,cx,cy] [--config FILE.toml]
//!     [--mode MODE] [--goal-direction x,y] [--json]
//! ```
//!
//! Depth: 16-bit grayscale PNG in millimetres (0 = invalid), the size of the configured
//! camera (`[camera.intrinsics]`, default 640x480). Candidates: a JSON array of N arrays of
//! M `[x, y]` pairs, metres, robot frame (x forward, y left). With `--prev-depth` and `--dt`
//! the previous frame seeds the TTC estimator, so the output has a time to contact.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::{Value, json};

use semgeonav_core::geometry::{DepthFrame, Intrinsics};
use semgeonav_core::planner::{PlanOutput, Planner, Trajectory, validate_candidates};
use semgeonav_core::{Config, Mode, Vec2};

/// Arguments of `plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Depth image: 16-bit grayscale PNG, millimetres.
    #[arg(long, value_name = "FILE.png")]
    depth: PathBuf,
    /// Previous depth image, for TTC.
    #[arg(long, value_name = "FILE.png", requires = "dt")]
    prev_depth: Option<PathBuf>,
    /// Seconds between the previous and the current depth image (at most ttc.max_dt_s).
    #[arg(long, value_name = "SECONDS", requires = "prev_depth")]
    dt: Option<f64>,
    /// Candidate trajectories: JSON array of N arrays of M [x, y] pairs, metres.
    #[arg(long, value_name = "FILE.json")]
    candidates: PathBuf,
    /// Camera intrinsics fx,fy,cx,cy in pixels (default: the configured camera).
    #[arg(long, value_name = "fx,fy,cx,cy")]
    intrinsics: Option<String>,
    /// Planner configuration (TOML); missing keys take their defaults.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Planner mode: full, gradient, ttc, apf or raw (overrides the configuration).
    #[arg(long, value_parser = crate::cli::mode_parser())]
    mode: Option<Mode>,
    /// Goal direction x,y in the robot frame (default: the candidates' consensus).
    #[arg(long, value_name = "x,y")]
    goal_direction: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Most candidates accepted (N).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=4096))]
    max_candidates: u32,
    /// Most waypoints per candidate accepted (M).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=4096))]
    max_waypoints: u32,
}

/// Largest candidates file read, bytes (64 x 64 pairs of numbers take well under 1 MiB).
pub const MAX_CANDIDATES_FILE_BYTES: u64 = 16 << 20;

fn parse_floats<const N: usize>(text: &str, what: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!("{what} needs {N} comma-separated numbers, got `{text}`");
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f64 = p
            .parse()
            .with_context(|| format!("{what}: `{p}` is not a number"))?;
        if !v.is_finite() {
            bail!("{what}: `{p}` is not finite");
        }
        *o = v;
    }
    Ok(out)
}

/// Reads a 16-bit grayscale PNG as millimetres (at most [`crate::convert::SIZE_LIMIT`]); returns
/// (width, height, pixels).
pub fn read_depth_png(path: &Path) -> Result<(u32, u32, Vec<u16>)> {
    let depth = crate::png_io::read_png_grey16(path, crate::convert::SIZE_LIMIT)?;
    Ok((depth.width, depth.height, depth.data))
}

fn load_frame(path: &Path, intr: &Intrinsics, cfg: &Config, stamp_s: f64) -> Result<DepthFrame> {
    let (w, h, pixels) = read_depth_png(path)?;
    if (w, h) != (intr.width, intr.height) {
        bail!(
            "{}: image is {w}x{h} but the intrinsics are for {}x{} (set [camera.intrinsics] \
             width/height in the configuration)",
            path.display(),
            intr.width,
            intr.height
        );
    }
    DepthFrame::new(pixels, *intr, cfg.camera.mount, stamp_s)
        .with_context(|| format!("{}", path.display()))
}

/// Reads candidates: a JSON array of N arrays of M [x, y] pairs, at most `max_candidates`
/// of at most `max_waypoints` each, from a file of at most [`MAX_CANDIDATES_FILE_BYTES`].
pub fn read_candidates(
    path: &Path,
    max_candidates: usize,
    max_waypoints: usize,
) -> Result<Vec<Trajectory>> {
    let size = fs::metadata(path)
        .with_context(|| format!("cannot read {}", path.display()))?
        .len();
    if size > MAX_CANDIDATES_FILE_BYTES {
        bail!(
            "{}: {size} bytes of candidates, the limit is {MAX_CANDIDATES_FILE_BYTES}",
            path.display()
        );
    }
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let raw: Vec<Vec<[f64; 2]>> = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: malformed candidates (expected [[[x, y], ...], ...])",
            path.display()
        )
    })?;
    if raw.len() > max_candidates {
        bail!(
            "{}: {} candidates, at most {max_candidates} (--max-candidates)",
            path.display(),
            raw.len()
        );
    }
    if let Some(long) = raw.iter().map(Vec::len).find(|&m| m > max_waypoints) {
        bail!(
            "{}: a candidate of {long} waypoints, at most {max_waypoints} (--max-waypoints)",
            path.display()
        );
    }
    let cands: Vec<Trajectory> = raw
        .into_iter()
        .map(|c| c.into_iter().map(|[x, y]| Vec2::new(x, y)).collect())
        .collect();
    validate_candidates(&cands).with_context(|| format!("{}", path.display()))?;
    Ok(cands)
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn points(t: &[Vec2]) -> Value {
    Value::Array(t.iter().map(|p| json!([p.x, p.y])).collect())
}

/// The `--json` document.
pub fn to_json(out: &PlanOutput) -> Value {
    let r = &out.risk;
    json!({
        "mode": out.mode.name(),
        "command": { "v": out.command.v, "w": out.command.w },
        "risk": {
            "ttc_s": r.ttc_s,
            "approach_speed_mps": r.approach_speed_mps,
            "center_m": r.depths.center,
            "left_m": r.depths.left,
            "right_m": r.depths.right,
            "emergency": r.emergency,
            "ttc_triggered": r.ttc_triggered,
            "distance_triggered": r.distance_triggered,
            "suppress_left": r.suppress_left,
            "suppress_right": r.suppress_right,
        },
        "emergency_applied": out.emergency,
        "candidates": out.candidates.iter().map(|c| json!({
            "index": c.index,
            "cost": finite_or_null(c.cost.total),
            "initial_cost": finite_or_null(c.initial_cost),
            "collision": c.cost.collision,
            "smoothness": c.cost.smoothness,
            "deviation": c.cost.deviation,
            "progress": c.cost.progress,
            "clearance": c.cost.clearance,
            "min_clearance_m": finite_or_null(c.cost.min_clearance_m),
            "iterations": c.iterations,
            "refined": points(&c.refined),
        })).collect::<Vec<_>>(),
        "selected": out.selected,
        "trajectory": points(&out.trajectory),
        "waypoint": [out.waypoint.x, out.waypoint.y],
        "smoothed_waypoint": [out.smoothed_waypoint.x, out.smoothed_waypoint.y],
        "goal_direction": [out.goal_direction.x, out.goal_direction.y],
        "obstacle_points": out.obstacle_points,
    })
}

fn opt_m(v: Option<f64>) -> String {
    v.map_or_else(|| "--".to_string(), |z| format!("{z:.2}"))
}

/// The readable table.
pub fn to_table(out: &PlanOutput) -> String {
    use std::fmt::Write;
    let r = &out.risk;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "mode {}  obstacle points {}  emergency {}",
        out.mode,
        out.obstacle_points,
        if out.emergency { "YES" } else { "no" }
    );
    let _ = writeln!(
        s,
        "risk: TTC {} s  centre {} m  left {} m  right {} m  suppress left {} right {}",
        opt_m(r.ttc_s),
        opt_m(r.depths.center),
        opt_m(r.depths.left),
        opt_m(r.depths.right),
        r.suppress_left,
        r.suppress_right
    );
    let _ = writeln!(
        s,
        "  {:>3} {:>10} {:>10} {:>9} {:>9} {:>8} {:>8} {:>9} {:>5}",
        "idx", "C", "J_c", "J_s", "J_d", "R_p", "R_c", "clear_m", "iter"
    );
    for c in &out.candidates {
        let mark = if c.index == out.selected { '*' } else { ' ' };
        let _ = writeln!(
            s,
            "{mark} {:>3} {:>10.4} {:>10.6} {:>9.5} {:>9.5} {:>8.3} {:>8.3} {:>9} {:>5}",
            c.index,
            c.cost.total,
            c.cost.collision,
            c.cost.smoothness,
            c.cost.deviation,
            c.cost.progress,
            c.cost.clearance,
            if c.cost.min_clearance_m.is_finite() {
                format!("{:.3}", c.cost.min_clearance_m)
            } else {
                "inf".into()
            },
            c.iterations
        );
    }
    let _ = writeln!(
        s,
        "selected {}  waypoint ({:.3}, {:.3})  smoothed ({:.3}, {:.3})",
        out.selected,
        out.waypoint.x,
        out.waypoint.y,
        out.smoothed_waypoint.x,
        out.smoothed_waypoint.y
    );
    let _ = write!(
        s,
        "command: v = {:.3} m/s, w = {:.3} rad/s",
        out.command.v, out.command.w
    );
    s
}

/// Runs `plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let mut cfg = match &args.config {
        Some(path) => {
            let text = fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            Config::from_toml_str(&text).with_context(|| format!("{}", path.display()))?
        }
        None => Config::default(),
    };
    if let Some(m) = args.mode {
        cfg.mode = m;
    }
    let mut intr = cfg.camera.intrinsics;
    if let Some(text) = &args.intrinsics {
        let [fx, fy, cx, cy] = parse_floats::<4>(text, "--intrinsics")?;
        intr = Intrinsics {
            fx,
            fy,
            cx,
            cy,
            ..intr
        };
        intr.validate("--intrinsics")?;
    }
    let goal = args
        .goal_direction
        .as_deref()
        .map(|t| parse_floats::<2>(t, "--goal-direction").map(|[x, y]| Vec2::new(x, y)))
        .transpose()?;
    let candidates = read_candidates(
        &args.candidates,
        args.max_candidates as usize,
        args.max_waypoints as usize,
    )?;
    let mut planner = Planner::new(cfg.clone())?;
    let mut stamp = 0.0;
    if let (Some(prev), Some(dt)) = (&args.prev_depth, args.dt) {
        if !(dt.is_finite() && dt > 0.0) {
            bail!("--dt must be a positive number of seconds, got {dt}");
        }
        if dt > cfg.ttc.max_dt_s {
            bail!(
                "--dt {dt} s is longer than ttc.max_dt_s = {} s: frames that far apart give no \
                 approach speed",
                cfg.ttc.max_dt_s
            );
        }
        let frame = load_frame(prev, &intr, &cfg, 0.0)?;
        planner.perceive(&frame, None)?;
        stamp = dt;
    }
    let frame = load_frame(&args.depth, &intr, &cfg, stamp)?;
    let out = planner.plan(&frame, &candidates, goal)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(&out))?);
    } else {
        println!("{}", to_table(&out));
    }
    Ok(())
}
