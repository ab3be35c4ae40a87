//! ROS 1 bags and MCAP files, written by an independent writer (`rosbags`, `ros_bags.py`) from
//! the real EuRoC CSV files, read back: the same numbers as the CSV loader's, bit for bit where
//! the message carries the CSV's float64 values unchanged (IMU, PoseStamped, marker
//! TransformStamped), so the evaluations are identical; odometry's velocity went through a
//! rotation and back, so equal to rounding. Plus topic choice, stamps, disorder and bad files.
//! Skipped, with the reason printed, where the EuRoC data or the writer is absent.

use std::path::Path;

use driftlab_engine::dataset::{self, GroundTruthKind, LoadOptions};
use driftlab_engine::report::{evaluate, EvalOptions};
use driftlab_engine::{Error, Prepared, Sensor, Sequence, Variant};

use crate::recordings::{generated, recording};

const FORMATS: [&str; 6] = ["ros1-none", "ros1-bz2", "ros1-lz4", "mcap-none", "mcap-zstd", "mcap-lz4"];
const SEQUENCES: [&str; 2] = ["V1_01_easy", "V1_02_medium"];

fn topics(imu: Option<&str>, pose: Option<&str>) -> LoadOptions {
    LoadOptions { imu_topic: imu.map(str::to_string), pose_topic: pose.map(str::to_string), ..LoadOptions::default() }
}

fn load(path: &Path, options: &LoadOptions) -> Sequence {
    dataset::load_sequence(path, options).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// IMU and ground-truth states bit for bit (velocity to `velocity_tol` m/s).
fn assert_same_data(a: &Sequence, b: &Sequence, velocity_tol: f64, what: &str) {
    let (ia, ib) = (a.imu.as_ref().expect("imu"), b.imu.as_ref().expect("imu"));
    assert_eq!(ia.timestamp_ns, ib.timestamp_ns, "{what}: IMU stamps");
    assert_eq!(ia.gyro_rad_s, ib.gyro_rad_s, "{what}: gyro");
    assert_eq!(ia.acc_m_s2, ib.acc_m_s2, "{what}: acc");
    let (ga, gb) = (a.ground_truth.as_ref().expect("ground truth"), b.ground_truth.as_ref().expect("ground truth"));
    assert_eq!(ga.kind, gb.kind, "{what}: kind");
    assert_eq!(ga.timestamp_ns, gb.timestamp_ns, "{what}: ground-truth stamps");
    assert_eq!(ga.position_in_world, gb.position_in_world, "{what}: positions");
    assert_eq!(ga.world_from_imu, gb.world_from_imu, "{what}: orientations");
    let worst = ga.velocity_in_world.iter().zip(&gb.velocity_in_world).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max);
    assert!(worst <= velocity_tol, "{what}: velocity differs by {worst:e} m/s");
    assert_eq!(ga.gyro_bias.is_some(), gb.gyro_bias.is_some(), "{what}: biases");
}

/// The evaluation's figures as JSON, names and sources (which say where they came from) left out.
fn figures(seq: &Sequence) -> (serde_json::Value, Prepared) {
    let prepared = Prepared::new(seq).expect("aligns");
    let mut json = serde_json::to_value(evaluate(seq, &prepared, &EvalOptions::default())).expect("json");
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                for key in ["name", "source", "warnings"] {
                    map.remove(key);
                }
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut json);
    (json, prepared)
}

/// Every number of `a` within `rel` (relative, or absolute below 1) of `b`'s, the rest equal.
fn assert_close(a: &serde_json::Value, b: &serde_json::Value, rel: f64, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().expect("f64"), y.as_f64().expect("f64"));
            assert!((x - y).abs() <= rel * x.abs().max(1.0), "{at}: {x} vs {y}");
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            for (k, v) in x {
                assert_close(v, &y[k], rel, &format!("{at}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                assert_close(u, v, rel, &format!("{at}[{i}]"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

fn assert_same_signals(a: &Prepared, b: &Prepared, tol: f64, what: &str) {
    for sensor in [Sensor::Gyro, Sensor::Acc] {
        for variant in [Variant::Raw, Variant::Pb, Variant::Pgt] {
            let (x, y) = (a.signal(sensor, variant), b.signal(sensor, variant));
            assert_eq!(x.is_some(), y.is_some(), "{what}: {sensor:?} {variant:?}");
            if let (Some(x), Some(y)) = (x, y) {
                assert_eq!(x.len(), y.len(), "{what}: {sensor:?} {variant:?}");
                let worst = x.iter().zip(y).map(|(u, v)| (u - v).amax()).fold(0.0, f64::max);
                assert!(worst <= tol, "{what}: {sensor:?} {variant:?} differs by {worst:e}");
            }
        }
    }
}

/// PoseStamped and marker TransformStamped (with the `T_BS` beside the file) against the same
/// numbers as EuRoC CSV folders: identical sequences, so identical figures and signals; in every
/// format and compression.
#[test]
fn poses_and_marker_poses_match_csv_exactly() {
    let Some(dir) = generated() else { return };
    for seq in SEQUENCES {
        for (topic, csv) in [("/pose", "csv_pose"), ("/vicon", "csv_marker")] {
            let from_csv = load(&dir.join(seq).join(csv), &LoadOptions::default());
            assert_eq!(from_csv.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::PoseOnly);
            let (csv_figures, csv_prepared) = figures(&from_csv);
            for format in FORMATS {
                let path = recording(dir, seq, format);
                let what = format!("{seq} {format} {topic}");
                let bag = load(&path, &topics(None, Some(topic)));
                assert_same_data(&bag, &from_csv, 0.0, &what);
                let said = |s: &str| bag.warnings.iter().any(|w| w.message.contains(s));
                assert!(said("stamps: header.stamp of /imu0 (not the bag's receive time)"), "{what}: {:?}", bag.warnings);
                assert!(said("positions only (geometry_msgs/PointStamped"), "{what}: leica said");
                if topic == "/vicon" {
                    assert!(said("marker poses taken to the IMU frame with T_BS"), "{what}: {:?}", bag.warnings);
                }
                // Identical inputs give identical figures: shown once per format family.
                if format.ends_with("-none") {
                    let (bag_figures, bag_prepared) = figures(&bag);
                    assert_eq!(bag_figures, csv_figures, "{what}: figures");
                    assert_same_signals(&bag_prepared, &csv_prepared, 0.0, &what);
                }
            }
        }
    }
}

/// nav_msgs/Odometry: poses as written, velocity from the twist (body frame, rotated to the
/// world): the CSV state's velocity to rounding; no biases, so the CSV reference drops its own.
#[test]
fn odometry_matches_the_full_csv_state_without_biases() {
    let Some(dir) = generated() else { return };
    for seq in SEQUENCES {
        let mut from_csv = load(&dir.join(seq).join("csv_full"), &LoadOptions::default());
        assert_eq!(from_csv.ground_truth.as_ref().expect("ground truth").kind, GroundTruthKind::Full);
        from_csv.ground_truth.as_mut().expect("ground truth").gyro_bias = None;
        from_csv.ground_truth.as_mut().expect("ground truth").acc_bias = None;
        let (csv_figures, csv_prepared) = figures(&from_csv);
        for format in ["ros1-none", "ros1-lz4", "mcap-none", "mcap-zstd"] {
            let what = format!("{seq} {format} /odom");
            let bag = load(&recording(dir, seq, format), &topics(Some("/imu0"), Some("/odom")));
            // |v| stays under 2 m/s: the rotation there and back leaves a few ulps.
            assert_same_data(&bag, &from_csv, 1e-14, &what);
            assert!(bag.warnings.iter().any(|w| w.message.contains("PB is unavailable")), "{what}");
            if format == "mcap-none" {
                let (bag_figures, bag_prepared) = figures(&bag);
                assert_close(&bag_figures, &csv_figures, 1e-9, &what);
                assert!(bag_prepared.signal(Sensor::Gyro, Variant::Pb).is_none());
                assert_same_signals(&bag_prepared, &csv_prepared, 1e-9, &what);
            }
        }
    }
}

/// Topics: picked when one fits, listed with types and counts when several do or the one named
/// is missing or unfit; a folder of recordings loads each.
#[test]
fn topic_choice_lists_the_topics() {
    let Some(dir) = generated() else { return };
    let path = recording(dir, "V1_02_medium", "ros1-bz2");
    let err = dataset::load_sequence(&path, &LoadOptions::default()).map(drop).expect_err("three pose topics").to_string();
    assert!(err.contains("3 topics could be the ground truth (/odom, /pose, /vicon): choose one with --pose-topic"), "{err}");
    assert!(err.contains("/imu0 (sensor_msgs/Imu, 7999 messages)"), "{err}");
    assert!(err.contains("/status (std_msgs/String, 3 messages)"), "{err}");
    assert!(err.contains(&path.display().to_string()), "{err}");
    let err = dataset::load_sequence(&path, &topics(Some("/nope"), Some("/pose"))).map(drop).expect_err("no such topic").to_string();
    assert!(err.contains("no topic /nope (--imu-topic)") && err.contains("/leica/position (geometry_msgs/PointStamped"), "{err}");
    let err = dataset::load_sequence(&path, &topics(None, Some("/leica/position"))).map(drop).expect_err("positions only").to_string();
    assert!(err.contains("positions only") && err.contains("need the orientation"), "{err}");
    let err = dataset::load_sequence(&path, &topics(Some("/pose"), Some("/pose"))).map(drop).expect_err("not an IMU").to_string();
    assert!(err.contains("/pose is geometry_msgs/PoseStamped, not IMU"), "{err}");
    // ROS 2 spelling of the types in MCAP.
    let err = dataset::load_sequence(&recording(dir, "V1_02_medium", "mcap-lz4"), &LoadOptions::default())
        .map(drop)
        .expect_err("ambiguous")
        .to_string();
    assert!(err.contains("/imu0 (sensor_msgs/msg/Imu, 7999 messages)"), "{err}");
    // A folder holding a bag: loaded like a folder of zips.
    let loaded = dataset::load(&dir.join("V1_02_medium/ros1-lz4"), &topics(None, Some("/pose")), &driftlab_engine::progress::Silent)
        .expect("folder");
    assert_eq!(loaded.sequences.len(), 1);
    assert_eq!(loaded.sequences[0].name, "V1_02_medium");
}

/// Messages out of header-stamp order are sorted, said with the first one's index; the result
/// is the ordered recording's.
#[test]
fn out_of_order_messages_are_sorted_and_said() {
    let Some(dir) = generated() else { return };
    let bag = load(&dir.join("disorder/V1_02_medium.bag"), &LoadOptions::default());
    let w =
        bag.warnings.iter().find(|w| w.message.contains("out of order by header.stamp")).unwrap_or_else(|| panic!("{:?}", bag.warnings));
    assert!(w.path.ends_with("V1_02_medium.bag!/imu0") && w.line == Some(2), "{w}");
    assert!(w.message.starts_with("80 message(s)"), "{w}");
    assert_same_data(&bag, &load(&dir.join("V1_02_medium/csv_pose"), &LoadOptions::default()), 0.0, "disorder");
}

/// Truncated, unindexed, corrupt and mislabelled files: errors (or, for a cut MCAP, a warning)
/// naming the file, the topic and the message, never a panic.
#[test]
fn bad_recordings_are_named_errors() {
    let Some(dir) = generated() else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    let bag = std::fs::read(recording(dir, "V1_02_medium", "ros1-lz4")).expect("bag");
    let options = topics(None, Some("/pose"));
    let write = |name: &str, bytes: &[u8]| {
        let p = tmp.path().join(name);
        std::fs::write(&p, bytes).expect("write");
        p
    };
    let cut = write("cut.bag", &bag[..bag.len() / 2]);
    let err = dataset::load_sequence(&cut, &options).map(drop).expect_err("truncated").to_string();
    assert!(err.contains("cut.bag") && err.contains("truncated: the header puts the index at byte"), "{err}");
    let mut unindexed = bag.clone();
    let at = unindexed.windows(10).position(|w| w == b"index_pos=").expect("field") + 10;
    unindexed[at..at + 8].fill(0);
    let err = dataset::load_sequence(&write("open.bag", &unindexed), &options).map(drop).expect_err("unindexed").to_string();
    assert!(err.contains("unindexed bag") && err.contains("rosbag reindex"), "{err}");
    // Inside the first chunk's lz4 data (damage to the per-chunk index records after it would
    // not touch a message).
    let mut flipped = bag.clone();
    let chunk = flipped.windows(15).position(|w| w == b"compression=lz4").expect("chunk") + 400;
    flipped[chunk..chunk + 64].fill(0xA5);
    let err = dataset::load_sequence(&write("flipped.bag", &flipped), &options).map(drop).expect_err("corrupt chunk").to_string();
    assert!(err.contains("flipped.bag") && err.contains("chunk"), "{err}");
    let err = dataset::load_sequence(&write("text.bag", b"#ROSBAG V1.2\n"), &options).map(drop).expect_err("old").to_string();
    assert!(err.contains("only bag format 2.0"), "{err}");

    // A cut MCAP keeps what came before the cut, and says so.
    let mcap = std::fs::read(recording(dir, "V1_02_medium", "mcap-zstd")).expect("mcap");
    let seq = load(&write("cut.mcap", &mcap[..mcap.len() / 5]), &options);
    assert!(seq.warnings.iter().any(|w| w.message.contains("ends in the middle of a record")), "{:?}", seq.warnings);
    let n = seq.imu.as_ref().expect("imu").timestamp_ns.len();
    assert!(n > 100 && n < 7999, "{n} IMU samples before the cut");
    let err = dataset::load_sequence(&write("head.mcap", &mcap[..100]), &options).map(drop).expect_err("nothing read").to_string();
    assert!(err.contains("head.mcap"), "{err}");
    let mut flipped = mcap.clone();
    let mid = flipped.len() / 2;
    flipped[mid..mid + 64].fill(0xA5);
    let err = dataset::load_sequence(&write("flipped.mcap", &flipped), &options).map(drop).expect_err("corrupt chunk").to_string();
    assert!(err.contains("flipped.mcap"), "{err}");

    // Messages too short for their type: file, topic and message index.
    let err = dataset::load_sequence(&dir.join("bad/mislabelled.bag"), &LoadOptions::default()).map(drop).expect_err("short").to_string();
    assert!(err.contains("mislabelled.bag!/imu0:100: sensor_msgs/Imu message: message ends at byte 60"), "{err}");
    assert!(matches!(dataset::load_sequence(&dir.join("bad/mislabelled.bag"), &LoadOptions::default()), Err(Error::Parse { .. })));
}

/// Progress comes while a recording is read (chunks of a bag, blocks of an MCAP), and a cancel
/// stops the read there.
#[test]
fn reading_reports_progress_and_stops_on_cancel() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    struct CancelAfter(AtomicUsize);
    impl driftlab_engine::progress::Observer for CancelAfter {
        fn progress(&self, _: u64, _: u64, _: &str) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
        fn cancelled(&self) -> bool {
            self.0.load(Ordering::Relaxed) >= 4
        }
    }
    let Some(dir) = generated() else { return };
    for format in ["ros1-none", "mcap-none"] {
        let observer = CancelAfter(AtomicUsize::new(0));
        let result = dataset::load(&recording(dir, "V1_02_medium", format), &topics(None, Some("/pose")), &observer);
        assert!(matches!(result, Err(Error::Cancelled)), "{format}: {:?}", result.map(|l| l.sequences.len()));
        assert_eq!(observer.0.load(Ordering::Relaxed), 4, "{format}: stopped at the first check after the fourth report");
    }
}
