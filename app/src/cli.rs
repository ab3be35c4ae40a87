//! The command line: one subcommand per job, each a thin call into the engine.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use driftlab_engine::dataset::{self, synthetic::SyntheticConfig, LoadOptions};
use driftlab_engine::outliers::{BiasSource, OutlierRule};
use driftlab_engine::progress::Observer;
use driftlab_engine::report::{self, write_atomic, EvalOptions, Report};
use driftlab_engine::Sequence;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "driftlab",
    version,
    about = "Data-driven IMU calibration and 6DOF inertial drift, after Liu et al. (2022) and Brossard et al. (2020)",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: open the window on these EuRoC folders or zips (the synthetic flights when none).
    paths: Vec<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate sequences: signal errors, velocity and orientation drift, the 16 position combinations, biases.
    Eval(EvalArgs),
    /// Time loading and evaluation on a recording and on synthetic flights of growing length.
    Bench(BenchArgs),
    /// Open the window on EuRoC sequence folders or zips (the same as `driftlab PATH...`).
    Open(OpenArgs),
    /// Draw one of the app's figures without a window (PNG), or write the numbers behind it (CSV).
    Export(crate::ui::export_cmd::ExportArgs),
    /// Write a Rerun recording (.rrd) for time scrubbing: signals, errors, drift and 3D trajectories.
    #[cfg(feature = "rerun")]
    Record(crate::record::RecordArgs),
    /// Train a calibrator (gyroscope: DIG; accelerometer: Liu et al.) and write its model folder.
    #[cfg(feature = "torch")]
    Train(crate::train::TrainArgs),
}

#[derive(clap::Args)]
pub(crate) struct Sources {
    /// A EuRoC sequence folder (holding mav0/), its .zip, or a folder of them.
    #[arg(long)]
    pub(crate) dataset: Option<PathBuf>,
    /// Keep only these sequences (repeatable).
    #[arg(long = "sequence")]
    sequences: Vec<String>,
    /// Add the built-in synthetic flights (the default when no --dataset is given).
    #[arg(long)]
    pub(crate) synthetic: bool,
    /// Add the synthetic flight of this seed, `synthetic_NN` (repeatable; the built-in flights
    /// are seeds 1 to 5: other seeds give flights of the same simulated IMU to train on).
    #[arg(long = "synthetic-seed", value_name = "SEED")]
    pub(crate) synthetic_seeds: Vec<u64>,
    /// Use pose-only ground truth (TUM .txt) even where the full state file exists.
    #[arg(long)]
    prefer_poses: bool,
    /// Keep only what follows this many seconds from the start of each sequence (IMU and
    /// ground truth together; e.g. a held-out tail: integration then starts from the ground
    /// truth there).
    #[arg(long, value_name = "S")]
    from_s: Option<f64>,
    /// Keep only what precedes this many seconds from the start of each sequence.
    #[arg(long, value_name = "S")]
    to_s: Option<f64>,
}

/// `seq` cut to `[from_s, to_s]` seconds from its first sample (of IMU and ground truth, the later).
fn crop(seq: &mut Sequence, from_s: f64, to_s: f64) {
    let gt = &mut seq.ground_truth;
    let start = seq.imu.as_ref().map_or(gt.timestamp_ns[0], |imu| imu.timestamp_ns[0].max(gt.timestamp_ns[0]));
    let keep = |t: i64| {
        let s = (t - start) as f64 * 1e-9;
        s >= from_s && s <= to_s
    };
    if let Some(imu) = &mut seq.imu {
        let mask: Vec<bool> = imu.timestamp_ns.iter().map(|&t| keep(t)).collect();
        let pick = |v: &mut Vec<driftlab_engine::Vec3>| *v = v.iter().zip(&mask).filter(|(_, &k)| k).map(|(x, _)| *x).collect();
        pick(&mut imu.gyro_rad_s);
        pick(&mut imu.acc_m_s2);
        imu.timestamp_ns.retain(|&t| keep(t));
    }
    let mask: Vec<bool> = gt.timestamp_ns.iter().map(|&t| keep(t)).collect();
    fn pick<T: Clone>(v: &mut Vec<T>, mask: &[bool]) {
        *v = v.iter().zip(mask).filter(|(_, &k)| k).map(|(x, _)| x.clone()).collect();
    }
    pick(&mut gt.position_in_world, &mask);
    pick(&mut gt.world_from_imu, &mask);
    pick(&mut gt.velocity_in_world, &mask);
    if let Some(b) = &mut gt.gyro_bias {
        pick(b, &mask);
    }
    if let Some(b) = &mut gt.acc_bias {
        pick(b, &mask);
    }
    gt.timestamp_ns.retain(|&t| keep(t));
}

#[derive(clap::Args)]
struct EvalArgs {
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
}

/// Which networks fill NN: by default the bundled set made for each sequence's IMU (EuRoC's
/// ADIS16448, or the synthetic flights' simulated unit), none for any other IMU.
#[derive(clap::Args)]
pub struct NnArgs {
    /// Fill NN with the calibrators of this folder (DIR/gyro/, DIR/acc/; see `driftlab train`) for every sequence.
    #[cfg(feature = "torch")]
    #[arg(long, conflicts_with = "no_calib")]
    pub(crate) calib: Option<PathBuf>,
    /// Leave NN empty.
    #[arg(long)]
    pub(crate) no_calib: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BiasSourceArg {
    /// The ground truth's provided biases.
    Provided,
    /// The mean of RAW − PGT.
    RawError,
    /// The mean of NN − PGT: where the calibrator leaves bias behind.
    NnError,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// A EuRoC sequence with IMU and ground truth (for example V1_01_easy).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Also time the calibrators of this folder: inference on the whole sequence, seconds per training epoch.
    #[cfg(feature = "torch")]
    #[arg(long)]
    calib: Option<PathBuf>,
    /// Longest synthetic flight, minutes (timed at 1/8, 1/4, 1/2 and all of it).
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    /// Repetitions of each timing (the minimum is reported).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Time the app's frames instead (every view, five EuRoC-length flights; CPU, no GPU).
    #[arg(long)]
    ui: bool,
    /// Frames per view and scenario with --ui.
    #[arg(long, default_value_t = 120)]
    frames: usize,
}

#[derive(clap::Args)]
struct OpenArgs {
    /// EuRoC sequence folders (holding mav0/), their .zip files, or folders of them.
    paths: Vec<PathBuf>,
}

/// Progress bar on standard error, hidden when it is not a terminal.
pub(crate) struct Bar(ProgressBar);

impl Bar {
    pub(crate) fn new(what: &str) -> Bar {
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(what.to_string());
        Bar(bar)
    }
}

impl Observer for Bar {
    fn progress(&self, done: u64, total: u64, what: &str) {
        self.0.set_length(total);
        self.0.set_position(done);
        self.0.set_message(what.to_string());
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// Runs the command line; `heap` is the binary's counting allocator (for `bench`).
pub fn main(heap: &peak_alloc::PeakAlloc) -> ExitCode {
    let cli = Cli::parse();
    let Some(command) = cli.command else {
        return finish(crate::ui::run_native(cli.paths));
    };
    let result = match command {
        Command::Eval(args) => eval(&args),
        Command::Bench(args) if args.ui => crate::ui::bench::run(args.frames),
        Command::Bench(args) => {
            crate::bench::run(heap, args.dataset.as_deref(), args.minutes, args.repeat).and_then(|()| bench_calib(&args))
        }
        Command::Open(args) => crate::ui::run_native(args.paths),
        Command::Export(args) => crate::ui::export_cmd::run(&args),
        #[cfg(feature = "rerun")]
        Command::Record(args) => crate::record::main(&args),
        #[cfg(feature = "torch")]
        Command::Train(args) => crate::train::main(&args),
    };
    finish(result)
}

/// The exit status of a command's result, printing the error chain on failure.
fn finish(result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(feature = "torch")]
fn bench_calib(args: &BenchArgs) -> Result<()> {
    match &args.calib {
        Some(dir) => crate::train::bench(dir, args.dataset.as_deref(), args.repeat),
        None => Ok(()),
    }
}

#[cfg(not(feature = "torch"))]
fn bench_calib(_: &BenchArgs) -> Result<()> {
    Ok(())
}

/// Loads what the arguments name, printing what was skipped or failed.
pub(crate) fn load_sources(sources: &Sources) -> Result<Vec<Sequence>> {
    let mut sequences = Vec::new();
    if let Some(path) = &sources.dataset {
        let options = LoadOptions { prefer_poses: sources.prefer_poses, ..LoadOptions::default() };
        let loaded = dataset::load(path, &options, &Bar::new("loading")).with_context(|| format!("loading {}", path.display()))?;
        for (what, why) in &loaded.failed {
            eprintln!("skipped {what}: {why}");
        }
        sequences.extend(loaded.sequences);
    }
    if sources.synthetic || (sources.dataset.is_none() && sources.synthetic_seeds.is_empty()) {
        sequences.extend(SyntheticConfig::default_set().iter().map(dataset::synthetic::generate));
    }
    sequences.extend(sources.synthetic_seeds.iter().map(|&seed| dataset::synthetic::generate(&SyntheticConfig::adis16448(seed))));
    if !sources.sequences.is_empty() {
        let known: Vec<String> = sequences.iter().map(|s| s.name.clone()).collect();
        for want in &sources.sequences {
            if !known.contains(want) {
                bail!("no sequence named {want}; found: {}", known.join(", "));
            }
        }
        sequences.retain(|s| sources.sequences.contains(&s.name));
    }
    for seq in &sequences {
        for w in &seq.warnings {
            eprintln!("warning: {w}");
        }
    }
    if sources.from_s.is_some() || sources.to_s.is_some() {
        let (from_s, to_s) = (sources.from_s.unwrap_or(0.0), sources.to_s.unwrap_or(f64::INFINITY));
        for seq in &mut sequences {
            crop(seq, from_s, to_s);
            if seq.ground_truth.timestamp_ns.len() < 2 || seq.imu.as_ref().is_some_and(|i| i.timestamp_ns.len() < 2) {
                bail!("{}: nothing left between {from_s} and {to_s} s", seq.name);
            }
            // The name stays: the cropped span is still data a network may have seen.
            seq.source =
                format!("{}, seconds {from_s} to {}", seq.source, if to_s.is_finite() { to_s.to_string() } else { "the end".into() });
        }
    }
    if sequences.is_empty() {
        bail!("no sequence to evaluate");
    }
    Ok(sequences)
}

/// The NN hook of an evaluation or a recording: the calibrators of `--calib DIR` for every
/// sequence, none with `--no-calib`, else the bundled set the engine's one rule picks for each
/// sequence ([`driftlab_engine::provenance::bundled_set_for`]), the reason in NN's place where
/// there is none.
pub(crate) fn calibrator_hook(nn: &NnArgs) -> Result<impl FnMut(&Sequence, &mut driftlab_engine::Prepared) -> driftlab_engine::Result<()>> {
    #[cfg(feature = "torch")]
    let (given, bundled) = {
        use driftlab_engine::calib::Calibrators;
        let given = match (&nn.calib, nn.no_calib) {
            (Some(dir), _) => Some(crate::train::load_calibrators(dir)?),
            _ => None,
        };
        let bundled = (given.is_none() && !nn.no_calib).then(|| {
            crate::train::set_threads(None);
            (Calibrators::pretrained().map_err(|e| e.to_string()), Calibrators::pretrained_synthetic().map_err(|e| e.to_string()))
        });
        (given, bundled)
    };
    let no_calib = nn.no_calib;
    Ok(move |seq: &Sequence, prepared: &mut driftlab_engine::Prepared| {
        if no_calib {
            prepared.set_nn_missing("--no-calib");
            return Ok(());
        }
        #[cfg(feature = "torch")]
        {
            use driftlab_engine::provenance::{bundled_set_for, BundledSet};
            if let Some(c) = &given {
                return c.apply(prepared);
            }
            if let Some((euroc, synthetic)) = &bundled {
                let set = bundled_set_for(seq).and_then(|set| match set {
                    BundledSet::Euroc => euroc.as_ref().map_err(Clone::clone),
                    BundledSet::Synthetic => synthetic.as_ref().map_err(Clone::clone),
                });
                match set {
                    Ok(c) => return c.apply(prepared),
                    Err(why) => prepared.set_nn_missing(&why),
                }
            }
        }
        #[cfg(not(feature = "torch"))]
        {
            let _ = seq;
            prepared.set_nn_missing("this build has no calibrators (feature `torch`)");
        }
        Ok(())
    })
}

fn eval(args: &EvalArgs) -> Result<()> {
    let sequences = load_sources(&args.sources)?;
    let mut calibrate = calibrator_hook(&args.nn)?;
    let mut report = Report::evaluate(&sequences, &EvalOptions::default(), &mut calibrate, &Bar::new("evaluating"))?;
    let source = match args.bias_source {
        BiasSourceArg::Provided => BiasSource::Provided,
        BiasSourceArg::RawError => BiasSource::RawError,
        BiasSourceArg::NnError => BiasSource::NnError,
    };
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
    if args.json.is_none() && args.markdown.is_none() && args.latex.is_none() && args.csv.is_none() {
        print_summary(&report);
    }
    Ok(())
}

fn output(path: &Path, text: &str) -> Result<()> {
    if path.as_os_str() == "-" {
        std::io::stdout().write_all(text.as_bytes()).context("writing to standard output")?;
    } else {
        write_atomic(path, text.as_bytes())?;
        eprintln!("wrote {}", path.display());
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
