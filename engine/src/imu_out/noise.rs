//! The noise model written beside a calibrated recording, for the VIO that reads it: Kalibr's
//! `imu.yaml`, OpenVINS's `kalibr_imu_chain.yaml` and VINS-Mono's `acc_n`, `gyr_n`, `acc_w`,
//! `gyr_w`, with the per-sample variances that fill `sensor_msgs/Imu`'s covariances.
//!
//! Where the numbers come from, best first, and the files say which:
//! 1. the Allan fit of the calibrated signal's error `NN − PGT` (RAW's for a sensor the
//!    calibrator leaves alone), where there is ground truth;
//! 2. the Allan fit of the raw signal over the longest still span, of at least
//!    [`MIN_STILL_S`], where there is none;
//! 3. `imu0/sensor.yaml`'s densities and random walks (the datasheet's), where it gives all four.

use std::fmt::Write as _;

use crate::allan::{self, AllanSignal, NoiseFit};
use crate::base::{Sensor, Variant};
use crate::dataset::Sequence;
use crate::still::{still_spans, StillRule};
use crate::{Prepared, Vec3};

/// The shortest still span whose raw signal gives a noise model: the +½ line is read at
/// τ = 3 s, and τ runs to a tenth of the span.
pub const MIN_STILL_S: f64 = 60.0;

/// White noise and bias random walk per axis (continuous-time, Kalibr's units), and whence.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseModel {
    /// Gyroscope white noise N, rad/s/√Hz, x y z.
    pub gyro_noise_density: [f64; 3],
    /// Gyroscope bias random walk K, rad/s²/√Hz.
    pub gyro_random_walk: [f64; 3],
    /// Accelerometer white noise N, m/s²/√Hz.
    pub acc_noise_density: [f64; 3],
    /// Accelerometer bias random walk K, m/s³/√Hz.
    pub acc_random_walk: [f64; 3],
    /// The IMU's sampling rate, Hz.
    pub rate_hz: f64,
    /// Where the numbers come from, in words.
    pub from: String,
    /// Which values are upper bounds only (no stretch of the line's slope in the curve).
    pub bounds: Vec<String>,
}

impl NoiseModel {
    /// The variance of one sample of white noise at the recording's rate, per axis, gyroscope
    /// ((rad/s)²) then accelerometer ((m/s²)²): `N² · f`, what `sensor_msgs/Imu`'s covariance
    /// diagonals hold.
    pub fn sample_variances(&self) -> ([f64; 3], [f64; 3]) {
        let v = |n: [f64; 3]| n.map(|n| n * n * self.rate_hz);
        (v(self.gyro_noise_density), v(self.acc_noise_density))
    }
}

/// The noise model of `seq` calibrated into `calibrated` (gyroscope, accelerometer: one value per
/// IMU sample, every sample; a sensor the calibrator leaves alone is RAW), by the rule of the
/// module's notes; why there is none, where none applies.
pub fn noise_model(seq: &Sequence, calibrated: (&[Vec3], &[Vec3]), changed: [bool; 2]) -> Result<NoiseModel, String> {
    let imu = seq.imu.as_ref().ok_or("no IMU data")?;
    let rate_hz = 1.0 / crate::dataset::median_dt_s(&imu.timestamp_ns);
    if seq.truth().is_some() {
        let mut p = Prepared::new(seq).map_err(|e| e.to_string())?;
        let (start, m) = (p.aligned.cropped.0, p.aligned.len() - 1);
        for (sensor, values, changed) in [(Sensor::Gyro, calibrated.0, changed[0]), (Sensor::Acc, calibrated.1, changed[1])] {
            if changed {
                p.set_nn(sensor, values[start..start + m].to_vec()).map_err(|e| e.to_string())?;
            }
        }
        let report = allan::of_prepared(&p, AllanSignal::Error);
        let variant = |changed: bool| if changed { Variant::Nn } else { Variant::Raw };
        let fit = |sensor: Sensor, changed: bool| -> Result<NoiseFit, String> {
            let v = variant(changed);
            let curves = report.curves(sensor);
            curves.get(v).map(|c| c.fit.clone()).ok_or_else(|| format!("no {} {} curve", sensor.key(), v.label()))
        };
        let (g, a) = (fit(Sensor::Gyro, changed[0])?, fit(Sensor::Acc, changed[1])?);
        let from = format!(
            "the Allan fit of each sensor's error against ground truth over {:.1} s ({} − PGT for the gyroscope, {} − PGT for the accelerometer; the calibrated signal where the calibrator calibrates that sensor)",
            p.aligned.duration_s(),
            variant(changed[0]).label(),
            variant(changed[1]).label()
        );
        return Ok(model(&g, &a, rate_hz, from));
    }
    let spans = still_spans(imu, &StillRule::default());
    if let Some(span) = spans.iter().filter(|s| s.duration_s() >= MIN_STILL_S).max_by(|a, b| a.duration_s().total_cmp(&b.duration_s())) {
        let report = allan::of_raw(imu, span.start..span.end);
        let fit = |sensor: Sensor| report.curves(sensor).raw.as_ref().map(|c| c.fit.clone()).ok_or("no RAW curve".to_string());
        let from = format!(
            "the Allan fit of the raw signal over its longest still span ({:.1} to {:.1} s; no ground truth)",
            span.start_s, span.end_s
        );
        return Ok(model(&fit(Sensor::Gyro)?, &fit(Sensor::Acc)?, rate_hz, from));
    }
    let still = format!("no ground truth, and no still span of {MIN_STILL_S} s or more");
    let Some(yaml) = &seq.imu_noise else {
        return Err(format!("{still}, and imu0/sensor.yaml gives no noise densities"));
    };
    let (Some(gn), Some(gk), Some(an), Some(ak)) =
        (yaml.gyroscope_noise_density, yaml.gyroscope_random_walk, yaml.accelerometer_noise_density, yaml.accelerometer_random_walk)
    else {
        return Err(format!("{still}, and imu0/sensor.yaml lacks some of the four noise values"));
    };
    Ok(NoiseModel {
        gyro_noise_density: [gn; 3],
        gyro_random_walk: [gk; 3],
        acc_noise_density: [an; 3],
        acc_random_walk: [ak; 3],
        rate_hz,
        from: format!("imu0/sensor.yaml, the datasheet's values ({still})"),
        bounds: Vec::new(),
    })
}

fn model(g: &NoiseFit, a: &NoiseFit, rate_hz: f64, from: String) -> NoiseModel {
    let mut bounds = Vec::new();
    for (name, flags) in [
        ("gyroscope N", g.noise_density_bound),
        ("gyroscope K", g.random_walk_bound),
        ("accelerometer N", a.noise_density_bound),
        ("accelerometer K", a.random_walk_bound),
    ] {
        let axes: Vec<&str> = ["x", "y", "z"].iter().zip(flags).filter(|(_, b)| *b).map(|(a, _)| *a).collect();
        if !axes.is_empty() {
            bounds.push(format!("{name} on {}", axes.join(", ")));
        }
    }
    NoiseModel {
        gyro_noise_density: g.noise_density,
        gyro_random_walk: g.random_walk,
        acc_noise_density: a.noise_density,
        acc_random_walk: a.random_walk,
        rate_hz,
        from,
        bounds,
    }
}

/// The largest of three axes: what a VIO's one number per sensor takes.
fn worst(v: &[f64; 3]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// The comment lines every file opens with: what, from where, in which units.
fn preamble(model: &NoiseModel, what: &str, name: &str, calibrator: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {what} for {name}, calibrated by {calibrator}, written by `driftlab calibrate`.");
    let _ = writeln!(s, "# Values: {}.", model.from);
    let _ = writeln!(s, "# Continuous-time (Kalibr's convention): noise density N = discrete σ · √Δt, random walk K = bias step σ / √Δt; the worst (largest) of the three axes.");
    if !model.bounds.is_empty() {
        let _ = writeln!(s, "# Upper bounds only (no stretch of the line's slope in the curve): {}.", model.bounds.join("; "));
    }
    s
}

/// Kalibr's `imu.yaml` (the keys Kalibr reads), per-axis values in comments.
pub fn kalibr_yaml(model: &NoiseModel, name: &str, calibrator: &str, topic: &str) -> String {
    let mut s = preamble(model, "Kalibr IMU noise model (imu.yaml)", name, calibrator);
    let axes = |v: &[f64; 3]| format!("x, y, z: {:.6e}, {:.6e}, {:.6e}", v[0], v[1], v[2]);
    for (key, v, unit) in [
        ("accelerometer_noise_density", &model.acc_noise_density, "m/s^2/sqrt(Hz)"),
        ("accelerometer_random_walk", &model.acc_random_walk, "m/s^3/sqrt(Hz)"),
        ("gyroscope_noise_density", &model.gyro_noise_density, "rad/s/sqrt(Hz)"),
        ("gyroscope_random_walk", &model.gyro_random_walk, "rad/s^2/sqrt(Hz)"),
    ] {
        let _ = writeln!(s, "{key}: {:.6e}  # [ {unit} ] {}", worst(v), axes(v));
    }
    let _ = writeln!(s, "rostopic: {topic}");
    let _ = writeln!(s, "update_rate: {:.1}  # [ Hz ]", model.rate_hz);
    s
}

/// OpenVINS's `kalibr_imu_chain.yaml`: `imu0` with the IMU as the body frame (`T_i_b` the
/// identity), `model: calibrated` (the signal is already corrected, no intrinsics to estimate).
pub fn openvins_yaml(model: &NoiseModel, name: &str, calibrator: &str, topic: &str) -> String {
    let mut s = String::from("%YAML:1.0\n");
    s.push_str(&preamble(model, "OpenVINS IMU noise model (kalibr_imu_chain.yaml)", name, calibrator));
    s.push_str(
        "imu0:\n  T_i_b:\n    - [1.0, 0.0, 0.0, 0.0]\n    - [0.0, 1.0, 0.0, 0.0]\n    - [0.0, 0.0, 1.0, 0.0]\n    - [0.0, 0.0, 0.0, 1.0]\n",
    );
    let _ = writeln!(s, "  accelerometer_noise_density: {:.6e}", worst(&model.acc_noise_density));
    let _ = writeln!(s, "  accelerometer_random_walk: {:.6e}", worst(&model.acc_random_walk));
    let _ = writeln!(s, "  gyroscope_noise_density: {:.6e}", worst(&model.gyro_noise_density));
    let _ = writeln!(s, "  gyroscope_random_walk: {:.6e}", worst(&model.gyro_random_walk));
    s.push_str("  model: calibrated\n");
    let _ = writeln!(s, "  rostopic: {topic}");
    s.push_str("  time_offset: 0.0\n");
    let _ = writeln!(s, "  update_rate: {:.1}", model.rate_hz);
    s
}

/// VINS-Mono's (and VINS-Fusion's) IMU keys, to paste into its config: `acc_n`, `gyr_n` the
/// noise densities, `acc_w`, `gyr_w` the random walks, as Kalibr's (VINS-Mono's own examples
/// inflate them several times for unmodelled vibration; this file does not).
pub fn vins_yaml(model: &NoiseModel, name: &str, calibrator: &str, topic: &str) -> String {
    let mut s = String::from("%YAML:1.0\n");
    s.push_str(&preamble(model, "VINS-Mono IMU parameters", name, calibrator));
    let _ = writeln!(s, "imu_topic: \"{topic}\"");
    let _ = writeln!(s, "acc_n: {:.6e}  # accelerometer noise density [ m/s^2/sqrt(Hz) ]", worst(&model.acc_noise_density));
    let _ = writeln!(s, "gyr_n: {:.6e}  # gyroscope noise density [ rad/s/sqrt(Hz) ]", worst(&model.gyro_noise_density));
    let _ = writeln!(s, "acc_w: {:.6e}  # accelerometer bias random walk [ m/s^3/sqrt(Hz) ]", worst(&model.acc_random_walk));
    let _ = writeln!(s, "gyr_w: {:.6e}  # gyroscope bias random walk [ rad/s^2/sqrt(Hz) ]", worst(&model.gyro_random_walk));
    let _ = writeln!(s, "g_norm: 9.81  # [ m/s^2 ]");
    s
}
