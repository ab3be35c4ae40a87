//! Pose-only ground truth: velocity and a smoothed orientation from noisy poses, and the noise
//! floor that leaves in PGT.
//!
//! PGT differences the ground truth sample to sample (METHOD.md §2), so any noise in the poses
//! is divided by Δt, and by Δt² for acceleration: at 200 Hz, 0.1° of motion-capture jitter is
//! 0.5 rad/s of angular-rate noise and 1 mm is metres per second squared. Both are fitted
//! locally instead: a weighted least-squares polynomial around each state (a Savitzky–Golay
//! filter that tolerates uneven timestamps). The weights taper to nearly zero at the window's
//! edge (biweight): with a uniform window each state entering or leaving it jumps the fit, and
//! differencing turns those jumps into noise again (about 1.5 times more at equal width).

use nalgebra::{SMatrix, SVector, UnitQuaternion};

use super::Vec3;

/// Weighted local polynomial of `N − 1` degrees around each state: the fitted value or slope at
/// the state as weights on its neighbours (the filter's equivalent kernel).
struct LocalFit {
    time_s: Vec<f64>,
    half_window_s: f64,
    /// Median interval: the taper reaches zero one interval past the window's edge, so the
    /// outermost states still count.
    median_dt_s: f64,
}

impl LocalFit {
    fn new(timestamp_ns: &[i64], half_window_s: f64) -> LocalFit {
        let time_s: Vec<f64> = timestamp_ns.iter().map(|&t| (t - timestamp_ns[0]) as f64 * 1e-9).collect();
        LocalFit { time_s, half_window_s, median_dt_s: super::median_dt_s(timestamp_ns) }
    }

    /// `(first, weights)` for state `i`: coefficient `which` (0: value, 1: slope per second) of
    /// the fit is `Σ weights[k] · y[first + k]`. Fewer than `N` states in the window: the nearest
    /// `N`, unweighted.
    fn kernel<const N: usize>(&self, i: usize, which: usize) -> (usize, Vec<f64>) {
        if self.half_window_s <= 0.0 && which == 0 {
            return (i, vec![1.0]); // no window: the value as it is
        }
        let t = &self.time_s;
        let n = t.len();
        let lo = t.partition_point(|&x| x < t[i] - self.half_window_s);
        let hi = t.partition_point(|&x| x <= t[i] + self.half_window_s).saturating_sub(1).max(i);
        let (lo, hi, reach, taper) = if hi + 1 - lo >= N {
            (lo, hi, self.half_window_s + self.median_dt_s, true)
        } else {
            let lo = i.saturating_sub(N / 2).min(n.saturating_sub(N));
            let hi = (lo + N - 1).min(n - 1);
            let reach = (t[hi] - t[i]).max(t[i] - t[lo]).max(f64::MIN_POSITIVE);
            (lo, hi, reach, false)
        };
        let basis = |tau: f64| SVector::<f64, N>::from_fn(|k, _| (tau / reach).powi(k as i32));
        let weight = |tau: f64| if taper { (1.0 - (tau / reach).powi(2)).max(0.0).powi(2) } else { 1.0 };
        let mut m = SMatrix::<f64, N, N>::zeros();
        for j in lo..=hi {
            let tau = t[j] - t[i];
            let x = basis(tau);
            m += weight(tau) * x * x.transpose();
        }
        let Some(inv) = m.try_inverse() else {
            // Too few distinct times to fit: the state itself for a value, no slope.
            let mut w = vec![0.0; hi + 1 - lo];
            if which == 0 {
                w[i - lo] = 1.0;
            }
            return (lo, w);
        };
        let row = inv.row(which).clone_owned();
        let per_unit = reach.powi(which as i32);
        (lo, (lo..=hi).map(|j| weight(t[j] - t[i]) * (row * basis(t[j] - t[i]))[0] / per_unit).collect())
    }
}

/// Degree of the velocity fit: its slope (a quadratic's, the same as a line's on a symmetric window).
const VELOCITY_TERMS: usize = 3;
/// Degree of the orientation fit: a quartic, whose value passes the faster rotations of a MAV
/// (98 % at 3 Hz over ±0.2 s) where a quadratic of equal noise would flatten them.
const ORIENTATION_TERMS: usize = 5;

/// Smoothing differentiator: the slope at each state of a weighted least-squares quadratic fitted
/// to the positions within ±`half_window_s`. Plain finite differences would turn millimetre
/// noise at 200 Hz into metres per second squared once PGT acceleration differentiates again.
pub fn differentiate(timestamp_ns: &[i64], position: &[Vec3], half_window_s: f64) -> Vec<Vec3> {
    let fit = LocalFit::new(timestamp_ns, half_window_s);
    (0..timestamp_ns.len())
        .map(|i| {
            let (lo, w) = fit.kernel::<VELOCITY_TERMS>(i, 1);
            w.iter().enumerate().map(|(k, &w)| w * position[lo + k]).sum()
        })
        .collect()
}

/// Orientation smoothed as positions are: at each state `c`, the rotation vectors
/// `Log(R_cᵀ R_j)` of its neighbours within ±`half_window_s` are fitted with a weighted local
/// quartic, and the fit's value at `c` corrects it: `R̂_c = R_c Exp(fit(0))`. Exact for any
/// rotation at constant body rate, and for slow changes of it.
/// A window of 0 leaves the orientation as it is.
pub fn smooth_orientation(timestamp_ns: &[i64], orientation: &[UnitQuaternion<f64>], half_window_s: f64) -> Vec<UnitQuaternion<f64>> {
    if half_window_s <= 0.0 {
        return orientation.to_vec();
    }
    let fit = LocalFit::new(timestamp_ns, half_window_s);
    (0..timestamp_ns.len())
        .map(|c| {
            let (lo, w) = fit.kernel::<ORIENTATION_TERMS>(c, 0);
            let centre = orientation[c];
            let correction: Vec3 = w.iter().enumerate().map(|(k, &w)| w * relative(&centre, &orientation[lo + k])).sum();
            centre * UnitQuaternion::from_scaled_axis(correction)
        })
        .collect()
}

/// `Log(aᵀ b)` on the shorter arc.
fn relative(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> Vec3 {
    let mut delta = a.inverse() * b;
    if delta.w < 0.0 {
        delta = UnitQuaternion::new_unchecked(-delta.into_inner());
    }
    delta.scaled_axis()
}

/// What noise pose-only ground truth leaves in PGT, per axis (RMS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PgtNoiseFloor {
    /// Estimated white noise of the positions, m.
    pub position_m: f64,
    /// Estimated white noise of the orientations (per axis of the rotation vector), rad.
    pub rotation_rad: f64,
    /// What that noise becomes in PGT acceleration after the smoothing, m/s².
    pub acc_m_s2: f64,
    /// What it becomes in PGT angular rate after the smoothing, rad/s.
    pub gyro_rad_s: f64,
    /// What it becomes in PGT angular rate with the orientation left unsmoothed, rad/s.
    pub gyro_unsmoothed_rad_s: f64,
}

/// Orientation is smoothed only where its estimated noise would leave more than this in PGT
/// angular rate unsmoothed (RMS per axis), rad/s. Below it, sample-to-sample jitter is mostly
/// true fast rotation that the IMU also sees: EuRoC's estimator-made pose files jitter by about
/// 0.002° (0.01 rad/s at 200 Hz), and smoothing them at ±0.2 s raises the variance of RAW − PGT
/// angular rate up to fourfold, where removing noise would lower it. Raw motion capture (0.1°:
/// 0.5 rad/s) is far above it.
pub const SMOOTH_ORIENTATION_ABOVE_RAD_S: f64 = 0.05;

/// Estimates the pose noise from second differences (white noise σ gives `x_{k+1} − 2x_k +
/// x_{k−1}` a spread of √6 σ, smooth motion almost none at 100 Hz and more; a median keeps it
/// robust), and carries it through the smoothers' kernels and PGT's differencing. Where the
/// motion between states is large (low rates), the estimate is an upper bound.
pub fn noise_floor(
    timestamp_ns: &[i64],
    position: &[Vec3],
    orientation: &[UnitQuaternion<f64>],
    velocity_half_window_s: f64,
    orientation_half_window_s: f64,
) -> Option<PgtNoiseFloor> {
    let n = timestamp_ns.len();
    if n < 2 * ORIENTATION_TERMS + 2 {
        return None;
    }
    let robust_sigma = |mut d2: Vec<f64>| -> f64 {
        let mid = d2.len() / 2;
        1.4826 * *d2.select_nth_unstable_by(mid, f64::total_cmp).1 / 6f64.sqrt()
    };
    let abs = |v: Vec3| [v.x.abs(), v.y.abs(), v.z.abs()];
    let position_m = robust_sigma((1..n - 1).flat_map(|k| abs(position[k + 1] - 2.0 * position[k] + position[k - 1])).collect());
    let rotation_rad = robust_sigma(
        (1..n - 1)
            .flat_map(|k| abs(relative(&orientation[k], &orientation[k + 1]) - relative(&orientation[k - 1], &orientation[k])))
            .collect(),
    );
    // Gain of "smooth, then difference over Δt" for unit white noise, at a state in the middle.
    let gain = |fit: &LocalFit, kernel: &dyn Fn(usize) -> (usize, Vec<f64>)| -> f64 {
        let i = n / 2;
        let ((lo0, w0), (lo1, w1)) = (kernel(i), kernel(i + 1));
        let (lo, hi) = (lo0.min(lo1), (lo0 + w0.len()).max(lo1 + w1.len()));
        let at = |lo: usize, w: &[f64], j: usize| j.checked_sub(lo).and_then(|k| w.get(k)).copied().unwrap_or(0.0);
        let sum_sq: f64 = (lo..hi).map(|j| (at(lo1, &w1, j) - at(lo0, &w0, j)).powi(2)).sum();
        sum_sq.sqrt() / (fit.time_s[i + 1] - fit.time_s[i])
    };
    let velocity_fit = LocalFit::new(timestamp_ns, velocity_half_window_s);
    let orientation_fit = LocalFit::new(timestamp_ns, orientation_half_window_s);
    let acc_gain = gain(&velocity_fit, &|i| velocity_fit.kernel::<VELOCITY_TERMS>(i, 1));
    let gyro_gain = gain(&orientation_fit, &|i| orientation_fit.kernel::<ORIENTATION_TERMS>(i, 0));
    let unsmoothed_gain = std::f64::consts::SQRT_2 / (orientation_fit.time_s[n / 2 + 1] - orientation_fit.time_s[n / 2]);
    Some(PgtNoiseFloor {
        position_m,
        rotation_rad,
        acc_m_s2: position_m * acc_gain,
        gyro_rad_s: rotation_rad * gyro_gain,
        gyro_unsmoothed_rad_s: rotation_rad * unsmoothed_gain,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uneven_stamps(n: i64) -> Vec<i64> {
        (0..n).map(|i| i * 5_000_000 + if i % 3 == 0 { 700_000 } else { 0 }).collect()
    }

    #[test]
    fn quadratic_motion_is_differentiated_exactly() {
        let ts = uneven_stamps(400);
        let p: Vec<Vec3> = ts
            .iter()
            .map(|&t| {
                let t = t as f64 * 1e-9;
                Vec3::new(1.0 + 2.0 * t, -t * t, 0.5 * t * t + t)
            })
            .collect();
        let v = differentiate(&ts, &p, 0.1);
        for (i, &t) in ts.iter().enumerate() {
            let t = t as f64 * 1e-9;
            let want = Vec3::new(2.0, -2.0 * t, t + 1.0);
            assert!((v[i] - want).norm() < 1e-8, "{i}: {} vs {want}", v[i]);
        }
    }

    #[test]
    fn constant_rate_rotation_is_kept_exactly() {
        let ts = uneven_stamps(300);
        let w = Vec3::new(0.4, -1.1, 2.3);
        let start = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let q: Vec<UnitQuaternion<f64>> = ts.iter().map(|&t| start * UnitQuaternion::from_scaled_axis(w * (t as f64 * 1e-9))).collect();
        let smoothed = smooth_orientation(&ts, &q, 0.2);
        let worst = q.iter().zip(&smoothed).map(|(a, b)| a.angle_to(b)).fold(0.0, f64::max);
        assert!(worst < 1e-9, "moved by {worst} rad");
    }

    #[test]
    fn few_states_fall_back_to_the_nearest_ones() {
        // 20 Hz with a ±0.05 s window: fewer states than terms; a line is still differentiated.
        let ts: Vec<i64> = (0..10).map(|i| i * 50_000_000).collect();
        let p: Vec<Vec3> = ts.iter().map(|&t| Vec3::new(3.0 * t as f64 * 1e-9, 0.0, 1.0)).collect();
        let v = differentiate(&ts, &p, 0.05);
        assert!(v.iter().all(|v| (v - Vec3::new(3.0, 0.0, 0.0)).norm() < 1e-9), "{v:?}");
        let q = vec![UnitQuaternion::identity(); 10];
        assert!(smooth_orientation(&ts, &q, 0.05).iter().all(|r| r.angle() < 1e-12));
    }

    #[test]
    fn noise_floor_follows_the_pose_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let ts: Vec<i64> = (0..4000).map(|i| i * 5_000_000).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (sp, sr) = (1e-3, 0.1f64.to_radians());
        let mut draw = |s: f64| {
            let d = Normal::new(0.0, s).expect("normal");
            Vec3::new(d.sample(&mut rng), d.sample(&mut rng), d.sample(&mut rng))
        };
        let p: Vec<Vec3> = ts.iter().map(|_| draw(sp)).collect();
        let q: Vec<UnitQuaternion<f64>> = ts.iter().map(|_| UnitQuaternion::from_scaled_axis(draw(sr))).collect();
        let floor = noise_floor(&ts, &p, &q, 0.1, 0.2).expect("enough states");
        assert!((floor.position_m / sp - 1.0).abs() < 0.1, "{floor:?}");
        assert!((floor.rotation_rad / sr - 1.0).abs() < 0.1, "{floor:?}");
        // The smoothed, differenced noise itself, against the predicted floor.
        let v = differentiate(&ts, &p, 0.1);
        let acc: Vec<f64> = v.windows(2).flat_map(|w| ((w[1] - w[0]) / 0.005).iter().copied().collect::<Vec<_>>()).collect();
        let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        let inner = 100..acc.len() - 100;
        assert!((rms(&acc[inner.clone()]) / floor.acc_m_s2 - 1.0).abs() < 0.1, "{} vs {floor:?}", rms(&acc[inner]));
        let s = smooth_orientation(&ts, &q, 0.2);
        let gyro: Vec<f64> = s.windows(2).flat_map(|w| (relative(&w[0], &w[1]) / 0.005).iter().copied().collect::<Vec<_>>()).collect();
        let inner = 100..gyro.len() - 100;
        assert!((rms(&gyro[inner.clone()]) / floor.gyro_rad_s - 1.0).abs() < 0.1, "{} vs {floor:?}", rms(&gyro[inner]));
    }
}
