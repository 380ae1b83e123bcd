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
//! A real rig's log ([`crate::log::import`]) is the same minus the `/truth/*`
//! channels; wire tensions live there because a draw-wire sensor does not
//! report them. The output is deterministic: `log_time` is simulation time,
//! struct fields serialise in declaration order and the mcap writer orders
//! its summary by id. Each chunk ends at a dwell end ([`Recorder::dwell_end`]),
//! so a file cut short loses at most the pose in progress.

use crate::error::{Error, ErrorKind, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::Source;
use crate::model::frame::Frame;
use crate::model::rig::Rig;
use crate::model::robot::{JOINTS, Robot};
use nalgebra::{DVector, Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::BTreeMap;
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
        .map_err(|e| e.context_at(file, place("robot")).with_kind(ErrorKind::Log))?;
        let rig = Rig::parse(&Source {
            path: format!("{}#rig", file.display()).into(),
            text: self.rig.text.clone(),
        })
        .map_err(|e| e.context_at(file, place("rig")).with_kind(ErrorKind::Log))?;
        let rig = rig.with_sensors(self.sensors).map_err(|e| {
            Error::log(file, format!("{} sensors", topic::METADATA), e.message()).with_source(e)
        })?;
        Ok(Model::new(robot, rig))
    }
}

/// The versions of the crates that shape the numbers, as locked in Cargo.lock.
fn crate_versions() -> BTreeMap<String, String> {
    const LOCK: &str = include_str!("../../Cargo.lock");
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
pub(crate) struct FrameTransforms {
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

pub(crate) fn frame_transforms(ns: u64, frames: &[Frame; JOINTS + 1]) -> FrameTransforms {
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

pub(crate) fn wire_scene(ns: u64, model: &Model, x: &DVector<f64>, tool: &Frame) -> Value {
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
