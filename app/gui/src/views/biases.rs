//! Sequences and biases: each loaded sequence's mean bias per axis (the provided bias, RAW − PGT
//! or NN − PGT) against the interval the other sequences predict, outliers flagged by the
//! engine's test at a stated family-wise false-flag rate α ([`driftlab_engine::outliers`]);
//! sorted by deviation; a click selects.

use driftlab_engine::outliers::{BiasSource, CellResult};
use driftlab_engine::report;
use driftlab_engine::{Evaluation, Sensor};
use egui::{Color32, RichText, Stroke, Ui};
use egui_plot::{Line, MarkerShape, PlotPoint, PlotPoints, Points};

use super::{count, figure_title_ui, key_entry_ui, number, text_row_ui, FigureDef, FigureView, ViewCtx, AXES, OUTLIER};
use crate::plot;
use crate::model::workspace::Workspace;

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

/// What `source` examines of `sensor`, as the panels name it: `mean b_w`, `mean RAW − PGT`.
pub fn symbol(source: BiasSource, sensor: Sensor) -> String {
    match (source, sensor) {
        (BiasSource::Provided, Sensor::Gyro) => "mean b_w".to_string(),
        (BiasSource::Provided, Sensor::Acc) => "mean b_a".to_string(),
        (s, _) => format!("mean {}", s.label()),
    }
}

/// What `source` examines, named per sensor, with its unit (after an SI `prefix`).
fn quantity(source: BiasSource, sensor: Sensor, prefix: &str) -> String {
    format!("{} [{prefix}{}]", symbol(source, sensor), sensor.unit())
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
        figure_title_ui(ui, &format!("Per-sequence bias ({})", rule.source.label()), &count(ws.entries.len(), "sequence"));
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
        // Bars, flags and the order are explained only where there are any: a cell is tested
        // against at least two others, so there are none or at least three.
        let mut caption = format!("Dot: the sequence's {}.", rule.source.label());
        if cells > 0 {
            caption = format!(
                "{caption} Bar: the interval the other sequences predict for it (leave-one-out, Student-t, level 1 − α/{cells}). \
                 Orange ringed: flagged, Holm-adjusted p < α = {} over all {cells} sequence × axis cells, so that with no outlier \
                 the chance of any flag is at most {:.0} %. Sorted by deviation, most deviant at the top.",
                rule.alpha,
                rule.alpha * 100.0
            );
        }
        if let Some(why) = &ws.report.bias_outliers_untested {
            caption = format!("Nothing is flagged: {why}. {caption}");
        }
        if rule.source == BiasSource::NnError {
            if let Some(note) = report::in_sample_note(&ws.report) {
                caption = format!("{caption} {note}");
            }
        }
        // A print column keeps the charts; the caption goes to the paper's.
        if !ctx.print_narrow(ui) {
            ui.label(RichText::new(caption).italics());
            ui.add_space(4.0);
        }
        if !ctx.export {
            if let Some(clicked) = table_ui(ui, ws, *ctx.selected) {
                *ctx.selected = clicked;
            }
            ui.separator();
        }
        key_ui(ui, cells > 0);
        // A row per sequence with a value; the others are named here instead of as empty rows.
        let (rows, absent): (Vec<usize>, Vec<usize>) = order(ws)
            .into_iter()
            .partition(|&i| Sensor::ALL.iter().any(|&s| report::examined(&ws.report.sequences[i], rule.source, s).is_some()));
        if !absent.is_empty() {
            let names: Vec<&str> = absent.iter().map(|&i| ws.report.sequences[i].name.as_str()).collect();
            ui.label(RichText::new(format!("No {}: {}.", rule.source.label(), names.join(", "))).weak());
        }
        if rows.is_empty() {
            return;
        }
        if let Some(clicked) = panels_ui(ui, ws, &rows, *ctx.selected, ctx.export) {
            *ctx.selected = clicked;
        }
    }
}

/// The symbols of the panels, drawn as a line of text above them (never over the data), and
/// wrapped where a print column is narrower than the line; `tested`: bars and flags are drawn.
fn key_ui(ui: &mut Ui, tested: bool) {
    ui.horizontal_wrapped(|ui| {
        let ink = ui.visuals().text_color();
        if tested {
            let interval = interval_color(ui);
            key_entry_ui(ui, "interval the others predict", &move |p, r| {
                p.line_segment([r.left_center(), r.right_center()], Stroke::new(3.0, interval));
            });
        }
        key_entry_ui(ui, "the sequence's value", &move |p, r| {
            p.circle_filled(r.center(), 4.5, ink);
        });
        if tested {
            key_entry_ui(ui, "flagged (Holm-adjusted p < α)", &move |p, r| {
                p.circle_filled(r.center(), 4.5, OUTLIER);
                p.circle_stroke(r.center(), 7.5, Stroke::new(1.5, ink));
            });
        }
    });
}

/// The six panels: a group of three axes per sensor, titled above and with its quantity below,
/// the sequences named on the left of each row of panels. Two rows of three where each
/// sequence's row is at least as high as its name, else one row of six (a print column);
/// returns a clicked sequence.
fn panels_ui(ui: &mut Ui, ws: &Workspace, rows: &[usize], selected: usize, export: bool) -> Option<usize> {
    let source = ws.report.outlier_rule.source;
    let names: Vec<String> = rows.iter().map(|&i| label(&ws.report.sequences[i], source)).collect();
    // Small text for print, where the panels are narrow and the rows close.
    let name_font = if plot::printing() { egui::TextStyle::Small } else { egui::TextStyle::Body }.resolve(ui.style());
    let measure = |text: &str| ui.painter().layout_no_wrap(text.to_string(), name_font.clone(), Color32::WHITE).size();
    // egui_plot pads a tick label by 4 points either side.
    let gutter = names.iter().map(|n| measure(n).x).fold(0.0, f32::max) + 10.0;
    let name_h = measure("Ag").y;
    let line_h = ui.text_style_height(&egui::TextStyle::Body);
    let sp = ui.spacing().item_spacing;
    // Each group: its title, the axes' letters, the plots (their tick labels within), its quantity.
    let extra = 3.0 * (line_h + sp.y) + 2.0;
    let tick_h = name_h + 2.0;
    let n = rows.len() as f32;
    let avail = ui.available_size();
    // Stacked, the groups stand half a line apart (the first's quantity from the second's title).
    let stacked_h = (avail.y - 2.0 * sp.y - 0.5 * line_h) / 2.0 - extra;
    let stacked = (stacked_h - tick_h) / n >= 1.2 * name_h;
    let (per_row, plot_h) = if stacked { (3.0, stacked_h) } else { (6.0, avail.y - extra) };
    // Side by side, the two sensors' groups stand a little further apart than their panels.
    let group_gap = if stacked { 0.0 } else { sp.x };
    let data_w = ((avail.x - gutter - group_gap - sp.x * (per_row - 1.0)) / per_row).max(24.0);
    let plot_h = plot_h.max(tick_h + 4.0 * n);
    let panel = Panel { rows, names: &names, name_font, gutter, data_w, plot_h, tick_h, selected, export };
    let mut clicked = None;
    let mut group = |ui: &mut Ui, sensor: Sensor, named: bool| {
        ui.vertical(|ui| {
            if let Some(c) = group_ui(ui, ws, &panel, sensor, named) {
                clicked = Some(c);
            }
        });
    };
    if stacked {
        group(ui, Sensor::Gyro, true);
        ui.add_space(0.5 * line_h);
        group(ui, Sensor::Acc, true);
    } else {
        ui.horizontal_top(|ui| {
            group(ui, Sensor::Gyro, true);
            ui.add_space(group_gap);
            group(ui, Sensor::Acc, false);
        });
    }
    clicked
}

/// The sizes and rows shared by every panel.
struct Panel<'a> {
    /// Sequence indices, top to bottom.
    rows: &'a [usize],
    /// Their names, as drawn.
    names: &'a [String],
    /// The names' font, and the tick labels'.
    name_font: egui::FontId,
    /// Width of the names left of the first panel of a row, points.
    gutter: f32,
    /// Width of a plot's data area, points.
    data_w: f32,
    /// Height of a plot with its tick labels, points.
    plot_h: f32,
    /// Height of the tick labels under a plot, points.
    tick_h: f32,
    selected: usize,
    export: bool,
}

/// One sensor's three panels under its name, its quantity once below them; `named`: the
/// sequences' names on the left of the first.
fn group_ui(ui: &mut Ui, ws: &Workspace, p: &Panel<'_>, sensor: Sensor, named: bool) -> Option<usize> {
    let source = ws.report.outlier_rule.source;
    let sp = ui.spacing().item_spacing.x;
    let lead = if named { p.gutter } else { 0.0 };
    let span = |k: usize| (lead + k as f32 * (p.data_w + sp), p.data_w);
    let all = (lead, 3.0 * p.data_w + 2.0 * sp);
    let (scale, prefix) = plot::si_prefix(max_abs(ws, p.rows, sensor));
    let heading = if sensor == Sensor::Gyro { "gyroscope" } else { "accelerometer" };
    text_row_ui(ui, lead + all.1, &[(all, RichText::new(heading).strong())]);
    text_row_ui(ui, lead + all.1, &[0, 1, 2].map(|k| (span(k), RichText::new(AXES[k]).strong())));
    let mut clicked = None;
    ui.horizontal_top(|ui| {
        for axis in 0..3 {
            if let Some(c) = axis_chart_ui(ui, ws, p, sensor, axis, named && axis == 0, scale) {
                clicked = Some(c);
            }
        }
    });
    text_row_ui(ui, lead + all.1, &[(all, RichText::new(quantity(source, sensor, prefix)))]);
    clicked
}

/// The largest magnitude drawn for `sensor`: values and the others' intervals.
fn max_abs(ws: &Workspace, rows: &[usize], sensor: Sensor) -> f64 {
    let source = ws.report.outlier_rule.source;
    let mut m = 0.0_f64;
    for &i in rows {
        let e = &ws.report.sequences[i];
        for v in report::examined(e, source, sensor).into_iter().flatten() {
            m = m.max(v.abs());
        }
        for axis in 0..3 {
            if let Some(c) = e.biases.tests.get(&key(sensor, axis)) {
                m = m.max(c.interval[0].abs()).max(c.interval[1].abs());
            }
        }
    }
    m
}

/// One axis: a row per sequence (the first at the top) with the others' interval and the
/// value (times `scale`, the quantity's SI prefix), names on the left where `named`; returns a
/// clicked sequence.
fn axis_chart_ui(ui: &mut Ui, ws: &Workspace, p: &Panel<'_>, sensor: Sensor, axis: usize, named: bool, scale: f64) -> Option<usize> {
    let source = ws.report.outlier_rule.source;
    let n = p.rows.len();
    let k = key(sensor, axis);
    // What each row draws: its interval, its value (flagged or not); the band of the selected
    // sequence where it has a value (in the window, not in an exported figure).
    let (mut intervals, mut values, mut flagged, mut band) = (Vec::new(), Vec::new(), Vec::new(), None);
    for (rank, &i) in p.rows.iter().enumerate() {
        let e = &ws.report.sequences[i];
        let y = (n - 1 - rank) as f64;
        let value = match e.biases.tests.get(&k) {
            Some(c) => {
                intervals.push([PlotPoint::new(c.interval[0] * scale, y), PlotPoint::new(c.interval[1] * scale, y)]);
                Some((c.test.value * scale, c.flagged))
            }
            None => report::examined(e, source, sensor).map(|m| (m[axis] * scale, false)),
        };
        if let Some((x, is_flagged)) = value {
            if is_flagged { &mut flagged } else { &mut values }.push(PlotPoint::new(x, y));
            if i == p.selected && !p.export {
                band = Some(y);
            }
        }
    }
    let xs = intervals.iter().flatten().chain(&values).chain(&flagged).map(|q| q.x);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let tick_font = p.name_font.clone();
    let painter = ui.painter().clone();
    let label_w = |text: &str| painter.layout_no_wrap(text.to_string(), tick_font.clone(), Color32::WHITE).size().x;
    let (lo, hi, step) = if lo <= hi { plot::tick_axis(lo, hi, p.data_w, &label_w) } else { (-1.0, 1.0, 1.0) };
    let names = p.names.to_vec();
    let y_axis = egui_plot::AxisHints::new_y()
        // Every row's name however close the rows (the text itself still has to fit).
        .label_spacing(0.0..=1.0)
        .tick_label_font(p.name_font.clone())
        .formatter(move |mark, _| {
            let rank = n as f64 - 1.0 - mark.value;
            if named && rank >= 0.0 && (rank - rank.round()).abs() < 1e-6 {
                names.get(rank.round() as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        });
    let axis_w = if named { p.gutter } else { 0.0 };
    let pitch = (p.plot_h - p.tick_h) / n as f32;
    let ink = ui.visuals().text_color();
    let interval = interval_color(ui);
    let select = ui.visuals().selection.bg_fill.gamma_multiply(0.35);
    let response = plot::row_chart(format!("bias-chart-{k}"), n, (lo, hi, step), p.name_font.clone())
        .width(axis_w + p.data_w)
        .height(p.plot_h)
        .custom_y_axes(vec![y_axis])
        .y_axis_min_width(axis_w)
        .show(ui, |plot_ui| {
            if let Some(y) = band {
                plot_ui.hline(egui_plot::HLine::new("", y).color(select).width((0.8 * pitch).min(2.0 * p.tick_h)).allow_hover(false));
            }
            for [a, b] in intervals {
                plot_ui.line(Line::new("", PlotPoints::Owned(vec![a, b])).color(interval).width(3.0).allow_hover(false));
            }
            let radius = (0.3 * pitch).clamp(2.0, 4.0);
            plot_ui.points(Points::new("value", PlotPoints::Owned(values)).color(ink).radius(radius).shape(MarkerShape::Circle));
            if !flagged.is_empty() {
                plot_ui.points(
                    Points::new("flagged", PlotPoints::Owned(flagged.clone()))
                        .color(OUTLIER)
                        .radius(radius + 0.5)
                        .shape(MarkerShape::Circle),
                );
                plot_ui.points(
                    Points::new("flagged", PlotPoints::Owned(flagged))
                        .color(ink)
                        .radius(2.0 * radius)
                        .filled(false)
                        .shape(MarkerShape::Circle),
                );
            }
            plot_ui.pointer_coordinate()
        });
    if response.response.clicked() {
        if let Some(pos) = response.inner {
            let rank = (n as f64 - 1.0 - pos.y).round();
            if rank >= 0.0 && (rank as usize) < n {
                return Some(p.rows[rank as usize]);
            }
        }
    }
    None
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
                                // No value at all (no ground truth, no IMU) is said as such, not as untested.
                                let why = match (values, e.no_ground_truth.as_deref().or(e.unavailable.as_deref())) {
                                    (None, Some(why)) => format!("no value: {why}"),
                                    _ => "not tested: too few sequences with a value".to_string(),
                                };
                                ui.label(RichText::new(text).monospace()).on_hover_text(why);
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

/// The numbers behind the figure: the engine's bias table as CSV.
pub fn csv(ws: &Workspace) -> String {
    driftlab_engine::report::tables(&ws.report).into_iter().find(|t| t.name == "biases").map(|t| t.to_csv()).unwrap_or_default()
}
