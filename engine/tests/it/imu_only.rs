//! Recordings without ground truth: `mav0/imu0/` alone, an `imu0/` folder, a plain IMU table,
//! an IMU-only bag and MCAP. Each loads with the reason it has no ground truth; everything that
//! needs ground truth is `null` with that reason (never zero); RAW and NN are there; the
//! raw-signal Allan analysis is the same as with the ground truth beside it.

use std::path::{Path, PathBuf};

use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::report::EvalOptions;
use driftlab_engine::{allan, pipeline, still, Sensor, Variant};

/// A EuRoC folder with `imu0/` only: V1_01_easy's where the data is here, else a synthetic
/// flight's (its sensor.yaml naming the simulated unit).
fn imu_only(dir: &Path) -> (PathBuf, Option<PathBuf>) {
    let at = dir.join("V1_01_easy");
    let imu0 = at.join("mav0/imu0");
    std::fs::create_dir_all(&imu0).expect("folder");
    let euroc = std::env::var_os("DRIFTLAB_EUROC")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/euroc"), PathBuf::from)
        .join("V1_01_easy");
    if euroc.is_dir() {
        for file in ["data.csv", "sensor.yaml"] {
            std::fs::copy(euroc.join("mav0/imu0").join(file), imu0.join(file)).expect("copies");
        }
        return (at, Some(euroc));
    }
    println!("V1_01_easy not found at {} (set DRIFTLAB_EUROC): a synthetic flight instead", euroc.display());
    let mut seq = generate(&SyntheticConfig { duration_s: 60.0, ..SyntheticConfig::adis16448(5) });
    let full = dir.join("full");
    dataset::write_euroc(&seq, &full).expect("writes");
    seq.ground_truth = Err("left out".into());
    dataset::write_euroc(&seq, &at).expect("writes");
    (at, Some(full))
}

#[test]
fn every_form_of_an_imu_alone_loads_and_says_it_has_no_ground_truth() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (folder, full) = imu_only(tmp.path());
    let csv = tmp.path().join("flight.csv");
    std::fs::copy(folder.join("mav0/imu0/data.csv"), &csv).expect("copies");
    let options = LoadOptions::default();
    let whole = dataset::load_sequence(&folder, &options).expect("loads");
    let n = whole.imu.as_ref().expect("imu").timestamp_ns.len();
    for (path, name, reason) in [
        (folder.clone(), "V1_01_easy", "no ground truth: expected mav0/state_groundtruth_estimate0/data.csv"),
        (folder.join("mav0/imu0"), "V1_01_easy", "no ground truth: an IMU table alone"),
        (folder.join("mav0/imu0/data.csv"), "V1_01_easy", "no ground truth: an IMU table alone"),
        (csv.clone(), "flight", "no ground truth: an IMU table alone"),
    ] {
        let seq = dataset::load_sequence(&path, &options).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(seq.name, name, "{}", path.display());
        assert_eq!(seq.imu.as_ref().map(|i| i.timestamp_ns.len()), Some(n), "{}", path.display());
        let why = seq.ground_truth.as_ref().expect_err("no ground truth");
        assert!(why.starts_with(reason), "{}: {why}", path.display());
        assert!(seq.warnings.iter().any(|w| w.message.contains("IMU only")), "{}: {:?}", path.display(), seq.warnings);
    }
    // The imu0/ folder keeps its sensor.yaml (the IMU's model, for the bundled networks); a
    // bare table has none.
    assert_eq!(dataset::load_sequence(&folder.join("mav0/imu0"), &options).expect("loads").imu_model, whole.imu_model);
    assert_eq!(dataset::load_sequence(&csv, &options).expect("loads").imu_model, None);
    // Nothing at all is an error that says what is missing.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(empty.join("mav0")).expect("folder");
    let err = dataset::load_sequence(&empty, &options).expect_err("nothing to read");
    assert!(err.to_string().contains("nothing to read: no IMU data (mav0/imu0/data.csv) and no ground truth"), "{err}");

    // The raw signal's Allan analysis reads the IMU alone: the same with the ground truth beside.
    if let Some(full) = full {
        let with = dataset::load_sequence(&full, &options).expect("loads");
        let (a, b) = (whole.imu.as_ref().expect("imu"), with.imu.as_ref().expect("imu"));
        let json = |imu: &dataset::Imu| serde_json::to_string(&allan::of_raw(imu, 0..imu.timestamp_ns.len())).expect("json");
        assert_eq!(json(a), json(b));
    }
}

#[test]
fn without_ground_truth_every_figure_that_needs_it_is_null_with_the_reason() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (folder, _) = imu_only(tmp.path());
    let seq = dataset::load_sequence(&folder, &LoadOptions::default()).expect("loads");
    let why = seq.ground_truth.clone().expect_err("IMU only");
    let n = seq.imu.as_ref().expect("imu").timestamp_ns.len();
    let sets = CalibratorSets::bundled();
    let e = pipeline::evaluate_one(seq, &sets, &EvalOptions { curves: true, densities: true });
    assert!(e.calibrators.errors.is_empty(), "{:?}", e.calibrators.errors);
    let p = e.prepared.as_ref().expect("prepared from the IMU alone");
    assert_eq!(p.aligned.len(), n, "every sample kept: nothing to crop to");
    assert!(!p.has_truth() && p.truth().is_err());
    for sensor in Sensor::ALL {
        assert!(p.signal(sensor, Variant::Raw).is_some());
        assert!(p.signal(sensor, Variant::Nn).is_some(), "the bundled networks made for this IMU fill NN");
        for v in [Variant::Pb, Variant::Pgt] {
            assert!(p.signal(sensor, v).is_none());
            assert_eq!(p.why_missing(sensor, v), Some(driftlab_engine::signals::NO_GROUND_TRUTH));
        }
    }
    let ev = &e.evaluation;
    assert!(ev.ground_truth.is_none() && ev.no_ground_truth.as_deref() == Some(why.as_str()));
    assert_eq!(ev.imu_samples, n);
    // The JSON: every metric null, each with the reason; no zero where a number would be.
    let json: serde_json::Value = serde_json::to_value(ev).expect("json");
    let why = driftlab_engine::signals::NO_GROUND_TRUTH.to_string();
    for (block, table) in [
        ("signals", "gyro"),
        ("signals", "acc"),
        ("velocity", "ave"),
        ("velocity", "rve"),
        ("orientation", "aoe_deg"),
        ("densities", "gyro"),
    ] {
        for v in ["raw", "nn", "pb"] {
            assert!(json[block][table][v].is_null(), "{block}.{table}.{v}: {}", json[block][table][v]);
            assert_eq!(json[block][table]["missing"][v].as_str(), Some(why.as_str()), "{block}.{table}.{v}");
        }
    }
    for key in ["raw/raw", "nn/nn", "pgt/pgt"] {
        assert!(json["position"]["ate_60s"][key].is_null() && json["position"]["ate_60s"]["missing"][key].as_str() == Some(why.as_str()));
    }
    assert!(json["biases"]["gyro_mean"].is_null());
    // The curves: orientation dead-reckoned from each angular rate, said to be unverifiable.
    let curves = ev.curves.as_ref().expect("curves");
    assert!(curves.dead_reckoning.as_deref().is_some_and(|d| d.contains("unverifiable")), "{:?}", curves.dead_reckoning);
    assert!(curves.position_truth.is_empty() && curves.velocity.is_empty() && curves.position.is_empty());
    assert_eq!(curves.orientation.get(&Variant::Raw).map(Vec::len), Some(n));
    assert_eq!(curves.orientation.get(&Variant::Nn).map(Vec::len), Some(n));
}

/// A still start levels the dead reckoning by gravity: with an accelerometer free of bias,
/// scale and misalignment errors (white noise only), its tilt is the true tilt.
#[test]
fn a_still_start_levels_the_dead_reckoned_orientation_by_gravity() {
    let base = SyntheticConfig::adis16448(8);
    let acc = driftlab_engine::dataset::synthetic::SensorErrors {
        bias: [0.0; 3],
        bias_random_walk: 0.0,
        scale: [0.0; 3],
        misalignment: [[0.0; 3]; 3],
        ..base.acc
    };
    let config = SyntheticConfig { duration_s: 30.0, motion: 0.0, acc, ..base };
    let seq = generate(&config);
    let truth = seq.ground_truth.as_ref().expect("ground truth").world_from_imu[0].to_rotation_matrix();
    let (start, how) = still::gravity_start(seq.imu.as_ref().expect("imu"), &still::StillRule::default());
    assert!(how.contains("over the still start (0.0–30.0 s;"), "{how}");
    // The IMU's up axis in the world, by each: the same within a degree (yaw is unobservable).
    let up = |r: &nalgebra::Rotation3<f64>| r.inverse() * nalgebra::Vector3::z();
    let tilt = up(&start).angle(&up(&truth)).to_degrees();
    assert!(tilt < 0.01, "tilt off by {tilt}°");
    // A flight that starts moving has no still start: the identity, said.
    let flight = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(8) });
    let (start, how) = still::gravity_start(flight.imu.as_ref().expect("imu"), &still::StillRule::default());
    assert!(start == nalgebra::Rotation3::identity() && how.contains("no still start"), "{how}");
}

/// An IMU-only ROS 1 bag and MCAP file (rosbags writes them from V1_01_easy's CSV): they load
/// without ground truth, and the raw signal's Allan analysis is that of the EuRoC folder.
#[test]
fn imu_only_bags_and_mcap_load_and_give_the_folders_allan_numbers() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root.join("../shared/euroc"), PathBuf::from);
    let python = root.join(".tools/rosbags/bin/python");
    if !euroc.join("V1_01_easy").is_dir() || !python.is_file() {
        println!("skipped: V1_01_easy ({}) or rosbags ({}) missing", euroc.display(), python.display());
        return;
    }
    let out = tempfile::tempdir().expect("tmp");
    let status = std::process::Command::new(&python)
        .arg(root.join("engine/tests/ros_bags.py"))
        .arg(&euroc)
        .arg(out.path())
        .arg("imu-only")
        .status()
        .expect("runs the writer");
    assert!(status.success(), "ros_bags.py imu-only failed");
    let folder = dataset::load_sequence(&euroc.join("V1_01_easy"), &LoadOptions::default()).expect("loads");
    let imu = folder.imu.as_ref().expect("imu");
    let want = serde_json::to_string(&allan::of_raw(imu, 0..imu.timestamp_ns.len())).expect("json");
    for file in ["V1_01_easy.bag", "V1_01_easy.mcap"] {
        let seq = dataset::load_sequence(&out.path().join("imu_only").join(file), &LoadOptions::default()).expect("loads");
        let why = seq.ground_truth.as_ref().expect_err("IMU only");
        assert!(why.starts_with("no ground truth: no topic of type geometry_msgs/PoseStamped"), "{file}: {why}");
        let got = seq.imu.as_ref().expect("imu");
        assert_eq!(got.gyro_rad_s, imu.gyro_rad_s, "{file}: the CSV's numbers bit for bit");
        assert_eq!(serde_json::to_string(&allan::of_raw(got, 0..got.timestamp_ns.len())).expect("json"), want, "{file}");
    }
}
