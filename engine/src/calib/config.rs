//! What training is told and tells: the hyperparameters ([`TrainConfig`], the losses'), which
//! `model.json` records, and the report of each epoch ([`EpochReport`], [`TrainObserver`]).
//! Training itself runs in the `driftlab-torch` helper, with libtorch.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::progress::CancelFlag;
use crate::signals::Sensor;

/// Hyperparameters of DIG's gyroscope loss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GyroLoss {
    /// Samples per orientation increment of the first term: 16.
    pub increment: i64,
    /// Huber threshold `δ` on each component of `r = Log(Ω̂ᵀ X)`, rad: 0.005.
    pub huber_delta: f64,
    /// Weight of the second term, increments of `2 × increment` samples: ½.
    pub long_weight: f64,
    /// Factor on the whole loss: 10⁶ (DIG's implementation). With Adam it only sets how strong
    /// the weight decay is relative to the data term.
    pub scale: f64,
}

impl Default for GyroLoss {
    fn default() -> Self {
        GyroLoss { increment: 16, huber_delta: 0.005, long_weight: 0.5, scale: 1e6 }
    }
}

/// Hyperparameters of the mean–variance loss `L = Σ_j (λ1 ‖L1_j‖² + λ2 ‖L2_j‖₁)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanVarianceLoss {
    /// `t`, samples per segment, inside which bias and noise level are taken as constant:
    /// 50 (0.25 s at 200 Hz; our choice, the paper gives none: measured against 200 and 800,
    /// see the README).
    pub segment: i64,
    /// `λ1`, weight of the squared mean error: 1 (our choice).
    pub lambda_mean: f64,
    /// `λ2`, weight of the error variance: 1 (our choice).
    pub lambda_variance: f64,
}

impl Default for MeanVarianceLoss {
    fn default() -> Self {
        MeanVarianceLoss { segment: 50, lambda_mean: 1.0, lambda_variance: 1.0 }
    }
}

/// Optimiser, schedule, augmentation and loss hyperparameters; defaults are DIG's where the
/// papers give a value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Epochs (one optimiser step each): DIG trains 1800.
    pub epochs: usize,
    /// Adam's initial learning rate: 0.01.
    pub learning_rate: f64,
    /// Adam's (L2) weight decay: 0.1.
    pub weight_decay: f64,
    /// Lowest learning rate of the cosine annealing: 10⁻³ (DIG's implementation).
    pub min_learning_rate: f64,
    /// Epochs until the first warm restart: 600 (DIG's implementation).
    pub restart_period: usize,
    /// Factor on the period after each restart: 2 (DIG's implementation).
    pub restart_factor: usize,
    /// Samples per training window: 16000 (DIG's 32 × 500), shortened to the shortest training
    /// span where needed and rounded down to whole loss segments.
    pub window: usize,
    /// Default split: the first this many seconds of each training sequence train, the rest
    /// validates (both papers: 90 s).
    pub train_span_s: f64,
    /// Validate (and maybe checkpoint) every this many epochs, and after the last.
    pub validate_every: usize,
    /// Standard deviation of the white noise added to the specific-force inputs, m/s²
    /// (augmentation; our choice: 0.01, about the ADIS16448's noise per sample at 200 Hz).
    pub acc_noise_std: f64,
    /// Standard deviation of the white noise added to the angular-rate inputs, rad/s
    /// (augmentation; our choice: 0.002, about the ADIS16448's noise per sample at 200 Hz).
    pub gyro_noise_std: f64,
    /// Standard deviation of the constant bias added to each window's specific force, m/s²
    /// (augmentation; our choice: 0.01).
    pub acc_bias_std: f64,
    /// Standard deviation of the constant bias added to each window's angular rate, rad/s
    /// (augmentation; our choice: 0.001).
    pub gyro_bias_std: f64,
    /// Seed of the initialisation, the windows and the augmentation.
    pub seed: u64,
    /// The gyroscope loss.
    pub gyro_loss: GyroLoss,
    /// The accelerometer loss.
    pub acc_loss: MeanVarianceLoss,
    /// Where the network starts: DIG's (and Liu et al.'s) initialisation, or the static fit on
    /// the same training spans, so that it learns only what the static calibration leaves.
    #[serde(default)]
    pub init: NetInit,
}

/// A network's starting point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NetInit {
    /// `C̃ = 0.05·randn` (gyroscope) or `Ĉ = I` (accelerometer), the convolutions libtorch's.
    #[default]
    Identity,
    /// The matrix and the output offset from the constant-bias fit, the head's weights zero.
    Bias,
    /// The matrix and the output offset from the affine least-squares fit, the head's weights zero.
    Affine,
}

impl NetInit {
    /// `identity`, `bias` or `affine`.
    pub fn key(self) -> &'static str {
        match self {
            NetInit::Identity => "identity",
            NetInit::Bias => "bias",
            NetInit::Affine => "affine",
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 1800,
            learning_rate: 0.01,
            weight_decay: 0.1,
            min_learning_rate: 1e-3,
            restart_period: 600,
            restart_factor: 2,
            window: 16000,
            train_span_s: 90.0,
            validate_every: 10,
            acc_noise_std: 0.01,
            gyro_noise_std: 0.002,
            acc_bias_std: 0.01,
            gyro_bias_std: 0.001,
            seed: 0,
            gyro_loss: GyroLoss::default(),
            acc_loss: MeanVarianceLoss::default(),
            init: NetInit::Identity,
        }
    }
}

impl TrainConfig {
    /// Learning rate of epoch `epoch` (0-based): cosine annealing with warm restarts.
    pub fn learning_rate_at(&self, epoch: usize) -> f64 {
        let (mut t, mut period) = (epoch, self.restart_period.max(1));
        while t >= period {
            t -= period;
            period *= self.restart_factor.max(1);
        }
        self.min_learning_rate + (self.learning_rate - self.min_learning_rate) * (1.0 + (PI * t as f64 / period as f64).cos()) / 2.0
    }

    /// Samples a window (and any validation span) is rounded down to a multiple of.
    pub fn granule(&self, sensor: Sensor) -> usize {
        match sensor {
            Sensor::Gyro => 2 * self.gyro_loss.increment.max(1) as usize,
            Sensor::Acc => self.acc_loss.segment.max(1) as usize,
        }
    }
}

/// How one epoch went, for progress bars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochReport {
    /// 1-based epoch.
    pub epoch: usize,
    /// Epochs planned.
    pub epochs: usize,
    /// Learning rate used.
    pub learning_rate: f64,
    /// Loss of this epoch's training batch.
    pub train_loss: f64,
    /// Validation loss, on epochs that validated.
    pub validation_loss: Option<f64>,
    /// Loss of the kept checkpoint so far (validation loss; training loss without validation);
    /// infinite before the first checkpoint (`null` in JSON).
    #[serde(with = "infinite_as_null")]
    pub best_loss: f64,
    /// Epoch of the kept checkpoint.
    pub best_epoch: usize,
    /// Seconds since training started.
    pub elapsed_s: f64,
}

/// Watches training: told about each epoch, asked whether to stop (then the best checkpoint
/// stays, and the metadata records the cancellation).
pub trait TrainObserver {
    /// An epoch finished.
    fn epoch(&self, _report: &EpochReport) {}
    /// Whether to stop after the current epoch.
    fn cancelled(&self) -> bool {
        false
    }
}

impl TrainObserver for CancelFlag {
    fn cancelled(&self) -> bool {
        self.is_cancelled()
    }
}

/// JSON has no infinity: an infinite (or NaN) loss travels as `null` and comes back infinite.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}
