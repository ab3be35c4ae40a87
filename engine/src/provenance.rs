//! Where NN came from: the networks that produced it, the data they were trained and validated
//! on (spans with checksums), and whether the sequence being evaluated is among those data.
//! NN on a sequence a network saw is in-sample, not a result, and every report says so.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::align::{Aligned, Trajectory};
use crate::base::Sensor;
use crate::dataset::Vec3;

/// The stretch of one sequence that training or validation used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataSpan {
    /// Sequence name.
    pub sequence: String,
    /// Where it was loaded from, as the loader reported it.
    pub source: String,
    /// First and one-past-last sample, in the aligned sequence.
    pub samples: [usize; 2],
    /// The same in seconds from the first aligned sample.
    pub time_s: [f64; 2],
    /// sha256 of the inputs of the span: little-endian f64 bytes of, per sample, the time, the
    /// raw angular rate and specific force, then the ground-truth orientation (row-major) and
    /// velocity: the same data gives the same checksum whatever file it was read from.
    pub sha256: String,
}

impl DataSpan {
    /// Whether `aligned` holds exactly this span's data at the same samples.
    pub fn matches(&self, aligned: &Aligned) -> bool {
        let [a, b] = self.samples;
        a < b
            && b <= aligned.len()
            && span_sha256(&aligned.time_s, &aligned.gyro_raw, &aligned.acc_raw, aligned.truth.as_ref(), a..b) == self.sha256
    }
}

/// The checksum of [`DataSpan::sha256`] (of the IMU alone where there is no truth, which so
/// never matches a span trained on).
pub fn span_sha256(time_s: &[f64], gyro: &[Vec3], acc: &[Vec3], truth: Option<&Trajectory>, range: Range<usize>) -> String {
    let mut h = Sha256::new();
    for k in range {
        h.update(time_s[k].to_le_bytes());
        for v in [gyro[k], acc[k]] {
            for x in v.iter() {
                h.update(x.to_le_bytes());
            }
        }
        let Some(truth) = truth else { continue };
        for x in truth.world_from_imu[k].matrix().transpose().iter() {
            h.update(x.to_le_bytes());
        }
        for x in truth.velocity_in_world[k].iter() {
            h.update(x.to_le_bytes());
        }
    }
    hex(&h.finalize())
}

/// Hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Which part of a network's data a sequence was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InSample {
    /// The network was trained on it.
    Train,
    /// Its checkpoint was chosen on it.
    Validation,
}

impl InSample {
    /// `train` or `validation`.
    pub fn key(self) -> &'static str {
        match self {
            InSample::Train => "train",
            InSample::Validation => "validation",
        }
    }
}

/// A network that produced NN of one sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Where it was loaded from (a folder, a file, or the bundled set's name).
    pub source: String,
    /// sha256 of its weights file.
    pub weights_sha256: String,
    /// Its training spans (empty for a TorchScript module, which records none).
    #[serde(skip)]
    pub train: Vec<DataSpan>,
    /// Its validation spans.
    #[serde(skip)]
    pub validation: Vec<DataSpan>,
}

impl Network {
    /// Whether the sequence `name` (aligned as `aligned`) is among this network's data: by
    /// checksum of a span, or by name (a span of another crop of the same recording still saw
    /// part of it). Training wins over validation.
    pub fn in_sample(&self, name: &str, aligned: &Aligned) -> Option<InSample> {
        let saw = |spans: &[DataSpan]| spans.iter().any(|s| s.sequence == name || s.matches(aligned));
        if saw(&self.train) {
            Some(InSample::Train)
        } else if saw(&self.validation) {
            Some(InSample::Validation)
        } else {
            None
        }
    }
}

/// Whether NN of each sensor was computed on data its network saw (`null`: out of sample, or
/// no NN).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NnInSample {
    pub gyro: Option<InSample>,
    pub acc: Option<InSample>,
}

impl NnInSample {
    /// Whether either sensor's NN is in-sample.
    pub fn any(&self) -> bool {
        self.gyro.is_some() || self.acc.is_some()
    }
    /// E.g. `gyro: train, acc: validation`.
    pub fn describe(&self) -> String {
        [("gyro", self.gyro), ("acc", self.acc)]
            .iter()
            .filter_map(|(k, v)| v.map(|v| format!("{k}: {}", v.key())))
            .collect::<Vec<_>>()
            .join(", ")
    }
    /// Of each sensor's network in `networks`.
    pub fn of(networks: &BTreeMap<Sensor, Network>, name: &str, aligned: &Aligned) -> NnInSample {
        let get = |s: Sensor| networks.get(&s).and_then(|n| n.in_sample(name, aligned));
        NnInSample { gyro: get(Sensor::Gyro), acc: get(Sensor::Acc) }
    }
}

/// The bundled network sets, each made for one IMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BundledSet {
    /// `assets/calib/`: EuRoC's ADIS16448.
    Euroc,
    /// `assets/calib/synthetic/`: the simulated unit of the synthetic flights.
    Synthetic,
}

/// The one rule, for the command line and the app alike, of which bundled networks fill NN by
/// default: a calibrator learns one unit, so the EuRoC networks calibrate only recordings whose
/// `imu0/sensor.yaml` names EuRoC's ADIS16448, the synthetic networks only synthetic flights;
/// anything else gets no NN, and the error says why.
pub fn bundled_set_for(seq: &crate::Sequence) -> Result<BundledSet, String> {
    use crate::dataset::synthetic::SIMULATED_IMU;
    match seq.imu_model.as_deref() {
        _ if seq.synthetic.is_some() => Ok(BundledSet::Synthetic),
        Some(SIMULATED_IMU) => Ok(BundledSet::Synthetic),
        Some(m) if m.contains("ADIS16448") => Ok(BundledSet::Euroc),
        Some(m) => Err(format!(
            "imu0/sensor.yaml names {m:?}, not EuRoC's ADIS16448 that the bundled networks learnt: load networks trained on this IMU (--calib DIR)"
        )),
        None => Err("no imu0/sensor.yaml names the IMU, and the bundled networks learnt EuRoC's ADIS16448 only: \
             load networks for this IMU, or apply them anyway with --calib DIR"
            .to_string()),
    }
}
