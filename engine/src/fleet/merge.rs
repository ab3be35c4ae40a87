//! [`merge`]: the bias-outlier test over many summaries, in the families a [`MergeRule`] forms.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Checksums, SequenceSummary, SummaryFile};
use crate::error::{Error, Result};
use crate::outliers::{self, Adjustment, BiasSource, OutlierRule, MIN_SEQUENCES};
use crate::provenance::NnInSample;
use crate::report::{BiasReport, Cell, Table};
use crate::signals::Sensor;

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
    use crate::fleet::{AxisMeans, SensorMeans, SummaryBiases, Unit, CHECKSUM, SCHEMA, STATISTIC};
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
