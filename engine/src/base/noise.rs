//! The noise parameters a recording's datasheet declares.

use serde::{Deserialize, Serialize};

/// What `imu0/sensor.yaml` records, continuous-time.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorYamlNoise {
    /// rad/s/√Hz.
    pub gyroscope_noise_density: Option<f64>,
    /// rad/s²/√Hz.
    pub gyroscope_random_walk: Option<f64>,
    /// m/s²/√Hz.
    pub accelerometer_noise_density: Option<f64>,
    /// m/s³/√Hz.
    pub accelerometer_random_walk: Option<f64>,
}
