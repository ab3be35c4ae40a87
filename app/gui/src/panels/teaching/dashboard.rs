//! The live dashboard of the teaching flight: its numbers, why NN can be worse than RAW, the
//! orientation error, the trajectory from above, and the ATE matrix or, for a still flight, its
//! Allan deviation against the sliders' noise.

use driftlab_engine::allan::AllanSignal;
use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};
use egui_plot::PlotPoint;

use super::{same_unit, Retrain, TeachingView};
use crate::plot;
use crate::views::allan::{self as noise, Reference};
use crate::views::position::{ate_heatmap_ui, metres};
use crate::views::{number, ViewCtx};

impl TeachingView {
    pub(super) fn dashboard_ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        let dark = ctx.dark();
        let e = &data.evaluation;
        let Some(curves) = data.curves() else { return };
        egui::Grid::new("teaching-numbers").num_columns(4).striped(true).show(ui, |ui| {
            ui.label("");
            for v in Variant::MEASURED {
                ui.label(crate::views::variant_label(v, dark));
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
            crate::views::variant_key_ui(ui, &Variant::MEASURED, dark, &|v| crate::views::why_missing(data, Sensor::Gyro, v));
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
            ui.label(crate::views::variant_label(v, dark));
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

/// Positions seen from above (x–y, equal scale): ground truth and the chosen combinations.
pub fn top_view_ui(ui: &mut Ui, data: &crate::model::workspace::SequenceData, combos: &[(Variant, Variant)], dark: bool, w: f32, h: f32) {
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
