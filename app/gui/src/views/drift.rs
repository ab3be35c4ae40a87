//! Velocity and orientation drift: estimates against ground truth over time, the AVE and AOE
//! tables, and RVE and ROE against window length.

use std::fmt::Write as _;

use driftlab_engine::metrics::WINDOWS_S;
use driftlab_engine::report::{PerVariant, PerWindow};
use driftlab_engine::{Sensor, Variant};
use egui::{RichText, Ui};
use egui_plot::{MarkerShape, PlotPoint, Points};

use super::{
    figure_title_ui, grid_cells_ui, number, unavailable_ui, variant_key_ui, variant_label, why_missing, FigureDef, FigureView, ViewCtx,
    AXES,
};
use crate::plot::decimate::LineCache;
use crate::plot;
use crate::model::workspace::SequenceData;

/// The drift figure.
#[derive(Default)]
pub struct DriftView {
    cache: LineCache,
}

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "drift",
    title: "Velocity & orientation",
    time_view: true,
    new_view: || -> Box<dyn FigureView> { Box::<DriftView>::default() },
    csv: |ws, selected, _| ws.entries.get(selected).map(|d| csv(d)),
};

impl FigureView for DriftView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        DriftView::ui(self, ui, ctx);
    }
}

impl DriftView {
    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        if let Some((curves, how)) = data.curves().and_then(|c| Some((c, c.dead_reckoning.as_deref()?))) {
            figure_title_ui(ui, "Orientation, dead-reckoned (no ground truth)", data.name());
            dead_reckoned_ui(ui, ctx, &mut self.cache, curves, how);
            return;
        }
        figure_title_ui(ui, "Velocity and orientation drift", data.name());
        let Some(curves) = data.curves() else {
            unavailable_ui(ui, data, "Drift");
            return;
        };
        let dark = ctx.dark();
        let shown: Vec<Variant> = Variant::ALL.into_iter().filter(|&v| ctx.settings.variants.shows(v)).collect();
        // A print column: the four time plots in a 2 × 2 grid, without the notes and the
        // window column (AVE, AOE, RVE, ROE belong in the paper's tables).
        let narrow = ctx.print_narrow(ui);
        let print = ctx.print;
        let key = |ui: &mut Ui| {
            variant_key_ui(ui, &shown, dark, &|v| why_missing(data, Sensor::Acc, v));
            let gt = if narrow { "GT (velocity)" } else { "GT (ground truth, velocity plots)" };
            plot::key_swatch_ui(ui, gt, plot::truth_color(dark), plot::TRUTH_WIDTH, false);
        };
        if narrow {
            ui.horizontal_wrapped(key);
        } else {
            ui.horizontal(key);
        }
        if !narrow {
            ui.label(
                RichText::new("Velocity: each acceleration variant integrated with ground-truth orientation. Orientation: each angular-rate variant integrated alone.")
                    .italics(),
            );
        }
        let time = &curves.time_s;
        let x_range = ctx.cursor.shown_range(data.duration_s());
        let cache = &mut self.cache;
        // Plot `which`: velocity x, y, z (0–2) or the orientation error (3).
        let mut time_plot_ui = |ui: &mut Ui, cursor: &mut crate::model::cursor::TimeCursor, which: usize, w: f32, h: f32| {
            let y_label = if which < 3 { format!("v_{} [m/s]", AXES[which]) } else { "orientation error [°]".to_string() };
            let id = if which < 3 { format!("drift-v{which}") } else { "drift-orientation".to_string() };
            let shown_cursor = &*cursor;
            let resp = plot::time_plot(&id, &y_label).width(w).height(h).show(ui, |plot_ui| {
                let cols = plot::columns(plot_ui);
                let mut fit = plot::YFit::default();
                if which < 3 {
                    // The truth first, as a wide band the estimates are drawn over.
                    let gt = &curves.velocity_truth;
                    let pts = cache.min_max(data.id, &format!("v{which}gt"), &time[..gt.len()], |i| gt[i][which], x_range, cols);
                    fit.add(&pts, x_range);
                    plot_ui.line(plot::truth_line(pts, dark));
                }
                for &v in &shown {
                    let pts = if which < 3 {
                        let Some(vel) = curves.velocity.get(&v) else { continue };
                        cache.min_max(data.id, &format!("v{which}{}", v.key()), &time[..vel.len()], |i| vel[i][which], x_range, cols)
                    } else {
                        let Some(err) = curves.orientation_error_deg.get(&v) else { continue };
                        cache.min_max(data.id, &format!("o{}", v.key()), &time[..err.len()], |i| err[i], x_range, cols)
                    };
                    fit.add(&pts, x_range);
                    plot_ui.line(plot::variant_line(v, pts, dark));
                }
                plot::time_plot_overlay(plot_ui, shown_cursor, x_range, fit);
            });
            plot::time_plot_interaction(&resp, cursor);
        };
        if narrow {
            grid_cells_ui(ui, 2, 2, 4.0, |ui, r, c, size| time_plot_ui(ui, ctx.cursor, 2 * r + c, size.x, size.y));
            return;
        }
        let side_w = 380.0_f32.min(ui.available_width() * 0.38);
        ui.horizontal_top(|ui| {
            let left_w = ui.available_width() - side_w - 12.0;
            let h = ui.available_height();
            ui.vertical(|ui| {
                ui.set_width(left_w);
                if print {
                    // A printed figure has its page's height: the four plots in a 2 × 2 grid.
                    grid_cells_ui(ui, 2, 2, 4.0, |ui, r, c, size| time_plot_ui(ui, ctx.cursor, 2 * r + c, size.x, size.y));
                    return;
                }
                let plot_h = ((h - 4.0 * 24.0) / 4.0).max(90.0);
                for which in 0..4 {
                    let title = match AXES.get(which) {
                        Some(axis) => format!("velocity {axis}"),
                        None => "orientation error: angle between estimated and true orientation".to_string(),
                    };
                    ui.label(RichText::new(title).strong());
                    time_plot_ui(ui, ctx.cursor, which, left_w, plot_h);
                }
            });
            ui.separator();
            ui.vertical(|ui| {
                // What is left of the row, not the planned width: nothing cut at the window's edge.
                let side_w = ui.available_width().min(side_w) - 4.0;
                ui.set_width(side_w);
                let e = &data.evaluation;
                absolute_table_ui(ui, "AVE [m/s]", "ave", &e.velocity.ave, dark);
                ui.add_space(4.0);
                absolute_table_ui(ui, "AOE [°]", "aoe", &e.orientation.aoe_deg, dark);
                ui.add_space(8.0);
                let plot_h = ((ui.available_height() - 60.0) / 2.0).max(if print { 50.0 } else { 120.0 });
                ui.label(RichText::new("RVE by window").strong());
                window_plot_ui(ui, "rve", "RVE [m/s]", &e.velocity.rve, &shown, dark, side_w, plot_h);
                ui.label(RichText::new("ROE by window").strong());
                window_plot_ui(ui, "roe", "ROE [°]", &e.orientation.roe_deg, &shown, dark, side_w, plot_h);
            });
        });
    }
}

/// A one-row table of an absolute error (AVE or AOE) for RAW, NN, PB.
fn absolute_table_ui(ui: &mut Ui, title: &str, id: &str, values: &PerVariant<f64>, dark: bool) {
    egui::Grid::new(format!("abs-{id}")).striped(true).num_columns(4).show(ui, |ui| {
        ui.label(RichText::new(title).strong());
        for v in Variant::MEASURED {
            ui.label(variant_label(v, dark));
        }
        ui.end_row();
        ui.label("");
        for v in Variant::MEASURED {
            let cell = ui.monospace(number(values.get(v).copied()));
            if let Some(why) = values.missing.get(&v) {
                cell.on_hover_text(why.as_str());
            }
        }
        ui.end_row();
    });
}

/// Values by window length on a log scale, one line per measured variant.
#[allow(clippy::too_many_arguments)]
fn window_plot_ui(ui: &mut Ui, id: &str, y_label: &str, values: &PerVariant<PerWindow>, shown: &[Variant], dark: bool, w: f32, h: f32) {
    let mut all_logs = Vec::new();
    let series: Vec<(Variant, Vec<PlotPoint>)> = Variant::MEASURED
        .into_iter()
        .filter(|v| shown.contains(v))
        .filter_map(|v| {
            let windows = values.get(v)?;
            let pts: Vec<PlotPoint> = WINDOWS_S
                .iter()
                .filter_map(|&t| windows.get(&t.to_string()).copied().flatten().filter(|x| *x > 0.0).map(|x| PlotPoint::new(t, x.log10())))
                .collect();
            all_logs.extend(pts.iter().map(|p| p.y));
            Some((v, pts))
        })
        .collect();
    plot::window_plot(&format!("window-{id}"), y_label).width(w).height(h).show(ui, |plot_ui| {
        for (v, pts) in &series {
            let color = plot::variant_color(*v, dark);
            plot_ui.line(plot::variant_line(*v, pts.clone(), dark));
            plot_ui.points(
                Points::new(v.label(), egui_plot::PlotPoints::Owned(pts.clone())).color(color).radius(3.0).shape(MarkerShape::Circle),
            );
        }
        plot::fit_log_bounds(plot_ui, &all_logs, f64::from(WINDOWS_S[WINDOWS_S.len() - 1]));
    });
}

/// Without ground truth: the orientation dead-reckoned from each angular-rate variant, as roll,
/// pitch and yaw over time, labelled as what it is (nothing to check it against).
fn dead_reckoned_ui(ui: &mut Ui, ctx: &mut ViewCtx<'_>, cache: &mut LineCache, curves: &driftlab_engine::report::Curves, how: &str) {
    let (data, dark) = (ctx.data, ctx.dark());
    let shown: Vec<Variant> = Variant::ALL.into_iter().filter(|&v| ctx.settings.variants.shows(v) && curves.orientation.contains_key(&v)).collect();
    ui.horizontal(|ui| variant_key_ui(ui, &shown, dark, &|v| why_missing(data, Sensor::Gyro, v)));
    ui.label(RichText::new(format!("Orientation from each angular-rate variant alone, {how}.")).italics());
    ui.label(
        RichText::new(format!(
            "Velocity and orientation errors need ground truth: {}",
            data.evaluation.no_ground_truth.as_deref().unwrap_or("none")
        ))
        .small()
        .weak(),
    );
    let (time, x_range) = (&curves.time_s, ctx.cursor.shown_range(data.duration_s()));
    let names = ["roll", "pitch", "yaw"];
    grid_cells_ui(ui, 3, 1, 4.0, |ui, which, _, size| {
        let resp = plot::time_plot(&format!("dead-reckoned-{which}"), &format!("{} [°]", names[which])).width(size.x).height(size.y).show(ui, |plot_ui| {
            let cols = plot::columns(plot_ui);
            let mut fit = plot::YFit::default();
            for &v in &shown {
                let r = &curves.orientation[&v];
                let angle = |i: usize| {
                    let (roll, pitch, yaw) = r[i].euler_angles();
                    [roll, pitch, yaw][which].to_degrees()
                };
                let pts = cache.min_max(data.id, &format!("dr{which}{}", v.key()), &time[..r.len()], angle, x_range, cols);
                fit.add(&pts, x_range);
                plot_ui.line(plot::variant_line(v, pts, dark));
            }
            plot::time_plot_overlay(plot_ui, ctx.cursor, x_range, fit);
        });
        plot::time_plot_interaction(&resp, ctx.cursor);
    });
}


/// The numbers behind the figure: velocity of every variant and of GT, orientation errors.
pub fn csv(data: &SequenceData) -> String {
    let mut s = String::from("time_s,gt_vx_m_s,gt_vy_m_s,gt_vz_m_s");
    let Some(c) = data.curves() else { return s + "\n" };
    let vels: Vec<(Variant, &Vec<driftlab_engine::Vec3>)> = c.velocity.iter().map(|(v, x)| (*v, x)).collect();
    let oris: Vec<(Variant, &Vec<f64>)> = c.orientation_error_deg.iter().map(|(v, x)| (*v, x)).collect();
    for (v, _) in &vels {
        for a in AXES {
            let _ = write!(s, ",{}_v{a}_m_s", v.key());
        }
    }
    for (v, _) in &oris {
        let _ = write!(s, ",{}_orientation_error_deg", v.key());
    }
    s.push('\n');
    let n = c.time_s.len();
    for i in 0..n {
        let g = c.velocity_truth.get(i).copied().unwrap_or_default();
        let _ = write!(s, "{},{},{},{}", c.time_s[i], g[0], g[1], g[2]);
        for (_, x) in &vels {
            match x.get(i) {
                Some(x) => write!(s, ",{},{},{}", x[0], x[1], x[2]),
                None => write!(s, ",,,"),
            }
            .ok();
        }
        for (_, x) in &oris {
            match x.get(i) {
                Some(x) => write!(s, ",{x}"),
                None => write!(s, ","),
            }
            .ok();
        }
        s.push('\n');
    }
    s
}
