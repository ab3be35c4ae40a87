//! ROS recordings as sequences: ROS 1 bags ([`super::ros1`]) and MCAP ([`super::mcap`]) hand
//! their messages to a [`Collector`], which counts every topic, decodes those of a type that
//! fits, then picks the IMU and ground-truth topics and builds the [`Sequence`] through the
//! same code as the CSV files (IMU range checks, pose-only velocity, marker poses with `T_BS`).
//!
//! Times are the messages' `header.stamp`, not the recorder's receive time (which adds
//! transport and queueing delay); the sequence says so in a warning.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion};

use super::euroc::{self, GroundTruthLayout};
use super::ros_msgs::{self, Encoding, MsgType};
use super::table::{self, Rows};
use super::{GroundTruth, Sequence, Vec3};
use crate::error::{Error, Result, Warning};

/// Which topics to read; `None` picks the only one of a fitting type.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct TopicChoice<'a> {
    pub imu: Option<&'a str>,
    pub pose: Option<&'a str>,
}

/// One topic as seen so far.
struct Topic {
    name: String,
    type_name: String,
    ty: Option<MsgType>,
    /// Message layout, where the file's encoding is one driftlab decodes.
    encoding: Option<Encoding>,
    encoding_name: String,
    count: u64,
    /// Whether its messages are decoded (a fitting type, and chosen or choosable).
    decode: bool,
    stamp_ns: Vec<i64>,
    receive_ns: Vec<i64>,
    values: Vec<f64>,
    width: usize,
    /// The first message that could not be decoded: (1-based index, reason).
    failed: Option<(u64, String)>,
}

/// Gathers the messages of one file, whatever its format.
pub(crate) struct Collector<'a> {
    /// The file, as named to the user.
    path: String,
    choice: TopicChoice<'a>,
    topics: Vec<Topic>,
    by_name: HashMap<String, usize>,
    /// Messages seen, all topics.
    pub(crate) messages: u64,
    /// What reading the file repaired or skipped (a truncated tail).
    pub(crate) warnings: Vec<Warning>,
}

impl<'a> Collector<'a> {
    pub(crate) fn new(path: &str, choice: TopicChoice<'a>) -> Self {
        Collector { path: path.to_string(), choice, topics: Vec::new(), by_name: HashMap::new(), messages: 0, warnings: Vec::new() }
    }

    /// The file, as named to the user.
    pub(crate) fn path(&self) -> &str {
        &self.path
    }

    /// Registers a connection (ROS 1) or channel (MCAP) of `topic`; returns the id to hand to
    /// [`Collector::message`]. Several connections of one topic share it.
    pub(crate) fn topic(&mut self, topic: &str, type_name: &str, encoding_name: &str) -> Result<usize> {
        if let Some(&id) = self.by_name.get(topic) {
            let known = &self.topics[id];
            if known.type_name != type_name {
                return Err(Error::file(
                    &self.path,
                    format!(
                        "topic {topic} carries two message types ({} and {type_name}): not a recording driftlab can read",
                        known.type_name
                    ),
                ));
            }
            return Ok(id);
        }
        let ty = MsgType::from_name(type_name);
        let encoding = match encoding_name {
            "ros1" => Some(Encoding::Ros1),
            "cdr" => Some(Encoding::Cdr),
            _ => None,
        };
        let decode = match ty {
            Some(MsgType::Imu) => self.choice.imu.is_none_or(|t| t == topic),
            Some(MsgType::PointStamped) => false,
            Some(_) => self.choice.pose.is_none_or(|t| t == topic),
            None => false,
        } && encoding.is_some();
        let width = match ty {
            Some(MsgType::Imu) => 6,
            Some(MsgType::Odometry) => 10,
            _ => 7,
        };
        self.topics.push(Topic {
            name: topic.to_string(),
            type_name: type_name.to_string(),
            ty,
            encoding,
            encoding_name: encoding_name.to_string(),
            count: 0,
            decode,
            stamp_ns: Vec::new(),
            receive_ns: Vec::new(),
            values: Vec::new(),
            width,
            failed: None,
        });
        self.by_name.insert(topic.to_string(), self.topics.len() - 1);
        Ok(self.topics.len() - 1)
    }

    /// One message of topic `id`, received (logged) at `receive_ns`.
    pub(crate) fn message(&mut self, id: usize, receive_ns: i64, data: &[u8]) {
        self.messages += 1;
        let Some(topic) = self.topics.get_mut(id) else { return };
        topic.count += 1;
        if !topic.decode || topic.failed.is_some() {
            return;
        }
        let (Some(ty), Some(encoding)) = (topic.ty, topic.encoding) else { return };
        match ros_msgs::decode(ty, encoding, data) {
            Ok(d) => {
                topic.stamp_ns.push(d.stamp_ns);
                topic.receive_ns.push(receive_ns);
                topic.values.extend_from_slice(&d.values[..topic.width]);
            }
            Err(reason) => topic.failed = Some((topic.count, reason)),
        }
    }

    /// The topics, their types and counts, for messages that ask the user to choose.
    fn listing(&self) -> String {
        if self.topics.is_empty() {
            return "the file holds no topics".into();
        }
        let mut topics: Vec<&Topic> = self.topics.iter().collect();
        topics.sort_by(|a, b| a.name.cmp(&b.name));
        let list: Vec<String> = topics.iter().map(|t| format!("{} ({}, {} messages)", t.name, t.type_name, t.count)).collect();
        format!("topics in the file: {}", list.join(", "))
    }

    /// The topic to read for `what`: the one named, else the only one of a fitting type.
    fn choose(&self, wanted: Option<&str>, fits: fn(MsgType) -> bool, what: &str, types: &str, flag: &str) -> Result<Option<usize>> {
        let path = &self.path;
        if let Some(name) = wanted {
            let Some(&id) = self.by_name.get(name) else {
                return Err(Error::file(path, format!("no topic {name} ({flag}); {}", self.listing())));
            };
            let t = &self.topics[id];
            if t.ty == Some(MsgType::PointStamped) && what == "ground truth" {
                return Err(Error::file(path, format!("{name}: {}", POSITIONS_ONLY)));
            }
            if !t.ty.is_some_and(fits) {
                return Err(Error::file(path, format!("{name} is {}, not {what} ({types}); {}", t.type_name, self.listing())));
            }
            return Ok(Some(id));
        }
        let fitting: Vec<usize> = (0..self.topics.len()).filter(|&i| self.topics[i].ty.is_some_and(fits)).collect();
        match fitting.as_slice() {
            [] => Ok(None),
            [one] => Ok(Some(*one)),
            many => {
                let mut names: Vec<&str> = many.iter().map(|&i| self.topics[i].name.as_str()).collect();
                names.sort_unstable();
                Err(Error::file(
                    path,
                    format!("{} topics could be the {what} ({}): choose one with {flag}; {}", many.len(), names.join(", "), self.listing()),
                ))
            }
        }
    }

    /// The sequence the collected messages make; `dir` holds the file (for a marker `sensor.yaml`).
    pub(crate) fn finish(mut self, name: String, dir: Option<&Path>, options: &super::LoadOptions) -> Result<Sequence> {
        let mut warnings = std::mem::take(&mut self.warnings);
        let imu_id = self.choose(self.choice.imu, |t| t == MsgType::Imu, "IMU", "sensor_msgs/Imu", "--imu-topic")?;
        let pose_fits = |t: MsgType| matches!(t, MsgType::PoseStamped | MsgType::TransformStamped | MsgType::Odometry);
        let types = "geometry_msgs/PoseStamped, geometry_msgs/TransformStamped or nav_msgs/Odometry";
        let pose_id = self.choose(self.choice.pose, pose_fits, "ground truth", types, "--pose-topic")?;
        let positions_only: Vec<&Topic> = self.topics.iter().filter(|t| t.ty == Some(MsgType::PointStamped)).collect();
        for t in &positions_only {
            warnings.push(Warning::new(self.entry(t), None, POSITIONS_ONLY));
        }
        let no_truth = pose_id.is_none().then(|| {
            let also = positions_only.iter().map(|t| format!("; {} has positions only", t.name)).collect::<String>();
            format!("no ground truth: no topic of type {types}{also}")
        });
        let imu = match imu_id {
            Some(id) => {
                let rows = self.rows(id, &mut warnings)?;
                let topic = &self.topics[id];
                let range = euroc::default_imu_range();
                Some(euroc::imu_from_rows(&self.entry(topic), rows, &range, &mut warnings)?)
            }
            None if no_truth.is_some() => {
                let why = no_truth.unwrap_or_default();
                return Err(Error::file(
                    &self.path,
                    format!("nothing to read: no IMU data (no sensor_msgs/Imu topic) and {why}; {}", self.listing()),
                ));
            }
            None => {
                warnings.push(Warning::new(
                    &self.path,
                    None,
                    format!(
                        "no IMU data (no sensor_msgs/Imu topic): only ground-truth statistics (biases) can be shown; {}",
                        self.listing()
                    ),
                ));
                None
            }
        };
        let imu_rate_hz = imu.as_ref().map(|imu| 1.0 / super::median_dt_s(&imu.timestamp_ns));
        let ground_truth = match pose_id {
            Some(pose_id) => Ok(self.ground_truth(pose_id, dir, options, imu_rate_hz, &mut warnings)?),
            None => {
                let why = no_truth.unwrap_or_default();
                warnings.push(Warning::new(&self.path, None, format!("{why}: IMU only, so nothing that needs ground truth is computed")));
                Err(why)
            }
        };
        Ok(Sequence {
            name,
            source: self.path.clone(),
            imu,
            imu_topic: imu_id.map(|id| self.topics[id].name.clone()),
            ground_truth,
            warnings,
            synthetic: None,
            imu_model: None,
            imu_serial: None,
            imu_noise: None,
        })
    }

    /// The ground truth the poses of topic `pose_id` make.
    fn ground_truth(
        &mut self,
        pose_id: usize,
        dir: Option<&Path>,
        options: &super::LoadOptions,
        imu_rate_hz: Option<f64>,
        warnings: &mut Vec<Warning>,
    ) -> Result<GroundTruth> {
        let entry = self.entry(&self.topics[pose_id]);
        let mut rows = self.rows(pose_id, warnings)?;
        let (layout, t_bs) = match self.topics[pose_id].ty {
            Some(MsgType::Odometry) => (odometry_layout(&entry, &mut rows, warnings), None),
            Some(MsgType::TransformStamped) => {
                // EuRoC's Vicon topic: the marker's poses; `T_BS` from the marker's sensor.yaml
                // beside the file, as in the EuRoC folder layout.
                let yaml = dir.map(|d| d.join("sensor.yaml"));
                let yaml_path = yaml.as_ref().map_or_else(|| "sensor.yaml".to_string(), |p| p.display().to_string());
                let found = match yaml.as_ref().and_then(|p| std::fs::read(p).ok()) {
                    Some(bytes) => super::sensor_yaml::body_from_sensor(&yaml_path, &bytes)?,
                    None => None,
                };
                (GroundTruthLayout::Pose8, Some(euroc::marker_to_imu(&yaml_path, found, warnings)))
            }
            _ => (GroundTruthLayout::Pose8, None),
        };
        let ground_truth = euroc::ground_truth_from_rows(&entry, rows, layout, options, t_bs.as_ref(), warnings)?;
        euroc::warn_slow_ground_truth(&entry, &ground_truth, imu_rate_hz, warnings);
        Ok(ground_truth)
    }

    /// `file!topic`, as a zip entry is named.
    fn entry(&self, topic: &Topic) -> String {
        format!("{}!{}", self.path, topic.name)
    }

    /// Topic `id`'s messages as table rows (1-based message index for the line), in header-stamp
    /// order: out-of-order messages sorted, repeated stamps and non-finite values skipped, each
    /// said. The topic's own vectors become the rows, compacted in place (no second copy of an
    /// 8-hour IMU), and are gone from the collector after.
    fn rows(&mut self, id: usize, warnings: &mut Vec<Warning>) -> Result<Rows> {
        let entry = self.entry(&self.topics[id]);
        let topic = &mut self.topics[id];
        if let Some((index, reason)) = &topic.failed {
            return Err(Error::parse(&entry, *index as usize, format!("{} message: {reason}", topic.type_name)));
        }
        if topic.encoding.is_none() {
            return Err(Error::file(&entry, format!("message encoding `{}` is not one driftlab reads (ros1 or cdr)", topic.encoding_name)));
        }
        let n = topic.stamp_ns.len();
        if n == 0 {
            return Err(Error::file(&entry, "no messages"));
        }
        let (header, receive) = (std::mem::take(&mut topic.stamp_ns), std::mem::take(&mut topic.receive_ns));
        let mut stamps = if header.iter().all(|&t| t == 0) {
            warnings.push(Warning::new(
                &entry,
                None,
                "stamps: header.stamp is zero in every message, so the bag's receive time is used (it adds transport and queueing delay)",
            ));
            receive
        } else {
            warnings.push(Warning::new(&entry, None, format!("stamps: header.stamp of {} (not the bag's receive time)", topic.name)));
            header
        };
        let width = topic.width;
        let mut values = std::mem::take(&mut topic.values);
        // Message k's number, 1-based: the row's "line".
        let mut lines: Vec<u32> = (1..=n as u32).collect();
        if let Some(i) = stamps.windows(2).position(|w| w[1] < w[0]) {
            let count = stamps.windows(2).filter(|w| w[1] < w[0]).count();
            warnings.push(Warning::new(
                &entry,
                Some(i + 2),
                format!(
                    "{count} message(s) out of order by header.stamp (first: message {}, {:.6} s before the one read before it): sorted by stamp",
                    i + 2,
                    (stamps[i] - stamps[i + 1]) as f64 * 1e-9
                ),
            ));
            // Out of order is rare: sorted through a permutation, copying once.
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by_key(|&k| stamps[k]);
            values = order.iter().flat_map(|&k| values[k * width..(k + 1) * width].iter().copied()).collect();
            stamps = order.iter().map(|&k| stamps[k]).collect();
            lines = order.iter().map(|&k| k as u32 + 1).collect();
        }
        let (mut repeated, mut non_finite) = (Vec::new(), Vec::new());
        let mut kept = 0;
        for k in 0..n {
            if kept > 0 && stamps[kept - 1] == stamps[k] {
                repeated.push(lines[k]);
            } else if values[k * width..(k + 1) * width].iter().any(|v| !v.is_finite()) {
                non_finite.push(lines[k]);
            } else {
                stamps[kept] = stamps[k];
                values.copy_within(k * width..(k + 1) * width, kept * width);
                lines[kept] = lines[k];
                kept += 1;
            }
        }
        stamps.truncate(kept);
        values.truncate(kept * width);
        lines.truncate(kept);
        let rows = Rows { width, timestamp_ns: stamps, values, lines };
        for (skipped, why) in [(repeated, "repeating the previous stamp"), (non_finite, "with NaN or infinite values")] {
            if let Some(&first) = skipped.first() {
                warnings.push(Warning::new(
                    &entry,
                    Some(first as usize),
                    format!(
                        "skipped {} message(s) {why} (messages {})",
                        skipped.len(),
                        table::list_lines(skipped.iter().map(|&l| l as usize))
                    ),
                ));
            }
        }
        if rows.is_empty() {
            return Err(Error::file(&entry, "no usable messages"));
        }
        Ok(rows)
    }
}

/// What EuRoC's Leica topic (`geometry_msgs/PointStamped`) allows: the words of the `leica0`
/// folder's warning.
const POSITIONS_ONLY: &str = "positions only (geometry_msgs/PointStamped, as EuRoC's Leica prism): not usable as ground truth, since PGT angular rate and body-frame acceleration need the orientation; skipped";

/// Odometry rows (p, q wxyz, twist.linear in the child frame) to p, q, world-frame velocity
/// (`v = R · v_child`, the child frame being the body's, as nav_msgs/Odometry defines). A twist
/// that is zero throughout while the position moves is a publisher that leaves it unset: then
/// the poses alone, velocity derived.
fn odometry_layout(entry: &str, rows: &mut Rows, warnings: &mut Vec<Warning>) -> GroundTruthLayout {
    let n = rows.len();
    let unset = (0..n).all(|i| rows.row(i)[7..10].iter().all(|&v| v == 0.0));
    let moves = n > 1 && (Vec3::from_row_slice(&rows.row(0)[..3]) - Vec3::from_row_slice(&rows.row(n - 1)[..3])).norm() > 1e-3;
    if unset && moves {
        warnings.push(Warning::new(
            entry,
            None,
            "nav_msgs/Odometry twist is zero throughout while the position moves: unset, so only the poses are used",
        ));
        let mut poses = Rows {
            width: 7,
            timestamp_ns: std::mem::take(&mut rows.timestamp_ns),
            lines: std::mem::take(&mut rows.lines),
            values: Vec::with_capacity(n * 7),
        };
        for i in 0..n {
            poses.values.extend_from_slice(&rows.values[i * 10..i * 10 + 7]);
        }
        *rows = poses;
        return GroundTruthLayout::Pose8;
    }
    for i in 0..n {
        let r = &mut rows.values[i * 10..(i + 1) * 10];
        let q = UnitQuaternion::from_quaternion(Quaternion::new(r[3], r[4], r[5], r[6]));
        let v = q * Vec3::new(r[7], r[8], r[9]);
        r[7..10].copy_from_slice(v.as_slice());
    }
    warnings.push(Warning::new(
        entry,
        None,
        "nav_msgs/Odometry: position, orientation and velocity (twist.linear, rotated from the child frame to the world) as recorded; it carries no sensor biases, so PB is unavailable",
    ));
    GroundTruthLayout::PoseVelocity
}
