//! Each metric against a straightforward reference implementation on small inputs.

use driftlab_engine::align::Trajectory;
use driftlab_engine::kinematics::{self, angle};
use driftlab_engine::metrics;
use driftlab_engine::Vec3;
use nalgebra::Rotation3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_vectors(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<Vec3> {
    (0..n).map(|_| Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * scale).collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn signal_stats_match_two_pass_mean_and_variance() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let x = random_vectors(&mut rng, 500, 2.0);
    let t = random_vectors(&mut rng, 500, 1.0);
    let s = metrics::signal_stats(&x, &t);
    for axis in 0..3 {
        let e: Vec<f64> = x.iter().zip(&t).map(|(a, b)| a[axis] - b[axis]).collect();
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let var = e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / e.len() as f64;
        assert!(close(s.mean[axis], mean, 1e-12), "{} vs {mean}", s.mean[axis]);
        assert!(close(s.var[axis], var, 1e-12), "{} vs {var}", s.var[axis]);
    }
}

#[test]
fn ave_and_rve_match_their_definitions() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let v = random_vectors(&mut rng, 300, 3.0);
    let w = random_vectors(&mut rng, 300, 3.0);
    let ave = (v.iter().zip(&w).map(|(a, b)| (a - b).norm_squared()).sum::<f64>() / 300.0).sqrt();
    assert!(close(metrics::ave(&v, &w), ave, 1e-12));
    for lag in [1, 7, 299] {
        let mut sum = 0.0;
        for i in 0..300 - lag {
            sum += ((v[i + lag] - v[i]) - (w[i + lag] - w[i])).norm_squared();
        }
        let want = (sum / (300 - lag) as f64).sqrt();
        assert!(close(metrics::rve(&v, &w, lag).expect("window fits"), want, 1e-12));
    }
    assert_eq!(metrics::rve(&v, &w, 300), None, "a window as long as the sequence has no pair");
}

#[test]
fn roe_by_prefix_products_equals_the_product_of_increments() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 200;
    let dt: Vec<f64> = (0..n - 1).map(|_| rng.random_range(0.004..0.006)).collect();
    let rates_true = random_vectors(&mut rng, n - 1, 1.5);
    let rates_est: Vec<Vec3> = rates_true.iter().map(|w| w + Vec3::new(0.02, -0.05, 0.08)).collect();
    let start = Rotation3::new(Vec3::new(0.3, -1.0, 2.0));
    let truth = kinematics::integrate_orientation(start, &kinematics::increments(&rates_true, &dt));
    let est_inc = kinematics::increments(&rates_est, &dt);
    let est = kinematics::integrate_orientation(start, &est_inc);
    for lag in [1, 10, 150] {
        let mut sum = 0.0;
        for i in 0..n - lag {
            let delta_truth = truth[i].transpose() * truth[i + lag];
            let mut delta_est = Rotation3::identity();
            for inc in &est_inc[i..i + lag] {
                delta_est *= inc;
            }
            sum += angle(&(delta_truth.transpose() * delta_est)).powi(2);
        }
        let want = (sum / (n - lag) as f64).sqrt().to_degrees();
        let got = metrics::roe_deg(&truth, &est, lag).expect("window fits");
        assert!(close(got, want, 1e-9), "lag {lag}: {got} vs {want}");
    }
    let aoe: f64 = (truth.iter().zip(&est).map(|(a, b)| angle(&(a.transpose() * b)).powi(2)).sum::<f64>() / n as f64).sqrt().to_degrees();
    assert!(close(metrics::aoe_deg(&truth, &est), aoe, 1e-12));
}

/// RTE by the book: restart a fresh integration from the ground-truth state at every reset.
fn rte_reference(truth: &Trajectory, acc: &[Vec3], inc: &[Rotation3<f64>], dt: &[f64], period: usize) -> f64 {
    let n = truth.position_in_world.len();
    let mut sum = 0.0;
    let mut start = 0;
    while start < n {
        let end = (start + period).min(n);
        let segment = Trajectory {
            world_from_imu: truth.world_from_imu[start..].to_vec(),
            velocity_in_world: truth.velocity_in_world[start..].to_vec(),
            position_in_world: truth.position_in_world[start..].to_vec(),
        };
        let est = kinematics::integrate(&segment, &acc[start..], &inc[start..], &dt[start..], end - start);
        for k in start..end {
            sum += (est.position_in_world[k - start] - truth.position_in_world[k]).norm_squared();
        }
        start = end;
    }
    (sum / n as f64).sqrt()
}

#[test]
fn ate_and_rte_match_integration_from_scratch() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let n = 400;
    let dt: Vec<f64> = (0..n - 1).map(|_| rng.random_range(0.004..0.006)).collect();
    let truth_rates = random_vectors(&mut rng, n - 1, 1.0);
    let truth_acc: Vec<Vec3> = random_vectors(&mut rng, n - 1, 2.0).into_iter().map(|a| a + Vec3::new(0.0, 0.0, 9.81)).collect();
    let inc_truth = kinematics::increments(&truth_rates, &dt);
    let truth_full = Trajectory {
        world_from_imu: vec![Rotation3::new(Vec3::new(0.1, 0.2, 0.3))],
        velocity_in_world: vec![Vec3::new(0.5, -0.2, 0.1)],
        position_in_world: vec![Vec3::new(1.0, 2.0, 3.0)],
    };
    let truth = kinematics::integrate(&truth_full, &truth_acc, &inc_truth, &dt, n);
    let acc_est: Vec<Vec3> = truth_acc.iter().map(|a| a + Vec3::new(0.1, -0.05, 0.02)).collect();
    let rates_est: Vec<Vec3> = truth_rates.iter().map(|w| w + Vec3::new(0.0, 0.03, -0.02)).collect();
    let inc_est = kinematics::increments(&rates_est, &dt);

    let ate_len = 250;
    let sums = kinematics::position_sq_errors(&truth, &[&acc_est, &truth_acc], &inc_est, &dt, usize::MAX, ate_len);
    let est = kinematics::integrate(&truth, &acc_est, &inc_est, &dt, ate_len);
    let want: f64 = (0..ate_len).map(|k| (est.position_in_world[k] - truth.position_in_world[k]).norm_squared()).sum();
    assert!(close(sums[0], want, 1e-12), "{} vs {want}", sums[0]);

    for period in [1, 13, 100, 399] {
        let sums = kinematics::position_sq_errors(&truth, &[&acc_est], &inc_est, &dt, period, n);
        let got = metrics::rms(sums[0], n);
        let want = rte_reference(&truth, &acc_est, &inc_est, &dt, period);
        assert!(close(got, want, 1e-10), "period {period}: {got} vs {want}");
    }
    // The true signals reproduce the trajectory they came from.
    let sums = kinematics::position_sq_errors(&truth, &[&truth_acc], &inc_truth, &dt, usize::MAX, n);
    assert!(sums[0] < 1e-20, "{}", sums[0]);
}

#[test]
fn binned_density_matches_direct_kernel_sum_and_integrates_to_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut samples: Vec<f64> = (0..4000).map(|_| rng.random_range(-1.0..1.0) + rng.random_range(-1.0..1.0)).collect();
    let (grid, h) = metrics::density_grid(std::slice::from_mut(&mut samples));
    let d = metrics::density(&samples, &grid, h[0]);
    let step = grid[1] - grid[0];
    let integral: f64 = d.pdf.iter().sum::<f64>() * step;
    assert!((integral - 1.0).abs() < 0.01, "integral {integral}");
    let norm = 1.0 / (samples.len() as f64 * h[0] * (2.0 * std::f64::consts::PI).sqrt());
    let peak = d.pdf.iter().copied().fold(0.0, f64::max);
    for (i, &x) in grid.iter().enumerate().step_by(37) {
        let direct: f64 = samples.iter().map(|s| (-0.5 * ((x - s) / h[0]).powi(2)).exp()).sum::<f64>() * norm;
        assert!((d.pdf[i] - direct).abs() < 0.01 * peak, "at {x}: {} vs {direct}", d.pdf[i]);
    }
    // Silverman's rule by hand.
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let sd = (samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let mut sorted = samples.clone();
    sorted.sort_by(f64::total_cmp);
    let q = |p: f64| sorted[((n - 1.0) * p).round() as usize];
    let want = 0.9 * sd.min((q(0.75) - q(0.25)) / 1.349) * n.powf(-0.2);
    assert!(close(h[0], want, 1e-12), "{} vs {want}", h[0]);
}

#[test]
fn leave_one_out_t_matches_its_definition() {
    use driftlab_engine::outliers;
    let values = [0.1, 0.12, 0.11, 0.13, 0.5];
    let tests = outliers::leave_one_out(&values).expect("enough values");
    for (i, &x) in values.iter().enumerate() {
        let others: Vec<f64> = values.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &v)| v).collect();
        let m = others.len() as f64;
        let mean = others.iter().sum::<f64>() / m;
        let sd = (others.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
        assert!(close(tests[i].t, (x - mean) / (sd * (1.0 + 1.0 / m).sqrt()), 1e-9));
    }
    let adjusted = outliers::holm(&tests.iter().map(|t| t.p).collect::<Vec<_>>());
    assert!(adjusted[4] < 0.05 && adjusted[..4].iter().all(|&p| p > 0.05), "{adjusted:?}");
    assert!(outliers::leave_one_out(&[1.0, 2.0]).is_none());
}

#[test]
fn the_affine_fit_matches_the_normal_equations_solved_directly() {
    use driftlab_engine::calib::static_fit::{fit, StaticKind};
    use nalgebra::{Matrix3, Matrix4, Vector4};
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let u = random_vectors(&mut rng, 2000, 3.0);
    let noise = random_vectors(&mut rng, 2000, 0.05);
    let g = Matrix3::new(1.02, 0.01, -0.03, 0.004, 0.97, 0.02, -0.01, 0.015, 1.01);
    let x: Vec<Vec3> = u.iter().zip(&noise).map(|(u, n)| g * u + Vec3::new(0.1, -0.2, 0.3) + n).collect();
    let (a, b, _) = fit(StaticKind::Affine, &[(&x, &u)]).expect("fits");
    // The sensor model x̃ = G u + c, each axis of x̃ on [u, 1] by the uncentred normal equations.
    let mut ata = Matrix4::<f64>::zeros();
    let mut atb = [Vector4::<f64>::zeros(); 3];
    for (u, x) in u.iter().zip(&x) {
        let row = Vector4::new(u.x, u.y, u.z, 1.0);
        ata += row * row.transpose();
        for axis in 0..3 {
            atb[axis] += row * x[axis];
        }
    }
    let inv = ata.try_inverse().expect("invertible");
    let sol: Vec<Vector4<f64>> = atb.iter().map(|r| inv * r).collect();
    let g_ref = Matrix3::from_fn(|i, j| sol[i][j]);
    let c_ref = Vec3::new(sol[0][3], sol[1][3], sol[2][3]);
    let a_ref = g_ref.try_inverse().expect("invertible");
    assert!((a - a_ref).amax() < 1e-10, "{a} against {a_ref}");
    assert!((b + a_ref * c_ref).amax() < 1e-10);
    // And the constant bias is the mean error.
    let (_, b, _) = fit(StaticKind::Bias, &[(&x, &u)]).expect("fits");
    let mean_err: Vec3 = x.iter().zip(&u).map(|(x, u)| u - x).sum::<Vec3>() / 2000.0;
    assert!((b - mean_err).amax() < 1e-12);
}
