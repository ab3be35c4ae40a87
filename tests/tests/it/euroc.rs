//! The real EuRoC recordings: every one loads, PGT reproduces the ground truth, and the
//! figures are physically sensible. Skipped, with the reason printed, where the data is absent.

use std::io::Write;

use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::{self, GroundTruthKind, LoadOptions};
use driftlab_engine::kinematics;
use driftlab_engine::pipeline;
use driftlab_engine::progress::Silent;
use driftlab_engine::report::{evaluate, EvalOptions};
use driftlab_engine::{Prepared, Variant};
use driftlab_tests::{euroc_dir, euroc_sequence};

#[test]
fn every_recording_loads() {
    let Some(dir) = euroc_dir() else { return };
    let loaded = dataset::load(&dir, &LoadOptions::default(), &Silent).expect("folder loads");
    assert!(loaded.failed.is_empty(), "{:?}", loaded.failed);
    let names: Vec<&str> = loaded.sequences.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "MH_01_easy",
            "MH_02_easy",
            "MH_03_medium",
            "MH_04_difficult",
            "MH_05_difficult",
            "V1_01_easy",
            "V1_02_medium",
            "V1_03_difficult",
            "V2_01_easy",
            "V2_02_medium",
            "V2_03_difficult"
        ]
    );
    let get = |name: &str| loaded.sequences.iter().find(|s| s.name == name).expect("present");

    // Spreadsheet-mangled IMU: 36820 rows kept, the 7 junk rows reported.
    let mh01 = get("MH_01_easy");
    assert_eq!(mh01.imu.as_ref().expect("imu").timestamp_ns.len(), 36820);
    assert!(mh01.warnings.iter().any(|w| w.message.contains("skipped 7 lines")), "{:?}", mh01.warnings);
    assert_eq!(mh01.truth().expect("ground truth").kind, GroundTruthKind::PoseOnly);

    let v101 = get("V1_01_easy");
    assert_eq!(v101.imu.as_ref().expect("imu").timestamp_ns.len(), 29120);
    assert!((v101.truth().expect("ground truth").rate_hz() - 20.0).abs() < 1.0);
    assert!(v101.warnings.iter().any(|w| w.message.contains("20 Hz")), "{:?}", v101.warnings);
    assert_eq!(get("V1_02_medium").imu.as_ref().expect("imu").timestamp_ns.len(), 7999);
    for name in ["MH_04_difficult", "V2_02_medium"] {
        assert!(get(name).imu.is_none());
        assert_eq!(get(name).truth().expect("ground truth").kind, GroundTruthKind::Full);
    }
}

#[test]
fn integrating_pgt_reproduces_real_ground_truth() {
    for name in ["V1_01_easy", "V1_02_medium", "MH_01_easy"] {
        let Some(path) = euroc_sequence(name) else { return };
        let seq = dataset::load_sequence(&path, &LoadOptions::default()).expect("loads");
        let p = Prepared::new(&seq).expect("aligns");
        let (a, truth) = (&p.aligned, p.truth().expect("ground truth"));
        let est = kinematics::integrate_orientation(
            truth.world_from_imu[0],
            &kinematics::increments(p.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"), &a.dt_s),
        );
        let worst = driftlab_engine::metrics::orientation_error_deg(&truth.world_from_imu, &est).into_iter().fold(0.0, f64::max);
        assert!(worst < 1e-6, "{name}: orientation from PGT off by {worst}°");
        let v = kinematics::integrate_velocity(
            truth.velocity_in_world[0],
            &truth.world_from_imu,
            p.pgt(driftlab_engine::Sensor::Acc).expect("PGT"),
            &a.dt_s,
        );
        let worst = v.iter().zip(&truth.velocity_in_world).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{name}: velocity from PGT off by {worst} m/s");
        // Position also needs p and v of the ground truth to agree: centimetres at most.
        let e = evaluate(&seq, &p, &EvalOptions::default());
        let ate = *e.position.ate_60s.get(Variant::Pgt, Variant::Pgt).expect("computed");
        assert!(ate < 0.05, "{name}: PGT/PGT ATE {ate} m");
    }
}

#[test]
fn real_figures_are_physically_sensible() {
    for name in ["V1_01_easy", "V1_02_medium", "MH_01_easy"] {
        let Some(path) = euroc_sequence(name) else { return };
        let seq = dataset::load_sequence(&path, &LoadOptions::default()).expect("loads");
        let e = evaluate(&seq, &Prepared::new(&seq).expect("aligns"), &EvalOptions::default());
        // The ADIS16448's gyroscope bias: about 0.02–0.08 rad/s on y and z.
        let raw = e.signals.gyro.raw.expect("raw");
        for axis in [1, 2] {
            assert!((0.015..0.085).contains(&raw.mean[axis]), "{name}: gyro bias {:?}", raw.mean);
        }
        assert!(raw.mean[0].abs() < 0.01, "{name}: gyro x bias {:?}", raw.mean);
        if let Some(pb) = e.signals.gyro.pb {
            assert!(pb.mean.iter().all(|m| m.abs() < 0.001), "{name}: PB leaves a gyro bias {:?}", pb.mean);
            // Removing the bias slows drift by a large factor.
            let (raw_aoe, pb_aoe) = (e.orientation.aoe_deg.raw.expect("raw"), e.orientation.aoe_deg.pb.expect("pb"));
            assert!(pb_aoe * 20.0 < raw_aoe, "{name}: AOE RAW {raw_aoe}° vs PB {pb_aoe}°");
            assert!(e.velocity.ave.pb.expect("pb") < e.velocity.ave.raw.expect("raw"));
        } else {
            assert_eq!(seq.truth().expect("ground truth").kind, GroundTruthKind::PoseOnly);
        }
        // Errors grow with the window.
        let roe = e.orientation.roe_deg.raw.as_ref().expect("raw");
        assert!(roe["1"].expect("fits") < roe["10"].expect("fits"));
        // Orientation error dominates: PGT angular rate with RAW acceleration beats the reverse.
        let ate = |acc, gyro| *e.position.ate_60s.get(acc, gyro).expect("computed");
        assert!(ate(Variant::Raw, Variant::Pgt) * 10.0 < ate(Variant::Pgt, Variant::Raw), "{name}");
    }
}

#[test]
fn v2_02_accelerometer_bias_is_the_most_deviant_cell() {
    let Some(dir) = euroc_dir() else { return };
    let loaded = dataset::load(&dir, &LoadOptions::default(), &Silent).expect("loads");
    let sets = CalibratorSets::none("not calibrated here");
    let report = pipeline::evaluate_all(loaded.sequences, &sets, &EvalOptions { densities: false, curves: false }, &Silent, &mut |_| ())
        .expect("evaluates");
    // Every (sequence, axis) cell with a provided bias, by its Holm-adjusted p-value.
    let mut cells: Vec<(f64, &str, &str)> = report
        .sequences
        .iter()
        .flat_map(|e| e.biases.p_adjusted.iter().filter_map(move |(k, p)| p.map(|p| (p, e.name.as_str(), k.as_str()))))
        .collect();
    cells.sort_by(|a, b| a.0.total_cmp(&b.0));
    eprintln!("most deviant cells (Holm-adjusted p): {:?}", &cells[..4]);
    assert_eq!((cells[0].1, cells[0].2), ("V2_02_medium", "acc.x"), "{cells:?}");
    assert_eq!(cells.len(), 8 * 6, "eight sequences with provided biases, six axes each");
    let flagged: Vec<&str> = report.sequences.iter().filter(|e| e.biases.outlier).map(|e| e.name.as_str()).collect();
    assert!(flagged.iter().all(|n| *n == "V2_02_medium"), "only the odd one out may be flagged: {flagged:?}");
    let json = serde_json::to_value(&report).expect("serialises");
    assert!(json["bias_outlier_rule"].as_str().is_some_and(|r| r.contains("Holm")), "{}", json["bias_outlier_rule"]);
    let seq = &json["sequences"][9];
    assert_eq!(seq["name"], "V2_02_medium");
    assert_eq!(seq["biases"]["p_adjusted"].as_object().map(|m| m.len()), Some(6), "all six axes");
    assert!(seq["signals"]["gyro"]["raw"].is_null(), "no IMU: null with a reason");
    assert_eq!(seq["signals"]["gyro"]["missing"]["raw"], "no IMU data");
    // Pose-only sequences have no provided bias: their axes are not tested, and say so with null.
    let mh02 = &json["sequences"][1];
    assert_eq!(mh02["name"], "MH_02_easy");
    assert!(mh02["biases"]["p_adjusted"]["acc.x"].is_null());
}

#[test]
fn a_real_zip_loads_in_place() {
    let Some(path) = euroc_sequence("V1_02_medium") else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    let zip_path = tmp.path().join("V1_02_medium.zip");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&zip_path).expect("create"));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for rel in ["mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv"] {
        zip.start_file(rel, options).expect("entry");
        zip.write_all(&std::fs::read(path.join(rel)).expect("read")).expect("write");
    }
    zip.finish().expect("finish");
    let from_zip = dataset::load_sequence(&zip_path, &LoadOptions::default()).expect("zip loads");
    let from_dir = dataset::load_sequence(&path, &LoadOptions::default()).expect("folder loads");
    assert_eq!(from_zip.name, "V1_02_medium");
    assert_eq!(from_zip.imu.expect("imu").gyro_rad_s, from_dir.imu.expect("imu").gyro_rad_s);
}
