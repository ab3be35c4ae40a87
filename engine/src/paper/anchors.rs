//! Published calibrators' orientation errors on EuRoC, with their sources, set beside this
//! run's calibrators as reference rows.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::report::{format_number, Cell, Report, Table};
use crate::signals::{Sensor, Variant};

use super::ANCHORS_JSON;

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
