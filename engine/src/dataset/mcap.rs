//! MCAP files (ROS 2's default storage; CDR messages, or ROS 1 ones) through the `mcap` crate's
//! sans-io linear reader: streamed from any `Read` in blocks, one zstd or lz4 chunk in memory at a
//! time, no index or summary needed (so unindexed and truncated files read up to the cut).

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
pub(crate) fn scan(mut reader: impl Read, len: u64, collector: &mut Collector<'_>, observer: &dyn Observer) -> Result<()> {
    let shown = collector.path().to_string();
    // Chunks come whole and are unpacked here: the crate's in-chunk reader underflows on a
    // record longer than an uncompressed chunk (a panic in debug builds, garbage in release).
    let options = LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT).with_emit_chunks(true);
    let mut mcap = LinearReader::new_with_options(options);
    let mut state = State { schemas: HashMap::new(), channels: HashMap::new(), records: 0 };
    let mut read = 0u64;
    while let Some(event) = mcap.next_event() {
        let event = match event {
            Ok(event) => event,
            Err(::mcap::McapError::UnexpectedEof) if collector.messages > 0 => {
                collector.warnings.push(Warning::new(
                    &shown,
                    None,
                    format!(
                        "the file ends in the middle of a record (byte {read}: truncated, a recording cut short?): the {} messages before it are read",
                        collector.messages
                    ),
                ));
                return Ok(());
            }
            Err(e) => return Err(Error::file(&shown, format!("after record {} (byte {read}): {}", state.records, describe(&e)))),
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
                        other => break other.map_err(|e| Error::io(&shown, e))?,
                    }
                };
                mcap.notify_read(n);
                read += n as u64;
                observer.progress(read, len.max(read), &format!("{shown}: {} messages", collector.messages));
            }
            LinearReadEvent::Record { opcode, data } => state.record(&shown, opcode, data, read, collector)?,
        }
    }
    Ok(())
}

/// Schemas and channels seen so far.
struct State {
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, usize>,
    records: u64,
}

impl State {
    /// Handles one record (`at`: bytes read when it came, for messages).
    fn record(&mut self, shown: &str, opcode: u8, data: &[u8], at: u64, collector: &mut Collector<'_>) -> Result<()> {
        self.records += 1;
        let index = self.records;
        // Messages, nearly every record, by hand: channel u16, sequence u32, log and publish
        // time u64, then the payload (the crate's general parser costs more than the decoding).
        if opcode == ::mcap::records::op::MESSAGE && data.len() >= 22 {
            let channel = u16::from_le_bytes([data[0], data[1]]);
            let log_time = u64::from_le_bytes(data[6..14].try_into().unwrap_or_default());
            let Some(&id) = self.channels.get(&channel) else {
                return Err(Error::file(shown, format!("record {index}: message on channel {channel}, not defined before it")));
            };
            collector.message(id, i64::try_from(log_time).unwrap_or(i64::MAX), &data[22..]);
            return Ok(());
        }
        let record =
            ::mcap::parse_record(opcode, data).map_err(|e| Error::file(shown, format!("record {index} (byte {at}): {}", describe(&e))))?;
        match record {
            Record::Chunk { header, data } => {
                let records =
                    unpack(&header, &data).map_err(|why| Error::file(shown, format!("chunk at record {index} (byte {at}): {why}")))?;
                let mut rest: &[u8] = &records;
                while !rest.is_empty() {
                    let (opcode, body, after) = split_record(rest).ok_or_else(|| {
                        Error::file(
                            shown,
                            format!("chunk at record {index} (byte {at}): a record runs past the chunk's end (corrupt MCAP?)"),
                        )
                    })?;
                    rest = after;
                    self.record(shown, opcode, body, at, collector)?;
                }
            }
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
                let id = collector.topic(&channel.topic, &type_name, &channel.message_encoding)?;
                self.channels.insert(channel.id, id);
            }
            Record::Message { header, data } => {
                let Some(&id) = self.channels.get(&header.channel_id) else {
                    return Err(Error::file(
                        shown,
                        format!("record {index}: message on channel {}, not defined before it", header.channel_id),
                    ));
                };
                collector.message(id, i64::try_from(header.log_time).unwrap_or(i64::MAX), &data);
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
