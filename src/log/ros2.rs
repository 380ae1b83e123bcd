//! ROS 2 bags in: a `ros2 bag record` of a cell (MCAP, `ros2msg` schemas,
//! CDR messages) into a wirecal log that `wirecal replay` identifies from.
//!
//! The mapping ([`Topics`], docs/ros2.md): the joints are a
//! `sensor_msgs/msg/JointState` topic read by joint name (the robot's own
//! joint names by default, in any order in the message); the wire sensors a
//! `sensor_msgs/msg/JointState` (one name per sensor) or a
//! `std_msgs/msg/Float64MultiArray` (one value per sensor, the rig's order),
//! in metres or counts; a tracker a `geometry_msgs/msg/PointStamped` or
//! `geometry_msgs/msg/PoseStamped` per reflector, its header's frame id the
//! reflector's name. Each mapped channel's schema text is checked against the
//! definition wirecal reads, field by field; messages are decoded with
//! `cdr-encoding`.
//!
//! Times are the message headers' stamps when every mapped message has one
//! (else the bag's log time, and the log says why), counted from the first
//! mapped message. Each joint sample takes the latest wire reading at or
//! before it, if no older than two of the wire topic's periods; the
//! stationary windows are found from the joints as for wirecal's own logs,
//! and the log written as an import's is, with a dwell marker pair around each
//! window and around each stop where the robot did not settle (marked not
//! measured, with the reason), so a replay names those too.
//!
//! The bag is read record by record as wirecal's logs are
//! (`super::reader`): a cut or damaged bag yields what it holds whole, and a
//! window that touches a stretch that could not be read is skipped (it may
//! have been cut short), named.

use super::reader::{Reading, Records, read_records};
use super::windows::{WindowOptions, mean, stationary_windows};
use super::{
    LogSample, McapSink, Origin, Recorder, RunMetadata, SampleRecord, Sink, asset_sources,
};
use crate::error::{Error, Result};
use crate::log::import::READING_SLACK_M;
use crate::model::Model;
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::Robot;
use crate::model::urdf::UrdfOptions;
use byteorder::{BigEndian, LittleEndian};
use mcap::records::Record;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

/// How a joint stop that never settled is told from motion: its joints stay
/// within this of the stop's first sample for a window's shortest duration
/// (rad). A point-to-point move covers far more in its last 50 ms unless it
/// is a small one, whose slow end runs into the window it reaches (and is
/// left alone, as is the start of the move that leaves it).
const UNSETTLED_TOLERANCE: f64 = 1e-4;

/// How far a joint angle may sit outside the robot's range (rad), as the CSV import allows.
const ANGLE_SLACK: f64 = 1e-6;

/// Where each quantity is in the bag: the topic mapping of a ROS 2 import.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Topics {
    /// The joints' `sensor_msgs/msg/JointState` topic.
    pub joints: String,
    /// The robot's joints by their names in the messages, base to wrist
    /// (`None`: the robot asset's joint names, a URDF's own).
    pub joint_names: Option<Vec<String>>,
    /// The wire sensors' topic (`sensor_msgs/msg/JointState` or
    /// `std_msgs/msg/Float64MultiArray`), for a wire rig.
    pub wires: String,
    /// The sensors' names in a `JointState` wire topic, the rig's order
    /// (`None`: the rig's sensor names, `S1` …).
    pub wire_names: Option<Vec<String>>,
    /// What the wire values are.
    pub wire_unit: WireUnit,
    /// The tracker's `geometry_msgs/msg/PointStamped` or `PoseStamped` topic, for a tracker rig.
    pub tracker: String,
    /// Which clock times the samples.
    pub time: Clock,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            joints: "/joint_states".into(),
            joint_names: None,
            wires: "/wire_sensors".into(),
            wire_names: None,
            wire_unit: WireUnit::M,
            tracker: "/tracker".into(),
            time: Clock::Header,
        }
    }
}

/// What a wire sensor's value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum WireUnit {
    /// The wire's extension since zeroing at the rig's home pose, metres.
    M,
    /// Encoder counts since zeroing (whole numbers), times the resolution.
    Counts,
}

/// Which time a sample gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Clock {
    /// The message header's stamp, when every mapped message has one; else the log time.
    Header,
    /// The time the recorder logged the message.
    Log,
}

/// True when `bytes` open an MCAP file whose header names the `ros2` profile.
pub(crate) fn is_bag(bytes: &[u8]) -> bool {
    profile(bytes).as_deref() == Some("ros2")
}

/// The profile of an MCAP file's header record, if it opens with one.
fn profile(bytes: &[u8]) -> Option<String> {
    let m = mcap::MAGIC.len();
    if bytes.get(..m)? != mcap::MAGIC || *bytes.get(m)? != mcap::records::op::HEADER {
        return None;
    }
    let len = u32::from_le_bytes(bytes.get(m + 9..m + 13)?.try_into().ok()?) as usize;
    let text = bytes.get(m + 13..m + 13 + len)?;
    String::from_utf8(text.to_vec()).ok()
}

/// True when the file at `path` is an MCAP file (the import takes a bag, not a CSV).
pub(crate) fn is_mcap_file(path: &Path) -> Result<bool> {
    use std::io::Read as _;
    let mut head = [0u8; 8];
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let n = f.read(&mut head).map_err(|e| Error::io(path, e))?;
    Ok(n == head.len() && head[..] == mcap::MAGIC[..])
}

// --- The message types, as ROS 2 defines them --------------------------------

/// The message definitions read, field by field (type, name), by the type
/// names `MSG:` lines use.
const DEFINITIONS: &[(&str, &[(&str, &str)])] = &[
    (
        "builtin_interfaces/Time",
        &[("int32", "sec"), ("uint32", "nanosec")],
    ),
    (
        "std_msgs/Header",
        &[("builtin_interfaces/Time", "stamp"), ("string", "frame_id")],
    ),
    (
        "sensor_msgs/JointState",
        &[
            ("std_msgs/Header", "header"),
            ("string[]", "name"),
            ("float64[]", "position"),
            ("float64[]", "velocity"),
            ("float64[]", "effort"),
        ],
    ),
    (
        "std_msgs/Float64MultiArray",
        &[
            ("std_msgs/MultiArrayLayout", "layout"),
            ("float64[]", "data"),
        ],
    ),
    (
        "std_msgs/MultiArrayLayout",
        &[
            ("std_msgs/MultiArrayDimension[]", "dim"),
            ("uint32", "data_offset"),
        ],
    ),
    (
        "std_msgs/MultiArrayDimension",
        &[
            ("string", "label"),
            ("uint32", "size"),
            ("uint32", "stride"),
        ],
    ),
    (
        "geometry_msgs/PointStamped",
        &[
            ("std_msgs/Header", "header"),
            ("geometry_msgs/Point", "point"),
        ],
    ),
    (
        "geometry_msgs/Point",
        &[("float64", "x"), ("float64", "y"), ("float64", "z")],
    ),
    (
        "geometry_msgs/PoseStamped",
        &[
            ("std_msgs/Header", "header"),
            ("geometry_msgs/Pose", "pose"),
        ],
    ),
    (
        "geometry_msgs/Pose",
        &[
            ("geometry_msgs/Point", "position"),
            ("geometry_msgs/Quaternion", "orientation"),
        ],
    ),
    (
        "geometry_msgs/Quaternion",
        &[
            ("float64", "x"),
            ("float64", "y"),
            ("float64", "z"),
            ("float64", "w"),
        ],
    ),
];

/// Types a ROS 2 schema may leave undefined (rosidl's built-ins).
const BUILTIN: &[&str] = &["builtin_interfaces/Time"];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// A message type wirecal reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    JointState,
    Float64MultiArray,
    PointStamped,
    PoseStamped,
}

impl Kind {
    const ALL: [Kind; 4] = [
        Kind::JointState,
        Kind::Float64MultiArray,
        Kind::PointStamped,
        Kind::PoseStamped,
    ];

    /// The type's name as ROS 2 writes it.
    fn name(self) -> &'static str {
        match self {
            Kind::JointState => "sensor_msgs/msg/JointState",
            Kind::Float64MultiArray => "std_msgs/msg/Float64MultiArray",
            Kind::PointStamped => "geometry_msgs/msg/PointStamped",
            Kind::PoseStamped => "geometry_msgs/msg/PoseStamped",
        }
    }

    fn of(schema: &str) -> Option<Kind> {
        Kind::ALL
            .into_iter()
            .find(|k| short_name(k.name()) == short_name(schema))
    }

    fn has_header(self) -> bool {
        self != Kind::Float64MultiArray
    }
}

/// `pkg/msg/Name` or `pkg/Name` as `pkg/Name`.
fn short_name(t: &str) -> String {
    let parts: Vec<&str> = t.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        _ => t.to_string(),
    }
}

/// A field type written in full: `pkg/Name` for a message (the section's
/// package when unqualified), arrays and bounds kept.
fn full_type(t: &str, pkg: &str) -> String {
    let (base, suffix) = t.find('[').map_or((t, ""), |i| (&t[..i], &t[i..]));
    let base = if PRIMITIVES.contains(&base) || base.starts_with("string<=") {
        base.to_string()
    } else if base == "Header" {
        "std_msgs/Header".to_string()
    } else if base.contains('/') {
        short_name(base)
    } else {
        format!("{pkg}/{base}")
    };
    format!("{base}{suffix}")
}

type Fields = Vec<(String, String)>;

/// The types a `ros2msg` schema text defines: the first section is `top`,
/// each later one (after a line of `=`) names itself on a `MSG: pkg/Type` line.
fn definitions(top: &str, text: &str) -> BTreeMap<String, Fields> {
    let mut out = BTreeMap::new();
    let mut name = short_name(top);
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.find('#').map_or(raw, |i| &raw[..i]).trim();
        if line.len() >= 3 && line.chars().all(|c| c == '=') {
            out.insert(std::mem::take(&mut name), std::mem::take(&mut fields));
            continue;
        }
        if let Some(n) = line.strip_prefix("MSG:") {
            name = short_name(n.trim());
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(t), Some(rest)) = (words.next(), words.next()) else {
            continue;
        };
        // A constant (`int32 FOO=1`) shapes no message.
        if line[t.len()..].contains('=') {
            continue;
        }
        let pkg = name.split('/').next().unwrap_or("").to_string();
        fields.push((full_type(t, &pkg), rest.to_string()));
    }
    out.insert(name, fields);
    out
}

/// Checks a channel's schema text against the definition of `kind` and of
/// every type it uses; the mismatch, said, if any.
fn check_schema(kind: Kind, text: &str) -> std::result::Result<(), String> {
    let defs = definitions(kind.name(), text);
    let mut todo = vec![short_name(kind.name())];
    let mut seen = Vec::new();
    let show = |f: &[(&str, &str)]| {
        f.iter()
            .map(|(t, n)| format!("{t} {n}"))
            .collect::<Vec<_>>()
            .join("; ")
    };
    while let Some(t) = todo.pop() {
        if seen.contains(&t) {
            continue;
        }
        let Some((_, want)) = DEFINITIONS.iter().find(|(n, _)| *n == t) else {
            return Err(format!("it uses `{t}`, which wirecal does not read"));
        };
        let found: Vec<(&str, &str)> = match defs.get(&t) {
            Some(f) => f.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect(),
            None if BUILTIN.contains(&t.as_str()) => want.to_vec(),
            None => return Err(format!("the schema text does not define `{t}`")),
        };
        if found != *want {
            return Err(format!(
                "its `{t}` is `{}`: expected `{}`",
                show(&found),
                show(want)
            ));
        }
        for (ft, _) in want.iter() {
            let base = ft.split('[').next().unwrap_or(ft);
            if !PRIMITIVES.contains(&base) {
                todo.push(base.to_string());
            }
        }
        seen.push(t);
    }
    Ok(())
}

#[derive(Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

impl Header {
    /// The stamp in ns, `None` when unset (zero) or out of range.
    fn ns(&self) -> Option<u64> {
        let (s, n) = (self.stamp.sec, self.stamp.nanosec);
        (s >= 0 && n < 1_000_000_000 && (s, n) != (0, 0))
            .then(|| s as u64 * 1_000_000_000 + u64::from(n))
    }
}

/// A `JointState`'s leading fields (CDR is read in order; what follows is not needed).
#[derive(Deserialize)]
struct JointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
}

#[derive(Deserialize)]
struct Dimension {
    _label: String,
    _size: u32,
    _stride: u32,
}

#[derive(Deserialize)]
struct Layout {
    _dim: Vec<Dimension>,
    _data_offset: u32,
}

#[derive(Deserialize)]
struct Float64MultiArray {
    _layout: Layout,
    data: Vec<f64>,
}

#[derive(Deserialize)]
struct Point {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Deserialize)]
struct PointStamped {
    header: Header,
    point: Point,
}

#[derive(Deserialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Deserialize)]
struct PoseValue {
    position: Point,
    orientation: Quaternion,
}

#[derive(Deserialize)]
struct PoseStamped {
    header: Header,
    pose: PoseValue,
}

/// Decodes a CDR message: its 4-byte encapsulation header (plain CDR, either
/// byte order), then the payload, aligned from after the header.
fn cdr<'a, T: Deserialize<'a>>(data: &'a [u8]) -> std::result::Result<T, String> {
    let Some((head, body)) = data.split_at_checked(4) else {
        return Err(format!(
            "{} bytes: expected a 4-byte CDR encapsulation header and a payload",
            data.len()
        ));
    };
    let read = match [head[0], head[1]] {
        [0, 1] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0, 0] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => {
            return Err(format!(
                "CDR encapsulation {:#06x}: expected plain CDR (0x0001 little-endian or 0x0000 big-endian)",
                u16::from_be_bytes(other)
            ));
        }
    };
    read.map(|(v, _)| v).map_err(|e| format!("CDR: {e}"))
}

// --- Reading the bag ------------------------------------------------------------

/// What a mapped topic is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Joints,
    Wires,
    Tracker,
}

impl Role {
    fn kinds(self) -> &'static [Kind] {
        match self {
            Role::Joints => &[Kind::JointState],
            Role::Wires => &[Kind::JointState, Kind::Float64MultiArray],
            Role::Tracker => &[Kind::PointStamped, Kind::PoseStamped],
        }
    }

    fn what(self) -> &'static str {
        match self {
            Role::Joints => "joints",
            Role::Wires => "wire sensors",
            Role::Tracker => "tracker",
        }
    }
}

struct Channel {
    topic: String,
    /// Its schema's name and encoding.
    schema: String,
    encoding: String,
    role: Option<Role>,
    kind: Option<Kind>,
    /// Why its messages cannot be read as its role's, if they cannot.
    problem: Option<String>,
}

/// A message's times, ns: its header's stamp (if set) and its log time.
#[derive(Debug, Clone, Copy)]
struct Stamp {
    header: Option<u64>,
    log: u64,
}

/// A tracker reading: the reflector's slot, its position, the orientation of a pose.
#[derive(Debug, Clone, Copy)]
struct Sighting {
    slot: usize,
    p: [f64; 3],
    orientation: Option<[f64; 4]>,
}

/// What reading a bag gathers.
struct BagState<'a> {
    roles: Vec<(String, Role)>,
    joint_names: &'a [String],
    wire_names: Vec<String>,
    reflectors: Vec<String>,
    /// Wire values are counts.
    counts: bool,
    resolution: f64,
    to_model: &'a dyn Fn(&Pose) -> Pose,
    schemas: BTreeMap<u16, (String, String, String)>,
    channels: BTreeMap<u16, Channel>,
    messages: BTreeMap<String, usize>,
    last_sequence: BTreeMap<u16, u32>,
    missing: BTreeMap<String, u64>,
    unknown: usize,
    complete: bool,
    latest: u64,
    joints: Vec<(Stamp, Pose)>,
    /// The names found in the last joint message, and where the robot's joints are among them.
    name_cache: Option<(Vec<String>, Option<Vec<usize>>)>,
    /// Names of the first joint message that lacked one of the robot's joints.
    unmatched: Option<Vec<String>>,
    wires: Vec<(Stamp, Vec<f64>)>,
    wire_cache: Option<(Vec<String>, Option<Vec<usize>>)>,
    sightings: Vec<(Stamp, Sighting)>,
    /// Messages of a mapped topic skipped: count and the first reason, by topic.
    skipped: BTreeMap<String, (usize, String)>,
}

impl BagState<'_> {
    fn channel(&mut self, id: u16, topic: &str, schema_id: u16, encoding: &str) {
        let (name, schema_encoding, text) =
            self.schemas.get(&schema_id).cloned().unwrap_or_default();
        let role = self.roles.iter().find(|(t, _)| t == topic).map(|(_, r)| *r);
        let kind = Kind::of(&name);
        let problem = role.and_then(|r| {
            if !kind.is_some_and(|k| r.kinds().contains(&k)) {
                let want: Vec<&str> = r.kinds().iter().map(|k| k.name()).collect();
                Some(format!("expected {}", want.join(" or ")))
            } else if schema_encoding != "ros2msg" || encoding != "cdr" {
                Some(format!(
                    "its schema is `{schema_encoding}` with `{encoding}` messages: expected `ros2msg` with `cdr`"
                ))
            } else {
                kind.and_then(|k| check_schema(k, &text).err())
                    .map(|why| format!("its message definition does not match {name}: {why}"))
            }
        });
        self.channels.insert(
            id,
            Channel {
                topic: topic.to_string(),
                schema: name,
                encoding: schema_encoding,
                role,
                kind,
                problem,
            },
        );
    }

    fn skip(&mut self, topic: &str, t: u64, why: String) {
        self.skipped
            .entry(topic.to_string())
            .or_insert((
                0,
                format!("first at log time {:.3} s: {why}", t as f64 * 1e-9),
            ))
            .0 += 1;
    }

    fn message(&mut self, id: u16, log: u64, data: &[u8]) {
        let Some(c) = self.channels.get(&id) else {
            self.unknown += 1;
            return;
        };
        let (topic, role, kind, ok) = (c.topic.clone(), c.role, c.kind, c.problem.is_none());
        *self.messages.entry(topic.clone()).or_insert(0) += 1;
        let (Some(role), Some(kind), true) = (role, kind, ok) else {
            return;
        };
        let taken = match (role, kind) {
            (Role::Joints, _) => self.joint_message(log, data),
            (Role::Wires, Kind::JointState) => cdr::<JointState>(data).and_then(|m| {
                let stamp = Stamp {
                    header: m.header.ns(),
                    log,
                };
                let values = self.wire_values(&m)?;
                self.wire(stamp, &values)
            }),
            (Role::Wires, _) => cdr::<Float64MultiArray>(data).and_then(|m| {
                let n = self.wire_names.len();
                if m.data.len() < n {
                    return Err(format!(
                        "{} values: expected one per sensor ({n})",
                        m.data.len()
                    ));
                }
                self.wire(Stamp { header: None, log }, &m.data[..n])
            }),
            (Role::Tracker, Kind::PointStamped) => cdr::<PointStamped>(data).and_then(|m| {
                let p = [m.point.x, m.point.y, m.point.z];
                self.sighting(log, &m.header, p, None)
            }),
            (Role::Tracker, _) => cdr::<PoseStamped>(data).and_then(|m| {
                let (p, o) = (&m.pose.position, &m.pose.orientation);
                self.sighting(log, &m.header, [p.x, p.y, p.z], Some([o.x, o.y, o.z, o.w]))
            }),
        };
        if let Err(why) = taken {
            self.skip(&topic, log, why);
        }
    }

    fn joint_message(&mut self, log: u64, data: &[u8]) -> std::result::Result<(), String> {
        let m: JointState = cdr(data)?;
        if m.position.len() != m.name.len() {
            return Err(format!(
                "{} names with {} positions: expected a position per name",
                m.name.len(),
                m.position.len()
            ));
        }
        // Messages usually repeat one name order: look it up once.
        let fresh = !matches!(&self.name_cache, Some((names, _)) if *names == m.name);
        if fresh {
            let at: Option<Vec<usize>> = self
                .joint_names
                .iter()
                .map(|n| m.name.iter().position(|x| x == n))
                .collect();
            self.name_cache = Some((m.name.clone(), at));
        }
        let Some((_, Some(at))) = &self.name_cache else {
            if self.unmatched.is_none() {
                self.unmatched = Some(m.name.clone());
            }
            return Err(format!(
                "its joints [{}] lack some of the robot's [{}]",
                m.name.join(", "),
                self.joint_names.join(", ")
            ));
        };
        let j = Pose::from_fn(at.len(), |k| m.position[at[k]]);
        if j.iter().any(|v| !v.is_finite()) {
            return Err("a joint position is not finite".into());
        }
        let q = (self.to_model)(&j);
        let stamp = Stamp {
            header: m.header.ns(),
            log,
        };
        self.joints.push((stamp, q));
        Ok(())
    }

    /// A wire `JointState`'s values in the rig's sensor order, by name.
    fn wire_values(&mut self, m: &JointState) -> std::result::Result<Vec<f64>, String> {
        if m.position.len() != m.name.len() {
            return Err(format!(
                "{} names with {} positions: expected a position per name",
                m.name.len(),
                m.position.len()
            ));
        }
        let fresh = !matches!(&self.wire_cache, Some((names, _)) if *names == m.name);
        if fresh {
            let at: Option<Vec<usize>> = self
                .wire_names
                .iter()
                .map(|n| m.name.iter().position(|x| x == n))
                .collect();
            self.wire_cache = Some((m.name.clone(), at));
        }
        match &self.wire_cache {
            Some((_, Some(at))) => Ok(at.iter().map(|&i| m.position[i]).collect()),
            _ => Err(format!(
                "its names [{}] lack some of the sensors' [{}]",
                m.name.join(", "),
                self.wire_names.join(", ")
            )),
        }
    }

    /// Takes the wire values of one message (metres or counts) as readings, m.
    fn wire(&mut self, stamp: Stamp, values: &[f64]) -> std::result::Result<(), String> {
        if values.iter().any(|v| !v.is_finite()) {
            return Err("a wire value is not finite".into());
        }
        let readings = if self.counts {
            if let Some(v) = values.iter().find(|v| v.fract() != 0.0) {
                return Err(format!("count {v} is not a whole number"));
            }
            values.iter().map(|c| c * self.resolution).collect()
        } else {
            values.to_vec()
        };
        self.wires.push((stamp, readings));
        Ok(())
    }

    fn sighting(
        &mut self,
        log: u64,
        header: &Header,
        p: [f64; 3],
        orientation: Option<[f64; 4]>,
    ) -> std::result::Result<(), String> {
        let Some(slot) = self.reflectors.iter().position(|r| *r == header.frame_id) else {
            return Err(format!(
                "frame id `{}`: expected a reflector's name ({})",
                header.frame_id,
                self.reflectors.join(", ")
            ));
        };
        if p.iter()
            .chain(orientation.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err("a coordinate is not finite".into());
        }
        let stamp = Stamp {
            header: header.ns(),
            log,
        };
        self.sightings.push((
            stamp,
            Sighting {
                slot,
                p,
                orientation,
            },
        ));
        Ok(())
    }
}

impl Records for BagState<'_> {
    fn take_record(&mut self, _file: &Path, rec: Record) -> Result<()> {
        if self.complete {
            return Ok(());
        }
        match rec {
            Record::Schema { header, data } => {
                let text = String::from_utf8_lossy(&data).into_owned();
                self.schemas
                    .insert(header.id, (header.name, header.encoding, text));
            }
            Record::Channel(c) => {
                self.channel(c.id, &c.topic, c.schema_id, &c.message_encoding);
            }
            Record::Message { header, data } => {
                self.latest = self.latest.max(header.log_time);
                // A writer that numbers messages (1, 2, …) shows lost ones by the gaps.
                let seq = self.last_sequence.entry(header.channel_id).or_insert(0);
                if *seq != 0
                    && header.sequence > *seq + 1
                    && let Some(c) = self.channels.get(&header.channel_id)
                {
                    *self.missing.entry(c.topic.clone()).or_insert(0) +=
                        u64::from(header.sequence - *seq - 1);
                }
                *seq = header.sequence;
                self.message(header.channel_id, header.log_time, &data);
            }
            Record::DataEnd(_) => self.complete = true,
            _ => {}
        }
        Ok(())
    }

    fn take_summary_channels(&mut self, summary: &mcap::Summary, _file: &Path) -> Result<()> {
        let mut ids: Vec<&u16> = summary.channels.keys().collect();
        ids.sort();
        for id in ids {
            if self.channels.contains_key(id) {
                continue;
            }
            let c = &summary.channels[id];
            if let Some(s) = &c.schema {
                let text = String::from_utf8_lossy(&s.data).into_owned();
                self.schemas
                    .insert(s.id, (s.name.clone(), s.encoding.clone(), text));
            }
            let schema_id = c.schema.as_ref().map_or(0, |s| s.id);
            self.channel(*id, &c.topic, schema_id, &c.message_encoding);
        }
        Ok(())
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
}

impl BagState<'_> {
    /// The bag's topics and types, one a line, for an error.
    fn listing(&self) -> String {
        let mut seen: BTreeMap<&str, Vec<String>> = BTreeMap::new();
        for c in self.channels.values() {
            let n = self.messages.get(&c.topic).copied().unwrap_or(0);
            let what = format!("{} ({}, {n} messages)", c.schema, c.encoding);
            seen.entry(&c.topic).or_default().push(what);
        }
        if seen.is_empty() {
            return "the bag has no topics".into();
        }
        let mut s = String::from("the bag has");
        for (t, w) in seen {
            let _ = write!(s, "\n  {t}: {}", w.join(", "));
        }
        s
    }

    /// Refuses a bag whose mapped topics are absent or not what they must be.
    fn check_topics(&self, file: &Path) -> Result<()> {
        for (topic, role) in &self.roles {
            let mine: Vec<&Channel> = self
                .channels
                .values()
                .filter(|c| c.topic == *topic)
                .collect();
            let place = format!("topic {topic}");
            if mine.is_empty() {
                let want: Vec<&str> = role.kinds().iter().map(|k| k.name()).collect();
                let hint = if self.channels.values().any(|c| c.topic == "/run/metadata") {
                    "; this is a wirecal log already: replay it"
                } else {
                    ""
                };
                return Err(Error::at(
                    file,
                    place,
                    format!(
                        "the bag has no such topic: expected the {} on it ({}){hint}; {}",
                        role.what(),
                        want.join(" or "),
                        self.listing()
                    ),
                ));
            }
            if let Some(c) = mine.iter().find(|c| c.problem.is_some()) {
                return Err(Error::at(
                    file,
                    place,
                    format!(
                        "the {} topic is {}, which wirecal cannot read as such: {}; {}",
                        role.what(),
                        c.schema,
                        c.problem.as_deref().unwrap_or_default(),
                        self.listing()
                    ),
                ));
            }
        }
        Ok(())
    }
}

// --- From messages to the log ---------------------------------------------------

/// What a bag import wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagImport {
    /// Joint samples written (for a wire rig, those with a wire reading).
    pub samples: usize,
    /// Poses measured: stationary windows (for a tracker, with every reflector seen).
    pub poses: usize,
    /// Stops written as not measured (the robot did not settle, a reflector
    /// unseen, a window cut short by damage), each with its reason.
    pub not_measured: Vec<String>,
    /// Which times were used, and why.
    pub time: String,
    /// What was skipped on the way.
    pub warnings: Vec<String>,
}

/// A stop of the joints: a stationary window, or a stop that never settled
/// (its reason), samples `range`.
struct Stop {
    range: Range<usize>,
    why: Option<String>,
}

/// The stops where the joints nearly halted (within [`UNSETTLED_TOLERANCE`] of
/// the stop's first sample, for a window's duration and samples) without a
/// stationary window, apart from the windows (a move's slow end running into
/// a window, or its slow start leaving one, is motion), each with how far the
/// joints moved.
fn unsettled(samples: &[LogSample], windows: &[Range<usize>], opts: &WindowOptions) -> Vec<Stop> {
    let mut gaps = Vec::new();
    let mut from = 0;
    for w in windows {
        gaps.push(from..w.start);
        from = w.end;
    }
    gaps.push(from..samples.len());
    let mut out: Vec<Stop> = Vec::new();
    for gap in gaps {
        let mut start = gap.start;
        for i in gap.start + 1..=gap.end {
            let moved = i == gap.end
                || (samples[i].q.iter().zip(samples[start].q.iter()))
                    .any(|(a, b)| (a - b).abs() > UNSETTLED_TOLERANCE);
            if !moved {
                continue;
            }
            let r = start..i;
            start = i;
            let touches = (r.start == gap.start && r.start > 0)
                || (r.end == gap.end && r.end < samples.len());
            let dt = (samples[r.end - 1].t_ns - samples[r.start].t_ns) as f64 * 1e-9;
            if touches || r.len() < opts.min_samples.max(1) || dt < opts.min_duration {
                continue;
            }
            // Adjacent stretches of one creeping stop are one stop.
            match out.last_mut() {
                Some(prev) if prev.range.end == r.start => prev.range.end = r.end,
                _ => out.push(Stop {
                    range: r,
                    why: None,
                }),
            }
        }
    }
    for s in &mut out {
        let w = &samples[s.range.clone()];
        let (j, moved) = (0..w[0].q.len())
            .map(|j| {
                let (lo, hi) = w
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                        (a.min(x.q[j]), b.max(x.q[j]))
                    });
                (j, hi - lo)
            })
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        s.why = Some(format!(
            "the robot did not settle: joint {} moved {moved:.2e} rad during the stop (a stationary window holds every joint within {:e} rad for {} s)",
            j + 1,
            opts.joint_tolerance,
            opts.min_duration
        ));
    }
    out
}

/// The median spacing of sorted times, ns (`None` for fewer than two).
fn median_period(times: &[u64]) -> Option<u64> {
    let mut d: Vec<u64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_unstable();
    d.get(d.len() / 2).copied()
}

/// `wirecal import BAG.mcap --robot R --rig G [--sensors N] [--resolution M] -o LOG.mcap`
/// with the topic mapping `topics`: the robot read with `urdf`, the
/// controller's joints taken as the model's (no joint map).
#[allow(clippy::too_many_arguments)]
pub fn import_command(
    bag: &Path,
    robot: &str,
    urdf: &UrdfOptions,
    rig: &str,
    sensors: Option<usize>,
    resolution: f64,
    topics: &Topics,
    out: &Path,
) -> Result<BagImport> {
    let (robot_src, rig_src) = asset_sources(robot, rig)?;
    let full = Rig::parse(&rig_src)?;
    let tracker = full.tracker.is_some();
    let n = if tracker {
        0
    } else {
        sensors.unwrap_or(full.sensors.len())
    };
    let rig = if tracker { full } else { full.with_sensors(n)? };
    let model = Model::try_new(Robot::from_source(&robot_src, urdf)?, rig)?;
    let meta =
        RunMetadata::new(Origin::Import, &robot_src, &rig_src, n, 1.0).with_urdf_options(urdf);
    import_bag(bag, out, &model, &meta, topics, resolution, &|j| *j)
}

/// Imports the ROS 2 bag `bag` into the log `out` for `model` (its rig's
/// sensors those the bag has) with the topic mapping `topics`: `meta` gives
/// the assets and scenario recorded (its rate, resolution and source are set
/// here), `resolution` the metres per count of counts and of the log's
/// `/wire/counts`, and `to_model` takes the controller's joint readings (in
/// `topics`' joint-name order) to the model's joints (the robot's joint map).
pub(crate) fn import_bag(
    bag: &Path,
    out: &Path,
    model: &Model,
    meta: &RunMetadata,
    topics: &Topics,
    resolution: f64,
    to_model: &dyn Fn(&Pose) -> Pose,
) -> Result<BagImport> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::input(
            "expected a positive wire encoder resolution in metres per count",
        )
        .with_place(format!("resolution {resolution}")));
    }
    let tracker = model.rig.tracker.is_some();
    let joint_names: Vec<String> = match &topics.joint_names {
        Some(n) if n.len() != model.n_joints() => {
            return Err(Error::input(format!(
                "expected {} joint names, base to wrist, found {} ({}): one per joint of robot `{}`",
                model.n_joints(),
                n.len(),
                n.join(", "),
                model.robot.name
            ))
            .in_file(bag)
            .with_place("joint_names"));
        }
        Some(n) => n.clone(),
        None => model.robot.joints.iter().map(|j| j.name.clone()).collect(),
    };
    let n = model.n_sensors();
    let wire_names: Vec<String> = match &topics.wire_names {
        Some(w) if w.len() != n => {
            return Err(Error::input(format!(
                "expected {n} wire sensor names (the rig's sensors used), found {} ({})",
                w.len(),
                w.join(", ")
            ))
            .in_file(bag)
            .with_place("wire_names"));
        }
        Some(w) => w.clone(),
        None => model.rig.sensors[..n]
            .iter()
            .map(|s| s.name.clone())
            .collect(),
    };
    let mut roles = vec![(topics.joints.clone(), Role::Joints)];
    roles.push(if tracker {
        (topics.tracker.clone(), Role::Tracker)
    } else {
        (topics.wires.clone(), Role::Wires)
    });
    if roles[0].0 == roles[1].0 {
        return Err(Error::input(format!(
            "the joints and the {} are both mapped to {}: expected two topics",
            roles[1].1.what(),
            roles[0].0
        )));
    }
    let bytes = std::fs::read(bag).map_err(|e| Error::io(bag, e))?;
    let mut st = BagState {
        roles,
        joint_names: &joint_names,
        wire_names,
        reflectors: model.rig.gripper.iter().map(|g| g.name.clone()).collect(),
        counts: topics.wire_unit == WireUnit::Counts,
        resolution,
        to_model,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        messages: BTreeMap::new(),
        last_sequence: BTreeMap::new(),
        missing: BTreeMap::new(),
        unknown: 0,
        complete: false,
        latest: 0,
        joints: Vec::new(),
        name_cache: None,
        unmatched: None,
        wires: Vec::new(),
        wire_cache: None,
        sightings: Vec::new(),
        skipped: BTreeMap::new(),
    };
    let read = read_records(&bytes, bag, &mut st)?;
    st.check_topics(bag)?;
    if st.joints.is_empty() {
        let why = match &st.unmatched {
            Some(names) => {
                let absent: Vec<&str> = joint_names
                    .iter()
                    .filter(|j| !names.contains(j))
                    .map(String::as_str)
                    .collect();
                format!(
                    "no message names all of the robot's joints: [{}] are missing (the messages name [{}]); map the robot's joints to the bag's names",
                    absent.join(", "),
                    names.join(", ")
                )
            }
            None => "no joint message could be read".into(),
        };
        let mut e = Error::at(bag, format!("topic {}", topics.joints), why);
        if !read.warnings.is_empty() {
            e = e.with_hint(&format!("while reading: {}", read.warnings.join("; ")));
        }
        return Err(e);
    }
    let mut warnings = read.warnings.clone();
    for (topic, (k, why)) in &st.skipped {
        warnings.push(format!("skipped {k} messages on {topic} ({why})"));
    }
    for (topic, k) in &st.missing {
        warnings.push(format!(
            "{k} messages on {topic} are missing (gaps in its sequence numbers): part of the bag was skipped"
        ));
    }
    if st.unknown > 0 {
        warnings.push(format!(
            "skipped {} messages whose channel no record defines",
            st.unknown
        ));
    }
    let clock = choose_clock(&st, topics, tracker);
    let mut w = Writing::new(&st, &clock, &read);
    warnings.append(&mut w.warnings);
    // What was skipped is often why nothing is left.
    let said = |e: Error, warnings: &[String]| {
        if warnings.is_empty() {
            e
        } else {
            e.with_hint(&format!("while reading: {}", warnings.join("; ")))
        }
    };
    if tracker && w.sightings.is_empty() {
        let e = Error::at(
            bag,
            format!("topic {}", topics.tracker),
            format!("no tracker reading could be read; {}", st.listing()),
        );
        return Err(said(e, &warnings));
    }
    let samples = if tracker {
        w.joints
            .iter()
            .map(|(t, q, _)| LogSample {
                t_ns: *t,
                q: *q,
                readings: Vec::new(),
            })
            .collect()
    } else {
        w.pair(&mut warnings)
    };
    if samples.is_empty() {
        let e = Error::at(
            bag,
            format!("topic {}", topics.wires),
            "no joint sample has a wire reading at or shortly before it: expected the wire sensors recorded beside the joints",
        );
        return Err(said(e, &warnings));
    }
    check_ranges(bag, topics, model, &joint_names, &samples, &w)?;
    let mut meta = meta.clone();
    let span = (samples[samples.len() - 1].t_ns - samples[0].t_ns) as f64 * 1e-9;
    meta.sample_rate_hz = if samples.len() > 1 && span > 0.0 {
        (samples.len() - 1) as f64 / span
    } else {
        1.0
    };
    meta.sensors = n;
    meta.resolution_m = (!tracker).then_some(resolution);
    let mapped = if tracker {
        format!("the tracker {}", topics.tracker)
    } else {
        format!("the wires {}", topics.wires)
    };
    meta.imported_from = Some(format!(
        "ROS 2 bag `{}` (the joints {}, {mapped}; {})",
        bag.file_name().map_or(bag.display().to_string(), |f| f
            .to_string_lossy()
            .into_owned()),
        topics.joints,
        clock.said
    ));
    let opts = WindowOptions::default();
    let windows = stationary_windows(&samples, &opts);
    let mut stops: Vec<Stop> = windows
        .iter()
        .map(|r| Stop {
            range: r.clone(),
            why: w.cut_short(r),
        })
        .collect();
    stops.extend(unsettled(&samples, &windows, &opts));
    stops.sort_by_key(|s| s.range.start);
    let written = w.write(out, &meta, model, &samples, &mut stops, resolution)?;
    let not_measured: Vec<String> = stops
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let why = s.why.as_ref()?;
            let t = |i: usize| samples[i].t_ns as f64 * 1e-9;
            Some(format!(
                "pose {k} at {:.3}–{:.3} s: {why}",
                t(s.range.start),
                t(s.range.end - 1)
            ))
        })
        .collect();
    if orientation_seen(&st) {
        warnings.push(format!(
            "{} carries orientations (geometry_msgs/msg/PoseStamped): only the positions are used",
            topics.tracker
        ));
    }
    Ok(BagImport {
        samples: samples.len(),
        poses: written,
        not_measured,
        time: clock.said,
        warnings,
    })
}

fn orientation_seen(st: &BagState) -> bool {
    st.sightings.iter().any(|(_, s)| s.orientation.is_some())
}

/// The clock the samples are timed by, said.
struct ClockChoice {
    header: bool,
    said: String,
}

/// Header stamps when asked for and every kept message of every mapped topic
/// has one; else the log time, with why.
fn choose_clock(st: &BagState, topics: &Topics, tracker: bool) -> ClockChoice {
    let log = |why: String| ClockChoice {
        header: false,
        said: format!("times from the bag's log time{why}"),
    };
    if topics.time == Clock::Log {
        return log(String::new());
    }
    let headerless = st
        .channels
        .values()
        .find(|c| c.role.is_some() && c.kind.is_some_and(|k| !k.has_header()));
    if let Some(c) = headerless {
        return log(format!(": {} ({}) has no header", c.topic, c.schema));
    }
    let unset = |stamps: &mut dyn Iterator<Item = Stamp>, topic: &str| {
        let k = stamps.filter(|s| s.header.is_none()).count();
        (k > 0).then(|| format!(": {k} messages on {topic} have no header stamp"))
    };
    let other = if tracker {
        &topics.tracker
    } else {
        &topics.wires
    };
    let why = unset(&mut st.joints.iter().map(|(s, _)| *s), &topics.joints).or_else(|| {
        if tracker {
            unset(&mut st.sightings.iter().map(|(s, _)| *s), other)
        } else {
            unset(&mut st.wires.iter().map(|(s, _)| *s), other)
        }
    });
    match why {
        Some(why) => log(why),
        None => ClockChoice {
            header: true,
            said: "times from the message headers".into(),
        },
    }
}

/// The messages in time order on the chosen clock, counted from the first,
/// ready to be paired and written.
struct Writing {
    /// Joint samples: time (ns from the first), model joints, log time.
    joints: Vec<(u64, Pose, u64)>,
    /// Wire readings: time, readings (m).
    wires: Vec<(u64, Vec<f64>)>,
    /// Tracker sightings: time, sighting.
    sightings: Vec<(u64, Sighting)>,
    /// The stretches of log time that could not be read, ns (`u64::MAX`: to the end).
    lost: Vec<(u64, u64)>,
    /// Log times of the samples kept, parallel to the samples.
    sample_log: Vec<u64>,
    warnings: Vec<String>,
}

impl Writing {
    fn new(st: &BagState, clock: &ClockChoice, read: &Reading) -> Writing {
        let time = |s: &Stamp| {
            if clock.header {
                s.header.unwrap_or(s.log)
            } else {
                s.log
            }
        };
        let mut warnings = Vec::new();
        // In time order, a repeated time keeping the later message (as replay does).
        let mut joints: BTreeMap<u64, (Pose, u64)> = BTreeMap::new();
        let mut repeated = 0;
        for (s, q) in &st.joints {
            repeated += usize::from(joints.insert(time(s), (*q, s.log)).is_some());
        }
        if repeated > 0 {
            warnings.push(format!(
                "{repeated} joint messages repeated an earlier time; the later ones were kept"
            ));
        }
        let mut wires: Vec<(u64, Vec<f64>)> =
            st.wires.iter().map(|(s, r)| (time(s), r.clone())).collect();
        wires.sort_by_key(|(t, _)| *t);
        let mut sightings: Vec<(u64, Sighting)> =
            st.sightings.iter().map(|(s, v)| (time(s), *v)).collect();
        sightings.sort_by_key(|(t, _)| *t);
        let t0 = [
            joints.keys().next().copied(),
            wires.first().map(|w| w.0),
            sightings.first().map(|s| s.0),
        ]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(0);
        let mut lost: Vec<(u64, u64)> = read
            .lost
            .iter()
            .map(|l| {
                let ns = |s: f64| (s * 1e9).round() as u64;
                (ns(l.start_s), l.end_s.map_or(u64::MAX, ns))
            })
            .collect();
        if !st.complete {
            lost.push((st.latest, u64::MAX));
        }
        Writing {
            joints: joints
                .into_iter()
                .map(|(t, (q, l))| (t - t0, q, l))
                .collect(),
            wires: wires.into_iter().map(|(t, r)| (t - t0, r)).collect(),
            sightings: sightings.into_iter().map(|(t, s)| (t - t0, s)).collect(),
            lost,
            sample_log: Vec::new(),
            warnings,
        }
    }

    /// Each joint sample with the latest wire reading at or before it, no
    /// older than two of the wire topic's periods; the others are left out.
    fn pair(&mut self, warnings: &mut Vec<String>) -> Vec<LogSample> {
        let times: Vec<u64> = self.wires.iter().map(|w| w.0).collect();
        let max_age = median_period(&times).map_or(0, |p| 2 * p);
        let mut out = Vec::with_capacity(self.joints.len());
        let (mut next, mut stale) = (0, 0);
        for (t, q, log) in &self.joints {
            while next < self.wires.len() && self.wires[next].0 <= *t {
                next += 1;
            }
            match next.checked_sub(1).map(|k| &self.wires[k]) {
                Some((tw, r)) if t - tw <= max_age => {
                    out.push(LogSample {
                        t_ns: *t,
                        q: *q,
                        readings: r.clone(),
                    });
                    self.sample_log.push(*log);
                }
                _ => stale += 1,
            }
        }
        if stale > 0 {
            warnings.push(format!(
                "left out {stale} joint samples with no wire reading at or up to {:.3} s before them (twice the wire topic's median period)",
                max_age as f64 * 1e-9
            ));
        }
        out
    }

    /// Why the window `r` of the samples is not trusted whole: a stretch of
    /// the bag that could not be read lies between the samples either side of
    /// it (the window may have been cut short, or have lost samples).
    fn cut_short(&self, r: &Range<usize>) -> Option<String> {
        let log = |i: usize| -> u64 {
            if self.sample_log.is_empty() {
                self.joints[i].2
            } else {
                self.sample_log[i]
            }
        };
        let n = if self.sample_log.is_empty() {
            self.joints.len()
        } else {
            self.sample_log.len()
        };
        let before = r.start.checked_sub(1).map_or(0, log);
        let after = if r.end < n { log(r.end) } else { u64::MAX };
        self.lost.iter().any(|&(a, b)| a < after && b > before).then(|| {
            "the stationary window touches a stretch of the bag that could not be read, so it may not be whole".to_string()
        })
    }

    /// Writes the log: every sample, a dwell marker pair around each stop
    /// (a stop with a reason is not measured), a tracker's reading of each
    /// window when its last reflector was sighted; a chunk ends at each
    /// stop's end. Returns the poses measured.
    fn write(
        &self,
        out: &Path,
        meta: &RunMetadata,
        model: &Model,
        samples: &[LogSample],
        stops: &mut [Stop],
        resolution: f64,
    ) -> Result<usize> {
        // A tracker window's reading: its time, the window's mean joints, the points.
        let mut readings: Vec<Option<(u64, Pose, Vec<f64>)>> = Vec::with_capacity(stops.len());
        for stop in stops.iter_mut() {
            let reading = (model.rig.tracker.is_some() && stop.why.is_none())
                .then(|| {
                    let w = &samples[stop.range.clone()];
                    // From the window's first sample to the next one, which has moved.
                    let span = (
                        w[0].t_ns,
                        samples.get(stop.range.end).map_or(u64::MAX, |s| s.t_ns),
                    );
                    let inner = if w.len() >= 3 { &w[1..w.len() - 1] } else { w };
                    let q = Pose::from_fn(model.n_joints(), |j| mean(inner.iter().map(|x| x.q[j])));
                    self.points_in(span, model)
                        .map(|(points, last)| (last, q, points))
                        .map_err(|why| stop.why = Some(why))
                        .ok()
                })
                .flatten();
            readings.push(reading);
        }
        let file = std::fs::File::create(out).map_err(|e| Error::io(out, e))?;
        let sink =
            McapSink::new(std::io::BufWriter::new(file), false).map_err(|e| e.in_file(out))?;
        let mut rec = Recorder::with_sink(NoScene(sink), meta).map_err(|e| e.in_file(out))?;
        let t = |ns: u64| ns as f64 * 1e-9;
        let mut next = 0;
        let mut measured = 0;
        let put =
            |rec: &mut Recorder<_>, pose: usize, r: &mut Option<(u64, Pose, Vec<f64>)>| match r
                .take()
            {
                Some((at, q, points)) => rec.tracker_points(pose, t(at), &q, &points),
                None => Ok(()),
            };
        for (k, s) in samples.iter().enumerate() {
            let at = t(s.t_ns);
            if stops.get(next).is_some_and(|st| st.range.start == k) {
                rec.dwell_start(next, at).map_err(|e| e.in_file(out))?;
            }
            if readings
                .get(next)
                .is_some_and(|r| r.as_ref().is_some_and(|r| r.0 <= s.t_ns))
            {
                put(&mut rec, next, &mut readings[next]).map_err(|e| e.in_file(out))?;
            }
            let counts: Vec<i64> = s
                .readings
                .iter()
                .map(|r| (r / resolution).round() as i64)
                .collect();
            rec.sample(&SampleRecord {
                t: at,
                q_command: &s.q,
                q_encoder: &s.q,
                counts: &counts,
                readings: &s.readings,
                truth: None,
            })
            .map_err(|e| e.in_file(out))?;
            let Some(stop) = stops.get(next).filter(|st| st.range.end == k + 1) else {
                continue;
            };
            // A reading after the window's last sample, before the robot moved on.
            let end = readings[next].as_ref().map_or(at, |r| t(r.0).max(at));
            put(&mut rec, next, &mut readings[next]).map_err(|e| e.in_file(out))?;
            measured += usize::from(stop.why.is_none());
            let reasons = stop.why.clone().map(|w| vec![w]);
            rec.dwell_end(next, end, reasons.as_deref())
                .map_err(|e| e.in_file(out))?;
            next += 1;
        }
        rec.finish().map_err(|e| e.in_file(out))?;
        Ok(measured)
    }

    /// The mean position of each reflector sighted in `span` (ns, the end
    /// left out), the rig's order, NaN for one not seen (as the bench leaves
    /// out a reflector it cannot sight), with the last sighting's time; or
    /// why the window has no reading (no reflector seen).
    fn points_in(
        &self,
        span: (u64, u64),
        model: &Model,
    ) -> std::result::Result<(Vec<f64>, u64), String> {
        let from = self.sightings.partition_point(|(t, _)| *t < span.0);
        let to = self.sightings.partition_point(|(t, _)| *t < span.1);
        let seen = &self.sightings[from..to];
        let Some(last) = seen.last() else {
            return Err(
                "the tracker saw none of the reflectors while the robot stood still".to_string(),
            );
        };
        let mut points = Vec::with_capacity(3 * model.rig.gripper.len());
        for slot in 0..model.rig.gripper.len() {
            let mine = seen.iter().filter(|(_, s)| s.slot == slot);
            for c in 0..3 {
                points.push(if mine.clone().next().is_none() {
                    f64::NAN
                } else {
                    mean(mine.clone().map(|(_, s)| s.p[c]))
                });
            }
        }
        Ok((points, last.0))
    }
}

/// A log without the nominal model's `/tf` and `/wires/scene` per sample:
/// the bag has the cell's own transforms, and drawing them was most of the
/// cost of writing a long session (their channels stay, empty).
struct NoScene<W: std::io::Write + std::io::Seek>(McapSink<W>);

impl<W: std::io::Write + std::io::Seek> Sink for NoScene<W> {
    type Output = W;

    fn wants(&self, topic: &str) -> bool {
        ![super::topic::TF, super::topic::WIRES_SCENE].contains(&topic) && self.0.wants(topic)
    }

    fn write(&mut self, topic: &'static str, log_time: u64, msg: &super::Message) -> Result<()> {
        self.0.write(topic, log_time, msg)
    }

    fn end_chunk(&mut self) -> Result<()> {
        self.0.end_chunk()
    }

    fn finish(self) -> Result<W> {
        self.0.finish()
    }

    fn wires(&mut self) -> Result<()> {
        self.0.wires()
    }
}

/// Refuses a joint angle outside the robot's ranges or a reading outside
/// its sensor's range, naming the topic, the time and the joint or sensor.
fn check_ranges(
    bag: &Path,
    topics: &Topics,
    model: &Model,
    joint_names: &[String],
    samples: &[LogSample],
    w: &Writing,
) -> Result<()> {
    let ranges = model.robot.ranges();
    for (t, q, _) in &w.joints {
        for (j, (&v, &(lo, hi))) in q.iter().zip(&ranges).enumerate() {
            if !(lo - ANGLE_SLACK..=hi + ANGLE_SLACK).contains(&v) {
                return Err(Error::at(
                    bag,
                    format!("topic {} at {:.3} s", topics.joints, *t as f64 * 1e-9),
                    format!(
                        "joint {} (`{}` in the bag) at {} is outside robot `{}`'s range {}: expected radians (metres for a prismatic joint), and the robot's joints mapped to the bag's names",
                        j + 1,
                        joint_names[j],
                        model.robot.joints[j].kind.show(v),
                        model.robot.name,
                        model.robot.joints[j].kind.show_range((lo, hi))
                    ),
                ));
            }
        }
    }
    for s in samples {
        for (i, (&r, sensor)) in s.readings.iter().zip(&model.rig.sensors).enumerate() {
            let m = r + model.l0[i];
            let (lo, hi) = sensor.range;
            if !(lo - READING_SLACK_M..=hi + READING_SLACK_M).contains(&m) {
                return Err(Error::at(
                    bag,
                    format!("topic {} at {:.3} s", topics.wires, s.t_ns as f64 * 1e-9),
                    format!(
                        "reading {r} m puts wire {} at {m:.4} m, outside its range [{lo}, {hi}] m (±{READING_SLACK_M} m): expected the extension since zeroing at home, in metres (or counts, with the counts unit and the resolution)",
                        sensor.name
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOINT_STATE: &str = "# This is a message that holds data to describe the state of a set of torque controlled joints.
std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort

================================================================================
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id

================================================================================
MSG: builtin_interfaces/Time
# This message communicates ROS Time.
int32 sec

# The nanoseconds component, valid in the range [0, 10e9).
uint32 nanosec
";

    #[test]
    fn the_definitions_rosbag2_writes_pass_and_a_changed_field_is_named() {
        assert_eq!(check_schema(Kind::JointState, JOINT_STATE), Ok(()));
        // Without the built-in Time section (mcap_ros2 knows it), and with a short Header.
        let short = "Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n===\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
        assert_eq!(check_schema(Kind::JointState, short), Ok(()));
        let float32 = JOINT_STATE.replace("float64[] position", "float32[] position");
        let e = check_schema(Kind::JointState, &float32).unwrap_err();
        assert!(
            e.contains("`sensor_msgs/JointState` is `std_msgs/Header header; string[] name; float32[] position;"),
            "{e}"
        );
        let no_header = JOINT_STATE.split("=====").next().unwrap().to_string();
        let e = check_schema(Kind::JointState, &no_header).unwrap_err();
        assert_eq!(e, "the schema text does not define `std_msgs/Header`");
        let point = "std_msgs/Header header\nPoint point\n===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n===\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
        assert_eq!(check_schema(Kind::PointStamped, point), Ok(()));
        // Constants and defaults shape no message.
        let quat = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\nint32 FOO=3\n";
        let pose = format!(
            "std_msgs/Header header\nPose pose\n===\nMSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n===\nMSG: geometry_msgs/Quaternion\n{quat}===\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        );
        assert_eq!(check_schema(Kind::PoseStamped, &pose), Ok(()));
    }

    #[test]
    fn cdr_of_either_byte_order_decodes_and_a_bad_header_is_said() {
        // Header {stamp {1, 2}, frame_id "R1"}, then a point (1, 2, 3): little-endian.
        let mut le = vec![0u8, 1, 0, 0];
        le.extend(1i32.to_le_bytes());
        le.extend(2u32.to_le_bytes());
        le.extend(3u32.to_le_bytes());
        le.extend(b"R1\0");
        le.extend([0u8; 1]); // to the doubles' 8-byte alignment, counted after the encapsulation (15 → 16)
        for v in [1.0f64, 2.0, 3.0] {
            le.extend(v.to_le_bytes());
        }
        let m: PointStamped = cdr(&le).unwrap();
        assert_eq!(
            (m.header.frame_id.as_str(), m.header.ns()),
            ("R1", Some(1_000_000_002))
        );
        assert_eq!((m.point.x, m.point.y, m.point.z), (1.0, 2.0, 3.0));
        let mut be = vec![0u8, 0, 0, 0];
        be.extend(1i32.to_be_bytes());
        be.extend(2u32.to_be_bytes());
        be.extend(3u32.to_be_bytes());
        be.extend(b"R1\0");
        be.extend([0u8; 1]);
        for v in [1.0f64, 2.0, 3.0] {
            be.extend(v.to_be_bytes());
        }
        let m: PointStamped = cdr(&be).unwrap();
        assert_eq!(m.point.z, 3.0);
        let e = cdr::<PointStamped>(&[0, 7, 0, 0]).err().unwrap();
        assert!(e.contains("encapsulation 0x0007"), "{e}");
        let e = cdr::<PointStamped>(&le[..24]).err().unwrap();
        assert!(e.starts_with("CDR"), "{e}");
        // A damaged string length asks for more than the message holds.
        let mut long = le.clone();
        long[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(cdr::<PointStamped>(&long).is_err());
    }

    fn sample(t_ns: u64, q0: f64) -> LogSample {
        LogSample {
            t_ns,
            q: Pose::from([q0, 0.5, 0.0, 0.0, 0.0, 0.0]),
            readings: Vec::new(),
        }
    }

    #[test]
    fn a_stop_that_creeps_is_named_and_a_move_into_a_window_is_not() {
        // 100 Hz: at rest at 0, a 1 s minimum-jerk move to 1, a 0.5 s creep
        // of 1 µrad a sample, a move to 2, at rest again.
        let mut q = Vec::new();
        q.extend([0.0; 50]);
        let jerk = |u: f64| u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        q.extend((1..=100).map(|s| jerk(f64::from(s) / 100.0)));
        q.extend((1..=50).map(|s| 1.0 + 1e-6 * f64::from(s)));
        let c = *q.last().unwrap();
        q.extend((1..=100).map(|s| c + (2.0 - c) * jerk(f64::from(s) / 100.0)));
        q.extend([2.0; 50]);
        let samples: Vec<LogSample> = q
            .iter()
            .enumerate()
            .map(|(k, &v)| sample(k as u64 * 10_000_000, v))
            .collect();
        let opts = WindowOptions::default();
        let windows = stationary_windows(&samples, &opts);
        assert_eq!(windows.len(), 2, "{windows:?}");
        let stops = unsettled(&samples, &windows, &opts);
        assert_eq!(stops.len(), 1);
        let r = &stops[0].range;
        // The creep (samples 150..200), with the slow ends of the moves either side.
        assert!(
            r.start <= 151 && r.end >= 199 && r.start > 120 && r.end < 230,
            "{r:?}"
        );
        let why = stops[0].why.as_deref().unwrap();
        assert!(
            why.starts_with("the robot did not settle: joint 1 moved ")
                && why.ends_with(
                    "(a stationary window holds every joint within 1e-7 rad for 0.05 s)"
                ),
            "{why}"
        );
    }

    #[test]
    fn a_window_is_cut_short_when_a_lost_stretch_lies_beside_or_inside_it() {
        let w = |lost: Vec<(u64, u64)>| Writing {
            joints: (0..10).map(|k| (k * 10, Pose::zeros(6), k * 10)).collect(),
            wires: Vec::new(),
            sightings: Vec::new(),
            lost,
            sample_log: Vec::new(),
            warnings: Vec::new(),
        };
        // Samples 2, 3, 4 (log times 20–40; 10 before, 50 after).
        let r = 2..5;
        assert!(w(vec![]).cut_short(&r).is_none());
        assert!(w(vec![(55, 58), (0, 5)]).cut_short(&r).is_none());
        assert!(w(vec![(45, 48)]).cut_short(&r).is_some());
        assert!(w(vec![(12, 15)]).cut_short(&r).is_some());
        assert!(w(vec![(30, 33)]).cut_short(&r).is_some());
        // A cut after the last sample: the last window, not an earlier one.
        let cut = w(vec![(90, u64::MAX)]);
        assert!(cut.cut_short(&r).is_none() && cut.cut_short(&(7..10)).is_some());
    }
}
