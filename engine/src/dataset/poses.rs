//! Velocity for pose-only ground truth.

use nalgebra::{Matrix3, Vector3};

use super::Vec3;

/// Smoothing differentiator: the slope at each state of a least-squares quadratic fitted to the
/// positions within ±`half_window_s` (a Savitzky–Golay derivative that tolerates uneven
/// timestamps). Plain finite differences would turn millimetre noise at 200 Hz into metres per
/// second squared once PGT acceleration differentiates again.
pub fn differentiate(timestamp_ns: &[i64], position: &[Vec3], half_window_s: f64) -> Vec<Vec3> {
    let n = timestamp_ns.len();
    let t = |i: usize| (timestamp_ns[i] - timestamp_ns[0]) as f64 * 1e-9;
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let ti = t(i);
        while t(lo) < ti - half_window_s {
            lo += 1;
        }
        while hi + 1 < n && t(hi + 1) <= ti + half_window_s {
            hi += 1;
        }
        // Fewer than three points: widen to the nearest three.
        let (a, b) = if hi - lo >= 2 {
            (lo, hi)
        } else {
            let a = i.saturating_sub(1).min(n.saturating_sub(3));
            (a, (a + 2).min(n - 1))
        };
        out.push(slope_at(ti, (a..=b).map(|j| (t(j), position[j]))));
    }
    out
}

fn slope_at(t0: f64, points: impl Iterator<Item = (f64, Vec3)>) -> Vec3 {
    let mut m = Matrix3::zeros();
    let mut rhs = [Vector3::zeros(); 3];
    for (t, p) in points {
        let tau = t - t0;
        let basis = Vector3::new(1.0, tau, tau * tau);
        m += basis * basis.transpose();
        for axis in 0..3 {
            rhs[axis] += basis * p[axis];
        }
    }
    match m.try_inverse() {
        Some(inv) => Vec3::new((inv * rhs[0])[1], (inv * rhs[1])[1], (inv * rhs[2])[1]),
        None => Vec3::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_motion_is_differentiated_exactly() {
        let ts: Vec<i64> = (0..400).map(|i| i * 5_000_000 + if i % 3 == 0 { 700_000 } else { 0 }).collect();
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
}
