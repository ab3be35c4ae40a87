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

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::dataset::Sequence;
use crate::error::{Error, Result};
use crate::outliers::{self, Adjustment, BiasSource, OutlierRule, MIN_SEQUENCES};
use crate::provenance::NnInSample;
use crate::report::{BiasReport, Cell, Evaluation, Table};
use crate::signals::Sensor;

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

/// Which families [`merge`] tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Grouping {
    /// Every recording against all others.
    #[default]
    Fleet,
    /// Each unit's mean against the other units'.
    ByUnit,
    /// Each unit's recordings against each other, one family per unit.
    WithinUnit,
}

impl Grouping {
    /// The rule's words for what is tested against what.
    fn describe(self) -> &'static str {
        match self {
            Grouping::Fleet => "Families: one, every recording against all the others (valid when recordings are independent draws; recordings of one unit that share its bias are not).",
            Grouping::ByUnit => "Families: one, each unit's value (the unweighted mean of its recordings' means) against the other units' (valid when units are independent draws, whatever their recordings share).",
            Grouping::WithinUnit => "Families: one per unit, each recording against the unit's other recordings; the adjustment spans every cell of every unit together, so the rate holds for the whole fleet.",
        }
    }
}

/// What [`merge`] tests, and how.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MergeRule {
    pub alpha: f64,
    pub source: BiasSource,
    pub adjust: Adjustment,
    pub grouping: Grouping,
}

impl Default for MergeRule {
    fn default() -> Self {
        MergeRule { alpha: outliers::DEFAULT_ALPHA, source: BiasSource::Provided, adjust: Adjustment::Holm, grouping: Grouping::Fleet }
    }
}

impl MergeRule {
    /// The rule in words: the outlier test's, the adjustment's and the families'.
    pub fn describe(&self) -> String {
        let rule = OutlierRule { alpha: self.alpha, source: self.source };
        format!("{} {}", rule.describe_adjusted(self.adjust), self.grouping.describe())
    }
}

/// One tested entry: a recording, or a unit with `--by unit`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetEntry {
    /// The recording's name, or the unit's.
    pub name: String,
    /// The unit's key ([`Unit::key`]), where known.
    pub unit: Option<String>,
    /// The summary file it came from (each of its recordings' with `--by unit`).
    pub summaries: Vec<String>,
    /// Where its raw data were loaded from.
    pub sources: Vec<String>,
    /// With `--by unit`: the recordings averaged.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub recordings: Vec<String>,
    /// `eval`'s shape: the mean provided biases, and the test of the examined bias.
    pub biases: BiasReport,
    /// The examined value of each axis, `null` where absent.
    pub examined: BTreeMap<String, Option<f64>>,
    /// NN's in-sample marks (the union over recordings with `--by unit`).
    pub nn_in_sample: NnInSample,
}

/// The merged test of a fleet: `eval`'s JSON shape where they share fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fleet {
    pub sequences: Vec<FleetEntry>,
    /// How bias outliers were flagged, in words.
    pub bias_outlier_rule: String,
    /// The same, as parameters.
    pub outlier_rule: MergeRule,
    /// Why nothing could be tested, when so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_outliers_untested: Option<String>,
    /// Recordings merged (more than entries with `--by unit`).
    pub recordings: usize,
    /// Versions of driftlab that wrote the summaries.
    pub driftlab_versions: Vec<String>,
}

/// The refusal of recording `name` of file `path`, the same recording (equal checksums) as
/// `other_name` of `other_path`: merging it twice would weigh it twice.
pub fn duplicate(path: &str, name: &str, other_path: &str, other_name: &str) -> Error {
    Error::File {
        path: path.to_string(),
        reason: format!(
            "{name} is the same recording as {other_name} of {other_path} (equal checksums of its samples): merging it twice would weigh it twice"
        ),
    }
}

/// Merges summaries (`(path, summary)`) and tests them by `rule`. Refuses the same recording
/// twice (equal checksums), naming both files, and with a grouping by unit, a recording whose
/// unit is unknown.
pub fn merge(summaries: &[(String, SummaryFile)], rule: &MergeRule) -> Result<Fleet> {
    if !(rule.alpha > 0.0 && rule.alpha < 1.0) {
        return Err(Error::File { path: "merge".into(), reason: format!("α = {} is not a probability between 0 and 1", rule.alpha) });
    }
    let recordings: Vec<(&str, &SequenceSummary)> =
        summaries.iter().flat_map(|(path, file)| file.sequences.iter().map(move |s| (path.as_str(), s))).collect();
    let mut seen: std::collections::HashMap<&Checksums, (&str, &str)> = std::collections::HashMap::new();
    for &(path, s) in &recordings {
        if let Some((other_path, other_name)) = seen.insert(&s.checksums, (path, &s.name)) {
            return Err(duplicate(path, &s.name, other_path, other_name));
        }
    }
    let unit_of = |path: &str, s: &SequenceSummary| -> Result<String> {
        s.unit.key().ok_or_else(|| Error::File {
            path: path.to_string(),
            reason: format!("{}: no unit (no --unit label, no serial): testing by unit needs every recording's unit", s.name),
        })
    };
    let mut entries: Vec<FleetEntry> = Vec::new();
    let mut values: Vec<[Option<f64>; 6]> = Vec::new();
    let mut families: Vec<Vec<usize>> = Vec::new();
    let entry = |name: String, unit: Option<String>, members: &[(&str, &SequenceSummary)]| {
        let mean_of = |f: &dyn Fn(&SequenceSummary) -> Option<[f64; 3]>| {
            let got: Vec<[f64; 3]> = members.iter().filter_map(|(_, s)| f(s)).collect();
            (!got.is_empty()).then(|| std::array::from_fn(|k| got.iter().map(|v| v[k]).sum::<f64>() / got.len() as f64))
        };
        let value: [Option<f64>; 6] = std::array::from_fn(|k| {
            let got: Vec<f64> = members.iter().filter_map(|(_, s)| s.values(rule.source)[k]).collect();
            (!got.is_empty()).then(|| got.iter().sum::<f64>() / got.len() as f64)
        });
        let first = |a: Option<crate::provenance::InSample>, b| a.or(b);
        let fleet_entry = FleetEntry {
            name,
            unit,
            summaries: dedup(members.iter().map(|(p, _)| p.to_string())),
            sources: members.iter().map(|(_, s)| s.source.clone()).collect(),
            recordings: if members.len() > 1 || rule.grouping == Grouping::ByUnit {
                members.iter().map(|(_, s)| s.name.clone()).collect()
            } else {
                Vec::new()
            },
            biases: BiasReport {
                gyro_mean: mean_of(&|s| s.biases.provided.gyro.map(|a| a.mean)),
                acc_mean: mean_of(&|s| s.biases.provided.acc.map(|a| a.mean)),
                ..BiasReport::default()
            },
            examined: outliers::AXIS_KEYS.iter().zip(value).map(|(k, v)| (k.to_string(), v)).collect(),
            nn_in_sample: members.iter().fold(NnInSample::default(), |acc, (_, s)| NnInSample {
                gyro: first(acc.gyro, s.nn_in_sample.gyro),
                acc: first(acc.acc, s.nn_in_sample.acc),
            }),
        };
        (fleet_entry, value)
    };
    match rule.grouping {
        Grouping::Fleet => {
            for &r in &recordings {
                let (e, v) = entry(r.1.name.clone(), r.1.unit.key(), &[r]);
                entries.push(e);
                values.push(v);
            }
            families.push((0..entries.len()).collect());
        }
        Grouping::ByUnit | Grouping::WithinUnit => {
            let mut units: BTreeMap<String, Vec<(&str, &SequenceSummary)>> = BTreeMap::new();
            for &(path, s) in &recordings {
                units.entry(unit_of(path, s)?).or_default().push((path, s));
            }
            if rule.grouping == Grouping::ByUnit {
                for (unit, members) in &units {
                    let (e, v) = entry(unit.clone(), Some(unit.clone()), members);
                    entries.push(e);
                    values.push(v);
                }
                families.push((0..entries.len()).collect());
            } else {
                for (unit, members) in &units {
                    let mut family = Vec::new();
                    for &r in members {
                        let (e, v) = entry(r.1.name.clone(), Some(unit.clone()), &[r]);
                        family.push(entries.len());
                        entries.push(e);
                        values.push(v);
                    }
                    families.push(family);
                }
            }
        }
    }
    let (flags, most) = outliers::flag_entries(&values, &families, rule.alpha, rule.adjust);
    for (e, f) in entries.iter_mut().zip(flags) {
        e.biases.set_flags(f);
    }
    let what = match rule.grouping {
        Grouping::Fleet => "recordings",
        Grouping::ByUnit => "units",
        Grouping::WithinUnit => "recordings of any one unit",
    };
    Ok(Fleet {
        sequences: entries,
        bias_outlier_rule: rule.describe(),
        outlier_rule: *rule,
        bias_outliers_untested: (most < MIN_SEQUENCES).then(|| {
            format!("nothing tested: at most {most} {what} with a {}; the test needs at least {MIN_SEQUENCES}", rule.source.label())
        }),
        recordings: recordings.len(),
        driftlab_versions: dedup(summaries.iter().map(|(_, f)| f.driftlab_version.clone())),
    })
}

fn dedup(items: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

impl Fleet {
    /// The table of the fleet: every entry's examined values and its flags.
    pub fn table(&self) -> Table {
        let rule = &self.outlier_rule;
        let mut header = vec!["entry".to_string(), "unit".to_string()];
        header.extend(outliers::AXIS_KEYS.iter().enumerate().map(|(k, a)| format!("{a} [{}]", Sensor::ALL[k / 3].unit())));
        header.push("outlier axes (adjusted p)".into());
        Table {
            name: "fleet_biases".into(),
            title: format!("Bias outliers of the fleet: {} ({} recordings)", rule.source.label(), self.recordings),
            caption: format!(
                "{} {}Flagged axes are listed with their adjusted p-values.",
                self.bias_outlier_rule,
                self.bias_outliers_untested.as_deref().map(|w| format!("({w}) ")).unwrap_or_default()
            ),
            header,
            rows: self
                .sequences
                .iter()
                .map(|e| {
                    let mut row = vec![Cell::Text(e.name.clone()), Cell::Text(e.unit.clone().unwrap_or_else(|| "—".into()))];
                    row.extend(outliers::AXIS_KEYS.iter().map(|k| Cell::Number(e.examined.get(*k).copied().flatten())));
                    row.push(Cell::Text(
                        e.biases.outlier_axes.iter().map(|(k, p)| format!("{k} (p {p:.2e})")).collect::<Vec<_>>().join(" "),
                    ));
                    row
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn recording(name: &str, unit: &str, gyro: [f64; 3], acc: [f64; 3]) -> SequenceSummary {
        let means = |g: [f64; 3], a: [f64; 3]| SensorMeans {
            gyro: Some(AxisMeans { mean: g, samples: 1000 }),
            acc: Some(AxisMeans { mean: a, samples: 1000 }),
        };
        SequenceSummary {
            name: name.into(),
            source: format!("recordings/{name}"),
            unit: Unit { label: Some(unit.into()), model: None, serial: None },
            start_time_ns: 0,
            duration_s: 60.0,
            imu_samples: 12_000,
            unavailable: None,
            biases: SummaryBiases { provided: means(gyro, acc), raw_error: means(gyro, acc), nn_error: SensorMeans::default() },
            nn_in_sample: NnInSample::default(),
            checksums: Checksums { imu_sha256: Some(format!("imu-{name}")), ground_truth_sha256: format!("gt-{name}") },
        }
    }

    fn file(sequences: Vec<SequenceSummary>) -> SummaryFile {
        SummaryFile {
            schema: SCHEMA,
            driftlab_version: env!("CARGO_PKG_VERSION").into(),
            statistic: STATISTIC.into(),
            checksum: CHECKSUM.into(),
            sequences,
        }
    }

    /// EuRoC-like spreads of the per-unit bias (gyro rad/s, acc m/s²), and the per-recording part.
    const UNIT_SD: [f64; 2] = [2.0e-3, 4.0e-2];
    const RECORDING_SD: [f64; 2] = [3.0e-4, 6.0e-3];

    /// A fleet of `units` × `per_unit` recordings: unit bias ~ N(0, UNIT_SD), plus a per-recording
    /// part ~ N(0, RECORDING_SD), on each axis; `offset(i)` is added to recording i's gyro axes.
    fn fleet(
        rng: &mut rand_chacha::ChaCha8Rng,
        units: usize,
        per_unit: usize,
        offset: &dyn Fn(usize) -> f64,
    ) -> Vec<(String, SummaryFile)> {
        let normal = |sd: f64| Normal::new(0.0, sd).expect("sd");
        let mut out = Vec::new();
        for u in 0..units {
            let unit: [f64; 6] = std::array::from_fn(|k| normal(UNIT_SD[k / 3]).sample(rng));
            for r in 0..per_unit {
                let i = u * per_unit + r;
                let v: [f64; 6] =
                    std::array::from_fn(|k| unit[k] + normal(RECORDING_SD[k / 3]).sample(rng) + if k < 3 { offset(i) } else { 0.0 });
                let name = format!("u{u:02}_r{r:02}");
                out.push((
                    format!("out/{name}.json"),
                    file(vec![recording(&name, &format!("unit{u:02}"), [v[0], v[1], v[2]], [v[3], v[4], v[5]])]),
                ));
            }
        }
        out
    }

    fn flagged(f: &Fleet) -> Vec<&str> {
        f.sequences.iter().filter(|e| e.biases.outlier).map(|e| e.name.as_str()).collect()
    }

    /// Under the null (no outlier), the fraction of fleets flagging anything, by the groupings
    /// whose null the simulation satisfies: `--by unit` (unit means are independent normal
    /// draws) and `--within-unit` (a unit's recordings are independent draws around its bias).
    /// Recordings against the fleet is measured, not asserted: recordings of one unit share its
    /// bias, so they are not the independent draws its null assumes.
    #[test]
    fn false_flag_rate_under_the_null() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
        let reps = 300;
        for alpha in [0.05, 0.2] {
            let mut any = BTreeMap::<String, usize>::new();
            for _ in 0..reps {
                let summaries = fleet(&mut rng, 50, 10, &|_| 0.0);
                for grouping in [Grouping::ByUnit, Grouping::WithinUnit, Grouping::Fleet] {
                    for adjust in [Adjustment::Holm, Adjustment::BenjaminiHochberg] {
                        let rule = MergeRule { alpha, grouping, adjust, ..MergeRule::default() };
                        let f = merge(&summaries, &rule).expect("merges");
                        *any.entry(format!("{grouping:?} {}", adjust.key())).or_default() += usize::from(!flagged(&f).is_empty());
                    }
                }
            }
            let se = (alpha * (1.0 - alpha) / reps as f64).sqrt();
            for (key, &count) in &any {
                let rate = count as f64 / reps as f64;
                eprintln!(
                    "α = {alpha}, {key}: {rate:.4} of {reps} null fleets (50 units × 10) flag anything (α + 3 se = {:.4})",
                    alpha + 3.0 * se
                );
                if !key.starts_with("Fleet") {
                    assert!(rate <= alpha + 3.0 * se, "{key} at α = {alpha}: false-flag rate {rate}");
                }
            }
        }
    }

    /// Five recordings whose gyro bias is offset by 5 spreads (of the fleet's recordings) on each
    /// of its three axes, tested against the fleet at α = 0.05. A repetition succeeds when at
    /// least 4 of the 5 are flagged and at most 1 other; the five inflate the spread the others
    /// predict (leave-one-out keeps the other four in), so a few repetitions find only 3.
    #[test]
    fn injected_outliers_are_found() {
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let spread = (UNIT_SD[0].powi(2) + RECORDING_SD[0].powi(2)).sqrt();
        let injected = [3, 111, 222, 333, 444];
        let names: Vec<String> = injected.iter().map(|i| format!("u{:02}_r{:02}", i / 10, i % 10)).collect();
        let reps = 100;
        for adjust in [Adjustment::Holm, Adjustment::BenjaminiHochberg] {
            let (mut found, mut others, mut success) = (0, 0, 0);
            let mut rng = rng.clone();
            for _ in 0..reps {
                let summaries = fleet(&mut rng, 50, 10, &|i| if injected.contains(&i) { 5.0 * spread } else { 0.0 });
                let f = merge(&summaries, &MergeRule { alpha: 0.05, adjust, ..MergeRule::default() }).expect("merges");
                let flags = flagged(&f);
                let hit = flags.iter().filter(|n| names.iter().any(|m| m == *n)).count();
                found += hit;
                others += flags.len() - hit;
                success += usize::from(hit >= 4 && flags.len() - hit <= 1);
            }
            eprintln!(
                "{}: 5 injected at 5 spreads, {reps} fleets of 500: {:.2} of 5 found on average, {:.2} others flagged, {success} of {reps} with ≥ 4 found and ≤ 1 other",
                adjust.key(),
                found as f64 / reps as f64,
                others as f64 / reps as f64
            );
            assert!(success as f64 >= 0.85 * reps as f64, "{}: {success} of {reps}", adjust.key());
        }
    }

    #[test]
    fn refuses_duplicates_unknown_units_and_bad_files() {
        let a = file(vec![recording("a", "u1", [0.0; 3], [0.0; 3])]);
        let mut b = file(vec![recording("b", "u1", [0.0; 3], [0.0; 3])]);
        b.sequences[0].checksums = a.sequences[0].checksums.clone();
        let err = merge(&[("x/a.json".into(), a.clone()), ("y/b.json".into(), b)], &MergeRule::default()).expect_err("duplicate");
        let msg = err.to_string();
        assert!(msg.contains("x/a.json") && msg.contains("y/b.json") && msg.contains("same recording"), "{msg}");

        let mut c = file(vec![recording("c", "u1", [0.0; 3], [0.0; 3])]);
        c.sequences[0].unit.label = None;
        let rule = MergeRule { grouping: Grouping::ByUnit, ..MergeRule::default() };
        let msg = merge(&[("c.json".into(), c)], &rule).expect_err("no unit").to_string();
        assert!(msg.contains("c.json") && msg.contains("no unit"), "{msg}");

        let json = serde_json::to_string(&a).expect("json");
        assert_eq!(SummaryFile::parse("a.json", json.as_bytes()).expect("reads"), a);
        let msg = SummaryFile::parse("t.json", &json.as_bytes()[..json.len() / 2]).expect_err("truncated").to_string();
        assert!(msg.contains("t.json") && msg.contains("truncated"), "{msg}");
        let msg = SummaryFile::parse("s.json", json.replace("\"schema\":1", "\"schema\":2").as_bytes()).expect_err("schema").to_string();
        assert!(msg.contains("s.json") && msg.contains("schema 2"), "{msg}");
        let msg = SummaryFile::parse("m.json", json.replace(",\"serial\":null", "").as_bytes()).expect_err("missing").to_string();
        assert!(msg.contains("m.json") && msg.contains("missing field `sequences[0].unit.serial`"), "{msg}");
        let msg = SummaryFile::parse("st.json", json.replace("per-axis means", "medians").as_bytes()).expect_err("statistic").to_string();
        assert!(msg.contains("st.json") && msg.contains("another statistic"), "{msg}");
    }

    /// Merging gives what [`crate::Report::flag_bias_outliers`] gives on the same values: the
    /// one test, reached by both.
    #[test]
    fn merge_equals_the_report_test() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let summaries = fleet(&mut rng, 3, 4, &|i| if i == 5 { 0.05 } else { 0.0 });
        let f = merge(&summaries, &MergeRule::default()).expect("merges");
        let values: Vec<[Option<f64>; 6]> = summaries.iter().map(|(_, s)| s.sequences[0].values(BiasSource::Provided)).collect();
        let (flags, _) = outliers::flag_entries(&values, &[(0..values.len()).collect()], 0.05, Adjustment::Holm);
        for (e, want) in f.sequences.iter().zip(&flags) {
            assert_eq!(e.biases.p_adjusted, want.p_adjusted);
        }
        assert_eq!(flagged(&f), vec!["u01_r01"]);
        assert!(f.bias_outlier_rule.contains("Holm"));
        let bh = merge(&summaries, &MergeRule { adjust: Adjustment::BenjaminiHochberg, ..MergeRule::default() }).expect("merges");
        assert!(bh.bias_outlier_rule.contains("Benjamini–Hochberg"));
        // By unit: three units, each the mean of its four recordings.
        let u = merge(&summaries, &MergeRule { grouping: Grouping::ByUnit, ..MergeRule::default() }).expect("merges");
        assert_eq!(u.sequences.len(), 3);
        assert_eq!(u.sequences[0].recordings.len(), 4);
        let w = merge(&summaries, &MergeRule { grouping: Grouping::WithinUnit, ..MergeRule::default() }).expect("merges");
        assert_eq!(w.sequences.len(), 12);
        assert!(w.bias_outlier_rule.contains("one per unit"));
    }
}
