//! Rerun recordings (`.rrd`) for time scrubbing: every signal variant, its error against PGT,
//! the velocity and orientation drift, and the ground-truth and integrated trajectories in 3D,
//! on two timelines: [`TIMELINE_TIME`] (seconds from the sequence's first aligned sample) and
//! [`TIMELINE_SAMPLE`] (the sample index). A blueprint opens the viewer on a 3D view beside the
//! signal, error and drift plots.
//!
//! The data is streamed to the file in chunks of [`RecordOptions::chunk_rows`] rows, one entity
//! at a time, so that a recording never holds a second copy of a sequence in memory. It is
//! written to a temporary file beside the destination and renamed onto it only when whole
//! ([`Recorder::finish`]): a failed or cancelled recording, a full disk included, leaves no
//! partial `.rrd` behind, and a full disk is said as such.
//!
//! Entity tree, per sequence `<seq>` (variants absent from the sequence are left out):
//! - `<seq>/signals/{acc,gyro}/{raw,nn,pb,pgt}/{x,y,z}`: the signals, one row per IMU interval;
//! - `<seq>/errors/{acc,gyro}/{raw,nn,pb}/{x,y,z}`: `X − PGT`, one row per IMU interval;
//! - `<seq>/velocity/{raw,nn,pb,pgt}/{x,y,z,norm}`: `v̂ − v` of the velocity integrated with GT
//!   orientation (METHOD.md §6.2), m/s, at the display rate;
//! - `<seq>/orientation/{raw,nn,pb,pgt}/angle`: `‖Log(R_iᵀ R̂_i)‖`, degrees, at the display rate;
//! - `<seq>/world`: the 3D space (z up); `<seq>/world/gt` and `<seq>/world/<acc>_<gyro>` (e.g.
//!   `pb_nn`: PB acceleration with NN angular rate) are the trajectories as line strips, and
//!   their `body` children the moving body: a transform (translation and rotation
//!   world_from_imu) at the display rate, drawn as three labelled arrows (x, y, z).
//!
//! Colours are the app's ([`crate::style`]): each variant its Okabe–Ito colour, the ground truth
//! grey, a combination the hue of its acceleration variant shaded for its angular-rate variant
//! ([`Palette::combo`], so the 16 never share a colour), and the body's arrows the time cursor's
//! reddish purple rather than the viewer's red, green and blue axes, which would pass for RAW,
//! PB and NN.

mod blueprint;
mod sink;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, UnitQuaternion};
use rerun::{EntityPath, EntityPathPart, RecordingStream, TimeColumn};

use crate::calib::sets::CalibratorSets;
use crate::dataset::Vec3;
use crate::error::{Error, Result};
use crate::progress::Observer;
use crate::report::Curves;
use crate::signals::{Prepared, Sensor, Variant};
use crate::style::{Palette, Rgb};
use crate::{kinematics, pipeline};

/// The duration timeline: seconds from the first aligned sample of each sequence.
pub const TIMELINE_TIME: &str = "imu_time";
/// The sequence timeline: the index of the aligned IMU sample.
pub const TIMELINE_SAMPLE: &str = "sample";
/// The application id the viewer groups driftlab's recordings under.
pub const APPLICATION_ID: &str = "driftlab";
/// Axis names, the last component of per-axis entities.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// How a recording is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordOptions {
    /// Rate of the 3D trajectories and bodies and of the velocity and orientation drift, Hz:
    /// smooth curves that need no more for the eye. Signals and their errors keep the IMU rate.
    pub display_rate_hz: f64,
    /// Rows per chunk sent to the file (memory use grows with it, the file's overhead shrinks).
    pub chunk_rows: usize,
    /// Colours of the variants and of the ground truth (the viewer's background is dark).
    pub palette: Palette,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions { display_rate_hz: 20.0, chunk_rows: 4096, palette: Palette::DARK }
    }
}

/// What was written for one sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceSummary {
    /// Sequence name, the first component of its entity paths.
    pub name: String,
    /// Rows of each signal and error entity (one per IMU interval).
    pub signal_rows: usize,
    /// Rows of each display-rate entity (trajectory bodies, velocity, orientation).
    pub display_rows: usize,
    /// Every entity path written, as the viewer prints it (`/V1_01_easy/signals/acc/raw/x`).
    pub entities: Vec<String>,
    /// The position combinations shown in the blueprint's 3D view (`acc_gyro`); the others stay
    /// in the recording, hidden, because they leave the scene by far.
    pub shown_in_3d: Vec<String>,
    /// Largest distance of each combination (`acc_gyro`) from the ground truth, m (at the
    /// display rate; NaN where the integration diverged).
    pub max_position_error_m: BTreeMap<String, f64>,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSummary {
    /// The `.rrd` file.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// One entry per sequence, in order.
    pub sequences: Vec<SequenceSummary>,
}

/// A `.rrd` file being written: [`Recorder::add`] each sequence, then [`Recorder::finish`].
pub struct Recorder {
    stream: RecordingStream,
    path: PathBuf,
    options: RecordOptions,
    sequences: Vec<SequenceSummary>,
    layouts: Vec<blueprint::SequenceLayout>,
    /// The temporary file the recording goes to until it is whole.
    pending: crate::files::PendingFile,
    finisher: sink::Finisher,
}

/// The error of a recording whose writing failed: "disk full" with the path, or the reason.
fn write_failure(path: &Path, failure: sink::Failure) -> Error {
    match failure {
        sink::Failure::DiskFull => Error::file(
            path.display(),
            "disk full (no space left on the device): the recording is not written, and no partial file is left; free some space or write elsewhere",
        ),
        sink::Failure::Other(why) => Error::file(path.display(), format!("cannot write the recording: {why}")),
    }
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("path", &self.path).field("sequences", &self.sequences.len()).finish_non_exhaustive()
    }
}

impl Recorder {
    /// Starts a recording named `name` (shown in the viewer) into the file `path`.
    pub fn create(path: &Path, name: &str, options: RecordOptions) -> Result<Recorder> {
        if !(options.display_rate_hz.is_finite() && options.display_rate_hz > 0.0) {
            return Err(Error::file(path.display(), format!("display rate must be positive, not {}", options.display_rate_hz)));
        }
        if options.chunk_rows == 0 {
            return Err(Error::file(path.display(), "chunk rows must be positive"));
        }
        let pending = crate::files::PendingFile::create(path)?;
        let (sink, finisher) = sink::sink(pending.writer()?).map_err(|f| write_failure(path, f))?;
        let stream = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(name)
            // The user asked for this file: ignore the RERUN environment switch.
            .enabled(true)
            .buffered()
            .map_err(|e| Error::file(path.display(), format!("cannot start the recording: {e}")))?;
        stream.set_sink(Box::new(sink));
        Ok(Recorder { stream, path: path.to_path_buf(), options, sequences: Vec::new(), layouts: Vec::new(), pending, finisher })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Records one sequence: `prepared` gives the signals, `curves` (from an evaluation with
    /// `EvalOptions { curves: true, .. }` of the same `prepared`) the drift and trajectories.
    /// `name` is the first component of its entity paths; it must be new to this recording.
    pub fn add(&mut self, name: &str, prepared: &Prepared, curves: &Curves, observer: &dyn Observer) -> Result<&SequenceSummary> {
        if self.sequences.iter().any(|s| s.name == name) {
            return Err(self.error(format!("sequence {name} is already in the recording")));
        }
        if !prepared.has_truth() {
            return Err(self.error(format!("{name}: no ground truth: a recording of an IMU-only sequence is not made yet (its trajectories and errors need ground truth)")));
        }
        let n = prepared.aligned.len();
        if curves.time_s.len() != n || curves.position_truth.len() != n || curves.orientation_truth.len() != n {
            return Err(self.error(format!(
                "{name}: the curves ({} samples) are not those of the prepared sequence ({n} samples)",
                curves.time_s.len()
            )));
        }
        let step = display_step(prepared.aligned.median_dt_s(), self.options.display_rate_hz);
        let mut writer = SequenceWriter {
            stream: &self.stream,
            finisher: &self.finisher,
            path: &self.path,
            time_s: &prepared.aligned.time_s,
            chunk_rows: self.options.chunk_rows,
            observer,
            entities: Vec::new(),
        };
        let palette = self.options.palette;
        let signal_rows = n - 1;
        let display = Rows::display(n, step);

        // Signals and their errors against PGT, at the IMU rate.
        let all = Rows::All(signal_rows);
        let mut signal_variants = Vec::new();
        for sensor in [Sensor::Acc, Sensor::Gyro] {
            let pgt = prepared.signal(sensor, Variant::Pgt).unwrap_or(&[]);
            for variant in Variant::ALL {
                let Some(values) = prepared.signal(sensor, variant) else { continue };
                signal_variants.push((sensor, variant));
                let color = palette.variant(variant);
                for (axis, axis_name) in AXES.iter().enumerate() {
                    let path = entity(&[name, "signals", sensor.key(), variant.key(), axis_name]);
                    writer.series_style(&path, variant.label(), color)?;
                    writer.scalars(&path, &all, |k| values[k][axis])?;
                    if variant != Variant::Pgt {
                        let path = entity(&[name, "errors", sensor.key(), variant.key(), axis_name]);
                        writer.series_style(&path, variant.label(), color)?;
                        writer.scalars(&path, &all, |k| values[k][axis] - pgt[k][axis])?;
                    }
                }
            }
        }

        // Velocity and orientation drift, at the display rate.
        let mut velocity_variants = Vec::new();
        for (&variant, velocity) in &curves.velocity {
            velocity_variants.push(variant);
            let color = palette.variant(variant);
            let error = |k: usize| velocity[k] - curves.velocity_truth[k];
            for (axis, axis_name) in AXES.iter().enumerate() {
                let path = entity(&[name, "velocity", variant.key(), axis_name]);
                writer.series_style(&path, variant.label(), color)?;
                writer.scalars(&path, &display, |k| error(k)[axis])?;
            }
            let path = entity(&[name, "velocity", variant.key(), "norm"]);
            writer.series_style(&path, variant.label(), color)?;
            writer.scalars(&path, &display, |k| error(k).norm())?;
        }
        let mut orientation_variants = Vec::new();
        for (&variant, angle_deg) in &curves.orientation_error_deg {
            orientation_variants.push(variant);
            let path = entity(&[name, "orientation", variant.key(), "angle"]);
            writer.series_style(&path, variant.label(), palette.variant(variant))?;
            writer.scalars(&path, &display, |k| angle_deg[k])?;
        }

        // 3D: the ground truth and each combination, as a line strip and a moving body.
        writer.static_log(&entity(&[name, "world"]), &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let extent = extent_m(&curves.position_truth, &display);
        let axis_length = (0.08 * extent).clamp(0.1, 1.0) as f32;
        writer.trajectory(&[name, "world", "gt"], "GT", palette.gt, &display, &curves.position_truth, axis_length, &mut |k| {
            curves.orientation_truth[k]
        })?;
        let mut combos = Vec::new();
        for (&(acc, gyro), position) in &curves.position {
            let Some(gyro_signal) = prepared.signal(Sensor::Gyro, gyro) else { continue };
            let key = format!("{}_{}", acc.key(), gyro.key());
            let color = palette.combo(acc, gyro);
            let label = format!("acc {} · gyro {}", acc.label(), gyro.label());
            let mut orientation = OrientationIntegrator::new(curves.orientation_truth[0], gyro_signal, &prepared.aligned.dt_s);
            writer.trajectory(&[name, "world", &key], &label, color, &display, position, axis_length, &mut |k| orientation.at(k))?;
            // NaN-propagating maximum: a diverged integration must not pass for a good one.
            let max_error = display.iter().map(|k| (position[k] - curves.position_truth[k]).norm()).fold(0.0, |a: f64, e| {
                if a.is_nan() || e.is_nan() {
                    f64::NAN
                } else {
                    a.max(e)
                }
            });
            combos.push((acc, gyro, key, max_error));
        }
        // Shown in 3D: what stays near the flight (a NaN error, from a diverged integration, never does).
        let shown_in_3d: Vec<String> =
            combos.iter().filter(|(.., max_error)| *max_error <= 2.0 * extent.max(1.0)).map(|(_, _, key, _)| key.clone()).collect();

        let entities = std::mem::take(&mut writer.entities);
        self.layouts.push(blueprint::SequenceLayout {
            name: name.to_string(),
            signals: signal_variants,
            velocity: velocity_variants,
            orientation: orientation_variants,
            shown_in_3d: shown_in_3d.clone(),
        });
        self.sequences.push(SequenceSummary {
            name: name.to_string(),
            signal_rows,
            display_rows: display.len(),
            entities,
            shown_in_3d,
            max_position_error_m: combos.into_iter().map(|(_, _, key, max_error)| (key, max_error)).collect(),
        });
        Ok(self.sequences.last().expect("just pushed"))
    }

    /// Sends the blueprint (the viewer's layout for every added sequence), writes everything to
    /// the file and closes it.
    /// The file is put in place only here, once whole; on any failure (a full disk included)
    /// the temporary file is removed and the destination is untouched.
    pub fn finish(self) -> Result<RecordingSummary> {
        let Recorder { stream, path, sequences, layouts, pending, finisher, .. } = self;
        if !layouts.is_empty() {
            blueprint::send(&stream, &layouts).map_err(|e| Error::file(path.display(), format!("cannot write the blueprint: {e}")))?;
        }
        let flushed = stream.flush_blocking();
        if let Some(failure) = finisher.failure() {
            return Err(write_failure(&path, failure));
        }
        flushed.map_err(|e| Error::file(path.display(), format!("cannot write the recording: {e}")))?;
        // The last handle: the batcher hands over what it holds, and the sink is dropped.
        drop(stream);
        finisher.finish().map_err(|f| write_failure(&path, f))?;
        let bytes = pending.commit()?;
        Ok(RecordingSummary { path, bytes, sequences })
    }

    fn error(&self, reason: String) -> Error {
        Error::file(self.path.display(), reason)
    }
}

/// Writes `sequences` into `path`, one at a time: each is evaluated with curves by the one
/// pipeline ([`crate::pipeline`], `sets` filling NN), recorded and dropped before the next.
/// Sequences without aligned IMU data are skipped with their reason in the second part of the
/// result; a calibrator that fails is an error (the recording would lack what was asked for).
/// `each` sees every sequence once evaluated (to say what its calibrators warned of).
pub fn record_sequences(
    path: &Path,
    sequences: Vec<crate::Sequence>,
    options: RecordOptions,
    sets: &CalibratorSets,
    observer: &dyn Observer,
    each: &mut dyn FnMut(&pipeline::Evaluated),
) -> Result<(RecordingSummary, Vec<(String, String)>)> {
    let names: Vec<&str> = sequences.iter().map(|s| s.name.as_str()).collect();
    let mut recorder = Recorder::create(path, &format!("driftlab: {}", names.join(", ")), options)?;
    let mut skipped = Vec::new();
    let total = sequences.len() as u64;
    let eval_options = crate::EvalOptions { curves: true, densities: false };
    for (i, seq) in sequences.into_iter().enumerate() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        observer.progress(i as u64, total, &seq.name);
        let mut evaluated = pipeline::evaluate_one(seq, sets, &eval_options);
        each(&evaluated);
        if let Some((_, e)) = evaluated.calibrators.errors.pop() {
            return Err(e);
        }
        let name = &evaluated.sequence.name;
        let (Some(prepared), Some(curves)) = (&evaluated.prepared, &evaluated.evaluation.curves) else {
            let why = evaluated.evaluation.unavailable.as_deref().unwrap_or("no IMU data");
            skipped.push((name.clone(), format!("{why}: nothing to scrub through")));
            continue;
        };
        recorder.add(name, prepared, curves, observer)?;
    }
    observer.progress(total, total, "recorded");
    Ok((recorder.finish()?, skipped))
}

/// An entity path from its components (each escaped as needed, so any sequence name works).
pub fn entity(parts: &[&str]) -> EntityPath {
    EntityPath::new(parts.iter().map(|p| EntityPathPart::new(*p)).collect())
}

/// Samples between two display-rate rows: the IMU rate over the display rate, at least 1.
pub fn display_step(median_dt_s: f64, display_rate_hz: f64) -> usize {
    let step = (1.0 / (median_dt_s * display_rate_hz)).round();
    if step.is_finite() && step >= 1.0 {
        step as usize
    } else {
        1
    }
}

/// Which samples an entity gets a row for.
enum Rows {
    /// Every sample `0..n`.
    All(usize),
    /// Every `step`-th sample of `0..n`, and the last one.
    Every { step: usize, n: usize },
}

impl Rows {
    fn display(n: usize, step: usize) -> Rows {
        if step <= 1 {
            Rows::All(n)
        } else {
            Rows::Every { step, n }
        }
    }
    fn len(&self) -> usize {
        match *self {
            Rows::All(n) => n,
            Rows::Every { step, n } => n.div_ceil(step) + usize::from((n - 1) % step != 0),
        }
    }
    fn get(&self, i: usize) -> usize {
        match *self {
            Rows::All(_) => i,
            Rows::Every { step, n } => (i * step).min(n - 1),
        }
    }
    fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }
}

/// Diagonal of the bounding box of `positions` at `rows`, m.
fn extent_m(positions: &[Vec3], rows: &Rows) -> f64 {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for k in rows.iter() {
        lo = lo.inf(&positions[k]);
        hi = hi.sup(&positions[k]);
    }
    let d = (hi - lo).norm();
    if d.is_finite() {
        d
    } else {
        0.0
    }
}

/// Orientation from an angular rate, integrated from the start forwards as samples are asked
/// for (in increasing order), so that no whole trajectory of rotations is held.
struct OrientationIntegrator<'a> {
    gyro: &'a [Vec3],
    dt_s: &'a [f64],
    k: usize,
    world_from_imu: Rotation3<f64>,
}

impl<'a> OrientationIntegrator<'a> {
    fn new(start: Rotation3<f64>, gyro: &'a [Vec3], dt_s: &'a [f64]) -> Self {
        OrientationIntegrator { gyro, dt_s, k: 0, world_from_imu: start }
    }
    fn at(&mut self, k: usize) -> Rotation3<f64> {
        let end = k.min(self.gyro.len()).min(self.dt_s.len());
        if end > self.k {
            let increments = kinematics::increments(&self.gyro[self.k..end], &self.dt_s[self.k..end]);
            for increment in &increments {
                self.world_from_imu *= increment;
            }
            self.k = end;
        }
        self.world_from_imu
    }
}

/// Writes one sequence's entities, chunk by chunk.
struct SequenceWriter<'a> {
    stream: &'a RecordingStream,
    finisher: &'a sink::Finisher,
    path: &'a Path,
    time_s: &'a [f64],
    chunk_rows: usize,
    observer: &'a dyn Observer,
    entities: Vec<String>,
}

impl SequenceWriter<'_> {
    fn error(&self, what: &EntityPath, e: impl std::fmt::Display) -> Error {
        Error::file(self.path.display(), format!("cannot write {what}: {e}"))
    }

    fn static_log(&mut self, path: &EntityPath, archetype: &dyn rerun::AsComponents) -> Result<()> {
        self.stream.log_static(path.clone(), archetype).map_err(|e| self.error(path, e))?;
        self.note(path);
        Ok(())
    }

    fn note(&mut self, path: &EntityPath) {
        let s = path.to_string();
        if !self.entities.contains(&s) {
            self.entities.push(s);
        }
    }

    /// Line colour and legend name of a scalar series, static.
    fn series_style(&mut self, path: &EntityPath, name: &str, color: Rgb) -> Result<()> {
        let style = rerun::SeriesLines::new().with_colors([rerun::Color::from_rgb(color.r, color.g, color.b)]).with_names([name]);
        self.static_log(path, &style)
    }

    /// The two timelines of the rows `rows[start..end]`.
    fn times(&self, rows: &Rows, start: usize, end: usize) -> [TimeColumn; 2] {
        [
            TimeColumn::new_duration_secs(TIMELINE_TIME, (start..end).map(|i| self.time_s[rows.get(i)])),
            TimeColumn::new_sequence(TIMELINE_SAMPLE, (start..end).map(|i| rows.get(i) as i64)),
        ]
    }

    /// Stops on a cancel, and on a failed write (a full disk): nothing more would reach the file.
    fn check_cancel(&self) -> Result<()> {
        if self.observer.cancelled() {
            return Err(Error::Cancelled);
        }
        match self.finisher.failure() {
            Some(failure) => Err(write_failure(self.path, failure)),
            None => Ok(()),
        }
    }

    /// A scalar series: `value(k)` at each sample `k` of `rows`.
    fn scalars(&mut self, path: &EntityPath, rows: &Rows, value: impl Fn(usize) -> f64) -> Result<()> {
        self.observer.progress(0, 1, &path.to_string());
        let len = rows.len();
        for start in (0..len).step_by(self.chunk_rows) {
            self.check_cancel()?;
            let end = (start + self.chunk_rows).min(len);
            let columns =
                rerun::Scalars::new((start..end).map(|i| value(rows.get(i)))).columns_of_unit_batches().map_err(|e| self.error(path, e))?;
            self.stream.send_columns(path.clone(), self.times(rows, start, end), columns).map_err(|e| self.error(path, e))?;
        }
        self.note(path);
        Ok(())
    }

    /// A trajectory under `parts`: the line strip of `positions` at `rows` (static, non-finite
    /// points left out) and its `body` child moving along it with `world_from_imu(k)`.
    #[allow(clippy::too_many_arguments)]
    fn trajectory(
        &mut self,
        parts: &[&str],
        label: &str,
        color: Rgb,
        rows: &Rows,
        positions: &[Vec3],
        axis_length: f32,
        world_from_imu: &mut dyn FnMut(usize) -> Rotation3<f64>,
    ) -> Result<()> {
        let path = entity(parts);
        let to_f32 = |p: &Vec3| [p.x as f32, p.y as f32, p.z as f32];
        let strip: Vec<[f32; 3]> = rows.iter().map(|k| to_f32(&positions[k])).filter(|p| p.iter().all(|c| c.is_finite())).collect();
        let strips = rerun::LineStrips3D::new([strip])
            .with_colors([rerun::Color::from_rgb(color.r, color.g, color.b)])
            .with_radii([rerun::Radius::new_ui_points(1.5)])
            .with_labels([label])
            .with_show_labels(false);
        self.static_log(&path, &strips)?;

        let body = path.join(&EntityPath::new(vec![EntityPathPart::new("body")]));
        // The IMU frame's axes as arrows in the body's own frame (its transform moves them), in
        // the cursor's colour and labelled, as the app draws them.
        let cursor = rerun::Color::from_rgb(crate::style::CURSOR.r, crate::style::CURSOR.g, crate::style::CURSOR.b);
        let axes = rerun::Arrows3D::from_vectors([[axis_length, 0.0, 0.0], [0.0, axis_length, 0.0], [0.0, 0.0, axis_length]])
            .with_colors([cursor; 3])
            .with_labels(AXES)
            .with_radii([rerun::Radius::new_ui_points(1.5)]);
        self.static_log(&body, &axes)?;
        let len = rows.len();
        for start in (0..len).step_by(self.chunk_rows) {
            self.check_cancel()?;
            let end = (start + self.chunk_rows).min(len);
            let mut translations = Vec::with_capacity(end - start);
            let mut rotations = Vec::with_capacity(end - start);
            for i in start..end {
                let k = rows.get(i);
                translations.push(to_f32(&positions[k]));
                let q = UnitQuaternion::from_rotation_matrix(&world_from_imu(k));
                rotations.push(rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]));
            }
            let columns = rerun::Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_quaternion(rotations)
                .columns_of_unit_batches()
                .map_err(|e| self.error(&body, e))?;
            self.stream.send_columns(body.clone(), self.times(rows, start, end), columns).map_err(|e| self.error(&body, e))?;
        }
        self.note(&body);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_rows_cover_first_and_last() {
        for (n, step) in [(10, 3), (10, 1), (1, 5), (7, 7), (8, 7), (100, 10), (101, 10)] {
            let rows = Rows::display(n, step);
            let ks: Vec<usize> = rows.iter().collect();
            assert_eq!(ks.len(), rows.len(), "n {n} step {step}");
            assert_eq!(ks[0], 0);
            assert_eq!(*ks.last().unwrap_or(&usize::MAX), n - 1, "n {n} step {step}: {ks:?}");
            assert!(ks.windows(2).all(|w| w[0] < w[1]), "n {n} step {step}: {ks:?}");
        }
    }

    #[test]
    fn display_step_from_rates() {
        assert_eq!(display_step(0.005, 20.0), 10);
        assert_eq!(display_step(0.005, 400.0), 1);
        assert_eq!(display_step(0.0, 20.0), 1);
    }

    #[test]
    fn entity_paths_escape_odd_names() {
        assert_eq!(entity(&["V1_01_easy", "signals", "acc", "raw", "x"]).to_string(), "/V1_01_easy/signals/acc/raw/x");
        let odd = entity(&["my flight/2", "world"]);
        assert_eq!(odd.len(), 2);
    }
}
