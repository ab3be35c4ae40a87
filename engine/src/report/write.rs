//! Writing reports without ever leaving a half-written file: a temporary file beside the
//! target, flushed to disk, then renamed over it.

use std::io::Write;
use std::path::Path;

use super::{tables, Report};
use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically: on any failure (a full disk included) the previous
/// contents of `path`, if any, are untouched and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new().prefix(".driftlab-").suffix(".tmp").tempfile_in(dir).map_err(|e| Error::io(dir.display(), e))?;
    tmp.write_all(bytes).and_then(|()| tmp.as_file().sync_all()).map_err(|e| Error::io(path.display(), e))?;
    tmp.persist(path).map_err(|e| Error::io(path.display(), e.error))?;
    Ok(())
}

/// Writes every table of `report` as `<dir>/<name>.csv` (the folder is created if needed).
pub fn write_csv_dir(report: &Report, dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
    let mut written = Vec::new();
    for table in tables(report) {
        let path = dir.join(format!("{}.csv", table.name));
        write_atomic(&path, table.to_csv().as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
