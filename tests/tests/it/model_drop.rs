//! A calibrator model folder dropped on the desktop window: a folder (`gyro/`, `acc/`) loads
//! through the backend's `load`, a zip of one through `load_files` as in the browser, and every
//! loaded sequence is evaluated again with the new networks. (The browser's drops: `web.rs`.)

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_gui::app::{DriftlabApp, Level};
use driftlab_gui::model::state::{Settings, ViewKind};
use egui_kittest::Harness;

/// A file dropped from a file manager: a path (natively the app reads it itself).
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/calib")
}

/// `gyro:<12 hex>` (and `acc:`) of the networks NN of `app`'s first sequence came from.
fn nn_weights(app: &DriftlabApp) -> Vec<String> {
    app.workspace.entries[0].evaluation.nn_networks.iter().map(|(s, n)| format!("{}:{}", s.key(), &n.weights_sha256[..12])).collect()
}

/// `gyro:<12 hex>` (and `acc:`) of `assets/calib/<set>`.
fn weights_of(set: &str) -> Vec<String> {
    ["gyro", "acc"]
        .iter()
        .map(|s| {
            let meta: serde_json::Value =
                serde_json::from_slice(&std::fs::read(assets().join(set).join(s).join("model.json")).expect("metadata")).expect("JSON");
            format!("{s}:{}", &meta["weights_sha256"].as_str().expect("checksum")[..12])
        })
        .collect()
}

/// Drops `path` on the window and draws until the load and the evaluation after it are done.
fn drop_and_settle(h: &mut Harness<'static, DriftlabApp>, path: &Path) {
    h.input_mut().dropped_files.push(Arc::new(Dropped(path.to_path_buf())));
    driftlab_tests::settle(h);
}

#[test]
fn a_model_folder_or_its_zip_dropped_on_the_window_replaces_the_networks() {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Signals, ..Settings::default() });
    app.open_synthetic(vec![SyntheticConfig { duration_s: 30.0, ..SyntheticConfig::adis16448(1) }]);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(nn_weights(&app), weights_of("synthetic"), "the synthetic flight gets the synthetic set");
    let mut h = Harness::builder()
        .with_size(egui::Vec2::new(1280.0, 800.0))
        .with_context_setup(driftlab_gui::platform::fonts::install)
        .build_ui_state(|ui, app: &mut DriftlabApp| app.frame_ui(ui), app);

    // EuRoC's folder: loaded by path, then NN of the flight is its.
    drop_and_settle(&mut h, &assets());
    let errors: Vec<_> = h.state().messages.iter().filter(|m| m.level == Level::Error).collect();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(h.state().backend.loaded().len(), 2, "the dropped pair serves every sequence");
    assert_eq!(nn_weights(h.state()), weights_of(""), "the flight was evaluated again with the dropped networks");

    // The synthetic set again, as a zip (entries under a folder, as a user zips one).
    let dir = tempfile::tempdir().expect("a temporary folder");
    let zip_path = dir.path().join("synthetic_model.zip");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&zip_path).expect("create zip"));
    for rel in ["gyro/model.json", "gyro/weights.safetensors", "acc/model.json", "acc/weights.safetensors"] {
        zip.start_file(format!("synthetic_model/{rel}"), zip::write::SimpleFileOptions::default()).expect("zip entry");
        zip.write_all(&std::fs::read(assets().join("synthetic").join(rel)).expect("bundled networks")).expect("zip write");
    }
    zip.finish().expect("zip finish");
    drop_and_settle(&mut h, &zip_path);
    let errors: Vec<_> = h.state().messages.iter().filter(|m| m.level == Level::Error).collect();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(nn_weights(h.state()), weights_of("synthetic"), "the zipped networks serve now");
    assert!(h.state().backend.loaded().iter().all(|c| c.source.contains("synthetic_model.zip")), "{:?}", h.state().backend.loaded());
    assert_eq!(h.state().workspace.entries.len(), 1, "a model is not a sequence");
}

/// A network whose output lies far from its input (its `model.json` says its training data's
/// largest correction was tiny) is a warning on every sequence it calibrates in the window, as
/// on the command line: the sequence's warnings name the network and the reason.
#[test]
fn a_dropped_network_far_from_its_input_is_warned_of_on_the_sequence() {
    driftlab_tests::private_runtime_dir();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let far = dir.path().join("far");
    for sensor in ["gyro", "acc"] {
        let (from, to) = (assets().join("synthetic").join(sensor), far.join(sensor));
        std::fs::create_dir_all(&to).expect("mkdir");
        std::fs::copy(from.join("weights.safetensors"), to.join("weights.safetensors")).expect("copy");
        let mut meta: serde_json::Value = serde_json::from_slice(&std::fs::read(from.join("model.json")).expect("read")).expect("JSON");
        if sensor == "gyro" {
            meta["max_correction"] = serde_json::json!(1e-6);
        }
        std::fs::write(to.join("model.json"), serde_json::to_vec_pretty(&meta).expect("JSON")).expect("write");
    }
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Signals, ..Settings::default() });
    app.open_synthetic(vec![SyntheticConfig { duration_s: 30.0, ..SyntheticConfig::adis16448(1) }]);
    app.wait_idle(Duration::from_secs(600));
    let far_warning = |app: &DriftlabApp| {
        app.workspace.entries[0]
            .evaluation
            .warnings
            .iter()
            .any(|w| w.contains("far/gyro") && w.contains("more than 10 times the largest correction"))
    };
    assert!(!far_warning(&app), "the bundled networks stay near their inputs");
    let mut h = Harness::builder()
        .with_size(egui::Vec2::new(1280.0, 800.0))
        .with_context_setup(driftlab_gui::platform::fonts::install)
        .build_ui_state(|ui, app: &mut DriftlabApp| app.frame_ui(ui), app);
    drop_and_settle(&mut h, &far);
    let errors: Vec<_> = h.state().messages.iter().filter(|m| m.level == Level::Error).collect();
    assert!(errors.is_empty(), "{errors:?}");
    assert!(far_warning(h.state()), "{:?}", h.state().workspace.entries[0].evaluation.warnings);
}
