//! Files given as bytes rather than paths: what a browser hands over (the file picker, a drop on
//! the page, a fetched `?open=` URL), and evaluation reports exported as JSON.
//!
//! Pickers and the browser's file reads are asynchronous, so what they deliver goes into an
//! [`Inbox`] that the app drains every frame ([`take`]); the app then opens them as
//! [`Source::File`](crate::model::workspace::Source): EuRoC zips through the engine, JSON reports as
//! table-only sequences. Calibrator model folders arrive the same way (a zip of one, or its files
//! loose: a browser hands over no folders); [`sort`] tells them apart for the calibrators.

use std::io::Read as _;
use std::sync::{Mutex, OnceLock};

use driftlab_engine::calib::weights::{META_FILE, WEIGHTS_FILE};
use driftlab_engine::calib::TORCHSCRIPT_FILE;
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

/// Delivers files together, so that the app sorts them in one frame: the loose files of one
/// model folder (each sensor's `model.json` and `weights.safetensors`) must meet to pair up.
pub fn push_all(new: Vec<FileBytes>) {
    if new.is_empty() {
        return;
    }
    if let Ok(mut files) = INBOX.files.lock() {
        files.extend(new);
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

/// A calibrator model folder given as files, `(path, bytes)` as
/// [`Calibrators::from_files`](driftlab_engine::calib::Calibrators::from_files) takes them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelFiles {
    /// What messages call it: the zip's name, or "model files" for loose ones.
    pub name: String,
    /// Paths inside the folder or zip (`<anything>/gyro/model.json`), or bare names when loose.
    pub files: Vec<(String, Vec<u8>)>,
}

/// What arrived, sorted by what it is.
#[derive(Debug, Default)]
pub struct Sorted {
    /// EuRoC zips and evaluation reports (and anything unknown, which the loader names as such).
    pub open: Vec<FileBytes>,
    /// Calibrator model folders.
    pub models: Vec<ModelFiles>,
    /// Files that could not be sorted: `file: reason`.
    pub failed: Vec<String>,
}

/// Whether `path` names a file of a model folder (`model.json`, `weights.safetensors`, `model.pt`).
pub fn is_model_file(path: &str) -> bool {
    let base = path.rsplit(['/', '\\']).next().unwrap_or(path);
    [META_FILE, WEIGHTS_FILE, TORCHSCRIPT_FILE].contains(&base)
}

fn is_zip(name: &str) -> bool {
    name.rsplit('.').next().is_some_and(|e| e.eq_ignore_ascii_case("zip"))
}

/// Sorts files that arrived together: a zip holding model files and no `mav0/` is a model
/// folder (a EuRoC zip always holds `mav0/`); loose model files together are one model folder
/// (the engine pairs each `model.json` with its weights by checksum); the rest is opened as data.
pub fn sort(files: Vec<FileBytes>) -> Sorted {
    let mut sorted = Sorted::default();
    let mut loose = Vec::new();
    for file in files {
        if is_model_file(&file.name) {
            loose.push((file.name, file.bytes));
        } else if is_zip(&file.name) {
            match model_zip_entries(&file.name, &file.bytes) {
                Ok(Some(model)) => sorted.models.push(model),
                Ok(None) => sorted.open.push(file),
                Err(e) => sorted.failed.push(e),
            }
        } else {
            sorted.open.push(file);
        }
    }
    if !loose.is_empty() {
        sorted.models.push(ModelFiles { name: "model files".into(), files: loose });
    }
    sorted
}

/// The model folder in the zip `bytes` named `name`, or `None` when it is none (a EuRoC zip, or
/// not a zip at all: the dataset loader then says what is wrong with it).
fn model_zip_entries(name: &str, bytes: &[u8]) -> Result<Option<ModelFiles>, String> {
    let Ok(mut archive) = zip::ZipArchive::new(std::io::Cursor::new(bytes)) else { return Ok(None) };
    let names: Vec<String> = archive.file_names().map(str::to_string).collect();
    if !is_model_listing(&names) {
        return Ok(None);
    }
    let mut files = Vec::new();
    for entry_name in names.into_iter().filter(|n| is_model_file(n)) {
        let mut entry = archive.by_name(&entry_name).map_err(|e| format!("{name}: {entry_name}: {e}"))?;
        let mut contents = Vec::with_capacity(usize::try_from(entry.size()).unwrap_or(0));
        entry.read_to_end(&mut contents).map_err(|e| format!("{name}: {entry_name}: cannot unpack: {e}"))?;
        files.push((entry_name, contents));
    }
    Ok(Some(ModelFiles { name: name.to_string(), files }))
}

/// Whether a zip's entry names are a model folder's: model files, and no EuRoC `mav0/`.
fn is_model_listing(names: &[String]) -> bool {
    let euroc = names.iter().any(|n| n.split('/').any(|part| part == "mav0"));
    !euroc && names.iter().any(|n| is_model_file(n))
}

/// Paths dropped on the native window: model folders, to load into the calibrators (returned
/// first); zipped models, read into the inbox as the browser's are (a read that fails is an
/// inbox error); and the rest, to open (returned second).
#[cfg(not(target_arch = "wasm32"))]
pub fn route_dropped(paths: Vec<std::path::PathBuf>) -> (Vec<std::path::PathBuf>, Vec<std::path::PathBuf>) {
    let (models, data): (Vec<_>, Vec<_>) = paths.into_iter().partition(|p| is_model_folder(p) || is_model_zip(p));
    let mut folders = Vec::new();
    for path in models {
        if path.is_dir() {
            folders.push(path);
            continue;
        }
        let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        match std::fs::read(&path) {
            Ok(bytes) => push(FileBytes { name, bytes }),
            Err(e) => push_error(format!("{}: {e}", path.display())),
        }
    }
    (folders, data)
}

/// Whether the zip at `path` is a model folder rather than a EuRoC sequence (reads only its
/// directory): a dropped path is opened as data otherwise.
#[cfg(not(target_arch = "wasm32"))]
pub fn is_model_zip(path: &std::path::Path) -> bool {
    if !is_zip(&path.to_string_lossy()) {
        return false;
    }
    let listing = std::fs::File::open(path).ok().and_then(|f| zip::ZipArchive::new(f).ok());
    listing.is_some_and(|a| is_model_listing(&a.file_names().map(str::to_string).collect::<Vec<_>>()))
}

/// Whether the folder at `path` is a calibrator model folder (`gyro/` or `acc/` holding a model).
#[cfg(not(target_arch = "wasm32"))]
pub fn is_model_folder(path: &std::path::Path) -> bool {
    ["gyro", "acc"].iter().any(|s| [META_FILE, TORCHSCRIPT_FILE].iter().any(|f| path.join(s).join(f).is_file()))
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
        let mut files = Vec::new();
        for path in paths {
            let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
            match std::fs::read(&path) {
                Ok(bytes) => files.push(FileBytes { name, bytes }),
                Err(e) => push_error(format!("{}: {e}", path.display())),
            }
        }
        push_all(files);
    }
    #[cfg(target_arch = "wasm32")]
    {
        let dialog = rfd::AsyncFileDialog::new().set_title(title).add_filter(title, extensions);
        wasm_bindgen_futures::spawn_local(async move {
            let mut files = Vec::new();
            for handle in dialog.pick_files().await.unwrap_or_default() {
                let bytes = handle.read().await;
                files.push(FileBytes { name: handle.file_name(), bytes });
            }
            push_all(files);
        });
    }
}

/// Reads files dropped on the browser page into the inbox (the web gives names and bytes, no
/// paths). Natively, drops carry paths and the app opens those directly.
#[cfg(target_arch = "wasm32")]
pub fn read_dropped(files: Vec<egui::DroppedFileHandle>) {
    if files.is_empty() {
        return;
    }
    // One read for the whole drop, delivered together (see `push_all`).
    wasm_bindgen_futures::spawn_local(async move {
        let mut read = Vec::new();
        for file in files {
            let name = file.path().display().to_string();
            match file.bytes_async().await {
                Ok(bytes) => read.push(FileBytes { name, bytes }),
                Err(e) => push_error(format!("{name}: the browser could not read the dropped file: {e}")),
            }
        }
        push_all(read);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::calibrators::CalibratorBackend as _;
    use crate::model::calibrators::NoCalibrators;
    use crate::model::workspace::{Opened, Opening, Source};
    use crate::platform::jobs::Job;
    use driftlab_engine::dataset::synthetic::SyntheticConfig;
    use driftlab_engine::dataset::LoadOptions;
    use driftlab_engine::report::{evaluate, EvalOptions};
    use driftlab_engine::Prepared;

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

    /// The bundled EuRoC networks as a model folder in a zip (`<folder>/gyro/model.json` …),
    /// the way a user zips one.
    fn model_zip(folder: &str) -> Vec<u8> {
        use std::io::Write as _;
        let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/calib");
        let mut writer = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        for rel in ["gyro/model.json", "gyro/weights.safetensors", "acc/model.json", "acc/weights.safetensors"] {
            let bytes = std::fs::read(assets.join(rel)).expect("bundled networks");
            writer.start_file(format!("{folder}/{rel}"), zip::write::SimpleFileOptions::default()).expect("zip entry");
            writer.write_all(&bytes).expect("zip write");
        }
        writer.finish().expect("zip finish").into_inner()
    }

    #[test]
    fn model_zips_and_loose_model_files_are_told_apart_from_sequences() {
        let seq = driftlab_engine::dataset::synthetic::generate(&SyntheticConfig::default_set()[0]);
        let dir = tempfile::tempdir().expect("temp dir");
        driftlab_engine::dataset::write_euroc(&seq, &dir.path().join("flight")).expect("write EuRoC");
        let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/calib/gyro");
        let loose = |name: &str| FileBytes { name: name.into(), bytes: std::fs::read(assets.join(name)).expect("bundled gyro") };
        let sorted = sort(vec![
            FileBytes { name: "flight.zip".into(), bytes: zip_folder(&dir.path().join("flight")) },
            FileBytes { name: "euroc_model.zip".into(), bytes: model_zip("euroc_model") },
            FileBytes { name: "report.json".into(), bytes: b"{}".to_vec() },
            loose("model.json"),
            loose("weights.safetensors"),
        ]);
        assert!(sorted.failed.is_empty(), "{:?}", sorted.failed);
        let opened: Vec<&str> = sorted.open.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(opened, ["flight.zip", "report.json"]);
        assert_eq!(sorted.models.len(), 2);
        assert_eq!(sorted.models[0].name, "euroc_model.zip");
        assert_eq!(sorted.models[0].files.len(), 4);
        assert_eq!(sorted.models[1].files.len(), 2, "the loose files are one folder");

        // Both load: the zip's as a gyroscope and accelerometer pair, the loose gyroscope alone.
        let backend = crate::model::calibrators::NnCalibrators::pretrained();
        use crate::model::calibrators::CalibratorBackend as _;
        let zip = &sorted.models[0];
        backend.load_files(&zip.name, &zip.files).expect("the zipped folder loads");
        assert_eq!(backend.loaded().len(), 2);
        let loose = &sorted.models[1];
        backend.load_files(&loose.name, &loose.files).expect("the loose files load");
        assert_eq!(backend.loaded().len(), 1);
    }

    fn open(files: Vec<FileBytes>, obs: &crate::platform::jobs::JobObserver) -> Opened {
        Opening::new(files.into_iter().map(Source::File).collect(), LoadOptions::default(), NoCalibrators.calibrator_sets()).run(obs)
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
