//! "Open in Rerun": writes a `.rrd` recording of the given sequences and opens it in the
//! external Rerun viewer (the app does not embed the viewer). Where no viewer is installed the
//! recording is still saved, and the message says where it is and how to open it.
//!
//! Writing takes about a second per minute of flight: call these from a worker thread.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use driftlab_engine::progress::Observer;
use driftlab_engine::record::{RecordOptions, Recorder, RecordingSummary};
use driftlab_engine::report::Curves;
use driftlab_engine::Prepared;

/// The viewer version matching the SDK that writes the recordings.
pub const VIEWER_VERSION: &str = "0.36.3";

/// The viewer inside the project, as `make setup` installs it.
pub const PROJECT_VIEWER: &str = ".tools/rerun/bin/rerun";

/// Where the viewer's gRPC server listens. The viewer always starts one (for SDKs to stream
/// to), on `0.0.0.0` unless told otherwise: anyone on the network could then read the
/// recording. Loopback keeps it on this machine.
pub const VIEWER_BIND: &str = "127.0.0.1";

/// Environment variable naming a viewer to use instead of looking for one.
pub const VIEWER_ENV: &str = "DRIFTLAB_RERUN";

/// Which viewer to open a recording with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Viewer {
    /// Look for one: [`VIEWER_ENV`], then [`PROJECT_VIEWER`] (under the working directory, then
    /// under the project this binary was built from), then `rerun` on `PATH`.
    Find,
    /// This executable.
    At(PathBuf),
    /// Only save the recording.
    SaveOnly,
}

/// One sequence to record: its signals and the curves of its evaluation.
#[derive(Debug, Clone, Copy)]
pub struct RecordItem<'a> {
    /// Sequence name, the root of its entity paths.
    pub name: &'a str,
    /// Aligned signals, with NN where a calibrator ran.
    pub prepared: &'a Prepared,
    /// The evaluation's curves of the same `prepared` (`EvalOptions { curves: true, .. }`).
    pub curves: &'a Curves,
}

/// What happened.
#[derive(Debug, Clone)]
pub struct Opened {
    /// The recording written.
    pub recording: RecordingSummary,
    /// The viewer started, if one was.
    pub viewer: Option<PathBuf>,
    /// What to tell the user: where the file is, whether the viewer opened it, or how to open it.
    pub message: String,
}

/// Where a recording of `names` goes by default: the system's temporary folder, `driftlab/`,
/// one file per set of names and moment.
pub fn default_recording_path(names: &[&str]) -> PathBuf {
    let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let mut stem: String = names.join("+").chars().map(|c| if c.is_ascii_alphanumeric() || "_-+".contains(c) { c } else { '_' }).collect();
    if stem.is_empty() {
        stem.push_str("recording");
    }
    stem.truncate(80);
    std::env::temp_dir().join("driftlab").join(format!("{stem}-{stamp}.rrd"))
}

/// Records `items` into `out` and opens the file with `viewer`.
pub fn open_items(items: &[RecordItem<'_>], out: &Path, viewer: &Viewer, observer: &dyn Observer) -> Result<Opened> {
    create_parent(out)?;
    let names: Vec<&str> = items.iter().map(|i| i.name).collect();
    let mut recorder = Recorder::create(out, &format!("driftlab: {}", names.join(", ")), RecordOptions::default())?;
    for item in items {
        recorder.add(item.name, item.prepared, item.curves, observer).with_context(|| format!("recording {}", item.name))?;
    }
    let recording = recorder.finish()?;
    Ok(launch(recording, viewer))
}

fn create_parent(out: &Path) -> Result<()> {
    match out.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display())),
        _ => Ok(()),
    }
}

/// Opens a written recording with `viewer`; never fails, since the file is saved either way.
pub fn launch(recording: RecordingSummary, viewer: &Viewer) -> Opened {
    let path = recording.path.display().to_string();
    let saved = format!("Saved the recording to {path} ({}).", human_bytes(recording.bytes));
    let how = format!(
        "Open it with `rerun {path}`: the viewer is `pip install rerun-sdk=={VIEWER_VERSION}`, or `make setup` in the project, which installs it into {PROJECT_VIEWER}."
    );
    let exe = match viewer {
        Viewer::SaveOnly => return Opened { recording, viewer: None, message: format!("{saved}\n{how}") },
        Viewer::At(exe) => Some(exe.clone()),
        Viewer::Find => find_viewer(),
    };
    let Some(exe) = exe else {
        let message = format!("{saved}\nNo Rerun viewer found ({VIEWER_ENV}, {PROJECT_VIEWER}, `rerun` on PATH). {how}");
        return Opened { recording, viewer: None, message };
    };
    match spawn(&exe, &recording.path) {
        Ok(()) => {
            let mut message = format!("{saved}\nOpened in the Rerun viewer ({}).", exe.display());
            if let Some(version) = viewer_version(&exe).filter(|v| v != VIEWER_VERSION) {
                message.push_str(&format!(
                    " That viewer is version {version}, the recording was written for {VIEWER_VERSION}: if it does not open, install the matching viewer."
                ));
            }
            Opened { recording, viewer: Some(exe), message }
        }
        Err(e) => Opened {
            recording,
            viewer: None,
            message: format!("{saved}\nThe Rerun viewer ({}) did not start: {e:#}.\n{how}", exe.display()),
        },
    }
}

/// The viewer [`Viewer::Find`] would use, if there is one.
pub fn find_viewer() -> Option<PathBuf> {
    if let Some(exe) = std::env::var_os(VIEWER_ENV) {
        return Some(PathBuf::from(exe));
    }
    let built_in = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(PROJECT_VIEWER);
    let path_dirs = std::env::var_os("PATH").map(|p| std::env::split_paths(&p).collect::<Vec<_>>()).unwrap_or_default();
    [PathBuf::from(PROJECT_VIEWER), built_in].into_iter().chain(path_dirs.into_iter().map(|d| d.join("rerun"))).find(|p| is_executable(p))
}

fn is_executable(path: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(path) else { return false };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        meta.is_file() && meta.permissions().mode() & 0o111 != 0
    }
    #[cfg(not(unix))]
    {
        meta.is_file()
    }
}

/// `0.36.3` from `rerun --version` (`rerun-cli 0.36.3 (…)`).
pub fn viewer_version(exe: &Path) -> Option<String> {
    let out = Command::new(exe).arg("--version").stdin(Stdio::null()).stderr(Stdio::null()).output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().find_map(|l| l.strip_prefix("rerun-cli ")).and_then(|rest| rest.split_whitespace().next()).map(str::to_string)
}

/// The viewer's command line for opening `rrd`: its server bound to [`VIEWER_BIND`].
pub fn viewer_args(rrd: &Path) -> Vec<OsString> {
    vec!["--bind".into(), VIEWER_BIND.into(), rrd.as_os_str().to_owned()]
}

/// Starts the viewer on `rrd`, detached; fails if it cannot start or quits at once with an
/// error (no display, a broken install), quoting the end of what it printed.
fn spawn(exe: &Path, rrd: &Path) -> Result<()> {
    let log_path = std::env::temp_dir().join("driftlab-rerun-viewer.log");
    let log = std::fs::File::create(&log_path).with_context(|| format!("creating {}", log_path.display()))?;
    let mut child = Command::new(exe)
        .args(viewer_args(rrd))
        .stdin(Stdio::null())
        .stdout(log.try_clone().with_context(|| format!("opening {}", log_path.display()))?)
        .stderr(log)
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        match child.try_wait() {
            Ok(Some(status)) if !status.success() => {
                let printed = std::fs::read_to_string(&log_path).unwrap_or_default();
                let tail: Vec<&str> = printed.lines().rev().take(3).collect::<Vec<_>>().into_iter().rev().collect();
                anyhow::bail!("it exited with {status}: {} (whole output in {})", tail.join(" / "), log_path.display());
            }
            Ok(Some(_)) => return Ok(()),
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(e).context("waiting for the viewer"),
        }
    }
    // Reap it when the user closes it, so that it leaves no zombie behind.
    std::thread::spawn(move || child.wait());
    Ok(())
}

fn human_bytes(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 => format!("{:.1} GiB", b as f64 / f64::from(1u32 << 30)),
        b if b >= 1 << 20 => format!("{:.1} MiB", b as f64 / f64::from(1u32 << 20)),
        b if b >= 1 << 10 => format!("{:.1} KiB", b as f64 / 1024.0),
        b => format!("{b} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_path_is_a_safe_file_name() {
        let p = default_recording_path(&["V1_01_easy", "my flight/2"]);
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        assert!(name.starts_with("V1_01_easy+my_flight_2-") && name.ends_with(".rrd"), "{name}");
        assert!(p.starts_with(std::env::temp_dir()));
    }

    #[test]
    fn the_viewer_listens_on_loopback_only() {
        let args = viewer_args(Path::new("/tmp/a.rrd"));
        assert_eq!(args, [OsString::from("--bind"), OsString::from("127.0.0.1"), OsString::from("/tmp/a.rrd")]);
    }

    #[test]
    fn sizes_read_well() {
        assert_eq!(human_bytes(512), "512 bytes");
        assert_eq!(human_bytes(3 << 20), "3.0 MiB");
    }
}
