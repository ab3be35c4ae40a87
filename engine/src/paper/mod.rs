//! The seed paper beside a run: Liu et al. (2022)'s Tables 3–6 and quantitative claims, kept as
//! data with their source (`assets/paper/liu2022.json`, built in), set beside a [`Report`].
//! Pure: a report in, comparison tables and claim results out, rendered to Markdown and LaTeX.
//!
//! Every claim carries machine-checkable criteria; [`Criterion::describe`] says in words how each
//! is read, and [`Criterion::check`] computes its figure from the run's [`Evaluation`] fields only.

mod anchors;
mod criteria;
mod read;
mod reproduction;

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::report::{in_sample_note, seq_name, Cell, Evaluation, Report, Table};
use crate::signals::{Sensor, Variant};

pub use crate::report::latex::{latex_escape, latex_unicode};
pub use anchors::{AnchorRow, Anchors};
pub use criteria::{check_claim, ClaimResult, Outcome, PartResult};
use read::{has_imu, num, per_sensor, variant_label};
pub use reproduction::{network_against_static, Reproduction};

/// The paper's numbers and claims, as transcribed (`assets/paper/liu2022.json`).
pub const LIU2022_JSON: &str = include_str!("../../../assets/paper/liu2022.json");
/// Published calibrators on EuRoC, with their sources (`assets/paper/anchors.json`).
pub const ANCHORS_JSON: &str = include_str!("../../../assets/paper/anchors.json");

/// Where the numbers come from.
#[derive(Debug, Clone, Deserialize)]
pub struct Source {
    pub citation: String,
    pub transcribed: String,
}

/// One way of reading Tables 3 and 4's row numbers as sequence names.
#[derive(Debug, Clone, Deserialize)]
pub struct RowReading {
    pub id: String,
    pub label: String,
    /// Row number (as a string, `"1"`…`"5"`) to sequence name.
    pub rows: BTreeMap<String, String>,
}

/// One row of Table 3 or 4: `[mean, variance]` per variant, as printed (mean in PGT − X).
#[derive(Debug, Clone, Deserialize)]
pub struct SignalRow {
    pub row: u32,
    pub axis: String,
    pub raw: [f64; 2],
    pub nn: [f64; 2],
    pub pb: [f64; 2],
}

impl SignalRow {
    fn of(&self, v: Variant) -> Option<[f64; 2]> {
        by_variant(v, self.raw, self.nn, self.pb)
    }
}

/// The paper's value of `v` among its RAW, NN and PB columns (it prints no PGT column).
fn by_variant<T>(v: Variant, raw: T, nn: T, pb: T) -> Option<T> {
    match v {
        Variant::Raw => Some(raw),
        Variant::Nn => Some(nn),
        Variant::Pb => Some(pb),
        Variant::Pgt => None,
    }
}

/// Table 3 (angular rate) or 4 (acceleration).
#[derive(Debug, Clone, Deserialize)]
pub struct SignalTable {
    pub title: String,
    /// The printed mean times this is in SI units.
    pub mean_scale: f64,
    pub mean_unit: String,
    pub var_scale: f64,
    pub var_unit: String,
    pub var_note: String,
    pub rows: Vec<SignalRow>,
}

/// RAW, NN and PB values of one row.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct Trio {
    pub raw: f64,
    pub nn: f64,
    pub pb: f64,
}

impl Trio {
    fn of(&self, v: Variant) -> Option<f64> {
        by_variant(v, self.raw, self.nn, self.pb)
    }
}

/// A row of Tables 5 and 6 (labelled by sequence name, so unambiguous).
#[derive(Debug, Clone, Deserialize)]
pub struct DriftRow {
    pub sequence: String,
    pub ave: Trio,
    pub aoe_deg: Trio,
}

/// Tables 5 (AVE) and 6 (AOE).
#[derive(Debug, Clone, Deserialize)]
pub struct DriftTable {
    pub title: String,
    pub rows: Vec<DriftRow>,
}

/// A range a factor must reach: at least `min`; at most `max` only where `max_binding` (else
/// `max` is reported, and a larger factor does not contradict a claim of a reduction).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Range {
    pub min: f64,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub max_binding: bool,
}

impl Range {
    fn holds(&self, x: f64) -> bool {
        x >= self.min && !(self.max_binding && self.max.is_some_and(|m| x > m))
    }
    fn words(&self) -> String {
        match (self.max, self.max_binding) {
            (Some(max), true) => format!("between {}× and {}×", num(self.min), num(max)),
            (Some(max), false) => {
                format!("at least {}× (the stated {}–{}×: a larger factor does not contradict it)", num(self.min), num(self.min), num(max))
            }
            (None, _) => format!("at least {}×", num(self.min)),
        }
    }
    /// `, above the stated range` where a non-binding maximum is exceeded.
    fn remark(&self, x: f64) -> &'static str {
        match self.max {
            Some(m) if x > m && !self.max_binding => " (above the stated range)",
            _ => "",
        }
    }
}

/// On how many of the sequences a per-sequence test must hold.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quorum {
    /// All of them.
    #[default]
    Every,
    /// More than half.
    Most,
}

impl Quorum {
    fn holds(self, passed: usize, of: usize) -> bool {
        match self {
            Quorum::Every => passed == of,
            Quorum::Most => 2 * passed > of,
        }
    }
    fn words(self) -> &'static str {
        match self {
            Quorum::Every => "on every sequence",
            Quorum::Most => "on more than half of the sequences",
        }
    }
}

/// An `(acceleration, angular rate)` combination.
pub type Combo = [Variant; 2];

/// A machine-checkable reading of (part of) a claim.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Criterion {
    /// `|mean(X − PGT)| < (1 − fraction)·|mean(RAW − PGT)|` on each axis of every sequence.
    BiasRemoved { sensor: Sensor, variant: Variant, fraction: f64 },
    /// `var(X − PGT) / var(RAW − PGT)` within `[1/(1 + tolerance), 1 + tolerance]` on each axis.
    VarianceKept { sensor: Sensor, variant: Variant, tolerance: f64 },
    /// `‖mean(RAW − PGT)‖ / ‖mean(X − PGT)‖` (over the axes) in `range` on `quorum` sequences.
    BiasFactor {
        sensor: Sensor,
        variant: Variant,
        range: Range,
        #[serde(default)]
        quorum: Quorum,
    },
    /// `Σ var(RAW − PGT) / Σ var(X − PGT)` (over the axes) in `range` on `quorum` sequences.
    NoiseFactor {
        sensor: Sensor,
        variant: Variant,
        range: Range,
        #[serde(default)]
        quorum: Quorum,
    },
    /// `AVE(RAW) / AVE(X)` in `range` on every sequence but `except`.
    AveFactor {
        variant: Variant,
        range: Range,
        #[serde(default)]
        except: Vec<String>,
    },
    /// `AVE(X) < max_m_s` on every sequence.
    AveBelow { variant: Variant, max_m_s: f64 },
    /// `ROE(window_s)` of each variant within a factor `factor` of `value_deg`.
    RoeAbout { variants: Vec<Variant>, window_s: u32, value_deg: f64, factor: f64 },
    /// Slope of RVE against window (least squares) of RAW over that of each variant, in `range`.
    RveGrowthFactor { variants: Vec<Variant>, range: Range },
    /// `ATE(c/gyro) ≥ (1 − tolerance)·ATE(baseline_acc/gyro)` for each candidate acceleration.
    AteNotLowered { gyro: Variant, baseline_acc: Variant, candidates: Vec<Variant>, tolerance: f64 },
    /// `ATE(baseline_acc/gyro) / ATE(candidate_acc/gyro)` in `range`.
    AteFactor { gyro: Variant, baseline_acc: Variant, candidate_acc: Variant, range: Range },
    /// `RTE(baseline) / RTE(candidate)` in `range` at every window, for each candidate.
    RteFactor { baseline: Combo, candidates: Vec<Combo>, range: Range },
    /// `RTE(combo, window_s)` at least `min_m` and/or at most `max_m`.
    RteBound {
        combo: Combo,
        window_s: u32,
        #[serde(default)]
        min_m: Option<f64>,
        #[serde(default)]
        max_m: Option<f64>,
    },
    /// The mean over windows of `RTE(numerator) / RTE(denominator)` within a factor `factor` of `value`.
    RteMeanRatio { numerator: Combo, denominator: Combo, value: f64, factor: f64 },
    /// `‖p_a(t) − p_b(t)‖ ≤ within_m` for every `t ≤ for_s`, both integrated from the start.
    PositionGap { a: Combo, b: Combo, within_m: f64, for_s: f64 },
    /// The provided bias of `sequence` on `axis` (`acc.y`) is flagged by the bias-outlier test.
    BiasOutlier { sequence: String, axis: String },
}

/// A claim of the paper with the criteria that must all hold.
#[derive(Debug, Clone, Deserialize)]
pub struct Claim {
    pub id: String,
    pub text: String,
    pub criteria: Vec<Criterion>,
    #[serde(default)]
    pub note: Option<String>,
}

/// The paper: its tables, the readings of their row labels, its claims.
#[derive(Debug, Clone, Deserialize)]
pub struct Paper {
    pub source: Source,
    pub sign: String,
    pub test_sequences: Vec<String>,
    pub row_readings: Vec<RowReading>,
    pub table3: SignalTable,
    pub table4: SignalTable,
    pub table5_6: DriftTable,
    #[serde(default)]
    pub notes: Vec<String>,
    pub claims: Vec<Claim>,
}

impl Paper {
    /// Liu et al. (2022), from the built-in asset.
    pub fn liu2022() -> Paper {
        serde_json::from_str(LIU2022_JSON).expect("assets/paper/liu2022.json is valid (a unit test parses it)")
    }

    /// The table of `sensor`.
    pub fn signal_table(&self, sensor: Sensor) -> &SignalTable {
        match sensor {
            Sensor::Gyro => &self.table3,
            Sensor::Acc => &self.table4,
        }
    }

    /// This run beside the paper.
    pub fn reproduce(&self, report: &Report) -> Reproduction {
        let (scope, scope_words) = self.claim_scope(report);
        let claims = self.claims.iter().map(|c| check_claim(c, report, &scope)).collect();
        Reproduction {
            citation: self.source.citation.clone(),
            transcribed: self.source.transcribed.clone(),
            sign: self.sign.clone(),
            readings: self.row_readings.iter().map(|r| r.label.clone()).collect(),
            notes: self.notes.clone(),
            sequences: self.sequence_status(report),
            tables: self.tables(report),
            scope: scope_words,
            claims,
            in_sample: in_sample_note(report),
            anchors: Anchors::published().table(report, &self.test_sequences),
            verdict: network_against_static(report),
        }
    }

    /// The sequences the claims are checked on: the paper's test sequences loaded with IMU, or,
    /// where there is none, every sequence with IMU (said so).
    fn claim_scope<'a>(&self, report: &'a Report) -> (Vec<&'a Evaluation>, String) {
        let with_imu: Vec<&Evaluation> = report.sequences.iter().filter(|e| has_imu(e)).collect();
        let tests: Vec<&Evaluation> = with_imu.iter().copied().filter(|e| self.test_sequences.contains(&e.name)).collect();
        let names = |v: &[&Evaluation]| v.iter().map(|e| e.name.as_str()).collect::<Vec<_>>().join(", ");
        if !tests.is_empty() {
            let words = format!(
                "the paper's test sequences loaded with IMU data: {} ({} of {})",
                names(&tests),
                tests.len(),
                self.test_sequences.len()
            );
            (tests, words)
        } else if !with_imu.is_empty() {
            let words = format!(
                "no test sequence of the paper is loaded with IMU data, so every sequence with IMU data: {} (not the paper's data)",
                names(&with_imu)
            );
            (with_imu, words)
        } else {
            (Vec::new(), "no sequence with IMU data".to_string())
        }
    }

    fn sequence_status(&self, report: &Report) -> Vec<SequenceStatus> {
        self.test_sequences
            .iter()
            .map(|name| {
                let e = report.sequences.iter().find(|e| &e.name == name);
                let (loaded, compared, missing) = match e {
                    None => (false, String::new(), "not loaded in this run: nothing compared".to_string()),
                    Some(e) if !has_imu(e) => {
                        let why = e.unavailable.clone().unwrap_or_else(|| "no IMU data".into());
                        let biases = if e.biases.acc_mean.is_some() {
                            "its provided biases enter the bias-outlier test (claim bias_outliers)"
                        } else {
                            "its ground truth has poses only, so no provided biases either"
                        };
                        (
                            true,
                            "ground truth only".to_string(),
                            format!("Tables 3–6 and every claim on signals, drift or position need the IMU ({why}); {biases}"),
                        )
                    }
                    Some(e) => {
                        let mut missing = Vec::new();
                        for sensor in Sensor::ALL {
                            let stats = per_sensor(e, sensor);
                            for v in Variant::MEASURED {
                                if stats.get(v).is_none() {
                                    let why = stats.missing.get(&v).map_or("absent", String::as_str);
                                    missing.push(format!("{} {}: {why}", sensor.key(), v.label()));
                                }
                            }
                        }
                        if e.nn_in_sample.any() {
                            missing.push(format!("NN is in-sample ({}): shown, not a held-out result", e.nn_in_sample.describe()));
                        }
                        let rows: Vec<String> = self
                            .row_readings
                            .iter()
                            .filter_map(|r| r.rows.iter().find(|(_, s)| *s == name).map(|(row, _)| format!("row {row} ({})", r.id)))
                            .collect();
                        (true, format!("Tables 3–4 ({}), Tables 5–6", rows.join(", ")), missing.join("; "))
                    }
                };
                SequenceStatus { name: name.clone(), loaded, compared, not_compared: missing }
            })
            .collect()
    }

    /// Tables 3 and 4 beside this run's X − PGT (both row readings where they differ), then
    /// Tables 5 and 6 beside this run's AVE and AOE.
    fn tables(&self, report: &Report) -> Vec<Table> {
        let mut out = Vec::new();
        let loaded: Vec<&Evaluation> = report.sequences.iter().filter(|e| has_imu(e) && self.test_sequences.contains(&e.name)).collect();
        for sensor in Sensor::ALL {
            let t = self.signal_table(sensor);
            let (mu, vu) = (&t.mean_unit, &t.var_unit);
            let mut rows = Vec::new();
            for e in &loaded {
                let stats = per_sensor(e, sensor);
                for (row, reading) in self.readings_of(&e.name) {
                    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                        let Some(printed) = t.rows.iter().find(|r| r.row == row && r.axis == *name) else { continue };
                        for v in Variant::MEASURED {
                            let [pm, pv] = printed.of(v).unwrap_or([f64::NAN; 2]);
                            let run = stats.get(v);
                            rows.push(vec![
                                Cell::Text(seq_name(e)),
                                Cell::Text(reading.clone()),
                                Cell::Text(name.to_string()),
                                Cell::Text(variant_label(e, sensor, v)),
                                Cell::Number(Some(pm)),
                                Cell::Number(Some(-pm)),
                                Cell::Number(run.map(|s| s.mean[axis] / t.mean_scale)),
                                Cell::Number(Some(pv)),
                                Cell::Number(run.map(|s| s.var[axis] / t.var_scale)),
                            ]);
                        }
                    }
                }
            }
            out.push(Table {
                name: format!("paper_{}", if sensor == Sensor::Gyro { "table3" } else { "table4" }),
                title: format!("{} beside this run", t.title),
                caption: format!(
                    "Means in {mu}, variances in {vu} ({}). The paper prints PGT − X under an X − PGT header: the column \"paper as X − PGT\" flips its sign to compare with this run's X − PGT. Row labels: {}. — : absent in this run",
                    t.var_note,
                    self.row_readings.iter().map(|r| format!("{}: {}", r.id, r.label)).collect::<Vec<_>>().join("; ")
                ),
                header: vec![
                    "sequence".into(),
                    "paper row (reading)".into(),
                    "axis".into(),
                    "variant".into(),
                    format!("paper printed PGT − X [{mu}]"),
                    format!("paper as X − PGT [{mu}]"),
                    format!("this run X − PGT [{mu}]"),
                    format!("paper var [{vu}]"),
                    format!("this run var [{vu}]"),
                ],
                rows,
            });
        }
        let mut rows = Vec::new();
        for e in &loaded {
            let Some(paper) = self.table5_6.rows.iter().find(|r| r.sequence == e.name) else { continue };
            for v in Variant::MEASURED {
                let (pa, po) = (paper.ave.of(v), paper.aoe_deg.of(v));
                let (ra, ro) = (e.velocity.ave.get(v).copied(), e.orientation.aoe_deg.get(v).copied());
                let ratio = |r: Option<f64>, p: Option<f64>| r.zip(p).map(|(r, p)| r / p);
                rows.push(vec![
                    Cell::Text(seq_name(e)),
                    Cell::Text(variant_label(e, Sensor::Acc, v)),
                    Cell::Number(pa),
                    Cell::Number(ra),
                    Cell::Number(ratio(ra, pa)),
                    Cell::Number(po),
                    Cell::Number(ro),
                    Cell::Number(ratio(ro, po)),
                ]);
            }
        }
        out.push(Table {
            name: "paper_table5_6".into(),
            title: format!("{} beside this run", self.table5_6.title),
            caption: "AVE in m/s (velocity from each acceleration variant with ground-truth orientation), AOE in degrees; ratio = this run / paper. Labelled by sequence name in the paper, so no row-label ambiguity. — : absent in this run".into(),
            header: ["sequence", "variant", "paper AVE [m/s]", "this run AVE [m/s]", "ratio", "paper AOE [°]", "this run AOE [°]", "ratio"]
                .map(String::from)
                .to_vec(),
            rows,
        });
        // The footnote names only the sequences these tables show.
        let marked: Vec<String> =
            loaded.iter().filter(|e| e.nn_in_sample.any()).map(|e| format!("{} ({})", e.name, e.nn_in_sample.describe())).collect();
        if !marked.is_empty() {
            for t in &mut out {
                t.caption = format!(
                    "{} {} NN is in-sample, computed on data the network was trained or validated on, so not a held-out result: {}.",
                    t.caption,
                    crate::report::IN_SAMPLE_MARK,
                    marked.join("; ")
                );
            }
        }
        out
    }

    /// The rows of Tables 3–4 that `name` may be, with the readings' words: one row where both
    /// readings agree, each reading's row where they differ.
    pub fn readings_of(&self, name: &str) -> Vec<(u32, String)> {
        let mut by_row: BTreeMap<u32, Vec<&RowReading>> = BTreeMap::new();
        for r in &self.row_readings {
            if let Some((row, _)) = r.rows.iter().find(|(_, s)| *s == name) {
                if let Ok(row) = row.parse::<u32>() {
                    by_row.entry(row).or_default().push(r);
                }
            }
        }
        let first = self.row_readings.first().map(|r| r.id.as_str());
        by_row
            .into_iter()
            .map(|(row, readings)| {
                let words = if readings.len() == self.row_readings.len() {
                    format!("row {row} (all readings)")
                } else {
                    let ids: Vec<&str> = readings.iter().map(|r| r.id.as_str()).collect();
                    let assumed = if ids.first().copied() == first { ", assumed" } else { "" };
                    format!("row {row} ({}{assumed})", ids.join(", "))
                };
                (row, words)
            })
            .collect()
    }
}

/// What could be compared for one of the paper's sequences.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceStatus {
    pub name: String,
    pub loaded: bool,
    /// What was compared (empty: nothing).
    pub compared: String,
    /// What could not be compared, and why (empty: nothing missing).
    pub not_compared: String,
}
