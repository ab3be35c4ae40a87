//! driftlab, the application: the command line and (with the views) the desktop and web app.
//! It asks the engine and draws; it holds no science.

#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
pub mod export_cmd;
#[cfg(not(target_arch = "wasm32"))]
pub mod figures;
#[cfg(not(target_arch = "wasm32"))]
pub mod merge;
#[cfg(feature = "rerun")]
pub mod record;
#[cfg(feature = "rerun")]
pub mod rerun_launch;
#[cfg(not(target_arch = "wasm32"))]
pub mod train;
pub mod ui;
#[cfg(target_arch = "wasm32")]
pub mod web;
