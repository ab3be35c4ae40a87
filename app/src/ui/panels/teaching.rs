//! Teaching mode: sliders for the sensor error model of a 60 s synthetic flight; every change is
//! regenerated and evaluated on a worker (debounced) and every view updates, so a student sees
//! how 0.01 rad/s of gyroscope bias becomes metres of position error. "Train NN for this unit"
//! trains the calibrators on a few short flights of the sliders' unit, on a worker, so that the
//! lesson "a calibrator learns one unit" can be seen both ways.

use driftlab_engine::allan::AllanSignal;
use driftlab_engine::dataset::synthetic::{self, SensorErrors, SyntheticConfig};
use driftlab_engine::progress::Observer as _;
use driftlab_engine::{Prepared, Sensor, Variant};
use egui::{RichText, Ui};
use egui_plot::PlotPoint;
use std::sync::Arc;

use crate::ui::calibrators::{CalibratorBackend, CalibratorInfo, TrainRequest};
use crate::ui::decimate::LineCache;
use crate::ui::jobs::{Job, JobObserver};
use crate::ui::plot;
use crate::ui::views::allan::{self as noise, AllanCache, Reference};
use crate::ui::views::position::{ate_heatmap_ui, metres};
use crate::ui::views::{number, ViewCtx, AXES};
use crate::ui::workspace::{Opened, Opening, SequenceData, Source};

/// Name of the teaching flight in the sequence list.
pub const TEACHING_NAME: &str = "teaching (synthetic, 60 s)";

/// Seconds without a change before the flight is regenerated.
pub const DEBOUNCE_S: f64 = 0.25;

/// The flight of teaching mode: a 60 s ADIS16448-like flight.
pub fn teaching_config() -> SyntheticConfig {
    SyntheticConfig { name: TEACHING_NAME.to_string(), duration_s: 60.0, ..SyntheticConfig::adis16448(7) }
}

/// Flights of the sliders' unit that "Train NN for this unit" trains on.
pub const RETRAIN_FLIGHTS: u64 = 3;
/// Length of each of those flights, s: short, so that an epoch takes a fraction of a second.
pub const RETRAIN_FLIGHT_S: f64 = 20.0;
/// Epochs of the gyroscope network, then of the accelerometer network: enough to learn a
/// constant bias, scale and misalignment, few enough for seconds to tens of seconds on two cores.
pub const RETRAIN_EPOCHS: [u32; 2] = [60, 90];
/// Adam's learning rate of the retraining (the papers' 0.01).
pub const RETRAIN_LEARNING_RATE: f64 = 0.01;

/// What a retraining for the sliders' unit did.
#[derive(Debug, Clone)]
pub struct Retrained {
    /// The error model it trained for (the sliders when it started).
    pub unit: SyntheticConfig,
    /// The new gyroscope network.
    pub gyro: CalibratorInfo,
    /// The new accelerometer network; `None` when cancelled before it.
    pub acc: Option<CalibratorInfo>,
    /// Whether the user stopped it (the networks trained so far serve NN).
    pub cancelled: bool,
    /// Wall time, s.
    pub seconds: f64,
}

/// Where "Train NN for this unit" stands.
pub enum Retrain {
    /// Not started.
    Idle,
    /// Training on a worker, with progress and Cancel.
    Running(Job<anyhow::Result<Retrained>>),
    /// Done: NN uses the networks it trained.
    Done(Box<Retrained>),
    /// Failed or stopped before any network changed: why.
    Failed(String),
}

/// Teaching mode's sliders, debounce and worker.
pub struct TeachingView {
    /// The error model the sliders edit.
    pub config: SyntheticConfig,
    /// The misalignment pattern the misalignment slider scales (unit largest entry).
    gyro_pattern: [[f64; 3]; 3],
    acc_pattern: [[f64; 3]; 3],
    /// Misalignment magnitudes, rad.
    pub misalignment: [f64; 2],
    /// When the sliders last changed (egui time, s), if not yet evaluated.
    pub dirty_since: Option<f64>,
    job: Option<Job<Opened>>,
    cache: LineCache,
    /// "Train NN for this unit".
    pub retrain: Retrain,
    /// The app's calibrators, as last handed to [`TeachingView::poll`] (the view's `ui` has none).
    backend: Option<Arc<dyn CalibratorBackend>>,
    /// Set when trained networks replaced the calibrators: the app re-evaluates every loaded
    /// sequence, so that no view shows NN of the networks before.
    pub nn_changed: bool,
    /// "still flight (no motion)": the body hovers in place (motion 0, the motion slider kept),
    /// and the dashboard shows the Allan deviation instead of the ATE matrix.
    pub still: bool,
    /// Allan reports of the teaching flights, by flight.
    pub allan: AllanCache,
}

fn pattern(m: &[[f64; 3]; 3]) -> ([[f64; 3]; 3], f64) {
    let max = m.iter().flatten().fold(0.0_f64, |a, b| a.max(b.abs())).max(1e-12);
    (m.map(|row| row.map(|x| x / max)), max)
}

impl Default for TeachingView {
    fn default() -> Self {
        let config = teaching_config();
        let (gyro_pattern, g) = pattern(&config.gyro.misalignment);
        let (acc_pattern, a) = pattern(&config.acc.misalignment);
        TeachingView {
            config,
            gyro_pattern,
            acc_pattern,
            misalignment: [g, a],
            dirty_since: None,
            job: None,
            cache: LineCache::default(),
            retrain: Retrain::Idle,
            backend: None,
            nn_changed: false,
            still: false,
            allan: AllanCache::default(),
        }
    }
}

impl TeachingView {
    /// Whether a regeneration or a retraining is running.
    pub fn busy(&self) -> bool {
        self.job.is_some() || matches!(self.retrain, Retrain::Running(_))
    }

    /// Marks the model changed at time `now_s`.
    pub fn touch(&mut self, now_s: f64) {
        self.dirty_since = Some(now_s);
    }

    /// Starts regenerating when the sliders have been still for [`DEBOUNCE_S`]; returns the new
    /// flight when a run has ended. Call every frame.
    pub fn poll(&mut self, now_s: f64, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) -> Option<Opened> {
        self.backend = Some(backend.clone());
        if let Retrain::Running(job) = &mut self.retrain {
            if let Some(result) = job.poll() {
                self.retrain_ended(result, now_s);
            } else if job.is_finished() {
                self.retrain = Retrain::Failed("the training worker stopped without a result".into());
            }
        }
        let mut out = None;
        if let Some(job) = self.job.as_mut() {
            if let Some(opened) = job.poll() {
                out = Some(opened);
                self.job = None;
            } else if job.is_finished() {
                self.job = None;
            }
        }
        if self.job.is_none() {
            if let Some(t) = self.dirty_since {
                if now_s - t >= DEBOUNCE_S {
                    self.dirty_since = None;
                    self.start(backend, repaint);
                } else if let Some(ctx) = &repaint {
                    ctx.request_repaint_after(std::time::Duration::from_secs_f64(DEBOUNCE_S));
                }
            }
        }
        out
    }

    /// The flight the sliders describe.
    pub fn flight_config(&self) -> SyntheticConfig {
        let mut config = self.config.clone();
        config.gyro.misalignment = self.gyro_pattern.map(|r| r.map(|x| x * self.misalignment[0]));
        config.acc.misalignment = self.acc_pattern.map(|r| r.map(|x| x * self.misalignment[1]));
        if self.still {
            config.motion = 0.0;
        }
        config
    }

    /// Regenerates and evaluates the flight on a worker now.
    pub fn start(&mut self, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) {
        self.backend = Some(backend.clone());
        let sources = vec![Source::Synthetic(Box::new(self.flight_config()))];
        self.job = Some(Opening::start("teaching", repaint, sources, Default::default(), backend.calibrator_sets()));
    }

    /// Starts "Train NN for this unit" on a worker: see [`retrain_for_unit`].
    pub fn start_retrain(&mut self, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) {
        let (backend, unit) = (backend.clone(), self.flight_config());
        self.retrain =
            Retrain::Running(Job::start("training NN for this unit", repaint, move |obs| retrain_for_unit(&*backend, &unit, obs)));
    }

    /// Waits for a running retraining and takes its result (tests and headless use); the
    /// flight is then regenerated by the next [`TeachingView::poll`] or the app's `wait_idle`.
    pub fn wait_retrain(&mut self, timeout: std::time::Duration) {
        if let Retrain::Running(job) = &mut self.retrain {
            match job.wait(timeout) {
                Some(result) => self.retrain_ended(result, f64::NEG_INFINITY),
                None => self.retrain = Retrain::Failed(format!("training took longer than {} s", timeout.as_secs())),
            }
        }
    }

    /// Takes a retraining's result; when NN changed, the flight is evaluated again at once.
    fn retrain_ended(&mut self, result: anyhow::Result<Retrained>, now_s: f64) {
        self.retrain = match result {
            Ok(done) => {
                self.dirty_since = Some(now_s - DEBOUNCE_S);
                self.nn_changed = true;
                Retrain::Done(Box::new(done))
            }
            Err(e) => Retrain::Failed(format!("{e:#}")),
        };
    }

    /// Waits for a running regeneration (tests and headless use).
    pub fn wait(&mut self, timeout: std::time::Duration) -> Option<Opened> {
        let out = self.job.as_mut().and_then(|j| j.wait(timeout));
        self.job = None;
        out
    }

    /// The sliders and a live dashboard of the teaching flight (when it is the selected sequence).
    pub fn ui(&mut self, ui: &mut Ui, ctx: Option<&mut ViewCtx<'_>>) {
        ui.label(RichText::new("Teaching: the sensor error model, live").heading().strong());
        ui.label(RichText::new("ũ = (S + N) u + b + n on a 60 s synthetic flight. Every change regenerates the flight and the whole evaluation; every view follows.").italics());
        let now = ui.input(|i| i.time);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(360.0);
                let mut changed = false;
                ui.horizontal(|ui| {
                    if ui.button("ADIS16448 (EuRoC)").clicked() {
                        // The unit's defaults; a still flight stays still.
                        *self = TeachingView {
                            job: self.job.take(),
                            still: self.still,
                            allan: std::mem::take(&mut self.allan),
                            ..TeachingView::default()
                        };
                        changed = true;
                    }
                    if ui.button("Ideal sensors").clicked() {
                        self.config.gyro = SensorErrors::IDEAL;
                        self.config.acc = SensorErrors::IDEAL;
                        self.misalignment = [0.0, 0.0];
                        changed = true;
                    }
                    if ui.button("Only 0.01 rad/s gyro bias").clicked() {
                        self.config.gyro = SensorErrors { bias: [0.0, 0.0, 0.01], ..SensorErrors::IDEAL };
                        self.config.acc = SensorErrors::IDEAL;
                        self.misalignment = [0.0, 0.0];
                        changed = true;
                    }
                });
                changed |= sensor_sliders_ui(
                    ui,
                    "Gyroscope",
                    "rad/s",
                    &mut self.config.gyro,
                    &mut self.misalignment[0],
                    [0.1, 0.02, 0.01, 2e-3, 2e-4],
                );
                changed |= sensor_sliders_ui(
                    ui,
                    "Accelerometer",
                    "m/s²",
                    &mut self.config.acc,
                    &mut self.misalignment[1],
                    [0.5, 0.02, 0.01, 0.02, 0.02],
                );
                ui.horizontal(|ui| {
                    changed |= ui
                        .checkbox(&mut self.still, "still flight (no motion)")
                        .on_hover_text("the body hovers in place: the error's Allan deviation shows noise and random walk alone")
                        .changed();
                });
                ui.horizontal(|ui| {
                    let l = ui.label("motion");
                    changed |=
                        ui.add_enabled(!self.still, egui::Slider::new(&mut self.config.motion, 0.0..=2.0)).labelled_by(l.id).changed();
                    let l = ui.label("seed");
                    changed |= ui.add(egui::DragValue::new(&mut self.config.seed).range(0..=999)).labelled_by(l.id).changed();
                });
                if changed {
                    self.touch(now);
                }
                ui.horizontal(|ui| {
                    if self.job.is_some() || self.dirty_since.is_some() {
                        ui.spinner();
                        ui.label("regenerating…");
                    } else {
                        ui.label(RichText::new("up to date").weak());
                    }
                });
                ui.separator();
                self.retrain_ui(ui);
            });
            ui.separator();
            ui.vertical(|ui| match ctx {
                Some(ctx) if ctx.data.name() == TEACHING_NAME => self.dashboard_ui(ui, ctx),
                _ => {
                    ui.label("Select the teaching flight in the sequence list to see it here (it is selected when it is regenerated).");
                }
            });
        });
    }

    fn dashboard_ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        let dark = ctx.dark();
        let e = &data.evaluation;
        let Some(curves) = data.curves() else { return };
        egui::Grid::new("teaching-numbers").num_columns(4).striped(true).show(ui, |ui| {
            ui.label("");
            for v in Variant::MEASURED {
                ui.label(crate::ui::views::variant_label(v, dark));
            }
            ui.end_row();
            ui.label("AOE [°]");
            for v in Variant::MEASURED {
                ui.monospace(number(e.orientation.aoe_deg.get(v).copied()));
            }
            ui.end_row();
            ui.label("AVE [m/s]");
            for v in Variant::MEASURED {
                ui.monospace(number(e.velocity.ave.get(v).copied()));
            }
            ui.end_row();
            ui.label("ATE 60 s, same acc & gyro");
            for v in Variant::MEASURED {
                ui.monospace(e.position.ate_60s.get(v, v).map_or("—".into(), |x| metres(*x)));
            }
            ui.end_row();
        });
        if let Some(why) = nn_worse_note(e) {
            // Trained here for these very sliders, "another unit" is no longer the reason.
            let trained_for_these = matches!(&self.retrain, Retrain::Done(d) if same_unit(&d.unit, &self.flight_config()));
            let why = if trained_for_these {
                "NN is still worse than RAW somewhere here, although trained for this unit: a few seconds of training on a minute \
                 of flight is not always enough for both networks (a calibrator is only as good as its training)."
                    .to_string()
            } else {
                why
            };
            ui.label(RichText::new(why).color(ui.visuals().warn_fg_color));
        }
        let w = ui.available_width();
        let h = ((ui.available_height() - 40.0) / 2.0).max(140.0);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(w * 0.5);
                ui.label(RichText::new("orientation error over time").strong());
                let x_range = ctx.cursor.shown_range(data.duration_s());
                let cursor = &*ctx.cursor;
                let resp =
                    plot::time_plot("teaching-orientation", "orientation error [°]").width(w * 0.5 - 8.0).height(h).show(ui, |plot_ui| {
                        let cols = plot::columns(plot_ui);
                        let mut fit = plot::YFit::default();
                        for v in Variant::MEASURED {
                            let Some(err) = curves.orientation_error_deg.get(&v) else { continue };
                            let pts = self.cache.min_max(data.id, v.key(), &curves.time_s[..err.len()], |i| err[i], x_range, cols);
                            fit.add(&pts, x_range);
                            plot_ui.line(plot::variant_line(v, pts, dark));
                        }
                        plot::time_plot_overlay(plot_ui, cursor, x_range, fit);
                    });
                plot::time_plot_interaction(&resp, ctx.cursor);
                ui.label(RichText::new("trajectory from above").strong());
                ui.horizontal_wrapped(|ui| {
                    plot::key_swatch_ui(ui, "GT", plot::truth_color(dark), plot::TRUTH_WIDTH, false);
                    for &(acc, gyro) in &ctx.settings.combos {
                        if curves.position.contains_key(&(acc, gyro)) {
                            plot::combo_swatch_ui(ui, acc, gyro, dark);
                        }
                    }
                });
                top_view_ui(ui, data, &ctx.settings.combos, dark, w * 0.5 - 8.0, (ui.available_height() - 8.0).min(h).max(120.0));
            });
            ui.vertical(|ui| {
                if self.still {
                    self.still_noise_ui(ui, ctx);
                    return;
                }
                ui.label(RichText::new("ATE over 60 s, m (click a cell to draw it)").strong());
                if let Some((acc, gyro)) = ate_heatmap_ui(ui, e, w * 0.48, (h * 2.0).min(w * 0.45), dark, &ctx.settings.combos) {
                    ctx.settings.toggle_combo(acc, gyro);
                }
                ui.label(
                    RichText::new(
                        "\"still flight (no motion)\", left, shows the noise and random-walk sliders in the Allan deviation here; \
                         every sequence's, all axes: the Noise (Allan) view.",
                    )
                    .weak(),
                );
            });
        });
    }
}

impl TeachingView {
    /// The still flight's noise: the Allan deviation of X − PGT on axis x of both sensors (the
    /// sliders set all three axes alike), with the sliders' N and K as reference lines, and the
    /// fitted N and K beside the sliders' values. Computed on a worker, once per flight.
    fn still_noise_ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let (data, dark) = (ctx.data, ctx.dark());
        // What is left of the row, so that nothing is cut at the window's edge.
        let w = ui.available_width() - 4.0;
        ui.label(RichText::new("Noise of the still flight: Allan deviation of X − PGT, axis x").strong());
        self.allan.retain_loaded(ctx.workspace);
        let entry = ctx.workspace.entries.iter().find(|e| e.id == data.id).cloned();
        let report = entry.and_then(|e| self.allan.report(&e, AllanSignal::Error, Some(ui.ctx()), false));
        let Some(report) = report else {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("computing the Allan deviation…");
            });
            return;
        };
        let reference = Reference::of(data, &report).map(|r| Reference { source: "sliders", ..r });
        ui.horizontal_wrapped(|ui| {
            ui.set_max_width(w);
            crate::ui::views::variant_key_ui(ui, &Variant::MEASURED, dark, &|v| crate::ui::views::why_missing(data, Sensor::Gyro, v));
            noise::guide_key_ui(ui, dark, reference.as_ref(), true);
        });
        // Each sensor: its name, the plot, the two-row table under it; the caption at the end.
        let plot_h = ((ui.available_height() - 2.0 * 84.0 - 24.0) / 2.0).clamp(110.0, 320.0);
        for sensor in [Sensor::Gyro, Sensor::Acc] {
            ui.label(RichText::new(format!("{} x", sensor.quantity())).strong());
            let id = format!("teaching-allan-{}", sensor.key());
            noise::adev_plot_ui(ui, &id, &report, sensor, 0, &Variant::MEASURED, reference.as_ref(), dark, egui::vec2(w, plot_h));
            still_fit_ui(ui, &report, sensor, reference.as_ref(), dark);
        }
        ui.add(
            egui::Label::new(
                RichText::new(
                    "Continuous-time (Kalibr) units. 60 s of flight reach τ = 6 s: a large random walk shows, a small one not yet.",
                )
                .small(),
            )
            .wrap(),
        );
    }
}

/// Fitted N and K on axis x of `sensor`, per variant, beside the sliders' values.
fn still_fit_ui(ui: &mut Ui, report: &driftlab_engine::allan::AllanReport, sensor: Sensor, reference: Option<&Reference>, dark: bool) {
    let [_, n_unit, k_unit, _] = driftlab_engine::allan::units(sensor);
    let per = report.curves(sensor);
    let finite = |x: f64| x.is_finite().then_some(x);
    egui::Grid::new(("teaching-allan-fit", sensor.key())).striped(true).num_columns(5).show(ui, |ui| {
        ui.label("");
        for v in Variant::MEASURED {
            ui.label(crate::ui::views::variant_label(v, dark));
        }
        ui.label(RichText::new(reference.map_or("", |r| r.source)).italics());
        ui.end_row();
        type Pick = fn(&driftlab_engine::allan::NoiseFit) -> f64;
        let rows: [(String, Pick, Option<f64>); 2] = [
            (format!("N [{n_unit}]"), |f| f.noise_density[0], reference.and_then(|r| r.n(sensor))),
            (format!("K [{k_unit}]"), |f| f.random_walk[0], reference.and_then(|r| r.k(sensor))),
        ];
        for (label, pick, slider) in rows {
            ui.label(RichText::new(label).small());
            for v in Variant::MEASURED {
                ui.label(RichText::new(number(per.get(v).and_then(|c| finite(pick(&c.fit))))).monospace().size(12.0));
            }
            ui.label(RichText::new(number(slider)).monospace().size(12.0).italics());
            ui.end_row();
        }
    });
}

impl TeachingView {
    /// "Train NN for this unit": the button (disabled, with the reason, without calibrators),
    /// what it does, its progress and Cancel, and what it did.
    fn retrain_ui(&mut self, ui: &mut Ui) {
        ui.label(RichText::new("Calibration for this unit").strong());
        let status = self.backend.as_ref().map_or_else(|| Err("the calibrators are not ready yet".to_string()), |b| b.status());
        // The browser runs the networks but cannot train them: say so before the click.
        let status =
            if cfg!(target_arch = "wasm32") { status.and(Err(crate::ui::calibrators::NO_TRAINING_WEB.to_string())) } else { status };
        let running = matches!(self.retrain, Retrain::Running(_));
        ui.horizontal(|ui| {
            let button = ui.add_enabled(status.is_ok() && !running, egui::Button::new("Train NN for this unit"));
            let button = match &status {
                Err(why) => button.on_disabled_hover_text(why.as_str()),
                Ok(()) => button,
            };
            if button.clicked() {
                if let Some(backend) = self.backend.clone() {
                    self.start_retrain(&backend, Some(ui.ctx().clone()));
                }
            }
            if let Retrain::Running(job) = &self.retrain {
                if ui.add_enabled(!job.is_cancelling(), egui::Button::new("Cancel training")).clicked() {
                    job.cancel();
                }
            }
        });
        let [gyro_epochs, acc_epochs] = RETRAIN_EPOCHS;
        ui.label(
            RichText::new(format!(
                "Generates {RETRAIN_FLIGHTS} flights of {RETRAIN_FLIGHT_S:.0} s with the sliders' error model (other seeds than this \
                 flight's), trains the gyroscope network ({gyro_epochs} epochs) and then the accelerometer network on it \
                 ({acc_epochs} epochs), and evaluates this flight again. Like Calibrators → Train, the new networks then serve NN for \
                 every sequence, replacing the bundled ones; other loaded sequences use them when next evaluated."
            ))
            .weak(),
        );
        if let Err(why) = &status {
            ui.label(RichText::new(why).color(ui.visuals().warn_fg_color));
        }
        match &self.retrain {
            Retrain::Idle => {}
            Retrain::Running(job) => {
                let p = job.progress();
                let stage = if p.done < RETRAIN_FLIGHTS {
                    "generating flights"
                } else if p.done < RETRAIN_FLIGHTS + u64::from(gyro_epochs) {
                    "gyroscope network"
                } else {
                    "accelerometer network"
                };
                ui.add(egui::ProgressBar::new(p.fraction()).show_percentage().text(format!("{stage}: {}", p.what)));
            }
            Retrain::Done(done) => {
                let networks = if done.acc.is_some() { "gyroscope and accelerometer networks" } else { "gyroscope network" };
                let mut text = format!("NN: {networks} trained here for this unit in {:.0} s", done.seconds);
                if done.cancelled {
                    text += if done.acc.is_some() {
                        " (stopped early: the accelerometer network as far as it got)"
                    } else {
                        " (stopped early: the gyroscope network as far as it got; no accelerometer network, so NN has no acceleration)"
                    };
                }
                ui.label(text);
                if !same_unit(&done.unit, &self.flight_config()) {
                    ui.label(RichText::new("The sliders have changed since: NN still calibrates the unit it was trained for.").weak());
                }
            }
            Retrain::Failed(why) => {
                ui.label(RichText::new(why).color(ui.visuals().error_fg_color));
            }
        }
    }
}

/// Whether two flights' configurations describe the same unit and motion (seeds aside).
fn same_unit(a: &SyntheticConfig, b: &SyntheticConfig) -> bool {
    (a.gyro, a.acc, a.motion) == (b.gyro, b.acc, b.motion)
}

/// Trains NN for the unit `unit` describes, through `backend` (what Calibrators → Train does):
/// [`RETRAIN_FLIGHTS`] flights of [`RETRAIN_FLIGHT_S`] with its error model and other seeds,
/// the gyroscope network on them, then the accelerometer network on the new gyroscope network.
/// Progress spans the three stages; a cancel between stages stops before the next.
pub fn retrain_for_unit(backend: &dyn CalibratorBackend, unit: &SyntheticConfig, observer: &JobObserver) -> anyhow::Result<Retrained> {
    let started = std::time::Instant::now();
    let [gyro_epochs, acc_epochs] = RETRAIN_EPOCHS.map(u64::from);
    let mut flights = Vec::new();
    for k in 0..RETRAIN_FLIGHTS {
        anyhow::ensure!(!observer.is_cancelled(), "cancelled before training: NN is unchanged");
        observer.stage(0, gyro_epochs + acc_epochs).progress(k, RETRAIN_FLIGHTS, &format!("flight {} of {RETRAIN_FLIGHTS}", k + 1));
        // Seeds far from the sliders' (0–999), so the teaching flight is never trained on.
        let config = SyntheticConfig {
            name: format!("teaching unit: training flight {}", k + 1),
            seed: 10_000 + 10 * unit.seed + k,
            duration_s: RETRAIN_FLIGHT_S,
            ..unit.clone()
        };
        let sequence = synthetic::generate(&config);
        let prepared = Prepared::new(&sequence)?;
        let evaluation = driftlab_engine::report::evaluate_biases_only(&sequence, "a training flight, not evaluated");
        // Never shown, so outside the workspace's ids.
        flights.push(Arc::new(SequenceData { id: u64::MAX - k, sequence, prepared: Some(prepared), evaluation }));
    }
    anyhow::ensure!(!observer.is_cancelled(), "cancelled before training: NN is unchanged");
    let names: Vec<String> = flights.iter().map(|f| f.name().to_string()).collect();
    let request = |sensor, epochs| TrainRequest { sensor, sequences: names.clone(), epochs, learning_rate: RETRAIN_LEARNING_RATE };
    let gyro = backend.train(&flights, &request(Sensor::Gyro, RETRAIN_EPOCHS[0]), &observer.stage(RETRAIN_FLIGHTS, acc_epochs))?;
    let acc = if observer.is_cancelled() {
        None
    } else {
        Some(backend.train(&flights, &request(Sensor::Acc, RETRAIN_EPOCHS[1]), &observer.stage(RETRAIN_FLIGHTS + gyro_epochs, 0))?)
    };
    Ok(Retrained { unit: unit.clone(), gyro, acc, cancelled: observer.is_cancelled(), seconds: started.elapsed().as_secs_f64() })
}

/// Why NN can be worse than RAW here, when it is: the bundled networks were trained on flights
/// of one simulated unit and subtract *that* unit's errors, whatever the sliders say.
pub fn nn_worse_note(e: &driftlab_engine::Evaluation) -> Option<String> {
    let worse = |nn: Option<&f64>, raw: Option<&f64>| matches!((nn, raw), (Some(n), Some(r)) if *n > *r * 1.1 + 1e-9);
    let aoe = worse(e.orientation.aoe_deg.get(Variant::Nn), e.orientation.aoe_deg.get(Variant::Raw));
    let ate = worse(e.position.ate_60s.get(Variant::Nn, Variant::Nn), e.position.ate_60s.get(Variant::Raw, Variant::Raw));
    (aoe || ate).then(|| {
        "NN is worse than RAW here, and that is the lesson: a calibrator learns one unit. The networks behind NN were trained on \
         flights of another unit (the simulated ADIS16448 of the built-in flights, or the sliders as they were when you last \
         trained them here) and subtract that unit's bias, scale and misalignment, whatever the sliders say now. \
         Train them on flights of this unit (\"Train NN for this unit\", left) to see what calibration can do for it."
            .to_string()
    })
}

fn sensor_sliders_ui(ui: &mut Ui, title: &str, unit: &str, e: &mut SensorErrors, misalignment: &mut f64, ranges: [f64; 5]) -> bool {
    let [bias_r, scale_r, mis_r, noise_r, walk_r] = ranges;
    let mut changed = false;
    egui::CollapsingHeader::new(RichText::new(title).strong()).default_open(true).show(ui, |ui| {
        egui::Grid::new(("sliders", title)).num_columns(2).show(ui, |ui| {
            for (i, a) in AXES.iter().enumerate() {
                let l = ui.label(format!("bias {a} [{unit}]"));
                changed |= ui.add(egui::Slider::new(&mut e.bias[i], -bias_r..=bias_r).fixed_decimals(4)).labelled_by(l.id).changed();
                ui.end_row();
            }
            for (i, a) in AXES.iter().enumerate() {
                let l = ui.label(format!("scale error {a} [‰]"));
                let mut permille = e.scale[i] * 1e3;
                if ui.add(egui::Slider::new(&mut permille, -scale_r * 1e3..=scale_r * 1e3).fixed_decimals(1)).labelled_by(l.id).changed() {
                    e.scale[i] = permille / 1e3;
                    changed = true;
                }
                ui.end_row();
            }
            let l = ui.label("misalignment [mrad]");
            let mut mrad = *misalignment * 1e3;
            if ui.add(egui::Slider::new(&mut mrad, 0.0..=mis_r * 1e3).fixed_decimals(2)).labelled_by(l.id).changed() {
                *misalignment = mrad / 1e3;
                changed = true;
            }
            ui.end_row();
            let l = ui.label(format!("noise density [{unit}/√Hz]"));
            changed |= ui
                .add(egui::Slider::new(&mut e.noise_density, 0.0..=noise_r).logarithmic(true).smallest_positive(noise_r * 1e-3))
                .labelled_by(l.id)
                .changed();
            ui.end_row();
            let l = ui.label(format!("bias random walk [{unit}·√Hz]"));
            changed |= ui
                .add(egui::Slider::new(&mut e.bias_random_walk, 0.0..=walk_r).logarithmic(true).smallest_positive(walk_r * 1e-3))
                .labelled_by(l.id)
                .changed();
            ui.end_row();
        });
    });
    changed
}

/// Positions seen from above (x–y, equal scale): ground truth and the chosen combinations.
pub fn top_view_ui(ui: &mut Ui, data: &crate::ui::workspace::SequenceData, combos: &[(Variant, Variant)], dark: bool, w: f32, h: f32) {
    let Some(c) = data.curves() else { return };
    let stride = (c.position_truth.len() / 2000).max(1);
    let xy = |p: &[driftlab_engine::Vec3]| -> Vec<PlotPoint> { p.iter().step_by(stride).map(|p| PlotPoint::new(p[0], p[1])).collect() };
    plot::static_plot("top-view")
        .width(w)
        .height(h)
        .data_aspect(1.0)
        .x_axis_label("x [m]")
        .y_axis_label("y [m]")
        .x_grid_spacer(plot::nice_grid_spacer)
        .y_grid_spacer(plot::nice_grid_spacer)
        .x_axis_formatter(plot::step_ticks)
        .y_axis_formatter(plot::step_ticks)
        .show(ui, |plot_ui| {
            // The truth first, as a wide band the combinations are drawn over (its key is above).
            plot_ui.line(plot::truth_line(xy(&c.position_truth), dark));
            for &(acc, gyro) in combos {
                if let Some(p) = c.position.get(&(acc, gyro)) {
                    plot_ui.line(plot::combo_line(acc, gyro, xy(p), dark));
                }
            }
            // Frame on the ground truth: drifting estimates leave the picture, as they do in reality.
            let (lo, hi) = c.position_truth.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
            if lo[0].is_finite() {
                let pad = 0.5;
                plot_ui.set_plot_bounds(egui_plot::PlotBounds::from_min_max([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]));
            }
        });
}
