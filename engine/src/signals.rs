//! The four signal variants of METHOD.md §2 for both sensors: RAW, NN, PB and PGT.

use std::collections::BTreeMap;

use crate::align::{align, imu_only, Aligned};
use crate::dataset::{GroundTruthKind, Sequence, Vec3};
use crate::error::{Error, Result};

pub use crate::base::motion::{pgt_acc, pgt_gyro, GRAVITY_IN_WORLD};
pub use crate::base::{Sensor, Variant};

/// One sensor's variants, each with one value per interval (`n − 1`: sample k drives k → k+1).
#[derive(Debug, Clone)]
pub struct SensorSignals {
    /// RAW.
    pub raw: Vec<Vec3>,
    /// NN, once a calibrator filled it.
    pub nn: Option<Vec<Vec3>>,
    /// PB, where the ground truth provides biases.
    pub pb: Option<Vec<Vec3>>,
    /// PGT, where there is ground truth to derive it from.
    pub pgt: Option<Vec<Vec3>>,
}

impl SensorSignals {
    /// The samples of `variant`, if it exists.
    pub fn get(&self, variant: Variant) -> Option<&[Vec3]> {
        match variant {
            Variant::Raw => Some(&self.raw),
            Variant::Nn => self.nn.as_deref(),
            Variant::Pb => self.pb.as_deref(),
            Variant::Pgt => self.pgt.as_deref(),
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
    /// Whether its output fills NN.
    pub nn: bool,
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

/// Why PGT and PB are absent from an IMU-only recording, where it says no more.
pub const NO_GROUND_TRUTH: &str = "no ground truth (an IMU-only recording)";

impl Prepared {
    /// Aligns `seq` and derives RAW, PB and PGT; NN stays absent until [`Prepared::set_nn`].
    /// An IMU-only recording keeps every sample, with PB and PGT missing ([`NO_GROUND_TRUTH`]).
    pub fn new(seq: &Sequence) -> Result<Prepared> {
        let imu = seq.imu.as_ref().ok_or_else(|| Error::file(&seq.source, "no IMU data: signals and drift need mav0/imu0/data.csv"))?;
        match &seq.ground_truth {
            Ok(gt) => Ok(Prepared::from_aligned(align(imu, gt)?)),
            // PB and PGT say NO_GROUND_TRUTH; what loading looked for is the sequence's.
            Err(_) => Ok(Prepared::from_aligned(imu_only(imu))),
        }
    }

    /// [`Prepared::new`] of a recording with ground truth: what training and the drift metrics
    /// need (an IMU-only recording is an error naming it).
    pub fn with_truth(seq: &Sequence) -> Result<Prepared> {
        if let Err(why) = &seq.ground_truth {
            return Err(Error::file(&seq.source, format!("{why}: training needs ground truth (PGT is the target)")));
        }
        Prepared::new(seq)
    }

    /// The ground truth at each sample; an error saying why where there is none.
    pub fn truth(&self) -> Result<&crate::align::Trajectory> {
        self.aligned.truth.as_ref().ok_or_else(|| self.no_truth(Sensor::Gyro))
    }

    /// PGT of `sensor`; an error saying why where there is none.
    pub fn pgt(&self, sensor: Sensor) -> Result<&[Vec3]> {
        self.sensor(sensor).pgt.as_deref().ok_or_else(|| self.no_truth(sensor))
    }

    fn no_truth(&self, sensor: Sensor) -> Error {
        Error::file("ground truth", self.why_missing(sensor, Variant::Pgt).unwrap_or(NO_GROUND_TRUTH))
    }

    /// Whether there is ground truth to compare with (PGT, the truth's trajectory).
    pub fn has_truth(&self) -> bool {
        self.aligned.truth.is_some()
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
            pgt: truth.as_ref().map(|t| pgt_gyro(&t.world_from_imu, &aligned.dt_s)),
        };
        let acc = SensorSignals {
            raw: aligned.acc_raw[..m].to_vec(),
            nn: None,
            pb: pb(&aligned.acc_raw, &aligned.acc_bias),
            pgt: truth.as_ref().map(|t| pgt_acc(&t.world_from_imu, &t.velocity_in_world, &aligned.dt_s)),
        };
        let mut missing = BTreeMap::new();
        for sensor in Sensor::ALL {
            missing.insert((sensor, Variant::Nn), NO_CALIBRATOR.to_string());
            if truth.is_none() {
                missing.insert((sensor, Variant::Pb), NO_GROUND_TRUTH.to_string());
                missing.insert((sensor, Variant::Pgt), NO_GROUND_TRUTH.to_string());
            } else if aligned.ground_truth_kind == Some(GroundTruthKind::PoseOnly) {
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
