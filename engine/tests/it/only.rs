//! `LoadOptions::only`: a folder of sequences, folders and zips, is read only where asked. The
//! sequences not asked for are corrupt here, so that a load which succeeds proves they were
//! never read.

use std::io::Write;
use std::path::Path;

use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions, Loaded};
use driftlab_engine::progress::Silent;

const GARBAGE: &str = "#timestamp [ns],w_RS_S_x [rad s^-1]\n1,2,3\n";
const IMU: &str = "mav0/imu0/data.csv";
const STATE: &str = "mav0/state_groundtruth_estimate0/data.csv";

/// A short synthetic sequence folder `root/name`, its IMU file replaced by `imu` where given.
fn folder(root: &Path, name: &str, seed: u64, imu: Option<&str>) {
    let mut seq = generate(&SyntheticConfig { duration_s: 2.0, ..SyntheticConfig::adis16448(seed) });
    seq.name = name.to_string();
    let dir = root.join(name);
    dataset::write_euroc(&seq, &dir).expect("writes");
    if let Some(text) = imu {
        std::fs::write(dir.join(IMU), text).expect("write");
    }
}

/// Zips the sequence folder `dir` under each of `prefixes` (`""`: at the root, as EuRoC does).
fn zip_folder(dir: &Path, zip_path: &Path, prefixes: &[&str]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(zip_path).expect("create"));
    for prefix in prefixes {
        for rel in [IMU, STATE] {
            zip.start_file(format!("{prefix}{rel}"), zip::write::SimpleFileOptions::default()).expect("entry");
            zip.write_all(&std::fs::read(dir.join(rel)).expect("read")).expect("write");
        }
    }
    zip.finish().expect("finish");
}

/// `root` holds folders `a_good`, `b_bad` and zips `c_zip.zip` (good), `d_bad.zip` (corrupt IMU).
fn dataset_folder(root: &Path) {
    folder(root, "a_good", 1, None);
    folder(root, "b_bad", 2, Some(GARBAGE));
    let staging = tempfile::tempdir().expect("tmp");
    folder(staging.path(), "c", 3, None);
    zip_folder(&staging.path().join("c"), &root.join("c_zip.zip"), &[""]);
    folder(staging.path(), "d", 4, Some(GARBAGE));
    zip_folder(&staging.path().join("d"), &root.join("d_bad.zip"), &[""]);
}

fn only(names: &[&str]) -> LoadOptions {
    LoadOptions { only: names.iter().map(|n| n.to_string()).collect(), ..LoadOptions::default() }
}

fn names(loaded: &Loaded) -> Vec<&str> {
    loaded.sequences.iter().map(|s| s.name.as_str()).collect()
}

#[test]
fn only_the_named_sequences_are_read() {
    let tmp = tempfile::tempdir().expect("tmp");
    dataset_folder(tmp.path());

    let loaded = dataset::load(tmp.path(), &only(&["a_good"]), &Silent).expect("loads");
    assert_eq!(names(&loaded), ["a_good"]);
    assert!(loaded.failed.is_empty(), "the corrupt ones were read: {:?}", loaded.failed);
    assert_eq!(loaded.skipped, ["b_bad", "c_zip", "d_bad"]);

    let loaded = dataset::load(tmp.path(), &only(&["c_zip", "a_good"]), &Silent).expect("loads");
    assert_eq!(names(&loaded), ["a_good", "c_zip"], "in name order, not the order asked");
    assert!(loaded.failed.is_empty(), "{:?}", loaded.failed);
    assert!(loaded.sequences[1].source.contains("c_zip.zip!"), "{}", loaded.sequences[1].source);
    assert_eq!(loaded.skipped, ["b_bad", "d_bad"]);
}

#[test]
fn without_only_everything_is_read_and_the_corrupt_reported() {
    let tmp = tempfile::tempdir().expect("tmp");
    dataset_folder(tmp.path());
    let loaded = dataset::load(tmp.path(), &LoadOptions::default(), &Silent).expect("loads");
    assert_eq!(names(&loaded), ["a_good", "c_zip"]);
    assert!(loaded.skipped.is_empty(), "{:?}", loaded.skipped);
    let failed: Vec<&str> = loaded.failed.iter().map(|(what, _)| what.as_str()).collect();
    assert_eq!(failed.len(), 2, "{failed:?}");
    assert!(failed[0].ends_with("b_bad") && failed[1].ends_with("d_bad.zip"), "{failed:?}");
    assert!(loaded.failed[0].1.to_string().contains("imu0/data.csv:2:"), "{}", loaded.failed[0].1);
}

#[test]
fn one_corrupt_sequence_asked_for_is_an_error_and_an_unknown_name_reads_nothing() {
    let tmp = tempfile::tempdir().expect("tmp");
    dataset_folder(tmp.path());

    // As if its own folder had been given: the reason, not an empty result.
    let err = dataset::load(tmp.path(), &only(&["d_bad"]), &Silent).expect_err("corrupt");
    assert!(err.to_string().contains("d_bad.zip!mav0/imu0/data.csv:2:"), "{err}");

    let loaded = dataset::load(tmp.path(), &only(&["nope"]), &Silent).expect("nothing to read is no error here");
    assert!(loaded.sequences.is_empty() && loaded.failed.is_empty());
    assert_eq!(loaded.skipped, ["a_good", "b_bad", "c_zip", "d_bad"], "the names there, found without reading");
}

#[test]
fn only_picks_inside_a_zip_of_many_from_disk_and_from_memory() {
    let tmp = tempfile::tempdir().expect("tmp");
    folder(tmp.path(), "good", 5, None);
    folder(tmp.path(), "bad", 6, Some(GARBAGE));
    let many = tmp.path().join("many.zip");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&many).expect("create"));
    for (prefix, dir) in [("x/bad/", "bad"), ("x/good/", "good")] {
        for rel in [IMU, STATE] {
            zip.start_file(format!("{prefix}{rel}"), zip::write::SimpleFileOptions::default()).expect("entry");
            zip.write_all(&std::fs::read(tmp.path().join(dir).join(rel)).expect("read")).expect("write");
        }
    }
    zip.finish().expect("finish");

    let loaded = dataset::load(&many, &only(&["good"]), &Silent).expect("loads");
    assert_eq!(names(&loaded), ["good"]);
    assert_eq!(loaded.skipped, ["bad"]);

    let bytes = std::fs::read(&many).expect("read");
    let loaded = dataset::load_zip_bytes("many.zip", bytes, &only(&["good"])).expect("loads");
    assert_eq!(names(&loaded), ["good"]);
    assert!(loaded.failed.is_empty(), "{:?}", loaded.failed);
    assert_eq!(loaded.skipped, ["bad"]);
}
