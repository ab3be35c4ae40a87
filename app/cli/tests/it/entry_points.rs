//! One pipeline behind every entry point: `eval` (JSON, CSV, LaTeX), `figures`, `export --format
//! csv` and the window's workspace evaluate V1_01_easy (full ground truth), MH_01_easy (pose-only
//! ground truth) and a synthetic flight, and every number they share is equal.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_gui::model::state::Settings;
use driftlab_gui::DriftlabApp;

fn driftlab(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_driftlab")).args(args).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "driftlab {}: {err}", args.join(" "));
    err
}

/// The real recordings: `$DRIFTLAB_EUROC`, or `../shared/euroc` beside the project.
fn euroc_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("DRIFTLAB_EUROC")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/euroc"), PathBuf::from);
    let found = dir.join("V1_01_easy").is_dir() && dir.join("MH_01_easy").is_dir();
    if !found {
        println!("skipped: the real recordings are not at {} (set DRIFTLAB_EUROC to their folder)", dir.display());
    }
    found.then_some(dir)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn path(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

#[test]
fn eval_figures_export_and_the_window_give_the_same_numbers() {
    let Some(euroc) = euroc_dir() else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    // The two recordings with IMU data, one with each kind of ground truth.
    let data = tmp.path().join("data");
    std::fs::create_dir(&data).expect("mkdir");
    for name in ["V1_01_easy", "MH_01_easy"] {
        std::os::unix::fs::symlink(euroc.join(name), data.join(name)).expect("symlink");
    }
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).expect("mkdir");
    let sources = ["--dataset", path(&data), "--synthetic-seed", "3"];
    let with = |args: &[&str]| -> Vec<String> { args.iter().chain(&sources).map(|s| s.to_string()).collect() };
    let run = |args: Vec<String>| driftlab(&args.iter().map(String::as_str).collect::<Vec<_>>());

    let (json, csv, latex) = (out.join("eval.json"), out.join("csv"), out.join("eval.tex"));
    run(with(&["eval", "--json", path(&json), "--csv", path(&csv), "--latex", path(&latex)]));
    let figures = out.join("figures");
    run(with(&["figures", "--out", path(&figures), "--format", "svg", "--sequence", "MH_01_easy"]));
    let biases = out.join("biases.csv");
    run(with(&["export", "--figure", "biases", "--out", path(&biases)]));

    let mut app = DriftlabApp::new(Settings::default());
    app.open_paths(vec![data.clone()]);
    app.wait_idle(Duration::from_secs(600));
    app.open_synthetic(vec![SyntheticConfig::adis16448(3)]);
    app.wait_idle(Duration::from_secs(600));

    // The window's report is the command line's, number for number (the flags too). Compared as
    // parsed values (to name the sequence that differs), then as text: serde_json's default float
    // parsing may be a bit off, but the same numbers print the same.
    let eval_text = read(&json);
    let window_text = serde_json::to_string_pretty(&app.workspace.report).expect("JSON");
    let eval: serde_json::Value = serde_json::from_str(&eval_text).expect("JSON");
    let window: serde_json::Value = serde_json::from_str(&window_text).expect("JSON");
    let names = |r: &serde_json::Value| -> Vec<String> {
        r["sequences"].as_array().expect("sequences").iter().map(|s| s["name"].as_str().expect("name").to_string()).collect()
    };
    assert_eq!(names(&eval), ["MH_01_easy", "V1_01_easy", "synthetic_03"], "{:?}", app.messages);
    assert_eq!(names(&window), names(&eval));
    for (e, w) in eval["sequences"].as_array().expect("sequences").iter().zip(window["sequences"].as_array().expect("sequences")) {
        assert!(e["orientation"]["aoe_deg"]["nn"].is_number(), "{}: NN by the bundled networks", e["name"]);
        assert_eq!(e, w, "{}: the window and `eval --json` differ", e["name"]);
    }
    assert!(window_text == eval_text, "the window's report and `eval --json` differ");

    // The figure set's tables are `eval --latex`'s; the exported biases are `eval --csv`'s.
    let tables = driftlab_engine::paper::latex_unicode(&read(&latex));
    assert_eq!(read(&figures.join("tables.tex")), tables);
    assert_eq!(read(&biases), read(&csv.join("biases.csv")));
    for (e, name) in eval["sequences"].as_array().expect("sequences").iter().zip(names(&eval)) {
        let aoe = e["orientation"]["aoe_deg"]["nn"].as_f64().expect("AOE");
        let shown = driftlab_engine::report::format_number(aoe);
        assert!(tables.contains(&shown), "{name}: AOE NN {shown} in the tables");
    }
}
