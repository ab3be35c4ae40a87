//! The engine's pure-Rust forward pass against libtorch's, on the bundled networks: on all of
//! V1_01_easy (EuRoC's networks) and on a synthetic flight (the synthetic flights' networks),
//! every output within 1e-5 rad/s (gyroscope) and 1e-4 m/s² (accelerometer); and the same through
//! the helper process (`--engine torch`) and a TorchScript module traced from the network.

use std::path::{Path, PathBuf};

use driftlab_engine::calib::{imu_rows, Calibrators, Engine, SensorCalibrator};
use driftlab_engine::dataset::synthetic::{generate, SyntheticConfig};
use driftlab_engine::dataset::{load_sequence, LoadOptions};
use driftlab_engine::{Prepared, Sensor, Sequence};
use driftlab_torch::{rows_tensor, weights};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/calib")
}

fn euroc_sequence(name: &str) -> Option<Sequence> {
    let root = std::env::var_os("DRIFTLAB_EUROC")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/euroc"), PathBuf::from);
    let dir = root.join(name);
    if !dir.join("mav0/imu0/data.csv").is_file() {
        eprintln!("SKIPPED: {} has no IMU data (set DRIFTLAB_EUROC to the EuRoC folder)", dir.display());
        return None;
    }
    Some(load_sequence(&dir, &LoadOptions::default()).expect("loads"))
}

/// Largest difference per sensor between the pure-Rust and libtorch outputs of `dir`'s networks.
fn parity(dir: &Path, seq: &Sequence) -> [f64; 2] {
    let prepared = Prepared::new(seq).expect("prepares");
    // The aligned raw IMU; for the accelerometer network, the gyroscope network's output in
    // place of the raw angular rate.
    let inputs = imu_rows(&prepared.aligned.acc_raw, &prepared.aligned.gyro_raw);
    let mut worst = [0.0; 2];
    let rust_gyro = SensorCalibrator::load(&dir.join("gyro"), Sensor::Gyro).expect("loads").run(&inputs).expect("runs");
    let acc_inputs: Vec<[f32; 6]> = inputs.iter().zip(&rust_gyro).map(|(x, w)| [x[0], x[1], x[2], w[0], w[1], w[2]]).collect();
    for (i, (sensor, x)) in [(Sensor::Gyro, &inputs), (Sensor::Acc, &acc_inputs)].into_iter().enumerate() {
        let sub = dir.join(sensor.key());
        let rust = SensorCalibrator::load(&sub, sensor).expect("loads").run(x).expect("runs");
        let torch = weights::load_dir(&sub).expect("libtorch loads");
        let out = tch::no_grad(|| torch.net.forward_t(&rows_tensor(x), false));
        let flat = Vec::<f32>::try_from(out.reshape([-1])).expect("f32");
        assert_eq!(flat.len(), 3 * rust.len());
        worst[i] = flat.iter().zip(rust.iter().flatten()).map(|(a, b)| f64::from((a - b).abs())).fold(0.0, f64::max);
    }
    eprintln!("{} on {} ({} samples): gyro {:.2e} rad/s, acc {:.2e} m/s²", dir.display(), seq.name, inputs.len(), worst[0], worst[1]);
    worst
}

#[test]
fn pure_rust_equals_libtorch_on_v1_01_easy() {
    let Some(seq) = euroc_sequence("V1_01_easy") else { return };
    let [gyro, acc] = parity(&assets(), &seq);
    assert!(gyro < 1e-5, "gyro outputs differ by {gyro} rad/s");
    assert!(acc < 1e-4, "acc outputs differ by {acc} m/s²");
}

#[test]
fn pure_rust_equals_libtorch_on_a_synthetic_flight() {
    let seq = generate(&SyntheticConfig::adis16448(2));
    let [gyro, acc] = parity(&assets().join("synthetic"), &seq);
    assert!(gyro < 1e-5, "gyro outputs differ by {gyro} rad/s");
    assert!(acc < 1e-4, "acc outputs differ by {acc} m/s²");
}

/// `--engine torch` and a TorchScript module, both run by the helper, give what pure Rust gives.
#[test]
fn the_helper_runs_libtorch_and_torchscript_as_pure_rust_does() {
    std::env::set_var("DRIFTLAB_TORCH", env!("CARGO_BIN_EXE_driftlab-torch"));
    let seq = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(3) });
    let prepared = Prepared::new(&seq).expect("prepares");
    let dir = assets().join("synthetic");
    let rust = Calibrators::load(&dir).expect("loads").calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw).expect("runs");
    let torch = Calibrators::load_with(&dir, Engine::Torch).expect("loads");
    assert_eq!(torch.gyro.as_ref().map(SensorCalibrator::engine), Some(Engine::Torch));
    let via_helper = torch.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw).expect("runs in the helper");
    let diff = |a: &Option<Vec<driftlab_engine::Vec3>>, b: &Option<Vec<driftlab_engine::Vec3>>| {
        a.iter().zip(b).flat_map(|(a, b)| a.iter().zip(b)).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max)
    };
    assert!(diff(&rust.0, &via_helper.0) < 1e-5 && diff(&rust.1, &via_helper.1) < 1e-4);

    // A TorchScript module traced from the gyroscope network, in a folder of its own.
    let tmp = tempfile::tempdir().expect("tempdir");
    let pt_dir = tmp.path().join("gyro");
    driftlab_engine::calib::helper::export_torchscript(&dir.join("gyro"), &pt_dir.join("model.pt")).expect("exports");
    let module = Calibrators::load(tmp.path()).expect("loads the TorchScript module");
    let gyro = module.gyro.as_ref().expect("gyro");
    assert!(gyro.meta().is_none() && gyro.engine() == Engine::Torch);
    let (w, _) = module.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw).expect("runs");
    assert!(diff(&rust.0, &w) < 1e-5, "TorchScript differs from pure Rust");

    // A broken module is an error at load that names the file and the reason.
    std::fs::write(pt_dir.join("model.pt"), b"not a module").expect("writes");
    let err = Calibrators::load(tmp.path()).expect_err("broken").to_string();
    assert!(err.contains("model.pt") && err.contains("not a loadable TorchScript module"), "{err}");
}
