//! Time alignment (METHOD.md §3): crop IMU and ground truth to their common span and interpolate
//! the ground truth at each IMU timestamp (linear; slerp on the shorter arc for orientation).

use nalgebra::{Rotation3, UnitQuaternion};

use crate::dataset::{GroundTruth, GroundTruthKind, Imu, Vec3};
use crate::error::{Error, Result};

/// A rigid-body trajectory sampled at IMU times: what integration produces and is compared to.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    /// Orientation world_from_imu.
    pub world_from_imu: Vec<Rotation3<f64>>,
    /// Velocity in the world frame, m/s.
    pub velocity_in_world: Vec<Vec3>,
    /// Position in the world frame, m.
    pub position_in_world: Vec<Vec3>,
}

/// IMU samples and ground truth on one clock: `n` IMU timestamps inside the ground truth's span
/// (every sample, and no truth, for an IMU-only recording).
#[derive(Debug, Clone)]
pub struct Aligned {
    /// Timestamp of the first kept IMU sample, ns.
    pub start_ns: i64,
    /// Time of each sample from `start_ns`, s.
    pub time_s: Vec<f64>,
    /// `time_s[k + 1] − time_s[k]`, s (n − 1 intervals).
    pub dt_s: Vec<f64>,
    /// Raw angular rate at each sample, rad/s.
    pub gyro_raw: Vec<Vec3>,
    /// Raw specific force at each sample, m/s².
    pub acc_raw: Vec<Vec3>,
    /// Ground truth interpolated at each sample; `None` for an IMU-only recording.
    pub truth: Option<Trajectory>,
    /// Provided gyroscope bias at each sample, where the ground truth has it.
    pub gyro_bias: Option<Vec<Vec3>>,
    /// Provided accelerometer bias at each sample, where the ground truth has it.
    pub acc_bias: Option<Vec<Vec3>>,
    /// Whether the ground truth was full or pose-only; `None` for an IMU-only recording.
    pub ground_truth_kind: Option<GroundTruthKind>,
    /// IMU samples dropped before and after the ground truth's span.
    pub cropped: (usize, usize),
}

impl Aligned {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }
    /// Whether there is no sample (never true for a value `align` returned).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0)
    }
    /// Median sample interval, s: converts window lengths in seconds to sample lags.
    pub fn median_dt_s(&self) -> f64 {
        let mut dts = self.dt_s.clone();
        let mid = dts.len() / 2;
        *dts.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}

/// The IMU samples inside the ground truth's span, `first..end`: an error naming both spans
/// where there are fewer than two (no overlap, at either end), which [`align`] also gives.
pub fn overlap(imu: &Imu, gt: &GroundTruth) -> Result<std::ops::Range<usize>> {
    let (Some(&gt_first), Some(&gt_last)) = (gt.timestamp_ns.first(), gt.timestamp_ns.last()) else {
        return Err(Error::file(&gt.source, "no ground-truth states"));
    };
    let first = imu.timestamp_ns.partition_point(|&t| t < gt_first);
    let end = imu.timestamp_ns.partition_point(|&t| t <= gt_last);
    // Fewer than two IMU samples inside the ground truth's span is no overlap, whether the IMU
    // lies before it, after it, or around it with a gap covering it.
    if end < first + 2 {
        let (i0, i1) = (imu.timestamp_ns[0], imu.timestamp_ns[imu.timestamp_ns.len() - 1]);
        let inside = end.saturating_sub(first);
        return Err(Error::file(
            &gt.source,
            format!(
                "IMU ({:.3} to {:.3} s) and ground truth ({:.3} to {:.3} s) do not overlap: {inside} IMU sample{} inside the ground truth's span, at least 2 needed (times in seconds since the epoch)",
                i0 as f64 * 1e-9,
                i1 as f64 * 1e-9,
                gt_first as f64 * 1e-9,
                gt_last as f64 * 1e-9,
                if inside == 1 { "" } else { "s" }
            ),
        ));
    }
    Ok(first..end)
}

/// Crops `imu` to the span of `gt` and interpolates `gt` at every kept IMU timestamp.
pub fn align(imu: &Imu, gt: &GroundTruth) -> Result<Aligned> {
    let std::ops::Range { start: first, end } = overlap(imu, gt)?;
    let stamps = &imu.timestamp_ns[first..end];
    let start_ns = stamps[0];
    let time_s: Vec<f64> = stamps.iter().map(|&t| (t - start_ns) as f64 * 1e-9).collect();
    let dt_s: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();

    // One pass with a moving bracket: each IMU time lies in [gt[j], gt[j + 1]].
    let mut brackets = Vec::with_capacity(stamps.len());
    let mut j = 0;
    for &t in stamps {
        while j + 2 < gt.timestamp_ns.len() && gt.timestamp_ns[j + 1] < t {
            j += 1;
        }
        let (t0, t1) = (gt.timestamp_ns[j], gt.timestamp_ns[j + 1]);
        brackets.push((j, ((t - t0) as f64 / (t1 - t0) as f64).clamp(0.0, 1.0)));
    }
    let lerp = |values: &[Vec3]| -> Vec<Vec3> { brackets.iter().map(|&(j, f)| values[j].lerp(&values[j + 1], f)).collect() };
    let world_from_imu =
        brackets.iter().map(|&(j, f)| slerp_shorter(&gt.world_from_imu[j], &gt.world_from_imu[j + 1], f).to_rotation_matrix()).collect();

    Ok(Aligned {
        start_ns,
        dt_s,
        gyro_raw: imu.gyro_rad_s[first..end].to_vec(),
        acc_raw: imu.acc_m_s2[first..end].to_vec(),
        truth: Some(Trajectory {
            world_from_imu,
            velocity_in_world: lerp(&gt.velocity_in_world),
            position_in_world: lerp(&gt.position_in_world),
        }),
        gyro_bias: gt.gyro_bias.as_deref().map(lerp),
        acc_bias: gt.acc_bias.as_deref().map(lerp),
        ground_truth_kind: Some(gt.kind),
        cropped: (first, imu.timestamp_ns.len() - end),
        time_s,
    })
}

/// Every IMU sample on its own clock, with no truth: an IMU-only recording (at least two samples,
/// as loading ensures).
pub fn imu_only(imu: &Imu) -> Aligned {
    let start_ns = imu.timestamp_ns[0];
    let time_s: Vec<f64> = imu.timestamp_ns.iter().map(|&t| (t - start_ns) as f64 * 1e-9).collect();
    Aligned {
        start_ns,
        dt_s: time_s.windows(2).map(|w| w[1] - w[0]).collect(),
        time_s,
        gyro_raw: imu.gyro_rad_s.clone(),
        acc_raw: imu.acc_m_s2.clone(),
        truth: None,
        gyro_bias: None,
        acc_bias: None,
        ground_truth_kind: None,
        cropped: (0, 0),
    }
}

/// Slerp from `a` to `b` along the shorter arc (q and −q are the same rotation).
pub fn slerp_shorter(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, f: f64) -> UnitQuaternion<f64> {
    let mut delta = a.inverse() * b;
    if delta.w < 0.0 {
        delta = UnitQuaternion::new_unchecked(-delta.into_inner());
    }
    a * UnitQuaternion::from_scaled_axis(delta.scaled_axis() * f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn slerp_takes_the_shorter_arc() {
        let a = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1);
        let b = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        let b_flipped = UnitQuaternion::new_unchecked(-b.into_inner());
        let mid = slerp_shorter(&a, &b_flipped, 0.5);
        assert!(mid.angle_to(&UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2)) < 1e-12);
    }
}
