//! The panel: the presets, each sensor's sliders, the still-flight and motion controls and
//! whether the flight is up to date, beside the dashboard.

use driftlab_engine::dataset::synthetic::SensorErrors;
use egui::{RichText, Ui};

use super::{TeachingView, TEACHING_NAME};
use crate::views::{ViewCtx, AXES};

impl TeachingView {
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
