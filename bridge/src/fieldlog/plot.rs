//! Plots of a replayed field log (`semgeonav-bridge replay --plot DIR`), for people: PNG,
//! drawn with plotters' bitmap backend and no text (so no font is needed; `DIR/README.txt`
//! says what each colour is).
//!
//! - `map.png`: top-down in the odometry frame, 1 m grid: the path (black), the obstacle
//!   points the loop saw (grey), and at chosen moments (every few seconds and wherever the
//!   robot stopped) the candidates after refinement (light blue) and the chosen trajectory
//!   (dark blue); start green, end red.
//! - `timeline.png`: four panels over time, 1 s grid: v (m/s, -0.4..0.4) and w (rad/s,
//!   -0.8..0.8), each replayed (colour) over recorded (black); TTC (s, 0..10, green; none:
//!   not drawn); the stop state (red where the replay stopped the robot, black bar where the
//!   run did).

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use thiserror::Error;

/// A plot that could not be drawn or written.
#[derive(Debug, Error)]
#[error("cannot draw {path}: {why}")]
pub struct PlotError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub why: String,
}

/// One moment of the run drawn in full on the map (odometry frame, metres).
#[derive(Debug, Clone, Default)]
pub struct Moment {
    /// Seconds since the log's start.
    pub t_s: f64,
    /// Every candidate after refinement.
    pub candidates: Vec<Vec<(f64, f64)>>,
    /// The chosen one.
    pub chosen: Vec<(f64, f64)>,
}

/// One frame on the time axis.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample {
    /// Seconds since the log's start.
    pub t_s: f64,
    /// The run's command.
    pub recorded: (f64, f64),
    /// The replay's command.
    pub replayed: (f64, f64),
    /// The replay's TTC (`None`: no approach).
    pub ttc_s: Option<f64>,
    /// The run stopped the robot.
    pub recorded_stop: bool,
    /// The replay stopped the robot.
    pub replayed_stop: bool,
}

/// What the plots show.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// The robot's path (odometry frame).
    pub path: Vec<(f64, f64)>,
    /// Obstacle points seen (odometry frame).
    pub obstacles: Vec<(f64, f64)>,
    /// Moments drawn in full.
    pub moments: Vec<Moment>,
    /// Per frame.
    pub samples: Vec<Sample>,
}

/// Legend of the plots.
const README: &str = "map.png: top-down in the odometry frame, 1 m grid. Black: the robot's path. \
Grey: obstacle points the geometric loop saw. Light blue: the candidates after refinement at \
chosen moments (every few seconds, and where the robot stopped); dark blue: the trajectory chosen \
then. Green: start; red: end.\n\
timeline.png: four panels over time, 1 s grid, top to bottom: v (-0.4..0.4 m/s) and w \
(-0.8..0.8 rad/s), the replay in colour over the run in black; TTC (0..10 s, green, drawn only \
while there is an approach); stop state (upper red bar: the replay stopped the robot; lower black \
bar: the run did).\n";

fn fail(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |why| PlotError {
        path: path.to_owned(),
        why,
    }
}

/// Writes `map.png`, `timeline.png` and `README.txt` into `dir` (created if missing).
pub fn write(dir: &Path, data: &PlotData) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| fail(dir)(e.to_string()))?;
    let map = dir.join("map.png");
    draw_map(&map, data).map_err(fail(&map))?;
    let timeline = dir.join("timeline.png");
    draw_timeline(&timeline, data).map_err(fail(&timeline))?;
    let readme = dir.join("README.txt");
    std::fs::write(&readme, README).map_err(|e| fail(&readme)(e.to_string()))?;
    Ok(vec![map, timeline, readme])
}

fn text<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// The square-ish bounds of everything on the map, with a margin.
fn bounds(data: &PlotData) -> ((f64, f64), (f64, f64)) {
    let all = data.path.iter().chain(&data.obstacles).chain(
        data.moments
            .iter()
            .flat_map(|m| m.candidates.iter().flatten()),
    );
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    if !lo.0.is_finite() {
        return ((-1.0, -1.0), (1.0, 1.0));
    }
    let m = 0.5;
    ((lo.0 - m, lo.1 - m), (hi.0 + m, hi.1 + m))
}

fn disc(at: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..16)
        .map(|i| {
            let a = f64::from(i) / 16.0 * std::f64::consts::TAU;
            (at.0 + r * a.cos(), at.1 + r * a.sin())
        })
        .collect()
}

fn draw_map(path: &Path, data: &PlotData) -> Result<(), String> {
    let ((x0, y0), (x1, y1)) = bounds(data);
    let width = 1000u32;
    let height = ((f64::from(width) * (y1 - y0) / (x1 - x0)).round() as u32).clamp(200, 2000);
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(6)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(text)?;
    let grid = RGBColor(228, 228, 228);
    for x in (x0.ceil() as i64)..=(x1.floor() as i64) {
        let x = x as f64;
        chart
            .draw_series(LineSeries::new([(x, y0), (x, y1)], grid))
            .map_err(text)?;
    }
    for y in (y0.ceil() as i64)..=(y1.floor() as i64) {
        let y = y as f64;
        chart
            .draw_series(LineSeries::new([(x0, y), (x1, y)], grid))
            .map_err(text)?;
    }
    chart
        .draw_series(
            data.obstacles
                .iter()
                .map(|&p| Circle::new(p, 1, RGBColor(150, 150, 150).filled())),
        )
        .map_err(text)?;
    for m in &data.moments {
        for c in &m.candidates {
            chart
                .draw_series(LineSeries::new(c.iter().copied(), RGBColor(140, 190, 240)))
                .map_err(text)?;
        }
        chart
            .draw_series(LineSeries::new(
                m.chosen.iter().copied(),
                RGBColor(20, 50, 170).stroke_width(3),
            ))
            .map_err(text)?;
    }
    chart
        .draw_series(LineSeries::new(
            data.path.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(text)?;
    if let (Some(&first), Some(&last)) = (data.path.first(), data.path.last()) {
        chart
            .draw_series([
                Polygon::new(disc(first, 0.12), RGBColor(20, 150, 40).filled()),
                Polygon::new(disc(last, 0.12), RGBColor(210, 30, 30).filled()),
            ])
            .map_err(text)?;
    }
    root.present().map_err(text)
}

fn draw_timeline(path: &Path, data: &PlotData) -> Result<(), String> {
    let t1 = data
        .samples
        .last()
        .map_or(1.0, |s| s.t_s)
        .max(data.samples.first().map_or(0.0, |s| s.t_s) + 1.0);
    let t0 = data.samples.first().map_or(0.0, |s| s.t_s);
    let root = BitMapBackend::new(path, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let panels = root.split_evenly((4, 1));
    let grid = RGBColor(228, 228, 228);
    let ranges = [(-0.45, 0.45), (-0.85, 0.85), (0.0, 10.0), (0.0, 2.0)];
    for (k, (area, &(lo, hi))) in panels.iter().zip(&ranges).enumerate() {
        let mut chart = ChartBuilder::on(area)
            .margin(6)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(text)?;
        for s in (t0.ceil() as i64)..=(t1.floor() as i64) {
            let s = s as f64;
            chart
                .draw_series(LineSeries::new([(s, lo), (s, hi)], grid))
                .map_err(text)?;
        }
        if k < 2 {
            chart
                .draw_series(LineSeries::new(
                    [(t0, 0.0), (t1, 0.0)],
                    RGBColor(180, 180, 180),
                ))
                .map_err(text)?;
        }
        let value = |s: &Sample, replayed: bool| {
            let (v, w) = if replayed { s.replayed } else { s.recorded };
            if k == 0 { v } else { w }
        };
        match k {
            0 | 1 => {
                chart
                    .draw_series(LineSeries::new(
                        data.samples.iter().map(|s| (s.t_s, value(s, false))),
                        BLACK.stroke_width(3),
                    ))
                    .map_err(text)?;
                let colour = if k == 0 {
                    RGBColor(30, 90, 220)
                } else {
                    RGBColor(220, 60, 30)
                };
                chart
                    .draw_series(LineSeries::new(
                        data.samples.iter().map(|s| (s.t_s, value(s, true))),
                        colour.stroke_width(1),
                    ))
                    .map_err(text)?;
            }
            2 => {
                chart
                    .draw_series(data.samples.iter().filter_map(|s| {
                        s.ttc_s.map(|t| {
                            Circle::new(
                                (s.t_s, t.clamp(0.0, 10.0)),
                                2,
                                RGBColor(20, 150, 40).filled(),
                            )
                        })
                    }))
                    .map_err(text)?;
            }
            _ => {
                let bar = |s: &Sample, replayed: bool| {
                    let (on, y) = if replayed {
                        (s.replayed_stop, 1.1)
                    } else {
                        (s.recorded_stop, 0.1)
                    };
                    on.then(|| {
                        Rectangle::new([(s.t_s, y), (s.t_s + 0.04, y + 0.8)], {
                            if replayed {
                                RGBColor(210, 30, 30).filled()
                            } else {
                                BLACK.filled()
                            }
                        })
                    })
                };
                chart
                    .draw_series(data.samples.iter().filter_map(|s| bar(s, true)))
                    .map_err(text)?;
                chart
                    .draw_series(data.samples.iter().filter_map(|s| bar(s, false)))
                    .map_err(text)?;
            }
        }
    }
    root.present().map_err(text)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn both_plots_are_written_as_png_of_the_run() {
        let dir = std::env::temp_dir().join(format!("semgeonav-plot-{}", std::process::id()));
        let data = PlotData {
            path: (0..50).map(|i| (f64::from(i) * 0.1, 0.0)).collect(),
            obstacles: vec![(2.0, 0.5), (2.0, -0.5)],
            moments: vec![Moment {
                t_s: 1.0,
                candidates: vec![vec![(1.0, 0.0), (1.5, 0.2)], vec![(1.0, 0.0), (1.5, -0.2)]],
                chosen: vec![(1.0, 0.0), (1.5, 0.2)],
            }],
            samples: (0..60)
                .map(|i| Sample {
                    t_s: f64::from(i) * 0.1,
                    recorded: (0.3, 0.1),
                    replayed: (0.2, -0.1),
                    ttc_s: (i > 30).then_some(2.5),
                    recorded_stop: i < 5,
                    replayed_stop: i < 8,
                })
                .collect(),
        };
        let files = write(&dir, &data).unwrap();
        assert_eq!(files.len(), 3);
        for f in &files[..2] {
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display());
        }
        // The map keeps the run's aspect: 5 m by 1 m plus margins.
        let map = crate::image_codec::decode_rgb(
            &std::fs::read(&files[0]).unwrap(),
            crate::image_codec::SizeLimit::new(4096, 4096),
        )
        .unwrap();
        assert_eq!(map.width, 1000);
        assert!(map.height < 500, "{}", map.height);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
