//! driftlab's cross-crate integration tests, linked as one binary: each module is one subject's
//! tests. `cargo test -p driftlab-tests --test it ui_snapshots::` runs one module.

mod calib;
mod euroc;
mod layers;
mod model_drop;
// Rerun recordings: only with the `rerun` feature (the module's own `#![cfg]`).
mod record;
mod ui_biases;
mod ui_compare;
mod ui_fleet;
mod ui_imu_only;
mod ui_interaction;
mod ui_snapshots;
mod ui_train_seeds;
mod ui_window;
mod vector_export;
mod web;
