//! Inference: the NN variant of a whole sequence at once, from driftlab's own weights or from a
//! TorchScript module.

use std::path::{Path, PathBuf};

use tch::{CModule, Device, Kind, Tensor};

use super::weights::{self, GyroInput, LoadedNet, ModelMeta, META_FILE, WEIGHTS_FILE};
use super::{imu_tensor, torch_err};
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::provenance::Network;
use crate::signals::{Prepared, Sensor};

/// File name of a TorchScript calibrator inside a sensor folder.
pub const TORCHSCRIPT_FILE: &str = "model.pt";

/// What computes a calibrated signal.
#[derive(Debug)]
enum Model {
    /// driftlab's network with its weights and metadata.
    Native(Box<LoadedNet>),
    /// A TorchScript module honouring the contract of [`super`].
    TorchScript(CModule),
}

/// One sensor's calibrator, loaded.
#[derive(Debug)]
pub struct SensorCalibrator {
    sensor: Sensor,
    source: PathBuf,
    model: Model,
    weights_sha256: String,
}

impl SensorCalibrator {
    /// Loads the calibrator of `sensor` from a sensor folder: driftlab's `model.json` with
    /// `weights.safetensors`, or else a TorchScript `model.pt`.
    pub fn load(dir: &Path, sensor: Sensor) -> Result<SensorCalibrator> {
        if dir.join(META_FILE).exists() || dir.join(WEIGHTS_FILE).exists() {
            let loaded = weights::load_dir(dir)?;
            let found = weights::sensor_of(&loaded.meta);
            if found != sensor {
                return Err(Error::file(
                    dir.join(META_FILE).display(),
                    format!("a {} calibrator where a {} one belongs", found.key(), sensor.key()),
                ));
            }
            return Ok(SensorCalibrator::native(loaded, dir));
        }
        let pt = dir.join(TORCHSCRIPT_FILE);
        if pt.exists() {
            return SensorCalibrator::torchscript(&pt, sensor);
        }
        Err(Error::file(dir.display(), format!("no {META_FILE} + {WEIGHTS_FILE} and no {TORCHSCRIPT_FILE}: not a calibrator folder")))
    }

    /// A calibrator from the bytes of `model.json` and `weights.safetensors` (`name` stands for
    /// the folder in messages).
    pub fn from_bytes(name: &str, meta_json: &[u8], weights: &[u8]) -> Result<SensorCalibrator> {
        let meta = weights::parse_meta(&format!("{name}/{META_FILE}"), meta_json)?;
        let loaded = weights::load_net(meta, &format!("{name}/{WEIGHTS_FILE}"), weights)?;
        Ok(SensorCalibrator::native(loaded, Path::new(name)))
    }

    fn native(loaded: LoadedNet, dir: &Path) -> SensorCalibrator {
        SensorCalibrator {
            sensor: loaded.meta.architecture.sensor,
            source: dir.to_path_buf(),
            weights_sha256: loaded.meta.weights_sha256.clone(),
            model: Model::Native(Box::new(loaded)),
        }
    }

    /// Loads a TorchScript module (see the contract in [`super`]) as the calibrator of `sensor`,
    /// checking it on a short input.
    pub fn torchscript(path: &Path, sensor: Sensor) -> Result<SensorCalibrator> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path.display(), e))?;
        let mut module = CModule::load_data_on_device(&mut bytes.as_slice(), Device::Cpu)
            .map_err(|e| Error::file(path.display(), format!("not a loadable TorchScript module: {}", first_line(&e.to_string()))))?;
        module.set_eval();
        let calibrator = SensorCalibrator {
            sensor,
            source: path.to_path_buf(),
            model: Model::TorchScript(module),
            weights_sha256: weights::sha256_hex(&bytes),
        };
        calibrator.run(&Tensor::zeros([1, 8, 6], (Kind::Float, Device::Cpu)))?.size();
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
            Model::TorchScript(_) => None,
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

    /// The calibrated signal `[1, n, 3]` of inputs `[1, n, 6]` (f32, `ã` then `ω`), in
    /// evaluation mode and without gradients.
    pub fn run(&self, inputs: &Tensor) -> Result<Tensor> {
        let size = inputs.size();
        if size.len() != 3 || size[0] != 1 || size[2] != 6 {
            return Err(Error::Torch(format!("calibrator input of shape {size:?}, expected [1, n, 6]")));
        }
        let out = tch::no_grad(|| match &self.model {
            Model::Native(n) => n.net.forward_t(inputs, false).f_to_kind(Kind::Float).map_err(torch_err),
            Model::TorchScript(m) => m
                .forward_ts(&[inputs])
                .map_err(|e| Error::file(self.source.display(), format!("TorchScript forward failed: {}", first_line(&e.to_string())))),
        })?;
        if out.size() != [1, size[1], 3] {
            return Err(Error::file(
                self.source.display(),
                format!("output of shape {:?} for input {size:?}; the contract is [1, n, 3]", out.size()),
            ));
        }
        let out = out.f_to_kind(Kind::Float).map_err(torch_err)?;
        Ok(out)
    }

    /// Writes this calibrator to the sensor folder `dir`, atomically: `model.json` and
    /// `weights.safetensors`, or its TorchScript `model.pt`. (A network trained on this one's
    /// output must sit beside it, and libtorch modules cannot be copied in memory.)
    pub fn save(&self, dir: &Path) -> Result<()> {
        match &self.model {
            Model::Native(n) => {
                let weights_sha256 = weights::save_weights(&n.vs, dir)?;
                weights::save_meta(&ModelMeta { weights_sha256, ..n.meta.clone() }, dir)
            }
            Model::TorchScript(module) => save_module(module, &dir.join(TORCHSCRIPT_FILE)),
        }
    }

    /// Traces this calibrator (driftlab's own network only) into a TorchScript module at `path`
    /// that honours the contract of [`super`], so that other tools can run it.
    pub fn export_torchscript(&self, path: &Path) -> Result<()> {
        let Model::Native(n) = &self.model else {
            return Err(Error::file(self.source.display(), "already a TorchScript module"));
        };
        let example = Tensor::zeros([1, 1024, 6], (Kind::Float, Device::Cpu));
        let module = tch::no_grad(|| {
            CModule::create_by_tracing(&format!("driftlab_{}", self.sensor.key()), "forward", &[example], &mut |xs| {
                vec![n.net.forward_t(&xs[0], false)]
            })
        })
        .map_err(torch_err)?;
        save_module(&module, path)
    }
}

/// Writes a TorchScript module to `path` atomically (temporary file beside it, then rename).
fn save_module(module: &CModule, path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
    let tmp = tempfile::Builder::new().prefix(".model-").suffix(".pt").tempfile_in(dir).map_err(|e| Error::io(dir.display(), e))?;
    module.save(tmp.path()).map_err(|e| Error::file(tmp.path().display(), e.to_string()))?;
    tmp.persist(path).map_err(|e| Error::io(path.display(), e.error))?;
    Ok(())
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s)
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
        let sub = |sensor: Sensor| -> Result<Option<SensorCalibrator>> {
            let d = dir.join(sensor.key());
            if d.is_dir() {
                SensorCalibrator::load(&d, sensor).map(Some)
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

    /// Calibrated angular rate and specific force of whole recordings (`n` samples each; the
    /// networks are causal, so sample k depends on samples ≤ k only).
    pub fn calibrate(&self, gyro_raw: &[Vec3], acc_raw: &[Vec3]) -> Result<Calibrated> {
        if gyro_raw.len() != acc_raw.len() {
            return Err(Error::Torch(format!("{} gyroscope and {} accelerometer samples", gyro_raw.len(), acc_raw.len())));
        }
        let raw = imu_tensor(acc_raw, gyro_raw).unsqueeze(0);
        let gyro = match &self.gyro {
            Some(g) => Some(g.run(&raw)?),
            None => None,
        };
        let acc = match &self.acc {
            Some(a) => {
                let input = match (&gyro, a.meta().map(|m| &m.gyro_input)) {
                    (_, Some(GyroInput::Raw)) | (None, _) => raw.shallow_clone(),
                    (Some(w), _) => Tensor::cat(&[raw.narrow(2, 0, 3), w.shallow_clone()], 2),
                };
                Some(a.run(&input)?)
            }
            None => None,
        };
        Ok((gyro.map(|t| to_vec3(&t)).transpose()?, acc.map(|t| to_vec3(&t)).transpose()?))
    }

    /// Fills the NN variants of `prepared` (one value per interval, as RAW) with the
    /// calibrators' outputs over the whole sequence. Runs on the calling thread with libtorch's
    /// intra-op threads ([`super::set_threads`]): call it off a UI thread.
    pub fn apply(&self, prepared: &mut Prepared) -> Result<()> {
        let m = prepared.aligned.len() - 1;
        let (gyro, acc) = self.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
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

fn to_vec3(t: &Tensor) -> Result<Vec<Vec3>> {
    let flat: Vec<f32> = Vec::<f32>::try_from(t.reshape([-1])).map_err(torch_err)?;
    if flat.iter().any(|x| !x.is_finite()) {
        return Err(Error::Torch("calibrator output holds NaN or infinite values".into()));
    }
    Ok(flat.chunks_exact(3).map(|c| Vec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]))).collect())
}
