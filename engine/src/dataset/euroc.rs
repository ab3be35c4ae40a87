//! The EuRoC ASL layout: a recording's files to a sequence (the IMU's and the ground truth's
//! rows, the marker's extrinsics, the physical ranges), and a sequence written back.

use std::io::BufRead;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::options::LoadOptions;
use super::poses::{noise_floor, smooth_orientation, SMOOTH_ORIENTATION_ABOVE_RAD_S};
use super::source::{read_small, Source, IMU, IMU_SENSOR};
use super::table::{self, Rows, TimeUnit};
use super::{differentiate, sensor_yaml, GroundTruth, GroundTruthKind, Imu, Sequence, Vec3};
use crate::error::{Error, Result, Warning};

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

pub(super) fn read_sequence(source: &mut dyn Source, options: &LoadOptions) -> Result<Sequence> {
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
    if let (None, Err(why)) = (&imu, &ground_truth) {
        return Err(Error::file(source.display("mav0"), format!("nothing to read: no IMU data ({IMU}) and {why}")));
    }
    if let Err(why) = &ground_truth {
        warnings.push(Warning::new(
            source.display("mav0"),
            None,
            format!("{why}: IMU only, so nothing that needs ground truth is computed"),
        ));
    }
    let imu_model = imu_yaml.as_deref().and_then(|bytes| sensor_yaml::text(bytes, "comment"));
    let imu_serial =
        imu_yaml.as_deref().and_then(|bytes| sensor_yaml::text(bytes, "serial").or_else(|| sensor_yaml::text(bytes, "serial_number")));
    let imu_noise = imu_yaml.as_deref().and_then(|bytes| sensor_yaml::noise(&source.display(IMU_SENSOR), bytes, &mut warnings));
    Ok(Sequence {
        name: source.name(),
        source: source.display(""),
        imu,
        imu_topic: None,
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
) -> Result<std::result::Result<GroundTruth, String>> {
    if source.imu_table() {
        return Ok(Err("no ground truth: an IMU table alone".to_string()));
    }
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
        return Ok(Ok(gt));
    }
    let also = positions_only.map_or(String::new(), |p| format!(" ({p} has positions only)"));
    Ok(Err(format!(
        "no ground truth: expected {STATE_DIR}/data.csv, a TUM pose file ({STATE_DIR}/*.txt), or poses in {}{also}",
        POSE_CSVS.join(" or ")
    )))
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

/// Writes `seq` in the EuRoC ASL layout under `dir` (`mav0/imu0/data.csv` and, where it has
/// ground truth, `mav0/state_groundtruth_estimate0/data.csv`: 17 columns with biases, else 8-column poses),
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
    let Ok(gt) = &seq.ground_truth else { return Ok(()) };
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
