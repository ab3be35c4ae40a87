//! `driftlab train`: trains a calibrator (METHOD.md §5) in the `driftlab-torch` helper and
//! writes its model folder, with a progress bar; Ctrl-C stops after the current epoch and keeps
//! the best checkpoint. Its seed loop ([`train_seeds`]) and [`parse_seeds`] are the app's too.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use driftlab_engine::calib::helper::TrainRequest;
use driftlab_engine::calib::static_fit::{self, StaticKind};
use driftlab_engine::calib::{Architecture, EpochReport, ModelMeta, NetInit, SensorCalibrator, TrainConfig, TrainObserver};
use driftlab_engine::progress::CancelFlag;
use driftlab_engine::{Sensor, Sequence};
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::{load_sources, Sources};
use driftlab_gui::platform::training::{parse_seeds, train_seeds, write_for_helper, SeedRun};

/// Which calibrator to train.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SensorArg {
    /// The gyroscope calibrator (DIG).
    Gyro,
    /// The accelerometer calibrator (Liu et al.).
    Acc,
}

/// What kind of calibrator to train.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    /// driftlab's network (gyroscope: DIG; accelerometer: Liu et al.), in the libtorch helper.
    Net,
    /// A constant bias `x̂ = x̃ + b`, by least squares against PGT (pure Rust, milliseconds).
    Bias,
    /// An affine calibration `x̂ = A x̃ + b`: scale, misalignment and bias (pure Rust).
    Affine,
}

/// Where a network starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InitArg {
    /// The papers' initialisation (gyroscope C̃ = 0.05·randn, accelerometer Ĉ = I).
    Identity,
    /// The constant-bias fit on the same training spans: the network learns the residual.
    Bias,
    /// The affine fit on the same training spans: the network learns the residual.
    Affine,
}

/// Arguments of `driftlab train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    sources: Sources,
    /// Which calibrator to train.
    #[arg(long, value_enum)]
    sensor: SensorArg,
    /// What kind: a network, or a static calibration (the baselines a network must beat).
    #[arg(long, value_enum, default_value_t = ModelArg::Net)]
    model: ModelArg,
    /// Train one network per seed (`0-4`, `0,3,7`) into OUT/SENSOR/seedN/: NN is then their
    /// ensemble's mean, and every metric carries the spread over seeds.
    #[arg(long, value_name = "SEEDS", conflicts_with = "seed")]
    seeds: Option<String>,
    /// Where the network starts.
    #[arg(long, value_enum, default_value_t = InitArg::Identity)]
    init: InitArg,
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
    /// Seed of initialisation, windows and augmentation: the same seed and threads give the same weights (default 0).
    #[arg(long)]
    seed: Option<u64>,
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

impl Drop for Progress {
    // A seed's bar goes once its training ends, as it ends: its summary line replaces it.
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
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
    let train_span_s = args.train_span.unwrap_or(TrainConfig::default().train_span_s);
    let kind = match args.model {
        ModelArg::Net => None,
        ModelArg::Bias => Some(StaticKind::Bias),
        ModelArg::Affine => Some(StaticKind::Affine),
    };
    if let Some(kind) = kind {
        if args.seeds.is_some() || args.seed.is_some() || args.init != InitArg::Identity {
            bail!("--model {} is a least-squares fit: it has no seed and no initialisation", kind.key());
        }
        return fit_static(kind, sensor, &train, &val, train_span_s, &args.out);
    }
    let seeds = match &args.seeds {
        Some(spec) => parse_seeds(spec)?,
        None => vec![args.seed.unwrap_or(0)],
    };
    let ensemble = args.seeds.is_some();
    let defaults = TrainConfig::default();
    let mut config = TrainConfig {
        epochs: args.epochs.unwrap_or(defaults.epochs),
        window: args.window.unwrap_or(defaults.window),
        train_span_s,
        validate_every: args.validate_every.unwrap_or(defaults.validate_every),
        init: match args.init {
            InitArg::Identity => NetInit::Identity,
            InitArg::Bias => NetInit::Bias,
            InitArg::Affine => NetInit::Affine,
        },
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
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let tmp = tempfile::tempdir().context("a temporary folder for the training data")?;
    let train_refs = write_for_helper(&train.iter().collect::<Vec<_>>(), &tmp.path().join("train"))?;
    let val_refs = write_for_helper(&val.iter().collect::<Vec<_>>(), &tmp.path().join("val"))?;

    let cancel = CancelFlag::default();
    let flag = cancel.clone();
    // A second Ctrl-C (or a handler already set) falls back to the default: the process ends.
    let _ = ctrlc::set_handler(move || {
        if flag.is_cancelled() {
            std::process::exit(130);
        }
        eprintln!("\ncancelling after this epoch; the best checkpoints stay");
        flag.cancel();
    });
    let sensor_dir = args.out.join(sensor.key());
    let gyro_dir = args.out.join(Sensor::Gyro.key());
    let template = TrainRequest {
        sensor,
        architecture: Architecture::for_sensor(sensor),
        config: config.clone(),
        train: train_refs,
        validation: val_refs,
        gyro: (sensor == Sensor::Acc && !args.raw_gyro && gyro_dir.is_dir()).then_some(gyro_dir),
        out: sensor_dir.clone(),
        threads: Some(threads),
    };
    let observe = |run: &SeedRun| {
        if let Some(dir) = &run.request.gyro {
            eprintln!("the accelerometer network reads the angular rate calibrated by {}", dir.display());
        }
        eprintln!(
            "training the {} calibrator{} on {} ({} epochs, seed {}, start {}, {threads} libtorch threads) into {}",
            sensor.key(),
            if ensemble { format!(", seed {} of {}", run.index + 1, run.count) } else { String::new() },
            args.train.join(", "),
            config.epochs,
            run.seed,
            config.init.key(),
            run.request.out.display()
        );
        let bar = ProgressBar::new(config.epochs as u64);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed_precise} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(if ensemble {
            format!("train {} seed {} ({}/{})", sensor.key(), run.seed, run.index + 1, run.count)
        } else {
            format!("train {}", sensor.key())
        });
        Progress { bar, cancel: cancel.clone() }
    };
    let done = |run: &SeedRun, meta: &ModelMeta| {
        let val = meta.final_validation_loss.map_or("no validation data".to_string(), |v| format!("final validation loss {v:.5}"));
        println!(
            "{}: {} epochs in {:.0} s ({:.3} s/epoch), window {} samples; final training loss {:.5}, {val}; kept epoch {} (loss {:.5}){}",
            run.request.out.display(),
            meta.epochs,
            meta.training_time_s,
            meta.training_time_s / meta.epochs.max(1) as f64,
            meta.training.window,
            meta.final_train_loss,
            meta.best_epoch,
            meta.best_loss,
            if meta.cancelled { "; cancelled" } else { "" }
        );
    };
    let trained = train_seeds(&template, &seeds, ensemble, observe, done)?;
    if let Some(note) = trained.cancel_note() {
        eprintln!("{note}");
    }
    if ensemble {
        let loaded = SensorCalibrator::load(&sensor_dir, sensor).with_context(|| format!("reading back {}", sensor_dir.display()))?;
        println!(
            "{}: an ensemble of {} seeds ({:?}); NN is the mean of their outputs",
            sensor_dir.display(),
            loaded.members().len(),
            loaded.seeds()
        );
    }
    Ok(())
}

/// `driftlab train --model bias|affine`: the least-squares fit, in this process, written as
/// `OUT/SENSOR/model.json`.
fn fit_static(kind: StaticKind, sensor: Sensor, train: &[Sequence], val: &[Sequence], train_span_s: f64, out: &Path) -> Result<()> {
    let meta = static_fit::train(kind, sensor, train, val, train_span_s)?;
    let dir = out.join(sensor.key());
    let fitted = SensorCalibrator::fitted(dir.clone(), meta)?;
    fitted.save(&dir).with_context(|| format!("writing {}", dir.display()))?;
    let Some(m) = fitted.static_meta() else { bail!("not a static calibrator") };
    let f = |v: &[f64; 3]| v.iter().map(|x| format!("{x:.4e}")).collect::<Vec<_>>().join(", ");
    println!(
        "{}: {} fit of the {} on {} intervals in {:.1} ms; offset b [{}] {}; condition number {:.3e}; RMS of the error on training spans [{}] → [{}]{}",
        dir.display(),
        kind.key(),
        sensor.key(),
        m.fit.samples,
        m.training_time_s * 1e3,
        f(&m.offset),
        sensor.unit(),
        m.fit.condition_number,
        f(&m.fit.rms_before),
        f(&m.fit.rms_after),
        match (m.fit.validation_rms_before, m.fit.validation_rms_after) {
            (Some(b), Some(a)) => format!(", on validation spans [{}] → [{}]", f(&b), f(&a)),
            _ => String::new(),
        }
    );
    if kind == StaticKind::Affine {
        println!("  A = {:?}", m.matrix);
    }
    Ok(())
}
