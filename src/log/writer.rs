//! The MCAP writer: a [`Recorder`] turns samples and dwell markers into a log
//! with the messages of [`super::messages`].

use super::messages::*;
use crate::error::{Error, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::{self, Source};
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::robot::JOINTS;
use nalgebra::DVector;
use serde::Serialize;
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

struct Channels {
    metadata: u16,
    command: u16,
    encoder: u16,
    counts: u16,
    length: u16,
    marker: u16,
    tf: u16,
    scene: u16,
    truth: Option<[u16; 3]>,
}

/// Writes a log. Create, optionally [`Recorder::truth_params`], then
/// [`Recorder::sample`] at the sampling rate with [`Recorder::dwell_start`] /
/// [`Recorder::dwell_end`] around each dwell, then [`Recorder::finish`].
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    ch: Channels,
    model: Model,
    nominal: DVector<f64>,
    sequence: BTreeMap<u16, u32>,
    last_ns: u64,
}

fn mcap_err(e: mcap::McapError) -> Error {
    Error::output("writing the MCAP log failed", e)
}

fn to_json<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    serde_json::to_vec(v).map_err(|e| Error::output("JSON encoding failed", e))
}

/// Simulation time in seconds to an MCAP timestamp in nanoseconds.
pub fn nanos(t: f64) -> Result<u64> {
    if !(0.0..1.8e10).contains(&t) {
        return Err(Error::input(format!(
            "sample time {t} s: expected a finite time between 0 and 1.8e10 s"
        )));
    }
    Ok((t * 1e9).round() as u64)
}

impl Recorder<std::io::BufWriter<std::fs::File>> {
    /// Creates `path` and writes the metadata.
    pub fn create(path: &Path, meta: &RunMetadata, with_truth: bool) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        Recorder::new(std::io::BufWriter::new(file), meta, with_truth).map_err(|e| e.in_file(path))
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a log on `w`: schemas, channels and the metadata message, in a
    /// chunk of their own. `with_truth` adds the `/truth/*` channels.
    pub fn new(w: W, meta: &RunMetadata, with_truth: bool) -> Result<Self> {
        let model = meta.model(Path::new("<run metadata>"))?;
        if !(meta.sample_rate_hz.is_finite() && meta.sample_rate_hz > 0.0) {
            return Err(Error::input(format!(
                "sample rate {} Hz: expected a positive rate",
                meta.sample_rate_hz
            )));
        }
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            // Chunks end where the recorder says (dwell ends), never in mid-dwell.
            .chunk_size(None);
        let mut writer = mcap::Writer::with_options(w, options).map_err(mcap_err)?;
        let none = BTreeMap::new();
        let channel = |writer: &mut mcap::Writer<W>, topic: &str, name: &str| {
            let schema = schema_for(name);
            let id = writer
                .add_schema(name, "jsonschema", schema.as_bytes())
                .map_err(mcap_err)?;
            writer
                .add_channel(id, topic, "json", &none)
                .map_err(mcap_err)
        };
        let ch = Channels {
            metadata: channel(&mut writer, topic::METADATA, "wirecal.RunMetadata")?,
            command: channel(&mut writer, topic::JOINT_COMMAND, "wirecal.JointState")?,
            encoder: channel(&mut writer, topic::JOINT_ENCODER, "wirecal.JointState")?,
            counts: channel(&mut writer, topic::WIRE_COUNTS, "wirecal.WireCounts")?,
            length: channel(&mut writer, topic::WIRE_LENGTH, "wirecal.WireLength")?,
            marker: channel(&mut writer, topic::POSE_MARKER, "wirecal.PoseMarker")?,
            tf: channel(&mut writer, topic::TF, "foxglove.FrameTransforms")?,
            scene: channel(&mut writer, topic::WIRES_SCENE, "foxglove.SceneUpdate")?,
            truth: if with_truth {
                Some([
                    channel(&mut writer, topic::TRUTH_PARAMS, "wirecal.TrueParameters")?,
                    channel(&mut writer, topic::TRUTH_GRIPPER, "wirecal.TrueGripper")?,
                    channel(&mut writer, topic::TRUTH_WIRE, "wirecal.TrueWire")?,
                ])
            } else {
                None
            },
        };
        let nominal = model.nominal_params();
        let mut rec = Recorder {
            writer,
            ch,
            model,
            nominal,
            sequence: BTreeMap::new(),
            last_ns: 0,
        };
        let id = rec.ch.metadata;
        rec.write(id, 0, &to_json(meta)?)?;
        rec.writer.flush().map_err(mcap_err)?;
        Ok(rec)
    }

    /// The nominal model rebuilt from the metadata.
    pub fn model(&self) -> &Model {
        &self.model
    }

    fn write(&mut self, channel_id: u16, log_time: u64, data: &[u8]) -> Result<()> {
        let seq = self.sequence.entry(channel_id).or_insert(0);
        *seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(mcap_err)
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

    /// Writes the true parameter vector (needs a recorder created `with_truth`).
    pub fn truth_params(&mut self, values: &DVector<f64>) -> Result<()> {
        let Some([id, _, _]) = self.ch.truth else {
            return Err(Error::usage(
                "this log was created without truth channels; expected with_truth = true",
            ));
        };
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
        self.write(id, t, &to_json(&msg)?)
    }

    /// Writes one sample on every channel.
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
        let (cmd, enc) = (self.ch.command, self.ch.encoder);
        self.write(cmd, ns, &to_json(&joint(s.q_command))?)?;
        self.write(enc, ns, &to_json(&joint(s.q_encoder))?)?;
        let counts = WireCounts {
            t_s: s.t,
            counts: s.counts.to_vec(),
        };
        let id = self.ch.counts;
        self.write(id, ns, &to_json(&counts)?)?;
        let length = WireLength {
            t_s: s.t,
            length_m: s
                .readings
                .iter()
                .map(|r| r.is_finite().then_some(*r))
                .collect(),
        };
        let id = self.ch.length;
        self.write(id, ns, &to_json(&length)?)?;
        let frames = kinematics::link_frames(&self.model, &self.nominal, s.q_encoder);
        let tf = frame_transforms(ns, &frames);
        let id = self.ch.tf;
        self.write(id, ns, &to_json(&tf)?)?;
        let scene = wire_scene(ns, &self.model, &self.nominal, &frames[JOINTS]);
        let id = self.ch.scene;
        self.write(id, ns, &to_json(&scene)?)?;
        if let (Some([_, grip, wire]), Some(tr)) = (self.ch.truth, s.truth) {
            let (position_m, orientation_xyzw) = pose_parts(tr.tool);
            let g = TrueGripper {
                t_s: s.t,
                q_rad: tr.q.to_vec(),
                position_m,
                orientation_xyzw,
            };
            self.write(grip, ns, &to_json(&g)?)?;
            let w = TrueWire {
                t_s: s.t,
                length_m: tr.lengths.to_vec(),
                tension_n: tr.tensions.to_vec(),
            };
            self.write(wire, ns, &to_json(&w)?)?;
        }
        Ok(())
    }

    fn marker(&mut self, m: PoseMarker) -> Result<()> {
        let ns = self.time(m.t_s)?;
        let id = self.ch.marker;
        self.write(id, ns, &to_json(&m)?)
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
    pub fn end_chunk(&mut self) -> Result<()> {
        self.writer.flush().map_err(mcap_err)
    }

    /// Writes the summary and footer and returns the sink.
    pub fn finish(mut self) -> Result<W> {
        self.writer.finish().map_err(mcap_err)?;
        Ok(self.writer.into_inner())
    }
}

/// Records a run from the model alone, for tests and benchmarks of the log
/// path when no physics is wanted: from `start`, a minimum-jerk joint move of
/// `move_s` to each pose, then a dwell of `dwell_s`, sampled at `rate` Hz.
/// Readings are the model's at parameters `x` (the truth), so every dwell
/// sample of a pose is the same (counts at 1 µm per count). Returns the
/// per-pose readings it recorded, pose-major.
pub fn record_model_run<W: Write + Seek>(
    rec: &mut Recorder<W>,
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
    let emit = |rec: &mut Recorder<W>, k: &mut u64, q: &Pose| -> Result<Vec<f64>> {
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
            let q: Pose = std::array::from_fn(|j| from[j] + (to[j] - from[j]) * blend);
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
/// why a pose could not be measured. Pose `k` is `visits[k]`.
pub fn write_bench_run<W: Write + Seek>(
    rec: &mut Recorder<W>,
    truth: &DVector<f64>,
    samples: &[crate::bench::Sample],
    visits: &[crate::bench::Visit],
) -> Result<()> {
    rec.truth_params(truth)?;
    let mut next = 0;
    let write_until = |rec: &mut Recorder<W>, t: f64, next: &mut usize| -> Result<()> {
        while let Some(s) = samples.get(*next).filter(|s| s.t <= t) {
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
            *next += 1;
        }
        Ok(())
    };
    for (k, v) in visits.iter().enumerate() {
        write_until(rec, v.dwell_start, &mut next)?;
        rec.dwell_start(k, v.dwell_start)?;
        write_until(rec, v.dwell_end, &mut next)?;
        let reasons: Option<Vec<String>> = match &v.outcome {
            crate::bench::Outcome::Measured(_) => None,
            crate::bench::Outcome::Infeasible(r) => Some(r.iter().map(|x| x.to_string()).collect()),
        };
        rec.dwell_end(k, v.dwell_end, reasons.as_deref())?;
    }
    write_until(rec, f64::INFINITY, &mut next)
}
