//! Interaction tests of the app through egui_kittest: toggling a variant, moving the time cursor,
//! selecting a sequence, starting and cancelling a job, errors shown in the window, teaching mode.

use std::time::Duration;

use driftlab::ui::app::Level;
use driftlab::ui::state::{Settings, ViewKind};
use driftlab::ui::DriftlabApp;
use driftlab_engine::dataset::synthetic::SyntheticConfig;
use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn private_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("driftlab-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
}

/// Three short synthetic flights, evaluated.
fn small_app(view: ViewKind) -> DriftlabApp {
    private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view, ..Settings::default() });
    let configs = (1..=3).map(|s| SyntheticConfig { duration_s: 40.0, ..SyntheticConfig::adis16448(s) }).collect();
    app.open_synthetic(configs);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 3, "{:?}", app.messages);
    app
}

fn harness(app: DriftlabApp, render: bool) -> Harness<'static, DriftlabApp> {
    let builder = Harness::builder()
        .with_size(egui::Vec2::new(1440.0, 900.0))
        .with_theme(egui::Theme::Light)
        .with_max_steps(64)
        .with_context_setup(driftlab::ui::fonts::install);
    let builder = if render { builder.wgpu() } else { builder };
    builder.build_ui_state(|ui, app: &mut DriftlabApp| app.frame_ui(ui), app)
}

#[test]
fn toggling_a_variant_changes_the_figure() {
    let mut h = harness(small_app(ViewKind::Signals), true);
    h.run_steps(4);
    let before = h.render().expect("render");
    h.get_by_role_and_label(Role::CheckBox, "RAW").click();
    h.run_steps(4);
    assert!(!h.state().settings.variants.raw, "RAW switched off");
    let after = h.render().expect("render");
    let changed = before.pixels().zip(after.pixels()).filter(|(a, b)| a != b).count();
    assert!(changed > 2_000, "removing RAW's lines changes the plots ({changed} pixels changed)");
    h.get_by_role_and_label(Role::CheckBox, "RAW").click();
    h.run_steps(2);
    assert!(h.state().settings.variants.raw);
}

#[test]
fn clicking_a_time_plot_moves_the_cursor_and_play_advances_it() {
    let mut h = harness(small_app(ViewKind::Signals), false);
    h.run_steps(4);
    assert_eq!(h.state().cursor.t_s, 0.0);
    // The middle of the first signals plot (right of the sequence list, under the key).
    let pos = egui::pos2(400.0, 300.0);
    h.hover_at(pos);
    h.run_steps(1);
    h.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed: true, modifiers: Default::default() });
    h.run_steps(1);
    h.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed: false, modifiers: Default::default() });
    h.run_steps(2);
    let t = h.state().cursor.t_s;
    assert!(t > 1.0 && t < 40.0, "cursor moved into the flight: {t}");
    // Dragging to the right moves it later.
    let to = egui::pos2(560.0, 300.0);
    h.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed: true, modifiers: Default::default() });
    h.run_steps(1);
    h.event(egui::Event::PointerMoved(to));
    h.run_steps(1);
    h.event(egui::Event::PointerButton { pos: to, button: egui::PointerButton::Primary, pressed: false, modifiers: Default::default() });
    h.run_steps(2);
    let t2 = h.state().cursor.t_s;
    assert!(t2 > t + 1.0 && t2 < 39.0, "drag moved the cursor from {t} to {t2}");
    // Play advances the cursor frame by frame.
    h.get_by_label("▶ Play").click();
    h.run_steps(8);
    assert!(h.state().cursor.playing);
    assert!(h.state().cursor.t_s > t2, "playing advances: {} > {t2}", h.state().cursor.t_s);
}

#[test]
fn selecting_a_sequence_in_the_list_and_in_the_bias_table() {
    let mut h = harness(small_app(ViewKind::Signals), false);
    h.run_steps(2);
    assert_eq!(h.state().selected_name(), Some("synthetic_01"));
    h.get_by_label("synthetic_03").click();
    h.run_steps(2);
    assert_eq!(h.state().selected_name(), Some("synthetic_03"));
    h.state_mut().settings.view = ViewKind::Biases;
    h.run_steps(2);
    // In the biases view the name is both in the list and in the table: the table's is the second.
    let nodes = h.get_all_by_label("synthetic_02").collect::<Vec<_>>();
    assert!(nodes.len() >= 2, "list and table");
    nodes[1].click();
    h.run_steps(2);
    assert_eq!(h.state().selected_name(), Some("synthetic_02"));
}

#[test]
fn a_job_can_be_started_and_cancelled() {
    let mut app = small_app(ViewKind::Signals);
    let configs = (10..20).map(|s| SyntheticConfig { duration_s: 120.0, ..SyntheticConfig::adis16448(s) }).collect();
    app.open_synthetic(configs);
    let mut h = harness(app, false);
    h.run_steps(1);
    assert!(h.state().job.is_some(), "the job runs");
    h.get_by_role_and_label(Role::Button, "Cancel").click();
    h.run_steps(1);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    let app = h.state();
    assert!(app.job.is_none());
    assert!(app.messages.iter().any(|m| m.text == "cancelled"), "{:?}", app.messages);
    assert!(app.workspace.entries.len() < 13, "cancelled before all ten flights: {}", app.workspace.entries.len());
}

#[test]
fn a_bad_file_shows_its_line_and_reason_and_does_not_crash() {
    private_runtime_dir();
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = dir.path().join("broken_seq");
    std::fs::create_dir_all(seq.join("mav0/imu0")).expect("mkdir");
    std::fs::create_dir_all(seq.join("mav0/state_groundtruth_estimate0")).expect("mkdir");
    std::fs::write(seq.join("mav0/imu0/data.csv"), "#timestamp,wx,wy,wz,ax,ay,az\n1000,0,0,0,0,0,9.8\n2000,0,zero,0,0,0,9.8\n")
        .expect("write");
    std::fs::write(seq.join("mav0/state_groundtruth_estimate0/data.csv"), "#t\n").expect("write");
    let mut app = DriftlabApp::new(Settings::default());
    app.open_paths(vec![seq.clone(), dir.path().join("no_such_folder")]);
    app.wait_idle(Duration::from_secs(60));
    let mut h = harness(app, false);
    h.run_steps(2);
    let errors: Vec<String> = h.state().messages.iter().filter(|m| m.level == Level::Error).map(|m| m.text.clone()).collect();
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("no_such_folder") && e.contains("no such file")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("broken_seq")), "{errors:?}");
    // The messages are in the window.
    assert!(h.query_by_label_contains("no_such_folder").is_some());
    assert!(h.state().workspace.is_empty());
}

#[test]
fn teaching_sliders_regenerate_the_flight() {
    let mut h = harness(small_app(ViewKind::Teaching), false);
    h.run_steps(2);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    let name = driftlab::ui::views::teaching::TEACHING_NAME;
    assert_eq!(h.state().selected_name(), Some(name));
    h.get_by_label("Only 0.01 rad/s gyro bias").click();
    h.run_steps(2);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    let app = h.state();
    let e = &app.workspace.entries[app.workspace.find(name).expect("teaching flight")].evaluation;
    let aoe = *e.orientation.aoe_deg.raw.as_ref().expect("AOE");
    let ate = *e.position.ate_60s.get(driftlab_engine::Variant::Pgt, driftlab_engine::Variant::Raw).expect("ATE");
    // 0.01 rad/s on z for 60 s: up to 34° of heading, a few degrees RMS; metres of position error.
    assert!(aoe > 5.0 && aoe < 40.0, "AOE {aoe}°");
    assert!(ate > 1.0, "ATE with PGT acceleration and the biased gyro: {ate} m");
    let pb = *e.orientation.aoe_deg.pb.as_ref().expect("AOE PB");
    assert!(pb < 0.5, "PB removes the bias: {pb}°");
}
