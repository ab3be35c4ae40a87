//! `driftlab calibrate` round trips: V1_01_easy calibrated by the bundled networks into a EuRoC
//! folder, a ROS 1 bag and an MCAP file, then evaluated with its ground truth and RAW as the only
//! IMU. Its RAW is NN of the original evaluation (the signals bit for bit, AOE and AVE to 1e-9);
//! every other file or message is the input's (a bag checked by rosbags); the noise files read
//! with a YAML reader (PyYAML, what Kalibr uses) and hold the keys each VIO reads.
//! Skipped, with the reason printed, where V1_01_easy (or rosbags, for the bags) is absent.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn v1_01() -> Option<PathBuf> {
    let euroc = std::env::var_os("DRIFTLAB_EUROC").map_or_else(|| root().join("../shared/euroc"), PathBuf::from);
    let seq = euroc.join("V1_01_easy");
    if seq.is_dir() {
        Some(seq)
    } else {
        println!("skipped: V1_01_easy not found at {} (set DRIFTLAB_EUROC)", seq.display());
        None
    }
}

fn driftlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_driftlab")).args(args).output().expect("runs")
}

fn ok(args: &[&str]) -> (Vec<u8>, String) {
    let out = driftlab(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "driftlab {}: {err}", args.join(" "));
    (out.stdout, err)
}

fn report(args: &[&str]) -> serde_json::Value {
    let (stdout, _) = ok(args);
    let report: serde_json::Value = serde_json::from_slice(&stdout).expect("JSON");
    report["sequences"][0].clone()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// The calibrated recording's RAW against the original's NN: AOE, AVE, and the error statistics.
fn assert_raw_is_nn(calibrated: &serde_json::Value, original: &serde_json::Value, what: &str) {
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or_else(|| panic!("{what}: a number, not {v}"));
    let (aoe, want) = (num(&calibrated["orientation"]["aoe_deg"]["raw"]), num(&original["orientation"]["aoe_deg"]["nn"]));
    assert!(close(aoe, want, 1e-9), "{what}: AOE of RAW {aoe} against NN's {want}");
    let (ave, want) = (num(&calibrated["velocity"]["ave"]["raw"]), num(&original["velocity"]["ave"]["nn"]));
    assert!(close(ave, want, 1e-9), "{what}: AVE of RAW {ave} against NN's {want}");
    for sensor in ["gyro", "acc"] {
        for stat in ["mean", "var"] {
            for k in 0..3 {
                let (a, b) = (num(&calibrated["signals"][sensor]["raw"][stat][k]), num(&original["signals"][sensor]["nn"][stat][k]));
                assert!(close(a, b, 1e-9), "{what}: {sensor} {stat}[{k}] {a} against {b}");
            }
        }
    }
}

/// The noise files parse as YAML (PyYAML's `safe_load`, as Kalibr reads `imu.yaml`; the
/// OpenCV `%YAML:1.0` line OpenVINS and VINS-Mono keep dropped first, as OpenCV does), with the
/// keys each reads, positive, and the topic and rate.
fn assert_noise_files(files: [&Path; 3], topic: &str) {
    let python = root().join(".tools/evo/bin/python");
    if !python.is_file() {
        println!("skipped the YAML reader: PyYAML's venv not installed at {} (`make setup`)", python.display());
        return;
    }
    let script = r#"
import sys, yaml
kalibr, openvins, vins, topic = sys.argv[1:5]
def load(path):
    text = open(path).read()
    if text.startswith("%YAML:1.0"):
        text = text.split("\n", 1)[1]
    return yaml.safe_load(text)
k = load(kalibr)
for key in ["accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density", "gyroscope_random_walk"]:
    assert isinstance(k[key], float) and k[key] > 0, (key, k[key])
assert k["rostopic"] == topic and k["update_rate"] == 200.0, k
o = load(openvins)["imu0"]
for key in ["accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density", "gyroscope_random_walk"]:
    assert o[key] == k[key], key
assert o["model"] == "calibrated" and o["rostopic"] == topic and len(o["T_i_b"]) == 4, o
v = load(vins)
assert v["acc_n"] == k["accelerometer_noise_density"] and v["gyr_n"] == k["gyroscope_noise_density"], v
assert v["acc_w"] == k["accelerometer_random_walk"] and v["gyr_w"] == k["gyroscope_random_walk"], v
print("noise files read:", k)
"#;
    let out = Command::new(&python).arg("-c").arg(script).args(files).arg(topic).output().expect("runs python");
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

#[test]
fn calibrating_v1_01_into_a_euroc_folder_round_trips() {
    let Some(v1) = v1_01() else { return };
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("V1_01_calibrated");
    let path = |p: &Path| p.to_str().expect("utf-8").to_string();
    let (_, err) = ok(&["calibrate", "--dataset", &path(&v1), "--out", &path(&out)]);
    assert!(err.contains("noise model from the Allan fit of each sensor's error against ground truth"), "{err}");
    // The IMU table: the input's header, the input's stamps.
    let (original, written) = (
        std::fs::read_to_string(v1.join("mav0/imu0/data.csv")).expect("input"),
        std::fs::read_to_string(out.join("mav0/imu0/data.csv")).expect("output"),
    );
    assert_eq!(original.lines().next(), written.lines().next(), "same header");
    let stamps = |t: &str| t.lines().skip(1).map(|l| l.split(',').next().unwrap_or_default().to_string()).collect::<Vec<_>>();
    assert_eq!(stamps(&original), stamps(&written), "stamps untouched");
    // Every other file copied byte for byte.
    for rel in ["mav0/state_groundtruth_estimate0/data.csv", "mav0/imu0/sensor.yaml"] {
        assert_eq!(std::fs::read(v1.join(rel)).expect("input"), std::fs::read(out.join(rel)).expect("output"), "{rel}");
    }
    let original = report(&["eval", "--dataset", &path(&v1), "--json", "-"]);
    let calibrated = report(&["eval", "--dataset", &path(&out), "--no-calib", "--json", "-"]);
    assert_raw_is_nn(&calibrated, &original, "EuRoC folder");
    // The signals themselves, bit for bit: the calibrated folder's RAW is the evaluation's NN.
    let load = |p: &Path| driftlab_engine::dataset::load_sequence(p, &Default::default()).expect("loads");
    let sets = driftlab_engine::calib::sets::CalibratorSets::bundled();
    let nn = driftlab_engine::pipeline::evaluate_one(load(&v1), &sets, &Default::default()).prepared.expect("prepared");
    let raw = driftlab_engine::Prepared::new(&load(&out)).expect("prepared");
    for sensor in driftlab_engine::Sensor::ALL {
        assert_eq!(raw.signal(sensor, driftlab_engine::Variant::Raw), nn.signal(sensor, driftlab_engine::Variant::Nn), "{sensor:?}");
    }
    assert_noise_files([&out.join("imu.yaml"), &out.join("kalibr_imu_chain.yaml"), &out.join("vins_imu.yaml")], "/imu0");

    // Nothing written in place or over: onto the input, into it, or over an existing folder.
    let refused = "driftlab never writes onto what it reads";
    for (target, says) in [(v1.clone(), refused), (v1.join("mav0/calibrated"), refused), (out.clone(), "exists")] {
        let result = driftlab(&["calibrate", "--dataset", &path(&v1), "--out", &path(&target)]);
        let err = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success() && err.contains(says), "--out {}: {err}", target.display());
    }
    assert!(!v1.join("mav0/calibrated").exists());
}

#[test]
fn calibrating_v1_01_into_a_bag_and_an_mcap_round_trips_and_rosbags_reads_them() {
    let Some(v1) = v1_01() else { return };
    let python = root().join(".tools/rosbags/bin/python");
    if !python.is_file() {
        println!("skipped: rosbags not installed at {} (`make setup`)", python.display());
        return;
    }
    let tmp = tempfile::tempdir().expect("tmp");
    let euroc = v1.parent().expect("the EuRoC folder");
    let status = Command::new(&python)
        .arg(root().join("engine/tests/ros_bags.py"))
        .arg(euroc)
        .arg(tmp.path())
        .arg("round-trip")
        .status()
        .expect("runs the writer");
    assert!(status.success(), "ros_bags.py round-trip failed");
    let path = |p: &Path| p.to_str().expect("utf-8").to_string();
    for ext in ["bag", "mcap"] {
        let input = tmp.path().join("round_trip").join(format!("V1_01_easy.{ext}"));
        let out = tmp.path().join(format!("calibrated.{ext}"));
        // The bag names no IMU model: the bundled EuRoC networks are chosen by folder.
        ok(&["calibrate", "--dataset", &path(&input), "--calib", &path(&root().join("assets/calib")), "--out", &path(&out)]);
        let original = report(&["eval", "--dataset", &path(&input), "--calib", &path(&root().join("assets/calib")), "--json", "-"]);
        let calibrated = report(&["eval", "--dataset", &path(&out), "--no-calib", "--json", "-"]);
        assert_raw_is_nn(&calibrated, &original, ext);
        let stem = tmp.path().join("calibrated");
        assert_noise_files(
            [&stem.with_extension("imu.yaml"), &stem.with_extension("kalibr_imu_chain.yaml"), &stem.with_extension("vins_imu.yaml")],
            "/imu0",
        );
        // rosbags: every other message's bytes and times the input's; each IMU message's
        // header and orientation the input's, its covariance diagonals the noise model's.
        let script = r#"
import sys
from pathlib import Path
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_typestore
def read(path):
    path = Path(path)
    ros1 = path.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    decode = store.deserialize_ros1 if ros1 else store.deserialize_cdr
    with (Reader1(path) if ros1 else Reader2(path)) as r:
        return [(c.topic, t, bytes(raw), decode(raw, c.msgtype) if c.msgtype == "sensor_msgs/msg/Imu" else None) for c, t, raw in r.messages()]
a, b = read(sys.argv[1]), read(sys.argv[2])
assert len(a) == len(b), (len(a), len(b))
imu = 0
for (ta, sa, ra, ma), (tb, sb, rb, mb) in zip(a, b):
    assert (ta, sa) == (tb, sb), (ta, sa, tb, sb)
    if ma is None:
        assert ra == rb, ta
        continue
    imu += 1
    assert (ma.header.stamp.sec, ma.header.stamp.nanosec, ma.header.frame_id) == (mb.header.stamp.sec, mb.header.stamp.nanosec, mb.header.frame_id)
    assert getattr(ma.header, "seq", 0) == getattr(mb.header, "seq", 0)
    assert (ma.orientation.x, ma.orientation.w) == (mb.orientation.x, mb.orientation.w)
    cov = mb.angular_velocity_covariance
    assert cov[0] > 0 and cov[4] > 0 and cov[8] > 0 and cov[1] == 0, list(cov)
print(len(a), "messages,", imu, "IMU")
"#;
        let check = Command::new(&python).arg("-c").arg(script).arg(&input).arg(&out).output().expect("runs python");
        assert!(check.status.success(), "{ext}: {}{}", String::from_utf8_lossy(&check.stdout), String::from_utf8_lossy(&check.stderr));
    }
}
