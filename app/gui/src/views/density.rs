//! Error density: per-axis kernel densities of X − PGT for RAW, NN and PB, with the per-axis
//! mean and variance beside (error = X − PGT, measured − true: the mean is the bias).

use std::fmt::Write as _;

use driftlab_engine::metrics::{Density, SignalStats};
use driftlab_engine::report::PerVariant;
use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};
use egui_plot::{PlotPoint, VLine};

use super::{
    figure_title_ui, number, panels_beside_table_ui, unavailable_ui, needs_truth_ui, variant_key_ui, variant_label, why_missing, FigureDef, FigureView,
    ViewCtx, AXES,
};
use crate::plot;
use crate::model::workspace::SequenceData;

/// Caption of the sign convention.
pub const SIGN_CAPTION: &str = "error = X − PGT (measured − true): the mean is the bias. The paper's tables print PGT − X.";

/// The error-density figure: two rows (acceleration, angular rate) of three axes, and the
/// mean/variance table.
#[derive(Default)]
pub struct DensityView;

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "density",
    title: "Error density",
    time_view: false,
    new_view: || -> Box<dyn FigureView> { Box::<DensityView>::default() },
    csv: |ws, selected, _| ws.entries.get(selected).map(|d| csv(d)),
};

impl FigureView for DensityView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        DensityView::ui(self, ui, ctx);
    }
}

fn per_sensor<T>(sensor: Sensor, gyro: T, acc: T) -> T {
    match sensor {
        Sensor::Gyro => gyro,
        Sensor::Acc => acc,
    }
}

impl DensityView {
    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        figure_title_ui(ui, "Signal error density", data.name());
        // A report (JSON) carries the densities: it draws this figure too.
        if data.prepared.is_none() && !data.from_report() {
            unavailable_ui(ui, data, "The error density");
            return;
        }
        if needs_truth_ui(ui, data, "The error density") {
            return;
        }
        let dark = ctx.dark();
        let e = &data.evaluation;
        let shown: Vec<Variant> = Variant::MEASURED.into_iter().filter(|&v| ctx.settings.variants.shows(v)).collect();
        // A print column keeps the plots; the sign goes to the paper's caption.
        let narrow = ctx.print_narrow(ui);
        ui.horizontal(|ui| {
            variant_key_ui(ui, &shown, dark, &|v| why_missing(data, Sensor::Gyro, v));
            if !narrow {
                ui.label(RichText::new(SIGN_CAPTION).italics());
            }
        });
        panels_beside_table_ui(
            ui,
            [Sensor::Acc, Sensor::Gyro],
            // The statistics table goes to the paper's tables at any print size.
            if ctx.print { 0.0 } else { 360.0 },
            0.35,
            |ui, sensor, c, size| {
                let dens: &PerVariant<[Density; 3]> = per_sensor(sensor, &e.densities.gyro, &e.densities.acc);
                let unit = sensor.unit();
                plot::static_plot(&format!("density-{}-{}", sensor.key(), AXES[c]))
                    .width(size.x)
                    .height(size.y)
                    // A column's plots are short: the density's unit (1/x's) is left to the caption.
                    .y_axis_label(if narrow { "density".to_string() } else { format!("density [1/({unit})]") })
                    .x_grid_spacer(plot::nice_grid_spacer)
                    .y_grid_spacer(plot::nice_grid_spacer)
                    .y_axis_formatter(plot::step_ticks)
                    .custom_x_axes(if narrow {
                        plot::narrow_x_axis(format!("X − PGT [{unit}]"), plot::step_ticks, 36.0)
                    } else {
                        vec![egui_plot::AxisHints::new_x().label(format!("error X − PGT [{unit}]")).formatter(plot::step_ticks)]
                    })
                    .show(ui, |plot_ui| {
                        plot_ui.vline(VLine::new("", 0.0).color(ui_zero_color(dark)).width(0.8).allow_hover(false));
                        for &v in &shown {
                            let Some(d) = dens.get(v) else { continue };
                            let d = &d[c];
                            let points: Vec<PlotPoint> = d.x.iter().zip(&d.pdf).map(|(&x, &y)| PlotPoint::new(x, y)).collect();
                            // RAW, NN, PB, each narrower, PB dashed: NN shows around and through PB.
                            plot_ui.line(plot::variant_line(v, points, dark).fill(0.0).fill_alpha(0.10));
                        }
                    });
            },
            |ui| {
                for sensor in [Sensor::Acc, Sensor::Gyro] {
                    let stats = per_sensor(sensor, &e.signals.gyro, &e.signals.acc);
                    stats_table_ui(ui, sensor, stats, dark);
                    ui.add_space(12.0);
                }
            },
        );
    }
}

fn ui_zero_color(dark: bool) -> egui::Color32 {
    if dark {
        egui::Color32::from_gray(110)
    } else {
        egui::Color32::from_gray(150)
    }
}

/// The per-axis mean and variance of X − PGT of one sensor, one row per variant.
pub fn stats_table_ui(ui: &mut Ui, sensor: Sensor, stats: &PerVariant<SignalStats>, dark: bool) {
    let unit = sensor.unit();
    let unit2 = if sensor == Sensor::Gyro { "rad²/s²" } else { "m²/s⁴" };
    ui.label(RichText::new(format!("{} error X − PGT", sensor.quantity())).strong());
    for (what, unit, pick) in [("mean", unit, 0usize), ("variance", unit2, 1)] {
        egui::Grid::new(format!("stats-{}-{what}", sensor.key())).striped(true).num_columns(4).min_col_width(40.0).show(ui, |ui| {
            ui.label(RichText::new(format!("{what} [{unit}]")).small());
            for a in AXES {
                ui.label(RichText::new(a).strong());
            }
            ui.end_row();
            for v in Variant::MEASURED {
                ui.label(variant_label(v, dark));
                for i in 0..3 {
                    let x = stats.get(v).map(|s| if pick == 0 { s.mean[i] } else { s.var[i] });
                    ui.label(RichText::new(number(x)).monospace().size(12.0));
                }
                ui.end_row();
            }
        });
        ui.add_space(2.0);
    }
    for v in Variant::MEASURED {
        if let Some(why) = stats.missing.get(&v) {
            ui.label(RichText::new(format!("{}: {why}", v.label())).small().weak());
        }
    }
}

/// The numbers behind the figure: every density point of every variant and axis.
pub fn csv(data: &SequenceData) -> String {
    let mut s = String::from("sensor,axis,variant,error,density\n");
    let e = &data.evaluation;
    for sensor in Sensor::ALL {
        let dens = per_sensor(sensor, &e.densities.gyro, &e.densities.acc);
        for v in Variant::MEASURED {
            let Some(d) = dens.get(v) else { continue };
            for (axis, d) in AXES.iter().zip(d) {
                for (x, p) in d.x.iter().zip(&d.pdf) {
                    let _ = writeln!(s, "{},{axis},{},{x},{p}", sensor.key(), v.key());
                }
            }
        }
    }
    s
}
