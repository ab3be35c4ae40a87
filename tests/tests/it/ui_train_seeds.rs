//! Training several seeds from the Calibrators panel, as a user does it: the seeds field names
//! two seeds, the panel trains them in turn with the seed and the epoch in its progress, and the
//! result fills NN as an ensemble (NN the mean of the seeds, the comparison their spread); a
//! Cancel within the first seed keeps that seed alone as the ensemble and says so.
//!
//! These tests need the `driftlab-torch` helper (built by `cargo test --workspace`); without it
//! they say so and pass.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use driftlab_engine::calib::helper;
use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_engine::report::Metric;
use driftlab_engine::Variant;
use driftlab_gui::model::calibrators::TRAINED;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::panels::calibrators::{Training, CANCEL_KEEPS};
use driftlab_gui::DriftlabApp;
use driftlab_tests::{settle, texts};
use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// Whether the helper that trains is built; if not, why the test is skipped.
fn helper_built() -> bool {
    match helper::locate() {
        Ok(_) => true,
        Err(e) => {
            eprintln!("SKIPPED: training needs the driftlab-torch helper (cargo build --workspace): {e}");
            false
        }
    }
}

/// One short synthetic flight, evaluated, with the Calibrators panel shown.
fn app() -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Calibrators, ..Settings::default() });
    app.open_synthetic(vec![SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(1) }]);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 1, "{:?}", app.messages);
    app
}

fn harness(app: DriftlabApp) -> Harness<'static, DriftlabApp> {
    driftlab_tests::window(app, false, true, 64)
}

/// Writes the window as drawn now for a person to look at (not compared with anything).
fn keep_render(h: &mut Harness<'static, DriftlabApp>, name: &str) {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.png"));
    h.render().expect("render").save(&path).expect("PNG written");
    eprintln!("the panel as drawn: {}", path.display());
}

/// Fills the training form through the panel: the flight to train on, `epochs`, and `seeds`.
fn fill_form(h: &mut Harness<'static, DriftlabApp>, epochs: u32, seeds: &str) {
    h.run_steps(2);
    let name = h.state().workspace.entries[0].name().to_string();
    h.get_by_role_and_label(Role::CheckBox, &name).click();
    h.run_steps(1);
    h.get_by_label("epochs").set_value_accesskit(f64::from(epochs));
    h.run_steps(1);
    let field = h.get_by_label("seeds");
    field.focus();
    h.run_steps(1);
    h.key_press(egui::Key::End);
    h.key_press(egui::Key::Backspace);
    h.get_by_label("seeds").type_text(seeds);
    h.run_steps(2);
    let form = &h.state().calibrators;
    assert_eq!(form.request.sequences, [name], "the flight is chosen to train on");
    assert_eq!(form.request.epochs, epochs);
    assert_eq!(form.seeds, seeds, "the seeds field holds what was typed");
}

/// The progress line of the run in flight, if one is.
fn progress(h: &Harness<'static, DriftlabApp>) -> Option<String> {
    match &h.state().calibrators.training {
        Training::Running(job, _) => Some(job.progress().what),
        _ => None,
    }
}

/// Why the last run has no calibrator.
fn failure(h: &Harness<'static, DriftlabApp>) -> String {
    match &h.state().calibrators.training {
        Training::Failed(why) => why.clone(),
        Training::Idle => "no run".into(),
        Training::Running(..) => "still running".into(),
        Training::Done(_) => "done".into(),
    }
}

/// Draws until the training run ends, calling `each` with the progress line of every frame.
fn until_trained(h: &mut Harness<'static, DriftlabApp>, mut each: impl FnMut(&mut Harness<'static, DriftlabApp>, &str)) {
    let start = Instant::now();
    while let Some(what) = progress(h) {
        assert!(start.elapsed() < Duration::from_secs(900), "training still runs after 15 minutes: {what}");
        each(h, &what);
        std::thread::sleep(Duration::from_millis(20));
        h.run_steps(1);
    }
}

/// The seeds of the gyroscope calibrator that fills NN of the flight.
fn nn_gyro_seeds(h: &Harness<'static, DriftlabApp>) -> Vec<u64> {
    let app = h.state();
    let set = app.backend.serving(&app.workspace.entries[0].sequence).expect("a set fills NN");
    let gyro = set.gyro.as_ref().expect("a gyroscope calibrator");
    assert_eq!(gyro.members().len(), gyro.seeds().len(), "one member per seed");
    gyro.seeds()
}

#[test]
fn the_panel_trains_two_seeds_as_an_ensemble_that_fills_nn() {
    if !helper_built() {
        return;
    }
    let mut h = harness(app());
    fill_form(&mut h, 3, "0-1");
    let drawn = texts(h.output());
    assert!(drawn.iter().any(|t| t.starts_with("an ensemble of 2 seeds (0, 1)")), "the field says what it will train: {drawn:?}");

    h.get_by_label("Start training").click();
    h.run_steps(1);
    let mut seen = Vec::new();
    let (mut labelled, mut rendered) = (false, false);
    until_trained(&mut h, |h, what| {
        if !seen.iter().any(|s| s == what) {
            seen.push(what.to_string());
        }
        if !labelled && what.starts_with("seed 2 of 2") {
            let drawn = texts(h.output());
            assert!(drawn.iter().any(|t| t == CANCEL_KEEPS), "Cancel says what it keeps: {drawn:?}");
            assert!(drawn.iter().any(|t| t == "training loss, one curve per seed"), "{drawn:?}");
            labelled = true;
        }
        if !rendered && what.starts_with("seed 2 of 2") && what.contains("epoch") {
            keep_render(h, "ui_train_seeds_running");
            rendered = true;
        }
    });
    assert!(labelled, "the run was drawn while training its second seed: {seen:?}");
    // Each seed's start-up takes the helper's; its epochs may pass between two frames.
    for prefix in ["seed 1 of 2 (seed0) · starting", "seed 2 of 2 (seed1) · starting"] {
        assert!(seen.iter().any(|s| s == prefix), "{prefix}: progress {seen:?}");
    }
    assert!(seen.iter().any(|s| s.starts_with("seed ") && s.contains(" · epoch ") && s.contains(" of 3: loss ")), "{seen:?}");
    let Training::Done(trained) = &h.state().calibrators.training else {
        panic!("training did not end with a calibrator: {}", failure(&h));
    };
    assert_eq!((trained.seeds.as_slice(), trained.asked, trained.cancelled.as_deref()), (&[0, 1][..], 2, None));
    assert!(trained.info.name.ends_with("ensemble of 2 seeds"), "{}", trained.info.name);
    settle(&mut h);
    keep_render(&mut h, "ui_train_seeds_done");
    let drawn = texts(h.output());
    assert!(drawn.iter().any(|t| t.contains("NN is the mean of their outputs")), "{drawn:?}");

    // The set trained here fills NN as an ensemble of both seeds.
    assert_eq!(nn_gyro_seeds(&h), [0, 1]);
    let sets = h.state().backend.sets();
    let trained_set = sets.iter().find(|s| s.name == TRAINED).expect("the trained set is held");
    assert!(trained_set.nn, "and fills NN");
    // NN is the ensemble's mean; the comparison carries each seed's AOE.
    let e = &h.state().workspace.entries[0].evaluation;
    let nn = *e.orientation.aoe_deg.get(Variant::Nn).expect("NN");
    let compared = e.calibrated.get(TRAINED).unwrap_or_else(|| panic!("{TRAINED} compared: {:?}", e.calibrated.keys()));
    let Some(Metric::Seeds(spread)) = &compared.aoe_deg else { panic!("AOE over seeds: {:?}", compared.aoe_deg) };
    assert_eq!(spread.per_seed.len(), 2, "{spread:?}");
    assert!((spread.ensemble - nn).abs() <= 1e-9 * nn.abs().max(1.0), "NN is the ensemble: {nn} against {}", spread.ensemble);
}

#[test]
fn cancel_within_the_first_seed_keeps_that_seed_as_the_ensemble() {
    if !helper_built() {
        return;
    }
    let mut h = harness(app());
    // Far more epochs than can run before the Cancel: it stops within the first seed.
    fill_form(&mut h, 10_000, "0-1");
    h.get_by_label("Start training").click();
    h.run_steps(1);
    let mut cancelled = false;
    until_trained(&mut h, |h, what| {
        if !cancelled && what.contains("epoch") {
            assert!(what.starts_with("seed 1 of 2 (seed0) · epoch "), "{what}");
            h.get_by_label("Cancel training").click();
            h.run_steps(1);
            cancelled = true;
        }
    });
    assert!(cancelled, "the run was cancelled");
    let Training::Done(trained) = &h.state().calibrators.training else {
        panic!("training did not end with a calibrator: {}", failure(&h));
    };
    assert_eq!((trained.seeds.as_slice(), trained.asked), (&[0][..], 2));
    let note = trained.cancelled.clone().expect("cancelled");
    assert_eq!(note, "cancelled: 1 of 2 seeds trained; the ensemble holds those");
    settle(&mut h);
    let drawn = texts(h.output());
    assert!(drawn.iter().any(|t| t.starts_with(&note)), "the panel says what was kept: {drawn:?}");
    keep_render(&mut h, "ui_train_seeds_cancelled");
    assert_eq!(nn_gyro_seeds(&h), [0], "the seed trained is kept and fills NN");
}
