//! The `driftlab-torch` helper process: libtorch lives there, out of every other process's
//! start-up. This side finds and runs it; the helper (crate `driftlab-torch`) implements it.
//!
//! # Protocol
//! - `driftlab-torch train REQUEST.json`: trains as [`TrainRequest`] says. Each line on standard
//!   output is a [`Message`] in JSON (an epoch, then the final metadata). A line `cancel` on
//!   standard input, its end (the parent died), SIGINT or SIGTERM stop it after the current
//!   epoch with the best checkpoint kept. Errors go to standard error; the exit status is not 0.
//! - `driftlab-torch infer MODEL`: `MODEL` a sensor folder (`model.json` + `weights.safetensors`,
//!   run by libtorch) or a TorchScript `model.pt`; reads rows of 6 little-endian f32 (`ã` then
//!   `ω`) on standard input until its end and writes 3 f32 per row (the calibrated signal).
//! - `driftlab-torch export-torchscript SENSOR_DIR OUT.pt`: traces a network for other tools.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::config::{EpochReport, TrainConfig, TrainObserver};
use super::network::Architecture;
use super::weights::ModelMeta;
use crate::error::{Error, Result};
use crate::signals::Sensor;

/// The helper's file name.
pub const HELPER: &str = "driftlab-torch";
/// Environment variable naming the helper to run instead of looking for it.
pub const HELPER_ENV: &str = "DRIFTLAB_TORCH";

/// A training run for the helper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainRequest {
    /// Which calibrator.
    pub sensor: Sensor,
    /// Its network.
    pub architecture: Architecture,
    /// Hyperparameters.
    pub config: TrainConfig,
    /// Training sequences: EuRoC folders, each with the source its metadata should name.
    pub train: Vec<SequenceRef>,
    /// Validation sequences (empty: the default split of the training sequences).
    pub validation: Vec<SequenceRef>,
    /// The gyroscope sensor folder whose output the accelerometer network reads, if any.
    pub gyro: Option<PathBuf>,
    /// The sensor folder to write (`model.json`, `weights.safetensors`).
    pub out: PathBuf,
    /// libtorch threads (all cores when `None`).
    pub threads: Option<usize>,
}

/// A sequence written for the helper to read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceRef {
    /// A EuRoC sequence folder (holding `mav0/`).
    pub path: PathBuf,
    /// Where the sequence came from, as the metadata's data spans record it.
    pub source: String,
}

/// One line of the helper's standard output during training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Message {
    /// An epoch finished.
    Epoch(EpochReport),
    /// Training ended (finished or cancelled) and wrote this metadata.
    Done(Box<ModelMeta>),
}

/// The helper to run: `$DRIFTLAB_TORCH`, else `driftlab-torch` beside this executable (or one
/// folder up, as for test binaries under `deps/`), else on `PATH`.
pub fn locate() -> Result<PathBuf> {
    let exe = std::env::current_exe().ok();
    if let Some(path) = std::env::var_os(HELPER_ENV).map(PathBuf::from) {
        if path.is_file() {
            return Ok(path);
        }
        return Err(Error::Torch(format!(
            "${HELPER_ENV} names {}, which is not a file: training, TorchScript and --engine torch need the {HELPER} helper \
             (build it with `cargo build --release -p {HELPER}`)",
            path.display()
        )));
    }
    let beside = exe.iter().flat_map(|e| e.ancestors().skip(1).take(2)).map(|d| d.join(HELPER));
    let on_path = std::env::var_os("PATH").into_iter().flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>()).map(|d| d.join(HELPER));
    if let Some(found) = beside.chain(on_path).find(|p| p.is_file()) {
        return Ok(found);
    }
    Err(Error::Torch(format!(
        "training, TorchScript and --engine torch need the {HELPER} helper, which links libtorch; it is neither beside {} nor on PATH \
         (build it with `cargo build --release -p {HELPER}`, after `make setup` installed libtorch, or name it in ${HELPER_ENV})",
        exe.map_or_else(|| "this program".to_string(), |e| e.display().to_string())
    )))
}

fn spawn(args: &[&std::ffi::OsStr]) -> Result<Child> {
    spawn_program(&locate()?, args)
}

fn spawn_program(helper: &Path, args: &[&std::ffi::OsStr]) -> Result<Child> {
    Command::new(helper)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::Torch(format!("could not start {}: {e}", helper.display())))
}

/// What a helper that failed said: its exit (a signal names a crash or the out-of-memory
/// killer) and the end of its standard error.
fn failure(status: std::process::ExitStatus, stderr: &str) -> Error {
    let tail: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    let tail = tail[tail.len().saturating_sub(6)..].join("\n");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            let what = match signal {
                9 => "killed (SIGKILL: out of memory?)",
                6 => "aborted (SIGABRT: libtorch failed, or out of memory)",
                11 => "crashed (SIGSEGV)",
                _ => "ended by a signal",
            };
            return Error::Torch(format!(
                "the {HELPER} process {what}, signal {signal}{}",
                if tail.is_empty() { String::new() } else { format!(":\n{tail}") }
            ));
        }
    }
    Error::Torch(format!("the {HELPER} process failed ({status}){}", if tail.is_empty() { String::new() } else { format!(":\n{tail}") }))
}

/// Waits for the helper; an error with what it said unless it succeeded.
fn finish(child: &mut Child, stderr: std::thread::JoinHandle<String>) -> Result<()> {
    let status = child.wait().map_err(|e| Error::Torch(format!("waiting for {HELPER}: {e}")))?;
    let stderr = stderr.join().unwrap_or_default();
    if status.success() {
        Ok(())
    } else {
        Err(failure(status, &stderr))
    }
}

fn read_stderr(child: &mut Child) -> std::thread::JoinHandle<String> {
    let mut stderr = child.stderr.take();
    std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(e) = stderr.as_mut() {
            let _ = e.read_to_string(&mut s);
        }
        s
    })
}

/// Runs the network of `model` (a sensor folder or a TorchScript file) in the helper.
pub fn infer(model: &Path, sensor: Sensor, inputs: &[[f32; 6]]) -> Result<Vec<[f32; 3]>> {
    let mut child = spawn(&["infer".as_ref(), model.as_os_str(), "--sensor".as_ref(), sensor.key().as_ref()])?;
    let stderr = read_stderr(&mut child);
    let bytes: Vec<u8> = inputs.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    let mut stdin = child.stdin.take();
    // Written from a thread: the helper's output fills its pipe while the input is still coming.
    let writer = std::thread::spawn(move || stdin.as_mut().map(|s| s.write_all(&bytes)));
    let mut out = Vec::new();
    if let Some(s) = child.stdout.as_mut() {
        s.read_to_end(&mut out).map_err(|e| Error::Torch(format!("reading the {HELPER} output: {e}")))?;
    }
    let _ = writer.join();
    finish(&mut child, stderr)?;
    let values: Vec<f32> = out.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    Ok(values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Traces driftlab's network of `sensor_dir` into a TorchScript module at `out`.
pub fn export_torchscript(sensor_dir: &Path, out: &Path) -> Result<()> {
    let mut child = spawn(&["export-torchscript".as_ref(), sensor_dir.as_os_str(), out.as_os_str()])?;
    let stderr = read_stderr(&mut child);
    drop(child.stdin.take());
    finish(&mut child, stderr)
}

/// Trains in the helper as `request` says, telling `observer` of each epoch and cancelling
/// when it asks; returns the metadata written. A helper that crashes or runs out of memory is
/// an error with what it said; the best checkpoint it wrote before stays in `request.out`.
pub fn train(request: &TrainRequest, observer: &dyn TrainObserver) -> Result<ModelMeta> {
    train_with(&locate()?, request, observer)
}

/// As [`train`], with the helper program given.
pub fn train_with(program: &Path, request: &TrainRequest, observer: &dyn TrainObserver) -> Result<ModelMeta> {
    let dir = tempfile::tempdir().map_err(|e| Error::io("temporary folder", e))?;
    let request_path = dir.path().join("request.json");
    let json = serde_json::to_vec_pretty(request).map_err(|e| Error::Torch(e.to_string()))?;
    std::fs::write(&request_path, json).map_err(|e| Error::io(request_path.display(), e))?;
    let mut child = spawn_program(program, &["train".as_ref(), request_path.as_os_str()])?;
    let stderr = read_stderr(&mut child);
    let (tx, rx) = std::sync::mpsc::channel();
    let stdout = child.stdout.take();
    let reader = std::thread::spawn(move || {
        for line in stdout.map(BufReader::new).into_iter().flat_map(|r| r.lines()) {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut stdin = child.stdin.take();
    let mut done = None;
    let mut protocol_error = None;
    loop {
        if observer.cancelled() {
            if let Some(mut s) = stdin.take() {
                let _ = s.write_all(b"cancel\n");
            }
        }
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(line) => match serde_json::from_str::<Message>(&line) {
                Ok(Message::Epoch(report)) => observer.epoch(&report),
                Ok(Message::Done(meta)) => done = Some(*meta),
                Err(e) => protocol_error = Some(format!("unexpected line from {HELPER}: {line:?} ({e})")),
            },
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    drop(stdin);
    let _ = reader.join();
    finish(&mut child, stderr)?;
    if let Some(e) = protocol_error {
        return Err(Error::Torch(e));
    }
    done.ok_or_else(|| Error::Torch(format!("{HELPER} ended without reporting the model it wrote")))
}
