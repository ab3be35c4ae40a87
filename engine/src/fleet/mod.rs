//! Fleets: the bias-outlier test of [`crate::outliers`] over many recordings evaluated apart.
//!
//! `driftlab eval --summary` writes a [`SummaryFile`]: per sequence, the three per-axis mean
//! biases the test may examine (with their sample counts), the unit it was recorded with, when
//! and how long, NN's in-sample marks and checksums of its samples; a few kB. [`merge`] reads
//! any number of them and runs the same test as one `eval` over all those sequences would
//! (the same values, the same leave-one-out intervals, the same adjustment over every cell), so
//! the evaluation of each recording can run as its own job anywhere.
//!
//! Three ways to form the families tested ([`Grouping`]):
//! - recordings against the fleet (the default): one family of every recording. Its null is
//!   that all recordings' biases are independent draws of one normal distribution; where units
//!   differ, recordings of one unit are not independent, so this is a screen, not a calibrated
//!   test.
//! - `--by unit`: each unit's mean (the unweighted mean of its recordings' means) against the
//!   other units': valid when units are independent draws, recordings within a unit may share
//!   a bias.
//! - `--within-unit`: each unit's recordings against each other, one family per unit; the
//!   adjustment spans every cell of every unit, so α holds for the whole fleet.

mod merge;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::dataset::Sequence;
use crate::error::{Error, Result};
use crate::outliers::BiasSource;
use crate::provenance::NnInSample;
use crate::report::Evaluation;
use crate::signals::Sensor;

pub use merge::{duplicate, merge, Fleet, FleetEntry, Grouping, MergeRule};

/// Version of the summary's layout; another is refused.
pub const SCHEMA: u32 = 1;

/// What the per-sequence values are: a summary whose statistic differs is refused, since merging
/// it would test unlike numbers against each other.
pub const STATISTIC: &str =
    "per-axis means over the sequence: provided bias over the ground truth's samples; RAW − PGT and NN − PGT over the aligned IMU intervals";

/// How [`Checksums`] are computed.
pub const CHECKSUM: &str = "sha256 of the parsed samples, little-endian: IMU: per sample timestamp_ns (i64), gyro x y z, acc x y z (f64); ground truth: per sample timestamp_ns, position x y z, orientation quaternion i j k w (f64)";

/// Largest summary read, bytes: a few kB per sequence, so this holds many thousands.
pub const MAX_SUMMARY_BYTES: u64 = 256 << 20;

/// The first field of `expected` (a summary as this driftlab writes it) that `got` lacks, as a
/// path: serde reads a missing `Option` as `None`, and a summary must never silently lose a value.
fn first_missing(expected: &serde_json::Value, got: &serde_json::Value, at: &str) -> Option<String> {
    use serde_json::Value;
    match (expected, got) {
        (Value::Object(e), Value::Object(g)) => e.iter().find_map(|(k, v)| {
            let here = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
            match g.get(k) {
                None => Some(here),
                Some(gv) => first_missing(v, gv, &here),
            }
        }),
        (Value::Array(e), Value::Array(g)) => {
            e.iter().zip(g).enumerate().find_map(|(i, (v, gv))| first_missing(v, gv, &format!("{at}[{i}]")))
        }
        _ => None,
    }
}

/// One `driftlab eval --summary` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryFile {
    /// [`SCHEMA`] when written.
    pub schema: u32,
    /// The driftlab that wrote it.
    pub driftlab_version: String,
    /// [`STATISTIC`] when written.
    pub statistic: String,
    /// [`CHECKSUM`] when written.
    pub checksum: String,
    pub sequences: Vec<SequenceSummary>,
}

/// The unit (one physical IMU) a sequence was recorded with.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Unit {
    /// `--unit`'s label.
    pub label: Option<String>,
    /// What `imu0/sensor.yaml` says the IMU is.
    pub model: Option<String>,
    /// Its serial number, where the recording gives one.
    pub serial: Option<String>,
}

impl Unit {
    /// What tells this unit from others: the label, else model and serial; `None` when neither
    /// is known (a model alone names many units).
    pub fn key(&self) -> Option<String> {
        self.label.clone().or_else(|| self.serial.as_ref().map(|s| format!("{} {s}", self.model.as_deref().unwrap_or("unit"))))
    }
}

/// A per-axis mean and the samples it is over.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisMeans {
    pub mean: [f64; 3],
    pub samples: usize,
}

/// One bias of both sensors (`null` where the sequence has none).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorMeans {
    pub gyro: Option<AxisMeans>,
    pub acc: Option<AxisMeans>,
}

impl SensorMeans {
    fn of(&self, sensor: Sensor) -> Option<AxisMeans> {
        match sensor {
            Sensor::Gyro => self.gyro,
            Sensor::Acc => self.acc,
        }
    }
}

/// The three biases the outlier test may examine, as [`crate::report::examined`] reads them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SummaryBiases {
    /// Mean provided bias (rad/s, m/s²).
    pub provided: SensorMeans,
    /// Mean RAW − PGT.
    pub raw_error: SensorMeans,
    /// Mean NN − PGT.
    pub nn_error: SensorMeans,
}

impl SummaryBiases {
    /// The bias `source` names.
    pub fn of(&self, source: BiasSource) -> &SensorMeans {
        match source {
            BiasSource::Provided => &self.provided,
            BiasSource::RawError => &self.raw_error,
            BiasSource::NnError => &self.nn_error,
        }
    }
}

/// Checksums of a sequence's samples ([`CHECKSUM`]): the same recording gives the same ones
/// whatever its container (folder, zip, bag).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Checksums {
    pub imu_sha256: Option<String>,
    pub ground_truth_sha256: String,
}

/// What the cross-sequence statistics need of one sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceSummary {
    pub name: String,
    /// Where it was loaded from (a path, for opening it again).
    pub source: String,
    pub unit: Unit,
    /// The first sample's timestamp (IMU, else ground truth), ns on the recording's clock.
    pub start_time_ns: i64,
    /// Length of the evaluated span, s.
    pub duration_s: f64,
    /// IMU samples evaluated.
    pub imu_samples: usize,
    /// Why nothing but the provided biases was computed, if so.
    pub unavailable: Option<String>,
    pub biases: SummaryBiases,
    /// Whether NN was computed on data its network trained or validated on.
    pub nn_in_sample: NnInSample,
    pub checksums: Checksums,
}

impl SequenceSummary {
    /// The summary of `e`, the evaluation of `seq`; `unit` is `--unit`'s label.
    pub fn of(seq: &Sequence, e: &Evaluation, unit: Option<&str>) -> SequenceSummary {
        let intervals = e.imu_samples.saturating_sub(1);
        let provided = |m: Option<[f64; 3]>, b: Option<&Vec<crate::Vec3>>| m.map(|mean| AxisMeans { mean, samples: b.map_or(0, Vec::len) });
        let signal = |s: Option<crate::metrics::SignalStats>| s.map(|s| AxisMeans { mean: s.mean, samples: intervals });
        let gt = seq.truth();
        let biases = |f: fn(&crate::dataset::GroundTruth) -> &Option<Vec<crate::Vec3>>| gt.and_then(|gt| f(gt).as_ref());
        SequenceSummary {
            name: e.name.clone(),
            source: e.source.clone(),
            unit: Unit { label: unit.map(str::to_string), model: seq.imu_model.clone(), serial: seq.imu_serial.clone() },
            start_time_ns: seq
                .imu
                .as_ref()
                .and_then(|i| i.timestamp_ns.first())
                .or(gt.and_then(|gt| gt.timestamp_ns.first()))
                .copied()
                .unwrap_or(0),
            duration_s: e.duration_s,
            imu_samples: e.imu_samples,
            unavailable: e.unavailable.clone(),
            biases: SummaryBiases {
                provided: SensorMeans {
                    gyro: provided(e.biases.gyro_mean, biases(|gt| &gt.gyro_bias)),
                    acc: provided(e.biases.acc_mean, biases(|gt| &gt.acc_bias)),
                },
                raw_error: SensorMeans { gyro: signal(e.signals.gyro.raw), acc: signal(e.signals.acc.raw) },
                nn_error: SensorMeans { gyro: signal(e.signals.gyro.nn), acc: signal(e.signals.acc.nn) },
            },
            nn_in_sample: e.nn_in_sample,
            checksums: checksums(seq),
        }
    }

    /// The six values `source` examines, in [`outliers::AXIS_KEYS`]' order.
    fn values(&self, source: BiasSource) -> [Option<f64>; 6] {
        let m = self.biases.of(source);
        std::array::from_fn(|k| m.of(Sensor::ALL[k / 3]).map(|a| a.mean[k % 3]))
    }
}

/// [`CHECKSUM`] of `seq`.
pub fn checksums(seq: &Sequence) -> Checksums {
    let hex = |h: Sha256| h.finalize().iter().map(|b| format!("{b:02x}")).collect::<String>();
    let imu = seq.imu.as_ref().map(|imu| {
        let mut h = Sha256::new();
        for ((t, g), a) in imu.timestamp_ns.iter().zip(&imu.gyro_rad_s).zip(&imu.acc_m_s2) {
            h.update(t.to_le_bytes());
            for x in g.iter().chain(a.iter()) {
                h.update(x.to_le_bytes());
            }
        }
        hex(h)
    });
    // An IMU-only recording's is the checksum of no states.
    let mut h = Sha256::new();
    if let Some(gt) = seq.truth() {
        for ((t, p), q) in gt.timestamp_ns.iter().zip(&gt.position_in_world).zip(&gt.world_from_imu) {
            h.update(t.to_le_bytes());
            for x in p.iter().chain(q.coords.iter()) {
                h.update(x.to_le_bytes());
            }
        }
    }
    Checksums { imu_sha256: imu, ground_truth_sha256: hex(h) }
}

impl SummaryFile {
    /// The summary of a report's sequences (`sequences[i]` evaluated as `evaluations[i]`).
    pub fn of(sequences: &[Sequence], evaluations: &[Evaluation], unit: Option<&str>) -> SummaryFile {
        SummaryFile::new(sequences.iter().zip(evaluations).map(|(s, e)| SequenceSummary::of(s, e, unit)).collect())
    }

    /// The summary file of `sequences`' summaries.
    pub fn new(sequences: Vec<SequenceSummary>) -> SummaryFile {
        SummaryFile {
            schema: SCHEMA,
            driftlab_version: env!("CARGO_PKG_VERSION").to_string(),
            statistic: STATISTIC.to_string(),
            checksum: CHECKSUM.to_string(),
            sequences,
        }
    }

    /// Reads a summary from `bytes` (`path` names it in errors): another schema or statistic,
    /// truncated JSON or a missing field is an error saying so.
    pub fn parse(path: &str, bytes: &[u8]) -> Result<SummaryFile> {
        let bad = |reason: String| Error::File { path: path.to_string(), reason };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| {
            let what = if e.is_eof() { "truncated" } else { "not JSON" };
            Error::Parse { path: path.to_string(), line: e.line(), reason: format!("{what}: not a whole driftlab summary ({e})") }
        })?;
        let Some(schema) = value.get("schema") else {
            return Err(bad("no `schema`: not a driftlab summary (write one with `driftlab eval --summary`)".into()));
        };
        if schema.as_u64() != Some(u64::from(SCHEMA)) {
            let by = value.get("driftlab_version").and_then(|v| v.as_str()).unwrap_or("an unknown version");
            return Err(bad(format!(
                "summary schema {schema} (written by driftlab {by}); this driftlab {} reads schema {SCHEMA}: write it again with this version",
                env!("CARGO_PKG_VERSION")
            )));
        }
        let file: SummaryFile = serde_json::from_value(value.clone()).map_err(|e| bad(format!("not a valid summary: {e}")))?;
        let written = serde_json::to_value(&file).map_err(|e| bad(e.to_string()))?;
        if let Some(field) = first_missing(&written, &value, "") {
            return Err(bad(format!("not a valid summary: missing field `{field}`")));
        }
        if file.statistic != STATISTIC {
            return Err(bad(format!(
                "another statistic (driftlab {}: \"{}\"); this driftlab tests \"{STATISTIC}\": merging them would compare unlike numbers",
                file.driftlab_version, file.statistic
            )));
        }
        if file.checksum != CHECKSUM {
            return Err(bad(format!("checksums computed otherwise (\"{}\"): duplicates could not be told", file.checksum)));
        }
        for s in &file.sequences {
            let finite = [BiasSource::Provided, BiasSource::RawError, BiasSource::NnError]
                .iter()
                .all(|&src| s.values(src).iter().flatten().all(|v| v.is_finite()));
            if !finite {
                return Err(bad(format!("{}: a bias that is not a finite number", s.name)));
            }
        }
        Ok(file)
    }
}
