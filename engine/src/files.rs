//! Files written without destroying anything, and inputs read only when they are files.
//!
//! Where an output goes ([`write_atomic`], [`PendingFile`]):
//! - a regular file (or a path where nothing is yet) is replaced atomically: a temporary file
//!   beside it, flushed to disk, then renamed over it; on any failure the old contents stay and
//!   the temporary is removed;
//! - a symbolic link is resolved, and its target is replaced atomically (the link stays a link);
//! - a device, a FIFO or the process's standard output or error (`/dev/stdout`, `/dev/stderr`,
//!   `/dev/fd/N`, `/proc/self/fd/N`) is written through: never replaced by a regular file;
//! - a full disk is said as such ("disk full", with the path), never as a truncated file.
//!
//! [`refuse_outputs_onto_inputs`] refuses, before anything is read, an output that is one of
//! the run's inputs (the same file, or a path inside an input folder). [`check_input_file`]
//! lets only regular files of a stated size be read whole.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Where the bytes for a path go.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Destination {
    /// The process's standard output.
    Stdout,
    /// The process's standard error.
    Stderr,
    /// A device, a FIFO, or a file behind `/proc/…/fd` or `/dev/fd`: opened and written through
    /// (`truncate` for a regular file reached that way).
    Through { path: PathBuf, truncate: bool },
    /// A regular file, existing or not, at this path (symbolic links resolved): replaced atomically.
    Replace(PathBuf),
}

/// Symbolic links followed before giving up (as the kernel's `ELOOP`).
const MAX_LINKS: usize = 40;

/// Whether `path` is one of the kernel's views of open files, whose links are not paths.
fn is_fd_view(path: &Path) -> bool {
    path.starts_with("/proc") || path.starts_with("/dev/fd")
}

/// `path` with the symbolic links of its last component resolved (a chain of them, relative
/// targets taken from the link's folder), whether the final target exists or not.
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        if is_fd_view(&current) {
            return Ok(current);
        }
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let target = std::fs::read_link(&current).map_err(|e| Error::io(path.display(), e))?;
                current = if target.is_absolute() {
                    target
                } else {
                    current.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf).join(target)
                };
            }
            _ => return Ok(current),
        }
    }
    Err(Error::file(path.display(), format!("more than {MAX_LINKS} symbolic links in a chain: a loop?")))
}

fn destination(path: &Path) -> Result<Destination> {
    match path.to_str() {
        Some("/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1") => return Ok(Destination::Stdout),
        Some("/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2") => return Ok(Destination::Stderr),
        _ => {}
    }
    let resolved = resolve_links(path)?;
    match std::fs::metadata(&resolved) {
        Ok(meta) if meta.is_dir() => Err(Error::file(path.display(), "is a folder: give a file name")),
        Ok(meta) if meta.is_file() && is_fd_view(&resolved) => Ok(Destination::Through { path: resolved, truncate: true }),
        Ok(meta) if meta.is_file() => Ok(Destination::Replace(resolved)),
        Ok(_) => Ok(Destination::Through { path: resolved, truncate: false }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Destination::Replace(resolved)),
        Err(e) => Err(Error::io(path.display(), e)),
    }
}

/// Whether a write failed because the device is full (or the user's quota is spent).
pub fn is_disk_full(e: &std::io::Error) -> bool {
    // ENOSPC and EDQUOT on Linux.
    e.kind() == std::io::ErrorKind::StorageFull || matches!(e.raw_os_error(), Some(28 | 122))
}

/// A failed write to `path` as an error: "disk full" where it is, else the system's reason.
pub fn write_error(path: &Path, e: std::io::Error) -> Error {
    if is_disk_full(&e) {
        Error::file(path.display(), "disk full (no space left on the device): not written; free some space or write elsewhere")
    } else {
        Error::io(path.display(), e)
    }
}

/// Writes `bytes` to `path` without ever leaving a half-written file or replacing what is not
/// a regular file (see the module's rules): a regular file or a new one atomically (the previous
/// contents, if any, are untouched on failure, a full disk included, and the temporary file is
/// removed), the target of a symbolic link atomically, a device, FIFO or standard stream
/// written through.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    match destination(path)? {
        Destination::Stdout => write_stream(path, &mut std::io::stdout().lock(), bytes),
        Destination::Stderr => write_stream(path, &mut std::io::stderr().lock(), bytes),
        Destination::Through { path: target, truncate } => {
            let mut file = std::fs::OpenOptions::new().write(true).truncate(truncate).open(&target).map_err(|e| write_error(path, e))?;
            write_stream(path, &mut file, bytes)
        }
        Destination::Replace(target) => {
            let mut tmp = temporary_beside(&target)?;
            tmp.write_all(bytes).and_then(|()| tmp.as_file().sync_all()).map_err(|e| write_error(path, e))?;
            persist(tmp, &target, path)
        }
    }
}

fn write_stream(shown: &Path, out: &mut dyn Write, bytes: &[u8]) -> Result<()> {
    out.write_all(bytes).and_then(|()| out.flush()).map_err(|e| write_error(shown, e))
}

/// The folder `path` lies in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A private temporary file in `target`'s folder (so that renaming it over `target` is atomic).
fn temporary_beside(target: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = folder_of(target);
    tempfile::Builder::new().prefix(".driftlab-").suffix(".tmp").tempfile_in(dir).map_err(|e| write_error(target, e))
}

/// Gives the temporary file `tmp` the mode `target` has (0644 for a new one: a temporary file
/// is private) and renames it over `target`; `shown` names the output in errors.
fn persist(tmp: tempfile::NamedTempFile, target: &Path, shown: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(target).map_or(0o644, |m| m.permissions().mode() & 0o777);
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(mode)).map_err(|e| Error::io(shown.display(), e))?;
    }
    // On failure the temporary file is dropped, which removes it.
    tmp.persist(target).map_err(|e| write_error(shown, e.error))?;
    Ok(())
}

/// A file being written in several steps (a recording): bytes go to a temporary file, and only
/// [`PendingFile::commit`] puts them where they belong, by the rules of [`write_atomic`].
/// Dropped without a commit, or when the commit fails, the temporary file is removed and the
/// destination is untouched.
#[derive(Debug)]
pub struct PendingFile {
    tmp: tempfile::NamedTempFile,
    destination: Destination,
    shown: PathBuf,
}

impl PendingFile {
    /// Starts writing what will become `path`: the temporary file lies beside the (resolved)
    /// destination, or in the system's temporary folder for a destination written through.
    pub fn create(path: &Path) -> Result<PendingFile> {
        let destination = destination(path)?;
        let tmp = match &destination {
            Destination::Replace(target) => temporary_beside(target)?,
            _ => tempfile::Builder::new()
                .prefix(".driftlab-")
                .suffix(".tmp")
                .tempfile()
                .map_err(|e| write_error(&std::env::temp_dir(), e))?,
        };
        Ok(PendingFile { tmp, destination, shown: path.to_path_buf() })
    }

    /// The path as given, for messages.
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// A second handle on the temporary file, to write through.
    pub fn writer(&self) -> Result<std::fs::File> {
        self.tmp.as_file().try_clone().map_err(|e| Error::io(self.shown.display(), e))
    }

    /// Flushes the temporary file to disk and puts it in place; returns its size in bytes.
    pub fn commit(self) -> Result<u64> {
        let PendingFile { tmp, destination, shown } = self;
        tmp.as_file().sync_all().map_err(|e| write_error(&shown, e))?;
        let bytes = tmp.as_file().metadata().map_err(|e| Error::io(shown.display(), e))?.len();
        let copy = |out: &mut dyn Write| -> Result<()> {
            let mut source = tmp.reopen().map_err(|e| Error::io(shown.display(), e))?;
            std::io::copy(&mut source, out).and_then(|_| out.flush()).map_err(|e| write_error(&shown, e))?;
            Ok(())
        };
        match &destination {
            Destination::Replace(target) => persist(tmp, target, &shown)?,
            Destination::Stdout => copy(&mut std::io::stdout().lock())?,
            Destination::Stderr => copy(&mut std::io::stderr().lock())?,
            Destination::Through { path, truncate } => {
                let mut file =
                    std::fs::OpenOptions::new().write(true).truncate(*truncate).open(path).map_err(|e| write_error(&shown, e))?;
                copy(&mut file)?
            }
        }
        Ok(bytes)
    }
}

/// The identity of an existing file: device and inode where the system has them.
#[cfg(unix)]
fn identity(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn identity(_: &std::fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// `path` made absolute with its links resolved as far as it exists: the canonical path of
/// the longest existing prefix, then the rest as given.
fn absolute(path: &Path) -> PathBuf {
    let resolved = resolve_links(path).unwrap_or_else(|_| path.to_path_buf());
    if let Ok(canonical) = std::fs::canonicalize(&resolved) {
        return canonical;
    }
    match (resolved.parent(), resolved.file_name()) {
        (Some(parent), Some(name)) => absolute(if parent.as_os_str().is_empty() { Path::new(".") } else { parent }).join(name),
        _ => resolved,
    }
}

/// Refuses, before anything is read, an output that is one of the run's inputs: the same file
/// (the same inode, a hard link or a symbolic link included), or a path inside an input folder
/// (or inside an input zip, bag or MCAP file). `outputs` are `(flag, path)`, the flag naming the
/// output in the message (`-` and the standard streams are never inputs).
pub fn refuse_outputs_onto_inputs(outputs: &[(&str, &Path)], inputs: &[&Path]) -> Result<()> {
    let inputs: Vec<(PathBuf, std::fs::Metadata)> =
        inputs.iter().filter_map(|p| Some((std::fs::canonicalize(p).ok()?, std::fs::metadata(p).ok()?))).collect();
    for &(flag, out) in outputs {
        if out.as_os_str() == "-" || matches!(destination(out), Ok(Destination::Stdout | Destination::Stderr)) {
            continue;
        }
        let out_abs = absolute(out);
        let out_id = std::fs::metadata(out).ok().as_ref().and_then(identity);
        for (input, meta) in &inputs {
            let same = out_abs == *input || (out_id.is_some() && out_id == identity(meta));
            let reason = if same {
                format!("{flag} {} is the input {} itself", out.display(), input.display())
            } else if out_abs.starts_with(input) {
                let what = if meta.is_dir() { "folder" } else { "file" };
                format!("{flag} {} lies inside the input {what} {}", out.display(), input.display())
            } else {
                continue;
            };
            return Err(Error::file(
                out.display(),
                format!("{reason}: driftlab never writes onto what it reads, so the output is refused; write it elsewhere"),
            ));
        }
    }
    Ok(())
}

/// What a file read whole may be: its kind (a regular file, so that a device or FIFO is never
/// read as data) and its size, at most `limit` bytes (`what` names the kind of file in the
/// message). Returns the size.
pub fn check_input_file(path: &Path, what: &str, limit: u64) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path.display(), e))?;
    if !meta.is_file() {
        return Err(Error::file(path.display(), format!("not a regular file ({}): a {what} is read from a file", kind_of(&meta))));
    }
    if meta.len() > limit {
        return Err(Error::file(
            path.display(),
            format!("{} bytes, more than the {} a {what} may have: not one", meta.len(), format_bytes(limit)),
        ));
    }
    Ok(meta.len())
}

/// What kind of file `meta` describes, in words.
pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if meta.is_dir() {
        "a folder"
    } else if meta.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// A byte count in binary units (`512 MiB`, `2 GiB`, `1.5 KiB`, `300 bytes`).
pub fn format_bytes(n: u64) -> String {
    const UNITS: [(&str, u64); 4] = [("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if n >= size {
            let value = n as f64 / size as f64;
            return if n.is_multiple_of(size) { format!("{} {unit}", n / size) } else { format!("{value:.1} {unit}") };
        }
    }
    format!("{n} bytes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_files_and_follows_links() {
        let tmp = tempfile::tempdir().expect("tmp");
        let target = tmp.path().join("target.json");
        std::fs::write(&target, "old").expect("write");
        let link = tmp.path().join("link.json");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("target.json", &link).expect("symlink");
            write_atomic(&link, b"new").expect("writes through the link");
            assert!(std::fs::symlink_metadata(&link).expect("meta").file_type().is_symlink(), "the link stays a link");
            assert_eq!(std::fs::read(&target).expect("read"), b"new");
            // A dangling link: its target is created.
            let dangling = tmp.path().join("dangling.json");
            std::os::unix::fs::symlink("made.json", &dangling).expect("symlink");
            write_atomic(&dangling, b"made").expect("writes");
            assert_eq!(std::fs::read(tmp.path().join("made.json")).expect("read"), b"made");
        }
        let err = write_atomic(tmp.path(), b"x").expect_err("a folder");
        assert!(err.to_string().contains("is a folder"), "{err}");
        assert_eq!(format_bytes(512 << 20), "512 MiB");
        assert_eq!(format_bytes(1536), "1.5 KiB");
        assert_eq!(format_bytes(12), "12 bytes");
    }

    #[test]
    fn outputs_onto_inputs_are_refused() {
        let tmp = tempfile::tempdir().expect("tmp");
        let seq = tmp.path().join("seq");
        std::fs::create_dir_all(seq.join("mav0/imu0")).expect("mkdir");
        let imu = seq.join("mav0/imu0/data.csv");
        std::fs::write(&imu, "1,2\n").expect("write");
        let err = refuse_outputs_onto_inputs(&[("--json", &imu)], &[&seq]).expect_err("inside");
        assert!(err.to_string().contains("lies inside the input folder"), "{err}");
        let new = seq.join("new/report.json");
        assert!(refuse_outputs_onto_inputs(&[("--json", &new)], &[&seq]).is_err(), "a new file inside");
        let zip = tmp.path().join("x.zip");
        std::fs::write(&zip, "zip").expect("write");
        let err = refuse_outputs_onto_inputs(&[("--out", &zip)], &[&zip]).expect_err("itself");
        assert!(err.to_string().contains("is the input"), "{err}");
        #[cfg(unix)]
        {
            let hard = tmp.path().join("hard.zip");
            std::fs::hard_link(&zip, &hard).expect("link");
            assert!(refuse_outputs_onto_inputs(&[("--out", &hard)], &[&zip]).is_err(), "a hard link is the same file");
        }
        let beside = tmp.path().join("report.json");
        refuse_outputs_onto_inputs(&[("--json", &beside), ("--json", Path::new("-"))], &[&seq, &zip]).expect("elsewhere is fine");
    }

    #[test]
    fn a_pending_file_appears_only_when_committed() {
        let tmp = tempfile::tempdir().expect("tmp");
        let out = tmp.path().join("rec.rrd");
        let pending = PendingFile::create(&out).expect("starts");
        pending.writer().expect("handle").write_all(b"partial").expect("write");
        drop(pending);
        assert!(!out.exists());
        assert_eq!(std::fs::read_dir(tmp.path()).expect("list").count(), 0, "the temporary is removed");
        let pending = PendingFile::create(&out).expect("starts");
        pending.writer().expect("handle").write_all(b"whole").expect("write");
        assert_eq!(pending.commit().expect("commits"), 5);
        assert_eq!(std::fs::read(&out).expect("read"), b"whole");
    }
}
