//! `driftlab train`: trains a calibrator (METHOD.md §5) in the `driftlab-torch` helper and
//! writes its model folder, with a progress bar; Ctrl-C stops after the current epoch and keeps
//! the best checkpoint.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use driftlab_engine::calib::helper::{self, SequenceRef, TrainRequest};
use driftlab_engine::calib::{Architecture, Calibrators, Engine, EpochReport, TrainConfig, TrainObserver};
use driftlab_engine::progress::CancelFlag;
use driftlab_engine::{Sensor, Sequence};
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::{load_sources, Sources};

/// Which calibrator to train.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SensorArg {
    /// The gyroscope calibrator (DIG).
    Gyro,
    /// The accelerometer calibrator (Liu et al.).
    Acc,
}

/// Arguments of `driftlab train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    sources: Sources,
    /// Which calibrator to train.
    #[arg(long, value_enum)]
    sensor: SensorArg,
    /// Training sequences, comma-separated (their first --train-span seconds train, the rest validate, unless --val is given).
    #[arg(long, value_delimiter = ',', required = true)]
    train: Vec<String>,
    /// Validation sequences, comma-separated (then the training sequences train whole).
    #[arg(long, value_delimiter = ',')]
    val: Vec<String>,
    /// Epochs, one optimiser step each (DIG: 1800).
    #[arg(long)]
    epochs: Option<usize>,
    /// libtorch threads of the helper (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of initialisation, windows and augmentation: the same seed and threads give the same weights.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Calibrator folder: writes OUT/gyro/ or OUT/acc/. The accelerometer network reads OUT/gyro/'s output where it exists.
    #[arg(long)]
    out: PathBuf,
    /// Accelerometer: feed the raw angular rate even where OUT/gyro/ exists.
    #[arg(long)]
    raw_gyro: bool,
    /// Samples per training window (default 16000, cut to the shortest training span).
    #[arg(long)]
    window: Option<usize>,
    /// Seconds of each training sequence that train in the default split (default 90).
    #[arg(long)]
    train_span: Option<f64>,
    /// Validate and checkpoint every this many epochs (default 10).
    #[arg(long)]
    validate_every: Option<usize>,
    /// Accelerometer loss: samples per segment `t` (default 50).
    #[arg(long)]
    segment: Option<i64>,
    /// Accelerometer loss: weight λ1 of the squared mean error (default 1).
    #[arg(long)]
    lambda_mean: Option<f64>,
    /// Accelerometer loss: weight λ2 of the error variance (default 1).
    #[arg(long)]
    lambda_variance: Option<f64>,
}

struct Progress {
    bar: ProgressBar,
    cancel: CancelFlag,
}

impl TrainObserver for Progress {
    fn epoch(&self, r: &EpochReport) {
        self.bar.set_length(r.epochs as u64);
        self.bar.set_position(r.epoch as u64);
        let val = r.validation_loss.map_or(String::new(), |v| format!(" val {v:.5}"));
        self.bar.set_message(format!("lr {:.4} loss {:.5}{val} best {:.5} @{}", r.learning_rate, r.train_loss, r.best_loss, r.best_epoch));
        if let Some(v) = r.validation_loss {
            let line =
                format!("epoch {:>5}: loss {:.5}, validation {v:.5}, {:.2} s/epoch", r.epoch, r.train_loss, r.elapsed_s / r.epoch as f64);
            // A hidden bar (standard error not a terminal) prints nothing: logs still get the figures.
            if self.bar.is_hidden() {
                eprintln!("{line}");
            } else {
                self.bar.println(line);
            }
        }
    }
    fn cancelled(&self) -> bool {
        self.cancel.is_cancelled()
    }
}

fn pick(all: &[Sequence], names: &[String], what: &str) -> Result<Vec<Sequence>> {
    names
        .iter()
        .map(|name| {
            all.iter().find(|s| &s.name == name).cloned().with_context(|| {
                format!("no {what} sequence named {name}; found: {}", all.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "))
            })
        })
        .collect()
}

/// Writes `sequences` in the EuRoC layout under `dir` for the helper to read (numbers in
/// round-trip form: it reads the same values, and so the same data checksums).
pub fn write_for_helper(sequences: &[&Sequence], dir: &Path) -> Result<Vec<SequenceRef>> {
    sequences
        .iter()
        .enumerate()
        .map(|(i, seq)| {
            // The folder's name is the sequence's name, as the metadata records it.
            let path = dir.join(i.to_string()).join(&seq.name);
            driftlab_engine::dataset::write_euroc(seq, &path).with_context(|| format!("writing {} for training", seq.name))?;
            Ok(SequenceRef { path, source: seq.source.clone() })
        })
        .collect()
}

/// Runs `driftlab train`.
pub fn main(args: &TrainArgs) -> Result<()> {
    let sensor = match args.sensor {
        SensorArg::Gyro => Sensor::Gyro,
        SensorArg::Acc => Sensor::Acc,
    };
    let all = load_sources(&args.sources)?;
    let train = pick(&all, &args.train, "training")?;
    let val = pick(&all, &args.val, "validation")?;
    for s in train.iter().chain(&val) {
        if s.imu.is_none() {
            bail!("{} has no IMU data: it cannot train or validate a calibrator", s.name);
        }
    }
    let defaults = TrainConfig::default();
    let mut config = TrainConfig {
        epochs: args.epochs.unwrap_or(defaults.epochs),
        seed: args.seed,
        window: args.window.unwrap_or(defaults.window),
        train_span_s: args.train_span.unwrap_or(defaults.train_span_s),
        validate_every: args.validate_every.unwrap_or(defaults.validate_every),
        ..defaults
    };
    if let Some(t) = args.segment {
        config.acc_loss.segment = t;
    }
    if let Some(l) = args.lambda_mean {
        config.acc_loss.lambda_mean = l;
    }
    if let Some(l) = args.lambda_variance {
        config.acc_loss.lambda_variance = l;
    }
    let gyro_dir = args.out.join(Sensor::Gyro.key());
    let gyro = if sensor == Sensor::Acc && !args.raw_gyro && gyro_dir.is_dir() {
        eprintln!("the accelerometer network reads the angular rate calibrated by {}", gyro_dir.display());
        Some(gyro_dir)
    } else {
        None
    };
    let out = args.out.join(sensor.key());
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    eprintln!(
        "training the {} calibrator on {} ({} epochs, {threads} libtorch threads) into {}",
        sensor.key(),
        args.train.join(", "),
        config.epochs,
        out.display()
    );
    let tmp = tempfile::tempdir().context("a temporary folder for the training data")?;
    let request = TrainRequest {
        sensor,
        architecture: Architecture::for_sensor(sensor),
        config: config.clone(),
        train: write_for_helper(&train.iter().collect::<Vec<_>>(), &tmp.path().join("train"))?,
        validation: write_for_helper(&val.iter().collect::<Vec<_>>(), &tmp.path().join("val"))?,
        gyro,
        out: out.clone(),
        threads: Some(threads),
    };

    let cancel = CancelFlag::default();
    let flag = cancel.clone();
    // A second Ctrl-C (or a handler already set) falls back to the default: the process ends.
    let _ = ctrlc::set_handler(move || {
        if flag.is_cancelled() {
            std::process::exit(130);
        }
        eprintln!("\ncancelling after this epoch; the best checkpoint stays");
        flag.cancel();
    });
    let bar = ProgressBar::new(config.epochs as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("train {}", sensor.key()));
    let progress = Progress { bar, cancel };
    let result = helper::train(&request, &progress);
    progress.bar.finish_and_clear();
    let meta = result.with_context(|| format!("training the {} calibrator", sensor.key()))?;
    let val = meta.final_validation_loss.map_or("no validation data".to_string(), |v| format!("final validation loss {v:.5}"));
    println!(
        "{}: {} epochs in {:.0} s ({:.3} s/epoch), window {} samples; final training loss {:.5}, {val}; kept epoch {} (loss {:.5}){}",
        out.display(),
        meta.epochs,
        meta.training_time_s,
        meta.training_time_s / meta.epochs.max(1) as f64,
        meta.training.window,
        meta.final_train_loss,
        meta.best_epoch,
        meta.best_loss,
        if meta.cancelled { "; cancelled" } else { "" }
    );
    Ok(())
}

/// `driftlab bench --calib DIR`: inference of both networks on a whole sequence, pure Rust
/// against libtorch (in the helper, its start-up timed apart), and seconds per training epoch of
/// each network, on `dataset` or a synthetic flight of EuRoC length.
pub fn bench(dir: &Path, dataset: Option<&Path>, repeat: usize) -> Result<()> {
    use driftlab_engine::dataset::{self, synthetic, LoadOptions};
    use driftlab_engine::Prepared;
    use std::time::{Duration, Instant};

    let seq = match dataset {
        Some(path) => dataset::load_sequence(path, &LoadOptions::default()).with_context(|| format!("loading {}", path.display()))?,
        None => synthetic::generate(&synthetic::SyntheticConfig { duration_s: 145.6, ..synthetic::SyntheticConfig::adis16448(1) }),
    };
    let prepared = Prepared::new(&seq)?;
    let time = |calibrators: &Calibrators| -> Result<(Duration, driftlab_engine::calib::Calibrated)> {
        let mut best = Duration::MAX;
        let mut out = (None, None);
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            out = calibrators.calibrate(&prepared.aligned.gyro_raw, &prepared.aligned.acc_raw)?;
            best = best.min(start.elapsed());
        }
        Ok((best, out))
    };
    let rust = Calibrators::load(dir).with_context(|| format!("loading calibrators from {}", dir.display()))?;
    let (rust_time, rust_out) = time(&rust)?;
    let n = prepared.aligned.len();
    let networks = [rust.gyro.is_some(), rust.acc.is_some()].iter().filter(|&&b| b).count();
    println!("calibrate {} ({n} samples, {networks} networks), pure Rust: {:.1} ms", seq.name, rust_time.as_secs_f64() * 1e3);
    let torch = Calibrators::load_with(dir, Engine::Torch)?;
    // The helper's start-up alone: a run on one sample, each network.
    let start = Instant::now();
    torch.calibrate(&prepared.aligned.gyro_raw[..1], &prepared.aligned.acc_raw[..1])?;
    let startup = start.elapsed();
    let (torch_time, torch_out) = time(&torch)?;
    let diff = |a: &Option<Vec<driftlab_engine::Vec3>>, b: &Option<Vec<driftlab_engine::Vec3>>| {
        a.iter().zip(b).flat_map(|(a, b)| a.iter().zip(b)).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max)
    };
    println!(
        "calibrate {}, libtorch in {} ({networks} processes): {:.1} ms, of which start-up about {:.1} ms; pure Rust takes {:.2}× its time, {:.2}× without start-up",
        seq.name,
        helper::HELPER,
        torch_time.as_secs_f64() * 1e3,
        startup.as_secs_f64() * 1e3,
        rust_time.as_secs_f64() / torch_time.as_secs_f64(),
        rust_time.as_secs_f64() / (torch_time.saturating_sub(startup)).as_secs_f64().max(1e-9),
    );
    println!(
        "largest difference, pure Rust against libtorch: {:.2e} rad/s (gyro), {:.2e} m/s² (acc)",
        diff(&rust_out.0, &torch_out.0),
        diff(&rust_out.1, &torch_out.1)
    );
    let tmp = tempfile::tempdir().context("temporary folder")?;
    let data = write_for_helper(&[&seq], &tmp.path().join("data"))?;
    for sensor in [Sensor::Gyro, Sensor::Acc] {
        let config = TrainConfig { epochs: 6, validate_every: 1000, ..TrainConfig::default() };
        let gyro = (sensor == Sensor::Acc && rust.gyro.is_some()).then(|| dir.join(Sensor::Gyro.key()));
        let request = TrainRequest {
            sensor,
            architecture: Architecture::for_sensor(sensor),
            config,
            train: data.clone(),
            validation: Vec::new(),
            gyro,
            out: tmp.path().join(sensor.key()),
            threads: Some(2),
        };
        let meta = helper::train(&request, &Silent)?;
        println!(
            "train {} on {} (window {} samples, batch 1, 2 threads): {:.3} s per epoch",
            sensor.key(),
            seq.name,
            meta.training.window,
            meta.training_time_s / meta.epochs as f64
        );
    }
    Ok(())
}

struct Silent;
impl TrainObserver for Silent {}
