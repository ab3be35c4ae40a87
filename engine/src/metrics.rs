//! The metrics of METHOD.md §6: signal error statistics and densities, velocity and orientation
//! drift (AVE, RVE, AOE, ROE), position drift (ATE, RTE via [`crate::kinematics`]), and
//! per-sequence mean biases (tested across sequences in [`crate::outliers`]).
//!
//! Windowed metrics are O(n) per window: relative orientation over a window is
//! `R̂_iᵀ R̂_{i+t}` of the integrated orientation, never a product of t increments.

use nalgebra::Rotation3;
use serde::{Deserialize, Serialize};

use crate::dataset::Vec3;
use crate::kinematics;

/// Window lengths of RVE, ROE and RTE, s.
pub const WINDOWS_S: [u32; 7] = [1, 10, 20, 30, 40, 50, 60];

/// Span of ATE from the start of the sequence, s.
pub const ATE_SPAN_S: f64 = 60.0;

/// The samples ATE is computed over: those at most [`ATE_SPAN_S`] from the first (at least one;
/// the nanosecond's slack keeps a sample at exactly 60 s in despite rounding of `time_s`).
pub fn ate_samples(time_s: &[f64]) -> usize {
    time_s.partition_point(|&t| t <= ATE_SPAN_S + 1e-9).max(1)
}

/// Per-axis mean and variance of `X − PGT` (the mean is the bias: measured − true).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SignalStats {
    /// Mean error per axis.
    pub mean: [f64; 3],
    /// Variance of the error per axis (population variance).
    pub var: [f64; 3],
}

/// Mean and variance of `x − truth`, per axis, by Welford's update (stable for long sequences).
pub fn signal_stats(x: &[Vec3], truth: &[Vec3]) -> SignalStats {
    let mut mean = Vec3::zeros();
    let mut m2 = Vec3::zeros();
    let mut n = 0.0;
    for (a, b) in x.iter().zip(truth) {
        n += 1.0;
        let e = a - b;
        let delta = e - mean;
        mean += delta / n;
        m2 += delta.component_mul(&(e - mean));
    }
    let var = if n > 0.0 { m2 / n } else { Vec3::zeros() };
    SignalStats { mean: mean.into(), var: var.into() }
}

/// A kernel density estimate of one axis's error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Density {
    /// Error values at which the density is given (shared by the variants of one axis).
    pub x: Vec<f64>,
    /// Density at each `x` (integrates to one over the real line).
    pub pdf: Vec<f64>,
    /// Gaussian kernel bandwidth: Silverman's rule, `0.9 min(σ, IQR/1.349) n^(−1/5)`.
    pub bandwidth: f64,
}

/// Points of the common density grid of one axis.
pub const DENSITY_POINTS: usize = 512;

/// Silverman's rule-of-thumb bandwidth of `samples` (which it reorders).
pub fn silverman_bandwidth(samples: &mut [f64]) -> f64 {
    let n = samples.len() as f64;
    if samples.len() < 2 {
        return 1.0;
    }
    let mean = samples.iter().sum::<f64>() / n;
    let sigma = (samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let iqr = quantile(samples, 0.75) - quantile(samples, 0.25);
    let spread = if iqr > 0.0 { sigma.min(iqr / 1.349) } else { sigma };
    let h = 0.9 * spread * n.powf(-0.2);
    if h > 0.0 {
        h
    } else {
        f64::EPSILON.max(mean.abs() * 1e-9)
    }
}

/// The `q` quantile of `samples` (reordered in place), nearest rank.
pub fn quantile(samples: &mut [f64], q: f64) -> f64 {
    let i = ((samples.len() - 1) as f64 * q).round() as usize;
    *samples.select_nth_unstable_by(i, f64::total_cmp).1
}

/// A grid covering the bulk of every sample set (0.1 % to 99.9 % quantiles, widened by four
/// bandwidths), so that the variants of one axis are drawn on common ground.
pub fn density_grid(sets: &mut [Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut bandwidths = Vec::with_capacity(sets.len());
    for set in sets.iter_mut() {
        let h = silverman_bandwidth(set);
        bandwidths.push(h);
        lo = lo.min(quantile(set, 0.001) - 4.0 * h);
        hi = hi.max(quantile(set, 0.999) + 4.0 * h);
    }
    if !(lo.is_finite() && hi > lo) {
        (lo, hi) = (-1.0, 1.0);
    }
    let step = (hi - lo) / (DENSITY_POINTS - 1) as f64;
    ((0..DENSITY_POINTS).map(|i| lo + step * i as f64).collect(), bandwidths)
}

/// Gaussian kernel density of `samples` on the uniform `grid` with bandwidth `h`: samples are
/// binned linearly onto the grid and the bins convolved with the kernel, O(n + grid·kernel)
/// instead of O(n·grid). Mass outside the grid is left out, not folded in.
pub fn density(samples: &[f64], grid: &[f64], h: f64) -> Density {
    let g = grid.len();
    let (lo, step) = (grid[0], grid[1] - grid[0]);
    let mut bins = vec![0.0; g];
    for &x in samples {
        let pos = (x - lo) / step;
        if pos < 0.0 || pos > (g - 1) as f64 {
            continue;
        }
        let i = pos.floor() as usize;
        let f = pos - i as f64;
        bins[i] += 1.0 - f;
        if i + 1 < g {
            bins[i + 1] += f;
        }
    }
    let reach = ((5.0 * h / step).ceil() as usize).min(g);
    let norm = 1.0 / (samples.len().max(1) as f64 * h * (2.0 * std::f64::consts::PI).sqrt());
    let kernel: Vec<f64> = (0..=reach).map(|j| (-0.5 * (j as f64 * step / h).powi(2)).exp() * norm).collect();
    let mut pdf = vec![0.0; g];
    for (i, &c) in bins.iter().enumerate() {
        if c == 0.0 {
            continue;
        }
        let (a, b) = (i.saturating_sub(reach), (i + reach).min(g - 1));
        for (j, out) in pdf.iter_mut().enumerate().take(b + 1).skip(a) {
            *out += c * kernel[j.abs_diff(i)];
        }
    }
    Density { x: grid.to_vec(), pdf, bandwidth: h }
}

/// Root mean square of a sum of squares over `n` terms.
pub fn rms(sum_sq: f64, n: usize) -> f64 {
    (sum_sq / n.max(1) as f64).sqrt()
}

/// AVE = `sqrt(mean_i ‖v_i − v̂_i‖²)`, m/s.
pub fn ave(truth: &[Vec3], estimate: &[Vec3]) -> f64 {
    rms(truth.iter().zip(estimate).map(|(a, b)| (a - b).norm_squared()).sum(), truth.len())
}

/// RVE(lag) = `sqrt(mean_i ‖(v_{i+t} − v_i) − (v̂_{i+t} − v̂_i)‖²)`, m/s; `None` if the
/// sequence is not longer than the window.
pub fn rve(truth: &[Vec3], estimate: &[Vec3], lag: usize) -> Option<f64> {
    let n = truth.len().min(estimate.len());
    (lag > 0 && lag < n).then(|| {
        let sum: f64 = (0..n - lag).map(|i| ((truth[i + lag] - truth[i]) - (estimate[i + lag] - estimate[i])).norm_squared()).sum();
        rms(sum, n - lag)
    })
}

/// The orientation error angle `‖Log(R_iᵀ R̂_i)‖` at every sample, degrees.
pub fn orientation_error_deg(truth: &[Rotation3<f64>], estimate: &[Rotation3<f64>]) -> Vec<f64> {
    truth.iter().zip(estimate).map(|(r, e)| kinematics::angle(&(r.transpose() * e)).to_degrees()).collect()
}

/// AOE = `sqrt(mean_i ‖Log(R_iᵀ R̂_i)‖²)`, degrees.
pub fn aoe_deg(truth: &[Rotation3<f64>], estimate: &[Rotation3<f64>]) -> f64 {
    rms(truth.iter().zip(estimate).map(|(r, e)| kinematics::angle(&(r.transpose() * e)).powi(2)).sum(), truth.len()).to_degrees()
}

/// ROE(lag) = `sqrt(mean_i ‖Log(δR_{i,i+t}ᵀ δR̂_{i,i+t})‖²)`, degrees, where `estimate` is the
/// orientation integrated from the angular rate, so `δR̂_{i,i+t} = R̂_iᵀ R̂_{i+t}` equals the
/// product of the t increments; `None` if the sequence is not longer than the window.
pub fn roe_deg(truth: &[Rotation3<f64>], estimate: &[Rotation3<f64>], lag: usize) -> Option<f64> {
    let n = truth.len().min(estimate.len());
    (lag > 0 && lag < n).then(|| {
        let sum: f64 = (0..n - lag)
            .map(|i| {
                let delta_truth = truth[i].transpose() * truth[i + lag];
                let delta_estimate = estimate[i].transpose() * estimate[i + lag];
                kinematics::angle(&(delta_truth.transpose() * delta_estimate)).powi(2)
            })
            .sum();
        rms(sum, n - lag).to_degrees()
    })
}

/// Mean of a per-sample bias signal, per axis.
pub fn mean_vector(values: &[Vec3]) -> [f64; 3] {
    (values.iter().sum::<Vec3>() / values.len().max(1) as f64).into()
}
