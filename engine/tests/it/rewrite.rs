//! A recording's IMU topic rewritten (`dataset::rewrite_recording`), on V1_01_easy written by
//! rosbags (`ros_bags.py`) as ROS 1 bags (uncompressed, bz2, lz4) and MCAP (uncompressed, zstd):
//! read back by driftlab's loader (the IMU is the function applied to the original, bit for
//! bit), in file order by the `rosbag` and `mcap` crates (every other message and its metadata
//! as it was, each added message right after its original), and by rosbags
//! (`rewrite_check.py`: bytes, topics, order, times, decoded fields and covariances). Then the
//! refusals: the output onto the input, a cancel, a missing or wrong topic.
//! Skipped, with the reason printed, where the EuRoC data or rosbags is absent.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use driftlab_engine::dataset::{self, ImuRewrite, ImuTopicMode, LoadOptions, RewriteSummary, Vec3};
use driftlab_engine::progress::{Observer, Silent};
use driftlab_engine::{Error, Sequence};

use crate::recordings::{generated, python, recording, root};

const SEQ: &str = "V1_01_easy";
const FORMATS: [&str; 5] = ["ros1-none", "ros1-bz2", "ros1-lz4", "mcap-none", "mcap-zstd"];
const GYRO_DELTA: [f64; 3] = [-0.01, -0.02, -0.03];
const ACC_DELTA: [f64; 3] = [0.1, 0.0, 0.0];
const VARIANCES: ([f64; 3], [f64; 3]) = ([1e-6, 2e-6, 3e-6], [4e-4, 5e-4, 6e-4]);
/// The first IMU messages get no values (copied unchanged).
const UNCHANGED: usize = 10;
const SUFFIX: &str = "_calibrated";

fn load(path: &Path, imu_topic: &str) -> Sequence {
    let options = LoadOptions { imu_topic: Some(imu_topic.into()), pose_topic: Some("/pose".into()), ..LoadOptions::default() };
    dataset::load_sequence(path, &options).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The original IMU by stamp, and the stamp before which values are withheld.
struct Original {
    seq: Sequence,
    by_stamp: HashMap<i64, ([f64; 3], [f64; 3])>,
    unchanged_before: i64,
}

impl Original {
    fn new(path: &Path) -> Original {
        let seq = load(path, "/imu0");
        let imu = seq.imu.as_ref().expect("imu");
        let by_stamp =
            (0..imu.timestamp_ns.len()).map(|k| (imu.timestamp_ns[k], (imu.gyro_rad_s[k].into(), imu.acc_m_s2[k].into()))).collect();
        let unchanged_before = imu.timestamp_ns[UNCHANGED];
        Original { seq, by_stamp, unchanged_before }
    }

    /// The calibrator: gyro + GYRO_DELTA, acc + ACC_DELTA, none for the first messages.
    fn values(&self, stamp_ns: i64) -> Option<([f64; 3], [f64; 3])> {
        if stamp_ns < self.unchanged_before {
            return None;
        }
        let (w, a) = self.by_stamp.get(&stamp_ns)?;
        Some(([0, 1, 2].map(|k| w[k] + GYRO_DELTA[k]), [0, 1, 2].map(|k| a[k] + ACC_DELTA[k])))
    }
}

fn rewrite(input: &Path, output: &Path, original: &Original, mode: ImuTopicMode, covariance: bool) -> RewriteSummary {
    let values = |t: i64| original.values(t);
    let rewrite = ImuRewrite { topic: "/imu0", mode, values: &values, covariance: covariance.then_some(VARIANCES) };
    dataset::rewrite_recording(input, output, &rewrite, &Silent).unwrap_or_else(|e| panic!("{}: {e}", input.display()))
}

/// Driftlab's loader reads the rewritten IMU: the function applied to the original, bit for
/// bit; the ground truth unchanged.
fn assert_loaded(original: &Original, output: &Path, imu_topic: &str, what: &str) {
    let out = load(output, imu_topic);
    let (a, b) = (original.seq.imu.as_ref().expect("imu"), out.imu.as_ref().expect("imu"));
    assert_eq!(a.timestamp_ns, b.timestamp_ns, "{what}: stamps");
    for k in 0..a.timestamp_ns.len() {
        let (gyro, acc) = match k < UNCHANGED {
            true => (a.gyro_rad_s[k], a.acc_m_s2[k]),
            false => (a.gyro_rad_s[k] + Vec3::from(GYRO_DELTA), a.acc_m_s2[k] + Vec3::from(ACC_DELTA)),
        };
        assert_eq!((b.gyro_rad_s[k], b.acc_m_s2[k]), (gyro, acc), "{what}: sample {k}");
    }
    let (ga, gb) = (original.seq.truth().expect("ground truth"), out.truth().expect("ground truth"));
    assert_eq!((&ga.timestamp_ns, &ga.position_in_world), (&gb.timestamp_ns, &gb.position_in_world), "{what}: ground truth");
}

/// One message in file order: topic, receive (log) time, MCAP's sequence and publish time,
/// the channel's or connection's description (everything but its id), the bytes.
type Entry = (String, u64, (u32, u64), String, Vec<u8>);

fn file_order(path: &Path) -> Vec<Entry> {
    if path.extension().is_some_and(|e| e == "mcap") {
        let bytes = std::fs::read(path).expect("read");
        return mcap::MessageStream::new(&bytes)
            .expect("mcap")
            .map(|m| {
                let m = m.expect("message");
                let c = &m.channel;
                let schema = c.schema.as_ref().map(|s| (s.name.clone(), s.encoding.clone(), s.data.to_vec()));
                let description = format!("{} {:?} {:?}", c.message_encoding, c.metadata, schema);
                (c.topic.clone(), m.log_time, (m.sequence, m.publish_time), description, m.data.to_vec())
            })
            .collect();
    }
    let bag = rosbag::RosBag::new(path).expect("bag");
    let mut conns = HashMap::new();
    for record in bag.index_records() {
        if let Ok(rosbag::IndexRecord::Connection(c)) = record {
            let description = format!("{} {:?} {} {} {}", c.tp, c.md5sum, c.message_definition, c.caller_id, c.latching);
            conns.insert(c.id, (c.topic.to_string(), description));
        }
    }
    let mut out = Vec::new();
    for record in bag.chunk_records() {
        let rosbag::ChunkRecord::Chunk(chunk) = record.expect("chunk") else { continue };
        for m in chunk.messages() {
            if let rosbag::MessageRecord::MessageData(m) = m.expect("record") {
                let (topic, description) = conns[&m.conn_id].clone();
                out.push((topic, m.time, (0, 0), description, m.data.to_vec()));
            }
        }
    }
    out
}

/// In file order: every message of the input as it was (the IMU topic's bytes aside in
/// Replace mode), with its metadata; in Add mode each added message right after its original,
/// with its times and description.
fn assert_file_order(input: &Path, output: &Path, added: Option<&str>, what: &str) {
    let (a, b) = (file_order(input), file_order(output));
    let mut b = b.into_iter().peekable();
    for (k, x) in a.iter().enumerate() {
        let y = b.next().unwrap_or_else(|| panic!("{what}: the output ends at message {k} of {}", a.len()));
        assert_eq!((&x.0, x.1, x.2, &x.3), (&y.0, y.1, y.2, &y.3), "{what}: message {k}");
        if x.0 != "/imu0" || added.is_some() {
            assert!(x.4 == y.4, "{what}: message {k} ({}): bytes differ", x.0);
        }
        if let (true, Some(topic)) = (x.0 == "/imu0", added) {
            let z = b.next().unwrap_or_else(|| panic!("{what}: no added message after message {k}"));
            assert_eq!((z.0.as_str(), z.1, z.2, &z.3), (topic, x.1, x.2, &x.3), "{what}: the added copy of message {k}");
        }
    }
    assert!(b.next().is_none(), "{what}: messages after the input's last");
}

/// Rewrites in every format, checked by driftlab's loader, the crates' file order, and rosbags.
#[test]
fn rewritten_recordings_hold_the_new_imu_and_everything_else_as_it_was() {
    let Some(dir) = generated() else { return };
    let Some(python) = python() else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    let mut specs = Vec::new();
    for format in FORMATS {
        let input = recording(dir, SEQ, format);
        let original = Original::new(&input);
        let n_imu = original.seq.imu.as_ref().expect("imu").timestamp_ns.len() as u64;
        let messages = file_order(&input).len() as u64;
        let ext = if format.starts_with("mcap") { "mcap" } else { "bag" };
        let cases: &[(ImuTopicMode, bool)] = match format {
            "ros1-bz2" | "mcap-zstd" => &[(ImuTopicMode::Replace, true), (ImuTopicMode::Add { suffix: SUFFIX.into() }, false)],
            _ => &[(ImuTopicMode::Replace, true)],
        };
        for (mode, covariance) in cases {
            let added = matches!(mode, ImuTopicMode::Add { .. }).then(|| format!("/imu0{SUFFIX}"));
            let what = format!("{format} {}", if added.is_some() { "add" } else { "replace" });
            let output = tmp.path().join(format!("{format}-{}.{ext}", added.is_some()));
            let summary = rewrite(&input, &output, &original, mode.clone(), *covariance);
            let want = RewriteSummary { messages, rewritten: n_imu - UNCHANGED as u64, unchanged_imu: UNCHANGED as u64 };
            assert_eq!(summary, want, "{what}");
            assert_loaded(&original, &output, added.as_deref().unwrap_or("/imu0"), &what);
            if added.is_some() {
                // The original topic is still there, untouched.
                let kept = load(&output, "/imu0");
                assert_eq!(kept.imu.as_ref().expect("imu").gyro_rad_s, original.seq.imu.as_ref().expect("imu").gyro_rad_s, "{what}");
            }
            assert_file_order(&input, &output, added.as_deref(), &what);
            specs.push(serde_json::json!({
                "input": input, "output": output, "topic": "/imu0", "added": added,
                "gyro_delta": GYRO_DELTA, "acc_delta": ACC_DELTA,
                "gyro_var": covariance.then_some(VARIANCES.0), "acc_var": covariance.then_some(VARIANCES.1),
                "unchanged_before": original.unchanged_before,
            }));
        }
    }
    let spec_path = tmp.path().join("specs.json");
    std::fs::write(&spec_path, serde_json::to_vec(&specs).expect("json")).expect("write");
    let out = std::process::Command::new(&python)
        .arg(root().join("engine/tests/rewrite_check.py"))
        .arg(&spec_path)
        .output()
        .expect("runs the checker");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "rewrite_check.py: {}{said}", String::from_utf8_lossy(&out.stderr));
    let lines: Vec<serde_json::Value> = said.lines().map(|l| serde_json::from_str(l).expect("counts")).collect();
    assert_eq!(lines.len(), specs.len(), "{said}");
    for (line, spec) in lines.iter().zip(&specs) {
        assert!(line["rewritten"].as_u64() > Some(28_000), "{}: {line}", spec["output"]);
        assert_eq!(line["added"].as_u64() > Some(0), !spec["added"].is_null(), "{}: {line}", spec["output"]);
    }
}

/// Counts the checks, and cancels at the `after`-th; keeps the progress reports.
struct CancelAt {
    checks: std::sync::atomic::AtomicUsize,
    after: usize,
    reports: std::sync::Mutex<Vec<(u64, u64)>>,
}

impl Observer for CancelAt {
    fn progress(&self, done: u64, total: u64, _: &str) {
        self.reports.lock().expect("lock").push((done, total));
    }
    fn cancelled(&self) -> bool {
        self.checks.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1 >= self.after
    }
}

/// The names in `dir`.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into()).collect();
    names.sort();
    names
}

/// Never onto the input; a cancel leaves nothing (and an earlier output as it was); a topic
/// that is missing or not an IMU is refused in words that name the file and the topics.
#[test]
fn rewrites_refuse_the_input_and_leave_nothing_when_cancelled_or_refused() {
    let Some(dir) = generated() else { return };
    for format in ["ros1-lz4", "mcap-none"] {
        let tmp = tempfile::tempdir().expect("tmp");
        let ext = if format.starts_with("mcap") { "mcap" } else { "bag" };
        let input: PathBuf = tmp.path().join(format!("in.{ext}"));
        std::fs::copy(recording(dir, SEQ, format), &input).expect("copy");
        let bytes = std::fs::read(&input).expect("read");
        let original = Original::new(&input);
        let values = |t: i64| original.values(t);
        let imu = ImuRewrite { topic: "/imu0", mode: ImuTopicMode::Replace, values: &values, covariance: None };

        // The output onto the input: the same path, another spelling of it, a hard link.
        let hard = tmp.path().join(format!("hard.{ext}"));
        std::fs::hard_link(&input, &hard).expect("link");
        for onto in [input.clone(), tmp.path().join(".").join(format!("in.{ext}")), hard.clone()] {
            let err = dataset::rewrite_recording(&input, &onto, &imu, &Silent).expect_err("onto the input").to_string();
            assert!(err.contains("is the input") && err.contains("never writes onto what it reads"), "{format}: {err}");
        }
        std::fs::remove_file(&hard).expect("rm");
        assert!(std::fs::read(&input).expect("read") == bytes, "{format}: the input is untouched");

        // Cancelled in the middle: no output, no temporary file; an earlier output stays.
        let output = tmp.path().join(format!("out.{ext}"));
        let cancel = CancelAt { checks: Default::default(), after: 20_000, reports: Default::default() };
        let result = dataset::rewrite_recording(&input, &output, &imu, &cancel);
        assert!(matches!(result, Err(Error::Cancelled)), "{format}: {result:?}");
        assert!(cancel.checks.load(std::sync::atomic::Ordering::Relaxed) >= 20_000);
        // Progress in bytes of the input, rising, stopped before its end.
        let reports = cancel.reports.lock().expect("lock").clone();
        assert!(reports.len() > 1 && reports.iter().all(|&(_, total)| total == bytes.len() as u64), "{format}: {reports:?}");
        assert!(reports.windows(2).all(|w| w[0].0 <= w[1].0) && reports.last().expect("one").0 < bytes.len() as u64, "{format}");
        assert_eq!(listing(tmp.path()), [format!("in.{ext}")], "{format}: nothing left behind");
        std::fs::write(&output, b"earlier").expect("write");
        let cancel = CancelAt { checks: Default::default(), after: 20_000, reports: Default::default() };
        assert!(matches!(dataset::rewrite_recording(&input, &output, &imu, &cancel), Err(Error::Cancelled)));
        assert_eq!(std::fs::read(&output).expect("read"), b"earlier", "{format}: the earlier output stays");

        // A topic that is not there, or not an IMU: named, with the topics listed; nothing written.
        std::fs::remove_file(&output).expect("rm");
        let refuse = |topic: &str, mode: ImuTopicMode| {
            let r = ImuRewrite { topic, mode, values: &values, covariance: None };
            let err = dataset::rewrite_recording(&input, &output, &r, &Silent).expect_err("refused").to_string();
            assert!(err.contains(&input.display().to_string()), "{format}: {err}");
            assert_eq!(listing(tmp.path()), [format!("in.{ext}")], "{format}: nothing written");
            err
        };
        let err = refuse("/nope", ImuTopicMode::Replace);
        assert!(
            err.contains("no topic /nope to rewrite") && err.contains("/imu0 (sensor_msgs/") && err.contains("/pose (geometry_msgs/"),
            "{err}"
        );
        let err = refuse("/pose", ImuTopicMode::Replace);
        assert!(err.contains("/pose is geometry_msgs/") && err.contains("not sensor_msgs/Imu"), "{err}");
        let err = refuse("/imu0", ImuTopicMode::Add { suffix: String::new() });
        assert!(err.contains("empty suffix"), "{err}");
        let err = refuse("/po", ImuTopicMode::Add { suffix: "se".into() });
        assert!(err.contains("already has a topic /pose"), "{err}");
        // A truncated MCAP is refused (the loader reads up to the cut; a rewrite would drop the
        // rest); a bag whose index section is cut short is rewritten from its chunks'
        // connection records, as the loader reads it.
        let cut = tmp.path().join(format!("cut.{ext}"));
        if ext == "mcap" {
            std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
            let err = dataset::rewrite_recording(&cut, &output, &imu, &Silent).expect_err("truncated").to_string();
            assert!(err.contains("cut.mcap") && err.contains("ends in the middle of a record"), "{err}");
            assert!(!output.exists());
        } else {
            let at = bytes.windows(10).position(|w| w == b"index_pos=").expect("field") + 10;
            let index_pos = u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8")) as usize;
            std::fs::write(&cut, &bytes[..index_pos + 10]).expect("write");
            let summary = dataset::rewrite_recording(&cut, &output, &imu, &Silent).expect("rewritten from the chunks");
            assert_eq!(summary.unchanged_imu, UNCHANGED as u64);
            assert_loaded(&original, &output, "/imu0", "a cut index");
            std::fs::remove_file(&output).expect("rm");
        }
        std::fs::remove_file(&cut).expect("rm");

        let not_recording = tmp.path().join("in.txt");
        let r = ImuRewrite { topic: "/imu0", mode: ImuTopicMode::Replace, values: &values, covariance: None };
        let err = dataset::rewrite_recording(&not_recording, &output, &r, &Silent).expect_err("not a recording").to_string();
        assert!(err.contains("in.txt") && err.contains(".bag (ROS 1) or .mcap"), "{err}");
    }
}
