//! Teaching mode: sliders for the sensor error model of a 60 s synthetic flight; every change is
//! regenerated and evaluated on a worker (debounced) and every view updates, so a student sees
//! how 0.01 rad/s of gyroscope bias becomes metres of position error.

use driftlab_engine::dataset::synthetic::{SensorErrors, SyntheticConfig};
use driftlab_engine::Variant;
use egui::{RichText, Ui};
use egui_plot::{Legend, Plot, PlotPoint};
use std::sync::Arc;

use super::position::{ate_heatmap_ui, metres};
use super::{number, ViewCtx, AXES};
use crate::ui::calibrators::CalibratorBackend;
use crate::ui::jobs::Job;
use crate::ui::plot::{self, LineCache};
use crate::ui::workspace::{Opened, Opening, Source};

/// Name of the teaching flight in the sequence list.
pub const TEACHING_NAME: &str = "teaching (synthetic, 60 s)";

/// Seconds without a change before the flight is regenerated.
pub const DEBOUNCE_S: f64 = 0.25;

/// The flight of teaching mode: a 60 s ADIS16448-like flight.
pub fn teaching_config() -> SyntheticConfig {
    SyntheticConfig { name: TEACHING_NAME.to_string(), duration_s: 60.0, ..SyntheticConfig::adis16448(7) }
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
        TeachingView { config, gyro_pattern, acc_pattern, misalignment: [g, a], dirty_since: None, job: None, cache: LineCache::default() }
    }
}

impl TeachingView {
    /// Whether a regeneration is running.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Marks the model changed at time `now_s`.
    pub fn touch(&mut self, now_s: f64) {
        self.dirty_since = Some(now_s);
    }

    /// Starts regenerating when the sliders have been still for [`DEBOUNCE_S`]; returns the new
    /// flight when a run has ended. Call every frame.
    pub fn poll(&mut self, now_s: f64, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) -> Option<Opened> {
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

    /// Regenerates and evaluates the flight on a worker now.
    pub fn start(&mut self, backend: &Arc<dyn CalibratorBackend>, repaint: Option<egui::Context>) {
        let mut config = self.config.clone();
        config.gyro.misalignment = self.gyro_pattern.map(|r| r.map(|x| x * self.misalignment[0]));
        config.acc.misalignment = self.acc_pattern.map(|r| r.map(|x| x * self.misalignment[1]));
        self.job = Some(Opening::start("teaching", repaint, vec![Source::Synthetic(Box::new(config))], backend.clone()));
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
                        *self = TeachingView { job: self.job.take(), ..TeachingView::default() };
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
                    let l = ui.label("motion");
                    changed |= ui.add(egui::Slider::new(&mut self.config.motion, 0.0..=2.0)).labelled_by(l.id).changed();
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
                ui.label(super::variant_label(v, dark));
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
        let w = ui.available_width();
        let h = ((ui.available_height() - 40.0) / 2.0).max(140.0);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(w * 0.5);
                ui.label(RichText::new("orientation error over time").strong());
                let full = [0.0, data.duration_s()];
                let resp =
                    plot::time_plot("teaching-orientation", "orientation error [°]").width(w * 0.5 - 8.0).height(h).show(ui, |plot_ui| {
                        let x_range = plot::visible_x(plot_ui, full);
                        let cols = plot::columns(plot_ui);
                        for v in Variant::MEASURED {
                            let Some(err) = curves.orientation_error_deg.get(&v) else { continue };
                            let pts = self.cache.get(data.id, v.key(), x_range, cols, |r, c| {
                                plot::decimate_min_max(&curves.time_s[..err.len()], |i| err[i], r, c)
                            });
                            plot_ui.line(plot::line(v.label(), pts, plot::variant_color(v, dark), 1.5));
                        }
                        plot::time_plot_overlay(plot_ui, ctx.cursor, dark);
                    });
                plot::time_plot_interaction(&resp, ctx.cursor);
                ui.label(RichText::new("trajectory from above").strong());
                top_view_ui(ui, data, &ctx.settings.combos, dark, w * 0.5 - 8.0, h);
            });
            ui.vertical(|ui| {
                ui.label(RichText::new("ATE over 60 s, m").strong());
                ate_heatmap_ui(ui, e, w * 0.48, (h * 2.0).min(w * 0.45), dark);
            });
        });
    }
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
    Plot::new("top-view")
        .width(w)
        .height(h)
        .data_aspect(1.0)
        .x_axis_label("x [m]")
        .y_axis_label("y [m]")
        .legend(Legend::default().follow_insertion_order(true).background_alpha(0.85))
        .show(ui, |plot_ui| {
            plot_ui.line(plot::line("GT", xy(&c.position_truth), plot::truth_color(dark), 2.0));
            for &(acc, gyro) in combos {
                if let Some(p) = c.position.get(&(acc, gyro)) {
                    plot_ui.line(plot::line(&plot::combo_label(acc, gyro), xy(p), plot::combo_color(acc, gyro, dark), 1.4));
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
