//! "Open in Rerun": records the loaded sequences to a `.rrd` file and opens the external viewer,
//! through the app's Rerun launcher where the build has feature `rerun`.

use std::sync::Arc;

use crate::model::workspace::SequenceData;
use crate::platform::jobs::JobObserver;

/// `Ok` when this build can write Rerun recordings; otherwise why not.
pub fn available() -> Result<(), String> {
    if cfg!(target_arch = "wasm32") {
        Err("Open in Rerun needs the desktop app: the Rerun SDK does not run in the browser".to_string())
    } else if cfg!(feature = "rerun") {
        Ok(())
    } else {
        Err("this build has no Rerun support (feature `rerun`)".to_string())
    }
}

/// Records `entries` (those with IMU data) and opens the viewer; returns what to tell the user.
/// Runs on a worker: writing takes about a second per minute of flight.
#[cfg(feature = "rerun")]
pub fn open(entries: &[Arc<SequenceData>], observer: &JobObserver) -> anyhow::Result<String> {
    use crate::platform::rerun_launch::{self, RecordItem, Viewer};
    let items: Vec<RecordItem<'_>> =
        entries.iter().filter_map(|e| Some(RecordItem { name: e.name(), prepared: e.prepared.as_ref()?, curves: e.curves()? })).collect();
    if items.is_empty() {
        anyhow::bail!("no loaded sequence has IMU data to record");
    }
    let names: Vec<&str> = items.iter().map(|i| i.name).collect();
    let out = rerun_launch::default_recording_path(&names);
    let opened = rerun_launch::open_items(&items, &out, &Viewer::Find, observer)?;
    Ok(opened.message)
}

/// Records `entries` and opens the viewer: unavailable in this build.
#[cfg(not(feature = "rerun"))]
pub fn open(_entries: &[Arc<SequenceData>], _observer: &JobObserver) -> anyhow::Result<String> {
    Err(anyhow::anyhow!(available().err().unwrap_or_default()))
}
