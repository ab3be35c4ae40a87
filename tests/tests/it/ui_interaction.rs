//! Interaction tests of the app through egui_kittest: toggling a variant, moving the time cursor,
//! selecting a sequence, starting and cancelling a job, errors shown in the window, teaching mode.

use std::time::Duration;

use driftlab_engine::dataset::synthetic::SyntheticConfig;
use driftlab_gui::app::Level;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::DriftlabApp;
use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;

/// Three short synthetic flights, evaluated.
fn small_app(view: ViewKind) -> DriftlabApp {
    driftlab_tests::private_runtime_dir();
    let mut app = DriftlabApp::new(Settings { view, ..Settings::default() });
    let configs = (1..=3).map(|s| SyntheticConfig { duration_s: 40.0, ..SyntheticConfig::adis16448(s) }).collect();
    app.open_synthetic(configs);
    app.wait_idle(Duration::from_secs(600));
    assert_eq!(app.workspace.entries.len(), 3, "{:?}", app.messages);
    app
}

fn harness(app: DriftlabApp, render: bool) -> Harness<'static, DriftlabApp> {
    driftlab_tests::window(app, false, render, 64)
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
}

#[test]
fn play_advances_the_cursor_by_wall_time_not_by_frames() {
    let mut h = harness(small_app(ViewKind::Signals), false);
    h.run_steps(2);
    h.get_by_label("▶ Play").click();
    // Slow frames (as on a software renderer): 2 s of clock in three frames, at 1×.
    let mut clock = 100.0;
    h.input_mut().time = Some(clock);
    h.step();
    assert!(h.state().cursor.playing);
    let start = h.state().cursor.t_s;
    for dt in [0.7, 0.7, 0.6] {
        clock += dt;
        h.input_mut().time = Some(clock);
        h.step();
    }
    let advanced = h.state().cursor.t_s - start;
    assert!((advanced - 2.0).abs() < 1e-6, "2 s of clock at 1× advanced the cursor {advanced} s");
    // At 5×, one second of clock is five of the recording.
    h.state_mut().cursor.speed = 5.0;
    let start = h.state().cursor.t_s;
    clock += 1.0;
    h.input_mut().time = Some(clock);
    h.step();
    assert!((h.state().cursor.t_s - start - 5.0).abs() < 1e-6, "{}", h.state().cursor.t_s - start);
}

/// The central figure's part of a render: right of the sequence list, above the timeline.
fn figure_region(image: &image::RgbaImage) -> image::RgbaImage {
    image::imageops::crop_imm(image, 260, 60, image.width() - 260, image.height() - 180).to_image()
}

#[test]
fn after_all_the_first_frame_draws_the_whole_range() {
    // The reference: the whole flight, drawn and settled.
    let mut reference = harness(small_app(ViewKind::Signals), true);
    reference.run_steps(4);
    let want = figure_region(&reference.render().expect("render"));
    drop(reference);
    let mut app = small_app(ViewKind::Signals);
    app.cursor.zoom_to(0.0, 1.0);
    let mut h = harness(app, true);
    h.run_steps(4);
    let zoomed = figure_region(&h.render().expect("render"));
    // One click on "All" and a single frame, no pointer movement over the plots.
    h.get_by_role_and_label(Role::Button, "All").click();
    h.step();
    assert_eq!(h.state().cursor.range, None);
    let got = figure_region(&h.render().expect("render"));
    // Every plot's right half holds as much drawn data as in the settled reference: a stale
    // frame draws the old second squeezed against the left edge. (The y axes' label widths may
    // differ by a few pixels for one frame, so the pictures are not compared pixel by pixel.)
    let colours: Vec<[u8; 3]> = driftlab_engine::Variant::ALL.iter().map(|&v| driftlab_engine::style::variant_rgb_on(v, false)).collect();
    let data_in_right_halves = |img: &image::RgbaImage| -> [usize; 3] {
        let w = img.width() / 3;
        [0, 1, 2].map(|k| {
            let (x0, x1) = (k * w + w / 2, (k + 1) * w - 12);
            img.enumerate_pixels()
                .filter(|(x, _, p)| {
                    *x >= x0 && *x < x1 && colours.iter().any(|c| (0..3).all(|i| (i32::from(p[i]) - i32::from(c[i])).abs() <= 24))
                })
                .count()
        })
    };
    let (got_n, want_n, zoomed_n) = (data_in_right_halves(&got), data_in_right_halves(&want), data_in_right_halves(&zoomed));
    for k in 0..3 {
        assert!(got_n[k] * 10 >= want_n[k] * 8, "column {k}: {} data pixels in the right half, {} when settled", got_n[k], want_n[k]);
    }
    assert!(zoomed_n != want_n, "the zoomed second is drawn differently");
}

#[test]
fn visiting_every_view_leaves_the_range_alone() {
    for range in [None, Some([5.0, 15.0])] {
        let mut app = small_app(ViewKind::Signals);
        app.cursor.range = range;
        let mut h = harness(app, false);
        for view in ViewKind::ALL {
            h.state_mut().settings.view = view;
            h.run_steps(4);
            assert_eq!(h.state().cursor.range, range, "visiting {view:?} changed the range");
        }
        h.state_mut().wait_idle(Duration::from_secs(600));
        h.state_mut().settings.view = ViewKind::Signals;
        h.run_steps(4);
        assert_eq!(h.state().cursor.range, range, "after the teaching flight was made");
    }
}

#[test]
fn the_wheel_zooms_time_and_never_pans_a_y_axis_away() {
    let mut h = harness(small_app(ViewKind::Signals), false);
    h.run_steps(2);
    let pos = egui::pos2(400.0, 300.0);
    h.hover_at(pos);
    h.run_steps(1);
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 120.0),
        modifiers: Default::default(),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
    });
    h.run_steps(6);
    let [t0, t1] = h.state().cursor.range.expect("the wheel zoomed the shared range");
    assert!(t1 - t0 < 40.0 && t0 <= 40.0 && t1 > 0.0, "{t0}..{t1}");
    // A double-click shows everything again (both clicks in one frame: kittest's frames are
    // a quarter second apart, longer than a double-click).
    for pressed in [true, false, true, false] {
        h.input_mut().events.push(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
    }
    h.step();
    h.run_steps(2);
    assert_eq!(h.state().cursor.range, None);
}

/// Pixels within `tolerance` of `target` on every channel.
fn count_near(image: &image::RgbaImage, target: [u8; 3], tolerance: i32) -> usize {
    image.pixels().filter(|p| (0..3).all(|c| (i32::from(p[c]) - i32::from(target[c])).abs() <= tolerance)).count()
}

#[test]
fn every_enabled_variant_shows_in_signals_and_densities() {
    use driftlab_engine::Variant;
    for view in [ViewKind::Signals, ViewKind::Density] {
        let mut h = harness(small_app(view), true);
        h.run_steps(4);
        let all_on = figure_region(&h.render().expect("render"));
        let variants: &[Variant] = if view == ViewKind::Signals { &Variant::ALL } else { &Variant::MEASURED };
        for &v in variants {
            // The pixels of its colour that go when it is switched off are its lines (and its
            // swatch in the key, about 60 pixels): with every other variant on, over it or under it.
            *h.state_mut().settings.variants.get_mut(v) = false;
            h.run_steps(4);
            let off = figure_region(&h.render().expect("render"));
            *h.state_mut().settings.variants.get_mut(v) = true;
            h.run_steps(4);
            let rgb = driftlab_engine::style::variant_rgb_on(v, false);
            let (on_n, off_n) = (count_near(&all_on, rgb, 24), count_near(&off, rgb, 24));
            assert!(
                on_n > off_n + 600,
                "{view:?}: {} shows in {} pixels of its colour with every variant on",
                v.label(),
                on_n.saturating_sub(off_n)
            );
        }
    }
}

#[test]
fn an_exported_figure_has_no_buttons_checkboxes_or_hints() {
    let app = small_app(ViewKind::Signals);
    for figure in [ViewKind::Position, ViewKind::Trajectory, ViewKind::Signals, ViewKind::Density, ViewKind::Drift, ViewKind::Allan] {
        let h =
            driftlab_gui::export::render::figure_harness(figure, &app.workspace, 0, &app.settings, 10.0, [1200, 700]).expect("offscreen");
        for role in [Role::Button, Role::CheckBox, Role::ComboBox, Role::Slider] {
            let found: Vec<String> = h.query_all_by_role(role).map(|n| format!("{:?}", n.accesskit_node().label())).collect();
            assert!(found.is_empty(), "{figure:?} exported with {role:?}: {found:?}");
        }
        for hint in ["drag:", "Click a cell"] {
            assert!(h.query_by_label_contains(hint).is_none(), "{figure:?} exported with the hint {hint:?}");
        }
        // The figure itself is there.
        assert!(h.query_all_by_label_contains(app.workspace.entries[0].name()).next().is_some(), "{figure:?}: its title");
    }
}

#[test]
fn the_allan_view_draws_raw_nn_and_pb_and_exports_without_controls() {
    use driftlab_engine::allan::AllanSignal;
    use driftlab_engine::Variant;
    let mut h = harness(small_app(ViewKind::Allan), true);
    h.run_steps(1);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(4);
    let id = h.state().workspace.entries[0].id;
    let report = h.state().views.allan().cache.cached(id, AllanSignal::Error).expect("computed on the worker, kept by sequence");
    for v in Variant::MEASURED {
        for curves in [&report.gyro, &report.acc] {
            let c = curves.get(v).unwrap_or_else(|| panic!("{v:?} has an Allan deviation"));
            assert!(c.tau_s.len() >= 10 && c.adev.iter().all(|a| a.iter().all(|x| *x > 0.0)), "{v:?}: {} τ", c.tau_s.len());
        }
    }
    assert!(h.query_by_label_contains("N white-noise density [rad/s/√Hz]").is_some(), "the fitted table, with units");
    assert!(h.query_by_label_contains("Continuous-time units").is_some(), "the units are stated");
    // Each variant's curve is drawn: switching it off takes pixels of its colour away.
    let all_on = figure_region(&h.render().expect("render"));
    for v in Variant::MEASURED {
        *h.state_mut().settings.variants.get_mut(v) = false;
        h.run_steps(3);
        let off = figure_region(&h.render().expect("render"));
        *h.state_mut().settings.variants.get_mut(v) = true;
        h.run_steps(3);
        let rgb = driftlab_engine::style::variant_rgb_on(v, false);
        let (on_n, off_n) = (count_near(&all_on, rgb, 24), count_near(&off, rgb, 24));
        assert!(on_n > off_n + 300, "{} shows in {} pixels of its colour", v.label(), on_n.saturating_sub(off_n));
    }
    // Exported: the figure and its key, no buttons, and the numbers behind it.
    let app = h.state();
    let x = driftlab_gui::export::render::figure_harness(ViewKind::Allan, &app.workspace, 0, &app.settings, 0.0, [1400, 900])
        .expect("offscreen");
    for role in [Role::Button, Role::CheckBox, Role::ComboBox, Role::Slider] {
        assert!(x.query_all_by_role(role).next().is_none(), "exported with a {role:?}");
    }
    assert!(x.query_by_label_contains("the signal X (static recordings)").is_none(), "no signal switch in the export");
    for v in Variant::MEASURED {
        assert!(x.query_all_by_label(v.label()).next().is_some(), "{} in the exported key", v.label());
    }
    let csv = driftlab_gui::export::render::figure_csv(ViewKind::Allan, &app.workspace, 0).expect("csv");
    assert!(
        csv.starts_with(
            "signal,sensor,variant,axis,quantity,tau_s,value,unit
"
        ),
        "{}",
        &csv[..80.min(csv.len())]
    );
    assert!(csv.contains(",gyro,pb,x,noise_density_N_continuous,,"), "the fits are in the CSV");
    assert!(csv.contains(",acc,raw,z,adev,"), "the curves are in the CSV");
}

#[test]
fn a_still_flight_shows_the_noise_slider_in_the_fitted_n() {
    use driftlab_engine::allan::AllanSignal;
    use driftlab_gui::panels::teaching::TEACHING_NAME;
    // Every worker of the window: the flight, then the Allan deviation its dashboard asks for.
    fn settle(h: &mut Harness<'static, DriftlabApp>) {
        for _ in 0..2 {
            h.run_steps(2);
            h.state_mut().wait_idle(Duration::from_secs(600));
        }
        h.run_steps(2);
    }
    // (fitted N of PB, σ of RAW at the shortest τ), gyroscope x, of the teaching flight.
    fn noise(app: &DriftlabApp) -> (f64, f64) {
        let e = &app.workspace.entries[app.workspace.find(TEACHING_NAME).expect("teaching flight")];
        assert_eq!(e.sequence.synthetic.as_ref().map(|c| c.motion), Some(0.0), "a still flight");
        let r = app.teaching.allan.cached(e.id, AllanSignal::Error).expect("the dashboard's Allan deviation");
        let (pb, raw) = (r.gyro.pb.as_ref().expect("PB"), r.gyro.raw.as_ref().expect("RAW"));
        (pb.fit.noise_density[0], raw.adev[0][0])
    }
    let mut h = harness(small_app(ViewKind::Teaching), false);
    settle(&mut h);
    h.get_by_role_and_label(Role::CheckBox, "still flight (no motion)").click();
    settle(&mut h);
    assert!(h.query_by_label_contains("Noise of the still flight").is_some(), "the dashboard shows the noise");
    let (n0, s0) = noise(h.state());
    let slider_n = h.state().teaching.config.gyro.noise_density;
    assert!((n0 / slider_n - 1.0).abs() < 0.15, "PB's fitted N {n0} against the slider's {slider_n}");
    let target = 1.2e-3;
    h.get_by_role_and_label(Role::Slider, "noise density [rad/s/√Hz]").set_value_accesskit(target);
    settle(&mut h);
    assert!((h.state().teaching.config.gyro.noise_density - target).abs() < 1e-9, "the slider moved");
    let (n1, s1) = noise(h.state());
    assert!((n1 / target - 1.0).abs() < 0.15, "PB's fitted N {n1} follows the slider to {target}");
    let (ratio, want) = (s1 / s0, target / slider_n);
    assert!((ratio / want - 1.0).abs() < 0.25, "RAW's curve moved up {ratio}×, the noise {want}×");
}

#[test]
fn export_without_a_file_dialog_says_so_and_offers_a_place() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut app = small_app(ViewKind::Position);
    app.export.save_dialog = |_, _, _| None;
    app.export.fallback_dir = Some(dir.path().to_path_buf());
    let mut h = harness(app, false);
    h.run_steps(2);
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.get_by_label("Numbers behind it as CSV…").click();
    h.run_steps(2);
    let warned = h.state().messages.iter().any(|m| m.level == Level::Warning && m.text.contains("no file-dialog service"));
    assert!(warned, "{:?}", h.state().messages);
    assert!(h.query_by_label_contains("no file was chosen").is_some(), "the message is in the window");
    let file = dir.path().join("synthetic_01_position.csv");
    let save = h
        .query_all_by_role(Role::Button)
        .find(|n| n.accesskit_node().label().is_some_and(|l| l.starts_with("Save to")))
        .expect("a \"Save to\" button");
    save.click();
    h.run_steps(2);
    let written = std::fs::read_to_string(&file).expect("written to the offered place");
    assert!(written.starts_with("acc,gyro,ate_60s_m"));
    assert!(h.state().messages.iter().any(|m| m.level == Level::Info && m.text.contains("synthetic_01_position.csv")));
}

#[test]
fn clicking_a_heatmap_cell_draws_that_combination() {
    use driftlab_engine::Variant;
    let mut h = harness(small_app(ViewKind::Position), false);
    h.run_steps(2);
    let combo = (Variant::Pb, Variant::Raw);
    assert!(!h.state().settings.combos.contains(&combo), "{:?}", h.state().settings.combos);
    // Cells answer to hover text naming them; click the one of acc PB · gyro RAW.
    h.get_by_label_contains("acc PB · gyro RAW: ATE").click();
    h.run_steps(2);
    assert!(h.state().settings.combos.contains(&combo), "{:?}", h.state().settings.combos);
}

#[test]
fn the_help_overlay_lists_the_interactions() {
    let mut h = harness(small_app(ViewKind::Signals), false);
    h.run_steps(2);
    h.get_by_label(" ? ").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("zooms every time plot's range").is_some());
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
    driftlab_tests::private_runtime_dir();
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
    let name = driftlab_gui::panels::teaching::TEACHING_NAME;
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

/// Teaching item 9: NN trained on another unit is worse than RAW under 0.01 rad/s of gyro bias;
/// "Train NN for this unit" trains both networks on flights of the sliders' unit on a worker
/// (Cancel before training leaves NN alone), and NN then beats RAW on the teaching flight.
#[test]
fn training_nn_for_the_sliders_unit_makes_it_beat_raw() {
    use driftlab_engine::Variant;
    use driftlab_gui::panels::teaching::{Retrain, TEACHING_NAME};
    let aoe = |app: &DriftlabApp, v: Variant| -> f64 {
        let e = &app.workspace.entries[app.workspace.find(TEACHING_NAME).expect("teaching flight")].evaluation;
        *e.orientation.aoe_deg.get(v).unwrap_or_else(|| panic!("AOE of {v:?}"))
    };
    let mut h = harness(small_app(ViewKind::Teaching), false);
    h.run_steps(2);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    h.get_by_label("Only 0.01 rad/s gyro bias").click();
    h.run_steps(2);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    let (raw, nn_before) = (aoe(h.state(), Variant::Raw), aoe(h.state(), Variant::Nn));
    assert!(nn_before > raw, "the bundled networks learnt another unit: NN {nn_before}° against RAW {raw}°");
    let networks_before = h.state().backend.loaded();

    // Cancel at once: stopped while generating the flights, before any network changed.
    h.get_by_label("Train NN for this unit").click();
    h.run_steps(1);
    assert!(matches!(h.state().teaching.retrain, Retrain::Running(_)), "training runs on a worker");
    h.get_by_label("Cancel training").click();
    h.run_steps(1);
    h.state_mut().teaching.wait_retrain(Duration::from_secs(600));
    h.run_steps(2);
    match &h.state().teaching.retrain {
        Retrain::Failed(why) => assert!(why.contains("cancelled") && why.contains("unchanged"), "{why}"),
        Retrain::Done(done) => assert!(done.cancelled, "stopped by Cancel"),
        _ => panic!("the training ended"),
    }
    if matches!(h.state().teaching.retrain, Retrain::Failed(_)) {
        assert_eq!(h.state().backend.loaded(), networks_before, "NN unchanged");
    }

    // Now let it run: the progress bar shows, then NN is the new networks' on this flight.
    h.get_by_label("Train NN for this unit").click();
    h.run_steps(1);
    assert!(h.query_by_label_contains("Cancel training").is_some(), "Cancel while training");
    let started = std::time::Instant::now();
    h.state_mut().teaching.wait_retrain(Duration::from_secs(600));
    let took = started.elapsed().as_secs_f64();
    h.run_steps(1);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(2);
    let done = match &h.state().teaching.retrain {
        Retrain::Done(done) => (**done).clone(),
        Retrain::Failed(why) => panic!("training failed: {why}"),
        _ => panic!("the training ended"),
    };
    assert!(!done.cancelled && done.acc.is_some(), "both networks trained: {done:?}");
    let loaded = h.state().backend.loaded();
    assert_eq!(loaded.len(), 2, "the trained pair serves every sequence: {loaded:?}");
    let (raw_after, nn_after) = (aoe(h.state(), Variant::Raw), aoe(h.state(), Variant::Nn));
    let ate = |app: &DriftlabApp, v: Variant| {
        app.workspace.entries[app.workspace.find(TEACHING_NAME).expect("teaching flight")].evaluation.position.ate_60s.get(v, v).copied()
    };
    eprintln!(
        "trained in {took:.1} s: AOE RAW {raw_after:.2}°, NN {nn_before:.2}° → {nn_after:.2}°; ATE RAW {:?} m, NN {:?} m",
        ate(h.state(), Variant::Raw),
        ate(h.state(), Variant::Nn)
    );
    assert!((raw_after - raw).abs() < 1e-9, "the same flight: RAW unchanged");
    assert!((nn_after - nn_before).abs() > 1.0, "NN changed: {nn_before}° → {nn_after}°");
    assert!(nn_after < 0.5 * raw, "NN trained for this unit beats RAW: {nn_after}° against {raw}°");
    assert!(h.query_by_label_contains("trained here for this unit").is_some(), "the view says what NN is now");
}
