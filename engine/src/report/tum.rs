//! Trajectories as TUM text (`t tx ty tz qx qy qz qw`, one pose a line), what evo and most SLAM
//! tools read: the ground truth at the IMU times and each integrated `(acc, gyro)` combination
//! of [`Curves`], the same positions ATE compares. The quaternion is world_from_imu (Hamilton,
//! qw last, unit): for a combination, the orientation integrated from its angular-rate variant.

use std::fmt::Write as _;

use nalgebra::{Quaternion, Rotation3, UnitQuaternion};

use super::Curves;
use crate::dataset::Vec3;
use crate::metrics;
use crate::signals::Variant;

/// The ground truth's file: the aligned ground truth, interpolated at the IMU times.
pub const GROUND_TRUTH_FILE: &str = "gt.tum";

/// `acc-NN_gyro-RAW.tum`: acceleration `acc` integrated with angular rate `gyro`, in the
/// figures' labels.
pub fn combo_file_name(acc: Variant, gyro: Variant) -> String {
    format!("acc-{}_gyro-{}.tum", acc.label(), gyro.label())
}

/// Time since the epoch of a sample `time_s` after `start_ns`, ns. `time_s` was computed from
/// whole nanoseconds, so rounding recovers them exactly.
pub fn timestamp_ns(start_ns: i64, time_s: f64) -> i64 {
    start_ns + (time_s * 1e9).round() as i64
}

/// Seconds with nine decimals, written from whole nanoseconds: exact, where an f64 of seconds
/// since the epoch resolves only about 0.2 µs.
pub fn seconds_text(ns: i64) -> String {
    let sign = if ns < 0 { "-" } else { "" };
    let abs = ns.unsigned_abs();
    format!("{sign}{}.{:09}", abs / 1_000_000_000, abs % 1_000_000_000)
}

/// TUM text of one trajectory: a `#` header (evo skips it), then one line per sample, numbers
/// in Rust's shortest round-trip form. The quaternion keeps the hemisphere of the one before
/// (the first with qw ≥ 0), so that interpolating readers never turn the long way round.
pub fn text(what: &str, start_ns: i64, time_s: &[f64], position_in_world: &[Vec3], world_from_imu: &[Rotation3<f64>]) -> String {
    let mut s = format!("# {what}\n# timestamp[s] tx ty tz[m] qx qy qz qw (world_from_imu, Hamilton)\n");
    let mut previous: Option<Quaternion<f64>> = None;
    for ((&t, p), r) in time_s.iter().zip(position_in_world).zip(world_from_imu) {
        // Normalised again: a long product of increments leaves the matrix a hair off SO(3).
        let mut q = UnitQuaternion::from_rotation_matrix(r).into_inner().normalize();
        let flip = match previous {
            Some(prev) => q.coords.dot(&prev.coords) < 0.0,
            None => q.w < 0.0,
        };
        if flip {
            q = -q;
        }
        previous = Some(q);
        let c = q.coords;
        let _ = writeln!(s, "{} {} {} {} {} {} {} {}", seconds_text(timestamp_ns(start_ns, t)), p[0], p[1], p[2], c[0], c[1], c[2], c[3]);
    }
    s
}

/// The ground truth and every integrated combination of `curves` (sequence start `start_ns`),
/// as `(file name, TUM text)`: [`GROUND_TRUTH_FILE`] first, then the combinations in the
/// figures' order.
pub fn files(curves: &Curves, start_ns: i64) -> Vec<(String, String)> {
    let t = &curves.time_s;
    let mut out = vec![(
        GROUND_TRUTH_FILE.to_string(),
        text("ground truth at the IMU times", start_ns, t, &curves.position_truth, &curves.orientation_truth),
    )];
    for ((acc, gyro), position) in &curves.position {
        let Some(orientation) = curves.orientation.get(gyro) else { continue };
        let what = format!("acceleration {acc} integrated with angular rate {gyro} from the ground-truth state at the first sample");
        out.push((combo_file_name(*acc, *gyro), text(&what, start_ns, t, position, orientation)));
    }
    out
}

/// The last timestamp inside ATE's span, ns: `evo_ape … --t_end <it>` compares the poses ATE
/// averages over (evo keeps timestamps ≤ t_end; the same text parses to the same number).
pub fn ate_end_ns(curves: &Curves, start_ns: i64) -> Option<i64> {
    let last = metrics::ate_samples(&curves.time_s).checked_sub(1)?;
    curves.time_s.get(last).map(|&t| timestamp_ns(start_ns, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_exact_nanoseconds() {
        assert_eq!(seconds_text(1_403_715_273_262_142_976), "1403715273.262142976");
        assert_eq!(seconds_text(5), "0.000000005");
        assert_eq!(seconds_text(-1_500_000_000), "-1.500000000");
        let start = 1_403_715_273_262_142_976;
        let later = start + 59_999_999_999;
        assert_eq!(timestamp_ns(start, (later - start) as f64 * 1e-9), later);
    }

    #[test]
    fn one_line_per_pose_with_unit_quaternions_on_one_hemisphere() {
        let rotations: Vec<Rotation3<f64>> = (0..5).map(|k| Rotation3::new(Vec3::new(0.0, 0.0, 1.5 * k as f64))).collect();
        let positions: Vec<Vec3> = (0..5).map(|k| Vec3::new(0.1 * k as f64, -2.0, 1.0 / 3.0)).collect();
        let time: Vec<f64> = (0..5).map(|k| k as f64 * 0.005).collect();
        let s = text("test", 10_000_000_000, &time, &positions, &rotations);
        let lines: Vec<&str> = s.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(lines.len(), 5);
        let mut previous: Option<[f64; 4]> = None;
        for (k, line) in lines.iter().enumerate() {
            assert!(line.starts_with(&format!("10.{:09} ", k * 5_000_000)), "{line}");
            let row: Vec<f64> = line.split(' ').map(|x| x.parse().expect("number")).collect();
            assert_eq!(row.len(), 8);
            assert_eq!(row[3], 1.0 / 3.0, "shortest round-trip text");
            let q = [row[4], row[5], row[6], row[7]];
            assert!((q.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-12);
            // Rotation about z by 1.5 k rad: (0, 0, ±sin, ±cos) of half the angle.
            let half = 0.75 * k as f64;
            assert!((q[2].abs() - half.sin().abs()).abs() < 1e-12 && (q[3].abs() - half.cos().abs()).abs() < 1e-12, "{q:?}");
            if let Some(p) = previous {
                assert!(p.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>() >= 0.0, "no sign jump at {k}");
            } else {
                assert!(q[3] >= 0.0);
            }
            previous = Some(q);
        }
    }

    #[test]
    fn files_name_the_ground_truth_and_each_combination() {
        let n = 3;
        let mut curves = Curves {
            time_s: vec![0.0, 30.0, 61.0],
            position_truth: vec![Vec3::zeros(); n],
            orientation_truth: vec![Rotation3::identity(); n],
            ..Curves::default()
        };
        curves.position.insert((Variant::Nn, Variant::Raw), vec![Vec3::zeros(); n]);
        curves.orientation.insert(Variant::Raw, vec![Rotation3::identity(); n]);
        let names: Vec<String> = files(&curves, 0).into_iter().map(|(name, _)| name).collect();
        assert_eq!(names, ["gt.tum", "acc-NN_gyro-RAW.tum"]);
        assert_eq!(ate_end_ns(&curves, 7), Some(30_000_000_007), "61 s is outside ATE's 60 s");
    }
}
