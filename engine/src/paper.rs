//! The seed paper beside a run: Liu et al. (2022)'s Tables 3–6 and quantitative claims, kept as
//! data with their source (`assets/paper/liu2022.json`, built in), set beside a [`Report`].
//! Pure: a report in, comparison tables and claim results out, rendered to Markdown and LaTeX.
//!
//! Every claim carries machine-checkable criteria; [`Criterion::describe`] says in words how each
//! is read, and [`Criterion::check`] computes its figure from the run's [`Evaluation`] fields only.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Deserialize;

use crate::metrics::WINDOWS_S;
use crate::outliers::BiasSource;
use crate::report::{format_number, in_sample_note, seq_name, Cell, Evaluation, PerWindow, Report, Table};
use crate::signals::{Sensor, Variant};

/// The paper's numbers and claims, as transcribed (`assets/paper/liu2022.json`).
pub const LIU2022_JSON: &str = include_str!("../../assets/paper/liu2022.json");
/// Published calibrators on EuRoC, with their sources (`assets/paper/anchors.json`).
pub const ANCHORS_JSON: &str = include_str!("../../assets/paper/anchors.json");

/// Published orientation errors of calibrators (raw, a static `A·ω + b`, DIG, Debias_IMU,
/// AirIMU, the seed paper), as reference rows: trained on the paper's full split against other
/// ground truth, so beside this run, not targets for it.
#[derive(Debug, Clone, Deserialize)]
pub struct Anchors {
    pub what: String,
    pub caveat: String,
    pub metric: String,
    pub rows: Vec<AnchorRow>,
    pub sources: BTreeMap<String, String>,
}

/// One published method's AOE per sequence.
#[derive(Debug, Clone, Deserialize)]
pub struct AnchorRow {
    pub method: String,
    /// `none`, `affine` or `net`.
    pub kind: String,
    /// A key of [`Anchors::sources`].
    pub source: String,
    pub aoe_deg: BTreeMap<String, f64>,
    #[serde(default)]
    pub note: Option<String>,
}

impl Anchors {
    /// The built-in rows.
    pub fn published() -> Anchors {
        serde_json::from_str(ANCHORS_JSON).expect("assets/paper/anchors.json is valid (a unit test parses it)")
    }

    /// The published rows, then this run's RAW, NN, PB and every compared calibrator, AOE on each
    /// of `sequences` (the paper's test sequences), in-sample values marked.
    pub fn table(&self, report: &Report, sequences: &[String]) -> Table {
        let mut rows: Vec<Vec<Cell>> = self
            .rows
            .iter()
            .map(|r| {
                let mut row = vec![Cell::Text(r.method.clone()), Cell::Text(r.kind.clone()), Cell::Text(r.source.clone())];
                row.extend(sequences.iter().map(|s| Cell::Number(r.aoe_deg.get(s).copied())));
                row
            })
            .collect();
        let of = |name: &str| report.sequences.iter().find(|e| e.name == name && e.unavailable.is_none());
        for v in Variant::MEASURED {
            if sequences.iter().all(|s| of(s).and_then(|e| e.orientation.aoe_deg.get(v)).is_none()) {
                continue;
            }
            let mut row = vec![Cell::Text(format!("{} (this run)", v.label())), Cell::Text(String::new()), Cell::Text("this run".into())];
            row.extend(sequences.iter().map(|s| {
                let e = of(s);
                let value = e.and_then(|e| e.orientation.aoe_deg.get(v)).map_or("—".to_string(), |x| format_number(*x));
                let mark = e.is_some_and(|e| v == Variant::Nn && e.nn_in_sample.gyro.is_some());
                Cell::Text(if mark { format!("{value}{}", crate::report::IN_SAMPLE_MARK) } else { value })
            }));
            rows.push(row);
        }
        for info in &report.calibrators {
            let mut row = vec![
                Cell::Text(format!("{} (this run)", info.name)),
                Cell::Text(info.kind.get(&Sensor::Gyro).cloned().unwrap_or_default()),
                Cell::Text("this run".into()),
            ];
            row.extend(sequences.iter().map(|s| {
                let c = of(s).and_then(|e| e.calibrated.get(&info.name));
                let value = c.and_then(|c| c.aoe_deg.as_ref()).map_or("—".to_string(), |m| m.display());
                let mark = c.is_some_and(|c| c.in_sample.gyro.is_some());
                Cell::Text(if mark { format!("{value}{}", crate::report::IN_SAMPLE_MARK) } else { value })
            }));
            rows.push(row);
        }
        Table {
            name: "anchors".into(),
            title: "Published calibrators beside this run (AOE)".into(),
            caption: format!(
                "{}. {} Sources: {}. This run's ensembles show the median [min–max] over seeds; {}: in-sample. — : not published, or not loaded with IMU data here",
                self.metric,
                self.caveat,
                self.sources.iter().map(|(k, v)| format!("{k}: {v}")).collect::<Vec<_>>().join("; "),
                crate::report::IN_SAMPLE_MARK
            ),
            header: ["method", "kind", "source"].into_iter().map(String::from).chain(sequences.iter().map(|s| format!("{s} [°]"))).collect(),
            rows,
        }
    }
}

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

fn has_imu(e: &Evaluation) -> bool {
    e.unavailable.is_none() && e.imu_samples > 0
}

fn per_sensor(e: &Evaluation, sensor: Sensor) -> &crate::report::PerVariant<crate::metrics::SignalStats> {
    match sensor {
        Sensor::Gyro => &e.signals.gyro,
        Sensor::Acc => &e.signals.acc,
    }
}

fn variant_label(e: &Evaluation, sensor: Sensor, v: Variant) -> String {
    let in_sample = match sensor {
        Sensor::Gyro => e.nn_in_sample.gyro,
        Sensor::Acc => e.nn_in_sample.acc,
    };
    if v == Variant::Nn && in_sample.is_some() {
        format!("NN{}", crate::report::IN_SAMPLE_MARK)
    } else {
        v.label().to_string()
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

/// The result of a check.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Holds,
    Fails,
    /// Not checkable on this run, and why.
    NotCheckable(String),
}

impl Outcome {
    /// ✔, ✘ or `(not checkable)`.
    pub fn short(&self) -> &'static str {
        match self {
            Outcome::Holds => "✔",
            Outcome::Fails => "✘",
            Outcome::NotCheckable(_) => "(not checkable)",
        }
    }
    /// ✔, ✘ or "not checkable on this run: <why>".
    pub fn mark(&self) -> String {
        match self {
            Outcome::Holds => "✔".into(),
            Outcome::Fails => "✘".into(),
            Outcome::NotCheckable(why) => format!("not checkable on this run: {why}"),
        }
    }
}

/// One criterion checked.
#[derive(Debug, Clone, PartialEq)]
pub struct PartResult {
    /// How the criterion reads the claim, in words.
    pub interpretation: String,
    /// The figure measured on this run (per sequence).
    pub measured: String,
    pub outcome: Outcome,
}

/// One claim checked: holds where every part holds, fails where any part fails, else not checkable.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimResult {
    pub id: String,
    pub text: String,
    pub note: Option<String>,
    pub parts: Vec<PartResult>,
    pub outcome: Outcome,
}

/// Checks `claim` on the sequences `scope` of `report` (the bias-outlier criterion looks at all
/// of `report`'s sequences, as its test does).
pub fn check_claim(claim: &Claim, report: &Report, scope: &[&Evaluation]) -> ClaimResult {
    let parts: Vec<PartResult> = claim.criteria.iter().map(|c| c.check(report, scope)).collect();
    let outcome = if parts.iter().any(|p| p.outcome == Outcome::Fails) {
        Outcome::Fails
    } else if let Some(why) = parts.iter().find_map(|p| match &p.outcome {
        Outcome::NotCheckable(w) => Some(w.clone()),
        _ => None,
    }) {
        Outcome::NotCheckable(why)
    } else {
        Outcome::Holds
    };
    ClaimResult { id: claim.id.clone(), text: claim.text.clone(), note: claim.note.clone(), parts, outcome }
}

/// Four significant digits without trailing zeros (`0.1`, `3`, `1.278`, `2.5e-5`).
fn num(x: f64) -> String {
    if x.is_infinite() {
        return "∞".into();
    }
    let s = format_number(x);
    let (mantissa, exponent) = s.split_once('e').map_or((s.as_str(), None), |(m, e)| (m, Some(e)));
    let mantissa = if mantissa.contains('.') { mantissa.trim_end_matches('0').trim_end_matches('.') } else { mantissa };
    match exponent {
        Some(e) => format!("{mantissa}e{e}"),
        None => mantissa.to_string(),
    }
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn combo_label(c: &Combo) -> String {
    format!("{}/{}", c[0].label(), c[1].label())
}

fn vlabels(vs: &[Variant]) -> String {
    vs.iter().map(|v| v.label()).collect::<Vec<_>>().join(", ")
}

/// Whether NN of the sensors that `variants` (as acc, gyro) involve is in-sample on `e`.
fn nn_in_sample(e: &Evaluation, acc: Option<Variant>, gyro: Option<Variant>) -> bool {
    (acc == Some(Variant::Nn) && e.nn_in_sample.acc.is_some()) || (gyro == Some(Variant::Nn) && e.nn_in_sample.gyro.is_some())
}

/// Per-sequence values of a criterion: each sequence gives a value, or why it has none.
struct Gathered<T> {
    values: Vec<(String, T)>,
    skipped: Vec<String>,
}

impl<T> Gathered<T> {
    fn of(scope: &[&Evaluation], acc: Option<Variant>, gyro: Option<Variant>, f: impl Fn(&Evaluation) -> Result<T, String>) -> Self {
        let mut g = Gathered { values: Vec::new(), skipped: Vec::new() };
        for e in scope {
            if nn_in_sample(e, acc, gyro) {
                g.skipped.push(format!("{}: NN in-sample ({}), left out", e.name, e.nn_in_sample.describe()));
                continue;
            }
            match f(e) {
                Ok(v) => g.values.push((e.name.clone(), v)),
                Err(why) => g.skipped.push(format!("{}: {why}", e.name)),
            }
        }
        g
    }

    /// The outcome of a per-sequence test under `quorum`, and the measured text.
    fn judge(self, quorum: Quorum, show: impl Fn(&T) -> String, passes: impl Fn(&T) -> bool) -> (String, Outcome) {
        let mut measured: Vec<String> = self.values.iter().map(|(n, v)| format!("{n}: {}", show(v))).collect();
        measured.extend(self.skipped.iter().cloned());
        let text = if measured.is_empty() { "no sequence".to_string() } else { measured.join("; ") };
        if self.values.is_empty() {
            let why = if self.skipped.is_empty() { "no sequence with IMU data".to_string() } else { self.skipped.join("; ") };
            return (text, Outcome::NotCheckable(why));
        }
        let passed = self.values.iter().filter(|(_, v)| passes(v)).count();
        (text, if quorum.holds(passed, self.values.len()) { Outcome::Holds } else { Outcome::Fails })
    }
}

fn stats_of(e: &Evaluation, sensor: Sensor, v: Variant) -> Result<crate::metrics::SignalStats, String> {
    let s = per_sensor(e, sensor);
    s.get(v).copied().ok_or_else(|| format!("no {} {} ({})", sensor.key(), v.label(), s.missing.get(&v).map_or("absent", String::as_str)))
}

fn ave_of(e: &Evaluation, v: Variant) -> Result<f64, String> {
    let a = &e.velocity.ave;
    a.get(v).copied().ok_or_else(|| format!("no AVE of {} ({})", v.label(), a.missing.get(&v).map_or("absent", String::as_str)))
}

fn window_value(w: Option<&PerWindow>, window_s: u32) -> Option<f64> {
    w.and_then(|w| w.get(&window_s.to_string()).copied().flatten())
}

fn rte_windows<'a>(e: &'a Evaluation, c: &Combo) -> Result<&'a PerWindow, String> {
    let key = crate::report::combo_key(c[0], c[1]);
    e.position
        .rte
        .values
        .get(&key)
        .and_then(Option::as_ref)
        .ok_or_else(|| format!("no RTE of {} ({})", combo_label(c), e.position.rte.missing.get(&key).map_or("absent", String::as_str)))
}

fn ate_of(e: &Evaluation, acc: Variant, gyro: Variant) -> Result<f64, String> {
    e.position.ate_60s.get(acc, gyro).copied().ok_or_else(|| {
        let key = crate::report::combo_key(acc, gyro);
        format!("no ATE of {}/{} ({})", acc.label(), gyro.label(), e.position.ate_60s.missing.get(&key).map_or("absent", String::as_str))
    })
}

/// Least-squares slope of `y` against `x`.
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// `a / b`, infinite where `b` is zero or negative (nothing left to reduce).
fn factor(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        f64::INFINITY
    }
}

impl Criterion {
    /// How this criterion reads its claim, in words.
    pub fn describe(&self) -> String {
        match self {
            Criterion::BiasRemoved { sensor, variant, fraction } => format!(
                "removes more than {:.0} % of the bias: |mean({v} − PGT)| < {}·|mean(RAW − PGT)| on each axis of every sequence ({})",
                fraction * 100.0,
                num(1.0 - fraction),
                sensor.quantity(),
                v = variant.label()
            ),
            Criterion::VarianceKept { sensor, variant, tolerance } => format!(
                "leaves the variance as it is: var({v} − PGT) / var(RAW − PGT) within [{}, {}] on each axis of every sequence ({})",
                num(1.0 / (1.0 + tolerance)),
                num(1.0 + tolerance),
                sensor.quantity(),
                v = variant.label()
            ),
            Criterion::BiasFactor { sensor, variant, range, quorum } => format!(
                "bias reduction ‖mean(RAW − PGT)‖ / ‖mean({} − PGT)‖ (norm over the three axes, {}) {} {}",
                variant.label(),
                sensor.quantity(),
                range.words(),
                quorum.words()
            ),
            Criterion::NoiseFactor { sensor, variant, range, quorum } => format!(
                "noise reduction Σ var(RAW − PGT) / Σ var({} − PGT) (sum over the three axes, {}) {} {}",
                variant.label(),
                sensor.quantity(),
                range.words(),
                quorum.words()
            ),
            Criterion::AveFactor { variant, range, except } => format!(
                "AVE(RAW) / AVE({}) {} on every sequence{}",
                variant.label(),
                range.words(),
                if except.is_empty() { String::new() } else { format!(" except {}", except.join(", ")) }
            ),
            Criterion::AveBelow { variant, max_m_s } => format!("AVE({}) < {} m/s on every sequence", variant.label(), num(*max_m_s)),
            Criterion::RoeAbout { variants, window_s, value_deg, factor } => format!(
                "\"about {}°\": ROE over {window_s} s windows of {} within [{}°, {}°] (a factor {} either way) on every sequence",
                num(*value_deg),
                vlabels(variants),
                num(value_deg / factor),
                num(value_deg * factor),
                num(*factor)
            ),
            Criterion::RveGrowthFactor { variants, range } => format!(
                "growth rate = least-squares slope of RVE against the window length ({} s); slope(RAW) / slope(X) for X in {} {} on every sequence",
                WINDOWS_S.map(|w| w.to_string()).join(", "),
                vlabels(variants),
                range.words()
            ),
            Criterion::AteNotLowered { gyro, baseline_acc, candidates, tolerance } => format!(
                "with {g} angular rate no acceleration variant lowers ATE (first 60 s): ATE(X/{g}) ≥ {}·ATE({}/{g}) for X in {} on every sequence",
                num(1.0 - tolerance),
                baseline_acc.label(),
                vlabels(candidates),
                g = gyro.label()
            ),
            Criterion::AteFactor { gyro, baseline_acc, candidate_acc, range } => format!(
                "with {g} angular rate, ATE({b}/{g}) / ATE({c}/{g}) (first 60 s) {} on every sequence",
                range.words(),
                g = gyro.label(),
                b = baseline_acc.label(),
                c = candidate_acc.label()
            ),
            Criterion::RteFactor { baseline, candidates, range } => format!(
                "RTE({}) / RTE(X) for X in {} (acceleration/angular rate; estimate reset to the ground truth every t s) {} at every window t on every sequence",
                combo_label(baseline),
                candidates.iter().map(combo_label).collect::<Vec<_>>().join(", "),
                range.words()
            ),
            Criterion::RteBound { combo, window_s, min_m, max_m } => {
                let bound = match (min_m, max_m) {
                    (Some(lo), Some(hi)) => format!("between {} m and {} m", num(*lo), num(*hi)),
                    (Some(lo), None) => format!("≥ {} m", num(*lo)),
                    (None, Some(hi)) => format!("< {} m", num(*hi)),
                    (None, None) => "any value".into(),
                };
                format!("RTE({}) at t = {window_s} s (error accumulated per {window_s} s) {bound} on every sequence", combo_label(combo))
            }
            Criterion::RteMeanRatio { numerator, denominator, value, factor } => format!(
                "\"about {}×\": the mean over windows of RTE({}) / RTE({}) within [{}, {}] (a factor {} either way) on every sequence",
                num(*value),
                combo_label(numerator),
                combo_label(denominator),
                num(value / factor),
                num(value * factor),
                num(*factor)
            ),
            Criterion::PositionGap { a, b, within_m, for_s } => format!(
                "positions of {} and {} integrated from the ground-truth start stay within {} m of each other for every t ≤ {} s on every sequence",
                combo_label(a),
                combo_label(b),
                num(*within_m),
                num(*for_s)
            ),
            Criterion::BiasOutlier { sequence, axis } => format!(
                "{sequence}'s mean provided bias on {axis} is flagged by the bias-outlier test among the loaded sequences (leave-one-out prediction interval, Holm-adjusted p < α)"
            ),
        }
    }

    /// The criterion's figure on this run and whether it holds.
    pub fn check(&self, report: &Report, scope: &[&Evaluation]) -> PartResult {
        let (measured, outcome) = self.measure(report, scope);
        PartResult { interpretation: self.describe(), measured, outcome }
    }

    fn measure(&self, report: &Report, scope: &[&Evaluation]) -> (String, Outcome) {
        let every = Quorum::Every;
        match self {
            Criterion::BiasRemoved { sensor, variant, fraction } => {
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok([0, 1, 2].map(|k| 1.0 - x.mean[k].abs() / raw.mean[k].abs()))
                });
                g.judge(
                    every,
                    |r| format!("removed x {}, y {}, z {}", pct(r[0]), pct(r[1]), pct(r[2])),
                    |r| r.iter().all(|&f| f > *fraction),
                )
            }
            Criterion::VarianceKept { sensor, variant, tolerance } => {
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok([0, 1, 2].map(|k| x.var[k] / raw.var[k]))
                });
                let (lo, hi) = (1.0 / (1.0 + tolerance), 1.0 + tolerance);
                g.judge(
                    every,
                    |r| format!("variance ratio x {}, y {}, z {}", num(r[0]), num(r[1]), num(r[2])),
                    |r| r.iter().all(|&f| (lo..=hi).contains(&f)),
                )
            }
            Criterion::BiasFactor { sensor, variant, range, quorum } | Criterion::NoiseFactor { sensor, variant, range, quorum } => {
                let bias = matches!(self, Criterion::BiasFactor { .. });
                let g = Gathered::of(scope, sensor_acc(*sensor, *variant), sensor_gyro(*sensor, *variant), |e| {
                    let (raw, x) = (stats_of(e, *sensor, Variant::Raw)?, stats_of(e, *sensor, *variant)?);
                    Ok(if bias {
                        let norm = |m: [f64; 3]| m.iter().map(|v| v * v).sum::<f64>().sqrt();
                        factor(norm(raw.mean), norm(x.mean))
                    } else {
                        factor(raw.var.iter().sum(), x.var.iter().sum())
                    })
                });
                g.judge(*quorum, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f))
            }
            Criterion::AveFactor { variant, range, except } => {
                let kept: Vec<&Evaluation> = scope.iter().copied().filter(|e| !except.contains(&e.name)).collect();
                let ratio = |e: &Evaluation| -> Result<f64, String> { Ok(factor(ave_of(e, Variant::Raw)?, ave_of(e, *variant)?)) };
                let g = Gathered::of(&kept, Some(*variant), None, ratio);
                let (mut text, mut outcome) = g.judge(every, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f));
                let exempt: Vec<String> = scope
                    .iter()
                    .filter(|e| except.contains(&e.name))
                    .map(|e| match ratio(e) {
                        Ok(f) => format!("{} (exempted: {}×)", e.name, num(f)),
                        Err(why) => format!("{} (exempted: {why})", e.name),
                    })
                    .collect();
                if !exempt.is_empty() {
                    if kept.is_empty() {
                        text = exempt.join("; ");
                        outcome = Outcome::NotCheckable(format!(
                            "the claim exempts the outlier sequence, and no other sequence of the claim's scope is loaded with IMU data; measured on the exempted: {}",
                            exempt.join("; ")
                        ));
                    } else {
                        text = format!("{text}; {}", exempt.join("; "));
                    }
                }
                (text, outcome)
            }
            Criterion::AveBelow { variant, max_m_s } => {
                let g = Gathered::of(scope, Some(*variant), None, |e| ave_of(e, *variant));
                g.judge(every, |a| format!("AVE {} m/s", num(*a)), |a| *a < *max_m_s)
            }
            Criterion::RoeAbout { variants, window_s, value_deg, factor: f } => {
                let (lo, hi) = (value_deg / f, value_deg * f);
                let nn = variants.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, None, nn, |e| {
                    variants
                        .iter()
                        .map(|&v| {
                            let roe = &e.orientation.roe_deg;
                            window_value(roe.get(v), *window_s).map(|x| (v, x)).ok_or_else(|| {
                                format!(
                                    "no ROE of {} at {window_s} s ({})",
                                    v.label(),
                                    roe.missing.get(&v).map_or("sequence not longer than the window", String::as_str)
                                )
                            })
                        })
                        .collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| vs.iter().map(|(v, x)| format!("{} {}°", v.label(), num(*x))).collect::<Vec<_>>().join(", "),
                    |vs| vs.iter().all(|(_, x)| (lo..=hi).contains(x)),
                )
            }
            Criterion::RveGrowthFactor { variants, range } => {
                let nn = variants.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, None, |e| {
                    let slope_of = |v: Variant| -> Result<f64, String> {
                        let rve = &e.velocity.rve;
                        let w = Some(rve.get(v).ok_or_else(|| {
                            format!("no RVE of {} ({})", v.label(), rve.missing.get(&v).map_or("absent", String::as_str))
                        })?);
                        let pts: Vec<(f64, f64)> =
                            WINDOWS_S.iter().filter_map(|&t| window_value(w, t).map(|y| (f64::from(t), y))).collect();
                        slope(&pts).ok_or_else(|| format!("fewer than two RVE windows of {}", v.label()))
                    };
                    let raw = slope_of(Variant::Raw)?;
                    variants.iter().map(|&v| Ok((v, factor(raw, slope_of(v)?)))).collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| {
                        vs.iter().map(|(v, f)| format!("RAW/{} {}×{}", v.label(), num(*f), range.remark(*f))).collect::<Vec<_>>().join(", ")
                    },
                    |vs| vs.iter().all(|(_, f)| range.holds(*f)),
                )
            }
            Criterion::AteNotLowered { gyro, baseline_acc, candidates, tolerance } => {
                let nn_acc = candidates.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn_acc, Some(*gyro), |e| {
                    let base = ate_of(e, *baseline_acc, *gyro)?;
                    candidates.iter().map(|&c| Ok((c, ate_of(e, c, *gyro)? / base))).collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |vs| {
                        vs.iter()
                            .map(|(c, r)| {
                                format!("ATE({}/{g}) / ATE({}/{g}) = {}", c.label(), baseline_acc.label(), num(*r), g = gyro.label())
                            })
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                    |vs| vs.iter().all(|(_, r)| *r >= 1.0 - tolerance),
                )
            }
            Criterion::AteFactor { gyro, baseline_acc, candidate_acc, range } => {
                let g = Gathered::of(scope, Some(*candidate_acc), Some(*gyro), |e| {
                    Ok(factor(ate_of(e, *baseline_acc, *gyro)?, ate_of(e, *candidate_acc, *gyro)?))
                });
                g.judge(every, |f| format!("{}×{}", num(*f), range.remark(*f)), |f| range.holds(*f))
            }
            Criterion::RteFactor { baseline, candidates, range } => {
                let nn = candidates.iter().any(|c| c.contains(&Variant::Nn));
                let g = Gathered::of(scope, nn.then_some(Variant::Nn), nn.then_some(Variant::Nn), |e| {
                    let base = rte_windows(e, baseline)?;
                    candidates
                        .iter()
                        .map(|c| {
                            let w = rte_windows(e, c)?;
                            let f: Vec<(u32, f64)> = WINDOWS_S
                                .iter()
                                .filter_map(|&t| Some((t, factor(window_value(Some(base), t)?, window_value(Some(w), t)?))))
                                .collect();
                            if f.is_empty() {
                                Err(format!("no RTE window of {}", combo_label(c)))
                            } else {
                                Ok((*c, f))
                            }
                        })
                        .collect::<Result<Vec<_>, String>>()
                });
                g.judge(
                    every,
                    |cs| {
                        cs.iter()
                            .map(|(c, f)| {
                                let lo = f.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                                let hi = f.iter().map(|x| x.1).fold(0.0, f64::max);
                                let each = f.iter().map(|(t, x)| format!("{t} s {}×", num(*x))).collect::<Vec<_>>().join(", ");
                                format!("RAW/RAW over {}: {}–{}× ({each})", combo_label(c), num(lo), num(hi))
                            })
                            .collect::<Vec<_>>()
                            .join("; ")
                    },
                    |cs| cs.iter().all(|(_, f)| f.iter().all(|(_, x)| range.holds(*x))),
                )
            }
            Criterion::RteBound { combo, window_s, min_m, max_m } => {
                let nn = combo.contains(&Variant::Nn).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    window_value(Some(rte_windows(e, combo)?), *window_s)
                        .ok_or_else(|| format!("no RTE of {} at {window_s} s (sequence not longer than the window)", combo_label(combo)))
                });
                g.judge(
                    every,
                    |x| format!("RTE({}, {window_s} s) {} m", combo_label(combo), num(*x)),
                    |x| min_m.is_none_or(|lo| *x >= lo) && max_m.is_none_or(|hi| *x < hi),
                )
            }
            Criterion::RteMeanRatio { numerator, denominator, value, factor: f } => {
                let nn = (numerator.contains(&Variant::Nn) || denominator.contains(&Variant::Nn)).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    let (a, b) = (rte_windows(e, numerator)?, rte_windows(e, denominator)?);
                    let r: Vec<f64> =
                        WINDOWS_S.iter().filter_map(|&t| Some(factor(window_value(Some(a), t)?, window_value(Some(b), t)?))).collect();
                    if r.is_empty() {
                        Err("no RTE window".into())
                    } else {
                        Ok(r.iter().sum::<f64>() / r.len() as f64)
                    }
                });
                let (lo, hi) = (value / f, value * f);
                g.judge(every, |x| format!("mean ratio {}×", num(*x)), |x| (lo..=hi).contains(x))
            }
            Criterion::PositionGap { a, b, within_m, for_s } => {
                let nn = (a.contains(&Variant::Nn) || b.contains(&Variant::Nn)).then_some(Variant::Nn);
                let g = Gathered::of(scope, nn, nn, |e| {
                    let c = e.curves.as_ref().ok_or("the evaluation kept no time series (curves)")?;
                    let get = |k: &Combo| c.position.get(&(k[0], k[1])).ok_or_else(|| format!("no position of {}", combo_label(k)));
                    let (pa, pb) = (get(a)?, get(b)?);
                    if c.time_s.last().is_none_or(|&t| t < *for_s) {
                        return Err(format!("shorter than {} s", num(*for_s)));
                    }
                    let gap = c
                        .time_s
                        .iter()
                        .zip(pa.iter().zip(pb))
                        .take_while(|(t, _)| **t <= *for_s)
                        .map(|(_, (p, q))| (p - q).norm())
                        .fold(0.0, f64::max);
                    Ok(gap)
                });
                g.judge(every, |x| format!("largest gap in the first {} s: {} m", num(*for_s), num(*x)), |x| *x <= *within_m)
            }
            Criterion::BiasOutlier { sequence, axis } => {
                if report.outlier_rule.source != BiasSource::Provided {
                    return (
                        String::new(),
                        Outcome::NotCheckable(format!("the run tested the {}, not the provided bias", report.outlier_rule.source.label())),
                    );
                }
                let Some(e) = report.sequences.iter().find(|e| &e.name == sequence) else {
                    return (String::new(), Outcome::NotCheckable(format!("{sequence} is not loaded")));
                };
                let sensor_has = if axis.starts_with("gyro") { e.biases.gyro_mean.is_some() } else { e.biases.acc_mean.is_some() };
                if !sensor_has {
                    return (String::new(), Outcome::NotCheckable(format!("{sequence}'s ground truth has no provided bias (poses only)")));
                }
                match e.biases.tests.get(axis) {
                    Some(cell) => {
                        let text = format!(
                            "{sequence} {axis}: {} against the others' interval [{}, {}], Holm-adjusted p {} (α {})",
                            num(cell.test.value),
                            num(cell.interval[0]),
                            num(cell.interval[1]),
                            num(cell.p_adjusted),
                            num(report.outlier_rule.alpha)
                        );
                        (text, if cell.flagged { Outcome::Holds } else { Outcome::Fails })
                    }
                    None => (
                        String::new(),
                        Outcome::NotCheckable(
                            report.bias_outliers_untested.clone().unwrap_or_else(|| format!("{axis} of {sequence} was not tested")),
                        ),
                    ),
                }
            }
        }
    }
}

fn sensor_acc(sensor: Sensor, v: Variant) -> Option<Variant> {
    (sensor == Sensor::Acc).then_some(v)
}

fn sensor_gyro(sensor: Sensor, v: Variant) -> Option<Variant> {
    (sensor == Sensor::Gyro).then_some(v)
}

/// This run beside the paper: what could be compared, the tables, the claims checked.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub citation: String,
    pub transcribed: String,
    pub sign: String,
    /// The readings of Tables 3–4's row labels, in words (the first is the one assumed).
    pub readings: Vec<String>,
    pub notes: Vec<String>,
    pub sequences: Vec<SequenceStatus>,
    pub tables: Vec<Table>,
    /// Which sequences the claims were checked on, in words.
    pub scope: String,
    pub claims: Vec<ClaimResult>,
    /// The footnote on in-sample NN, if any sequence has it.
    pub in_sample: Option<String>,
    /// Published calibrators' orientation errors beside this run's ([`Anchors`]).
    pub anchors: Table,
    /// Whether a network beat the best static calibration on held-out sequences, in words, per
    /// sequence and metric (empty when no network and no static calibrator were compared).
    pub verdict: Vec<String>,
}

impl Reproduction {
    /// The report as GitHub-flavoured Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("# This run beside the paper\n\n");
        let _ = writeln!(s, "Source: {}. {}.\n", self.citation, self.transcribed);
        let _ = writeln!(s, "**Sign.** {}.\n", self.sign);
        let _ = writeln!(s, "**Row labels of Tables 3 and 4.** Both readings are shown where they differ; the first is assumed:");
        for r in &self.readings {
            let _ = writeln!(s, "- {r}");
        }
        for n in &self.notes {
            let _ = writeln!(s, "\n**Note.** {n}.");
        }
        if let Some(n) = &self.in_sample {
            let _ = writeln!(s, "\n**In-sample NN.** {n}");
        }
        s.push_str("\n## The paper's sequences in this run\n\n| sequence | compared | not compared, and why |\n| --- | --- | --- |\n");
        for q in &self.sequences {
            let _ = writeln!(s, "| {} | {} | {} |", q.name, dash(&q.compared), dash(&q.not_compared));
        }
        s.push_str("\n## Tables 3–6 beside this run\n\n");
        for t in &self.tables {
            if t.rows.is_empty() {
                let _ = writeln!(s, "### {}\n\n*No sequence of the paper is loaded with IMU data: nothing to set beside it.*\n", t.title);
            } else {
                s.push_str(&t.to_markdown());
            }
        }
        s.push_str(&self.anchors.to_markdown());
        if !self.verdict.is_empty() {
            s.push_str("## Does a network beat a static calibration?\n\n");
            for v in &self.verdict {
                let _ = writeln!(s, "- {v}");
            }
            s.push('\n');
        }
        let _ = writeln!(s, "## The paper's claims on this run\n\nChecked on {}.\n", self.scope);
        for c in &self.claims {
            let _ = writeln!(s, "- {} **{}**: “{}”", c.outcome.short(), c.id, c.text);
            if let Outcome::NotCheckable(why) = &c.outcome {
                let _ = writeln!(s, "  - not checkable on this run: {why}");
            }
            if let Some(n) = &c.note {
                let _ = writeln!(s, "  - note: {n}");
            }
            for p in &c.parts {
                let _ = writeln!(s, "  - {} read as: {}.{}", p.outcome.short(), p.interpretation, measured(p));
            }
        }
        let (holds, fails, not) = self.counts();
        let _ = writeln!(s, "\n{holds} claim(s) hold, {fails} fail, {not} not checkable on this run.");
        s
    }

    /// (holds, fails, not checkable).
    pub fn counts(&self) -> (usize, usize, usize) {
        let n = |f: fn(&Outcome) -> bool| self.claims.iter().filter(|c| f(&c.outcome)).count();
        (n(|o| *o == Outcome::Holds), n(|o| *o == Outcome::Fails), n(|o| matches!(o, Outcome::NotCheckable(_))))
    }

    /// The report as a LaTeX document (pdflatex: ASCII only, booktabs, amssymb).
    pub fn to_latex(&self) -> String {
        let mut s = String::from(
            "\\documentclass[a4paper]{article}\n\\usepackage[margin=2cm]{geometry}\n\\usepackage{booktabs}\n\\usepackage{amssymb}\n\\begin{document}\n\\section*{This run beside the paper}\n",
        );
        let _ = writeln!(s, "Source: {}. {}.\n", latex_escape(&self.citation), latex_escape(&self.transcribed));
        let _ = writeln!(s, "\\paragraph{{Sign.}} {}.\n", latex_escape(&self.sign));
        s.push_str("\\paragraph{Row labels of Tables 3 and 4.} Both readings are shown where they differ; the first is assumed:\n\\begin{itemize}\n");
        for r in &self.readings {
            let _ = writeln!(s, "\\item {}", latex_escape(r));
        }
        s.push_str("\\end{itemize}\n");
        for n in &self.notes {
            let _ = writeln!(s, "\\paragraph{{Note.}} {}.\n", latex_escape(n));
        }
        if let Some(n) = &self.in_sample {
            let _ = writeln!(s, "\\paragraph{{In-sample NN.}} {}\n", latex_escape(n));
        }
        s.push_str("\\subsection*{The paper's sequences in this run}\n\\begin{itemize}\n");
        for q in &self.sequences {
            let _ = writeln!(
                s,
                "\\item \\textbf{{{}}}: compared: {}; not compared: {}.",
                latex_escape(&q.name),
                latex_escape(dash(&q.compared)),
                latex_escape(dash(&q.not_compared))
            );
        }
        s.push_str("\\end{itemize}\n\\subsection*{Tables 3--6 beside this run}\n");
        for t in &self.tables {
            if t.rows.is_empty() {
                let _ = writeln!(s, "{}: no sequence of the paper is loaded with IMU data.\n", latex_escape(&t.title));
            } else {
                // Long comparison tables are too tall for a float: plain tabulars break less.
                s.push_str(&latex_unicode(&t.to_latex().replace("\\begin{table}[t]", "\\begin{table}[!htbp]\\small")));
            }
        }
        s.push_str(&self.anchors.to_latex().replace("\\begin{table}[t]", "\\begin{table}[!htbp]\\small"));
        if !self.verdict.is_empty() {
            s.push_str("\\subsection*{Does a network beat a static calibration?}\n\\begin{itemize}\n");
            for v in &self.verdict {
                let _ = writeln!(s, "\\item {}", latex_escape(v));
            }
            s.push_str("\\end{itemize}\n");
        }
        s.push_str("\\clearpage\n");
        let _ =
            writeln!(s, "\\subsection*{{The paper's claims on this run}}\nChecked on {}.\n\\begin{{itemize}}", latex_escape(&self.scope));
        for c in &self.claims {
            let _ = writeln!(
                s,
                "\\item {} \\textbf{{{}}}: ``{}''",
                latex_escape(c.outcome.short()),
                latex_escape(&c.id),
                latex_escape(&c.text)
            );
            s.push_str("\\begin{itemize}\n");
            if let Outcome::NotCheckable(why) = &c.outcome {
                let _ = writeln!(s, "\\item not checkable on this run: {}", latex_escape(why));
            }
            if let Some(n) = &c.note {
                let _ = writeln!(s, "\\item note: {}", latex_escape(n));
            }
            for p in &c.parts {
                let _ = writeln!(
                    s,
                    "\\item {} read as: {}.{}",
                    latex_escape(p.outcome.short()),
                    latex_escape(&p.interpretation),
                    latex_escape(&measured(p))
                );
            }
            s.push_str("\\end{itemize}\n");
        }
        let (holds, fails, not) = self.counts();
        let _ = writeln!(s, "\\end{{itemize}}\n{holds} claim(s) hold, {fails} fail, {not} not checkable on this run.\n\\end{{document}}");
        s
    }
}

/// ` Measured: …` where the part has a figure.
fn measured(p: &PartResult) -> String {
    if p.measured.is_empty() {
        String::new()
    } else {
        format!(" Measured: {}.", p.measured)
    }
}

fn dash(s: &str) -> &str {
    if s.is_empty() {
        "—"
    } else {
        s
    }
}

pub use crate::report::latex::{latex_escape, latex_unicode};

/// For every sequence where both a network and a static calibrator (`bias`, `affine`) were
/// compared out of sample, whether the network's median over seeds beats the best static value
/// in AOE and in AVE, with the numbers: the seed paper's question answered on this run.
pub fn network_against_static(report: &Report) -> Vec<String> {
    use crate::report::{CalibratedReport, Metric};
    let mut out = Vec::new();
    for e in &report.sequences {
        for (what, sensor, unit, get) in [
            ("AOE", Sensor::Gyro, "°", (|c: &CalibratedReport| c.aoe_deg.clone()) as fn(&CalibratedReport) -> Option<Metric>),
            ("AVE", Sensor::Acc, " m/s", |c: &CalibratedReport| c.ave.clone()),
        ] {
            let held_out = |c: &CalibratedReport| match sensor {
                Sensor::Gyro => c.in_sample.gyro.is_none(),
                Sensor::Acc => c.in_sample.acc.is_none(),
            };
            let of_kind = |net: bool| -> Vec<(&String, Metric)> {
                e.calibrated
                    .iter()
                    .filter(|(_, c)| held_out(c) && c.kinds.get(&sensor).is_some_and(|k| (k == "net") == net && k != "torchscript"))
                    .filter_map(|(n, c)| get(c).map(|m| (n, m)))
                    .collect()
            };
            let (nets, statics) = (of_kind(true), of_kind(false));
            let Some((best_name, best)) = statics.iter().min_by(|a, b| a.1.central().total_cmp(&b.1.central())) else { continue };
            for (name, m) in &nets {
                let beats = m.central() < best.central();
                out.push(format!(
                    "{}, {what}: the network {name} ({}{unit}{}) {} the best static calibrator, {best_name} ({}{unit})",
                    e.name,
                    m.display(),
                    if matches!(m, Metric::Seeds(_)) { ", median [range] over seeds" } else { "" },
                    if beats { "beats" } else { "does not beat" },
                    best.display()
                ));
            }
        }
    }
    out
}
