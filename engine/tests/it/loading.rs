//! Loading EuRoC folders and zips, and every kind of bad input: a clear error naming file,
//! line and reason, or a warning saying what was skipped — never a panic.

use std::io::Write;
use std::path::{Path, PathBuf};

use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, GroundTruthKind, LoadOptions};
use driftlab_engine::progress::{CancelFlag, Silent};
use driftlab_engine::{Error, Prepared, Sensor, Variant};

const IMU_HEADER: &str =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

fn short_flight(seed: u64) -> driftlab_engine::Sequence {
    let mut seq = generate(&SyntheticConfig { duration_s: 4.0, ..SyntheticConfig::adis16448(seed) });
    seq.name = format!("flight_{seed}");
    seq
}

/// A sequence folder written from a synthetic flight.
fn folder(root: &Path, name: &str, seed: u64) -> PathBuf {
    let dir = root.join(name);
    dataset::write_euroc(&short_flight(seed), &dir).expect("writes");
    dir
}

fn imu_rows(n: usize, start_ns: i64) -> String {
    (0..n).map(|i| format!("{},0.01,0.02,0.08,9.81,0.1,0.05\n", start_ns + i as i64 * 5_000_000)).collect()
}

fn replace_imu(dir: &Path, text: &str) {
    std::fs::write(dir.join("mav0/imu0/data.csv"), text).expect("write");
}

fn load(dir: &Path) -> driftlab_engine::Result<driftlab_engine::Sequence> {
    dataset::load_sequence(dir, &LoadOptions::default())
}

#[test]
fn written_folder_loads_back_identically() {
    let tmp = tempfile::tempdir().expect("tmp");
    let original = short_flight(1);
    let dir = tmp.path().join("flight_1");
    dataset::write_euroc(&original, &dir).expect("writes");
    let seq = load(&dir).expect("loads");
    assert_eq!(seq.name, "flight_1");
    assert!(seq.warnings.is_empty(), "{:?}", seq.warnings);
    let (a, b) = (original.imu.expect("imu"), seq.imu.expect("imu"));
    assert_eq!(a.timestamp_ns, b.timestamp_ns);
    assert_eq!(a.gyro_rad_s, b.gyro_rad_s, "shortest round-trip numbers are exact");
    assert_eq!(seq.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::Full);
    assert_eq!(seq.ground_truth.as_ref().expect("ground truth").gyro_bias, original.ground_truth.as_ref().expect("ground truth").gyro_bias);
    assert_eq!(seq.imu_noise, original.imu_noise, "sensor.yaml keeps the noise model");
}

/// Zips the sequence folder `dir` once under each of `prefixes` (`""`: at the root, as EuRoC does).
fn zip_folder(dir: &Path, zip_path: &Path, prefixes: &[&str]) {
    let file = std::fs::File::create(zip_path).expect("create");
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for prefix in prefixes {
        for rel in ["mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv"] {
            zip.start_file(format!("{prefix}{rel}"), options).expect("entry");
            zip.write_all(&std::fs::read(dir.join(rel)).expect("read")).expect("write");
        }
    }
    zip.finish().expect("finish");
}

#[test]
fn zip_is_read_in_place_like_the_folder() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "flight_2", 2);
    let zip_path = tmp.path().join("flight_2.zip");
    zip_folder(&dir, &zip_path, &[""]);
    let from_zip = load(&zip_path).expect("zip loads");
    let from_dir = load(&dir).expect("folder loads");
    assert_eq!(from_zip.name, "flight_2");
    assert!(from_zip.source.contains("flight_2.zip!"), "{}", from_zip.source);
    assert_eq!(from_zip.imu.expect("imu").acc_m_s2, from_dir.imu.expect("imu").acc_m_s2);

    // A zip holding several sequences in folders.
    let multi = tmp.path().join("many.zip");
    zip_folder(&dir, &multi, &["a/", "b/"]);
    let loaded = dataset::load(&multi, &LoadOptions::default(), &Silent).expect("loads");
    assert_eq!(loaded.sequences.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["a", "b"]);
}

#[test]
fn truncated_or_corrupt_zip_is_a_clear_error() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "flight_3", 3);
    let zip_path = tmp.path().join("flight_3.zip");
    zip_folder(&dir, &zip_path, &[""]);
    let bytes = std::fs::read(&zip_path).expect("read");
    let cut = tmp.path().join("cut.zip");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let err = load(&cut).expect_err("truncated zip");
    assert!(err.to_string().contains("cut.zip") && err.to_string().contains("not a readable zip archive"), "{err}");

    // Central directory intact, data damaged: the entry's checksum catches it.
    let mut damaged = bytes.clone();
    for b in &mut damaged[200..260] {
        *b ^= 0x5a;
    }
    let bad = tmp.path().join("bad.zip");
    std::fs::write(&bad, &damaged).expect("write");
    let err = load(&bad).expect_err("damaged entry");
    assert!(err.to_string().contains("bad.zip"), "{err}");

    let not_euroc = tmp.path().join("other.zip");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&not_euroc).expect("create"));
    zip.start_file("readme.txt", zip::write::SimpleFileOptions::default()).expect("entry");
    zip.write_all(b"hello").expect("write");
    zip.finish().expect("finish");
    let err = load(&not_euroc).expect_err("no mav0");
    assert!(err.to_string().contains("no mav0/ folder"), "{err}");
}

#[test]
fn folder_of_sequences_keeps_the_good_and_reports_the_bad() {
    let tmp = tempfile::tempdir().expect("tmp");
    folder(tmp.path(), "a_good", 4);
    let bad = folder(tmp.path(), "b_bad", 5);
    folder(tmp.path(), "c_good", 6);
    replace_imu(&bad, &format!("{IMU_HEADER}1,2,3\n"));
    let loaded = dataset::load(tmp.path(), &LoadOptions::default(), &Silent).expect("loads");
    assert_eq!(loaded.sequences.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["a_good", "c_good"]);
    assert_eq!(loaded.failed.len(), 1);
    assert!(loaded.failed[0].1.to_string().contains("imu0/data.csv:2: expected 7 fields, found 3"), "{}", loaded.failed[0].1);

    let cancel = CancelFlag::default();
    cancel.cancel();
    assert!(matches!(dataset::load(tmp.path(), &LoadOptions::default(), &cancel), Err(Error::Cancelled)));
}

#[test]
fn missing_files_and_columns() {
    let tmp = tempfile::tempdir().expect("tmp");
    let err = load(&tmp.path().join("nowhere")).expect_err("missing");
    assert!(err.to_string().contains("no such file or folder"), "{err}");

    let dir = folder(tmp.path(), "seq", 7);
    std::fs::remove_file(dir.join("mav0/state_groundtruth_estimate0/data.csv")).expect("rm");
    // The IMU alone loads, marked as having no ground truth, with what was looked for.
    let seq = load(&dir).expect("the IMU alone loads");
    let why = seq.ground_truth.as_ref().expect_err("no ground truth");
    assert!(why.starts_with("no ground truth: expected mav0/state_groundtruth_estimate0/data.csv"), "{why}");
    std::fs::remove_file(dir.join("mav0/imu0/data.csv")).expect("rm");
    let err = load(&dir).expect_err("nothing to read");
    assert!(err.to_string().contains("nothing to read: no IMU data (mav0/imu0/data.csv) and no ground truth"), "{err}");

    let dir = folder(tmp.path(), "seq2", 8);
    std::fs::remove_file(dir.join("mav0/imu0/data.csv")).expect("rm");
    let seq = load(&dir).expect("ground truth alone loads");
    assert!(seq.imu.is_none());
    assert!(seq.warnings.iter().any(|w| w.message.contains("no IMU data")), "{:?}", seq.warnings);
    assert!(Prepared::new(&seq).is_err(), "no signals without IMU");

    let dir = folder(tmp.path(), "seq3", 9);
    let lines: String = (0..10).map(|i| format!("{},0.1,0.2,0.3,9.8,0.1\n", i * 5_000_000)).collect();
    replace_imu(&dir, &format!("{IMU_HEADER}{lines}"));
    let err = load(&dir).expect_err("a missing column");
    assert!(err.to_string().ends_with("mav0/imu0/data.csv:2: expected 7 fields, found 6"), "{err}");

    let gt = dir.join("mav0/state_groundtruth_estimate0/data.csv");
    std::fs::write(&gt, "1,2,3,4,5\n2,3,4,5,6\n").expect("write");
    replace_imu(&dir, &format!("{IMU_HEADER}{}", imu_rows(10, 0)));
    let err = load(&dir).expect_err("wrong ground-truth width");
    assert!(err.to_string().contains("expected 17 columns"), "{err}");
}

#[test]
fn nan_text_gaps_duplicates_and_disorder() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "seq", 10);
    let start = 0;
    let mut rows = imu_rows(100, start);
    rows = rows.replacen("0.01,0.02,0.08,9.81", "0.01,NaN,0.08,9.81", 1);
    replace_imu(&dir, &format!("{IMU_HEADER}{rows}"));
    let seq = load(&dir).expect("NaN row is skipped");
    assert!(seq.warnings.iter().any(|w| w.line == Some(2) && w.message.contains("NaN")), "{:?}", seq.warnings);
    assert_eq!(seq.imu.expect("imu").timestamp_ns.len(), 99);

    let rows = imu_rows(100, start).replacen("9.81", "9.8l", 3);
    replace_imu(&dir, &format!("{IMU_HEADER}{rows}"));
    let err = load(&dir).expect_err("text in a number field");
    assert!(err.to_string().ends_with("mav0/imu0/data.csv:2: field 5 (`9.8l`) is not a number"), "{err}");

    let mut rows: Vec<String> = imu_rows(100, start).lines().map(String::from).collect();
    rows.drain(40..60);
    replace_imu(&dir, &format!("{IMU_HEADER}{}\n", rows.join("\n")));
    let seq = load(&dir).expect("gap is warned");
    let gap = seq.warnings.iter().find(|w| w.message.contains("gap")).expect("gap warning");
    assert_eq!(gap.line, Some(42), "{gap}");
    assert!(gap.message.contains("0.105 s"), "{gap}");

    let mut rows: Vec<String> = imu_rows(50, start).lines().map(String::from).collect();
    rows.insert(10, rows[9].clone());
    replace_imu(&dir, &format!("{IMU_HEADER}{}\n", rows.join("\n")));
    let seq = load(&dir).expect("duplicate is skipped");
    assert!(seq.warnings.iter().any(|w| w.line == Some(12) && w.message.contains("repeating")), "{:?}", seq.warnings);

    let mut rows: Vec<String> = imu_rows(50, start).lines().map(String::from).collect();
    rows.swap(20, 21);
    replace_imu(&dir, &format!("{IMU_HEADER}{}\n", rows.join("\n")));
    let err = load(&dir).expect_err("backwards");
    assert!(err.to_string().contains("mav0/imu0/data.csv:23: timestamp") && err.to_string().contains("goes back"), "{err}");

    // Spreadsheet export: scientific timestamps and junk rows at the end.
    let rows: String = (0..100).map(|i| format!("{:.14E},0.01,0.02,0.08,9.81,0.1,0.05\n", (i as f64) * 5e6 + 1e9)).collect();
    replace_imu(&dir, &format!("{IMU_HEADER}{}\n,,,,,,\n1403636763.853,,,,,,\nStep: 0.005 = 1/200,,,,,,\n", rows.replace("E", "E+0")));
    let seq = load(&dir).expect("spreadsheet export loads");
    assert!(seq.warnings.iter().any(|w| w.message.contains("skipped 3 lines")), "{:?}", seq.warnings);
}

#[test]
fn imu_and_ground_truth_that_do_not_overlap() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "seq", 11);
    replace_imu(&dir, &format!("{IMU_HEADER}{}", imu_rows(100, 3_600_000_000_000)));
    let seq = load(&dir).expect("files load");
    let err = Prepared::new(&seq).expect_err("no overlap");
    assert!(err.to_string().contains("do not overlap"), "{err}");
}

#[test]
fn pose_only_ground_truth_derives_velocity_and_has_no_pb() {
    let tmp = tempfile::tempdir().expect("tmp");
    let flight = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(12) });
    let dir = tmp.path().join("poses");
    dataset::write_euroc(&flight, &dir).expect("writes");
    let state = dir.join("mav0/state_groundtruth_estimate0");
    std::fs::remove_file(state.join("data.csv")).expect("rm");
    let gt = flight.ground_truth.as_ref().expect("ground truth");
    let tum: String = (0..gt.timestamp_ns.len())
        .map(|i| {
            let (p, q) = (gt.position_in_world[i], gt.world_from_imu[i]);
            format!(
                "{}.{:09} {} {} {} {} {} {} {}\n",
                gt.timestamp_ns[i] / 1_000_000_000,
                gt.timestamp_ns[i] % 1_000_000_000,
                p.x,
                p.y,
                p.z,
                q.i,
                q.j,
                q.k,
                q.w
            )
        })
        .collect();
    std::fs::write(state.join("poses.txt"), format!("# timestamp(s) tx ty tz qx qy qz qw\n{tum}")).expect("write");
    let seq = load(&dir).expect("loads");
    assert_eq!(seq.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::PoseOnly);
    assert!(seq.ground_truth.as_ref().expect("ground truth").gyro_bias.is_none());
    let worst = seq
        .ground_truth
        .as_ref()
        .expect("ground truth")
        .velocity_in_world
        .iter()
        .zip(&gt.velocity_in_world)
        .skip(40)
        .take(3000)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    // A quadratic fit over ±h is biased by jerk·h²/10 on a cubic path: about 2 mm/s here.
    assert!(worst < 5e-3, "derived velocity off by {worst} m/s");
    let p = Prepared::new(&seq).expect("aligns");
    assert!(p.signal(Sensor::Gyro, Variant::Pb).is_none());
    assert!(p.why_missing(Sensor::Acc, Variant::Pb).expect("said").contains("pose-only"));

    // The same poses as an 8-column EuRoC-style CSV (TUM-VI's mocap0).
    std::fs::remove_file(state.join("poses.txt")).expect("rm");
    let csv: String = (0..gt.timestamp_ns.len())
        .map(|i| {
            let (p, q) = (gt.position_in_world[i], gt.world_from_imu[i]);
            format!("{},{},{},{},{},{},{},{}\n", gt.timestamp_ns[i], p.x, p.y, p.z, q.w, q.i, q.j, q.k)
        })
        .collect();
    std::fs::create_dir_all(dir.join("mav0/mocap0")).expect("mkdir");
    std::fs::write(dir.join("mav0/mocap0/data.csv"), format!("#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z\n{csv}")).expect("write");
    let seq = load(&dir).expect("loads");
    assert_eq!(seq.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::PoseOnly);
    assert!(seq.ground_truth.as_ref().expect("ground truth").source.ends_with("mocap0/data.csv"));
}

#[test]
fn bad_quaternion_is_refused_with_its_line() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "seq", 13);
    let gt = dir.join("mav0/state_groundtruth_estimate0/data.csv");
    let text = std::fs::read_to_string(&gt).expect("read");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[5].split(',').map(String::from).collect();
    for f in &mut fields[4..8] {
        *f = "0".into();
    }
    lines[5] = fields.join(",");
    std::fs::write(&gt, lines.join("\n")).expect("write");
    let err = load(&dir).expect_err("zero quaternion");
    assert!(err.to_string().contains("data.csv:6: quaternion norm"), "{err}");
}

/// A short flight on EuRoC's clock (nanoseconds since 1970, V1_02's start).
fn epoch_flight(seed: u64) -> driftlab_engine::Sequence {
    let mut flight = short_flight(seed);
    for t in flight
        .imu
        .as_mut()
        .expect("imu")
        .timestamp_ns
        .iter_mut()
        .chain(flight.ground_truth.as_mut().expect("ground truth").timestamp_ns.iter_mut())
    {
        *t += 1_403_715_524_402_140_000;
    }
    flight
}

/// The IMU file of `dir` with its timestamps rewritten by `stamp` (nanoseconds in, text out).
fn restamp_imu(dir: &Path, stamp: impl Fn(i64) -> String) {
    let path = dir.join("mav0/imu0/data.csv");
    let text = std::fs::read_to_string(&path).expect("read");
    let out: String = text
        .lines()
        .map(|line| match line.split_once(',') {
            Some((t, rest)) if !t.starts_with('#') => format!("{},{rest}\n", stamp(t.parse().expect("ns"))),
            _ => format!("{line}\n"),
        })
        .collect();
    std::fs::write(&path, out).expect("write");
}

#[test]
fn seconds_and_microsecond_stamps_are_converted_and_said() {
    let tmp = tempfile::tempdir().expect("tmp");
    let flight = epoch_flight(14);
    let dir = tmp.path().join("seq");
    dataset::write_euroc(&flight, &dir).expect("writes");
    let original = load(&dir).expect("loads");
    let want = original.imu.as_ref().expect("imu").timestamp_ns.clone();
    let samples = Prepared::new(&original).expect("aligns").aligned.len();

    // V1_02 rewritten with `1403715524.402140`-style stamps, the header still saying [ns].
    restamp_imu(&dir, |ns| format!("{}.{:06}", ns / 1_000_000_000, ns % 1_000_000_000 / 1000));
    let seq = load(&dir).expect("seconds load");
    let warning = seq.warnings.iter().find(|w| w.message.contains("timestamps are in seconds")).expect("said");
    assert_eq!(warning.line, Some(2), "{warning}");
    assert!(warning.message.contains("200 Hz") && warning.path.ends_with("imu0/data.csv"), "{warning}");
    assert_eq!(seq.imu.as_ref().expect("imu").timestamp_ns, want, "the stamps are whole microseconds");
    assert_eq!(Prepared::new(&seq).expect("aligns").aligned.len(), samples, "every sample kept");

    std::fs::write(dir.join("mav0/imu0/data.csv"), "").expect("reset");
    dataset::write_euroc(&flight, &dir).expect("writes");
    restamp_imu(&dir, |ns| format!("{}", ns / 1000));
    let seq = load(&dir).expect("microseconds load");
    assert!(seq.warnings.iter().any(|w| w.message.contains("timestamps are in microseconds")), "{:?}", seq.warnings);
    assert_eq!(seq.imu.as_ref().expect("imu").timestamp_ns, want);

    // The ground truth in seconds too.
    dataset::write_euroc(&flight, &dir).expect("writes");
    let gt = dir.join("mav0/state_groundtruth_estimate0/data.csv");
    let text = std::fs::read_to_string(&gt).expect("read");
    let rewritten: String = text
        .lines()
        .map(|line| match line.split_once(',') {
            Some((t, rest)) if !t.starts_with('#') => {
                let ns: i64 = t.parse().expect("ns");
                format!("{}.{:09},{rest}\n", ns / 1_000_000_000, ns % 1_000_000_000)
            }
            _ => format!("{line}\n"),
        })
        .collect();
    std::fs::write(&gt, rewritten).expect("write");
    let seq = load(&dir).expect("loads");
    assert!(seq.warnings.iter().any(|w| w.path.ends_with("state_groundtruth_estimate0/data.csv") && w.message.contains("seconds")));
    assert_eq!(
        seq.ground_truth.as_ref().expect("ground truth").timestamp_ns,
        flight.ground_truth.as_ref().expect("ground truth").timestamp_ns
    );

    // Microseconds since 1970 at 10 Hz read as well as nanoseconds at 10 kHz: refused, with why.
    let rows: String = (0..50).map(|i| format!("{},0.01,0.02,0.08,9.81,0.1,0.05\n", 1_403_715_524_402_140i64 + i * 100_000)).collect();
    replace_imu(&dir, &format!("{IMU_HEADER}{rows}"));
    let err = load(&dir).expect_err("ambiguous");
    assert!(err.to_string().contains("imu0/data.csv:2: cannot tell the timestamps' unit"), "{err}");
    assert!(err.to_string().contains("microseconds since 1970 at 10.0 Hz"), "{err}");
}

#[test]
fn corrupt_values_are_skipped_with_their_lines_and_counted() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "seq", 15);
    let clean = load(&dir).expect("loads");
    // Rows 2, 3 and 101 of the file are samples 0, 1 and 99.
    let clean_gyro = &clean.imu.as_ref().expect("imu").gyro_rad_s;
    let clean_mean = mean(clean_gyro.iter().enumerate().filter(|(i, _)| ![0, 1, 99].contains(i)).map(|(_, w)| w));
    let path = dir.join("mav0/imu0/data.csv");
    let text = std::fs::read_to_string(&path).expect("read");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let corrupt = |line: &mut String, column: usize, value: &str| {
        let mut fields: Vec<String> = line.split(',').map(String::from).collect();
        fields[column] = value.to_string();
        *line = fields.join(",");
    };
    corrupt(&mut lines[1], 1, "1e308"); // line 2
    corrupt(&mut lines[2], 3, "1000"); // line 3: a 1000 rad/s spike
    corrupt(&mut lines[100], 5, "-400"); // line 101: beyond 40 g
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    let seq = load(&dir).expect("loads");
    let warning = seq.warnings.iter().find(|w| w.message.contains("beyond the physical range")).expect("warned");
    assert_eq!(warning.line, Some(2), "{warning}");
    assert!(warning.message.starts_with("skipped 3 rows") && warning.message.contains("lines 2, 3, 101"), "{warning}");
    assert!(warning.message.contains("first ω_x = 1e308 rad/s"), "{warning}");
    let imu = seq.imu.as_ref().expect("imu");
    assert_eq!(imu.timestamp_ns.len(), clean.imu.as_ref().expect("imu").timestamp_ns.len() - 3);
    assert_eq!(mean(imu.gyro_rad_s.iter()), clean_mean, "the corrupt rows leave no trace");
    let p = Prepared::new(&seq).expect("aligns");
    let e = driftlab_engine::report::evaluate(&seq, &p, &driftlab_engine::EvalOptions::default());
    assert!(e.warnings.iter().any(|w| w.contains("imu0/data.csv:2: skipped 3 rows")), "{:?}", e.warnings);
    let raw = e.signals.gyro.get(Variant::Raw).expect("RAW statistics");
    assert!(raw.var.iter().all(|v| v.is_finite() && *v < 1.0), "{raw:?}");

    // A wider range declared by imu0/sensor.yaml keeps the spike (a sensor that can read it).
    std::fs::write(dir.join("mav0/imu0/sensor.yaml"), "%YAML:1.0\nsensor_type: imu\ngyroscope_range: 2000.0 # rad/s\n").expect("write");
    let seq = load(&dir).expect("loads");
    let warning = seq.warnings.iter().find(|w| w.message.contains("beyond the physical range")).expect("warned");
    assert!(warning.message.starts_with("skipped 2 rows") && warning.message.contains("|ω| ≤ 2000 rad/s"), "{warning}");
    assert!(warning.message.contains("as imu0/sensor.yaml declares"), "{warning}");
    std::fs::write(dir.join("mav0/imu0/sensor.yaml"), "gyroscope_range: wide\n").expect("write");
    let err = load(&dir).expect_err("not a number");
    assert!(err.to_string().ends_with("imu0/sensor.yaml:1: gyroscope_range: `wide` is not a positive number"), "{err}");
}

fn mean<'a>(values: impl Iterator<Item = &'a driftlab_engine::Vec3>) -> driftlab_engine::Vec3 {
    let (sum, n) = values.fold((driftlab_engine::Vec3::zeros(), 0usize), |(s, n), v| (s + v, n + 1));
    sum / n as f64
}

#[test]
fn crlf_files_load_identically() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "lf", 16);
    let crlf = tmp.path().join("crlf");
    dataset::write_euroc(&short_flight(16), &crlf).expect("writes");
    for rel in ["mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv", "mav0/imu0/sensor.yaml"] {
        let path = crlf.join(rel);
        if let Ok(text) = std::fs::read_to_string(&path) {
            std::fs::write(&path, text.replace('\n', "\r\n")).expect("write");
        }
    }
    let (a, b) = (load(&dir).expect("LF"), load(&crlf).expect("CRLF"));
    let (ia, ib) = (a.imu.as_ref().expect("imu"), b.imu.as_ref().expect("imu"));
    assert_eq!(ia.timestamp_ns, ib.timestamp_ns);
    assert_eq!(ia.gyro_rad_s, ib.gyro_rad_s);
    assert_eq!(ia.acc_m_s2, ib.acc_m_s2);
    let (ga, gb) = (a.ground_truth.as_ref().expect("ground truth"), b.ground_truth.as_ref().expect("ground truth"));
    assert_eq!(
        (&ga.timestamp_ns, &ga.position_in_world, &ga.velocity_in_world),
        (&gb.timestamp_ns, &gb.position_in_world, &gb.velocity_in_world)
    );
    assert_eq!((&ga.world_from_imu, &ga.gyro_bias, &ga.acc_bias), (&gb.world_from_imu, &gb.gyro_bias, &gb.acc_bias));
    assert_eq!(a.imu_model, b.imu_model);
    assert_eq!(a.imu_noise, b.imu_noise);
    let messages = |s: &driftlab_engine::Sequence| s.warnings.iter().map(|w| (w.line, w.message.clone())).collect::<Vec<_>>();
    assert_eq!(messages(&a), messages(&b));

    // Messy CRLF: a header, a NaN row and a truncated last line, warned as with LF.
    let messy = format!("{IMU_HEADER}{}", imu_rows(20, 0)).replacen("0.02,0.08", "NaN,0.08", 1) + "100000000,0.1,0.2";
    replace_imu(&dir, &messy);
    let lf = load(&dir).expect("LF");
    replace_imu(&dir, &messy.replace('\n', "\r\n"));
    let crlf = load(&dir).expect("CRLF");
    assert_eq!(lf.imu.as_ref().expect("imu").timestamp_ns, crlf.imu.as_ref().expect("imu").timestamp_ns);
    assert_eq!(messages(&lf), messages(&crlf));
}

#[test]
fn imu_without_a_sample_inside_the_ground_truth_is_no_overlap() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("seq");
    dataset::write_euroc(&epoch_flight(17), &dir).expect("writes");
    let seq = load(&dir).expect("loads");
    let (gt_first, gt_last) = (
        seq.ground_truth.as_ref().expect("ground truth").timestamp_ns[0],
        *seq.ground_truth.as_ref().expect("ground truth").timestamp_ns.last().expect("states"),
    );
    let cases: [(&str, String); 4] = [
        ("entirely before", imu_rows(100, gt_first - 10_000_000_000)),
        ("entirely after", imu_rows(100, gt_last + 1_000_000)),
        // Around the span with a gap covering it: no sample inside.
        ("around it", imu_rows(10, gt_first - 1_000_000_000) + &imu_rows(10, gt_last + 5_000_000)),
        (
            "one sample inside",
            imu_rows(10, gt_first - 1_000_000_000) + &imu_rows(1, gt_first + 1_000_000_000) + &imu_rows(10, gt_last + 5_000_000),
        ),
    ];
    for (what, rows) in cases {
        replace_imu(&dir, &format!("{IMU_HEADER}{rows}"));
        let seq = load(&dir).expect("files load");
        let err = Prepared::new(&seq).expect_err(what);
        assert!(err.to_string().contains("do not overlap") && err.to_string().contains("at least 2 needed"), "{what}: {err}");
        let inside = if what == "one sample inside" { "1 IMU sample inside" } else { "0 IMU samples inside" };
        assert!(err.to_string().contains(inside), "{what}: {err}");
    }
}

#[test]
fn low_rate_ground_truth_says_pgt_is_piecewise_constant() {
    let tmp = tempfile::tempdir().expect("tmp");
    let mut flight = short_flight(18);
    let gt = flight.ground_truth.as_mut().expect("ground truth");
    let keep: Vec<usize> = (0..gt.timestamp_ns.len()).step_by(10).collect();
    let pick = |v: &[driftlab_engine::Vec3]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
    gt.timestamp_ns = keep.iter().map(|&i| gt.timestamp_ns[i]).collect();
    gt.world_from_imu = keep.iter().map(|&i| gt.world_from_imu[i]).collect();
    gt.position_in_world = pick(&gt.position_in_world);
    gt.velocity_in_world = pick(&gt.velocity_in_world);
    gt.gyro_bias = gt.gyro_bias.as_deref().map(pick);
    gt.acc_bias = gt.acc_bias.as_deref().map(pick);
    let dir = tmp.path().join("seq");
    dataset::write_euroc(&flight, &dir).expect("writes");
    let seq = load(&dir).expect("loads");
    let w = seq.warnings.iter().find(|w| w.message.contains("ground truth at 20 Hz")).expect("warned");
    assert!(w.message.contains("below the IMU's 200 Hz") && w.message.contains("piecewise constant"), "{w}");
    assert!(!w.message.contains("smooth"), "{w}");
    // And it is: PGT angular rate is constant over each 0.05 s interval.
    let p = Prepared::new(&seq).expect("aligns");
    let pgt = p.pgt(driftlab_engine::Sensor::Gyro).expect("PGT");
    assert!((pgt[1] - pgt[2]).norm() < 1e-9 && (pgt[5] - pgt[8]).norm() < 1e-9, "{} {} {}", pgt[1], pgt[2], pgt[8]);
}

#[test]
fn leica_positions_are_not_ground_truth() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = folder(tmp.path(), "seq", 19);
    let state = dir.join("mav0/state_groundtruth_estimate0/data.csv");
    let text = std::fs::read_to_string(&state).expect("read");
    std::fs::remove_file(&state).expect("rm");
    let leica: String = text.lines().skip(1).map(|l| l.split(',').take(4).collect::<Vec<_>>().join(",") + "\n").collect();
    std::fs::create_dir_all(dir.join("mav0/leica0")).expect("mkdir");
    std::fs::write(dir.join("mav0/leica0/data.csv"), format!("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m]\n{leica}"))
        .expect("write");
    // Positions are not ground truth: the IMU loads alone, and the reason names the file.
    let seq = load(&dir).expect("the IMU alone");
    let why = seq.ground_truth.as_ref().expect_err("positions only");
    assert!(why.starts_with("no ground truth") && why.contains("leica0/data.csv has positions only"), "{why}");
}
