//! The format dispatcher: a path or a file's bytes to sequences (a EuRoC folder, its zip, a ROS 1 bag, an MCAP file, or a folder of them).

use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::euroc::read_sequence;
use super::options::{InflateLimit, LoadOptions};
use super::source::{
    folder_name, imu_table_name, open_zip, refuse_duplicate_entries, stem_name, zip_sequence_name, DirSource, ImuFileSource, Source,
    ZipSource,
};
use super::Sequence;
use crate::error::{Error, Result};
use crate::progress::Observer;

/// Loads everything under `path`: one sequence folder (holding `mav0/`), one EuRoC `.zip`, one
/// ROS 1 `.bag` or MCAP `.mcap` file, or a folder of these. With many, a sequence that fails is returned beside those
/// that loaded, so one bad recording does not hide the others. With [`LoadOptions::only`], the
/// sequences it does not name are skipped unread.
pub fn load(path: &Path, options: &LoadOptions, observer: &dyn Observer) -> Result<Loaded> {
    let mut loaded = Loaded::default();
    let (targets, skipped): (Vec<Target>, Vec<Target>) = discover(path)?.into_iter().partition(|t| options.wants(&t.name()));
    loaded.skipped = skipped.iter().map(Target::name).collect();
    // Progress and the one-sequence rule count what is read: one asked-for sequence that fails
    // is an error, as if its own folder had been given.
    let total = targets.len() as u64;
    for (i, target) in targets.into_iter().enumerate() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        let name = target.display();
        observer.progress(i as u64, total, &name);
        let result = match target {
            Target::Recording(path) => read_recording(&path, options, &Within { observer, i: i as u64, total }),
            target => target.open(options.max_inflate).and_then(|mut source| read_sequence(source.as_mut(), options)),
        };
        match result {
            Ok(seq) => loaded.sequences.push(seq),
            Err(e) if total == 1 => return Err(e),
            Err(e) => loaded.failed.push((name, e)),
        }
    }
    observer.progress(total, total, "loaded");
    Ok(loaded)
}

/// Loads exactly one sequence (a folder holding `mav0/`, or a zip of one).
pub fn load_sequence(path: &Path, options: &LoadOptions) -> Result<Sequence> {
    let mut loaded = load(path, options, &crate::progress::Silent)?;
    match loaded.sequences.len() {
        1 => Ok(loaded.sequences.remove(0)),
        n => Err(Error::file(path.display(), format!("expected one sequence, found {n}"))),
    }
}

/// What [`load`] found: the sequences that loaded and, for folders of many, those that failed.
#[derive(Debug, Default)]
pub struct Loaded {
    /// Sequences in name order.
    pub sequences: Vec<Sequence>,
    /// `(where, why)` for each sequence that could not be read.
    pub failed: Vec<(String, Error)>,
    /// Names of the sequences found but not read because [`LoadOptions::only`] did not name them.
    pub skipped: Vec<String>,
}

/// One sequence to read: a folder, a prefix inside a zip, or a ROS recording (`.bag`, `.mcap`).
enum Target {
    Dir(PathBuf),
    Zip {
        path: PathBuf,
        prefix: String,
    },
    Recording(PathBuf),
    /// An IMU table alone: a plain CSV file, or an `imu0/` folder's `data.csv`.
    ImuTable(PathBuf),
}

/// Progress inside target `i` of `total`, as a share of the whole.
struct Within<'a> {
    observer: &'a dyn Observer,
    i: u64,
    total: u64,
}

impl Observer for Within<'_> {
    fn progress(&self, done: u64, of: u64, what: &str) {
        let share = if of == 0 { 0 } else { (done.min(of) as f64 / of as f64 * 1000.0) as u64 };
        self.observer.progress(self.i * 1000 + share, self.total * 1000, what);
    }
    fn cancelled(&self) -> bool {
        self.observer.cancelled()
    }
}

/// `.bag` (ROS 1) or `.mcap` (ROS 2, or ROS 1 messages in MCAP).
fn is_recording(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bag") || e.eq_ignore_ascii_case("mcap"))
}

/// Reads a ROS recording at `path` (see [`super::ros`]).
#[cfg(not(target_arch = "wasm32"))]
fn read_recording(path: &Path, options: &LoadOptions, observer: &dyn Observer) -> Result<Sequence> {
    let shown = path.display().to_string();
    let choice = super::ros::TopicChoice { imu: options.imu_topic.as_deref(), pose: options.pose_topic.as_deref() };
    let mut collector = super::ros::Collector::new(&shown, choice);
    let is_bag = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bag"));
    if is_bag {
        super::ros1::scan(path, &mut collector, observer)?;
    } else {
        let file = std::fs::File::open(path).map_err(|e| Error::io(&shown, e))?;
        let len = file.metadata().map_err(|e| Error::io(&shown, e))?.len();
        super::mcap::scan(file, len, &mut collector, observer)?;
    }
    collector.finish(stem_name(path), path.parent(), options)
}

#[cfg(target_arch = "wasm32")]
fn read_recording(path: &Path, _: &LoadOptions, _: &dyn Observer) -> Result<Sequence> {
    Err(Error::file(path.display(), BROWSER_RECORDINGS))
}

/// Why the web build refuses bags: the chunk codecs (bz2, lz4, zstd) are C libraries.
#[cfg(target_arch = "wasm32")]
const BROWSER_RECORDINGS: &str = "ROS bags and MCAP files are read by the desktop app and the command line, not in the browser";

impl Target {
    /// The name the sequence will have once read ([`Source::name`]), known without reading it.
    fn name(&self) -> String {
        match self {
            Target::Dir(dir) => folder_name(dir),
            Target::Zip { path, prefix } => zip_sequence_name(path, prefix),
            Target::Recording(path) => stem_name(path),
            Target::ImuTable(csv) => imu_table_name(csv),
        }
    }
    fn display(&self) -> String {
        match self {
            Target::Dir(p) => p.display().to_string(),
            Target::Zip { path, prefix } if prefix.is_empty() => path.display().to_string(),
            Target::Zip { path, prefix } => format!("{}!{prefix}", path.display()),
            Target::Recording(path) | Target::ImuTable(path) => path.display().to_string(),
        }
    }
    fn open(self, limit: InflateLimit) -> Result<Box<dyn Source>> {
        Ok(match self {
            Target::Dir(dir) => Box::new(DirSource { dir }),
            Target::Zip { path, prefix } => Box::new(ZipSource::open(&path, prefix, limit)?),
            Target::Recording(path) => return Err(Error::file(path.display(), "a ROS recording, not a EuRoC layout")),
            Target::ImuTable(csv) => {
                let yaml =
                    csv.parent().map(|d| d.join("sensor.yaml")).filter(|y| y.is_file() && csv.file_name().is_some_and(|n| n == "data.csv"));
                Box::new(ImuFileSource { csv, yaml })
            }
        })
    }
}

fn is_zip(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("zip"))
}

fn discover(path: &Path) -> Result<Vec<Target>> {
    if !path.exists() {
        return Err(Error::file(path.display(), "no such file or folder"));
    }
    if path.is_file() {
        if is_recording(path) {
            return Ok(vec![Target::Recording(path.to_path_buf())]);
        }
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
            return Ok(vec![Target::ImuTable(path.to_path_buf())]);
        }
        if !is_zip(path) {
            return Err(Error::file(
                path.display(),
                "not a folder, a .zip, a .bag, an .mcap or an IMU .csv: give a EuRoC sequence folder (holding mav0/), its .zip, a ROS bag or MCAP file, an IMU table, or a folder of them",
            ));
        }
        return zip_targets(path);
    }
    if path.join("mav0").is_dir() {
        return Ok(vec![Target::Dir(path.to_path_buf())]);
    }
    // An `imu0/` folder alone (EuRoC's, copied out of its recording).
    if path.file_name().is_some_and(|n| n.to_string_lossy().starts_with("imu")) && path.join("data.csv").is_file() {
        return Ok(vec![Target::ImuTable(path.join("data.csv"))]);
    }
    let mut entries: Vec<PathBuf> =
        std::fs::read_dir(path).map_err(|e| Error::io(path.display(), e))?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    let mut targets = Vec::new();
    for entry in entries {
        if entry.join("mav0").is_dir() {
            targets.push(Target::Dir(entry));
        } else if entry.is_file() && is_zip(&entry) {
            targets.extend(zip_targets(&entry)?);
        } else if entry.is_file() && is_recording(&entry) {
            targets.push(Target::Recording(entry));
        }
    }
    if targets.is_empty() {
        return Err(Error::file(
            path.display(),
            "no EuRoC sequence here: expected mav0/, sequence folders holding mav0/, .zip files, or ROS .bag or .mcap files",
        ));
    }
    Ok(targets)
}

/// Every `…/mav0/` prefix in a zip is one sequence (EuRoC's zips hold one at the root).
fn zip_targets(path: &Path) -> Result<Vec<Target>> {
    let prefixes = mav0_prefixes(path, &open_zip(path)?)?;
    Ok(prefixes.into_iter().map(|prefix| Target::Zip { path: path.to_path_buf(), prefix }).collect())
}

/// The folders holding `mav0/` in `archive`, sorted; an error naming `path` when there is none.
fn mav0_prefixes<R: Read + Seek>(path: &Path, archive: &zip::ZipArchive<R>) -> Result<Vec<String>> {
    let mut prefixes: Vec<String> = archive
        .file_names()
        .filter_map(|name| name.find("mav0/").filter(|&i| i == 0 || name.as_bytes()[i - 1] == b'/').map(|i| name[..i].to_string()))
        .collect();
    prefixes.sort();
    prefixes.dedup();
    if prefixes.is_empty() {
        return Err(Error::file(path.display(), "zip holds no mav0/ folder: not a EuRoC ASL archive"));
    }
    Ok(prefixes)
}

/// Loads every sequence of a EuRoC `.zip` held in memory (a file chosen or dropped in a browser,
/// which gives bytes, not a path); `name` is the file's name, used for the sequence name and in
/// messages. As with [`load`], one bad sequence among several is returned beside the others.
pub fn load_zip_bytes(name: &str, bytes: Vec<u8>, options: &LoadOptions) -> Result<Loaded> {
    let path = PathBuf::from(name);
    if is_recording(&path) {
        if !options.wants(&stem_name(&path)) {
            return Ok(Loaded { skipped: vec![stem_name(&path)], ..Loaded::default() });
        }
        return recording_bytes(&path, bytes, options).map(|seq| Loaded { sequences: vec![seq], ..Loaded::default() });
    }
    let bytes = Arc::<[u8]>::from(bytes);
    let archive = zip::ZipArchive::new(Cursor::new(bytes.clone()))
        .map_err(|e| Error::file(name, format!("not a readable zip archive (truncated or corrupt?): {e}")))?;
    refuse_duplicate_entries(name, Cursor::new(bytes), &archive)?;
    let mut loaded = Loaded::default();
    let (prefixes, skipped): (Vec<String>, Vec<String>) =
        mav0_prefixes(&path, &archive)?.into_iter().partition(|prefix| options.wants(&zip_sequence_name(&path, prefix)));
    loaded.skipped = skipped.iter().map(|prefix| zip_sequence_name(&path, prefix)).collect();
    let total = prefixes.len();
    for prefix in prefixes {
        let mut source = ZipSource { path: path.clone(), prefix, archive: archive.clone(), limit: options.max_inflate };
        match read_sequence(&mut source, options) {
            Ok(seq) => loaded.sequences.push(seq),
            Err(e) if total == 1 => return Err(e),
            Err(e) => loaded.failed.push((source.display(""), e)),
        }
    }
    Ok(loaded)
}

/// An MCAP file held in memory streams as from disk; a ROS 1 bag is read from a path only (the
/// `rosbag` crate maps the file).
#[cfg(not(target_arch = "wasm32"))]
fn recording_bytes(path: &Path, bytes: Vec<u8>, options: &LoadOptions) -> Result<Sequence> {
    let shown = path.display().to_string();
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bag")) {
        return Err(Error::file(&shown, "a ROS 1 bag is read from its path (open it as a file or drop it on the window)"));
    }
    let choice = super::ros::TopicChoice { imu: options.imu_topic.as_deref(), pose: options.pose_topic.as_deref() };
    let mut collector = super::ros::Collector::new(&shown, choice);
    super::mcap::scan(bytes.as_slice(), bytes.len() as u64, &mut collector, &crate::progress::Silent)?;
    collector.finish(stem_name(path), None, options)
}

#[cfg(target_arch = "wasm32")]
fn recording_bytes(path: &Path, _: Vec<u8>, _: &LoadOptions) -> Result<Sequence> {
    Err(Error::file(path.display(), BROWSER_RECORDINGS))
}

// A sequence's name, from where it lies alone: discovery names what it skips with these, and
// reading names what it loads with the same ones, so that the two always agree.

#[cfg(test)]
mod tests {
    use super::super::source::next_size;
    use super::super::source::IMU;
    use super::*;

    #[test]
    fn inflate_caps_parse_sizes_and_ratios() {
        let parse = |s: &str| InflateLimit::parse(s);
        assert_eq!(parse("2GiB"), Ok(InflateLimit { bytes: 2 << 30, ..InflateLimit::default() }));
        assert_eq!(parse("1000x"), Ok(InflateLimit { ratio: 1000, ..InflateLimit::default() }));
        assert_eq!(parse("800MB, 50x"), Ok(InflateLimit { bytes: 800_000_000, ratio: 50 }));
        assert_eq!(parse("1.5KiB").map(|l| l.bytes), Ok(1536));
        assert!(parse("0x").is_err() && parse("lots").is_err() && parse("2 furlongs").is_err() && parse("0").is_err());
        assert_eq!(next_size(512 << 20), "2GiB");
    }

    /// A zip of `entries` (stored), in memory.
    fn zip(entries: &[(&str, &[u8])]) -> Vec<u8> {
        use std::io::Write;
        let mut buf = Cursor::new(Vec::new());
        let mut zip = zip::ZipWriter::new(&mut buf);
        let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in entries {
            zip.start_file(*name, options).expect("entry");
            zip.write_all(bytes).expect("write");
        }
        zip.finish().expect("finish");
        buf.into_inner()
    }

    #[test]
    fn an_entry_stops_at_its_cap_with_the_cap_named() {
        let rows: String = (0..200_000i64).map(|k| format!("{},0,0,0,0,0,9.81\n", 1_000_000 + k * 5_000_000)).collect();
        let gt = "1,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n2,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n";
        let bytes = zip(&[(IMU, rows.as_bytes()), ("mav0/state_groundtruth_estimate0/data.csv", gt.as_bytes())]);
        let options = LoadOptions { max_inflate: InflateLimit { bytes: 1 << 20, ratio: 100 }, ..LoadOptions::default() };
        let err = load_zip_bytes("rows.zip", bytes.clone(), &options).expect_err("past the size");
        assert!(err.to_string().starts_with("rows.zip!mav0/imu0/data.csv: inflates past 1 MiB"), "{err}");
        assert!(err.to_string().contains("--max-inflate 4MiB"), "{err}");
        let loaded = load_zip_bytes("rows.zip", bytes, &LoadOptions::default()).expect("within the default caps");
        assert_eq!(loaded.sequences[0].imu.as_ref().map(|i| i.timestamp_ns.len()), Some(200_000));
    }

    #[test]
    fn a_name_given_twice_is_refused() {
        let mut bytes = zip(&[(IMU, b"1,0,0,0,0,0,0\n"), ("mav0/imu0/data.cs_", b"2,0,0,0,0,0,0\n")]);
        let at = bytes.windows(18).position(|w| w == b"mav0/imu0/data.cs_").expect("the local name");
        bytes[at + 17] = b'v';
        let at = bytes.windows(18).rposition(|w| w == b"mav0/imu0/data.cs_").expect("the central name");
        bytes[at + 17] = b'v';
        let err = load_zip_bytes("two.zip", bytes, &LoadOptions::default()).expect_err("two of a name");
        assert!(err.to_string().contains("two.zip: holds two entries named mav0/imu0/data.csv (entries 1 and 2"), "{err}");
    }
}
