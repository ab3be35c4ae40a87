//! Which sensor, and which of the four signal variants of METHOD.md §2.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A signal variant, in the paper's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The measurements as recorded.
    Raw,
    /// RAW corrected by a data-driven calibrator.
    Nn,
    /// RAW minus the dataset's provided bias.
    Pb,
    /// Pseudo ground truth, derived from the ground-truth states.
    Pgt,
}

impl Variant {
    /// All four, in the paper's order.
    pub const ALL: [Variant; 4] = [Variant::Raw, Variant::Nn, Variant::Pb, Variant::Pgt];
    /// The three compared against PGT.
    pub const MEASURED: [Variant; 3] = [Variant::Raw, Variant::Nn, Variant::Pb];
    /// Lower-case key used in reports (`raw`, `nn`, `pb`, `pgt`).
    pub fn key(self) -> &'static str {
        match self {
            Variant::Raw => "raw",
            Variant::Nn => "nn",
            Variant::Pb => "pb",
            Variant::Pgt => "pgt",
        }
    }
    /// Upper-case label used in tables and figures.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Raw => "RAW",
            Variant::Nn => "NN",
            Variant::Pb => "PB",
            Variant::Pgt => "PGT",
        }
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// Which inertial sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sensor {
    /// Gyroscope: angular rate, rad/s.
    Gyro,
    /// Accelerometer: specific force, m/s².
    Acc,
}

impl Sensor {
    /// Both sensors.
    pub const ALL: [Sensor; 2] = [Sensor::Gyro, Sensor::Acc];
    /// Report key (`gyro`, `acc`).
    pub fn key(self) -> &'static str {
        match self {
            Sensor::Gyro => "gyro",
            Sensor::Acc => "acc",
        }
    }
    /// Unit of the signal.
    pub fn unit(self) -> &'static str {
        match self {
            Sensor::Gyro => "rad/s",
            Sensor::Acc => "m/s²",
        }
    }
    /// Quantity measured.
    pub fn quantity(self) -> &'static str {
        match self {
            Sensor::Gyro => "angular rate",
            Sensor::Acc => "acceleration",
        }
    }
}
