//! A ROS recording written again with its IMU topic's values replaced: the back end of writing
//! a calibrator's output in the format the recording came in.
//!
//! - A `.bag` (ROS 1, format 2.0; chunks read through the `rosbag` crate, bz2 and lz4 included)
//!   becomes a bag written by [`super::bag_writer`]: uncompressed chunks, one per input chunk;
//!   connection records as stored (every field, `callerid` and `latching` where present).
//! - An `.mcap` (read by [`super::mcap::walk`]) becomes an MCAP written by the `mcap` crate:
//!   zstd-compressed chunks of about 1 MiB, whatever the input's compression; the input's
//!   profile, schema and channel ids, schemas, channel metadata, attachments and metadata
//!   records; messages with their sequence, log and publish times. Private records (opcodes
//!   from 0x80) and the input's indexes and summary are not copied (the writer makes its own).
//!
//! Every message is copied byte for byte, in the input's order, but those of the IMU topic, in
//! which only `angular_velocity` and `linear_acceleration` are written (and the covariance
//! diagonals where given), in place at the offsets [`ImuLayout`] computes, in the message's own
//! encoding (ROS 1, or CDR of either byte order): header, orientation and its covariance stay
//! byte for byte. With [`ImuTopicMode::Add`] the IMU topic is kept as it was, and a second
//! connection or channel of the same type carries the rewritten messages, each right after its
//! original, at the same times.
//!
//! The output is written to a temporary file beside it and put in place only when whole (see
//! [`crate::files::PendingFile`]): an error or a cancel leaves no output, and never the input
//! touched (an output that is the input is refused). Memory: one chunk at a time.

use std::collections::{HashMap, HashSet};
use std::io::BufWriter;
use std::path::Path;

use ::mcap::records::{op, MessageHeader, Record};
use rosbag::{ChunkRecord, MessageRecord, RosBag};

use super::bag_writer::{encode_fields, BagWriter};
use super::mcap::{self as mcap_records, Ending, Rec, Visit};
use super::ros1::{self, RawConnection};
use super::ros_msgs::{Encoding, ImuLayout, MsgType};
use crate::error::{Error, Result};
use crate::files::{self, PendingFile};
use crate::progress::Observer;

/// Where the rewritten IMU messages go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ImuTopicMode {
    /// In place of the originals, on the same topic.
    Replace,
    /// On `<topic><suffix>`, beside the untouched originals.
    Add { suffix: String },
}

/// The calibrated values, by header stamp: `(angular_velocity rad/s, linear_acceleration m/s²)`
/// for a message stamped `header.stamp` (ns, as the message has it), or `None` to copy that
/// message unchanged.
pub type ImuValues<'a> = dyn Fn(i64) -> Option<([f64; 3], [f64; 3])> + 'a;

/// What to rewrite and with what.
pub struct ImuRewrite<'a> {
    /// The IMU topic (`sensor_msgs/Imu`): refused if the recording has no such topic or it is
    /// of another type.
    pub topic: &'a str,
    /// The rewritten messages in place of the originals, or on a topic of their own.
    pub mode: ImuTopicMode,
    /// The new values of each message; `None` copies it unchanged (counted in
    /// [`RewriteSummary::unchanged_imu`]; with [`ImuTopicMode::Add`] the copy goes to the new
    /// topic too, so that it holds every message, as a replaced topic would).
    pub values: &'a ImuValues<'a>,
    /// Per-axis variances (gyro (rad/s)², accelerometer (m/s²)²) written on the diagonals of
    /// `angular_velocity_covariance` and `linear_acceleration_covariance` (zero elsewhere);
    /// `None` keeps each message's own.
    pub covariance: Option<([f64; 3], [f64; 3])>,
}

/// What a rewrite did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RewriteSummary {
    /// Messages read from the input, all topics.
    pub messages: u64,
    /// IMU messages written with new values.
    pub rewritten: u64,
    /// IMU messages copied unchanged (no values for their stamp).
    pub unchanged_imu: u64,
}

/// Writes `output`: the recording `input` (`.bag` or `.mcap`, by its extension) with its IMU
/// topic rewritten by `rewrite`, in the input's format (see the module's notes).
pub fn rewrite_recording(input: &Path, output: &Path, rewrite: &ImuRewrite, observer: &dyn Observer) -> Result<RewriteSummary> {
    let shown = input.display().to_string();
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let is_bag = match ext.as_deref() {
        Some("bag") => true,
        Some("mcap") => false,
        _ => return Err(Error::file(&shown, "not a ROS recording to rewrite: a .bag (ROS 1) or .mcap file is")),
    };
    files::refuse_outputs_onto_inputs(&[("the output", output)], &[input])?;
    let meta = std::fs::metadata(input).map_err(|e| Error::io(&shown, e))?;
    if !meta.is_file() {
        return Err(Error::file(&shown, format!("{}, not a regular file: a recording is read from a file", files::kind_of(&meta))));
    }
    if let ImuTopicMode::Add { suffix } = &rewrite.mode {
        if suffix.is_empty() {
            return Err(Error::file(&shown, "an empty suffix would name the IMU topic itself: give one (or replace the topic)"));
        }
    }
    if let Some((gyro, acc)) = rewrite.covariance {
        if gyro.iter().chain(&acc).any(|v| !v.is_finite() || *v < 0.0) {
            return Err(Error::file(&shown, format!("variances {gyro:?}, {acc:?}: each must be finite and not negative")));
        }
    }
    let pending = PendingFile::create(output)?;
    let file = BufWriter::with_capacity(1 << 20, pending.writer()?);
    let mut imu = Imu { rewrite, shown: &shown, output, summary: RewriteSummary::default(), messages: 0, scratch: Vec::new() };
    if is_bag {
        rewrite_bag(input, meta.len(), file, &mut imu, observer)?;
    } else {
        rewrite_mcap(input, meta.len(), file, &mut imu, observer)?;
    }
    pending.commit()?;
    observer.progress(meta.len(), meta.len(), &format!("{shown}: {} messages", imu.summary.messages));
    Ok(imu.summary)
}

/// The rewriting of the IMU messages, whatever the format.
struct Imu<'r, 'a> {
    rewrite: &'r ImuRewrite<'a>,
    shown: &'r str,
    output: &'r Path,
    summary: RewriteSummary,
    /// IMU messages seen (all connections or channels of the topic).
    messages: u64,
    scratch: Vec<u8>,
}

impl Imu<'_, '_> {
    /// The topic the rewritten messages go to in Add mode.
    fn added_topic(&self) -> Option<String> {
        match &self.rewrite.mode {
            ImuTopicMode::Replace => None,
            ImuTopicMode::Add { suffix } => Some(format!("{}{suffix}", self.rewrite.topic)),
        }
    }

    /// Refuses a topic of the IMU topic's name but not `sensor_msgs/Imu` in an encoding read
    /// here, and an existing topic where the added one would go.
    fn check_topic(&self, topic: &str, type_name: &str, encoding: Option<Encoding>) -> Result<bool> {
        if self.added_topic().as_deref() == Some(topic) {
            return Err(Error::file(
                self.shown,
                format!("already has a topic {topic}, where the rewritten IMU would go: choose another suffix"),
            ));
        }
        if topic != self.rewrite.topic {
            return Ok(false);
        }
        if MsgType::from_name(type_name) != Some(MsgType::Imu) {
            return Err(Error::file(self.shown, format!("{topic} is {type_name}, not sensor_msgs/Imu: only an IMU topic is rewritten")));
        }
        if encoding.is_none() {
            return Err(Error::file(self.shown, format!("{topic}: its message encoding is not one driftlab writes (ros1 or cdr)")));
        }
        Ok(true)
    }

    /// The rewritten bytes of one IMU message (in `self.scratch`), or `None` where it stays.
    fn rewritten(&mut self, encoding: Encoding, data: &[u8]) -> Result<Option<&[u8]>> {
        self.messages += 1;
        let entry = format!("{}!{}", self.shown, self.rewrite.topic);
        let layout = ImuLayout::of(encoding, data)
            .map_err(|why| Error::parse(&entry, self.messages as usize, format!("sensor_msgs/Imu message: {why}")))?;
        let Some((angular_velocity, linear_acceleration)) = (self.rewrite.values)(layout.stamp_ns) else {
            self.summary.unchanged_imu += 1;
            return Ok(None);
        };
        if angular_velocity.iter().chain(&linear_acceleration).any(|v| !v.is_finite()) {
            return Err(Error::parse(
                &entry,
                self.messages as usize,
                format!(
                    "the values for stamp {} ns are not finite ({angular_velocity:?}, {linear_acceleration:?}): not written",
                    layout.stamp_ns
                ),
            ));
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(data);
        layout.write(&mut self.scratch, angular_velocity, linear_acceleration, self.rewrite.covariance);
        self.summary.rewritten += 1;
        Ok(Some(&self.scratch))
    }

    /// The error when the recording has no topic of the IMU topic's name.
    fn missing(&self, topics: &[(String, String)]) -> Error {
        let mut list: Vec<String> = topics.iter().map(|(t, ty)| format!("{t} ({ty})")).collect();
        list.sort();
        list.dedup();
        let listing =
            if list.is_empty() { "the file holds no topics".to_string() } else { format!("topics in the file: {}", list.join(", ")) };
        Error::file(self.shown, format!("no topic {} to rewrite; {listing}", self.rewrite.topic))
    }

    fn write_error(&self, e: std::io::Error) -> Error {
        files::write_error(self.output, e)
    }
}

/// A connection of the bag: its IMU-ness and, in Add mode, the connection of its rewritten copies.
#[derive(Clone, Copy)]
struct Plan {
    imu: bool,
    added: Option<u32>,
}

/// The bag's connections as they are added to the output.
struct Connections {
    plans: HashMap<u32, Plan>,
    topics: Vec<(String, String)>,
    /// The id the next added connection takes (past every id of the index).
    next_id: u32,
}

impl Connections {
    /// Adds `c` to `writer`, and in Add mode its rewritten copies' connection after it.
    fn add(&mut self, imu: &Imu, c: &RawConnection, writer: &mut BagWriter<BufWriter<std::fs::File>>) -> Result<()> {
        let (topic, type_name) = (c.topic(), c.type_name());
        let is_imu = imu.check_topic(&topic, &type_name, Some(Encoding::Ros1))?;
        self.topics.push((topic, type_name));
        writer.connection(c.id, &c.storage_topic, &c.fields);
        let added = match imu.added_topic() {
            Some(new_topic) if is_imu => {
                let id = self.next_id;
                self.next_id = id.checked_add(1).ok_or_else(|| Error::file(imu.shown, "no connection id left for the added topic"))?;
                writer.connection(id, new_topic.as_bytes(), &renamed(&c.fields, new_topic.as_bytes()));
                Some(id)
            }
            _ => None,
        };
        self.plans.insert(c.id, Plan { imu: is_imu, added });
        Ok(())
    }
}

/// A connection record read by the crate (one inside a chunk, missing from a damaged index):
/// its fields as the crate gives them.
fn from_crate(c: &rosbag::record_types::Connection<'_>) -> RawConnection {
    let md5 = c.md5sum.iter().map(|b| format!("{b:02x}")).collect::<String>();
    let mut fields: Vec<(&[u8], &[u8])> = vec![
        (b"topic", c.topic.as_bytes()),
        (b"type", c.tp.as_bytes()),
        (b"md5sum", md5.as_bytes()),
        (b"message_definition", c.message_definition.as_bytes()),
    ];
    if !c.caller_id.is_empty() {
        fields.push((b"callerid", c.caller_id.as_bytes()));
    }
    if c.latching {
        fields.push((b"latching", b"1"));
    }
    RawConnection { id: c.id, storage_topic: c.storage_topic.as_bytes().to_vec(), fields: encode_fields(&fields) }
}

/// Rewrites a ROS 1 bag into `out`: one output chunk per input chunk.
fn rewrite_bag(input: &Path, len: u64, out: BufWriter<std::fs::File>, imu: &mut Imu, observer: &dyn Observer) -> Result<()> {
    let shown = imu.shown;
    let header = ros1::check_header(shown, input, len)?;
    let index = ros1::read_index(shown, input, &header, len)?;
    let bag = RosBag::new(input).map_err(|e| Error::file(shown, format!("not a readable ROS bag: {e}")))?;
    let mut writer = BagWriter::new(out).map_err(|e| imu.write_error(e))?;
    let next_id = index.connections.iter().map(|c| c.id).max().map_or(0, |m| m.saturating_add(1));
    let mut connections = Connections { plans: HashMap::new(), topics: Vec::new(), next_id };
    for c in &index.connections {
        if !connections.plans.contains_key(&c.id) {
            connections.add(imu, c, &mut writer)?;
        }
    }
    let mut chunk = 0usize;
    for record in bag.chunk_records() {
        if observer.cancelled() {
            return Err(Error::Cancelled);
        }
        let record =
            record.map_err(|e| Error::file(shown, format!("chunk {} of {}: {}", chunk + 1, header.chunk_count, ros1::reason(&e))))?;
        let ChunkRecord::Chunk(data) = record else { continue };
        let done = index.chunk_pos.get(chunk).copied().unwrap_or(header.index_pos);
        observer.progress(done, len, &format!("{shown}: {} messages", imu.summary.messages));
        chunk += 1;
        for (k, message) in data.messages().enumerate() {
            let at = |what: String| Error::file(shown, format!("chunk {chunk}, record {}: {what}", k + 1));
            match message.map_err(|e| at(ros1::reason(&e)))? {
                MessageRecord::Connection(c) => {
                    if !connections.plans.contains_key(&c.id) {
                        connections.add(imu, &from_crate(&c), &mut writer)?;
                    }
                }
                MessageRecord::MessageData(m) => {
                    if observer.cancelled() {
                        return Err(Error::Cancelled);
                    }
                    imu.summary.messages += 1;
                    let Some(&plan) = connections.plans.get(&m.conn_id) else {
                        return Err(at(format!("message of connection {} before that connection's record", m.conn_id)));
                    };
                    let written = if !plan.imu {
                        writer.message(m.conn_id, m.time, m.data)
                    } else {
                        let new = imu.rewritten(Encoding::Ros1, m.data)?.unwrap_or(m.data);
                        match plan.added {
                            None => writer.message(m.conn_id, m.time, new),
                            Some(added) => writer.message(m.conn_id, m.time, m.data).and_then(|()| writer.message(added, m.time, new)),
                        }
                    };
                    written.map_err(|e| imu.write_error(e))?;
                }
            }
        }
        writer.end_chunk().map_err(|e| imu.write_error(e))?;
    }
    if !connections.plans.values().any(|p| p.imu) {
        return Err(imu.missing(&connections.topics));
    }
    let out = writer.finish().map_err(|e| imu.write_error(e))?;
    out.into_inner().map_err(|e| imu.write_error(e.into_error()))?;
    Ok(())
}

/// A connection record's fields with `topic` set to `topic` (added where absent).
fn renamed(fields: &[u8], topic: &[u8]) -> Vec<u8> {
    let mut out: Vec<(&[u8], &[u8])> = ros1::fields(fields).map(|(n, v)| if n == b"topic" { (n, topic) } else { (n, v) }).collect();
    if !out.iter().any(|(n, _)| *n == b"topic") {
        out.insert(0, (b"topic", topic));
    }
    encode_fields(&out)
}

/// An MCAP channel: its IMU encoding where it is of the IMU topic, and in Add mode the channel
/// of its rewritten copies.
#[derive(Clone, Copy)]
struct Channel {
    imu: Option<Encoding>,
    added: Option<u16>,
}

/// The MCAP rewriter, fed record by record by [`mcap_records::walk`].
struct McapRewrite<'i, 'r, 'a> {
    imu: &'i mut Imu<'r, 'a>,
    observer: &'i dyn Observer,
    /// Until the header record comes (it names the profile).
    out: Option<BufWriter<std::fs::File>>,
    writer: Option<::mcap::Writer<BufWriter<std::fs::File>>>,
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, Channel>,
    topics: Vec<(String, String)>,
    /// Ids given to added channels (from the top, away from the input's).
    taken: HashSet<u16>,
}

impl McapRewrite<'_, '_, '_> {
    fn mcap_error(&self, e: ::mcap::McapError) -> Error {
        match e {
            ::mcap::McapError::Io(e) => self.imu.write_error(e),
            other => Error::file(self.imu.output.display(), format!("writing the MCAP: {other}")),
        }
    }

    /// The writer, started (with `profile`) at the first record.
    fn writer(&mut self, profile: &str) -> Result<&mut ::mcap::Writer<BufWriter<std::fs::File>>> {
        if self.writer.is_none() {
            let out = self.out.take().ok_or_else(|| Error::file(self.imu.shown, "the MCAP writer is gone"))?;
            let options = ::mcap::WriteOptions::new()
                .profile(profile)
                .library(format!("driftlab {}", env!("CARGO_PKG_VERSION")))
                .compression(Some(::mcap::Compression::Zstd));
            let writer = options.create(out).map_err(|e| self.mcap_error(e))?;
            self.writer = Some(writer);
        }
        Ok(self.writer.as_mut().expect("started"))
    }

    fn channel(&mut self, channel: ::mcap::records::Channel) -> Result<()> {
        let shown = self.imu.shown;
        if self.channels.contains_key(&channel.id) {
            return Ok(()); // repeated in the summary
        }
        let type_name = match channel.schema_id {
            0 => "(no schema)".to_string(),
            id => self.schemas.get(&id).cloned().ok_or_else(|| {
                Error::file(shown, format!("channel {} ({}) names schema {id}, not defined before it", channel.id, channel.topic))
            })?,
        };
        let encoding = match channel.message_encoding.as_str() {
            "ros1" => Some(Encoding::Ros1),
            "cdr" => Some(Encoding::Cdr),
            _ => None,
        };
        let is_imu = self.imu.check_topic(&channel.topic, &type_name, encoding)?;
        let (id, schema, encoding_name) = (channel.id, channel.schema_id, channel.message_encoding.clone());
        if self.taken.contains(&id) {
            return Err(Error::file(shown, format!("channel {id} ({}) comes after that id was given to the added topic", channel.topic)));
        }
        let w = self.writer("")?;
        let written = w.add_channel_with_id(id, schema, &channel.topic, &encoding_name, &channel.metadata);
        written.map_err(|e| self.mcap_error(e))?;
        let mut added = None;
        if let (true, Some(topic)) = (is_imu, self.imu.added_topic()) {
            let free = (1..=u16::MAX).rev().find(|k| !self.taken.contains(k) && !self.channels.contains_key(k) && *k != id);
            let new = free.ok_or_else(|| Error::file(shown, "no channel id left for the added topic"))?;
            self.taken.insert(new);
            let w = self.writer("")?;
            let written = w.add_channel_with_id(new, schema, &topic, &encoding_name, &channel.metadata);
            written.map_err(|e| self.mcap_error(e))?;
            added = Some(new);
        }
        self.topics.push((channel.topic, type_name));
        self.channels.insert(id, Channel { imu: if is_imu { encoding } else { None }, added });
        Ok(())
    }

    fn message(&mut self, index: u64, header: MessageHeader, data: &[u8]) -> Result<()> {
        if self.observer.cancelled() {
            return Err(Error::Cancelled);
        }
        self.imu.summary.messages += 1;
        let Some(&channel) = self.channels.get(&header.channel_id) else {
            return Err(Error::file(
                self.imu.shown,
                format!("record {index}: message on channel {}, not defined before it", header.channel_id),
            ));
        };
        let writer = self.writer.as_mut().expect("started by the channel");
        let written = match (channel.imu, channel.added) {
            (None, _) => writer.write_to_known_channel(&header, data),
            (Some(encoding), added) => {
                let new = self.imu.rewritten(encoding, data)?.unwrap_or(data);
                match added {
                    None => writer.write_to_known_channel(&header, new),
                    Some(added) => writer
                        .write_to_known_channel(&header, data)
                        .and_then(|()| writer.write_to_known_channel(&MessageHeader { channel_id: added, ..header }, new)),
                }
            }
        };
        written.map_err(|e| self.mcap_error(e))
    }
}

impl Visit for McapRewrite<'_, '_, '_> {
    fn progress(&self) -> String {
        format!("{} messages", self.imu.summary.messages)
    }

    fn record(&mut self, shown: &str, Rec { opcode, body, index, at }: Rec<'_>) -> Result<()> {
        if opcode == op::MESSAGE {
            if let Some((header, data)) = mcap_records::split_message(body) {
                return self.message(index, header, data);
            }
        }
        if matches!(
            opcode,
            op::FOOTER
                | op::MESSAGE_INDEX
                | op::CHUNK_INDEX
                | op::ATTACHMENT_INDEX
                | op::STATISTICS
                | op::METADATA_INDEX
                | op::SUMMARY_OFFSET
                | op::DATA_END
        ) || opcode >= 0x80
        {
            return Ok(());
        }
        let record = ::mcap::parse_record(opcode, body)
            .map_err(|e| Error::file(shown, format!("record {index} (byte {at}): {e} (corrupt MCAP?)")))?;
        match record {
            Record::Header(h) => {
                self.writer(&h.profile)?;
            }
            // Once: the summary repeats them.
            Record::Schema { header, data } if !self.schemas.contains_key(&header.id) => {
                let w = self.writer("")?;
                let written = w.add_schema_with_id(header.id, &header.name, &header.encoding, &data);
                written.map_err(|e| self.mcap_error(e))?;
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(channel) => self.channel(channel)?,
            Record::Attachment { header, data, .. } => {
                let attachment = ::mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                };
                let written = self.writer("")?.attach(&attachment);
                written.map_err(|e| self.mcap_error(e))?;
            }
            Record::Metadata(metadata) => {
                let written = self.writer("")?.write_metadata(&metadata);
                written.map_err(|e| self.mcap_error(e))?;
            }
            _ => {}
        }
        Ok(())
    }
}

/// Rewrites an MCAP file into `out`.
fn rewrite_mcap(input: &Path, len: u64, out: BufWriter<std::fs::File>, imu: &mut Imu, observer: &dyn Observer) -> Result<()> {
    let shown = imu.shown;
    let file = std::fs::File::open(input).map_err(|e| Error::io(shown, e))?;
    let mut state = McapRewrite {
        imu,
        observer,
        out: Some(out),
        writer: None,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        topics: Vec::new(),
        taken: HashSet::new(),
    };
    if let Ending::Cut { records, read, .. } = mcap_records::walk(file, len, shown, observer, &mut state)? {
        return Err(Error::file(
            shown,
            format!("the file ends in the middle of a record (after record {records}, byte {read}: truncated?): not rewritten"),
        ));
    }
    if !state.channels.values().any(|c| c.imu.is_some()) {
        return Err(state.imu.missing(&state.topics));
    }
    let mut writer = state.writer.take().expect("started by the channels");
    writer.finish().map_err(|e| state.mcap_error(e))?;
    writer.into_inner().into_inner().map_err(|e| state.imu.write_error(e.into_error()))?;
    Ok(())
}
