//! The recorder: every run leaves a `log.mcap` that any MCAP tool opens.
//!
//! Zstd chunks, JSON messages, one jsonschema schema per message type. Channels:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/run/metadata` | `wirecal.RunMetadata` | once: asset texts, versions, units |
//! | `/joint/command` | `wirecal.JointState` | commanded joint angles, rad |
//! | `/joint/encoder` | `wirecal.JointState` | joint encoder angles, rad |
//! | `/wire/counts` | `wirecal.WireCounts` | wire encoder counts since zeroing |
//! | `/wire/length` | `wirecal.WireLength` | wire readings (counts × resolution), m |
//! | `/pose/marker` | `wirecal.PoseMarker` | start and end of each dwell |
//! | `/tf` | `foxglove.FrameTransforms` | link and gripper frames (nominal model at the encoder angles) |
//! | `/wires/scene` | `foxglove.SceneUpdate` | the wires as lines (nominal model) |
//! | `/truth/params` | `wirecal.TrueParameters` | once: the true parameter vector, named |
//! | `/truth/gripper` | `wirecal.TrueGripper` | true joint angles and gripper pose |
//! | `/truth/wire` | `wirecal.TrueWire` | true wire lengths, m, and tensions, N |
//!
//! A real rig's log ([`crate::import`]) is the same minus the `/truth/*`
//! channels; wire tensions live there because a draw-wire sensor does not
//! report them. The output is deterministic: `log_time` is simulation time,
//! struct fields serialise in declaration order and the mcap writer orders
//! its summary by id. Each chunk ends at a dwell end ([`Recorder::dwell_end`]),
//! so a file cut short loses at most the pose in progress.

use crate::assets::{self, Source};
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::kinematics;
use crate::model::Model;
use crate::poses::Pose;
use crate::rig::Rig;
use crate::robot::{JOINTS, Robot};
use nalgebra::{DVector, Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

/// Version of the log layout below; replay refuses other major versions.
pub const FORMAT_VERSION: u32 = 1;

/// Topics, in the order their channels are created.
pub mod topic {
    /// Run metadata, once at the start.
    pub const METADATA: &str = "/run/metadata";
    /// Commanded joint angles.
    pub const JOINT_COMMAND: &str = "/joint/command";
    /// Joint encoder angles.
    pub const JOINT_ENCODER: &str = "/joint/encoder";
    /// Wire encoder counts.
    pub const WIRE_COUNTS: &str = "/wire/counts";
    /// Wire readings in metres.
    pub const WIRE_LENGTH: &str = "/wire/length";
    /// Dwell start and end markers.
    pub const POSE_MARKER: &str = "/pose/marker";
    /// Foxglove frame transforms.
    pub const TF: &str = "/tf";
    /// Foxglove scene with the wires.
    pub const WIRES_SCENE: &str = "/wires/scene";
    /// True parameter vector.
    pub const TRUTH_PARAMS: &str = "/truth/params";
    /// True joint angles and gripper pose.
    pub const TRUTH_GRIPPER: &str = "/truth/gripper";
    /// True wire lengths and tensions.
    pub const TRUTH_WIRE: &str = "/truth/wire";
}

/// Where a log's data came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The virtual bench (truth channels present).
    Bench,
    /// A real rig's data, imported from CSV (no truth).
    Import,
}

/// An asset as logged: where it came from and its full text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssetText {
    /// The path or built-in name it was loaded from.
    pub path: String,
    /// The TOML text.
    pub text: String,
}

/// `/run/metadata`: everything needed to rebuild the nominal models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetadata {
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// Bench or import.
    pub origin: Origin,
    /// The wirecal version that wrote the log.
    pub wirecal_version: String,
    /// Versions of the crates that shape the numbers, from Cargo.lock.
    pub crates: BTreeMap<String, String>,
    /// The scenario text (empty when there is none, e.g. an import).
    pub scenario: String,
    /// The nominal robot asset.
    pub robot: AssetText,
    /// The nominal rig asset.
    pub rig: AssetText,
    /// How many of the rig's sensors were used (its first N).
    pub sensors: usize,
    /// Sampling rate of the joint and wire channels, Hz.
    pub sample_rate_hz: f64,
    /// Wire encoder resolution, m per count, when known.
    pub resolution_m: Option<f64>,
}

impl RunMetadata {
    /// Metadata for a run of `robot` and `rig` (asset sources) with the first `sensors` sensors.
    pub fn new(
        origin: Origin,
        robot: &Source,
        rig: &Source,
        sensors: usize,
        sample_rate_hz: f64,
    ) -> RunMetadata {
        RunMetadata {
            format_version: FORMAT_VERSION,
            origin,
            wirecal_version: env!("CARGO_PKG_VERSION").to_string(),
            crates: crate_versions(),
            scenario: String::new(),
            robot: AssetText {
                path: robot.path.display().to_string(),
                text: robot.text.clone(),
            },
            rig: AssetText {
                path: rig.path.display().to_string(),
                text: rig.text.clone(),
            },
            sensors,
            sample_rate_hz,
            resolution_m: None,
        }
    }

    /// Rebuilds the nominal model from the logged asset texts; errors name `file`.
    pub fn model(&self, file: &Path) -> Result<Model> {
        let place = |what: &str| format!("{} {what} asset `{}`", topic::METADATA, what);
        let robot = Robot::parse(&Source {
            path: format!("{}#robot", file.display()).into(),
            text: self.robot.text.clone(),
        })
        .map_err(|e| Error::at(file, place("robot"), e.to_string()))?;
        let rig = Rig::parse(&Source {
            path: format!("{}#rig", file.display()).into(),
            text: self.rig.text.clone(),
        })
        .map_err(|e| Error::at(file, place("rig"), e.to_string()))?;
        let rig = rig
            .with_sensors(self.sensors)
            .map_err(|e| Error::at(file, format!("{} sensors", topic::METADATA), e.message))?;
        Ok(Model::new(robot, rig))
    }
}

/// The versions of the crates that shape the numbers, as locked in Cargo.lock.
fn crate_versions() -> BTreeMap<String, String> {
    const LOCK: &str = include_str!("../Cargo.lock");
    const WANTED: &[&str] = &[
        "mcap",
        "nalgebra",
        "parry3d-f64",
        "rapier3d-f64",
        "rand",
        "rand_distr",
        "serde_json",
    ];
    let mut out: BTreeMap<String, String> = BTreeMap::new();
    let mut name: Option<&str> = None;
    for line in LOCK.lines() {
        if let Some(n) = line.strip_prefix("name = ") {
            name = Some(n.trim_matches('"'));
        } else if let (Some(n), Some(v)) = (name, line.strip_prefix("version = ")) {
            if WANTED.contains(&n) {
                let v = v.trim_matches('"');
                out.entry(n.to_string())
                    .and_modify(|s| *s = format!("{s}, {v}"))
                    .or_insert_with(|| v.to_string());
            }
            name = None;
        }
    }
    out
}

/// `/joint/command` and `/joint/encoder`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Time, s.
    pub t_s: f64,
    /// Joint angles q1..q6, rad.
    pub position_rad: Vec<f64>,
}

/// `/wire/counts`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WireCounts {
    /// Time, s.
    pub t_s: f64,
    /// Encoder counts of each sensor since zeroing.
    pub counts: Vec<i64>,
}

/// `/wire/length`. A non-finite reading is written as `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WireLength {
    /// Time, s.
    pub t_s: f64,
    /// Reading of each sensor (wire paid out since zeroing), m.
    pub length_m: Vec<Option<f64>>,
}

/// Which end of a dwell a marker is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerEvent {
    /// The move ended; the robot is at the pose.
    DwellStart,
    /// The dwell ended; the robot leaves the pose.
    DwellEnd,
}

/// `/pose/marker`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseMarker {
    /// Time, s.
    pub t_s: f64,
    /// Index of the pose in the run.
    pub pose: usize,
    /// Dwell start or end.
    pub event: MarkerEvent,
    /// At a dwell end: whether the pose could be measured.
    pub measured: Option<bool>,
    /// At a dwell end of an unmeasurable pose: why.
    pub reasons: Vec<String>,
}

/// `/truth/params`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueParameters {
    /// Parameter names, in the model's vector order.
    pub names: Vec<String>,
    /// Values, SI units (m, rad).
    pub values: Vec<f64>,
}

/// `/truth/gripper`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueGripper {
    /// Time, s.
    pub t_s: f64,
    /// True joint angles, rad.
    pub q_rad: Vec<f64>,
    /// Gripper frame origin in the world, m.
    pub position_m: [f64; 3],
    /// Gripper frame orientation, quaternion `[x, y, z, w]`.
    pub orientation_xyzw: [f64; 4],
}

/// `/truth/wire`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrueWire {
    /// Time, s.
    pub t_s: f64,
    /// True nozzle-to-wire-end length of each wire, m.
    pub length_m: Vec<f64>,
    /// Tension of each wire, N.
    pub tension_n: Vec<f64>,
}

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
    Error::msg(format!("writing the MCAP log failed: {e}"))
}

fn to_json<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    serde_json::to_vec(v).map_err(|e| Error::msg(format!("JSON encoding failed: {e}")))
}

/// Simulation time in seconds to an MCAP timestamp in nanoseconds.
pub fn nanos(t: f64) -> Result<u64> {
    if !(0.0..1.8e10).contains(&t) {
        return Err(Error::msg(format!(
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
            return Err(Error::msg(format!(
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
            return Err(Error::msg(format!(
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
            return Err(Error::msg(
                "this log was created without truth channels; expected with_truth = true",
            ));
        };
        if values.len() != self.model.n_params() {
            return Err(Error::msg(format!(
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
            return Err(Error::msg(format!(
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

/// A frame's translation and `[x, y, z, w]` quaternion.
pub fn pose_parts(f: &Frame) -> ([f64; 3], [f64; 4]) {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f.r));
    ([f.p.x, f.p.y, f.p.z], [q.i, q.j, q.k, q.w])
}

#[derive(Serialize)]
struct Time {
    sec: u64,
    nsec: u64,
}

fn stamp(ns: u64) -> Time {
    Time {
        sec: ns / 1_000_000_000,
        nsec: ns % 1_000_000_000,
    }
}

#[derive(Serialize)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct FrameTransform {
    timestamp: Time,
    parent_frame_id: String,
    child_frame_id: String,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct FrameTransforms {
    transforms: Vec<FrameTransform>,
}

/// Frame names in the Foxglove tree: `world`, `link1`..`link6`, `gripper`.
fn frame_name(j: usize) -> String {
    if j == 0 {
        "world".into()
    } else if j <= JOINTS {
        format!("link{j}")
    } else {
        "gripper".into()
    }
}

fn frame_transforms(ns: u64, frames: &[Frame; JOINTS + 1]) -> FrameTransforms {
    let mut parent = Frame::identity();
    let transforms = frames
        .iter()
        .enumerate()
        .map(|(j, f)| {
            let local = parent.inverse().mul(f);
            parent = *f;
            let (p, q) = pose_parts(&local);
            FrameTransform {
                timestamp: stamp(ns),
                parent_frame_id: frame_name(j),
                child_frame_id: frame_name(j + 1),
                translation: Vec3 {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                rotation: Quat {
                    x: q[0],
                    y: q[1],
                    z: q[2],
                    w: q[3],
                },
            }
        })
        .collect();
    FrameTransforms { transforms }
}

fn wire_scene(ns: u64, model: &Model, x: &DVector<f64>, tool: &Frame) -> Value {
    let mut points = Vec::with_capacity(2 * model.n_sensors());
    for s in &model.rig.sensors {
        let b = kinematics::ground_point(model, x, s.ground);
        let g = tool.point(&kinematics::gripper_point(model, x, s.gripper));
        for p in [b, g] {
            points.push(json!({"x": p.x, "y": p.y, "z": p.z}));
        }
    }
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": {"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000},
            "frame_id": "world",
            "id": "wires",
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": false,
            "metadata": [],
            "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
            "lines": [{
                "type": 2,
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                         "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "thickness": 0.003,
                "scale_invariant": false,
                "points": points,
                "color": {"r": 1.0, "g": 0.6, "b": 0.1, "a": 1.0},
                "colors": [],
                "indices": []
            }],
            "triangles": [], "texts": [], "models": []
        }]
    })
}

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn array(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

fn object(title: &str, description: &str, props: Value) -> Value {
    let required: Vec<String> = props
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": required
    })
}

/// The jsonschema text of a message type, with fields and units documented.
pub fn schema_for(name: &str) -> String {
    let t = num("time since the start of the run, s");
    let vec3 = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}});
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    let v = match name {
        "wirecal.RunMetadata" => object(
            name,
            "Run metadata: the nominal asset texts replay rebuilds the models from, versions and units (m, rad, s).",
            json!({
                "format_version": {"type": "integer", "description": "log layout version"},
                "origin": {"type": "string", "enum": ["bench", "import"], "description": "virtual bench or imported real-rig data"},
                "wirecal_version": {"type": "string"},
                "crates": {"type": "object", "additionalProperties": {"type": "string"}, "description": "versions of the crates that shape the numbers"},
                "scenario": {"type": "string", "description": "scenario TOML text; empty when there is none"},
                "robot": {"type": "object", "properties": {"path": {"type": "string"}, "text": {"type": "string"}}, "description": "nominal robot asset (TOML)"},
                "rig": {"type": "object", "properties": {"path": {"type": "string"}, "text": {"type": "string"}}, "description": "nominal rig asset (TOML)"},
                "sensors": {"type": "integer", "minimum": 1, "description": "the rig's first N sensors are used"},
                "sample_rate_hz": num("sampling rate of the joint and wire channels, Hz"),
                "resolution_m": {"type": ["number", "null"], "description": "wire encoder resolution, m per count, when known"}
            }),
        ),
        "wirecal.JointState" => object(
            name,
            "Joint angles q1..q6 (commanded on /joint/command, measured by the joint encoders on /joint/encoder).",
            json!({"t_s": t, "position_rad": array(json!({"type": "number"}), "joint angles, rad")}),
        ),
        "wirecal.WireCounts" => object(
            name,
            "Wire encoder counts since zeroing at the home pose, one per sensor.",
            json!({"t_s": t, "counts": array(json!({"type": "integer"}), "counts since zeroing")}),
        ),
        "wirecal.WireLength" => object(
            name,
            "Wire readings: wire paid out since zeroing (counts × resolution), one per sensor; null if not finite.",
            json!({"t_s": t, "length_m": array(json!({"type": ["number", "null"]}), "readings, m")}),
        ),
        "wirecal.PoseMarker" => object(
            name,
            "Start or end of the dwell at a pose. Replay finds dwells from joint motion; markers only flag poses that could not be measured.",
            json!({
                "t_s": t,
                "pose": {"type": "integer", "minimum": 0, "description": "pose index in the run"},
                "event": {"type": "string", "enum": ["dwell_start", "dwell_end"]},
                "measured": {"type": ["boolean", "null"], "description": "at dwell_end: whether the pose could be measured"},
                "reasons": array(json!({"type": "string"}), "why the pose could not be measured")
            }),
        ),
        "wirecal.TrueParameters" => object(
            name,
            "Truth: the true parameter vector (robot errors, ground and gripper points, zero-setting errors), SI units (m, rad).",
            json!({
                "names": array(json!({"type": "string"}), "parameter names in vector order"),
                "values": array(json!({"type": "number"}), "values, m or rad")
            }),
        ),
        "wirecal.TrueGripper" => object(
            name,
            "Truth: the true joint angles and gripper pose in the world (robot base) frame.",
            json!({
                "t_s": t,
                "q_rad": array(json!({"type": "number"}), "true joint angles, rad"),
                "position_m": array(json!({"type": "number"}), "gripper origin x, y, z, m"),
                "orientation_xyzw": array(json!({"type": "number"}), "gripper orientation quaternion x, y, z, w")
            }),
        ),
        "wirecal.TrueWire" => object(
            name,
            "Truth: each wire's true nozzle-to-end length and its tension.",
            json!({
                "t_s": t,
                "length_m": array(json!({"type": "number"}), "true wire lengths, m"),
                "tension_n": array(json!({"type": "number"}), "wire tensions, N")
            }),
        ),
        "foxglove.FrameTransforms" => {
            let ft = json!({"type": "object", "properties": {
                "timestamp": time, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
                "translation": vec3, "rotation": quat}});
            object(
                name,
                "Foxglove well-known schema: transforms world → link1..link6 → gripper (nominal model at the encoder angles).",
                json!({"transforms": array(ft, "frame transforms")}),
            )
        }
        "foxglove.SceneUpdate" => {
            let line = json!({"type": "object", "properties": {
                "type": {"type": "integer", "description": "0 line strip, 1 line loop, 2 line list"},
                "pose": {"type": "object", "properties": {"position": vec3, "orientation": quat}},
                "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
                "points": {"type": "array", "items": vec3},
                "color": {"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}},
                "colors": {"type": "array"}, "indices": {"type": "array"}}});
            let entity = json!({"type": "object", "properties": {
                "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": time, "frame_locked": {"type": "boolean"}, "metadata": {"type": "array"},
                "arrows": {"type": "array"}, "cubes": {"type": "array"}, "spheres": {"type": "array"},
                "cylinders": {"type": "array"}, "lines": {"type": "array", "items": line},
                "triangles": {"type": "array"}, "texts": {"type": "array"}, "models": {"type": "array"}}});
            object(
                name,
                "Foxglove well-known schema: the wires as a line list from each nozzle to its wire end, m, world frame.",
                json!({"deletions": {"type": "array"}, "entities": array(entity, "scene entities")}),
            )
        }
        _ => json!({"title": name}),
    };
    v.to_string()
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

/// Records a scenario's bench run: the metadata (the scenario text as run,
/// the asset texts, versions), then [`write_bench_run`]. `samples` are what
/// [`crate::pipeline::simulate`]'s sink was handed. Returns the sink.
pub fn record_simulation<W: Write + Seek>(
    w: W,
    loaded: &crate::scenario::Loaded,
    sim: &crate::pipeline::Simulation,
    samples: &[crate::bench::Sample],
) -> Result<W> {
    let s = &loaded.scenario;
    let robot = assets::source(
        &loaded.asset(&s.robot.asset),
        assets::BUILTIN_ROBOTS,
        "robots",
    )?;
    let rig = assets::source(&loaded.asset(&s.rig.asset), assets::BUILTIN_RIGS, "rigs")?;
    let mut meta = RunMetadata::new(
        Origin::Bench,
        &robot,
        &rig,
        sim.model.n_sensors(),
        s.physics.sample_rate,
    );
    meta.scenario = loaded.text.clone();
    meta.resolution_m = Some(sim.model.rig.hardware.resolution());
    let mut rec = Recorder::new(w, &meta, true)?;
    write_bench_run(&mut rec, &sim.truth.params, samples, &sim.visits)?;
    rec.finish()
}
