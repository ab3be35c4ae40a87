//! The synthetic generator as an oracle: PGT reproduces its ground truth, PB recovers its known
//! biases exactly, and known constant errors give the drift figures computed by hand.

use driftlab_engine::dataset::synthetic::{generate, SensorErrors, SyntheticConfig};
use driftlab_engine::kinematics;
use driftlab_engine::report::{evaluate, EvalOptions};
use driftlab_engine::{Prepared, Sensor, Variant, Vec3};

fn ideal(seed: u64, duration_s: f64) -> SyntheticConfig {
    SyntheticConfig { duration_s, gyro: SensorErrors::IDEAL, acc: SensorErrors::IDEAL, ..SyntheticConfig::adis16448(seed) }
}

#[test]
fn same_seed_same_flight_other_seed_other_flight() {
    let a = generate(&SyntheticConfig { duration_s: 5.0, ..SyntheticConfig::adis16448(7) });
    let b = generate(&SyntheticConfig { duration_s: 5.0, ..SyntheticConfig::adis16448(7) });
    let c = generate(&SyntheticConfig { duration_s: 5.0, ..SyntheticConfig::adis16448(8) });
    let (ia, ib, ic) = (a.imu.expect("imu"), b.imu.expect("imu"), c.imu.expect("imu"));
    assert_eq!(ia.gyro_rad_s, ib.gyro_rad_s);
    assert_eq!(ia.acc_m_s2, ib.acc_m_s2);
    assert_eq!(
        a.ground_truth.as_ref().expect("ground truth").position_in_world,
        b.ground_truth.as_ref().expect("ground truth").position_in_world
    );
    assert_ne!(ia.gyro_rad_s, ic.gyro_rad_s);
}

#[test]
fn flights_are_mav_like() {
    let seq = generate(&SyntheticConfig::adis16448(3));
    let gt = seq.ground_truth.as_ref().expect("ground truth");
    let speed = gt.velocity_in_world.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let (lo, hi) = gt.position_in_world.iter().fold((Vec3::repeat(f64::MAX), Vec3::repeat(f64::MIN)), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    assert!(speed > 0.5 && speed < 4.0, "peak speed {speed} m/s");
    assert!((hi - lo).x < 8.0 && (hi - lo).y < 8.0 && lo.z > 0.0, "room {lo} .. {hi}");
    assert_eq!(gt.timestamp_ns.len(), 24_000);
}

#[test]
fn integrating_pgt_reproduces_the_ground_truth() {
    let seq = generate(&SyntheticConfig::adis16448(1));
    let p = Prepared::new(&seq).expect("aligns");
    let a = &p.aligned;
    let truth = p.truth().expect("ground truth");
    let orientation = kinematics::integrate_orientation(
        truth.world_from_imu[0],
        &kinematics::increments(p.pgt(driftlab_engine::Sensor::Gyro).expect("PGT"), &a.dt_s),
    );
    let worst_deg = driftlab_engine::metrics::orientation_error_deg(&truth.world_from_imu, &orientation).into_iter().fold(0.0, f64::max);
    assert!(worst_deg < 1e-8, "orientation from PGT drifts {worst_deg}°");
    let velocity = kinematics::integrate_velocity(
        truth.velocity_in_world[0],
        &truth.world_from_imu,
        p.pgt(driftlab_engine::Sensor::Acc).expect("PGT"),
        &a.dt_s,
    );
    let worst_v = velocity.iter().zip(&truth.velocity_in_world).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(worst_v < 1e-9, "velocity from PGT drifts {worst_v} m/s");
    // Position: the motion model's trapezoid against the analytic path, O(Δt²).
    let e = evaluate(&seq, &p, &EvalOptions::default());
    let ate = *e.position.ate_60s.get(Variant::Pgt, Variant::Pgt).expect("computed");
    assert!(ate < 1e-3, "PGT/PGT ATE {ate} m");
}

#[test]
fn pb_recovers_known_biases_exactly() {
    // Random-walk biases, no scale, misalignment or noise: PB must equal PGT to rounding.
    let mut config = ideal(2, 30.0);
    config.gyro.bias = [0.01, 0.03, -0.07];
    config.gyro.bias_random_walk = 1e-3;
    config.acc.bias = [0.2, -0.1, 0.05];
    config.acc.bias_random_walk = 1e-2;
    let seq = generate(&config);
    let p = Prepared::new(&seq).expect("aligns");
    for sensor in Sensor::ALL {
        let s = p.sensor(sensor);
        let pb = s.pb.as_ref().expect("PB available");
        let worst = pb.iter().zip(p.pgt(sensor).expect("PGT")).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{sensor:?}: PB differs from PGT by {worst}");
    }
    let e = evaluate(&seq, &p, &EvalOptions::default());
    let true_gyro_bias = driftlab_engine::metrics::mean_vector(&p.aligned.gyro_bias.as_ref().expect("biases")[..p.aligned.len() - 1]);
    let raw = e.signals.gyro.raw.expect("raw");
    for (mean, bias) in raw.mean.iter().zip(true_gyro_bias) {
        assert!((mean - bias).abs() < 1e-9, "RAW − PGT mean is the bias");
    }
    assert!(e.orientation.aoe_deg.pb.expect("pb") < 1e-6);
    assert!(e.velocity.ave.pb.expect("pb") < 1e-8);
}

#[test]
fn constant_errors_give_the_drift_figures_computed_by_hand() {
    // Hovering without rotation, a constant gyro bias b_w and accelerometer bias b_a: the
    // orientation error grows as |b_w| t, the velocity error as b_a t, position as ½ b_a t².
    let b_w = Vec3::new(0.0, 0.01, 0.02); // |b_w| · 70 s stays below π: angles wrap there
    let b_a = Vec3::new(0.1, -0.05, 0.02);
    let mut config = ideal(4, 70.0);
    config.motion = 0.0;
    config.gyro.bias = b_w.into();
    config.acc.bias = b_a.into();
    let seq = generate(&config);
    let p = Prepared::new(&seq).expect("aligns");
    let e = evaluate(&seq, &p, &EvalOptions::default());
    let t: Vec<f64> = p.aligned.time_s.clone();
    let rms = |f: &dyn Fn(f64) -> f64, ts: &[f64]| (ts.iter().map(|&t| f(t).powi(2)).sum::<f64>() / ts.len() as f64).sqrt();

    let aoe = e.orientation.aoe_deg.raw.expect("raw");
    let want = rms(&|t| b_w.norm() * t, &t).to_degrees();
    assert!((aoe - want).abs() < 1e-6 * want, "AOE {aoe} vs {want}");
    let roe_10 = e.orientation.roe_deg.raw.as_ref().expect("raw")["10"].expect("fits");
    assert!((roe_10 - (b_w.norm() * 10.0).to_degrees()).abs() < 1e-6, "ROE(10 s) {roe_10}");

    let ave = e.velocity.ave.raw.expect("raw");
    let want = rms(&|t| b_a.norm() * t, &t);
    assert!((ave - want).abs() < 1e-9 * want.max(1.0), "AVE {ave} vs {want}");
    let rve_20 = e.velocity.rve.raw.as_ref().expect("raw")["20"].expect("fits");
    assert!((rve_20 - b_a.norm() * 20.0).abs() < 1e-9, "RVE(20 s) {rve_20}");

    // RAW acceleration with PGT angular rate: p̂ − p = ½ b_a t² (the model is exact for constant acceleration).
    let ate = *e.position.ate_60s.get(Variant::Raw, Variant::Pgt).expect("computed");
    let span: Vec<f64> = t.iter().copied().filter(|&t| t <= 60.0 + 1e-9).collect();
    let want = rms(&|t| 0.5 * b_a.norm() * t * t, &span);
    assert!((ate - want).abs() < 1e-6 * want, "ATE {ate} vs {want}");
    let rte = e.position.rte.values["raw/pgt"].as_ref().expect("computed")["10"].expect("fits");
    let want = rms(&|t| 0.5 * b_a.norm() * (t % 10.0).powi(2), &t);
    assert!((rte - want).abs() < 1e-3 * want, "RTE(10 s) {rte} vs {want}");
}

#[test]
fn nn_is_absent_and_said_so_until_a_calibrator_fills_it() {
    let seq = generate(&SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(5) });
    let mut p = Prepared::new(&seq).expect("aligns");
    let e = evaluate(&seq, &p, &EvalOptions::default());
    assert_eq!(e.signals.gyro.nn, None);
    assert_eq!(e.signals.gyro.missing.get(&Variant::Nn).map(String::as_str), Some(driftlab_engine::signals::NO_CALIBRATOR));
    assert_eq!(e.position.ate_60s.values.get("nn/pgt"), Some(&None));
    // A "calibrator" that knows the truth gives PGT-quality figures in the NN slot.
    let pgt = p.pgt(driftlab_engine::Sensor::Gyro).expect("PGT").to_vec();
    p.set_nn(Sensor::Gyro, pgt).expect("right length");
    assert!(p.set_nn(Sensor::Acc, vec![Vec3::zeros(); 3]).is_err(), "wrong length is refused");
    let e = evaluate(&seq, &p, &EvalOptions::default());
    assert!(e.orientation.aoe_deg.nn.expect("nn") < 1e-8);
    assert!(e.position.ate_60s.get(Variant::Pgt, Variant::Nn).is_some());
    assert!(e.position.ate_60s.get(Variant::Nn, Variant::Nn).is_none(), "acc NN still absent");
}

#[test]
fn the_true_error_model_inverts_exactly() {
    // Scale, misalignment and drifting bias but no white noise: C (ũ − b) is the truth.
    let mut config = SyntheticConfig { duration_s: 20.0, ..SyntheticConfig::adis16448(6) };
    config.gyro.noise_density = 0.0;
    config.acc.noise_density = 0.0;
    let seq = generate(&config);
    let p = Prepared::new(&seq).expect("aligns");
    let a = &p.aligned;
    for (sensor, errors, raw, bias) in [
        (Sensor::Gyro, &config.gyro, &a.gyro_raw, a.gyro_bias.as_ref().expect("bias")),
        (Sensor::Acc, &config.acc, &a.acc_raw, a.acc_bias.as_ref().expect("bias")),
    ] {
        let pgt = p.pgt(sensor).expect("PGT");
        let worst = pgt.iter().enumerate().map(|(k, u)| (errors.correct(&raw[k], &bias[k]) - u).norm()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{sensor:?}: inverted model off by {worst}");
        // And the raw error is what the model says: (S + N − I) u + b.
        let k = 1234;
        let want = (errors.gain() - nalgebra::Matrix3::identity()) * pgt[k] + bias[k];
        assert!((raw[k] - pgt[k] - want).norm() < 1e-9);
    }
}
