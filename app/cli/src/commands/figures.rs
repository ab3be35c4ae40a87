//! `driftlab figures`: the seed paper's figure set (its Figs. 3–10) in one command, drawn by the
//! app's own views, with a `figures.tex` that includes them, the report's tables as LaTeX, and
//! the reproduction report that sets the paper's Tables 3–6 and claims beside this run
//! ([`driftlab_engine::paper`]).
//!
//! Every file is written atomically, and a figure that fails names itself and does not stop the
//! others: the command reports every failure at the end and then exits non-zero.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Result};

use crate::args::{Bar, NnArgs, Sources};
use driftlab_gui::export::figure_set::write_set;
use driftlab_gui::export::render::FigureFormat;

/// The arguments of `driftlab figures`.
#[derive(clap::Args)]
pub struct FiguresArgs {
    /// Where the sequences come from; `--sequence` picks which get the per-sequence figures
    /// (every loaded sequence still enters the biases figure, the tables and the reproduction report).
    #[command(flatten)]
    pub(crate) sources: Sources,
    #[command(flatten)]
    pub(crate) nn: NnArgs,
    /// The folder to write into (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Format of the figures (PDF and SVG: vector, text as text; PNG: 300 dpi).
    #[arg(long, value_enum, default_value_t = FormatArg::Pdf)]
    pub format: FormatArg,
}

/// `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    Pdf,
    Svg,
    Png,
}

impl FormatArg {
    fn format(self) -> FigureFormat {
        match self {
            FormatArg::Pdf => FigureFormat::Pdf,
            FormatArg::Svg => FigureFormat::Svg,
            FormatArg::Png => FigureFormat::Png,
        }
    }
}

/// Runs `driftlab figures`.
pub fn run(mut args: FiguresArgs) -> Result<()> {
    // `--sequence` picks the figures, not what is loaded: the biases and the report want every sequence.
    let wanted = std::mem::take(&mut args.sources.sequences);
    crate::args::refuse_onto_inputs(&[("--out", Some(&args.out))], &[args.sources.inputs(), args.nn.inputs()].concat())?;
    let sequences = crate::args::load_sources(&args.sources)?;
    let known: Vec<&str> = sequences.iter().map(|s| s.name.as_str()).collect();
    if let Some(missing) = wanted.iter().find(|w| !known.contains(&w.as_str())) {
        bail!("no sequence named {missing}; found: {}", known.join(", "));
    }
    let sets = crate::args::calibrator_sets(&args.nn)?;
    let bar = Bar::new("figures");
    let mut check = |e: &driftlab_engine::pipeline::Evaluated| crate::args::checked(&e.sequence.name, &e.calibrators);
    let summary = write_set(sequences, &sets, &mut check, &wanted, &args.out, args.format.format(), &bar)?;
    drop(bar);
    for (path, bytes, _) in &summary.written {
        eprintln!("wrote {} ({bytes} bytes)", path.display());
    }
    let (holds, fails, not) = summary.claims;
    eprintln!("reproduction: {holds} claim(s) hold, {fails} fail, {not} not checkable on this run (reproduction.md)");
    if summary.failed.is_empty() {
        eprintln!("{} files in {}", summary.written.len(), args.out.display());
        return Ok(());
    }
    for (path, why) in &summary.failed {
        eprintln!("FAILED {}: {why}", path.display());
    }
    let names: Vec<String> =
        summary.failed.iter().map(|(p, _)| p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())).collect();
    Err(anyhow!("{} of {} files failed: {}", summary.failed.len(), summary.failed.len() + summary.written.len(), names.join(", ")))
}
