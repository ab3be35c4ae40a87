//! The Sequences & biases view as a user meets it: the rule and α in the caption, the bias
//! examined and α chosen in the window and followed by the flags, an honest "nothing tested"
//! with too few sequences, an exported figure without the window's controls, and the
//! in-sample badge of the sequence list.

use std::time::Duration;

use driftlab::ui::state::{Settings, ViewKind};
use driftlab::ui::DriftlabApp;
use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_engine::outliers::BiasSource;
use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;

fn app_with(configs: Vec<SyntheticConfig>) -> DriftlabApp {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("driftlab-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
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
    Harness::builder()
        .with_size(egui::Vec2::new(1440.0, 900.0))
        .with_max_steps(64)
        .with_context_setup(driftlab::ui::fonts::install)
        .build_ui_state(|ui, app: &mut DriftlabApp| app.frame_ui(ui), app)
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
    let h = driftlab::ui::export::figure_harness(ViewKind::Biases, &app.workspace, 0, &app.settings, 0.0, [1600, 1000]).expect("offscreen");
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
