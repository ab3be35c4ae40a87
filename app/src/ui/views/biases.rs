//! Sequences and biases: every loaded sequence with its mean provided gyroscope and
//! accelerometer biases per axis, outliers among the loaded sequences highlighted; a click selects.

use driftlab_engine::metrics::OUTLIER_Z;
use driftlab_engine::report::BiasReport;
use driftlab_engine::{style, Sensor};
use egui::{Color32, RichText, Ui};
use egui_plot::{Legend, MarkerShape, Plot, PlotPoint, Points};

use super::{figure_title_ui, number, ViewCtx, AXES, OUTLIER};
use crate::ui::workspace::Workspace;

/// The biases figure and table.
#[derive(Default)]
pub struct BiasesView;

/// Colours of the three axes in the bias chart (Okabe–Ito sky blue, reddish purple, orange).
fn axis_color(axis: usize) -> Color32 {
    let [r, g, b] = style::EXTRA[[1, 3, 0][axis]];
    Color32::from_rgb(r, g, b)
}

fn means(b: &BiasReport, sensor: Sensor) -> Option<[f64; 3]> {
    match sensor {
        Sensor::Gyro => b.gyro_mean,
        Sensor::Acc => b.acc_mean,
    }
}

impl BiasesView {
    /// Draws the table and the per-axis charts; clicking a sequence selects it.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        figure_title_ui(ui, "Sequences and their provided biases", &format!("{} loaded", ctx.workspace.entries.len()));
        ui.label(
            RichText::new(format!(
                "Mean of the ground truth's b_w [rad/s] and b_a [m/s²] per axis. Highlighted: more than {OUTLIER_Z} robust standard deviations from the other loaded sequences (a calibrator trained on the others may fail there). Click a sequence to select it."
            ))
            .italics(),
        );
        ui.add_space(4.0);
        let ws = ctx.workspace;
        egui::ScrollArea::vertical().id_salt("bias-table").max_height(ui.available_height() * 0.45).show(ui, |ui| {
            egui::Grid::new("bias-table-grid").striped(true).num_columns(10).min_col_width(60.0).show(ui, |ui| {
                for h in ["sequence", "IMU", "b_w x", "b_w y", "b_w z", "b_a x", "b_a y", "b_a z", "outlier axes"] {
                    ui.label(RichText::new(h).strong());
                }
                ui.end_row();
                ui.label("");
                ui.label("");
                for _ in 0..3 {
                    ui.label(RichText::new("[rad/s]").small().weak());
                }
                for _ in 0..3 {
                    ui.label(RichText::new("[m/s²]").small().weak());
                }
                ui.end_row();
                for (i, entry) in ws.entries.iter().enumerate() {
                    let Some(b) = ws.biases(i) else { continue };
                    if ui.selectable_label(*ctx.selected == i, RichText::new(entry.name()).strong()).clicked() {
                        *ctx.selected = i;
                    }
                    ui.label(if entry.prepared.is_some() { "yes" } else { "—" });
                    for sensor in Sensor::ALL {
                        for (axis, a) in AXES.iter().enumerate() {
                            let key = format!("{}.{a}", sensor.key());
                            let value = number(means(b, sensor).map(|m| m[axis]));
                            match b.outlier_axes.get(&key) {
                                Some(z) => {
                                    let text = RichText::new(value).monospace().strong().color(Color32::BLACK).background_color(OUTLIER);
                                    ui.label(text).on_hover_text(format!("outlier: robust z = {z:.1}"));
                                }
                                None => {
                                    ui.monospace(value);
                                }
                            }
                        }
                    }
                    let axes: Vec<String> = b.outlier_axes.iter().map(|(k, z)| format!("{k} (z {z:.1})")).collect();
                    ui.label(if axes.is_empty() { "—".to_string() } else { axes.join(", ") });
                    ui.end_row();
                }
            });
        });
        ui.separator();
        let h = ui.available_height() - 24.0;
        let w = (ui.available_width() - 12.0) / 2.0;
        let selected = *ctx.selected;
        ui.horizontal_top(|ui| {
            for sensor in Sensor::ALL {
                ui.vertical(|ui| {
                    let label = match sensor {
                        Sensor::Gyro => "mean gyroscope bias b_w [rad/s]",
                        Sensor::Acc => "mean accelerometer bias b_a [m/s²]",
                    };
                    ui.label(RichText::new(label).strong());
                    if let Some(clicked) = bias_chart_ui(ui, ws, sensor, selected, w, h) {
                        *ctx.selected = clicked;
                    }
                });
            }
        });
    }
}

/// Dots of each sequence's mean bias per axis; outliers ringed; returns a clicked sequence.
fn bias_chart_ui(ui: &mut Ui, ws: &Workspace, sensor: Sensor, selected: usize, w: f32, h: f32) -> Option<usize> {
    let names: Vec<String> = ws.entries.iter().map(|e| e.name().to_string()).collect();
    let ticks = names.clone();
    let unit = sensor.unit();
    let ring = ui.visuals().text_color();
    let response = Plot::new(format!("bias-chart-{}", sensor.key()))
        .width(w)
        .height(h.max(150.0))
        .legend(Legend::default().follow_insertion_order(true))
        .y_axis_label(format!("mean bias [{unit}]"))
        .x_axis_label("sequence")
        .x_axis_formatter(move |mark, _| {
            let i = mark.value.round();
            if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
                ticks.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .include_x(-0.5)
        .include_x(names.len() as f64 - 0.5)
        .show(ui, |plot_ui| {
            for (axis, a) in AXES.iter().enumerate() {
                let mut pts = Vec::new();
                let mut outliers = Vec::new();
                for i in 0..ws.entries.len() {
                    let Some(b) = ws.biases(i) else { continue };
                    let Some(m) = means(b, sensor) else { continue };
                    let p = PlotPoint::new(i as f64 + (axis as f64 - 1.0) * 0.12, m[axis]);
                    pts.push(p);
                    if b.outlier_axes.contains_key(&format!("{}.{a}", sensor.key())) {
                        outliers.push(p);
                    }
                }
                let color = axis_color(axis);
                plot_ui.points(
                    Points::new(format!("axis {a}"), egui_plot::PlotPoints::Owned(pts)).color(color).radius(4.5).shape(MarkerShape::Circle),
                );
                if !outliers.is_empty() {
                    plot_ui.points(
                        Points::new(format!("outlier (z > {OUTLIER_Z})"), egui_plot::PlotPoints::Owned(outliers))
                            .color(ring)
                            .radius(9.0)
                            .filled(false)
                            .shape(MarkerShape::Circle),
                    );
                }
            }
            if selected < ws.entries.len() {
                plot_ui.vline(egui_plot::VLine::new("", selected as f64).color(Color32::from_gray(150)).width(1.0).allow_hover(false));
            }
            plot_ui.pointer_coordinate()
        });
    if response.response.clicked() {
        if let Some(p) = response.inner {
            let i = p.x.round();
            if i >= 0.0 && (i as usize) < ws.entries.len() {
                return Some(i as usize);
            }
        }
    }
    None
}

/// The numbers behind the figure: the engine's bias table as CSV.
pub fn csv(ws: &Workspace) -> String {
    driftlab_engine::report::tables(&ws.report).into_iter().find(|t| t.name == "biases").map(|t| t.to_csv()).unwrap_or_default()
}
