//! Tracker points as CSV: the plain layout other calibration tools read, one
//! row per reflector per pose (long), or one row per pose (wide). Written by
//! [`to_csv`] (long, SI), read by [`parse_csv`] (either).
//!
//! ```text
//! pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m
//! 0,0.1,-0.2,0.05,0,0.3,0,R1,-2.041,0.113,0.262
//! 0,0.1,-0.2,0.05,0,0.3,0,R2,-2.043,0.021,0.205
//! ```
//!
//! - `pose`: the pose index, non-negative, one block of rows per pose, blocks
//!   in increasing order (poses the tracker did not see are simply absent).
//! - `q1_rad`..`qN_rad` (or `q1_deg`..`qN_deg`), one per joint of the robot
//!   (N = 1 to 12, six above): the joint encoder angles, every revolute
//!   joint's in the unit the header states, the same on every row of a pose.
//!   A prismatic joint's column is `qK_m`, its travel in metres whatever the
//!   angles' unit.
//! - `reflector`: the rig's reflector name (`R1`, …); at most once per pose.
//!   A reflector the tracker did not see has no row (or empty coordinates):
//!   the pose keeps the others.
//! - `x_m y_m z_m` (or `x_mm y_mm z_mm`): the reflector's centre in the
//!   tracker's frame.
//! - optional `measured` (1, or 0: a pose not to use) and `reason` (why not).
//!
//! A 6-D reading (a tracker's 6-DOF probe, an optical tracker) gives each
//! pose as a frame: one row per pose with the `q` columns, `x y z` (with
//! their unit) for the probe's origin in the tracker frame and its
//! orientation there, either a unit quaternion `qw,qx,qy,qz` (scalar first,
//! no unit) or a rotation vector (axis·angle) `rx_rad,ry_rad,rz_rad` (or
//! `_deg`); optional `pose`, `measured` and `reason`. wirecal reads it as the
//! rig's reflectors seen rigidly from that frame (each reflector's nominal
//! position, gripper frame, moved by the reading): three points not in a
//! line fix a frame, so nothing of the reading is lost, and the identifier,
//! its weights and screen and the reports work on it unchanged. The probe's
//! frame is taken as the gripper frame nominally; its identified pose on the
//! tool is report.json's `reflector_frame`, with σ. The orientation's noise
//! reaches each point as σ_θ times the reflector's distance from the probe's
//! origin (the tracker rig's: 67 mm, so 0.1 mrad is 6.7 µm).
//!
//! The wide layout has one row per pose: the `q` columns, then
//! `R1.x_mm,R1.y_mm,R1.z_mm,…` for each reflector (any order; empty fields:
//! not seen), an optional `pose`, `measured` and `reason`. A file without a
//! header line (numpy's `savetxt`) is read with the columns named on the
//! command line (`--columns`, `-` for a column to skip). Fields are separated
//! by commas, semicolons, tabs or runs of spaces (the first data line says).
//!
//! Values that cannot be what the header says are refused with the likely
//! fix: a point farther than the tracker reaches or closer than it can
//! measure (metres read as millimetres, or the reverse), a joint angle past
//! a full turn under `_rad` (degrees).
//!
//! `#` starts a comment line; a UTF-8 byte-order mark is skipped. Numbers are
//! written in Rust's shortest round-trip form, so a file read back gives the
//! same bits.

use crate::csv_file::{self, Unit, records, split_unit};
use crate::error::{Error, Result};
use crate::log::{Origin, Recorder, RunMetadata, SampleRecord};
use crate::model::Model;
use crate::model::assets::Source;
use crate::model::poses::Pose;
use crate::model::robot::{JointKind, Robot};
use crate::model::urdf::UrdfOptions;
use std::fmt::Write as _;
use std::path::Path;

/// The header line (a six-joint arm's; [`header_of`] for any robot).
pub const HEADER: &str = "pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m";

/// The header line [`to_csv`] writes for `robot`: [`HEADER`] for a 6R arm,
/// `q1_rad..qN_rad` for N revolute joints, `qK_m` for a prismatic joint.
pub fn header_of(robot: &Robot) -> String {
    let q: Vec<String> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| match joint.kind {
            JointKind::Revolute => format!("q{}_rad", j + 1),
            JointKind::Prismatic => format!("q{}_m", j + 1),
        })
        .collect();
    format!("pose,{},reflector,x_m,y_m,z_m", q.join(","))
}

/// The points of a tracker rig as CSV: `poses[k]` with `readings` pose-major
/// (x y z per reflector, the rig's order), pose indices `index[k]`.
pub fn to_csv(model: &Model, index: &[usize], poses: &[Pose], readings: &[f64]) -> Result<String> {
    let names: Vec<&str> = model.rig.gripper.iter().map(|p| p.name.as_str()).collect();
    let n = 3 * names.len();
    if model.rig.tracker.is_none() {
        return Err(Error::input(format!(
            "rig `{}` has no tracker: expected a tracker rig to write points",
            model.rig.name
        )));
    }
    if index.len() != poses.len() || readings.len() != poses.len() * n {
        return Err(Error::input(format!(
            "expected {} indices and {} readings for {} poses, found {} and {}",
            poses.len(),
            poses.len() * n,
            poses.len(),
            index.len(),
            readings.len()
        )));
    }
    let mut s = format!("{}\n", header_of(&model.robot));
    for ((k, q), r) in index.iter().zip(poses).zip(readings.chunks(n)) {
        let qs: Vec<String> = q.iter().map(|a| a.to_string()).collect();
        // A reflector not seen (NaN) has no row.
        for (name, y) in names
            .iter()
            .zip(r.chunks(3))
            .filter(|(_, y)| y[0].is_finite())
        {
            let _ = writeln!(s, "{k},{},{name},{},{},{}", qs.join(","), y[0], y[1], y[2]);
        }
    }
    Ok(s)
}

/// The measured visits of a tracker rig's bench run as CSV (pose `k` is
/// `visits[k]`; unseen poses are left out), as `wirecal run` writes `points.csv`.
pub fn of_visits(model: &Model, visits: &[crate::bench::Visit]) -> Result<String> {
    let (mut index, mut poses, mut readings) = (Vec::new(), Vec::new(), Vec::new());
    for (k, v) in visits.iter().enumerate() {
        if let Some(r) = v.readings() {
            index.push(k);
            poses.push(v.q);
            readings.extend_from_slice(r);
        }
    }
    to_csv(model, &index, &poses, &readings)
}

/// Writes a tracker run's `points.csv` ([`of_visits`]) into `dir`; a wire
/// rig's run has none, and nothing is written.
pub(crate) fn write_for_run(
    dir: &Path,
    model: &Model,
    visits: &[crate::bench::Visit],
) -> Result<()> {
    if model.rig.tracker.is_none() {
        return Ok(());
    }
    let p = dir.join("points.csv");
    std::fs::write(&p, of_visits(model, visits)?).map_err(|e| Error::io(&p, e))
}

/// What an import of tracker points needs beyond the file.
#[derive(Clone)]
pub struct PointsImport<'a> {
    /// The nominal model (its robot's joint map, if any, applied to the file's joints).
    pub model: &'a Model,
    /// The robot asset's source, recorded in the log.
    pub robot: &'a Source,
    /// How a URDF robot was read, recorded in the log.
    pub urdf: &'a UrdfOptions,
    /// The rig asset's source, recorded in the log.
    pub rig: &'a Source,
    /// The scenario text that goes with the log (its identification settings), or empty.
    pub scenario: &'a str,
    /// The columns of a file without a header line.
    pub columns: Option<&'a [String]>,
}

/// What [`import`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointsSummary {
    /// Poses measured (at least one reflector seen).
    pub poses: usize,
    /// Poses the file marked not measured.
    pub unmeasured: usize,
    /// Reflector sightings missing from measured poses.
    pub unseen: usize,
}

/// `wirecal import POINTS.csv --robot R --rig TRACKER -o LOG.mcap`: a real
/// tracker's points as a log that `wirecal replay` identifies from. The file
/// holds no times: pose `k` of the file (in its order) is logged at `k` s,
/// its joint angles (the model's, through the robot's joint map) on
/// `/joint/encoder`, its points on `/tracker/points`, its dwell markers
/// around them with the file's pose index (a pose marked `measured = 0` as
/// not measured, with its reason), a chunk per pose.
pub fn import(csv: &Path, out: &Path, job: &PointsImport) -> Result<PointsSummary> {
    let model = job.model;
    let text = std::fs::read_to_string(csv).map_err(|e| Error::io(csv, e))?;
    let mut points = parse_csv_with(csv, &text, model, job.columns)?;
    if let Some(map) = &model.robot.joint_map {
        for q in points.poses.iter_mut() {
            *q = map.to_model(q);
        }
        for u in points.unmeasured.iter_mut() {
            u.q = map.to_model(&u.q);
        }
    }
    let ranges = model.robot.ranges();
    let joints = &model.robot.joints;
    for (k, (i, q)) in points.index.iter().zip(&points.poses).enumerate() {
        // As the wire import: a degree figure's rounding, not an excursion.
        if let Some(j) =
            (0..joints.len()).find(|&j| !(ranges[j].0 - 1e-6..=ranges[j].1 + 1e-6).contains(&q[j]))
        {
            let mapped = if model.robot.joint_map.is_some() {
                " (after the robot's joint map)"
            } else {
                ""
            };
            let revolute = joints[j].kind == JointKind::Revolute;
            let hint = if revolute
                && points.angle_unit == Unit::Rad
                && (ranges[j].0..=ranges[j].1).contains(&q[j].to_radians())
            {
                format!(
                    "; read as degrees it would be in range: name the columns q1_deg..q{}_deg",
                    joints.len()
                )
            } else if revolute && model.robot.joint_map.is_none() && points.angle_unit == Unit::Deg
            {
                "; if the controller reports a joint relative to another (FANUC's J3 from the horizontal), give the robot a joint map (robot.joint_map, docs/real-data.md)".into()
            } else {
                String::new()
            };
            return Err(Error::at(
                csv,
                format!("pose {i} (line {}), q{}", points.lines[k], j + 1),
                format!(
                    "joint {} at {}{mapped} is outside robot `{}`'s range {}{hint}",
                    j + 1,
                    joints[j].kind.show(q[j]),
                    model.robot.name,
                    joints[j].kind.show_range(ranges[j])
                ),
            ));
        }
    }
    let mut meta =
        RunMetadata::new(Origin::Import, job.robot, job.rig, 0, 1.0).with_urdf_options(job.urdf);
    meta.scenario = job.scenario.to_string();
    let mut rec = Recorder::create(out, &meta, false)?;
    let n = model.n_readings();
    // Measured and unmeasured poses in the file's order.
    let mut order: Vec<(usize, Option<usize>, Option<usize>)> = points
        .index
        .iter()
        .enumerate()
        .map(|(k, i)| (*i, Some(k), None))
        .chain(
            points
                .unmeasured
                .iter()
                .enumerate()
                .map(|(u, p)| (p.index, None, Some(u))),
        )
        .collect();
    order.sort_by_key(|(i, _, _)| *i);
    for (t, &(i, measured, unmeasured)) in order.iter().enumerate() {
        let t = t as f64;
        let write = |rec: &mut Recorder<_>| -> Result<()> {
            let q = match (measured, unmeasured) {
                (Some(k), _) => points.poses[k],
                (_, Some(u)) => points.unmeasured[u].q,
                _ => unreachable!("every entry is one or the other"),
            };
            rec.sample(&SampleRecord {
                t,
                q_command: &q,
                q_encoder: &q,
                counts: &[],
                readings: &[],
                truth: None,
            })?;
            rec.dwell_start(i, t)?;
            match (measured, unmeasured) {
                (Some(k), _) => {
                    rec.tracker_points(i, t, &q, &points.readings[k * n..(k + 1) * n])?;
                    rec.dwell_end(i, t, None)
                }
                (_, Some(u)) => rec.dwell_end(
                    i,
                    t,
                    Some(std::slice::from_ref(&points.unmeasured[u].reason)),
                ),
                _ => unreachable!("every entry is one or the other"),
            }
        };
        write(&mut rec).map_err(|e| e.in_file(out))?;
    }
    rec.finish().map_err(|e| e.in_file(out))?;
    Ok(PointsSummary {
        poses: points.poses.len(),
        unmeasured: points.unmeasured.len(),
        unseen: points.readings.chunks(3).filter(|c| c[0].is_nan()).count(),
    })
}

/// A pose the file marked not measured (`measured = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Unmeasured {
    /// The file's pose index.
    pub index: usize,
    /// Its joint angles, rad.
    pub q: Pose,
    /// Why (the `reason` column, or a default sentence).
    pub reason: String,
}

/// Points read from a CSV: the pose indices, poses and readings in the
/// identifier's layout (pose-major, the rig's reflector order).
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// The file's pose index of each measured pose.
    pub index: Vec<usize>,
    /// Joint angles as the file gives them, rad.
    pub poses: Vec<Pose>,
    /// x y z per reflector per pose, m; NaN for a reflector not seen.
    pub readings: Vec<f64>,
    /// The poses marked not measured, in file order.
    pub unmeasured: Vec<Unmeasured>,
    /// The line each measured pose starts on.
    pub lines: Vec<usize>,
    /// The unit the joint columns were in.
    pub angle_unit: Unit,
}

/// Parses tracker points `text` (from `file`) for `model`'s reflectors: a
/// file with its own header line.
pub fn parse_csv(file: &Path, text: &str, model: &Model) -> Result<Points> {
    parse_csv_with(file, text, model, None)
}

/// Where each field of a row goes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Col {
    Pose,
    Joint(usize),
    Reflector,
    /// Long layout: x, y or z of the row's reflector.
    Coord(usize),
    /// Wide layout: reflector `k`'s x, y or z.
    Point(usize, usize),
    /// 6-D layout: the quaternion's w, x, y or z.
    Quat(usize),
    /// 6-D layout: the rotation vector's x, y or z.
    RotVec(usize),
    Measured,
    Reason,
    Skip,
}

/// The columns of a header, checked: every field's role, the units, the layout.
struct Header {
    cols: Vec<Col>,
    angle: Unit,
    length: Unit,
    wide: bool,
    /// 6-D readings: the rotation vector's unit (`None`: a quaternion).
    six_d: Option<Option<Unit>>,
    /// The header line (0: given on the command line).
    line: usize,
}

fn header(file: &Path, line: usize, names: &[String], model: &Model) -> Result<Header> {
    let reflectors: Vec<&str> = model.rig.gripper.iter().map(|p| p.name.as_str()).collect();
    let at = |c: usize| {
        if line == 0 {
            format!("--columns, column {}", c + 1)
        } else {
            format!("line {line}, column {}", c + 1)
        }
    };
    let robot = &model.robot;
    let n = robot.joints.len();
    let prismatic = robot.joints.iter().any(|j| j.kind == JointKind::Prismatic);
    let q = if n == 1 {
        "q1_rad".to_string()
    } else {
        format!("q1_rad..q{n}_rad")
    };
    let expected = format!(
        "the header `{}` (one row per reflector; q1_deg… for degrees, x_mm… for millimetres{}) or {q} and {}.x_m,… for each of {} (one row per pose), or {q}, x_m,y_m,z_m and qw,qx,qy,qz or rx_rad,ry_rad,rz_rad (a 6-D reading, one row per pose), optional pose, measured and reason, `-` to skip a column",
        header_of(robot),
        if prismatic {
            "; a prismatic joint's column qK_m, its travel in metres, always"
        } else {
            ""
        },
        reflectors.first().unwrap_or(&"R1"),
        reflectors.join(", ")
    );
    let (mut angle, mut length, mut rot) = (None::<Unit>, None::<Unit>, None::<Unit>);
    let mut cols = Vec::with_capacity(names.len());
    let unit_of = |slot: &mut Option<Unit>, u: Unit, c: usize, what: &str| -> Result<()> {
        match *slot {
            Some(prev) if prev != u => Err(Error::at(
                file,
                at(c),
                format!(
                    "`{}` is in {}, an earlier {what} column in {}: expected every {what} column in one unit",
                    names[c],
                    u.suffix(),
                    prev.suffix()
                ),
            )),
            _ => {
                *slot = Some(u);
                Ok(())
            }
        }
    };
    for (c, raw) in names.iter().enumerate() {
        let name = raw.trim();
        if name == "-" || name == "_" {
            cols.push(Col::Skip);
            continue;
        }
        let (base, unit) = split_unit(name);
        let col = match (base, unit) {
            ("pose", None) => Col::Pose,
            ("reflector", None) => Col::Reflector,
            ("measured", None) => Col::Measured,
            ("reason", None) => Col::Reason,
            ("qw", None) => Col::Quat(0),
            ("qx", None) => Col::Quat(1),
            ("qy", None) => Col::Quat(2),
            ("qz", None) => Col::Quat(3),
            ("rx" | "ry" | "rz", Some(u)) if u.is_angle() => {
                unit_of(&mut rot, u, c, "rotation")?;
                Col::RotVec(usize::from(base.as_bytes()[1] - b'x'))
            }
            (b, Some(u)) if b.starts_with('q') && b[1..].parse::<usize>().is_ok() => {
                let j = b[1..].parse::<usize>().unwrap_or(0);
                let Some(joint) = j.checked_sub(1).and_then(|j| robot.joints.get(j)) else {
                    return Err(Error::at(
                        file,
                        at(c),
                        format!(
                            "column `{name}` names joint {j}: robot `{}` has {n} joints, expected q1..q{n}",
                            robot.name
                        ),
                    ));
                };
                match (joint.kind, u.is_angle()) {
                    (JointKind::Revolute, true) => unit_of(&mut angle, u, c, "joint")?,
                    (JointKind::Prismatic, false) if u == Unit::M => {}
                    (kind, _) => {
                        let want = match kind {
                            JointKind::Revolute => format!("an angle, q{j}_rad or q{j}_deg"),
                            JointKind::Prismatic => {
                                format!("its travel in metres, q{j}_m, whatever the angles' unit")
                            }
                        };
                        return Err(Error::at(
                            file,
                            at(c),
                            format!(
                                "column `{name}`: joint {j} of robot `{}` is {}: expected {want}",
                                robot.name,
                                match kind {
                                    JointKind::Revolute => "revolute",
                                    JointKind::Prismatic => "prismatic",
                                }
                            ),
                        ));
                    }
                }
                Col::Joint(j - 1)
            }
            (b, Some(u)) if !u.is_angle() => {
                let axis = |a: &str| ["x", "y", "z"].iter().position(|x| *x == a);
                let col = match b.rsplit_once('.') {
                    Some((r, a)) => reflectors
                        .iter()
                        .position(|n| *n == r)
                        .zip(axis(a))
                        .map(|(k, a)| Col::Point(k, a)),
                    None => axis(b).map(Col::Coord),
                };
                if col.is_some() {
                    unit_of(&mut length, u, c, "coordinate")?;
                }
                col.unwrap_or(Col::Skip)
            }
            _ => Col::Skip,
        };
        if col == Col::Skip {
            let hint = if unit.is_none()
                && (base.starts_with('q') || ["x", "y", "z"].contains(&base) || base.contains('.'))
            {
                " (a joint or coordinate column names its unit: q1_deg, x_mm, …)"
            } else {
                ""
            };
            return Err(Error::at(
                file,
                at(c),
                format!("unknown column `{name}`{hint}: expected {expected}"),
            ));
        }
        if col != Col::Skip && cols.contains(&col) {
            return Err(Error::at(
                file,
                at(c),
                format!("column `{name}` appears twice: expected it once"),
            ));
        }
        cols.push(col);
    }
    let wide = cols.iter().any(|c| matches!(c, Col::Point(..)));
    let quat = cols.iter().any(|c| matches!(c, Col::Quat(_)));
    let rotvec = cols.iter().any(|c| matches!(c, Col::RotVec(_)));
    let six_d = quat || rotvec;
    let long = !six_d
        && cols
            .iter()
            .any(|c| matches!(c, Col::Reflector | Col::Coord(_)));
    let mut missing: Vec<String> = (0..n)
        .filter(|j| !cols.contains(&Col::Joint(*j)))
        .map(|j| format!("q{}", j + 1))
        .collect();
    if wide && long {
        return Err(Error::at(
            file,
            at(0),
            format!(
                "the header mixes the long layout (reflector, x, y, z) with the wide one (R1.x, …): expected {expected}"
            ),
        ));
    }
    if six_d {
        let mixed = if quat && rotvec {
            Some("a quaternion (qw…) and a rotation vector (rx…)")
        } else if wide {
            Some("a 6-D reading (an orientation) with the wide layout (R1.x, …)")
        } else if cols.contains(&Col::Reflector) {
            Some("a 6-D reading (an orientation) with a reflector column")
        } else {
            None
        };
        if let Some(mixed) = mixed {
            return Err(Error::at(
                file,
                at(0),
                format!("the header mixes {mixed}: expected {expected}"),
            ));
        }
        if reflectors.len() < 3 {
            return Err(Error::at(
                file,
                at(0),
                format!(
                    "a 6-D reading is read as the rig's reflectors seen from the probe: expected a rig with three reflectors or more, rig `{}` has {}",
                    model.rig.name,
                    reflectors.len()
                ),
            ));
        }
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            if !cols.contains(&Col::Coord(a)) {
                missing.push(axis.to_string());
            }
        }
        let (names, col): (&[&str], fn(usize) -> Col) = if quat {
            (&["qw", "qx", "qy", "qz"], Col::Quat)
        } else {
            (&["rx", "ry", "rz"], Col::RotVec)
        };
        for (i, n) in names.iter().enumerate() {
            if !cols.contains(&col(i)) {
                missing.push(n.to_string());
            }
        }
    } else if wide {
        for (k, r) in reflectors.iter().enumerate() {
            for (a, axis) in ["x", "y", "z"].iter().enumerate() {
                if !cols.contains(&Col::Point(k, a)) {
                    missing.push(format!("{r}.{axis}"));
                }
            }
        }
    } else {
        if !cols.contains(&Col::Pose) {
            missing.push("pose".into());
        }
        if !cols.contains(&Col::Reflector) {
            missing.push("reflector".into());
        }
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            if !cols.contains(&Col::Coord(a)) {
                missing.push(axis.to_string());
            }
        }
    }
    if !missing.is_empty() {
        return Err(Error::at(
            file,
            if line == 0 {
                "--columns".to_string()
            } else {
                format!("line {line}")
            },
            format!(
                "the header has no {} column: expected {expected}",
                missing.join(", ")
            ),
        ));
    }
    Ok(Header {
        cols,
        angle: angle.unwrap_or(Unit::Rad),
        length: length.unwrap_or(Unit::M),
        wide,
        six_d: six_d.then_some(rot),
        line,
    })
}

/// One row, read.
struct Row {
    line: usize,
    pose: Option<usize>,
    q: Pose,
    /// Long layout: the reflector's slot.
    reflector: Option<usize>,
    /// Each reflector's point (wide: all; long: the row's, at its slot), m.
    points: Vec<Option<[f64; 3]>>,
    measured: bool,
    reason: Option<String>,
}

/// As [`parse_csv`], with the column names of a file without a header line
/// (`columns`: every line is data).
pub(crate) fn parse_csv_with(
    file: &Path,
    text: &str,
    model: &Model,
    columns: Option<&[String]>,
) -> Result<Points> {
    let names: Vec<&str> = model.rig.gripper.iter().map(|p| p.name.as_str()).collect();
    let Some(tracker) = &model.rig.tracker else {
        return Err(Error::input(format!(
            "rig `{}` has no tracker: expected a tracker rig to read points",
            model.rig.name
        ))
        .in_file(file));
    };
    let text = csv_file::squeezed(text);
    let mut rows = records(file, &text);
    let head = match columns {
        Some(c) => header(file, 0, c, model)?,
        None => {
            let (line, h) = rows.next().ok_or_else(|| {
                Error::at(
                    file,
                    "line 1",
                    format!(
                        "expected the header `{}` (or give --columns), found an empty file",
                        header_of(&model.robot)
                    ),
                )
            })??;
            let names: Vec<String> = h.iter().map(str::to_string).collect();
            header(file, line, &names, model).map_err(|e| {
                e.with_hint(
                    "a file without a header line is read with --columns NAME,… (docs/tracker.md)",
                )
            })?
        }
    };
    let (to_rad, to_m) = (head.angle.to_si(), head.length.to_si());
    let mut parsed: Vec<Row> = Vec::new();
    for row in rows {
        let (line, r) = row?;
        let label = |c: usize| match &columns {
            Some(cs) => cs[c].as_str().to_string(),
            None => format!("column {}", c + 1),
        };
        let place = |c: usize| format!("line {line}, {}", label(c));
        if r.len() != head.cols.len() {
            return Err(Error::at(
                file,
                format!("line {line}"),
                format!(
                    "expected {} fields (as the header{}), found {}",
                    head.cols.len(),
                    if head.line == 0 {
                        " given by --columns"
                    } else {
                        ""
                    },
                    r.len()
                ),
            ));
        }
        let mut out = Row {
            line,
            pose: None,
            q: Pose::from_fn(model.n_joints(), |_| f64::NAN),
            reflector: None,
            points: vec![None; names.len()],
            measured: true,
            reason: None,
        };
        let mut coords: Vec<[Option<f64>; 3]> = vec![[None; 3]; names.len().max(1)];
        let mut long_xyz = [None::<f64>; 3];
        // 6-D: the orientation's fields, and the first one's column.
        let mut orient = [None::<f64>; 4];
        let mut orient_at = None;
        for (c, col) in head.cols.iter().enumerate() {
            let f = &r[c];
            let num = |what: &str| csv_file::number(file, place(c), f, what);
            // An empty coordinate is a point not seen.
            let coord = || -> Result<Option<f64>> {
                if f.is_empty() || f.eq_ignore_ascii_case("nan") {
                    Ok(None)
                } else {
                    num(&format!(
                        "a finite coordinate in {} (or empty: not seen)",
                        head.length.suffix()
                    ))
                    .map(Some)
                }
            };
            match *col {
                Col::Skip => {}
                Col::Pose => {
                    out.pose = Some(f.parse().map_err(|_| {
                        Error::at(
                            file,
                            place(c),
                            format!("expected a non-negative pose index, found `{f}`"),
                        )
                    })?)
                }
                Col::Joint(j) if model.robot.joints[j].kind == JointKind::Prismatic => {
                    out.q[j] = num("a finite joint travel in m")?;
                }
                Col::Joint(j) => {
                    let v = num(&format!("a finite joint angle in {}", head.angle.suffix()))?;
                    if head.angle == Unit::Rad && v.abs() > 2.0 * std::f64::consts::PI + 1e-9 {
                        return Err(Error::at(
                            file,
                            place(c),
                            format!(
                                "joint {} at {v} rad is past a full turn: the header says radians; if the file holds degrees, name the columns q1_deg..q{}_deg",
                                j + 1,
                                model.n_joints()
                            ),
                        ));
                    }
                    out.q[j] = v * to_rad;
                }
                Col::Reflector => {
                    let slot = names.iter().position(|n| *n == f).ok_or_else(|| {
                        Error::at(
                            file,
                            place(c),
                            format!(
                                "expected a reflector of rig `{}` ({}), found `{f}`",
                                model.rig.name,
                                names.join(", ")
                            ),
                        )
                    })?;
                    out.reflector = Some(slot);
                }
                Col::Coord(a) => long_xyz[a] = coord()?,
                Col::Quat(i) | Col::RotVec(i) => {
                    orient_at.get_or_insert(c);
                    orient[i] = if f.is_empty() || f.eq_ignore_ascii_case("nan") {
                        None
                    } else {
                        let what = match (*col, head.six_d.flatten()) {
                            (Col::RotVec(_), Some(u)) => {
                                format!("a finite rotation vector component in {}", u.suffix())
                            }
                            _ => "a finite quaternion component (or empty: not seen)".into(),
                        };
                        let v = num(&what)?;
                        if head.six_d.flatten() == Some(Unit::Rad)
                            && v.abs() > 2.0 * std::f64::consts::PI + 1e-9
                        {
                            return Err(Error::at(
                                file,
                                place(c),
                                format!(
                                    "a rotation vector component of {v} rad is past a full turn: the header says radians; if the file holds degrees, name the columns rx_deg, ry_deg, rz_deg"
                                ),
                            ));
                        }
                        Some(v)
                    };
                }
                Col::Point(k, a) => coords[k][a] = coord()?,
                Col::Measured => {
                    out.measured = match f {
                        "1" => true,
                        "0" => false,
                        _ => {
                            return Err(Error::at(
                                file,
                                place(c),
                                format!("expected 1 (measured) or 0 (not to use), found `{f}`"),
                            ));
                        }
                    }
                }
                Col::Reason => out.reason = Some(f.to_string()).filter(|s| !s.is_empty()),
            }
        }
        let point = |xyz: [Option<f64>; 3], what: &str| -> Result<Option<[f64; 3]>> {
            match xyz {
                [Some(x), Some(y), Some(z)] => {
                    let p = [x * to_m, y * to_m, z * to_m];
                    let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    let [lo, hi] = tracker.hardware.range;
                    let u = head.length.suffix();
                    if d > 1.5 * hi {
                        let fix = if head.length == Unit::M {
                            "; if the file holds millimetres, name the columns x_mm, y_mm, z_mm (or R1.x_mm, …)"
                        } else {
                            ""
                        };
                        return Err(Error::at(
                            file,
                            format!("line {line}, {what}"),
                            format!(
                                "the point is {d:.3} m from the tracker, beyond its {hi} m range: the header says {u}{fix}"
                            ),
                        ));
                    }
                    if d < 0.5 * lo {
                        let fix = if head.length == Unit::Mm {
                            "; if the file holds metres, name the columns x_m, y_m, z_m (or R1.x_m, …)"
                        } else {
                            ""
                        };
                        return Err(Error::at(
                            file,
                            format!("line {line}, {what}"),
                            format!(
                                "the point is {d:.4} m from the tracker, inside its {lo} m minimum range: the header says {u}{fix}"
                            ),
                        ));
                    }
                    Ok(Some(p))
                }
                [None, None, None] => Ok(None),
                _ => Err(Error::at(
                    file,
                    format!("line {line}, {what}"),
                    "expected x, y and z all given, or all empty (not seen)",
                )),
            }
        };
        if let Some(rot) = head.six_d {
            let p = point(long_xyz, "the probe's position")?;
            let at = place(orient_at.unwrap_or(0));
            let r = orientation(file, &at, &orient, rot)?;
            match (p, r) {
                (Some(p), Some(r)) => {
                    let p = nalgebra::Vector3::from(p);
                    for (k, g) in model.rig.gripper.iter().enumerate() {
                        out.points[k] = Some((p + r * g.xyz).into());
                    }
                }
                (None, None) => {}
                _ => {
                    return Err(Error::at(
                        file,
                        format!("line {line}"),
                        "expected the position and the orientation both given, or both empty (not seen)",
                    ));
                }
            }
        } else if head.wide {
            for (k, xyz) in coords.iter().enumerate().take(names.len()) {
                out.points[k] = point(*xyz, &format!("reflector {}", names[k]))?;
            }
        } else if let Some(k) = out.reflector {
            out.points[k] = point(long_xyz, &format!("reflector {}", names[k]))?;
        }
        parsed.push(out);
    }
    assemble(
        file,
        head.angle,
        head.wide || head.six_d.is_some(),
        parsed,
        &names,
    )
}

/// A 6-D reading's orientation from its fields (`rot`: a rotation vector's
/// unit, `None`: a quaternion, scalar first), or `None` when all are empty;
/// `at` names the first orientation column.
fn orientation(
    file: &Path,
    at: &str,
    fields: &[Option<f64>; 4],
    rot: Option<Unit>,
) -> Result<Option<nalgebra::Matrix3<f64>>> {
    let n = if rot.is_some() { 3 } else { 4 };
    let given: Vec<f64> = fields[..n].iter().flatten().copied().collect();
    if given.is_empty() {
        return Ok(None);
    }
    if given.len() < n {
        return Err(Error::at(
            file,
            at,
            "expected every orientation component given, or all empty (not seen)",
        ));
    }
    Ok(Some(match rot {
        Some(u) => {
            let v = nalgebra::Vector3::new(given[0], given[1], given[2]) * u.to_si();
            *nalgebra::Rotation3::from_scaled_axis(v).matrix()
        }
        None => {
            let q = nalgebra::Quaternion::new(given[0], given[1], given[2], given[3]);
            let norm = q.norm();
            // A unit quaternion written to six digits is within 1e-5 of norm 1.
            if (norm - 1.0).abs() > 1e-4 {
                return Err(Error::at(
                    file,
                    at,
                    format!(
                        "the quaternion (qw, qx, qy, qz) = ({}, {}, {}, {}) has norm {norm:.6}: expected a unit quaternion, scalar first",
                        given[0], given[1], given[2], given[3]
                    ),
                ));
            }
            *nalgebra::UnitQuaternion::from_quaternion(q)
                .to_rotation_matrix()
                .matrix()
        }
    }))
}

/// The rows grouped into poses: wide, one per row (index from the `pose`
/// column, else the row's place); long, one per block of equal `pose`.
fn assemble(
    file: &Path,
    angle: Unit,
    wide: bool,
    rows: Vec<Row>,
    names: &[&str],
) -> Result<Points> {
    let mut out = Points {
        index: Vec::new(),
        poses: Vec::new(),
        readings: Vec::new(),
        unmeasured: Vec::new(),
        lines: Vec::new(),
        angle_unit: angle,
    };
    let mut last: Option<usize> = None;
    let mut k = 0;
    while k < rows.len() {
        let first = &rows[k];
        let index = first.pose.unwrap_or(k);
        let mut end = k + 1;
        if !wide {
            while end < rows.len() && rows[end].pose == first.pose {
                end += 1;
            }
        }
        if let Some(prev) = last
            && index <= prev
        {
            return Err(Error::at(
                file,
                format!("line {}", first.line),
                format!(
                    "pose {index} after pose {prev}: expected each pose's rows together, in increasing order"
                ),
            ));
        }
        last = Some(index);
        let block = &rows[k..end];
        let mut points: Vec<Option<[f64; 3]>> = vec![None; names.len()];
        for r in block {
            if r.q != first.q {
                return Err(Error::at(
                    file,
                    format!("line {}", r.line),
                    format!(
                        "pose {index}'s joint angles differ from its first row's: expected one pose per index"
                    ),
                ));
            }
            if r.measured != first.measured {
                return Err(Error::at(
                    file,
                    format!("line {}", r.line),
                    format!(
                        "pose {index}'s `measured` differs from its first row's: expected one value per pose"
                    ),
                ));
            }
            for (slot, p) in r.points.iter().enumerate() {
                if let Some(p) = p
                    && points[slot].replace(*p).is_some()
                {
                    return Err(Error::at(
                        file,
                        format!("line {}", r.line),
                        format!(
                            "reflector {} appears twice in pose {index}: expected it once",
                            names[slot]
                        ),
                    ));
                }
            }
        }
        if !first.measured {
            let reason = block
                .iter()
                .find_map(|r| r.reason.clone())
                .unwrap_or_else(|| "marked not measured in the file (measured = 0)".into());
            out.unmeasured.push(Unmeasured {
                index,
                q: first.q,
                reason,
            });
        } else if points.iter().all(Option::is_none) {
            return Err(Error::at(
                file,
                format!("line {}", first.line),
                format!(
                    "pose {index} has no reflector seen: expected at least one point, or measured = 0 with a reason"
                ),
            ));
        } else {
            out.index.push(index);
            out.poses.push(first.q);
            out.lines.push(first.line);
            for p in points {
                out.readings.extend(p.unwrap_or([f64::NAN; 3]));
            }
        }
        k = end;
    }
    if out.poses.is_empty() {
        return Err(Error::at(
            file,
            "document",
            if out.unmeasured.is_empty() {
                "expected at least one pose, found only the header"
            } else {
                "expected at least one measured pose, found only poses marked measured = 0"
            },
        ));
    }
    Ok(out)
}
