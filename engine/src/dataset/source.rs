//! The files of one recording, from a folder or a zip read in place, each read within its cap.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::options::InflateLimit;
use crate::error::{Error, Result};
use crate::files::{format_bytes, kind_of};

/// The IMU table of a recording, relative to the folder that holds `mav0/`.
pub(super) const IMU: &str = "mav0/imu0/data.csv";
/// What the IMU is (`comment`, `serial`, noise densities, ranges).
pub(super) const IMU_SENSOR: &str = "mav0/imu0/sensor.yaml";

/// Files of one sequence, addressed relative to the folder that holds `mav0/`.
pub(super) trait Source {
    /// The sequence's name.
    fn name(&self) -> String;
    /// How to name `rel` to the user.
    fn display(&self, rel: &str) -> String;
    /// Whether `rel` is there.
    fn exists(&mut self, rel: &str) -> bool;
    /// The contents of `rel` as a stream, or `None` if absent. Reading errors come out as
    /// `io::Error`s whose words say what went wrong (a zip entry's cap, a corrupt entry).
    fn open(&mut self, rel: &str) -> Result<Option<Box<dyn BufRead + '_>>>;
    /// File names directly inside folder `rel`.
    fn list(&mut self, rel: &str) -> Vec<String>;
    /// Whether this is an IMU table alone, with no place for ground truth.
    fn imu_table(&self) -> bool {
        false
    }
}

/// Reads `rel` whole where it is at most `limit` bytes (a `sensor.yaml`); `None` if absent.
pub(super) fn read_small(source: &mut dyn Source, rel: &str, limit: u64) -> Result<Option<Vec<u8>>> {
    let shown = source.display(rel);
    let Some(reader) = source.open(rel)? else { return Ok(None) };
    let mut bytes = Vec::new();
    reader.take(limit + 1).read_to_end(&mut bytes).map_err(|e| Error::file(&shown, e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(Error::file(shown, format!("larger than {}: not a sensor description", format_bytes(limit))));
    }
    Ok(Some(bytes))
}

/// Bytes read from a file or zip entry at a time.
const READ_BUFFER: usize = 64 << 10;

/// A regular file's contents as a stream, `None` if absent; a device, FIFO or folder is refused.
fn open_file(path: &Path) -> Result<Option<Box<dyn BufRead>>> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(path.display(), e)),
        Ok(meta) if !meta.is_file() => {
            return Err(Error::file(
                path.display(),
                format!("{}, not a regular file: a recording's files are read, never a device, FIFO or folder", kind_of(&meta)),
            ))
        }
        Ok(_) => {}
    }
    let file = File::open(path).map_err(|e| Error::io(path.display(), e))?;
    Ok(Some(Box::new(BufReader::with_capacity(READ_BUFFER, file))))
}

pub(super) struct DirSource {
    pub(super) dir: PathBuf,
}

impl Source for DirSource {
    fn name(&self) -> String {
        folder_name(&self.dir)
    }
    fn display(&self, rel: &str) -> String {
        self.dir.join(rel).display().to_string()
    }
    fn exists(&mut self, rel: &str) -> bool {
        self.dir.join(rel).exists()
    }
    fn open(&mut self, rel: &str) -> Result<Option<Box<dyn BufRead + '_>>> {
        open_file(&self.dir.join(rel))
    }
    fn list(&mut self, rel: &str) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.dir.join(rel))
            .map(|it| {
                it.filter_map(|e| e.ok()).filter(|e| e.path().is_file()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }
}

/// One sequence inside a zip, read from a file or from memory.
pub(super) struct ZipSource<R> {
    pub(super) path: PathBuf,
    pub(super) prefix: String,
    pub(super) archive: zip::ZipArchive<R>,
    pub(super) limit: InflateLimit,
}

impl ZipSource<File> {
    pub(super) fn open(path: &Path, prefix: String, limit: InflateLimit) -> Result<Self> {
        Ok(ZipSource { path: path.to_path_buf(), prefix, archive: open_zip(path)?, limit })
    }
}

/// `entry` (of `compressed` bytes in its zip) read within `limit`'s caps: for whoever else
/// reads a recording's zip entries (writing a recording again).
pub(crate) fn capped<R: Read>(entry: R, compressed: u64, limit: InflateLimit) -> impl Read {
    Capped { entry, inflated: 0, compressed, limit }
}

/// A zip entry's inflated bytes, stopped at the caps of [`InflateLimit`] with the words of the
/// cap it hit, and with a corrupt entry said as such.
struct Capped<R> {
    entry: R,
    inflated: u64,
    compressed: u64,
    limit: InflateLimit,
}

impl<R: Read> Read for Capped<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.entry.read(buf).map_err(|e| std::io::Error::new(e.kind(), format!("zip entry is corrupt or truncated: {e}")))?;
        self.inflated += n as u64;
        let limit = self.limit;
        if self.inflated > limit.bytes {
            return Err(std::io::Error::other(format!(
                "inflates past {}, the cap on what one zip entry may inflate to: a zip bomb, or a file genuinely that large; to read it, raise the cap (--max-inflate {})",
                format_bytes(limit.bytes),
                next_size(limit.bytes)
            )));
        }
        if self.inflated > InflateLimit::RATIO_FROM_BYTES && self.inflated > limit.ratio.saturating_mul(self.compressed.max(1)) {
            return Err(std::io::Error::other(format!(
                "inflates to more than {} times its compressed size of {}, the cap on a zip entry's compression ratio (checked past {}): a zip bomb, or a file that genuinely compresses that well; to read it, raise the cap (--max-inflate {}x)",
                limit.ratio,
                format_bytes(self.compressed),
                format_bytes(InflateLimit::RATIO_FROM_BYTES),
                limit.ratio.saturating_mul(10)
            )));
        }
        Ok(n)
    }
}

/// A size four times `bytes`, as `--max-inflate` takes it (`2GiB`).
pub(super) fn next_size(bytes: u64) -> String {
    format_bytes(bytes.saturating_mul(4)).replace(' ', "")
}

impl<R: Read + Seek> Source for ZipSource<R> {
    fn name(&self) -> String {
        zip_sequence_name(&self.path, &self.prefix)
    }
    fn display(&self, rel: &str) -> String {
        format!("{}!{}{rel}", self.path.display(), self.prefix)
    }
    fn exists(&mut self, rel: &str) -> bool {
        self.archive.index_for_name(&format!("{}{rel}", self.prefix)).is_some()
    }
    fn open(&mut self, rel: &str) -> Result<Option<Box<dyn BufRead + '_>>> {
        let name = format!("{}{rel}", self.prefix);
        let display = self.display(rel);
        let limit = self.limit;
        let entry = match self.archive.by_name(&name) {
            Ok(entry) => entry,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(Error::file(display, format!("cannot read zip entry: {e}"))),
        };
        if entry.is_dir() {
            return Err(Error::file(display, "a folder in the zip, not a file"));
        }
        let compressed = entry.compressed_size();
        Ok(Some(Box::new(BufReader::with_capacity(READ_BUFFER, Capped { entry, inflated: 0, compressed, limit }))))
    }
    fn list(&mut self, rel: &str) -> Vec<String> {
        let dir = format!("{}{rel}/", self.prefix);
        let mut names: Vec<String> = self
            .archive
            .file_names()
            .filter_map(|n| n.strip_prefix(&dir))
            .filter(|n| !n.is_empty() && !n.contains('/'))
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }
}

/// An IMU table alone: an `imu0/` folder (its `data.csv` and any `sensor.yaml`) or a plain
/// CSV file, read as a recording's `mav0/imu0/`, with nothing else (no ground truth).
pub(super) struct ImuFileSource {
    /// The IMU table.
    pub(super) csv: PathBuf,
    /// `sensor.yaml` beside it, where it is an `imu0/` folder.
    pub(super) yaml: Option<PathBuf>,
}

impl ImuFileSource {
    /// The file a recording's `rel` is here, if any.
    fn file(&self, rel: &str) -> Option<&Path> {
        match rel {
            IMU => Some(&self.csv),
            IMU_SENSOR => self.yaml.as_deref(),
            _ => None,
        }
    }
}

impl Source for ImuFileSource {
    fn name(&self) -> String {
        imu_table_name(&self.csv)
    }
    fn display(&self, rel: &str) -> String {
        self.file(rel).map_or_else(|| self.csv.display().to_string(), |p| p.display().to_string())
    }
    fn exists(&mut self, rel: &str) -> bool {
        self.file(rel).is_some_and(Path::exists)
    }
    fn open(&mut self, rel: &str) -> Result<Option<Box<dyn BufRead + '_>>> {
        self.file(rel).map_or(Ok(None), open_file)
    }
    fn list(&mut self, _: &str) -> Vec<String> {
        Vec::new()
    }
    fn imu_table(&self) -> bool {
        true
    }
}

/// The name of an IMU table's recording: that of the folder holding `mav0/` for
/// `…/NAME/mav0/imu0/data.csv`, the `imu0/` folder's parent for `…/NAME/imu0/data.csv`, else
/// the file's stem.
pub(super) fn imu_table_name(csv: &Path) -> String {
    let parent = csv.parent();
    let is_imu_dir = parent.and_then(Path::file_name).is_some_and(|n| n.to_string_lossy().starts_with("imu"));
    if stem_name(csv) != "data" || !is_imu_dir {
        return stem_name(csv);
    }
    let above = parent.and_then(Path::parent);
    let above = match above.and_then(Path::file_name) {
        Some(n) if n == "mav0" => above.and_then(Path::parent),
        _ => above,
    };
    above.map_or_else(|| stem_name(csv), folder_name)
}

/// A sequence folder's name.
pub(super) fn folder_name(dir: &Path) -> String {
    dir.file_name().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned())
}

/// A file's name without its extension (a zip holding one sequence at its root, a recording).
pub(super) fn stem_name(path: &Path) -> String {
    path.file_stem().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned())
}

/// The folder holding `mav0/` inside a zip, or the zip's own name when `mav0/` is at its root.
pub(super) fn zip_sequence_name(path: &Path, prefix: &str) -> String {
    match prefix.trim_end_matches('/').rsplit('/').next().filter(|s| !s.is_empty()) {
        Some(name) => name.to_string(),
        None => stem_name(path),
    }
}

pub(super) fn open_zip(path: &Path) -> Result<zip::ZipArchive<File>> {
    let file = File::open(path).map_err(|e| Error::io(path.display(), e))?;
    let archive = zip::ZipArchive::new(file)
        .map_err(|e| Error::file(path.display(), format!("not a readable zip archive (truncated or corrupt?): {e}")))?;
    let again = File::open(path).map_err(|e| Error::io(path.display(), e))?;
    refuse_duplicate_entries(&path.display().to_string(), again, &archive)?;
    Ok(archive)
}

/// Entries read from a central directory before giving up on it (the zip format allows 65535
/// without zip64; EuRoC's largest holds about 7500).
const MAX_ENTRIES: usize = 10_000_000;

/// Refuses an archive that names one file twice: the zip reader keeps only the last of them
/// (its directory is a map by name), so which one was meant would be a silent guess. Walks the
/// central directory from `archive`'s start in `reader` (a second handle on the same bytes).
pub(super) fn refuse_duplicate_entries<R: Read + Seek, A: Read + Seek>(shown: &str, reader: R, archive: &zip::ZipArchive<A>) -> Result<()> {
    let mut reader = BufReader::new(reader);
    if reader.seek(SeekFrom::Start(archive.central_directory_start())).is_err() {
        return Ok(());
    }
    let mut seen: std::collections::HashMap<Vec<u8>, usize> = std::collections::HashMap::new();
    let mut header = [0u8; 46];
    for index in 0..MAX_ENTRIES {
        // A central directory header: signature 0x02014b50, then the lengths of the name, the
        // extra field and the comment at bytes 28, 30 and 32.
        if reader.read_exact(&mut header).is_err() || header[..4] != [0x50, 0x4b, 0x01, 0x02] {
            break;
        }
        let field = |at: usize| u16::from_le_bytes([header[at], header[at + 1]]) as usize;
        let mut name = vec![0u8; field(28)];
        if reader.read_exact(&mut name).is_err() {
            break;
        }
        let skip = (field(30) + field(32)) as i64;
        if reader.seek_relative(skip).is_err() {
            break;
        }
        if let Some(first) = seen.insert(name.clone(), index) {
            return Err(Error::file(
                shown,
                format!(
                    "holds two entries named {} (entries {} and {} of its directory): an archive names each file once, and which of them is meant cannot be told; refused",
                    String::from_utf8_lossy(&name),
                    first + 1,
                    index + 1
                ),
            ));
        }
    }
    Ok(())
}
