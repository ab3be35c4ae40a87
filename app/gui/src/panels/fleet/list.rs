//! The selected entry, with the button that opens its raw data, and the list: a row per entry in
//! the chosen order, sorted by any column, only its visible rows drawn.

use std::path::PathBuf;

use driftlab_engine::fleet::Grouping;
use driftlab_engine::outliers::{Adjustment, BiasSource, CellResult, AXIS_KEYS};
use driftlab_engine::Sensor;
use egui::{Align, Color32, Layout, RichText, Sense, Ui};
use egui_extras::{Column, TableBuilder};

use super::{column_title, in_sample_badge, Actions, Scales};
use crate::model::fleet::{FleetState, Reach, SortKey};
use crate::views::{number, OUTLIER};

/// The selected entry: its name, unit, summary and raw data, and the button that opens them.
pub(super) fn selection_ui(ui: &mut Ui, state: &mut FleetState, actions: &mut Actions) {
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
pub(super) fn list_ui(ui: &mut Ui, state: &mut FleetState, order: &[usize], scales: Scales, actions: &mut Actions) {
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
