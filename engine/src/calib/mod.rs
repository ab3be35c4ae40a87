//! The data-driven calibrators of METHOD.md §5 through libtorch: the gyroscope calibrator of
//! Brossard et al. (DIG) and the accelerometer calibrator of Liu et al., both 1-D dilated causal
//! convolutional networks over the past IMU samples, that produce the NN variant.
//!
//! - [`network`]: the architecture ([`Architecture`], [`CalibNet`]);
//! - [`losses`]: DIG's orientation-increment loss and the mean–variance loss;
//! - [`train`](mod@train): training with Adam, cosine annealing with warm restarts, augmentation, checkpoints;
//! - [`inference`]: [`Calibrators::apply`] fills [`Prepared`](crate::Prepared)'s NN variants;
//! - [`weights`]: the model folder on disk.
//!
//! # Calibrator folder
//! ```text
//! DIR/gyro/model.json            metadata (architecture, hyperparameters, normalisation,
//! DIR/gyro/weights.safetensors     training data and checksums, epochs, losses) and weights
//! DIR/acc/model.json, DIR/acc/weights.safetensors
//! ```
//! Either sensor may be absent. Instead of `model.json` + `weights.safetensors`, a sensor folder
//! may hold a TorchScript module `model.pt`.
//!
//! # TorchScript contract
//! `forward(x)` with `x` a float32 tensor `[1, n, 6]`: one row per IMU sample of a whole
//! recording, oldest first, channels specific force `ã` x, y, z (m/s²) then angular rate `ω`
//! x, y, z (rad/s), as recorded (any normalisation happens inside the module). For an
//! accelerometer module `ω` is the output of the gyroscope calibrator of the same folder where
//! there is one, the raw angular rate otherwise. It returns a float32 tensor `[1, n, 3]`: the
//! calibrated signal of its sensor at each sample (rad/s for a gyroscope, m/s² for an
//! accelerometer), row k depending on rows ≤ k only. driftlab runs it on the CPU in evaluation
//! mode without gradients and checks the output's shape and finiteness.
//! [`SensorCalibrator::export_torchscript`] writes driftlab's own networks in this form.

pub mod inference;
pub mod losses;
pub mod network;
pub mod train;
pub mod weights;

pub use inference::{Calibrators, SensorCalibrator, TORCHSCRIPT_FILE};
pub use losses::{GyroLoss, MeanVarianceLoss};
pub use network::{Architecture, CalibNet};
pub use train::{train, EpochReport, TrainConfig, TrainObserver};
pub use weights::{GyroInput, ModelMeta};

use tch::Tensor;

use crate::dataset::Vec3;
use crate::error::Error;

/// Sets the number of threads libtorch uses inside an operation (process-wide). libtorch's
/// default (all cores) degrades badly when another thread is busy, such as a UI's: choose it.
pub fn set_threads(threads: usize) {
    tch::set_num_threads(threads.clamp(1, i32::MAX as usize) as i32);
}

/// Whether libtorch sees a CUDA device (training then uses it; inference stays on the CPU).
pub fn cuda_available() -> bool {
    tch::Cuda::is_available()
}

/// The inputs of both networks: `[n, 6]` f32 rows of `ã`, then `ω`.
pub(crate) fn imu_tensor(acc: &[Vec3], gyro: &[Vec3]) -> Tensor {
    let flat: Vec<f32> = acc.iter().zip(gyro).flat_map(|(a, w)| [a.x, a.y, a.z, w.x, w.y, w.z].map(|x| x as f32)).collect();
    Tensor::from_slice(&flat).reshape([acc.len().min(gyro.len()) as i64, 6])
}

pub(crate) fn torch_err(e: tch::TchError) -> Error {
    Error::Torch(e.to_string())
}
