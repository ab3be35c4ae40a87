//! Files given as bytes rather than paths: what a browser hands over (the file picker, a drop on
//! the page, a fetched `?open=` URL), and evaluation reports exported as JSON.
//!
//! Pickers and the browser's file reads are asynchronous, so what they deliver goes into an
//! [`Inbox`] that the app drains every frame ([`take`]); the app then opens them as
//! [`Source::File`](super::workspace::Source): EuRoC zips through the engine, JSON reports as
//! table-only sequences.

use std::sync::{Mutex, OnceLock};

use driftlab_engine::report::Report;

/// One file's name (no folder: browsers do not tell) and contents.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileBytes {
    /// File name, e.g. `V1_01_easy.zip` or `report.json`.
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

/// Files delivered by pickers and browser reads, waiting for the app's next frame.
#[derive(Debug, Default)]
pub struct Inbox {
    files: Mutex<Vec<FileBytes>>,
    errors: Mutex<Vec<String>>,
}

static INBOX: Inbox = Inbox { files: Mutex::new(Vec::new()), errors: Mutex::new(Vec::new()) };
static REPAINT: OnceLock<egui::Context> = OnceLock::new();

/// Wakes `ctx` whenever something arrives in the inbox (set once, by the app's first frame).
pub fn set_repaint(ctx: &egui::Context) {
    let _ = REPAINT.set(ctx.clone());
}

fn wake() {
    if let Some(ctx) = REPAINT.get() {
        ctx.request_repaint();
    }
}

/// Delivers a file to the app.
pub fn push(file: FileBytes) {
    if let Ok(mut files) = INBOX.files.lock() {
        files.push(file);
    }
    wake();
}

/// Delivers a failure to read a file (shown in the message bar).
pub fn push_error(text: String) {
    if let Ok(mut errors) = INBOX.errors.lock() {
        errors.push(text);
    }
    wake();
}

/// Takes what arrived since the last call: files, and messages about files that could not be read.
pub fn take() -> (Vec<FileBytes>, Vec<String>) {
    let files = INBOX.files.lock().map(|mut f| std::mem::take(&mut *f)).unwrap_or_default();
    let errors = INBOX.errors.lock().map(|mut e| std::mem::take(&mut *e)).unwrap_or_default();
    (files, errors)
}

/// Whether `name` is an evaluation report (`driftlab eval --json`) rather than a EuRoC zip.
pub fn is_report(name: &str) -> bool {
    name.rsplit('.').next().is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

/// Parses a report written by `driftlab eval --json`.
pub fn read_report(name: &str, bytes: &[u8]) -> Result<Report, String> {
    let report: Report = serde_json::from_slice(bytes).map_err(|e| {
        format!("{name}: line {}, column {}: not a driftlab evaluation report (`driftlab eval --json`): {e}", e.line(), e.column())
    })?;
    if report.sequences.is_empty() {
        return Err(format!("{name}: the report holds no sequences"));
    }
    Ok(report)
}

/// Asks for files (`extensions`, e.g. `["zip"]`) and delivers them to the inbox: natively with
/// the system dialog, in the browser with its file picker (asynchronously).
pub fn pick(title: &str, extensions: &[&str]) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let paths = rfd::FileDialog::new().set_title(title).add_filter(title, extensions).pick_files().unwrap_or_default();
        for path in paths {
            let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
            match std::fs::read(&path) {
                Ok(bytes) => push(FileBytes { name, bytes }),
                Err(e) => push_error(format!("{}: {e}", path.display())),
            }
        }
    }
    #[cfg(target_arch = "wasm32")]
    {
        let dialog = rfd::AsyncFileDialog::new().set_title(title).add_filter(title, extensions);
        wasm_bindgen_futures::spawn_local(async move {
            for handle in dialog.pick_files().await.unwrap_or_default() {
                let bytes = handle.read().await;
                push(FileBytes { name: handle.file_name(), bytes });
            }
        });
    }
}

/// Reads files dropped on the browser page into the inbox (the web gives names and bytes, no
/// paths). Natively, drops carry paths and the app opens those directly.
#[cfg(target_arch = "wasm32")]
pub fn read_dropped(files: Vec<egui::DroppedFileHandle>) {
    for file in files {
        wasm_bindgen_futures::spawn_local(async move {
            let name = file.path().display().to_string();
            match file.bytes_async().await {
                Ok(bytes) => push(FileBytes { name, bytes }),
                Err(e) => push_error(format!("{name}: the browser could not read the dropped file: {e}")),
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ui::calibrators::NoCalibrators;
    use crate::ui::jobs::Job;
    use crate::ui::workspace::{Opened, Opening, Source};
    use driftlab_engine::dataset::synthetic::SyntheticConfig;
    use driftlab_engine::dataset::LoadOptions;
    use driftlab_engine::report::{evaluate, EvalOptions};
    use driftlab_engine::Prepared;
    use std::sync::Arc;

    #[test]
    fn a_json_report_becomes_table_only_sequences() {
        let seq = driftlab_engine::dataset::synthetic::generate(&SyntheticConfig::default_set()[0]);
        let prepared = Prepared::new(&seq).expect("synthetic flights prepare");
        let report = Report { sequences: vec![evaluate(&seq, &prepared, &EvalOptions::default())], ..Report::default() };
        let bytes = serde_json::to_vec(&report).expect("reports serialise");
        let files = vec![FileBytes { name: "report.json".into(), bytes }, FileBytes { name: "bad.json".into(), bytes: b"{".to_vec() }];
        let mut job = Job::start("test", None, move |obs| open(files, obs));
        let opened = job.wait(std::time::Duration::from_secs(60)).expect("the job ends");
        assert_eq!(opened.sequences.len(), 1);
        let data = &opened.sequences[0];
        assert!(data.from_report() && data.prepared.is_none() && data.curves().is_none());
        assert_eq!(data.name(), seq.name);
        assert_eq!(opened.failed.len(), 1, "{:?}", opened.failed);
        assert!(opened.failed[0].starts_with("bad.json: line 1"), "{}", opened.failed[0]);
    }

    #[test]
    fn a_euroc_zip_in_memory_loads_and_evaluates() {
        let seq = driftlab_engine::dataset::synthetic::generate(&SyntheticConfig::default_set()[0]);
        let dir = tempfile::tempdir().expect("temp dir");
        driftlab_engine::dataset::write_euroc(&seq, &dir.path().join("flight")).expect("write EuRoC");
        let files = vec![FileBytes { name: "flight.zip".into(), bytes: zip_folder(&dir.path().join("flight")) }];
        let mut job = Job::start("test", None, move |obs| open(files, obs));
        let opened = job.wait(std::time::Duration::from_secs(120)).expect("the job ends");
        assert!(opened.failed.is_empty(), "{:?}", opened.failed);
        assert_eq!(opened.sequences.len(), 1);
        assert!(opened.sequences[0].prepared.is_some() && opened.sequences[0].curves().is_some());
        assert_eq!(opened.sequences[0].name(), "flight");
    }

    fn open(files: Vec<FileBytes>, obs: &crate::ui::jobs::JobObserver) -> Opened {
        Opening::new(files.into_iter().map(Source::File).collect(), LoadOptions::default(), Arc::new(NoCalibrators)).run(obs)
    }

    /// A zip of the EuRoC files under `dir` (deflated, as EuRoC ships them).
    fn zip_folder(dir: &std::path::Path) -> Vec<u8> {
        use std::io::Write as _;
        let mut writer = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        for rel in ["mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv"] {
            let bytes = std::fs::read(dir.join(rel)).expect("written above");
            writer.start_file(rel, zip::write::SimpleFileOptions::default()).expect("zip entry");
            writer.write_all(&bytes).expect("zip write");
        }
        writer.finish().expect("zip finish").into_inner()
    }
}
