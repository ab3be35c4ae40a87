//! Calibrated IMU out (`imu_out`) from a EuRoC zip and folder: every other file copied byte for
//! byte, the IMU table the calibrator's values; a zip bomb among the files stopped at the
//! loader's caps, a link to a parent folder not followed, a cancel leaving nothing.

use std::io::Write as _;
use std::path::Path;

use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{self, LoadOptions};
use driftlab_engine::imu_out;
use driftlab_engine::progress::{CancelFlag, Silent};
use driftlab_engine::Error;

/// A 20 s synthetic flight written as EuRoC under `dir/flight`, with a camera table beside.
fn flight(dir: &Path) -> std::path::PathBuf {
    let seq = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(6) });
    let at = dir.join("flight");
    dataset::write_euroc(&seq, &at).expect("writes");
    std::fs::create_dir_all(at.join("mav0/cam0")).expect("folder");
    std::fs::write(at.join("mav0/cam0/data.csv"), "#timestamp [ns],filename\n1,1.png\n").expect("camera");
    at
}

/// The zip of `folder`'s files (deflated), with `extra` entries after.
fn zip_of(folder: &Path, zip: &Path, extra: &[(&str, Vec<u8>)]) {
    let mut w = zip::ZipWriter::new(std::fs::File::create(zip).expect("create"));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut stack = vec![folder.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("list") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let name = format!("flight/{}", path.strip_prefix(folder).expect("inside").display());
                w.start_file(name, options).expect("entry");
                w.write_all(&std::fs::read(&path).expect("read")).expect("write");
            }
        }
    }
    for (name, bytes) in extra {
        w.start_file(*name, options).expect("entry");
        w.write_all(bytes).expect("write");
    }
    w.finish().expect("finish");
}

#[test]
fn a_zip_and_a_folder_are_written_again_with_the_calibrated_imu() {
    let tmp = tempfile::tempdir().expect("tmp");
    let folder = flight(tmp.path());
    let zip = tmp.path().join("flight.zip");
    zip_of(&folder, &zip, &[]);
    let sets = CalibratorSets::bundled();
    for input in [&folder, &zip] {
        let seq = dataset::load_sequence(input, &LoadOptions::default()).expect("loads");
        let set = sets.serving(&seq).expect("the bundled synthetic networks");
        let out = tmp.path().join(format!("out_{}", input.file_name().expect("name").to_string_lossy()));
        let exported = imu_out::export(&seq, &set, "bundled", &out, None, &Silent).expect("exports");
        assert!(exported.imu.changed.iter().all(|&c| c), "both sensors calibrated");
        // Every other file byte for byte; the IMU table the calibrated values, exactly.
        for rel in ["mav0/state_groundtruth_estimate0/data.csv", "mav0/imu0/sensor.yaml", "mav0/cam0/data.csv"] {
            assert_eq!(std::fs::read(folder.join(rel)).expect("in"), std::fs::read(out.join(rel)).expect("out"), "{rel}");
        }
        let again = dataset::load_sequence(&out, &LoadOptions::default()).expect("the output loads");
        let imu = again.imu.expect("imu");
        assert_eq!(imu.timestamp_ns, exported.imu.timestamp_ns);
        assert_eq!((imu.gyro_rad_s, imu.acc_m_s2), (exported.imu.gyro.clone(), exported.imu.acc.clone()));
        assert!(out.join("imu.yaml").is_file() && out.join("vins_imu.yaml").is_file());
        // Never over what exists.
        let err = imu_out::export(&seq, &set, "bundled", &out, None, &Silent).expect_err("exists");
        assert!(err.to_string().contains("exists"), "{err}");
    }
}

#[test]
fn a_bomb_a_link_loop_and_a_cancel_leave_nothing_behind() {
    let tmp = tempfile::tempdir().expect("tmp");
    let folder = flight(tmp.path());
    let sets = CalibratorSets::bundled();
    // 64 MiB of zeros deflates about a thousand times: past the loader's ratio cap.
    let zip = tmp.path().join("bomb.zip");
    zip_of(&folder, &zip, &[("flight/mav0/cam0/huge.bin", vec![0u8; 64 << 20])]);
    let seq = dataset::load_sequence(&zip, &LoadOptions::default()).expect("the recording itself loads");
    let set = sets.serving(&seq).expect("networks");
    let out = tmp.path().join("out_bomb");
    let err = imu_out::export(&seq, &set, "bundled", &out, None, &Silent).expect_err("a bomb");
    assert!(err.to_string().contains("bomb.zip!mav0/cam0/huge.bin") && err.to_string().contains("times its compressed size"), "{err}");
    assert!(!out.exists());
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .expect("list")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".driftlab-"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary folder left: {leftovers:?}");

    // A link to the recording's own folder is not followed (it would never end).
    #[cfg(unix)]
    std::os::unix::fs::symlink(&folder, folder.join("mav0/loop")).expect("link");
    let seq = dataset::load_sequence(&folder, &LoadOptions::default()).expect("loads");
    let out = tmp.path().join("out_loop");
    imu_out::export(&seq, &set, "bundled", &out, None, &Silent).expect("exports");
    assert!(!out.join("mav0/loop").exists());

    // Cancelled: nothing written.
    let cancel = CancelFlag::default();
    cancel.cancel();
    let out = tmp.path().join("out_cancelled");
    let err = imu_out::export(&seq, &set, "bundled", &out, None, &cancel).expect_err("cancelled");
    assert!(matches!(err, Error::Cancelled), "{err}");
    assert!(!out.exists());
}

/// Where the noise model comes from without ground truth: the raw signal over a still span of a
/// minute or more, else `sensor.yaml`, else none, said.
#[test]
fn without_ground_truth_the_noise_model_comes_from_a_still_span_else_the_datasheet() {
    use driftlab_engine::imu_out::noise::noise_model;
    let still = |seconds: f64| {
        let mut seq = generate(&SyntheticConfig { duration_s: seconds, motion: 0.0, ..SyntheticConfig::adis16448(12) });
        seq.ground_truth = Err("left out".into());
        seq
    };
    let seq = still(120.0);
    let imu = seq.imu.as_ref().expect("imu");
    let config = seq.synthetic.clone().expect("its error model");
    let model = noise_model(&seq, (&imu.gyro_rad_s, &imu.acc_m_s2), [false, false]).expect("a model");
    assert!(model.from.starts_with("the Allan fit of the raw signal over its longest still span (0.0 to 120.0 s"), "{}", model.from);
    for axis in 0..3 {
        let n = model.gyro_noise_density[axis] / config.gyro.noise_density;
        assert!((n - 1.0).abs() < 0.1, "gyro N[{axis}] {:e} against {:e}", model.gyro_noise_density[axis], config.gyro.noise_density);
    }
    // The variance of one sample: N² · f.
    let (gyro_var, _) = model.sample_variances();
    assert!((gyro_var[0] - model.gyro_noise_density[0].powi(2) * 200.0).abs() < 1e-15);
    // Under a minute still: the datasheet, said; without one, no model, said.
    let mut short = still(30.0);
    let imu = short.imu.clone().expect("imu");
    let model = noise_model(&short, (&imu.gyro_rad_s, &imu.acc_m_s2), [false, false]).expect("the datasheet's");
    assert!(model.from.starts_with("imu0/sensor.yaml, the datasheet's values"), "{}", model.from);
    assert_eq!(model.gyro_noise_density, [config.gyro.noise_density; 3]);
    short.imu_noise = None;
    let why = noise_model(&short, (&imu.gyro_rad_s, &imu.acc_m_s2), [false, false]).expect_err("none");
    assert!(why.contains("no still span of 60 s or more") && why.contains("sensor.yaml gives no noise densities"), "{why}");
}
