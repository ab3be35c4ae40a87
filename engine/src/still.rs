//! Still spans of an IMU recording: where it lay at rest, found from the IMU alone (no ground
//! truth), for noise characterisation (the Allan deviation of the raw signal) and for gravity
//! alignment.
//!
//! A window is still when, over it, every gyroscope axis and every accelerometer axis varies
//! less than the rule's bounds (standard deviation) and the mean specific force is gravity's
//! magnitude; a sample is still when a still window holds it, and a span is a run of still
//! samples without a gap in the sampling, at least the rule's minimum long.

use nalgebra::Rotation3;
use serde::{Deserialize, Serialize};

use crate::dataset::Imu;
use crate::Vec3;

/// What counts as still.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StillRule {
    /// Length of the sliding window, s.
    pub window_s: f64,
    /// Largest standard deviation of any gyroscope axis over a window, rad/s: about 8× the
    /// white noise of an ADIS16448 at 200 Hz (2.4·10⁻³ rad/s per sample).
    pub gyro_std_max: f64,
    /// Largest standard deviation of any accelerometer axis over a window, m/s²: about 3× an
    /// ADIS16448's at 200 Hz (0.028 m/s²); spinning rotors on the ground shake it by 0.2–1 m/s².
    pub acc_std_max: f64,
    /// Largest distance of the window's mean specific-force magnitude from 9.81 m/s², m/s²:
    /// wide enough for the accelerometer's bias to wander over a long still log (an
    /// ADIS16448's 3·10⁻³ m/s³/√Hz is 0.25 m/s² per axis, 1σ, over two hours), narrow enough
    /// to refuse a steady pull other than gravity.
    pub gravity_tolerance: f64,
    /// Shortest span reported, s.
    pub min_span_s: f64,
}

impl Default for StillRule {
    fn default() -> Self {
        StillRule { window_s: 1.0, gyro_std_max: 0.02, acc_std_max: 0.1, gravity_tolerance: 1.0, min_span_s: 2.0 }
    }
}

impl StillRule {
    /// The rule in words, with its thresholds.
    pub fn describe(&self) -> String {
        format!(
            "still: every {} s window in which each gyroscope axis varies by at most {} rad/s and each accelerometer axis by at most {} m/s² (standard deviations), and the mean specific force is within {} m/s² of 9.81; spans of at least {} s, broken at gaps in the sampling",
            self.window_s, self.gyro_std_max, self.acc_std_max, self.gravity_tolerance, self.min_span_s
        )
    }
}

/// One still span: samples `start..end` of the IMU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StillSpan {
    pub start: usize,
    pub end: usize,
    /// Its start and end, s from the first sample.
    pub start_s: f64,
    pub end_s: f64,
}

impl StillSpan {
    /// Its length, s.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// The still spans of `imu` by `rule`, oldest first: O(n) whatever the window, the window's sums rolled.
pub fn still_spans(imu: &Imu, rule: &StillRule) -> Vec<StillSpan> {
    let n = imu.timestamp_ns.len();
    if n < 3 {
        return Vec::new();
    }
    let dt_s = crate::dataset::median_dt_s(&imu.timestamp_ns);
    let w = ((rule.window_s / dt_s).round() as usize).max(2);
    if w > n {
        return Vec::new();
    }
    let gap_ns = (crate::allan::GAP_FACTOR * dt_s * 1e9) as i64;
    let is_gap = |k: usize| imu.timestamp_ns[k] - imu.timestamp_ns[k - 1] > gap_ns;
    // The window's sums, rolled one sample at a time: memory beyond the IMU's stays one
    // counter per sample. The rounding a roll accumulates (about ε·Σx²·√n) stays many orders
    // below the thresholds' w·σ².
    let mut window = Sums { origin: std::array::from_fn(|c| channel(imu, 0, c)), ..Sums::default() };
    for k in 0..w {
        window.roll(imu, k, 1.0);
    }
    let mut gaps = (1..w).filter(|&k| is_gap(k)).count();
    // Coverage of still windows: +1 where one starts, −1 past its end.
    let mut cover = vec![0i32; n + 1];
    for i in 0..=n - w {
        let j = i + w;
        if i > 0 {
            window.roll(imu, i - 1, -1.0);
            window.roll(imu, j - 1, 1.0);
            gaps = gaps + usize::from(is_gap(j - 1)) - usize::from(is_gap(i));
        }
        let std = |c: usize| {
            let mean = window.sum[c] / w as f64;
            (window.sq[c] / w as f64 - mean * mean).max(0.0).sqrt()
        };
        let calm = (0..3).all(|c| std(c) <= rule.gyro_std_max) && (3..6).all(|c| std(c) <= rule.acc_std_max);
        let gravity = (window.norm / w as f64 - crate::base::GRAVITY_IN_WORLD.norm()).abs() <= rule.gravity_tolerance;
        if calm && gravity && gaps == 0 {
            cover[i] += 1;
            cover[j] -= 1;
        }
    }
    let t0 = imu.timestamp_ns[0];
    let time_s = |k: usize| (imu.timestamp_ns[k] - t0) as f64 * 1e-9;
    let mut spans = Vec::new();
    let mut depth = 0;
    let mut start = None;
    for (k, c) in cover.iter().enumerate() {
        depth += c;
        let still = k < n && depth > 0 && !(start.is_some() && is_gap(k));
        match (still, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                let span = StillSpan { start: s, end: k, start_s: time_s(s), end_s: time_s(k - 1) + dt_s };
                if span.duration_s() >= rule.min_span_s {
                    spans.push(span);
                }
                start = (k < n && depth > 0).then_some(k);
            }
            _ => {}
        }
    }
    spans
}

/// Where dead reckoning without ground truth starts: world_from_imu levelled by the mean specific
/// force over a still span (of one window at least) that starts within the first second
/// (gravity up, yaw unobservable and so that of the shortest rotation), else the identity; with
/// that said in words.
pub fn gravity_start(imu: &Imu, rule: &StillRule) -> (Rotation3<f64>, String) {
    let spans = still_spans(imu, &StillRule { min_span_s: rule.window_s, ..*rule });
    let Some(span) = spans.first().filter(|s| s.start_s <= 1.0) else {
        return (
            Rotation3::identity(),
            "dead-reckoned from the identity (no still start to level by gravity): unverifiable without ground truth".to_string(),
        );
    };
    let mean = imu.acc_m_s2[span.start..span.end].iter().sum::<Vec3>() / (span.end - span.start) as f64;
    let start =
        Rotation3::rotation_between(&mean, &Vec3::z()).unwrap_or_else(|| Rotation3::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI));
    let how = format!(
        "dead-reckoned from gravity levelled over the still start ({:.1}–{:.1} s; yaw unobservable, set by the shortest rotation): unverifiable without ground truth",
        span.start_s, span.end_s
    );
    (start, how)
}

/// A window's sums of each channel's values and squares (about `origin`, the first sample, for
/// precision) and of |a|.
#[derive(Default)]
struct Sums {
    origin: [f64; 6],
    sum: [f64; 6],
    sq: [f64; 6],
    norm: f64,
}

impl Sums {
    /// Adds sample `k` (`sign` 1) or takes it out (−1).
    fn roll(&mut self, imu: &Imu, k: usize, sign: f64) {
        for c in 0..6 {
            let x = channel(imu, k, c) - self.origin[c];
            self.sum[c] += sign * x;
            self.sq[c] += sign * x * x;
        }
        self.norm += sign * imu.acc_m_s2[k].norm();
    }
}

/// Channel `c` of sample `k`: gyroscope x y z, then accelerometer x y z.
fn channel(imu: &Imu, k: usize, c: usize) -> f64 {
    if c < 3 {
        imu.gyro_rad_s[k][c]
    } else {
        imu.acc_m_s2[k][c - 3]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::synthetic::{generate, SyntheticConfig};

    /// `seconds` of 200 Hz samples from `at(t)`: (angular rate, specific force).
    fn imu(seconds: f64, at: impl Fn(f64) -> (Vec3, Vec3)) -> Imu {
        let n = (seconds * 200.0) as usize;
        let mut imu = Imu { timestamp_ns: Vec::new(), gyro_rad_s: Vec::new(), acc_m_s2: Vec::new() };
        for k in 0..n {
            let t = k as f64 / 200.0;
            let (w, a) = at(t);
            imu.timestamp_ns.push(1_000_000_000 + k as i64 * 5_000_000);
            imu.gyro_rad_s.push(w);
            imu.acc_m_s2.push(a);
        }
        imu
    }

    /// A synthetic unit lying still (its noise and bias included) is one span, end to end.
    #[test]
    fn a_still_recording_is_one_span() {
        let seq = generate(&SyntheticConfig { duration_s: 30.0, motion: 0.0, ..SyntheticConfig::adis16448(3) });
        let imu = seq.imu.expect("imu");
        let spans = still_spans(&imu, &StillRule::default());
        assert_eq!(spans.len(), 1, "{spans:?}");
        assert_eq!((spans[0].start, spans[0].end), (0, imu.timestamp_ns.len()));
        assert!((spans[0].duration_s() - 30.0).abs() < 0.01, "{spans:?}");
    }

    /// A lively synthetic flight has no still span.
    #[test]
    fn a_flight_is_not_still() {
        let seq = generate(&SyntheticConfig { duration_s: 60.0, ..SyntheticConfig::adis16448(4) });
        assert!(still_spans(&seq.imu.expect("imu"), &StillRule::default()).is_empty());
    }

    /// Still, turning, still: two spans, their edges within a window of the motion's.
    #[test]
    fn spans_end_where_motion_starts_and_break_at_gaps() {
        let g = Vec3::new(0.0, 0.0, 9.81);
        let turning = |t: f64| (5.0..10.0).contains(&t);
        let mut imu = imu(15.0, |t| (if turning(t) { Vec3::new(0.0, 0.0, 0.5 * (3.0 * t).sin()) } else { Vec3::zeros() }, g));
        let rule = StillRule::default();
        let spans = still_spans(&imu, &rule);
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert!(spans[0].start_s == 0.0 && (spans[0].end_s - 5.0).abs() <= rule.window_s, "{spans:?}");
        assert!((spans[1].start_s - 10.0).abs() <= rule.window_s && (spans[1].end_s - 15.0).abs() < 0.01, "{spans:?}");
        // A second missing in the first span splits it; a span under min_span_s is dropped.
        let at = 200;
        for t in &mut imu.timestamp_ns[at..] {
            *t += 1_000_000_000;
        }
        let spans = still_spans(&imu, &rule);
        assert_eq!(spans.len(), 2, "the 1 s before the gap is too short to keep: {spans:?}");
        assert_eq!(spans[0].start, at, "{spans:?}");
        // Tilted but still is still; a constant pull other than gravity is not.
        let tilted = self::imu(5.0, |_| (Vec3::zeros(), Vec3::new(0.0, 9.81 * 0.6, 9.81 * 0.8)));
        assert_eq!(still_spans(&tilted, &rule).len(), 1);
        let pulled = self::imu(5.0, |_| (Vec3::zeros(), Vec3::new(0.0, 0.0, 11.5)));
        assert!(still_spans(&pulled, &rule).is_empty());
    }
}
