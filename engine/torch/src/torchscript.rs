//! TorchScript modules (the contract in [`driftlab_engine::calib`]): run one on a whole
//! recording, and trace driftlab's network into one.

use std::path::Path;

use driftlab_engine::{Error, Result};
use tch::{CModule, Device, Kind, Tensor};

use crate::torch_err;
use crate::weights::LoadedNet;

/// Loads a TorchScript module on the CPU in evaluation mode.
pub fn load(path: &Path) -> Result<CModule> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path.display(), e))?;
    let mut module = CModule::load_data_on_device(&mut bytes.as_slice(), Device::Cpu)
        .map_err(|e| Error::file(path.display(), format!("not a loadable TorchScript module: {}", first_line(&e.to_string()))))?;
    module.set_eval();
    Ok(module)
}

/// The module's output `[1, n, 3]` for inputs `[1, n, 6]`, checked against the contract.
pub fn run(module: &CModule, path: &Path, inputs: &Tensor) -> Result<Tensor> {
    let size = inputs.size();
    let out = tch::no_grad(|| module.forward_ts(&[inputs]))
        .map_err(|e| Error::file(path.display(), format!("TorchScript forward failed: {}", first_line(&e.to_string()))))?;
    if out.size() != [1, size[1], 3] {
        return Err(Error::file(path.display(), format!("output of shape {:?} for input {size:?}; the contract is [1, n, 3]", out.size())));
    }
    out.f_to_kind(Kind::Float).map_err(torch_err)
}

/// Traces `net` into a TorchScript module at `path` that honours the contract, so that other
/// tools can run it; written atomically (temporary file beside it, then rename).
pub fn export(net: &LoadedNet, path: &Path) -> Result<()> {
    let example = Tensor::zeros([1, 1024, 6], (Kind::Float, Device::Cpu));
    let name = format!("driftlab_{}", net.meta.architecture.sensor.key());
    let module =
        tch::no_grad(|| CModule::create_by_tracing(&name, "forward", &[example], &mut |xs| vec![net.net.forward_t(&xs[0], false)]))
            .map_err(torch_err)?;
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
