//! Calibrated IMU out, for the VIO downstream: a recording written again with a calibrator's
//! output as its IMU, in the format it came in, and the noise model beside it ([`noise`]).
//!
//! - Every IMU sample is calibrated, ground truth or not (a VIO reads them all). The networks
//!   are causal, so inside the span with ground truth the values are those the evaluation's NN
//!   has wherever the IMU does not start before the ground truth (where it does, the first
//!   receptive field of that span differs: the evaluation's networks start there).
//! - A EuRoC folder or zip becomes a EuRoC folder: every file of the recording copied byte for
//!   byte, but `mav0/imu0/data.csv`, whose header lines are kept and whose rows hold the input's
//!   stamps with the calibrated values (shortest round-trip numbers, so that reading gives back
//!   the same floats). Rows the loader skipped (NaN, beyond the physical range) are not written.
//! - A ROS 1 bag or an MCAP file becomes one of its kind ([`crate::dataset::rewrite_recording`]):
//!   every message copied, the IMU topic rewritten (or added beside, under a suffix), header
//!   stamps and frame ids kept, the covariance diagonals the noise model's per-sample variances.
//! - A plain IMU table becomes a table with the same header.
//!
//! Nothing is written in place: the output must not exist (a folder) or is replaced atomically
//! (a file), and an output that is the input, or inside it, is refused.

pub mod noise;

use std::io::{BufRead, Read as _, Write as _};
use std::path::{Path, PathBuf};

use crate::calib::{Calibration, Calibrators};
use crate::dataset::Sequence;
use crate::error::{Error, Result};
use crate::files;
use crate::progress::Observer;
use crate::Vec3;

/// The IMU of a recording after a calibrator: one value per sample, every sample.
#[derive(Debug, Clone)]
pub struct CalibratedImu {
    /// The input's stamps, ns.
    pub timestamp_ns: Vec<i64>,
    /// Angular rate, rad/s: the calibrator's, or RAW where it has no gyroscope model.
    pub gyro: Vec<Vec3>,
    /// Specific force, m/s²: the calibrator's, or RAW where it has no accelerometer model.
    pub acc: Vec<Vec3>,
    /// Whether the calibrator changed the gyroscope's, then the accelerometer's.
    pub changed: [bool; 2],
}

/// Runs `calibrators` over every IMU sample of `seq`, a block per step: progress said, and
/// cancelled between blocks.
pub fn calibrate_imu(seq: &Sequence, calibrators: &Calibrators, observer: &dyn Observer) -> Result<CalibratedImu> {
    let imu = seq.imu.as_ref().ok_or_else(|| Error::file(&seq.source, "no IMU data to calibrate"))?;
    if calibrators.gyro.is_none() && calibrators.acc.is_none() {
        return Err(Error::file(&seq.source, "the calibrator set has no model: nothing to calibrate"));
    }
    let mut calibration = Calibration::new(calibrators, &imu.gyro_rad_s, &imu.acc_m_s2)?;
    loop {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        observer.progress((calibration.fraction() * 1000.0) as u64, 1000, &format!("calibrating {}", seq.name));
        if calibration.step(calibrators, 0)? {
            break;
        }
    }
    let (gyro, acc) = calibration.finish();
    let n = imu.timestamp_ns.len();
    let check = |values: &Option<Vec<Vec3>>, what: &str| -> Result<()> {
        match values {
            Some(v) if v.len() != n => {
                Err(Error::file(&seq.source, format!("the calibrator gave {} {what} values for {n} samples", v.len())))
            }
            Some(v) if v.iter().any(|x| !x.iter().all(|c| c.is_finite())) => {
                Err(Error::file(&seq.source, format!("the calibrator gave a value that is not finite ({what})")))
            }
            _ => Ok(()),
        }
    };
    check(&gyro, "angular-rate")?;
    check(&acc, "specific-force")?;
    Ok(CalibratedImu {
        timestamp_ns: imu.timestamp_ns.clone(),
        changed: [gyro.is_some(), acc.is_some()],
        gyro: gyro.unwrap_or_else(|| imu.gyro_rad_s.clone()),
        acc: acc.unwrap_or_else(|| imu.acc_m_s2.clone()),
    })
}

/// What [`export`] did.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The calibrated IMU written.
    pub imu: CalibratedImu,
    /// The noise model written beside it, or why there is none.
    pub noise: std::result::Result<noise::NoiseModel, String>,
    /// What was written.
    pub written: Written,
}

/// The recording `seq` was loaded from: its folder, zip or file (a zip's entry named by the zip).
pub fn input_path(seq: &Sequence) -> Option<PathBuf> {
    let path = PathBuf::from(seq.source.split('!').next()?);
    path.exists().then_some(path)
}

/// `<recording>_calibrated` beside `input`, of its kind (a folder for a EuRoC folder or zip).
pub fn default_out(input: &Path) -> PathBuf {
    let stem = input.file_stem().map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let parent = input.parent().unwrap_or(Path::new("."));
    match input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()) {
        Some(ext) if ext != "zip" => parent.join(format!("{stem}_calibrated.{ext}")),
        _ => parent.join(format!("{stem}_calibrated")),
    }
}

/// Calibrates every IMU sample of `seq` with `calibrators` (named `calibrator` in the files),
/// and writes the recording it was loaded from at `out` in its format, with the noise model
/// (Kalibr, OpenVINS, VINS-Mono) beside it and in a bag's covariances; `topic_suffix` keeps a
/// bag's IMU topic and adds the calibrated one beside it.
pub fn export(
    seq: &Sequence,
    calibrators: &Calibrators,
    calibrator: &str,
    out: &Path,
    topic_suffix: Option<&str>,
    observer: &dyn Observer,
) -> Result<Exported> {
    let input = input_path(seq).ok_or_else(|| {
        Error::file(&seq.source, "not a recording on disk: only a loaded folder, zip, bag, MCAP or table is written again")
    })?;
    files::refuse_outputs_onto_inputs(&[("the output", out)], &[&input])?;
    let imu = calibrate_imu(seq, calibrators, observer)?;
    let topic = seq.imu_topic.clone().unwrap_or_else(|| "/imu0".into());
    let topic = topic_suffix.map_or(topic.clone(), |suffix| format!("{topic}{suffix}"));
    let mut options = OutOptions { topic_suffix: topic_suffix.map(str::to_string), ..OutOptions::default() };
    let noise = noise::noise_model(seq, (&imu.gyro, &imu.acc), imu.changed);
    if let Ok(model) = &noise {
        options.covariance = Some(model.sample_variances());
        options.beside = vec![
            ("imu.yaml".into(), noise::kalibr_yaml(model, &seq.name, calibrator, &topic)),
            ("kalibr_imu_chain.yaml".into(), noise::openvins_yaml(model, &seq.name, calibrator, &topic)),
            ("vins_imu.yaml".into(), noise::vins_yaml(model, &seq.name, calibrator, &topic)),
        ];
    }
    let written = write_calibrated(&input, seq, &imu, out, &options, observer)?;
    Ok(Exported { imu, noise, written })
}

/// How the calibrated recording is written.
#[derive(Debug, Clone, Default)]
pub struct OutOptions {
    /// For a bag or MCAP: put the calibrated IMU on `<topic><suffix>`, beside the original.
    pub topic_suffix: Option<String>,
    /// For a bag or MCAP: the per-axis variances written on the covariance diagonals.
    pub covariance: Option<([f64; 3], [f64; 3])>,
    /// Text files written beside (a bag, MCAP or table) or inside (a EuRoC folder) the output:
    /// `(file name, contents)`.
    pub beside: Vec<(String, String)>,
}

/// What [`write_calibrated`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The output's files, in the order written (the recording first).
    pub files: Vec<PathBuf>,
    /// IMU samples written calibrated.
    pub samples: usize,
    /// Every other file or message copied unchanged.
    pub copied: u64,
}

/// Writes `input` (the recording `seq` was loaded from) at `out` with `imu` as its IMU, in the
/// format it came in (see the module's notes).
pub fn write_calibrated(
    input: &Path,
    seq: &Sequence,
    imu: &CalibratedImu,
    out: &Path,
    options: &OutOptions,
    observer: &dyn Observer,
) -> Result<Written> {
    files::refuse_outputs_onto_inputs(&[("the output", out)], &[input])?;
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("bag") | Some("mcap") => write_recording(input, seq, imu, out, options, observer),
        Some("csv") => write_table(input, imu, out, options),
        _ if input.join("data.csv").is_file() && !input.join("mav0").exists() => write_table(&input.join("data.csv"), imu, out, options),
        _ => write_euroc(input, imu, out, options, observer),
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn write_recording(
    input: &Path,
    seq: &Sequence,
    imu: &CalibratedImu,
    out: &Path,
    options: &OutOptions,
    observer: &dyn Observer,
) -> Result<Written> {
    use crate::dataset::{rewrite_recording, ImuRewrite, ImuTopicMode};
    let topic = seq.imu_topic.as_deref().ok_or_else(|| Error::file(input.display(), "no IMU topic was read from this recording"))?;
    let values = |stamp: i64| -> Option<([f64; 3], [f64; 3])> {
        let k = imu.timestamp_ns.binary_search(&stamp).ok()?;
        Some((imu.gyro[k].into(), imu.acc[k].into()))
    };
    let mode = match &options.topic_suffix {
        Some(suffix) => ImuTopicMode::Add { suffix: suffix.clone() },
        None => ImuTopicMode::Replace,
    };
    let rewrite = ImuRewrite { topic, mode, values: &values, covariance: options.covariance };
    let existed = out.exists();
    let summary = rewrite_recording(input, out, &rewrite, observer)?;
    if summary.rewritten == 0 {
        // A copy with nothing calibrated is not passed off as calibrated: removed where it is new.
        if !existed {
            let _ = std::fs::remove_file(out);
        }
        return Err(Error::file(
            input.display(),
            format!("no message of {topic} matched a calibrated sample by its header stamp (a recording whose stamps are all zero is read by receive time)"),
        ));
    }
    let mut written =
        Written { files: vec![out.to_path_buf()], samples: summary.rewritten as usize, copied: summary.messages - summary.rewritten };
    written.files.extend(write_beside(out, options)?);
    Ok(written)
}

#[cfg(target_arch = "wasm32")]
fn write_recording(input: &Path, _: &Sequence, _: &CalibratedImu, _: &Path, _: &OutOptions, _: &dyn Observer) -> Result<Written> {
    Err(Error::file(input.display(), "ROS bags and MCAP files are written by the command line, not in the browser"))
}

/// The text files of `options.beside`, next to the file `out`: `NAME` becomes `<out stem>.NAME`.
fn write_beside(out: &Path, options: &OutOptions) -> Result<Vec<PathBuf>> {
    let stem = out.file_stem().map_or_else(|| "calibrated".into(), |s| s.to_string_lossy().into_owned());
    let dir = out.parent().unwrap_or(Path::new("."));
    let mut paths = Vec::new();
    for (name, text) in &options.beside {
        let path = dir.join(format!("{stem}.{name}"));
        files::write_atomic(&path, text.as_bytes())?;
        paths.push(path);
    }
    Ok(paths)
}

/// The header lines (`#…`) at the top of an IMU table, or EuRoC's where it has none.
fn header_lines(reader: impl BufRead) -> Result<String> {
    let mut header = String::new();
    for line in reader.lines() {
        let line = line.map_err(|e| Error::file("IMU table", e.to_string()))?;
        if !line.trim_start().starts_with('#') {
            break;
        }
        header.push_str(line.trim_end_matches('\r'));
        header.push('\n');
    }
    if header.is_empty() {
        header = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n".into();
    }
    Ok(header)
}

/// The IMU table's text, `header` then one row per sample, written to `path`'s `file`.
/// Streamed to `file` through a buffer: an hours-long table is never held whole as text.
fn write_table_text(file: std::fs::File, path: &Path, header: &str, imu: &CalibratedImu) -> Result<()> {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    let fail = |e: std::io::Error| files::write_error(path, e);
    w.write_all(header.as_bytes()).map_err(fail)?;
    for ((t, g), a) in imu.timestamp_ns.iter().zip(&imu.gyro).zip(&imu.acc) {
        writeln!(w, "{t},{},{},{},{},{},{}", g.x, g.y, g.z, a.x, a.y, a.z).map_err(fail)?;
    }
    w.flush().map_err(fail)
}

fn write_table(input: &Path, imu: &CalibratedImu, out: &Path, options: &OutOptions) -> Result<Written> {
    let file = std::fs::File::open(input).map_err(|e| Error::io(input.display(), e))?;
    let header = header_lines(std::io::BufReader::new(file))?;
    let pending = files::PendingFile::create(out)?;
    write_table_text(pending.writer()?, out, &header, imu)?;
    pending.commit()?;
    let mut files = vec![out.to_path_buf()];
    files.extend(write_beside(out, options)?);
    Ok(Written { files, samples: imu.timestamp_ns.len(), copied: 0 })
}

/// The IMU table inside a EuRoC recording.
const IMU_TABLE: &str = "mav0/imu0/data.csv";

/// A EuRoC folder at `out` (which must not exist), from the folder or zip `input`, built in a
/// temporary folder beside `out` and renamed into place when whole.
fn write_euroc(input: &Path, imu: &CalibratedImu, out: &Path, options: &OutOptions, observer: &dyn Observer) -> Result<Written> {
    if out.exists() {
        return Err(Error::file(out.display(), "exists: the calibrated recording goes to a new folder (nothing is written over)"));
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent).map_err(|e| files::write_error(parent, e))?;
    let tmp = tempfile::Builder::new().prefix(".driftlab-").tempdir_in(parent).map_err(|e| files::write_error(parent, e))?;
    let (header, copied) = if input.is_dir() { copy_folder(input, tmp.path(), observer)? } else { copy_zip(input, tmp.path(), observer)? };
    let table = tmp.path().join(IMU_TABLE);
    std::fs::create_dir_all(table.parent().unwrap_or(tmp.path())).map_err(|e| files::write_error(&table, e))?;
    write_table_text(std::fs::File::create(&table).map_err(|e| files::write_error(&table, e))?, &table, &header, imu)?;
    for (name, text) in &options.beside {
        std::fs::write(tmp.path().join(name), text).map_err(|e| files::write_error(&tmp.path().join(name), e))?;
    }
    let kept = tmp.keep();
    if let Err(e) = std::fs::rename(&kept, out) {
        let _ = std::fs::remove_dir_all(&kept);
        return Err(files::write_error(out, e));
    }
    let mut written = vec![out.to_path_buf(), out.join(IMU_TABLE)];
    written.extend(options.beside.iter().map(|(name, _)| out.join(name)));
    Ok(Written { files: written, samples: imu.timestamp_ns.len(), copied })
}

/// Copies every regular file under `input` to `to` (the IMU table's header read, not the table);
/// returns that header and the count of files copied.
fn copy_folder(input: &Path, to: &Path, observer: &dyn Observer) -> Result<(String, u64)> {
    let mut header = None;
    let mut copied = 0;
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let dir = input.join(&rel);
        let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(dir.display(), e))?;
        for entry in entries {
            if observer.cancelled() {
                return Err(Error::Cancelled);
            }
            let entry = entry.map_err(|e| Error::io(dir.display(), e))?;
            let rel = rel.join(entry.file_name());
            let meta = std::fs::metadata(entry.path()).map_err(|e| Error::io(entry.path().display(), e))?;
            // A linked folder is not followed (a link to a parent would never end); a linked
            // file is copied as the file it names.
            let linked = entry.file_type().map_err(|e| Error::io(entry.path().display(), e))?.is_symlink();
            if meta.is_dir() && linked {
                continue;
            }
            if meta.is_dir() {
                std::fs::create_dir_all(to.join(&rel)).map_err(|e| files::write_error(&to.join(&rel), e))?;
                stack.push(rel);
            } else if rel == Path::new(IMU_TABLE) {
                let file = std::fs::File::open(entry.path()).map_err(|e| Error::io(entry.path().display(), e))?;
                header = Some(header_lines(std::io::BufReader::new(file))?);
            } else if meta.is_file() {
                std::fs::copy(entry.path(), to.join(&rel)).map_err(|e| files::write_error(&to.join(&rel), e))?;
                copied += 1;
                observer.progress(copied, copied + 1, &format!("copying {}", rel.display()));
            }
        }
    }
    let header = header.ok_or_else(|| Error::file(input.display(), format!("no {IMU_TABLE}: not the recording the IMU came from")))?;
    Ok((header, copied))
}

/// Extracts every file of the one recording in the zip `input` (the folder holding `mav0/`) to
/// `to`, but the IMU table, whose header is returned with the count of files copied.
fn copy_zip(input: &Path, to: &Path, observer: &dyn Observer) -> Result<(String, u64)> {
    let shown = input.display().to_string();
    let file = std::fs::File::open(input).map_err(|e| Error::io(&shown, e))?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| Error::file(&shown, format!("not a readable zip archive: {e}")))?;
    let prefixes: Vec<String> = archive.file_names().filter_map(|n| n.find("mav0/").map(|i| n[..i].to_string())).collect();
    let prefix = match prefixes.iter().min_by_key(|p| p.len()) {
        Some(p) if prefixes.iter().all(|q| q == p) => p.clone(),
        Some(_) => return Err(Error::file(&shown, "holds several recordings: calibrate one folder or zip at a time")),
        None => return Err(Error::file(&shown, "holds no mav0/ folder: not a EuRoC recording")),
    };
    let mut header = None;
    let mut copied = 0;
    let total = archive.len() as u64;
    for i in 0..archive.len() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        let mut entry = archive.by_index(i).map_err(|e| Error::file(&shown, e.to_string()))?;
        // Names that would leave the folder (`../`, absolute) are refused, not followed.
        let Some(name) = entry.enclosed_name() else {
            return Err(Error::file(&shown, format!("entry {} leaves the archive's folder: refused", entry.name())));
        };
        let Ok(rel) = name.strip_prefix(&prefix) else { continue };
        let rel = rel.to_path_buf();
        if entry.is_dir() {
            continue;
        }
        if rel == Path::new(IMU_TABLE) {
            header = Some(header_lines(std::io::BufReader::new(&mut entry))?);
            continue;
        }
        let path = to.join(&rel);
        std::fs::create_dir_all(path.parent().unwrap_or(to)).map_err(|e| files::write_error(&path, e))?;
        let mut file = std::fs::File::create(&path).map_err(|e| files::write_error(&path, e))?;
        // Within the loader's caps: a zip bomb stops here as it would on reading.
        let compressed = entry.compressed_size();
        let mut reader = crate::dataset::capped(&mut entry, compressed, crate::dataset::InflateLimit::default());
        let mut buf = vec![0u8; 64 << 10];
        loop {
            let n = reader.read(&mut buf).map_err(|e| Error::file(format!("{shown}!{}", rel.display()), e.to_string()))?;
            if n == 0 {
                break;
            }
            file.write_all(&buf[..n]).map_err(|e| files::write_error(&path, e))?;
        }
        file.flush().map_err(|e| files::write_error(&path, e))?;
        copied += 1;
        observer.progress(i as u64, total, &format!("copying {}", rel.display()));
    }
    let header = header.ok_or_else(|| Error::file(&shown, format!("no {IMU_TABLE}: not the recording the IMU came from")))?;
    Ok((header, copied))
}
