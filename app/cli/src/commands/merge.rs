//! `driftlab merge`: the bias-outlier test over summaries written by `driftlab eval --summary`
//! (see `engine::fleet`), so that each recording can be evaluated as its own job.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use driftlab_engine::fleet::{self, Grouping, MergeRule, SummaryFile};
use driftlab_engine::outliers::Adjustment;

use crate::args::{output, refuse_onto_inputs, BiasSourceArg};

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Summaries written by `driftlab eval --summary` (each of one or more sequences).
    #[arg(required = true, value_name = "SUMMARY")]
    summaries: Vec<PathBuf>,
    /// What is tested: each recording (sequence), or each unit's mean over its recordings.
    #[arg(long, value_enum, default_value_t = ByArg::Sequence)]
    by: ByArg,
    /// Test each unit's recordings against each other (one family per unit; the adjustment
    /// spans every unit's cells together), instead of against the whole fleet.
    #[arg(long)]
    within_unit: bool,
    /// Adjustment over all cells tested together: Holm (family-wise rate) or Benjamini–Hochberg
    /// (false discovery rate; more power on large fleets).
    #[arg(long, value_enum, default_value_t = AdjustArg::Holm)]
    adjust: AdjustArg,
    /// The rate the adjustment holds at.
    #[arg(long, default_value_t = driftlab_engine::outliers::DEFAULT_ALPHA)]
    alpha: f64,
    /// The per-recording bias tested: the provided bias, RAW − PGT, or NN − PGT.
    #[arg(long, value_enum, default_value_t = BiasSourceArg::Provided)]
    source: BiasSourceArg,
    /// Write the merged JSON report here (`-` for standard output): eval's shape for
    /// `sequences[].name`, `sequences[].biases` and `bias_outlier_rule`.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the fleet's table as Markdown here (`-` for standard output).
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Write the fleet's table as LaTeX here (`-` for standard output).
    #[arg(long)]
    latex: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ByArg {
    /// Every recording against the others.
    Sequence,
    /// Every unit's mean against the other units'.
    Unit,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum AdjustArg {
    /// Holm's step-down method.
    Holm,
    /// Benjamini–Hochberg's step-up method.
    Bh,
}

/// Reads, checks and merges the summaries, then writes what was asked.
pub fn run(args: &MergeArgs) -> Result<()> {
    let outputs = [("--json", args.json.as_deref()), ("--markdown", args.markdown.as_deref()), ("--latex", args.latex.as_deref())];
    refuse_onto_inputs(&outputs, &args.summaries)?;
    if args.within_unit && args.by == ByArg::Unit {
        bail!("--within-unit tests a unit's recordings against each other; --by unit tests units against each other: give one");
    }
    let grouping = match (args.by, args.within_unit) {
        (ByArg::Unit, _) => Grouping::ByUnit,
        (ByArg::Sequence, true) => Grouping::WithinUnit,
        (ByArg::Sequence, false) => Grouping::Fleet,
    };
    let adjust = match args.adjust {
        AdjustArg::Holm => Adjustment::Holm,
        AdjustArg::Bh => Adjustment::BenjaminiHochberg,
    };
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        bail!("--alpha {} is not a probability between 0 and 1", args.alpha);
    }
    let mut summaries = Vec::with_capacity(args.summaries.len());
    for path in &args.summaries {
        let name = path.display().to_string();
        driftlab_engine::files::check_input_file(path, "driftlab summary", fleet::MAX_SUMMARY_BYTES)?;
        let bytes = std::fs::read(path).with_context(|| format!("reading {name}"))?;
        summaries.push((name.clone(), SummaryFile::parse(&name, &bytes)?));
    }
    let rule = MergeRule { alpha: args.alpha, source: args.source.into(), adjust, grouping };
    let merged = fleet::merge(&summaries, &rule)?;
    for e in merged.sequences.iter().filter(|e| e.nn_in_sample.any()) {
        eprintln!("note: NN of {} is in-sample ({}): not a held-out result", e.name, e.nn_in_sample.describe());
    }
    if let Some(why) = &merged.bias_outliers_untested {
        eprintln!("note: bias outliers: {why}");
    }
    let table = merged.table();
    if let Some(path) = &args.json {
        output(path, &serde_json::to_string_pretty(&merged)?)?;
    }
    if let Some(path) = &args.markdown {
        output(path, &table.to_markdown())?;
    }
    if let Some(path) = &args.latex {
        output(path, &table.to_latex())?;
    }
    if args.json.is_none() && args.markdown.is_none() && args.latex.is_none() {
        let flagged: Vec<&str> = merged.sequences.iter().filter(|e| e.biases.outlier).map(|e| e.name.as_str()).collect();
        println!(
            "{} recordings in {} summaries, {} entries tested; flagged: {}",
            merged.recordings,
            summaries.len(),
            merged.sequences.len(),
            if flagged.is_empty() { "none".to_string() } else { flagged.join(", ") }
        );
        println!("{}\n(--json - for every test)", merged.bias_outlier_rule);
    }
    Ok(())
}
