//! Sequences as recorded: IMU samples and ground truth, from EuRoC folders and zips, pose-only
//! files, ROS 1 bags and MCAP files, or the built-in synthetic generator.

#[cfg(not(target_arch = "wasm32"))]
mod bag_writer;
mod euroc;
mod load;
#[cfg(not(target_arch = "wasm32"))]
mod mcap;
mod options;
mod poses;
#[cfg(not(target_arch = "wasm32"))]
mod rewrite;
#[cfg(not(target_arch = "wasm32"))]
mod ros;
#[cfg(not(target_arch = "wasm32"))]
mod ros1;
#[cfg(not(target_arch = "wasm32"))]
mod ros_msgs;
mod sensor_yaml;
mod source;
pub mod synthetic;
pub mod table;

#[cfg(not(target_arch = "wasm32"))]
pub use bag_writer::write_imu_bag;
pub use euroc::{write as write_euroc, ACC_RANGE_M_S2, GROUND_TRUTH_RADIUS_M, GROUND_TRUTH_SPEED_M_S, GYRO_RANGE_RAD_S};
pub use load::{load, load_sequence, load_zip_bytes, Loaded};
pub use options::{InflateLimit, LoadOptions};
pub use poses::{differentiate, noise_floor, smooth_orientation, PgtNoiseFloor, SMOOTH_ORIENTATION_ABOVE_RAD_S};
#[cfg(not(target_arch = "wasm32"))]
pub use rewrite::{rewrite_recording, ImuRewrite, ImuTopicMode, ImuValues, RewriteSummary};
pub(crate) use source::capped;

use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

use crate::error::Warning;

pub use crate::base::Vec3;

/// IMU measurements as recorded (EuRoC `mav0/imu0/data.csv`).
#[derive(Debug, Clone, Default)]
pub struct Imu {
    /// Sample times, nanoseconds.
    pub timestamp_ns: Vec<i64>,
    /// Angular rate in the IMU frame (`w_RS_S`), rad/s.
    pub gyro_rad_s: Vec<Vec3>,
    /// Specific force in the IMU frame (`a_RS_S`), m/s².
    pub acc_m_s2: Vec<Vec3>,
}

/// What a ground-truth file provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundTruthKind {
    /// Position, orientation and velocity as recorded, with both sensor biases where the source
    /// has them (EuRoC's 17 columns; not nav_msgs/Odometry, whose velocity comes from its twist).
    Full,
    /// Poses only: velocity derived by a smoothing differentiator, no provided biases (no PB).
    PoseOnly,
}

/// Ground-truth states (EuRoC `state_groundtruth_estimate0`), world frame `R`, IMU frame `S`.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    /// Whether velocity and biases came with the file or velocity was derived.
    pub kind: GroundTruthKind,
    /// The file it was read from (`archive.zip!entry` inside a zip).
    pub source: String,
    /// State times, nanoseconds.
    pub timestamp_ns: Vec<i64>,
    /// `p_RS_R`, m.
    pub position_in_world: Vec<Vec3>,
    /// `q_RS`: rotation world_from_imu.
    pub world_from_imu: Vec<UnitQuaternion<f64>>,
    /// `v_RS_R`, m/s (derived for pose-only ground truth).
    pub velocity_in_world: Vec<Vec3>,
    /// `b_w_RS_S`, rad/s; `None` for pose-only ground truth and odometry.
    pub gyro_bias: Option<Vec<Vec3>>,
    /// `b_a_RS_S`, m/s²; `None` for pose-only ground truth and odometry.
    pub acc_bias: Option<Vec<Vec3>>,
}

impl GroundTruth {
    /// Median sampling rate of the states, Hz.
    pub fn rate_hz(&self) -> f64 {
        1.0 / median_dt_s(&self.timestamp_ns)
    }
}

/// One recording: IMU (absent for sequences that ship ground truth only) and ground truth
/// (absent for IMU-only recordings: a still IMU logged for noise, a flight without motion capture).
#[derive(Debug, Clone)]
pub struct Sequence {
    /// Sequence name (EuRoC folder or zip stem, e.g. `V1_01_easy`).
    pub name: String,
    /// Where it was loaded from.
    pub source: String,
    /// IMU measurements; `None` when the recording has no `imu0/data.csv`.
    pub imu: Option<Imu>,
    /// The topic the IMU was read from, for a ROS recording (a bag or MCAP file).
    pub imu_topic: Option<String>,
    /// Ground-truth states, or why the recording has none (what loading looked for).
    pub ground_truth: std::result::Result<GroundTruth, String>,
    /// What loading skipped or repaired.
    pub warnings: Vec<Warning>,
    /// The error model a synthetic sequence was generated with (its exact answer).
    pub synthetic: Option<synthetic::SyntheticConfig>,
    /// What `mav0/imu0/sensor.yaml` says the IMU is (its `comment`), where the recording has one:
    /// decides which bundled networks may calibrate it.
    pub imu_model: Option<String>,
    /// The unit's serial number, where `sensor.yaml` gives one (`serial:` or `serial_number:`):
    /// tells one physical IMU of a fleet from another.
    pub imu_serial: Option<String>,
    /// The noise densities and random walks `mav0/imu0/sensor.yaml` records (continuous-time),
    /// where it has any.
    pub imu_noise: Option<crate::base::SensorYamlNoise>,
}

impl Sequence {
    /// The ground truth, where the recording has one.
    pub fn truth(&self) -> Option<&GroundTruth> {
        self.ground_truth.as_ref().ok()
    }
}

/// Median interval of increasing timestamps, seconds (1 for fewer than two).
pub fn median_dt_s(timestamp_ns: &[i64]) -> f64 {
    let mut dts: Vec<i64> = timestamp_ns.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.is_empty() {
        return 1.0;
    }
    let mid = dts.len() / 2;
    let (_, median, _) = dts.select_nth_unstable(mid);
    *median as f64 * 1e-9
}
