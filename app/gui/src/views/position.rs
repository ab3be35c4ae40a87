//! Position: the 16-combination ATE matrix as a heatmap with numbers on a log colour scale (values
//! span millimetres to kilometres), and RTE against window length for chosen combinations.

use std::fmt::Write as _;

use driftlab_engine::metrics::WINDOWS_S;
use driftlab_engine::report::{combo_key, Evaluation};
use driftlab_engine::Variant;
use egui::{Align2, Color32, FontId, Pos2, Rect, RichText, Sense, Stroke, StrokeKind, Ui, Vec2};
use egui_plot::{MarkerShape, PlotPoint, Points};

use super::{figure_title_ui, number, unavailable_ui, needs_truth_ui, FigureDef, FigureView, ViewCtx};
use crate::plot;
use crate::model::state::Settings;
use crate::model::workspace::SequenceData;

/// The position figure.
#[derive(Default)]
pub struct PositionView;

/// The figure's entry in the registry ([`super::FIGURES`]).
pub const FIGURE: FigureDef = FigureDef {
    key: "position",
    title: "Position",
    time_view: false,
    new_view: || -> Box<dyn FigureView> { Box::<PositionView>::default() },
    csv: |ws, selected, _| ws.entries.get(selected).map(|d| csv(d)),
};

impl FigureView for PositionView {
    fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        PositionView::ui(self, ui, ctx);
    }
}

/// Viridis at 9 stops (perceptually uniform, colour-blind safe), dark to bright.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis at `t` in 0..=1.
pub fn viridis(t: f64) -> Color32 {
    let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    Color32::from_rgb(mix(a[0], b[0]), mix(a[1], b[1]), mix(a[2], b[2]))
}

/// The decades a log colour scale spans for `values`: whole powers of ten around them.
pub fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| *v > 0.0 && v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (-3.0, 3.0);
    }
    let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
    if hi <= lo {
        (lo, lo + 1.0)
    } else {
        (lo, hi)
    }
}

/// Distance in metres with a unit that suits it (mm, m, km).
pub fn metres(x: f64) -> String {
    let a = x.abs();
    if a < 1e-3 {
        format!("{} µm", driftlab_engine::report::format_number(x * 1e6))
    } else if a < 1.0 {
        format!("{} mm", driftlab_engine::report::format_number(x * 1e3))
    } else if a < 1e3 {
        format!("{} m", driftlab_engine::report::format_number(x))
    } else {
        format!("{} km", driftlab_engine::report::format_number(x / 1e3))
    }
}

/// A heatmap cell's value laid out to fit inside `room`: as [`metres`] writes it at the largest
/// size from `size` down to 9 points, else to three significant digits, else the number above
/// its unit (the hover text always has every digit).
fn fitted_label(
    painter: &egui::Painter,
    label: &str,
    value: Option<f64>,
    room: Vec2,
    size: f32,
    ink: Color32,
) -> std::sync::Arc<egui::Galley> {
    let short = value.map(metres_3);
    let mut candidates = vec![label.to_string()];
    candidates.extend(short.clone());
    let mut sizes = Vec::new();
    let mut s = size.floor();
    while s >= 9.0 {
        sizes.push(s);
        s -= 1.0;
    }
    sizes.push(9.0);
    for text in &candidates {
        for &s in &sizes {
            let galley = painter.layout_no_wrap(text.clone(), FontId::proportional(s), ink);
            if galley.size().x <= room.x && galley.size().y <= room.y {
                return galley;
            }
        }
    }
    let stacked = short.unwrap_or_else(|| label.to_string()).replacen(' ', "\n", 1);
    painter.layout(stacked, FontId::proportional(9.0), ink, room.x.max(1.0))
}

/// `x` metres to three significant digits, in the unit [`metres`] picks.
fn metres_3(x: f64) -> String {
    let a = x.abs();
    let (v, unit) = if a < 1e-3 {
        (x * 1e6, "µm")
    } else if a < 1.0 {
        (x * 1e3, "mm")
    } else if a < 1e3 {
        (x, "m")
    } else {
        (x / 1e3, "km")
    };
    let decimals = if v.abs() >= 100.0 {
        0
    } else if v.abs() >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.decimals$} {unit}")
}

impl PositionView {
    /// Draws the figure.
    pub fn ui(&mut self, ui: &mut Ui, ctx: &mut ViewCtx<'_>) {
        let data = ctx.data;
        figure_title_ui(ui, "Position drift: 16 combinations", data.name());
        // A report (JSON) carries ATE and RTE of every combination: it draws this figure too.
        if data.prepared.is_none() && !data.from_report() {
            unavailable_ui(ui, data, "Position drift");
            return;
        }
        if needs_truth_ui(ui, data, "Position drift") {
            return;
        }
        let dark = ctx.dark();
        let e = &data.evaluation;
        // A print column holds the ATE matrix alone, big enough to read; its caption and RTE go
        // to the paper's caption and a figure of their own.
        if ctx.print_narrow(ui) {
            let (w, h) = (ui.available_width(), ui.available_height());
            ate_heatmap_ui(ui, e, w, h - 4.0, dark, &ctx.settings.combos);
            return;
        }
        ui.label(
            RichText::new("ATE over the first 60 s: rows acceleration variant, columns angular-rate variant, integrated with the full motion model from the ground-truth state. Colour: log₁₀ ATE.")
                .italics(),
        );
        ui.horizontal_top(|ui| {
            let h = ui.available_height();
            let left_w = (ui.available_width() * 0.46).min(h + 80.0);
            ui.vertical(|ui| {
                ui.set_width(left_w);
                let heat_h = if ctx.export { h - 8.0 } else { (h - 150.0).max(200.0) };
                if let Some((acc, gyro)) = ate_heatmap_ui(ui, e, left_w, heat_h, dark, &ctx.settings.combos) {
                    ctx.settings.toggle_combo(acc, gyro);
                }
                // The picker is a control: not part of an exported figure.
                if !ctx.export {
                    ui.add_space(6.0);
                    ui.label(RichText::new("Click a cell, or tick it below, to draw that combination in RTE and 3D.").weak());
                    combo_picker_ui(ui, ctx.settings, e, dark);
                }
            });
            ui.separator();
            ui.vertical(|ui| {
                let w = ui.available_width() - 4.0;
                ui.label(RichText::new("RTE by window (estimate reset to ground truth every t seconds)").strong());
                combo_key_ui(ui, e, &ctx.settings.combos, dark);
                rte_plot_ui(ui, e, &ctx.settings.combos, dark, w, ui.available_height() - 8.0);
            });
        });
    }
}

/// The 4 × 4 ATE matrix: a cell per combination, coloured by log ATE, with the value printed;
/// the combinations in `drawn` are framed. Returns the combination whose cell was clicked.
pub fn ate_heatmap_ui(
    ui: &mut Ui,
    e: &Evaluation,
    width: f32,
    height: f32,
    dark: bool,
    drawn: &[(Variant, Variant)],
) -> Option<(Variant, Variant)> {
    let mut clicked = None;
    let values: Vec<Option<f64>> =
        Variant::ALL.iter().flat_map(|&acc| Variant::ALL.iter().map(move |&gyro| e.position.ate_60s.get(acc, gyro).copied())).collect();
    let (lo, hi) = log_range(values.iter().flatten().copied());
    let (response, painter) = ui.allocate_painter(Vec2::new(width, height), Sense::hover());
    let rect = response.rect;
    let text_color = ui.visuals().text_color();
    let label_w = 70.0;
    // Room for the colour bar and its longest label ("100 mm").
    let bar_w = 100.0;
    let top = 36.0;
    let grid =
        Rect::from_min_max(Pos2::new(rect.left() + label_w, rect.top() + top), Pos2::new(rect.right() - bar_w - 8.0, rect.bottom() - 4.0));
    let side = (grid.width().min(grid.height()) / 4.0).floor();
    let grid = Rect::from_min_size(grid.min, Vec2::splat(side * 4.0));
    let font = FontId::proportional((side * 0.17).clamp(11.0, 18.0));
    painter.text(
        Pos2::new(grid.center().x, rect.top() + 2.0),
        Align2::CENTER_TOP,
        "angular-rate (gyro) variant",
        FontId::proportional(13.0),
        text_color,
    );
    painter.text(Pos2::new(rect.left() + 2.0, grid.top() - 4.0), Align2::LEFT_BOTTOM, "acc", FontId::proportional(13.0), text_color);
    for (i, &acc) in Variant::ALL.iter().enumerate() {
        let y = grid.top() + side * (i as f32 + 0.5);
        painter.text(
            Pos2::new(grid.left() - 8.0, y),
            Align2::RIGHT_CENTER,
            acc.label(),
            FontId::proportional(15.0),
            plot::variant_color(acc, dark),
        );
        for (j, &gyro) in Variant::ALL.iter().enumerate() {
            if i == 0 {
                let x = grid.left() + side * (j as f32 + 0.5);
                painter.text(
                    Pos2::new(x, grid.top() - 4.0),
                    Align2::CENTER_BOTTOM,
                    gyro.label(),
                    FontId::proportional(15.0),
                    plot::variant_color(gyro, dark),
                );
            }
            let cell =
                Rect::from_min_size(Pos2::new(grid.left() + side * j as f32, grid.top() + side * i as f32), Vec2::splat(side)).shrink(1.0);
            let value = values[i * 4 + j];
            let (fill, label) = match value {
                Some(v) if v > 0.0 => (viridis((v.log10() - lo) / (hi - lo)), metres(v)),
                Some(v) => (viridis(0.0), metres(v)),
                None => (ui.visuals().faint_bg_color, "—".to_string()),
            };
            painter.rect_filled(cell, 2.0, fill);
            let luminance = 0.299 * f32::from(fill.r()) + 0.587 * f32::from(fill.g()) + 0.114 * f32::from(fill.b());
            let ink = if value.is_none() {
                text_color
            } else if luminance > 140.0 {
                Color32::BLACK
            } else {
                Color32::WHITE
            };
            let galley = fitted_label(&painter, &label, value, cell.shrink(6.0).size(), font.size, ink);
            painter.galley(cell.center() - galley.size() / 2.0, galley, ink);
            if drawn.contains(&(acc, gyro)) {
                // Framed in the combination's own colour, over a ring of the text colour so it
                // stands out on any cell.
                painter.rect_stroke(cell.shrink(2.0), 2.0, Stroke::new(4.0, text_color), StrokeKind::Inside);
                painter.rect_stroke(cell.shrink(3.0), 2.0, Stroke::new(2.0, plot::combo_color(acc, gyro, dark)), StrokeKind::Inside);
            }
            let sense = if value.is_some() { Sense::click() } else { Sense::hover() };
            let hover = ui.interact(cell, ui.scope_id().with(("ate", i, j)), sense);
            let key = combo_key(acc, gyro);
            let why = e.position.ate_60s.missing.get(&key).cloned();
            let text = match (value, why) {
                (Some(v), _) => format!("{}: ATE {} m (click: draw it in RTE and 3D)", plot::combo_label(acc, gyro), number(Some(v))),
                (None, Some(why)) => format!("{}: {why}", plot::combo_label(acc, gyro)),
                (None, None) => plot::combo_label(acc, gyro),
            };
            // Named for screen readers (and tests) as its hover text says.
            hover.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Cell, true, text.clone()));
            let hover = hover.on_hover_text(text);
            if hover.clicked() {
                clicked = Some((acc, gyro));
            }
        }
    }
    // Colour bar with a tick per decade.
    let bar = Rect::from_min_max(Pos2::new(grid.right() + 14.0, grid.top()), Pos2::new(grid.right() + 30.0, grid.bottom()));
    let steps = 64;
    for k in 0..steps {
        let t0 = k as f32 / steps as f32;
        let r = Rect::from_min_max(
            Pos2::new(bar.left(), bar.bottom() - bar.height() * (t0 + 1.0 / steps as f32)),
            Pos2::new(bar.right(), bar.bottom() - bar.height() * t0 + 0.5),
        );
        painter.rect_filled(r, 0.0, viridis(f64::from(t0) + 0.5 / f64::from(steps)));
    }
    painter.rect_stroke(bar, 0.0, Stroke::new(1.0, text_color), StrokeKind::Outside);
    let decades = (hi - lo).round() as i32;
    for d in 0..=decades {
        let y = bar.bottom() - bar.height() * d as f32 / decades.max(1) as f32;
        painter.line_segment([Pos2::new(bar.right(), y), Pos2::new(bar.right() + 4.0, y)], Stroke::new(1.0, text_color));
        painter.text(
            Pos2::new(bar.right() + 6.0, y),
            Align2::LEFT_CENTER,
            decade_label(lo as i32 + d),
            FontId::proportional(11.0),
            text_color,
        );
    }
    painter.text(Pos2::new(bar.center().x, bar.top() - 4.0), Align2::CENTER_BOTTOM, "ATE", FontId::proportional(12.0), text_color);
    clicked
}

/// The key of the RTE plot, outside it: each drawn combination as its line is drawn.
pub fn combo_key_ui(ui: &mut Ui, e: &Evaluation, combos: &[(Variant, Variant)], dark: bool) {
    ui.horizontal_wrapped(|ui| {
        for &(acc, gyro) in combos {
            if e.position.rte.values.get(&combo_key(acc, gyro)).is_some_and(Option::is_some) {
                plot::combo_swatch_ui(ui, acc, gyro, dark);
            }
        }
    });
}

/// `10^e` metres as a short colour-bar label: `1 µm`, `10 mm`, `100 m`, `1 km`.
pub fn decade_label(e: i32) -> String {
    match e {
        i32::MIN..=-7 => format!("1e{e} m"),
        -6..=-4 => format!("{} µm", 10i64.pow((e + 6) as u32)),
        -3..=-1 => format!("{} mm", 10i64.pow((e + 3) as u32)),
        0..=2 => format!("{} m", 10i64.pow(e as u32)),
        3..=5 => format!("{} km", 10i64.pow((e - 3) as u32)),
        _ => format!("1e{e} m"),
    }
}

/// A 4 × 4 grid of toggles choosing the combinations drawn in RTE and 3D.
pub fn combo_picker_ui(ui: &mut Ui, settings: &mut Settings, e: &Evaluation, dark: bool) {
    ui.label(RichText::new("Combinations drawn (rows: acc, columns: gyro)").strong());
    egui::Grid::new("combo-picker").num_columns(5).spacing([6.0, 2.0]).show(ui, |ui| {
        ui.label("");
        for g in Variant::ALL {
            ui.label(RichText::new(g.label()).color(plot::variant_color(g, dark)).strong());
        }
        ui.end_row();
        for acc in Variant::ALL {
            ui.label(RichText::new(acc.label()).color(plot::variant_color(acc, dark)).strong());
            for gyro in Variant::ALL {
                let available = e.position.ate_60s.get(acc, gyro).is_some();
                let mut on = settings.combos.contains(&(acc, gyro));
                let r = ui
                    .horizontal(|ui| {
                        let r = ui.add_enabled(available, egui::Checkbox::without_text(&mut on));
                        let (rect, _) = ui.allocate_exact_size(Vec2::new(20.0, 10.0), Sense::hover());
                        let color = if available { plot::combo_color(acc, gyro, dark) } else { ui.visuals().weak_text_color() };
                        let stroke = Stroke::new(2.5, color);
                        let ends = [rect.left_center(), rect.right_center()];
                        if plot::combo_dashed(acc, gyro) {
                            ui.painter().extend(egui::Shape::dashed_line(&ends, stroke, 4.0, 2.0));
                        } else {
                            ui.painter().line_segment(ends, stroke);
                        }
                        r
                    })
                    .inner;
                let r = r.on_hover_text(plot::combo_label(acc, gyro));
                if r.changed() {
                    settings.toggle_combo(acc, gyro);
                }
            }
            ui.end_row();
        }
    });
}

fn rte_plot_ui(ui: &mut Ui, e: &Evaluation, combos: &[(Variant, Variant)], dark: bool, w: f32, h: f32) {
    let mut logs = Vec::new();
    let series: Vec<(Variant, Variant, Vec<PlotPoint>)> = combos
        .iter()
        .filter_map(|&(acc, gyro)| {
            let windows = e.position.rte.values.get(&combo_key(acc, gyro))?.as_ref()?;
            let pts: Vec<PlotPoint> = WINDOWS_S
                .iter()
                .filter_map(|&t| windows.get(&t.to_string()).copied().flatten().filter(|x| *x > 0.0).map(|x| PlotPoint::new(t, x.log10())))
                .collect();
            logs.extend(pts.iter().map(|p| p.y));
            Some((acc, gyro, pts))
        })
        .collect();
    plot::window_plot("rte", "RTE [m]").width(w).height(h.max(150.0)).show(ui, |plot_ui| {
        for &(acc, gyro, ref pts) in &series {
            let (name, color) = (plot::combo_label(acc, gyro), plot::combo_color(acc, gyro, dark));
            plot_ui.line(plot::combo_line(acc, gyro, pts.clone(), dark));
            plot_ui
                .points(Points::new(name, egui_plot::PlotPoints::Owned(pts.clone())).color(color).radius(3.0).shape(MarkerShape::Circle));
        }
        plot::fit_log_bounds(plot_ui, &logs, f64::from(WINDOWS_S[WINDOWS_S.len() - 1]));
    });
}

/// The numbers behind the figure: the ATE matrix and RTE of every combination by window.
pub fn csv(data: &SequenceData) -> String {
    let e = &data.evaluation;
    let mut s = String::from("acc,gyro,ate_60s_m");
    for w in WINDOWS_S {
        let _ = write!(s, ",rte_{w}s_m");
    }
    s.push('\n');
    for acc in Variant::ALL {
        for gyro in Variant::ALL {
            let cell = |x: Option<f64>| x.map(|x| x.to_string()).unwrap_or_default();
            let _ = write!(s, "{},{},{}", acc.key(), gyro.key(), cell(e.position.ate_60s.get(acc, gyro).copied()));
            let windows = e.position.rte.values.get(&combo_key(acc, gyro)).and_then(Option::as_ref);
            for w in WINDOWS_S {
                let _ = write!(s, ",{}", cell(windows.and_then(|m| m.get(&w.to_string()).copied().flatten())));
            }
            s.push('\n');
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_scale_spans_whole_decades() {
        assert_eq!(log_range([0.004, 2.0, 1500.0].into_iter()), (-3.0, 4.0));
        assert_eq!(log_range(std::iter::empty()), (-3.0, 3.0));
        assert_eq!(viridis(0.0), Color32::from_rgb(68, 1, 84));
        assert_eq!(viridis(1.0), Color32::from_rgb(253, 231, 37));
    }

    #[test]
    fn metres_pick_a_readable_unit() {
        assert_eq!(metres(0.0042), "4.200 mm");
        assert_eq!(metres(1e-6), "1.000 µm");
        assert_eq!(decade_label(-6), "1 µm");
        assert_eq!(decade_label(-2), "10 mm");
        assert_eq!(decade_label(4), "10 km");
        assert_eq!(metres(12.5), "12.50 m");
        assert_eq!(metres(2500.0), "2.500 km");
    }
}
