//! Inference: the NN variant of a whole sequence, in pure Rust from driftlab's own weights, or
//! through the `driftlab-torch` helper for a TorchScript module or `--engine torch`.

use std::path::{Path, PathBuf};

use super::network::BLOCK;
use super::weights::{self, GyroInput, LoadedNet, ModelMeta, META_FILE, WEIGHTS_FILE};
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::provenance::Network;
use crate::signals::{Prepared, Sensor};

/// File name of a TorchScript calibrator inside a sensor folder.
pub const TORCHSCRIPT_FILE: &str = "model.pt";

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
    /// The bytes of `model.json` and `weights.safetensors` it was read from (driftlab's own).
    files: Option<Box<(Vec<u8>, Vec<u8>)>>,
}

impl SensorCalibrator {
    /// Loads the calibrator of `sensor` from a sensor folder: driftlab's `model.json` with
    /// `weights.safetensors`, or else a TorchScript `model.pt` (run by the helper).
    pub fn load(dir: &Path, sensor: Sensor) -> Result<SensorCalibrator> {
        SensorCalibrator::load_with(dir, sensor, Engine::Rust)
    }

    /// As [`SensorCalibrator::load`], driftlab's own networks run by `engine`.
    pub fn load_with(dir: &Path, sensor: Sensor, engine: Engine) -> Result<SensorCalibrator> {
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
        Err(Error::file(dir.display(), format!("no {META_FILE} + {WEIGHTS_FILE} and no {TORCHSCRIPT_FILE}: not a calibrator folder")))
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
            files: Some(Box::new((meta_json.to_vec(), weights.to_vec()))),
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
            files: None,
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
        }
    }

    /// What runs it: pure Rust, or libtorch in the helper.
    pub fn engine(&self) -> Engine {
        match self.model {
            Model::Native(_) => Engine::Rust,
            Model::Helper { .. } => Engine::Torch,
        }
    }

    /// sha256 of the weights file (or of the TorchScript file).
    pub fn weights_sha256(&self) -> &str {
        &self.weights_sha256
    }

    /// This network as reports name it, with the data it saw.
    pub fn network(&self) -> Network {
        Network {
            source: self.source.display().to_string(),
            weights_sha256: self.weights_sha256.clone(),
            train: self.meta().map(|m| m.train.clone()).unwrap_or_default(),
            validation: self.meta().map(|m| m.validation.clone()).unwrap_or_default(),
        }
    }

    /// Writes driftlab's own network to the sensor folder `dir` as it was read (`model.json`,
    /// `weights.safetensors`, each atomically), so that a network trained on its output can sit
    /// beside it. A TorchScript module cannot be written this way.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let Some(files) = &self.files else {
            return Err(Error::file(
                self.source.display(),
                "a TorchScript module: only driftlab's own networks are saved as a model folder",
            ));
        };
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
        crate::report::write_atomic(&dir.join(META_FILE), &files.0)?;
        crate::report::write_atomic(&dir.join(WEIGHTS_FILE), &files.1)?;
        weights::readable(&dir.join(META_FILE))?;
        weights::readable(&dir.join(WEIGHTS_FILE))
    }

    /// The calibrated signal of every row of `inputs` (`ã` then `ω`, f32, a whole recording).
    pub fn run(&self, inputs: &[[f32; 6]]) -> Result<Vec<[f32; 3]>> {
        let out = match &self.model {
            Model::Native(n) => n.net.forward(inputs),
            #[cfg(not(target_arch = "wasm32"))]
            Model::Helper { path, .. } => super::helper::infer(path, self.sensor, inputs)?,
            #[cfg(target_arch = "wasm32")]
            Model::Helper { .. } => return Err(Error::Torch("libtorch does not run in the browser".into())),
        };
        self.checked(out, inputs.len())
    }

    /// Its output on the rows `range` only (pure Rust), or `None` where it runs in the helper.
    fn run_range(&self, inputs: &[[f32; 6]], range: std::ops::Range<usize>) -> Option<Vec<[f32; 3]>> {
        match &self.model {
            Model::Native(n) => Some(n.net.forward_range(inputs, range)),
            Model::Helper { .. } => None,
        }
    }

    fn checked(&self, out: Vec<[f32; 3]>, n: usize) -> Result<Vec<[f32; 3]>> {
        if out.len() != n {
            return Err(Error::file(self.source.display(), format!("{} outputs for {n} inputs; the contract is one per input", out.len())));
        }
        if out.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::file(self.source.display(), "calibrator output holds NaN or infinite values"));
        }
        Ok(out)
    }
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

/// The calibrators of `$dir` (under `assets/calib/` as `$sub`), from bytes built into the binary.
#[cfg(any(driftlab_pretrained, driftlab_pretrained_synthetic))]
macro_rules! bundled {
    ($dir:literal, $sub:literal) => {{
        macro_rules! asset {
            ($f:literal) => {
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/calib/", $sub, $f))
            };
        }
        let gyro = SensorCalibrator::from_bytes(concat!($dir, "/gyro"), asset!("gyro/model.json"), asset!("gyro/weights.safetensors"))?;
        let acc = SensorCalibrator::from_bytes(concat!($dir, "/acc"), asset!("acc/model.json"), asset!("acc/weights.safetensors"))?;
        let calibrators = Calibrators { gyro: Some(gyro), acc: Some(acc) };
        calibrators.check()?;
        Ok(calibrators)
    }};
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
            let meta = weights::parse_meta(&format!("{name}/{meta_path}"), meta_bytes)?;
            let folder = meta_path.strip_suffix(META_FILE).unwrap_or("");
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
            let calibrator = SensorCalibrator::native(PathBuf::from(source.trim_end_matches('/')), loaded, meta_bytes, weights_bytes);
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

    /// The pretrained calibrators of the project's `assets/calib/`, built into the binary: for
    /// EuRoC's ADIS16448 (see the README for what they were trained on and what that means for
    /// other data).
    pub fn pretrained() -> Result<Calibrators> {
        #[cfg(driftlab_pretrained)]
        {
            bundled!("assets/calib", "")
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
            bundled!("assets/calib/synthetic", "synthetic/")
        }
        #[cfg(not(driftlab_pretrained_synthetic))]
        Err(Error::file("assets/calib/synthetic", "this build holds no pretrained calibrators for the synthetic flights"))
    }

    /// Whether the accelerometer network gets the angular rate it was trained on.
    fn check(&self) -> Result<()> {
        let Some(acc) = &self.acc else { return Ok(()) };
        if let Some(GyroInput::Calibrated { weights_sha256 }) = acc.meta().map(|m| &m.gyro_input) {
            match &self.gyro {
                None => {
                    return Err(Error::file(
                        acc.source().display(),
                        "the accelerometer network was trained on calibrated angular rate but there is no gyroscope calibrator beside it",
                    ))
                }
                Some(g) if g.weights_sha256() != weights_sha256 => {
                    return Err(Error::file(
                        acc.source().display(),
                        format!(
                            "trained with the gyroscope weights {weights_sha256}, but {} holds {}",
                            g.source().display(),
                            g.weights_sha256()
                        ),
                    ))
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Whether the accelerometer network reads the gyroscope network's output.
    fn acc_reads_calibrated_gyro(&self) -> bool {
        self.gyro.is_some() && !matches!(self.acc.as_ref().and_then(|a| a.meta()).map(|m| &m.gyro_input), Some(GyroInput::Raw))
    }

    /// Calibrated angular rate and specific force of whole recordings (`n` samples each; the
    /// networks are causal, so sample k depends on samples ≤ k only).
    pub fn calibrate(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibrated> {
        let mut calibration = Calibration::new(self, gyro_raw, acc_raw)?;
        while !calibration.step(self, usize::MAX)? {}
        Ok(calibration.finish())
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
}

/// A calibration under way, a block of samples per step, so that a browser's single thread
/// keeps drawing and can cancel between steps. The gyroscope network runs first, as the
/// accelerometer network may read its output.
#[derive(Debug)]
pub struct Calibration {
    inputs: Vec<[f32; 6]>,
    gyro: Option<Vec<[f32; 3]>>,
    acc: Option<Vec<[f32; 3]>>,
    /// Samples done of the network running now; the gyroscope's until its output is complete.
    done: usize,
    gyro_finished: bool,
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
        Ok(Calibration {
            inputs: imu_rows(acc_raw, gyro_raw),
            gyro: calibrators.gyro.as_ref().map(|_| Vec::new()),
            acc: calibrators.acc.as_ref().map(|_| Vec::new()),
            done: 0,
            gyro_finished: calibrators.gyro.is_none(),
        })
    }

    /// Share of the work done, 0 to 1.
    pub fn fraction(&self) -> f64 {
        let n = self.inputs.len() as f64;
        let networks = usize::from(self.gyro.is_some()) + usize::from(self.acc.is_some());
        let done = if self.gyro_finished { self.gyro.as_ref().map_or(0.0, |_| n) + self.done as f64 } else { self.done as f64 };
        done / (networks.max(1) as f64 * n)
    }

    /// Runs about `samples` samples (at least one block) of the network due; `true` when all
    /// is done. A network that runs in the helper runs whole in one step.
    pub fn step(&mut self, calibrators: &Calibrators, samples: usize) -> Result<bool> {
        let n = self.inputs.len();
        let (calibrator, out) = if !self.gyro_finished {
            (calibrators.gyro.as_ref(), self.gyro.as_mut())
        } else {
            (calibrators.acc.as_ref(), self.acc.as_mut())
        };
        let (Some(calibrator), Some(out)) = (calibrator, out) else { return Ok(true) };
        let end = n.min(self.done.saturating_add(samples.max(BLOCK)));
        if calibrator.engine() == Engine::Torch {
            *out = calibrator.run(&self.inputs)?;
            self.done = n;
        }
        // Blocks are independent (each reads its own history): on all cores where there are several.
        let blocks: Vec<std::ops::Range<usize>> = (self.done..end).step_by(BLOCK).map(|s| s..(s + BLOCK).min(end)).collect();
        #[cfg(feature = "parallel")]
        let outputs: Vec<Vec<[f32; 3]>> = {
            use rayon::prelude::*;
            blocks.into_par_iter().map(|b| calibrator.run_range(&self.inputs, b).unwrap_or_default()).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let outputs: Vec<Vec<[f32; 3]>> = blocks.into_iter().map(|b| calibrator.run_range(&self.inputs, b).unwrap_or_default()).collect();
        out.extend(outputs.into_iter().flatten());
        self.done = self.done.max(end);
        if self.done < n {
            return Ok(false);
        }
        *out = calibrator.checked(std::mem::take(out), n)?;
        if self.gyro_finished {
            return Ok(true);
        }
        self.gyro_finished = true;
        self.done = 0;
        // The accelerometer network reads the calibrated angular rate in place of the raw one.
        if let (Some(w), true) = (&self.gyro, calibrators.acc_reads_calibrated_gyro()) {
            for (x, w) in self.inputs.iter_mut().zip(w) {
                x[3..].copy_from_slice(w);
            }
        }
        Ok(self.acc.is_none())
    }

    /// The calibrated signals, once [`Calibration::step`] said it is done.
    pub fn finish(self) -> Calibrated {
        let vec3 = |v: Vec<[f32; 3]>| v.into_iter().map(|c| Vec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))).collect();
        (self.gyro.map(vec3), self.acc.map(vec3))
    }
}
