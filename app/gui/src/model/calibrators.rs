//! The calibrators behind NN and the comparison, as the app sees them: a small backend trait,
//! the engine's pure-Rust networks and static fits (desktop and browser alike; training in the
//! `driftlab-torch` helper on the desktop), held as named sets of which the user picks the one
//! that fills NN, and a backend without any, which says so.

use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};

use anyhow::Context as _;
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::calib::{CalibratorKind, Calibrators, ModelMeta, SensorCalibrator, TrainConfig};
use driftlab_engine::provenance::{BundledSet, DataSpan};
use driftlab_engine::{Sensor, Sequence};

use crate::model::workspace::SequenceData;
use crate::platform::jobs::JobObserver;

/// Prepares, calibrates and evaluates one sequence with the figures' time series: the engine's
/// one pipeline ([`pipeline::evaluate_one`]), with the sets `calibrators` hold now.
pub fn evaluate_sequence(sequence: Sequence, calibrators: &dyn CalibratorBackend) -> SequenceData {
    SequenceData::of(driftlab_engine::pipeline::evaluate_one(sequence, &calibrators.calibrator_sets(), &crate::model::workspace::OPTIONS))
}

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

/// One calibrator set the app holds: the bundled networks, or a folder loaded or trained.
#[derive(Debug, Clone, PartialEq)]
pub struct SetInfo {
    /// Its name in the comparison and the panel: [`BUNDLED`], or the folder's.
    pub name: String,
    /// Whether it fills NN in every view.
    pub nn: bool,
    /// Its models, one per sensor (per kind of data for the bundled set).
    pub networks: Vec<CalibratorInfo>,
}

pub use driftlab_engine::calib::sets::BUNDLED;

/// The name of the set trained in this session (a new training replaces it).
pub const TRAINED: &str = "trained here";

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

/// What a training run left.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    /// The new model: where several seeds were asked, their ensemble's (the mean of their outputs).
    pub info: CalibratorInfo,
    /// The seeds trained, in order (a cancelled one counts: its last weights are kept).
    pub seeds: Vec<u64>,
    /// How many seeds were asked for.
    pub asked: usize,
    /// Set when cancelled: what was kept.
    pub cancelled: Option<String>,
}

impl Trained {
    /// What the panel says of it once it fills NN.
    pub fn summary(&self) -> String {
        let seeds = self.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
        let seeds = if self.seeds.len() == 1 { format!("seed {seeds}") } else { format!("seeds {seeds}") };
        let what = match (&self.cancelled, self.asked) {
            (Some(note), 1) => format!("{note}: {} fills NN", self.info.name),
            (Some(note), _) => format!("{note} ({seeds}), which fill NN"),
            (None, 1) => format!("trained {}", self.info.name),
            (None, _) => format!("trained {} ({seeds}): NN is the mean of their outputs", self.info.name),
        };
        format!("{what} — evaluation updated")
    }
}

/// The calibrators the app can load, apply and train. Every method runs on a worker thread
/// (natively; in steps on the web) except [`CalibratorBackend::status`],
/// [`CalibratorBackend::loaded`], [`CalibratorBackend::sets`], [`CalibratorBackend::choose_nn`]
/// and [`CalibratorBackend::remove`], which must be cheap.
pub trait CalibratorBackend: Send + Sync {
    /// `Ok` when calibrators can be used; otherwise why not (shown in the Calibrators panel).
    fn status(&self) -> Result<(), String>;
    /// The models that fill NN now (those of the set chosen for NN).
    fn loaded(&self) -> Vec<CalibratorInfo>;
    /// Every set held, the bundled first, then in the order loaded.
    fn sets(&self) -> Vec<SetInfo> {
        Vec::new()
    }
    /// Makes set `name` fill NN from the next evaluation on; false if there is none of that name.
    fn choose_nn(&self, _name: &str) -> bool {
        false
    }
    /// Removes the loaded or trained set `name` (NN falls back to the bundled set if it filled
    /// NN); false if there is none of that name (the bundled set stays).
    fn remove(&self, _name: &str) -> bool {
        false
    }
    /// Loads a calibrator folder (`gyro/`, `acc/`: safetensors weights, a static fit, seed
    /// ensembles or TorchScript) from `path` as a set named after the folder, which fills NN.
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo>;
    /// Loads a calibrator folder given as files (a browser's drop or pick, a zip's entries) as a
    /// set named `name` (less `.zip`), which fills NN.
    fn load_files(&self, name: &str, files: &[(String, Vec<u8>)]) -> anyhow::Result<CalibratorInfo>;
    /// The sets every evaluation runs by, as they are now (the engine's rule of which fills NN
    /// and which are compared, [`driftlab_engine::calib::sets`]).
    fn calibrator_sets(&self) -> CalibratorSets;
    /// The networks that fill NN of `sequence`, or why there are none.
    fn serving(&self, sequence: &Sequence) -> Result<Arc<Calibrators>, String> {
        self.calibrator_sets().serving(sequence)
    }
    /// Trains one calibrator per seed of `seeds`, in turn: one seed is one network, several an
    /// ensemble (`seedN/`), whose mean fills NN and whose spread the comparison shows. Reports
    /// progress (which seed, which epoch) and each seed's loss (with
    /// [`JobObserver::push_curve`], its epochs counted from 1 again); a cancel stops within the
    /// current seed and keeps the seeds trained so far as the ensemble.
    fn train_seeds(
        &self,
        sequences: &[Arc<SequenceData>],
        request: &TrainRequest,
        seeds: &[u64],
        observer: &JobObserver,
    ) -> anyhow::Result<Trained>;
    /// Trains one calibrator of the default seed, as [`CalibratorBackend::train_seeds`] does.
    fn train(&self, sequences: &[Arc<SequenceData>], request: &TrainRequest, observer: &JobObserver) -> anyhow::Result<CalibratorInfo> {
        self.train_seeds(sequences, request, &[TrainConfig::default().seed], observer).map(|t| t.info)
    }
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
    fn calibrator_sets(&self) -> CalibratorSets {
        CalibratorSets::none(NO_BACKEND)
    }
    fn train_seeds(&self, _: &[Arc<SequenceData>], _: &TrainRequest, _: &[u64], _: &JobObserver) -> anyhow::Result<Trained> {
        anyhow::bail!("cannot train: {NO_BACKEND}")
    }
}

/// The backend the app uses: the engine's networks, starting with the pretrained weights built
/// into the binary.
pub fn default_backend() -> Arc<dyn CalibratorBackend> {
    Arc::new(NnCalibrators::pretrained())
}

/// The sets held: one bundled set for EuRoC's ADIS16448 and one for the synthetic flights (a
/// calibrator learns one IMU, and the simulated one is not EuRoC's; other IMUs get none), shown
/// as one set, [`BUNDLED`], and the sets the user loaded or trained, by name, which serve every
/// sequence. One of them fills NN (the last loaded or trained, until the user chooses another);
/// all are compared. Each set is shared whole: a computation holds its `Arc`, not the lock.
pub struct NnCalibrators {
    nets: Mutex<Nets>,
    /// What the bundled sets hold, for the panel.
    bundled_infos: Vec<CalibratorInfo>,
    status: Result<(), String>,
}

/// The sets, and what each of the user's holds, for the panel.
#[derive(Clone)]
struct Nets {
    sets: CalibratorSets,
    /// Per user's set, by name, in the order they came.
    infos: Vec<(String, Vec<CalibratorInfo>)>,
}

impl NnCalibrators {
    /// Starts with the pretrained weights (`assets/calib/` for recordings,
    /// `assets/calib/synthetic/` for the synthetic flights), or none with the reason.
    pub fn pretrained() -> NnCalibrators {
        let sets = CalibratorSets::bundled();
        let mut infos = Vec::new();
        let mut missing = Vec::new();
        for (set, loaded) in sets.bundled_sets().into_iter().flatten() {
            let origin = match set {
                BundledSet::Euroc => "recordings: EuRoC's ADIS16448 (assets/calib)",
                BundledSet::Synthetic => "synthetic flights (assets/calib/synthetic)",
            };
            match loaded {
                Ok(c) => infos.extend(c.gyro.iter().chain(c.acc.iter()).map(|s| info(s, origin))),
                Err(e) => missing.push(e),
            }
        }
        // Either set alone still calibrates what it was made for.
        let status = if missing.len() == 2 { Err(missing.join("; ")) } else { Ok(()) };
        NnCalibrators { nets: Mutex::new(Nets { sets, infos: Vec::new() }), bundled_infos: infos, status }
    }

    /// Holds `calibrators` as set `name` (replacing one of that name: a folder loaded again),
    /// which fills NN from now on; says what its first model is.
    fn add(&self, name: &str, calibrators: Calibrators) -> anyhow::Result<CalibratorInfo> {
        let infos: Vec<CalibratorInfo> = calibrators.gyro.iter().chain(calibrators.acc.iter()).map(|s| info(s, "")).collect();
        let first = infos.first().cloned().context("no gyro/ or acc/ model in that folder")?;
        // The bundled set keeps its name.
        let name = if name == BUNDLED { format!("{name} (loaded)") } else { name.to_string() };
        let mut nets = self.nets.lock().unwrap_or_else(PoisonError::into_inner);
        nets.sets.add(&name, Arc::new(calibrators));
        match nets.infos.iter().position(|(n, _)| *n == name) {
            Some(i) => nets.infos[i].1 = infos,
            None => nets.infos.push((name, infos)),
        }
        Ok(first)
    }

    fn nets(&self) -> std::sync::MutexGuard<'_, Nets> {
        self.nets.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// A set's name from its folder's path or its zip's name: the last part, less `.zip`.
fn set_name(path: &str) -> String {
    let last = path.trim_end_matches(['/', '\\']).rsplit(['/', '\\']).next().unwrap_or(path);
    let name = last.strip_suffix(".zip").unwrap_or(last);
    if name.is_empty() {
        path.to_string()
    } else {
        name.to_string()
    }
}

/// One detail of a network's training, from its metadata.
type Detail = fn(&ModelMeta) -> Option<String>;

fn info(c: &SensorCalibrator, origin: &str) -> CalibratorInfo {
    let sensor = c.sensor();
    let kind = c.kind();
    let name = match (kind, sensor) {
        (CalibratorKind::Bias, _) => "static bias, x̃ + b",
        (CalibratorKind::Affine, _) => "static affine, A x̃ + b",
        (_, Sensor::Gyro) => "DIG gyroscope (Brossard et al.)",
        (_, Sensor::Acc) => "mean–variance accelerometer (Liu et al.)",
    };
    let members = c.members();
    // An ensemble's members are others than itself: one seed that a cancel kept is an ensemble too.
    let ensemble = members.first().is_some_and(|m| !std::ptr::eq(m, c));
    let name = match members.len() {
        1 if ensemble => format!("{name}, ensemble of 1 seed"),
        1 => name.to_string(),
        n => format!("{name}, ensemble of {n} seeds"),
    };
    let mut details = vec![("weights sha256".to_string(), c.weights_sha256().chars().take(16).collect())];
    let trained_on = |spans: &[DataSpan]| spans.iter().map(|s| s.sequence.clone()).collect::<Vec<_>>().join(", ");
    // A network's training, or each seed's of an ensemble (one value per seed, in its order).
    let metas: Vec<&ModelMeta> = members.iter().filter_map(SensorCalibrator::meta).collect();
    let per_seed: [(&str, Detail); 3] = [
        ("epochs (best)", |m| Some(format!("{} ({})", m.epochs, m.best_epoch))),
        ("final training loss", |m| Some(format!("{:.4e}", m.final_train_loss))),
        ("final validation loss", |m| m.final_validation_loss.map(|v| format!("{v:.4e}"))),
    ];
    match (metas.first(), c.static_meta()) {
        (Some(m), _) => {
            details.push(("trained on".into(), trained_on(&m.train)));
            for (key, value) in per_seed {
                let values: Vec<String> = metas.iter().filter_map(|m| value(m)).collect();
                if !values.is_empty() {
                    details.push((key.into(), values.join("; ")));
                }
            }
        }
        (None, Some(m)) => details.push(("trained on".into(), trained_on(&m.train))),
        (None, None) if kind == CalibratorKind::Torchscript => {
            details.push(("format".into(), "TorchScript module (run by libtorch in the driftlab-torch helper)".into()));
        }
        (None, None) => {}
    }
    if ensemble {
        details.push(("seeds".into(), c.seeds().iter().map(u64::to_string).collect::<Vec<_>>().join(", ")));
    }
    let source = if origin.is_empty() { c.source().display().to_string() } else { origin.to_string() };
    CalibratorInfo { sensor, name, source, details }
}

impl CalibratorBackend for NnCalibrators {
    fn status(&self) -> Result<(), String> {
        self.status.clone()
    }
    fn calibrator_sets(&self) -> CalibratorSets {
        self.nets().sets.clone()
    }
    fn loaded(&self) -> Vec<CalibratorInfo> {
        let nets = self.nets();
        let nn = nets.sets.nn_name();
        nets.infos.iter().find(|(n, _)| Some(n.as_str()) == nn).map_or_else(|| self.bundled_infos.clone(), |(_, infos)| infos.clone())
    }
    fn sets(&self) -> Vec<SetInfo> {
        let nets = self.nets();
        let nn = nets.sets.nn_name();
        let bundled = (!self.bundled_infos.is_empty()).then(|| SetInfo {
            name: BUNDLED.into(),
            nn: nn.is_none(),
            networks: self.bundled_infos.clone(),
        });
        let user =
            nets.infos.iter().map(|(name, infos)| SetInfo { name: name.clone(), nn: nn == Some(name.as_str()), networks: infos.clone() });
        bundled.into_iter().chain(user).collect()
    }
    fn choose_nn(&self, name: &str) -> bool {
        self.nets().sets.choose_nn(name)
    }
    fn remove(&self, name: &str) -> bool {
        let mut nets = self.nets();
        nets.infos.retain(|(n, _)| n != name);
        nets.sets.remove(name)
    }
    fn load(&self, path: &Path) -> anyhow::Result<CalibratorInfo> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let loaded = Calibrators::load(path).with_context(|| format!("loading calibrators from {}", path.display()))?;
            self.add(&set_name(&path.display().to_string()), loaded)
        }
        #[cfg(target_arch = "wasm32")]
        anyhow::bail!("the browser opens model folders as files (a zip, or the folder's files): {}", path.display())
    }
    fn load_files(&self, name: &str, files: &[(String, Vec<u8>)]) -> anyhow::Result<CalibratorInfo> {
        let loaded = Calibrators::from_files(name, files).with_context(|| format!("loading calibrators from {name}"))?;
        self.add(&set_name(name), loaded)
    }
    /// Trains a calibrator per seed in the `driftlab-torch` helper on the chosen sequences (the
    /// paper's split: first 90 s train, the rest validate), one seed after the other by the
    /// command line's loop, into a folder under the system's temporary directory (several seeds:
    /// `seedN/` each), then holds it as [`TRAINED`] (replacing the last one trained), which fills
    /// NN. The accelerometer network reads the angular rate of the gyroscope network serving
    /// those sequences (bundled, loaded or trained), saved beside it (an ensemble's seed k read
    /// by accelerometer seed k); a new gyroscope network drops the accelerometer network, which
    /// read the previous one. A helper that crashes or runs out of memory is an error; the app
    /// goes on.
    #[cfg(not(target_arch = "wasm32"))]
    fn train_seeds(
        &self,
        sequences: &[Arc<SequenceData>],
        request: &TrainRequest,
        seeds: &[u64],
        observer: &JobObserver,
    ) -> anyhow::Result<Trained> {
        use driftlab_engine::calib::helper::TrainRequest as HelperRequest;
        use driftlab_engine::calib::{Architecture, EpochReport, TrainObserver, SEED_PREFIX};
        use driftlab_engine::progress::Observer;

        /// Feeds the panel's progress bar (seed and epoch), loss curve and cancel button to one
        /// seed's training.
        struct Feed<'a> {
            observer: &'a JobObserver,
            /// The seed's place in the run, how many seeds, and its folder's name.
            index: u64,
            count: u64,
            folder: String,
        }
        impl Feed<'_> {
            fn report(&self, epoch: usize, epochs: usize, what: &str) {
                let seed =
                    if self.count > 1 { format!("seed {} of {} ({}) · ", self.index + 1, self.count, self.folder) } else { String::new() };
                let epochs = epochs as u64;
                self.observer.progress(self.index * epochs + epoch as u64, self.count * epochs, &format!("{seed}{what}"));
            }
        }
        impl TrainObserver for Feed<'_> {
            fn epoch(&self, r: &EpochReport) {
                self.report(r.epoch, r.epochs, &format!("epoch {} of {}: loss {:.4e}", r.epoch, r.epochs, r.train_loss));
                self.observer.push_curve(r.epoch as f64, r.train_loss);
            }
            fn cancelled(&self) -> bool {
                Observer::cancelled(self.observer)
            }
        }

        let train: Vec<&Sequence> = sequences
            .iter()
            .filter(|s| request.sequences.contains(&s.sequence.name) && s.prepared.is_some())
            .map(|s| &s.sequence)
            .collect();
        anyhow::ensure!(!train.is_empty(), "choose at least one loaded sequence with IMU data to train on");
        anyhow::ensure!(!seeds.is_empty(), "choose at least one seed to train");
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
        let template = HelperRequest {
            sensor,
            architecture: Architecture::for_sensor(sensor),
            config,
            train: crate::platform::training::write_for_helper(&train, data.path())?,
            validation: Vec::new(),
            gyro,
            out: root.join(sensor.key()),
            // One libtorch thread: the UI keeps a core.
            threads: Some(1),
        };
        let observe = |run: &crate::platform::training::SeedRun| {
            let feed = Feed { observer, index: run.index as u64, count: run.count as u64, folder: format!("{SEED_PREFIX}{}", run.seed) };
            feed.report(0, request.epochs as usize, "starting");
            feed
        };
        let ran = crate::platform::training::train_seeds(&template, seeds, seeds.len() > 1, observe, |_, _| ())?;
        let trained = Calibrators::load(&root).with_context(|| format!("loading the trained model from {}", root.display()))?;
        let new = match sensor {
            Sensor::Gyro => trained.gyro.as_ref(),
            Sensor::Acc => trained.acc.as_ref(),
        };
        let info = new.map(|c| info(c, "")).context("training wrote no model")?;
        let cancelled = ran.cancelled.then(|| match ran.cancel_note() {
            Some(note) => note,
            None if ran.count == 1 => "cancelled: stopped early, with the latest weights kept".to_string(),
            None => format!("cancelled within the last seed: all {} seeds kept, the last with its latest weights", ran.count),
        });
        self.add(TRAINED, trained)?;
        Ok(Trained { info, seeds: ran.trained, asked: ran.count, cancelled })
    }
    #[cfg(target_arch = "wasm32")]
    fn train_seeds(&self, _: &[Arc<SequenceData>], _: &TrainRequest, _: &[u64], _: &JobObserver) -> anyhow::Result<Trained> {
        anyhow::bail!("{NO_TRAINING_WEB}")
    }
}
