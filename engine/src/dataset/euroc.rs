//! EuRoC ASL layout, from a folder, a `.zip` (read in place), or a folder of many sequences.

use std::fs::File;
use std::io::{BufRead, BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::poses::{noise_floor, smooth_orientation, SMOOTH_ORIENTATION_ABOVE_RAD_S};
use super::table::{self, Rows, TimeUnit};
use super::{differentiate, sensor_yaml, GroundTruth, GroundTruthKind, Imu, Sequence, Vec3};
use crate::error::{Error, Result, Warning};
use crate::files::{format_bytes, kind_of};
use crate::progress::Observer;

const IMU: &str = "mav0/imu0/data.csv";
const IMU_SENSOR: &str = "mav0/imu0/sensor.yaml";
const STATE_DIR: &str = "mav0/state_groundtruth_estimate0";
/// Marker poses (world_from_marker; TUM-VI's `mocap0`, EuRoC's `vicon0`, or `leica0`, which
/// EuRoC gives as prism positions only), each folder with its `sensor.yaml` holding `T_BS`.
const POSE_CSVS: [&str; 3] = ["mav0/mocap0/data.csv", "mav0/vicon0/data.csv", "mav0/leica0/data.csv"];

/// Physical range of IMU readings per axis, beyond which a value is a corrupt row, not motion:
/// 35 rad/s (2000 °/s, the widest common MEMS gyroscope range) and 40 g. A `sensor.yaml` may
/// declare wider ones (`gyroscope_range` in rad/s, `accelerometer_range` in m/s²).
pub const GYRO_RANGE_RAD_S: f64 = 35.0;
/// See [`GYRO_RANGE_RAD_S`]: 40 g, m/s².
pub const ACC_RANGE_M_S2: f64 = 392.4;

/// Ground truth's physical range: a position farther than this, m, from the trajectory's median
/// position (the median of each axis) is a corrupt row, not motion (a flight of an hour at 3 m/s
/// stays within it).
pub const GROUND_TRUTH_RADIUS_M: f64 = 10_000.0;
/// Ground truth's physical range: a recorded speed above this, m/s, is a corrupt row.
pub const GROUND_TRUTH_SPEED_M_S: f64 = 1000.0;

/// The largest `sensor.yaml` read: EuRoC's are under 1 KiB.
const YAML_LIMIT: u64 = 1 << 20;

/// What one zip entry may inflate to before reading stops: a zip bomb (a few MB that inflate
/// to gigabytes) is refused with the cap it hit, not read into memory. Both caps are
/// configurable (the command line's `--max-inflate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InflateLimit {
    /// Bytes one entry may inflate to: by default 512 MiB (EuRoC's largest CSV is under 10 MB;
    /// an hour at 200 Hz is about 80 MB).
    pub bytes: u64,
    /// Times its compressed size one entry may inflate to, checked once it has inflated past
    /// [`InflateLimit::RATIO_FROM_BYTES`]: by default 100 (CSV text deflates 3 to 20 times).
    pub ratio: u64,
}

impl Default for InflateLimit {
    fn default() -> Self {
        InflateLimit { bytes: 512 << 20, ratio: 100 }
    }
}

impl InflateLimit {
    /// Below this many inflated bytes the ratio is not checked (small files may compress well).
    pub const RATIO_FROM_BYTES: u64 = 16 << 20;

    /// The caps of a specification such as `2GiB`, `1000x` or `2GiB,1000x`: a size (bytes, or
    /// with `KB`, `MB`, `GB`, `TB` in powers of 1000, `KiB`, `MiB`, `GiB`, `TiB` in powers of
    /// 1024) and/or a ratio (`Nx`); what it does not give keeps its default.
    pub fn parse(spec: &str) -> std::result::Result<InflateLimit, String> {
        let mut limit = InflateLimit::default();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            if let Some(ratio) = part.strip_suffix(['x', 'X']) {
                limit.ratio = ratio
                    .trim()
                    .parse::<u64>()
                    .ok()
                    .filter(|&r| r >= 1)
                    .ok_or_else(|| format!("{part:?}: a ratio is a whole number of at least 1 before `x` (for example 1000x)"))?;
                continue;
            }
            let digits = part.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(part.len());
            let (number, unit) = part.split_at(digits);
            if number.is_empty() {
                return Err(format!("{part:?}: not a size (for example 2GiB) or a ratio (for example 1000x)"));
            }
            let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
                "" | "b" => 1,
                "k" | "kb" => 1_000,
                "m" | "mb" => 1_000_000,
                "g" | "gb" => 1_000_000_000,
                "t" | "tb" => 1_000_000_000_000,
                "kib" => 1 << 10,
                "mib" => 1 << 20,
                "gib" => 1 << 30,
                "tib" => 1 << 40,
                other => {
                    return Err(format!(
                        "{part:?}: unknown unit {other:?} (B, KB, MB, GB, TB, KiB, MiB, GiB, TiB, or a ratio such as 1000x)"
                    ))
                }
            };
            let value: f64 =
                number.parse().map_err(|_| format!("{part:?}: not a size (for example 2GiB) or a ratio (for example 1000x)"))?;
            let bytes = value * scale as f64;
            if !(1.0..u64::MAX as f64).contains(&bytes) {
                return Err(format!("{part:?}: a size must be at least 1 byte"));
            }
            limit.bytes = bytes as u64;
        }
        Ok(limit)
    }
}

/// How to read a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Half-width of the smoothing differentiator that derives velocity from pose-only ground
    /// truth, seconds (a tapered local quadratic fit over ±this; at 200 Hz, 0.1 s turns 1 mm of
    /// position noise into about 0.12 m/s² of PGT acceleration noise).
    pub velocity_half_window_s: f64,
    /// Half-width of the fit that smooths pose-only orientation where it is noisy (see
    /// [`super::SMOOTH_ORIENTATION_ABOVE_RAD_S`]), seconds (a tapered local quartic over ±this; at
    /// 200 Hz, 0.2 s turns 0.1° of orientation noise into about 0.008 rad/s of
    /// PGT angular-rate noise, and keeps 98 % of a 3 Hz rotation; 0 leaves it unsmoothed).
    pub orientation_half_window_s: f64,
    /// Use a pose-only file (TUM `.txt`) even where the full 17-column state file exists.
    pub prefer_poses: bool,
    /// The IMU topic of a ROS bag or MCAP file; `None` takes the only `sensor_msgs/Imu` topic.
    pub imu_topic: Option<String>,
    /// The ground-truth topic of a ROS bag or MCAP file (PoseStamped, TransformStamped or
    /// Odometry); `None` takes the only one.
    pub pose_topic: Option<String>,
    /// Names of the sequences to read; empty reads all. A sequence's name is known from its
    /// folder, zip or recording name before reading, so the others are never read (only a zip's
    /// directory is, to name what it holds); they are listed in [`Loaded::skipped`].
    pub only: Vec<String>,
    /// What one zip entry may inflate to.
    pub max_inflate: InflateLimit,
}

impl LoadOptions {
    /// Whether the sequence named `name` is to be read.
    fn wants(&self, name: &str) -> bool {
        self.only.is_empty() || self.only.iter().any(|n| n == name)
    }
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            velocity_half_window_s: 0.1,
            orientation_half_window_s: 0.2,
            prefer_poses: false,
            imu_topic: None,
            pose_topic: None,
            only: Vec::new(),
            max_inflate: InflateLimit::default(),
        }
    }
}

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
    Zip { path: PathBuf, prefix: String },
    Recording(PathBuf),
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
        let file = File::open(path).map_err(|e| Error::io(&shown, e))?;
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
        }
    }
    fn display(&self) -> String {
        match self {
            Target::Dir(p) => p.display().to_string(),
            Target::Zip { path, prefix } if prefix.is_empty() => path.display().to_string(),
            Target::Zip { path, prefix } => format!("{}!{prefix}", path.display()),
            Target::Recording(path) => path.display().to_string(),
        }
    }
    fn open(self, limit: InflateLimit) -> Result<Box<dyn Source>> {
        Ok(match self {
            Target::Dir(dir) => Box::new(DirSource { dir }),
            Target::Zip { path, prefix } => Box::new(ZipSource::open(&path, prefix, limit)?),
            Target::Recording(path) => return Err(Error::file(path.display(), "a ROS recording, not a EuRoC layout")),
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
        if !is_zip(path) {
            return Err(Error::file(
                path.display(),
                "not a folder, a .zip, a .bag or an .mcap: give a EuRoC sequence folder (holding mav0/), its .zip, a ROS bag or MCAP file, or a folder of them",
            ));
        }
        return zip_targets(path);
    }
    if path.join("mav0").is_dir() {
        return Ok(vec![Target::Dir(path.to_path_buf())]);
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

/// A sequence folder's name.
fn folder_name(dir: &Path) -> String {
    dir.file_name().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned())
}

/// A file's name without its extension (a zip holding one sequence at its root, a recording).
fn stem_name(path: &Path) -> String {
    path.file_stem().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned())
}

/// The folder holding `mav0/` inside a zip, or the zip's own name when `mav0/` is at its root.
fn zip_sequence_name(path: &Path, prefix: &str) -> String {
    match prefix.trim_end_matches('/').rsplit('/').next().filter(|s| !s.is_empty()) {
        Some(name) => name.to_string(),
        None => stem_name(path),
    }
}

fn open_zip(path: &Path) -> Result<zip::ZipArchive<File>> {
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
fn refuse_duplicate_entries<R: Read + Seek, A: Read + Seek>(shown: &str, reader: R, archive: &zip::ZipArchive<A>) -> Result<()> {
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

/// Files of one sequence, addressed relative to the folder that holds `mav0/`.
trait Source {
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
}

/// Reads `rel` whole where it is at most `limit` bytes (a `sensor.yaml`); `None` if absent.
fn read_small(source: &mut dyn Source, rel: &str, limit: u64) -> Result<Option<Vec<u8>>> {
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

struct DirSource {
    dir: PathBuf,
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
        let path = self.dir.join(rel);
        match std::fs::metadata(&path) {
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
        let file = File::open(&path).map_err(|e| Error::io(path.display(), e))?;
        Ok(Some(Box::new(BufReader::with_capacity(READ_BUFFER, file))))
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
struct ZipSource<R> {
    path: PathBuf,
    prefix: String,
    archive: zip::ZipArchive<R>,
    limit: InflateLimit,
}

impl ZipSource<File> {
    fn open(path: &Path, prefix: String, limit: InflateLimit) -> Result<Self> {
        Ok(ZipSource { path: path.to_path_buf(), prefix, archive: open_zip(path)?, limit })
    }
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
fn next_size(bytes: u64) -> String {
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

fn read_sequence(source: &mut dyn Source, options: &LoadOptions) -> Result<Sequence> {
    let mut warnings = Vec::new();
    let imu_yaml = read_small(source, IMU_SENSOR, YAML_LIMIT)?;
    let range = imu_range(&source.display(IMU_SENSOR), imu_yaml.as_deref())?;
    let imu_path = source.display(IMU);
    let imu = match source.open(IMU)? {
        Some(reader) => Some(read_imu(&imu_path, reader, &range, &mut warnings)?),
        None => {
            warnings.push(Warning::new(imu_path, None, "no IMU data: only ground-truth statistics (biases) can be shown"));
            None
        }
    };
    let imu_rate_hz = imu.as_ref().map(|imu| 1.0 / super::median_dt_s(&imu.timestamp_ns));
    let ground_truth = read_ground_truth(source, options, imu_rate_hz, &mut warnings)?;
    let imu_model = imu_yaml.as_deref().and_then(|bytes| sensor_yaml::text(bytes, "comment"));
    let imu_serial =
        imu_yaml.as_deref().and_then(|bytes| sensor_yaml::text(bytes, "serial").or_else(|| sensor_yaml::text(bytes, "serial_number")));
    let imu_noise = imu_yaml.as_deref().and_then(|bytes| sensor_yaml::noise(&source.display(IMU_SENSOR), bytes, &mut warnings));
    Ok(Sequence {
        name: source.name(),
        source: source.display(""),
        imu,
        ground_truth,
        warnings,
        synthetic: None,
        imu_model,
        imu_serial,
        imu_noise,
    })
}

/// Per-axis limits of IMU readings: the defaults, or wider ones that `imu0/sensor.yaml` declares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ImuRange {
    gyro_rad_s: f64,
    acc_m_s2: f64,
    declared: bool,
}

/// The limits where no `sensor.yaml` declares any (ROS recordings, which the browser cannot read).
#[cfg(not(target_arch = "wasm32"))]
pub(crate) fn default_imu_range() -> ImuRange {
    ImuRange { gyro_rad_s: GYRO_RANGE_RAD_S, acc_m_s2: ACC_RANGE_M_S2, declared: false }
}

fn imu_range(path: &str, yaml: Option<&[u8]>) -> Result<ImuRange> {
    let mut range = ImuRange { gyro_rad_s: GYRO_RANGE_RAD_S, acc_m_s2: ACC_RANGE_M_S2, declared: false };
    let Some(yaml) = yaml else { return Ok(range) };
    if let Some((_, v)) = sensor_yaml::positive_scalar(path, yaml, "gyroscope_range")?.filter(|&(_, v)| v > range.gyro_rad_s) {
        range.gyro_rad_s = v;
        range.declared = true;
    }
    if let Some((_, v)) = sensor_yaml::positive_scalar(path, yaml, "accelerometer_range")?.filter(|&(_, v)| v > range.acc_m_s2) {
        range.acc_m_s2 = v;
        range.declared = true;
    }
    Ok(range)
}

/// Reads `imu0/data.csv`: timestamp [ns] and w_RS_S xyz, a_RS_S xyz. Rows with a value beyond
/// `range` are skipped and warned: one corrupt number (`1e308`, a 1000 rad/s spike) would
/// otherwise dominate every mean and variance of the sequence.
pub(crate) fn read_imu(path: &str, reader: impl BufRead, range: &ImuRange, warnings: &mut Vec<Warning>) -> Result<Imu> {
    let rows = table::Table::new(path, reader).parse(6, TimeUnit::NanosecondsOrInferred, warnings)?;
    imu_from_rows(path, rows, range, warnings)
}

/// IMU rows (ω xyz, a xyz per timestamp) to [`Imu`], whatever file they came from: values
/// beyond `range` skipped, gaps said.
pub(crate) fn imu_from_rows(path: &str, mut rows: Rows, range: &ImuRange, warnings: &mut Vec<Warning>) -> Result<Imu> {
    const AXES: [&str; 6] = ["ω_x", "ω_y", "ω_z", "a_x", "a_y", "a_z"];
    let rule = format!(
        "with a value beyond the physical range (per axis |ω| ≤ {} rad/s, |a| ≤ {} m/s²{})",
        range.gyro_rad_s,
        range.acc_m_s2,
        if range.declared { ", as imu0/sensor.yaml declares" } else { "" },
    );
    let beyond = |r: &[f64]| (0..6).find(|&k| r[k].abs() > if k < 3 { range.gyro_rad_s } else { range.acc_m_s2 });
    skip_rows(
        path,
        &mut rows,
        &rule,
        warnings,
        |r| beyond(r).is_some(),
        |r| {
            let k = beyond(r).unwrap_or(0);
            format!("{} = {} {}", AXES[k], number(r[k]), if k < 3 { "rad/s" } else { "m/s²" })
        },
    );
    if rows.len() < 2 {
        return Err(Error::file(path, "fewer than two IMU samples"));
    }
    warn_gaps(path, &rows, warnings);
    let column = |i: usize, offset: usize| {
        let r = rows.row(i);
        Vec3::new(r[offset], r[offset + 1], r[offset + 2])
    };
    Ok(Imu {
        gyro_rad_s: (0..rows.len()).map(|i| column(i, 0)).collect(),
        acc_m_s2: (0..rows.len()).map(|i| column(i, 3)).collect(),
        timestamp_ns: rows.timestamp_ns,
    })
}

/// Says where samples are missing: an interval over 2.5 times the median.
fn warn_gaps(path: &str, rows: &Rows, warnings: &mut Vec<Warning>) {
    let median = super::median_dt_s(&rows.timestamp_ns);
    let gaps: Vec<(usize, f64)> = rows
        .timestamp_ns
        .windows(2)
        .enumerate()
        .map(|(i, w)| (i + 1, (w[1] - w[0]) as f64 * 1e-9))
        .filter(|&(_, dt)| dt > 2.5 * median)
        .collect();
    if let Some(&(i, dt)) = gaps.first() {
        let longest = gaps.iter().map(|g| g.1).fold(0.0, f64::max);
        warnings.push(Warning::new(
            path,
            Some(rows.lines[i] as usize),
            format!("{} gap(s) in the samples (first {:.3} s, longest {:.3} s, median interval {:.4} s): integrated across with the actual interval", gaps.len(), dt, longest, median),
        ));
    }
}

fn read_ground_truth(
    source: &mut dyn Source,
    options: &LoadOptions,
    imu_rate_hz: Option<f64>,
    warnings: &mut Vec<Warning>,
) -> Result<GroundTruth> {
    let state = format!("{STATE_DIR}/data.csv");
    let tum: Vec<String> = source.list(STATE_DIR).into_iter().filter(|n| n.ends_with(".txt")).map(|n| format!("{STATE_DIR}/{n}")).collect();
    let mut candidates: Vec<String> = Vec::new();
    if options.prefer_poses {
        candidates.extend(tum.iter().cloned());
        candidates.push(state);
    } else {
        candidates.push(state);
        candidates.extend(tum.iter().cloned());
    }
    candidates.extend(POSE_CSVS.iter().map(|s| s.to_string()));
    let mut positions_only: Option<String> = None;
    for rel in candidates {
        if !source.exists(&rel) {
            continue;
        }
        let path = source.display(&rel);
        // The state file and TUM files hold IMU poses; the marker folders hold the marker's.
        let marker_dir = POSE_CSVS.contains(&rel.as_str()).then(|| rel.trim_end_matches("/data.csv").to_string());
        if marker_dir.is_some() {
            let Some(reader) = source.open(&rel)? else { continue };
            if table::Table::new(&path, reader).first_row_width()? == Some(4) {
                warnings.push(Warning::new(
                    &path,
                    None,
                    "positions only (no orientation, as EuRoC's leica0 prism): not usable as ground truth, since PGT angular rate and body-frame acceleration need the orientation; skipped",
                ));
                positions_only.get_or_insert(path);
                continue;
            }
        }
        let body_from_sensor = match &marker_dir {
            Some(dir) => Some(marker_extrinsics(source, dir, warnings)?),
            None => None,
        };
        let Some(reader) = source.open(&rel)? else { continue };
        let gt = parse_ground_truth(&path, reader, rel.ends_with(".txt"), options, body_from_sensor.as_ref(), warnings)?;
        warn_slow_ground_truth(&path, &gt, imu_rate_hz, warnings);
        return Ok(gt);
    }
    let also = positions_only.map_or(String::new(), |p| format!(" ({p} has positions only)"));
    Err(Error::file(
        source.display("mav0"),
        format!(
            "no ground truth: expected {STATE_DIR}/data.csv, a TUM pose file ({STATE_DIR}/*.txt), or poses in {}{also}",
            POSE_CSVS.join(" or ")
        ),
    ))
}

/// Says when ground truth comes slower than the IMU (interpolated between states).
pub(crate) fn warn_slow_ground_truth(path: &str, gt: &GroundTruth, imu_rate_hz: Option<f64>, warnings: &mut Vec<Warning>) {
    let (rate, imu_rate) = (gt.rate_hz(), imu_rate_hz.unwrap_or(100.0));
    if rate < 0.9 * imu_rate {
        warnings.push(Warning::new(
            path,
            None,
            format!(
                "ground truth at {rate:.0} Hz, below the IMU's {imu_rate:.0} Hz: interpolated linearly (slerp for orientation), so PGT is piecewise constant between states (constant acceleration and angular rate over each {:.3} s interval)",
                1.0 / rate
            ),
        ));
    }
}

/// `T_BS` (body = IMU from marker) of the marker folder `dir`, or identity, said, when its
/// `sensor.yaml` or the `T_BS` in it is absent.
fn marker_extrinsics(source: &mut dyn Source, dir: &str, warnings: &mut Vec<Warning>) -> Result<Isometry3<f64>> {
    let rel = format!("{dir}/sensor.yaml");
    let path = source.display(&rel);
    let found = match read_small(source, &rel, YAML_LIMIT)? {
        Some(bytes) => sensor_yaml::body_from_sensor(&path, &bytes)?,
        None => None,
    };
    Ok(marker_to_imu(&path, found, warnings))
}

/// The `T_BS` found in the marker's `sensor.yaml` at `path`, or identity; either said.
pub(crate) fn marker_to_imu(path: &str, found: Option<Isometry3<f64>>, warnings: &mut Vec<Warning>) -> Isometry3<f64> {
    match found {
        Some(t_bs) => {
            warnings.push(Warning::new(
                path,
                None,
                format!(
                    "marker poses taken to the IMU frame with T_BS (rotation {:.2}°, lever arm {:.3} m)",
                    t_bs.rotation.angle().to_degrees(),
                    t_bs.translation.vector.norm()
                ),
            ));
            t_bs
        }
        None => {
            warnings.push(Warning::new(
                path,
                None,
                "no T_BS (marker to IMU) here: identity assumed, so PGT is the marker's motion, in its axes, not the IMU's",
            ));
            Isometry3::identity()
        }
    }
}

/// Parses a ground-truth file: EuRoC's 17-column state, an 8-column pose CSV
/// (t [ns], p xyz, q wxyz), or TUM text (t [s], p xyz, q xyzw).
///
/// Marker poses are first taken to the IMU: `world_from_imu = world_from_marker · T_BS⁻¹`
/// (`T_BS` maps marker coordinates to the IMU's, so the IMU sits at `p_marker − R_imu p_BS`).
/// Pose-only ground truth then gets its orientation smoothed where it is noisy, and its velocity
/// from the IMU positions (the lever arm's `ω × r` included); the noise floor left in PGT is warned.
pub(crate) fn parse_ground_truth(
    path: &str,
    reader: impl BufRead,
    tum: bool,
    options: &LoadOptions,
    body_from_sensor: Option<&Isometry3<f64>>,
    warnings: &mut Vec<Warning>,
) -> Result<GroundTruth> {
    let mut table = table::Table::new(path, reader);
    let width = table.first_row_width()?.ok_or_else(|| Error::file(path, "no data rows"))?;
    let (unit, layout) = match (tum, width) {
        (true, 8) => (TimeUnit::Seconds, GroundTruthLayout::Tum),
        (true, n) => return Err(Error::file(path, format!("TUM pose file: expected 8 fields (t tx ty tz qx qy qz qw), found {n}"))),
        (false, 17) => (TimeUnit::NanosecondsOrInferred, GroundTruthLayout::State),
        (false, 8) => (TimeUnit::NanosecondsOrInferred, GroundTruthLayout::Pose8),
        (false, n) => {
            return Err(Error::file(
                path,
                format!("expected 17 columns (EuRoC state: t, p, q, v, b_w, b_a) or 8 (pose: t, p, q), found {n}"),
            ))
        }
    };
    let rows = table.parse(width - 1, unit, warnings)?;
    ground_truth_from_rows(path, rows, layout, options, body_from_sensor, warnings)
}

/// The columns of ground-truth rows (after the timestamp).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum GroundTruthLayout {
    /// EuRoC's state: p, q wxyz, v, b_w, b_a.
    State,
    /// Poses: p, q wxyz.
    Pose8,
    /// TUM poses: p, q xyzw.
    Tum,
    /// p, q wxyz, world-frame velocity; no biases (nav_msgs/Odometry).
    PoseVelocity,
}

/// Ground-truth rows to [`GroundTruth`], whatever file they came from (see [`parse_ground_truth`]).
pub(crate) fn ground_truth_from_rows(
    path: &str,
    rows: Rows,
    layout: GroundTruthLayout,
    options: &LoadOptions,
    body_from_sensor: Option<&Isometry3<f64>>,
    warnings: &mut Vec<Warning>,
) -> Result<GroundTruth> {
    let tum = layout == GroundTruthLayout::Tum;
    let kind = match layout {
        GroundTruthLayout::State | GroundTruthLayout::PoseVelocity => GroundTruthKind::Full,
        GroundTruthLayout::Pose8 | GroundTruthLayout::Tum => GroundTruthKind::PoseOnly,
    };
    let mut rows = rows;
    skip_implausible_states(path, &mut rows, matches!(layout, GroundTruthLayout::State | GroundTruthLayout::PoseVelocity), warnings);
    if rows.len() < 2 {
        return Err(Error::file(path, "fewer than two ground-truth states"));
    }
    warn_gaps(path, &rows, warnings);
    let v3 = |r: &[f64], o: usize| Vec3::new(r[o], r[o + 1], r[o + 2]);
    let mut world_from_imu = Vec::with_capacity(rows.len());
    for i in 0..rows.len() {
        let r = rows.row(i);
        let q = if tum { Quaternion::new(r[6], r[3], r[4], r[5]) } else { Quaternion::new(r[3], r[4], r[5], r[6]) };
        let norm = q.norm();
        if !(0.5..=1.5).contains(&norm) {
            return Err(Error::parse(
                path,
                rows.lines[i] as usize,
                format!("quaternion norm {norm:.3} is not close to 1: not an orientation"),
            ));
        }
        world_from_imu.push(UnitQuaternion::from_quaternion(q));
    }
    let mut position_in_world: Vec<Vec3> = (0..rows.len()).map(|i| v3(rows.row(i), 0)).collect();
    let (velocity_in_world, gyro_bias, acc_bias) = match kind {
        GroundTruthKind::Full if layout == GroundTruthLayout::PoseVelocity => {
            ((0..rows.len()).map(|i| v3(rows.row(i), 7)).collect(), None, None)
        }
        GroundTruthKind::Full => (
            (0..rows.len()).map(|i| v3(rows.row(i), 7)).collect(),
            Some((0..rows.len()).map(|i| v3(rows.row(i), 10)).collect()),
            Some((0..rows.len()).map(|i| v3(rows.row(i), 13)).collect()),
        ),
        GroundTruthKind::PoseOnly => {
            let (h_v, h_r) = (options.velocity_half_window_s, options.orientation_half_window_s);
            // Each pose to the IMU first, so that what follows treats IMU poses whatever the file.
            if let Some(t_bs) = body_from_sensor {
                let imu_from_marker = t_bs.inverse();
                for (p, q) in position_in_world.iter_mut().zip(world_from_imu.iter_mut()) {
                    let world_from_imu = Isometry3::from_parts(Translation3::from(*p), *q) * imu_from_marker;
                    *p = world_from_imu.translation.vector;
                    *q = world_from_imu.rotation;
                }
            }
            let floor = noise_floor(&rows.timestamp_ns, &position_in_world, &world_from_imu, h_v, h_r);
            // Smoothing trades true fast rotation for noise: only where the noise is worth it.
            let smooth = h_r > 0.0 && floor.is_some_and(|f| f.gyro_unsmoothed_rad_s > SMOOTH_ORIENTATION_ABOVE_RAD_S);
            if smooth {
                world_from_imu = smooth_orientation(&rows.timestamp_ns, &world_from_imu, h_r);
            }
            let said = match floor {
                None => "too few states to estimate the noise floor this leaves in PGT".to_string(),
                Some(f) => {
                    let (gyro, how) = if smooth {
                        (f.gyro_rad_s, format!("orientation smoothed (±{h_r} s: {:.3} rad/s of noise unsmoothed)", f.gyro_unsmoothed_rad_s))
                    } else {
                        (
                            f.gyro_unsmoothed_rad_s,
                            format!("orientation not smoothed (its jitter leaves under {SMOOTH_ORIENTATION_ABOVE_RAD_S} rad/s in PGT, and smoothing would also remove true fast rotation)"),
                        )
                    };
                    format!(
                        "{how}; estimated pose noise {:.3} mm, {:.4}° per axis, which leaves about {gyro:.4} rad/s in PGT angular rate and {:.4} m/s² in PGT acceleration (RMS per axis: the noise floor of X − PGT)",
                        f.position_m * 1e3,
                        f.rotation_rad.to_degrees(),
                        f.acc_m_s2
                    )
                }
            };
            warnings.push(Warning::new(
                path,
                None,
                format!("pose-only ground truth: velocity from a smoothing differentiator (±{h_v} s), {said}; PB unavailable (no provided biases)"),
            ));
            (differentiate(&rows.timestamp_ns, &position_in_world, h_v), None, None)
        }
    };
    Ok(GroundTruth {
        kind,
        source: path.to_string(),
        timestamp_ns: rows.timestamp_ns,
        position_in_world,
        world_from_imu,
        velocity_in_world,
        gyro_bias,
        acc_bias,
    })
}

/// Skips, with a warning naming their lines, the ground-truth rows beyond its physical range:
/// a position farther than [`GROUND_TRUTH_RADIUS_M`] from the median position (the median of
/// each axis, which a few corrupt rows cannot move), or a recorded speed (columns 7 to 9, where
/// `has_velocity`) above [`GROUND_TRUTH_SPEED_M_S`]. One position of `1e300` would otherwise
/// turn every position error of the sequence into infinity.
fn skip_implausible_states(path: &str, rows: &mut Rows, has_velocity: bool, warnings: &mut Vec<Warning>) {
    let n = rows.len();
    if n == 0 {
        return;
    }
    let median = |axis: usize| {
        let mut values: Vec<f64> = (0..n).map(|i| rows.row(i)[axis]).collect();
        *values.select_nth_unstable_by(n / 2, f64::total_cmp).1
    };
    let centre = Vec3::new(median(0), median(1), median(2));
    let rule = format!(
        "beyond ground truth's physical range (positions within {GROUND_TRUTH_RADIUS_M} m of the median position, speeds up to {GROUND_TRUTH_SPEED_M_S} m/s)"
    );
    let far = |r: &[f64]| (Vec3::new(r[0], r[1], r[2]) - centre).norm() > GROUND_TRUTH_RADIUS_M;
    let speed = |r: &[f64]| if has_velocity { Vec3::new(r[7], r[8], r[9]).norm() } else { 0.0 };
    skip_rows(
        path,
        rows,
        &rule,
        warnings,
        |r| far(r) || speed(r) > GROUND_TRUTH_SPEED_M_S,
        |r| {
            if far(r) {
                format!("position ({}, {}, {}) m", number(r[0]), number(r[1]), number(r[2]))
            } else {
                format!("speed {} m/s", number(speed(r)))
            }
        },
    );
}

/// A value as a warning quotes it: `1e308`, not 309 digits.
fn number(x: f64) -> String {
    if x.abs() >= 1e6 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Drops the rows that are `bad`, with one warning naming `path`, the `rule` they break, every
/// line dropped, and the first of them as `describe` says it (called once).
fn skip_rows(
    path: &str,
    rows: &mut Rows,
    rule: &str,
    warnings: &mut Vec<Warning>,
    mut bad: impl FnMut(&[f64]) -> bool,
    describe: impl Fn(&[f64]) -> String,
) {
    let mut first_bad = None;
    let dropped = rows.retain(|r| {
        let drop = bad(r);
        if drop && first_bad.is_none() {
            first_bad = Some(describe(r));
        }
        !drop
    });
    if let (Some(&first), Some(example)) = (dropped.first(), first_bad) {
        let n = dropped.len();
        let plural = if n == 1 { "" } else { "s" };
        warnings.push(Warning::new(
            path,
            Some(first as usize),
            format!(
                "skipped {n} row{plural} {rule}: line{plural} {}; first {example}",
                table::list_lines(dropped.iter().map(|&l| l as usize))
            ),
        ));
    }
}

/// Writes `seq` in the EuRoC ASL layout under `dir` (`mav0/imu0/data.csv` and
/// `mav0/state_groundtruth_estimate0/data.csv`: 17 columns with biases, else 8-column poses),
/// numbers in shortest round-trip form so that loading gives back the same values.
pub fn write(seq: &Sequence, dir: &Path) -> Result<()> {
    use std::fmt::Write as _;
    let write_file = |rel: &str, text: String| -> Result<()> {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent.display(), e))?;
        }
        crate::files::write_atomic(&path, text.as_bytes())
    };
    if let Some(imu) = &seq.imu {
        let mut s = String::from("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
        for ((t, w), a) in imu.timestamp_ns.iter().zip(&imu.gyro_rad_s).zip(&imu.acc_m_s2) {
            let _ = writeln!(s, "{t},{},{},{},{},{},{}", w.x, w.y, w.z, a.x, a.y, a.z);
        }
        write_file(IMU, s)?;
        if seq.imu_model.is_some() || seq.imu_serial.is_some() || seq.imu_noise.is_some() {
            let mut yaml = String::from("%YAML:1.0\nsensor_type: imu\n");
            if let Some(model) = &seq.imu_model {
                let _ = writeln!(yaml, "comment: {model}");
            }
            if let Some(serial) = &seq.imu_serial {
                let _ = writeln!(yaml, "serial: {serial}");
            }
            if let Some(noise) = &seq.imu_noise {
                let keys = [
                    ("gyroscope_noise_density", noise.gyroscope_noise_density, "rad / s / sqrt(Hz)"),
                    ("gyroscope_random_walk", noise.gyroscope_random_walk, "rad / s^2 / sqrt(Hz)"),
                    ("accelerometer_noise_density", noise.accelerometer_noise_density, "m / s^2 / sqrt(Hz)"),
                    ("accelerometer_random_walk", noise.accelerometer_random_walk, "m / s^3 / sqrt(Hz)"),
                ];
                for (key, value, unit) in keys {
                    if let Some(v) = value {
                        let _ = writeln!(yaml, "{key}: {v:e} # [ {unit} ] continuous-time");
                    }
                }
            }
            write_file(IMU_SENSOR, yaml)?;
        }
    }
    let gt = &seq.ground_truth;
    let mut s = String::new();
    let full = gt.kind == GroundTruthKind::Full;
    s.push_str(if full {
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n"
    } else {
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n"
    });
    for i in 0..gt.timestamp_ns.len() {
        let (p, q) = (gt.position_in_world[i], gt.world_from_imu[i]);
        let _ = write!(s, "{},{},{},{},{},{},{},{}", gt.timestamp_ns[i], p.x, p.y, p.z, q.w, q.i, q.j, q.k);
        if let (true, Some(bw), Some(ba)) = (full, &gt.gyro_bias, &gt.acc_bias) {
            let (v, bw, ba) = (gt.velocity_in_world[i], bw[i], ba[i]);
            let _ = write!(s, ",{},{},{},{},{},{},{},{},{}", v.x, v.y, v.z, bw.x, bw.y, bw.z, ba.x, ba.y, ba.z);
        }
        s.push('\n');
    }
    write_file(&format!("{STATE_DIR}/data.csv"), s)
}

#[cfg(test)]
mod tests {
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
