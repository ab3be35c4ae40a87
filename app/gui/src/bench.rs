//! Frame time of the app on real amounts of data: every view run through egui frames (layout,
//! plots, tessellation; no GPU), while the cursor plays, and while the time range zooms (the
//! worst case of decimation); and the Fleet view with a thousand summaries, while its list
//! scrolls and while its sort changes.

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use driftlab_engine::dataset::synthetic::SyntheticConfig;

use crate::app::DriftlabApp;
use crate::model::state::{Settings, ViewKind};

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

/// Frames of the app in one context: each a whole frame timed (layout, plots, tessellation).
struct Frames {
    ctx: egui::Context,
    time: f64,
    size: [f32; 2],
}

impl Frames {
    fn new(size: [f32; 2]) -> Frames {
        let ctx = egui::Context::default();
        crate::platform::fonts::install(&ctx);
        Frames { ctx, time: 0.0, size }
    }

    /// Times `frames` frames of `view` (after 5 to warm up); `before(app, f)` changes what it
    /// must before frame f and returns the frame's input events.
    fn time(
        &mut self,
        app: &mut DriftlabApp,
        view: ViewKind,
        scenario: &'static str,
        frames: usize,
        mut before: impl FnMut(&mut DriftlabApp, usize) -> Vec<egui::Event>,
    ) -> ViewTiming {
        app.settings.view = view;
        let mut samples = Vec::with_capacity(frames);
        for f in 0..frames + 5 {
            let events = before(app, f);
            self.time += 1.0 / 60.0;
            let input = egui::RawInput {
                screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::Vec2::from(self.size))),
                time: Some(self.time),
                predicted_dt: 1.0 / 60.0,
                events,
                ..Default::default()
            };
            let start = Instant::now();
            let mut output = self.ctx.run_ui(input, |ui| app.frame_ui(ui));
            let primitives = self.ctx.tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
            // No GPU here: the font atlas uploads go nowhere.
            output.textures_delta.clear();
            let elapsed = start.elapsed().as_secs_f64() * 1e3;
            std::hint::black_box(primitives);
            if f >= 5 {
                samples.push(elapsed);
            }
        }
        samples.sort_by(f64::total_cmp);
        ViewTiming {
            view,
            scenario,
            median_ms: percentile(&samples, 0.5),
            p95_ms: percentile(&samples, 0.95),
            max_ms: samples.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// Every figure view.
const FIGURE_VIEWS: [ViewKind; 6] =
    [ViewKind::Signals, ViewKind::Density, ViewKind::Drift, ViewKind::Position, ViewKind::Trajectory, ViewKind::Biases];

/// Runs `frames` frames of each of `views` at `size` points, in two scenarios: the cursor
/// playing, and the time range zooming every frame.
pub fn frame_times(app: &mut DriftlabApp, views: &[ViewKind], frames: usize, size: [f32; 2]) -> Vec<ViewTiming> {
    let mut timer = Frames::new(size);
    let mut out = Vec::new();
    for &view in views {
        for scenario in ["playing", "zooming"] {
            app.cursor.t_s = 0.0;
            app.cursor.playing = scenario == "playing";
            app.cursor.reset_zoom();
            out.push(timer.time(app, view, scenario, frames, |app, f| {
                if scenario == "zooming" {
                    let d = app.cursor.duration_s.max(1.0);
                    let w = d * (0.2 + 0.7 * ((f as f64) * 0.1).sin().abs());
                    app.cursor.zoom_to(0.05 * d, 0.05 * d + w);
                }
                Vec::new()
            }));
        }
    }
    app.cursor.playing = false;
    out
}

/// An app in the Fleet view with `n` summaries loaded (held in memory, no files: copies of one
/// real evaluation's, [`crate::model::fleet::varied_summaries`], dealt to 20 units, every 97th an
/// outlier).
pub fn fleet_app(n: usize) -> Result<DriftlabApp> {
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Fleet, ..Settings::default() });
    let refused = app.fleet.add(crate::model::fleet::varied_summaries(n, 20, 97)?);
    if !refused.is_empty() || app.fleet.entries().len() != n {
        bail!("the fleet of {n} did not merge: {refused:?} {:?}", app.fleet.error);
    }
    Ok(app)
}

/// Runs `frames` frames of the Fleet view at `size` points, in two scenarios: the wheel
/// scrolling the list (down, then back up), and the sort changing every frame (each column in
/// turn, each way).
pub fn fleet_frame_times(app: &mut DriftlabApp, frames: usize, size: [f32; 2]) -> Vec<ViewTiming> {
    let mut timer = Frames::new(size);
    let mut deepest = 0;
    let scrolling = timer.time(app, ViewKind::Fleet, "scrolling", frames, |app, f| {
        deepest = deepest.max(app.fleet.rows_drawn.start);
        let list = app.fleet.list_rect;
        if !list.is_positive() {
            return Vec::new();
        }
        let down = (f / 60) % 2 == 0;
        vec![
            egui::Event::PointerMoved(list.center()),
            egui::Event::MouseWheel {
                unit: egui::MouseWheelUnit::Point,
                delta: egui::vec2(0.0, if down { -90.0 } else { 90.0 }),
                modifiers: Default::default(),
                phase: egui::TouchPhase::Move,
                source: egui::MouseWheelSource::Wheel,
            },
        ]
    });
    eprintln!("the wheel scrolled the list down to row {deepest} of {}", app.fleet.entries().len());
    let sorting = timer.time(app, ViewKind::Fleet, "sorting", frames, |app, f| {
        app.fleet.sort_by(crate::model::fleet::SortKey::ALL[(f / 2) % crate::model::fleet::SortKey::ALL.len()]);
        Vec::new()
    });
    vec![scrolling, sorting]
}

fn print_timings(timings: &[ViewTiming]) {
    println!("{:<24} {:<9} {:>10} {:>10} {:>10}", "view", "scenario", "median ms", "p95 ms", "max ms");
    for t in timings {
        println!("{:<24} {:<9} {:>10.2} {:>10.2} {:>10.2}", t.view.title(), t.scenario, t.median_ms, t.p95_ms, t.max_ms);
    }
}

/// `driftlab bench --ui`: five EuRoC-length flights (30k samples each), every figure view; one
/// flight of an hour (720k samples), the time views; then the Fleet view with `fleet` summaries (none at 0), printed as tables.
pub fn run(frames: usize, fleet: usize) -> Result<()> {
    let configs = euroc_like(5, 150.0);
    eprintln!("evaluating 5 synthetic flights of 150 s (30,000 samples each)…");
    let t = Instant::now();
    let mut app = loaded_app(configs)?;
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    let timings = frame_times(&mut app, &FIGURE_VIEWS, frames, [1600.0, 1000.0]);
    println!("UI frame time, 1600×1000 points, {frames} frames per row (CPU: layout, plots, tessellation; no GPU)");
    print_timings(&timings);
    let worst = timings.iter().map(|t| t.p95_ms).fold(0.0, f64::max);
    println!("worst p95: {worst:.2} ms (goal < 8 ms)");
    drop(app);
    // One flight of an hour: the views that draw every sample over time.
    eprintln!("evaluating a synthetic flight of 1 hour (720,000 samples)…");
    let t = Instant::now();
    let mut app = loaded_app(euroc_like(1, 3600.0))?;
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    let timings = frame_times(&mut app, &[ViewKind::Signals, ViewKind::Drift], frames, [1600.0, 1000.0]);
    println!("UI frame time, a 1-hour flight, 1600×1000 points, {frames} frames per row");
    print_timings(&timings);
    let worst = timings.iter().map(|t| t.p95_ms).fold(0.0, f64::max);
    println!("1-hour worst p95: {worst:.2} ms (goal < 8 ms)");
    if fleet > 0 {
        let t = Instant::now();
        let mut app = fleet_app(fleet)?;
        eprintln!("{fleet} summaries merged in {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
        let timings = fleet_frame_times(&mut app, frames, [1600.0, 1000.0]);
        println!("Fleet view, {fleet} summaries (20 units), 1600×1000 points, {frames} frames per row");
        print_timings(&timings);
        let worst = timings.iter().map(|t| t.p95_ms).fold(0.0, f64::max);
        println!("fleet worst p95: {worst:.2} ms (goal < 16 ms)");
    }
    Ok(())
}
