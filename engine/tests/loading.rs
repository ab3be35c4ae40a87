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
    assert_eq!(seq.ground_truth.kind, GroundTruthKind::Full);
    assert_eq!(seq.ground_truth.gyro_bias, original.ground_truth.gyro_bias);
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
    let err = load(&dir).expect_err("no ground truth");
    assert!(err.to_string().contains("no ground truth"), "{err}");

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
    let gt = &flight.ground_truth;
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
    assert_eq!(seq.ground_truth.kind, GroundTruthKind::PoseOnly);
    assert!(seq.ground_truth.gyro_bias.is_none());
    let worst = seq
        .ground_truth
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
    assert_eq!(seq.ground_truth.kind, GroundTruthKind::PoseOnly);
    assert!(seq.ground_truth.source.ends_with("mocap0/data.csv"));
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
