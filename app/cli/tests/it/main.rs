//! The `driftlab` binary's integration tests, linked as one binary: each module is one subject's
//! tests. `cargo test -p driftlab --test it cli::` runs one module.

mod calibrate;
mod cli;
mod entry_points;
mod figures;
mod fleet;
mod hostile_files;
mod hostile_zips;
mod numpy_reference;
