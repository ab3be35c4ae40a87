//! Headless render tests of the app: every view on the built-in default (five synthetic
//! flights), drawn by the real UI code through wgpu (a software Vulkan driver is enough) and
//! compared with the committed PNGs in `tests/snapshots/` (`UPDATE_SNAPSHOTS=1` rewrites them).

use std::path::PathBuf;
use std::time::Duration;

use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};

/// Where the committed snapshots are.
fn snapshot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("snapshots")
}

/// The app on the built-in default, every worker finished.
fn default_app(settings: Settings) -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(settings);
    app.open_default();
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 5, "the default is five synthetic flights: {:?}", app.messages);
    app
}

fn harness(app: DriftlabApp) -> Harness<'static, DriftlabApp> {
    let dark = app.settings.dark;
    driftlab_tests::window(app, dark, true, 32)
}

fn snapshot_view(view: ViewKind, dark: bool) {
    let mut app = default_app(Settings { view, dark, ..Settings::default() });
    if view == ViewKind::Teaching {
        // Teaching mode generates its own flight on first show; let it finish.
        let mut h = harness(app);
        h.run_steps(2);
        h.state_mut().wait_idle(Duration::from_secs(600));
        h.run_steps(6);
        assert_eq!(h.state().selected_name(), Some(driftlab_gui::panels::teaching::TEACHING_NAME));
        h.snapshot_options(format!("ui_{}", view.key()), &SnapshotOptions::new().output_path(snapshot_dir()));
        return;
    }
    app.cursor.t_s = 30.0;
    let mut h = harness(app);
    if view == ViewKind::Allan {
        // The Allan deviation is computed on a worker when the view is first drawn.
        h.run_steps(2);
        h.state_mut().wait_idle(Duration::from_secs(600));
    }
    h.run_steps(6);
    let name = if dark { format!("ui_{}_dark", view.key()) } else { format!("ui_{}", view.key()) };
    h.snapshot_options(&name, &SnapshotOptions::new().output_path(snapshot_dir()));
}

#[test]
fn signals_view() {
    snapshot_view(ViewKind::Signals, false);
}

#[test]
fn signals_view_dark() {
    snapshot_view(ViewKind::Signals, true);
}

#[test]
fn density_view() {
    snapshot_view(ViewKind::Density, false);
}

#[test]
fn allan_view() {
    snapshot_view(ViewKind::Allan, false);
}

#[test]
fn drift_view() {
    snapshot_view(ViewKind::Drift, false);
}

#[test]
fn position_view() {
    snapshot_view(ViewKind::Position, false);
}

#[test]
fn trajectory_view() {
    snapshot_view(ViewKind::Trajectory, false);
}

#[test]
fn biases_view() {
    snapshot_view(ViewKind::Biases, false);
}

#[test]
fn tables_view() {
    snapshot_view(ViewKind::Tables, false);
}

#[test]
fn calibrators_view() {
    snapshot_view(ViewKind::Calibrators, false);
}

#[test]
fn teaching_view() {
    snapshot_view(ViewKind::Teaching, false);
}

/// The Fleet view: forty summaries held in memory (copies of one evaluation's, their biases
/// spread, dealt to four units, one offset), nothing but the fleet loaded.
#[test]
fn fleet_view() {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Fleet, ..Settings::default() });
    let refused = app.fleet.add(driftlab_gui::model::fleet::varied_summaries(40, 4, 40).expect("summaries"));
    assert!(refused.is_empty(), "{refused:?}");
    let mut h = harness(app);
    h.run_steps(6);
    assert!(h.query_by_label("1 of 40 recordings flagged").is_some());
    h.snapshot_options("ui_fleet", &SnapshotOptions::new().output_path(snapshot_dir()));
}

/// Teaching's still flight: its dashboard shows the Allan deviation and the fitted N and K.
#[test]
fn teaching_still_view() {
    let mut app = default_app(Settings { view: ViewKind::Teaching, ..Settings::default() });
    app.teaching.still = true;
    let mut h = harness(app);
    // The flight, then the Allan deviation its dashboard asks for, each on a worker.
    for _ in 0..2 {
        h.run_steps(2);
        h.state_mut().wait_idle(Duration::from_secs(600));
    }
    h.run_steps(6);
    assert_eq!(h.state().selected_name(), Some(driftlab_gui::panels::teaching::TEACHING_NAME));
    assert!(h.query_by_label_contains("Noise of the still flight").is_some());
    h.snapshot_options("ui_teaching_still", &SnapshotOptions::new().output_path(snapshot_dir()));
}

/// An exported figure is the same drawing as the window's, at the size asked for.
#[test]
fn exported_png_has_the_requested_size() {
    let app = default_app(Settings::default());
    let image = driftlab_gui::export::render::render_figure(ViewKind::Position, &app.workspace, 0, &app.settings, 0.0, [1200, 700])
        .expect("offscreen render");
    assert_eq!(image.dimensions(), (1200, 700));
    // Not a blank canvas: the heatmap's colours are there.
    let distinct: std::collections::BTreeSet<[u8; 4]> = image.pixels().map(|p| p.0).take(200_000).collect();
    assert!(distinct.len() > 50, "only {} colours", distinct.len());
    let csv = driftlab_gui::export::render::figure_csv(ViewKind::Position, &app.workspace, 0).expect("csv");
    assert_eq!(csv.lines().count(), 17, "header and 16 combinations");
    assert!(csv.starts_with("acc,gyro,ate_60s_m,rte_1s_m"));
}

/// A real EuRoC recording (V1_01_easy) renders in every figure without panicking.
#[test]
fn real_recording_renders() {
    let Some(path) = driftlab_tests::euroc_sequence("V1_01_easy") else { return };
    let mut app = DriftlabApp::new(Settings::default());
    app.open_paths(vec![path]);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 1, "{:?}", app.messages);
    for figure in ViewKind::FIGURES {
        let image =
            driftlab_gui::export::render::render_figure(figure, &app.workspace, 0, &app.settings, 10.0, [900, 600]).expect("render");
        assert_eq!(image.dimensions(), (900, 600));
    }
}
