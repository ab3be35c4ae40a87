//! `driftlab-torch`: the helper process that holds libtorch (protocol:
//! [`driftlab_engine::calib::helper`]). `driftlab train`, the app's training panel, TorchScript
//! modules and `--engine torch` run it; people need not.

use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use driftlab_engine::calib::helper::{Message, TrainRequest};
use driftlab_engine::calib::weights::META_FILE;
use driftlab_engine::calib::{EpochReport, SensorCalibrator, TrainObserver, TORCHSCRIPT_FILE};
use driftlab_engine::dataset::{load_sequence, LoadOptions};
use driftlab_engine::progress::CancelFlag;
use driftlab_engine::{Error, Result, Sequence};
use driftlab_torch::{rows_tensor, set_threads, torchscript, weights};

#[derive(Parser)]
#[command(name = "driftlab-torch", version, about = "driftlab's libtorch helper: training, TorchScript and libtorch inference")]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train as REQUEST (JSON) says; progress as JSON lines on standard output.
    Train { request: PathBuf },
    /// Run a sensor folder's network (libtorch) or a TorchScript model.pt on f32 rows from standard input.
    Infer {
        model: PathBuf,
        /// The sensor it calibrates (for messages).
        #[arg(long)]
        sensor: String,
    },
    /// Trace a sensor folder's network into a TorchScript module.
    ExportTorchscript { model: PathBuf, out: PathBuf },
}

fn main() -> ExitCode {
    let result = match Args::parse().command {
        Command::Train { request } => train(&request),
        Command::Infer { model, sensor } => infer(&model, &sensor),
        Command::ExportTorchscript { model, out } => weights::load_dir(&model).and_then(|net| torchscript::export(&net, &out)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Each epoch as a JSON line; cancelled by `flag`.
struct Lines(CancelFlag);

impl TrainObserver for Lines {
    fn epoch(&self, report: &EpochReport) {
        say(&Message::Epoch(report.clone()));
    }
    fn cancelled(&self) -> bool {
        self.0.is_cancelled()
    }
}

fn say(message: &Message) {
    let mut out = std::io::stdout().lock();
    if let Ok(line) = serde_json::to_string(message) {
        // A parent that stopped reading is not a reason to stop training: its checkpoint stays.
        let _ = writeln!(out, "{line}").and_then(|()| out.flush());
    }
}

fn train(request_path: &Path) -> Result<()> {
    let text = std::fs::read(request_path).map_err(|e| Error::io(request_path.display(), e))?;
    let request: TrainRequest =
        serde_json::from_slice(&text).map_err(|e| Error::file(request_path.display(), format!("not a training request: {e}")))?;
    let flag = CancelFlag::default();
    // `cancel` on standard input, or its end (the parent is gone), stops after this epoch.
    let stdin_flag = flag.clone();
    std::thread::spawn(move || {
        let stdin = std::io::stdin();
        for line in stdin.lock().lines() {
            match line {
                Ok(l) if l.trim() == "cancel" => break,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        stdin_flag.cancel();
    });
    let signal_flag = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if signal_flag.is_cancelled() {
            std::process::exit(130);
        }
        signal_flag.cancel();
    });
    set_threads(request.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())));
    let load = |refs: &[driftlab_engine::calib::helper::SequenceRef]| -> Result<Vec<Sequence>> {
        refs.iter()
            .map(|r| {
                let mut seq = load_sequence(&r.path, &LoadOptions::default())?;
                seq.source = r.source.clone();
                Ok(seq)
            })
            .collect()
    };
    let (train, validation) = (load(&request.train)?, load(&request.validation)?);
    let gyro = request.gyro.as_deref().map(|d| SensorCalibrator::load(d, driftlab_engine::Sensor::Gyro)).transpose()?;
    let meta = driftlab_torch::train(
        request.sensor,
        &request.architecture,
        &train,
        &validation,
        gyro.as_ref(),
        &request.config,
        &request.out,
        &Lines(flag),
    )?;
    say(&Message::Done(Box::new(meta)));
    Ok(())
}

fn infer(model: &Path, sensor: &str) -> Result<()> {
    let mut bytes = Vec::new();
    std::io::stdin().read_to_end(&mut bytes).map_err(|e| Error::io("standard input", e))?;
    if bytes.len() % 24 != 0 {
        return Err(Error::file("standard input", format!("{} bytes: not rows of 6 f32", bytes.len())));
    }
    let rows: Vec<[f32; 6]> = bytes
        .chunks_exact(24)
        .map(|r| std::array::from_fn(|i| f32::from_le_bytes([r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]])))
        .collect();
    let x = rows_tensor(&rows);
    let out = if model.is_dir() && model.join(META_FILE).exists() {
        let net = weights::load_dir(model)?;
        if net.meta.architecture.sensor.key() != sensor {
            return Err(Error::file(
                model.display(),
                format!("a {} calibrator where a {sensor} one belongs", net.meta.architecture.sensor.key()),
            ));
        }
        tch::no_grad(|| net.net.forward_t(&x, false))
    } else {
        let pt = if model.is_dir() { model.join(TORCHSCRIPT_FILE) } else { model.to_path_buf() };
        torchscript::run(&torchscript::load(&pt)?, &pt, &x)?
    };
    let flat = Vec::<f32>::try_from(out.reshape([-1])).map_err(|e| Error::Torch(e.to_string()))?;
    let bytes: Vec<u8> = flat.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::io::stdout().lock().write_all(&bytes).map_err(|e| Error::io("standard output", e))
}
