//! The ROS 1 bags and MCAP files the tests read: written once per test run by an independent
//! writer (`rosbags`, `engine/tests/ros_bags.py all`) from the real EuRoC CSV files, or `None`
//! with the reason printed where the EuRoC data or the writer is absent.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The Python with `rosbags`, or `None` (said) where it is not installed.
pub fn python() -> Option<PathBuf> {
    let python = root().join(".tools/rosbags/bin/python");
    if !python.is_file() {
        println!("skipped: rosbags not installed at {} (`make setup`)", python.display());
        return None;
    }
    Some(python)
}

/// The generated files (written once per test run), or why not.
pub fn generated() -> Option<&'static Path> {
    static DIR: OnceLock<Option<PathBuf>> = OnceLock::new();
    DIR.get_or_init(|| {
        let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root().join("../shared/euroc"), PathBuf::from);
        if !euroc.join("V1_01_easy").is_dir() || !euroc.join("V1_02_medium").is_dir() {
            println!("skipped: EuRoC V1_01_easy and V1_02_medium not found at {} (set DRIFTLAB_EUROC)", euroc.display());
            return None;
        }
        let python = python()?;
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("ros_bags");
        let status = std::process::Command::new(&python)
            .arg(root().join("engine/tests/ros_bags.py"))
            .arg(&euroc)
            .arg(&out)
            .arg("all")
            .status()
            .expect("runs the writer");
        assert!(status.success(), "ros_bags.py failed");
        Some(out)
    })
    .as_deref()
}

/// The recording of `seq` in `format` (`ros1-bz2`, `mcap-zstd`, …) inside `dir`.
pub fn recording(dir: &Path, seq: &str, format: &str) -> PathBuf {
    match format.strip_prefix("mcap") {
        Some(_) => dir.join(seq).join(format).join(seq).join(format!("{seq}.mcap")),
        None => dir.join(seq).join(format).join(format!("{seq}.bag")),
    }
}
