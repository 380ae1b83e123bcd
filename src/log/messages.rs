//! The recorder: every run leaves a `log.mcap` that any MCAP tool opens.
//!
//! Zstd chunks, JSON messages, one jsonschema schema per message type, derived
//! from the type ([`schema_for`]: its doc comments are the schema's
//! descriptions, units included). Channels:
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
//! | `/tracker/points` | `wirecal.TrackerPoints` | a tracker rig's reflector centres at each measured pose, tracker frame, m |
//! | `/tracker/scene` | `foxglove.SceneUpdate` | the same points as spheres, world frame (nominal tracker pose) |
//!
//! The two `/tracker/*` channels exist only in a tracker rig's log (created
//! with their first message); a tracker rig's log has no wire channels.
//! A real rig's log ([`crate::log::import`]) is the same minus the `/truth/*`
//! channels; wire tensions live there because a draw-wire sensor does not
//! report them. The output is deterministic: `log_time` is simulation time,
//! struct fields serialise in declaration order and the mcap writer orders
//! its summary by id. Each chunk ends at a dwell end ([`Recorder::dwell_end`](super::Recorder::dwell_end)),
//! so a file cut short loses at most the pose in progress.

use crate::error::{Error, ErrorKind, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::Source;
use crate::model::frame::Frame;
use crate::model::rig::Rig;
use crate::model::robot::Robot;
use crate::model::urdf::UrdfOptions;
use nalgebra::{DVector, Rotation3, UnitQuaternion};
use schemars::transform::RecursiveTransform;
use schemars::{JsonSchema, Schema, generate::SchemaSettings};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Version of the log layout below; replay refuses other major versions.
pub(crate) const FORMAT_VERSION: u32 = 1;

/// Topics, in the order their channels are created.
pub mod topic {
    /// Run metadata, once at the start.
    pub const METADATA: &str = "/run/metadata";
    /// Commanded joint angles.
    pub(crate) const JOINT_COMMAND: &str = "/joint/command";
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
    pub(crate) const WIRES_SCENE: &str = "/wires/scene";
    /// True parameter vector.
    pub const TRUTH_PARAMS: &str = "/truth/params";
    /// True joint angles and gripper pose.
    pub(crate) const TRUTH_GRIPPER: &str = "/truth/gripper";
    /// True wire lengths and tensions.
    pub(crate) const TRUTH_WIRE: &str = "/truth/wire";
    /// A tracker rig's point readings.
    pub const TRACKER_POINTS: &str = "/tracker/points";
    /// Foxglove scene with the tracker's points as spheres.
    pub(crate) const TRACKER_SCENE: &str = "/tracker/scene";
}

/// Every channel, in the order a log creates them, with its schema's name.
pub(crate) const CHANNELS: &[(&str, &str)] = &[
    (topic::METADATA, "wirecal.RunMetadata"),
    (topic::JOINT_COMMAND, "wirecal.JointState"),
    (topic::JOINT_ENCODER, "wirecal.JointState"),
    (topic::WIRE_COUNTS, "wirecal.WireCounts"),
    (topic::WIRE_LENGTH, "wirecal.WireLength"),
    (topic::POSE_MARKER, "wirecal.PoseMarker"),
    (topic::TF, "foxglove.FrameTransforms"),
    (topic::WIRES_SCENE, "foxglove.SceneUpdate"),
    (topic::TRUTH_PARAMS, "wirecal.TrueParameters"),
    (topic::TRUTH_GRIPPER, "wirecal.TrueGripper"),
    (topic::TRUTH_WIRE, "wirecal.TrueWire"),
];

/// The channels a tracker rig's log adds, created with their first message.
pub(crate) const TRACKER_CHANNELS: &[(&str, &str)] = &[
    (topic::TRACKER_POINTS, "wirecal.TrackerPoints"),
    (topic::TRACKER_SCENE, "foxglove.SceneUpdate"),
];

/// One message of a log, typed; its topic says which channel it goes on.
#[derive(Debug, Clone, Copy)]
pub enum Message<'a> {
    /// `/run/metadata`.
    Metadata(&'a RunMetadata),
    /// `/joint/command`, `/joint/encoder`.
    JointState(&'a JointState),
    /// `/wire/counts`.
    WireCounts(&'a WireCounts),
    /// `/wire/length`.
    WireLength(&'a WireLength),
    /// `/pose/marker`.
    PoseMarker(&'a PoseMarker),
    /// `/tf`.
    FrameTransforms(&'a FrameTransforms),
    /// `/wires/scene`.
    SceneUpdate(&'a SceneUpdate),
    /// `/truth/params`.
    TrueParameters(&'a TrueParameters),
    /// `/truth/gripper`.
    TrueGripper(&'a TrueGripper),
    /// `/truth/wire`.
    TrueWire(&'a TrueWire),
    /// `/tracker/points`.
    TrackerPoints(&'a TrackerPoints),
}

impl Message<'_> {
    /// The message as the log's JSON.
    pub(crate) fn to_json(self) -> crate::error::Result<Vec<u8>> {
        let bytes = match self {
            Message::Metadata(m) => serde_json::to_vec(m),
            Message::JointState(m) => serde_json::to_vec(m),
            Message::WireCounts(m) => serde_json::to_vec(m),
            Message::WireLength(m) => serde_json::to_vec(m),
            Message::PoseMarker(m) => serde_json::to_vec(m),
            Message::FrameTransforms(m) => serde_json::to_vec(m),
            Message::SceneUpdate(m) => serde_json::to_vec(m),
            Message::TrueParameters(m) => serde_json::to_vec(m),
            Message::TrueGripper(m) => serde_json::to_vec(m),
            Message::TrueWire(m) => serde_json::to_vec(m),
            Message::TrackerPoints(m) => serde_json::to_vec(m),
        };
        bytes.map_err(|e| crate::error::Error::output("JSON encoding failed", e))
    }
}

/// Where a log's data came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Origin {
    /// The virtual bench (truth channels present).
    Bench,
    /// A real rig's data, imported from CSV (no truth).
    Import,
}

/// An asset as logged: where it came from and its full text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AssetText {
    /// The path or built-in name it was loaded from.
    pub path: String,
    /// The TOML text.
    pub text: String,
}

/// `/run/metadata`, once at the start: the nominal asset texts replay
/// rebuilds the models from, versions and units (m, rad, s everywhere).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunMetadata {
    /// Log layout version (the writer's `FORMAT_VERSION`); replay refuses other major versions.
    pub format_version: u32,
    /// The virtual bench, or a real rig's data imported from CSV.
    pub origin: Origin,
    /// The wirecal version that wrote the log.
    pub wirecal_version: String,
    /// Versions of the crates that shape the numbers, from Cargo.lock.
    pub crates: BTreeMap<String, String>,
    /// The scenario TOML text; empty when there is none (e.g. an import).
    pub scenario: String,
    /// The nominal robot asset (TOML).
    pub robot: AssetText,
    /// The nominal rig asset (TOML).
    pub rig: AssetText,
    /// How many of the rig's sensors were used (its first N).
    #[schemars(range(min = 1))]
    pub sensors: usize,
    /// Sampling rate of the joint and wire channels, Hz.
    pub sample_rate_hz: f64,
    /// Wire encoder resolution, m per count, when known.
    pub resolution_m: Option<f64>,
    /// The URDF robot's tip link, when one was chosen (absent: its last link).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_tip: Option<String>,
    /// Folders `package://` resolved against when the URDF robot was read.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robot_package_path: Vec<String>,
    /// What an import read, said for the report (a ROS 2 bag: its topics
    /// and clock); absent for the bench and a CSV import.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported_from: Option<String>,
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
            robot_tip: None,
            robot_package_path: Vec::new(),
            imported_from: None,
        }
    }

    /// Records how the URDF robot was read (tip link, package paths), so a
    /// replay rebuilds the same chain.
    pub fn with_urdf_options(mut self, options: &UrdfOptions) -> RunMetadata {
        self.robot_tip = options.tip.clone();
        self.robot_package_path = options
            .package_path
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        self
    }

    /// The URDF options the robot was read with.
    pub(crate) fn urdf_options(&self) -> UrdfOptions {
        UrdfOptions {
            tip: self.robot_tip.clone(),
            package_path: self.robot_package_path.iter().map(PathBuf::from).collect(),
        }
    }

    /// Rebuilds the nominal model from the logged asset texts; errors name `file`.
    pub fn model(&self, file: &Path) -> Result<Model> {
        let place = |what: &str| format!("{} {what} asset `{}`", topic::METADATA, what);
        // A URDF resolves its meshes against the path it was read from; a
        // serial arm of any joint count (its samples are checked against it).
        let robot = if crate::model::urdf::is_urdf(&self.robot.path) {
            crate::model::urdf::parse_serial(
                Path::new(&self.robot.path),
                &self.robot.text,
                &self.urdf_options(),
            )
        } else {
            Robot::parse_serial(&Source {
                path: format!("{}#robot", file.display()).into(),
                text: self.robot.text.clone(),
            })
        }
        .map_err(|e| e.context_at(file, place("robot")).with_kind(ErrorKind::Log))?;
        let rig = Rig::parse(&Source {
            path: format!("{}#rig", file.display()).into(),
            text: self.rig.text.clone(),
        })
        .map_err(|e| e.context_at(file, place("rig")).with_kind(ErrorKind::Log))?;
        // A tracker rig has no wire sensors: its log says 0.
        let rig = match (&rig.tracker, self.sensors) {
            (Some(_), 0) => rig,
            _ => rig.with_sensors(self.sensors).map_err(|e| {
                Error::log(file, format!("{} sensors", topic::METADATA), e.message())
                    .with_underlying(e)
            })?,
        };
        Model::try_new(robot, rig)
            .map_err(|e| e.context_at(file, place("rig")).with_kind(ErrorKind::Log))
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

/// `/joint/command` and `/joint/encoder`: joint angles q1..q6, commanded
/// (command channel) or measured by the joint encoders (encoder channel).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointState {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// Joint angles q1..q6, rad.
    pub position_rad: Vec<f64>,
}

/// `/wire/counts`: wire encoder counts since zeroing at the home pose, one
/// per sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WireCounts {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// Encoder counts of each sensor since zeroing.
    pub counts: Vec<i64>,
}

/// `/wire/length`: wire readings, the wire paid out since zeroing (counts ×
/// resolution), one per sensor. A non-finite reading is written as `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WireLength {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// Reading of each sensor (wire paid out since zeroing), m; null if not finite.
    pub length_m: Vec<Option<f64>>,
}

/// Which end of a dwell a marker is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MarkerEvent {
    /// The move ended; the robot is at the pose.
    DwellStart,
    /// The dwell ended; the robot leaves the pose.
    DwellEnd,
}

/// `/pose/marker`: the start or end of the dwell at a pose. Replay finds
/// dwells from joint motion; markers only flag poses that could not be
/// measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PoseMarker {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// Index of the pose in the run (from 0).
    pub pose: usize,
    /// Dwell start or end.
    pub event: MarkerEvent,
    /// At a dwell end: whether the pose could be measured.
    pub measured: Option<bool>,
    /// At a dwell end of an unmeasurable pose: why.
    pub reasons: Vec<String>,
}

/// `/truth/params`, once: the true parameter vector (robot errors, ground
/// and gripper points, zero-setting errors), SI units (m, rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrueParameters {
    /// Parameter names, in the model's vector order.
    pub names: Vec<String>,
    /// Values in the same order, m or rad.
    pub values: Vec<f64>,
}

/// `/truth/gripper`: the true joint angles and gripper pose in the world
/// (robot base) frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrueGripper {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// True joint angles q1..q6, rad.
    pub q_rad: Vec<f64>,
    /// Gripper frame origin x, y, z in the world, m.
    pub position_m: [f64; 3],
    /// Gripper frame orientation, unit quaternion `[x, y, z, w]`.
    pub orientation_xyzw: [f64; 4],
}

/// `/truth/wire`: each wire's true nozzle-to-end length and its tension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrueWire {
    /// Time since the start of the run, s.
    pub t_s: f64,
    /// True nozzle-to-wire-end length of each wire, m.
    pub length_m: Vec<f64>,
    /// Tension of each wire, N.
    pub tension_n: Vec<f64>,
}

/// `/tracker/points`: a laser tracker's reading at one measured pose: each
/// reflector's centre in the tracker's own frame, with the joint encoder
/// angles the robot reported there (a tracker rig's log only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrackerPoints {
    /// Time of the reading since the start of the run, s.
    pub t_s: f64,
    /// Index of the pose in the run (from 0).
    pub pose: usize,
    /// Joint encoder angles q1..q6 at the reading, rad.
    pub q_rad: Vec<f64>,
    /// The reflectors' names, in the rig asset's order.
    pub reflectors: Vec<String>,
    /// Each reflector's centre x, y, z in the tracker frame, m (same order).
    pub points_m: Vec<[f64; 3]>,
}

/// A frame's translation and `[x, y, z, w]` quaternion.
pub(crate) fn pose_parts(f: &Frame) -> ([f64; 3], [f64; 4]) {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f.r));
    ([f.p.x, f.p.y, f.p.z], [q.i, q.j, q.k, q.w])
}

/// A timestamp (Foxglove `Time`).
#[derive(Debug, Serialize, JsonSchema)]
struct Time {
    /// Whole seconds since the start of the run.
    sec: u64,
    /// Nanoseconds past `sec` (below 1e9).
    nsec: u64,
}

fn stamp(ns: u64) -> Time {
    Time {
        sec: ns / 1_000_000_000,
        nsec: ns % 1_000_000_000,
    }
}

/// A vector or a point (Foxglove `Vector3` / `Point3`), m.
#[derive(Debug, Serialize, JsonSchema)]
struct Vec3 {
    /// x, m.
    x: f64,
    /// y, m.
    y: f64,
    /// z, m.
    z: f64,
}

/// A rotation as a unit quaternion (Foxglove `Quaternion`).
#[derive(Debug, Serialize, JsonSchema)]
struct Quat {
    /// x (vector part).
    x: f64,
    /// y (vector part).
    y: f64,
    /// z (vector part).
    z: f64,
    /// w (scalar part).
    w: f64,
}

/// One frame relative to its parent (Foxglove `FrameTransform`).
#[derive(Debug, Serialize, JsonSchema)]
struct FrameTransform {
    /// Time of the transform.
    timestamp: Time,
    /// The parent frame: `world`, `link1`..`link6`.
    parent_frame_id: String,
    /// The child frame: `link1`..`link6`, `gripper`.
    child_frame_id: String,
    /// The child frame's origin in the parent frame, m.
    translation: Vec3,
    /// The child frame's orientation in the parent frame.
    rotation: Quat,
}

/// `/tf`, the Foxglove well-known schema `foxglove.FrameTransforms`: the
/// transforms world → link1..link6 → gripper (nominal model at the encoder
/// angles).
#[derive(Debug, Serialize, JsonSchema)]
pub struct FrameTransforms {
    /// One transform per frame, world first.
    transforms: Vec<FrameTransform>,
}

/// Frame names in the Foxglove tree: `world`, `link1`..`linkN` (`joints`
/// of them), `gripper`.
fn frame_name(j: usize, joints: usize) -> String {
    if j == 0 {
        "world".into()
    } else if j <= joints {
        format!("link{j}")
    } else {
        "gripper".into()
    }
}

pub(crate) fn frame_transforms(ns: u64, frames: &[Frame]) -> FrameTransforms {
    // The links' frames, then the gripper's.
    let joints = frames.len().saturating_sub(1);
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
                parent_frame_id: frame_name(j, joints),
                child_frame_id: frame_name(j + 1, joints),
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

/// A position and orientation (Foxglove `Pose`).
#[derive(Debug, Serialize, JsonSchema)]
struct Placement {
    /// Origin, m.
    position: Vec3,
    /// Orientation.
    orientation: Quat,
}

/// A colour, components in [0, 1] (Foxglove `Color`).
#[derive(Debug, Serialize, JsonSchema)]
struct Color {
    /// Red.
    r: f64,
    /// Green.
    g: f64,
    /// Blue.
    b: f64,
    /// Alpha (1 opaque).
    a: f64,
}

/// A sphere (Foxglove `SpherePrimitive`).
#[derive(Debug, Serialize, JsonSchema)]
struct SpherePrimitive {
    /// The sphere's centre and orientation in the entity's frame.
    pose: Placement,
    /// Diameters along x, y and z, m.
    size: Vec3,
    /// The sphere's colour.
    color: Color,
}

/// Lines through points (Foxglove `LinePrimitive`).
#[derive(Debug, Serialize, JsonSchema)]
struct LinePrimitive {
    /// 0 line strip, 1 line loop, 2 line list (wirecal: 2, one segment per pair of points).
    #[serde(rename = "type")]
    #[schemars(range(max = 2))]
    kind: u8,
    /// The points' frame in the entity's frame.
    pose: Placement,
    /// Line thickness, m.
    thickness: f64,
    /// Whether `thickness` is in pixels instead of metres.
    scale_invariant: bool,
    /// The points, m: each wire's nozzle, then its wire end.
    points: Vec<Vec3>,
    /// The colour of every line.
    color: Color,
    /// Per-point colours (empty: `color` for all).
    colors: Vec<Color>,
    /// Indices into `points` (empty: all points in order).
    indices: Vec<u32>,
}

/// One entity of a scene (Foxglove `SceneEntity`): the wires as lines, or a
/// tracker's points as spheres.
#[derive(Debug, Serialize, JsonSchema)]
struct SceneEntity {
    /// Time of the entity.
    timestamp: Time,
    /// The frame the entity is drawn in: `world`.
    frame_id: String,
    /// Entity id: `wires` or `tracker_points`, replaced at every message.
    id: String,
    /// How long the entity lasts; 0 until replaced.
    lifetime: Time,
    /// Whether the entity follows its frame as it moves.
    frame_locked: bool,
    /// Key-value metadata (unused: empty).
    metadata: Vec<Value>,
    /// Arrows (unused: empty).
    arrows: Vec<Value>,
    /// Cubes (unused: empty).
    cubes: Vec<Value>,
    /// Spheres: a tracker's reflector readings (empty for the wires).
    spheres: Vec<SpherePrimitive>,
    /// Cylinders (unused: empty).
    cylinders: Vec<Value>,
    /// The wires, one line list (empty for a tracker's points).
    lines: Vec<LinePrimitive>,
    /// Triangles (unused: empty).
    triangles: Vec<Value>,
    /// Texts (unused: empty).
    texts: Vec<Value>,
    /// Models (unused: empty).
    models: Vec<Value>,
}

/// `/wires/scene` and `/tracker/scene`, the Foxglove well-known schema
/// `foxglove.SceneUpdate`: the wires as a line list from each nozzle to its
/// wire end, or a tracker's reflector readings as spheres, m, world frame
/// (nominal model).
#[derive(Debug, Serialize, JsonSchema)]
pub struct SceneUpdate {
    /// Entities to delete (none).
    deletions: Vec<Value>,
    /// The entities to add or replace: the wires, or the tracker's points.
    entities: Vec<SceneEntity>,
}

pub(crate) fn wire_scene(ns: u64, model: &Model, x: &DVector<f64>, tool: &Frame) -> SceneUpdate {
    let mut points = Vec::with_capacity(2 * model.n_sensors());
    for (i, s) in model.rig.sensors.iter().enumerate() {
        let b = kinematics::ground_point(model, x, s.ground);
        let g = tool.point(&kinematics::wire_end(model, x, i));
        for p in [b, g] {
            points.push(vec3(&p));
        }
    }
    let lines = vec![LinePrimitive {
        kind: 2,
        pose: placement(&nalgebra::Vector3::zeros()),
        thickness: 0.003,
        scale_invariant: false,
        points,
        color: Color {
            r: 1.0,
            g: 0.6,
            b: 0.1,
            a: 1.0,
        },
        colors: Vec::new(),
        indices: Vec::new(),
    }];
    scene(ns, "wires", lines, Vec::new())
}

/// `/tracker/scene`: a tracker reading's points (`points`, tracker frame) as
/// 12.7 mm spheres (a 0.5" reflector) in the world frame, placed by the
/// nominal tracker pose `tracker`.
pub(crate) fn tracker_scene(ns: u64, tracker: &Frame, points: &[[f64; 3]]) -> SceneUpdate {
    let spheres = points
        .iter()
        .map(|p| SpherePrimitive {
            pose: placement(&tracker.point(&nalgebra::Vector3::from(*p))),
            size: Vec3 {
                x: 0.0127,
                y: 0.0127,
                z: 0.0127,
            },
            color: Color {
                r: 0.9,
                g: 0.1,
                b: 0.1,
                a: 1.0,
            },
        })
        .collect();
    scene(ns, "tracker_points", Vec::new(), spheres)
}

fn vec3(p: &nalgebra::Vector3<f64>) -> Vec3 {
    Vec3 {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// At `p`, unrotated.
fn placement(p: &nalgebra::Vector3<f64>) -> Placement {
    Placement {
        position: vec3(p),
        orientation: Quat {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
    }
}

/// A scene of one entity `id` in the world frame, replaced at every message.
fn scene(
    ns: u64,
    id: &str,
    lines: Vec<LinePrimitive>,
    spheres: Vec<SpherePrimitive>,
) -> SceneUpdate {
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: stamp(ns),
            frame_id: "world".into(),
            id: id.into(),
            lifetime: stamp(0),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres,
            cylinders: Vec::new(),
            lines,
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }],
    }
}

/// A description from a doc comment, its lines (wrapped for the source)
/// joined into one per paragraph.
fn unwrap_description(schema: &mut Schema) {
    if let Some(Value::String(d)) = schema.get_mut("description") {
        *d = d
            .split("\n\n")
            .map(|p| p.split('\n').map(str::trim).collect::<Vec<_>>().join(" "))
            .collect::<Vec<_>>()
            .join("\n\n");
    }
}

/// The schema of `T` as the writer logs it (every field present, `null`
/// included), self-contained (no `$ref`s, so a reader needs nothing else),
/// titled `name`.
fn schema<T: JsonSchema>(name: &str) -> Value {
    let mut s = SchemaSettings::draft2020_12()
        .for_serialize()
        .with(|s| s.inline_subschemas = true)
        .with_transform(RecursiveTransform(unwrap_description))
        .into_generator()
        .into_root_schema_for::<T>();
    s.insert("title".into(), name.into());
    s.to_value()
}

/// The jsonschema text of a message type (by its schema name), derived from
/// the type: every field described, units included.
pub fn schema_for(name: &str) -> String {
    let v = match name {
        "wirecal.RunMetadata" => schema::<RunMetadata>(name),
        "wirecal.JointState" => schema::<JointState>(name),
        "wirecal.WireCounts" => schema::<WireCounts>(name),
        "wirecal.WireLength" => schema::<WireLength>(name),
        "wirecal.PoseMarker" => schema::<PoseMarker>(name),
        "wirecal.TrueParameters" => schema::<TrueParameters>(name),
        "wirecal.TrueGripper" => schema::<TrueGripper>(name),
        "wirecal.TrueWire" => schema::<TrueWire>(name),
        "wirecal.TrackerPoints" => schema::<TrackerPoints>(name),
        "foxglove.FrameTransforms" => schema::<FrameTransforms>(name),
        "foxglove.SceneUpdate" => schema::<SceneUpdate>(name),
        _ => serde_json::json!({ "title": name }),
    };
    v.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::asset_sources;
    use crate::model::robot::JOINTS;

    /// Walks a message and its schema together: the schema lists exactly the
    /// message's fields, each with a description, all the way down.
    fn same_fields(schema: &Value, msg: &Value, at: &str) {
        match msg {
            Value::Object(m) => {
                let Some(props) = schema["properties"].as_object() else {
                    // A map (name → value), not a struct.
                    assert!(schema["additionalProperties"].is_object(), "{at}: {schema}");
                    return;
                };
                // Both maps iterate in key order.
                assert!(
                    m.keys().eq(props.keys()),
                    "{at}: {:?} against {:?}",
                    m.keys(),
                    props.keys()
                );
                for (k, v) in m {
                    let p = &props[k];
                    assert!(
                        p["description"].as_str().is_some_and(|d| !d.is_empty()),
                        "{at}.{k}"
                    );
                    same_fields(p, v, &format!("{at}.{k}"));
                }
            }
            Value::Array(a) if !a.is_empty() => {
                same_fields(&schema["items"], &a[0], &format!("{at}[]"))
            }
            _ => {}
        }
    }

    #[test]
    fn every_message_field_is_in_its_schema_with_a_description() {
        let (robot, rig) = asset_sources("doghi", "isotropic").unwrap();
        // With the URDF options set, so their (optional) fields are walked too.
        let mut meta = RunMetadata::new(Origin::Bench, &robot, &rig, 6, 100.0).with_urdf_options(
            &UrdfOptions {
                tip: Some("tool0".into()),
                package_path: vec!["ws/src".into()],
            },
        );
        meta.resolution_m = Some(2e-5);
        meta.imported_from = Some("a ROS 2 bag".into());
        let model = meta.model(Path::new("m")).unwrap();
        let x = model.nominal_params();
        let frames = kinematics::link_frames(&model, &x, &[0.1; JOINTS]);
        fn json<T: Serialize>(v: &T) -> Value {
            serde_json::to_value(v).unwrap()
        }
        let messages: Vec<(&str, Value)> = vec![
            ("wirecal.RunMetadata", json(&meta)),
            (
                "wirecal.JointState",
                json(&JointState {
                    t_s: 0.0,
                    position_rad: vec![0.0; 6],
                }),
            ),
            (
                "wirecal.WireCounts",
                json(&WireCounts {
                    t_s: 0.0,
                    counts: vec![1; 6],
                }),
            ),
            (
                "wirecal.WireLength",
                json(&WireLength {
                    t_s: 0.0,
                    length_m: vec![Some(0.1), None],
                }),
            ),
            (
                "wirecal.PoseMarker",
                json(&PoseMarker {
                    t_s: 0.0,
                    pose: 3,
                    event: MarkerEvent::DwellEnd,
                    measured: Some(false),
                    reasons: vec!["a wire touches link 3".into()],
                }),
            ),
            (
                "wirecal.TrueParameters",
                json(&TrueParameters {
                    names: model.names().to_vec(),
                    values: x.iter().copied().collect(),
                }),
            ),
            (
                "wirecal.TrueGripper",
                json(&TrueGripper {
                    t_s: 0.0,
                    q_rad: vec![0.1; 6],
                    position_m: [0.5, 0.0, 0.7],
                    orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
                }),
            ),
            (
                "wirecal.TrueWire",
                json(&TrueWire {
                    t_s: 0.0,
                    length_m: vec![0.9; 6],
                    tension_n: vec![4.0; 6],
                }),
            ),
            (
                "foxglove.FrameTransforms",
                json(&frame_transforms(5, &frames)),
            ),
            (
                "foxglove.SceneUpdate",
                json(&wire_scene(5, &model, &x, &frames[JOINTS])),
            ),
            (
                "foxglove.SceneUpdate",
                json(&tracker_scene(5, &frames[0], &[[2.0, 0.1, 0.3]])),
            ),
            (
                "wirecal.TrackerPoints",
                json(&TrackerPoints {
                    t_s: 1.0,
                    pose: 2,
                    q_rad: vec![0.1; 6],
                    reflectors: vec!["R1".into()],
                    points_m: vec![[2.0, 0.1, 0.3]],
                }),
            ),
        ];
        for (name, msg) in messages {
            let schema: Value = serde_json::from_str(&schema_for(name)).unwrap();
            assert_eq!(schema["title"], name);
            assert!(
                schema["description"].as_str().is_some_and(|d| d.len() > 20),
                "{name}"
            );
            assert!(!schema.to_string().contains("$ref"), "{name}");
            same_fields(&schema, &msg, name);
        }
        // Enums list their values; wrapped doc lines read as one.
        let marker: Value = serde_json::from_str(&schema_for("wirecal.PoseMarker")).unwrap();
        let events: Vec<&str> = marker["properties"]["event"]["oneOf"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v["const"].as_str().unwrap())
            .collect();
        assert_eq!(events, ["dwell_start", "dwell_end"]);
        assert!(!marker["description"].as_str().unwrap().contains('\n'));
        assert_eq!(
            schema_for("wirecal.Unknown"),
            r#"{"title":"wirecal.Unknown"}"#
        );
    }
}
