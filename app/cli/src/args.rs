//! What the subcommands share: where the sequences come from, which calibrators fill NN, the
//! progress bar, and outputs that destroy nothing.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use driftlab_engine::calib::sets::CalibratorSets;
use driftlab_engine::dataset::{self, synthetic::SyntheticConfig, LoadOptions};
use driftlab_engine::files::write_atomic;
use driftlab_engine::outliers::BiasSource;
use driftlab_engine::pipeline;
use driftlab_engine::progress::Observer;
use driftlab_engine::Sequence;
use indicatif::{ProgressBar, ProgressStyle};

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
    let gt_start = seq.truth().map(|gt| gt.timestamp_ns[0]);
    let start = match (seq.imu.as_ref().map(|imu| imu.timestamp_ns[0]), gt_start) {
        (Some(imu), Some(gt)) => imu.max(gt),
        (imu, gt) => imu.or(gt).unwrap_or(0),
    };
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
    let Ok(gt) = &mut seq.ground_truth else { return };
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

/// Loads what the arguments name, printing what was skipped or failed.
pub(crate) fn load_sources(sources: &Sources) -> Result<Vec<Sequence>> {
    Ok(load_sources_checked(sources, false)?.0)
}

/// [`load_sources`], with the recordings that failed to load or have nothing to evaluate, each
/// `name: reason` (printed as skipped); with `strict`, any of them is an error naming it.
pub(crate) fn load_sources_checked(sources: &Sources, strict: bool) -> Result<(Vec<Sequence>, Vec<String>)> {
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
            if seq.truth().is_some_and(|gt| gt.timestamp_ns.len() < 2) || seq.imu.as_ref().is_some_and(|i| i.timestamp_ns.len() < 2) {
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
    sequences.retain(|seq| match seq.imu.as_ref().zip(seq.truth()).map(|(imu, gt)| driftlab_engine::align::overlap(imu, gt)) {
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

/// Says on standard error what the calibrators warned of on sequence `name`.
pub(crate) fn warn(name: &str, calibrators: &pipeline::Outcome) {
    for w in &calibrators.warnings {
        eprintln!("warning: {name}: {w}");
    }
}

/// Says on standard error what the calibrators warned of on a sequence, and refuses a sequence
/// on which a calibrator the run asked for failed.
pub(crate) fn checked(name: &str, calibrators: &pipeline::Outcome) -> Result<()> {
    warn(name, calibrators);
    match calibrators.errors.first() {
        Some((_, e)) => Err(anyhow::anyhow!("{e}").context(format!("calibrating {name}"))),
        None => Ok(()),
    }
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
