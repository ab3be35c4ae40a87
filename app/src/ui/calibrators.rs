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
    use driftlab_engine::calib::{self, Architecture, Calibrators, EpochReport, SensorCalibrator, TrainConfig, TrainObserver};
    use driftlab_engine::progress::Observer;
    use driftlab_engine::provenance::{bundled_set_for, BundledSet};
    use driftlab_engine::{Prepared, Sensor, Sequence};

    use super::{CalibratorBackend, CalibratorInfo, JobObserver, SequenceData, TrainRequest};

    /// The networks in use: one bundled set for EuRoC's ADIS16448 and one for the synthetic
    /// flights (a calibrator learns one IMU, and the simulated one is not EuRoC's; other IMUs
    /// get none), or the set the user loaded or trained, which serves every sequence. libtorch tensors are not `Sync`, so each set sits
    /// behind a mutex of its own, swapped whole on load or training; the UI reads only `infos`,
    /// which no computation holds.
    pub struct TorchCalibrators {
        nets: Mutex<Nets>,
        infos: Mutex<Vec<CalibratorInfo>>,
        status: Result<(), String>,
    }

    type Shared = Arc<Mutex<Calibrators>>;

    /// The bundled sets, and the one the user loaded or trained, which serves every sequence.
    #[derive(Clone)]
    struct Nets {
        recordings: Shared,
        synthetic: Shared,
        user: Option<Shared>,
    }

    impl Nets {
        /// The set that calibrates `seq`: the user's, else the bundled set the engine's one rule
        /// picks (the same as the command line's), else why there is none.
        fn serving(self, seq: &Sequence) -> Result<Shared, String> {
            if let Some(user) = self.user {
                return Ok(user);
            }
            match bundled_set_for(seq)? {
                BundledSet::Euroc => Ok(self.recordings),
                BundledSet::Synthetic => Ok(self.synthetic),
            }
        }
    }

    impl TorchCalibrators {
        /// Starts with the pretrained weights (`assets/calib/` for recordings,
        /// `assets/calib/synthetic/` for the synthetic flights), or none with the reason.
        pub fn pretrained() -> TorchCalibrators {
            // One libtorch thread: the UI thread must keep a core.
            calib::set_threads(1);
            let none = || Arc::new(Mutex::new(Calibrators { gyro: None, acc: None }));
            let mut infos = Vec::new();
            let mut problems = Vec::new();
            let mut take = |loaded: driftlab_engine::Result<Calibrators>, origin: &str| match loaded {
                Ok(c) => {
                    infos.extend(c.gyro.iter().chain(c.acc.iter()).map(|s| info(s, origin)));
                    Arc::new(Mutex::new(c))
                }
                Err(e) => {
                    problems.push(format!("no pretrained calibrators: {e}"));
                    none()
                }
            };
            let recordings = take(Calibrators::pretrained(), "recordings: EuRoC's ADIS16448 (assets/calib)");
            let synthetic = take(Calibrators::pretrained_synthetic(), "synthetic flights (assets/calib/synthetic)");
            TorchCalibrators {
                nets: Mutex::new(Nets { recordings, synthetic, user: None }),
                // Either set alone still calibrates what it was made for.
                status: if infos.is_empty() { Err(problems.join("; ")) } else { Ok(()) },
                infos: Mutex::new(infos),
            }
        }

        /// Uses `calibrators` for every sequence from now on.
        fn replace(&self, calibrators: Calibrators, origin: &str) {
            let infos = calibrators.gyro.iter().chain(calibrators.acc.iter()).map(|s| info(s, origin)).collect();
            *self.infos.lock().unwrap_or_else(PoisonError::into_inner) = infos;
            self.nets.lock().unwrap_or_else(PoisonError::into_inner).user = Some(Arc::new(Mutex::new(calibrators)));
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
        let source = if origin.is_empty() { c.source().display().to_string() } else { origin.to_string() };
        CalibratorInfo { sensor, name: name.into(), source, details }
    }

    /// Feeds the panel's progress bar and loss curve, and its cancel button, to training.
    struct Feed<'a>(&'a JobObserver);

    impl TrainObserver for Feed<'_> {
        fn epoch(&self, r: &EpochReport) {
            self.0.progress(r.epoch as u64, r.epochs as u64, &format!("epoch {} of {}: loss {:.4e}", r.epoch, r.epochs, r.train_loss));
            self.0.push_curve(r.epoch as f64, r.train_loss);
        }
        fn cancelled(&self) -> bool {
            Observer::cancelled(self.0)
        }
    }

    impl CalibratorBackend for TorchCalibrators {
        fn status(&self) -> Result<(), String> {
            self.status.clone()
        }
        fn loaded(&self) -> Vec<CalibratorInfo> {
            self.infos.lock().unwrap_or_else(PoisonError::into_inner).clone()
        }
        fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
            let loaded = Calibrators::load(path).with_context(|| format!("loading calibrators from {}", path.display()))?;
            let first =
                loaded.gyro.iter().chain(loaded.acc.iter()).next().map(|s| info(s, "")).context("no gyro/ or acc/ model in that folder")?;
            self.replace(loaded, "");
            Ok(first)
        }
        fn apply(&self, sequence: &Sequence, prepared: &mut Prepared) -> anyhow::Result<()> {
            let set = self.nets.lock().unwrap_or_else(PoisonError::into_inner).clone().serving(sequence);
            match set {
                Ok(set) => set.lock().unwrap_or_else(PoisonError::into_inner).apply(prepared).context("running the calibrators"),
                Err(why) => {
                    prepared.set_nn_missing(&why);
                    Ok(())
                }
            }
        }
        /// Trains a calibrator on the chosen sequences (the paper's split: first 90 s train, the
        /// rest validate) into a folder under the system's temporary directory, then uses it for
        /// every sequence. The accelerometer network reads the angular rate of the gyroscope
        /// network serving those sequences (bundled, loaded or trained), saved beside it; a new
        /// gyroscope network drops the accelerometer network, which read the previous one.
        fn train(&self, sequences: &[Arc<SequenceData>], request: &TrainRequest, observer: &JobObserver) -> anyhow::Result<CalibratorInfo> {
            let train: Vec<Sequence> = sequences
                .iter()
                .filter(|s| request.sequences.contains(&s.sequence.name) && s.prepared.is_some())
                .map(|s| s.sequence.clone())
                .collect();
            anyhow::ensure!(!train.is_empty(), "choose at least one loaded sequence with IMU data to train on");
            let config = TrainConfig { epochs: request.epochs as usize, learning_rate: request.learning_rate, ..TrainConfig::default() };
            let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
            let root = std::env::temp_dir().join(format!("driftlab-trained-{stamp}"));
            let sensor = request.sensor;
            let gyro = if sensor == Sensor::Acc {
                let set = self.nets.lock().unwrap_or_else(PoisonError::into_inner).clone().serving(&train[0]);
                let guard = set.as_ref().map(|s| s.lock().unwrap_or_else(PoisonError::into_inner));
                match guard.as_ref().ok().and_then(|g| g.gyro.as_ref()) {
                    Some(g) => {
                        let dir = root.join(Sensor::Gyro.key());
                        g.save(&dir).with_context(|| format!("saving the gyroscope network beside the new one in {}", dir.display()))?;
                        Some(SensorCalibrator::load(&dir, Sensor::Gyro).context("reloading the gyroscope network")?)
                    }
                    None => None,
                }
            } else {
                None
            };
            let out = root.join(sensor.key());
            let what = match sensor {
                Sensor::Gyro => "training the gyroscope calibrator",
                Sensor::Acc => "training the accelerometer calibrator",
            };
            calib::train(sensor, &Architecture::for_sensor(sensor), &train, &[], gyro.as_ref(), &config, &out, &Feed(observer))
                .context(what)?;
            drop(gyro);
            let trained = Calibrators::load(&root).with_context(|| format!("loading the trained model from {}", root.display()))?;
            let new = match sensor {
                Sensor::Gyro => trained.gyro.as_ref(),
                Sensor::Acc => trained.acc.as_ref(),
            };
            let info = new.map(|c| info(c, "")).context("training wrote no model")?;
            self.replace(trained, "");
            Ok(info)
        }
    }
}
