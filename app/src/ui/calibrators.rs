//! The calibrators behind NN, as the app sees them: a small backend trait, the engine's
//! pure-Rust networks (desktop and browser alike; training in the `driftlab-torch` helper on the
//! desktop), and a backend without any, which says so.

use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};

use anyhow::Context as _;
use driftlab_engine::calib::{Calibrators, SensorCalibrator};
use driftlab_engine::provenance::{bundled_set_for, BundledSet};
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
/// (natively; in steps on the web) except [`CalibratorBackend::status`] and
/// [`CalibratorBackend::loaded`], which must be cheap.
pub trait CalibratorBackend: Send + Sync {
    /// `Ok` when calibrators can be used; otherwise why not (shown in the Calibrators panel).
    fn status(&self) -> Result<(), String>;
    /// The networks loaded now.
    fn loaded(&self) -> Vec<CalibratorInfo>;
    /// Loads a calibrator folder (`gyro/`, `acc/`: safetensors weights or TorchScript) from `path`.
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo>;
    /// Loads a calibrator folder given as files (a browser's drop or pick, a zip's entries).
    fn load_files(&self, name: &str, files: &[(String, Vec<u8>)]) -> anyhow::Result<CalibratorInfo>;
    /// The networks that calibrate `sequence`, or why there are none.
    fn serving(&self, sequence: &Sequence) -> Result<Arc<Calibrators>, String>;
    /// Fills NN of the sensors that have a calibrator for `sequence`, or says why NN is missing.
    fn apply(&self, sequence: &Sequence, prepared: &mut Prepared) -> anyhow::Result<()> {
        match self.serving(sequence) {
            Ok(set) => set.apply(prepared).context("running the calibrators"),
            Err(why) => {
                prepared.set_nn_missing(&why);
                Ok(())
            }
        }
    }
    /// Trains a calibrator, reporting progress and the loss (with
    /// [`JobObserver::push_curve`]) and stopping when cancelled.
    fn train(&self, sequences: &[Arc<SequenceData>], request: &TrainRequest, observer: &JobObserver) -> anyhow::Result<CalibratorInfo>;
}

/// Why NN is empty with [`NoCalibrators`].
pub const NO_BACKEND: &str = "no calibrators in use; NN shows as “no calibrator loaded”";

/// Why the browser cannot train.
pub const NO_TRAINING_WEB: &str =
    "training needs libtorch, which does not run in the browser: train in the desktop app or with `driftlab train`, then load the model folder here";

/// A backend without calibrators: NN stays absent, honestly (tests, and evaluations that must not
/// depend on any network).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoCalibrators;

impl CalibratorBackend for NoCalibrators {
    fn status(&self) -> Result<(), String> {
        Err(NO_BACKEND.to_string())
    }
    fn loaded(&self) -> Vec<CalibratorInfo> {
        Vec::new()
    }
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("cannot load {}: {NO_BACKEND}", path.display())
    }
    fn load_files(&self, name: &str, _: &[(String, Vec<u8>)]) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("cannot load {name}: {NO_BACKEND}")
    }
    fn serving(&self, _: &Sequence) -> Result<Arc<Calibrators>, String> {
        Err(NO_BACKEND.to_string())
    }
    fn train(&self, _: &[Arc<SequenceData>], _: &TrainRequest, _: &JobObserver) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("cannot train: {NO_BACKEND}")
    }
}

/// The backend the app uses: the engine's networks, starting with the pretrained weights built
/// into the binary.
pub fn default_backend() -> Arc<dyn CalibratorBackend> {
    Arc::new(NnCalibrators::pretrained())
}

/// The networks in use: one bundled set for EuRoC's ADIS16448 and one for the synthetic flights
/// (a calibrator learns one IMU, and the simulated one is not EuRoC's; other IMUs get none), or
/// the set the user loaded or trained, which serves every sequence. Each set is shared whole and
/// swapped whole on load or training; the UI reads only `infos`, which no computation holds.
pub struct NnCalibrators {
    nets: Mutex<Nets>,
    infos: Mutex<Vec<CalibratorInfo>>,
    status: Result<(), String>,
}

/// The bundled sets (`Err`: why a set is missing), and the one the user loaded or trained.
#[derive(Clone)]
struct Nets {
    recordings: Result<Arc<Calibrators>, String>,
    synthetic: Result<Arc<Calibrators>, String>,
    user: Option<Arc<Calibrators>>,
}

impl NnCalibrators {
    /// Starts with the pretrained weights (`assets/calib/` for recordings,
    /// `assets/calib/synthetic/` for the synthetic flights), or none with the reason.
    pub fn pretrained() -> NnCalibrators {
        let mut infos = Vec::new();
        let mut take = |loaded: driftlab_engine::Result<Calibrators>, origin: &str| match loaded {
            Ok(c) => {
                infos.extend(c.gyro.iter().chain(c.acc.iter()).map(|s| info(s, origin)));
                Ok(Arc::new(c))
            }
            Err(e) => Err(format!("no pretrained calibrators: {e}")),
        };
        let recordings = take(Calibrators::pretrained(), "recordings: EuRoC's ADIS16448 (assets/calib)");
        let synthetic = take(Calibrators::pretrained_synthetic(), "synthetic flights (assets/calib/synthetic)");
        // Either set alone still calibrates what it was made for.
        let status = match (&recordings, &synthetic) {
            (Err(a), Err(b)) => Err(format!("{a}; {b}")),
            _ => Ok(()),
        };
        NnCalibrators { nets: Mutex::new(Nets { recordings, synthetic, user: None }), infos: Mutex::new(infos), status }
    }

    /// Uses `calibrators` for every sequence from now on; says what the first network is.
    fn replace(&self, calibrators: Calibrators, origin: &str) -> anyhow::Result<CalibratorInfo> {
        let infos: Vec<CalibratorInfo> = calibrators.gyro.iter().chain(calibrators.acc.iter()).map(|s| info(s, origin)).collect();
        let first = infos.first().cloned().context("no gyro/ or acc/ model in that folder")?;
        *self.infos.lock().unwrap_or_else(PoisonError::into_inner) = infos;
        self.nets.lock().unwrap_or_else(PoisonError::into_inner).user = Some(Arc::new(calibrators));
        Ok(first)
    }

    fn nets(&self) -> Nets {
        self.nets.lock().unwrap_or_else(PoisonError::into_inner).clone()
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
        None => details.push(("format".into(), "TorchScript module (run by libtorch in the driftlab-torch helper)".into())),
    }
    let source = if origin.is_empty() { c.source().display().to_string() } else { origin.to_string() };
    CalibratorInfo { sensor, name: name.into(), source, details }
}

impl CalibratorBackend for NnCalibrators {
    fn status(&self) -> Result<(), String> {
        self.status.clone()
    }
    fn loaded(&self) -> Vec<CalibratorInfo> {
        self.infos.lock().unwrap_or_else(PoisonError::into_inner).clone()
    }
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let loaded = Calibrators::load(path).with_context(|| format!("loading calibrators from {}", path.display()))?;
            self.replace(loaded, "")
        }
        #[cfg(target_arch = "wasm32")]
        anyhow::bail!("the browser opens model folders as files (a zip, or the folder's files): {}", path.display())
    }
    fn load_files(&self, name: &str, files: &[(String, Vec<u8>)]) -> anyhow::Result<CalibratorInfo> {
        let loaded = Calibrators::from_files(name, files).with_context(|| format!("loading calibrators from {name}"))?;
        self.replace(loaded, "")
    }
    /// The user's set, else the bundled set the engine's one rule picks (the same as the command
    /// line's), else why there is none.
    fn serving(&self, sequence: &Sequence) -> Result<Arc<Calibrators>, String> {
        let nets = self.nets();
        if let Some(user) = nets.user {
            return Ok(user);
        }
        match bundled_set_for(sequence)? {
            BundledSet::Euroc => nets.recordings,
            BundledSet::Synthetic => nets.synthetic,
        }
    }
    /// Trains a calibrator in the `driftlab-torch` helper on the chosen sequences (the paper's
    /// split: first 90 s train, the rest validate) into a folder under the system's temporary
    /// directory, then uses it for every sequence. The accelerometer network reads the angular
    /// rate of the gyroscope network serving those sequences (bundled, loaded or trained), saved
    /// beside it; a new gyroscope network drops the accelerometer network, which read the
    /// previous one. A helper that crashes or runs out of memory is an error; the app goes on.
    #[cfg(not(target_arch = "wasm32"))]
    fn train(&self, sequences: &[Arc<SequenceData>], request: &TrainRequest, observer: &JobObserver) -> anyhow::Result<CalibratorInfo> {
        use driftlab_engine::calib::helper::{self, TrainRequest as HelperRequest};
        use driftlab_engine::calib::{Architecture, EpochReport, TrainConfig, TrainObserver};
        use driftlab_engine::progress::Observer;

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

        let train: Vec<&Sequence> = sequences
            .iter()
            .filter(|s| request.sequences.contains(&s.sequence.name) && s.prepared.is_some())
            .map(|s| &s.sequence)
            .collect();
        anyhow::ensure!(!train.is_empty(), "choose at least one loaded sequence with IMU data to train on");
        let config = TrainConfig { epochs: request.epochs as usize, learning_rate: request.learning_rate, ..TrainConfig::default() };
        let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let root = std::env::temp_dir().join(format!("driftlab-trained-{stamp}"));
        let sensor = request.sensor;
        let gyro = match sensor {
            Sensor::Acc => match self.serving(train[0]).ok().as_ref().and_then(|set| set.gyro.as_ref()) {
                Some(g) => {
                    let dir = root.join(Sensor::Gyro.key());
                    g.save(&dir).with_context(|| format!("saving the gyroscope network beside the new one in {}", dir.display()))?;
                    Some(dir)
                }
                None => None,
            },
            Sensor::Gyro => None,
        };
        let data = tempfile::tempdir().context("a temporary folder for the training data")?;
        let helper_request = HelperRequest {
            sensor,
            architecture: Architecture::for_sensor(sensor),
            config,
            train: crate::train::write_for_helper(&train, data.path())?,
            validation: Vec::new(),
            gyro,
            out: root.join(sensor.key()),
            // One libtorch thread: the UI keeps a core.
            threads: Some(1),
        };
        let what = match sensor {
            Sensor::Gyro => "training the gyroscope calibrator",
            Sensor::Acc => "training the accelerometer calibrator",
        };
        helper::train(&helper_request, &Feed(observer)).context(what)?;
        let trained = Calibrators::load(&root).with_context(|| format!("loading the trained model from {}", root.display()))?;
        let new = match sensor {
            Sensor::Gyro => trained.gyro.as_ref(),
            Sensor::Acc => trained.acc.as_ref(),
        };
        let first = new.map(|c| info(c, "")).context("training wrote no model")?;
        self.replace(trained, "")?;
        Ok(first)
    }
    #[cfg(target_arch = "wasm32")]
    fn train(&self, _: &[Arc<SequenceData>], _: &TrainRequest, _: &JobObserver) -> anyhow::Result<CalibratorInfo> {
        anyhow::bail!("{NO_TRAINING_WEB}")
    }
}
