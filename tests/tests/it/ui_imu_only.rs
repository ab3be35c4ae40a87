//! The window on an IMU-only recording (`mav0/imu0/` alone, no ground truth): Signals, Allan
//! and Calibrators draw; every view that needs ground truth says so instead of drawing nothing
//! or zeros. Drawn by the real UI code through wgpu; each view's PNG is kept under the test's
//! target folder for a person to look at.

use std::path::{Path, PathBuf};
use std::time::Duration;

use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;
use egui_kittest::kittest::Queryable;

/// V1_01_easy's `imu0/` copied alone where the EuRoC data is here, else a synthetic flight
/// written as EuRoC with its ground truth left out.
fn imu_only_recording(dir: &Path) -> PathBuf {
    let at = dir.join("flight");
    let imu0 = at.join("mav0/imu0");
    std::fs::create_dir_all(&imu0).expect("folder");
    match driftlab_tests::euroc_sequence("V1_01_easy") {
        Some(v1) => {
            for file in ["data.csv", "sensor.yaml"] {
                std::fs::copy(v1.join("mav0/imu0").join(file), imu0.join(file)).expect("copies");
            }
        }
        None => {
            let mut seq = driftlab_engine::dataset::synthetic::generate(&driftlab_engine::dataset::synthetic::SyntheticConfig {
                duration_s: 60.0,
                ..driftlab_engine::dataset::synthetic::SyntheticConfig::adis16448(7)
            });
            seq.ground_truth = Err("left out".into());
            driftlab_engine::dataset::write_euroc(&seq, &at).expect("writes");
        }
    }
    at
}

#[test]
fn an_imu_only_recording_opens_and_the_views_that_need_ground_truth_say_why() {
    driftlab_tests::private_runtime_dir();
    let tmp = tempfile::tempdir().expect("tmp");
    let recording = imu_only_recording(tmp.path());
    let mut app = DriftlabApp::new(Settings::default());
    app.open_paths(vec![recording]);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 1, "{:?}", app.messages);
    let data = &app.workspace.entries[0];
    assert!(data.prepared.as_ref().is_some_and(|p| !p.has_truth()), "prepared, without truth");
    assert!(data.evaluation.no_ground_truth.as_deref().is_some_and(|w| w.starts_with("no ground truth")));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("imu_only");
    std::fs::create_dir_all(&out).expect("png folder");
    let mut h = driftlab_tests::window(app, false, true, 32);
    // (view, a text it must draw, whether it must say it needs ground truth)
    let views = [
        (ViewKind::Signals, "angular rate", false),
        (ViewKind::Density, "needs ground truth", true),
        (ViewKind::Allan, "signal X", false),
        (ViewKind::Drift, "unverifiable", false),
        (ViewKind::Position, "needs ground truth", true),
        (ViewKind::Trajectory, "needs ground truth", true),
        (ViewKind::Compare, "", false),
        (ViewKind::Calibrators, "", false),
    ];
    for (view, must, needs) in views {
        h.state_mut().settings.view = view;
        h.run_steps(2);
        h.state_mut().wait_idle(Duration::from_secs(600));
        h.run_steps(4);
        let texts = driftlab_tests::texts(h.output());
        let all = texts.join(" | ");
        std::fs::write(out.join(format!("{}.txt", view.key())), &all).expect("texts");
        if let Ok(image) = h.render() {
            image.save(out.join(format!("{}.png", view.key()))).expect("png");
        }
        assert!(all.contains(must), "{view:?} draws “{must}”: {all}");
        let heading = texts.iter().any(|t| t.ends_with(" needs ground truth"));
        assert_eq!(heading, needs, "{view:?} says it needs ground truth: {all}");
    }
    // The calibrators' corrections over time, X − RAW per axis: what NN changes, ground truth or not.
    h.state_mut().settings.view = ViewKind::Signals;
    h.run_steps(2);
    h.get_by_label("corrections X − RAW").click();
    h.run_steps(4);
    let texts = driftlab_tests::texts(h.output());
    assert!(texts.iter().any(|t| t == "IMU signals: corrections X − RAW"), "{texts:?}");
    assert!(texts.iter().any(|t| t.starts_with("X − RAW, ω_x [rad/s]")), "{texts:?}");
    if let Ok(image) = h.render() {
        image.save(out.join("signals_corrections.png")).expect("png");
    }
    println!("PNGs of every view: {}", out.display());

    // "Export calibrated IMU…" (the Calibrators panel's, past its dialog): the recording written
    // again with NN's calibrator; cancelled, nothing written.
    let app = h.state_mut();
    let (backend, data) = (app.backend.clone(), app.workspace.entries[0].clone());
    let written = tmp.path().join("flight_calibrated");
    app.calibrators.imu_export.start(&backend, &data, written.clone(), None).expect("starts");
    let said = app.calibrators.imu_export.wait(Duration::from_secs(600)).expect("ends");
    assert!(said.text.starts_with(&format!("wrote {}", written.display())) && said.text.contains("noise model"), "{}", said.text);
    let table = std::fs::read_to_string(written.join("mav0/imu0/data.csv")).expect("the calibrated IMU");
    assert_eq!(
        table.lines().count(),
        std::fs::read_to_string(tmp.path().join("flight/mav0/imu0/data.csv")).expect("input").lines().count()
    );
    assert!(std::fs::read_to_string(written.join("imu.yaml")).expect("Kalibr's file").contains("gyroscope_noise_density:"));
    let cancelled = tmp.path().join("cancelled");
    app.calibrators.imu_export.start(&backend, &data, cancelled.clone(), None).expect("starts");
    app.calibrators.imu_export.cancel();
    let said = app.calibrators.imu_export.wait(Duration::from_secs(600)).expect("ends");
    assert!(said.text.contains("cancelled") && !cancelled.exists(), "{}", said.text);
}
