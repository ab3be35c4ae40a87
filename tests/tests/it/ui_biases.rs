//! The Sequences & biases view as a user meets it: the rule and α in the caption, the bias
//! examined and α chosen in the window and followed by the flags, an honest "nothing tested"
//! with too few sequences, an exported figure without the window's controls, and the
//! in-sample badge of the sequence list; every drawn sequence named beside the panels, in the
//! window and in the exports at every preset, with every text inside the figure.

use std::time::Duration;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_engine::outliers::BiasSource;
use driftlab_gui::export::render::FigureSize;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;
use driftlab_tests::texts_at;
use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;

fn app_with(configs: Vec<SyntheticConfig>) -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let n = configs.len();
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Biases, ..Settings::default() });
    app.open_synthetic(configs);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), n, "{:?}", app.messages);
    app
}

fn flights(seeds: impl IntoIterator<Item = u64>) -> Vec<SyntheticConfig> {
    seeds.into_iter().map(|s| SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(s) }).collect()
}

fn harness(app: DriftlabApp) -> Harness<'static, DriftlabApp> {
    driftlab_tests::window(app, true, false, 64)
}

#[test]
fn the_rule_is_stated_and_the_window_chooses_alpha_and_the_bias() {
    let mut configs = flights(1..=6);
    // Ten times the per-flight spread on accelerometer x: flagged at 0.05.
    configs[2].acc.bias[0] += 0.1;
    let flagged_name = configs[2].name.clone();
    let mut h = harness(app_with(configs));
    h.run_steps(2);
    assert!(h.query_by_label_contains("Holm-adjusted p < α = 0.05").is_some(), "the rule and α in the caption");
    // (The flag rate of the others is the engine's tests' business: here, the offset is found.)
    let report = &h.state().workspace.report;
    let injected = report.sequences.iter().find(|e| e.name == flagged_name).expect("loaded");
    assert!(injected.biases.outlier_axes.contains_key("acc.x"), "{:?}", injected.biases);

    // Another α is followed by the report and the caption at once.
    h.state_mut().settings.outlier_rule.alpha = 0.001;
    h.run_steps(2);
    assert_eq!(h.state().workspace.report.outlier_rule.alpha, 0.001);
    assert!(h.query_by_label_contains("p < α = 0.001 over").is_some(), "the caption follows α");

    // Examining RAW − PGT: the caption and the report's rule follow.
    h.get_by_label("RAW − PGT").click();
    h.run_steps(2);
    assert_eq!(h.state().workspace.report.outlier_rule.source, BiasSource::RawError);
    assert!(h.query_by_label_contains("the sequence's RAW − PGT").is_some());
}

#[test]
fn two_sequences_are_not_tested_and_the_view_says_why() {
    let mut h = harness(app_with(flights([1, 2])));
    h.run_steps(2);
    assert!(h.query_by_label_contains("Nothing is flagged: nothing tested: 2 sequences").is_some());
    assert!(h.state().workspace.report.sequences.iter().all(|e| !e.biases.outlier));
}

#[test]
fn an_exported_biases_figure_has_no_controls_and_names_every_sequence() {
    let app = app_with(flights(1..=11));
    let h = driftlab_gui::export::render::figure_harness(ViewKind::Biases, &app.workspace, 0, &app.settings, 0.0, [1600, 1000])
        .expect("offscreen");
    for role in [Role::Button, Role::CheckBox, Role::ComboBox, Role::Slider, Role::RadioButton] {
        let found: Vec<String> = h.query_all_by_role(role).map(|n| format!("{:?}", n.accesskit_node().label())).collect();
        assert!(found.is_empty(), "exported with {role:?}: {found:?}");
    }
    for hint in ["Examine", "Click"] {
        assert!(h.query_by_label_contains(hint).is_none(), "exported with {hint:?}");
    }
    assert!(h.query_all_by_label_contains("Holm-adjusted p < α = 0.05").next().is_some(), "the rule stays in the figure's caption");
}

#[test]
fn the_sequence_list_marks_in_sample_nn() {
    // Seed 11 trained the bundled synthetic networks: its NN is in-sample, seed 1's is not.
    let app = app_with(flights([1, 11]));
    let in_sample: Vec<bool> = app.workspace.entries.iter().map(|e| e.evaluation.nn_in_sample.any()).collect();
    if app.workspace.entries[0].evaluation.nn_networks.is_empty() {
        eprintln!("SKIPPED: this build has no calibrators (feature `torch`), so nothing is in-sample");
        return;
    }
    assert_eq!(in_sample, [false, true]);
    let mut h = harness(app);
    h.run_steps(2);
    assert_eq!(h.query_all_by_label("in-sample").count(), 1, "one badge, on synthetic_11");
}

#[test]
fn the_window_names_every_sequence_beside_the_panels() {
    let names: Vec<String> = flights(1..=8).iter().map(|c| c.name.clone()).collect();
    let mut h = harness(app_with(flights(1..=8)));
    h.run_steps(4);
    let drawn = texts_at(h.output());
    for name in &names {
        // The sequence list, the table, and beside the panels (once per row of panels).
        let n = drawn.iter().filter(|(t, _)| t == name).count();
        assert!(n >= 3, "{name} is drawn {n} times: not beside the panels");
    }
}

#[test]
fn exports_name_every_sequence_and_keep_their_text_inside_at_every_preset() {
    let app = app_with(flights(1..=11));
    let names: Vec<String> = app.workspace.entries.iter().map(|e| e.name().to_string()).collect();
    for (preset, size) in [("page", FigureSize::PAGE), ("column", FigureSize::COLUMN), ("slide", FigureSize::SLIDE)] {
        for dark in [false, true] {
            let settings = Settings { dark, ..app.settings.clone() };
            let h = driftlab_gui::export::render::figure_harness_at(ViewKind::Biases, &app.workspace, 0, &settings, 0.0, &size, false)
                .expect("offscreen");
            let drawn = texts_at(h.output());
            for name in &names {
                assert!(drawn.iter().any(|(t, _)| t == name), "{preset}: {name} is not named");
            }
            let canvas = egui::Rect::from_min_size(egui::Pos2::ZERO, size.canvas_points()).expand(0.5);
            for (text, rect) in &drawn {
                assert!(canvas.contains_rect(*rect), "{preset}: {text:?} at {rect:?} is outside the figure {canvas:?}");
            }
            // Two labelled ticks at least on each of the six panels' x axes.
            let ticks = drawn.iter().filter(|(t, _)| t.parse::<f64>().is_ok()).count();
            assert!(ticks >= 12, "{preset}: {ticks} tick labels on six panels");
        }
    }
}

#[test]
fn one_sequence_is_counted_in_the_singular_and_has_no_bars_to_explain() {
    let mut h = harness(app_with(flights([1])));
    h.run_steps(2);
    assert!(h.query_by_label("— 1 sequence").is_some(), "the title counts one sequence");
    assert!(h.query_by_label_contains("1 sequences").is_none());
    assert!(h.query_by_label_contains("Dot: the sequence's provided bias.").is_some());
    assert!(h.query_by_label_contains("α/0").is_none() && h.query_by_label_contains("over all 0").is_none(), "no count of no cells");
}
