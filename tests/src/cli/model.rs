//! `semgeonav-hil infer` and `semgeonav-hil bench-model`: the semantic module on its own.
//!
//! ```text
//! semgeonav-hil infer --model DIR --obs IMG [IMG ...] --goal IMG [--samples N] [--seed S] [--json]
//! semgeonav-hil bench-model --model DIR [--threads K] [--samples N] [--runs R] [--window N]
//!                            [--profile] [--json]
//! ```
//!
//! `--obs` takes the context frames oldest first (P + 1 of them; fewer are padded with the
//! oldest, as at start-up). Images are PNGs of any colour type, up to 4096 pixels a side.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;
use semgeonav_core::semantic::sampler::SeededNoise;
use serde_json::json;

use semgeonav_bridge::model_dir::load_model_dir;
use semgeonav_core::semantic::source::model_input;
use semgeonav_hil::sim::render::RgbImage;

/// Arguments of `infer`.
#[derive(Debug, Args)]
pub struct InferArgs {
    /// Model directory (model.toml + ONNX graphs).
    #[arg(long, value_name = "DIR")]
    model: PathBuf,
    /// Observation frames, oldest first.
    #[arg(long, value_name = "IMG", num_args = 1.., required = true)]
    obs: Vec<PathBuf>,
    /// Goal image.
    #[arg(long, value_name = "IMG")]
    goal: PathBuf,
    /// Candidates to sample.
    #[arg(long, default_value_t = 8)]
    samples: usize,
    /// Noise seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads for the graphs' matrix products.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `bench-model`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Model directory (model.toml + ONNX graphs).
    #[arg(long, value_name = "DIR")]
    model: PathBuf,
    /// Candidates per cycle.
    #[arg(long, default_value_t = 8)]
    samples: usize,
    /// Threads for the graphs' matrix products.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed runs per stage (medians are reported), at least 20.
    #[arg(long, default_value_t = 20)]
    runs: usize,
    /// Also time a route cycle scoring a window of this many nodes (9 for radius 4),
    /// with the goal fusions batched and one node at a time.
    #[arg(long, value_name = "NODES")]
    window: Option<usize>,
    /// Also profile the context graphs and the noise net: time per kind of operation in
    /// tract's optimized graphs, over `--runs` runs.
    #[arg(long)]
    profile: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Reads a PNG (any colour type) as RGB, at most [`semgeonav_bridge::convert::SIZE_LIMIT`].
pub fn read_rgb_png(path: &Path) -> Result<RgbImage> {
    semgeonav_bridge::png_io::read_png_rgb(path, semgeonav_bridge::convert::SIZE_LIMIT)
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

/// Runs `infer`.
pub fn infer(args: &InferArgs) -> Result<()> {
    let t0 = Instant::now();
    let mut model = load_model_dir(&args.model, args.samples)?;
    model.set_threads(args.threads)?;
    let load_ms = ms(t0.elapsed());
    let cfg = model.config().clone();
    let p1 = cfg.context_size + 1;
    if args.obs.len() > p1 {
        bail!(
            "--obs takes at most {p1} frames (context_size + 1), got {}",
            args.obs.len()
        );
    }
    let mut frames = Vec::with_capacity(p1);
    for path in &args.obs {
        frames.push(model_input(&model, &read_rgb_png(path)?)?);
    }
    while frames.len() < p1 {
        frames.insert(0, frames[0].clone());
    }
    let goal = model_input(&model, &read_rgb_png(&args.goal)?)?;
    let stacked: Vec<f32> = frames.concat();
    let t1 = Instant::now();
    let ctx = model.context(&stacked, &goal)?;
    let context_ms = ms(t1.elapsed());
    let t2 = Instant::now();
    let cands = model.candidates(&ctx, &mut SeededNoise::new(args.seed))?;
    let diffusion_ms = ms(t2.elapsed());
    let distance = model.distance(&ctx)?;
    if args.json {
        let v = json!({
            "candidates": cands.iter().map(|c| c.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "distance": distance,
            "timing_ms": { "load": load_ms, "context": context_ms, "diffusion": diffusion_ms, "cycle": context_ms + diffusion_ms },
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "distance {distance:.3}   context {context_ms:.1} ms   diffusion {diffusion_ms:.1} ms"
        );
        for (i, c) in cands.iter().enumerate() {
            let pts: Vec<String> = c
                .iter()
                .map(|p| format!("({:.2}, {:.2})", p.x, p.y))
                .collect();
            println!("{i}: {}", pts.join(" "));
        }
    }
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `bench-model`: medians over `runs` of the context, one diffusion step, and the
/// whole cycle (a new frame -> N candidates after K steps).
pub fn bench(args: &BenchArgs) -> Result<()> {
    if args.runs < 20 {
        bail!("--runs must be at least 20");
    }
    let mut model = load_model_dir(&args.model, args.samples)?;
    model.set_threads(args.threads)?;
    let cfg = model.config().clone();
    let [w, h] = cfg.image_size;
    let p1 = cfg.context_size + 1;
    let frame = 3 * w * h;
    let mut noise = SeededNoise::new(1);
    let pseudo = |k: usize, n: usize| -> Vec<f32> {
        (0..n)
            .map(|i| (((i * 7919 + k * 104_729) % 1000) as f32 / 500.0) - 1.0)
            .collect()
    };
    let goal = pseudo(0, frame);
    // Warm-up.
    let ctx = model.context(&pseudo(1, p1 * frame), &goal)?;
    model.candidates(&ctx, &mut noise)?;
    let (mut enc, mut cycle) = (Vec::new(), Vec::new());
    for r in 0..args.runs {
        // A new frame each run: the oldest drops out, the stack shifts (the split layout's
        // cache keeps P of the P + 1 encodings).
        let stack: Vec<f32> = (0..p1).flat_map(|k| pseudo(r + k + 2, frame)).collect();
        let t = Instant::now();
        let ctx = model.context(&stack, &goal)?;
        let e = ms(t.elapsed());
        model.candidates(&ctx, &mut noise)?;
        enc.push(e);
        cycle.push(ms(t.elapsed()));
    }
    let steps = cfg.diffusion.train_steps;
    let (enc_ms, cycle_ms) = (median(enc), median(cycle));
    let step_ms = (cycle_ms - enc_ms) / steps as f64;
    // A route cycle: a new frame, the window's contexts and distances, candidates on one.
    let mut window = serde_json::Value::Null;
    if let Some(n) = args.window {
        if !(1..=64).contains(&n) {
            bail!("--window must be 1-64 nodes");
        }
        let nodes: Vec<Vec<f32>> = (0..n).map(|k| pseudo(1000 + k, frame)).collect();
        let goals: Vec<&[f32]> = nodes.iter().map(Vec::as_slice).collect();
        let mut time = |model: &mut semgeonav_core::semantic::nomad::NomadModel| -> Result<f64> {
            let mut v = Vec::new();
            for r in 0..args.runs {
                let stack: Vec<f32> = (0..p1).flat_map(|k| pseudo(r + k + 500, frame)).collect();
                let t = Instant::now();
                let (ctxs, _) = model.window_contexts(&stack, &goals)?;
                model.candidates(&ctxs[0], &mut noise)?;
                v.push(ms(t.elapsed()));
            }
            Ok(median(v))
        };
        let one_by_one = time(&mut model)?;
        model.set_goal_batch(n)?;
        let batched = time(&mut model)?;
        window = json!({ "nodes": n, "batched_ms": batched, "one_by_one_ms": one_by_one });
    }
    let mut profile = Vec::new();
    if args.profile {
        let t0 = Instant::now();
        for (graph, ops) in model.profile(args.runs, &|| t0.elapsed())? {
            let total: f64 = ops.iter().map(|o| ms(o.total)).sum();
            let per_run = |d: std::time::Duration| ms(d) / args.runs as f64;
            profile.push(json!({
                "graph": graph,
                "ms_per_run": total / args.runs as f64,
                "ops": ops.iter().map(|o| json!({
                    "op": o.op, "nodes": o.nodes, "ms_per_run": per_run(o.total),
                    "share": if total > 0.0 { ms(o.total) / total } else { 0.0 },
                })).collect::<Vec<_>>(),
            }));
        }
    }
    if args.json {
        let v = json!({
            "profile": profile,
            "encoder_ms": enc_ms, "step_ms": step_ms, "cycle_ms": cycle_ms,
            "threads": args.threads, "samples": args.samples, "steps": steps,
            "layout": format!("{:?}", cfg.layout).to_lowercase(),
            "route_cycle": window,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{:?} layout, {} samples, {steps} steps, {} thread(s): encoder {enc_ms:.1} ms, one step {step_ms:.2} ms, cycle {cycle_ms:.1} ms (medians of {})",
            cfg.layout, args.samples, args.threads, args.runs
        );
        if let Some(n) = window["nodes"].as_u64() {
            println!(
                "route cycle, window of {n} nodes: batched {:.1} ms, one node at a time {:.1} ms",
                window["batched_ms"].as_f64().unwrap_or(f64::NAN),
                window["one_by_one_ms"].as_f64().unwrap_or(f64::NAN)
            );
        }
        for g in &profile {
            println!(
                "{}: {:.2} ms per run (profiled node by node)",
                g["graph"].as_str().unwrap_or(""),
                g["ms_per_run"].as_f64().unwrap_or(f64::NAN)
            );
            for op in g["ops"].as_array().into_iter().flatten().take(8) {
                println!(
                    "  {:<24} {:>3} nodes {:>8.2} ms {:>5.1} %",
                    op["op"].as_str().unwrap_or(""),
                    op["nodes"].as_u64().unwrap_or(0),
                    op["ms_per_run"].as_f64().unwrap_or(f64::NAN),
                    100.0 * op["share"].as_f64().unwrap_or(0.0)
                );
            }
        }
    }
    Ok(())
}
