//! Sequences and biases: each loaded sequence's mean bias per axis (the provided bias, RAW − PGT
//! or NN − PGT) against the interval the other sequences predict, outliers flagged by the
//! engine's test at a stated family-wise false-flag rate α ([`driftlab_engine::outliers`]);
//! sorted by deviation; a click selects.

use driftlab_engine::outliers::{BiasSource, CellResult};
use driftlab_engine::report;
use driftlab_engine::{Evaluation, Sensor};
use egui::{Color32, RichText, Stroke, Ui, Vec2};
use egui_plot::{GridMark, Line, MarkerShape, Plot, PlotPoint, PlotPoints, Points};

use super::{figure_title_ui, number, FigureDef, FigureView, ViewCtx, AXES, OUTLIER};
use crate::ui::workspace::Workspace;

/// The biases figure and table.
#[derive(Default)]
pub struct BiasesView;

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "biases",
    title: "Sequences & biases",
    time_view: false,
    new_view: || -> Box<dyn FigureView> { Box::<BiasesView>::default() },
    csv: |ws, _, _| Some(csv(ws)),
};

impl FigureView for BiasesView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        BiasesView::ui(self, ui, ctx);
    }
}

/// Colour of the predicted interval: a grey well apart from the values, which are drawn in the
/// text colour (no variant's colour: the values are of sequences, not of a signal variant).
fn interval_color(ui: &Ui) -> Color32 {
    Color32::from_gray(if ui.visuals().dark_mode { 90 } else { 185 })
}

/// `gyro.x` … `acc.z`.
fn key(sensor: Sensor, axis: usize) -> String {
    format!("{}.{}", sensor.key(), AXES[axis])
}

/// What `source` examines, named per sensor, with its unit.
fn quantity(source: BiasSource, sensor: Sensor) -> String {
    let symbol = match (source, sensor) {
        (BiasSource::Provided, Sensor::Gyro) => "mean b_w".to_string(),
        (BiasSource::Provided, Sensor::Acc) => "mean b_a".to_string(),
        (s, _) => format!("mean {}", s.label()),
    };
    format!("{symbol} [{}]", sensor.unit())
}

/// Sequence indices, most deviant first (smallest p on any axis; adjusted p-values tie at 1
/// too often to order by), untested last.
fn order(ws: &Workspace) -> Vec<usize> {
    let best = |e: &Evaluation| e.biases.tests.values().map(|c| c.test.p).fold(f64::INFINITY, f64::min);
    let mut idx: Vec<usize> = (0..ws.report.sequences.len()).collect();
    idx.sort_by(|&a, &b| best(&ws.report.sequences[a]).total_cmp(&best(&ws.report.sequences[b])));
    idx
}

/// A sequence's name, marked (as the tables mark it) where NN − PGT is examined and in-sample.
fn label(e: &Evaluation, source: BiasSource) -> String {
    if source == BiasSource::NnError {
        report::seq_name(e)
    } else {
        e.name.clone()
    }
}

impl BiasesView {
    /// Draws the controls, the rule, the table and the six panels; clicking a sequence selects it.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let ws = ctx.workspace;
        let rule = ws.report.outlier_rule;
        figure_title_ui(ui, &format!("Per-sequence bias ({})", rule.source.label()), &format!("{} sequences", ws.entries.len()));
        if !ctx.export {
            ui.horizontal(|ui| {
                ui.label("Examine:");
                for source in BiasSource::ALL {
                    ui.selectable_value(&mut ctx.settings.outlier_rule.source, source, source.label());
                }
                ui.separator();
                ui.add(
                    egui::Slider::new(&mut ctx.settings.outlier_rule.alpha, 0.001..=0.2)
                        .logarithmic(true)
                        .fixed_decimals(3)
                        .text("α, the family-wise false-flag rate"),
                );
            });
        }
        let cells: usize = ws.report.sequences.iter().map(|e| e.biases.tests.len()).sum();
        let mut caption = format!(
            "Dot: the sequence's {}. Bar: the interval the other sequences predict for it (leave-one-out, Student-t, level 1 − α/{cells}). \
             Orange ringed: flagged, Holm-adjusted p < α = {} over all {cells} sequence × axis cells, so that with no outlier the chance of \
             any flag is at most {:.0} %. Sorted by deviation, most deviant at the top.",
            rule.source.label(),
            rule.alpha,
            rule.alpha * 100.0
        );
        if let Some(why) = &ws.report.bias_outliers_untested {
            caption = format!("Nothing is flagged: {why}. {caption}");
        }
        if rule.source == BiasSource::NnError {
            if let Some(note) = report::in_sample_note(&ws.report) {
                caption = format!("{caption} {note}");
            }
        }
        // A print column keeps the charts; the caption goes to the paper's.
        let narrow = ctx.print_narrow(ui);
        if !narrow {
            ui.label(RichText::new(caption).italics());
            ui.add_space(4.0);
        }
        if !ctx.export {
            if let Some(clicked) = table_ui(ui, ws, *ctx.selected) {
                *ctx.selected = clicked;
            }
            ui.separator();
        }
        key_ui(ui);
        let order = order(ws);
        let spacing = ui.spacing().item_spacing;
        let (min_w, min_h) = if narrow { (60.0, 60.0) } else { (160.0, 150.0) };
        let w = ((ui.available_width() - 2.0 * spacing.x) / 3.0).max(min_w);
        let h = ((ui.available_height() - 2.0 * spacing.y - 40.0) / 2.0).max(min_h);
        let selected = *ctx.selected;
        for sensor in Sensor::ALL {
            ui.horizontal_top(|ui| {
                for axis in 0..3 {
                    ui.vertical(|ui| {
                        if let Some(clicked) = axis_chart_ui(ui, ws, &order, sensor, axis, selected, Vec2::new(w, h), ctx.export) {
                            *ctx.selected = clicked;
                        }
                    });
                }
            });
        }
    }
}

/// The symbols of the panels, drawn as a line of text above them (never over the data).
fn key_ui(ui: &mut Ui) {
    ui.horizontal(|ui| {
        let swatch = |ui: &mut Ui, draw: &dyn Fn(&egui::Painter, egui::Rect)| {
            let (rect, _) = ui.allocate_exact_size(Vec2::new(24.0, 14.0), egui::Sense::hover());
            draw(ui.painter(), rect);
        };
        let interval = interval_color(ui);
        swatch(ui, &move |p, r| {
            p.line_segment([r.left_center(), r.right_center()], Stroke::new(3.0, interval));
        });
        ui.label("interval the others predict");
        ui.add_space(12.0);
        let ink = ui.visuals().text_color();
        swatch(ui, &move |p, r| {
            p.circle_filled(r.center(), 4.5, ink);
        });
        ui.label("the sequence's value");
        ui.add_space(12.0);
        let ring = ui.visuals().text_color();
        swatch(ui, &move |p, r| {
            p.circle_filled(r.center(), 4.5, OUTLIER);
            p.circle_stroke(r.center(), 7.5, Stroke::new(1.5, ring));
        });
        ui.label("flagged (Holm-adjusted p < α)");
    });
}

/// The examined values and adjusted p-values per axis; returns a clicked sequence.
fn table_ui(ui: &mut Ui, ws: &Workspace, selected: usize) -> Option<usize> {
    let source = ws.report.outlier_rule.source;
    let mut clicked = None;
    egui::ScrollArea::vertical().id_salt("bias-table").max_height(ui.available_height() * 0.3).show(ui, |ui| {
        egui::Grid::new("bias-table-grid").striped(true).num_columns(9).min_col_width(64.0).show(ui, |ui| {
            ui.label(RichText::new("sequence").strong());
            for sensor in Sensor::ALL {
                for a in AXES {
                    ui.label(RichText::new(format!("{} {a} [{}]", sensor.key(), sensor.unit())).strong());
                }
            }
            ui.label(RichText::new("flagged (adjusted p)").strong());
            ui.end_row();
            for (i, e) in ws.report.sequences.iter().enumerate() {
                if ui.selectable_label(selected == i, RichText::new(label(e, source)).strong()).clicked() {
                    clicked = Some(i);
                }
                for sensor in Sensor::ALL {
                    let values = report::examined(e, source, sensor);
                    for axis in 0..3 {
                        let k = key(sensor, axis);
                        let text = number(values.map(|m| m[axis]));
                        match e.biases.tests.get(&k) {
                            Some(c) if c.flagged => {
                                let t = RichText::new(text).monospace().strong().color(Color32::BLACK).background_color(OUTLIER);
                                ui.label(t).on_hover_text(cell_hover(c));
                            }
                            Some(c) => {
                                ui.label(RichText::new(text).monospace()).on_hover_text(cell_hover(c));
                            }
                            None => {
                                ui.label(RichText::new(text).monospace()).on_hover_text("not tested: too few sequences with a value");
                            }
                        }
                    }
                }
                let flagged: Vec<String> = e.biases.outlier_axes.iter().map(|(k, p)| format!("{k} ({p:.1e})")).collect();
                ui.label(if flagged.is_empty() { "—".to_string() } else { flagged.join(", ") });
                ui.end_row();
            }
        });
    });
    clicked
}

fn cell_hover(c: &CellResult) -> String {
    format!(
        "others predict {} to {} (mean {})\nt = {:.2}, p = {:.2e}, Holm-adjusted p = {:.2e}{}",
        number(Some(c.interval[0])),
        number(Some(c.interval[1])),
        number(Some(c.test.others_mean)),
        c.test.t,
        c.test.p,
        c.p_adjusted,
        if c.flagged { "\nflagged" } else { "" }
    )
}

/// One axis: a row per sequence (in `order`, the first at the top) with the others' interval
/// and the value; returns a clicked sequence.
#[allow(clippy::too_many_arguments, reason = "one panel of the figure and where it sits")]
fn axis_chart_ui(
    ui: &mut Ui,
    ws: &Workspace,
    order: &[usize],
    sensor: Sensor,
    axis: usize,
    selected: usize,
    size: Vec2,
    export: bool,
) -> Option<usize> {
    let source = ws.report.outlier_rule.source;
    let n = order.len();
    let names: Vec<String> = order
        .iter()
        .map(|&i| {
            let e = &ws.report.sequences[i];
            let name = label(e, source);
            if report::examined(e, source, sensor).is_some() {
                name
            } else {
                format!("{name} (none)")
            }
        })
        .collect();
    let row_y = |rank: usize| (n - 1 - rank) as f64;
    let k = key(sensor, axis);
    let ring = ui.visuals().text_color();
    let ink = ui.visuals().text_color();
    let interval = interval_color(ui);
    // A faint band marks the selected sequence in the window, not in an exported figure.
    let select = (!export).then(|| ui.visuals().selection.bg_fill.gamma_multiply(0.35));
    ui.label(RichText::new(format!("{} {}", if sensor == Sensor::Gyro { "gyroscope" } else { "accelerometer" }, AXES[axis])).strong());
    let response = Plot::new(format!("bias-chart-{k}"))
        .width(size.x)
        .height(size.y)
        .x_axis_label(quantity(source, sensor))
        .x_grid_spacer(crate::ui::plot::nice_grid_spacer)
        .x_axis_formatter(|mark, _| {
            // As many decimals as the 1–2–5 step needs: 0.005 steps print 0.015, not 0.01.
            let decimals = (-mark.step_size.log10().floor()).max(0.0) as usize;
            format!("{:.decimals$}", mark.value)
        })
        // For print, a name per row even where rows are close (egui_plot's default needs 20
        // points between labels and a row as high as the text, which hid every name): names in
        // the small text style.
        .custom_y_axes(vec![if crate::ui::plot::printing() {
            egui_plot::AxisHints::new_y().label_spacing(8.0..=10.0).tick_label_font(egui::TextStyle::Small.resolve(ui.style()))
        } else {
            egui_plot::AxisHints::new_y()
        }])
        .y_axis_min_width(if axis == 0 { 110.0 } else { 8.0 })
        .y_grid_spacer(move |_| (0..n).map(|i| GridMark { value: i as f64, step_size: 1.0 }).collect())
        .y_axis_formatter(move |mark, _| {
            // Names on the left panel of each row; the others share its order.
            let rank = n as f64 - 1.0 - mark.value;
            if axis == 0 && rank >= 0.0 && (rank - rank.round()).abs() < 1e-6 {
                names.get(rank.round() as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_double_click_reset(false)
        .include_y(-0.6)
        .include_y(n as f64 - 0.4)
        .show(ui, |plot_ui| {
            let mut values = Vec::new();
            let mut flagged = Vec::new();
            for (rank, &i) in order.iter().enumerate() {
                let e = &ws.report.sequences[i];
                let y = row_y(rank);
                if let (true, Some(band)) = (i == selected, select) {
                    plot_ui.hline(egui_plot::HLine::new("", y).color(band).width(12.0).allow_hover(false));
                }
                if let Some(c) = e.biases.tests.get(&k) {
                    plot_ui.line(
                        Line::new("", PlotPoints::Owned(vec![PlotPoint::new(c.interval[0], y), PlotPoint::new(c.interval[1], y)]))
                            .color(interval)
                            .width(3.0)
                            .allow_hover(false),
                    );
                    let p = PlotPoint::new(c.test.value, y);
                    if c.flagged {
                        flagged.push(p);
                    } else {
                        values.push(p);
                    }
                } else if let Some(m) = report::examined(e, source, sensor) {
                    values.push(PlotPoint::new(m[axis], y));
                }
            }
            plot_ui.points(Points::new("value", PlotPoints::Owned(values)).color(ink).radius(4.0).shape(MarkerShape::Circle));
            if !flagged.is_empty() {
                plot_ui.points(
                    Points::new("flagged", PlotPoints::Owned(flagged.clone())).color(OUTLIER).radius(4.5).shape(MarkerShape::Circle),
                );
                plot_ui.points(
                    Points::new("flagged", PlotPoints::Owned(flagged)).color(ring).radius(8.0).filled(false).shape(MarkerShape::Circle),
                );
            }
            plot_ui.pointer_coordinate()
        });
    if response.response.clicked() {
        if let Some(p) = response.inner {
            let rank = (n as f64 - 1.0 - p.y).round();
            if rank >= 0.0 && (rank as usize) < n {
                return Some(order[rank as usize]);
            }
        }
    }
    None
}

/// The numbers behind the figure: the engine's bias table as CSV.
pub fn csv(ws: &Workspace) -> String {
    driftlab_engine::report::tables(&ws.report).into_iter().find(|t| t.name == "biases").map(|t| t.to_csv()).unwrap_or_default()
}
