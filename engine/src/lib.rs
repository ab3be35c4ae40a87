//! driftlab's engine: EuRoC-style sequences in, the whole evaluation of data-driven IMU
//! calibration for 6DOF inertial odometry out (see the project's METHOD.md). No GUI here.
//!
//! The data's way: [`dataset`] → [`align`] → [`signals`] → [`kinematics`] → [`metrics`] →
//! [`report`] (with [`outliers`] across sequences and [`provenance`] of NN).

pub mod align;
pub mod allan;
pub mod base;
pub mod calib;
pub mod dataset;
pub mod error;
pub mod files;
pub mod fleet;
pub mod imu_out;
pub mod kinematics;
pub mod metrics;
pub mod outliers;
pub mod paper;
pub mod pipeline;
pub mod progress;
pub mod provenance;
#[cfg(feature = "rerun")]
pub mod record;
pub mod report;
pub mod signals;
pub mod still;
pub mod style;

pub use base::{Sensor, Variant, Vec3};
pub use dataset::Sequence;
pub use error::{Error, Result, Warning};
pub use report::{EvalOptions, Evaluation, Report};
pub use signals::Prepared;
