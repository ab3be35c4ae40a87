//! Noise (Allan): the overlapping Allan deviation σ(τ) of each variant's error X − PGT (or of the
//! signal itself, for static recordings), per sensor and axis on log-log axes, with its interval,
//! the fitted −½ and +½ lines, the reference values (`sensor.yaml`, or a synthetic flight's
//! exact model) and the fitted N, K, B in continuous-time (Kalibr) units.
//!
//! The analysis takes tens of milliseconds to a second per sequence, so it runs on a worker
//! ([`Job`](crate::platform::jobs::Job)) the first time a sequence is shown and is kept by sequence id
//! ([`AllanCache`]). In the browser a [`Job::start`](crate::platform::jobs::Job::start) job is one step
//! run by the frame after the spinner's, on the page's one thread: the same code, blocking that
//! one frame for the computation (a few tens of milliseconds for a EuRoC sequence). An exported
//! figure computes it at once.
//!
//! Here the figure, its reference values and its frame; the reports in `cache`, the plots in
//! `adev_plot`, the fit table and the CSV in `numbers`.

mod adev_plot;
mod cache;
mod numbers;

use std::sync::Arc;
use std::time::Duration;

use driftlab_engine::allan::{self, AllanReport, AllanSignal};
use driftlab_engine::{Sensor, Variant};
use egui::{Color32, RichText, Ui};

use super::{figure_title_ui, panels_beside_table_ui, unavailable_ui, variant_key_ui, why_missing, FigureDef, FigureView, ViewCtx, AXES};
use crate::model::workspace::SequenceData;

pub use adev_plot::{adev_plot_ui, guide_key_ui, log_paper_spacer};
pub use cache::AllanCache;
pub use numbers::{csv, figure_csv, fit_table_ui};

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
