//! Reading speed of ROS 1 bags and MCAP files against the CSV reader, on the same data in the
//! same run: a 1-hour synthetic flight (200 Hz IMU: 720 000 `sensor_msgs/Imu` messages, ground
//! truth as 10 Hz `nav_msgs/Odometry`) written as a EuRoC CSV folder, an uncompressed bag and an
//! MCAP file (uncompressed and zstd), each loaded with `dataset::load_sequence`.
//!
//!     cargo run --release -p driftlab-engine --example read_bag [-- BAG_OR_MCAP CSV_FOLDER]
//!
//! With paths, times those instead (any recording and the EuRoC folder of the same data).
//! The bag is written here by a minimal ROS 1 writer (chunks and connections; its index section
//! holds the connections only, which the reader does not need), the MCAP by the `mcap` crate.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use driftlab_engine::dataset::{self, synthetic, GroundTruth, LoadOptions};
use driftlab_engine::Sequence;
use nalgebra::{Isometry3, Translation3};

type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tmp = tempfile::tempdir()?;
    let (recordings, csv) = match args.as_slice() {
        [recording, csv] => (vec![PathBuf::from(recording)], PathBuf::from(csv)),
        [] => generate(tmp.path())?,
        _ => return Err("usage: read_bag [BAG_OR_MCAP CSV_FOLDER]".into()),
    };
    let csv_bytes = folder_bytes(&csv)?;
    let csv_s = best(|| dataset::load_sequence(&csv, &LoadOptions::default()).map(drop))?;
    println!("csv  {:>8.1} MB  {:>8.0} ms  {:>6.0} MB/s  {}", mb(csv_bytes), csv_s * 1e3, mb(csv_bytes) / csv_s, csv.display());
    for path in recordings {
        let bytes = std::fs::metadata(&path)?.len();
        let s = best(|| dataset::load_sequence(&path, &LoadOptions::default()).map(drop))?;
        println!(
            "{:<4} {:>8.1} MB  {:>8.0} ms  {:>6.0} MB/s  {}  ({:.2}× the CSV's MB/s, {:.2}× its time)",
            path.extension().map_or("", |e| e.to_str().unwrap_or("")),
            mb(bytes),
            s * 1e3,
            mb(bytes) / s,
            path.display(),
            (mb(bytes) / s) / (mb(csv_bytes) / csv_s),
            s / csv_s
        );
    }
    Ok(())
}

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

/// Fastest of three loads, seconds.
fn best(mut f: impl FnMut() -> driftlab_engine::Result<()>) -> Result<f64, Failure> {
    let mut best = f64::MAX;
    for _ in 0..3 {
        let start = Instant::now();
        f()?;
        best = best.min(start.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn folder_bytes(dir: &Path) -> std::io::Result<u64> {
    let mut total = 0;
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        total += if path.is_dir() { folder_bytes(&path)? } else { std::fs::metadata(&path)?.len() };
    }
    Ok(total)
}

/// The flight as CSV, bag and MCAP under `dir`.
fn generate(dir: &Path) -> Result<(Vec<PathBuf>, PathBuf), Failure> {
    let mut seq = synthetic::generate(&synthetic::SyntheticConfig { duration_s: 3600.0, ..synthetic::SyntheticConfig::adis16448(1) });
    seq.ground_truth = Ok(every(seq.truth().expect("ground truth"), 20));
    // Odometry carries no biases: the CSV gets the same states without them (8-column poses
    // would take the pose-only path instead, so velocity and biases are written, biases zero).
    let gt = seq.ground_truth.as_mut().expect("ground truth");
    gt.gyro_bias = Some(vec![Default::default(); gt.timestamp_ns.len()]);
    gt.acc_bias = Some(vec![Default::default(); gt.timestamp_ns.len()]);
    seq.imu_model = None;
    seq.imu_noise = None;
    let csv = dir.join("flight");
    dataset::write_euroc(&seq, &csv)?;
    let bag = dir.join("flight.bag");
    write_bag(&seq, &bag)?;
    let mcap = dir.join("flight.mcap");
    write_mcap(&seq, &mcap, None)?;
    let zstd = dir.join("flight-zstd.mcap");
    write_mcap(&seq, &zstd, Some(mcap::Compression::Zstd))?;
    Ok((vec![bag, mcap, zstd], csv))
}

/// Every `k`-th state.
fn every(gt: &GroundTruth, k: usize) -> GroundTruth {
    let pick = |n: usize| (0..n).step_by(k);
    let n = gt.timestamp_ns.len();
    GroundTruth {
        kind: gt.kind,
        source: gt.source.clone(),
        timestamp_ns: pick(n).map(|i| gt.timestamp_ns[i]).collect(),
        position_in_world: pick(n).map(|i| gt.position_in_world[i]).collect(),
        world_from_imu: pick(n).map(|i| gt.world_from_imu[i]).collect(),
        velocity_in_world: pick(n).map(|i| gt.velocity_in_world[i]).collect(),
        gyro_bias: None,
        acc_bias: None,
    }
}

/// ROS 1 (`cdr = false`) or CDR (`true`) bytes of each message, in stamp order:
/// (stamp ns, topic index 0 = /imu0 or 1 = /odom, bytes).
fn messages(seq: &Sequence, cdr: bool) -> Vec<(i64, usize, Vec<u8>)> {
    struct W(Vec<u8>, bool);
    impl W {
        fn pad(&mut self, n: usize) {
            while self.1 && !(self.0.len() - 4).is_multiple_of(n) {
                self.0.push(0);
            }
        }
        fn u32(&mut self, v: u32) {
            self.pad(4);
            self.0.extend(v.to_le_bytes());
        }
        fn f64s(&mut self, v: &[f64]) {
            for x in v {
                self.pad(8);
                self.0.extend(x.to_le_bytes());
            }
        }
        fn string(&mut self, s: &str) {
            self.u32((s.len() + usize::from(self.1)) as u32);
            self.0.extend(s.as_bytes());
            if self.1 {
                self.0.push(0);
            }
        }
        fn header(cdr: bool, t: i64, frame: &str) -> W {
            let mut w = W(if cdr { vec![0, 1, 0, 0] } else { Vec::new() }, cdr);
            if !cdr {
                w.u32(0);
            }
            w.u32((t / 1_000_000_000) as u32);
            w.u32((t % 1_000_000_000) as u32);
            w.string(frame);
            w
        }
    }
    let imu = seq.imu.as_ref().expect("imu");
    let mut out = Vec::with_capacity(imu.timestamp_ns.len() + seq.truth().expect("ground truth").timestamp_ns.len());
    for i in 0..imu.timestamp_ns.len() {
        let mut w = W::header(cdr, imu.timestamp_ns[i], "imu");
        let (g, a) = (imu.gyro_rad_s[i], imu.acc_m_s2[i]);
        w.f64s(&[0.0, 0.0, 0.0, 1.0]);
        w.f64s(&[-1.0; 9]);
        w.f64s(g.as_slice());
        w.f64s(&[0.0; 9]);
        w.f64s(a.as_slice());
        w.f64s(&[0.0; 9]);
        out.push((imu.timestamp_ns[i], 0, w.0));
    }
    let gt = seq.truth().expect("ground truth");
    for i in 0..gt.timestamp_ns.len() {
        let mut w = W::header(cdr, gt.timestamp_ns[i], "world");
        w.string("imu");
        let (p, q) = (gt.position_in_world[i], gt.world_from_imu[i]);
        let body_v = Isometry3::from_parts(Translation3::identity(), q).inverse_transform_vector(&gt.velocity_in_world[i]);
        w.f64s(&[p.x, p.y, p.z, q.i, q.j, q.k, q.w]);
        w.f64s(&[0.0; 36]);
        w.f64s(&[body_v.x, body_v.y, body_v.z, 0.0, 0.0, 0.0]);
        w.f64s(&[0.0; 36]);
        out.push((gt.timestamp_ns[i], 1, w.0));
    }
    out.sort_by_key(|m| m.0);
    out
}

const TOPICS: [(&str, &str, &str); 2] =
    [("/imu0", "sensor_msgs/Imu", "6a62c6daae103f4ff57a132d6f95cec2"), ("/odom", "nav_msgs/Odometry", "cd5e73d190d741a2f92e81eda573aca7")];

/// A ROS 1 record: header fields, then data.
fn record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let mut header = Vec::new();
    for (name, value) in fields {
        header.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        header.extend(name.as_bytes());
        header.push(b'=');
        header.extend(*value);
    }
    out.extend((header.len() as u32).to_le_bytes());
    out.extend(header);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
}

fn connection(out: &mut Vec<u8>, id: u32) {
    let (topic, ty, md5) = TOPICS[id as usize];
    let mut data = Vec::new();
    for (name, value) in [("topic", topic), ("type", ty), ("md5sum", md5), ("message_definition", "")] {
        data.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        data.extend(name.as_bytes());
        data.push(b'=');
        data.extend(value.as_bytes());
    }
    record(out, &[("op", &[0x07]), ("conn", &id.to_le_bytes()), ("topic", topic.as_bytes())], &data);
}

fn write_bag(seq: &Sequence, path: &Path) -> std::io::Result<()> {
    let mut file = Vec::new();
    file.extend(b"#ROSBAG V2.0\n");
    let header_at = file.len();
    let mut chunks = Vec::new();
    let mut chunk = Vec::new();
    let mut count = 0u32;
    let flush = |chunk: &mut Vec<u8>, chunks: &mut Vec<u8>, count: &mut u32| {
        record(chunks, &[("op", &[0x05]), ("compression", b"none"), ("size", &(chunk.len() as u32).to_le_bytes())], chunk);
        chunk.clear();
        *count += 1;
    };
    let mut introduced = [false; 2];
    for (t, topic, bytes) in messages(seq, false) {
        if !introduced[topic] {
            connection(&mut chunk, topic as u32);
            introduced[topic] = true;
        }
        let time = [((t / 1_000_000_000) as u32).to_le_bytes(), ((t % 1_000_000_000) as u32).to_le_bytes()].concat();
        record(&mut chunk, &[("op", &[0x02]), ("conn", &(topic as u32).to_le_bytes()), ("time", &time)], &bytes);
        if chunk.len() > 768 << 10 {
            flush(&mut chunk, &mut chunks, &mut count);
            introduced = [false; 2];
        }
    }
    if !chunk.is_empty() {
        flush(&mut chunk, &mut chunks, &mut count);
    }
    // The bag header record, padded to 4096 bytes as rosbag writes it.
    let index_pos = (header_at + 4096 + chunks.len()) as u64;
    let mut header = Vec::new();
    record(
        &mut header,
        &[
            ("op", &[0x03]),
            ("index_pos", &index_pos.to_le_bytes()),
            ("conn_count", &2u32.to_le_bytes()),
            ("chunk_count", &count.to_le_bytes()),
        ],
        &[],
    );
    header.truncate(header.len() - 4);
    let pad = 4096 - header.len() - 4;
    header.extend((pad as u32).to_le_bytes());
    header.extend(std::iter::repeat_n(b' ', pad));
    file.extend(header);
    file.extend(chunks);
    connection(&mut file, 0);
    connection(&mut file, 1);
    std::fs::File::create(path)?.write_all(&file)
}

fn write_mcap(seq: &Sequence, path: &Path, compression: Option<mcap::Compression>) -> Result<(), Failure> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = mcap::WriteOptions::new().compression(compression).profile("ros2").create(file)?;
    let mut channels = Vec::new();
    for (topic, ty, _) in TOPICS {
        let ros2 = ty.replace('/', "/msg/");
        let schema = w.add_schema(&ros2, "ros2msg", b"")?;
        channels.push(w.add_channel(schema, topic, "cdr", &Default::default())?);
    }
    for (k, (t, topic, bytes)) in messages(seq, true).into_iter().enumerate() {
        let header =
            mcap::records::MessageHeader { channel_id: channels[topic], sequence: k as u32, log_time: t as u64, publish_time: t as u64 };
        w.write_to_known_channel(&header, &bytes)?;
    }
    w.finish()?;
    Ok(())
}
