//! The command line: one subcommand per job, each a thin call into the engine.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::{self, synthetic::SyntheticConfig, LoadOptions};
use driftlab_engine::files::write_atomic;
use driftlab_engine::outliers::{BiasSource, OutlierRule};
use driftlab_engine::pipeline;
use driftlab_engine::progress::Observer;
use driftlab_engine::report::{self, EvalOptions, Report};
use driftlab_engine::{allan, Sensor, Sequence, Variant};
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
    /// Allan deviation of every signal's error (or of the raw signal), fitted noise parameters in
    /// continuous-time units, a Kalibr-style imu.yaml.
    Allan(AllanArgs),
    /// Time loading and evaluation on a recording and on synthetic flights of growing length.
    Bench(BenchArgs),
    /// Open the window on EuRoC sequence folders or zips (the same as `driftlab PATH...`).
    Open(OpenArgs),
    /// Draw one of the app's figures without a window (PNG), or write the numbers behind it (CSV).
    Export(crate::export_cmd::ExportArgs),
    /// The seed paper's figure set (its Figs. 3–10) with figures.tex, the tables as LaTeX, and the
    /// reproduction report: the paper's Tables 3–6 and claims beside this run.
    Figures(crate::figures::FiguresArgs),
    /// Write a Rerun recording (.rrd) for time scrubbing: signals, errors, drift and 3D trajectories.
    #[cfg(feature = "rerun")]
    Record(crate::record::RecordArgs),
    /// Train a calibrator (gyroscope: DIG; accelerometer: Liu et al.) and write its model folder.
    Train(crate::train::TrainArgs),
    /// The bias-outlier test over summaries of recordings evaluated apart (`eval --summary`).
    Merge(crate::merge::MergeArgs),
}

#[derive(clap::Args)]
pub(crate) struct Sources {
    /// A EuRoC sequence folder (holding mav0/), its .zip, a ROS 1 .bag or MCAP .mcap file, or a folder of them.
    #[arg(long)]
    pub(crate) dataset: Option<PathBuf>,
    /// The IMU topic of a .bag or .mcap (sensor_msgs/Imu); by default the only one.
    #[arg(long, value_name = "TOPIC")]
    imu_topic: Option<String>,
    /// The ground-truth topic of a .bag or .mcap (PoseStamped, TransformStamped or Odometry); by default the only one.
    #[arg(long, value_name = "TOPIC")]
    pose_topic: Option<String>,
    /// Keep only these sequences (repeatable).
    #[arg(long = "sequence")]
    pub(crate) sequences: Vec<String>,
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
    /// What one zip entry may inflate to before reading stops (a zip bomb): a size (`2GiB`,
    /// `800MB`), a ratio to its compressed size (`1000x`), or both (`2GiB,1000x`); by default
    /// 512 MiB and 100 times (the ratio checked past 16 MiB).
    #[arg(long, value_name = "SIZE,RATIOx", value_parser = parse_inflate)]
    max_inflate: Option<dataset::InflateLimit>,
}

/// `--max-inflate`'s value.
fn parse_inflate(spec: &str) -> std::result::Result<dataset::InflateLimit, String> {
    dataset::InflateLimit::parse(spec)
}

impl Sources {
    /// The files and folders these sources read (the dataset), for [`refuse_onto_inputs`].
    pub(crate) fn inputs(&self) -> Vec<PathBuf> {
        self.dataset.iter().cloned().collect()
    }
}

/// Refuses, before anything is read, an output that is one of the run's inputs (the same file,
/// or a path inside an input folder or zip): `outputs` are `(flag, path)`, `inputs` the run's
/// dataset and calibrator folders.
pub(crate) fn refuse_onto_inputs(outputs: &[(&str, Option<&Path>)], inputs: &[PathBuf]) -> Result<()> {
    let outputs: Vec<(&str, &Path)> = outputs.iter().filter_map(|&(flag, path)| Some((flag, path?))).collect();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    Ok(driftlab_engine::files::refuse_outputs_onto_inputs(&outputs, &inputs)?)
}

/// `seq` cut to `[from_s, to_s]` seconds from its first sample (of IMU and ground truth, the later).
fn crop(seq: &mut Sequence, from_s: f64, to_s: f64) {
    let gt = &mut seq.ground_truth;
    let start = seq.imu.as_ref().map_or(gt.timestamp_ns[0], |imu| imu.timestamp_ns[0].max(gt.timestamp_ns[0]));
    let keep = |t: i64| {
        let s = (t - start) as f64 * 1e-9;
        s >= from_s && s <= to_s
    };
    fn pick<T: Clone>(v: &mut Vec<T>, mask: &[bool]) {
        *v = v.iter().zip(mask).filter(|(_, &k)| k).map(|(x, _)| x.clone()).collect();
    }
    if let Some(imu) = &mut seq.imu {
        let mask: Vec<bool> = imu.timestamp_ns.iter().map(|&t| keep(t)).collect();
        pick(&mut imu.gyro_rad_s, &mask);
        pick(&mut imu.acc_m_s2, &mask);
        imu.timestamp_ns.retain(|&t| keep(t));
    }
    let mask: Vec<bool> = gt.timestamp_ns.iter().map(|&t| keep(t)).collect();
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
    /// Write each sequence's summary for `driftlab merge` here (`-` for standard output): its
    /// mean biases, unit, time and checksums. A recording that fails to load is then an error.
    #[arg(long, value_name = "OUT.json")]
    summary: Option<PathBuf>,
    /// The unit (physical IMU) these recordings were made with, for the summary.
    #[arg(long, value_name = "LABEL", requires = "summary")]
    unit: Option<String>,
}

/// Which networks fill NN: by default the bundled set made for each sequence's IMU (EuRoC's
/// ADIS16448, or the synthetic flights' simulated unit), none for any other IMU.
#[derive(clap::Args)]
pub struct NnArgs {
    /// Calibrators of this folder (DIR/gyro/, DIR/acc/: networks, static fits or seed ensembles;
    /// see `driftlab train`) for every sequence, named NAME (else the folder's name). Repeatable:
    /// each is compared with the others, and the first (or --nn's) fills NN.
    #[arg(long, value_name = "[NAME=]DIR", conflicts_with = "no_calib")]
    pub(crate) calib: Vec<String>,
    /// Which of the --calib calibrators fills NN (by default the first).
    #[arg(long, value_name = "NAME", requires = "calib")]
    pub(crate) nn: Option<String>,
    /// Leave NN empty.
    #[arg(long)]
    pub(crate) no_calib: bool,
    /// What runs driftlab's networks: pure Rust, or libtorch in the driftlab-torch helper (a reference).
    #[arg(long, value_enum, default_value_t = EngineArg::Rust)]
    pub(crate) engine: EngineArg,
}

/// What runs driftlab's networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum EngineArg {
    /// The pure-Rust forward pass, in this process.
    Rust,
    /// libtorch, in the driftlab-torch helper process.
    Torch,
}

impl NnArgs {
    /// The `--calib` folders, for [`refuse_onto_inputs`].
    pub(crate) fn inputs(&self) -> Vec<PathBuf> {
        self.named().map(|named| named.into_iter().map(|(_, dir)| dir).collect()).unwrap_or_default()
    }

    /// The `--calib` folders with their names: `NAME=DIR`, or `DIR` named by its last component.
    pub(crate) fn named(&self) -> Result<Vec<(String, PathBuf)>> {
        let mut out: Vec<(String, PathBuf)> = Vec::new();
        for spec in &self.calib {
            let (name, dir) = match spec.split_once('=') {
                // A path may hold '='; a name is what precedes the first one, when it looks like a name.
                Some((name, dir)) if !name.is_empty() && !name.contains(['/', '\\']) => (name.to_string(), PathBuf::from(dir)),
                _ => {
                    let dir = PathBuf::from(spec);
                    let name = dir.file_name().map_or_else(|| spec.clone(), |n| n.to_string_lossy().to_string());
                    (name, dir)
                }
            };
            if out.iter().any(|(n, _)| *n == name) {
                bail!("two calibrators named {name}: name them apart with --calib NAME=DIR");
            }
            out.push((name, dir));
        }
        if let Some(nn) = &self.nn {
            if !out.iter().any(|(n, _)| n == nn) {
                bail!(
                    "--nn {nn} names none of the --calib calibrators ({})",
                    out.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ")
                );
            }
        }
        Ok(out)
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub(crate) enum BiasSourceArg {
    /// The ground truth's provided biases.
    Provided,
    /// The mean of RAW − PGT.
    #[value(alias = "raw_error")]
    RawError,
    /// The mean of NN − PGT: where the calibrator leaves bias behind.
    #[value(alias = "nn_error")]
    NnError,
}

impl From<BiasSourceArg> for BiasSource {
    fn from(a: BiasSourceArg) -> BiasSource {
        match a {
            BiasSourceArg::Provided => BiasSource::Provided,
            BiasSourceArg::RawError => BiasSource::RawError,
            BiasSourceArg::NnError => BiasSource::NnError,
        }
    }
}

#[derive(clap::Args)]
struct AllanArgs {
    #[command(flatten)]
    sources: Sources,
    /// Of what: each variant's error X − PGT (valid in flight), or the raw signal (static recordings only).
    #[arg(long, value_enum, default_value_t = SignalArg::Error)]
    signal: SignalArg,
    /// Write the curves and fits as JSON here (`-` for standard output).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a Kalibr-style imu.yaml of RAW's fit here (per axis and the worst axis); one sequence.
    #[arg(long)]
    yaml: Option<PathBuf>,
    /// Write one CSV per sequence, sensor and variant, and the fits per sensor, into this folder.
    #[arg(long)]
    csv: Option<PathBuf>,
    #[command(flatten)]
    nn: NnArgs,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SignalArg {
    /// X − PGT of RAW, NN and PB.
    Error,
    /// The raw signal (RAW only).
    Raw,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// A EuRoC sequence with IMU and ground truth (for example V1_01_easy).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Also time the calibrators of this folder: inference on the whole sequence (pure Rust and libtorch), seconds per training epoch.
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
    /// With --ui: summaries in the Fleet view's frames (0: not timed).
    #[arg(long, value_name = "N", default_value_t = 1000)]
    fleet: usize,
    /// Time whole processes instead: `driftlab --version` and `driftlab eval` of --dataset (or of
    /// --sequence of --dataset), this binary against --against, alternating.
    #[arg(long)]
    process: bool,
    /// The other driftlab binary (for example an earlier build) for --process.
    #[arg(long, value_name = "BINARY")]
    against: Option<PathBuf>,
    /// With --process: also time `eval --dataset DATASET --sequence NAME`.
    #[arg(long, value_name = "NAME")]
    sequence: Option<String>,
    /// Runs of each command with --process (minimum and median are reported).
    #[arg(long, default_value_t = 10)]
    runs: usize,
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
        Command::Allan(args) => allan_cmd(&args),
        Command::Bench(args) if args.ui => crate::ui::bench::run(args.frames, args.fleet),
        Command::Bench(args) if args.process => {
            crate::bench::processes(args.against.as_deref(), args.dataset.as_deref(), args.sequence.as_deref(), args.runs)
        }
        Command::Bench(args) => {
            crate::bench::run(heap, args.dataset.as_deref(), args.minutes, args.repeat).and_then(|()| bench_calib(&args))
        }
        Command::Open(args) => crate::ui::run_native(args.paths),
        Command::Export(args) => crate::export_cmd::run(args),
        Command::Figures(args) => crate::figures::run(args),
        #[cfg(feature = "rerun")]
        Command::Record(args) => crate::record::main(&args),
        Command::Train(args) => crate::train::main(&args),
        Command::Merge(args) => crate::merge::run(&args),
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

fn bench_calib(args: &BenchArgs) -> Result<()> {
    match &args.calib {
        Some(dir) => crate::train::bench(dir, args.dataset.as_deref(), args.repeat),
        None => Ok(()),
    }
}

/// Loads what the arguments name, printing what was skipped or failed.
pub(crate) fn load_sources(sources: &Sources) -> Result<Vec<Sequence>> {
    Ok(load_sources_checked(sources, false)?.0)
}

/// [`load_sources`], with the recordings that failed to load or have nothing to evaluate, each
/// `name: reason` (printed as skipped); with `strict`, any of them is an error naming it.
fn load_sources_checked(sources: &Sources, strict: bool) -> Result<(Vec<Sequence>, Vec<String>)> {
    let mut sequences = Vec::new();
    let mut failed = Vec::new();
    // Found in the dataset but left unread because --sequence did not name them.
    let mut unread = Vec::new();
    if let Some(path) = &sources.dataset {
        let options = LoadOptions {
            prefer_poses: sources.prefer_poses,
            imu_topic: sources.imu_topic.clone(),
            pose_topic: sources.pose_topic.clone(),
            only: sources.sequences.clone(),
            max_inflate: sources.max_inflate.unwrap_or_default(),
            ..LoadOptions::default()
        };
        let loaded = dataset::load(path, &options, &Bar::new("loading")).with_context(|| format!("loading {}", path.display()))?;
        if strict && !loaded.failed.is_empty() {
            let failed: Vec<String> = loaded.failed.iter().map(|(what, why)| format!("{what}: {why}")).collect();
            bail!("{} recording{} failed: {}", failed.len(), if failed.len() == 1 { "" } else { "s" }, failed.join("; "));
        }
        for (what, why) in &loaded.failed {
            eprintln!("skipped {what}: {why}");
            failed.push(format!("{what}: {why}"));
        }
        sequences.extend(loaded.sequences);
        unread = loaded.skipped;
    }
    if sources.synthetic || (sources.dataset.is_none() && sources.synthetic_seeds.is_empty()) {
        sequences.extend(SyntheticConfig::default_set().iter().map(dataset::synthetic::generate));
    }
    sequences.extend(sources.synthetic_seeds.iter().map(|&seed| dataset::synthetic::generate(&SyntheticConfig::adis16448(seed))));
    if !sources.sequences.is_empty() {
        let loaded: Vec<&str> = sequences.iter().map(|s| s.name.as_str()).collect();
        for want in &sources.sequences {
            if !loaded.contains(&want.as_str()) {
                let mut found: Vec<&str> = loaded.iter().copied().chain(unread.iter().map(String::as_str)).collect();
                found.sort_unstable();
                found.dedup();
                bail!("no sequence named {want}; found: {}", found.join(", "));
            }
        }
        // The dataset's were filtered before reading; this filters the synthetic ones.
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
    // IMU and ground truth that do not overlap (fewer than two IMU samples inside the ground
    // truth's span, at either end) leave nothing to evaluate: an error for the one sequence
    // asked for, said and skipped among several.
    let mut no_overlap = Vec::new();
    sequences.retain(|seq| match seq.imu.as_ref().map(|imu| driftlab_engine::align::overlap(imu, &seq.ground_truth)) {
        Some(Err(e)) => {
            no_overlap.push((seq.name.clone(), e));
            false
        }
        _ => true,
    });
    if (strict || sequences.is_empty()) && no_overlap.len() == 1 {
        let (name, e) = no_overlap.remove(0);
        bail!("{name}: {e}");
    }
    if strict && !no_overlap.is_empty() {
        let failed: Vec<String> = no_overlap.iter().map(|(name, e)| format!("{name}: {e}")).collect();
        bail!("{} recordings failed: {}", failed.len(), failed.join("; "));
    }
    for (name, e) in &no_overlap {
        eprintln!("skipped {name}: {e}");
        failed.push(format!("{name}: {e}"));
    }
    if sequences.is_empty() {
        bail!("no sequence to evaluate");
    }
    Ok((sequences, failed))
}

/// The calibrator sets of `--calib DIR` for every sequence, none with `--no-calib`, else the
/// bundled sets (the engine's one rule, [`driftlab_engine::calib::sets`], picks which fills NN).
pub(crate) fn calibrator_sets(nn: &NnArgs) -> Result<CalibratorSets> {
    use driftlab_engine::calib::{Calibrators, Engine};
    let engine = match nn.engine {
        EngineArg::Rust => Engine::Rust,
        EngineArg::Torch => Engine::Torch,
    };
    if nn.no_calib {
        return Ok(CalibratorSets::none("--no-calib"));
    }
    let mut given = Vec::new();
    for (name, dir) in nn.named()? {
        let load = || -> driftlab_engine::Result<Calibrators> {
            driftlab_engine::calib::weights::check_folder_files(&dir)?;
            Calibrators::load_with(&dir, engine)
        };
        given.push((name, load().with_context(|| format!("loading calibrators from {}", dir.display()))?));
    }
    if given.is_empty() {
        if engine == Engine::Torch {
            bail!("--engine torch runs the networks of a folder: give it with --calib (the bundled ones are assets/calib and assets/calib/synthetic)");
        }
        return Ok(CalibratorSets::bundled());
    }
    Ok(CalibratorSets::given(given, nn.nn.as_deref()))
}

/// Says on standard error what the calibrators warned of on a sequence, and refuses a sequence
/// on which a calibrator the run asked for failed.
pub(crate) fn checked(name: &str, calibrators: &pipeline::Outcome) -> Result<()> {
    for w in &calibrators.warnings {
        eprintln!("warning: {name}: {w}");
    }
    match calibrators.errors.first() {
        Some((_, e)) => Err(anyhow::anyhow!("{e}").context(format!("calibrating {name}"))),
        None => Ok(()),
    }
}

fn eval(args: &EvalArgs) -> Result<()> {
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

/// One sequence's Allan analysis with what the outputs say about it.
struct AllanSequence {
    name: String,
    source: String,
    rate_hz: f64,
    samples: usize,
    /// Where the IMU lay still ([`driftlab_engine::still`]), from the IMU alone.
    still: Vec<driftlab_engine::still::StillSpan>,
    allan: allan::AllanReport,
}

/// Units of every number `driftlab allan` writes, per sensor: `(adev, N, K, B)`.
fn allan_units(sensor: Sensor) -> (&'static str, &'static str, &'static str, &'static str) {
    match sensor {
        Sensor::Gyro => ("rad/s", "rad/s/√Hz", "rad/s²/√Hz", "rad/s"),
        Sensor::Acc => ("m/s²", "m/s²/√Hz", "m/s³/√Hz", "m/s²"),
    }
}

const ALLAN_CONVENTION: &str = "continuous-time (Kalibr's convention, as imu0/sensor.yaml): noise_density N = discrete-time σ · √Δt, random_walk K = discrete bias step σ / √Δt";
const ALLAN_FIT: &str = "noise_density: the slope −½ line at τ = 1 s; random_walk (bias diffusion): the slope +½ line at τ = 3 s; bias_instability: the minimum / 0.664 (a flicker floor, not a random walk); joint: weighted least squares of σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3";

fn allan_cmd(args: &AllanArgs) -> Result<()> {
    let signal = match args.signal {
        SignalArg::Error => allan::AllanSignal::Error,
        SignalArg::Raw => allan::AllanSignal::Raw,
    };
    let outputs = [("--json", args.json.as_deref()), ("--yaml", args.yaml.as_deref()), ("--csv", args.csv.as_deref())];
    refuse_onto_inputs(&outputs, &[args.sources.inputs(), args.nn.inputs()].concat())?;
    let sequences = load_sources(&args.sources)?;
    let with_imu = sequences.iter().filter(|s| s.imu.is_some()).count();
    if args.yaml.is_some() && with_imu != 1 {
        bail!("--yaml describes one IMU recording, not {with_imu}: pick one with --sequence");
    }
    // The raw signal is RAW's alone: no calibrator to load.
    let sets = match signal {
        allan::AllanSignal::Error => calibrator_sets(&args.nn)?,
        allan::AllanSignal::Raw => CalibratorSets::none("the raw signal's Allan deviation is RAW's alone"),
    };
    let mut results = Vec::new();
    for seq in sequences {
        if seq.imu.is_none() {
            eprintln!("skipped {}: no IMU data", seq.name);
            continue;
        }
        let calibrated = pipeline::Evaluating::new(seq, &sets, &EvalOptions::default()).calibrate(&sets);
        let (seq, prepared) = (&calibrated.sequence, calibrated.prepared.as_ref());
        let prepared = prepared.map_err(|why| anyhow::anyhow!("{why}")).with_context(|| format!("preparing {}", seq.name))?;
        checked(&seq.name, &calibrated.calibrators)?;
        let mut report = allan::of_prepared(prepared, signal);
        report.sensor_yaml = seq.imu_noise.clone();
        for note in &report.gaps {
            eprintln!("note: {}: {note}", seq.name);
        }
        let samples = prepared.gyro.raw.len();
        let still = seq
            .imu
            .as_ref()
            .map(|imu| driftlab_engine::still::still_spans(imu, &driftlab_engine::still::StillRule::default()))
            .unwrap_or_default();
        let still_s = still.iter().fold(0.0, |total, s| total + s.duration_s());
        eprintln!(
            "note: {}: still for {still_s:.1} s in {} span{} (`still_spans` in --json)",
            seq.name,
            still.len(),
            if still.len() == 1 { "" } else { "s" }
        );
        results.push(AllanSequence {
            still,
            name: seq.name.clone(),
            source: seq.source.clone(),
            rate_hz: 1.0 / prepared.aligned.median_dt_s(),
            samples,
            allan: report,
        });
    }
    if results.is_empty() {
        bail!("no sequence with IMU data");
    }
    if let Some(path) = &args.json {
        output(path, &serde_json::to_string_pretty(&allan_json(signal, &results))?)?;
    }
    if let Some(path) = &args.yaml {
        let [one] = results.as_slice() else { bail!("--yaml describes one IMU recording, not {}", results.len()) };
        write_atomic(path, kalibr_yaml(one)?.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &args.csv {
        let written = allan_csv(&results, dir)?;
        eprintln!("wrote {written} CSV files to {}", dir.display());
    }
    if args.json.is_none() && args.yaml.is_none() && args.csv.is_none() {
        print_allan(&results);
    }
    Ok(())
}

fn allan_json(signal: allan::AllanSignal, results: &[AllanSequence]) -> serde_json::Value {
    let units = |sensor: Sensor| {
        let (adev, n, k, b) = allan_units(sensor);
        serde_json::json!({ "adev": adev, "noise_density": n, "random_walk": k, "bias_instability": b })
    };
    serde_json::json!({
        "signal": signal,
        "units": {
            "tau_s": "s",
            "gyro": units(Sensor::Gyro),
            "acc": units(Sensor::Acc),
            "convention": ALLAN_CONVENTION,
            "interval": format!("adev_lo, adev_hi: {:.1} % χ² interval with the NIST SP 1065 equivalent degrees of freedom of the noise the joint fit says dominates at each τ", allan::CONFIDENCE * 100.0),
            "fit": ALLAN_FIT,
            "sensor_yaml": "gyroscope_noise_density rad/s/√Hz, gyroscope_random_walk rad/s²/√Hz, accelerometer_noise_density m/s²/√Hz, accelerometer_random_walk m/s³/√Hz",
        },
        "still_rule": driftlab_engine::still::StillRule::default().describe(),
        "sequences": results.iter().map(|r| serde_json::json!({
            "still_spans": r.still,
            "name": r.name,
            "source": r.source,
            "rate_hz": r.rate_hz,
            "samples": r.samples,
            "allan": r.allan,
        })).collect::<Vec<_>>(),
    })
}

/// Kalibr's `imu.yaml` from RAW's fit: the worst axis as Kalibr's keys, each axis in `_xyz` lists.
fn kalibr_yaml(r: &AllanSequence) -> Result<String> {
    use std::fmt::Write as _;
    let (gyro, acc) = (raw_fit(r, Sensor::Gyro)?, raw_fit(r, Sensor::Acc)?);
    let of = match r.allan.signal {
        allan::AllanSignal::Error => "RAW − PGT (the error in flight: noise and bias, not the motion)",
        allan::AllanSignal::Raw => "the raw signal (valid for a static recording only)",
    };
    let worst = |v: &[f64; 3]| v.iter().copied().fold(0.0, f64::max);
    let list = |v: &[f64; 3]| format!("[{:.6e}, {:.6e}, {:.6e}]", v[0], v[1], v[2]);
    let mut y = String::new();
    let _ = writeln!(y, "# Kalibr-style IMU noise model written by `driftlab allan` for {} ({})", r.name, r.source);
    let _ = writeln!(y, "# From the overlapping Allan deviation of {of}, {} samples at {:.1} Hz.", r.samples, r.rate_hz);
    let _ = writeln!(y, "# Units: {ALLAN_CONVENTION}.");
    let _ = writeln!(y, "# Fits: {ALLAN_FIT}.");
    let _ = writeln!(y, "# Kalibr's keys hold the worst (largest) of the three axes; the *_xyz lists give x, y, z.");
    for (key, value, bound, unit, what) in [
        ("accelerometer_noise_density", &acc.noise_density, &acc.noise_density_bound, "m/s^2/sqrt(Hz)", "white noise N"),
        ("accelerometer_random_walk", &acc.random_walk, &acc.random_walk_bound, "m/s^3/sqrt(Hz)", "bias random walk (diffusion) K"),
        ("gyroscope_noise_density", &gyro.noise_density, &gyro.noise_density_bound, "rad/s/sqrt(Hz)", "white noise N"),
        ("gyroscope_random_walk", &gyro.random_walk, &gyro.random_walk_bound, "rad/s^2/sqrt(Hz)", "bias random walk (diffusion) K"),
    ] {
        let _ = writeln!(y, "{key}: {:.6e}  # [ {unit} ] {what}, continuous-time, worst axis", worst(value));
        let _ =
            writeln!(y, "{key}_xyz: {}  # [ {unit} ] x, y, z{}", list(value), bound_note(bound, "no stretch of that slope in the curve"));
    }
    let _ = writeln!(y, "# Bias instability B (not a Kalibr parameter, and not a random walk): the flat minimum / 0.664.");
    let _ = writeln!(
        y,
        "accelerometer_bias_instability_xyz: {}  # [ m/s^2 ]{}",
        list(&acc.bias_instability),
        bound_note(&acc.bias_instability_bound, FLOOR_NOT_REACHED)
    );
    let _ = writeln!(
        y,
        "gyroscope_bias_instability_xyz: {}  # [ rad/s ]{}",
        list(&gyro.bias_instability),
        bound_note(&gyro.bias_instability_bound, FLOOR_NOT_REACHED)
    );
    if let Some(s) = &r.allan.sensor_yaml {
        let f = |v: Option<f64>| v.map_or("absent".to_string(), |v| format!("{v:.4e}"));
        let _ = writeln!(
            y,
            "# imu0/sensor.yaml (datasheet) says: gyroscope_noise_density {} rad/s/sqrt(Hz), gyroscope_random_walk {} rad/s^2/sqrt(Hz), accelerometer_noise_density {} m/s^2/sqrt(Hz), accelerometer_random_walk {} m/s^3/sqrt(Hz)",
            f(s.gyroscope_noise_density),
            f(s.gyroscope_random_walk),
            f(s.accelerometer_noise_density),
            f(s.accelerometer_random_walk)
        );
    }
    let _ = writeln!(y, "rostopic: /imu0");
    let _ = writeln!(y, "update_rate: {:.1}  # [ Hz ]", r.rate_hz);
    Ok(y)
}

const FLOOR_NOT_REACHED: &str = "the minimum is at an end of the τ grid: no floor reached";

/// `; upper bound only on x, z` where the fit found no stretch of its slope (see [`allan::NoiseFit`]).
fn bound_note(bound: &[bool; 3], why: &str) -> String {
    let axes: Vec<&str> = ["x", "y", "z"].iter().zip(bound).filter(|(_, &b)| b).map(|(a, _)| *a).collect();
    if axes.is_empty() {
        String::new()
    } else {
        format!("; upper bound only on {} ({why})", axes.join(", "))
    }
}

fn curves_of(of: &allan::AllanReport, sensor: Sensor) -> &report::PerVariant<allan::AllanCurve> {
    match sensor {
        Sensor::Gyro => &of.gyro,
        Sensor::Acc => &of.acc,
    }
}

/// RAW's fit of `sensor`, or why there is none.
fn raw_fit(r: &AllanSequence, sensor: Sensor) -> Result<&allan::NoiseFit> {
    let curves = curves_of(&r.allan, sensor);
    let why = curves.missing.get(&Variant::Raw).map_or("absent", String::as_str);
    Ok(&curves.raw.as_ref().with_context(|| format!("{}: no RAW {} curve ({why})", r.name, sensor.key()))?.fit)
}

/// `<sequence>_<sensor>_<variant>.csv` (τ, ADEV and interval per axis) and `fits_<sensor>.csv`.
fn allan_csv(results: &[AllanSequence], dir: &Path) -> Result<usize> {
    use std::fmt::Write as _;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = 0;
    for sensor in Sensor::ALL {
        let (u, un, uk, ub) = allan_units(sensor);
        let mut fits = format!(
            "sequence,variant,axis,noise_density [{un}],random_walk [{uk}],bias_instability [{ub}],joint_noise_density [{un}],joint_bias_instability [{ub}],joint_random_walk [{uk}],noise_density_bound,random_walk_bound,bias_instability_bound\n"
        );
        for r in results {
            let curves = curves_of(&r.allan, sensor);
            for variant in Variant::MEASURED {
                let Some(c) = curves.get(variant) else { continue };
                let mut csv = format!("tau_s [s],adev_x [{u}],adev_y [{u}],adev_z [{u}],adev_lo_x [{u}],adev_lo_y [{u}],adev_lo_z [{u}],adev_hi_x [{u}],adev_hi_y [{u}],adev_hi_z [{u}]\n");
                for i in 0..c.tau_s.len() {
                    let row = [c.adev[i], c.adev_lo[i], c.adev_hi[i]].concat();
                    let _ = writeln!(csv, "{},{}", c.tau_s[i], row.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(","));
                }
                write_atomic(&dir.join(format!("{}_{}_{}.csv", r.name, sensor.key(), variant.key())), csv.as_bytes())?;
                written += 1;
                let f = &c.fit;
                for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                    let _ = writeln!(
                        fits,
                        "{},{},{name},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{}",
                        r.name,
                        variant.key(),
                        f.noise_density[axis],
                        f.random_walk[axis],
                        f.bias_instability[axis],
                        f.joint.noise_density[axis],
                        f.joint.bias_instability[axis],
                        f.joint.random_walk[axis],
                        f.noise_density_bound[axis],
                        f.random_walk_bound[axis],
                        f.bias_instability_bound[axis]
                    );
                }
            }
        }
        write_atomic(&dir.join(format!("fits_{}.csv", sensor.key())), fits.as_bytes())?;
        written += 1;
    }
    Ok(written)
}

fn print_allan(results: &[AllanSequence]) {
    // `<` marks an upper bound (no stretch of the line's slope in the curve).
    let e = |v: &[f64; 3], bound: &[bool; 3]| {
        (0..3).map(|k| format!("{}{:.3e}", if bound[k] { "<" } else { "" }, v[k])).collect::<Vec<_>>().join(" ")
    };
    for r in results {
        let of = match r.allan.signal {
            allan::AllanSignal::Error => "error X − PGT",
            allan::AllanSignal::Raw => "raw signal",
        };
        println!("{} ({of}, {} samples at {:.1} Hz; {ALLAN_CONVENTION})", r.name, r.samples, r.rate_hz);
        for sensor in Sensor::ALL {
            let (_, un, uk, ub) = allan_units(sensor);
            let curves = curves_of(&r.allan, sensor);
            println!(
                "  {:<4} {:<4} {:<33} {:<33} {:<33}",
                sensor.key(),
                "",
                format!("N x y z [{un}]"),
                format!("K x y z [{uk}]"),
                format!("B x y z [{ub}]")
            );
            for variant in Variant::MEASURED {
                match curves.get(variant) {
                    Some(c) => println!(
                        "  {:<4} {:<4} {:<33} {:<33} {:<33}",
                        "",
                        variant.label(),
                        e(&c.fit.noise_density, &c.fit.noise_density_bound),
                        e(&c.fit.random_walk, &c.fit.random_walk_bound),
                        e(&c.fit.bias_instability, &c.fit.bias_instability_bound)
                    ),
                    None => {
                        println!("  {:<4} {:<4} — ({})", "", variant.label(), curves.missing.get(&variant).map_or("absent", String::as_str))
                    }
                }
            }
        }
        if let Some(s) = &r.allan.sensor_yaml {
            let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3e}"));
            println!(
                "  sensor.yaml: gyro N {} rad/s/√Hz, K {} rad/s²/√Hz; acc N {} m/s²/√Hz, K {} m/s³/√Hz",
                f(s.gyroscope_noise_density),
                f(s.gyroscope_random_walk),
                f(s.accelerometer_noise_density),
                f(s.accelerometer_random_walk)
            );
        }
    }
    println!(
        "(N: slope −½ line at τ = 1 s; K: slope +½ line at τ = 3 s; B: minimum / 0.664; <: upper bound only; --json - for the curves)"
    );
}

/// Writes `text` to `path` atomically, or to standard output for `-`.
pub(crate) fn output(path: &Path, text: &str) -> Result<()> {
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
