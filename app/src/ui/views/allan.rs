//! Noise (Allan): the overlapping Allan deviation σ(τ) of each variant's error X − PGT (or of the
//! signal itself, for static recordings), per sensor and axis on log-log axes, with its interval,
//! the fitted −½ and +½ lines, the reference values (`sensor.yaml`, or a synthetic flight's
//! exact model) and the fitted N, K, B in continuous-time (Kalibr) units.
//!
//! The analysis takes tens of milliseconds to a second per sequence, so it runs on a worker
//! ([`Job`]) the first time a sequence is shown and is kept by sequence id ([`AllanCache`]). In
//! the browser a [`Job::start`] job is one step run by the frame after the spinner's, on the
//! page's one thread: the same code, blocking that one frame for the computation (a few tens of
//! milliseconds for a EuRoC sequence). An exported figure computes it at once.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Arc;
use std::time::Duration;

use driftlab_engine::allan::{self, AllanCurve, AllanReport, AllanSignal};
use driftlab_engine::report::format_number;
use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui, Vec2};
use egui_plot::{FilledArea, GridInput, GridMark, LineStyle, PlotBounds, PlotPoint};

use super::{
    figure_title_ui, number, panels_beside_table_ui, unavailable_ui, variant_key_ui, variant_label, why_missing, FigureDef, FigureView,
    ViewCtx, AXES,
};
use crate::ui::jobs::Job;
use crate::ui::plot;
use crate::ui::workspace::{SequenceData, Workspace};

/// τ at which the −½ line gives the white-noise density N (Kalibr's convention).
pub const TAU_N_S: f64 = 1.0;
/// τ at which the +½ line gives the bias random walk K.
pub const TAU_K_S: f64 = 3.0;

/// What every figure and file says about the units, so that continuous and discrete time, and
/// bias instability and random walk, cannot be mixed up.
pub const UNITS_CAPTION: &str =
    "Continuous-time units (Kalibr's, as in sensor.yaml). N: white-noise density, the −½ line read at τ = 1 s. \
     K: bias random walk, the +½ line read at τ = 3 s. B: bias instability, the flat minimum / 0.664 (a floor, not a random walk). \
     “<”: an upper bound only. Per-sample (discrete) values are σ = N·√f and σ_b = K/√f at sampling rate f.";

/// A cached report's key: the sequence's id, and whether it is of the signal (not the error).
type Key = (u64, bool);

/// The Allan reports computed so far, by sequence id and signal, and the one being computed.
#[derive(Default)]
pub struct AllanCache {
    reports: HashMap<Key, Arc<AllanReport>>,
    job: Option<(Key, Job<Option<AllanReport>>)>,
}

fn key(id: u64, signal: AllanSignal) -> Key {
    (id, signal == AllanSignal::Raw)
}

impl AllanCache {
    /// The report of `data` for `signal`: at once when computed before (or when `now`, as an
    /// export wants); otherwise `None`, with a worker started that wakes `repaint` when done.
    pub fn report(
        &mut self,
        data: &Arc<SequenceData>,
        signal: AllanSignal,
        repaint: Option<&egui::Context>,
        now: bool,
    ) -> Option<Arc<AllanReport>> {
        self.poll();
        let k = key(data.id, signal);
        if let Some(r) = self.reports.get(&k) {
            return Some(r.clone());
        }
        let prepared = data.prepared.as_ref()?;
        if now {
            let r = Arc::new(allan::of_prepared(prepared, signal));
            self.reports.insert(k, r.clone());
            return Some(r);
        }
        // One at a time: a sequence asked for meanwhile starts when the frame after it ends.
        if self.job.is_none() {
            let data = data.clone();
            let job =
                Job::start("Allan deviation", repaint.cloned(), move |_| data.prepared.as_ref().map(|p| allan::of_prepared(p, signal)));
            self.job = Some((k, job));
        }
        None
    }

    /// The report of sequence `id` for `signal`, if computed.
    pub fn cached(&self, id: u64, signal: AllanSignal) -> Option<Arc<AllanReport>> {
        self.reports.get(&key(id, signal)).cloned()
    }

    /// Takes the worker's result when it has ended.
    pub fn poll(&mut self) {
        let Some((k, job)) = self.job.as_mut() else { return };
        if let Some(result) = job.poll() {
            if let Some(r) = result {
                self.reports.insert(*k, Arc::new(r));
            }
            self.job = None;
        } else if job.is_finished() {
            self.job = None;
        }
    }

    /// Waits for the worker (tests and headless use).
    pub fn wait(&mut self, timeout: Duration) {
        if let Some((k, mut job)) = self.job.take() {
            if let Some(Some(r)) = job.wait(timeout) {
                self.reports.insert(k, Arc::new(r));
            }
        }
    }

    /// Whether a worker is computing.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Forgets the reports of sequences no longer loaded (each re-evaluation has a new id).
    pub fn retain_loaded(&mut self, ws: &Workspace) {
        if self.reports.len() > ws.entries.len() {
            self.reports.retain(|(id, _), _| ws.entries.iter().any(|e| e.id == *id));
        }
    }
}

/// The Noise (Allan) figure.
#[derive(Default)]
pub struct AllanView {
    /// Reports by sequence.
    pub cache: AllanCache,
}

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "allan",
    title: "Noise (Allan)",
    time_view: false,
    new_view: || -> Box<dyn FigureView> { Box::<AllanView>::default() },
    csv: |ws, selected, settings| ws.entries.get(selected).map(|d| figure_csv(d, settings.allan_signal)),
};

impl FigureView for AllanView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        AllanView::ui(self, ui, ctx);
    }
    fn busy(&self) -> bool {
        self.cache.busy()
    }
    fn wait(&mut self, timeout: Duration) {
        self.cache.wait(timeout);
    }
}

/// The values a sequence's noise is compared with: what `sensor.yaml` records, or the exact
/// model of a synthetic flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Where the values come from, as the key and the table name it.
    pub source: &'static str,
    /// White-noise density per sensor (gyro, acc), continuous-time.
    pub noise_density: [Option<f64>; 2],
    /// Bias random walk per sensor, continuous-time.
    pub random_walk: [Option<f64>; 2],
}

impl Reference {
    /// The reference of `data`: the model a synthetic flight was made with, else the recording's
    /// `sensor.yaml`.
    pub fn of(data: &SequenceData, report: &AllanReport) -> Option<Reference> {
        // A synthetic flight's model is its exact answer, whatever it records as sensor.yaml.
        if let Some(c) = &data.sequence.synthetic {
            return Some(Reference {
                source: "simulated (exact)",
                noise_density: [Some(c.gyro.noise_density), Some(c.acc.noise_density)],
                random_walk: [Some(c.gyro.bias_random_walk), Some(c.acc.bias_random_walk)],
            });
        }
        // The report carries sensor.yaml where the engine read it; the recording has it too.
        let y = report.sensor_yaml.as_ref().or(data.sequence.imu_noise.as_ref())?;
        Some(Reference {
            source: "sensor.yaml",
            noise_density: [y.gyroscope_noise_density, y.accelerometer_noise_density],
            random_walk: [y.gyroscope_random_walk, y.accelerometer_random_walk],
        })
    }
    /// The white-noise density of `sensor`.
    pub fn n(&self, sensor: Sensor) -> Option<f64> {
        self.noise_density[sensor_index(sensor)]
    }
    /// The bias random walk of `sensor`.
    pub fn k(&self, sensor: Sensor) -> Option<f64> {
        self.random_walk[sensor_index(sensor)]
    }
}

fn sensor_index(sensor: Sensor) -> usize {
    match sensor {
        Sensor::Gyro => 0,
        Sensor::Acc => 1,
    }
}


/// Colour of the reference lines: a neutral grey no variant uses.
pub fn reference_color(dark: bool) -> Color32 {
    if dark {
        Color32::from_gray(175)
    } else {
        Color32::from_gray(95)
    }
}

fn signal_caption(signal: AllanSignal) -> &'static str {
    match signal {
        AllanSignal::Error => "σ(τ): overlapping Allan deviation of the error X − PGT (measured − true), which holds the sensor's noise and bias and none of the motion.",
        AllanSignal::Raw => "σ(τ): overlapping Allan deviation of the signal X itself: meaningful for a static recording only (in flight, the motion dominates).",
    }
}

impl AllanView {
    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        figure_title_ui(ui, "Noise: Allan deviation", data.name());
        if data.prepared.is_none() {
            unavailable_ui(ui, data, "The Allan deviation");
            return;
        }
        let dark = ctx.dark();
        // Without ground truth there is no error X − PGT: the signal X is all there is.
        let no_truth = data.evaluation.no_ground_truth.as_deref();
        if let (false, Some(why)) = (ctx.export, no_truth) {
            ui.label("of the signal X: there is no error X − PGT without ground truth").on_hover_text(why);
        } else if !ctx.export {
            ui.horizontal(|ui| {
                let l = ui.label("of");
                let signal = &mut ctx.settings.allan_signal;
                ui.selectable_value(signal, AllanSignal::Error, "the error X − PGT").labelled_by(l.id);
                ui.selectable_value(signal, AllanSignal::Raw, "the signal X (static recordings)").labelled_by(l.id);
            });
        }
        let signal = if no_truth.is_some() { AllanSignal::Raw } else { ctx.settings.allan_signal };
        self.cache.retain_loaded(ctx.workspace);
        let report = match ctx.workspace.entries.iter().find(|e| e.id == data.id) {
            Some(entry) => self.cache.report(entry, signal, Some(ui.ctx()), ctx.export),
            // Not in the workspace (never in the app): at once, uncached.
            None => data.prepared.as_ref().map(|p| Arc::new(allan::of_prepared(p, signal))),
        };
        let Some(report) = report else {
            ui.add_space(40.0);
            ui.vertical_centered(|ui| {
                ui.spinner();
                ui.label("Computing the Allan deviation on a worker…");
            });
            return;
        };
        let shown: Vec<Variant> = Variant::MEASURED.into_iter().filter(|&v| ctx.settings.variants.shows(v)).collect();
        let reference = Reference::of(data, &report);
        // A print column keeps the plots, with the short key; the notes and the fit table go to
        // the paper's text.
        let narrow = ctx.print_narrow(ui);
        ui.horizontal_wrapped(|ui| {
            variant_key_ui(ui, &shown, dark, &|v| {
                why_missing(data, Sensor::Gyro, v).or_else(|| report.gyro.get(v).is_none().then(|| "not computed".to_string()))
            });
            guide_key_ui(ui, dark, reference.as_ref(), narrow);
        });
        if !narrow {
            ui.label(RichText::new(signal_caption(signal)).italics());
        }
        for gap in &report.gaps {
            ui.label(RichText::new(format!("sampling: {gap}")).small().weak());
        }
        panels_beside_table_ui(
            ui,
            [Sensor::Gyro, Sensor::Acc],
            // The fit table is longer than a printed figure: it goes to the paper's tables
            // (`driftlab allan`, the CSV) at any print size.
            if ctx.print { 0.0 } else { 400.0 },
            0.36,
            |ui, sensor, c, size| {
                let id = format!("allan-{}-{}", sensor.key(), AXES[c]);
                adev_plot_ui(ui, &id, &report, sensor, c, &shown, reference.as_ref(), dark, size);
            },
            |ui| {
                let table = |ui: &mut Ui| {
                    ui.label(RichText::new(UNITS_CAPTION).small());
                    if let Some(rate) = sample_rate_hz(data) {
                        ui.label(RichText::new(format!("Here f = {rate:.0} Hz.")).small());
                    }
                    ui.add_space(4.0);
                    for sensor in [Sensor::Gyro, Sensor::Acc] {
                        fit_table_ui(ui, &report, sensor, &shown, reference.as_ref(), dark);
                        ui.add_space(8.0);
                    }
                };
                // A window scrolls a long table; a PNG shows all of it, uncut.
                if ctx.export {
                    table(ui);
                } else {
                    egui::ScrollArea::vertical().id_salt("allan-table").show(ui, table);
                }
            },
        );
    }
}

/// The sampling rate of `data`'s aligned IMU, Hz (from the median interval).
pub fn sample_rate_hz(data: &SequenceData) -> Option<f64> {
    let t = data.time_s();
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    if dts.is_empty() {
        return None;
    }
    let mid = dts.len() / 2;
    let (_, m, _) = dts.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.0 / *m)
}

/// The key of the lines that are not variants: the interval, the fitted guides, the reference.
/// Call it in a wrapping row: an entry that does not fit starts the next line, whole.
/// `compact`: shorter words, for a narrow panel.
pub fn guide_key_ui(ui: &mut Ui, dark: bool, reference: Option<&Reference>, compact: bool) {
    let ink = ui.visuals().text_color();
    let entry = |ui: &mut Ui, text: String, swatch: &dyn Fn(&mut Ui, egui::Rect)| {
        let galley =
            egui::WidgetText::from(text.as_str()).into_galley(ui, Some(egui::TextWrapMode::Extend), f32::INFINITY, egui::TextStyle::Body);
        let needed = 26.0 + ui.spacing().item_spacing.x + galley.size().x;
        if needed > ui.available_size_before_wrap().x {
            ui.end_row();
        }
        let (rect, _) = ui.allocate_exact_size(Vec2::new(26.0, 12.0), egui::Sense::hover());
        swatch(ui, rect);
        ui.add(egui::Label::new(text).wrap_mode(egui::TextWrapMode::Extend));
        ui.add_space(8.0);
    };
    let level = allan::CONFIDENCE * 100.0;
    let interval = if compact { format!("{level:.0} % interval") } else { format!("shaded: {level:.0} % χ² interval of σ(τ)") };
    entry(ui, interval, &|ui, rect| {
        ui.painter().rect_filled(rect.shrink2(Vec2::new(0.0, 2.0)), 0.0, ink.gamma_multiply(0.18));
    });
    let guides = if compact {
        "fitted −½ line (N at τ = 1 s ●), +½ line (K at 3 s ●)"
    } else {
        "dotted, in the variant's colour: its fitted −½ line (N, read at τ = 1 s ●) and +½ line (K, at τ = 3 s ●)"
    };
    entry(ui, guides.into(), &|ui, rect| {
        for k in 0..5 {
            ui.painter().circle_filled(rect.left_center() + Vec2::new(2.0 + 5.5 * k as f32, 0.0), 1.1, ink);
        }
    });
    if let Some(r) = reference {
        let color = reference_color(dark);
        let text = if compact { format!("{}: N and K", r.source) } else { format!("dashed grey: {} N and K", r.source) };
        entry(ui, text, &|ui, rect| {
            let ends = [rect.left_center(), rect.right_center()];
            ui.painter().extend(egui::Shape::dashed_line(&ends, egui::Stroke::new(1.4, color), 8.0, 4.0));
        });
    }
}

/// Grid marks of a base-10 log axis drawn as log10(value): strong at each decade, faint at
/// 2…9 × 10ᵏ, as on log paper.
pub fn log_paper_spacer(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let mut marks = Vec::new();
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || hi - lo > 60.0 {
        return marks;
    }
    for e in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for m in 1..10 {
            let v = f64::from(e) + f64::from(m).log10();
            if v >= lo && v <= hi {
                // A decade counts as two: egui_plot labels x ticks only 60 points apart, and a
                // narrow plot has decades closer than that, with room for their labels.
                marks.push(GridMark { value: v, step_size: if m == 1 { 2.0 } else { 0.1 } });
            }
        }
    }
    marks
}

/// log10 bounds around `values` (given as log10) with a margin, at least one decade tall so
/// that an axis always has a labelled power of ten.
fn log_range(lo: f64, hi: f64, margin: f64) -> [f64; 2] {
    let (mut lo, mut hi) = (lo - margin, hi + margin);
    if hi - lo < 1.0 {
        let mid = 0.5 * (lo + hi);
        (lo, hi) = (mid - 0.5, mid + 0.5);
    }
    [lo, hi]
}

/// The positive, finite points `(log10 τ, log10 pick(i))` of `curve`.
fn log_points(curve: &AllanCurve, pick: impl Fn(usize) -> f64) -> Vec<PlotPoint> {
    curve
        .tau_s
        .iter()
        .enumerate()
        .filter_map(|(i, &tau)| {
            let y = pick(i);
            (tau > 0.0 && y > 0.0 && y.is_finite()).then(|| PlotPoint::new(tau.log10(), y.log10()))
        })
        .collect()
}

/// A line `σ = value · (τ / tau_at)^slope` across `[x0, x1]` (log10 τ), in log10 coordinates.
fn slope_line(value: f64, tau_at: f64, slope: f64, x0: f64, x1: f64) -> Option<Vec<PlotPoint>> {
    (value > 0.0 && value.is_finite()).then(|| {
        let y = |x: f64| value.log10() + slope * (x - tau_at.log10());
        vec![PlotPoint::new(x0, y(x0)), PlotPoint::new(x1, y(x1))]
    })
}

/// One log-log ADEV plot: axis `axis` of `sensor`, the shown variants with their intervals and
/// fitted guide lines, and the reference's N and K lines.
#[allow(clippy::too_many_arguments)]
pub fn adev_plot_ui(
    ui: &mut Ui,
    id: &str,
    report: &AllanReport,
    sensor: Sensor,
    axis: usize,
    shown: &[Variant],
    reference: Option<&Reference>,
    dark: bool,
    size: Vec2,
) {
    let [unit, ..] = allan::units(sensor);
    let per = report.curves(sensor);
    let series: Vec<(Variant, &AllanCurve)> = shown.iter().filter_map(|&v| per.get(v).map(|c| (v, c))).collect();
    // Bounds from the data and intervals only: guide lines run on beyond them.
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (_, c) in &series {
        for (i, &tau) in c.tau_s.iter().enumerate() {
            for y in [c.adev[i][axis], c.adev_lo[i][axis], c.adev_hi[i][axis]] {
                if tau > 0.0 && y > 0.0 && y.is_finite() {
                    (x_lo, x_hi) = (x_lo.min(tau.log10()), x_hi.max(tau.log10()));
                    (y_lo, y_hi) = (y_lo.min(y.log10()), y_hi.max(y.log10()));
                }
            }
        }
    }
    plot::static_plot(id)
        .width(size.x)
        .height(size.y)
        // A narrow plot is short: the shorter name of σ(τ).
        .y_axis_label(if size.x < plot::NARROW_PLOT { format!("σ [{unit}]") } else { format!("σ(τ) [{unit}]") })
        .x_grid_spacer(log_paper_spacer)
        .y_grid_spacer(log_paper_spacer)
        .y_axis_formatter(plot::log10_ticks)
        .custom_x_axes(if size.x < plot::NARROW_PLOT {
            // Every other decade, closer together: a narrow plot still reads its τ.
            let every_other = |mark: egui_plot::GridMark, range: &std::ops::RangeInclusive<f64>| {
                if (mark.value.round() as i64).rem_euclid(2) == 0 {
                    plot::log10_ticks(mark, range)
                } else {
                    String::new()
                }
            };
            plot::narrow_x_axis("τ [s]".into(), every_other, 20.0)
        } else {
            vec![egui_plot::AxisHints::new_x().label("τ [s]").formatter(plot::log10_ticks)]
        })
        .label_formatter(move |hover| match hover {
            egui_plot::HoverPosition::NearDataPoint { plot_name, position, .. } => Some(format!(
                "{plot_name}\nτ = {} s\nσ = {} {unit}",
                format_number(10f64.powf(position.x)),
                format_number(10f64.powf(position.y))
            )),
            egui_plot::HoverPosition::Elsewhere { .. } => None,
        })
        .show(ui, |plot_ui| {
            if !x_lo.is_finite() {
                return;
            }
            let [x0, x1] = log_range(x_lo, x_hi, 0.05);
            let [y0, y1] = log_range(y_lo, y_hi, 0.08);
            // Intervals first, under every line; then the guides; the curves on top.
            for (v, c) in &series {
                let pts: Vec<(f64, f64, f64)> = c
                    .tau_s
                    .iter()
                    .enumerate()
                    .filter_map(|(i, &tau)| {
                        let (lo, hi) = (c.adev_lo[i][axis], c.adev_hi[i][axis]);
                        (tau > 0.0 && lo > 0.0 && hi >= lo && hi.is_finite()).then(|| (tau.log10(), lo.log10(), hi.log10()))
                    })
                    .collect();
                if pts.len() >= 2 {
                    let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
                    let los: Vec<f64> = pts.iter().map(|p| p.1).collect();
                    let his: Vec<f64> = pts.iter().map(|p| p.2).collect();
                    let fill = plot::variant_color(*v, dark).gamma_multiply(0.16);
                    plot_ui.add(FilledArea::new(format!("{} interval", v.label()), &xs, &los, &his).fill_color(fill).allow_hover(false));
                }
            }
            if let Some(r) = reference {
                let color = reference_color(dark);
                for (value, tau, slope, what) in [(r.n(sensor), TAU_N_S, -0.5, "N"), (r.k(sensor), TAU_K_S, 0.5, "K")] {
                    if let Some(pts) = value.and_then(|x| slope_line(x, tau, slope, x0, x1)) {
                        plot_ui.line(
                            plot::line(&format!("{} {what}", r.source), pts, color, 1.4)
                                .style(LineStyle::Dashed { length: 10.0 })
                                .allow_hover(false),
                        );
                    }
                }
            }
            for (v, c) in &series {
                let color = plot::variant_color(*v, dark).gamma_multiply(0.75);
                let fit = &c.fit;
                for (value, tau, slope, what, param) in
                    [(fit.noise_density[axis], TAU_N_S, -0.5, "−½ line", "N"), (fit.random_walk[axis], TAU_K_S, 0.5, "+½ line", "K")]
                {
                    if let Some(pts) = slope_line(value, tau, slope, x0, x1) {
                        let name = format!("{} fitted {what} ({param})", v.label());
                        plot_ui.line(plot::line(&name, pts, color, 1.0).style(LineStyle::Dotted { spacing: 5.0 }).allow_hover(false));
                        // Where the value is read.
                        let at = PlotPoint::new(tau.log10(), value.log10());
                        plot_ui.points(
                            egui_plot::Points::new(format!("{}: {param} read here", v.label()), egui_plot::PlotPoints::Owned(vec![at]))
                                .color(color)
                                .radius(2.5),
                        );
                    }
                }
            }
            for (v, c) in &series {
                let pts = log_points(c, |i| c.adev[i][axis]);
                plot_ui.line(plot::variant_line(*v, pts, dark));
            }
            plot_ui.set_plot_bounds(PlotBounds::from_min_max([x0, y0], [x1, y1]));
        });
}

/// The fitted N, K and B of `sensor` per axis and shown variant, beside the reference's N, K.
pub fn fit_table_ui(ui: &mut Ui, report: &AllanReport, sensor: Sensor, shown: &[Variant], reference: Option<&Reference>, dark: bool) {
    let [_, n_unit, k_unit, b_unit] = allan::units(sensor);
    let per = report.curves(sensor);
    let title = match sensor {
        Sensor::Gyro => "Gyroscope",
        Sensor::Acc => "Accelerometer",
    };
    ui.label(RichText::new(format!("{title}: fitted noise, continuous-time")).strong());
    // (value, joint fit, whether the value is only an upper bound: no stretch of the line's slope).
    type Pick = fn(&allan::NoiseFit, usize) -> (f64, f64, bool);
    let rows: [(String, Pick, Option<f64>); 3] = [
        (
            format!("N white-noise density [{n_unit}]"),
            |f, a| (f.noise_density[a], f.joint.noise_density[a], f.noise_density_bound[a]),
            reference.and_then(|r| r.n(sensor)),
        ),
        (
            format!("K bias random walk [{k_unit}]"),
            |f, a| (f.random_walk[a], f.joint.random_walk[a], f.random_walk_bound[a]),
            reference.and_then(|r| r.k(sensor)),
        ),
        (
            format!("B bias instability [{b_unit}]"),
            |f, a| (f.bias_instability[a], f.joint.bias_instability[a], f.bias_instability_bound[a]),
            None,
        ),
    ];
    for (label, pick, reference_value) in &rows {
        ui.label(RichText::new(label).small().strong());
        // One grid per quantity, with fixed columns, so that the three line up.
        egui::Grid::new(("allan-fit", sensor.key(), label.as_str())).striped(true).num_columns(4).min_col_width(74.0).show(ui, |ui| {
            ui.label("");
            for a in AXES {
                ui.label(RichText::new(a).small().strong());
            }
            ui.end_row();
            for &v in shown {
                ui.label(variant_label(v, dark));
                for axis in 0..3 {
                    match per.get(v) {
                        Some(c) => {
                            let (x, joint, bound) = pick(&c.fit, axis);
                            let finite = |x: f64| x.is_finite().then_some(x);
                            let text = if bound { format!("< {}", number(finite(x))) } else { number(finite(x)) };
                            let why = if bound { "\nan upper bound only: the curve has no stretch of this line's slope" } else { "" };
                            ui.label(RichText::new(text).monospace().size(12.0))
                                .on_hover_text(format!("joint weighted least-squares fit: {}{why}", number(finite(joint))));
                        }
                        None => {
                            ui.label(RichText::new("—").monospace().size(12.0));
                        }
                    }
                }
                ui.end_row();
            }
            if let (Some(r), Some(x)) = (reference, reference_value) {
                ui.label(RichText::new(r.source).small().italics());
                for _ in 0..3 {
                    ui.label(RichText::new(number(Some(*x))).monospace().size(12.0).italics());
                }
                ui.end_row();
            }
        });
        ui.add_space(2.0);
    }
    for v in Variant::MEASURED {
        if let Some(why) = per.missing.get(&v) {
            ui.label(RichText::new(format!("{}: {why}", v.label())).small().weak());
        }
    }
}

/// The numbers behind the figure, one row each: every σ(τ) point with its interval, and every
/// fitted value (continuous-time, units in each row), beside the reference's.
pub fn csv(data: &SequenceData, report: &AllanReport) -> String {
    let signal = match report.signal {
        AllanSignal::Error => "error_x_minus_pgt",
        AllanSignal::Raw => "signal_x",
    };
    let mut s = String::from("signal,sensor,variant,axis,quantity,tau_s,value,unit\n");
    let reference = Reference::of(data, report);
    for sensor in Sensor::ALL {
        let [sigma, n_unit, k_unit, b_unit] = allan::ascii_units(sensor);
        let per = report.curves(sensor);
        for v in Variant::MEASURED {
            let Some(c) = per.get(v) else { continue };
            for (axis, a) in AXES.iter().enumerate() {
                for (i, tau) in c.tau_s.iter().enumerate() {
                    for (what, x) in [("adev", c.adev[i][axis]), ("adev_lo", c.adev_lo[i][axis]), ("adev_hi", c.adev_hi[i][axis])] {
                        let _ = writeln!(s, "{signal},{},{},{a},{what},{tau},{x},{sigma}", sensor.key(), v.key());
                    }
                }
                let f = &c.fit;
                for (what, x, unit) in [
                    ("noise_density_N_continuous", f.noise_density[axis], n_unit),
                    ("random_walk_K_continuous", f.random_walk[axis], k_unit),
                    ("bias_instability_B", f.bias_instability[axis], b_unit),
                    ("joint_fit_noise_density_N_continuous", f.joint.noise_density[axis], n_unit),
                    ("joint_fit_random_walk_K_continuous", f.joint.random_walk[axis], k_unit),
                    ("joint_fit_bias_instability_B", f.joint.bias_instability[axis], b_unit),
                ] {
                    let _ = writeln!(s, "{signal},{},{},{a},{what},,{x},{unit}", sensor.key(), v.key());
                }
            }
        }
        if let Some(r) = &reference {
            let source = r.source.split(' ').next().unwrap_or(r.source);
            for (what, x, unit) in [("noise_density_N_continuous", r.n(sensor), n_unit), ("random_walk_K_continuous", r.k(sensor), k_unit)]
            {
                if let Some(x) = x {
                    let _ = writeln!(s, "{signal},{},{source},all,{what},,{x},{unit}", sensor.key());
                }
            }
        }
    }
    s
}

/// The CSV of the selected sequence's figure, computing the report (at once) for `signal`.
pub fn figure_csv(data: &SequenceData, signal: AllanSignal) -> String {
    match &data.prepared {
        Some(p) => csv(data, &allan::of_prepared(p, signal)),
        None => String::from("signal,sensor,variant,axis,quantity,tau_s,value,unit\n"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guide_lines_pass_through_their_reading_points() {
        let k = 2e-3;
        let pts = slope_line(k, TAU_K_S, 0.5, -2.0, 1.0).expect("a line");
        let slope = (pts[1].y - pts[0].y) / (pts[1].x - pts[0].x);
        assert!((slope - 0.5).abs() < 1e-12, "slope {slope}");
        let at_3s = pts[0].y + slope * (TAU_K_S.log10() - pts[0].x);
        assert!((10f64.powf(at_3s) / k - 1.0).abs() < 1e-12, "K is read at τ = 3 s");
        let n = slope_line(1.7e-4, TAU_N_S, -0.5, -2.0, 1.0).expect("a line");
        assert!(((n[1].y - n[0].y) / 3.0 + 0.5).abs() < 1e-12, "slope −½");
        assert!((10f64.powf(n[0].y - 0.5 * (0.0 - n[0].x)) / 1.7e-4 - 1.0).abs() < 1e-12, "N is read at τ = 1 s");
        // No line for a value the fit could not give.
        assert!(slope_line(0.0, TAU_N_S, -0.5, 0.0, 1.0).is_none());
        assert!(slope_line(f64::NAN, TAU_N_S, -0.5, 0.0, 1.0).is_none());
    }

    #[test]
    fn log_paper_marks_decades_and_their_multiples() {
        let marks = log_paper_spacer(GridInput { bounds: (-2.3, 1.1), base_step_size: 0.01 });
        let decades: Vec<f64> = marks.iter().filter(|m| m.step_size > 1.0).map(|m| m.value).collect();
        assert_eq!(decades, vec![-2.0, -1.0, 0.0, 1.0]);
        assert!(marks.iter().any(|m| (m.value - 2f64.log10()).abs() < 1e-12), "a line at 2 s");
        assert!(marks.iter().all(|m| (-2.3..=1.1).contains(&m.value)));
        // A narrow range is widened to a whole decade, so that it has a labelled power of ten.
        let [lo, hi] = log_range(-3.2, -3.1, 0.0);
        assert!((hi - lo - 1.0).abs() < 1e-12 && lo.ceil() <= hi);
    }
}
