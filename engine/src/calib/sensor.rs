//! One sensor's calibrator: driftlab's network, a static fit, an ensemble of seeds or a
//! TorchScript module, loaded from a folder or from files, run on IMU rows, and checked.

use std::path::{Path, PathBuf};

use super::static_fit::{StaticKind, StaticMeta};
use super::weights::{self, GyroInput, LoadedNet, ModelMeta, META_FILE, SEED_PREFIX, TORCHSCRIPT_FILE, WEIGHTS_FILE};
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::provenance::{DataSpan, Network};
use crate::signals::Sensor;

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
pub(super) fn declared_kind(path: &str, bytes: &[u8]) -> Result<Option<StaticKind>> {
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
            let calibrator = SensorCalibrator::from_bytes(&dir.display().to_string(), &meta_bytes, &weights)?.expect_sensor(sensor)?;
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
    pub(super) fn gyro_input(&self) -> Option<GyroInput> {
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
    pub(super) fn run_range(&self, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Option<Vec<[f32; 3]>> {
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
    pub(super) fn checked(&self, out: Vec<[f32; 3]>, inputs: &[[f32; 6]]) -> Result<Vec<[f32; 3]>> {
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
pub(super) fn apply_static(meta: &StaticMeta, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Vec<[f32; 3]> {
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
pub(super) fn mean_rows(outputs: &[Vec<[f32; 3]>]) -> Vec<[f32; 3]> {
    let k = outputs.len().max(1) as f64;
    (0..outputs.first().map_or(0, Vec::len))
        .map(|i| std::array::from_fn(|c| (outputs.iter().map(|o| f64::from(o[i][c])).sum::<f64>() / k) as f32))
        .collect()
}

/// The `seedN/` folders of an ensemble inside `dir`, in seed order.
pub(super) fn seed_folders(dir: &Path) -> Result<Vec<PathBuf>> {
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

impl SensorCalibrator {
    /// driftlab's network from a folder given as files: its `model.json` at `meta_path`, and the
    /// weights beside it, else any whose checksum the metadata names.
    pub(super) fn native_from_files(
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
