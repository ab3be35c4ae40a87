//! EuRoC ASL layout, from a folder, a `.zip` (read in place), or a folder of many sequences.

use std::fs::File;
use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Quaternion, UnitQuaternion};

use super::table::{self, Rows, TimeUnit};
use super::{differentiate, GroundTruth, GroundTruthKind, Imu, Sequence, Vec3};
use crate::error::{Error, Result, Warning};
use crate::progress::Observer;

const IMU: &str = "mav0/imu0/data.csv";
const STATE_DIR: &str = "mav0/state_groundtruth_estimate0";
const POSE_CSVS: [&str; 2] = ["mav0/mocap0/data.csv", "mav0/vicon0/data.csv"];

/// How to read a sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Half-width of the smoothing differentiator that derives velocity from pose-only ground
    /// truth, seconds (a local quadratic fit over ±this; 0.1 s keeps millimetre position noise
    /// below 0.1 m/s² in PGT acceleration at 200 Hz).
    pub velocity_half_window_s: f64,
    /// Use a pose-only file (TUM `.txt`) even where the full 17-column state file exists.
    pub prefer_poses: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { velocity_half_window_s: 0.1, prefer_poses: false }
    }
}

/// Loads everything under `path`: one sequence folder (holding `mav0/`), one EuRoC `.zip`, or a
/// folder of such folders and zips. With many, a sequence that fails is returned beside those
/// that loaded, so one bad recording does not hide the others.
pub fn load(path: &Path, options: &LoadOptions, observer: &dyn Observer) -> Result<Loaded> {
    let targets = discover(path)?;
    let mut loaded = Loaded::default();
    let total = targets.len() as u64;
    for (i, target) in targets.into_iter().enumerate() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        let name = target.display();
        observer.progress(i as u64, total, &name);
        let result = target.open().and_then(|mut source| read_sequence(source.as_mut(), options));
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
}

/// One sequence to read: a folder, or a prefix inside a zip.
enum Target {
    Dir(PathBuf),
    Zip { path: PathBuf, prefix: String },
}

impl Target {
    fn display(&self) -> String {
        match self {
            Target::Dir(p) => p.display().to_string(),
            Target::Zip { path, prefix } if prefix.is_empty() => path.display().to_string(),
            Target::Zip { path, prefix } => format!("{}!{prefix}", path.display()),
        }
    }
    fn open(self) -> Result<Box<dyn Source>> {
        Ok(match self {
            Target::Dir(dir) => Box::new(DirSource { dir }),
            Target::Zip { path, prefix } => Box::new(ZipSource::open(&path, prefix)?),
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
        if !is_zip(path) {
            return Err(Error::file(
                path.display(),
                "not a folder or a .zip: give a EuRoC sequence folder (holding mav0/), its .zip, or a folder of them",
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
        }
    }
    if targets.is_empty() {
        return Err(Error::file(path.display(), "no EuRoC sequence here: expected mav0/, sequence folders holding mav0/, or .zip files"));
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
    let archive = zip::ZipArchive::new(Cursor::new(Arc::<[u8]>::from(bytes)))
        .map_err(|e| Error::file(name, format!("not a readable zip archive (truncated or corrupt?): {e}")))?;
    let prefixes = mav0_prefixes(&path, &archive)?;
    let total = prefixes.len();
    let mut loaded = Loaded::default();
    for prefix in prefixes {
        let mut source = ZipSource { path: path.clone(), prefix, archive: archive.clone() };
        match read_sequence(&mut source, options) {
            Ok(seq) => loaded.sequences.push(seq),
            Err(e) if total == 1 => return Err(e),
            Err(e) => loaded.failed.push((source.display(""), e)),
        }
    }
    Ok(loaded)
}

fn open_zip(path: &Path) -> Result<zip::ZipArchive<File>> {
    let file = File::open(path).map_err(|e| Error::io(path.display(), e))?;
    zip::ZipArchive::new(file).map_err(|e| Error::file(path.display(), format!("not a readable zip archive (truncated or corrupt?): {e}")))
}

/// Files of one sequence, addressed relative to the folder that holds `mav0/`.
trait Source {
    /// The sequence's name.
    fn name(&self) -> String;
    /// How to name `rel` to the user.
    fn display(&self, rel: &str) -> String;
    /// Contents of `rel`, or `None` if absent.
    fn read(&mut self, rel: &str) -> Result<Option<Vec<u8>>>;
    /// File names directly inside folder `rel`.
    fn list(&mut self, rel: &str) -> Vec<String>;
}

struct DirSource {
    dir: PathBuf,
}

impl Source for DirSource {
    fn name(&self) -> String {
        self.dir.file_name().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned())
    }
    fn display(&self, rel: &str) -> String {
        self.dir.join(rel).display().to_string()
    }
    fn read(&mut self, rel: &str) -> Result<Option<Vec<u8>>> {
        let path = self.dir.join(rel);
        match std::fs::read(&path) {
            Ok(bytes) => Ok(Some(bytes)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(path.display(), e)),
        }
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
}

impl ZipSource<File> {
    fn open(path: &Path, prefix: String) -> Result<Self> {
        Ok(ZipSource { path: path.to_path_buf(), prefix, archive: open_zip(path)? })
    }
}

impl<R: Read + Seek> Source for ZipSource<R> {
    fn name(&self) -> String {
        let from_prefix = self.prefix.trim_end_matches('/').rsplit('/').next().filter(|s| !s.is_empty());
        match from_prefix {
            Some(name) => name.to_string(),
            None => self.path.file_stem().map_or_else(|| "sequence".into(), |n| n.to_string_lossy().into_owned()),
        }
    }
    fn display(&self, rel: &str) -> String {
        format!("{}!{}{rel}", self.path.display(), self.prefix)
    }
    fn read(&mut self, rel: &str) -> Result<Option<Vec<u8>>> {
        let name = format!("{}{rel}", self.prefix);
        let display = self.display(rel);
        let mut entry = match self.archive.by_name(&name) {
            Ok(entry) => entry,
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(Error::file(display, format!("cannot read zip entry: {e}"))),
        };
        let mut bytes = Vec::with_capacity(entry.size().min(1 << 30) as usize);
        entry.read_to_end(&mut bytes).map_err(|e| Error::file(&display, format!("zip entry is corrupt or truncated: {e}")))?;
        Ok(Some(bytes))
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
    let imu = match source.read(IMU)? {
        Some(bytes) => Some(read_imu(&source.display(IMU), &bytes, &mut warnings)?),
        None => {
            warnings.push(Warning::new(source.display(IMU), None, "no IMU data: only ground-truth statistics (biases) can be shown"));
            None
        }
    };
    let ground_truth = read_ground_truth(source, options, &mut warnings)?;
    Ok(Sequence { name: source.name(), source: source.display(""), imu, ground_truth, warnings, synthetic: None })
}

/// Reads `imu0/data.csv`: timestamp [ns] and w_RS_S xyz, a_RS_S xyz.
pub(crate) fn read_imu(path: &str, bytes: &[u8], warnings: &mut Vec<Warning>) -> Result<Imu> {
    let rows = table::parse(path, bytes, 6, TimeUnit::Nanoseconds, warnings)?;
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

fn read_ground_truth(source: &mut dyn Source, options: &LoadOptions, warnings: &mut Vec<Warning>) -> Result<GroundTruth> {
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
    for rel in candidates {
        let Some(bytes) = source.read(&rel)? else { continue };
        let path = source.display(&rel);
        let gt = parse_ground_truth(&path, &bytes, rel.ends_with(".txt"), options, warnings)?;
        if gt.rate_hz() < 100.0 {
            warnings.push(Warning::new(
                &path,
                None,
                format!(
                    "ground truth at {:.0} Hz, below the IMU rate: interpolated, so PGT signals are smooth between states",
                    gt.rate_hz()
                ),
            ));
        }
        if gt.kind == GroundTruthKind::PoseOnly {
            warnings.push(Warning::new(
                &path,
                None,
                "pose-only ground truth: velocity derived by a smoothing differentiator; PB unavailable (no provided biases)",
            ));
        }
        return Ok(gt);
    }
    Err(Error::file(
        source.display("mav0"),
        format!("no ground truth: expected {STATE_DIR}/data.csv, a TUM pose file ({STATE_DIR}/*.txt), or {}", POSE_CSVS.join(" or ")),
    ))
}

/// Parses a ground-truth file: EuRoC's 17-column state, an 8-column pose CSV
/// (t [ns], p xyz, q wxyz), or TUM text (t [s], p xyz, q xyzw).
pub(crate) fn parse_ground_truth(
    path: &str,
    bytes: &[u8],
    tum: bool,
    options: &LoadOptions,
    warnings: &mut Vec<Warning>,
) -> Result<GroundTruth> {
    let width = table::first_row_width(bytes).ok_or_else(|| Error::file(path, "no data rows"))?;
    let (unit, kind) = match (tum, width) {
        (true, 8) => (TimeUnit::Seconds, GroundTruthKind::PoseOnly),
        (true, n) => return Err(Error::file(path, format!("TUM pose file: expected 8 fields (t tx ty tz qx qy qz qw), found {n}"))),
        (false, 17) => (TimeUnit::Nanoseconds, GroundTruthKind::Full),
        (false, 8) => (TimeUnit::Nanoseconds, GroundTruthKind::PoseOnly),
        (false, n) => {
            return Err(Error::file(
                path,
                format!("expected 17 columns (EuRoC state: t, p, q, v, b_w, b_a) or 8 (pose: t, p, q), found {n}"),
            ))
        }
    };
    let rows = table::parse(path, bytes, width - 1, unit, warnings)?;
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
    let position_in_world: Vec<Vec3> = (0..rows.len()).map(|i| v3(rows.row(i), 0)).collect();
    let (velocity_in_world, gyro_bias, acc_bias) = match kind {
        GroundTruthKind::Full => (
            (0..rows.len()).map(|i| v3(rows.row(i), 7)).collect(),
            Some((0..rows.len()).map(|i| v3(rows.row(i), 10)).collect()),
            Some((0..rows.len()).map(|i| v3(rows.row(i), 13)).collect()),
        ),
        GroundTruthKind::PoseOnly => (differentiate(&rows.timestamp_ns, &position_in_world, options.velocity_half_window_s), None, None),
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
        crate::report::write_atomic(&path, text.as_bytes())
    };
    if let Some(imu) = &seq.imu {
        let mut s = String::from("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
        for ((t, w), a) in imu.timestamp_ns.iter().zip(&imu.gyro_rad_s).zip(&imu.acc_m_s2) {
            let _ = writeln!(s, "{t},{},{},{},{},{},{}", w.x, w.y, w.z, a.x, a.y, a.z);
        }
        write_file(IMU, s)?;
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
