//! The data-driven calibrators of METHOD.md §5: the gyroscope calibrator of Brossard et al.
//! (DIG) and the accelerometer calibrator of Liu et al., both 1-D dilated causal convolutional
//! networks over the past IMU samples, that produce the NN variant.
//!
//! - [`network`]: the architecture ([`Architecture`]) and the pure-Rust forward pass ([`Net`]);
//! - [`weights`]: the model folder on disk;
//! - [`sensor`]: one sensor's calibrator ([`SensorCalibrator`]: a network, a static fit, an
//!   ensemble of seeds or a TorchScript module), loaded, run and checked;
//! - [`inference`]: both sensors' calibrators; [`Calibrators::apply`] fills [`Prepared`](crate::Prepared)'s NN variants, at
//!   once or a block per step ([`Calibration`]);
//! - [`config`]: training's hyperparameters and epoch reports;
//! - [`sets`]: which calibrators run on a sequence and which fills NN (the one rule);
//! - [`split`]: which samples train and which validate, for networks and static fits alike;
//! - [`static_fit`]: the baselines, a constant bias and an affine calibration, fitted in pure Rust;
//! - `helper` (not in the browser): the `driftlab-torch` process, where libtorch trains, runs
//!   TorchScript modules and, on request (`--engine torch`), runs driftlab's networks.
//!
//! # Calibrator folder
//! ```text
//! DIR/gyro/model.json            metadata (architecture, hyperparameters, normalisation,
//! DIR/gyro/weights.safetensors     training data and checksums, epochs, losses) and weights
//! DIR/acc/model.json, DIR/acc/weights.safetensors
//! ```
//! Either sensor may be absent. Instead of `model.json` + `weights.safetensors`, a sensor folder
//! may hold a TorchScript module `model.pt`, a static calibrator's `model.json` alone (`"kind":
//! "bias"` or `"affine"`), or an ensemble: `seed0/`, `seed1/`, … each a sensor folder, whose
//! output is the mean of theirs (accelerometer member k reads gyroscope member k where both
//! sensors are ensembles of as many seeds).
//!
//! # TorchScript contract
//! `forward(x)` with `x` a float32 tensor `[1, n, 6]`: one row per IMU sample of a whole
//! recording, oldest first, channels specific force `ã` x, y, z (m/s²) then angular rate `ω`
//! x, y, z (rad/s), as recorded (any normalisation happens inside the module). For an
//! accelerometer module `ω` is the output of the gyroscope calibrator of the same folder where
//! there is one, the raw angular rate otherwise. It returns a float32 tensor `[1, n, 3]`: the
//! calibrated signal of its sensor at each sample (rad/s for a gyroscope, m/s² for an
//! accelerometer), row k depending on rows ≤ k only. driftlab runs it in the helper, on the CPU
//! in evaluation mode without gradients, and checks the output's shape and finiteness.
//! `driftlab-torch export-torchscript` writes driftlab's own networks in this form.

pub mod config;
#[cfg(not(target_arch = "wasm32"))]
pub mod helper;
pub mod inference;
pub mod network;
pub mod sensor;
pub mod sets;
pub mod split;
pub mod static_fit;
pub mod weights;

pub use config::{EpochReport, GyroLoss, MeanVarianceLoss, NetInit, TrainConfig, TrainObserver};
pub use inference::{imu_rows, Calibrated, Calibration, Calibrators, Seeded};
pub use network::{Architecture, Net};
pub use sensor::{CalibratorKind, Engine, SensorCalibrator};
pub use static_fit::{StaticKind, StaticMeta};
pub use weights::{GyroInput, ModelMeta, SEED_PREFIX, TORCHSCRIPT_FILE};
