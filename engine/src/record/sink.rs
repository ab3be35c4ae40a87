//! Where a recording's messages go: encoded into a temporary file beside the destination
//! ([`crate::files::PendingFile`]), every write's error kept, so that a recording is put in
//! place only when it is whole, and a full disk is said as such (Rerun's own file sink writes
//! the target directly, on a thread that reports only "shut down prematurely").

use std::io::{BufWriter, Write};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use rerun::external::re_log_encoding::{CrateVersion, EncodeError, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

/// The encoder and the first failure, shared by the sink (which the recording stream owns) and
/// the recorder (which finishes the file).
struct State {
    encoder: Option<Encoder<BufWriter<std::fs::File>>>,
    /// The first write that failed: every later message is dropped.
    failed: Option<Failure>,
}

/// Why writing the recording failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Failure {
    /// The device holding the file is full.
    DiskFull,
    /// Any other error, in words.
    Other(String),
}

impl Failure {
    fn of(e: &EncodeError) -> Failure {
        match e {
            EncodeError::Write(io) if crate::files::is_disk_full(io) => Failure::DiskFull,
            other => Failure::Other(other.to_string()),
        }
    }
}

/// The recording stream's sink: encodes each message as it comes (RRD, compressed, with the
/// footer Rerun's file sink writes).
pub(crate) struct CheckedSink(Arc<Mutex<State>>);

/// The recorder's handle on the same file: finishes it.
pub(crate) struct Finisher(Arc<Mutex<State>>);

impl std::fmt::Debug for Finisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Finisher").finish_non_exhaustive()
    }
}

/// A sink writing into `file` and the handle that finishes it.
pub(crate) fn sink(file: std::fs::File) -> Result<(CheckedSink, Finisher), Failure> {
    let encoder =
        Encoder::new_eager(CrateVersion::LOCAL, EncodingOptions::PROTOBUF_COMPRESSED, BufWriter::new(file)).map_err(|e| Failure::of(&e))?;
    let state = Arc::new(Mutex::new(State { encoder: Some(encoder), failed: None }));
    Ok((CheckedSink(state.clone()), Finisher(state)))
}

impl LogSink for CheckedSink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if state.failed.is_some() {
            return;
        }
        if let Some(encoder) = state.encoder.as_mut() {
            if let Err(e) = encoder.append(&msg) {
                state.failed = Some(Failure::of(&e));
            }
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if state.failed.is_none() {
            if let Some(encoder) = state.encoder.as_mut() {
                if let Err(e) = encoder.flush_blocking() {
                    state.failed = Some(Failure::of(&e));
                }
            }
        }
        match &state.failed {
            None => Ok(()),
            Some(Failure::DiskFull) => Err(SinkFlushError::failed("disk full (no space left on the device)")),
            Some(Failure::Other(why)) => Err(SinkFlushError::failed(why.clone())),
        }
    }
}

impl Finisher {
    /// Writes the footer and flushes everything to the file: the first failure, if any.
    pub(crate) fn finish(&self) -> Result<(), Failure> {
        let mut state = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(failed) = &state.failed {
            return Err(failed.clone());
        }
        let Some(mut encoder) = state.encoder.take() else { return Ok(()) };
        encoder.finish().map_err(|e| Failure::of(&e))?;
        let mut writer = encoder.into_inner().map_err(|e| Failure::of(&e))?;
        writer.flush().map_err(|e| Failure::of(&EncodeError::Write(e)))
    }

    /// The failure so far, if any (a write during recording).
    pub(crate) fn failure(&self) -> Option<Failure> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).failed.clone()
    }
}
