//! MCAP files (ROS 2's default storage; CDR messages, or ROS 1 ones) through the `mcap` crate's
//! sans-io linear reader: streamed from any `Read` in blocks, one zstd or lz4 chunk in memory at a
//! time, no index or summary needed (so unindexed and truncated files read up to the cut).
//! [`walk`] hands the records on, for the loader here and for the rewriter.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Read;

use ::mcap::records::Record;
use ::mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::ros::Collector;
use crate::error::{Error, Result, Warning};
use crate::progress::Observer;

/// Bytes read at a time.
const BLOCK: usize = 1 << 20;
/// No IMU or pose message comes near this: a larger record length is corruption, refused before
/// the reader allocates for it.
const RECORD_LIMIT: usize = 256 << 20;

/// Reads every message of `reader` (`len` bytes, for progress) into `collector`.
pub(crate) fn scan(reader: impl Read, len: u64, collector: &mut Collector<'_>, observer: &dyn Observer) -> Result<()> {
    let shown = collector.path().to_string();
    let mut state = State { schemas: HashMap::new(), channels: HashMap::new(), collector };
    match walk(reader, len, &shown, observer, &mut state)? {
        Ending::Whole => Ok(()),
        Ending::Cut { read, .. } if state.collector.messages > 0 => {
            let messages = state.collector.messages;
            state.collector.warnings.push(Warning::new(
                &shown,
                None,
                format!(
                    "the file ends in the middle of a record (byte {read}: truncated, a recording cut short?): the {messages} messages before it are read"
                ),
            ));
            Ok(())
        }
        Ending::Cut { records, read, reason } => Err(Error::file(&shown, format!("after record {records} (byte {read}): {reason}"))),
    }
}

/// One record of an MCAP file as [`walk`] hands it on.
pub(crate) struct Rec<'a> {
    pub opcode: u8,
    /// The record's body (after opcode and length).
    pub body: &'a [u8],
    /// 1-based, counting the records inside chunks.
    pub index: u64,
    /// Bytes read when it came (for a record inside a chunk, when the chunk came).
    pub at: u64,
}

/// What [`walk`] hands the records to.
pub(crate) trait Visit {
    /// One record (never a chunk: a chunk's records come one by one).
    fn record(&mut self, shown: &str, record: Rec<'_>) -> Result<()>;
    /// What the progress report says besides the bytes.
    fn progress(&self) -> String;
}

/// How the file ended.
pub(crate) enum Ending {
    /// At the end of a record (the footer and magic, or an unfinished file's last whole record).
    Whole,
    /// In the middle of a record: truncated after `records` records and `read` bytes.
    Cut { records: u64, read: u64, reason: String },
}

/// Hands every record of `reader` (`len` bytes, for progress) to `visit`, the records of a chunk
/// one by one, unpacked and checked against the chunk's size and CRC. Streamed in blocks, one
/// chunk in memory at a time; no index or summary needed.
pub(crate) fn walk(mut reader: impl Read, len: u64, shown: &str, observer: &dyn Observer, visit: &mut dyn Visit) -> Result<Ending> {
    // Chunks come whole and are unpacked here: the crate's in-chunk reader underflows on a
    // record longer than an uncompressed chunk (a panic in debug builds, garbage in release).
    let options = LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT).with_emit_chunks(true);
    let mut mcap = LinearReader::new_with_options(options);
    let mut records = 0u64;
    let mut read = 0u64;
    while let Some(event) = mcap.next_event() {
        let event = match event {
            Ok(event) => event,
            Err(e @ ::mcap::McapError::UnexpectedEof) => return Ok(Ending::Cut { records, read, reason: describe(&e) }),
            Err(e) => return Err(Error::file(shown, format!("after record {records} (byte {read}): {}", describe(&e)))),
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                if observer.cancelled() {
                    return Err(Error::Cancelled);
                }
                let buf = mcap.insert(need.clamp(1, BLOCK));
                let n = loop {
                    match reader.read(buf) {
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        other => break other.map_err(|e| Error::io(shown, e))?,
                    }
                };
                mcap.notify_read(n);
                read += n as u64;
                observer.progress(read, len.max(read), &format!("{shown}: {}", visit.progress()));
            }
            LinearReadEvent::Record { opcode, data } => one(shown, opcode, data, read, &mut records, visit)?,
        }
    }
    Ok(Ending::Whole)
}

/// One record (`at`: bytes read when it came), a chunk's records each in turn.
fn one(shown: &str, opcode: u8, data: &[u8], at: u64, records: &mut u64, visit: &mut dyn Visit) -> Result<()> {
    *records += 1;
    let index = *records;
    if opcode != ::mcap::records::op::CHUNK {
        return visit.record(shown, Rec { opcode, body: data, index, at });
    }
    let record =
        ::mcap::parse_record(opcode, data).map_err(|e| Error::file(shown, format!("record {index} (byte {at}): {}", describe(&e))))?;
    let Record::Chunk { header, data } = record else { return Ok(()) };
    let unpacked = unpack(&header, &data).map_err(|why| Error::file(shown, format!("chunk at record {index} (byte {at}): {why}")))?;
    let mut rest: &[u8] = &unpacked;
    while !rest.is_empty() {
        let (opcode, body, after) = split_record(rest).ok_or_else(|| {
            Error::file(shown, format!("chunk at record {index} (byte {at}): a record runs past the chunk's end (corrupt MCAP?)"))
        })?;
        rest = after;
        one(shown, opcode, body, at, records, visit)?;
    }
    Ok(())
}

/// A message record's header and payload, read by hand (channel u16, sequence u32, log and
/// publish time u64, then the payload): nearly every record is one, and the crate's general
/// parser costs more than the decoding.
pub(crate) fn split_message(body: &[u8]) -> Option<(::mcap::records::MessageHeader, &[u8])> {
    let u64_at = |at: usize| body.get(at..at + 8).and_then(|b| b.try_into().ok()).map(u64::from_le_bytes);
    let header = ::mcap::records::MessageHeader {
        channel_id: u16::from_le_bytes(body.get(..2)?.try_into().ok()?),
        sequence: u32::from_le_bytes(body.get(2..6)?.try_into().ok()?),
        log_time: u64_at(6)?,
        publish_time: u64_at(14)?,
    };
    Some((header, &body[22..]))
}

/// Schemas and channels seen so far, and where the messages go.
struct State<'c, 'a> {
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, usize>,
    collector: &'c mut Collector<'a>,
}

impl Visit for State<'_, '_> {
    fn progress(&self) -> String {
        format!("{} messages", self.collector.messages)
    }

    fn record(&mut self, shown: &str, Rec { opcode, body, index, at }: Rec<'_>) -> Result<()> {
        if opcode == ::mcap::records::op::MESSAGE {
            if let Some((header, payload)) = split_message(body) {
                let Some(&id) = self.channels.get(&header.channel_id) else {
                    return Err(Error::file(
                        shown,
                        format!("record {index}: message on channel {}, not defined before it", header.channel_id),
                    ));
                };
                self.collector.message(id, i64::try_from(header.log_time).unwrap_or(i64::MAX), payload);
                return Ok(());
            }
        }
        let record =
            ::mcap::parse_record(opcode, body).map_err(|e| Error::file(shown, format!("record {index} (byte {at}): {}", describe(&e))))?;
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(channel) => {
                let type_name = match channel.schema_id {
                    0 => "(no schema)".to_string(),
                    id => self.schemas.get(&id).cloned().ok_or_else(|| {
                        Error::file(shown, format!("channel {} ({}) names schema {id}, not defined before it", channel.id, channel.topic))
                    })?,
                };
                let id = self.collector.topic(&channel.topic, &type_name, &channel.message_encoding)?;
                self.channels.insert(channel.id, id);
            }
            _ => {}
        }
        Ok(())
    }
}

/// One record (opcode, body, what follows) at the start of `bytes`, if it fits.
fn split_record(bytes: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&opcode, rest) = bytes.split_first()?;
    let len = usize::try_from(u64::from_le_bytes(rest.get(..8)?.try_into().ok()?)).ok()?;
    let body = rest.get(8..8usize.checked_add(len)?)?;
    Some((opcode, body, &rest[8 + len..]))
}

/// A chunk's records, decompressed and checked against its declared size and CRC.
fn unpack<'a>(header: &::mcap::records::ChunkHeader, data: &'a [u8]) -> std::result::Result<Cow<'a, [u8]>, String> {
    let size = usize::try_from(header.uncompressed_size)
        .ok()
        .filter(|&n| n <= RECORD_LIMIT)
        .ok_or_else(|| format!("declares {} uncompressed bytes (corrupt MCAP?)", header.uncompressed_size))?;
    let records: Cow<'a, [u8]> = match &*header.compression {
        "" => Cow::Borrowed(data),
        "zstd" => Cow::Owned(zstd::bulk::decompress(data, size).map_err(|e| format!("zstd: {e} (corrupt MCAP?)"))?),
        "lz4" => {
            let mut out = Vec::with_capacity(size);
            lz4::Decoder::new(data)
                .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("lz4: {e} (corrupt MCAP?)"))?;
            Cow::Owned(out)
        }
        other => return Err(format!("compression `{other}` is not one driftlab reads (zstd, lz4)")),
    };
    if records.len() != size {
        return Err(format!("holds {} bytes where its header says {size} (corrupt MCAP?)", records.len()));
    }
    if header.uncompressed_crc != 0 && crc32fast::hash(&records) != header.uncompressed_crc {
        return Err("CRC does not match its records (corrupt MCAP)".into());
    }
    Ok(records)
}

/// The crate's error with its cause (decompression errors carry the codec's words).
fn describe(e: &::mcap::McapError) -> String {
    use std::error::Error as _;
    match e.source() {
        Some(source) => format!("{e}: {source} (corrupt MCAP?)"),
        None => format!("{e} (corrupt MCAP?)"),
    }
}
