//! The overview: six small panels, a row per sensor, each axis's examined value of every entry
//! against its rank in the list, flagged cells in the outlier colour; a hover names the point, a
//! click selects it.

use driftlab_engine::fleet::Grouping;
use driftlab_engine::outliers::AXIS_KEYS;
use driftlab_engine::Sensor;
use egui::{RichText, Stroke, Ui, Vec2};
use egui_plot::{GridInput, GridMark, PlotPoint, VLine};

use super::{neutral, sort_words, Actions, Scales};
use crate::model::fleet::FleetState;
use crate::plot;
use crate::views::biases::symbol;
use crate::views::{key_entry_ui, number, AXES, OUTLIER};

/// The six panels, a row per sensor: each axis's examined value of every entry against its
/// rank in the list's order; a click selects.
#[allow(clippy::too_many_arguments)]
pub(super) fn overview_ui(
    ui: &mut Ui,
    state: &FleetState,
    order: &[usize],
    scales: Scales,
    height: f32,
    dark: bool,
    actions: &mut Actions,
) {
    let Some(fleet) = &state.fleet else { return };
    let source = fleet.outlier_rule.source;
    let by_unit = fleet.outlier_rule.grouping == Grouping::ByUnit;
    let ink = ui.visuals().text_color();
    let grey = neutral(dark);
    let line_h = ui.text_style_height(&egui::TextStyle::Body);
    let sp = ui.spacing().item_spacing;
    ui.horizontal_wrapped(|ui| {
        ui.label(format!(
            "Each point is an entry: x its rank in the list below (sorted by {}), y its value.",
            sort_words(state, by_unit, scales)
        ));
        key_entry_ui(ui, "not flagged", &move |p, r| {
            p.circle_filled(r.center(), 2.0, grey);
        });
        key_entry_ui(ui, "flagged cell (adjusted p < α)", &move |p, r| {
            p.circle_filled(r.center(), 3.5, OUTLIER);
            p.circle_stroke(r.center(), 5.5, Stroke::new(1.0, ink));
        });
        let select = ui.visuals().selection.bg_fill;
        key_entry_ui(ui, "selected", &move |p, r| {
            p.line_segment([r.center_top(), r.center_bottom()], Stroke::new(2.0, select));
        });
    });
    let w = ((ui.available_width() - 2.0 * sp.x) / 3.0).floor().max(120.0);
    let plot_h = ((height - 2.0 * (line_h + sp.y) - sp.y) / 2.0).max(70.0);
    for (row, sensor) in Sensor::ALL.into_iter().enumerate() {
        let (scale, prefix) = scales[row];
        ui.horizontal_top(|ui| {
            for (axis, letter) in AXES.iter().enumerate() {
                ui.vertical(|ui| {
                    ui.set_width(w);
                    ui.label(RichText::new(format!("{} {letter} [{prefix}{}]", symbol(source, sensor), sensor.unit())).strong());
                    let k = 3 * row + axis;
                    let unit = format!("{prefix}{}", sensor.unit());
                    let x_label = (row == 1).then_some("rank in the list");
                    if let Some(i) = panel_ui(ui, state, order, k, scale, &unit, Vec2::new(w, plot_h), x_label, dark) {
                        actions.select = Some((i, true));
                    }
                });
            }
        });
    }
}

/// Ticks of the rank axis: whole ranks, about six to a panel, none so near an edge that its
/// label would be cut.
fn rank_marks(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let step = plot::nice_step_at_least(((hi - lo) / 6.0).max(1.0));
    let edge = 0.03 * (hi - lo);
    plot::marks_every(step, (lo, hi)).into_iter().filter(|m| m.value > lo + edge && m.value < hi - edge).collect()
}

/// Ticks of a value axis `plot_h` points high: a 1–2–5 step, one about every 30 points.
fn value_marks(plot_h: f32) -> impl Fn(GridInput) -> Vec<GridMark> {
    move |input: GridInput| {
        let (lo, hi) = input.bounds;
        let step = plot::nice_step_at_least((hi - lo) / f64::from((plot_h / 30.0).max(2.0)));
        plot::marks_every(step, (lo, hi))
    }
}

/// One axis of every entry; returns the entry clicked.
#[allow(clippy::too_many_arguments)]
fn panel_ui(
    ui: &mut Ui,
    state: &FleetState,
    order: &[usize],
    k: usize,
    scale: f64,
    unit: &str,
    size: Vec2,
    x_label: Option<&str>,
    dark: bool,
) -> Option<usize> {
    let entries = state.entries();
    let n = order.len();
    let (mut plain, mut marked, mut chosen) = (Vec::with_capacity(n), Vec::new(), None);
    for (rank, &i) in order.iter().enumerate() {
        let Some(v) = state.rows[i].values[k] else { continue };
        let p = PlotPoint::new((rank + 1) as f64, v * scale);
        if state.rows[i].flagged[k] {
            marked.push(p);
        } else {
            plain.push(p);
        }
        if state.selected == Some(i) {
            chosen = Some(p);
        }
    }
    let ink = ui.visuals().text_color();
    let select = ui.visuals().selection.bg_fill;
    let mut chart = plot::static_plot(&format!("fleet-overview-{k}"))
        .width(size.x)
        .height(size.y)
        .show_x(false)
        .show_y(false)
        .set_margin_fraction(Vec2::ZERO)
        .x_grid_spacer(rank_marks)
        .x_axis_formatter(|mark, _| format!("{}", mark.value.round() as i64))
        .custom_y_axes(vec![egui_plot::AxisHints::new_y().formatter(plot::step_ticks).label_spacing(0.0..=1.0)])
        .y_grid_spacer(value_marks(size.y));
    if let Some(words) = x_label {
        chart = chart.x_axis_label(words.to_string());
    }
    // The ranks, and the values' span with room above and below for the largest marker's ring:
    // set every frame, so that a new order or test never keeps the bounds of the last.
    let (lo, hi) = plain.iter().chain(&marked).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let (lo, hi) = match (lo <= hi, hi - lo) {
        (false, _) => (-1.0, 1.0),
        (true, span) if span > 0.0 => (lo - 0.18 * span, hi + 0.18 * span),
        (true, _) => (lo - 0.1 * lo.abs().max(1e-9), hi + 0.1 * hi.abs().max(1e-9)),
    };
    let bounds = egui_plot::PlotBounds::from_min_max([0.5, lo], [n.max(1) as f64 + 0.5, hi]);
    // Radii for the density: a point of 1000 stays a dot, flagged ones stand out by size and ring.
    let radius = if n > 300 {
        1.3
    } else if n > 60 {
        2.0
    } else {
        3.0
    };
    let response = chart.show(ui, |pui| {
        pui.set_plot_bounds(bounds);
        if let Some(p) = chosen {
            pui.vline(VLine::new("", p.x).color(select).width(2.0).allow_hover(false));
        }
    });
    // The points over the plot's grid, in the plot's frame: the many as one mesh of small
    // squares (a thousand circles cost a frame's budget to lay out and tessellate), the few
    // flagged and the selected as rings.
    let t = &response.transform;
    let painter = ui.painter().with_clip_rect(*t.frame());
    let grey = neutral(dark);
    if n > 300 {
        let mut mesh = egui::Mesh::default();
        for p in &plain {
            mesh.add_colored_rect(egui::Rect::from_center_size(t.position_from_point(p), Vec2::splat(2.0 * radius)), grey);
        }
        painter.add(egui::Shape::mesh(mesh));
    } else {
        for p in &plain {
            painter.circle_filled(t.position_from_point(p), radius, grey);
        }
    }
    for p in &marked {
        let at = t.position_from_point(p);
        painter.circle_filled(at, radius + 2.2, OUTLIER);
        painter.circle_stroke(at, radius + 3.8, Stroke::new(1.0, ink));
    }
    if let Some(p) = chosen {
        painter.circle_stroke(t.position_from_point(&p), radius + 5.0, Stroke::new(1.5, ink));
    }
    // The entry nearest the pointer, within 8 points of it.
    let pos = response.response.hover_pos()?;
    let reach = 8.0;
    let (x0, x1) = (t.value_from_position(pos - Vec2::new(reach, 0.0)).x, t.value_from_position(pos + Vec2::new(reach, 0.0)).x);
    let first = (x0.floor().max(1.0) as usize).min(n);
    let last = (x1.ceil().max(1.0) as usize).min(n);
    let mut best: Option<(f32, usize, f64, egui::Pos2)> = None;
    for rank in first..=last {
        let i = order[rank - 1];
        let Some(v) = state.rows[i].values[k] else { continue };
        let at = t.position_from_point(&PlotPoint::new(rank as f64, v * scale));
        let d = at.distance(pos);
        if d <= reach && best.is_none_or(|(bd, ..)| d < bd) {
            best = Some((d, i, v * scale, at));
        }
    }
    let (_, i, v, at) = best?;
    let e = &entries[i];
    let mut text = format!("{}: {} {unit}", e.name, number(Some(v)));
    if let Some(c) = e.biases.tests.get(AXIS_KEYS[k]) {
        text += &format!(", adjusted p {}{}", number(Some(c.p_adjusted)), if c.flagged { ", flagged" } else { "" });
    }
    hover_label(ui, at, &text);
    response.response.clicked().then_some(i)
}

/// Names the hovered point beside it, at once (a tooltip waits for the pointer to rest).
fn hover_label(ui: &Ui, at: egui::Pos2, text: &str) {
    let painter = ui.ctx().layer_painter(egui::LayerId::new(egui::Order::Tooltip, egui::Id::unique("driftlab-fleet-hover")));
    let ink = ui.visuals().text_color();
    let galley = painter.layout_no_wrap(text.to_string(), egui::TextStyle::Body.resolve(ui.style()), ink);
    let screen = ui.ctx().content_rect();
    let mut min = at + Vec2::new(10.0, -galley.size().y - 8.0);
    min.x = min.x.min(screen.right() - galley.size().x - 6.0);
    min.y = min.y.max(screen.top() + 4.0);
    let rect = egui::Rect::from_min_size(min, galley.size()).expand(4.0);
    painter.rect_filled(rect, 3.0, ui.visuals().window_fill);
    painter.rect_stroke(rect, 3.0, Stroke::new(1.0, ui.visuals().window_stroke.color), egui::StrokeKind::Outside);
    painter.circle_stroke(at, 6.0, Stroke::new(1.5, ink));
    painter.galley(min, galley, ink);
}
