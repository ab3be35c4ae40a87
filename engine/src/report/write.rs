//! Writing reports without ever leaving a half-written file or replacing what is not a regular
//! file: see [`crate::files`], whose rules [`write_atomic`] follows.

use std::path::Path;

use super::{tables, Report};
use crate::error::{Error, Result};

use crate::files::write_atomic;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_files_and_fails_without_touching_the_old_one() {
        let tmp = tempfile::tempdir().expect("tmp");
        let path = tmp.path().join("report.json");
        write_atomic(&path, b"first").expect("writes");
        write_atomic(&path, b"second").expect("replaces");
        assert_eq!(std::fs::read(&path).expect("read"), b"second");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777, 0o644);
        }
        // Into a folder that does not exist: an error naming it, and nothing left behind.
        let err = write_atomic(&tmp.path().join("missing/report.json"), b"x").expect_err("no folder");
        assert!(err.to_string().contains("missing"), "{err}");
        let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
            .expect("list")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
    }
}
