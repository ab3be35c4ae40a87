//! Allan deviation of every signal's error (issue 11): the overlapping Allan deviation of
//! `X − PGT` per sensor, axis and variant (or of the raw signal, for static recordings), its
//! confidence interval, and the noise parameters fitted to it in Kalibr's continuous-time units.
//!
//! - **Estimator**: the overlapping Allan deviation (IEEE Std 1139, NIST SP 1065 eq. 14) of the
//!   samples taken as frequency data, on cluster sizes `m` log-spaced at about ten per decade
//!   (unique integers) from one sample to a tenth of the sequence, `τ = m·Δt`. Each `τ` is one
//!   pass over the prefix sums of the samples: O(n) per τ.
//! - **Uneven sampling and gaps**: `Δt` is the median interval; samples are taken as contiguous
//!   at that interval. Intervals over [`GAP_FACTOR`] × the median are reported in
//!   [`AllanReport::gaps`] (τ across them is slightly short), as is jitter over 10 %.
//! - **Confidence interval**: [`CONFIDENCE`] (68.3 %, ±1σ) χ² interval with the simple
//!   equivalent degrees of freedom of NIST SP 1065 Table 5 (Howe, Allan & Barnes 1981) for the
//!   noise that dominates at that τ by the joint fit (white, flicker or random-walk frequency
//!   noise): `σ̂² · edf / χ²_{(1±p)/2}(edf)`.
//! - **Fits**, continuous-time (Kalibr's convention, the units of `imu0/sensor.yaml`): `N` from
//!   the slope −½ line through the points below the curve's minimum whose local log-log slope is
//!   within 0.1 of −½, read at τ = 1 s; `K` from the slope +½ line through the points above the
//!   minimum whose slope is within 0.15 of +½, read at τ = 3 s; `B` the minimum over 0.664. Where
//!   no point qualifies, the line of that slope touching the curve from below, an upper bound
//!   (flagged in `*_bound`; so is `B` where the minimum is at an end of the grid). The joint
//!   fit is a non-negative weighted least squares of `σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3`
//!   with weights `edf / σ̂⁴` (the inverse variance of each σ̂²).

use std::f64::consts::{LN_2, PI};
use std::ops::Range;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::base::PerVariant;
use crate::dataset::Imu;
use crate::signals::{Sensor, Variant};
use crate::{Prepared, Vec3};

/// Level of the confidence interval: ±1σ of a normal, as Stable32 and allantools report.
pub const CONFIDENCE: f64 = 0.682_689_492_137_085_9;
/// Cluster sizes per decade of τ (before removing repeated integers).
pub const POINTS_PER_DECADE: f64 = 10.0;
/// Fewest samples for a curve: a tenth of the sequence is then at least two samples.
pub const MIN_SAMPLES: usize = 20;
/// An interval over this many median intervals is a gap (the loader's rule).
pub const GAP_FACTOR: f64 = 2.5;
/// `B = min σ / 0.664`: the flat floor of flicker frequency noise is `√(2 ln2/π) B ≈ 0.664 B`.
pub const BIAS_INSTABILITY_FACTOR: f64 = 0.664;

/// Why NN and PB have no curve in the raw signal's analysis.
const RAW_ONLY: &str = "the raw-signal analysis is of RAW only";

/// Which signal the deviation is of.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AllanSignal {
    /// `X − PGT`: the error of each variant, free of the motion (the default; valid in flight).
    #[default]
    Error,
    /// The raw signal itself: for static recordings only (in flight the motion dominates).
    Raw,
}

/// Overlapping Allan deviation of one signal, per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AllanCurve {
    /// Averaging times τ, s: log-spaced, one sample to a tenth of the sequence.
    pub tau_s: Vec<f64>,
    /// Overlapping Allan deviation at each τ, per axis x, y, z, in the unit of the signal
    /// (rad/s for the gyroscope, m/s² for the accelerometer).
    pub adev: Vec<[f64; 3]>,
    /// Lower bound of the [`CONFIDENCE`] χ² interval, same unit.
    pub adev_lo: Vec<[f64; 3]>,
    /// Upper bound of the [`CONFIDENCE`] χ² interval, same unit.
    pub adev_hi: Vec<[f64; 3]>,
    /// Noise parameters fitted to the curve.
    pub fit: NoiseFit,
}

/// Noise parameters, continuous-time units (Kalibr's convention): for a signal in `u`
/// (rad/s or m/s²), `N` in u/√Hz, `K` in u·√Hz (= u/s/√Hz), `B` in u.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NoiseFit {
    /// N, white-noise density: the slope −½ line read at τ = 1 s; rad/s/√Hz or m/s²/√Hz.
    pub noise_density: [f64; 3],
    /// K, bias random walk (diffusion): the slope +½ line read at τ = 3 s; rad/s²/√Hz or m/s³/√Hz.
    pub random_walk: [f64; 3],
    /// B, bias instability: the curve's minimum / 0.664; rad/s or m/s².
    pub bias_instability: [f64; 3],
    /// Per axis, whether `noise_density` is only an upper bound: no stretch of slope −½, so the
    /// −½ line touching the curve from below, `min σ(τ)·√τ`.
    #[serde(default)]
    pub noise_density_bound: [bool; 3],
    /// Per axis, whether `random_walk` is only an upper bound: no stretch of slope +½ above the
    /// minimum (the record is too short for the walk to show), so `min σ(τ)·√(3/τ)`.
    #[serde(default)]
    pub random_walk_bound: [bool; 3],
    /// Per axis, whether `bias_instability` is only an upper bound: the minimum is at an end of
    /// the τ grid, no floor is reached.
    #[serde(default)]
    pub bias_instability_bound: [bool; 3],
    /// The three fitted jointly.
    pub joint: JointFit,
}

/// Non-negative weighted least squares of `σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3`, units of
/// [`NoiseFit`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointFit {
    pub noise_density: [f64; 3],
    pub bias_instability: [f64; 3],
    pub random_walk: [f64; 3],
}

pub use crate::base::SensorYamlNoise;

/// The Allan analysis of one sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AllanReport {
    /// Of what: each variant's error, or the raw signal.
    pub signal: AllanSignal,
    /// Angular rate, rad/s: RAW, NN and PB (only RAW for [`AllanSignal::Raw`]).
    pub gyro: PerVariant<AllanCurve>,
    /// Acceleration, m/s².
    pub acc: PerVariant<AllanCurve>,
    /// The recording's datasheet values. [`of_prepared`] leaves it `None` (a [`Prepared`] does
    /// not carry them): fill it from [`crate::Sequence::imu_noise`].
    pub sensor_yaml: Option<SensorYamlNoise>,
    /// Gaps and jitter in the sampling (the rule: the median interval, samples taken as
    /// contiguous); empty when the sampling is even.
    pub gaps: Vec<String>,
}

impl AllanReport {
    /// The curves of `sensor`.
    pub fn curves(&self, sensor: Sensor) -> &PerVariant<AllanCurve> {
        match sensor {
            Sensor::Gyro => &self.gyro,
            Sensor::Acc => &self.acc,
        }
    }
}

/// Units of σ, N, K and B of `sensor`, as figures and tables print them.
pub fn units(sensor: Sensor) -> [&'static str; 4] {
    match sensor {
        Sensor::Gyro => ["rad/s", "rad/s/√Hz", "rad/s²/√Hz", "rad/s"],
        Sensor::Acc => ["m/s²", "m/s²/√Hz", "m/s³/√Hz", "m/s²"],
    }
}

/// The same units in ASCII, for CSV.
pub fn ascii_units(sensor: Sensor) -> [&'static str; 4] {
    match sensor {
        Sensor::Gyro => ["rad/s", "rad/s/sqrt(Hz)", "rad/s^2/sqrt(Hz)", "rad/s"],
        Sensor::Acc => ["m/s^2", "m/s^2/sqrt(Hz)", "m/s^3/sqrt(Hz)", "m/s^2"],
    }
}

/// The cluster sizes of `n` samples: about [`POINTS_PER_DECADE`] per decade, unique, from 1
/// to `n / 10`.
pub fn cluster_sizes(n: usize) -> Vec<usize> {
    let max = n / 10;
    let mut sizes: Vec<usize> = Vec::new();
    for j in 0.. {
        let m = 10f64.powf(j as f64 / POINTS_PER_DECADE).round() as usize;
        if m > max {
            break;
        }
        if sizes.last() != Some(&m) {
            sizes.push(m);
        }
    }
    sizes
}

/// Overlapping Allan deviation of `samples` taken every `dt_s` seconds, with its interval and
/// fits; an empty curve (fits zero) under [`MIN_SAMPLES`] samples.
pub fn allan_deviation(samples: &[Vec3], dt_s: f64) -> AllanCurve {
    let n = samples.len();
    let sizes = if n < MIN_SAMPLES { Vec::new() } else { cluster_sizes(n) };
    let phases: [Vec<f64>; 3] = std::array::from_fn(|axis| phase(samples.iter().map(|s| s[axis])));
    let avar = crate::base::par::map(&sizes, |&m| std::array::from_fn(|axis| overlapping_avar(&phases[axis], m)));
    let tau_s: Vec<f64> = sizes.iter().map(|&m| m as f64 * dt_s).collect();
    let adev: Vec<[f64; 3]> = avar.iter().map(|v| v.map(f64::sqrt)).collect();

    let phase_points = (n + 1) as f64;
    let mut adev_lo = vec![[0.0; 3]; sizes.len()];
    let mut adev_hi = vec![[0.0; 3]; sizes.len()];
    let mut fit = NoiseFit::default();
    for axis in 0..3 {
        let sigma: Vec<f64> = adev.iter().map(|a| a[axis]).collect();
        let white: Vec<f64> = sizes.iter().map(|&m| edf(Noise::White, phase_points, m as f64)).collect();
        // Fit with white-noise weights, then again with the edf of the noise the fit says
        // dominates at each τ.
        let first = joint_fit(&tau_s, &sigma, &white);
        let dofs: Vec<f64> = sizes.iter().zip(&tau_s).map(|(&m, &tau)| edf(first.dominant(tau), phase_points, m as f64)).collect();
        let joint = joint_fit(&tau_s, &sigma, &dofs);
        let dofs: Vec<f64> = sizes.iter().zip(&tau_s).map(|(&m, &tau)| edf(joint.dominant(tau), phase_points, m as f64)).collect();
        for (i, &nu) in dofs.iter().enumerate() {
            let (lo, hi) = interval_factors(nu);
            adev_lo[i][axis] = sigma[i] * lo;
            adev_hi[i][axis] = sigma[i] * hi;
        }
        let lines = line_fits(&tau_s, &sigma, &dofs);
        (fit.noise_density[axis], fit.noise_density_bound[axis]) = lines.noise_density;
        (fit.random_walk[axis], fit.random_walk_bound[axis]) = lines.random_walk;
        (fit.bias_instability[axis], fit.bias_instability_bound[axis]) = lines.bias_instability;
        fit.joint.noise_density[axis] = joint.a.sqrt();
        fit.joint.bias_instability[axis] = (joint.b * PI / (2.0 * LN_2)).sqrt();
        fit.joint.random_walk[axis] = (3.0 * joint.c).sqrt();
    }
    AllanCurve { tau_s, adev, adev_lo, adev_hi, fit }
}

/// The overlapping Allan deviation of one axis at the cluster sizes `sizes` (each at most
/// `(samples.len() − 1) / 2`), in the unit of the samples; no interval, no fit, one thread.
pub fn overlapping_adev(samples: &[f64], sizes: &[usize]) -> Vec<f64> {
    let x = phase(samples.iter().copied());
    sizes.iter().map(|&m| overlapping_avar(&x, m).sqrt()).collect()
}

/// The textbook overlapping Allan deviation at cluster size `m` (at most `y.len() / 2`): every
/// window's mean summed afresh, O(n·m). The baseline of `driftlab bench`, compiled with the
/// engine so that both sides of the ratio are optimised alike.
pub fn direct_adev(y: &[f64], m: usize) -> f64 {
    let means: Vec<f64> = (0..=y.len() - m).map(|k| y[k..k + m].iter().sum::<f64>() / m as f64).collect();
    let terms = y.len() + 1 - 2 * m;
    let sum: f64 = (0..terms).map(|k| (means[k + m] - means[k]).powi(2)).sum();
    (sum / (2.0 * terms as f64)).sqrt()
}

/// Prefix sums of the samples less their mean, in sample units (`x[0] = 0`, n + 1 points): the
/// mean cancels in the second difference, and removing it keeps the sums small (no
/// cancellation on 720k samples).
fn phase(samples: impl ExactSizeIterator<Item = f64> + Clone) -> Vec<f64> {
    let n = samples.len();
    let mean = samples.clone().sum::<f64>() / n.max(1) as f64;
    let mut x = Vec::with_capacity(n + 1);
    let mut sum = 0.0;
    x.push(0.0);
    for y in samples {
        sum += y - mean;
        x.push(sum);
    }
    x
}

/// Overlapping Allan variance at cluster size `m` from phase `x` (prefix sums, sample units):
/// `Σ (x[k+2m] − 2x[k+m] + x[k])² / (2 m² (N − 2m))`, N phase points.
fn overlapping_avar(x: &[f64], m: usize) -> f64 {
    let terms = x.len() - 2 * m;
    let (far, mid, near) = (&x[2 * m..2 * m + terms], &x[m..m + terms], &x[..terms]);
    // Four independent sums: lets the compiler vectorise a reduction it may not reorder.
    let mut acc = [0.0f64; 4];
    let (fc, mc, nc) = (far.chunks_exact(4), mid.chunks_exact(4), near.chunks_exact(4));
    let tail: f64 = fc.remainder().iter().zip(mc.remainder()).zip(nc.remainder()).map(|((a, b), c)| (a - 2.0 * b + c).powi(2)).sum();
    for ((a, b), c) in fc.zip(mc).zip(nc) {
        for l in 0..4 {
            let d = a[l] - 2.0 * b[l] + c[l];
            acc[l] += d * d;
        }
    }
    (acc.iter().sum::<f64>() + tail) / (2.0 * (m * m) as f64 * terms as f64)
}

/// The power-law frequency noises (white, flicker, random-walk FM) whose equivalent degrees of
/// freedom NIST SP 1065 tabulates.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Noise {
    White,
    Flicker,
    RandomWalk,
}

/// Simple edf of the overlapping Allan variance (NIST SP 1065 Table 5), `n` phase points,
/// cluster size `m`; at least 1.
fn edf(noise: Noise, n: f64, m: f64) -> f64 {
    let nu = match noise {
        Noise::White => (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0),
        Noise::Flicker if m <= 1.0 => 2.0 * (n - 2.0).powi(2) / (2.3 * n - 4.9),
        Noise::Flicker => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        Noise::RandomWalk => (n - 2.0) / m * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m) / (n - 3.0).powi(2),
    };
    if nu.is_finite() {
        nu.max(1.0)
    } else {
        1.0
    }
}

/// `(lo, hi)` multipliers of σ̂ for the [`CONFIDENCE`] interval with `nu` degrees of freedom.
fn interval_factors(nu: f64) -> (f64, f64) {
    let Ok(chi2) = ChiSquared::new(nu) else { return (0.0, f64::INFINITY) };
    let tail = (1.0 - CONFIDENCE) / 2.0;
    ((nu / chi2.inverse_cdf(1.0 - tail)).sqrt(), (nu / chi2.inverse_cdf(tail)).sqrt())
}

/// `σ²(τ) = a/τ + b + c τ` with a = N², b = (2 ln2/π) B², c = K²/3.
#[derive(Debug, Clone, Copy, Default)]
struct Model {
    a: f64,
    b: f64,
    c: f64,
}

impl Model {
    fn dominant(&self, tau: f64) -> Noise {
        let (white, flicker, walk) = (self.a / tau, self.b, self.c * tau);
        if walk > white && walk > flicker {
            Noise::RandomWalk
        } else if flicker > white {
            Noise::Flicker
        } else {
            Noise::White
        }
    }
}

/// Non-negative weighted least squares of the three-term model: the unconstrained solution on
/// each subset of the terms, the best one with no negative coefficient (exact for three).
fn joint_fit(tau: &[f64], sigma: &[f64], dofs: &[f64]) -> Model {
    let rows: Vec<usize> = (0..tau.len()).filter(|&i| sigma[i] > 0.0 && sigma[i].is_finite()).collect();
    if rows.is_empty() {
        return Model::default();
    }
    // Relative residuals: the standard error of σ̂² is σ² √(2/edf).
    let weight = |i: usize| (dofs[i] / 2.0).sqrt() / sigma[i].powi(2);
    let basis = |j: usize, t: f64| match j {
        0 => 1.0 / t,
        1 => 1.0,
        _ => t,
    };
    let rhs = DVector::from_iterator(rows.len(), rows.iter().map(|&i| weight(i) * sigma[i].powi(2)));
    let mut best: Option<(f64, Model)> = None;
    for subset in 1..8u32 {
        let cols: Vec<usize> = (0..3).filter(|j| subset & (1 << j) != 0).collect();
        let mut design = DMatrix::from_fn(rows.len(), cols.len(), |r, c| weight(rows[r]) * basis(cols[c], tau[rows[r]]));
        // Unit columns: 1/τ and τ differ by 10⁸ over the grid.
        let norms: Vec<f64> = (0..cols.len()).map(|c| design.column(c).norm()).collect();
        for (c, &norm) in norms.iter().enumerate() {
            if norm > 0.0 {
                design.column_mut(c).scale_mut(1.0 / norm);
            }
        }
        let Ok(coef) = design.svd(true, true).solve(&rhs, 1e-14) else { continue };
        let coef: Vec<f64> = coef.iter().zip(&norms).map(|(c, n)| if *n > 0.0 { c / n } else { 0.0 }).collect();
        if coef.iter().any(|&c| c < 0.0 || !c.is_finite()) {
            continue;
        }
        let mut model = Model::default();
        for (&j, &c) in cols.iter().zip(&coef) {
            match j {
                0 => model.a = c,
                1 => model.b = c,
                _ => model.c = c,
            }
        }
        let ssr: f64 =
            rows.iter().zip(rhs.iter()).map(|(&i, &y)| (y - weight(i) * (model.a / tau[i] + model.b + model.c * tau[i])).powi(2)).sum();
        if best.as_ref().is_none_or(|(s, _)| ssr < *s) {
            best = Some((ssr, model));
        }
    }
    best.map(|(_, m)| m).unwrap_or_default()
}

/// N, K and B of one axis, each with whether it is only an upper bound.
#[derive(Debug, Default)]
struct LineFits {
    noise_density: (f64, bool),
    random_walk: (f64, bool),
    bias_instability: (f64, bool),
}

/// N, K and B of one axis from the ±½ lines and the minimum.
fn line_fits(tau: &[f64], sigma: &[f64], dofs: &[f64]) -> LineFits {
    let valid: Vec<usize> = (0..tau.len()).filter(|&i| sigma[i] > 0.0 && sigma[i].is_finite()).collect();
    let Some(&lowest) = valid.iter().min_by(|&&i, &&j| sigma[i].total_cmp(&sigma[j])) else { return LineFits::default() };
    let (lt, ls): (Vec<f64>, Vec<f64>) = valid.iter().map(|&i| (tau[i].ln(), sigma[i].ln())).unzip();
    // Local slope: least squares over up to two neighbours on each side.
    let slope: Vec<f64> = (0..valid.len())
        .map(|k| {
            let (from, to) = (k.saturating_sub(2), (k + 3).min(valid.len()));
            let (xs, ys) = (&lt[from..to], &ls[from..to]);
            let (mx, my) = (xs.iter().sum::<f64>() / xs.len() as f64, ys.iter().sum::<f64>() / ys.len() as f64);
            let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
            let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
            if sxx > 0.0 {
                sxy / sxx
            } else {
                0.0
            }
        })
        .collect();
    // ln σ = ln L + target · ln(τ / at_tau): each point's line value L at `at_tau`.
    let at = |k: usize, target: f64, at_tau: f64| ls[k] - target * (tau[valid[k]] / at_tau).ln();
    let line = |target: f64, tolerance: f64, side: &dyn Fn(usize) -> bool, at_tau: f64| -> (f64, bool) {
        let picked: Vec<usize> = (0..valid.len()).filter(|&k| side(valid[k]) && (slope[k] - target).abs() <= tolerance).collect();
        if picked.is_empty() {
            // No such stretch: the line touching the curve from below bounds the noise.
            let bound = (0..valid.len()).map(|k| at(k, target, at_tau)).fold(f64::INFINITY, f64::min);
            return (bound.exp(), true);
        }
        let (sum, weights) = picked.iter().fold((0.0, 0.0), |(s, w), &k| (s + dofs[valid[k]] * at(k, target, at_tau), w + dofs[valid[k]]));
        ((sum / weights).exp(), false)
    };
    let floor_reached = lowest != valid[0] && lowest != valid[valid.len() - 1];
    LineFits {
        noise_density: line(-0.5, 0.1, &|i| i <= lowest, 1.0),
        random_walk: line(0.5, 0.15, &|i| i >= lowest, 3.0),
        bias_instability: (sigma[lowest] / BIAS_INSTABILITY_FACTOR, !floor_reached),
    }
}

/// The Allan analysis of every variant of both sensors of `p`: of each variant's error
/// `X − PGT` (RAW, NN, PB), or of RAW itself. `sensor_yaml` is left `None` (see
/// [`AllanReport::sensor_yaml`]).
pub fn of_prepared(p: &Prepared, signal: AllanSignal) -> AllanReport {
    let dt_s = p.aligned.median_dt_s();
    let mut report = AllanReport {
        signal,
        gyro: PerVariant::default(),
        acc: PerVariant::default(),
        sensor_yaml: None,
        gaps: gap_notes(p.aligned.dt_s.len(), |i| p.aligned.dt_s[i], |i| p.aligned.time_s[i], dt_s),
    };
    for sensor in Sensor::ALL {
        let signals = p.sensor(sensor);
        let mut out = PerVariant::default();
        for variant in Variant::MEASURED {
            let (curve, why) = match (signal, signals.get(variant)) {
                (AllanSignal::Raw, _) if variant != Variant::Raw => (None, RAW_ONLY.to_string()),
                (_, None) => (None, p.why_missing(sensor, variant).unwrap_or("absent").to_string()),
                (_, Some(x)) if x.len() < MIN_SAMPLES => (None, format!("{} samples: the Allan deviation needs {MIN_SAMPLES}", x.len())),
                (AllanSignal::Error, Some(x)) => match &signals.pgt {
                    Some(pgt) => {
                        let error: Vec<Vec3> = x.iter().zip(pgt).map(|(x, t)| x - t).collect();
                        (Some(allan_deviation(&error, dt_s)), String::new())
                    }
                    None => (None, format!("X − PGT needs PGT: {}", p.why_missing(sensor, Variant::Pgt).unwrap_or("absent"))),
                },
                (AllanSignal::Raw, Some(x)) => (Some(allan_deviation(x, dt_s)), String::new()),
            };
            out.set(variant, curve, Some(why.as_str()));
        }
        match sensor {
            Sensor::Gyro => report.gyro = out,
            Sensor::Acc => report.acc = out,
        }
    }
    report
}

/// The Allan analysis of the raw signal of samples `range` of `imu` (a still span, or all of
/// it): RAW only, read from the IMU alone, so that it is the same with ground truth or without.
pub fn of_raw(imu: &Imu, range: Range<usize>) -> AllanReport {
    let stamps = &imu.timestamp_ns[range.clone()];
    let dt_s = crate::dataset::median_dt_s(stamps);
    let interval = |i: usize| (stamps[i + 1] - stamps[i]) as f64 * 1e-9;
    let at = |i: usize| (stamps[i] - stamps[0]) as f64 * 1e-9;
    let curves = |samples: &[Vec3]| {
        let mut out = PerVariant::default();
        for v in [Variant::Nn, Variant::Pb] {
            out.set(v, None, Some(RAW_ONLY));
        }
        let curve = (samples.len() >= MIN_SAMPLES).then(|| allan_deviation(samples, dt_s));
        let short = format!("{} samples: the Allan deviation needs {MIN_SAMPLES}", samples.len());
        out.set(Variant::Raw, curve, Some(short.as_str()));
        out
    };
    AllanReport {
        signal: AllanSignal::Raw,
        gyro: curves(&imu.gyro_rad_s[range.clone()]),
        acc: curves(&imu.acc_m_s2[range]),
        sensor_yaml: None,
        gaps: gap_notes(stamps.len().saturating_sub(1), interval, at, dt_s),
    }
}

/// What the Allan analysis says about uneven sampling of `intervals` intervals (`dt_s(i)`, the
/// one starting at `time_s(i)`): gaps over [`GAP_FACTOR`] × `median_s`, and jitter (intervals
/// more than 10 % off the median) where over 1 % of them.
fn gap_notes(intervals: usize, dt_s: impl Fn(usize) -> f64, time_s: impl Fn(usize) -> f64, median_s: f64) -> Vec<String> {
    let mut notes = Vec::new();
    let (mut gaps, mut longest, mut jitter) = (0usize, None::<usize>, 0usize);
    for i in 0..intervals {
        let dt = dt_s(i);
        if dt > GAP_FACTOR * median_s {
            gaps += 1;
            if longest.is_none_or(|l| dt > dt_s(l)) {
                longest = Some(i);
            }
        } else if (dt - median_s).abs() > 0.1 * median_s {
            jitter += 1;
        }
    }
    if let Some(longest) = longest {
        notes.push(format!(
            "{gaps} gap(s) over {GAP_FACTOR} × the median interval {median_s:.6} s (longest {:.3} s at t = {:.3} s): samples are taken as contiguous at the median interval, so τ spanning a gap is short by the missing time",
            dt_s(longest),
            time_s(longest)
        ));
    }
    if jitter * 100 > intervals {
        notes.push(format!(
            "{jitter} of {intervals} intervals are more than 10 % off the median interval {median_s:.6} s: τ is in median intervals"
        ));
    }
    notes
}
