//! The calibrators' weights in libtorch: a trained [`VarStore`] written as
//! `weights.safetensors`, and a model folder read back into libtorch's network (for the
//! libtorch reference of inference and for tracing into TorchScript). Reading for inference is
//! the engine's ([`driftlab_engine::calib::weights`]), with the same checks.

use std::path::Path;

use driftlab_engine::calib::weights::{parse_meta, read_dir, readable, sha256_hex, ModelMeta, META_FILE, WEIGHTS_FILE};
use driftlab_engine::{Error, Result};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::net::CalibNet;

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

/// libtorch's network with the weights of a model folder.
#[derive(Debug)]
pub struct LoadedNet {
    /// The variables (on the CPU).
    pub vs: VarStore,
    /// The network reading them.
    pub net: CalibNet,
    /// Its metadata.
    pub meta: ModelMeta,
}

/// Builds libtorch's network `meta` describes and fills it from the bytes of a safetensors file,
/// after the engine's checks (the file the metadata names, exactly the network's variables, f32,
/// the right shapes, finite). `path` names the file in errors.
pub fn load_net(meta: ModelMeta, path: &str, weights: &[u8]) -> Result<LoadedNet> {
    driftlab_engine::calib::weights::load_net(meta.clone(), path, weights)?;
    let tensors = safetensors::SafeTensors::deserialize(weights).map_err(|e| Error::file(path, format!("{e:?}")))?;
    let mut vs = VarStore::new(Device::Cpu);
    let net = CalibNet::new(&vs.root(), &meta.architecture);
    for (name, var) in vs.variables().iter_mut() {
        let view = tensors.tensor(name).map_err(|_| Error::file(path, format!("tensor {name:?} missing")))?;
        let value = Tensor::f_from_data_size(view.data(), &var.size(), Kind::Float)
            .map_err(|e| Error::file(path, format!("tensor {name:?}: {e}")))?;
        tch::no_grad(|| var.f_copy_(&value)).map_err(|e| Error::Torch(e.to_string()))?;
    }
    // Inference only: no gradients, and tracing into TorchScript needs constants without them.
    vs.freeze();
    Ok(LoadedNet { vs, net, meta })
}

/// Loads a model folder (`dir/model.json` and `dir/weights.safetensors`).
pub fn load_dir(dir: &Path) -> Result<LoadedNet> {
    let (meta_bytes, weights) = read_dir(dir)?;
    let meta = parse_meta(&dir.join(META_FILE).display().to_string(), &meta_bytes)?;
    load_net(meta, &dir.join(WEIGHTS_FILE).display().to_string(), &weights)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use driftlab_engine::calib::weights::{save_meta, GyroInput, FORMAT, VERSION};
    use driftlab_engine::calib::{Architecture, Calibrators, SensorCalibrator, TrainConfig};
    use driftlab_engine::Sensor;

    /// Rows of `[1, n, 6]` inputs, for the engine.
    fn rows(x: &Tensor) -> Vec<[f32; 6]> {
        let flat = Vec::<f32>::try_from(x.reshape([-1])).expect("f32");
        flat.chunks_exact(6).map(|c| std::array::from_fn(|i| c[i])).collect()
    }

    /// Largest difference between libtorch's `[1, n, 3]` output and the engine's rows.
    fn max_diff(torch: &Tensor, engine: &[[f32; 3]]) -> f64 {
        let flat = Vec::<f32>::try_from(torch.reshape([-1])).expect("f32");
        flat.iter().zip(engine.iter().flatten()).map(|(a, b)| f64::from((a - b).abs())).fold(0.0, f64::max)
    }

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
            max_correction: None,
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
    fn the_engine_reads_what_libtorch_wrote_and_computes_the_same() {
        let dir = tempfile::tempdir().expect("tempdir");
        for architecture in [Architecture::gyro(), Architecture::acc()] {
            let d = dir.path().join(architecture.sensor.key());
            let (_vs, net, x) = saved_net(&d, &architecture);
            let want = tch::no_grad(|| net.forward_t(&x, false));
            let loaded = SensorCalibrator::load(&d, architecture.sensor).expect("load");
            let diff = max_diff(&want, &loaded.run(&rows(&x)).expect("run"));
            assert!(diff < 1e-5, "{}: pure Rust differs from libtorch by {diff}", architecture.sensor.key());
            // Also from bytes, as the bundled weights are, and read back into libtorch.
            let meta = std::fs::read(d.join(META_FILE)).expect("read");
            let weights = std::fs::read(d.join(WEIGHTS_FILE)).expect("read");
            let again = SensorCalibrator::from_bytes("mem", &meta, &weights).expect("from bytes").run(&rows(&x)).expect("run");
            assert!(max_diff(&want, &again) < 1e-5);
            let back = load_dir(&d).expect("libtorch load");
            let same = tch::no_grad(|| back.net.forward_t(&x, false));
            assert_eq!(f64::try_from((same - &want).abs().max()).expect("scalar"), 0.0);
        }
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
    }
}
