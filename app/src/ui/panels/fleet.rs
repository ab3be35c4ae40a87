//! The Fleet view: summaries of `driftlab eval --summary` tested together for bias outliers,
//! without their raw data (the state and its loading are [`crate::ui::fleet`]). The test's
//! controls and its rule in words; an overview of every entry on six small panels (each axis's
//! examined value against the entry's rank in the list, flagged cells in the outlier colour);
//! a list that draws only its visible rows, sorted by any column; a selected recording whose
//! raw data are reachable opens in the workspace.

use std::path::PathBuf;

use driftlab_engine::fleet::{FleetEntry, Grouping};
use driftlab_engine::outliers::{Adjustment, BiasSource, CellResult, AXIS_KEYS};
use driftlab_engine::Sensor;
use egui::{Align, Color32, Layout, RichText, Sense, Stroke, Ui, Vec2};
use egui_extras::{Column, TableBuilder};
use egui_plot::{GridInput, GridMark, PlotPoint, VLine};

use crate::ui::fleet::{FleetState, Reach, SortKey};
use crate::ui::plot;
use crate::ui::views::biases::symbol;
use crate::ui::views::{count, key_entry_ui, number, AXES, IN_SAMPLE, OUTLIER};

/// The three tests, as the controls name them, with what each assumes.
pub const GROUPINGS: [(Grouping, &str, &str); 3] = [
    (
        Grouping::Fleet,
        "each recording against the fleet",
        "one family of every recording: valid when recordings are independent draws. Recordings of one unit that share its bias are not, so with several units this is a screen for odd recordings",
    ),
    (
        Grouping::ByUnit,
        "each unit's mean against the others",
        "each unit's value (the unweighted mean of its recordings' means) against the other units': valid when units are independent draws, whatever their recordings share",
    ),
    (
        Grouping::WithinUnit,
        "each unit's recordings against each other",
        "one family per unit, each recording against the unit's other recordings; the adjustment spans every unit's cells together, so α holds for the whole fleet",
    ),
];

/// The two adjustments, as the controls name them.
const ADJUSTMENTS: [(Adjustment, &str, &str); 2] = [
    (Adjustment::Holm, "Holm", "the chance of any false flag is at most α (family-wise rate)"),
    (
        Adjustment::BenjaminiHochberg,
        "Benjamini–Hochberg",
        "the expected fraction of false flags among the flags is at most α (false-discovery rate): more power on large fleets",
    ),
];

/// What the user asked for in a frame, done once the frame's drawing no longer borrows the state.
#[derive(Default)]
struct Actions {
    /// An entry selected, and whether the list scrolls to it (a click in the overview).
    select: Option<(usize, bool)>,
    /// A column header clicked.
    sort: Option<SortKey>,
    /// The selected entry's recordings to open (its button, or a double-click on its row).
    open_selected: bool,
}

/// The SI prefix of each sensor's values (gyroscope, accelerometer): a factor and its symbol.
type Scales = [(f64, &'static str); 2];

/// Draws the Fleet view; returns the paths of recordings to open in the workspace.
pub fn ui(ui: &mut Ui, state: &mut FleetState, dark: bool) -> Option<Vec<PathBuf>> {
    state.refresh();
    if state.summaries.is_empty() {
        empty_ui(ui, state);
        return None;
    }
    header_ui(ui, state);
    controls_ui(ui, state);
    // A control changed: the merge now, so that this frame draws its result.
    state.refresh();
    rule_ui(ui, state);
    if state.fleet.is_none() {
        ui.add_space(12.0);
        let why = state.error.as_deref().unwrap_or("nothing merged");
        ui.label(RichText::new(format!("This test cannot be run on these summaries: {why}")).color(ui.visuals().error_fg_color));
        return None;
    }
    let order = state.order().to_vec();
    let scales = scales(state);
    let mut actions = Actions::default();
    let rest = ui.available_height();
    let overview_h = (rest * 0.46).clamp(200.0, 440.0);
    overview_ui(ui, state, &order, scales, overview_h, dark, &mut actions);
    selection_ui(ui, state, &mut actions);
    list_ui(ui, state, &order, scales, &mut actions);
    if let Some(key) = actions.sort {
        state.sort_by(key);
    }
    if let Some((i, scroll)) = actions.select {
        if scroll {
            state.select(i);
        } else {
            state.selected = Some(i);
        }
    }
    if actions.open_selected {
        let found: Vec<PathBuf> = state
            .selected_reach()
            .iter()
            .filter_map(|(_, r)| match r {
                Reach::Found(p) => Some(p.clone()),
                Reach::Missing(_) => None,
            })
            .collect();
        if !found.is_empty() {
            return Some(found);
        }
    }
    None
}

/// Where nothing is loaded: how to get a fleet.
fn empty_ui(ui: &mut Ui, state: &FleetState) {
    ui.vertical_centered(|ui| {
        ui.add_space(60.0);
        if let Some((title, p)) = state.progress() {
            ui.spinner();
            ui.label(format!("{title}: {}", p.what));
            return;
        }
        ui.label(RichText::new("No fleet loaded").heading());
        ui.add_space(6.0);
        ui.label("A fleet is many recordings, each evaluated on its own into a summary of a few kB:");
        ui.label(RichText::new("driftlab eval --dataset RECORDING --summary out/RECORDING.json --unit LABEL").monospace());
        if cfg!(target_arch = "wasm32") {
            ui.label("then choose the summaries' .json files with “Open report…”, or drop them on the page.");
        } else {
            ui.label("then open the folder of summaries: “Open folders…” above, `driftlab open out/`, or drop the folder (or its .json files) on the window.");
        }
        ui.label("This view tests them together for bias outliers, as `driftlab merge` does, without their raw data.");
    });
}

/// "n summaries", "1 summary".
fn summaries_word(n: usize) -> String {
    if n == 1 {
        "1 summary".into()
    } else {
        format!("{n} summaries")
    }
}

fn header_ui(ui: &mut Ui, state: &FleetState) {
    ui.horizontal(|ui| {
        ui.label(RichText::new("Fleet").heading().strong());
        ui.label(
            RichText::new(format!("— {} in {}", count(state.recording_count(), "recording"), summaries_word(state.summaries.len())))
                .heading(),
        );
        if let Some((title, p)) = state.progress() {
            ui.spinner();
            ui.label(format!("{title}: {}", p.what));
        }
    });
}

/// The test: what against what, the adjustment, α and the bias examined.
fn controls_ui(ui: &mut Ui, state: &mut FleetState) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Test:");
        for (grouping, label, why) in GROUPINGS {
            ui.selectable_value(&mut state.rule.grouping, grouping, label).on_hover_text(why);
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("Adjustment:");
        for (adjust, label, why) in ADJUSTMENTS {
            ui.selectable_value(&mut state.rule.adjust, adjust, label).on_hover_text(why);
        }
        ui.separator();
        let mut alpha = state.alpha_edit.unwrap_or(state.rule.alpha);
        let words = match state.rule.adjust {
            Adjustment::Holm => "α, the family-wise false-flag rate",
            Adjustment::BenjaminiHochberg => "α, the false-discovery rate",
        };
        let r = ui.add(egui::Slider::new(&mut alpha, 0.001..=0.2).logarithmic(true).fixed_decimals(3).text(words));
        // The merge runs when the slider is let go, not on every frame of a drag.
        if r.dragged() {
            state.alpha_edit = Some(alpha);
        } else {
            if r.changed() || state.alpha_edit.is_some() {
                state.rule.alpha = alpha;
            }
            state.alpha_edit = None;
        }
        ui.separator();
        ui.label("Examine:");
        for source in BiasSource::ALL {
            ui.selectable_value(&mut state.rule.source, source, source.label());
        }
    });
}

/// The rule in words, why nothing was tested, the counts, and the in-sample note.
fn rule_ui(ui: &mut Ui, state: &FleetState) {
    let Some(fleet) = &state.fleet else { return };
    ui.label(RichText::new(&fleet.bias_outlier_rule).italics());
    if let Some(why) = &fleet.bias_outliers_untested {
        ui.label(RichText::new(format!("Nothing is flagged: {why}.")).color(ui.visuals().warn_fg_color));
    }
    let entries = &fleet.sequences;
    let flagged = entries.iter().filter(|e| e.biases.outlier).count();
    let what = if fleet.outlier_rule.grouping == Grouping::ByUnit { "units" } else { "recordings" };
    ui.horizontal_wrapped(|ui| {
        for (i, text) in [
            count(fleet.recordings, "recording"),
            count(state.unit_count(), "unit"),
            summaries_word(state.summaries.len()),
            format!("{flagged} of {} {what} flagged", entries.len()),
        ]
        .into_iter()
        .enumerate()
        {
            if i > 0 {
                ui.label("·");
            }
            let text = RichText::new(text).strong();
            ui.label(if i == 3 && flagged > 0 { text.color(Color32::BLACK).background_color(OUTLIER) } else { text });
        }
    });
    if fleet.outlier_rule.source == BiasSource::NnError {
        let marked: Vec<&FleetEntry> = entries.iter().filter(|e| e.nn_in_sample.any()).collect();
        if !marked.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.label(in_sample_badge());
                let mut names: Vec<String> = marked.iter().take(5).map(|e| format!("{} ({})", e.name, e.nn_in_sample.describe())).collect();
                if marked.len() > 5 {
                    names.push(format!("and {} more", marked.len() - 5));
                }
                ui.label(format!(
                    "NN of {} is in-sample, computed on data its network was trained or validated on, so not a held-out result: {}.",
                    if marked.len() == 1 { "1 entry".to_string() } else { format!("{} entries", marked.len()) },
                    names.join("; ")
                ));
            });
        }
    }
}

fn in_sample_badge() -> RichText {
    RichText::new("in-sample").small().strong().color(Color32::WHITE).background_color(IN_SAMPLE)
}

/// The SI prefix of each sensor's values over every entry.
fn scales(state: &FleetState) -> Scales {
    let max_abs = |sensor: usize| {
        state.rows.iter().flat_map(|r| r.values[3 * sensor..3 * sensor + 3].iter().flatten()).fold(0.0_f64, |m, v| m.max(v.abs()))
    };
    [plot::si_prefix(max_abs(0)), plot::si_prefix(max_abs(1))]
}

/// What the list is sorted by, in words ("recording ▲").
fn sort_words(state: &FleetState, by_unit: bool, scales: Scales) -> String {
    let title = column_title(state.sort.key, by_unit, scales).replace('\n', " ");
    format!("{title} {}", if state.sort.descending { "▼" } else { "▲" })
}

/// A column's header: two lines where the name and its unit would not fit the column's width.
fn column_title(key: SortKey, by_unit: bool, scales: Scales) -> String {
    match key {
        SortKey::Name if by_unit => "unit".into(),
        SortKey::Name => "recording".into(),
        SortKey::Unit if by_unit => "recordings".into(),
        SortKey::Unit => "unit".into(),
        SortKey::Duration if by_unit => "total duration\n[s]".into(),
        SortKey::Duration => "duration\n[s]".into(),
        SortKey::Axis(k) => {
            let sensor = Sensor::ALL[k / 3];
            format!("{} {}\n[{}{}]", sensor.key(), AXES[k % 3], scales[k / 3].1, sensor.unit())
        }
        SortKey::SmallestP => "smallest\nadjusted p".into(),
        SortKey::Flagged => "flagged axes\n(adjusted p)".into(),
    }
}

/// Colour of the points not flagged: a neutral grey, lighter than the text.
fn neutral(dark: bool) -> Color32 {
    Color32::from_gray(if dark { 150 } else { 120 })
}

/// The six panels, a row per sensor: each axis's examined value of every entry against its
/// rank in the list's order; a click selects.
#[allow(clippy::too_many_arguments)]
fn overview_ui(ui: &mut Ui, state: &FleetState, order: &[usize], scales: Scales, height: f32, dark: bool, actions: &mut Actions) {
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

/// The selected entry: its name, unit, summary and raw data, and the button that opens them.
fn selection_ui(ui: &mut Ui, state: &mut FleetState, actions: &mut Actions) {
    let reach = state.selected_reach().to_vec();
    let Some(e) = state.selected.and_then(|i| state.entries().get(i)) else {
        ui.label(RichText::new("Click a point or a row to select an entry; double-click a row to open its recording.").weak());
        return;
    };
    let by_unit = !e.recordings.is_empty();
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("Selected:").strong());
        ui.label(RichText::new(&e.name).strong());
        if let (false, Some(unit)) = (by_unit, &e.unit) {
            ui.label(format!("(unit {unit})"));
        }
        let found: Vec<&PathBuf> = reach
            .iter()
            .filter_map(|(_, r)| match r {
                Reach::Found(p) => Some(p),
                Reach::Missing(_) => None,
            })
            .collect();
        let missing: Vec<&str> = reach
            .iter()
            .filter_map(|(_, r)| match r {
                Reach::Missing(why) => Some(why.as_str()),
                Reach::Found(_) => None,
            })
            .collect();
        let label =
            if by_unit { format!("Open its recordings ({} of {} found)", found.len(), reach.len()) } else { "Open recording".into() };
        let button = ui.add_enabled(!found.is_empty(), egui::Button::new(label));
        let button = if found.is_empty() {
            let mut why = missing.iter().take(3).copied().collect::<Vec<_>>().join("\n");
            if missing.len() > 3 {
                why += &format!("\nand {} more", missing.len() - 3);
            }
            button.on_disabled_hover_text(if why.is_empty() { "the summary names no raw data".to_string() } else { why })
        } else {
            button.on_hover_text(format!(
                "opens {} in the workspace: the other views then show it",
                found.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ))
        };
        if button.clicked() {
            actions.open_selected = true;
        }
        let files = match &e.summaries[..] {
            [one] => one.clone(),
            [first, rest @ ..] => format!("{first} and {} more", rest.len()),
            [] => "—".into(),
        };
        let raw = match (&reach[..], by_unit) {
            ([(source, Reach::Found(_))], false) => format!("raw data: {source}"),
            ([(_, Reach::Missing(why))], false) => format!("raw data: {why}"),
            _ => format!("{} recordings", e.recordings.len()),
        };
        ui.label(RichText::new(format!("summary: {files} · {raw}")).weak());
    });
}

/// The list: a row per entry in the chosen order, only the visible rows drawn.
fn list_ui(ui: &mut Ui, state: &mut FleetState, order: &[usize], scales: Scales, actions: &mut Actions) {
    let Some(fleet) = &state.fleet else { return };
    let by_unit = fleet.outlier_rule.grouping == Grouping::ByUnit;
    let nn = fleet.outlier_rule.source == BiasSource::NnError;
    let adjust = fleet.outlier_rule.adjust;
    let entries = &fleet.sequences;
    let row_h = ui.text_style_height(&egui::TextStyle::Body).max(18.0) + 2.0;
    // The columns' widths as drawn at 1440 points, narrowed to fit what is left of the window.
    let fit = ((ui.available_width() - 12.0 * ui.spacing().item_spacing.x - 150.0) / 920.0).clamp(0.6, 1.0);
    let width = |w: f32| (w * fit).round();
    let mut table = TableBuilder::new(ui)
        .id_salt("fleet-list")
        .striped(true)
        .resizable(true)
        .sense(Sense::click())
        .cell_layout(Layout::left_to_right(Align::Center))
        .auto_shrink([false, false])
        .min_scrolled_height(0.0)
        .column(Column::initial(width(150.0)).at_least(60.0).clip(true))
        .column(Column::initial(width(90.0)).at_least(40.0).clip(true))
        .column(Column::initial(width(80.0)).at_least(40.0).clip(true))
        .columns(Column::initial(width(84.0)).at_least(40.0).clip(true), 6)
        .column(Column::initial(width(96.0)).at_least(40.0).clip(true))
        .column(Column::remainder().at_least(90.0).clip(true));
    if let Some(row) = state.scroll_to.take() {
        table = table.scroll_to_row(row, Some(Align::Center));
    }
    let (sort, selected) = (state.sort, state.selected);
    let rows = &state.rows;
    let mut drawn: Option<std::ops::Range<usize>> = None;
    let output = table
        .header(2.0 * row_h + 2.0, |mut header| {
            for key in SortKey::ALL {
                header.col(|ui| {
                    let mut text = column_title(key, by_unit, scales);
                    if sort.key == key {
                        text += if sort.descending { " ▼" } else { " ▲" };
                    }
                    let r = ui
                        .add(egui::Button::new(RichText::new(text).strong()).frame(false).wrap_mode(egui::TextWrapMode::Extend))
                        .on_hover_text("sort by this column; click again to reverse");
                    if r.clicked() {
                        actions.sort = Some(key);
                    }
                });
            }
        })
        .body(|body| {
            body.rows(row_h, order.len(), |mut row| {
                let r = row.index();
                drawn = Some(drawn.as_ref().map_or(r..r + 1, |d| d.start.min(r)..d.end.max(r + 1)));
                let i = order[row.index()];
                let e = &entries[i];
                row.set_selected(selected == Some(i));
                row.col(|ui| {
                    plain(ui, RichText::new(&e.name).strong());
                    if nn && e.nn_in_sample.any() {
                        ui.label(in_sample_badge()).on_hover_text(format!(
                            "NN is in-sample ({}): its network was trained or validated on this data",
                            e.nn_in_sample.describe()
                        ));
                    }
                });
                // The other cells are painted, not laid out as widgets: a row costs a name's label
                // and ten texts.
                row.col(|ui| {
                    let text = if by_unit { rows[i].members.to_string() } else { e.unit.clone().unwrap_or_else(|| "—".into()) };
                    cell_text(ui, RichText::new(text), false);
                });
                row.col(|ui| cell_text(ui, RichText::new(format!("{:.1}", rows[i].duration_s)).monospace(), true));
                for k in 0..6 {
                    let (_, r) = row.col(|ui| {
                        let text = RichText::new(number(rows[i].values[k].map(|v| v * scales[k / 3].0))).monospace();
                        let text = if rows[i].flagged[k] { text.strong().color(Color32::BLACK).background_color(OUTLIER) } else { text };
                        cell_text(ui, text, true);
                    });
                    if r.hovered() {
                        match e.biases.tests.get(AXIS_KEYS[k]) {
                            Some(c) => r.on_hover_text(cell_hover(c, scales[k / 3], Sensor::ALL[k / 3], adjust)),
                            None => r.on_hover_text("not tested: fewer than three entries with a value"),
                        };
                    }
                }
                row.col(|ui| cell_text(ui, RichText::new(number(rows[i].smallest_p)).monospace(), true));
                row.col(|ui| {
                    let axes: Vec<String> = e.biases.outlier_axes.iter().map(|(k, p)| format!("{k} ({p:.1e})")).collect();
                    cell_text(ui, RichText::new(if axes.is_empty() { "—".to_string() } else { axes.join(", ") }), false);
                });
                let r = row.response();
                if r.double_clicked() {
                    actions.select = Some((i, false));
                    actions.open_selected = true;
                } else if r.clicked() {
                    actions.select = Some((i, false));
                }
            });
        });
    state.list_rect = output.inner_rect;
    state.rows_drawn = drawn.unwrap_or(0..0);
}

/// A label that lets clicks through to its row.
fn plain(ui: &mut Ui, text: RichText) -> egui::Response {
    ui.add(egui::Label::new(text).selectable(false).truncate())
}

/// A cell's text, painted (no widget), left- or right-aligned and cut at the cell's edge.
fn cell_text(ui: &mut Ui, text: RichText, right: bool) {
    let rect = ui.max_rect();
    let galley = egui::WidgetText::from(text).into_galley(ui, Some(egui::TextWrapMode::Truncate), rect.width(), egui::TextStyle::Body);
    let x = if right { rect.right() - galley.size().x } else { rect.left() };
    ui.painter().galley(egui::pos2(x, rect.center().y - 0.5 * galley.size().y), galley, ui.visuals().text_color());
}

/// A cell's test, for its tooltip: the interval the others predict and the p-values.
fn cell_hover(c: &CellResult, (scale, prefix): (f64, &str), sensor: Sensor, adjust: Adjustment) -> String {
    let unit = format!("{prefix}{}", sensor.unit());
    let name = match adjust {
        Adjustment::Holm => "Holm",
        Adjustment::BenjaminiHochberg => "Benjamini–Hochberg",
    };
    format!(
        "the others predict {} to {} {unit} (their mean {})\nt = {:.2}, p = {:.2e}, {name}-adjusted p = {:.2e}{}",
        number(Some(c.interval[0] * scale)),
        number(Some(c.interval[1] * scale)),
        number(Some(c.test.others_mean * scale)),
        c.test.t,
        c.test.p,
        c.p_adjusted,
        if c.flagged { "\nflagged" } else { "" }
    )
}
