//! The engine's integration tests, linked as one binary: each module is one subject's tests.
//! `cargo test -p driftlab-engine --test it allan::` runs one module.

mod allan;
mod fuzz;
mod imu_only;
mod imu_out;
mod loading;
mod marker_poses;
mod only;
mod outliers;
mod paper;
mod recordings;
mod reference;
mod rewrite;
mod ros_bags;
mod synthetic;
mod tum;
