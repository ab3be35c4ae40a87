//! The Fleet view: summaries of `driftlab eval --summary` tested together for bias outliers,
//! without their raw data (the state and its loading are [`crate::model::fleet`]). The test's
//! controls and its rule in words; an overview of every entry on six small panels (each axis's
//! examined value against the entry's rank in the list, flagged cells in the outlier colour);
//! a list that draws only its visible rows, sorted by any column; a selected recording whose
//! raw data are reachable opens in the workspace.
//!
//! Here the frame, the controls, the rule and the counts; the overview's panels in `overview`,
//! the selection and the list in `list`.

mod list;
mod overview;

use std::path::PathBuf;

use driftlab_engine::fleet::{FleetEntry, Grouping};
use driftlab_engine::outliers::{Adjustment, BiasSource};
use driftlab_engine::Sensor;
use egui::{Color32, RichText, Ui};

use crate::model::fleet::{FleetState, Reach, SortKey};
use crate::plot;
use crate::views::{count, AXES, IN_SAMPLE, OUTLIER};
use list::{list_ui, selection_ui};
use overview::overview_ui;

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
