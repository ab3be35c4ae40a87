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

/// The backend this build uses: the libtorch calibrators, starting with the pretrained weights
/// built into the binary, where the build has feature `torch`.
pub fn default_backend() -> Arc<dyn CalibratorBackend> {
    #[cfg(all(feature = "torch", not(target_arch = "wasm32")))]
    {
        Arc::new(torch::TorchCalibrators::pretrained())
    }
    #[cfg(not(all(feature = "torch", not(target_arch = "wasm32"))))]
    {
        Arc::new(NoCalibrators)
    }
}

/// The libtorch calibrators of the engine (feature `torch`).
#[cfg(all(feature = "torch", not(target_arch = "wasm32")))]
mod torch {
    use std::path::Path;
    use std::sync::{Arc, Mutex, PoisonError};

    use anyhow::Context as _;
    use driftlab_engine::calib::{self, Calibrators, SensorCalibrator};
    use driftlab_engine::{Prepared, Sensor, Sequence};

    use super::{CalibratorBackend, CalibratorInfo, JobObserver, SequenceData, TrainRequest};

    /// The loaded networks; `apply` runs on the evaluation workers, never on the UI thread.
    pub struct TorchCalibrators {
        loaded: Mutex<(Calibrators, String)>,
        status: Result<(), String>,
    }

    impl TorchCalibrators {
        /// Starts with the pretrained weights (`assets/calib/`), or none with the reason.
        pub fn pretrained() -> TorchCalibrators {
            // One libtorch thread: the UI thread must keep a core.
            calib::set_threads(1);
            match Calibrators::pretrained() {
                Ok(c) => TorchCalibrators { loaded: Mutex::new((c, "pretrained (assets/calib)".into())), status: Ok(()) },
                Err(e) => TorchCalibrators {
                    loaded: Mutex::new((Calibrators { gyro: None, acc: None }, String::new())),
                    status: Err(format!("no pretrained calibrators: {e}")),
                },
            }
        }
    }

    fn info(c: &SensorCalibrator, origin: &str) -> CalibratorInfo {
        let sensor = c.sensor();
        let name = match sensor {
            Sensor::Gyro => "DIG gyroscope (Brossard et al.)",
            Sensor::Acc => "mean–variance accelerometer (Liu et al.)",
        };
        let mut details = vec![("weights sha256".to_string(), c.weights_sha256().chars().take(16).collect())];
        match c.meta() {
            Some(m) => {
                details.push(("trained on".into(), m.train.iter().map(|s| s.sequence.clone()).collect::<Vec<_>>().join(", ")));
                details.push(("epochs (best)".into(), format!("{} ({})", m.epochs, m.best_epoch)));
                details.push(("final training loss".into(), format!("{:.4e}", m.final_train_loss)));
                if let Some(v) = m.final_validation_loss {
                    details.push(("final validation loss".into(), format!("{v:.4e}")));
                }
            }
            None => details.push(("format".into(), "TorchScript module".into())),
        }
        CalibratorInfo { sensor, name: name.into(), source: format!("{origin} {}", c.source().display()).trim().to_string(), details }
    }

    impl CalibratorBackend for TorchCalibrators {
        fn status(&self) -> Result<(), String> {
            self.status.clone()
        }
        fn loaded(&self) -> Vec<CalibratorInfo> {
            let guard = self.loaded.lock().unwrap_or_else(PoisonError::into_inner);
            let (c, origin) = &*guard;
            c.gyro.iter().chain(c.acc.iter()).map(|s| info(s, origin)).collect()
        }
        fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
            let loaded = Calibrators::load(path).with_context(|| format!("loading calibrators from {}", path.display()))?;
            let first =
                loaded.gyro.iter().chain(loaded.acc.iter()).next().map(|s| info(s, "")).context("no gyro/ or acc/ model in that folder")?;
            *self.loaded.lock().unwrap_or_else(PoisonError::into_inner) = (loaded, String::new());
            Ok(first)
        }
        fn apply(&self, _sequence: &Sequence, prepared: &mut Prepared) -> anyhow::Result<()> {
            let guard = self.loaded.lock().unwrap_or_else(PoisonError::into_inner);
            guard.0.apply(prepared).context("running the calibrators")
        }
        fn train(&self, _: &[Arc<SequenceData>], request: &TrainRequest, _: &JobObserver) -> anyhow::Result<CalibratorInfo> {
            anyhow::bail!(
                "training from the window is not wired yet: run `driftlab train --sensor {} --dataset PATH --train SEQ,... --out DIR`, then load DIR here",
                request.sensor.key()
            )
        }
    }
}
