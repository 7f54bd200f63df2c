//! Top-down PNG maps of evaluation trials (plotters, bitmap backend): the room, obstacles,
//! the robot's path, the start (green) and the goal (blue); the path is green for a success,
//! red for a collision and orange for a timeout. Maps carry no text, so no font is needed.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use semgeonav_core::Vec2;

use crate::eval::{MethodSummary, TrialResult};
use crate::sim::world::{Shape, World};

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plot: {e:?}")
}

fn polygon(shape: &Shape) -> Vec<(f64, f64)> {
    match *shape {
        Shape::Box { center, half, yaw } => {
            let (s, c) = yaw.sin_cos();
            [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .iter()
                .map(|&(a, b)| {
                    let l = Vec2::new(a * half.x, b * half.y);
                    (center.x + c * l.x - s * l.y, center.y + s * l.x + c * l.y)
                })
                .collect()
        }
        Shape::Cylinder { center, radius } => (0..32)
            .map(|i| {
                let a = i as f64 / 32.0 * std::f64::consts::TAU;
                (center.x + radius * a.cos(), center.y + radius * a.sin())
            })
            .collect(),
    }
}

fn marker(at: Vec2, r: f64) -> Vec<(f64, f64)> {
    (0..12)
        .map(|i| {
            let a = i as f64 / 12.0 * std::f64::consts::TAU;
            (at.x + r * a.cos(), at.y + r * a.sin())
        })
        .collect()
}

/// Draws one trial's map into `area`.
fn draw_trial<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    world: &World,
    trial: &TrialResult,
) -> Result<()> {
    area.fill(&WHITE).map_err(err)?;
    let (min, max) = (world.bounds_min, world.bounds_max);
    let mut chart = ChartBuilder::on(area)
        .margin(4)
        .build_cartesian_2d(min.x..max.x, min.y..max.y)
        .map_err(err)?;
    let grid = RGBColor(225, 225, 225);
    for x in (min.x.ceil() as i64)..=(max.x.floor() as i64) {
        chart
            .draw_series(LineSeries::new(
                [(x as f64, min.y), (x as f64, max.y)],
                grid,
            ))
            .map_err(err)?;
    }
    for y in (min.y.ceil() as i64)..=(max.y.floor() as i64) {
        chart
            .draw_series(LineSeries::new(
                [(min.x, y as f64), (max.x, y as f64)],
                grid,
            ))
            .map_err(err)?;
    }
    let room = [
        (min.x, min.y),
        (max.x, min.y),
        (max.x, max.y),
        (min.x, max.y),
        (min.x, min.y),
    ];
    chart
        .draw_series(LineSeries::new(room, BLACK.stroke_width(2)))
        .map_err(err)?;
    for o in &world.obstacles {
        let [r, g, b] = o.texture.base;
        chart
            .draw_series(std::iter::once(Polygon::new(
                polygon(&o.shape),
                RGBColor(r, g, b).filled(),
            )))
            .map_err(err)?;
    }
    let color = if trial.success {
        RGBColor(20, 150, 40)
    } else if trial.collided {
        RGBColor(210, 30, 30)
    } else {
        RGBColor(230, 140, 0)
    };
    chart
        .draw_series(LineSeries::new(
            trial.path.iter().map(|p| (p.x, p.y)),
            color.stroke_width(2),
        ))
        .map_err(err)?;
    chart
        .draw_series([
            Polygon::new(
                marker(world.start.position(), 0.2),
                RGBColor(20, 150, 40).filled(),
            ),
            Polygon::new(
                marker(world.goal.position(), 0.2),
                RGBColor(30, 80, 220).filled(),
            ),
        ])
        .map_err(err)?;
    Ok(())
}

/// Writes `path` as a single-trial map.
pub fn trial_map(path: &Path, trial: &TrialResult) -> Result<()> {
    let world = trial
        .world
        .as_ref()
        .ok_or_else(|| anyhow!("plot: trial {} has no world", trial.seed))?;
    let size = (
        900,
        ((900.0 * (world.bounds_max.y - world.bounds_min.y)
            / (world.bounds_max.x - world.bounds_min.x)) as u32)
            .max(100),
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    draw_trial(&root, world, trial)?;
    root.present().map_err(err)
}

/// Writes `path` as a grid: one row per method, one column per trial (at most `columns`).
pub fn overview(path: &Path, summaries: &[MethodSummary], columns: usize) -> Result<()> {
    let cols = columns
        .min(summaries.iter().map(|s| s.trials.len()).max().unwrap_or(0))
        .max(1);
    let rows = summaries.len().max(1);
    let root = BitMapBackend::new(path, (cols as u32 * 300, rows as u32 * 170)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let cells = root.split_evenly((rows, cols));
    for (r, s) in summaries.iter().enumerate() {
        for (c, t) in s.trials.iter().take(cols).enumerate() {
            if let (Some(cell), Some(world)) = (cells.get(r * cols + c), t.world.as_ref()) {
                draw_trial(cell, world, t)?;
            }
        }
    }
    root.present().map_err(err)
}
