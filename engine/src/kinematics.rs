//! The kinematic motion model of METHOD.md §4, signals constant between consecutive samples:
//! `R_k = R_{k−1} Exp(ω_{k−1} Δt)`, `v_k = v_{k−1} + (R_{k−1} a_{k−1} + g) Δt`,
//! `p_k = p_{k−1} + v_{k−1} Δt + ½ (R_{k−1} a_{k−1} + g) Δt²`.

use nalgebra::Rotation3;

use crate::align::Trajectory;
use crate::base::GRAVITY_IN_WORLD;
use crate::dataset::Vec3;

pub use crate::base::motion::{angle, log};

/// `Exp(ω_k Δt_k)` for every interval: the orientation increments of an angular-rate signal.
pub fn increments(gyro: &[Vec3], dt_s: &[f64]) -> Vec<Rotation3<f64>> {
    gyro.iter().zip(dt_s).map(|(w, &dt)| Rotation3::new(w * dt)).collect()
}

/// Orientation from increments, starting at `start` (n + 1 states for n increments).
pub fn integrate_orientation(start: Rotation3<f64>, increments: &[Rotation3<f64>]) -> Vec<Rotation3<f64>> {
    let mut out = Vec::with_capacity(increments.len() + 1);
    let mut r = start;
    out.push(r);
    for inc in increments {
        r *= inc;
        out.push(r);
    }
    out
}

/// Velocity from specific force rotated by a given orientation (the ground truth's in §6.2).
pub fn integrate_velocity(start: Vec3, world_from_imu: &[Rotation3<f64>], acc: &[Vec3], dt_s: &[f64]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(acc.len() + 1);
    let mut v = start;
    out.push(v);
    for ((a, r), &dt) in acc.iter().zip(world_from_imu).zip(dt_s) {
        v += (r * a + GRAVITY_IN_WORLD) * dt;
        out.push(v);
    }
    out
}

/// The full model from the ground-truth state at sample 0, over `len` samples.
pub fn integrate(truth: &Trajectory, acc: &[Vec3], increments: &[Rotation3<f64>], dt_s: &[f64], len: usize) -> Trajectory {
    let mut out = Trajectory {
        world_from_imu: Vec::with_capacity(len),
        velocity_in_world: Vec::with_capacity(len),
        position_in_world: Vec::with_capacity(len),
    };
    let (mut r, mut v, mut p) = (truth.world_from_imu[0], truth.velocity_in_world[0], truth.position_in_world[0]);
    for k in 0..len {
        out.world_from_imu.push(r);
        out.velocity_in_world.push(v);
        out.position_in_world.push(p);
        if k + 1 == len {
            break;
        }
        let world_acc = r * acc[k] + GRAVITY_IN_WORLD;
        let dt = dt_s[k];
        p += v * dt + 0.5 * world_acc * dt * dt;
        v += world_acc * dt;
        r *= increments[k];
    }
    out
}

/// Sums of squared position errors `‖p̂_k − p_k‖²` over samples `0..len`, for several
/// acceleration signals sharing one angular rate, with the estimate reset to the ground-truth
/// state every `reset_every` samples (RTE; `usize::MAX` never resets: ATE). One pass updates
/// the shared orientation once for all acceleration signals.
pub fn position_sq_errors(
    truth: &Trajectory,
    accs: &[&[Vec3]],
    increments: &[Rotation3<f64>],
    dt_s: &[f64],
    reset_every: usize,
    len: usize,
) -> Vec<f64> {
    let m = accs.len();
    let mut r = truth.world_from_imu[0];
    let mut v = vec![Vec3::zeros(); m];
    let mut p = vec![Vec3::zeros(); m];
    let mut sums = vec![0.0; m];
    for k in 0..len {
        if k % reset_every == 0 {
            r = truth.world_from_imu[k];
            v.fill(truth.velocity_in_world[k]);
            p.fill(truth.position_in_world[k]);
        }
        let truth_p = truth.position_in_world[k];
        for s in 0..m {
            sums[s] += (p[s] - truth_p).norm_squared();
        }
        if k + 1 == len {
            break;
        }
        let dt = dt_s[k];
        for s in 0..m {
            let world_acc = r * accs[s][k] + GRAVITY_IN_WORLD;
            p[s] += v[s] * dt + 0.5 * world_acc * dt * dt;
            v[s] += world_acc * dt;
        }
        r *= increments[k];
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn log_inverts_exp_at_every_scale() {
        for &theta in &[0.0, 1e-12, 1e-7, 1e-3, 0.5, 2.0, 3.0, PI - 1e-4] {
            let w = Vec3::new(0.3, -0.5, 0.8).normalize() * theta;
            let r = Rotation3::new(w);
            assert!((log(&r) - w).norm() < 1e-9, "theta {theta}: {} vs {w}", log(&r));
            assert!((angle(&r) - theta).abs() < 1e-9, "theta {theta}");
        }
        let tiny = Rotation3::new(Vec3::new(1e-9, 0.0, 0.0));
        assert!(angle(&(tiny.transpose() * tiny)).is_finite());
    }
}
