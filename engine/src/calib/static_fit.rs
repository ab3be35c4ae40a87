//! Static calibrators (METHOD.md §5.1), the baselines a network must beat: a constant bias,
//! `x̂ = x̃ + b`, and an affine calibration, `x̂ = A x̃ + b` (scale, misalignment and bias), each
//! fitted per sensor by least squares of the raw signal against PGT over the training spans of
//! [`super::split`], the same spans and checksums as a network's. Pure Rust: no libtorch.
//!
//! `model.json` of a static calibrator: `"kind": "bias"` or `"affine"`, the fitted `matrix`
//! (row-major `A`, the identity for `bias`) and `offset` (`b`), the spans, and how good the fit
//! is ([`FitQuality`]). There is no weights file.

use std::time::Instant;

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::split::{data_span, split, Span};
use super::weights::{FORMAT, VERSION};
use crate::error::{Error, Result};
use crate::provenance::DataSpan;
use crate::{Prepared, Sensor, Sequence, Vec3};

/// Which static calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StaticKind {
    /// `x̂ = x̃ + b`, `b = mean(x_PGT − x̃)` per axis.
    Bias,
    /// `x̂ = A x̃ + b`: the sensor model `x̃ = G u + c` by least squares, inverted ([`fit`]).
    Affine,
}

impl StaticKind {
    /// `bias` or `affine`, as `model.json` and the command line say it.
    pub fn key(self) -> &'static str {
        match self {
            StaticKind::Bias => "bias",
            StaticKind::Affine => "affine",
        }
    }
}

/// The largest condition number of the equilibrated normal matrix an affine fit accepts. With
/// each column of `[u, 1]` scaled to unit RMS, κ ≈ 4 μ²/σ² for an axis of mean μ and spread σ:
/// 10⁶ is an axis that moves by a thousandth of its mean, gravity on a still accelerometer.
pub const MAX_CONDITION: f64 = 1e6;

/// The least excitation, `var(x_PGT) / var(x̃ − x_PGT)`, on every axis an affine fit accepts:
/// below 1 the true signal moves less than its error on that axis, and its scale is the noise's.
/// A still sensor sits near 0.
pub const MIN_EXCITATION: f64 = 1.0;

/// How well the data determine the fit, and what it leaves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitQuality {
    /// Intervals fitted.
    pub samples: usize,
    /// Condition number of the normal matrix of `[x_PGT, 1]`, each column scaled to unit RMS.
    pub condition_number: f64,
    /// Per axis, `var(x_PGT) / var(x̃ − x_PGT)`: how far the signal moves beyond its error.
    pub excitation: [f64; 3],
    /// RMS of `x̃ − x_PGT` per axis on the training spans.
    pub rms_before: [f64; 3],
    /// RMS of `x̂ − x_PGT` per axis on the training spans.
    pub rms_after: [f64; 3],
    /// RMS of `x̃ − x_PGT` per axis on the validation spans, where there are any.
    pub validation_rms_before: Option<[f64; 3]>,
    /// RMS of `x̂ − x_PGT` per axis on the validation spans.
    pub validation_rms_after: Option<[f64; 3]>,
}

/// What a static calibrator's `model.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// `bias` or `affine`.
    pub kind: StaticKind,
    /// The sensor it calibrates.
    pub sensor: Sensor,
    /// `A`, row-major (the identity for `bias`).
    pub matrix: [[f64; 3]; 3],
    /// `b`, in the sensor's unit.
    pub offset: [f64; 3],
    /// Training data.
    pub train: Vec<DataSpan>,
    /// Validation data: nothing is chosen on it; the fit's RMS there is reported.
    pub validation: Vec<DataSpan>,
    /// How well the data determine the fit.
    pub fit: FitQuality,
    /// Seconds the fit took, preparing the sequences included.
    pub training_time_s: f64,
}

impl StaticMeta {
    /// `A` and `b`.
    pub fn affine(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let m = &self.matrix;
        (Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]), Vector3::from(self.offset))
    }

    /// `x̂ = A x̃ + b`.
    pub fn apply(&self, x: &Vec3) -> Vec3 {
        let (a, b) = self.affine();
        a * x + b
    }

    /// Reads and checks `model.json` of a static calibrator (`path` names it in errors).
    pub fn parse(path: &str, bytes: &[u8]) -> Result<StaticMeta> {
        let meta: StaticMeta =
            serde_json::from_slice(bytes).map_err(|e| Error::file(path, format!("a static calibrator's metadata: {e}")))?;
        if meta.format != FORMAT || meta.version != VERSION {
            return Err(Error::file(
                path,
                format!("format {:?} version {}; this build reads {FORMAT:?} version {VERSION}", meta.format, meta.version),
            ));
        }
        if meta.matrix.iter().flatten().chain(&meta.offset).any(|x| !x.is_finite()) {
            return Err(Error::file(path, "matrix or offset holds NaN or infinite values"));
        }
        if meta.kind == StaticKind::Bias && meta.affine().0 != Matrix3::identity() {
            return Err(Error::file(path, "a bias calibrator's matrix must be the identity"));
        }
        Ok(meta)
    }
}

/// The least-squares fit of `kind` to `(raw, pgt)` pairs of interval values, with its quality;
/// an affine fit the data cannot support is refused with the condition number and the
/// excitation per axis.
///
/// `affine` fits the sensor's own model, `x̃ = G u + c` with `u` the PGT signal, by ordinary
/// least squares of the raw signal on `[u, 1]`, and inverts it: `A = G⁻¹`, `b = −G⁻¹ c`. The noise
/// and vibration are in `x̃`, not in PGT, so this estimate is unbiased; regressing PGT on the raw
/// signal instead (`argmin Σ ‖A x̃ + b − u‖²`, as METHOD.md §5.1 writes it) shrinks `A` towards
/// zero by the noise's share of each axis' variance (errors in the variables): on a multirotor's
/// accelerometer, whose z axis moves little beyond gravity, that bias is larger than the scale
/// errors being fitted (a synthetic flight's test shows it). Both fits are the same where the
/// noise vanishes. It is the forward model that imu_tk and Kalibr estimate too.
pub fn fit(kind: StaticKind, data: &[(&[Vec3], &[Vec3])]) -> std::result::Result<(Matrix3<f64>, Vector3<f64>, FitQuality), String> {
    let pairs = || data.iter().flat_map(|(x, u)| x.iter().zip(u.iter()));
    let n = pairs().count();
    if n < 8 {
        return Err(format!("{n} samples: too few to fit a calibration"));
    }
    let nf = n as f64;
    let (sum_x, sum_u) = pairs().fold((Vector3::zeros(), Vector3::zeros()), |(sx, su), (x, u)| (sx + x, su + u));
    let (mean_x, mean_u) = (sum_x / nf, sum_u / nf);
    // Centred moments: stable where the means are large (gravity), exact in f64 for hours of data.
    let (mut cuu, mut cxu) = (Matrix3::zeros(), Matrix3::zeros());
    let (mut var_u, mut var_e) = (Vector3::zeros(), Vector3::zeros());
    let mean_e = mean_x - mean_u;
    for (x, u) in pairs() {
        let (dx, du) = (x - mean_x, u - mean_u);
        cuu += du * du.transpose();
        cxu += dx * du.transpose();
        var_u += du.component_mul(&du);
        let de = (x - u) - mean_e;
        var_e += de.component_mul(&de);
    }
    let excitation: [f64; 3] = std::array::from_fn(|k| if var_e[k] > 0.0 { var_u[k] / var_e[k] } else { f64::INFINITY });
    // The normal matrix of the regressors [u, 1], equilibrated so that units and offsets do not enter κ.
    let mut normal = Matrix4::zeros();
    let suu = cuu + mean_u * mean_u.transpose() * nf;
    normal.fixed_view_mut::<3, 3>(0, 0).copy_from(&suu);
    normal.fixed_view_mut::<3, 1>(0, 3).copy_from(&sum_u);
    normal.fixed_view_mut::<1, 3>(3, 0).copy_from(&sum_u.transpose());
    normal[(3, 3)] = nf;
    let d = normal.diagonal().map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
    let equilibrated = Matrix4::from_diagonal(&d) * normal * Matrix4::from_diagonal(&d);
    let eigen = SymmetricEigen::new(equilibrated).eigenvalues;
    let (lo, hi) = (eigen.min(), eigen.max());
    let condition_number = if lo > 0.0 { hi / lo } else { f64::INFINITY };

    let (a, b) = match kind {
        StaticKind::Bias => (Matrix3::identity(), mean_u - mean_x),
        StaticKind::Affine => {
            // NaN (no variation at all) counts as weak, not as passing.
            let weak = (0..3).any(|k| excitation[k].is_nan() || excitation[k] < MIN_EXCITATION);
            if condition_number.is_nan() || condition_number > MAX_CONDITION || weak {
                return Err(format!(
                    "an affine fit is refused: the data cannot separate scale from bias. Condition number of the equilibrated normal \
                     matrix {condition_number:.3e} (at most {MAX_CONDITION:e}); excitation var(PGT)/var(error) x {:.3}, y {:.3}, z {:.3} \
                     (at least {MIN_EXCITATION} on every axis: the true signal must move more than its error, which a still \
                     recording, or vibration larger than the motion, does not). Fit `bias` instead",
                    excitation[0], excitation[1], excitation[2]
                ));
            }
            let g = cxu * cuu.try_inverse().ok_or("PGT's covariance is singular: fit `bias` instead")?;
            let a = g.try_inverse().ok_or("the fitted sensor model is singular: fit `bias` instead")?;
            (a, -(a * (mean_x - g * mean_u)))
        }
    };
    let rms_before = rms(data, |x| *x);
    let rms_after = rms(data, |x| a * x + b);
    Ok((
        a,
        b,
        FitQuality {
            samples: n,
            condition_number,
            excitation,
            rms_before,
            rms_after,
            validation_rms_before: None,
            validation_rms_after: None,
        },
    ))
}

/// RMS of `f(x̃) − x_PGT` per axis.
fn rms(data: &[(&[Vec3], &[Vec3])], f: impl Fn(&Vec3) -> Vec3) -> [f64; 3] {
    let (mut sum, mut n) = (Vector3::zeros(), 0usize);
    for (x, y) in data.iter().flat_map(|(x, y)| x.iter().zip(y.iter())) {
        let e = f(x) - y;
        sum += e.component_mul(&e);
        n += 1;
    }
    std::array::from_fn(|k| (sum[k] / n.max(1) as f64).sqrt())
}

/// The interval values of `sensor` (RAW, PGT) inside each span.
pub fn span_data<'a>(prepared: &'a [Prepared], spans: &[Span], sensor: Sensor) -> Vec<(&'a [Vec3], &'a [Vec3])> {
    spans
        .iter()
        .map(|s| {
            let signals = prepared[s.seq].sensor(sensor);
            let r = s.range.start..s.range.end - 1;
            (&signals.raw[r.clone()], &signals.pgt.as_deref().expect("training data has ground truth (Prepared::with_truth)")[r])
        })
        .collect()
}

/// Fits the static calibrator `kind` of `sensor` on `train` (the first `train_span_s` seconds of
/// each when `validation` is empty, as the networks' default split; the rest then validates).
pub fn train(kind: StaticKind, sensor: Sensor, train: &[Sequence], validation: &[Sequence], train_span_s: f64) -> Result<StaticMeta> {
    let started = Instant::now();
    let Some(first) = train.first() else { return Err(Error::file("training data", "no training sequence")) };
    if let Some(both) = train.iter().find(|t| validation.iter().any(|v| v.name == t.name)) {
        return Err(Error::file(&both.source, format!("{} is named for both training and validation", both.name)));
    }
    let sequences: Vec<&Sequence> = train.iter().chain(validation).collect();
    let prepared = sequences.iter().map(|s| Prepared::with_truth(s)).collect::<Result<Vec<_>>>()?;
    let (train_spans, val_spans) = split(&prepared, train.len(), train_span_s);
    let (a, b, mut quality) = fit(kind, &span_data(&prepared, &train_spans, sensor)).map_err(|why| Error::file(&first.source, why))?;
    if !val_spans.is_empty() {
        let val = span_data(&prepared, &val_spans, sensor);
        quality.validation_rms_before = Some(rms(&val, |x| *x));
        quality.validation_rms_after = Some(rms(&val, |x| a * x + b));
    }
    let spans = |spans: &[Span]| spans.iter().map(|s| data_span(sequences[s.seq], &prepared[s.seq], &s.range)).collect();
    Ok(StaticMeta {
        format: FORMAT.to_string(),
        version: VERSION,
        kind,
        sensor,
        matrix: std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)])),
        offset: b.into(),
        train: spans(&train_spans),
        validation: spans(&val_spans),
        fit: quality,
        training_time_s: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn affine_recovers_a_known_error_and_bias_its_mean() {
        let mut s = 7;
        let truth: Vec<Vec3> = (0..5000).map(|_| Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 2.0).collect();
        let c = Matrix3::new(1.01, 0.002, -0.003, 0.001, 0.98, 0.004, -0.002, 0.003, 1.02);
        let bias = Vector3::new(0.02, -0.05, 0.08);
        let raw: Vec<Vec3> = truth.iter().map(|u| c * u + bias).collect();
        let (a, b, q) = fit(StaticKind::Affine, &[(&raw, &truth)]).expect("fits");
        // Without noise the inverse of the error model is exact: A = C⁻¹, b = −C⁻¹ bias.
        let inv = c.try_inverse().expect("invertible");
        assert!((a - inv).amax() < 1e-10, "{a} against {inv}");
        assert!((b + inv * bias).amax() < 1e-10);
        assert!(q.rms_after.iter().all(|&r| r < 1e-10));
        let (a, b, _) = fit(StaticKind::Bias, &[(&raw, &truth)]).expect("fits");
        assert_eq!(a, Matrix3::identity());
        let mean_err = raw.iter().zip(&truth).map(|(r, t)| r - t).sum::<Vector3<f64>>() / 5000.0;
        assert!((b + mean_err).amax() < 1e-12);
    }

    #[test]
    fn a_still_signal_refuses_affine_and_not_bias() {
        let mut s = 3;
        let truth: Vec<Vec3> = (0..5000).map(|_| Vec3::new(0.0, 0.0, 9.81)).collect();
        let raw: Vec<Vec3> =
            truth.iter().map(|u| u + Vec3::new(0.1, -0.05, 0.02) + Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 0.02).collect();
        let why = fit(StaticKind::Affine, &[(&raw, &truth)]).expect_err("refused");
        assert!(why.contains("Condition number") && why.contains("Fit `bias` instead"), "{why}");
        let (_, b, _) = fit(StaticKind::Bias, &[(&raw, &truth)]).expect("a bias fits");
        assert!((b + Vector3::new(0.1, -0.05, 0.02)).amax() < 1e-3);
    }
}
