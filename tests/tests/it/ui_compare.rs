//! Calibrators compared, as a user meets it: two static fits loaded beside the bundled networks
//! are each a set, run on every sequence and drawn as rows of the comparison figure; the set
//! chosen in the Calibrators panel fills NN in every other view; a removed set leaves the
//! comparison; with the bundled networks alone the figure says how to get a comparison.

use std::path::Path;
use std::time::Duration;

use driftlab_engine::calib::static_fit::{self, StaticKind};
use driftlab_engine::calib::SensorCalibrator;
use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::{Sensor, Variant};
use driftlab_gui::export::render::FigureSize;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;
use driftlab_tests::{settle, texts};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn flights() -> Vec<SyntheticConfig> {
    (1..=3).map(|s| SyntheticConfig { duration_s: 30.0, ..SyntheticConfig::adis16448(s) }).collect()
}

/// A model folder `dir` holding static fits of `kind` of both sensors on `flight`.
fn fit(dir: &Path, kind: StaticKind, flight: &SyntheticConfig) {
    let sequence = synthetic::generate(flight);
    for sensor in Sensor::ALL {
        let meta = static_fit::train(kind, sensor, std::slice::from_ref(&sequence), &[], 90.0).expect("fits");
        let sensor_dir = dir.join(sensor.key());
        SensorCalibrator::fitted(sensor_dir.clone(), meta).expect("a calibrator").save(&sensor_dir).expect("saved");
    }
}

fn app() -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Calibrators, ..Settings::default() });
    app.open_synthetic(flights());
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 3, "{:?}", app.messages);
    app
}

fn harness(app: DriftlabApp) -> Harness<'static, DriftlabApp> {
    driftlab_tests::window(app, true, false, 64)
}

/// Equal but for the last bits (NN's AOE and the comparison's are computed apart).
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The AOE of NN of the first sequence, and that of the compared set `name` there.
fn nn_and(app: &DriftlabApp, name: &str) -> (f64, f64) {
    let e = &app.workspace.entries[0].evaluation;
    let nn = *e.orientation.aoe_deg.get(Variant::Nn).expect("NN");
    let set = e.calibrated.get(name).unwrap_or_else(|| panic!("{name} compared: {:?}", e.calibrated.keys()));
    (nn, set.aoe_deg.as_ref().expect("AOE").central())
}

#[test]
fn two_loaded_sets_are_compared_and_the_panel_chooses_which_fills_nn() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let (bias, affine) = (dir.path().join("bias_fit"), dir.path().join("affine_fit"));
    fit(&bias, StaticKind::Bias, &flights()[0]);
    fit(&affine, StaticKind::Affine, &flights()[1]);

    let mut h = harness(app());
    settle(&mut h);
    // The bundled networks alone: nothing to compare, and the figure says how to get a comparison.
    let ws = &h.state().workspace;
    assert!(ws.report.calibrators.is_empty(), "{:?}", ws.report.calibrators);
    let figure =
        driftlab_gui::export::render::figure_harness(ViewKind::Compare, ws, 0, &h.state().settings, 0.0, [1200, 800]).expect("offscreen");
    assert!(figure.query_by_label_contains("No calibrators compared yet").is_some());
    assert!(figure.query_by_label_contains("Load another in the Calibrators panel").is_some());
    drop(figure);

    // Two folders loaded: each is a set beside the bundled one, the last fills NN.
    for path in [&bias, &affine] {
        let repaint = Some(h.ctx.clone());
        let backend = h.state().backend.clone();
        h.state_mut().calibrators.start_load(&backend, path.clone(), repaint);
        settle(&mut h);
    }
    let names: Vec<String> = h.state().backend.sets().into_iter().map(|s| s.name).collect();
    assert_eq!(names, ["bundled", "bias_fit", "affine_fit"]);
    let compared: Vec<&str> = h.state().workspace.report.calibrators.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(compared, ["bundled", "bias_fit", "affine_fit"], "every set is compared");
    let (nn, affine_aoe) = nn_and(h.state(), "affine_fit");
    assert!(same(nn, affine_aoe), "the last loaded fills NN: {nn} against {affine_aoe}");

    // The comparison figure: a row for each set on each sequence, a title for each panel.
    let app = h.state();
    let figure =
        driftlab_gui::export::render::figure_harness_at(ViewKind::Compare, &app.workspace, 0, &app.settings, 0.0, &FigureSize::PAGE, false)
            .expect("offscreen");
    let drawn = texts(figure.output());
    for name in ["bundled", "bias_fit", "affine_fit"] {
        let rows = drawn.iter().filter(|t| *t == name).count();
        assert!(rows >= 3, "{name}: {rows} rows for three sequences: {drawn:?}");
    }
    for text in ["gyro bias removed", "acc bias removed", "AOE", "AVE", "ATE 60 s", "[°]", "[m/s]", "[m]", "synthetic_01"] {
        assert!(drawn.iter().any(|t| t == text), "{text:?} is not drawn: {drawn:?}");
    }
    drop(figure);
    // The signals: NN (affine_fit's), and the other sets compared, each named in its colour.
    let figure = driftlab_gui::export::render::figure_harness(ViewKind::Signals, &app.workspace, 0, &app.settings, 0.0, [1400, 900])
        .expect("offscreen");
    let drawn = texts(figure.output());
    let at = drawn.iter().position(|t| t == "also compared:").unwrap_or_else(|| panic!("the other sets are keyed: {drawn:?}"));
    assert_eq!(&drawn[at + 1..at + 3], ["bundled", "bias_fit"], "{drawn:?}");
    drop(figure);

    // The panel's choice: bias_fit fills NN, in every view, after one evaluation.
    h.get_by_label("bias_fit").click();
    settle(&mut h);
    let (nn, bias_aoe) = nn_and(h.state(), "bias_fit");
    assert!(same(nn, bias_aoe), "NN is the chosen set's: {nn} against {bias_aoe}");
    assert!(!same(bias_aoe, affine_aoe), "two different calibrators");
    assert_eq!(h.state().backend.sets().iter().find(|s| s.nn).map(|s| s.name.clone()).as_deref(), Some("bias_fit"));

    // Removing a set takes it out of the comparison; NN falls back to the bundled networks.
    // The first set with a remove button is bias_fit (the bundled one has none).
    h.query_all_by_label("remove").next().expect("a remove button").click();
    settle(&mut h);
    let compared: Vec<&str> = h.state().workspace.report.calibrators.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(compared, ["bundled", "affine_fit"]);
    let (nn, bundled_aoe) = nn_and(h.state(), "bundled");
    assert!(same(nn, bundled_aoe), "the bundled networks fill NN again: {nn} against {bundled_aoe}");
}
