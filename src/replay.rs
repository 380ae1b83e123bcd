//! Replay: any wirecal MCAP log, simulated or from a real rig, into the identifier.
//!
//! The nominal models are rebuilt from the asset texts in `/run/metadata`.
//! Stationary windows are found from joint motion on `/joint/encoder` (a real
//! logger may write no markers); the wire readings (`/wire/length`) in each
//! window are averaged into one pose of [`identify::Data`]. The `/truth/*`
//! channels, when present, serve only the evaluation.
//!
//! Reading is record by record: a file cut short yields every chunk written
//! whole before the cut, a chunk whose CRC does not match stops the reading
//! with a warning, and nothing in the file can make it panic.

use crate::calibrate::{self, Method};
use crate::error::{Error, Result};
use crate::identify::Data;
use crate::model::Model;
use crate::pipeline;
use crate::poses::Pose;
use crate::recorder::{
    FORMAT_VERSION, JointState, MarkerEvent, PoseMarker, RunMetadata, TrueParameters, WireLength,
    topic,
};
use crate::report::Report;
use crate::robot::JOINTS;
use crate::scenario::{self, Scenario};
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::DVector;
use serde::Serialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// How stationary windows are told apart from motion.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WindowOptions {
    /// A window's samples stay within this of its first sample on every joint, rad.
    pub joint_tolerance: f64,
    /// Shortest window kept, s.
    pub min_duration: f64,
    /// Fewest samples in a window kept.
    pub min_samples: usize,
}

impl Default for WindowOptions {
    fn default() -> Self {
        // A minimum-jerk move changes some joint by far more than 1e-7 rad
        // between two 100 Hz samples, even in its first and last; a motor
        // encoder at rest repeats its value.
        WindowOptions {
            joint_tolerance: 1e-7,
            min_duration: 0.05,
            min_samples: 3,
        }
    }
}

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
    /// The true parameter vector, if the log has truth.
    pub truth: Option<DVector<f64>>,
    /// Messages read per topic.
    pub messages: BTreeMap<String, usize>,
    /// Whether the data section was read to its end record.
    pub complete: bool,
    /// What was skipped, and why.
    pub warnings: Vec<String>,
}

#[derive(Default)]
struct Reading {
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u16, String>,
    metadata: Option<RunMetadata>,
    encoder: BTreeMap<u64, Pose>,
    lengths: BTreeMap<u64, Vec<Option<f64>>>,
    markers: Vec<PoseMarker>,
    truth: Option<TrueParameters>,
    messages: BTreeMap<String, usize>,
    last_time: BTreeMap<u16, u64>,
    last_sequence: BTreeMap<u16, u32>,
    missing: BTreeMap<String, u64>,
    out_of_order: BTreeMap<String, usize>,
    duplicates: BTreeMap<String, usize>,
    bad: BTreeMap<String, (usize, String)>,
    complete: bool,
}

/// The schema each topic replay reads must have.
const EXPECTED: &[(&str, &str)] = &[
    (topic::METADATA, "wirecal.RunMetadata"),
    (topic::JOINT_ENCODER, "wirecal.JointState"),
    (topic::WIRE_LENGTH, "wirecal.WireLength"),
    (topic::POSE_MARKER, "wirecal.PoseMarker"),
    (topic::TRUTH_PARAMS, "wirecal.TrueParameters"),
];

impl Reading {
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
                if let Some((_, want)) = EXPECTED.iter().find(|(t, _)| *t == c.topic) {
                    let found = self.schemas.get(&c.schema_id).map(String::as_str);
                    if found != Some(want) || c.message_encoding != "json" {
                        return Err(Error::at(
                            file,
                            format!("channel {}", c.topic),
                            format!(
                                "expected schema `{want}` with json messages, found schema `{}` with `{}` messages",
                                found.unwrap_or("<none>"),
                                c.message_encoding
                            ),
                        ));
                    }
                }
                self.channels.insert(c.id, c.topic.clone());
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
                let last = self.last_time.entry(header.channel_id).or_insert(0);
                if t < *last {
                    *self.out_of_order.entry(topic.clone()).or_insert(0) += 1;
                } else {
                    *last = t;
                }
                self.message(&topic, t, &data);
            }
            Record::DataEnd(_) => self.complete = true,
            _ => {}
        }
        Ok(())
    }

    fn bad_message(&mut self, topic: &str, t: u64, why: String) {
        self.bad
            .entry(topic.to_string())
            .or_insert((0, format!("first at {:.3} s: {why}", t as f64 * 1e-9)))
            .0 += 1;
    }

    fn message(&mut self, topic: &str, t: u64, data: &[u8]) {
        match topic {
            topic::METADATA => match serde_json::from_slice::<RunMetadata>(data) {
                Ok(m) if self.metadata.is_none() => self.metadata = Some(m),
                Ok(_) => self.bad_message(topic, t, "a second metadata message".into()),
                Err(e) => self.bad_message(topic, t, e.to_string()),
            },
            topic::JOINT_ENCODER => match serde_json::from_slice::<JointState>(data) {
                Ok(j) => match <Pose>::try_from(j.position_rad.as_slice()) {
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
                            "expected {JOINTS} joint angles, found {}",
                            j.position_rad.len()
                        ),
                    ),
                },
                Err(e) => self.bad_message(topic, t, e.to_string()),
            },
            topic::WIRE_LENGTH => match serde_json::from_slice::<WireLength>(data) {
                Ok(w) => {
                    if self.lengths.insert(t, w.length_m).is_some() {
                        *self.duplicates.entry(topic.into()).or_insert(0) += 1;
                    }
                }
                Err(e) => self.bad_message(topic, t, e.to_string()),
            },
            topic::POSE_MARKER => match serde_json::from_slice::<PoseMarker>(data) {
                Ok(m) => self.markers.push(m),
                Err(e) => self.bad_message(topic, t, e.to_string()),
            },
            topic::TRUTH_PARAMS => match serde_json::from_slice::<TrueParameters>(data) {
                Ok(p) => self.truth = Some(p),
                Err(e) => self.bad_message(topic, t, e.to_string()),
            },
            _ => {}
        }
    }
}

/// Reads a log from its bytes; `file` names it in errors and warnings.
pub fn read_log(bytes: &[u8], file: &Path) -> Result<Log> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_summary_section_crc(true)
            // Bounds what a damaged length field can make the reader allocate,
            // while leaving room for zstd's ratio on JSON.
            .with_record_length_limit(bytes.len().saturating_mul(100).clamp(1 << 24, 1 << 32)),
    );
    let mut st = Reading::default();
    let mut warnings = Vec::new();
    let mut pos = 0usize;
    let mut record_start = 0usize;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let k = need.min(bytes.len() - pos);
                reader.insert(k).copy_from_slice(&bytes[pos..pos + k]);
                reader.notify_read(k);
                pos += k;
                if k == 0 && need > 0 {
                    // The reader asks for bytes the file does not have.
                    let what = if st.complete {
                        "the summary section is cut short (the data was read whole)".to_string()
                    } else {
                        format!(
                            "the file ends at byte {} inside a record that starts near byte {record_start}: the rest of the recording is missing",
                            bytes.len()
                        )
                    };
                    warnings.push(what);
                    break;
                }
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                record_start = pos;
                match mcap::parse_record(opcode, data) {
                    Ok(rec) => st.record(file, rec)?,
                    Err(e) => {
                        warnings.push(format!(
                            "stopped at a bad record (opcode {opcode:#04x}) near byte {pos}: {e}; everything after it was skipped"
                        ));
                        break;
                    }
                }
            }
            Err(e) => {
                let where_ = if st.complete {
                    "in the summary section (the data was read whole)".to_string()
                } else {
                    format!("near byte {pos}; the records after it were skipped")
                };
                warnings.push(format!("stopped reading: {e} {where_}"));
                break;
            }
        }
    }
    // The summary, when it can be read, says how many messages were written.
    if let Ok(Some(summary)) = mcap::Summary::read(bytes)
        && let Some(stats) = &summary.stats
    {
        for (id, n) in &stats.channel_message_counts {
            let Some(c) = summary.channels.get(id) else {
                continue;
            };
            let read = st.messages.get(&c.topic).copied().unwrap_or(0) as u64;
            if read != *n {
                warnings.push(format!(
                    "the summary counts {n} messages on {}, but {read} could be read",
                    c.topic
                ));
            }
        }
    }
    finish(st, file, warnings)
}

fn finish(st: Reading, file: &Path, mut warnings: Vec<String>) -> Result<Log> {
    let metadata = st.metadata.ok_or_else(|| {
        Error::at(
            file,
            topic::METADATA,
            "no run metadata could be read: expected a wirecal.RunMetadata message at the start of the log",
        )
    })?;
    if metadata.format_version != FORMAT_VERSION {
        return Err(Error::at(
            file,
            topic::METADATA,
            format!(
                "log format version {} is not supported: expected {FORMAT_VERSION}",
                metadata.format_version
            ),
        ));
    }
    let model = metadata.model(file)?;
    for t in [topic::JOINT_ENCODER, topic::WIRE_LENGTH] {
        if !st.channels.values().any(|c| c == t) {
            return Err(Error::at(
                file,
                format!("channel {t}"),
                "the log has no such channel: expected joint encoder samples on /joint/encoder and wire readings on /wire/length",
            ));
        }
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
    let n = model.n_sensors();
    let mut samples = Vec::with_capacity(st.encoder.len());
    let (mut unmatched, mut wrong_len, mut not_finite) = (0, 0, 0);
    for (t, q) in &st.encoder {
        let Some(r) = st.lengths.get(t) else {
            unmatched += 1;
            continue;
        };
        if r.len() != n {
            wrong_len += 1;
            continue;
        }
        let readings: Option<Vec<f64>> = r.iter().map(|v| v.filter(|x| x.is_finite())).collect();
        match readings {
            Some(readings) => samples.push(LogSample {
                t_ns: *t,
                q: *q,
                readings,
            }),
            None => not_finite += 1,
        }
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
    let truth = match st.truth {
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
    };
    if !st.complete {
        warnings.push("the log has no data end record: it was cut short or is still being written; replay uses what was read whole".into());
    }
    Ok(Log {
        metadata,
        model,
        samples,
        markers: st.markers,
        truth,
        messages: st.messages,
        complete: st.complete,
        warnings,
    })
}

/// The stationary windows of `samples`: maximal runs whose joint angles stay
/// within `opts.joint_tolerance` of the run's first sample, long enough to keep.
pub fn stationary_windows(samples: &[LogSample], opts: &WindowOptions) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    let keep = |r: Range<usize>, out: &mut Vec<Range<usize>>| {
        if r.len() >= opts.min_samples.max(1) {
            let dt = (samples[r.end - 1].t_ns - samples[r.start].t_ns) as f64 * 1e-9;
            if dt >= opts.min_duration {
                out.push(r);
            }
        }
    };
    for i in 1..=samples.len() {
        let moved = i == samples.len()
            || (0..JOINTS)
                .any(|j| (samples[i].q[j] - samples[start].q[j]).abs() > opts.joint_tolerance);
        if moved {
            keep(start..i, &mut out);
            start = i;
        }
    }
    out
}

/// Mean about the last value: a run of equal values averages to that value, to the bit.
fn mean(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let Some(anchor) = values.clone().last() else {
        return f64::NAN;
    };
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + (v - anchor), n + 1));
    anchor + sum / n as f64
}

/// One stationary window and what it gave.
#[derive(Debug, Clone, Serialize)]
pub struct Window {
    /// First sample's time, s.
    pub start_s: f64,
    /// Last sample's time, s.
    pub end_s: f64,
    /// Samples averaged (the window's inner samples, its two edge samples left out).
    pub samples: usize,
}

/// A log turned into identification data.
#[derive(Debug, Clone)]
pub struct Replay {
    /// What was read.
    pub log: Log,
    /// The windows used, one per pose.
    pub windows: Vec<Window>,
    /// Mean joint angles of each window, rad.
    pub poses: Vec<Pose>,
    /// Mean readings of each window, pose-major, m.
    pub readings: Vec<f64>,
    /// The log's warnings followed by the windowing's.
    pub warnings: Vec<String>,
}

impl Replay {
    /// The identification data.
    pub fn data(&self) -> Data<'_> {
        Data {
            poses: &self.poses,
            readings: &self.readings,
        }
    }
}

/// Finds the stationary windows of `log` and averages each into a pose: the
/// mean joint angles and readings of the window's samples, its first and last
/// left out.
///
/// Markers, where a logger wrote them, are used only to leave out the dwells
/// it marked as not measurable (e.g. a wire touching a link).
pub fn windows(log: Log, opts: &WindowOptions) -> Replay {
    let mut warnings = log.warnings.clone();
    let mut excluded: Vec<(f64, f64, usize, String)> = Vec::new();
    for m in &log.markers {
        if m.event == MarkerEvent::DwellEnd && m.measured == Some(false) {
            let start = log
                .markers
                .iter()
                .find(|s| s.event == MarkerEvent::DwellStart && s.pose == m.pose)
                .map_or(m.t_s, |s| s.t_s);
            excluded.push((start, m.t_s, m.pose, m.reasons.join("; ")));
        }
    }
    let (mut out_w, mut poses, mut readings) = (Vec::new(), Vec::new(), Vec::new());
    for r in stationary_windows(&log.samples, opts) {
        let w = &log.samples[r.clone()];
        let (t0, t1) = (w[0].t_ns as f64 * 1e-9, w[w.len() - 1].t_ns as f64 * 1e-9);
        // A marker's time and a sample's may differ by rounding to the ns.
        if let Some((_, _, pose, why)) = excluded
            .iter()
            .find(|(a, b, _, _)| *a <= t1 + 1e-9 && *b >= t0 - 1e-9)
        {
            warnings.push(format!(
                "skipped the window {t0:.3}–{t1:.3} s: the logger marked pose {pose} as not measured ({why})"
            ));
            continue;
        }
        // The edge samples may straddle the arrival and the departure; the
        // inner ones are the dwell itself (a kept window has three or more).
        let w = if w.len() >= 3 { &w[1..w.len() - 1] } else { w };
        poses.push(std::array::from_fn(|j| mean(w.iter().map(|s| s.q[j]))));
        for i in 0..log.model.n_sensors() {
            readings.push(mean(w.iter().map(|s| s.readings[i])));
        }
        out_w.push(Window {
            start_s: t0,
            end_s: t1,
            samples: w.len(),
        });
    }
    let ends = log
        .markers
        .iter()
        .filter(|m| m.event == MarkerEvent::DwellEnd && m.measured == Some(true))
        .count();
    if !log.markers.is_empty() && ends != out_w.len() {
        warnings.push(format!(
            "found {} stationary windows from joint motion, but the logger marked {ends} measured dwells",
            out_w.len()
        ));
    }
    Replay {
        log,
        windows: out_w,
        poses,
        readings,
        warnings,
    }
}

/// Reads `path` and turns it into identification data.
pub fn replay_file(path: &Path, opts: &WindowOptions) -> Result<Replay> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(windows(read_log(&bytes, path)?, opts))
}

/// What replay adds to the run's report: how the log was turned into poses.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayInfo {
    /// The log file.
    pub log: String,
    /// Bench or import.
    pub origin: crate::recorder::Origin,
    /// Joint and wire samples read.
    pub samples: usize,
    /// Messages read per topic.
    pub messages: BTreeMap<String, usize>,
    /// Window settings.
    pub window_options: WindowOptions,
    /// The windows used, one per pose.
    pub windows: Vec<Window>,
    /// What was skipped, and why.
    pub warnings: Vec<String>,
}

/// The scenario a log was recorded from, or the defaults when it has none (an import).
pub fn scenario_of(log: &Log, file: &Path) -> Result<Scenario> {
    let path = PathBuf::from(format!("{}#scenario", file.display()));
    let text = if log.metadata.scenario.trim().is_empty() {
        "name = \"replay\"\n"
    } else {
        &log.metadata.scenario
    };
    Ok(scenario::load_text(&path, text)?.scenario)
}

/// Identifies from a replay exactly as a run does from its visits (the
/// scenario's splits and priority, the logged truth for the pose errors),
/// with the estimators `methods`.
pub fn calibrate_replay(
    replay: &Replay,
    scenario: &Scenario,
    methods: &[Method],
) -> Result<Report> {
    let model = &replay.log.model;
    if replay.poses.is_empty() {
        return Err(Error::msg(
            "no stationary window was found in the joint motion: expected dwells where the joint encoders hold still",
        ));
    }
    let mut plan = pipeline::plan(scenario, model, replay.poses.len());
    plan.methods = methods.to_vec();
    let splits = calibrate::calibrate(
        model,
        &replay.poses,
        &replay.readings,
        &plan,
        replay.log.truth.as_ref(),
    )?;
    Ok(Report::new(model, "log", replay.poses.len(), splits))
}

/// `wirecal replay LOG --algorithm A --out DIR`: reads the log, identifies,
/// and writes the run's `report.json` and `report.md` plus `replay.json`
/// (windows and warnings) into `DIR`.
pub fn replay_command(log: &Path, algorithm: &str, out: &Path) -> Result<(Report, ReplayInfo)> {
    replay_command_with(log, algorithm, None, out)
}

/// As [`replay_command`], with the readings corrected by a compensation
/// table first (`wirecal replay --compensation FILE`).
pub fn replay_command_with(
    log: &Path,
    algorithm: &str,
    compensation: Option<&Path>,
    out: &Path,
) -> Result<(Report, ReplayInfo)> {
    let method = Method::parse(algorithm)?;
    let opts = WindowOptions::default();
    let mut replay = replay_file(log, &opts)?;
    if let Some(file) = compensation {
        let table = crate::compensation::Compensation::load(file)?;
        let applied = crate::compensation::apply(&replay.log.model, &table, &mut replay.readings)
            .map_err(|e| e.in_file(file))?;
        replay.warnings.extend(applied.warnings());
    }
    let scenario = scenario_of(&replay.log, log)?;
    let report = calibrate_replay(&replay, &scenario, &[method])?;
    report.write(out)?;
    let info = ReplayInfo {
        log: log.display().to_string(),
        origin: replay.log.metadata.origin,
        samples: replay.log.samples.len(),
        messages: replay.log.messages.clone(),
        window_options: opts,
        windows: replay.windows.clone(),
        warnings: replay.warnings.clone(),
    };
    let json = serde_json::to_string_pretty(&info)
        .map_err(|e| Error::msg(format!("JSON encoding failed: {e}")))?;
    let p = out.join("replay.json");
    std::fs::write(&p, json + "\n").map_err(|e| Error::io(&p, e))?;
    Ok((report, info))
}
