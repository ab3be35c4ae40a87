//! ROS 1 bags (format 2.0) through the `rosbag` crate: the file is memory-mapped and read in
//! place, chunk by chunk (bz2 and lz4 chunks decompressed one at a time).
//!
//! The crate slices the chunk section by the header's `index_pos` and would panic on a value
//! past the file's end, so the header is checked here first: that is how a truncated bag, or
//! one whose recording was never closed (unindexed), is told apart.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use rosbag::{ChunkRecord, IndexRecord, MessageRecord, RosBag};

use super::ros::Collector;
use crate::error::{Error, Result};
use crate::progress::Observer;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// Reads every message of the bag at `path` into `collector`, reporting progress by chunks.
pub(crate) fn scan(path: &Path, collector: &mut Collector<'_>, observer: &dyn Observer) -> Result<()> {
    let shown = collector.path().to_string();
    let len = std::fs::metadata(path).map_err(|e| Error::io(&shown, e))?.len();
    let header = check_header(&shown, path, len)?;
    let bag = RosBag::new(path).map_err(|e| Error::file(&shown, format!("not a readable ROS bag: {e}")))?;
    // Connection ids to the collector's topics: each chunk holds the connections its messages use.
    let mut topics: HashMap<u32, usize> = HashMap::new();
    // The index repeats every connection: read first, so a message whose chunk lacks its
    // connection record is still placed (a damaged index is no reason to refuse the chunks).
    for record in bag.index_records() {
        match record {
            Ok(IndexRecord::Connection(c)) => {
                topics.insert(c.id, collector.topic(c.topic, c.tp, "ros1")?);
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    let mut chunk = 0u32;
    for record in bag.chunk_records() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        chunk += 1;
        observer.progress(u64::from(chunk), u64::from(header.chunk_count.max(chunk)), &format!("{shown}: {} messages", collector.messages));
        let record = record.map_err(|e| Error::file(&shown, format!("chunk {chunk} of {}: {}", header.chunk_count, reason(&e))))?;
        let ChunkRecord::Chunk(data) = record else { continue };
        for (k, message) in data.messages().enumerate() {
            let message = message.map_err(|e| Error::file(&shown, format!("chunk {chunk}, record {}: {}", k + 1, reason(&e))))?;
            match message {
                MessageRecord::Connection(c) => {
                    let id = collector.topic(c.topic, c.tp, "ros1")?;
                    topics.insert(c.id, id);
                }
                MessageRecord::MessageData(m) => {
                    let Some(&id) = topics.get(&m.conn_id) else {
                        return Err(Error::file(
                            &shown,
                            format!("chunk {chunk}, record {}: message of connection {} before that connection's record", k + 1, m.conn_id),
                        ));
                    };
                    collector.message(id, i64::try_from(m.time).unwrap_or(i64::MAX), m.data);
                }
            }
        }
    }
    Ok(())
}

/// The crate's errors, in words.
pub(crate) fn reason(e: &rosbag::Error) -> String {
    let text = e.to_string();
    let text = text.strip_prefix("rosbag::Error: ").unwrap_or(&text).to_string();
    format!("{text} (corrupt bag?)")
}

/// What the bag header says.
pub(crate) struct Header {
    pub chunk_count: u32,
    /// Where the index section (connection and chunk info records) begins.
    pub index_pos: u64,
}

/// Checks the version line and the header record before the crate slices by them.
pub(crate) fn check_header(shown: &str, path: &Path, len: u64) -> Result<Header> {
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path).and_then(|f| f.take(4096).read_to_end(&mut head)).map_err(|e| Error::io(shown, e))?;
    if !head.starts_with(MAGIC) {
        let reason = if head.starts_with(b"#ROSBAG V") {
            let line = head.split(|&b| b == b'\n').next().unwrap_or_default();
            format!("{}: only bag format 2.0 is read (ROS 1 since Groovy); `rosbag fix` converts older ones", String::from_utf8_lossy(line))
        } else {
            "not a ROS 1 bag (no `#ROSBAG V2.0` line at the start)".to_string()
        };
        return Err(Error::file(shown, reason));
    }
    let bad = |what: &str| Error::file(shown, format!("bag header {what}: truncated or corrupt"));
    let rest = &head[MAGIC.len()..];
    let header_len = rest.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize).ok_or_else(|| bad("missing"))?;
    let mut fields = rest.get(4..4 + header_len).ok_or_else(|| bad("cut short"))?;
    let data_len = rest
        .get(4 + header_len..8 + header_len)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64)
        .ok_or_else(|| bad("cut short"))?;
    let start = (MAGIC.len() + 8 + header_len) as u64 + data_len;
    let (mut index_pos, mut chunk_count) = (None, 0);
    while fields.len() >= 4 {
        let n = u32::from_le_bytes([fields[0], fields[1], fields[2], fields[3]]) as usize;
        let Some(field) = fields.get(4..4 + n) else { break };
        if let Some(v) = field.strip_prefix(b"index_pos=").and_then(|v| <[u8; 8]>::try_from(v).ok()) {
            index_pos = Some(u64::from_le_bytes(v));
        } else if let Some(v) = field.strip_prefix(b"chunk_count=").and_then(|v| <[u8; 4]>::try_from(v).ok()) {
            chunk_count = u32::from_le_bytes(v);
        }
        fields = &fields[4 + n..];
    }
    let index_pos = index_pos.ok_or_else(|| bad("has no index_pos"))?;
    if index_pos == 0 {
        return Err(Error::file(
            shown,
            "unindexed bag (its recording was not closed: the header has no index position): `rosbag reindex` repairs it",
        ));
    }
    if index_pos > len {
        return Err(Error::file(
            shown,
            format!("truncated: the header puts the index at byte {index_pos} but the file has {len} bytes (`rosbag reindex` may recover the messages)"),
        ));
    }
    if index_pos < start {
        return Err(bad(&format!("puts the index at byte {index_pos}, before the chunks (byte {start})")));
    }
    Ok(Header { chunk_count, index_pos })
}

/// A connection record of the index section, as stored.
#[derive(Debug, Clone)]
pub(crate) struct RawConnection {
    pub id: u32,
    /// The record header's `topic` (the topic stored under).
    pub storage_topic: Vec<u8>,
    /// The record's data: its fields (`topic`, `type`, `md5sum`, `message_definition`, and
    /// `callerid` and `latching` where the recorder wrote them), byte for byte.
    pub fields: Vec<u8>,
}

impl RawConnection {
    /// The value of the data field `name`, if there is one.
    pub fn field(&self, name: &str) -> Option<&[u8]> {
        fields(&self.fields).find_map(|(n, v)| (n == name.as_bytes()).then_some(v))
    }

    /// The topic its messages were published on (the data's `topic`, else the storage topic).
    pub fn topic(&self) -> String {
        String::from_utf8_lossy(self.field("topic").unwrap_or(&self.storage_topic)).into_owned()
    }

    /// The message type (`sensor_msgs/Imu`).
    pub fn type_name(&self) -> String {
        String::from_utf8_lossy(self.field("type").unwrap_or_default()).into_owned()
    }
}

/// `name=value` fields, each after its u32 length, as bag records hold them (stops at a field
/// that runs past the end).
pub(crate) fn fields(mut bytes: &[u8]) -> impl Iterator<Item = (&[u8], &[u8])> {
    std::iter::from_fn(move || {
        let n = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
        let field = bytes.get(4..4usize.checked_add(n)?)?;
        bytes = &bytes[4 + n..];
        let eq = field.iter().position(|&b| b == b'=')?;
        Some((&field[..eq], &field[eq + 1..]))
    })
}

/// What the index section (from `index_pos` to the end) lists.
pub(crate) struct Index {
    /// Connection records, in the order stored.
    pub connections: Vec<RawConnection>,
    /// Where each chunk begins, ascending.
    pub chunk_pos: Vec<u64>,
}

/// Reads the index section of the bag at `path` (`len` bytes, the header already checked) with
/// its records as stored, which the crate gives only parsed (a `callerid` or `latching` field
/// absent reads as empty). Stops at a record that is cut short or malformed, as the loader does
/// (the chunks repeat their connections: a damaged index is no reason to refuse them).
pub(crate) fn read_index(shown: &str, path: &Path, header: &Header, len: u64) -> Result<Index> {
    use std::io::{BufReader, Seek, SeekFrom};
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(shown, e))?;
    file.seek(SeekFrom::Start(header.index_pos)).map_err(|e| Error::io(shown, e))?;
    let mut reader = BufReader::new(file);
    let mut index = Index { connections: Vec::new(), chunk_pos: Vec::new() };
    let mut at = header.index_pos;
    // One part of a record (its header or its data): a u32 length, then the bytes.
    let mut part = |at: u64| -> Option<Vec<u8>> {
        let mut n = [0u8; 4];
        reader.read_exact(&mut n).ok()?;
        let n = u64::from(u32::from_le_bytes(n));
        if n > len.saturating_sub(at + 4) {
            return None;
        }
        let mut bytes = Vec::with_capacity(n as usize);
        (&mut reader).take(n).read_to_end(&mut bytes).ok()?;
        (bytes.len() as u64 == n).then_some(bytes)
    };
    while at < len {
        let Some(head) = part(at) else { break };
        let Some(data) = part(at + 4 + head.len() as u64) else { break };
        at += 8 + (head.len() + data.len()) as u64;
        let field = |name: &[u8]| fields(&head).find_map(|(n, v)| (n == name).then_some(v));
        match field(b"op") {
            Some([0x07]) => {
                let Some(id) = field(b"conn").and_then(|v| <[u8; 4]>::try_from(v).ok()).map(u32::from_le_bytes) else { break };
                let storage_topic = field(b"topic").unwrap_or_default().to_vec();
                index.connections.push(RawConnection { id, storage_topic, fields: data });
            }
            Some([0x06]) => {
                let Some(pos) = field(b"chunk_pos").and_then(|v| <[u8; 8]>::try_from(v).ok()).map(u64::from_le_bytes) else { break };
                index.chunk_pos.push(pos);
            }
            _ => {}
        }
    }
    index.chunk_pos.sort_unstable();
    Ok(index)
}
