//! This run beside the paper, rendered: the tables, the claims and their outcomes, the
//! published anchors, and whether a network beat a static calibration.

use std::fmt::Write as _;

use crate::report::{Report, Table};
use crate::signals::Sensor;

use super::criteria::{ClaimResult, Outcome, PartResult};
use super::SequenceStatus;
use crate::report::latex::{latex_escape, latex_unicode};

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
