//! The Fleet view as a user meets it: a folder of real summaries (synthetic flights written as
//! EuRoC folders, loaded, evaluated and summarised as `driftlab eval --summary` does, one of
//! them with a large bias offset) opened in the window without its raw data. Every recording
//! listed and the offset one flagged as `fleet::merge` flags it; a header click sorts; "by unit"
//! lists units; bad summaries named in the messages while the others load; a duplicate refused;
//! summaries told from reports by content; a reachable recording opened into the workspace, an
//! unreachable one's button disabled; and the view rendered with ten and a thousand entries.

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::fleet::{self, MergeRule, SummaryFile};
use driftlab_engine::report::{self, EvalOptions, Report};
use driftlab_engine::Prepared;
use driftlab_gui::app::Level;
use driftlab_gui::model::state::{Settings, ViewKind};
use driftlab_gui::platform::inbox::FileBytes;
use driftlab_gui::DriftlabApp;
use driftlab_tests::texts_at;
use egui::accesskit::Role;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;

/// Recordings of the fixture, their units, and the one with the bias offset.
const RECORDINGS: usize = 8;
const OFFSET: usize = 2;
/// The recording whose raw data are removed after its summary was written.
const GONE: usize = 7;

fn unit_of(i: usize) -> &'static str {
    ["unit-a", "unit-b", "unit-c"][i * 3 / RECORDINGS]
}

/// A folder of summaries (and beside it the recordings they name), written once for all tests.
struct Fixture {
    _dir: tempfile::TempDir,
    summaries: PathBuf,
    names: Vec<String>,
    /// The raw data of each recording.
    recordings: Vec<PathBuf>,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let summaries = dir.path().join("out");
        std::fs::create_dir_all(&summaries).expect("summary folder");
        let (mut names, mut recordings) = (Vec::new(), Vec::new());
        for i in 0..RECORDINGS {
            let mut config = SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(i as u64 + 1) };
            if i == OFFSET {
                // Ten times the per-flight spread on the accelerometer's x: flagged at 0.05.
                config.acc.bias[0] += 0.1;
            }
            let folder = dir.path().join("recordings").join(&config.name);
            dataset::write_euroc(&synthetic::generate(&config), &folder).expect("write EuRoC");
            // As `driftlab eval --summary` does: the recording as loaded from its folder.
            let seq = dataset::load_sequence(&folder, &LoadOptions::default()).expect("load EuRoC");
            let prepared = Prepared::new(&seq).expect("prepare");
            let e = report::evaluate(&seq, &prepared, &EvalOptions::default());
            let summary = SummaryFile::of(std::slice::from_ref(&seq), std::slice::from_ref(&e), Some(unit_of(i)));
            let json = serde_json::to_string_pretty(&summary).expect("summary JSON");
            std::fs::write(summaries.join(format!("{}.json", seq.name)), json).expect("write summary");
            names.push(seq.name.clone());
            recordings.push(folder);
        }
        std::fs::remove_dir_all(&recordings[GONE]).expect("remove one recording's raw data");
        // Beside them: a truncated summary, one of another schema, and a file that is no summary.
        let good = std::fs::read_to_string(summaries.join(format!("{}.json", names[0]))).expect("read back");
        std::fs::write(summaries.join("broken.json"), &good[..good.len() / 2]).expect("write");
        std::fs::write(summaries.join("future.json"), good.replacen("\"schema\": 1", "\"schema\": 2", 1)).expect("write");
        std::fs::write(summaries.join("notes.json"), "{\"sequences\": [], \"bias_outlier_rule\": \"\"}").expect("write");
        Fixture { _dir: dir, summaries, names, recordings }
    })
}

/// The fixture's good summaries, parsed as `driftlab merge` parses them.
fn parsed(f: &Fixture) -> Vec<(String, SummaryFile)> {
    f.names
        .iter()
        .map(|n| {
            let path = f.summaries.join(format!("{n}.json"));
            let name = path.display().to_string();
            let file = SummaryFile::parse(&name, &std::fs::read(&path).expect("read")).expect("a good summary");
            (name, file)
        })
        .collect()
}

/// The window of `app` at its default size; drawn by wgpu (for pixels) when `render`.
fn window(app: DriftlabApp, dark: bool, render: bool) -> Harness<'static, DriftlabApp> {
    driftlab_tests::private_runtime_dir();
    driftlab_tests::window(app, dark, render, 64)
}

fn harness(app: DriftlabApp, dark: bool) -> Harness<'static, DriftlabApp> {
    window(app, dark, false)
}

/// The window after opening `paths`, the reads done.
fn opened(paths: Vec<PathBuf>) -> Harness<'static, DriftlabApp> {
    let mut app = DriftlabApp::new(Settings::default());
    app.open_paths(paths);
    app.wait_idle(Duration::from_secs(600));
    let mut h = harness(app, false);
    h.run_steps(3);
    h
}

/// The names drawn in the list, top to bottom.
fn listed(h: &Harness<'static, DriftlabApp>, names: &[String]) -> Vec<String> {
    let list = h.state().fleet.list_rect;
    let mut drawn: Vec<(String, f32)> = texts_at(h.output())
        .into_iter()
        .filter(|(t, r)| names.contains(t) && list.contains(r.center()))
        .map(|(t, r)| (t, r.center().y))
        .collect();
    drawn.sort_by(|a, b| a.1.total_cmp(&b.1));
    drawn.into_iter().map(|(t, _)| t).collect()
}

fn flagged_names(f: &fleet::Fleet) -> Vec<String> {
    f.sequences.iter().filter(|e| e.biases.outlier).map(|e| e.name.clone()).collect()
}

fn messages(h: &Harness<'static, DriftlabApp>, level: Level) -> Vec<String> {
    h.state().messages.iter().filter(|m| m.level == level).map(|m| m.text.clone()).collect()
}

#[test]
fn opening_the_folder_lists_every_recording_and_flags_as_merge_does() {
    let f = fixture();
    let h = opened(vec![f.summaries.clone()]);
    assert_eq!(h.state().settings.view, ViewKind::Fleet, "the first summaries show the Fleet view");
    assert!(h.state().workspace.is_empty(), "no raw data loaded");
    let mut shown = listed(&h, &f.names);
    shown.sort();
    assert_eq!(shown, f.names, "every recording in the list: {:?}", messages(&h, Level::Error));
    let merged = fleet::merge(&parsed(f), &MergeRule::default()).expect("merges");
    let app_flags = flagged_names(h.state().fleet.fleet.as_ref().expect("merged in the window"));
    assert_eq!(app_flags, flagged_names(&merged), "the window flags what `fleet::merge` flags on the same files");
    assert!(app_flags.contains(&f.names[OFFSET]), "the offset recording is flagged: {app_flags:?}");
    let offset = merged.sequences.iter().find(|e| e.name == f.names[OFFSET]).expect("listed");
    assert!(offset.biases.outlier_axes.contains_key("acc.x"), "{:?}", offset.biases);
    // The rule in words and the counts.
    assert!(h.query_by_label_contains("Holm-adjusted p < 0.05").is_some(), "the rule under the controls");
    assert!(h.query_by_label(&format!("{RECORDINGS} recordings")).is_some());
    assert!(h.query_by_label("3 units").is_some());
    let n_flagged = app_flags.len();
    assert!(h.query_by_label(&format!("{n_flagged} of {RECORDINGS} recordings flagged")).is_some());
}

#[test]
fn a_header_click_sorts_the_list() {
    let f = fixture();
    let mut h = opened(vec![f.summaries.clone()]);
    let mut by_name = f.names.clone();
    by_name.sort();
    assert_eq!(listed(&h, &f.names), by_name, "sorted by name at first");
    h.get_by_label("recording ▲").click();
    h.run_steps(3);
    let mut reversed = by_name.clone();
    reversed.reverse();
    assert_eq!(listed(&h, &f.names), reversed, "a second click on the sorted column reverses it");
    assert!(h.query_by_label("recording ▼").is_some());

    // By the accelerometer's x, smallest first: the offset recording last.
    h.get_by_label_contains("acc x\n[").click();
    h.run_steps(3);
    let fleet = h.state().fleet.fleet.clone().expect("merged");
    let mut want: Vec<(f64, String)> =
        fleet.sequences.iter().map(|e| (e.examined["acc.x"].expect("provided bias"), e.name.clone())).collect();
    want.sort_by(|a, b| a.0.total_cmp(&b.0));
    let want: Vec<String> = want.into_iter().map(|(_, n)| n).collect();
    assert_eq!(listed(&h, &f.names), want);
    assert_eq!(want.last(), Some(&f.names[OFFSET]));
    let header = h.query_all_by_label_contains("acc x\n[").find(|n| n.accesskit_node().role() == Role::Button).expect("its header");
    assert!(header.accesskit_node().label().is_some_and(|l| l.ends_with('▲')), "the header shows the order");
}

#[test]
fn by_unit_lists_units_and_merges_as_merge_does() {
    let f = fixture();
    let mut h = opened(vec![f.summaries.clone()]);
    h.get_by_label("each unit's mean against the others").click();
    h.run_steps(3);
    let units: Vec<String> = ["unit-a", "unit-b", "unit-c"].map(String::from).to_vec();
    let fleet = h.state().fleet.fleet.clone().expect("merged by unit");
    assert_eq!(fleet.sequences.iter().map(|e| e.name.clone()).collect::<Vec<_>>(), units);
    assert_eq!(listed(&h, &units), units, "the list shows the units");
    assert!(listed(&h, &f.names).is_empty(), "and no recording");
    assert!(h.query_by_label("unit ▲").is_some() && h.query_by_label("recordings").is_some(), "the columns say so");
    let rule = MergeRule { grouping: fleet::Grouping::ByUnit, ..MergeRule::default() };
    let merged = fleet::merge(&parsed(f), &rule).expect("merges");
    assert_eq!(
        fleet.sequences.iter().map(|e| e.biases.p_adjusted.clone()).collect::<Vec<_>>(),
        merged.sequences.iter().map(|e| e.biases.p_adjusted.clone()).collect::<Vec<_>>()
    );
    // Benjamini–Hochberg: the rule in words follows.
    h.get_by_label("Benjamini–Hochberg").click();
    h.run_steps(3);
    assert!(h.query_by_label_contains("Benjamini–Hochberg-adjusted p < 0.05").is_some());
}

#[test]
fn bad_summaries_are_named_and_the_rest_load() {
    let f = fixture();
    let mut h = opened(vec![f.summaries.clone()]);
    let errors = messages(&h, Level::Error);
    let broken = f.summaries.join("broken.json").display().to_string();
    let future = f.summaries.join("future.json").display().to_string();
    assert!(errors.iter().any(|m| m.contains(&broken) && m.contains("truncated")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains(&future) && m.contains("schema 2")), "{errors:?}");
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(messages(&h, Level::Info).iter().any(|m| m.contains("notes.json") && m.contains("not a driftlab summary")));
    assert_eq!(h.state().fleet.summaries.len(), RECORDINGS);
    assert!(h.query_by_label_contains("broken.json").is_some(), "named in the message bar");

    // The same recording again, dropped later: refused naming both files, the fleet unchanged.
    let again = f.summaries.join(format!("{}.json", f.names[1]));
    let copy = f._dir.path().join("copy.json");
    std::fs::copy(&again, &copy).expect("copy");
    h.state_mut().open_paths(vec![copy.clone()]);
    h.state_mut().wait_idle(Duration::from_secs(60));
    h.run_steps(2);
    let errors = messages(&h, Level::Error);
    assert!(
        errors
            .iter()
            .any(|m| m.contains(&copy.display().to_string()) && m.contains(&again.display().to_string()) && m.contains("same recording")),
        "{errors:?}"
    );
    assert_eq!(h.state().fleet.summaries.len(), RECORDINGS);
}

#[test]
fn summaries_are_told_from_reports_by_content() {
    let f = fixture();
    let bytes = |n: &str| std::fs::read(f.summaries.join(format!("{n}.json"))).expect("read");
    // A report named like a summary, and summaries named like anything.
    let seq = synthetic::generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(1) });
    let prepared = Prepared::new(&seq).expect("prepare");
    let report = Report { sequences: vec![report::evaluate(&seq, &prepared, &EvalOptions::default())], ..Report::default() };
    let files = vec![
        FileBytes { name: "summary.json".into(), bytes: serde_json::to_vec(&report).expect("report") },
        FileBytes { name: "a.txt".into(), bytes: bytes(&f.names[0]) },
        FileBytes { name: "b".into(), bytes: bytes(&f.names[1]) },
        FileBytes { name: "c.json".into(), bytes: bytes(&f.names[2]) },
    ];
    let mut app = DriftlabApp::new(Settings::default());
    app.open_files(files);
    app.wait_idle(Duration::from_secs(600));
    assert!(app.messages.iter().all(|m| m.level != Level::Error), "{:?}", app.messages);
    assert_eq!(app.fleet.summaries.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), ["a.txt", "b", "c.json"]);
    assert_eq!(app.workspace.entries.len(), 1, "the report opened as a sequence");
    assert!(app.workspace.entries[0].from_report());
}

#[test]
fn a_reachable_recording_opens_into_the_workspace() {
    let f = fixture();
    let mut h = opened(vec![f.summaries.clone()]);
    assert!(h.query_by_label_contains("Click a point or a row").is_some(), "nothing selected yet");
    // Unreachable: its raw data were removed; the button is disabled and says why.
    h.get_by_label(&f.names[GONE]).click();
    h.run_steps(2);
    let gone = h.state().fleet.selected.and_then(|i| h.state().fleet.entries().get(i)).map(|e| e.name.clone());
    assert_eq!(gone.as_deref(), Some(f.names[GONE].as_str()), "a click on the row selects it");
    assert!(h.get_by_label("Open recording").accesskit_node().is_disabled());
    assert!(h.query_by_label_contains("path not found").is_some(), "the line says why");
    assert!(!f.recordings[GONE].exists());
    // Reachable: opens, and its name joins the sequences.
    let name = f.names[0].clone();
    h.get_by_label(&name).click();
    h.run_steps(2);
    assert!(!h.get_by_label("Open recording").accesskit_node().is_disabled());
    h.get_by_label("Open recording").click();
    h.run_steps(1);
    h.state_mut().wait_idle(Duration::from_secs(600));
    h.run_steps(3);
    assert!(h.state().workspace.find(&name).is_some(), "{:?}", h.state().messages);
    assert_eq!(PathBuf::from(&h.state().workspace.entries[0].sequence.source), f.recordings[0]);
    assert!(h.query_all_by_label(&name).count() >= 2, "named in the sequence list as well as the fleet's");
}

/// The app in the Fleet view with the fixture's summaries, or `n` in memory.
fn fleet_app(n: Option<usize>, dark: bool) -> DriftlabApp {
    let mut app = DriftlabApp::new(Settings { view: ViewKind::Fleet, dark, ..Settings::default() });
    match n {
        Some(n) => {
            let refused = app.fleet.add(driftlab_gui::model::fleet::varied_summaries(n, 20, 97).expect("summaries"));
            assert!(refused.is_empty(), "{refused:?}");
        }
        None => {
            app.open_paths(vec![fixture().summaries.clone()]);
            app.wait_idle(Duration::from_secs(600));
        }
    }
    app
}

/// Pixels within 12 of `target` on every channel.
fn count_near(image: &image::RgbaImage, target: [u8; 3]) -> usize {
    image.pixels().filter(|p| (0..3).all(|c| (i32::from(p[c]) - i32::from(target[c])).abs() <= 12)).count()
}

/// The harness of `app` drawn by wgpu (for pixels), at the window's default size.
fn rendering(app: DriftlabApp, dark: bool) -> Harness<'static, DriftlabApp> {
    window(app, dark, true)
}

#[test]
fn with_no_fleet_the_view_says_how_to_get_one() {
    let mut h = rendering(DriftlabApp::new(Settings { view: ViewKind::Fleet, ..Settings::default() }), false);
    h.run_steps(3);
    assert!(h.query_by_label("No fleet loaded").is_some());
    assert!(h.query_by_label_contains("driftlab eval --dataset RECORDING --summary").is_some());
    assert!(h.query_by_label_contains("open the folder of summaries").is_some());
    assert!(h.get_all_by_role(Role::Button).any(|b| b.accesskit_node().label().as_deref() == Some("Fleet")), "in the view bar");
    if let Some(dir) = std::env::var_os("DRIFTLAB_FLEET_PNG").map(PathBuf::from) {
        h.render().expect("render").save(dir.join("fleet_empty.png")).expect("save PNG");
    }
}

#[test]
fn the_view_renders_ten_and_a_thousand_entries_with_their_flags() {
    let out = std::env::var_os("DRIFTLAB_FLEET_PNG").map(PathBuf::from);
    for (n, label) in [(None, "ten"), (Some(1000), "thousand")] {
        for dark in [false, true] {
            let app = fleet_app(n, dark);
            let flagged = app.fleet.entries().iter().filter(|e| e.biases.outlier).count();
            assert!(flagged > 0, "{label}: something flagged");
            let mut h = rendering(app, dark);
            h.run_steps(4);
            let image = h.render().expect("render");
            if let Some(dir) = &out {
                let path = dir.join(format!("fleet_{label}{}.png", if dark { "_dark" } else { "" }));
                image.save(&path).expect("save PNG");
                eprintln!("wrote {}", path.display());
            }
            if let (Some(dir), "ten") = (&out, label) {
                // Selected, and by unit: to look at.
                let i = h.state().fleet.entries().iter().position(|e| e.name == fixture().names[OFFSET]).expect("listed");
                h.state_mut().fleet.select(i);
                h.run_steps(4);
                let suffix = if dark { "_dark" } else { "" };
                h.render().expect("render").save(dir.join(format!("fleet_ten_selected{suffix}.png"))).expect("save PNG");
                h.state_mut().fleet.rule.grouping = fleet::Grouping::ByUnit;
                h.run_steps(4);
                h.render().expect("render").save(dir.join(format!("fleet_ten_by_unit{suffix}.png"))).expect("save PNG");
            }
            let orange = count_near(&image, [0xE6, 0x9F, 0x00]);
            assert!(orange > 50, "{label}: {orange} pixels of the outlier colour");
            // Every column named, the six panels titled with quantity and unit.
            for header in ["recording", "unit", "duration\n[s]", "smallest\nadjusted p", "flagged axes\n(adjusted p)"] {
                assert!(h.query_all_by_label_contains(header).next().is_some(), "{label}: no {header:?}");
            }
            for title in ["mean b_w x [", "mean b_w z [", "mean b_a x [", "mean b_a z ["] {
                assert!(h.query_all_by_label_contains(title).next().is_some(), "{label}: no panel {title:?}");
            }
        }
    }
}

#[test]
fn hovering_a_point_names_it_and_a_click_selects_and_scrolls_to_it() {
    let mut h = harness(fleet_app(Some(1000), false), false);
    h.run_steps(3);
    // The first outlier (r00048) in name order: rank 49 on the gyroscope's x panel.
    let want = "r00048";
    let i = h.state().fleet.entries().iter().position(|e| e.name == want).expect("there");
    assert!(h.state().fleet.entries()[i].biases.outlier_axes.contains_key("gyro.x"));
    assert!(listed(&h, &[want.to_string()]).is_empty(), "not in the list's first rows");
    // Find it on the gyroscope's x panel: its value stands above the others, near the left
    // (rank 49 of 1000); the pointer moves in steps shorter than the 8 points a hover reaches.
    let title = h.query_by_label_contains("mean b_w x [").expect("panel").rect();
    let mut found = None;
    'search: for kx in 0..16 {
        for ky in 0..10 {
            let pos = egui::pos2(title.left() + 40.0 + 5.0 * kx as f32, title.bottom() + 3.0 + 5.0 * ky as f32);
            h.hover_at(pos);
            h.run_steps(1);
            if texts_at(h.output()).iter().any(|(t, _)| t.starts_with(&format!("{want}: "))) {
                found = Some(pos);
                break 'search;
            }
        }
    }
    let pos = found.expect("hovering the flagged point names it");
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed, modifiers: Default::default() });
    }
    h.run_steps(3);
    assert_eq!(h.state().fleet.selected, Some(i), "the click selects it");
    // The list's scroll is animated over a few frames.
    h.run_steps(6);
    assert!(listed(&h, &[want.to_string()]) == [want], "the list scrolled to it");
}
