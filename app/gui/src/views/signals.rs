//! Signals: acceleration and angular rate per axis over time, RAW / NN / PB / PGT toggled.

use std::fmt::Write as _;

use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};

use super::{figure_title_ui, grid_cells_ui, unavailable_ui, variant_key_ui, why_missing, FigureDef, FigureView, ViewCtx, AXES};
use crate::plot::decimate::LineCache;
use crate::plot;
use crate::model::workspace::SequenceData;

/// The signals figure: two rows (acceleration, angular rate) of three axes.
#[derive(Default)]
pub struct SignalsView {
    cache: LineCache,
    /// Draw each calibrated variant's correction `X − RAW` instead of the signals.
    pub corrections: bool,
}

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "signals",
    title: "Signals",
    time_view: true,
    new_view: || -> Box<dyn FigureView> { Box::<SignalsView>::default() },
    csv: |ws, selected, _| ws.entries.get(selected).map(|d| csv(d)),
};

impl FigureView for SignalsView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        SignalsView::ui(self, ui, ctx);
    }
}

impl SignalsView {
    /// Lines decimated so far (to check that unchanged frames reuse the cache).
    pub fn lines_decimated(&self) -> u64 {
        self.cache.recomputed
    }

    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        figure_title_ui(ui, if self.corrections { "IMU signals: corrections X − RAW" } else { "IMU signals" }, data.name());
        let Some(prepared) = &data.prepared else {
            unavailable_ui(ui, data, "The signals figure");
            return;
        };
        let dark = ctx.dark();
        let corrections = self.corrections;
        // RAW less itself is nothing: a correction is of the other variants.
        let shown: Vec<Variant> =
            Variant::ALL.into_iter().filter(|&v| ctx.settings.variants.shows(v) && !(corrections && v == Variant::Raw)).collect();
        ui.horizontal(|ui| {
            variant_key_ui(ui, &shown, dark, &|v| {
                let why: Vec<String> = Sensor::ALL.iter().filter_map(|&s| why_missing(data, s, v)).collect();
                why.first().cloned()
            });
            if !ctx.export {
                ui.checkbox(&mut self.corrections, "corrections X − RAW").on_hover_text(
                    "what each variant changes of the raw signal, per axis over time: a calibrator's correction, PB's bias, PGT's whole error",
                );
            }
        });
        // The other calibrators compared (NN's set is NN), each in its comparison colour.
        let others: Vec<(&driftlab_engine::signals::CalibratedSignals, egui::Color32)> = match ctx.settings.variants.shows(Variant::Nn) {
            true => prepared
                .calibrated
                .iter()
                .filter(|c| !c.nn)
                .map(|c| (c, plot::calibrator_color(ctx.workspace.report.calibrators.iter().position(|i| i.name == c.name).unwrap_or(0))))
                .collect(),
            false => Vec::new(),
        };
        if !others.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.label(RichText::new("also compared:").weak());
                for (c, color) in &others {
                    plot::key_swatch_ui(ui, &c.name, *color, 1.0, false);
                }
            });
        }
        let time = &prepared.aligned.time_s;
        let x_range = ctx.cursor.shown_range(data.duration_s());
        let rows = [Sensor::Acc, Sensor::Gyro];
        grid_cells_ui(ui, 2, 3, 8.0, |ui, r, c, size| {
            let sensor = rows[r];
            let sym = if sensor == Sensor::Acc { "a" } else { "ω" };
            let y_label = match corrections {
                true => format!("X − RAW, {sym}_{} [{}]", AXES[c], sensor.unit()),
                false => format!("{sym}_{} [{}]", AXES[c], sensor.unit()),
            };
            let id = format!("signals-{}-{}", sensor.key(), AXES[c]);
            ui.label(egui::RichText::new(format!("{} {}", sensor.quantity(), AXES[c])).strong());
            let cursor = &*ctx.cursor;
            let response = plot::time_plot(&id, &y_label).width(size.x).height(size.y - 22.0).show(ui, |plot_ui| {
                let cols = plot::columns(plot_ui);
                let mut fit = plot::YFit::default();
                // RAW, NN, PB, PGT: each narrower than the last, the truth on top.
                let raw = prepared.signal(sensor, Variant::Raw).unwrap_or(&[]);
                for &v in &shown {
                    let Some(signal) = prepared.signal(sensor, v) else { continue };
                    let key = format!("{}{}{}{}", sensor.key(), c, v.key(), if corrections { "-raw" } else { "" });
                    let points = match corrections {
                        true => self.cache.min_max(data.id, &key, &time[..signal.len().min(raw.len())], |i| signal[i][c] - raw[i][c], x_range, cols),
                        false => self.cache.min_max(data.id, &key, &time[..signal.len()], |i| signal[i][c], x_range, cols),
                    };
                    fit.add(&points, x_range);
                    plot_ui.line(plot::variant_line(v, points, dark));
                }
                for (k, (cal, color)) in others.iter().enumerate() {
                    let signal = match sensor {
                        Sensor::Gyro => cal.signals.0.as_deref(),
                        Sensor::Acc => cal.signals.1.as_deref(),
                    };
                    let Some(signal) = signal else { continue };
                    let key = format!("{}{c}cal{k}{}{}", sensor.key(), cal.name, if corrections { "-raw" } else { "" });
                    let points = match corrections {
                        true => self.cache.min_max(data.id, &key, &time[..signal.len().min(raw.len())], |i| signal[i][c] - raw[i][c], x_range, cols),
                        false => self.cache.min_max(data.id, &key, &time[..signal.len()], |i| signal[i][c], x_range, cols),
                    };
                    fit.add(&points, x_range);
                    plot_ui.line(plot::line(&cal.name, points, *color, 1.0));
                }
                plot::time_plot_overlay(plot_ui, cursor, x_range, fit);
            });
            plot::time_plot_interaction(&response, ctx.cursor);
        });
    }
}

/// The numbers behind the figure: every sample of every variant, one row per sample.
pub fn csv(data: &SequenceData) -> String {
    let mut s = String::from("time_s");
    let Some(p) = &data.prepared else { return s + "\n" };
    let mut columns: Vec<&[driftlab_engine::Vec3]> = Vec::new();
    for sensor in [Sensor::Acc, Sensor::Gyro] {
        for v in Variant::ALL {
            if let Some(x) = p.signal(sensor, v) {
                for axis in AXES {
                    let unit = if sensor == Sensor::Acc { "m_s2" } else { "rad_s" };
                    let _ = write!(s, ",{}_{}_{axis}_{unit}", sensor.key(), v.key());
                }
                columns.push(x);
            }
        }
    }
    s.push('\n');
    let n = columns.iter().map(|c| c.len()).min().unwrap_or(0);
    for i in 0..n {
        let _ = write!(s, "{}", p.aligned.time_s[i]);
        for c in &columns {
            let _ = write!(s, ",{},{},{}", c[i][0], c[i][1], c[i][2]);
        }
        s.push('\n');
    }
    s
}
