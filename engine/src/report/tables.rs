//! The paper's tables as plain data, rendered to Markdown, LaTeX and CSV from one definition.

use std::fmt::Write as _;

use super::latex::latex_escape;
use super::{combo_key, Evaluation, PerVariant, PerWindow, Report};
use crate::metrics::WINDOWS_S;
use crate::signals::{Sensor, Variant};

/// One cell: text, or a number (`None`: not available).
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Text(String),
    Number(Option<f64>),
}

/// A table of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem for CSV export, e.g. `signals_gyro`.
    pub name: String,
    /// Heading.
    pub title: String,
    /// Caption: units, sign convention, what `—` means.
    pub caption: String,
    /// Column names, with units.
    pub header: Vec<String>,
    /// Rows of cells, as many as the header.
    pub rows: Vec<Vec<Cell>>,
}

/// Four significant digits, in scientific notation where fixed notation would hide them.
pub fn format_number(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    }
}

impl Cell {
    fn display(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Number(Some(x)) => format_number(*x),
            Cell::Number(None) => "—".into(),
        }
    }
    fn csv(&self) -> String {
        match self {
            Cell::Text(s) if s.contains([',', '"', '\n']) => format!("\"{}\"", s.replace('"', "\"\"")),
            Cell::Text(s) => s.clone(),
            Cell::Number(Some(x)) => x.to_string(),
            Cell::Number(None) => String::new(),
        }
    }
}

impl Table {
    /// GitHub-flavoured Markdown: heading, table, caption in italics.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("### {}\n\n| {} |\n|{}\n", self.title, self.header.join(" | "), " --- |".repeat(self.header.len()));
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(Cell::display).collect();
            let _ = writeln!(s, "| {} |", cells.join(" | "));
        }
        let _ = writeln!(s, "\n*{}*\n", self.caption);
        s
    }

    /// A LaTeX `table` with booktabs rules.
    pub fn to_latex(&self) -> String {
        let mut s = format!(
            "\\begin{{table}}[t]\n\\centering\n\\caption{{{}. {}}}\n\\label{{tab:{}}}\n",
            latex_escape(&self.title),
            latex_escape(&self.caption),
            self.name
        );
        let _ = writeln!(s, "\\begin{{tabular}}{{l{}}}\n\\toprule", "r".repeat(self.header.len().saturating_sub(1)));
        let _ = writeln!(s, "{} \\\\\n\\midrule", self.header.iter().map(|h| latex_escape(h)).collect::<Vec<_>>().join(" & "));
        for row in &self.rows {
            let _ = writeln!(s, "{} \\\\", row.iter().map(|c| latex_escape(&c.display())).collect::<Vec<_>>().join(" & "));
        }
        s.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
        s
    }

    /// CSV with full-precision numbers and empty cells for unavailable values.
    pub fn to_csv(&self) -> String {
        let mut s = self.header.iter().map(|h| Cell::Text(h.clone()).csv()).collect::<Vec<_>>().join(",");
        s.push('\n');
        for row in &self.rows {
            s.push_str(&row.iter().map(Cell::csv).collect::<Vec<_>>().join(","));
            s.push('\n');
        }
        s
    }
}

const SIGN: &str = "Error = X − PGT (measured − true), so the mean is the bias; the paper's tables print PGT − X, the opposite sign";

fn text(s: impl Into<String>) -> Cell {
    Cell::Text(s.into())
}

fn windows_header(first: &[&str], unit: &str) -> Vec<String> {
    first.iter().map(|s| s.to_string()).chain(WINDOWS_S.iter().map(|w| format!("{w} s [{unit}]"))).collect()
}

fn window_cells(w: Option<&PerWindow>) -> impl Iterator<Item = Cell> + '_ {
    WINDOWS_S.iter().map(move |k| Cell::Number(w.and_then(|w| w.get(&k.to_string()).copied().flatten())))
}

fn per_variant_row<T>(name: &str, values: &PerVariant<T>, f: impl Fn(&T) -> f64) -> Vec<Cell> {
    std::iter::once(text(name)).chain(Variant::MEASURED.iter().map(|&v| Cell::Number(values.get(v).map(&f)))).collect()
}

/// Every table of the report, in the paper's order.
pub fn tables(report: &Report) -> Vec<Table> {
    let seqs = &report.sequences;
    let mut out = Vec::new();
    for sensor in Sensor::ALL {
        let unit = sensor.unit();
        let mut rows = Vec::new();
        for e in seqs {
            let stats = match sensor {
                Sensor::Gyro => &e.signals.gyro,
                Sensor::Acc => &e.signals.acc,
            };
            for v in Variant::MEASURED {
                let s = stats.get(v);
                let mut row = vec![text(seq_name(e)), text(variant_label(e, sensor, v))];
                row.extend((0..3).map(|i| Cell::Number(s.map(|s| s.mean[i]))));
                row.extend((0..3).map(|i| Cell::Number(s.map(|s| s.var[i]))));
                rows.push(row);
            }
        }
        let unit2 = if sensor == Sensor::Gyro { "rad²/s²" } else { "m²/s⁴" };
        out.push(Table {
            name: format!("signals_{}", sensor.key()),
            title: format!("Signal error, {} ({})", sensor.quantity(), if sensor == Sensor::Gyro { "gyroscope" } else { "accelerometer" }),
            caption: format!(
                "Per-axis mean [{unit}] and variance [{unit2}] of X − PGT over the whole sequence. {SIGN}. — : variant unavailable"
            ),
            header: ["sequence", "variant", "mean x", "mean y", "mean z", "var x", "var y", "var z"].map(String::from).to_vec(),
            rows,
        });
    }
    let variant_header = |unit: &str| -> Vec<String> {
        std::iter::once("sequence".to_string()).chain(Variant::MEASURED.iter().map(|v| format!("{} [{unit}]", v.label()))).collect()
    };
    out.push(Table {
        name: "ave".into(),
        title: "Absolute velocity error (AVE)".into(),
        caption: "sqrt(mean ‖v − v̂‖²) over the whole sequence, velocity from each acceleration variant integrated with ground-truth orientation, m/s. — : variant unavailable".into(),
        header: variant_header("m/s"),
        rows: seqs.iter().map(|e| per_variant_row(&seq_name(e), &e.velocity.ave, |x| *x)).collect(),
    });
    out.push(Table {
        name: "aoe".into(),
        title: "Absolute orientation error (AOE)".into(),
        caption: "sqrt(mean ‖Log(Rᵀ R̂)‖²) over the whole sequence, orientation integrated from each angular-rate variant, degrees. — : variant unavailable".into(),
        header: variant_header("°"),
        rows: seqs.iter().map(|e| per_variant_row(&seq_name(e), &e.orientation.aoe_deg, |x| *x)).collect(),
    });
    for e in seqs {
        out.push(Table {
            name: format!("ate_60s_{}", e.name),
            title: format!("Absolute trajectory error (ATE), first 60 s, {}", seq_name(e)),
            caption: "sqrt(mean ‖p̂ − p‖²) over the first 60 s, m; rows: acceleration variant, columns: angular-rate variant, integrated with the full motion model from the ground-truth state. — : variant unavailable".into(),
            header: std::iter::once("acc \\ gyro".to_string()).chain(Variant::ALL.iter().map(|v| format!("{} [m]", v.label()))).collect(),
            rows: Variant::ALL.iter().map(|&acc| std::iter::once(text(acc.label())).chain(Variant::ALL.iter().map(|&gyro| Cell::Number(e.position.ate_60s.get(acc, gyro).copied()))).collect()).collect(),
        });
    }
    let mut rve = Vec::new();
    let mut roe = Vec::new();
    for e in seqs {
        for v in Variant::MEASURED {
            rve.push(
                [text(seq_name(e)), text(variant_label(e, Sensor::Acc, v))]
                    .into_iter()
                    .chain(window_cells(e.velocity.rve.get(v)))
                    .collect(),
            );
            roe.push(
                [text(seq_name(e)), text(variant_label(e, Sensor::Gyro, v))]
                    .into_iter()
                    .chain(window_cells(e.orientation.roe_deg.get(v)))
                    .collect(),
            );
        }
    }
    out.push(Table {
        name: "rve".into(),
        title: "Relative velocity error (RVE) by window".into(),
        caption: "sqrt(mean ‖(v_{i+t} − v_i) − (v̂_{i+t} − v̂_i)‖²), m/s. — : variant unavailable or sequence not longer than the window"
            .into(),
        header: windows_header(&["sequence", "variant"], "m/s"),
        rows: rve,
    });
    out.push(Table {
        name: "roe".into(),
        title: "Relative orientation error (ROE) by window".into(),
        caption:
            "sqrt(mean ‖Log(δRᵀ δR̂)‖²) over windows of t seconds, degrees. — : variant unavailable or sequence not longer than the window"
                .into(),
        header: windows_header(&["sequence", "variant"], "°"),
        rows: roe,
    });
    let mut rte = Vec::new();
    for e in seqs {
        for acc in Variant::ALL {
            for gyro in Variant::ALL {
                let w = e.position.rte.values.get(&combo_key(acc, gyro)).and_then(Option::as_ref);
                rte.push(
                    [text(seq_name(e)), text(format!("{}/{}", acc.label(), gyro.label()))].into_iter().chain(window_cells(w)).collect(),
                );
            }
        }
    }
    out.push(Table {
        name: "rte".into(),
        title: "Relative trajectory error (RTE) by window".into(),
        caption: "RMSE of p̂ − p over all frames with the estimate reset to the ground-truth state every t seconds, m; combination = acceleration/angular rate. — : variant unavailable or sequence not longer than the window".into(),
        header: windows_header(&["sequence", "acc/gyro"], "m"),
        rows: rte,
    });
    out.push(Table {
        name: "biases".into(),
        title: "Mean provided biases per sequence".into(),
        caption: format!(
            "Mean of the ground truth's b_w [rad/s] and b_a [m/s²] per axis. Outlier axes, with their Holm-adjusted p: {} {}— : pose-only ground truth",
            report.bias_outlier_rule,
            report.bias_outliers_untested.as_deref().map(|w| format!("({w}) ")).unwrap_or_default()
        ),
        header: ["sequence", "b_w x", "b_w y", "b_w z", "b_a x", "b_a y", "b_a z", "outlier axes"].map(String::from).to_vec(),
        rows: seqs
            .iter()
            .map(|e| {
                let mut row = vec![text(seq_name(e))];
                row.extend((0..3).map(|i| Cell::Number(e.biases.gyro_mean.map(|m| m[i]))));
                row.extend((0..3).map(|i| Cell::Number(e.biases.acc_mean.map(|m| m[i]))));
                row.push(text(e.biases.outlier_axes.iter().map(|(k, p)| format!("{k} (p {p:.2e})")).collect::<Vec<_>>().join(" ")));
                row
            })
            .collect(),
    });
    if let Some(note) = in_sample_note(report) {
        for t in &mut out {
            t.caption = format!("{} {note}", t.caption);
        }
    }
    // Its own marks: each calibrator saw its own data.
    out.extend(super::comparison_table(report));
    out
}

/// The mark of a sequence whose NN is in-sample, footnoted in every table.
pub const IN_SAMPLE_MARK: &str = "†";

/// A sequence's name, marked where its NN is in-sample.
pub fn seq_name(e: &Evaluation) -> String {
    if e.nn_in_sample.any() {
        format!("{} {IN_SAMPLE_MARK}", e.name)
    } else {
        e.name.clone()
    }
}

/// A variant's label, NN marked where it is in-sample for `sensor`.
fn variant_label(e: &Evaluation, sensor: Sensor, v: Variant) -> String {
    let in_sample = match sensor {
        Sensor::Gyro => e.nn_in_sample.gyro,
        Sensor::Acc => e.nn_in_sample.acc,
    };
    if v == Variant::Nn && in_sample.is_some() {
        format!("{}{IN_SAMPLE_MARK}", v.label())
    } else {
        v.label().to_string()
    }
}

/// The footnote naming every in-sample sequence and which network saw it, if any.
pub fn in_sample_note(report: &Report) -> Option<String> {
    let marked: Vec<String> =
        report.sequences.iter().filter(|e| e.nn_in_sample.any()).map(|e| format!("{} ({})", e.name, e.nn_in_sample.describe())).collect();
    (!marked.is_empty()).then(|| {
        format!(
            "{IN_SAMPLE_MARK} NN is in-sample, computed on data the network was trained or validated on, so not a held-out result: {}.",
            marked.join("; ")
        )
    })
}
