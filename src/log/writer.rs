//! The MCAP writer: a [`Recorder`] turns samples and dwell markers into a log
//! with the messages of [`super::messages`].

use super::messages::*;
use crate::error::{Error, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::{self, Source};
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use nalgebra::DVector;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

/// The true state at a sample (bench only).
#[derive(Debug, Clone, Copy)]
pub struct SampleTruth<'a> {
    /// True joint angles, rad.
    pub q: &'a Pose,
    /// True gripper frame.
    pub tool: &'a Frame,
    /// True wire lengths, m.
    pub lengths: &'a [f64],
    /// Wire tensions, N.
    pub tensions: &'a [f64],
}

/// One sample of the data logger.
#[derive(Debug, Clone, Copy)]
pub struct SampleRecord<'a> {
    /// Time, s (≥ 0, non-decreasing).
    pub t: f64,
    /// Commanded joint angles, rad.
    pub q_command: &'a Pose,
    /// Joint encoder angles, rad.
    pub q_encoder: &'a Pose,
    /// Wire encoder counts since zeroing.
    pub counts: &'a [i64],
    /// Wire readings, m.
    pub readings: &'a [f64],
    /// The true state, for a simulated run.
    pub truth: Option<SampleTruth<'a>>,
}

/// Where a [`Recorder`] puts its messages: an MCAP file ([`McapSink`]) or a
/// log in memory (`MemoryLog`). Both get the same typed messages
/// from the same [`Recorder`], so a log read back from the file and the log
/// kept in memory differ only by the JSON encoding, which round-trips.
pub trait Sink {
    /// What [`Sink::finish`] gives.
    type Output;
    /// Whether the sink keeps messages of `topic` (the recorder builds no others).
    fn wants(&self, topic: &str) -> bool;
    /// One message on `topic` at log time `log_time` (ns).
    fn write(&mut self, topic: &'static str, log_time: u64, msg: &Message) -> Result<()>;
    /// A point where the log may be cut without losing a pose (a dwell end).
    fn end_chunk(&mut self) -> Result<()>;
    /// Ends the log.
    fn finish(self) -> Result<Self::Output>;

    /// Opens the wire channels, for a wire rig's log (a tracker's has none).
    fn wires(&mut self) -> Result<()> {
        Ok(())
    }
}

/// An MCAP file: zstd chunks ended at the recorder's dwell ends, JSON messages
/// with one jsonschema schema per message type, each channel's messages
/// numbered 1, 2, … .
pub struct McapSink<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: BTreeMap<&'static str, u16>,
    sequence: BTreeMap<u16, u32>,
    with_truth: bool,
}

/// The wire channels, created for a wire rig only ([`Sink::wires`]).
fn is_wire(topic: &str) -> bool {
    [
        topic::WIRE_COUNTS,
        topic::WIRE_LENGTH,
        topic::WIRES_SCENE,
        topic::TRUTH_WIRE,
    ]
    .contains(&topic)
}

fn mcap_err(e: mcap::McapError) -> Error {
    match e {
        // The I/O error's own sentence ("No space left on device"), not the
        // crate's "I/O error from writing, or reading a compression stream".
        mcap::McapError::Io(io) => Error::output("writing the MCAP log failed", io),
        e => Error::output("writing the MCAP log failed", e),
    }
}

impl<W: Write + Seek> McapSink<W> {
    /// Starts an MCAP file on `w` with every channel's schema; `with_truth`
    /// adds the `/truth/*` channels.
    pub(crate) fn new(w: W, with_truth: bool) -> Result<Self> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // zstd's level 1: the default run's log encodes in 39 % less time
            // than at zstd's default level 3 (criterion `mcap` `record`, 0.68
            // against 1.12 s under load) and is smaller here (18.6 against 20.6 MB).
            .compression_level(1)
            .profile("")
            // Chunks end where the recorder says (dwell ends), never in mid-dwell.
            .chunk_size(None);
        let mut writer = mcap::Writer::with_options(w, options).map_err(mcap_err)?;
        let none = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for &(topic, schema) in CHANNELS {
            if (topic.starts_with("/truth/") && !with_truth) || is_wire(topic) {
                continue;
            }
            let text = schema_for(schema);
            let id = writer
                .add_schema(schema, "jsonschema", text.as_bytes())
                .map_err(mcap_err)?;
            let ch = writer
                .add_channel(id, topic, "json", &none)
                .map_err(mcap_err)?;
            channels.insert(topic, ch);
        }
        Ok(McapSink {
            writer,
            channels,
            sequence: BTreeMap::new(),
            with_truth,
        })
    }
}

impl<W: Write + Seek> McapSink<W> {
    /// Adds `topic`'s channel with its schema.
    fn add_channel(&mut self, topic: &'static str, schema: &'static str) -> Result<()> {
        let text = schema_for(schema);
        let id = self
            .writer
            .add_schema(schema, "jsonschema", text.as_bytes())
            .map_err(mcap_err)?;
        let ch = self
            .writer
            .add_channel(id, topic, "json", &BTreeMap::new())
            .map_err(mcap_err)?;
        self.channels.insert(topic, ch);
        Ok(())
    }
}

impl<W: Write + Seek> Sink for McapSink<W> {
    type Output = W;

    fn wants(&self, topic: &str) -> bool {
        self.channels.contains_key(topic) || TRACKER_CHANNELS.iter().any(|(t, _)| *t == topic)
    }

    fn wires(&mut self) -> Result<()> {
        for &(topic, schema) in CHANNELS.iter().filter(|(t, _)| is_wire(t)) {
            if topic.starts_with("/truth/") && !self.with_truth {
                continue;
            }
            self.add_channel(topic, schema)?;
        }
        Ok(())
    }

    fn write(&mut self, topic: &'static str, log_time: u64, msg: &Message) -> Result<()> {
        // A tracker rig's channels start with their first message, so a wire
        // rig's log holds none of them.
        if let Some(&(_, schema)) = TRACKER_CHANNELS.iter().find(|(t, _)| *t == topic)
            && !self.channels.contains_key(topic)
        {
            self.add_channel(topic, schema)?;
        }
        let Some(&channel_id) = self.channels.get(topic) else {
            return Err(Error::usage(format!(
                "this log has no {topic} channel; expected a recorder created with_truth = true"
            )));
        };
        let data = msg.to_json()?;
        let seq = self.sequence.entry(channel_id).or_insert(0);
        *seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err)
    }

    fn end_chunk(&mut self) -> Result<()> {
        self.writer.flush().map_err(mcap_err)
    }

    /// Writes the summary and footer and returns the writer's sink.
    fn finish(mut self) -> Result<W> {
        self.writer.finish().map_err(mcap_err)?;
        Ok(self.writer.into_inner())
    }
}

/// Writes a log into a [`Sink`]. Create, optionally [`Recorder::truth_params`],
/// then [`Recorder::sample`] at the sampling rate with [`Recorder::dwell_start`] /
/// [`Recorder::dwell_end`] around each dwell, then [`Recorder::finish`].
pub struct Recorder<S: Sink> {
    sink: S,
    model: Model,
    nominal: DVector<f64>,
    last_ns: u64,
}

/// Simulation time in seconds to an MCAP timestamp in nanoseconds.
pub(crate) fn nanos(t: f64) -> Result<u64> {
    if !(0.0..1.8e10).contains(&t) {
        return Err(Error::input(format!(
            "sample time {t} s: expected a finite time between 0 and 1.8e10 s"
        )));
    }
    Ok((t * 1e9).round() as u64)
}

impl Recorder<McapSink<std::io::BufWriter<std::fs::File>>> {
    /// Creates the MCAP file `path` and writes the metadata.
    pub fn create(path: &Path, meta: &RunMetadata, with_truth: bool) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        Recorder::new(std::io::BufWriter::new(file), meta, with_truth).map_err(|e| e.in_file(path))
    }
}

impl<W: Write + Seek> Recorder<McapSink<W>> {
    /// Starts an MCAP log on `w`: schemas, channels and the metadata message,
    /// in a chunk of their own. `with_truth` adds the `/truth/*` channels.
    pub fn new(w: W, meta: &RunMetadata, with_truth: bool) -> Result<Self> {
        Recorder::with_sink(McapSink::new(w, with_truth)?, meta)
    }
}

impl<S: Sink> Recorder<S> {
    /// Starts a log in `sink` with the metadata message, at a chunk boundary.
    pub(crate) fn with_sink(sink: S, meta: &RunMetadata) -> Result<Self> {
        let model = meta.model(Path::new("<run metadata>"))?;
        if !(meta.sample_rate_hz.is_finite() && meta.sample_rate_hz > 0.0) {
            return Err(Error::input(format!(
                "sample rate {} Hz: expected a positive rate",
                meta.sample_rate_hz
            )));
        }
        let nominal = model.nominal_params();
        let mut rec = Recorder {
            sink,
            model,
            nominal,
            last_ns: 0,
        };
        if rec.model.rig.tracker.is_none() {
            rec.sink.wires()?;
        }
        rec.sink
            .write(topic::METADATA, 0, &Message::Metadata(meta))?;
        rec.sink.end_chunk()?;
        Ok(rec)
    }

    /// The nominal model rebuilt from the metadata.
    pub fn model(&self) -> &Model {
        &self.model
    }

    fn put(&mut self, topic: &'static str, ns: u64, msg: &Message) -> Result<()> {
        if self.sink.wants(topic) {
            self.sink.write(topic, ns, msg)?;
        }
        Ok(())
    }

    fn time(&mut self, t: f64) -> Result<u64> {
        let ns = nanos(t)?;
        if ns < self.last_ns {
            return Err(Error::input(format!(
                "sample time {t} s is before the previous one ({} s): expected non-decreasing times",
                self.last_ns as f64 * 1e-9
            )));
        }
        self.last_ns = ns;
        Ok(ns)
    }

    /// Writes the true parameter vector (the sink must keep the truth).
    pub fn truth_params(&mut self, values: &DVector<f64>) -> Result<()> {
        if !self.sink.wants(topic::TRUTH_PARAMS) {
            return Err(Error::usage(
                "this log was created without truth channels; expected with_truth = true",
            ));
        }
        if values.len() != self.model.n_params() {
            return Err(Error::input(format!(
                "true parameter vector has {} entries; expected {}",
                values.len(),
                self.model.n_params()
            )));
        }
        let msg = TrueParameters {
            names: self.model.names().to_vec(),
            values: values.iter().copied().collect(),
        };
        let t = self.last_ns;
        self.put(topic::TRUTH_PARAMS, t, &Message::TrueParameters(&msg))?;
        // A tracker log's reader skips the chunks of 100 Hz streams only.
        if self.model.rig.tracker.is_some() {
            self.end_chunk()?;
        }
        Ok(())
    }

    /// Writes one sample on every channel the sink keeps.
    pub fn sample(&mut self, s: &SampleRecord) -> Result<()> {
        let n = self.model.n_sensors();
        if s.counts.len() != n || s.readings.len() != n {
            return Err(Error::input(format!(
                "sample at {} s has {} counts and {} readings; expected {n} of each",
                s.t,
                s.counts.len(),
                s.readings.len()
            )));
        }
        let ns = self.time(s.t)?;
        let joint = |q: &Pose| JointState {
            t_s: s.t,
            position_rad: q.to_vec(),
        };
        self.put(
            topic::JOINT_COMMAND,
            ns,
            &Message::JointState(&joint(s.q_command)),
        )?;
        self.put(
            topic::JOINT_ENCODER,
            ns,
            &Message::JointState(&joint(s.q_encoder)),
        )?;
        // A tracker rig has no wires: its log holds no wire channel's messages.
        let wired = self.model.rig.tracker.is_none();
        if wired {
            let counts = WireCounts {
                t_s: s.t,
                counts: s.counts.to_vec(),
            };
            self.put(topic::WIRE_COUNTS, ns, &Message::WireCounts(&counts))?;
            let length = WireLength {
                t_s: s.t,
                length_m: s
                    .readings
                    .iter()
                    .map(|r| r.is_finite().then_some(*r))
                    .collect(),
            };
            self.put(topic::WIRE_LENGTH, ns, &Message::WireLength(&length))?;
        }
        if self.sink.wants(topic::TF) || (wired && self.sink.wants(topic::WIRES_SCENE)) {
            let frames = kinematics::link_frames(&self.model, &self.nominal, s.q_encoder);
            let tf = frame_transforms(ns, &frames);
            self.put(topic::TF, ns, &Message::FrameTransforms(&tf))?;
            if wired {
                let scene = wire_scene(
                    ns,
                    &self.model,
                    &self.nominal,
                    &frames[self.model.n_joints()],
                );
                self.put(topic::WIRES_SCENE, ns, &Message::SceneUpdate(&scene))?;
            }
        }
        if let Some(tr) = s.truth
            && self.sink.wants(topic::TRUTH_GRIPPER)
        {
            let (position_m, orientation_xyzw) = pose_parts(tr.tool);
            let g = TrueGripper {
                t_s: s.t,
                q_rad: tr.q.to_vec(),
                position_m,
                orientation_xyzw,
            };
            self.put(topic::TRUTH_GRIPPER, ns, &Message::TrueGripper(&g))?;
            if wired {
                let w = TrueWire {
                    t_s: s.t,
                    length_m: tr.lengths.to_vec(),
                    tension_n: tr.tensions.to_vec(),
                };
                self.put(topic::TRUTH_WIRE, ns, &Message::TrueWire(&w))?;
            }
        }
        Ok(())
    }

    /// Writes a tracker rig's reading at pose `pose`, time `t`: `points` holds
    /// x y z per reflector in the tracker frame (m), `q` the joint encoder
    /// angles there. Written before the pose's dwell end, so a cut after it
    /// keeps the reading.
    pub(crate) fn tracker_points(
        &mut self,
        pose: usize,
        t: f64,
        q: &Pose,
        points: &[f64],
    ) -> Result<()> {
        let Some(tracker) = &self.model.rig.tracker else {
            return Err(Error::usage(format!(
                "rig `{}` is a wire rig: expected a tracker rig for {}",
                self.model.rig.name,
                topic::TRACKER_POINTS
            )));
        };
        let n = self.model.n_readings();
        // A reflector the tracker did not see is NaN in `points` and left out
        // of the message; one seen is finite in all three coordinates.
        let seen: Vec<bool> = points
            .chunks(3)
            .map(|c| c.iter().all(|v| v.is_finite()))
            .collect();
        let partial = points
            .chunks(3)
            .zip(&seen)
            .any(|(c, s)| !s && !c.iter().all(|v| v.is_nan()));
        if points.len() != n || partial || !seen.contains(&true) {
            return Err(Error::input(format!(
                "tracker reading at pose {pose} has {} values: expected {n} (x y z per reflector), each reflector's three finite or, unseen, all NaN, and one reflector seen at least",
                points.len()
            )));
        }
        let pose_frame = tracker.pose;
        let ns = self.time(t)?;
        let names = self.model.rig.gripper.iter().map(|g| g.name.clone());
        let (reflectors, points_m) = names
            .zip(points.chunks(3))
            .zip(&seen)
            .filter(|(_, s)| **s)
            .map(|((name, c), _)| (name, [c[0], c[1], c[2]]))
            .unzip();
        let msg = TrackerPoints {
            t_s: t,
            pose,
            q_rad: q.to_vec(),
            reflectors,
            points_m,
        };
        self.put(topic::TRACKER_POINTS, ns, &Message::TrackerPoints(&msg))?;
        if self.sink.wants(topic::TRACKER_SCENE) {
            let scene = tracker_scene(ns, &pose_frame, &msg.points_m);
            self.put(topic::TRACKER_SCENE, ns, &Message::SceneUpdate(&scene))?;
        }
        Ok(())
    }

    fn marker(&mut self, m: PoseMarker) -> Result<()> {
        let ns = self.time(m.t_s)?;
        self.put(topic::POSE_MARKER, ns, &Message::PoseMarker(&m))
    }

    /// Marks the start of pose `pose`'s dwell at time `t`, logged at the later
    /// time `at` (its `t_s` says when the dwell started): a tracker's log keeps
    /// a dwell's markers with its reading, in the chunk its reader reads.
    pub(crate) fn dwell_start_at(&mut self, pose: usize, t: f64, at: f64) -> Result<()> {
        let ns = self.time(at.max(t))?;
        let m = PoseMarker {
            t_s: t,
            pose,
            event: MarkerEvent::DwellStart,
            measured: None,
            reasons: Vec::new(),
        };
        self.put(topic::POSE_MARKER, ns, &Message::PoseMarker(&m))
    }

    /// Marks the start of pose `pose`'s dwell at time `t`.
    pub fn dwell_start(&mut self, pose: usize, t: f64) -> Result<()> {
        self.marker(PoseMarker {
            t_s: t,
            pose,
            event: MarkerEvent::DwellStart,
            measured: None,
            reasons: Vec::new(),
        })
    }

    /// Marks the end of pose `pose`'s dwell (with why it was not measured, if
    /// it was not) and ends the chunk, so the pose survives a later cut.
    pub fn dwell_end(&mut self, pose: usize, t: f64, infeasible: Option<&[String]>) -> Result<()> {
        self.marker(PoseMarker {
            t_s: t,
            pose,
            event: MarkerEvent::DwellEnd,
            measured: Some(infeasible.is_none()),
            reasons: infeasible.map(<[String]>::to_vec).unwrap_or_default(),
        })?;
        self.end_chunk()
    }

    /// Ends the current chunk (no-op when it is empty).
    pub(crate) fn end_chunk(&mut self) -> Result<()> {
        self.sink.end_chunk()
    }

    /// Ends the log and returns what the sink made of it.
    pub fn finish(self) -> Result<S::Output> {
        self.sink.finish()
    }
}

/// Records a run from the model alone, for tests and benchmarks of the log
/// path when no physics is wanted: from `start`, a minimum-jerk joint move of
/// `move_s` to each pose, then a dwell of `dwell_s`, sampled at `rate` Hz.
/// Readings are the model's at parameters `x` (the truth), so every dwell
/// sample of a pose is the same (counts at 1 µm per count). Returns the
/// per-pose readings it recorded, pose-major.
pub fn record_model_run<S: Sink>(
    rec: &mut Recorder<S>,
    x: &DVector<f64>,
    start: &Pose,
    poses: &[Pose],
    timing: (f64, f64, f64),
) -> Result<Vec<f64>> {
    let (move_s, dwell_s, rate) = timing;
    let model = rec.model().clone();
    let dt = 1.0 / rate;
    let move_n = (move_s * rate).round() as usize;
    let dwell_n = (dwell_s * rate).round() as usize;
    let mut k: u64 = 0;
    let mut from = *start;
    let mut out = Vec::with_capacity(poses.len() * model.n_sensors());
    let resolution = 1e-6;
    let emit = |rec: &mut Recorder<S>, k: &mut u64, q: &Pose| -> Result<Vec<f64>> {
        let r = kinematics::readings(&model, x, q);
        let counts: Vec<i64> = r.iter().map(|v| (v / resolution).round() as i64).collect();
        let tool = kinematics::tool_frame(&model, x, q);
        let lengths = kinematics::distances(&model, x, q);
        let tensions = vec![2.0; lengths.len()];
        let t = *k as f64 * dt;
        *k += 1;
        rec.sample(&SampleRecord {
            t,
            q_command: q,
            q_encoder: q,
            counts: &counts,
            readings: &r,
            truth: Some(SampleTruth {
                q,
                tool: &tool,
                lengths: &lengths,
                tensions: &tensions,
            }),
        })?;
        Ok(r)
    };
    for (i, to) in poses.iter().enumerate() {
        for s in 1..move_n {
            let u = s as f64 / move_n as f64;
            let blend = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let q = Pose::from_fn(to.len(), |j| from[j] + (to[j] - from[j]) * blend);
            emit(rec, &mut k, &q)?;
        }
        rec.dwell_start(i, k as f64 * dt)?;
        let mut r = Vec::new();
        for _ in 0..dwell_n.max(1) {
            r = emit(rec, &mut k, to)?;
        }
        rec.dwell_end(i, (k - 1) as f64 * dt, None)?;
        out.extend(r);
        from = *to;
    }
    Ok(out)
}

/// Loads an asset source by built-in name or path (as `--robot`/`--rig` do).
pub fn asset_sources(robot: &str, rig: &str) -> Result<(Source, Source)> {
    Ok((
        assets::source(robot, assets::BUILTIN_ROBOTS, "robots")?,
        assets::source(rig, assets::BUILTIN_RIGS, "rigs")?,
    ))
}

/// Records a bench run from the samples its sink was handed and the visits
/// it returned (the zeroing visit excluded): the samples in time order, the
/// true parameters first, and each visit's dwell markers where they fall, with
/// why a pose could not be measured, and a tracker rig's reading of each
/// measured visit at its dwell end. Pose `k` is `visits[k]`.
pub fn write_bench_run<S: Sink>(
    rec: &mut Recorder<S>,
    truth: &DVector<f64>,
    samples: &[crate::bench::Sample],
    visits: &[crate::bench::Visit],
) -> Result<()> {
    rec.truth_params(truth)?;
    let mut run = RunWriter::default();
    for v in visits {
        run.visit(rec, samples, v)?;
    }
    run.rest(rec, samples)
}

/// [`write_bench_run`] a visit at a time, for a recorder that writes while
/// the bench runs: `samples` holds at least every sample up to the visit's
/// dwell end (later ones wait for the next visit), in the order the bench
/// gave them.
#[derive(Default)]
pub(crate) struct RunWriter {
    /// Samples written so far.
    next: usize,
    /// Visits written so far (the next visit is pose `pose`).
    pose: usize,
}

impl RunWriter {
    /// Writes the samples up to visit `v`'s dwell end with its dwell markers.
    pub(crate) fn visit<S: Sink>(
        &mut self,
        rec: &mut Recorder<S>,
        samples: &[crate::bench::Sample],
        v: &crate::bench::Visit,
    ) -> Result<()> {
        if rec.model.rig.tracker.is_some() {
            // A tracker reads once per pose: its reader skips the chunks that
            // hold only the 100 Hz streams, so the dwell's last sample, its
            // markers and the reading make a chunk of their own (the start
            // marker logged there, its `t_s` the dwell's start).
            let dwell = samples
                .iter()
                .skip(self.next)
                .take_while(|s| s.t <= v.dwell_end)
                .count();
            self.write(rec, samples, dwell.saturating_sub(1))?;
            rec.end_chunk()?;
            self.until(rec, samples, v.dwell_end)?;
            rec.dwell_start_at(self.pose, v.dwell_start, v.dwell_end)?;
        } else {
            self.until(rec, samples, v.dwell_start)?;
            rec.dwell_start(self.pose, v.dwell_start)?;
            self.until(rec, samples, v.dwell_end)?;
        }
        if let Some(points) = v.readings().filter(|_| rec.model.rig.tracker.is_some()) {
            rec.tracker_points(self.pose, v.dwell_end, &v.q, points)?;
        }
        rec.dwell_end(self.pose, v.dwell_end, v.outcome.reasons().as_deref())?;
        self.pose += 1;
        Ok(())
    }

    /// Writes the samples after the last visit.
    pub(crate) fn rest<S: Sink>(
        mut self,
        rec: &mut Recorder<S>,
        samples: &[crate::bench::Sample],
    ) -> Result<()> {
        self.until(rec, samples, f64::INFINITY)
    }

    fn until<S: Sink>(
        &mut self,
        rec: &mut Recorder<S>,
        samples: &[crate::bench::Sample],
        t: f64,
    ) -> Result<()> {
        let n = samples
            .iter()
            .skip(self.next)
            .take_while(|s| s.t <= t)
            .count();
        self.write(rec, samples, n)
    }

    /// Writes the next `n` samples.
    fn write<S: Sink>(
        &mut self,
        rec: &mut Recorder<S>,
        samples: &[crate::bench::Sample],
        n: usize,
    ) -> Result<()> {
        for s in samples.iter().skip(self.next).take(n) {
            rec.sample(&SampleRecord {
                t: s.t,
                q_command: &s.q_encoder,
                q_encoder: &s.q_encoder,
                counts: &s.counts,
                readings: &s.readings,
                truth: Some(SampleTruth {
                    q: &s.q_true,
                    tool: &s.tool,
                    lengths: &s.lengths,
                    tensions: &s.tensions,
                }),
            })?;
            self.next += 1;
        }
        Ok(())
    }
}
