//! Inference: the NN variant of a whole sequence, in pure Rust from driftlab's own weights, or
//! through the `driftlab-torch` helper for a TorchScript module or `--engine torch`.

use std::path::{Path, PathBuf};

use super::network::BLOCK;
use super::static_fit::{StaticKind, StaticMeta};
use super::weights::{self, GyroInput, LoadedNet, ModelMeta, META_FILE, SEED_PREFIX, TORCHSCRIPT_FILE, WEIGHTS_FILE};
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::provenance::{DataSpan, Network};
use crate::signals::{Prepared, Sensor};

/// What runs driftlab's own networks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Engine {
    /// The pure-Rust forward pass ([`super::Net`]), in this process.
    #[default]
    Rust,
    /// libtorch, in the `driftlab-torch` helper process (a reference; not in the browser).
    Torch,
}

/// What computes a calibrated signal.
#[derive(Debug)]
enum Model {
    /// driftlab's network, run in pure Rust.
    Native(Box<LoadedNet>),
    /// A static calibration, `x̂ = A x̃ + b` (METHOD.md §5.1).
    Static(Box<StaticMeta>),
    /// Networks of several training seeds: the mean of their outputs.
    Ensemble(Vec<SensorCalibrator>),
    /// driftlab's network (its folder) or a TorchScript module (its file), run by libtorch in
    /// the helper process.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code, reason = "the browser has no helper process"))]
    Helper { path: PathBuf, meta: Option<Box<ModelMeta>> },
}

/// One sensor's calibrator, loaded.
#[derive(Debug)]
pub struct SensorCalibrator {
    sensor: Sensor,
    source: PathBuf,
    model: Model,
    weights_sha256: String,
    /// The files it was read from, by name (`model.json`, `weights.safetensors`): what
    /// [`SensorCalibrator::save`] writes back. Empty for TorchScript and ensembles.
    files: Vec<(&'static str, Vec<u8>)>,
    /// What its plausibility checks ([`SensorCalibrator::checked`]) warned of, until taken.
    warnings: std::sync::Mutex<Vec<crate::error::Warning>>,
}

/// What kind of calibrator, as reports name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibratorKind {
    /// driftlab's network (DIG or Liu et al.).
    Net,
    /// A constant bias.
    Bias,
    /// `A x̃ + b`.
    Affine,
    /// A TorchScript module.
    Torchscript,
}

impl CalibratorKind {
    /// `net`, `bias`, `affine` or `torchscript`.
    pub fn key(self) -> &'static str {
        match self {
            CalibratorKind::Net => "net",
            CalibratorKind::Bias => "bias",
            CalibratorKind::Affine => "affine",
            CalibratorKind::Torchscript => "torchscript",
        }
    }
}

/// The `kind` a `model.json` declares: `None` for driftlab's networks, which carry none.
fn declared_kind(path: &str, bytes: &[u8]) -> Result<Option<StaticKind>> {
    let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| Error::file(path, format!("not valid JSON: {e}")))?;
    match value.get("kind").and_then(|k| k.as_str()) {
        None | Some("net") => Ok(None),
        Some("bias") => Ok(Some(StaticKind::Bias)),
        Some("affine") => Ok(Some(StaticKind::Affine)),
        Some(other) => Err(Error::file(path, format!("kind {other:?}: this build knows net, bias and affine"))),
    }
}

impl SensorCalibrator {
    /// Loads the calibrator of `sensor` from a sensor folder: driftlab's `model.json` with
    /// `weights.safetensors`, or else a TorchScript `model.pt` (run by the helper).
    pub fn load(dir: &Path, sensor: Sensor) -> Result<SensorCalibrator> {
        SensorCalibrator::load_with(dir, sensor, Engine::Rust)
    }

    /// As [`SensorCalibrator::load`], driftlab's own networks run by `engine`.
    pub fn load_with(dir: &Path, sensor: Sensor, engine: Engine) -> Result<SensorCalibrator> {
        let meta_path = dir.join(META_FILE);
        if meta_path.exists() {
            let bytes = std::fs::read(&meta_path).map_err(|e| Error::io(meta_path.display(), e))?;
            if declared_kind(&meta_path.display().to_string(), &bytes)?.is_some() {
                let calibrator = SensorCalibrator::from_static_bytes(&dir.display().to_string(), &bytes)?;
                return calibrator.expect_sensor(sensor);
            }
        }
        if dir.join(META_FILE).exists() || dir.join(WEIGHTS_FILE).exists() {
            let (meta_bytes, weights) = weights::read_dir(dir)?;
            let calibrator = SensorCalibrator::from_bytes(&dir.display().to_string(), &meta_bytes, &weights)?;
            if calibrator.sensor != sensor {
                return Err(Error::file(
                    dir.join(META_FILE).display(),
                    format!("a {} calibrator where a {} one belongs", calibrator.sensor.key(), sensor.key()),
                ));
            }
            return match engine {
                Engine::Rust => Ok(calibrator),
                Engine::Torch => {
                    let meta = calibrator.meta().cloned().map(Box::new);
                    Ok(SensorCalibrator { model: Model::Helper { path: dir.to_path_buf(), meta }, ..calibrator })
                }
            };
        }
        let pt = dir.join(TORCHSCRIPT_FILE);
        if pt.exists() {
            return SensorCalibrator::torchscript(&pt, sensor);
        }
        let members = seed_folders(dir)?;
        if !members.is_empty() {
            let members = members.iter().map(|d| SensorCalibrator::load_with(d, sensor, engine)).collect::<Result<Vec<_>>>()?;
            return SensorCalibrator::ensemble(dir.to_path_buf(), members);
        }
        Err(Error::file(
            dir.display(),
            format!("no {META_FILE} + {WEIGHTS_FILE}, no {TORCHSCRIPT_FILE} and no {SEED_PREFIX}N/ folders: not a calibrator folder"),
        ))
    }

    fn expect_sensor(self, sensor: Sensor) -> Result<SensorCalibrator> {
        if self.sensor != sensor {
            return Err(Error::file(
                self.source.join(META_FILE).display(),
                format!("a {} calibrator where a {} one belongs", self.sensor.key(), sensor.key()),
            ));
        }
        Ok(self)
    }

    /// A static calibrator from the bytes of its `model.json` (`name` stands for the folder).
    pub fn from_static_bytes(name: &str, meta_json: &[u8]) -> Result<SensorCalibrator> {
        let meta = StaticMeta::parse(&format!("{name}/{META_FILE}"), meta_json)?;
        Ok(SensorCalibrator::from_static(PathBuf::from(name), meta, meta_json.to_vec()))
    }

    /// A static calibrator, with the bytes of the `model.json` it is written as.
    fn from_static(source: PathBuf, meta: StaticMeta, meta_json: Vec<u8>) -> SensorCalibrator {
        SensorCalibrator {
            sensor: meta.sensor,
            source,
            weights_sha256: weights::sha256_hex(&meta_json),
            model: Model::Static(Box::new(meta)),
            files: vec![(META_FILE, meta_json)],
            warnings: Default::default(),
        }
    }

    /// A freshly fitted static calibrator (see [`super::static_fit::train`]).
    pub fn fitted(source: PathBuf, meta: StaticMeta) -> Result<SensorCalibrator> {
        let json = serde_json::to_vec_pretty(&meta).map_err(|e| Error::file(source.display(), e.to_string()))?;
        Ok(SensorCalibrator::from_static(source, meta, json))
    }

    /// Networks of several seeds as one calibrator: the mean of their outputs. Its checksum is
    /// that of its members' checksums, in order.
    pub fn ensemble(source: PathBuf, members: Vec<SensorCalibrator>) -> Result<SensorCalibrator> {
        let Some(first) = members.first() else { return Err(Error::file(source.display(), "an ensemble of no calibrator")) };
        let sensor = first.sensor;
        if let Some(other) = members.iter().find(|m| m.sensor != sensor || matches!(m.model, Model::Ensemble(_))) {
            return Err(Error::file(
                other.source.display(),
                format!("not a {} calibrator of one seed, as the ensemble's others", sensor.key()),
            ));
        }
        let shas: Vec<&str> = members.iter().map(|m| m.weights_sha256.as_str()).collect();
        Ok(SensorCalibrator {
            sensor,
            source,
            weights_sha256: weights::sha256_hex(shas.join("\n").as_bytes()),
            model: Model::Ensemble(members),
            files: Vec::new(),
            warnings: Default::default(),
        })
    }

    /// Its members: the seeds of an ensemble, else itself alone.
    pub fn members(&self) -> &[SensorCalibrator] {
        match &self.model {
            Model::Ensemble(m) => m,
            _ => std::slice::from_ref(self),
        }
    }

    /// What kind of calibrator it is (an ensemble's members are all of one kind).
    pub fn kind(&self) -> CalibratorKind {
        match &self.model {
            Model::Native(_) => CalibratorKind::Net,
            Model::Static(m) => match m.kind {
                StaticKind::Bias => CalibratorKind::Bias,
                StaticKind::Affine => CalibratorKind::Affine,
            },
            Model::Helper { meta: Some(_), .. } => CalibratorKind::Net,
            Model::Helper { meta: None, .. } => CalibratorKind::Torchscript,
            Model::Ensemble(m) => m[0].kind(),
        }
    }

    /// The training seeds of a network, or of each member of an ensemble (none for static fits).
    pub fn seeds(&self) -> Vec<u64> {
        match &self.model {
            Model::Ensemble(m) => m.iter().flat_map(SensorCalibrator::seeds).collect(),
            _ => self.meta().map(|m| vec![m.training.seed]).unwrap_or_default(),
        }
    }

    /// The fitted calibration, for static calibrators.
    pub fn static_meta(&self) -> Option<&StaticMeta> {
        match &self.model {
            Model::Static(m) => Some(m),
            _ => None,
        }
    }

    /// Training and validation spans: a network's or a fit's, an ensemble's members' together.
    fn spans(&self) -> (Vec<DataSpan>, Vec<DataSpan>) {
        match &self.model {
            Model::Static(m) => (m.train.clone(), m.validation.clone()),
            Model::Ensemble(members) => {
                let (mut train, mut validation) = (Vec::new(), Vec::new());
                for (t, v) in members.iter().map(SensorCalibrator::spans) {
                    train.extend(t.into_iter().filter(|s| !train.contains(s)).collect::<Vec<_>>());
                    validation.extend(v.into_iter().filter(|s| !validation.contains(s)).collect::<Vec<_>>());
                }
                (train, validation)
            }
            _ => self.meta().map(|m| (m.train.clone(), m.validation.clone())).unwrap_or_default(),
        }
    }

    /// The angular rate an accelerometer calibrator reads: `None` where it reads none (a static
    /// fit, a gyroscope calibrator), raw, or a gyroscope calibrator's (TorchScript: by contract).
    fn gyro_input(&self) -> Option<GyroInput> {
        match &self.model {
            Model::Static(_) => None,
            _ if self.sensor == Sensor::Gyro => None,
            Model::Ensemble(m) => m[0].gyro_input(),
            Model::Native(_) | Model::Helper { .. } => {
                Some(self.meta().map_or(GyroInput::Calibrated { weights_sha256: String::new() }, |m| m.gyro_input.clone()))
            }
        }
    }

    /// A calibrator from the bytes of `model.json` and `weights.safetensors` (`name` stands for
    /// the folder in messages), run in pure Rust.
    pub fn from_bytes(name: &str, meta_json: &[u8], weights: &[u8]) -> Result<SensorCalibrator> {
        let meta = weights::parse_meta(&format!("{name}/{META_FILE}"), meta_json)?;
        let loaded = weights::load_net(meta, &format!("{name}/{WEIGHTS_FILE}"), weights)?;
        Ok(SensorCalibrator::native(PathBuf::from(name), loaded, meta_json, weights))
    }

    /// driftlab's own network, run in pure Rust, with the bytes it was read from.
    fn native(source: PathBuf, loaded: LoadedNet, meta_json: &[u8], weights: &[u8]) -> SensorCalibrator {
        SensorCalibrator {
            sensor: loaded.meta.architecture.sensor,
            source,
            weights_sha256: loaded.meta.weights_sha256.clone(),
            model: Model::Native(Box::new(loaded)),
            files: vec![(META_FILE, meta_json.to_vec()), (WEIGHTS_FILE, weights.to_vec())],
            warnings: Default::default(),
        }
    }

    /// A TorchScript module (see the contract in [`super`]) as the calibrator of `sensor`, run by
    /// the helper; checked now on a short input, so that a broken file is an error at load.
    pub fn torchscript(path: &Path, sensor: Sensor) -> Result<SensorCalibrator> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path.display(), e))?;
        let calibrator = SensorCalibrator {
            sensor,
            source: path.to_path_buf(),
            model: Model::Helper { path: path.to_path_buf(), meta: None },
            weights_sha256: weights::sha256_hex(&bytes),
            files: Vec::new(),
            warnings: Default::default(),
        };
        calibrator.run(&[[0.0; 6]; 8])?;
        Ok(calibrator)
    }

    /// The sensor it calibrates.
    pub fn sensor(&self) -> Sensor {
        self.sensor
    }

    /// The folder or file it was loaded from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Metadata, for driftlab's own models (`None` for TorchScript).
    pub fn meta(&self) -> Option<&ModelMeta> {
        match &self.model {
            Model::Native(n) => Some(&n.meta),
            Model::Helper { meta, .. } => meta.as_deref(),
            Model::Static(_) | Model::Ensemble(_) => None,
        }
    }

    /// What runs it: pure Rust, or libtorch in the helper.
    pub fn engine(&self) -> Engine {
        match &self.model {
            Model::Native(_) | Model::Static(_) => Engine::Rust,
            Model::Helper { .. } => Engine::Torch,
            Model::Ensemble(m) => m[0].engine(),
        }
    }

    /// sha256 of the weights file (or of the TorchScript file).
    pub fn weights_sha256(&self) -> &str {
        &self.weights_sha256
    }

    /// This network as reports name it, with the data it saw.
    pub fn network(&self) -> Network {
        let (train, validation) = self.spans();
        Network { source: self.source.display().to_string(), weights_sha256: self.weights_sha256.clone(), train, validation }
    }

    /// Writes driftlab's own network to the sensor folder `dir` as it was read (`model.json`,
    /// `weights.safetensors`, each atomically), so that a network trained on its output can sit
    /// beside it. A TorchScript module cannot be written this way.
    pub fn save(&self, dir: &Path) -> Result<()> {
        if let Model::Ensemble(members) = &self.model {
            for (k, m) in members.iter().enumerate() {
                let name = m.seeds().first().map_or(format!("{SEED_PREFIX}{k}"), |s| format!("{SEED_PREFIX}{s}"));
                m.save(&dir.join(name))?;
            }
            return Ok(());
        }
        if self.files.is_empty() {
            return Err(Error::file(
                self.source.display(),
                "a TorchScript module: only driftlab's own networks are saved as a model folder",
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
        for (name, bytes) in &self.files {
            crate::files::write_atomic(&dir.join(name), bytes)?;
            weights::readable(&dir.join(name))?;
        }
        Ok(())
    }

    /// The calibrated signal of every row of `inputs` (`ã` then `ω`, f32, a whole recording).
    pub fn run(&self, inputs: &[[f32; 6]]) -> Result<Vec<[f32; 3]>> {
        let out = match &self.model {
            Model::Native(n) => n.net.forward(inputs),
            Model::Static(m) => apply_static(m, inputs, 0..inputs.len()),
            Model::Ensemble(members) => {
                let outs = members.iter().map(|m| m.run(inputs)).collect::<Result<Vec<_>>>()?;
                mean_rows(&outs)
            }
            #[cfg(not(target_arch = "wasm32"))]
            Model::Helper { path, .. } => super::helper::infer(path, self.sensor, inputs)?,
            #[cfg(target_arch = "wasm32")]
            Model::Helper { .. } => return Err(Error::Torch("libtorch does not run in the browser".into())),
        };
        self.checked(out, inputs)
    }

    /// Its output on the rows `range` only (pure Rust), or `None` where it runs in the helper.
    fn run_range(&self, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Option<Vec<[f32; 3]>> {
        match &self.model {
            Model::Native(n) => Some(n.net.forward_range(inputs, range)),
            Model::Static(m) => Some(apply_static(m, inputs, range)),
            Model::Helper { .. } | Model::Ensemble(_) => None,
        }
    }

    /// Its output on `inputs` (the rows it read), checked: one finite value per input, and
    /// plausible. Refused, naming the calibrator: an output beyond the sensor's physical range
    /// (per axis ±[`crate::dataset::GYRO_RANGE_RAD_S`] rad/s or ±[`crate::dataset::ACC_RANGE_M_S2`]
    /// m/s², or the largest |RAW| of the input where that is larger: the loader keeps RAW up to a
    /// wider range only where `sensor.yaml` declares it). Warned (see
    /// [`SensorCalibrator::take_warnings`]): an output farther from its RAW input than
    /// [`weights::FAR_FROM_INPUT`] times the largest correction of the network's training data
    /// ([`ModelMeta::max_correction`]; skipped for static fits, TorchScript modules and networks
    /// whose `model.json` does not record it), and a receptive field longer than the input.
    fn checked(&self, out: Vec<[f32; 3]>, inputs: &[[f32; 6]]) -> Result<Vec<[f32; 3]>> {
        let n = inputs.len();
        if out.len() != n {
            return Err(Error::file(self.source.display(), format!("{} outputs for {n} inputs; the contract is one per input", out.len())));
        }
        if out.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::file(self.source.display(), "calibrator output holds NaN or infinite values"));
        }
        let (first, range, unit, what) = match self.sensor {
            Sensor::Gyro => (3, crate::dataset::GYRO_RANGE_RAD_S, "rad/s", "gyroscope"),
            Sensor::Acc => (0, crate::dataset::ACC_RANGE_M_S2, "m/s²", "accelerometer"),
        };
        const AXES: [&str; 3] = ["x", "y", "z"];
        let raw = |row: &[f32; 6], axis: usize| f64::from(row[first + axis]);
        let largest_raw = inputs.iter().flat_map(|row| (0..3).map(move |a| raw(row, a).abs())).fold(0.0, f64::max);
        let limit = range.max(largest_raw);
        if let Some((k, axis, value)) =
            out.iter().enumerate().flat_map(|(k, v)| (0..3).map(move |a| (k, a, f64::from(v[a])))).find(|(_, _, v)| v.abs() > limit)
        {
            return Err(Error::file(
                self.source.display(),
                format!(
                    "calibrator output {value:.3e} {unit} (sample {}, axis {}) is beyond the {what}'s physical range of ±{limit} {unit}: not a plausible {}; its weights are wrong (scaled?) or it calibrates another sensor, so it is refused",
                    k + 1,
                    AXES[axis],
                    if self.sensor == Sensor::Gyro { "angular rate" } else { "specific force" }
                ),
            ));
        }
        let mut warnings = Vec::new();
        if let Some(meta) = self.meta() {
            let rf = meta.architecture.receptive_field();
            if u64::try_from(rf).is_ok_and(|rf| rf > n as u64) {
                warnings.push(crate::error::Warning::new(
                    self.source.display(),
                    None,
                    format!(
                        "receptive field of {rf} samples, longer than the {n} samples calibrated: every output sees the first sample repeated where it was trained on history, so NN is not what the network was trained to give"
                    ),
                ));
            }
            if let Some(largest) = meta.max_correction.filter(|c| *c > 0.0) {
                let far = out
                    .iter()
                    .zip(inputs)
                    .enumerate()
                    .flat_map(|(k, (v, row))| (0..3).map(move |a| (k, a, (f64::from(v[a]) - raw(row, a)).abs())))
                    .fold(None, |best: Option<(usize, usize, f64)>, x| if best.is_some_and(|b| b.2 >= x.2) { best } else { Some(x) });
                if let Some((k, axis, d)) = far.filter(|f| f.2 > weights::FAR_FROM_INPUT * largest) {
                    warnings.push(crate::error::Warning::new(
                        self.source.display(),
                        None,
                        format!(
                            "NN − RAW reaches {d:.3e} {unit} (sample {}, axis {}), more than {} times the largest correction in the network's training data ({largest:.3e} {unit}): its output is far from anything it was trained to do",
                            k + 1,
                            AXES[axis],
                            weights::FAR_FROM_INPUT
                        ),
                    ));
                }
            }
        }
        if !warnings.is_empty() {
            let mut kept = self.warnings.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            for w in warnings {
                // Bounded: an app that never takes them keeps the first few.
                if kept.len() < 64 && !kept.contains(&w) {
                    kept.push(w);
                }
            }
        }
        Ok(out)
    }

    /// What its plausibility checks warned of since they were last taken (an ensemble's
    /// members' too): outputs far from their inputs, a receptive field longer than the input.
    pub fn take_warnings(&self) -> Vec<crate::error::Warning> {
        let mut taken = std::mem::take(&mut *self.warnings.lock().unwrap_or_else(std::sync::PoisonError::into_inner));
        if let Model::Ensemble(members) = &self.model {
            taken.extend(members.iter().flat_map(SensorCalibrator::take_warnings));
        }
        taken
    }
}

/// A static calibration of the rows `range`: its sensor's channels, `A x̃ + b`.
fn apply_static(meta: &StaticMeta, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Vec<[f32; 3]> {
    let first = match meta.sensor {
        Sensor::Acc => 0,
        Sensor::Gyro => 3,
    };
    inputs[range]
        .iter()
        .map(|row| {
            let x = Vec3::new(f64::from(row[first]), f64::from(row[first + 1]), f64::from(row[first + 2]));
            let y = meta.apply(&x);
            [y.x as f32, y.y as f32, y.z as f32]
        })
        .collect()
}

/// The mean of several calibrators' outputs, row by row (computed in f64).
fn mean_rows(outputs: &[Vec<[f32; 3]>]) -> Vec<[f32; 3]> {
    let k = outputs.len().max(1) as f64;
    (0..outputs.first().map_or(0, Vec::len))
        .map(|i| std::array::from_fn(|c| (outputs.iter().map(|o| f64::from(o[i][c])).sum::<f64>() / k) as f32))
        .collect()
}

/// The `seedN/` folders of an ensemble inside `dir`, in seed order.
fn seed_folders(dir: &Path) -> Result<Vec<PathBuf>> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(Vec::new()) };
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir.display(), e))?;
        let name = entry.file_name().to_string_lossy().to_string();
        if let Some(seed) = name.strip_prefix(SEED_PREFIX).and_then(|n| n.parse::<u64>().ok()) {
            if entry.path().is_dir() {
                found.push((seed, entry.path()));
            }
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// The rows both networks read, f32 as they were trained: specific force `ã`, then angular rate `ω`.
pub fn imu_rows(acc: &[Vec3], gyro: &[Vec3]) -> Vec<[f32; 6]> {
    acc.iter().zip(gyro).map(|(a, w)| [a.x, a.y, a.z, w.x, w.y, w.z].map(|x| x as f32)).collect()
}

/// Calibrated angular rate and specific force, each where its calibrator exists.
pub type Calibrated = (Option<Vec<Vec3>>, Option<Vec<Vec3>>);

/// The calibrators of a calibrator folder: `DIR/gyro/` and/or `DIR/acc/`.
#[derive(Debug, Default)]
pub struct Calibrators {
    /// The gyroscope calibrator (DIG), if any.
    pub gyro: Option<SensorCalibrator>,
    /// The accelerometer calibrator (Liu et al.), if any.
    pub acc: Option<SensorCalibrator>,
}

/// The calibrators of `$dir` (under `assets/calib/` as `$sub`): their `model.json` built into
/// the binary, and their weights too, except in the browser's build, which gets them from the
/// page ([`provide_bundled_weights`]): 1.2 MB that would not compress, a quarter of its download.
#[cfg(any(driftlab_pretrained, driftlab_pretrained_synthetic))]
macro_rules! bundled {
    ($dir:literal, $sub:literal, $set:expr) => {{
        macro_rules! asset {
            ($f:literal) => {
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/calib/", $sub, $f))
            };
        }
        #[cfg(not(target_arch = "wasm32"))]
        let [gyro_weights, acc_weights]: [&[u8]; 2] = [asset!("gyro/weights.safetensors"), asset!("acc/weights.safetensors")];
        #[cfg(target_arch = "wasm32")]
        let [gyro_weights, acc_weights]: [&[u8]; 2] = {
            let Some([gyro, acc]) = FETCHED_WEIGHTS.get().map(|all| &all[$set as usize]) else {
                return Err(Error::file($dir, "the page has not given this build its weights (fetched beside the app)"));
            };
            [gyro.as_slice(), acc.as_slice()]
        };
        let gyro = SensorCalibrator::from_bytes(concat!($dir, "/gyro"), asset!("gyro/model.json"), gyro_weights)?;
        let acc = SensorCalibrator::from_bytes(concat!($dir, "/acc"), asset!("acc/model.json"), acc_weights)?;
        let calibrators = Calibrators { gyro: Some(gyro), acc: Some(acc) };
        calibrators.check()?;
        Ok(calibrators)
    }};
}

/// The bundled sets' weights as the page fetched them, by [`crate::provenance::BundledSet`], each `[gyro, acc]`.
#[cfg(target_arch = "wasm32")]
static FETCHED_WEIGHTS: std::sync::OnceLock<[[Vec<u8>; 2]; 2]> = std::sync::OnceLock::new();

/// Where each bundled set's weights are, relative to the page: `[[gyro, acc]; 2]` by
/// [`crate::provenance::BundledSet`] (`web/build.sh` copies them there).
pub const BUNDLED_WEIGHTS_URLS: [[&str; 2]; 2] = [
    ["calib/gyro/weights.safetensors", "calib/acc/weights.safetensors"],
    ["calib/synthetic/gyro/weights.safetensors", "calib/synthetic/acc/weights.safetensors"],
];

/// Gives the browser's build the bundled sets' weights (as [`BUNDLED_WEIGHTS_URLS`] lists them),
/// before anything asks for the sets; the first call counts. Each is checked against the checksum
/// its built-in `model.json` names when the set loads.
#[cfg(target_arch = "wasm32")]
pub fn provide_bundled_weights(weights: [[Vec<u8>; 2]; 2]) {
    FETCHED_WEIGHTS.set(weights).ok();
}

impl Calibrators {
    /// Loads `dir/gyro/` and `dir/acc/` (either may be absent, not both), checking that an
    /// accelerometer network trained on calibrated angular rate finds the gyroscope network it
    /// was trained with.
    pub fn load(dir: &Path) -> Result<Calibrators> {
        Calibrators::load_with(dir, Engine::Rust)
    }

    /// As [`Calibrators::load`], driftlab's own networks run by `engine`.
    pub fn load_with(dir: &Path, engine: Engine) -> Result<Calibrators> {
        let sub = |sensor: Sensor| -> Result<Option<SensorCalibrator>> {
            let d = dir.join(sensor.key());
            if d.is_dir() {
                SensorCalibrator::load_with(&d, sensor, engine).map(Some)
            } else {
                Ok(None)
            }
        };
        let calibrators = Calibrators { gyro: sub(Sensor::Gyro)?, acc: sub(Sensor::Acc)? };
        if calibrators.gyro.is_none() && calibrators.acc.is_none() {
            return Err(Error::file(dir.display(), "holds neither gyro/ nor acc/: not a calibrator folder"));
        }
        calibrators.check()?;
        Ok(calibrators)
    }

    /// The calibrators of a model folder given as files (a browser's picked folder, a zip's
    /// entries): `(path, bytes)` with paths ending in `gyro/model.json`, `acc/weights.safetensors`
    /// and so on. Loose `model.json` and `weights.safetensors` files with no folder are paired
    /// by the checksum the metadata names, and their sensor is the one the metadata says.
    pub fn from_files(name: &str, files: &[(String, Vec<u8>)]) -> Result<Calibrators> {
        let is = |path: &str, file: &str| path == file || path.ends_with(&format!("/{file}"));
        let metas: Vec<&(String, Vec<u8>)> = files.iter().filter(|(p, _)| is(p, META_FILE)).collect();
        let weights: Vec<&(String, Vec<u8>)> = files.iter().filter(|(p, _)| is(p, WEIGHTS_FILE)).collect();
        if metas.is_empty() {
            let pt = files.iter().any(|(p, _)| is(p, TORCHSCRIPT_FILE));
            return Err(Error::file(
                name,
                if pt {
                    format!("{TORCHSCRIPT_FILE} is a TorchScript module, which needs libtorch: open it in the desktop app")
                } else {
                    format!("no {META_FILE}: not a calibrator folder (it holds gyro/ and acc/ with {META_FILE} and {WEIGHTS_FILE})")
                },
            ));
        }
        let mut calibrators = Calibrators::default();
        for (meta_path, meta_bytes) in metas {
            let folder = meta_path.strip_suffix(META_FILE).unwrap_or("");
            let source = format!("{name}/{}", folder.trim_end_matches('/'));
            let calibrator = if declared_kind(&format!("{name}/{meta_path}"), meta_bytes)?.is_some() {
                SensorCalibrator::from_static_bytes(source.trim_end_matches('/'), meta_bytes)?
            } else {
                SensorCalibrator::native_from_files(name, meta_path, meta_bytes, folder, &weights)?
            };
            let slot = match calibrator.sensor {
                Sensor::Gyro => &mut calibrators.gyro,
                Sensor::Acc => &mut calibrators.acc,
            };
            if slot.is_some() {
                return Err(Error::file(name, format!("two {} calibrators", calibrator.sensor.key())));
            }
            *slot = Some(calibrator);
        }
        calibrators.check()?;
        Ok(calibrators)
    }
}

impl SensorCalibrator {
    /// driftlab's network from a folder given as files: its `model.json` at `meta_path`, and the
    /// weights beside it, else any whose checksum the metadata names.
    fn native_from_files(
        name: &str,
        meta_path: &str,
        meta_bytes: &[u8],
        folder: &str,
        weights: &[&(String, Vec<u8>)],
    ) -> Result<SensorCalibrator> {
        {
            let meta = weights::parse_meta(&format!("{name}/{meta_path}"), meta_bytes)?;
            // The weights beside it, else any whose checksum the metadata names.
            let beside = weights.iter().find(|(p, _)| p.strip_suffix(WEIGHTS_FILE) == Some(folder) && !folder.is_empty());
            let found = beside.or_else(|| weights.iter().find(|(_, b)| weights::sha256_hex(b) == meta.weights_sha256));
            let Some((weights_path, weights_bytes)) = found else {
                return Err(Error::file(
                    format!("{name}/{meta_path}"),
                    format!("no {WEIGHTS_FILE} beside it or with the checksum it names"),
                ));
            };
            let source = format!("{name}/{}", folder.trim_end_matches('/'));
            let loaded = weights::load_net(meta, &format!("{name}/{weights_path}"), weights_bytes)?;
            Ok(SensorCalibrator::native(PathBuf::from(source.trim_end_matches('/')), loaded, meta_bytes, weights_bytes))
        }
    }
}

impl Calibrators {
    /// The pretrained calibrators of the project's `assets/calib/`, built into the binary: for
    /// EuRoC's ADIS16448 (see the README for what they were trained on and what that means for
    /// other data).
    pub fn pretrained() -> Result<Calibrators> {
        #[cfg(driftlab_pretrained)]
        {
            bundled!("assets/calib", "", crate::provenance::BundledSet::Euroc)
        }
        #[cfg(not(driftlab_pretrained))]
        Err(Error::file("assets/calib", "this build holds no pretrained calibrators (assets/calib/ was empty when it was compiled)"))
    }

    /// The pretrained calibrators of `assets/calib/synthetic/`, built into the binary: trained on
    /// synthetic flights (seeds other than the built-in five) of the simulated ADIS16448, whose
    /// frame and errors are not EuRoC's.
    pub fn pretrained_synthetic() -> Result<Calibrators> {
        #[cfg(driftlab_pretrained_synthetic)]
        {
            bundled!("assets/calib/synthetic", "synthetic/", crate::provenance::BundledSet::Synthetic)
        }
        #[cfg(not(driftlab_pretrained_synthetic))]
        Err(Error::file("assets/calib/synthetic", "this build holds no pretrained calibrators for the synthetic flights"))
    }

    /// Whether each accelerometer calibrator gets the angular rate it was trained on: the
    /// gyroscope member of the same seed where both are ensembles of as many seeds, else the
    /// gyroscope calibrator as a whole.
    fn check(&self) -> Result<()> {
        let Some(acc) = &self.acc else { return Ok(()) };
        let paired = self.paired();
        for (k, member) in acc.members().iter().enumerate() {
            let Some(GyroInput::Calibrated { weights_sha256 }) = member.gyro_input() else { continue };
            let gyro =
                match &self.gyro {
                    None if weights_sha256.is_empty() => continue,
                    None => return Err(Error::file(
                        member.source().display(),
                        "the accelerometer network was trained on calibrated angular rate but there is no gyroscope calibrator beside it",
                    )),
                    Some(g) if paired => &g.members()[k],
                    Some(g) => g,
                };
            // A TorchScript module records no checksum: it reads whatever gyroscope is beside it.
            if !weights_sha256.is_empty() && gyro.weights_sha256() != weights_sha256 {
                return Err(Error::file(
                    member.source().display(),
                    format!(
                        "trained with the gyroscope weights {weights_sha256}, but {} holds {}",
                        gyro.source().display(),
                        gyro.weights_sha256()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Whether gyroscope and accelerometer are ensembles of as many seeds, member k reading member k.
    fn paired(&self) -> bool {
        match (&self.gyro, &self.acc) {
            (Some(g), Some(a)) => g.members().len() > 1 && g.members().len() == a.members().len(),
            _ => false,
        }
    }

    /// Calibrated angular rate and specific force of whole recordings (`n` samples each; the
    /// networks are causal, so sample k depends on samples ≤ k only).
    pub fn calibrate(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibrated> {
        Ok(self.calibrate_seeds(gyro_raw, acc_raw)?.mean)
    }

    /// As [`Calibrators::calibrate`], with each seed's output beside the ensemble's mean.
    pub fn calibrate_seeds(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Seeded> {
        let mut calibration = Calibration::new(self, gyro_raw, acc_raw)?;
        while !calibration.step(self, usize::MAX)? {}
        Ok(calibration.finish_seeds())
    }

    /// Fills the NN variants of `prepared` (one value per interval, as RAW) with the
    /// calibrators' outputs over the whole sequence. Runs on the calling thread: call it off a
    /// UI thread, or step a [`Calibration`] instead.
    pub fn apply(&self, prepared: &mut Prepared) -> Result<()> {
        let calibrated = self.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
        self.fill(prepared, calibrated)
    }

    /// Puts calibrated signals into `prepared`'s NN variants, with the networks' provenance.
    pub fn fill(&self, prepared: &mut Prepared, (gyro, acc): Calibrated) -> Result<()> {
        let m = prepared.aligned.len() - 1;
        for (calibrator, values) in [(&self.gyro, gyro), (&self.acc, acc)] {
            if let (Some(c), Some(mut v)) = (calibrator, values) {
                v.truncate(m);
                prepared.set_nn(c.sensor(), v)?;
                prepared.nn_networks.insert(c.sensor(), c.network());
            }
        }
        Ok(())
    }

    /// Runs these calibrators on `prepared` and keeps what they make under `name`, with each
    /// seed's output for an ensemble, for the side-by-side comparison
    /// ([`Prepared::calibrated`]); with `nn`, they also fill NN.
    pub fn apply_named(&self, name: &str, prepared: &mut Prepared, nn: bool) -> Result<()> {
        let seeded = self.calibrate_seeds(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
        let m = prepared.aligned.len() - 1;
        let cut = |(g, a): &Calibrated| -> Calibrated {
            let cut = |v: &Option<Vec<Vec3>>| v.as_ref().map(|v| v[..m.min(v.len())].to_vec());
            (cut(g), cut(a))
        };
        let present: Vec<&SensorCalibrator> = [&self.gyro, &self.acc].into_iter().flatten().collect();
        prepared.calibrated.push(crate::signals::CalibratedSignals {
            name: name.to_string(),
            nn,
            kinds: present.iter().map(|c| (c.sensor(), c.kind().key().to_string())).collect(),
            seeds: self.seeds(),
            networks: present.iter().map(|c| (c.sensor(), c.network())).collect(),
            signals: cut(&seeded.mean),
            per_seed: seeded.per_seed.iter().map(cut).collect(),
        });
        if nn {
            self.fill(prepared, seeded.mean)?;
        }
        Ok(())
    }

    /// The seeds of the ensemble (of the gyroscope's where both are), empty for one calibrator.
    pub fn seeds(&self) -> Vec<u64> {
        let of = |c: &Option<SensorCalibrator>| c.as_ref().filter(|c| c.members().len() > 1).map(SensorCalibrator::seeds);
        of(&self.gyro).or_else(|| of(&self.acc)).unwrap_or_default()
    }

    /// What the calibrators' plausibility checks warned of since last taken (see
    /// [`SensorCalibrator::take_warnings`]).
    pub fn take_warnings(&self) -> Vec<crate::error::Warning> {
        [&self.gyro, &self.acc].into_iter().flatten().flat_map(SensorCalibrator::take_warnings).collect()
    }
}

/// The calibrated signals of an ensemble's mean and of each of its seeds (`per_seed` is empty
/// for a single calibrator). Seed k pairs the gyroscope and accelerometer members k where both
/// are ensembles, else the one calibrator of the other sensor.
#[derive(Debug, Clone, Default)]
pub struct Seeded {
    /// The mean of the members' outputs: what fills NN.
    pub mean: Calibrated,
    /// Each seed's own output.
    pub per_seed: Vec<Calibrated>,
}

/// A calibration under way, a block of samples per step, so that a browser's single thread
/// keeps drawing and can cancel between steps. The gyroscope calibrators (every seed) run
/// first, as the accelerometer calibrators may read their output.
#[derive(Debug)]
pub struct Calibration {
    raw: Vec<[f32; 6]>,
    /// The rows the accelerometer member due reads: the raw ones with its angular rate.
    acc_inputs: Option<Vec<[f32; 6]>>,
    /// Outputs of each gyroscope member, then of each accelerometer member.
    gyro: Vec<Vec<[f32; 3]>>,
    acc: Vec<Vec<[f32; 3]>>,
    /// `(sensor, member)` in the order they run; `task` is the one due.
    tasks: Vec<(Sensor, usize)>,
    task: usize,
    /// Samples done of the task due.
    done: usize,
}

impl Calibration {
    /// Starts calibrating `n` samples with `calibrators` (the same must be passed to each step).
    pub fn new(calibrators: &Calibrators, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibration> {
        if gyro_raw.len() != acc_raw.len() {
            return Err(Error::Torch(format!("{} gyroscope and {} accelerometer samples", gyro_raw.len(), acc_raw.len())));
        }
        if gyro_raw.is_empty() {
            return Err(Error::Torch("no samples to calibrate".into()));
        }
        let count = |c: &Option<SensorCalibrator>| c.as_ref().map_or(0, |c| c.members().len());
        let (kg, ka) = (count(&calibrators.gyro), count(&calibrators.acc));
        let tasks = (0..kg).map(|k| (Sensor::Gyro, k)).chain((0..ka).map(|k| (Sensor::Acc, k))).collect();
        Ok(Calibration {
            raw: imu_rows(acc_raw, gyro_raw),
            acc_inputs: None,
            gyro: vec![Vec::new(); kg],
            acc: vec![Vec::new(); ka],
            tasks,
            task: 0,
            done: 0,
        })
    }

    /// Share of the work done, 0 to 1.
    pub fn fraction(&self) -> f64 {
        let n = self.raw.len() as f64;
        (self.task as f64 * n + self.done as f64) / (self.tasks.len().max(1) as f64 * n)
    }

    /// Runs about `samples` samples (at least one block) of the calibrator due; `true` when all
    /// is done. A calibrator that runs in the helper runs whole in one step.
    pub fn step(&mut self, calibrators: &Calibrators, samples: usize) -> Result<bool> {
        let Some(&(sensor, k)) = self.tasks.get(self.task) else { return Ok(true) };
        let parent = match sensor {
            Sensor::Gyro => calibrators.gyro.as_ref(),
            Sensor::Acc => calibrators.acc.as_ref(),
        };
        let Some(calibrator) = parent.and_then(|p| p.members().get(k)) else {
            return Err(Error::Torch("the calibrators changed during a calibration".into()));
        };
        if sensor == Sensor::Acc && self.acc_inputs.is_none() {
            self.acc_inputs = Some(self.acc_rows(calibrators, calibrator, k));
        }
        let inputs = match sensor {
            Sensor::Gyro => &self.raw,
            Sensor::Acc => self.acc_inputs.as_ref().unwrap_or(&self.raw),
        };
        let n = inputs.len();
        let end = n.min(self.done.saturating_add(samples.max(BLOCK)));
        let mut produced = Vec::new();
        if calibrator.engine() == Engine::Torch {
            produced = calibrator.run(inputs)?;
            self.done = n;
        } else {
            // Blocks are independent (each reads its own history): on all cores where there are several.
            let blocks: Vec<std::ops::Range<usize>> = (self.done..end).step_by(BLOCK).map(|s| s..(s + BLOCK).min(end)).collect();
            let outputs = crate::base::par::map(&blocks, |b| calibrator.run_range(inputs, b.clone()).unwrap_or_default());
            produced.extend(outputs.into_iter().flatten());
            self.done = end;
        }
        let out = match sensor {
            Sensor::Gyro => &mut self.gyro[k],
            Sensor::Acc => &mut self.acc[k],
        };
        out.extend(produced);
        if self.done < n {
            return Ok(false);
        }
        *out = calibrator.checked(std::mem::take(out), inputs)?;
        self.task += 1;
        self.done = 0;
        self.acc_inputs = None;
        Ok(self.task == self.tasks.len())
    }

    /// The rows accelerometer member `k` reads: the raw specific force with the angular rate it
    /// was trained on (the gyroscope member of its seed, the gyroscope ensemble's mean, or raw).
    fn acc_rows(&self, calibrators: &Calibrators, member: &SensorCalibrator, k: usize) -> Vec<[f32; 6]> {
        let reads_calibrated = matches!(member.gyro_input(), Some(GyroInput::Calibrated { .. }));
        let mut rows = self.raw.clone();
        if !reads_calibrated || self.gyro.is_empty() {
            return rows;
        }
        let mean;
        let rate: &[[f32; 3]] = if calibrators.paired() {
            &self.gyro[k]
        } else if self.gyro.len() == 1 {
            &self.gyro[0]
        } else {
            mean = mean_rows(&self.gyro);
            &mean
        };
        for (x, w) in rows.iter_mut().zip(rate) {
            x[3..].copy_from_slice(w);
        }
        rows
    }

    /// The calibrated signals (the mean of an ensemble's seeds), once [`Calibration::step`] said
    /// it is done.
    pub fn finish(self) -> Calibrated {
        self.finish_seeds().mean
    }

    /// The ensemble's mean and each seed's calibrated signals, once done.
    pub fn finish_seeds(self) -> Seeded {
        let vec3 =
            |v: &[[f32; 3]]| -> Vec<Vec3> { v.iter().map(|c| Vec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))).collect() };
        let mean = |members: &[Vec<[f32; 3]>]| -> Option<Vec<Vec3>> {
            match members {
                [] => None,
                [one] => Some(vec3(one)),
                many => {
                    let k = many.len() as f64;
                    Some(
                        (0..many[0].len())
                            .map(|i| Vec3::from_fn(|c, _| many.iter().map(|m| f64::from(m[i][c])).sum::<f64>() / k))
                            .collect(),
                    )
                }
            }
        };
        let seeds = self.gyro.len().max(self.acc.len());
        let pick = |members: &[Vec<[f32; 3]>], k: usize| -> Option<Vec<Vec3>> {
            match members.len() {
                0 => None,
                1 => Some(vec3(&members[0])),
                _ => members.get(k).map(|m| vec3(m)),
            }
        };
        let per_seed = if seeds > 1 { (0..seeds).map(|k| (pick(&self.gyro, k), pick(&self.acc, k))).collect() } else { Vec::new() };
        Seeded { mean: (mean(&self.gyro), mean(&self.acc)), per_seed }
    }
}
