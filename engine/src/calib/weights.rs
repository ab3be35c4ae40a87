//! Weights and metadata of a trained calibrator: a model folder with `weights.safetensors` (every
//! variable of the network, f32, as libtorch wrote them) and `model.json` ([`ModelMeta`]: architecture,
//! hyperparameters, input normalisation, training data and their checksums, losses).
//!
//! Loading checks everything it can and says which file is wrong and why: not JSON, another
//! format or version, an architecture that cannot be built, a weights file that is truncated,
//! lacks or adds a tensor, has a wrong shape or dtype, or is not the one the metadata describes
//! (its sha256 differs).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::config::TrainConfig;
use super::network::{Architecture, Net};
use crate::error::{Error, Result};
use crate::files::write_atomic;

/// File name of the metadata inside a model folder.
pub const META_FILE: &str = "model.json";
/// File name of the weights inside a model folder.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// File name of a TorchScript calibrator inside a sensor folder.
pub const TORCHSCRIPT_FILE: &str = "model.pt";
/// Prefix of the member folders of an ensemble (`seed0/`, `seed1/`, …) inside a sensor folder.
pub const SEED_PREFIX: &str = "seed";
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
    /// The largest correction in the training data: `max |PGT − RAW|` over the training
    /// samples and the three axes, in the sensor's unit (rad/s or m/s²). Inference warns where
    /// the network's output lies more than [`FAR_FROM_INPUT`] times this from its input. Absent
    /// in files written before it was recorded: that check is then skipped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_correction: Option<f64>,
}

/// How many times the training data's largest correction ([`ModelMeta::max_correction`]) an
/// output may lie from its input before inference warns that it is far from what the network
/// was trained to do.
pub const FAR_FROM_INPUT: f64 = 10.0;

/// The largest `model.json` read (driftlab's are a few KiB).
pub const META_LIMIT: u64 = 16 << 20;
/// The largest `weights.safetensors` read (driftlab's default networks hold 0.5 MB).
pub const WEIGHTS_LIMIT: u64 = 1 << 30;

/// Temporary files are private (0600); a model folder is meant to be shared and committed.
pub fn readable(path: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o644)).map_err(|e| Error::io(path.display(), e))?;
    }
    #[cfg(not(unix))]
    let _ = path;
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
#[derive(Debug, Clone)]
pub struct LoadedNet {
    /// The network.
    pub net: Net,
    /// Its metadata.
    pub meta: ModelMeta,
}

/// Builds the network `meta` describes from the bytes of a safetensors file, checking that the
/// file is the one the metadata names and that it holds exactly the network's variables, f32,
/// with the right shapes and finite values. `path` names the file in errors.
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
    let mut used = Vec::new();
    let mut get = |name: &str, shape: &[usize]| -> std::result::Result<Vec<f32>, String> {
        used.push(name.to_string());
        let view = tensors.tensor(name).map_err(|_| format!("tensor {name:?} missing"))?;
        if view.shape() != shape {
            return Err(format!("tensor {name:?} has shape {:?}, the architecture needs {shape:?}", view.shape()));
        }
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(format!("tensor {name:?} is {:?}, expected F32", view.dtype()));
        }
        let values: Vec<f32> = view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        if values.iter().any(|x| !x.is_finite()) {
            return Err(format!("tensor {name:?} holds NaN or infinite values"));
        }
        Ok(values)
    };
    let net = Net::from_variables(&meta.architecture, &mut get).map_err(|why| Error::file(path, why))?;
    if let Some(extra) = tensors.names().into_iter().find(|name| !used.contains(name)) {
        return Err(Error::file(path, format!("unexpected tensor {extra:?}: not a variable of this architecture")));
    }
    check_normalisation(&meta, &net, path)?;
    if let Some(c) = meta.max_correction.filter(|c| !(c.is_finite() && *c >= 0.0)) {
        return Err(Error::file(path, format!("{META_FILE} gives a max_correction of {c}: not a size")));
    }
    Ok(LoadedNet { net, meta })
}

/// Refuses weights whose normalisation (`input_mean`, `input_std`, `output_scale`) is not the
/// one `model.json` records: the weights' copies are what inference uses, and a file that says
/// otherwise describes another network. The weights hold f32, `model.json` f64: they agree
/// within f32's rounding.
fn check_normalisation(meta: &ModelMeta, net: &Net, path: &str) -> Result<()> {
    let (mean, std, scale) = net.normalisation();
    let pairs = [
        ("input_mean", "input_mean", &meta.input_mean[..], &mean[..]),
        ("input_std", "input_std", &meta.input_std[..], &std[..]),
        ("output_scale", "architecture.output_scale", &meta.architecture.output_scale[..], &scale[..]),
    ];
    for (name, key, json, weights) in pairs {
        for (i, (&j, &w)) in json.iter().zip(weights).enumerate() {
            let w = f64::from(w);
            if (j - w).abs() > 1e-6 * j.abs().max(w.abs()).max(1e-30) {
                return Err(Error::file(
                    path,
                    format!(
                        "{name}[{i}] is {w:.7e} in the weights but {key}[{i}] is {j:.7e} in {META_FILE}: the two disagree on normalisation, so they do not describe one network; refused"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The bytes of a model folder's `model.json` and `weights.safetensors`: regular files of at
/// most [`META_LIMIT`] and [`WEIGHTS_LIMIT`] bytes (a device or FIFO is never read as weights).
pub fn read_dir(dir: &Path) -> Result<(Vec<u8>, Vec<u8>)> {
    let read = |path: PathBuf, what: &str, limit: u64| -> Result<Vec<u8>> {
        crate::files::check_input_file(&path, what, limit)?;
        std::fs::read(&path).map_err(|e| Error::io(path.display(), e))
    };
    Ok((read(dir.join(META_FILE), "model.json", META_LIMIT)?, read(dir.join(WEIGHTS_FILE), "weights file", WEIGHTS_LIMIT)?))
}

/// Checks, before any of them is read, the files of a calibrator folder (`DIR/gyro/`,
/// `DIR/acc/`, their `seedN/` members, or one sensor folder): each `model.json`,
/// `weights.safetensors` and `model.pt` there must be a regular file of at most its stated
/// size ([`META_LIMIT`], [`WEIGHTS_LIMIT`]).
pub fn check_folder_files(dir: &Path) -> Result<()> {
    let mut folders = vec![dir.to_path_buf()];
    let mut k = 0;
    // A calibrator folder nests two levels (sensor, seed); a few hundred folders at most.
    while k < folders.len() && folders.len() < 1024 {
        let here = folders[k].clone();
        k += 1;
        for (name, what, limit) in [
            (META_FILE, "model.json", META_LIMIT),
            (WEIGHTS_FILE, "weights file", WEIGHTS_LIMIT),
            (TORCHSCRIPT_FILE, "TorchScript module", WEIGHTS_LIMIT),
        ] {
            let path = here.join(name);
            if std::fs::symlink_metadata(&path).is_ok() {
                crate::files::check_input_file(&path, what, limit)?;
            }
        }
        let Ok(entries) = std::fs::read_dir(&here) else { continue };
        let mut subs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok())
            .filter(|e| {
                let name = e.file_name().to_string_lossy().to_string();
                (name == "gyro" || name == "acc" || name.starts_with(SEED_PREFIX)) && e.path().is_dir()
            })
            .map(|e| e.path())
            .collect();
        subs.sort();
        folders.extend(subs);
    }
    Ok(())
}
