//! The four signal variants of METHOD.md §2 for both sensors: RAW, NN, PB and PGT.

use std::collections::BTreeMap;
use std::fmt;

use nalgebra::Rotation3;
use serde::{Deserialize, Serialize};

use crate::align::{align, Aligned};
use crate::dataset::{GroundTruthKind, Sequence, Vec3};
use crate::error::{Error, Result};

/// `g` in the world frame, m/s².
pub const GRAVITY_IN_WORLD: Vec3 = Vec3::new(0.0, 0.0, -9.81);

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

/// PGT angular rate: `ω_k = Log(R_kᵀ R_{k+1}) / Δt` (n − 1 samples).
pub fn pgt_gyro(world_from_imu: &[Rotation3<f64>], dt_s: &[f64]) -> Vec<Vec3> {
    world_from_imu.windows(2).zip(dt_s).map(|(r, &dt)| crate::kinematics::log(&(r[0].transpose() * r[1])) / dt).collect()
}

/// PGT acceleration: `a_k = R_kᵀ ((v_{k+1} − v_k)/Δt − g)` (n − 1 samples).
pub fn pgt_acc(world_from_imu: &[Rotation3<f64>], velocity_in_world: &[Vec3], dt_s: &[f64]) -> Vec<Vec3> {
    velocity_in_world
        .windows(2)
        .zip(dt_s)
        .zip(world_from_imu)
        .map(|((v, &dt), r)| r.transpose() * ((v[1] - v[0]) / dt - GRAVITY_IN_WORLD))
        .collect()
}

/// One sensor's variants, each with one value per interval (`n − 1`: sample k drives k → k+1).
#[derive(Debug, Clone)]
pub struct SensorSignals {
    /// RAW.
    pub raw: Vec<Vec3>,
    /// NN, once a calibrator filled it.
    pub nn: Option<Vec<Vec3>>,
    /// PB, where the ground truth provides biases.
    pub pb: Option<Vec<Vec3>>,
    /// PGT.
    pub pgt: Vec<Vec3>,
}

impl SensorSignals {
    /// The samples of `variant`, if it exists.
    pub fn get(&self, variant: Variant) -> Option<&[Vec3]> {
        match variant {
            Variant::Raw => Some(&self.raw),
            Variant::Nn => self.nn.as_deref(),
            Variant::Pb => self.pb.as_deref(),
            Variant::Pgt => Some(&self.pgt),
        }
    }
}

/// An aligned sequence with the four variants of both sensors: what every metric reads.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// IMU and interpolated ground truth.
    pub aligned: Aligned,
    /// Gyroscope variants, rad/s.
    pub gyro: SensorSignals,
    /// Accelerometer variants, m/s².
    pub acc: SensorSignals,
    /// Why a variant is absent, per sensor (e.g. PB on pose-only ground truth).
    pub missing: BTreeMap<(Sensor, Variant), String>,
    /// The network behind each sensor's NN, where a calibrator filled it.
    pub nn_networks: BTreeMap<Sensor, crate::provenance::Network>,
    /// Every calibrator run on this sequence for the comparison, NN's among them, in order.
    pub calibrated: Vec<CalibratedSignals>,
}

/// One sensor's calibrated signal, `None` where the calibrator has no model for it.
pub type SensorPair = (Option<Vec<Vec3>>, Option<Vec<Vec3>>);

/// What one named calibrator made of a sequence: its signals (one value per interval, as RAW;
/// gyroscope then accelerometer) and, for an ensemble, each seed's.
#[derive(Debug, Clone)]
pub struct CalibratedSignals {
    /// The name the user gave it (`--calib NAME=DIR`), or its folder's.
    pub name: String,
    /// `net`, `bias`, `affine` or `torchscript` per sensor it calibrates.
    pub kinds: BTreeMap<Sensor, String>,
    /// Training seeds of an ensemble (empty for one calibrator).
    pub seeds: Vec<u64>,
    /// What each sensor's model saw: for the in-sample marks.
    pub networks: BTreeMap<Sensor, crate::provenance::Network>,
    /// Its output (an ensemble's mean).
    pub signals: SensorPair,
    /// Each seed's output, in the order of `seeds`.
    pub per_seed: Vec<SensorPair>,
}

/// Why NN is absent until a calibrator runs.
pub const NO_CALIBRATOR: &str = "no calibrator loaded";

impl Prepared {
    /// Aligns `seq` and derives RAW, PB and PGT; NN stays absent until [`Prepared::set_nn`].
    pub fn new(seq: &Sequence) -> Result<Prepared> {
        let imu = seq.imu.as_ref().ok_or_else(|| Error::file(&seq.source, "no IMU data: signals and drift need mav0/imu0/data.csv"))?;
        Ok(Prepared::from_aligned(align(imu, &seq.ground_truth)?))
    }

    /// Derives the variants of an already aligned sequence.
    pub fn from_aligned(aligned: Aligned) -> Prepared {
        let m = aligned.len() - 1;
        let truth = &aligned.truth;
        let pb = |raw: &[Vec3], bias: &Option<Vec<Vec3>>| bias.as_ref().map(|b| raw[..m].iter().zip(b).map(|(r, b)| r - b).collect());
        let gyro = SensorSignals {
            raw: aligned.gyro_raw[..m].to_vec(),
            nn: None,
            pb: pb(&aligned.gyro_raw, &aligned.gyro_bias),
            pgt: pgt_gyro(&truth.world_from_imu, &aligned.dt_s),
        };
        let acc = SensorSignals {
            raw: aligned.acc_raw[..m].to_vec(),
            nn: None,
            pb: pb(&aligned.acc_raw, &aligned.acc_bias),
            pgt: pgt_acc(&truth.world_from_imu, &truth.velocity_in_world, &aligned.dt_s),
        };
        let mut missing = BTreeMap::new();
        for sensor in Sensor::ALL {
            missing.insert((sensor, Variant::Nn), NO_CALIBRATOR.to_string());
            if aligned.ground_truth_kind == GroundTruthKind::PoseOnly {
                missing.insert((sensor, Variant::Pb), "pose-only ground truth has no provided biases".to_string());
            } else if aligned.gyro_bias.is_none() || aligned.acc_bias.is_none() {
                missing.insert((sensor, Variant::Pb), "the ground truth has no provided biases (odometry carries none)".to_string());
            }
        }
        Prepared { aligned, gyro, acc, missing, nn_networks: BTreeMap::new(), calibrated: Vec::new() }
    }

    /// One sensor's variants.
    pub fn sensor(&self, sensor: Sensor) -> &SensorSignals {
        match sensor {
            Sensor::Gyro => &self.gyro,
            Sensor::Acc => &self.acc,
        }
    }

    /// The samples of `variant` of `sensor`, if it exists.
    pub fn signal(&self, sensor: Sensor, variant: Variant) -> Option<&[Vec3]> {
        self.sensor(sensor).get(variant)
    }

    /// Why `variant` of `sensor` is absent.
    pub fn why_missing(&self, sensor: Sensor, variant: Variant) -> Option<&str> {
        self.missing.get(&(sensor, variant)).map(String::as_str)
    }

    /// Says why no calibrator fills NN of either sensor.
    pub fn set_nn_missing(&mut self, why: &str) {
        for sensor in Sensor::ALL {
            if self.sensor(sensor).nn.is_none() {
                self.missing.insert((sensor, Variant::Nn), why.to_string());
            }
        }
    }

    /// Fills the NN variant of `sensor` with a calibrator's output, one value per interval.
    pub fn set_nn(&mut self, sensor: Sensor, values: Vec<Vec3>) -> Result<()> {
        let want = self.aligned.len() - 1;
        if values.len() != want {
            return Err(Error::file("calibrator output", format!("{} values for {} samples", values.len(), want)));
        }
        self.missing.remove(&(sensor, Variant::Nn));
        match sensor {
            Sensor::Gyro => self.gyro.nn = Some(values),
            Sensor::Acc => self.acc.nn = Some(values),
        }
        Ok(())
    }
}
