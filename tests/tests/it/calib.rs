//! The calibrators: training in the `driftlab-torch` helper recovers a known sensor error, is
//! deterministic, can be cancelled and survives the helper's crash; the NN variant reaches the
//! evaluation, and the bundled weights hold up on the held-out real recording.
//!
//! The helper is built by `cargo test --workspace` (its crate's own tests need it); run alone,
//! build it first with `cargo build -p driftlab-torch`. Each training runs in a process of its
//! own, with its own libtorch thread count: no test waits on another.

use std::path::Path;

use driftlab_engine::calib::helper::{self, TrainRequest};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::calib::{self, Architecture, Calibrators, ModelMeta, TrainConfig, TrainObserver};
use driftlab_engine::dataset::synthetic::{generate, SensorErrors, SyntheticConfig};
use driftlab_engine::dataset::{load_sequence, LoadOptions};
use driftlab_engine::pipeline;
use driftlab_engine::progress::Silent;
use driftlab_engine::report::EvalOptions;
use driftlab_engine::{Prepared, Sensor, Sequence, Variant, Vec3};
use nalgebra::{Matrix3, Matrix4, Vector4};

struct Quiet;
impl TrainObserver for Quiet {}

/// Trains in the helper, as `driftlab train` does: the sequences written as EuRoC folders.
#[allow(clippy::too_many_arguments, reason = "the training request's fields")]
fn train(
    sensor: Sensor,
    train: &[Sequence],
    validation: &[Sequence],
    gyro: Option<&Path>,
    config: &TrainConfig,
    out: &Path,
    threads: usize,
    observer: &dyn TrainObserver,
) -> driftlab_engine::Result<ModelMeta> {
    let data = tempfile::tempdir().expect("tempdir");
    let write = |seqs: &[Sequence], sub: &str| {
        driftlab_gui::platform::training::write_for_helper(&seqs.iter().collect::<Vec<_>>(), &data.path().join(sub)).expect("writes")
    };
    let request = TrainRequest {
        sensor,
        architecture: Architecture::for_sensor(sensor),
        config: config.clone(),
        train: write(train, "train"),
        validation: write(validation, "val"),
        gyro: gyro.map(Path::to_path_buf),
        out: out.to_path_buf(),
        threads: Some(threads),
    };
    helper::train(&request, observer)
}

/// The test's gyroscope: constant bias, and scale and misalignment of a few percent.
const GYRO: SensorErrors = SensorErrors {
    scale: [0.03, -0.02, 0.025],
    misalignment: [[0.0, 0.02, -0.015], [0.01, 0.0, 0.02], [-0.02, 0.015, 0.0]],
    bias: [0.01, -0.02, 0.05],
    bias_random_walk: 0.0,
    noise_density: 1.6968e-4,
};

/// A synthetic flight with the test's gyroscope.
fn flight(seed: u64, duration_s: f64) -> Sequence {
    generate(&SyntheticConfig { duration_s, gyro: GYRO, ..SyntheticConfig::adis16448(seed) })
}

fn quick_config(epochs: usize) -> TrainConfig {
    // One cosine cycle, annealed to the lowest learning rate at the end.
    TrainConfig { epochs, window: 2048, validate_every: 25, restart_period: epochs, ..TrainConfig::default() }
}

/// Least-squares fit `e ≈ M ω + c` of errors `e` on true rates `ω`: returns (M, c).
fn fit(truth: &[Vec3], x: &[Vec3]) -> (Matrix3<f64>, Vec3) {
    let mut ata = Matrix4::<f64>::zeros();
    let mut atb = [Vector4::<f64>::zeros(); 3];
    for (w, v) in truth.iter().zip(x) {
        let row = Vector4::new(w.x, w.y, w.z, 1.0);
        ata += row * row.transpose();
        let e = v - w;
        for axis in 0..3 {
            atb[axis] += row * e[axis];
        }
    }
    let inv = ata.try_inverse().expect("motion excites every axis");
    let mut m = Matrix3::zeros();
    let mut c = Vec3::zeros();
    for axis in 0..3 {
        let sol = inv * atb[axis];
        for j in 0..3 {
            m[(axis, j)] = sol[j];
        }
        c[axis] = sol[3];
    }
    (m, c)
}

#[test]
fn gyro_training_recovers_a_known_bias_and_misalignment() {
    // Four short flights of one sensor: varied motion is what tells the sensor from the flight
    // (one 100 s flight leaves a third of the misalignment, learned as part of that flight).
    let train_seqs: Vec<Sequence> = (0..4).map(|k| flight(11 + 2 * k, 40.0)).collect();
    let errors = GYRO;
    let dir = tempfile::tempdir().expect("tempdir");
    let start = std::time::Instant::now();
    let meta = train(Sensor::Gyro, &train_seqs, &[], None, &quick_config(400), &dir.path().join("gyro"), 2, &Quiet).expect("training");
    eprintln!(
        "trained {} epochs in {:.1} s, best epoch {}, loss {:.4}",
        meta.epochs,
        start.elapsed().as_secs_f64(),
        meta.best_epoch,
        meta.best_loss
    );

    // Tested on another flight with the same sensor: what was learned is the sensor, not the flight.
    let test_seq = flight(12, 60.0);
    let mut prepared = Prepared::new(&test_seq).expect("prepare");
    let calibrators = Calibrators::load(dir.path()).expect("load");
    calibrators.apply(&mut prepared).expect("apply");
    let truth = prepared.pgt(Sensor::Gyro).expect("PGT");
    let nn = prepared.gyro.nn.as_deref().expect("NN filled");
    let (m_raw, c_raw) = fit(truth, &prepared.gyro.raw);
    let (m_nn, c_nn) = fit(truth, nn);
    let gain_error = errors.gain() - Matrix3::identity();
    eprintln!("raw: M−I fit {m_raw:.4} c {c_raw:.4}\nNN: {m_nn:.4} c {c_nn:.4}");
    eprintln!("‖M−I‖ NN {:.4} of RAW {:.4}; bias NN {:?} of {:?}", m_nn.norm(), gain_error.norm(), c_nn.as_slice(), errors.bias);
    assert!((m_raw - gain_error).norm() < 2e-3, "the fit itself recovers the raw error model");
    for axis in 0..3 {
        assert!((c_raw[axis] - errors.bias[axis]).abs() < 1e-3);
        assert!(c_nn[axis].abs() < 0.1 * errors.bias[axis].abs(), "axis {axis}: bias {} left of {}", c_nn[axis], errors.bias[axis]);
    }
    assert!(m_nn.norm() < 0.1 * gain_error.norm(), "scale and misalignment: ‖M−I‖ {} of {}", m_nn.norm(), gain_error.norm());
}

fn weights_sha(dir: &std::path::Path) -> String {
    calib::SensorCalibrator::load(dir, Sensor::Gyro).expect("load").weights_sha256().to_string()
}

#[test]
fn training_is_deterministic_for_a_seed() {
    let seq = flight(21, 40.0);
    let config = TrainConfig { epochs: 4, window: 1024, validate_every: 2, train_span_s: 30.0, seed: 5, ..TrainConfig::default() };
    let run = |config: &TrainConfig, threads: usize| {
        let dir = tempfile::tempdir().expect("tempdir");
        train(Sensor::Gyro, std::slice::from_ref(&seq), &[], None, config, dir.path(), threads, &Quiet).expect("train");
        weights_sha(dir.path())
    };
    let a = run(&config, 1);
    assert_eq!(a, run(&config, 1), "same seed, same weights");
    assert_ne!(a, run(&TrainConfig { seed: 6, ..config.clone() }, 1), "another seed, other weights");
    // With two intra-op threads as well: the same thread count splits sums the same way.
    let b = run(&config, 2);
    assert_eq!(b, run(&config, 2), "same seed and two threads, same weights");
}

/// Cancels after the second epoch.
struct CancelAfter(std::sync::atomic::AtomicUsize);
impl TrainObserver for CancelAfter {
    fn epoch(&self, _: &calib::EpochReport) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.0.load(std::sync::atomic::Ordering::Relaxed) >= 2
    }
}

#[test]
fn accelerometer_on_calibrated_gyro_fills_nn_in_the_evaluation() {
    let seq = flight(31, 40.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let config = TrainConfig { epochs: 3, window: 2000, validate_every: 1, train_span_s: 30.0, ..TrainConfig::default() };
    train(Sensor::Gyro, std::slice::from_ref(&seq), &[], None, &config, &dir.path().join("gyro"), 2, &Quiet).expect("gyro");
    let cancel = CancelAfter(Default::default());
    let gyro_dir = dir.path().join("gyro");
    let meta = train(
        Sensor::Acc,
        std::slice::from_ref(&seq),
        &[],
        Some(&gyro_dir),
        &TrainConfig { epochs: 50, ..config },
        &dir.path().join("acc"),
        2,
        &cancel,
    )
    .expect("acc");
    // The helper hears the cancel during an epoch of its own pace: it stops at the next one.
    assert!(meta.cancelled && meta.epochs < 50, "cancel stops after the epoch: {} epochs", meta.epochs);
    assert!(matches!(meta.gyro_input, calib::GyroInput::Calibrated { .. }));
    assert_eq!(meta.train.len(), 1);
    assert_eq!(meta.train[0].sha256.len(), 64);
    assert_eq!(meta.validation.len(), 1, "the default split validates on what follows the training span");

    let calibrators = Calibrators::load(dir.path()).expect("load both");
    let sets = CalibratorSets::nn_only(calibrators);
    let report = pipeline::evaluate_all(vec![seq], &sets, &EvalOptions::default(), &Silent, &mut |_| ()).expect("evaluate");
    let e = &report.sequences[0];
    assert!(e.signals.gyro.nn.is_some() && e.signals.acc.nn.is_some());
    assert!(e.position.ate_60s.get(Variant::Nn, Variant::Nn).is_some());

    // Without the gyroscope network it was trained with, the accelerometer network refuses.
    std::fs::remove_dir_all(dir.path().join("gyro")).expect("remove");
    let err = Calibrators::load(dir.path()).expect_err("acc without its gyro").to_string();
    assert!(err.contains("no gyroscope calibrator"), "{err}");
}

#[test]
fn bundled_weights_calibrate_the_held_out_recording() {
    let Some(path) = driftlab_tests::euroc_sequence("V1_01_easy") else { return };
    let calibrators = Calibrators::pretrained().expect("bundled weights");
    for c in [&calibrators.gyro, &calibrators.acc].into_iter().flatten() {
        let meta = c.meta().expect("native");
        assert!(meta.train.iter().chain(&meta.validation).all(|s| s.sequence != "V1_01_easy"), "never trained on the test sequence");
    }
    let seq = load_sequence(&path, &LoadOptions::default()).expect("load");
    let mut prepared = Prepared::new(&seq).expect("prepare");
    calibrators.apply(&mut prepared).expect("apply");
    let e = driftlab_engine::report::evaluate(&seq, &prepared, &EvalOptions { densities: false, ..EvalOptions::default() });
    let (raw, nn) = (e.signals.gyro.raw.as_ref().expect("raw"), e.signals.gyro.nn.as_ref().expect("nn"));
    eprintln!("gyro mean error RAW {:?} NN {:?}", raw.mean, nn.mean);
    let aoe = &e.orientation.aoe_deg;
    eprintln!("AOE RAW {:?} NN {:?}; AVE RAW {:?} NN {:?}", aoe.raw, aoe.nn, e.velocity.ave.raw, e.velocity.ave.nn);
    // Guards of what the committed weights do (README: the figures, from assets/calib/train.sh):
    // over 90 % of the bias removed on every axis; AOE 6.1°, above the earlier 3° goal, which a
    // checkpoint chosen on the test sequence had met.
    assert!(aoe.nn.expect("nn") < 8.0, "gyro NN AOE under 8°");
    for (axis, need) in [(0, 0.9), (1, 0.9), (2, 0.9)] {
        let removed = 1.0 - nn.mean[axis].abs() / raw.mean[axis].abs();
        assert!(removed > need, "gyro NN removes {:.0} % of the bias on axis {axis}", 100.0 * removed);
    }
    let (raw, nn) = (e.signals.acc.raw.as_ref().expect("raw"), e.signals.acc.nn.as_ref().expect("nn"));
    for axis in 0..3 {
        assert!(nn.var[axis] < 0.5 * raw.var[axis], "acc NN halves the error variance on axis {axis}");
    }
    assert!(e.velocity.ave.nn.expect("nn") < e.velocity.ave.raw.expect("raw"), "acc NN below RAW's AVE");
}

/// NN on data a bundled network saw is marked in-sample: V1_02_medium trained both networks,
/// MH_01_easy trained the accelerometer network and validated the gyroscope network; the test
/// sequence V1_01_easy is neither.
#[test]
fn bundled_networks_mark_their_own_data_in_sample() {
    use driftlab_engine::provenance::InSample;
    let Some(dir) = driftlab_tests::euroc_dir() else { return };
    let calibrators = Calibrators::pretrained().expect("bundled weights");
    let mut sequences = Vec::new();
    for name in ["V1_02_medium", "MH_01_easy", "V1_01_easy"] {
        sequences.push(load_sequence(&dir.join(name), &LoadOptions::default()).expect("load"));
    }
    let sets = CalibratorSets::nn_only(calibrators);
    let report =
        pipeline::evaluate_all(sequences, &sets, &EvalOptions { densities: false, ..EvalOptions::default() }, &Silent, &mut |_| ())
            .expect("evaluates");
    let marks: Vec<_> = report.sequences.iter().map(|e| (e.name.as_str(), e.nn_in_sample.gyro, e.nn_in_sample.acc)).collect();
    assert_eq!(
        marks,
        [
            ("V1_02_medium", Some(InSample::Train), Some(InSample::Train)),
            ("MH_01_easy", Some(InSample::Validation), Some(InSample::Train)),
            ("V1_01_easy", None, None)
        ]
    );
    let json = serde_json::to_value(&report).expect("serialises");
    assert_eq!(json["sequences"][1]["nn_in_sample"]["gyro"], "validation");
    assert!(json["sequences"][2]["nn_in_sample"]["acc"].is_null());
    let tables = driftlab_engine::report::tables(&report);
    assert!(tables.iter().all(|t| t.caption.contains("V1_02_medium (gyro: train, acc: train)")), "every table's footnote");
}

#[test]
fn training_refuses_a_sequence_named_for_both_training_and_validation() {
    let seq = flight(41, 6.0);
    let out = tempfile::tempdir().expect("tmp");
    let config = quick_config(2);
    let err = train(Sensor::Gyro, std::slice::from_ref(&seq), std::slice::from_ref(&seq), None, &config, out.path(), 1, &Quiet)
        .expect_err("refused");
    assert!(err.to_string().contains("both training and validation"), "{err}");
}

#[test]
fn bundled_synthetic_weights_calibrate_the_built_in_flights() {
    let calibrators = Calibrators::pretrained_synthetic().expect("bundled weights for the synthetic flights");
    let defaults = SyntheticConfig::default_set();
    for c in [&calibrators.gyro, &calibrators.acc].into_iter().flatten() {
        let meta = c.meta().expect("native");
        assert!(
            meta.train.iter().chain(&meta.validation).all(|s| defaults.iter().all(|d| d.name != s.sequence)),
            "never trained on the built-in flights"
        );
    }
    let (mut ave_raw, mut ave_nn) = (0.0, 0.0);
    for config in &defaults {
        let seq = generate(config);
        let mut prepared = Prepared::new(&seq).expect("prepare");
        calibrators.apply(&mut prepared).expect("apply");
        let e = driftlab_engine::report::evaluate(&seq, &prepared, &EvalOptions { densities: false, ..EvalOptions::default() });
        let (raw, nn) = (e.signals.gyro.raw.as_ref().expect("raw"), e.signals.gyro.nn.as_ref().expect("nn"));
        let bias_raw: f64 = raw.mean.iter().map(|x| x.abs()).sum();
        let bias_nn: f64 = nn.mean.iter().map(|x| x.abs()).sum();
        let aoe = &e.orientation.aoe_deg;
        eprintln!("{}: gyro bias RAW {bias_raw:.4} NN {bias_nn:.4} rad/s; AOE RAW {:?} NN {:?}", seq.name, aoe.raw, aoe.nn);
        // Regression guards well inside what the committed weights do (README: the figures).
        assert!(bias_nn < 0.2 * bias_raw, "{}: the unit's gyro bias is learned: {bias_nn} of {bias_raw}", seq.name);
        assert!(aoe.nn.expect("nn") < 0.25 * aoe.raw.expect("raw"), "{}: gyro NN must cut the orientation drift", seq.name);
        let ate = &e.position.ate_60s;
        let (ate_nn, ate_raw) = (ate.get(Variant::Nn, Variant::Nn).expect("nn"), ate.get(Variant::Raw, Variant::Raw).expect("raw"));
        assert!(ate_nn < ate_raw, "{}: NN/NN ATE {ate_nn} must beat RAW/RAW {ate_raw}", seq.name);
        ave_raw += e.velocity.ave.raw.expect("raw");
        ave_nn += e.velocity.ave.nn.expect("nn");
    }
    // The per-flight part of the accelerometer bias is as large as the unit's: on average only.
    assert!(ave_nn < 0.8 * ave_raw, "acc NN must lower the velocity drift over the flights: AVE {ave_nn} against {ave_raw}");
}

#[test]
fn the_window_trains_a_gyroscope_calibrator_with_a_live_loss_curve() {
    use driftlab_gui::model::calibrators::evaluate_sequence;
    use driftlab_gui::model::calibrators::{default_backend, NoCalibrators, TrainRequest};
    use driftlab_gui::platform::jobs::Job;

    let backend = default_backend();
    assert_eq!(backend.status(), Ok(()), "this build has the calibrators");
    assert_eq!(backend.loaded().len(), 4, "the pretrained gyroscope and accelerometer networks, for recordings and for synthetic flights");

    // A synthetic flight gets the networks of the simulated IMU; the same data as a recording of
    // EuRoC's ADIS16448, EuRoC's; as a recording of an unnamed IMU, none, with the reason.
    let flown = flight(33, 10.0);
    let as_euroc = Sequence { synthetic: None, imu_model: Some("VI-Sensor IMU (ADIS16448)".into()), ..flown.clone() };
    let prepare = |seq: &Sequence| evaluate_sequence(seq.clone(), &*backend).prepared.expect("aligns");
    let nn = |seq: &Sequence| prepare(seq).gyro.nn.expect("NN filled");
    assert_ne!(nn(&flown), nn(&as_euroc), "synthetic flights and recordings are calibrated by different networks");
    let unknown = prepare(&Sequence { synthetic: None, imu_model: None, ..flown.clone() });
    assert!(unknown.gyro.nn.is_none() && unknown.acc.nn.is_none());
    let why = unknown.why_missing(Sensor::Gyro, Variant::Nn).expect("a reason");
    assert!(why.contains("imu0/sensor.yaml"), "{why}");

    let seq = flight(31, 40.0);
    let name = seq.name.clone();
    let data = std::sync::Arc::new(evaluate_sequence(seq, &NoCalibrators));
    let request = TrainRequest { sensor: Sensor::Gyro, sequences: vec![name], epochs: 3, learning_rate: 0.01 };
    let worker = backend.clone();
    let mut job = Job::start("training", None, move |obs| worker.train(&[data], &request, obs));
    let info = job.wait(std::time::Duration::from_secs(300)).expect("finishes").expect("trains");
    assert_eq!(info.sensor, Sensor::Gyro);
    assert_eq!(job.progress().curve.len(), 3, "one loss point per epoch");
    let loaded = backend.loaded();
    assert_eq!(loaded.len(), 1, "the new gyroscope replaces both: the old accelerometer read the old gyroscope");
    assert!(loaded[0].details.iter().any(|(k, v)| k == "epochs (best)" && v.starts_with("3 ")), "{:?}", loaded[0].details);

    // The trained network now fills NN.
    let seq = flight(32, 10.0);
    let prepared = evaluate_sequence(seq.clone(), &*backend).prepared.expect("aligns");
    assert!(prepared.gyro.nn.is_some() && prepared.acc.nn.is_none());

    // The accelerometer network trains on the gyroscope network's output, saved beside it.
    let acc = TrainRequest { sensor: Sensor::Acc, sequences: vec![seq.name.clone()], epochs: 2, learning_rate: 0.01 };
    let data = std::sync::Arc::new(evaluate_sequence(seq.clone(), &NoCalibrators));
    let worker = backend.clone();
    let mut job = Job::start("training", None, move |obs| worker.train(&[data], &acc, obs));
    let info = job.wait(std::time::Duration::from_secs(300)).expect("finishes").expect("trains");
    assert_eq!(info.sensor, Sensor::Acc);
    assert_eq!(backend.loaded().len(), 2, "the gyroscope network and the accelerometer network that reads it");
    let prepared = evaluate_sequence(seq.clone(), &*backend).prepared.expect("aligns");
    assert!(prepared.gyro.nn.is_some() && prepared.acc.nn.is_some());
}

#[test]
fn the_window_trains_an_accelerometer_calibrator_on_the_bundled_gyroscope() {
    use driftlab_gui::model::calibrators::evaluate_sequence;
    use driftlab_gui::model::calibrators::{default_backend, NoCalibrators, TrainRequest};
    use driftlab_gui::platform::jobs::Job;

    let backend = default_backend();
    let bundled_gyro =
        Calibrators::pretrained_synthetic().expect("bundled").gyro.expect("a gyroscope network").weights_sha256().to_string();
    let seq = flight(34, 12.0);
    let data = std::sync::Arc::new(evaluate_sequence(seq.clone(), &NoCalibrators));
    let request = TrainRequest { sensor: Sensor::Acc, sequences: vec![seq.name.clone()], epochs: 2, learning_rate: 0.01 };
    let worker = backend.clone();
    let mut job = Job::start("training", None, move |obs| worker.train(&[data], &request, obs));
    let info = job.wait(std::time::Duration::from_secs(300)).expect("finishes").expect("trains");
    assert_eq!(info.sensor, Sensor::Acc);
    let loaded = backend.loaded();
    assert_eq!(loaded.len(), 2, "the synthetic flights' gyroscope network and the new accelerometer network");
    let sha = |i: &driftlab_gui::model::calibrators::CalibratorInfo| {
        i.details.iter().find(|(k, _)| k == "weights sha256").map(|(_, v)| v.clone())
    };
    let gyro = loaded.iter().find(|i| i.sensor == Sensor::Gyro).expect("the gyroscope network stays");
    assert!(
        bundled_gyro.starts_with(&sha(gyro).expect("a sha")),
        "the bundled gyroscope network of the synthetic flights, saved as it was"
    );
    let prepared = evaluate_sequence(seq.clone(), &*backend).prepared.expect("aligns");
    assert!(prepared.gyro.nn.is_some() && prepared.acc.nn.is_some());
}

/// A helper that dies during training, by a crash (SIGSEGV) or as the out-of-memory killer ends
/// a process (SIGKILL), is an error that says so; the checkpoint it wrote stays.
#[test]
fn a_helper_that_dies_mid_training_is_a_clear_error_and_keeps_its_checkpoint() {
    let real = helper::locate().expect("the helper is built (cargo build -p driftlab-torch)");
    let seq = flight(51, 20.0);
    for (signal, says) in [("SEGV", "crashed (SIGSEGV)"), ("KILL", "SIGKILL: out of memory?")] {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("gyro");
        // The real helper, killed by `signal` once it has written its first checkpoint; then the
        // wrapper itself dies by the same signal, as the helper would have.
        let script = dir.path().join("dying-helper");
        std::fs::write(
            &script,
            format!(
                "#!/bin/sh\n\"{}\" \"$@\" &\npid=$!\nwhile [ ! -f \"{}/model.json\" ]; do sleep 0.05; done\nkill -{signal} $pid\nwait $pid\nkill -{signal} $$\n",
                real.display(),
                out.display()
            ),
        )
        .expect("script");
        std::process::Command::new("chmod").arg("+x").arg(&script).status().expect("chmod");
        let config = TrainConfig { epochs: 100_000, window: 1024, validate_every: 1, train_span_s: 15.0, ..TrainConfig::default() };
        let data = tempfile::tempdir().expect("tempdir");
        let request = TrainRequest {
            sensor: Sensor::Gyro,
            architecture: Architecture::gyro(),
            config,
            train: driftlab_gui::platform::training::write_for_helper(&[&seq], data.path()).expect("writes"),
            validation: Vec::new(),
            gyro: None,
            out: out.clone(),
            threads: Some(1),
        };
        let err = helper::train_with(&script, &request, &Quiet).expect_err("the helper died").to_string();
        assert!(err.contains(says), "{signal}: {err}");
        calib::SensorCalibrator::load(&out, Sensor::Gyro).expect("the checkpoint written before the crash loads");
    }
}

/// `driftlab train` without the helper says what is missing and how to get it.
#[test]
fn training_without_the_helper_says_how_to_get_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let request = TrainRequest {
        sensor: Sensor::Gyro,
        architecture: Architecture::gyro(),
        config: quick_config(1),
        train: Vec::new(),
        validation: Vec::new(),
        gyro: None,
        out: dir.path().join("gyro"),
        threads: Some(1),
    };
    let err = helper::train_with(&dir.path().join("driftlab-torch"), &request, &Quiet).expect_err("no such program").to_string();
    assert!(err.contains("could not start") && err.contains("driftlab-torch"), "{err}");
    let located = helper::locate().expect("found beside the test binaries");
    assert!(located.ends_with("driftlab-torch"), "{}", located.display());
}

/// A synthetic flight with a known affine error on both sensors, a constant bias and white noise.
fn affine_flight(seed: u64, motion: f64) -> (Sequence, SensorErrors, SensorErrors) {
    let acc = SensorErrors {
        scale: [0.02, -0.015, 0.01],
        misalignment: [[0.0, 0.01, -0.008], [0.006, 0.0, 0.012], [-0.01, 0.007, 0.0]],
        bias: [0.08, -0.12, 0.05],
        bias_random_walk: 0.0,
        noise_density: 2.0e-3,
    };
    let config = SyntheticConfig { duration_s: 120.0, motion, gyro: GYRO, acc, ..SyntheticConfig::adis16448(seed) };
    (generate(&config), GYRO, acc)
}

#[test]
fn affine_fit_recovers_a_known_affine_error_to_the_noise_level() {
    use driftlab_engine::calib::static_fit::{self, StaticKind};
    let (seq, gyro, acc) = affine_flight(21, 1.0);
    let prepared = Prepared::new(&seq).expect("prepare");
    for (sensor, errors) in [(Sensor::Gyro, gyro), (Sensor::Acc, acc)] {
        let meta = static_fit::train(StaticKind::Affine, sensor, std::slice::from_ref(&seq), &[], 1e9).expect("fits");
        let (a, b) = meta.affine();
        let want_a = errors.gain().try_inverse().expect("invertible");
        let want_b = -(want_a * Vec3::from(errors.bias));
        // The noise level: standard errors of least squares of the raw signal on [u, 1], σ √((Σ δu δuᵀ)⁻¹)_jj
        // per entry of the sensor's matrix (and A = G⁻¹ moves with it), its bias through the mean of u.
        let u = prepared.pgt(sensor).expect("PGT");
        let n = u.len() as f64;
        let mean = u.iter().sum::<Vec3>() / n;
        let cov = u.iter().map(|x| (x - mean) * (x - mean).transpose()).sum::<Matrix3<f64>>();
        let sigma = errors.noise_density * seq_rate(&seq).sqrt();
        let inv = cov.try_inverse().expect("excited");
        let se_a = (0..3).map(|j| sigma * inv[(j, j)].sqrt()).fold(0.0, f64::max);
        let se_b = se_a * mean.amax() + sigma / n.sqrt();
        let (da, db) = ((a - want_a).amax(), (b - want_b).amax());
        eprintln!(
            "{sensor:?}: A off by {da:.2e} (standard error {se_a:.2e}), b off by {db:.2e} ({se_b:.2e}); κ {:.3e}",
            meta.fit.condition_number
        );
        assert!(da < 5.0 * se_a, "{sensor:?}: A off by {da:.2e}, 5 standard errors are {:.2e}", 5.0 * se_a);
        assert!(db < 5.0 * se_b, "{sensor:?}: b off by {db:.2e}, 5 standard errors are {:.2e}", 5.0 * se_b);
        assert!(meta.validation.is_empty() && meta.train[0].samples == [0, seq.imu.as_ref().expect("imu").timestamp_ns.len()]);
    }
}

/// The IMU rate of a synthetic flight, Hz.
fn seq_rate(seq: &Sequence) -> f64 {
    seq.synthetic.as_ref().map_or(200.0, |c| c.rate_hz)
}

#[test]
fn a_still_recording_refuses_affine_and_fits_a_bias() {
    use driftlab_engine::calib::static_fit::{self, StaticKind};
    let (still, gyro, _) = affine_flight(22, 0.0);
    for sensor in Sensor::ALL {
        let err = static_fit::train(StaticKind::Affine, sensor, std::slice::from_ref(&still), &[], 1e9).expect_err("refused").to_string();
        assert!(err.contains("refused") && err.contains("Condition number") && err.contains("Fit `bias` instead"), "{sensor:?}: {err}");
    }
    let meta = static_fit::train(StaticKind::Bias, Sensor::Gyro, std::slice::from_ref(&still), &[], 1e9).expect("a bias fits");
    // Still, the raw angular rate is the bias and noise alone: the fit is minus the bias.
    for k in 0..3 {
        assert!((meta.offset[k] + gyro.bias[k]).abs() < 1e-4, "axis {k}: {} against {}", meta.offset[k], -gyro.bias[k]);
    }
}

#[test]
fn static_calibrators_are_marked_in_sample_and_serve_nn_like_a_network() {
    use driftlab_engine::calib::static_fit::{self, StaticKind};
    use driftlab_engine::calib::SensorCalibrator;
    use driftlab_engine::provenance::InSample;
    let (seen, _, _) = affine_flight(23, 1.0);
    let (unseen, _, _) = affine_flight(24, 1.0);
    let dir = tempfile::tempdir().expect("tempdir");
    for (sensor, kind) in [(Sensor::Gyro, StaticKind::Affine), (Sensor::Acc, StaticKind::Bias)] {
        // The default split: the first 90 s of the 120 s flight train, the rest validates.
        let meta = static_fit::train(kind, sensor, std::slice::from_ref(&seen), &[], 90.0).expect("fits");
        assert_eq!(meta.validation.len(), 1);
        let sub = dir.path().join(sensor.key());
        SensorCalibrator::fitted(sub.clone(), meta).expect("fitted").save(&sub).expect("saved");
    }
    let calibrators = Calibrators::load(dir.path()).expect("a static folder loads like a network's");
    assert_eq!(calibrators.gyro.as_ref().map(|c| c.kind().key()), Some("affine"));
    let mut sequences = Vec::new();
    let sets = CalibratorSets::given(vec![("static".into(), calibrators)], None);
    let report = pipeline::evaluate_all(vec![seen.clone(), unseen.clone()], &sets, &EvalOptions::default(), &Silent, &mut |_| ())
        .expect("evaluates");
    for e in &report.sequences {
        let c = &e.calibrated["static"];
        let want = (e.name == seen.name).then_some(InSample::Train);
        assert_eq!(c.in_sample.gyro, want, "{}", e.name);
        assert_eq!(c.in_sample.acc, want, "{}", e.name);
        assert_eq!(e.nn_in_sample, c.in_sample, "NN is this calibrator, marked the same");
        assert_eq!(e.orientation.aoe_deg.nn, Some(c.aoe_deg.as_ref().expect("aoe").central()));
        sequences.push(e.name.clone());
    }
    assert_eq!(sequences, [seen.name, unseen.name]);
    // Held out, the static fit removes what the raw signal carries.
    let held = &report.sequences[1];
    assert!(held.orientation.aoe_deg.nn.expect("nn") < 0.2 * held.orientation.aoe_deg.raw.expect("raw"));
}

#[test]
fn an_ensemble_of_seeds_reports_each_seed_as_its_own_run_would() {
    use driftlab_engine::calib::SensorCalibrator;
    use driftlab_engine::report::Metric;
    let flights: Vec<Sequence> = (0..2).map(|k| flight(31 + k, 40.0)).collect();
    let dir = tempfile::tempdir().expect("tempdir");
    let ensemble = dir.path().join("ensemble");
    for seed in [3, 4] {
        let config = TrainConfig { seed, ..quick_config(30) };
        let gyro_dir = ensemble.join("gyro").join(format!("seed{seed}"));
        train(Sensor::Gyro, &flights, &[], None, &config, &gyro_dir, 1, &Quiet).expect("gyro");
        // Accelerometer seed k reads gyroscope seed k.
        train(Sensor::Acc, &flights, &[], Some(&gyro_dir), &config, &ensemble.join("acc").join(format!("seed{seed}")), 1, &Quiet)
            .expect("acc");
        let single = dir.path().join(format!("single{seed}"));
        for sensor in Sensor::ALL {
            let member = ensemble.join(sensor.key()).join(format!("seed{seed}"));
            SensorCalibrator::load(&member, sensor).expect("member").save(&single.join(sensor.key())).expect("copied");
        }
    }
    let all = Calibrators::load(&ensemble).expect("an ensemble folder loads");
    assert_eq!(all.seeds(), [3, 4]);
    let singles: Vec<Calibrators> = [3, 4].map(|s| Calibrators::load(&dir.path().join(format!("single{s}"))).expect("single")).into();
    let test = flight(40, 60.0);
    // The ensemble fills NN; each seed alone is compared beside it.
    let named = singles.into_iter().enumerate().map(|(k, c)| (format!("seed{}", k + 3), c));
    let sets = CalibratorSets::given(std::iter::once(("ensemble".to_string(), all)).chain(named).collect(), None);
    let report = pipeline::evaluate_all(vec![test], &sets, &EvalOptions::default(), &Silent, &mut |_| ()).expect("evaluates");
    let e = &report.sequences[0];
    let ens = &e.calibrated["ensemble"];
    type Pick = dyn Fn(&driftlab_engine::report::CalibratedReport) -> Option<Metric>;
    let one = |name: &str, f: &Pick| match f(&e.calibrated[name]) {
        Some(Metric::One(x)) => x,
        other => panic!("{name}: {other:?}"),
    };
    let metrics: [(&str, &Pick); 4] = [
        ("aoe", &|c| c.aoe_deg.clone()),
        ("ave", &|c| c.ave.clone()),
        ("ate", &|c| c.ate_60s.clone()),
        ("gyro mean z", &|c| c.gyro.as_ref().map(|g| g.mean[2].clone())),
    ];
    for (what, f) in metrics {
        let Some(Metric::Seeds(spread)) = f(ens) else { panic!("{what}: an ensemble carries its spread") };
        assert_eq!(spread.per_seed, [one("seed3", f), one("seed4", f)], "{what}: each seed as its own run");
        assert_eq!(spread.min, spread.per_seed.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(spread.max, spread.per_seed.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        assert_eq!(spread.median, (spread.per_seed[0] + spread.per_seed[1]) / 2.0);
    }
    // NN is the ensemble's mean output.
    assert_eq!(
        e.orientation.aoe_deg.nn,
        ens.aoe_deg.as_ref().map(|m| match m {
            Metric::Seeds(s) => s.ensemble,
            Metric::One(x) => *x,
        })
    );
}
