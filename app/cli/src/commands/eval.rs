//! `driftlab eval`: every sequence through the one pipeline, the report as JSON, Markdown,
//! LaTeX, CSV or a summary for `driftlab merge`.

use std::path::PathBuf;

use anyhow::{bail, Result};
use driftlab_engine::outliers::OutlierRule;
use driftlab_engine::pipeline;
use driftlab_engine::report::{self, EvalOptions, Report};

use crate::args::{calibrator_sets, checked, load_sources_checked, output, refuse_onto_inputs, Bar, BiasSourceArg, NnArgs, Sources};

#[derive(clap::Args)]
pub struct EvalArgs {
    #[command(flatten)]
    sources: Sources,
    /// Write the JSON report here (`-` for standard output).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the paper's tables as Markdown here (`-` for standard output).
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Write the tables as LaTeX here (`-` for standard output).
    #[arg(long)]
    latex: Option<PathBuf>,
    /// Write one CSV per table into this folder.
    #[arg(long)]
    csv: Option<PathBuf>,
    #[command(flatten)]
    nn: NnArgs,
    /// Family-wise false-flag rate of the bias-outlier test (Holm over all sequences × axes).
    #[arg(long, default_value_t = driftlab_engine::outliers::DEFAULT_ALPHA)]
    alpha: f64,
    /// The per-sequence bias tested for outliers: the provided bias, RAW − PGT, or NN − PGT.
    #[arg(long, value_enum, default_value_t = BiasSourceArg::Provided)]
    bias_source: BiasSourceArg,
    /// Write each sequence's summary for `driftlab merge` here (`-` for standard output): its
    /// mean biases, unit, time and checksums. A recording that fails to load is then an error.
    #[arg(long, value_name = "OUT.json")]
    summary: Option<PathBuf>,
    /// The unit (physical IMU) these recordings were made with, for the summary.
    #[arg(long, value_name = "LABEL", requires = "summary")]
    unit: Option<String>,
}

/// Runs `driftlab eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    let outputs = [
        ("--json", args.json.as_deref()),
        ("--markdown", args.markdown.as_deref()),
        ("--latex", args.latex.as_deref()),
        ("--csv", args.csv.as_deref()),
        ("--summary", args.summary.as_deref()),
    ];
    refuse_onto_inputs(&outputs, &[args.sources.inputs(), args.nn.inputs()].concat())?;
    let (sequences, failed) = load_sources_checked(&args.sources, args.summary.is_some())?;
    let sets = calibrator_sets(&args.nn)?;
    let mut refused = Ok(());
    // The summary reads each recording's samples while they are at hand.
    let mut summaries = Vec::new();
    let mut report = pipeline::evaluate_all(sequences, &sets, &EvalOptions::default(), &Bar::new("evaluating"), &mut |e| {
        if refused.is_ok() {
            refused = checked(&e.sequence.name, &e.calibrators);
        }
        if args.summary.is_some() {
            summaries.push(driftlab_engine::fleet::SequenceSummary::of(&e.sequence, &e.evaluation, args.unit.as_deref()));
        }
    })?;
    refused?;
    let source = args.bias_source.into();
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        bail!("--alpha {} is not a probability between 0 and 1", args.alpha);
    }
    report.flag_bias_outliers(&OutlierRule { alpha: args.alpha, source });
    for e in report.sequences.iter().filter(|e| e.nn_in_sample.any()) {
        eprintln!(
            "note: NN of {} is in-sample ({}): the network saw this sequence, so it is not a held-out result",
            e.name,
            e.nn_in_sample.describe()
        );
    }
    if let Some(why) = &report.bias_outliers_untested {
        eprintln!("note: bias outliers: {why}");
    }
    let tables = report::tables(&report);
    if let Some(path) = &args.json {
        output(path, &serde_json::to_string_pretty(&report)?)?;
    }
    if let Some(path) = &args.markdown {
        output(path, &tables.iter().map(|t| t.to_markdown()).collect::<String>())?;
    }
    if let Some(path) = &args.latex {
        output(path, &tables.iter().map(|t| t.to_latex()).collect::<Vec<_>>().join("\n"))?;
    }
    if let Some(dir) = &args.csv {
        let written = report::write_csv_dir(&report, dir)?;
        eprintln!("wrote {} tables to {}", written.len(), dir.display());
    }
    if let Some(path) = &args.summary {
        let summary = driftlab_engine::fleet::SummaryFile::new(summaries);
        output(path, &serde_json::to_string_pretty(&summary)?)?;
    }
    if args.json.is_none() && args.markdown.is_none() && args.latex.is_none() && args.csv.is_none() && args.summary.is_none() {
        print_summary(&report);
    }
    // What could be evaluated is written; a recording that could not fails the run, so that a
    // scheduler sees it and retries.
    if !failed.is_empty() {
        bail!(
            "{} recording{} failed (the others' results were written): {}",
            failed.len(),
            if failed.len() == 1 { "" } else { "s" },
            failed.join("; ")
        );
    }
    Ok(())
}

fn print_summary(report: &Report) {
    let f = |x: Option<&f64>| x.map_or("—".to_string(), |x| report::format_number(*x));
    println!(
        "{:<20} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11}",
        "sequence", "AVE RAW", "AVE NN", "AVE PB", "AOE RAW", "AOE NN", "AOE PB", "ATE raw/raw"
    );
    for e in &report.sequences {
        let (v, o) = (&e.velocity.ave, &e.orientation.aoe_deg);
        println!(
            "{:<20} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11}",
            e.name,
            f(v.raw.as_ref()),
            f(v.nn.as_ref()),
            f(v.pb.as_ref()),
            f(o.raw.as_ref()),
            f(o.nn.as_ref()),
            f(o.pb.as_ref()),
            f(e.position.ate_60s.get(driftlab_engine::Variant::Raw, driftlab_engine::Variant::Raw))
        );
    }
    println!("(AVE m/s, AOE degrees, ATE m over the first 60 s; --markdown - for every table)");
}
