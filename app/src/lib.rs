//! driftlab, the application: the command line and (with the views) the desktop and web app.
//! It asks the engine and draws; it holds no science.

#[cfg(not(target_arch = "wasm32"))]
pub mod args;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
#[cfg(not(target_arch = "wasm32"))]
pub mod commands;
pub mod ui;
#[cfg(target_arch = "wasm32")]
pub mod web;
