//! What the window stands on: fonts, the file dialogs and downloads, the workers (jobs) and the
//! inbox of dropped files, the training helper's seed loop and the Rerun viewer's launcher.

pub mod dialogs;
pub mod download;
pub mod fonts;
pub mod inbox;
pub mod jobs;
#[cfg(feature = "rerun")]
pub mod rerun_launch;
#[cfg(not(target_arch = "wasm32"))]
pub mod training;
