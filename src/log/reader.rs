//! Replay: any wirecal MCAP log, simulated or from a real rig, into the identifier.
//!
//! The nominal models are rebuilt from the asset texts in `/run/metadata`.
//! Stationary windows are found from joint motion on `/joint/encoder` (a real
//! logger may write no markers); the wire readings (`/wire/length`) in each
//! window are averaged into one pose of [`crate::identify::Measurements`]. The `/truth/*`
//! channels, when present, serve only the evaluation.
//!
//! Reading is record by record: a file cut short yields every chunk written
//! whole before the cut; a damaged chunk (its CRC does not match, or a record
//! in it is bad) is skipped with a warning, and reading resumes at the next
//! chunk the summary's chunk index names; nothing in the file can make it panic.
//! A tracker's log is read for its dwells: the chunks the chunk index shows
//! to hold none of the metadata, markers, truth or readings are not read.

use super::writer::Sink;
use crate::error::{Error, Result};
use crate::log::{
    FORMAT_VERSION, Message, PoseMarker, RunMetadata, TrackerPoints, TrueParameters, topic,
};
use crate::model::Model;
use crate::model::poses::Pose;
use crate::model::robot::MAX_JOINTS;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::DVector;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One joint-encoder sample with the wire readings at the same time.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSample {
    /// Log time, ns.
    pub t_ns: u64,
    /// Joint encoder angles, rad.
    pub q: Pose,
    /// Wire readings, m.
    pub readings: Vec<f64>,
}

/// A tracker rig's reading at one pose, as its log holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct PointReading {
    /// Log time, ns.
    pub t_ns: u64,
    /// Index of the pose in the run (from 0).
    pub pose: usize,
    /// Joint encoder angles at the reading, rad.
    pub q: Pose,
    /// x y z per reflector in the tracker frame, m, reflector after reflector.
    pub readings: Vec<f64>,
}

/// What was read from a log.
#[derive(Debug, Clone)]
pub struct Log {
    /// The run metadata.
    pub metadata: RunMetadata,
    /// The nominal model rebuilt from it.
    pub model: Model,
    /// Joint and wire samples, in time order.
    pub samples: Vec<LogSample>,
    /// Pose markers, if the logger wrote any.
    pub markers: Vec<PoseMarker>,
    /// A tracker rig's readings (`/tracker/points`), in time order; empty for wires.
    pub points: Vec<PointReading>,
    /// The true parameter vector, if the log has truth.
    pub truth: Option<DVector<f64>>,
    /// Messages read per topic (a tracker's log: its 100 Hz joint and scene
    /// streams only where they share a chunk with a dwell's reading).
    pub messages: BTreeMap<String, usize>,
    /// Whether the data section was read to its end record.
    pub complete: bool,
    /// What was skipped, and why.
    pub warnings: Vec<String>,
    /// The stretches of the file that could not be read.
    pub lost: Vec<Lost>,
    /// The file it was read from, for messages.
    pub file: PathBuf,
}

#[derive(Default)]
struct ReadState {
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u16, String>,
    metadata: Option<RunMetadata>,
    encoder: BTreeMap<u64, Pose>,
    lengths: BTreeMap<u64, Vec<Option<f64>>>,
    markers: Vec<PoseMarker>,
    points: BTreeMap<u64, TrackerPoints>,
    truth: Option<TrueParameters>,
    messages: BTreeMap<String, usize>,
    last_time: BTreeMap<u16, u64>,
    last_sequence: BTreeMap<u16, u32>,
    missing: BTreeMap<String, u64>,
    out_of_order: BTreeMap<String, usize>,
    duplicates: BTreeMap<String, usize>,
    bad: BTreeMap<String, (usize, String)>,
    complete: bool,
    /// Latest log time of a message read, ns.
    latest: u64,
    /// Records of opcodes MCAP does not define, by opcode.
    unknown: BTreeMap<u8, usize>,
}

/// The schema each topic replay reads must have.
const EXPECTED: &[(&str, &str)] = &[
    (topic::METADATA, "wirecal.RunMetadata"),
    (topic::JOINT_ENCODER, "wirecal.JointState"),
    (topic::WIRE_LENGTH, "wirecal.WireLength"),
    (topic::POSE_MARKER, "wirecal.PoseMarker"),
    (topic::TRUTH_PARAMS, "wirecal.TrueParameters"),
    (topic::TRACKER_POINTS, "wirecal.TrackerPoints"),
];

impl ReadState {
    fn record(&mut self, file: &Path, rec: Record) -> Result<()> {
        // The summary repeats schemas and channels; the data section has been read.
        if self.complete {
            return Ok(());
        }
        match rec {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name.clone());
            }
            Record::Channel(c) => {
                let schema = self.schemas.get(&c.schema_id).cloned();
                self.channel(file, c.id, &c.topic, schema.as_deref(), &c.message_encoding)?;
            }
            Record::Message { header, data } => {
                let Some(topic) = self.channels.get(&header.channel_id).cloned() else {
                    self.bad
                        .entry(format!("channel id {}", header.channel_id))
                        .or_insert((0, "no channel record precedes it".into()))
                        .0 += 1;
                    return Ok(());
                };
                *self.messages.entry(topic.clone()).or_insert(0) += 1;
                // Writers number each channel's messages 1, 2, …; a jump means
                // records vanished (e.g. a damaged chunk the reader skipped).
                let seq = self.last_sequence.entry(header.channel_id).or_insert(0);
                if *seq != 0 && header.sequence > *seq + 1 {
                    *self.missing.entry(topic.clone()).or_insert(0) +=
                        u64::from(header.sequence - *seq - 1);
                }
                *seq = header.sequence;
                let t = header.log_time;
                self.latest = self.latest.max(t);
                let last = self.last_time.entry(header.channel_id).or_insert(0);
                if t < *last {
                    *self.out_of_order.entry(topic.clone()).or_insert(0) += 1;
                } else {
                    *last = t;
                }
                self.message(&topic, t, &data);
            }
            Record::DataEnd(_) => self.complete = true,
            Record::Unknown { opcode, .. } => *self.unknown.entry(opcode).or_insert(0) += 1,
            _ => {}
        }
        Ok(())
    }

    /// Takes a channel, checking the schema of the topics replay reads.
    fn channel(
        &mut self,
        file: &Path,
        id: u16,
        topic: &str,
        schema: Option<&str>,
        encoding: &str,
    ) -> Result<()> {
        if let Some((_, want)) = EXPECTED.iter().find(|(t, _)| *t == topic)
            && (schema != Some(want) || encoding != "json")
        {
            return Err(Error::log(
                file,
                format!("channel {topic}"),
                format!(
                    "expected schema `{want}` with json messages, found schema `{}` with `{encoding}` messages",
                    schema.unwrap_or("<none>"),
                ),
            ));
        }
        self.channels.insert(id, topic.to_string());
        Ok(())
    }

    /// Takes the summary's channels this reading has not met: their records
    /// may have been in a chunk that was skipped.
    fn adopt_channels(&mut self, summary: &mcap::Summary, file: &Path) -> Result<()> {
        let mut ids: Vec<&u16> = summary.channels.keys().collect();
        ids.sort();
        for id in ids {
            let c = &summary.channels[id];
            if !self.channels.contains_key(id) {
                let schema = c.schema.as_ref().map(|s| s.name.as_str());
                self.channel(file, *id, &c.topic, schema, &c.message_encoding)?;
            }
        }
        Ok(())
    }

    fn bad_message(&mut self, topic: &str, t: u64, why: String) {
        self.bad
            .entry(topic.to_string())
            .or_insert((0, format!("first at {:.3} s: {why}", t as f64 * 1e-9)))
            .0 += 1;
    }

    /// Decodes a message of a topic replay reads, and takes it.
    fn message(&mut self, topic: &str, t: u64, data: &[u8]) {
        fn take<'de, T: serde::Deserialize<'de>>(
            st: &mut ReadState,
            topic: &str,
            t: u64,
            data: &'de [u8],
            to: impl for<'m> FnOnce(&'m T) -> Message<'m>,
        ) {
            match serde_json::from_slice::<T>(data) {
                Ok(m) => st.accept(topic, t, &to(&m)),
                Err(e) => st.bad_message(topic, t, e.to_string()),
            }
        }
        match topic {
            topic::METADATA => take(self, topic, t, data, |m| Message::Metadata(m)),
            topic::JOINT_ENCODER => take(self, topic, t, data, |m| Message::JointState(m)),
            topic::WIRE_LENGTH => take(self, topic, t, data, |m| Message::WireLength(m)),
            topic::POSE_MARKER => take(self, topic, t, data, |m| Message::PoseMarker(m)),
            topic::TRUTH_PARAMS => take(self, topic, t, data, |m| Message::TrueParameters(m)),
            topic::TRACKER_POINTS => take(self, topic, t, data, |m| Message::TrackerPoints(m)),
            _ => {}
        }
    }

    /// Takes a typed message of a topic replay reads: read from a file, or
    /// handed over by a [`Recorder`](super::Recorder) writing into a [`MemoryLog`].
    fn accept(&mut self, topic: &str, t: u64, msg: &Message) {
        match msg {
            Message::Metadata(m) if self.metadata.is_none() => self.metadata = Some((*m).clone()),
            Message::Metadata(_) => self.bad_message(topic, t, "a second metadata message".into()),
            Message::JointState(j) if topic == topic::JOINT_ENCODER => {
                // Their count is checked against the robot's joints once
                // the metadata has named it (`samples`).
                match <Pose>::try_from(j.position_rad.as_slice()) {
                    Ok(q) if q.iter().all(|v| v.is_finite()) => {
                        if self.encoder.insert(t, q).is_some() {
                            *self.duplicates.entry(topic.into()).or_insert(0) += 1;
                        }
                    }
                    Ok(_) => self.bad_message(topic, t, "a joint angle is not finite".into()),
                    Err(_) => self.bad_message(
                        topic,
                        t,
                        format!(
                            "expected 1 to {MAX_JOINTS} joint angles, found {}",
                            j.position_rad.len()
                        ),
                    ),
                }
            }
            Message::WireLength(w) => {
                let repeated = self.lengths.insert(t, w.length_m.clone()).is_some();
                if repeated {
                    *self.duplicates.entry(topic.into()).or_insert(0) += 1;
                }
            }
            Message::PoseMarker(m) => self.markers.push((*m).clone()),
            Message::TrackerPoints(p) => {
                let repeated = self.points.insert(t, (*p).clone()).is_some();
                if repeated {
                    *self.duplicates.entry(topic.into()).or_insert(0) += 1;
                }
            }
            Message::TrueParameters(p) => self.truth = Some((*p).clone()),
            _ => {}
        }
    }
}

/// The topics replay reads; a [`MemoryLog`] keeps only these.
const READ: [&str; 6] = [
    topic::METADATA,
    topic::JOINT_ENCODER,
    topic::WIRE_LENGTH,
    topic::POSE_MARKER,
    topic::TRUTH_PARAMS,
    topic::TRACKER_POINTS,
];

/// A log kept in memory: a [`Sink`] that takes the messages replay reads as
/// a [`Recorder`](super::Recorder) hands them over and, when finished, gives
/// the [`Log`] that [`read_log`] would give for the MCAP file the same
/// recorder writes (the JSON encoding round-trips), without encoding it.
/// Sweeps identify every trial from one, exactly as a recorded run is.
/// Its [`Log::messages`] counts only the topics it keeps.
pub(crate) struct MemoryLog {
    reading: ReadState,
    last_time: BTreeMap<&'static str, u64>,
    file: std::path::PathBuf,
}

impl MemoryLog {
    /// An empty log; `file` names it in messages.
    pub(crate) fn new(file: &Path) -> MemoryLog {
        MemoryLog {
            reading: ReadState::default(),
            last_time: BTreeMap::new(),
            file: file.to_path_buf(),
        }
    }
}

impl Sink for MemoryLog {
    type Output = Log;

    fn wants(&self, topic: &str) -> bool {
        READ.contains(&topic)
    }

    fn write(&mut self, topic: &'static str, log_time: u64, msg: &Message) -> Result<()> {
        let st = &mut self.reading;
        st.channels
            .insert(st.channels.len() as u16, topic.to_string());
        *st.messages.entry(topic.to_string()).or_insert(0) += 1;
        let last = self.last_time.entry(topic).or_insert(0);
        if log_time < *last {
            *st.out_of_order.entry(topic.to_string()).or_insert(0) += 1;
        } else {
            *last = log_time;
        }
        st.accept(topic, log_time, msg);
        Ok(())
    }

    fn end_chunk(&mut self) -> Result<()> {
        Ok(())
    }

    fn finish(mut self) -> Result<Log> {
        self.reading.complete = true;
        finish(self.reading, &self.file, Vec::new(), Vec::new(), false)
    }
}

/// A stretch of a log that could not be read: a damaged chunk skipped, or
/// everything after a cut or after damage the reader could not get past.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lost {
    /// First byte not read.
    pub from_byte: u64,
    /// Byte where reading resumed, or the file's length when it did not.
    pub to_byte: u64,
    /// Log time the lost messages start at, s: the damaged chunk's first
    /// message by the summary's chunk index, or the last message read
    /// before a cut.
    pub start_s: f64,
    /// Log time of the last lost message, s, when the chunk index says
    /// (`None`: the lost part runs to the end of the recording).
    pub end_s: Option<f64>,
    /// What happened there, as in the warning.
    pub why: String,
}

/// The summary's chunk index, when it can be trusted to resume after damage:
/// the footer's CRC vouches for the summary section, and its entries lie in
/// order, without overlap, inside the data section.
struct ChunkMap {
    summary: mcap::Summary,
    /// The chunk index, by start offset.
    chunks: Vec<mcap::records::ChunkIndex>,
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(
        bytes.get(at..at.checked_add(8)?)?.try_into().ok()?,
    ))
}

impl ChunkMap {
    fn of(bytes: &[u8]) -> Option<ChunkMap> {
        // Footer: opcode, length (20), summary start, summary offset start, CRC; then the magic.
        const FOOTER: usize = 1 + 8 + 20;
        let n = bytes.len();
        let magic = mcap::MAGIC.len();
        if n < 2 * magic + FOOTER || bytes[n - magic..] != mcap::MAGIC[..] {
            return None;
        }
        let f = n - magic - FOOTER;
        if bytes[f] != mcap::records::op::FOOTER || u64_at(bytes, f + 1)? != 20 {
            return None;
        }
        let summary_start = usize::try_from(u64_at(bytes, f + 9)?).ok()?;
        let crc = u32::from_le_bytes(bytes[f + 25..f + 29].try_into().ok()?);
        if summary_start < magic || summary_start > f {
            return None;
        }
        // The CRC covers the summary section and the footer up to the CRC itself.
        if crc != 0 && crc32fast::hash(&bytes[summary_start..f + 25]) != crc {
            return None;
        }
        // The summary holds no chunk, and its records end where the footer
        // starts (mcap 0.26's summary reader overflows on a chunk in it).
        let mut at = summary_start;
        while at < f {
            let len = usize::try_from(u64_at(bytes, at + 1)?).ok()?;
            if bytes[at] == mcap::records::op::CHUNK || f - at < 9 || len > f - at - 9 {
                return None;
            }
            at += 9 + len;
        }
        let summary = mcap::Summary::read(bytes).ok()??;
        let mut chunks = summary.chunk_indexes.clone();
        chunks.sort_by_key(|c| c.chunk_start_offset);
        let mut end = magic;
        for c in &chunks {
            let start = usize::try_from(c.chunk_start_offset).ok()?;
            let len = usize::try_from(c.chunk_length).ok()?;
            let stop = start.checked_add(len)?;
            if start < end || stop > summary_start || len < 9 {
                return None;
            }
            end = stop;
        }
        (!chunks.is_empty()).then_some(ChunkMap { summary, chunks })
    }
}

/// How one reading pass over a part of the file ended.
enum Stop {
    /// It reached the part's end, or the log's end magic at byte `at`.
    End { at: usize },
    /// The bytes ran out inside the record that starts at `record`.
    Short { record: usize },
    /// A record could not be read; the reader had got to byte `at`.
    Bad { at: usize, why: String },
}

/// The record at `at`, named for a message: "a chunk record (opcode 0x06)".
fn record_name(bytes: &[u8], at: usize) -> String {
    use mcap::records::op;
    let Some(&opcode) = bytes.get(at) else {
        return "a record".into();
    };
    let name = match opcode {
        op::HEADER => "the header record",
        op::FOOTER => "the footer record",
        op::SCHEMA => "a schema record",
        op::CHANNEL => "a channel record",
        op::MESSAGE => "a message record",
        op::CHUNK => "a chunk record",
        op::MESSAGE_INDEX => "a message index record",
        op::CHUNK_INDEX => "a chunk index record",
        op::DATA_END => "the data end record",
        op::STATISTICS => "the statistics record",
        op::SUMMARY_OFFSET => "a summary offset record",
        _ => "a record",
    };
    format!("{name} (opcode {opcode:#04x})")
}

/// Reads `bytes[part]` record by record into `st`.
fn pass(bytes: &[u8], part: Range<usize>, st: &mut impl Records, file: &Path) -> Result<Stop> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(part.start > 0)
            .with_skip_end_magic(part.end < bytes.len())
            .with_prevalidate_chunk_crcs(true)
            .with_validate_summary_section_crc(true)
            // Bounds what a damaged length field can make the reader allocate,
            // while leaving room for zstd's ratio on JSON.
            .with_record_length_limit(bytes.len().saturating_mul(100).clamp(1 << 24, 1 << 32)),
    );
    let mut pos = part.start;
    // Every record the reader yields outside a chunk ends where the next
    // starts; a chunk is read whole before its records are yielded.
    let mut record = part.start;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let k = need.min(part.end - pos);
                reader.insert(k).copy_from_slice(&bytes[pos..pos + k]);
                reader.notify_read(k);
                // Zero bytes tell the reader the part has ended: cleanly at a
                // record's end, or inside one (`UnexpectedEof`).
                pos += k;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                record = pos;
                match mcap::parse_record(opcode, data) {
                    Ok(rec) => st.take_record(file, rec)?,
                    Err(e) => {
                        return Ok(Stop::Bad {
                            at: pos,
                            why: format!(
                                "bad record (opcode {opcode:#04x}) ending at byte {pos}: {e}"
                            ),
                        });
                    }
                }
            }
            Err(mcap::McapError::BadChunkCrc { saved, calculated }) => {
                return Ok(Stop::Bad {
                    at: pos,
                    why: format!(
                        "CRC mismatch: the chunk's CRC is {saved:#010x}, its contents give {calculated:#010x}"
                    ),
                });
            }
            Err(mcap::McapError::UnexpectedEof) => return Ok(Stop::Short { record }),
            Err(e) => {
                return Ok(Stop::Bad {
                    at: pos,
                    why: format!("bad record at byte {record}: {e}"),
                });
            }
        }
    }
    Ok(Stop::End { at: pos })
}

/// The first record of an uncompressed chunk in `bytes[part]` longer than
/// the rest of the chunk, and its damage said: mcap 0.26's reader overflows a
/// subtraction on one (a panic with overflow checks, garbage without).
/// File-level records are walked by their lengths; where a length does not
/// fit, the walk stops and the reader names the damage itself.
fn overlong_in_chunk(bytes: &[u8], part: Range<usize>) -> Option<(usize, String)> {
    let mut at = if part.start == 0 {
        mcap::MAGIC.len()
    } else {
        part.start
    };
    while at < part.end && part.end - at >= 9 {
        let len = usize::try_from(u64_at(bytes, at + 1)?).ok()?;
        if bytes[at] == mcap::records::op::CHUNK {
            // Times and size (24), CRC (4), compression (4 + its length), records' size (8).
            let c = at + 9 + 28;
            let name_len = u32::from_le_bytes(bytes.get(c..c + 4)?.try_into().ok()?) as usize;
            let size_at = c.checked_add(4)?.checked_add(name_len)?;
            let size = usize::try_from(u64_at(bytes, size_at)?).ok()?;
            let records = size_at + 8;
            let stop = records.checked_add(size)?;
            let mut r = records;
            // The reader streams an uncompressed chunk's records by their own lengths.
            while name_len == 0 && r < stop {
                // Where the file ends first, the reader names the cut.
                let Some(inner) = u64_at(bytes, r + 1) else {
                    break;
                };
                if stop - r < 9 || inner > (stop - r - 9) as u64 {
                    return Some((
                        r,
                        format!(
                            "bad record at byte {r}: it runs past the end of the uncompressed chunk holding it (byte {stop})"
                        ),
                    ));
                }
                r += 9 + inner as usize;
            }
        }
        at = at.checked_add(9)?.checked_add(len)?;
    }
    None
}

/// `e` with the warnings gathered before it: why reading failed is often
/// what was skipped on the way.
fn with_warnings(e: Error, warnings: &[String]) -> Error {
    if warnings.is_empty() {
        e
    } else {
        e.with_hint(&format!("while reading: {}", warnings.join("; ")))
    }
}

/// Reads a log from its bytes; `file` names it in errors and warnings.
///
/// A damaged chunk (its CRC, or a record in it, says so) is skipped and
/// reading resumes at the next chunk the summary's chunk index names, when
/// the summary is intact; without one (a file cut short has none) reading
/// stops at the damage. Each skipped stretch is a warning and a [`Lost`].
pub fn read_log(bytes: &[u8], file: &Path) -> Result<Log> {
    let mut st = ReadState::default();
    let read = read_records(bytes, file, &mut st)?;
    // The streams in the chunks passed over have gaps by design.
    if read.skipped {
        st.missing
            .retain(|t, _| TRACKER_READS.contains(&t.as_str()));
    }
    // A ROS 2 bag holds no run metadata: say what to do with it.
    if st.metadata.is_none() && super::ros2::is_bag(bytes) {
        return Err(Error::log(
            file,
            topic::METADATA,
            "this is a ROS 2 bag, not a wirecal log: import it first with the robot and rig it was recorded on (`wirecal import`, docs/ros2.md)",
        ));
    }
    finish(st, file, read.warnings, read.lost, read.damaged)
}

/// What reading an MCAP file record by record hands the records to: a
/// wirecal log's state, or a ROS 2 bag's ([`super::ros2`]).
pub(crate) trait Records {
    /// Takes one record.
    fn take_record(&mut self, file: &Path, rec: Record) -> Result<()>;
    /// Takes the summary's channels this reading has not met: their records
    /// may have been in a chunk that was skipped.
    fn take_summary_channels(&mut self, summary: &mcap::Summary, file: &Path) -> Result<()>;
    /// Whether the data end record has been read.
    fn complete(&self) -> bool;
    /// Latest log time of a message read, ns.
    fn latest(&self) -> u64;
    /// Messages read on `topic`.
    fn read_on(&self, topic: &str) -> usize;
    /// The channels of `summary` a chunk must hold one of to be worth
    /// reading, when the others hold nothing this reading uses (`None`: every
    /// chunk is read).
    fn needed_channels(&self, _summary: &mcap::Summary) -> Option<BTreeSet<u16>> {
        None
    }
}

impl Records for ReadState {
    fn take_record(&mut self, file: &Path, rec: Record) -> Result<()> {
        self.record(file, rec)
    }
    fn take_summary_channels(&mut self, summary: &mcap::Summary, file: &Path) -> Result<()> {
        self.adopt_channels(summary, file)
    }
    fn complete(&self) -> bool {
        self.complete
    }
    fn latest(&self) -> u64 {
        self.latest
    }
    fn read_on(&self, topic: &str) -> usize {
        self.messages.get(topic).copied().unwrap_or(0)
    }
    /// A tracker's log (points, no wire readings) is read for its dwells
    /// only: the chunks of 100 Hz joint and scene streams alone are skipped
    /// (the recorder ends a chunk before each dwell's last sample, reading
    /// and markers), which is most of the file.
    fn needed_channels(&self, summary: &mcap::Summary) -> Option<BTreeSet<u16>> {
        let id = |t: &str| {
            summary
                .channels
                .iter()
                .find(|(_, c)| c.topic == t)
                .map(|(id, _)| *id)
        };
        if id(topic::TRACKER_POINTS).is_none() || id(topic::WIRE_LENGTH).is_some() {
            return None;
        }
        Some(TRACKER_READS.into_iter().filter_map(id).collect())
    }
}

/// The topics a tracker's log is read for ([`Records::needed_channels`]).
const TRACKER_READS: [&str; 4] = [
    topic::METADATA,
    topic::POSE_MARKER,
    topic::TRUTH_PARAMS,
    topic::TRACKER_POINTS,
];

/// What [`read_records`] met on the way besides the records.
pub(crate) struct Reading {
    /// What was skipped, and why.
    pub(crate) warnings: Vec<String>,
    /// The stretches that could not be read.
    pub(crate) lost: Vec<Lost>,
    /// Whether damage was found (rather than a clean end or a cut).
    pub(crate) damaged: bool,
    /// Whether chunks holding no channel needed were passed over.
    pub(crate) skipped: bool,
}

/// Reads an MCAP file's records into `st`, as [`read_log`] describes:
/// damaged chunks skipped, a cut file read to the cut.
pub(crate) fn read_records(bytes: &[u8], file: &Path, st: &mut impl Records) -> Result<Reading> {
    check_magic(bytes, file)?;
    let map = ChunkMap::of(bytes);
    // The parts read one after another: with a chunk index, the records
    // before the first chunk, then each chunk with the records after it
    // (its message indexes; after the last, the data end and the summary).
    let mut bounds = vec![0];
    if let Some(m) = &map {
        bounds.extend(m.chunks.iter().map(|c| c.chunk_start_offset as usize));
    }
    bounds.push(bytes.len());
    bounds.dedup();
    let needed = map.as_ref().and_then(|m| st.needed_channels(&m.summary));
    let mut skipped = false;
    let mut warnings = Vec::new();
    let mut lost = Vec::new();
    let mut damaged = false;
    for part in bounds.windows(2) {
        let (from, to) = (part[0], part[1]);
        let last = to == bytes.len();
        // A part that should open with an indexed chunk and does not is damaged
        // (a flipped opcode would otherwise read as a record to ignore).
        let opens = map.as_ref().and_then(|m| {
            let c = m.chunks.iter().find(|c| c.chunk_start_offset == from as u64)?;
            let len = u64_at(bytes, from + 1);
            (bytes[from] != mcap::records::op::CHUNK || len != Some(c.chunk_length - 9)).then(|| {
                format!(
                    "{} of length {} is where the summary's chunk index puts a chunk record of length {}",
                    record_name(bytes, from),
                    len.map_or("<cut>".into(), |l| l.to_string()),
                    c.chunk_length - 9
                )
            })
        });
        // A chunk that holds none of the channels needed is passed over
        // (the records after the last one, the data end's, are read).
        let unneeded = map.as_ref().zip(needed.as_ref()).and_then(|(m, needed)| {
            let c = m
                .chunks
                .iter()
                .find(|c| c.chunk_start_offset == from as u64)?;
            let holds = &c.message_index_offsets;
            (opens.is_none() && !holds.is_empty() && !holds.keys().any(|k| needed.contains(k)))
                .then(|| (c.chunk_start_offset + c.chunk_length) as usize)
        });
        if unneeded.is_some() {
            skipped = true;
            if !last {
                continue;
            }
        }
        let read_from = unneeded.unwrap_or(from);
        let stop = match opens {
            Some(why) => Stop::Bad { at: from, why },
            None => match overlong_in_chunk(bytes, read_from..to) {
                Some((at, why)) => Stop::Bad { at, why },
                None => {
                    pass(bytes, read_from..to, st, file).map_err(|e| with_warnings(e, &warnings))?
                }
            },
        };
        let (at, why) = match stop {
            Stop::End { at } => {
                // The log ended at its closing magic: anything after it (a
                // second log appended, say) was not read, and the reader says so.
                if last && at < bytes.len() {
                    warnings.push(format!(
                        "the log ends at byte {at}, but the file goes on for {} more bytes, which were not read (a second log appended?)",
                        bytes.len() - at
                    ));
                }
                continue;
            }
            Stop::Short { record } if map.is_none() => {
                // No intact summary: the file was cut (or is still being written).
                let what = if st.complete() {
                    "the summary section is cut short (the data was read whole)".to_string()
                } else if record < mcap::MAGIC.len() {
                    format!("the file ends at byte {} inside the magic", bytes.len())
                } else if record >= bytes.len() {
                    format!(
                        "the file ends at byte {record}, between records, before the data end record: it was cut short, and the rest of the recording may be missing"
                    )
                } else {
                    lost.push(Lost {
                        from_byte: record as u64,
                        to_byte: bytes.len() as u64,
                        start_s: st.latest() as f64 * 1e-9,
                        end_s: None,
                        why: "the file was cut short".into(),
                    });
                    format!(
                        "the file ends at byte {} inside {} that starts at byte {record}: it was cut short, and the rest of the recording is missing",
                        bytes.len(),
                        record_name(bytes, record)
                    )
                };
                warnings.push(what);
                break;
            }
            Stop::Short { record } => (
                record,
                format!(
                    "{} at byte {record} runs past byte {to}, where {}",
                    record_name(bytes, record),
                    if last {
                        "the file ends"
                    } else {
                        "the summary's chunk index puts the next chunk"
                    }
                ),
            ),
            Stop::Bad { at, why } => (at, why),
        };
        damaged = true;
        if st.complete() {
            warnings.push(format!(
                "the summary section is damaged: {why} (the data was read whole)"
            ));
            break;
        }
        let Some(m) = &map else {
            warnings.push(format!(
                "stopped reading: the file is damaged: {why}; with no intact summary to say where the next chunk starts, the records after byte {at} were skipped"
            ));
            lost.push(Lost {
                from_byte: at as u64,
                to_byte: bytes.len() as u64,
                start_s: st.latest() as f64 * 1e-9,
                end_s: None,
                why: format!("damage: {why}"),
            });
            break;
        };
        let n = m.chunks.len();
        let found = m
            .chunks
            .iter()
            .enumerate()
            .find(|(_, c)| c.chunk_start_offset == from as u64);
        let resumed = if last {
            "the records after it (the data end and the summary) were not read".to_string()
        } else {
            format!("reading resumed at the next indexed chunk, byte {to}")
        };
        match found {
            Some((k, c)) if at as u64 <= c.chunk_start_offset + c.chunk_length => {
                let (t0, t1) = (
                    c.message_start_time as f64 * 1e-9,
                    c.message_end_time as f64 * 1e-9,
                );
                warnings.push(format!(
                    "chunk {} of {n} (bytes {from}–{}, log time {t0:.3}–{t1:.3} s) is damaged: {why}; its messages were skipped and {resumed}",
                    k + 1,
                    c.chunk_start_offset + c.chunk_length
                ));
                lost.push(Lost {
                    from_byte: from as u64,
                    to_byte: to as u64,
                    start_s: t0,
                    end_s: Some(t1),
                    why: format!("chunk {} of {n} is damaged: {why}", k + 1),
                });
            }
            // The chunk was read; what follows it (message indexes, which
            // replay does not need) is damaged.
            Some((k, c)) => warnings.push(format!(
                "the records after chunk {} of {n} (bytes {}–{to}) are damaged: {why}; the chunk's messages were read and {resumed}",
                k + 1,
                c.chunk_start_offset + c.chunk_length
            )),
            None => warnings.push(format!(
                "the records before the first chunk (bytes {from}–{to}) are damaged: {why}; {resumed}"
            )),
        }
        // The channels defined in the skipped part are in the summary.
        st.take_summary_channels(&m.summary, file)
            .map_err(|e| with_warnings(e, &warnings))?;
    }
    count_check(map.as_ref(), skipped, needed.as_ref(), st, &mut warnings);
    Ok(Reading {
        warnings,
        lost,
        damaged,
        skipped,
    })
}

/// An MCAP file opens with its magic; anything else is not a log at all,
/// and a file shorter than the magic is a log cut before its first record.
fn check_magic(bytes: &[u8], file: &Path) -> Result<()> {
    if bytes.is_empty() {
        return Err(Error::log(
            file,
            "byte 0",
            "the file is empty: expected an MCAP log",
        ));
    }
    let head = &bytes[..bytes.len().min(mcap::MAGIC.len())];
    if head != &mcap::MAGIC[..head.len()] {
        return Err(Error::log(
            file,
            "byte 0",
            "not an MCAP file: expected the MCAP magic (0x89 \"MCAP0\" CR LF) at the start",
        ));
    }
    Ok(())
}

/// The summary, when it can be trusted, says how many messages were written:
/// a warning for each channel read short (of the channels read, when chunks
/// were passed over).
fn count_check(
    map: Option<&ChunkMap>,
    skipped: bool,
    needed: Option<&BTreeSet<u16>>,
    st: &impl Records,
    warnings: &mut Vec<String>,
) {
    if let Some(m) = map
        && let Some(stats) = &m.summary.stats
    {
        let summary = &m.summary;
        for (id, n) in &stats.channel_message_counts {
            let Some(c) = summary.channels.get(id) else {
                continue;
            };
            if skipped && needed.is_some_and(|k| !k.contains(id)) {
                continue;
            }
            let read = st.read_on(&c.topic) as u64;
            if read != *n {
                warnings.push(format!(
                    "the summary counts {n} messages on {}, but {read} could be read",
                    c.topic
                ));
            }
        }
    }
}

fn finish(
    mut st: ReadState,
    file: &Path,
    mut warnings: Vec<String>,
    lost: Vec<Lost>,
    damaged: bool,
) -> Result<Log> {
    let Some(metadata) = st.metadata.take() else {
        // What stopped the reading is why there is no metadata: say it.
        let why = if warnings.is_empty() {
            String::new()
        } else {
            format!(" ({})", warnings.join("; "))
        };
        return Err(Error::log(
            file,
            topic::METADATA,
            format!(
                "no run metadata could be read: expected a wirecal.RunMetadata message at the start of the log{why}"
            ),
        ));
    };
    let model = checked_model(&st, file, &metadata).map_err(|e| with_warnings(e, &warnings))?;
    damage_warnings(&st, &mut warnings);
    let samples = samples(&st, file, &model, &mut warnings)?;
    let points = tracker_points(&model, st.points, &mut warnings);
    let truth = truth_params(st.truth, &model, &mut warnings);
    // Damage is named where it was found; a missing end without damage is a cut.
    if !st.complete && !damaged {
        warnings.push("the log has no data end record: it was cut short or is still being written; replay uses what was read whole".into());
    }
    Ok(Log {
        metadata,
        model,
        samples,
        markers: st.markers,
        points,
        truth,
        messages: st.messages,
        complete: st.complete,
        warnings,
        lost,
        file: file.to_path_buf(),
    })
}

/// The model the metadata names, once its format version is this reader's
/// and the log has the channels that model's rig reads.
fn checked_model(st: &ReadState, file: &Path, metadata: &RunMetadata) -> Result<Model> {
    if metadata.format_version != FORMAT_VERSION {
        return Err(Error::log(
            file,
            topic::METADATA,
            format!(
                "log format version {} is not supported: expected {FORMAT_VERSION}",
                metadata.format_version
            ),
        ));
    }
    let model = metadata.model(file)?;
    // A tracker rig reads points, whose channel starts with its first reading.
    let needed: &[&str] = if model.rig.tracker.is_some() {
        &[]
    } else {
        &[topic::JOINT_ENCODER, topic::WIRE_LENGTH]
    };
    for &t in needed {
        if !st.channels.values().any(|c| c == t) {
            return Err(Error::log(
                file,
                format!("channel {t}"),
                "the log has no such channel: expected joint encoder samples on /joint/encoder and wire readings on /wire/length",
            ));
        }
    }
    Ok(model)
}

/// What the record loop skipped or put back in order, one warning each.
fn damage_warnings(st: &ReadState, warnings: &mut Vec<String>) {
    for (opcode, n) in &st.unknown {
        warnings.push(format!(
            "skipped {n} records of opcode {opcode:#04x}, which MCAP does not define: damage, or a newer writer's records"
        ));
    }
    for (topic, n) in &st.out_of_order {
        warnings.push(format!(
            "{n} messages on {topic} were out of time order; they were put back in order by log time"
        ));
    }
    for (topic, n) in &st.missing {
        warnings.push(format!(
            "{n} messages on {topic} are missing (gaps in its sequence numbers): part of the log was skipped"
        ));
    }
    for (topic, n) in &st.duplicates {
        warnings.push(format!(
            "{n} messages on {topic} repeated an earlier log time; the later ones were kept"
        ));
    }
    for (topic, (n, why)) in &st.bad {
        warnings.push(format!(
            "skipped {n} unreadable messages on {topic} ({why})"
        ));
    }
}

/// The samples: each joint encoder sample with the wire readings of its log
/// time (a tracker rig's, with none), those that cannot be a reading of this
/// rig skipped with a warning; an error when no sample holds this rig's
/// sensor count.
fn samples(
    st: &ReadState,
    file: &Path,
    model: &Model,
    warnings: &mut Vec<String>,
) -> Result<Vec<LogSample>> {
    let n = model.n_sensors();
    let mut samples = Vec::with_capacity(st.encoder.len());
    let (mut unmatched, mut wrong_len, mut not_finite) = (0, 0, 0);
    let mut wrong_joints = BTreeMap::new();
    let mut lengths_found = BTreeMap::new();
    let plausible = plausible_readings(model);
    let (mut beyond, mut first_beyond) = (0usize, None);
    for (t, q) in &st.encoder {
        if q.len() != model.n_joints() {
            *wrong_joints.entry(q.len()).or_insert(0usize) += 1;
            continue;
        }
        // A tracker rig's log has no wire channel: its samples are the joints'.
        if model.rig.tracker.is_some() {
            samples.push(LogSample {
                t_ns: *t,
                q: *q,
                readings: Vec::new(),
            });
            continue;
        }
        let Some(r) = st.lengths.get(t) else {
            unmatched += 1;
            continue;
        };
        if r.len() != n {
            wrong_len += 1;
            *lengths_found.entry(r.len()).or_insert(0usize) += 1;
            continue;
        }
        let readings: Option<Vec<f64>> = r.iter().map(|v| v.filter(|x| x.is_finite())).collect();
        let out_of_range = readings.as_ref().and_then(|r| {
            r.iter()
                .zip(&plausible)
                .position(|(v, (lo, hi))| !(lo..=hi).contains(&v))
        });
        if let (Some(i), Some(r)) = (out_of_range, &readings) {
            beyond += 1;
            first_beyond.get_or_insert((i, r[i]));
            continue;
        }
        match readings {
            Some(readings) => samples.push(LogSample {
                t_ns: *t,
                q: *q,
                readings,
            }),
            None => not_finite += 1,
        }
    }
    for (len, k) in wrong_joints {
        warnings.push(format!(
            "skipped {k} joint encoder samples of {len} joint angles: expected {} (one per joint of `{}`)",
            model.n_joints(),
            model.robot.name
        ));
    }
    if unmatched > 0 {
        warnings.push(format!(
            "skipped {unmatched} joint encoder samples with no /wire/length message at the same log time"
        ));
    }
    if wrong_len > 0 {
        warnings.push(format!(
            "skipped {wrong_len} samples whose /wire/length message does not have {n} readings (one per sensor)"
        ));
    }
    if not_finite > 0 {
        warnings.push(format!(
            "skipped {not_finite} samples with a NaN or missing wire reading on /wire/length"
        ));
    }
    if let Some((i, v)) = first_beyond {
        let s = &model.rig.sensors[i];
        warnings.push(format!(
            "skipped {beyond} samples with a wire reading no sensor of this rig gives (the first: {} reads {v:.6e} m, a wire of {:.6e} m where its range is {:.3} to {:.3} m): an edited log, or readings in other units",
            s.name,
            v + model.l0[i],
            s.range.0,
            s.range.1
        ));
    }
    // Not one sample of the metadata's rig: the log contradicts itself.
    if samples.is_empty() && wrong_len > 0 && model.rig.tracker.is_none() {
        let found: Vec<String> = lengths_found
            .iter()
            .map(|(len, k)| format!("{k} with {len}"))
            .collect();
        return Err(with_warnings(
            Error::log(
                file,
                topic::WIRE_LENGTH,
                format!(
                    "the metadata names rig `{}` with {n} sensors, but its wire readings hold another count ({} samples: {}): the log's metadata is not the rig it was recorded on",
                    model.rig.name,
                    wrong_len,
                    found.join(", ")
                ),
            ),
            warnings,
        ));
    }
    Ok(samples)
}

/// Each sensor's range of readings this rig can give, m. A reading is a
/// length less the sensor's length at home: past the sensor's whole span
/// beyond either end of its range it was not measured by this rig's sensor
/// (an edited log, a unit slip).
fn plausible_readings(model: &Model) -> Vec<(f64, f64)> {
    model
        .rig
        .sensors
        .iter()
        .zip(&model.l0)
        .map(|(s, l0)| {
            let span = (s.range.1 - s.range.0).max(0.1);
            (s.range.0 - span - l0, s.range.1 + span - l0)
        })
        .collect()
}

/// The truth parameters the log holds, when they are this model's (names and
/// finite values); otherwise none, with a warning.
fn truth_params(
    truth: Option<TrueParameters>,
    model: &Model,
    warnings: &mut Vec<String>,
) -> Option<DVector<f64>> {
    match truth {
        Some(p) if p.names == model.names() && p.values.iter().all(|v| v.is_finite()) => {
            Some(DVector::from_vec(p.values))
        }
        Some(_) => {
            warnings.push(format!(
                "{} does not match the model's {} parameters (names or values): the truth comparison is skipped",
                topic::TRUTH_PARAMS,
                model.n_params()
            ));
            None
        }
        None => None,
    }
}

/// The `/tracker/points` messages that fit `model`'s tracker rig (its
/// reflectors in order, six finite joint angles), in time order; the others
/// are skipped with a warning naming the first at fault.
fn tracker_points(
    model: &Model,
    messages: BTreeMap<u64, TrackerPoints>,
    warnings: &mut Vec<String>,
) -> Vec<PointReading> {
    let names: Vec<&str> = model.rig.gripper.iter().map(|g| g.name.as_str()).collect();
    let (mut out, mut bad) = (Vec::with_capacity(messages.len()), Vec::new());
    for (t_ns, m) in messages {
        let q = <Pose>::try_from(m.q_rad.as_slice())
            .ok()
            .filter(|q| q.len() == model.n_joints() && q.iter().all(|v| v.is_finite()));
        // The reflectors seen, in the rig's order, each once: their slots.
        let slots: Option<Vec<usize>> = m
            .reflectors
            .iter()
            .map(|r| names.iter().position(|n| n == r))
            .collect();
        let in_order = slots
            .as_ref()
            .is_some_and(|s| !s.is_empty() && s.windows(2).all(|w| w[0] < w[1]));
        let why = if model.rig.tracker.is_none() {
            Some(format!("rig `{}` has no tracker", model.rig.name))
        } else if !in_order || m.points_m.len() != m.reflectors.len() {
            Some(format!(
                "reflectors {:?} with {} points: expected some of {names:?} in that order, one point each",
                m.reflectors,
                m.points_m.len()
            ))
        } else if q.is_none() {
            Some(format!("expected {} finite joint angles", model.n_joints()))
        } else if m.points_m.iter().flatten().any(|v| !v.is_finite()) {
            Some("a coordinate is not finite".into())
        } else {
            None
        };
        match (why, q, slots) {
            (None, Some(q), Some(slots)) => {
                // An unseen reflector's coordinates are NaN: the identifier leaves them out.
                let mut readings = vec![f64::NAN; 3 * names.len()];
                for (&k, p) in slots.iter().zip(&m.points_m) {
                    readings[3 * k..3 * k + 3].copy_from_slice(p);
                }
                out.push(PointReading {
                    t_ns,
                    pose: m.pose,
                    q,
                    readings,
                })
            }
            (why, _, _) => bad.push(format!(
                "pose {} at {:.3} s: {}",
                m.pose,
                t_ns as f64 * 1e-9,
                why.unwrap_or_default()
            )),
        }
    }
    if let Some(first) = bad.first() {
        warnings.push(format!(
            "skipped {} readings on {} that do not fit the rig (first: {first})",
            bad.len(),
            topic::TRACKER_POINTS
        ));
    }
    out
}
