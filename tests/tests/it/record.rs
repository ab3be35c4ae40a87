//! Rerun recordings, written by the engine and by `driftlab record`, read back with the real
//! Rerun command line (`rerun rrd verify`, `rerun rrd print`): entity paths, timelines, rows.
//! Where the viewer is not installed (`make setup` installs it) the tests print SKIPPED.
#![cfg(feature = "rerun")]

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

use driftlab::commands::record::RecordArgs;
use driftlab_engine::dataset::synthetic::{self, SyntheticConfig};
use driftlab_engine::progress::Silent;
use driftlab_engine::record::{display_step, RecordOptions, Recorder};
use driftlab_engine::report::{evaluate, Curves};
use driftlab_engine::{EvalOptions, Prepared, Sensor, Sequence, Variant};
use driftlab_gui::platform::rerun_launch::{self, RecordItem, Viewer};

/// The Rerun command line: `$DRIFTLAB_RERUN`, else the project's `.tools/rerun/bin/rerun`.
fn rerun_cli() -> Option<PathBuf> {
    let exe = std::env::var_os("DRIFTLAB_RERUN")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rerun_launch::PROJECT_VIEWER));
    if exe.is_file() {
        Some(exe)
    } else {
        eprintln!("SKIPPED: no Rerun command line at {} (`make setup` installs it; or set DRIFTLAB_RERUN)", exe.display());
        None
    }
}

/// What `rerun rrd print` says about a file: rows per entity and data column, and the
/// timelines of each entity's temporal chunks.
#[derive(Debug, Default)]
struct Printed {
    /// (entity, data columns) → rows, summed over chunks.
    rows: BTreeMap<(String, String), usize>,
    /// entity → the index (timeline) names of its chunks that have any.
    timelines: BTreeMap<String, BTreeSet<String>>,
    /// entity → whether a chunk of it has no timeline (static data).
    has_static: BTreeSet<String>,
}

impl Printed {
    fn entities(&self) -> BTreeSet<String> {
        self.rows.keys().map(|(e, _)| e.clone()).collect()
    }
    /// Rows of `entity` in chunks whose data columns include `column`.
    fn rows_with(&self, entity: &str, column: &str) -> usize {
        self.rows.iter().filter(|((e, c), _)| e == entity && c.contains(column)).map(|(_, n)| n).sum()
    }
}

fn run_rerun(exe: &Path, args: &[&str], file: &Path) -> String {
    let out = Command::new(exe).args(args).arg(file).output().expect("running rerun");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "rerun {args:?} {} failed: {text}", file.display());
    text
}

/// Verifies `file` and reads its chunk list back.
fn read_back(exe: &Path, file: &Path) -> Printed {
    let verify = run_rerun(exe, &["rrd", "verify"], file);
    assert!(verify.contains("verified without error"), "{verify}");
    let mut printed = Printed::default();
    // `Chunk(<id>) with <n> rows (<size>) - <entity> - data columns: [<columns>]`
    for line in run_rerun(exe, &["rrd", "print"], file).lines() {
        let Some(rest) = line.strip_prefix("Chunk(") else { continue };
        let mut parts = rest.splitn(3, " - ");
        let head = parts.next().unwrap_or_default();
        let entity = parts.next().unwrap_or_default().to_string();
        let columns = parts.next().unwrap_or_default().to_string();
        let rows: usize = head.split_whitespace().nth(2).and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("bad line: {line}"));
        *printed.rows.entry((entity, columns)).or_default() += rows;
    }
    // With -vv each chunk's header block names its indexes: `index_name: imu_time`.
    let verbose = run_rerun(exe, &["rrd", "print", "-vv"], file);
    let mut current: Option<(String, BTreeSet<String>)> = None;
    let close = |current: &mut Option<(String, BTreeSet<String>)>, printed: &mut Printed| {
        if let Some((entity, indexes)) = current.take() {
            if indexes.is_empty() {
                printed.has_static.insert(entity);
            } else {
                printed.timelines.entry(entity).or_default().extend(indexes);
            }
        }
    };
    for line in verbose.lines() {
        if let Some(rest) = line.strip_prefix("Chunk(") {
            close(&mut current, &mut printed);
            let entity = rest.split(" - ").nth(1).unwrap_or_default().trim().to_string();
            current = Some((entity, BTreeSet::new()));
        } else if let Some((_, indexes)) = current.as_mut() {
            for cell in line.split(['│', '┆']) {
                if let Some(name) = cell.trim().strip_prefix("index_name: ") {
                    indexes.insert(name.trim().to_string());
                }
            }
        }
    }
    close(&mut current, &mut printed);
    printed
}

/// Display-rate rows of `n` samples every `step`, counted independently of the engine: every
/// `step`-th sample and the last one.
fn expected_display_rows(n: usize, step: usize) -> usize {
    let picked: BTreeSet<usize> = (0..n).step_by(step).chain([n - 1]).collect();
    picked.len()
}

fn short_flight() -> Sequence {
    synthetic::generate(&SyntheticConfig { duration_s: 30.0, ..SyntheticConfig::adis16448(3) })
}

/// A prepared sequence with all four variants of both sensors (NN is PB, as a calibrator's
/// stand-in) and its curves.
fn prepared_with_nn(seq: &Sequence) -> (Prepared, Curves) {
    let mut prepared = Prepared::new(seq).expect("prepare");
    for sensor in Sensor::ALL {
        let pb = prepared.signal(sensor, Variant::Pb).expect("synthetic flights have PB").to_vec();
        prepared.set_nn(sensor, pb).expect("set NN");
    }
    let evaluation = evaluate(seq, &prepared, &EvalOptions { curves: true, densities: false });
    let curves = evaluation.curves.expect("curves");
    (prepared, curves)
}

#[test]
fn synthetic_recording_reads_back_with_the_documented_tree() {
    let Some(exe) = rerun_cli() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("flight.rrd");
    let seq = short_flight();
    let (prepared, curves) = prepared_with_nn(&seq);
    let options = RecordOptions { display_rate_hz: 25.0, chunk_rows: 1000, ..RecordOptions::default() };
    let mut recorder = Recorder::create(&file, "test flight", options).expect("create");
    recorder.add(&seq.name, &prepared, &curves, &Silent).expect("add");
    let summary = recorder.finish().expect("finish");
    assert!(summary.bytes > 0 && summary.bytes == std::fs::metadata(&file).expect("file").len());

    let printed = read_back(&exe, &file);
    let root = format!("/{}", seq.name);
    let n = prepared.aligned.len();
    let step = display_step(prepared.aligned.median_dt_s(), 25.0);
    assert_eq!(step, 8, "200 Hz shown at 25 Hz");
    let display_rows = expected_display_rows(n, step);

    let mut want = BTreeSet::new();
    for sensor in ["acc", "gyro"] {
        for variant in ["raw", "nn", "pb", "pgt"] {
            for axis in ["x", "y", "z"] {
                let signal = format!("{root}/signals/{sensor}/{variant}/{axis}");
                assert_eq!(printed.rows_with(&signal, "Scalars:scalars"), n - 1, "{signal}: one row per IMU interval");
                want.insert(signal);
                let error = format!("{root}/errors/{sensor}/{variant}/{axis}");
                if variant == "pgt" {
                    assert!(!printed.entities().contains(&error), "PGT has no error against itself");
                } else {
                    assert_eq!(printed.rows_with(&error, "Scalars:scalars"), n - 1, "{error}");
                    want.insert(error);
                }
            }
        }
    }
    for variant in ["raw", "nn", "pb", "pgt"] {
        for axis in ["x", "y", "z", "norm"] {
            let path = format!("{root}/velocity/{variant}/{axis}");
            assert_eq!(printed.rows_with(&path, "Scalars:scalars"), display_rows, "{path}");
            want.insert(path);
        }
        let path = format!("{root}/orientation/{variant}/angle");
        assert_eq!(printed.rows_with(&path, "Scalars:scalars"), display_rows, "{path}");
        want.insert(path);
    }
    want.insert(format!("{root}/world"));
    let mut trajectories = vec!["gt".to_string()];
    for acc in ["raw", "nn", "pb", "pgt"] {
        for gyro in ["raw", "nn", "pb", "pgt"] {
            trajectories.push(format!("{acc}_{gyro}"));
        }
    }
    for name in &trajectories {
        let strip = format!("{root}/world/{name}");
        assert_eq!(printed.rows_with(&strip, "LineStrips3D:strips"), 1, "{strip}: one static line strip");
        assert!(printed.has_static.contains(&strip) && !printed.timelines.contains_key(&strip), "{strip} is static");
        let body = format!("{root}/world/{name}/body");
        assert_eq!(printed.rows_with(&body, "Transform3D:translation"), display_rows, "{body}");
        assert_eq!(printed.rows_with(&body, "Arrows3D:vectors"), 1, "{body} is drawn as three arrows");
        want.insert(strip);
        want.insert(body);
    }

    // Exactly the documented entities under the sequence, and the engine's summary agrees.
    let found: BTreeSet<String> = printed.entities().into_iter().filter(|e| e.starts_with(&format!("{root}/"))).collect();
    assert_eq!(found, want);
    let summarised: BTreeSet<String> = summary.sequences[0].entities.iter().cloned().collect();
    assert_eq!(summarised, want);
    assert_eq!(summary.sequences[0].signal_rows, n - 1);
    assert_eq!(summary.sequences[0].display_rows, display_rows);

    // Every temporal entity is on both timelines.
    for entity in want.iter().filter(|e| e.contains("/signals/") || e.ends_with("/body") || e.contains("/velocity/")) {
        let timelines = printed.timelines.get(entity).cloned().unwrap_or_default();
        assert_eq!(timelines, BTreeSet::from(["imu_time".to_string(), "sample".to_string()]), "{entity}");
    }
    // The blueprint came along: a viewport, containers and views.
    let all = printed.entities();
    assert!(all.contains("/viewport"), "no blueprint in {all:?}");
    let views = all.iter().filter(|e| e.starts_with("/view/") && e.matches('/').count() == 2).count();
    assert_eq!(views, 3 + 12, "3D, 2 drift and 12 signal and error views");
    // The 3D view shows the ground truth's perfect twin: PGT with PGT integrates to GT.
    assert!(summary.sequences[0].shown_in_3d.contains(&"pgt_pgt".to_string()), "{:?}", summary.sequences[0].shown_in_3d);
}

/// The first value of each static `<archetype>:colors` cell of `file`, per entity, as the viewer
/// stores it (`0xRRGGBBAA`), read from `rerun rrd print -vvv`'s tables.
fn static_colors(exe: &Path, file: &Path, archetype: &str) -> BTreeMap<String, u32> {
    let column = format!("{archetype}:colors");
    let mut colors = BTreeMap::new();
    let (mut entity, mut index) = (String::new(), None);
    for line in run_rerun(exe, &["rrd", "print", "-vvv"], file).lines() {
        if let Some(rest) = line.strip_prefix("Chunk(") {
            entity = rest.split(" - ").nth(1).unwrap_or_default().trim().to_string();
            index = None;
            continue;
        }
        let cells: Vec<&str> = line.split('┆').map(|c| c.trim_matches(|ch: char| ch == '│' || ch.is_whitespace())).collect();
        if cells.first() == Some(&"RowId") {
            index = cells.iter().position(|c| *c == column);
        } else if let (Some(i), true) = (index, cells.first().is_some_and(|c| c.starts_with("row_"))) {
            let first = cells.get(i).and_then(|c| c.trim_start_matches('[').split([',', ']']).next()).and_then(|n| n.trim().parse().ok());
            colors.insert(entity.clone(), first.unwrap_or_else(|| panic!("{entity}: no colour in {line}")));
        }
    }
    colors
}

/// `0xRRGGBBAA` of an opaque colour.
fn rgba(c: driftlab_engine::style::Rgb) -> u32 {
    u32::from_be_bytes([c.r, c.g, c.b, 0xFF])
}

/// The recording draws what the app draws: each combination in `Palette::combo`'s colour, all
/// 16 different and unlike the ground truth's grey, and the body's arrows in the cursor's colour,
/// which no trajectory uses.
#[test]
fn trajectories_and_bodies_take_the_apps_colours() {
    use driftlab_engine::style::{Palette, CURSOR};
    let Some(exe) = rerun_cli() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("colours.rrd");
    let seq = synthetic::generate(&SyntheticConfig { duration_s: 5.0, ..SyntheticConfig::adis16448(3) });
    let (prepared, curves) = prepared_with_nn(&seq);
    let mut recorder = Recorder::create(&file, "colours", RecordOptions::default()).expect("create");
    recorder.add(&seq.name, &prepared, &curves, &Silent).expect("add");
    recorder.finish().expect("finish");
    let palette = RecordOptions::default().palette;
    assert_eq!(palette, Palette::DARK, "the viewer's background is dark");

    let strips = static_colors(&exe, &file, "LineStrips3D");
    let root = format!("/{}/world", seq.name);
    let gt = strips.get(&format!("{root}/gt")).copied().expect("the ground truth's colour");
    assert_eq!(gt, rgba(palette.gt));
    let mut seen: BTreeMap<u32, String> = BTreeMap::from([(gt, "gt".to_string())]);
    for acc in Variant::ALL {
        for gyro in Variant::ALL {
            let key = format!("{}_{}", acc.key(), gyro.key());
            let color = strips.get(&format!("{root}/{key}")).copied().unwrap_or_else(|| panic!("no colour for {key} in {strips:?}"));
            assert_eq!(color, rgba(palette.combo(acc, gyro)), "{key}: the app's colour");
            if let Some(other) = seen.insert(color, key.clone()) {
                panic!("{key} and {other} share the colour {color:#010x}");
            }
        }
    }
    let arrows = static_colors(&exe, &file, "Arrows3D");
    assert_eq!(arrows.len(), 17, "the ground truth's and 16 combinations' bodies: {arrows:?}");
    for (entity, color) in &arrows {
        assert!(entity.ends_with("/body"), "{entity}");
        assert_eq!(*color, rgba(CURSOR), "{entity}: the body's axes take the cursor's colour");
        assert!(!seen.contains_key(color), "{entity}'s axes look like {}", seen[color]);
    }
}

#[test]
fn cli_records_v1_01_easy() {
    let Some(exe) = rerun_cli() else { return };
    let Some(v101) = driftlab_tests::euroc_sequence("V1_01_easy") else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("v1_01.rrd");
    let args = RecordArgs::try_parse_from([
        OsStr::new("driftlab record"),
        OsStr::new("--dataset"),
        v101.as_os_str(),
        OsStr::new("--sequence"),
        OsStr::new("V1_01_easy"),
        OsStr::new("--out"),
        file.as_os_str(),
        // V1_01's IMU is the bundled EuRoC networks' ADIS16448: without this they would fill NN.
        OsStr::new("--no-calib"),
    ])
    .expect("arguments");
    let summary = driftlab::commands::record::run(&args).expect("record");
    assert_eq!(summary.sequences.len(), 1);

    let printed = read_back(&exe, &file);
    let seq = driftlab_engine::dataset::load_sequence(&v101, &Default::default()).expect("load V1_01_easy");
    let prepared = Prepared::new(&seq).expect("prepare");
    let n = prepared.aligned.len();
    assert!(n > 25_000, "V1_01_easy has about 29000 IMU samples, {n} aligned");
    for variant in ["raw", "pgt"] {
        let path = format!("/V1_01_easy/signals/gyro/{variant}/z");
        assert_eq!(printed.rows_with(&path, "Scalars:scalars"), n - 1, "{path}");
    }
    let pb_present = prepared.signal(Sensor::Gyro, Variant::Pb).is_some();
    assert_eq!(printed.entities().contains("/V1_01_easy/errors/gyro/pb/z"), pb_present);
    assert!(!printed.entities().contains("/V1_01_easy/signals/gyro/nn/z"), "no calibrator: no NN");
    let body_rows = printed.rows_with("/V1_01_easy/world/gt/body", "Transform3D:translation");
    assert_eq!(body_rows, expected_display_rows(n, 10), "200 Hz shown at 20 Hz");
}

#[test]
fn launcher_saves_and_says_how_to_open() {
    let dir = tempfile::tempdir().expect("tempdir");
    let seq = short_flight();
    let (prepared, curves) = prepared_with_nn(&seq);
    let items = [RecordItem { name: &seq.name, prepared: &prepared, curves: &curves }];

    let out = dir.path().join("nested/folder/saved.rrd");
    let opened = rerun_launch::open_items(&items, &out, &Viewer::SaveOnly, &Silent).expect("save");
    assert!(out.is_file() && opened.viewer.is_none());
    assert!(opened.message.contains(&out.display().to_string()) && opened.message.contains("rerun "), "{}", opened.message);

    let missing = dir.path().join("no/such/rerun");
    let out = dir.path().join("again.rrd");
    let opened = rerun_launch::open_items(&items, &out, &Viewer::At(missing.clone()), &Silent).expect("save");
    assert!(out.is_file() && opened.viewer.is_none());
    assert!(opened.message.contains("did not start") && opened.message.contains(&missing.display().to_string()), "{}", opened.message);

    if let Some(exe) = rerun_cli() {
        read_back(&exe, &out);
    }
}

#[test]
fn recorder_refuses_what_it_cannot_write() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("no/such/folder/x.rrd");
    let err = Recorder::create(&missing, "x", RecordOptions::default()).expect_err("no folder");
    assert!(err.to_string().contains("x.rrd"), "{err}");
    let err = Recorder::create(&dir.path().join("y.rrd"), "y", RecordOptions { display_rate_hz: 0.0, ..RecordOptions::default() })
        .expect_err("zero rate");
    assert!(err.to_string().contains("display rate"), "{err}");

    let seq = short_flight();
    let (prepared, curves) = prepared_with_nn(&seq);
    let mut recorder = Recorder::create(&dir.path().join("z.rrd"), "z", RecordOptions::default()).expect("create");
    recorder.add("a", &prepared, &curves, &Silent).expect("first");
    let err = recorder.add("a", &prepared, &curves, &Silent).expect_err("same name twice");
    assert!(err.to_string().contains("already"), "{err}");
    let other = synthetic::generate(&SyntheticConfig { duration_s: 10.0, ..SyntheticConfig::adis16448(4) });
    let other_prepared = Prepared::new(&other).expect("prepare");
    let err = recorder.add("b", &other_prepared, &curves, &Silent).expect_err("curves of another sequence");
    assert!(err.to_string().contains("curves"), "{err}");
    recorder.finish().expect("finish");
}

/// The viewer that "Open in Rerun" and `record --open` start serves gRPC on loopback only: run
/// through the launcher (a wrapper script around the real viewer that adds `--headless` and a
/// free port), then read where it listens from its log and from `ss -ltn`.
#[cfg(unix)]
#[test]
fn launched_viewer_listens_on_loopback_only() {
    use std::os::unix::fs::PermissionsExt as _;
    let Some(exe) = rerun_cli() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let port = std::net::TcpListener::bind("127.0.0.1:0").expect("free port").local_addr().expect("addr").port();
    let (pid_file, log) = (dir.path().join("pid"), dir.path().join("viewer.log"));
    let wrapper = dir.path().join("rerun");
    let script = format!(
        "#!/bin/sh\ncase \"$*\" in *--version*) exec '{exe}' --version;; esac\necho $$ > '{pid}'\nexec '{exe}' \"$@\" --headless --port {port} > '{log}' 2>&1\n",
        exe = exe.display(),
        pid = pid_file.display(),
        log = log.display()
    );
    std::fs::write(&wrapper, script).expect("write wrapper");
    std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).expect("chmod");

    let seq = synthetic::generate(&SyntheticConfig { duration_s: 5.0, ..SyntheticConfig::adis16448(3) });
    let (prepared, curves) = prepared_with_nn(&seq);
    let items = [RecordItem { name: &seq.name, prepared: &prepared, curves: &curves }];
    let opened = rerun_launch::open_items(&items, &dir.path().join("l.rrd"), &Viewer::At(wrapper.clone()), &Silent).expect("record");
    let pid = std::fs::read_to_string(&pid_file).unwrap_or_default().trim().to_string();
    // The viewer and what it started (a pip-installed `rerun` is a Python script running the
    // real binary as its child), by their ids.
    let stop = || {
        if !pid.is_empty() {
            let _ = Command::new("pkill").args(["-TERM", "-P", &pid]).status();
            let _ = Command::new("kill").arg(&pid).status();
        }
    };
    if opened.viewer.is_none() {
        stop();
        panic!("the viewer did not start: {}", opened.message);
    }

    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let listening = loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        if let Some(line) = text.lines().find(|l| l.contains("Listening for gRPC connections on")) {
            break Some(line.to_string());
        }
        if std::time::Instant::now() > deadline {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    let sockets = Command::new("ss").arg("-ltn").output().map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    stop();
    let line = listening.unwrap_or_else(|| panic!("no gRPC server line in {}", std::fs::read_to_string(&log).unwrap_or_default()));
    assert!(line.contains(&format!("on 127.0.0.1:{port}")), "{line}");
    // `ss` where installed: every socket on that port is a loopback one.
    if let Ok(sockets) = sockets {
        let on_port: Vec<&str> =
            sockets.lines().filter(|l| l.split_whitespace().nth(3).is_some_and(|a| a.ends_with(&format!(":{port}")))).collect();
        assert!(!on_port.is_empty(), "ss shows nothing on port {port}:\n{sockets}");
        assert!(on_port.iter().all(|l| l.split_whitespace().nth(3).is_some_and(|a| a.starts_with("127.0.0.1:"))), "{on_port:?}");
    }
}
