//! driftlab's libtorch side, run as the `driftlab-torch` helper process (its protocol is in
//! [`driftlab_engine::calib::helper`]): training the calibrators (METHOD.md §5), TorchScript
//! modules, and libtorch's inference of driftlab's networks, the reference the engine's pure-Rust
//! forward pass is checked against. Nothing else links libtorch, so no other process pays its
//! start-up.
//!
//! - [`net`]: the network in libtorch ([`CalibNet`](net::CalibNet));
//! - [`losses`]: DIG's orientation-increment loss and the mean–variance loss;
//! - [`train`](mod@train): Adam, cosine annealing with warm restarts, augmentation, checkpoints;
//! - [`weights`]: `weights.safetensors` written from and read into libtorch;
//! - [`torchscript`]: running and tracing TorchScript modules.

pub mod losses;
pub mod net;
pub mod torchscript;
pub mod train;
pub mod weights;

pub use train::train;

use driftlab_engine::Error;
use tch::Tensor;

/// Sets the number of threads libtorch uses inside an operation (process-wide).
pub fn set_threads(threads: usize) {
    tch::set_num_threads(threads.clamp(1, i32::MAX as usize) as i32);
}

/// Whether libtorch sees a CUDA device (training then uses it; inference stays on the CPU).
pub fn cuda_available() -> bool {
    tch::Cuda::is_available()
}

/// Rows of `ã` then `ω` ([`driftlab_engine::calib::imu_rows`]) as libtorch's `[1, n, 6]`.
pub fn rows_tensor(rows: &[[f32; 6]]) -> Tensor {
    let flat: Vec<f32> = rows.iter().flatten().copied().collect();
    Tensor::from_slice(&flat).reshape([1, rows.len() as i64, 6])
}

pub(crate) fn torch_err(e: tch::TchError) -> Error {
    Error::Torch(e.to_string())
}
