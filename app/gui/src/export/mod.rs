//! What leaves the window: figures as PNG, SVG and PDF and their numbers as CSV, TUM
//! trajectories, the paper's figure set, the Export menu, the calibrated IMU and Rerun recordings.

#[cfg(not(target_arch = "wasm32"))]
pub mod figure_set;
pub mod imu;
pub mod menu;
pub mod render;
pub mod rerun_hook;
pub mod tum;
#[cfg(not(target_arch = "wasm32"))]
pub mod vector;
