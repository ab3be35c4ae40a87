//! The calibrators' losses (METHOD.md §5): DIG's orientation-increment loss for the gyroscope
//! and Liu et al.'s mean–variance loss for the accelerometer, on batched tensors.

use driftlab_engine::calib::{GyroLoss, MeanVarianceLoss};
use tch::{Kind, Reduction, Tensor};

/// `[x]×`: skew-symmetric matrices `[..., 3, 3]` of vectors `[..., 3]`.
fn skew(v: &Tensor) -> Tensor {
    let (x, y, z) = (v.select(-1, 0), v.select(-1, 1), v.select(-1, 2));
    let o = x.zeros_like();
    let rows = [Tensor::stack(&[&o, &(-&z), &y], -1), Tensor::stack(&[&z, &o, &(-&x)], -1), Tensor::stack(&[&(-&y), &x, &o], -1)];
    Tensor::stack(&rows, -2)
}

/// `Exp`: rotation matrices `[..., 3, 3]` of rotation vectors `[..., 3]` (Rodrigues), with
/// Taylor series below 10⁻⁴ rad so that gradients stay finite at zero.
pub fn so3_exp(phi: &Tensor) -> Tensor {
    let theta2 = phi.square().sum_dim_intlist(-1, true, phi.kind()).unsqueeze(-1);
    let (small, large) = masks(&theta2, 1e-8);
    // θ is 1 where small: finite values that the mask then multiplies by zero.
    let theta = (&theta2 * &large + &small).sqrt();
    let a = &large * (theta.sin() / &theta) + &small * (1.0 - &theta2 / 6.0);
    let b = &large * ((1.0 - theta.cos()) / theta.square()) + &small * (0.5 - &theta2 / 24.0);
    let k = skew(phi);
    let eye = Tensor::eye(3, (phi.kind(), phi.device())).expand_as(&k);
    eye + a * &k + b * k.matmul(&k)
}

/// 0/1 masks of `x < threshold` and of its complement, in `x`'s kind.
fn masks(x: &Tensor, threshold: f64) -> (Tensor, Tensor) {
    let small = x.lt(threshold).to_kind(x.kind());
    let large = 1.0 - &small;
    (small, large)
}

/// `Log`: rotation vectors `[..., 3]` of rotation matrices `[..., 3, 3]`, valid on [0, π)
/// (angle by `atan2` of the sine and cosine parts; Taylor series near zero).
pub fn so3_log(r: &Tensor) -> Tensor {
    let s = Tensor::stack(
        &[
            r.select(-2, 2).select(-1, 1) - r.select(-2, 1).select(-1, 2),
            r.select(-2, 0).select(-1, 2) - r.select(-2, 2).select(-1, 0),
            r.select(-2, 1).select(-1, 0) - r.select(-2, 0).select(-1, 1),
        ],
        -1,
    ) * 0.5;
    let c = (r.diagonal(0, -2, -1).sum_dim_intlist(-1, true, r.kind()) - 1.0) * 0.5;
    let sin2 = s.square().sum_dim_intlist(-1, true, r.kind());
    let (small, large) = masks(&sin2, 1e-10);
    let sin = (&sin2 * &large + &small).sqrt();
    let factor = &large * (sin.atan2(&c) / &sin) + &small * (1.0 + &sin2 / 6.0);
    s * factor
}

/// Products of consecutive pairs along dimension `dim` of a batch of matrices (time order kept).
fn pair_products(m: &Tensor, dim: i64) -> Tensor {
    m.slice(dim, 0, None, 2).matmul(&m.slice(dim, 1, None, 2))
}

/// DIG's loss: the loss of calibrated angular rates `w_hat` (`[batch, L, 3]`, rad/s) with intervals
/// `dt_s` (`[batch, L]`) against ground-truth increments `truth` (`[batch, L/16, 3, 3]`,
/// `X_j = R_{16j}ᵀ R_{16(j+1)}`): `scale · (mean Huber(Log(Ω̂ᵀ X)) + ½ mean Huber(…32…))`.
/// `L` must be a multiple of `2 × increment`; computed in f64.
pub fn gyro_loss(config: &GyroLoss, w_hat: &Tensor, dt_s: &Tensor, truth: &Tensor) -> Tensor {
    let w = w_hat.to_kind(Kind::Double);
    let (batch, len) = (w.size()[0], w.size()[1]);
    let blocks = len / config.increment;
    let mut omega = so3_exp(&(w * dt_s.to_kind(Kind::Double).unsqueeze(-1))).reshape([batch, blocks, config.increment, 3, 3]);
    while omega.size()[2] > 1 {
        omega = pair_products(&omega, 2);
    }
    let omega = omega.squeeze_dim(2);
    let x = truth.to_kind(Kind::Double);
    let huber = |omega: &Tensor, x: &Tensor| {
        let r = so3_log(&omega.transpose(-2, -1).matmul(x));
        r.huber_loss(&r.zeros_like(), Reduction::Mean, config.huber_delta)
    };
    let short = huber(&omega, &x);
    let long = huber(&pair_products(&omega, 1), &pair_products(&x, 1));
    (short + long * config.long_weight) * config.scale
}

/// The mean–variance loss `Σ_j (λ1 ‖L1_j‖² + λ2 ‖L2_j‖₁)` over the segments of `t` samples of every batch element,
/// with `L1_j = mean(â − a)` and `L2_j = mean((â − a − L1_j)²)` per axis; `a_hat`, `a` are
/// `[batch, L, 3]`; a tail shorter than `t` is left out. Computed in f64.
pub fn mean_variance_loss(config: &MeanVarianceLoss, a_hat: &Tensor, a: &Tensor) -> Tensor {
    let e = a_hat.to_kind(Kind::Double) - a.to_kind(Kind::Double);
    let (batch, len) = (e.size()[0], e.size()[1]);
    let m = len / config.segment;
    let e = e.narrow(1, 0, m * config.segment).reshape([batch, m, config.segment, 3]);
    let l1 = e.mean_dim(2, true, Kind::Double);
    let l2 = (e - &l1).square().mean_dim(2, false, Kind::Double);
    l1.squeeze_dim(2).square().sum(Kind::Double) * config.lambda_mean + l2.sum(Kind::Double) * config.lambda_variance
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(values: &[f64], shape: &[i64]) -> Tensor {
        Tensor::from_slice(values).reshape(shape)
    }

    #[test]
    fn mean_variance_loss_matches_a_hand_computation() {
        // One batch element, 4 samples, t = 2: segments {e0, e1}, {e2, e3}.
        // Errors (x only; y = z = 0): 1, 3 | −2, −2.
        // Segment 1: L1 = 2, L2 = ((1−2)² + (3−2)²)/2 = 1; segment 2: L1 = −2, L2 = 0.
        // λ1 = 0.5, λ2 = 3: L = 0.5·(4 + 4) + 3·(1 + 0) = 7.
        let a_hat = t(&[1.0, 0.0, 0.0, 3.0, 0.0, 0.0, -2.0, 0.0, 0.0, -2.0, 0.0, 0.0], &[1, 4, 3]);
        let a = a_hat.zeros_like();
        let loss = mean_variance_loss(&MeanVarianceLoss { segment: 2, lambda_mean: 0.5, lambda_variance: 3.0 }, &a_hat, &a);
        assert!((loss.double_value(&[]) - 7.0).abs() < 1e-12, "{loss}");
        // A fifth sample (a tail shorter than t) is left out; an offset truth shifts L1 only.
        let a_hat5 = t(&[1.0, 1.0, 0.0, 3.0, 1.0, 0.0, -2.0, 1.0, 0.0, -2.0, 1.0, 0.0, 9.0, 9.0, 9.0], &[1, 5, 3]);
        let truth = t(&[0.0, 1.0, 0.0].repeat(5), &[1, 5, 3]);
        let loss = mean_variance_loss(&MeanVarianceLoss { segment: 2, lambda_mean: 0.5, lambda_variance: 3.0 }, &a_hat5, &truth);
        assert!((loss.double_value(&[]) - 7.0).abs() < 1e-12, "{loss}");
    }

    #[test]
    fn exp_and_log_are_inverse_and_match_the_engine() {
        let phi = t(&[0.0, 0.0, 0.0, 1e-7, -2e-7, 3e-7, 0.3, -0.5, 0.8, 2.0, 1.0, -0.5], &[4, 3]);
        let r = so3_exp(&phi);
        let back = so3_log(&r);
        assert!((back - &phi).abs().max().double_value(&[]) < 1e-12);
        let v = driftlab_engine::Vec3::new(0.3, -0.5, 0.8);
        let engine = nalgebra::Rotation3::new(v);
        for i in 0..3 {
            for j in 0..3 {
                assert!((r.double_value(&[2, i, j]) - engine[(i as usize, j as usize)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn gyro_loss_matches_a_hand_computation() {
        // One element, 32 samples of Δt = 0.01 s: truth is a constant rotation about z at
        // 0.1 rad/s, the estimate 0.3 rad/s. Each 16-sample increment is off by 16·0.01·0.2 =
        // 0.032 rad about z (beyond δ = 0.005: Huber = δ(|r| − δ/2)), the 32-sample one by 0.064.
        // Means over 3 components: short = δ(0.032 − δ/2)/3 (two equal blocks), long = δ(0.064 − δ/2)/3.
        let len = 32;
        let dt = Tensor::full([1, len], 0.01, (Kind::Double, tch::Device::Cpu));
        let w_hat = Tensor::from_slice(&[0.0, 0.0, 0.3]).reshape([1, 1, 3]).expand([1, len, 3], false).contiguous();
        let x = so3_exp(&Tensor::from_slice(&[0.0, 0.0, 0.016]).reshape([1, 1, 3])).expand([1, 2, 3, 3], false).contiguous();
        let loss = gyro_loss(&GyroLoss { scale: 1.0, ..GyroLoss::default() }, &w_hat, &dt, &x);
        let d = 0.005;
        let want = d * (0.032 - d / 2.0) / 3.0 + 0.5 * d * (0.064 - d / 2.0) / 3.0;
        assert!((loss.double_value(&[]) - want).abs() < 1e-12, "{} vs {want}", loss.double_value(&[]));
        // Inside δ the loss is quadratic: an error of 0.002 rad per block gives ½·0.002²/3.
        let w_hat = Tensor::from_slice(&[0.0, 0.0, 0.1 + 0.002 / 0.16]).reshape([1, 1, 3]).expand([1, len, 3], false).contiguous();
        let loss = gyro_loss(&GyroLoss { scale: 1.0, long_weight: 0.0, ..GyroLoss::default() }, &w_hat, &dt, &x);
        assert!((loss.double_value(&[]) - 0.5 * 0.002f64.powi(2) / 3.0).abs() < 1e-12);
    }
}
