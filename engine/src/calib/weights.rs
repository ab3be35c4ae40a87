//! Weights and metadata of a trained calibrator: a model folder with `weights.safetensors` (every
//! variable of the [`CalibNet`], f32) and `model.json` ([`ModelMeta`]: architecture,
//! hyperparameters, input normalisation, training data and their checksums, losses).
//!
//! Loading checks everything it can and says which file is wrong and why: not JSON, another
//! format or version, an architecture that cannot be built, a weights file that is truncated,
//! lacks or adds a tensor, has a wrong shape or dtype, or is not the one the metadata describes
//! (its sha256 differs).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use super::network::{Architecture, CalibNet};
use super::train::TrainConfig;
use crate::error::{Error, Result};
use crate::report::write_atomic;
use crate::signals::Sensor;

/// File name of the metadata inside a model folder.
pub const META_FILE: &str = "model.json";
/// File name of the weights inside a model folder.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// The `format` field every metadata file carries.
pub const FORMAT: &str = "driftlab-calibrator";
/// The metadata version this build reads and writes.
pub const VERSION: u32 = 1;

/// Which angular rate the accelerometer network was trained on (and so must be fed).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GyroInput {
    /// The raw angular rate (the gyroscope network's own input; accelerometer without one).
    Raw,
    /// The output of the gyroscope calibrator whose weights have this sha256 (Liu et al.).
    Calibrated { weights_sha256: String },
}

pub use crate::provenance::{sha256_hex, span_sha256, DataSpan};

/// What `model.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`] for files this build writes.
    pub version: u32,
    /// The network.
    pub architecture: Architecture,
    /// Optimiser, schedule, augmentation and loss hyperparameters it was trained with.
    pub training: TrainConfig,
    /// Training-set mean of the 6 input channels (`ã` then `ω`), also in the weights.
    pub input_mean: [f64; 6],
    /// Training-set standard deviation of the 6 input channels, also in the weights.
    pub input_std: [f64; 6],
    /// The angular rate the network reads.
    pub gyro_input: GyroInput,
    /// Training data.
    pub train: Vec<DataSpan>,
    /// Validation data (empty when there was none).
    pub validation: Vec<DataSpan>,
    /// Epochs run.
    pub epochs: usize,
    /// Epoch (1-based) whose weights were kept.
    pub best_epoch: usize,
    /// Training loss of the last epoch.
    pub final_train_loss: f64,
    /// Validation loss at the last validation (`None` without validation data).
    pub final_validation_loss: Option<f64>,
    /// Validation loss of the kept weights (training loss where there is no validation data).
    pub best_loss: f64,
    /// Whether training was cancelled before its last epoch.
    pub cancelled: bool,
    /// Seconds training took.
    pub training_time_s: f64,
    /// sha256 of `weights.safetensors`.
    pub weights_sha256: String,
}

/// Writes the variables of `vs` to `dir/weights.safetensors` atomically (temporary file, then
/// rename); returns the file's sha256.
pub fn save_weights(vs: &VarStore, dir: &Path) -> Result<String> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
    let target = dir.join(WEIGHTS_FILE);
    let tmp =
        tempfile::Builder::new().prefix(".weights-").suffix(".safetensors").tempfile_in(dir).map_err(|e| Error::io(dir.display(), e))?;
    // tch picks the format from the extension; contiguous CPU copies keep it happy on CUDA too.
    let named: Vec<(String, Tensor)> = {
        let mut v: Vec<(String, Tensor)> = vs.variables().into_iter().map(|(k, t)| (k, t.to_device(Device::Cpu).contiguous())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    };
    Tensor::write_safetensors(&named, tmp.path()).map_err(|e| Error::file(tmp.path().display(), e.to_string()))?;
    let bytes = std::fs::read(tmp.path()).map_err(|e| Error::io(tmp.path().display(), e))?;
    tmp.as_file().sync_all().map_err(|e| Error::io(tmp.path().display(), e))?;
    tmp.persist(&target).map_err(|e| Error::io(target.display(), e.error))?;
    readable(&target)?;
    Ok(sha256_hex(&bytes))
}

/// Temporary files are private (0600); a model folder is meant to be shared and committed.
fn readable(path: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o644)).map_err(|e| Error::io(path.display(), e))?;
    }
    Ok(())
}

/// Writes `dir/model.json` atomically.
pub fn save_meta(meta: &ModelMeta, dir: &Path) -> Result<()> {
    let json = serde_json::to_string_pretty(meta).map_err(|e| Error::file(dir.join(META_FILE).display(), e.to_string()))?;
    write_atomic(&dir.join(META_FILE), json.as_bytes())?;
    readable(&dir.join(META_FILE))
}

/// Reads and checks `model.json` from its bytes (`path` names it in errors).
pub fn parse_meta(path: &str, bytes: &[u8]) -> Result<ModelMeta> {
    let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| Error::file(path, format!("not valid JSON: {e}")))?;
    match value.get("format").and_then(|f| f.as_str()) {
        Some(FORMAT) => {}
        Some(other) => return Err(Error::file(path, format!("format {other:?} is not {FORMAT:?}"))),
        None => return Err(Error::file(path, format!("no \"format\": not a {FORMAT} metadata file"))),
    }
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == u64::from(VERSION) => {}
        Some(v) => return Err(Error::file(path, format!("version {v}; this build reads version {VERSION}"))),
        None => return Err(Error::file(path, "no \"version\"")),
    }
    let meta: ModelMeta = serde_json::from_value(value).map_err(|e| Error::file(path, format!("unexpected contents: {e}")))?;
    meta.architecture.check().map_err(|why| Error::file(path, format!("architecture: {why}")))?;
    Ok(meta)
}

/// A network with the weights of a model folder, ready for inference.
#[derive(Debug)]
pub struct LoadedNet {
    /// The variables (on the CPU).
    pub vs: VarStore,
    /// The network reading them.
    pub net: CalibNet,
    /// Its metadata.
    pub meta: ModelMeta,
}

/// Builds the network `meta` describes and fills it from the bytes of a safetensors file,
/// checking that the file is the one the metadata names and that it holds exactly the network's
/// variables with the right shapes and dtype. `path` names the file in errors.
pub fn load_net(meta: ModelMeta, path: &str, weights: &[u8]) -> Result<LoadedNet> {
    let sha = sha256_hex(weights);
    let tensors = safetensors::SafeTensors::deserialize(weights)
        .map_err(|e| Error::file(path, format!("not a readable safetensors file (truncated or another format): {e:?}")))?;
    if sha != meta.weights_sha256 {
        return Err(Error::file(
            path,
            format!("sha256 {sha} is not the {} that {META_FILE} names: weights and metadata do not belong together", meta.weights_sha256),
        ));
    }
    let mut vs = VarStore::new(Device::Cpu);
    let net = CalibNet::new(&vs.root(), &meta.architecture);
    let mut variables = vs.variables();
    for name in tensors.names() {
        if !variables.contains_key(name.as_str()) {
            return Err(Error::file(path, format!("unexpected tensor {name:?}: not a variable of this architecture")));
        }
    }
    let mut names: Vec<String> = variables.keys().cloned().collect();
    names.sort();
    for name in names {
        let view = tensors.tensor(&name).map_err(|_| Error::file(path, format!("tensor {name:?} missing")))?;
        let Some(var) = variables.get_mut(&name) else { continue };
        let want: Vec<usize> = var.size().iter().map(|&d| d as usize).collect();
        if view.shape() != want.as_slice() {
            return Err(Error::file(path, format!("tensor {name:?} has shape {:?}, the architecture needs {want:?}", view.shape())));
        }
        let kind = var.kind();
        let expected = match kind {
            Kind::Float => safetensors::Dtype::F32,
            Kind::Int64 => safetensors::Dtype::I64,
            Kind::Double => safetensors::Dtype::F64,
            other => return Err(Error::Torch(format!("variable {name} of unexpected kind {other:?}"))),
        };
        if view.dtype() != expected {
            return Err(Error::file(path, format!("tensor {name:?} is {:?}, expected {expected:?}", view.dtype())));
        }
        let value =
            Tensor::f_from_data_size(view.data(), &var.size(), kind).map_err(|e| Error::file(path, format!("tensor {name:?}: {e}")))?;
        let finite = kind != Kind::Float || value.isfinite().all().int64_value(&[]) == 1;
        if !finite {
            return Err(Error::file(path, format!("tensor {name:?} holds NaN or infinite values")));
        }
        tch::no_grad(|| var.f_copy_(&value)).map_err(|e| Error::Torch(e.to_string()))?;
    }
    // Inference only: no gradients, and tracing into TorchScript needs constants without them.
    vs.freeze();
    Ok(LoadedNet { vs, net, meta })
}

/// Loads a model folder (`dir/model.json` and `dir/weights.safetensors`).
pub fn load_dir(dir: &Path) -> Result<LoadedNet> {
    let (meta_path, weights_path): (PathBuf, PathBuf) = (dir.join(META_FILE), dir.join(WEIGHTS_FILE));
    let meta_bytes = std::fs::read(&meta_path).map_err(|e| Error::io(meta_path.display(), e))?;
    let meta = parse_meta(&meta_path.display().to_string(), &meta_bytes)?;
    let weights = std::fs::read(&weights_path).map_err(|e| Error::io(weights_path.display(), e))?;
    load_net(meta, &weights_path.display().to_string(), &weights)
}

/// Sensor of a metadata file, for messages.
pub(crate) fn sensor_of(meta: &ModelMeta) -> Sensor {
    meta.architecture.sensor
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::calib::{Calibrators, SensorCalibrator};

    /// Metadata for a network that was never trained (tests only).
    pub(crate) fn untrained_meta(architecture: &Architecture, weights_sha256: String) -> ModelMeta {
        ModelMeta {
            format: FORMAT.into(),
            version: VERSION,
            architecture: architecture.clone(),
            training: TrainConfig::default(),
            input_mean: [0.1, -0.2, 9.7, 0.01, 0.02, 0.08],
            input_std: [1.0, 0.8, 0.5, 0.3, 0.4, 0.2],
            gyro_input: GyroInput::Raw,
            train: Vec::new(),
            validation: Vec::new(),
            epochs: 0,
            best_epoch: 0,
            final_train_loss: 0.0,
            final_validation_loss: None,
            best_loss: 0.0,
            cancelled: false,
            training_time_s: 0.0,
            weights_sha256,
        }
    }

    /// A gyroscope network with non-trivial weights and batch statistics, saved in `dir`.
    fn saved_net(dir: &Path, architecture: &Architecture) -> (VarStore, CalibNet, Tensor) {
        tch::manual_seed(3);
        let vs = VarStore::new(Device::Cpu);
        let mut net = CalibNet::new(&vs.root(), architecture);
        let meta = untrained_meta(architecture, String::new());
        net.set_normalisation(&meta.input_mean, &meta.input_std);
        let x = Tensor::randn([1, 700, 6], (Kind::Float, Device::Cpu));
        // One training-mode pass moves the running statistics away from their initial values.
        let _ = net.forward_t(&x, true);
        let sha = save_weights(&vs, dir).expect("save weights");
        save_meta(&untrained_meta(architecture, sha), dir).expect("save meta");
        (vs, net, x)
    }

    fn err_text(r: Result<SensorCalibrator>) -> String {
        match r {
            Ok(_) => panic!("loading should have failed"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn save_then_load_gives_identical_outputs() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (_vs, net, x) = saved_net(dir.path(), &Architecture::gyro());
        let want = tch::no_grad(|| net.forward_t(&x, false));
        let loaded = SensorCalibrator::load(dir.path(), Sensor::Gyro).expect("load");
        let got = loaded.run(&x).expect("run");
        assert_eq!(f64::try_from((got - &want).abs().max()).expect("scalar"), 0.0);
        // Also from bytes, as the bundled weights are.
        let meta = std::fs::read(dir.path().join(META_FILE)).expect("read");
        let weights = std::fs::read(dir.path().join(WEIGHTS_FILE)).expect("read");
        let again = SensorCalibrator::from_bytes("mem", &meta, &weights).expect("from bytes").run(&x).expect("run");
        assert_eq!(f64::try_from((again - &want).abs().max()).expect("scalar"), 0.0);
    }

    #[test]
    fn bad_weights_files_are_clear_errors() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let _ = saved_net(d, &Architecture::gyro());
        let weights_path = d.join(WEIGHTS_FILE);
        let good = std::fs::read(&weights_path).expect("read");

        // Truncated.
        std::fs::write(&weights_path, &good[..good.len() / 2]).expect("write");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains(WEIGHTS_FILE) && e.contains("truncated"), "{e}");

        // Not safetensors at all.
        std::fs::write(&weights_path, b"{\"hello\": 1}").expect("write");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains(WEIGHTS_FILE) && e.contains("not a readable safetensors file"), "{e}");

        // A valid weights file of another network (the accelerometer's): not the one named.
        let other = tempfile::tempdir().expect("tempdir");
        let _ = saved_net(other.path(), &Architecture::acc());
        std::fs::copy(other.path().join(WEIGHTS_FILE), &weights_path).expect("copy");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains("do not belong together"), "{e}");

        // Metadata that matches the checksum but describes another architecture: shape mismatch.
        let mut meta = parse_meta("m", &std::fs::read(d.join(META_FILE)).expect("read")).expect("meta");
        std::fs::write(&weights_path, &good).expect("write");
        meta.architecture.channels = vec![8, 32, 64, 128];
        save_meta(&meta, d).expect("save");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains(WEIGHTS_FILE) && e.contains("has shape"), "{e}");

        // A gyroscope model where an accelerometer one belongs.
        meta.architecture = Architecture::gyro();
        save_meta(&meta, d).expect("save");
        let e = err_text(SensorCalibrator::load(d, Sensor::Acc));
        assert!(e.contains("a gyro calibrator where a acc one belongs"), "{e}");

        // Broken metadata.
        std::fs::write(d.join(META_FILE), b"{\"format\": \"driftlab-calibrator\", \"version\": 1").expect("write");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains(META_FILE) && e.contains("not valid JSON"), "{e}");
        std::fs::write(d.join(META_FILE), b"{\"format\": \"something-else\"}").expect("write");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains("is not \"driftlab-calibrator\""), "{e}");
        std::fs::write(d.join(META_FILE), b"{\"format\": \"driftlab-calibrator\", \"version\": 99}").expect("write");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains("version 99"), "{e}");

        // A missing weights file, an empty folder, a broken TorchScript file.
        std::fs::remove_file(&weights_path).expect("remove");
        save_meta(&meta, d).expect("save");
        let e = err_text(SensorCalibrator::load(d, Sensor::Gyro));
        assert!(e.contains(WEIGHTS_FILE), "{e}");
        let empty = tempfile::tempdir().expect("tempdir");
        let e = Calibrators::load(empty.path()).expect_err("empty folder").to_string();
        assert!(e.contains("neither gyro/ nor acc/"), "{e}");
        let ts = empty.path().join("gyro");
        std::fs::create_dir_all(&ts).expect("mkdir");
        std::fs::write(ts.join(crate::calib::TORCHSCRIPT_FILE), &good[..100]).expect("write");
        let e = Calibrators::load(empty.path()).expect_err("bad module").to_string();
        assert!(e.contains("model.pt") && e.contains("not a loadable TorchScript module"), "{e}");
    }

    #[test]
    fn torchscript_round_trip() {
        let dir = tempfile::tempdir().expect("tempdir");
        let _ = saved_net(dir.path(), &Architecture::gyro());
        let native = SensorCalibrator::load(dir.path(), Sensor::Gyro).expect("load");
        let pt_dir = dir.path().join("ts");
        let pt = pt_dir.join(crate::calib::TORCHSCRIPT_FILE);
        native.export_torchscript(&pt).expect("export");
        let module = SensorCalibrator::load(&pt_dir, Sensor::Gyro).expect("load TorchScript");
        assert!(module.meta().is_none());
        // Traced at 1024 samples, run at another length: the graph holds no length.
        let x = Tensor::randn([1, 3001, 6], (Kind::Float, Device::Cpu)) * 0.5;
        let a = native.run(&x).expect("native");
        let b = module.run(&x).expect("TorchScript");
        let diff = f64::try_from((a - b).abs().max()).expect("scalar");
        assert!(diff < 1e-5, "TorchScript output differs by {diff}");
    }
}
