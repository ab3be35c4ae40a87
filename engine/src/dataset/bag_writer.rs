//! ROS 1 bags (format 2.0) written: the version line; the bag header record, padded with
//! spaces to 4096 bytes as rosbag pads it; chunks, uncompressed (`compression=none`), each
//! followed by its index data records (one per connection with messages in it); then the index
//! section: every connection record and one chunk info record per chunk. The header's
//! `index_pos`, `conn_count` and `chunk_count` are written last, over the first header.
//!
//! A connection's record goes into the chunk of its first message (as rosbag writes it) and
//! again into the index section; its fields are the caller's bytes, unchanged.

use std::collections::BTreeMap;
use std::io::{Seek, SeekFrom, Write};

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// The bag header record's header and data together, as rosbag pads it.
const HEADER_RECORD: usize = 4096;
/// A chunk is closed when it holds this much, whatever the caller's chunks (a chunk's size and
/// its messages' offsets are u32).
const CHUNK_LIMIT: usize = 256 << 20;

/// One connection, as it will be stored.
struct Connection {
    id: u32,
    storage_topic: Vec<u8>,
    fields: Vec<u8>,
    /// Whether its record is in a chunk already.
    in_chunk: bool,
}

/// What a chunk info record says of one chunk.
struct ChunkInfo {
    pos: u64,
    start_ns: u64,
    end_ns: u64,
    counts: Vec<(u32, u32)>,
}

/// Writes a bag to `out`, message by message, one chunk in memory at a time.
pub(crate) struct BagWriter<W: Write + Seek> {
    out: W,
    /// Bytes written so far.
    pos: u64,
    connections: Vec<Connection>,
    /// The chunk being filled: its records.
    chunk: Vec<u8>,
    /// Per connection in the chunk: each message's time and offset in the chunk.
    chunk_index: BTreeMap<u32, Vec<(u64, u32)>>,
    chunk_span: Option<(u64, u64)>,
    chunks: Vec<ChunkInfo>,
}

/// `name=value` fields, each after its u32 length, as bag records hold them.
pub(crate) fn encode_fields(fields: &[(&[u8], &[u8])]) -> Vec<u8> {
    let mut out = Vec::new();
    for (name, value) in fields {
        out.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        out.extend_from_slice(name);
        out.push(b'=');
        out.extend_from_slice(value);
    }
    out
}

/// A record: its header's fields, then its data, each after its u32 length.
fn record(out: &mut Vec<u8>, header: &[(&[u8], &[u8])], data: &[u8]) {
    let header = encode_fields(header);
    out.extend((header.len() as u32).to_le_bytes());
    out.extend(header);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

/// A ROS time (u32 seconds, u32 nanoseconds) from nanoseconds.
fn ros_time(ns: u64) -> std::io::Result<[u8; 8]> {
    let sec = u32::try_from(ns / 1_000_000_000)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("time {ns} ns is past ROS 1's u32 seconds")))?;
    let mut out = [0u8; 8];
    out[..4].copy_from_slice(&sec.to_le_bytes());
    out[4..].copy_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
    Ok(out)
}

impl<W: Write + Seek> BagWriter<W> {
    /// Starts a bag in `out` (at its start): the version line and a header to be filled in.
    pub(crate) fn new(mut out: W) -> std::io::Result<Self> {
        out.write_all(MAGIC)?;
        let header = Self::header(0, 0, 0);
        out.write_all(&header)?;
        let pos = (MAGIC.len() + header.len()) as u64;
        Ok(BagWriter {
            out,
            pos,
            connections: Vec::new(),
            chunk: Vec::new(),
            chunk_index: BTreeMap::new(),
            chunk_span: None,
            chunks: Vec::new(),
        })
    }

    fn header(index_pos: u64, conn_count: u32, chunk_count: u32) -> Vec<u8> {
        let (index_pos, conn_count, chunk_count) = (index_pos.to_le_bytes(), conn_count.to_le_bytes(), chunk_count.to_le_bytes());
        let fields: [(&[u8], &[u8]); 4] =
            [(b"op", &[0x03]), (b"index_pos", &index_pos), (b"conn_count", &conn_count), (b"chunk_count", &chunk_count)];
        let header_len = encode_fields(&fields).len();
        let mut out = Vec::with_capacity(HEADER_RECORD + 8);
        record(&mut out, &fields, &vec![b' '; HEADER_RECORD - header_len]);
        out
    }

    /// Adds connection `id`, stored under `storage_topic`, with its record's data `fields`.
    pub(crate) fn connection(&mut self, id: u32, storage_topic: &[u8], fields: &[u8]) {
        self.connections.push(Connection { id, storage_topic: storage_topic.to_vec(), fields: fields.to_vec(), in_chunk: false });
    }

    /// One message of connection `id` (added before), received at `time_ns`.
    pub(crate) fn message(&mut self, id: u32, time_ns: u64, data: &[u8]) -> std::io::Result<()> {
        let conn = self.connections.iter_mut().rev().find(|c| c.id == id).ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("message of connection {id}, which was never added"))
        })?;
        let conn_id = id.to_le_bytes();
        if !conn.in_chunk {
            conn.in_chunk = true;
            record(&mut self.chunk, &[(b"op", &[0x07]), (b"conn", &conn_id), (b"topic", &conn.storage_topic)], &conn.fields);
        }
        let offset = self.chunk.len() as u32;
        record(&mut self.chunk, &[(b"op", &[0x02]), (b"conn", &conn_id), (b"time", &ros_time(time_ns)?)], data);
        self.chunk_index.entry(id).or_default().push((time_ns, offset));
        self.chunk_span = Some(self.chunk_span.map_or((time_ns, time_ns), |(a, b)| (a.min(time_ns), b.max(time_ns))));
        if self.chunk.len() >= CHUNK_LIMIT {
            self.end_chunk()?;
        }
        Ok(())
    }

    fn write(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.out.write_all(bytes)?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Closes the chunk being filled (nothing if it holds no message): the chunk record, then
    /// its index data records.
    pub(crate) fn end_chunk(&mut self) -> std::io::Result<()> {
        let Some((start_ns, end_ns)) = self.chunk_span.take() else { return Ok(()) };
        let pos = self.pos;
        let chunk = std::mem::take(&mut self.chunk);
        let mut out = Vec::with_capacity(chunk.len() + 64);
        record(&mut out, &[(b"op", &[0x05]), (b"compression", b"none"), (b"size", &(chunk.len() as u32).to_le_bytes())], &chunk);
        let mut counts = Vec::new();
        for (id, entries) in std::mem::take(&mut self.chunk_index) {
            let mut data = Vec::with_capacity(entries.len() * 12);
            for (time_ns, offset) in &entries {
                data.extend(ros_time(*time_ns)?);
                data.extend(offset.to_le_bytes());
            }
            let count = entries.len() as u32;
            record(
                &mut out,
                &[(b"op", &[0x04]), (b"ver", &1u32.to_le_bytes()), (b"conn", &id.to_le_bytes()), (b"count", &count.to_le_bytes())],
                &data,
            );
            counts.push((id, count));
        }
        self.write(&out)?;
        self.chunks.push(ChunkInfo { pos, start_ns, end_ns, counts });
        // The buffer is kept for the next chunk.
        self.chunk = chunk;
        self.chunk.clear();
        Ok(())
    }

    /// Closes the last chunk, writes the index section and the header; returns the stream.
    pub(crate) fn finish(mut self) -> std::io::Result<W> {
        self.end_chunk()?;
        let index_pos = self.pos;
        let mut out = Vec::new();
        for c in &self.connections {
            record(&mut out, &[(b"op", &[0x07]), (b"conn", &c.id.to_le_bytes()), (b"topic", &c.storage_topic)], &c.fields);
        }
        for chunk in &self.chunks {
            let data: Vec<u8> = chunk.counts.iter().flat_map(|(id, n)| id.to_le_bytes().into_iter().chain(n.to_le_bytes())).collect();
            record(
                &mut out,
                &[
                    (b"op", &[0x06]),
                    (b"ver", &1u32.to_le_bytes()),
                    (b"chunk_pos", &chunk.pos.to_le_bytes()),
                    (b"start_time", &ros_time(chunk.start_ns)?),
                    (b"end_time", &ros_time(chunk.end_ns)?),
                    (b"count", &(chunk.counts.len() as u32).to_le_bytes()),
                ],
                &data,
            );
        }
        self.write(&out)?;
        let header = Self::header(index_pos, self.connections.len() as u32, self.chunks.len() as u32);
        self.out.seek(SeekFrom::Start(MAGIC.len() as u64))?;
        self.out.write_all(&header)?;
        self.out.seek(SeekFrom::Start(self.pos))?;
        self.out.flush()?;
        Ok(self.out)
    }
}

/// `sensor_msgs/Imu`'s md5sum, as genmsg computes it.
const IMU_MD5: &str = "6a62c6daae103f4ff57a132d6f95cec2";

/// Writes a ROS 1 bag holding `imu` as `sensor_msgs/Imu` messages on `topic` (frame `imu0`; no
/// orientation, its covariance −1 as REP 145 says; each received at its stamp), atomically:
/// long recordings for benchmarks and tests, where a Python writer would take minutes.
pub fn write_imu_bag(path: &std::path::Path, topic: &str, imu: &super::Imu) -> crate::Result<()> {
    let pending = crate::files::PendingFile::create(path)?;
    let fail = |e: std::io::Error| crate::files::write_error(path, e);
    let mut w = BagWriter::new(std::io::BufWriter::with_capacity(1 << 20, pending.writer()?)).map_err(fail)?;
    let definition = b"std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n";
    let fields = encode_fields(&[
        (b"topic", topic.as_bytes()),
        (b"type", b"sensor_msgs/Imu"),
        (b"md5sum", IMU_MD5.as_bytes()),
        (b"message_definition", definition),
    ]);
    w.connection(0, topic.as_bytes(), &fields);
    let mut msg = Vec::with_capacity(320);
    for (k, ((&t, g), a)) in imu.timestamp_ns.iter().zip(&imu.gyro_rad_s).zip(&imu.acc_m_s2).enumerate() {
        let stamp =
            u64::try_from(t).map_err(|_| crate::Error::file(path.display(), format!("stamp {t} ns before 1970: not a ROS time")))?;
        msg.clear();
        msg.extend((k as u32).to_le_bytes());
        msg.extend(ros_time(stamp).map_err(fail)?);
        msg.extend(4u32.to_le_bytes());
        msg.extend(b"imu0");
        let mut f64s = |values: &[f64]| values.iter().for_each(|v| msg.extend(v.to_le_bytes()));
        f64s(&[0.0, 0.0, 0.0, 1.0]);
        f64s(&[-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        f64s(g.as_slice());
        f64s(&[0.0; 9]);
        f64s(a.as_slice());
        f64s(&[0.0; 9]);
        w.message(0, stamp, &msg).map_err(fail)?;
    }
    w.finish().map_err(fail)?.flush().map_err(fail)?;
    pending.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosbag::{ChunkRecord, IndexRecord, MessageRecord, RosBag};

    #[test]
    fn a_written_bag_reads_back_with_its_index() {
        let tmp = tempfile::tempdir().expect("tmp");
        let path = tmp.path().join("w.bag");
        let mut w = BagWriter::new(std::fs::File::create(&path).expect("create")).expect("starts");
        let fields = |topic: &[u8]| {
            encode_fields(&[
                (b"topic", topic),
                (b"type", b"std_msgs/String"),
                (b"md5sum", &[b'0'; 32]),
                (b"message_definition", b"string data"),
            ])
        };
        w.connection(3, b"/a", &fields(b"/a"));
        w.connection(9, b"/b", &fields(b"/b"));
        w.message(3, 1_500_000_000_000_000_001, b"one").expect("write");
        w.message(9, 1_500_000_000_000_000_002, b"two").expect("write");
        w.end_chunk().expect("chunk");
        w.end_chunk().expect("an empty chunk is none");
        w.message(3, 1_500_000_001_000_000_000, b"three").expect("write");
        assert!(w.message(4, 0, b"").is_err(), "an unknown connection");
        w.finish().expect("finish");

        let bytes = std::fs::read(&path).expect("read");
        assert_eq!(bytes[MAGIC.len() + 4 + 69 + 4], b' ', "the header is padded");
        let bag = RosBag::new(&path).expect("opens");
        assert_eq!((bag.get_conn_count(), bag.get_chunk_count()), (2, 2));
        let mut messages = Vec::new();
        let mut index_data = 0;
        for record in bag.chunk_records() {
            match record.expect("record") {
                ChunkRecord::Chunk(c) => {
                    for m in c.messages() {
                        match m.expect("message") {
                            MessageRecord::MessageData(m) => messages.push((m.conn_id, m.time, m.data.to_vec())),
                            MessageRecord::Connection(c) => assert!(c.id == 3 || c.id == 9),
                        }
                    }
                }
                ChunkRecord::IndexData(d) => index_data += d.entries().count(),
            }
        }
        assert_eq!(index_data, 3);
        assert_eq!(
            messages,
            [
                (3, 1_500_000_000_000_000_001, b"one".to_vec()),
                (9, 1_500_000_000_000_000_002, b"two".to_vec()),
                (3, 1_500_000_001_000_000_000, b"three".to_vec())
            ]
        );
        let (mut conns, mut infos) = (0, Vec::new());
        for record in bag.index_records() {
            match record.expect("index") {
                IndexRecord::Connection(c) => {
                    conns += 1;
                    assert_eq!((c.tp, c.caller_id, c.latching), ("std_msgs/String", "", false));
                }
                IndexRecord::ChunkInfo(i) => infos.push((i.start_time, i.end_time, i.entries().count())),
                IndexRecord::IndexData(_) => {}
            }
        }
        assert_eq!(conns, 2);
        assert_eq!(
            infos,
            [(1_500_000_000_000_000_001, 1_500_000_000_000_000_002, 2), (1_500_000_001_000_000_000, 1_500_000_001_000_000_000, 1)]
        );
    }
}
