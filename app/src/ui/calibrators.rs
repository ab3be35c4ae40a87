//! The calibrators behind NN, as the app sees them: a small backend trait that the libtorch
//! calibrators (engine feature `torch`) plug into, and the build without them, which says so.

use std::path::Path;
use std::sync::Arc;

use driftlab_engine::{Prepared, Sensor, Sequence};

use super::jobs::JobObserver;
use super::workspace::SequenceData;

/// What the app shows about one loaded network.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratorInfo {
    /// Which sensor it corrects.
    pub sensor: Sensor,
    /// Its name (e.g. "DIG gyroscope", "mean–variance accelerometer").
    pub name: String,
    /// Where it came from (weights file, TorchScript file, or "trained in this session").
    pub source: String,
    /// Further metadata as `(key, value)`: receptive field, training sequences, loss, epochs…
    pub details: Vec<(String, String)>,
}

/// A training run to start.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRequest {
    /// Which calibrator to train.
    pub sensor: Sensor,
    /// Names of the loaded sequences to train on.
    pub sequences: Vec<String>,
    /// Passes over the training data.
    pub epochs: u32,
    /// Adam learning rate.
    pub learning_rate: f64,
}

/// The calibrators the app can load, apply and train. Every method runs on a worker thread
/// except [`CalibratorBackend::status`] and [`CalibratorBackend::loaded`], which must be cheap.
pub trait CalibratorBackend: Send + Sync {
    /// `Ok` when calibrators can be used; otherwise why not (shown in the Calibrators panel).
    fn status(&self) -> Result<(), String>;
    /// The networks loaded now.
    fn loaded(&self) -> Vec<CalibratorInfo>;
    /// Loads weights (safetensors) or a TorchScript module from `path`.
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo>;
    /// Fills NN of the sensors that have a loaded calibrator (nothing when none is loaded).
    fn apply(&self, sequence: &Sequence, prepared: &mut Prepared) -> anyhow::Result<()>;
    /// Trains a calibrator, reporting progress and the loss (with
    /// [`JobObserver::push_curve`]) and stopping when cancelled.
    fn train(&self, sequences: &[Arc<SequenceData>], request: &TrainRequest, observer: &JobObserver) -> anyhow::Result<CalibratorInfo>;
}

/// Why NN is empty in a build without calibrators.
pub const NO_BACKEND: &str =
    "this build has no calibrators: they need libtorch (build with feature `torch`); NN shows as “no calibrator loaded”";

/// Why NN is empty in the browser.
pub const NO_BACKEND_WEB: &str = "Calibrators need libtorch, which does not run in the browser: export an evaluation with \
`driftlab eval --calib … --json report.json` and open it here (Open report…)";

/// The backend of a build without calibrators: NN stays absent, honestly.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoCalibrators;

impl CalibratorBackend for NoCalibrators {
    fn status(&self) -> Result<(), String> {
        Err(if cfg!(target_arch = "wasm32") { NO_BACKEND_WEB } else { NO_BACKEND }.to_string())
    }
    fn loaded(&self) -> Vec<CalibratorInfo> {
        Vec::new()
    }
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("cannot load {}: {NO_BACKEND}", path.display())
    }
    fn apply(&self, _sequence: &Sequence, _prepared: &mut Prepared) -> anyhow::Result<()> {
        Ok(())
    }
    fn train(&self, _: &[Arc<SequenceData>], _: &TrainRequest, _: &JobObserver) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("cannot train: {NO_BACKEND}")
    }
}

/// The backend this build uses.
pub fn default_backend() -> Arc<dyn CalibratorBackend> {
    Arc::new(NoCalibrators)
}
