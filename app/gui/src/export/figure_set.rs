//! The seed paper's figure set (its Figs. 3–10), drawn by the app's own views, with a
//! `figures.tex` that includes them, the report's tables as LaTeX, and the reproduction report
//! that sets the paper's Tables 3–6 and claims beside the run ([`driftlab_engine::paper`]).
//! Every file is written atomically, and a figure that fails names itself and does not stop the
//! others. What `driftlab figures` writes and `driftlab bench` times.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::files::write_atomic;
use driftlab_engine::paper::{self, Paper};
use driftlab_engine::pipeline::Evaluated;
use driftlab_engine::progress::Observer;
use driftlab_engine::report::{self, Evaluation, Report, IN_SAMPLE_MARK};
use driftlab_engine::Sequence;

use crate::export::render::{write_figure, FigureFormat, FigureSize};
use crate::model::state::{Settings, ViewKind};
use crate::model::workspace::{evaluate_each, Workspace};

/// One of the app's figures standing for figures of the paper.
struct Kind {
    view: ViewKind,
    /// File stem (the sequence's name follows for per-sequence figures).
    stem: &'static str,
    /// The paper's figures it corresponds to.
    paper: &'static str,
    /// What it shows, for the caption.
    shows: &'static str,
    /// Height on paper (the page preset's width), mm, and body text, pt: what its panels need.
    height_mm: f32,
    font_pt: f32,
}

impl Kind {
    /// The page preset's width (and dpi) at this figure's height and text size.
    fn size(&self) -> FigureSize {
        FigureSize { height_mm: self.height_mm, font_pt: self.font_pt, ..FigureSize::PAGE }
    }
}

/// The figure set, in the paper's order: one figure of the app per group of the paper's figures
/// (each view holds the panels of its group).
const PER_SEQUENCE: [Kind; 3] = [
    Kind {
        view: ViewKind::Density,
        stem: "density",
        paper: "Fig. 3",
        shows: "Kernel densities of the signal error X − PGT per axis, acceleration and angular rate, for RAW, NN and PB, with the per-axis mean and variance (error = measured − true, so the mean is the bias; the paper's tables print PGT − X)",
        // 7 pt: the mean/variance table beside the six panels needs the width.
        height_mm: 140.0,
        font_pt: 7.0,
    },
    Kind {
        view: ViewKind::Drift,
        stem: "drift",
        paper: "Figs. 5–8",
        shows: "Velocity (each acceleration variant integrated with ground-truth orientation) and orientation (each angular-rate variant integrated alone) against the ground truth over time, AVE and AOE, and RVE and ROE against the window length (not divided by it)",
        height_mm: 200.0,
        font_pt: 8.0,
    },
    Kind {
        view: ViewKind::Position,
        stem: "position",
        paper: "Figs. 9–10",
        shows: "ATE over the first 60 s of the 16 acceleration × angular-rate combinations (log colour scale), and RTE by window with the estimate reset to the ground-truth state every t seconds (the reset reading of the paper's sentence, not a sliding start)",
        height_mm: 100.0,
        font_pt: 8.0,
    },
];

const BIASES: Kind = Kind {
    view: ViewKind::Biases,
    stem: "biases",
    paper: "Fig. 4",
    shows: "Each loaded sequence's mean provided bias per axis, gyroscope and accelerometer, against the interval the other sequences predict; outliers flagged by the leave-one-out test with Holm's adjustment",
    height_mm: 130.0,
    font_pt: 8.0,
};

/// The sizes used, in words: every figure is the page preset's width, since each is a
/// multi-panel view that the column preset would shrink below legible text.
fn sizes_words() -> String {
    let each: Vec<String> =
        PER_SEQUENCE.iter().chain([&BIASES]).map(|k| format!("{} {} mm at {} pt", k.stem, k.height_mm, k.font_pt)).collect();
    format!(
        "every figure is the page preset's width ({} mm; the column preset would shrink these multi-panel views below legible text) at the height (and text size) its panels need: {}",
        FigureSize::PAGE.width_mm,
        each.join(", ")
    )
}

/// A figure to draw.
struct Planned {
    file: String,
    view: ViewKind,
    /// The workspace entry drawn (the selected sequence).
    index: usize,
    caption: String,
    size: FigureSize,
}

/// What one run wrote and what failed.
#[derive(Debug, Default)]
pub struct Summary {
    /// Every file written, with its size in bytes and how long it took.
    pub written: Vec<(PathBuf, u64, Duration)>,
    /// Every file that failed, with why.
    pub failed: Vec<(PathBuf, String)>,
    /// Loading excluded, evaluation and calibration time.
    pub evaluate: Duration,
    /// The claims: holds, fails, not checkable.
    pub claims: (usize, usize, usize),
}

/// Evaluates `sequences` (NN by `sets`) and writes the figure set, `figures.tex`,
/// `tables.tex`, `reproduction.md` and `reproduction.tex` into `out`. Per-sequence figures for
/// the sequences named in `wanted`, or for every sequence with IMU data when it is empty.
/// Fails only where nothing can be written; each failed file is in the summary.
pub fn write_set(
    sequences: Vec<Sequence>,
    sets: &CalibratorSets,
    check: &mut dyn FnMut(&Evaluated) -> Result<()>,
    wanted: &[String],
    out: &Path,
    format: FigureFormat,
    observer: &dyn Observer,
) -> Result<Summary> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut summary = Summary::default();
    let n = sequences.len() as u64;
    // Evaluation, then every figure, then the text files: one bar over all of it.
    let mut total = n + 1;
    let start = Instant::now();
    let entries = evaluate_each(sequences, sets, check, &mut |i, name| observer.progress(i, total, &format!("evaluating {name}")))?;
    summary.evaluate = start.elapsed();
    // The workspace's report: the one the window shows (bias outliers by the default rule, the
    // calibrators compared).
    let mut ws = Workspace::default();
    ws.add(entries);
    let report = &ws.report;

    let plan = plan(&ws, report, wanted);
    total += plan.len() as u64;
    let settings = Settings::default();
    let mut included = Vec::new();
    for (k, p) in plan.iter().enumerate() {
        let path = out.join(format!("{}.{}", p.file, format.extension()));
        observer.progress(n + k as u64, total, &format!("drawing {}", p.file));
        let t = Instant::now();
        match draw(p, &ws, &settings, format, &path) {
            Ok(bytes) => {
                summary.written.push((path.clone(), bytes, t.elapsed()));
                included.push((p, path));
            }
            Err(e) => {
                let why = format!("{e:#}");
                eprintln!("figure {} failed: {why}", path.display());
                summary.failed.push((path, why));
            }
        }
    }

    observer.progress(total - 1, total, "writing the tables and the reproduction report");
    let reproduction = Paper::liu2022().reproduce(report);
    summary.claims = reproduction.counts();
    let tables: Vec<String> = report::tables(report).iter().map(|t| paper::latex_unicode(&t.to_latex())).collect();
    let failed: Vec<(String, String)> = summary
        .failed
        .iter()
        .map(|(p, why)| (p.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()), why.clone()))
        .collect();
    let texts = [
        ("tables.tex", tables.join("\n")),
        ("figures.tex", figures_tex(&included, &failed, report, format)),
        ("reproduction.md", reproduction.to_markdown()),
        ("reproduction.tex", reproduction.to_latex()),
    ];
    for (name, text) in texts {
        let path = out.join(name);
        let t = Instant::now();
        match write_atomic(&path, text.as_bytes()) {
            Ok(()) => summary.written.push((path, text.len() as u64, t.elapsed())),
            Err(e) => summary.failed.push((path, e.to_string())),
        }
    }
    observer.progress(total, total, "done");
    Ok(summary)
}

/// A file stem from a sequence name: letters, digits, `_` and `-` (LaTeX and every file system read it).
fn stem_of(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn plan(ws: &Workspace, report: &Report, wanted: &[String]) -> Vec<Planned> {
    let mut plan = Vec::new();
    for (index, data) in ws.entries.iter().enumerate() {
        let chosen = if wanted.is_empty() { data.prepared.is_some() } else { wanted.iter().any(|w| w == data.name()) };
        if !chosen {
            continue;
        }
        if data.prepared.is_none() {
            eprintln!(
                "note: no per-sequence figures of {}: {}",
                data.name(),
                data.evaluation.unavailable.as_deref().unwrap_or("no IMU data")
            );
            continue;
        }
        let e = report.sequences.iter().find(|e| e.name == data.name()).unwrap_or(&data.evaluation);
        for kind in &PER_SEQUENCE {
            plan.push(Planned {
                file: format!("{}_{}", kind.stem, stem_of(data.name())),
                view: kind.view,
                index,
                caption: caption(kind, Some(e)),
                size: kind.size(),
            });
        }
    }
    let index = ws.entries.iter().position(|e| e.prepared.is_some()).unwrap_or(0);
    if !ws.is_empty() {
        let mut caption = caption(&BIASES, None);
        let names: Vec<String> = report.sequences.iter().map(report::seq_name).collect();
        caption.push_str(&format!(" Sequences: {}. {}", names.join(", "), report.bias_outlier_rule));
        if let Some(why) = &report.bias_outliers_untested {
            caption.push_str(&format!(" ({why})"));
        }
        plan.push(Planned { file: BIASES.stem.to_string(), view: BIASES.view, index, caption, size: BIASES.size() });
    }
    plan
}

fn caption(kind: &Kind, e: Option<&Evaluation>) -> String {
    let mut c = match e {
        Some(e) => format!("{}: {}. {}. Corresponds to the paper's {}.", report::seq_name(e), e.source, kind.shows, kind.paper),
        None => format!("{}. Corresponds to the paper's {}.", kind.shows, kind.paper),
    };
    if let Some(e) = e.filter(|e| e.nn_in_sample.any()) {
        c.push_str(&format!(
            " {IN_SAMPLE_MARK} NN is in-sample here ({}): computed on data the network was trained or validated on, so not a held-out result.",
            e.nn_in_sample.describe()
        ));
    }
    c
}

/// Draws one figure (`write_figure` writes atomically: the target is complete or untouched); a
/// panic while drawing fails this figure only. Returns its size.
fn draw(p: &Planned, ws: &Workspace, settings: &Settings, format: FigureFormat, path: &Path) -> Result<u64> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| write_figure(p.view, ws, p.index, settings, 0.0, &p.size, format, path)))
        .unwrap_or_else(|panic| {
            let why = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
            Err(anyhow!("drawing panicked: {}", why.unwrap_or_else(|| "no message".into())))
        })?;
    let bytes = std::fs::metadata(path).with_context(|| format!("reading back {}", path.display()))?.len();
    if bytes == 0 {
        bail!("{}: the drawing wrote an empty file", path.display());
    }
    Ok(bytes)
}

/// `figures.tex`: a document including every figure written, with its caption, then the tables.
fn figures_tex(included: &[(&Planned, PathBuf)], failed: &[(String, String)], report: &Report, format: FigureFormat) -> String {
    use std::fmt::Write as _;
    let e = paper::latex_escape;
    let mut s = String::new();
    let _ = writeln!(s, "% The paper's figure set, written by `driftlab figures`; compile with pdflatex (SVG: with --shell-escape and Inkscape, for the svg package).");
    let _ = writeln!(s, "% Sizes: {}.", paper::latex_unicode(&sizes_words()));
    s.push_str("\\documentclass[a4paper]{article}\n\\usepackage[margin=2cm]{geometry}\n\\usepackage{graphicx}\n\\usepackage{booktabs}\n\\usepackage{amssymb}\n");
    if format == FigureFormat::Svg {
        s.push_str("\\usepackage{svg}\n");
    }
    s.push_str("\\begin{document}\n\\section*{The paper's figure set}\n");
    let _ = writeln!(
        s,
        "{}\n",
        e(&format!(
            "Figures after Liu et al. (2022), Figs. 3–10, drawn by driftlab's views: the error densities (Fig. 3), the biases per sequence (Fig. 4), velocity and orientation drift with RVE and ROE (Figs. 5–8), the 16-combination ATE and RTE (Figs. 9–10). Errors are X − PGT (measured − true); RTE resets the estimate to the ground truth every t seconds. Sizes: {}. The paper's tables beside this run, and its claims checked on it, are in reproduction.tex.",
            sizes_words()
        ))
    );
    if let Some(note) = report::in_sample_note(report) {
        let _ = writeln!(s, "{}\n", e(&note));
    }
    if !failed.is_empty() {
        let _ = writeln!(s, "\\paragraph{{Not drawn.}}\n\\begin{{itemize}}");
        for (name, why) in failed {
            let _ = writeln!(s, "\\item {}: {}", e(name), e(why));
        }
        s.push_str("\\end{itemize}\n");
    }
    for (p, path) in included {
        let file = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let include = match format {
            FigureFormat::Svg => format!("\\includesvg[width=\\textwidth]{{{}}}", file.trim_end_matches(".svg")),
            _ => format!("\\includegraphics[width=\\textwidth,height=0.8\\textheight,keepaspectratio]{{{file}}}"),
        };
        let _ = writeln!(
            s,
            "\\begin{{figure}}[p]\n\\centering\n{include}\n\\caption{{{}}}\n\\label{{fig:{}}}\n\\end{{figure}}\n",
            e(&p.caption),
            p.file
        );
    }
    s.push_str("\\clearpage\n\\section*{The report's tables}\n\\input{tables.tex}\n\\end{document}\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_are_safe_file_names() {
        assert_eq!(stem_of("V1_01_easy"), "V1_01_easy");
        assert_eq!(stem_of("my run.2/a"), "my_run_2_a");
    }
}
