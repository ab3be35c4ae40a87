//! Frame time of the app on real amounts of data: every view run through egui frames (layout,
//! plots, tessellation; no GPU), while the cursor plays, and while the time range zooms (the
//! worst case of decimation).

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use driftlab_engine::dataset::synthetic::SyntheticConfig;

use super::app::DriftlabApp;
use super::state::{Settings, ViewKind};

/// Frame times of one view, milliseconds of CPU (wall time on the calling thread).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewTiming {
    /// The view.
    pub view: ViewKind,
    /// What changed between frames ("playing", "zooming").
    pub scenario: &'static str,
    /// Median frame, ms.
    pub median_ms: f64,
    /// 95th percentile frame, ms.
    pub p95_ms: f64,
    /// Slowest frame, ms.
    pub max_ms: f64,
}

/// `n` flights of `seconds` each (30k samples at 200 Hz for 150 s: EuRoC length).
pub fn euroc_like(n: usize, seconds: f64) -> Vec<SyntheticConfig> {
    (1..=n as u64).map(|seed| SyntheticConfig { duration_s: seconds, ..SyntheticConfig::adis16448(seed) }).collect()
}

/// An app with `configs` loaded and evaluated (waits for the worker).
pub fn loaded_app(configs: Vec<SyntheticConfig>) -> Result<DriftlabApp> {
    let mut app = DriftlabApp::new(Settings::default());
    app.open_synthetic(configs);
    app.wait_idle(Duration::from_secs(1800));
    if app.workspace.is_empty() {
        bail!("the synthetic flights did not load: {:?}", app.messages);
    }
    Ok(app)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Runs `frames` frames of each figure view at `size` points, in two scenarios: the cursor
/// playing, and the time range zooming every frame.
pub fn frame_times(app: &mut DriftlabApp, frames: usize, size: [f32; 2]) -> Vec<ViewTiming> {
    let ctx = egui::Context::default();
    super::fonts::install(&ctx);
    let mut time = 0.0;
    let mut out = Vec::new();
    let views = [ViewKind::Signals, ViewKind::Density, ViewKind::Drift, ViewKind::Position, ViewKind::Trajectory, ViewKind::Biases];
    for view in views {
        for scenario in ["playing", "zooming"] {
            app.settings.view = view;
            app.cursor.t_s = 0.0;
            app.cursor.playing = scenario == "playing";
            app.cursor.reset_zoom();
            let mut samples = Vec::with_capacity(frames);
            for f in 0..frames + 5 {
                if scenario == "zooming" {
                    let d = app.cursor.duration_s.max(1.0);
                    let w = d * (0.2 + 0.7 * ((f as f64) * 0.1).sin().abs());
                    app.cursor.zoom_to(0.05 * d, 0.05 * d + w);
                }
                time += 1.0 / 60.0;
                let input = egui::RawInput {
                    screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::Vec2::from(size))),
                    time: Some(time),
                    predicted_dt: 1.0 / 60.0,
                    ..Default::default()
                };
                let start = Instant::now();
                let mut output = ctx.run_ui(input, |ui| app.frame_ui(ui));
                let primitives = ctx.tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
                // No GPU here: the font atlas uploads go nowhere.
                output.textures_delta.clear();
                let elapsed = start.elapsed().as_secs_f64() * 1e3;
                std::hint::black_box(primitives);
                if f >= 5 {
                    samples.push(elapsed);
                }
            }
            samples.sort_by(f64::total_cmp);
            out.push(ViewTiming {
                view,
                scenario,
                median_ms: percentile(&samples, 0.5),
                p95_ms: percentile(&samples, 0.95),
                max_ms: samples.last().copied().unwrap_or(f64::NAN),
            });
        }
    }
    app.cursor.playing = false;
    out
}

/// `driftlab bench --ui`: five EuRoC-length flights (30k samples each), every figure view,
/// printed as a table.
pub fn run(frames: usize) -> Result<()> {
    let configs = euroc_like(5, 150.0);
    eprintln!("evaluating 5 synthetic flights of 150 s (30,000 samples each)…");
    let t = Instant::now();
    let mut app = loaded_app(configs)?;
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    let timings = frame_times(&mut app, frames, [1600.0, 1000.0]);
    println!("UI frame time, 1600×1000 points, {frames} frames per row (CPU: layout, plots, tessellation; no GPU)");
    println!("{:<24} {:<8} {:>10} {:>10} {:>10}", "view", "scenario", "median ms", "p95 ms", "max ms");
    for t in &timings {
        println!("{:<24} {:<8} {:>10.2} {:>10.2} {:>10.2}", t.view.title(), t.scenario, t.median_ms, t.p95_ms, t.max_ms);
    }
    let worst = timings.iter().map(|t| t.p95_ms).fold(0.0, f64::max);
    println!("worst p95: {worst:.2} ms (goal < 8 ms)");
    Ok(())
}
