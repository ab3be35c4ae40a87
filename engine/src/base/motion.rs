//! Gravity, SO(3)'s log and angle, and the discrete derivatives of a trajectory that define PGT
//! (METHOD.md §2): shared by the simulator, the signals and the motion model.

use std::f64::consts::PI;

use nalgebra::{Rotation3, UnitQuaternion};

use super::Vec3;

/// `g` in the world frame, m/s².
pub const GRAVITY_IN_WORLD: Vec3 = Vec3::new(0.0, 0.0, -9.81);

/// The skew-symmetric part of `r` as a vector: `sin θ · axis`.
fn sin_axis(r: &Rotation3<f64>) -> Vec3 {
    let m = r.matrix();
    0.5 * Vec3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

/// Rotation angle `‖Log(r)‖` in [0, π], radians. `atan2` of the sine and cosine parts, since
/// `acos((tr − 1)/2)` turns rounding into NaN for the tiny angles that errors are made of.
pub fn angle(r: &Rotation3<f64>) -> f64 {
    sin_axis(r).norm().atan2(0.5 * (r.matrix().trace() - 1.0))
}

/// `Log(r)`: the rotation vector (axis times angle), rad.
pub fn log(r: &Rotation3<f64>) -> Vec3 {
    let s = sin_axis(r);
    let sin = s.norm();
    let theta = sin.atan2(0.5 * (r.matrix().trace() - 1.0));
    if theta < 1e-6 {
        s * (1.0 + theta * theta / 6.0)
    } else if theta < PI - 1e-3 {
        s * (theta / sin)
    } else {
        // Near π the skew part vanishes; the quaternion keeps the axis.
        UnitQuaternion::from_rotation_matrix(r).scaled_axis()
    }
}

/// PGT angular rate: `ω_k = Log(R_kᵀ R_{k+1}) / Δt` (n − 1 samples).
pub fn pgt_gyro(world_from_imu: &[Rotation3<f64>], dt_s: &[f64]) -> Vec<Vec3> {
    world_from_imu.windows(2).zip(dt_s).map(|(r, &dt)| log(&(r[0].transpose() * r[1])) / dt).collect()
}

/// PGT acceleration: `a_k = R_kᵀ ((v_{k+1} − v_k)/Δt − g)` (n − 1 samples).
pub fn pgt_acc(world_from_imu: &[Rotation3<f64>], velocity_in_world: &[Vec3], dt_s: &[f64]) -> Vec<Vec3> {
    velocity_in_world
        .windows(2)
        .zip(dt_s)
        .zip(world_from_imu)
        .map(|((v, &dt), r)| r.transpose() * ((v[1] - v[0]) / dt - GRAVITY_IN_WORLD))
        .collect()
}
