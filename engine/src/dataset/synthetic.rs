//! Synthetic MAV flights with exact ground truth and the sensor error model of METHOD.md §1:
//! `ũ = (S + N) u + b + n`, scale `S`, misalignment `N`, a random-walk bias `b`, white noise `n`.
//!
//! The true signals are the pseudo ground truth of the sampled states (METHOD.md §2), so that
//! integrating them reproduces the states exactly, and PB (measurements minus the true bias)
//! differs from the truth only by scale, misalignment and noise.

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::{GroundTruth, GroundTruthKind, Imu, Sequence, Vec3};
use crate::base::motion::{pgt_acc, pgt_gyro, GRAVITY_IN_WORLD};

/// Errors of one sensor (gyroscope in rad/s, accelerometer in m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorErrors {
    /// Scale-factor error per axis: the diagonal of `S − I`.
    pub scale: [f64; 3],
    /// Axis misalignment `N`, row-major; the diagonal is ignored (zero by definition).
    pub misalignment: [[f64; 3]; 3],
    /// Bias at the first sample.
    pub bias: [f64; 3],
    /// Bias random walk (diffusion), units/s per √Hz (EuRoC `*_random_walk`).
    pub bias_random_walk: f64,
    /// White-noise density, units per √Hz (EuRoC `*_noise_density`).
    pub noise_density: f64,
}

impl SensorErrors {
    /// A perfect sensor.
    pub const IDEAL: SensorErrors =
        SensorErrors { scale: [0.0; 3], misalignment: [[0.0; 3]; 3], bias: [0.0; 3], bias_random_walk: 0.0, noise_density: 0.0 };

    /// `S + N`: the matrix applied to the true signal.
    pub fn gain(&self) -> Matrix3<f64> {
        let mut m = Matrix3::identity();
        for r in 0..3 {
            for c in 0..3 {
                m[(r, c)] += if r == c { self.scale[r] } else { self.misalignment[r][c] };
            }
        }
        m
    }

    /// The inverted model `u = C (ũ − b)` with `C = (S + N)⁻¹`: what a perfect calibrator
    /// computes from a measurement and the bias at its time.
    pub fn correct(&self, measured: &Vec3, bias: &Vec3) -> Vec3 {
        self.gain().try_inverse().unwrap_or_else(Matrix3::identity) * (measured - bias)
    }
}

/// Most samples one synthetic flight may have: 2²³ (8.4 million, 11.6 hours at 200 Hz).
/// Generating, evaluating and recording hold every sample several times over, so a flight's
/// memory grows with its length; [`SyntheticConfig::check`] refuses longer ones before anything
/// is allocated for them.
pub const MAX_SAMPLES: u64 = 1 << 23;

/// Everything that defines a synthetic sequence; the same config gives the same sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SyntheticConfig {
    /// Sequence name.
    pub name: String,
    /// Seed of the trajectory and of the noise and bias realisations.
    pub seed: u64,
    /// Length, s.
    pub duration_s: f64,
    /// IMU and ground-truth rate, Hz.
    pub rate_hz: f64,
    /// Amplitude of the motion: 1 is a lively flight in a 5 m × 4 m room, 0 hovers in place.
    pub motion: f64,
    /// Gyroscope errors, rad/s.
    pub gyro: SensorErrors,
    /// Accelerometer errors, m/s².
    pub acc: SensorErrors,
}

impl SyntheticConfig {
    /// The samples [`generate`] makes of it (at least 3), or `None` where its duration or rate
    /// is not a positive finite number.
    pub fn samples(&self) -> Option<u64> {
        let valid = |x: f64| x.is_finite() && x > 0.0;
        if !(valid(self.duration_s) && valid(self.rate_hz)) {
            return None;
        }
        let n = (self.duration_s * self.rate_hz).round().max(3.0);
        // f64 holds every integer up to 2^53 exactly, far beyond MAX_SAMPLES.
        (n < 9.0e15).then_some(n as u64).or(Some(u64::MAX))
    }

    /// Why it cannot be generated, if so: a duration or rate that is not a positive finite
    /// number, or more than [`MAX_SAMPLES`] samples.
    pub fn check(&self) -> std::result::Result<(), String> {
        let Some(n) = self.samples() else {
            return Err(format!("a flight needs a positive duration and rate, not {} s at {} Hz", self.duration_s, self.rate_hz));
        };
        if n > MAX_SAMPLES {
            return Err(format!(
                "{} s at {} Hz is {} samples, more than the {MAX_SAMPLES} one synthetic flight may have ({:.1} hours at 200 Hz): its memory grows with every sample",
                self.duration_s,
                self.rate_hz,
                if n == u64::MAX { "too many".to_string() } else { n.to_string() },
                MAX_SAMPLES as f64 / 200.0 / 3600.0
            ));
        }
        Ok(())
    }

    /// A 120 s flight of one simulated ADIS16448: EuRoC's noise densities and random walks
    /// (`imu0/sensor.yaml`), per-mille scale and misalignment errors, and a turn-on bias that is
    /// the unit's own plus a per-flight part. The unit's own is the mean of what EuRoC's
    /// estimator reports over its eight sequences with a full state (gyro (−0.0020, 0.0226,
    /// 0.0779) rad/s, acc (−0.019, 0.117, 0.074) m/s²); the per-flight part is drawn from the
    /// seed with their spread (standard deviations (0.4, 2.0, 2.0) mrad/s and (0.01, 0.04,
    /// 0.02) m/s²): like a real unit, flights share most of their bias, which is what lets a
    /// calibrator trained on some flights remove it on others.
    pub fn adis16448(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_b1a5);
        let mut turn_on = |unit: [f64; 3], spread: [f64; 3]| -> [f64; 3] {
            std::array::from_fn(|k| {
                let z: f64 = StandardNormal.sample(&mut rng);
                unit[k] + spread[k] * z
            })
        };
        let gyro_bias = turn_on([-0.0020, 0.0226, 0.0779], [0.0004, 0.0020, 0.0020]);
        let acc_bias = turn_on([-0.019, 0.117, 0.074], [0.01, 0.04, 0.02]);
        SyntheticConfig {
            name: format!("synthetic_{seed:02}"),
            seed,
            duration_s: 120.0,
            rate_hz: 200.0,
            motion: 1.0,
            gyro: SensorErrors {
                scale: [0.004, -0.003, 0.005],
                misalignment: [[0.0, 0.002, -0.001], [-0.0015, 0.0, 0.001], [0.001, -0.002, 0.0]],
                bias: gyro_bias,
                bias_random_walk: 1.9393e-5,
                noise_density: 1.6968e-4,
            },
            acc: SensorErrors {
                scale: [0.006, 0.004, -0.005],
                misalignment: [[0.0, -0.003, 0.002], [0.002, 0.0, -0.001], [0.001, 0.003, 0.0]],
                bias: acc_bias,
                bias_random_walk: 3.0e-3,
                noise_density: 2.0e-3,
            },
        }
    }

    /// The built-in default: five flights of 120 s (seeds 1 to 5).
    pub fn default_set() -> Vec<SyntheticConfig> {
        (1..=5).map(SyntheticConfig::adis16448).collect()
    }
}

/// One axis of the flight: a sum of three sinusoids, faded in from hover.
struct Wave {
    amp: [f64; 3],
    freq_hz: [f64; 3],
    phase: [f64; 3],
}

impl Wave {
    fn random(rng: &mut ChaCha8Rng, amplitude: f64, f_lo: f64, f_hi: f64) -> Wave {
        let mut w = Wave { amp: [0.0; 3], freq_hz: [0.0; 3], phase: [0.0; 3] };
        for k in 0..3 {
            w.amp[k] = amplitude * rng.random_range(0.2..1.0) / (k + 1) as f64;
            w.freq_hz[k] = rng.random_range(f_lo..f_hi) * (k + 1) as f64;
            w.phase[k] = rng.random_range(0.0..TAU);
        }
        w
    }
    /// Value, first and second derivative at `t`.
    fn eval(&self, t: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for k in 0..3 {
            let w = TAU * self.freq_hz[k];
            let (s, c) = (w * t + self.phase[k]).sin_cos();
            out[0] += self.amp[k] * (s - self.phase[k].sin());
            out[1] += self.amp[k] * w * c;
            out[2] -= self.amp[k] * w * w * s;
        }
        out
    }
}

/// Smootherstep from 0 to 1 over `[0, ramp]`, with its two derivatives: the flight starts at rest.
fn envelope(t: f64, ramp: f64) -> [f64; 3] {
    if t >= ramp {
        return [1.0, 0.0, 0.0];
    }
    let x = (t / ramp).max(0.0);
    [
        x * x * x * (10.0 - 15.0 * x + 6.0 * x * x),
        30.0 * x * x * (1.0 - x) * (1.0 - x) / ramp,
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (ramp * ramp),
    ]
}

/// The IMU of every synthetic flight, as `Sequence::imu_model` names it.
pub const SIMULATED_IMU: &str = "simulated ADIS16448 (driftlab synthetic flights)";

/// Generates the sequence `config` describes.
pub fn generate(config: &SyntheticConfig) -> Sequence {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let m = config.motion;
    let axes = [
        Wave::random(&mut rng, 2.0 * m, 0.02, 0.09),
        Wave::random(&mut rng, 1.6 * m, 0.02, 0.09),
        Wave::random(&mut rng, 0.5 * m, 0.03, 0.12),
    ];
    let yaw = Wave::random(&mut rng, 1.2 * m, 0.01, 0.05);
    let wobble = [Wave::random(&mut rng, 0.04 * m, 0.3, 1.2), Wave::random(&mut rng, 0.04 * m, 0.3, 1.2)];
    let centre = Vec3::new(0.0, 0.0, 1.2);
    let n = (config.duration_s * config.rate_hz).round().max(3.0) as usize;
    let dt = 1.0 / config.rate_hz;
    let ramp = 3.0;

    let mut timestamp_ns = Vec::with_capacity(n);
    let mut position = Vec::with_capacity(n);
    let mut velocity = Vec::with_capacity(n);
    let mut rotation = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let e = envelope(t, ramp);
        let mut p = centre;
        let mut v = Vec3::zeros();
        let mut a = Vec3::zeros();
        for (axis, wave) in axes.iter().enumerate() {
            let s = wave.eval(t);
            p[axis] += e[0] * s[0];
            v[axis] += e[1] * s[0] + e[0] * s[1];
            a[axis] += e[2] * s[0] + 2.0 * e[1] * s[1] + e[0] * s[2];
        }
        // A multirotor tilts its thrust axis along the acceleration it needs.
        let thrust = (a - GRAVITY_IN_WORLD).normalize();
        let psi = e[0] * yaw.eval(t)[0];
        let heading = Vec3::new(psi.cos(), psi.sin(), 0.0);
        let y_axis = thrust.cross(&heading).normalize();
        let x_axis = y_axis.cross(&thrust);
        let body = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x_axis, y_axis, thrust]));
        let shake = Vec3::new(e[0] * wobble[0].eval(t)[0], e[0] * wobble[1].eval(t)[0], 0.0);
        timestamp_ns.push((t * 1e9).round() as i64);
        position.push(p);
        velocity.push(v);
        rotation.push(body * Rotation3::new(shake));
    }

    let dts: Vec<f64> = timestamp_ns.windows(2).map(|w| (w[1] - w[0]) as f64 * 1e-9).collect();
    let mut gyro_true = pgt_gyro(&rotation, &dts);
    let mut acc_true = pgt_acc(&rotation, &velocity, &dts);
    gyro_true.push(gyro_true[n - 2]);
    acc_true.push(acc_true[n - 2]);

    let mut noise_rng = ChaCha8Rng::seed_from_u64(config.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(1));
    let (gyro, gyro_bias) = corrupt(&gyro_true, &config.gyro, config.rate_hz, &mut noise_rng);
    let (acc, acc_bias) = corrupt(&acc_true, &config.acc, config.rate_hz, &mut noise_rng);

    Sequence {
        name: config.name.clone(),
        source: format!("synthetic (seed {})", config.seed),
        imu: Some(Imu { timestamp_ns: timestamp_ns.clone(), gyro_rad_s: gyro, acc_m_s2: acc }),
        imu_topic: None,
        ground_truth: Ok(GroundTruth {
            kind: GroundTruthKind::Full,
            source: format!("synthetic (seed {})", config.seed),
            timestamp_ns,
            position_in_world: position,
            world_from_imu: rotation.iter().map(UnitQuaternion::from_rotation_matrix).collect(),
            velocity_in_world: velocity,
            gyro_bias: Some(gyro_bias),
            acc_bias: Some(acc_bias),
        }),
        warnings: Vec::new(),
        synthetic: Some(config.clone()),
        imu_model: Some(SIMULATED_IMU.to_string()),
        imu_serial: None,
        // The simulated unit's densities are continuous-time already, as sensor.yaml's.
        imu_noise: Some(crate::base::SensorYamlNoise {
            gyroscope_noise_density: Some(config.gyro.noise_density),
            gyroscope_random_walk: Some(config.gyro.bias_random_walk),
            accelerometer_noise_density: Some(config.acc.noise_density),
            accelerometer_random_walk: Some(config.acc.bias_random_walk),
        }),
    }
}

/// Applies the error model; returns the measurements and the true bias at each sample.
fn corrupt(truth: &[Vec3], errors: &SensorErrors, rate_hz: f64, rng: &mut ChaCha8Rng) -> (Vec<Vec3>, Vec<Vec3>) {
    let gain = errors.gain();
    let noise_sigma = errors.noise_density * rate_hz.sqrt();
    let walk_sigma = errors.bias_random_walk / rate_hz.sqrt();
    let mut normal = || Vec3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng));
    let mut bias = Vec3::from(errors.bias);
    let mut measured = Vec::with_capacity(truth.len());
    let mut biases = Vec::with_capacity(truth.len());
    for u in truth {
        measured.push(gain * u + bias + noise_sigma * normal());
        biases.push(bias);
        bias += walk_sigma * normal();
    }
    (measured, biases)
}
