//! The nominal robot: joint frames `N_j`, joint ranges, link inertia and shapes.

use crate::error::{Error, Result};
use crate::model::assets::{self, Shape, Source};
use crate::model::frame::Frame;
use crate::model::joint_map::JointMap;
use crate::model::urdf::{self, UrdfOptions};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::path::Path;

/// Number of revolute joints of the arms the bench, planner, logs and
/// scenarios take (a 6R arm).
pub const JOINTS: usize = 6;

/// The most joints the model, kinematics and identifiability take
/// ([`Robot::parse_serial`]).
pub const MAX_JOINTS: usize = 12;

/// A nominal serial robot of 1 to [`MAX_JOINTS`] joints (paper §II, "second option").
#[derive(Debug, Clone)]
pub struct Robot {
    /// Name from the asset.
    pub name: String,
    /// Free text from the asset (where the numbers come from).
    pub description: String,
    /// The joints, base to wrist.
    pub joints: Vec<Joint>,
    /// `N_7`: nominal transform from the last joint frame to the gripper frame.
    pub gripper: Frame,
    /// Collision shapes of the fixed base, in the world frame.
    pub base_shapes: Vec<Shape>,
    /// What loading had to work around (a URDF mesh not found, …), one sentence each.
    pub warnings: Vec<String>,
    /// The URDF it was read from, if any: the export writes that document back
    /// with the identified joint origins.
    pub urdf: Option<std::sync::Arc<urdf::UrdfChain>>,
    /// How the controller's joint readings map to this model's joints, when
    /// they differ (FANUC's J2/J3 coupling: [`JointMap`]).
    pub joint_map: Option<JointMap>,
}

/// What a joint does about its frame's z axis: turn (`Rz(q)`, `q` in
/// radians) or slide (`Trans(0, 0, q)`, `q` in metres).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Turns about z; its joint value is an angle, rad.
    #[default]
    Revolute,
    /// Slides along z; its joint value is a travel, m.
    Prismatic,
}

impl JointKind {
    /// `f·Rz(q)` for a revolute joint, `f·Trans(0, 0, q)` for a prismatic one.
    pub(crate) fn moved(self, f: &Frame, q: f64) -> Frame {
        match self {
            JointKind::Revolute => f.rotate_z(q),
            JointKind::Prismatic => f.translate(&Vector3::new(0.0, 0.0, q)),
        }
    }

    /// The unit of the joint's value: `rad` or `m`.
    pub fn unit(self) -> &'static str {
        match self {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => "m",
        }
    }

    /// A joint value as a message shows it: degrees (`12.500°`) or metres (`0.2500 m`).
    pub(crate) fn show(self, v: f64) -> String {
        match self {
            JointKind::Revolute => format!("{:.3}°", v.to_degrees()),
            JointKind::Prismatic => format!("{v:.4} m"),
        }
    }

    /// A joint range as a message shows it: `[-170.000°, 170.000°]` or `[-0.1000 m, 0.2200 m]`.
    pub(crate) fn show_range(self, (lo, hi): (f64, f64)) -> String {
        format!("[{}, {}]", self.show(lo), self.show(hi))
    }
}

/// One joint (revolute or prismatic) and the link it moves.
#[derive(Debug, Clone)]
pub struct Joint {
    /// Name (`q1` …).
    pub name: String,
    /// Revolute or prismatic: its value is an angle (rad) or a travel (m).
    pub kind: JointKind,
    /// `N_j`: nominal transform from the previous link to a frame whose z is
    /// this joint's axis (of rotation, or of travel).
    pub origin: Frame,
    /// Joint range `[min, max]`: radians for a revolute joint, metres for a
    /// prismatic one.
    pub range: (f64, f64),
    /// Mass properties and shapes of the link this joint moves.
    pub link: Link,
}

/// Mass properties and collision shapes of a link, in its joint frame.
#[derive(Debug, Clone)]
pub struct Link {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, m.
    pub com: Vector3<f64>,
    /// Principal moments of inertia about the centre of mass, along `inertia_axes`, kg·m².
    pub inertia: Vector3<f64>,
    /// The principal axes in the joint frame (columns; a rotation). The TOML asset's are the frame axes.
    pub inertia_axes: Matrix3<f64>,
    /// Collision shapes.
    pub shapes: Vec<Shape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    name: String,
    #[serde(default)]
    description: String,
    joint: Vec<RawJoint>,
    gripper: RawGripper,
    #[serde(default)]
    base: Option<RawBase>,
    /// The controller's joints to the model's ([`JointMap`]).
    #[serde(default)]
    joint_map: Option<JointMap>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOrigin {
    xyz: [f64; 3],
    rpy_deg: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    name: String,
    /// `revolute` (the default) or `prismatic`.
    #[serde(default)]
    kind: JointKind,
    origin: RawOrigin,
    /// A revolute joint's range, degrees.
    #[serde(default)]
    range_deg: Option<[f64; 2]>,
    /// A prismatic joint's range, metres.
    #[serde(default)]
    range_m: Option<[f64; 2]>,
    link: RawLink,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
    /// The principal axes' orientation in the joint frame, when not the frame's own.
    #[serde(default)]
    inertia_axes_rpy_deg: Option<[f64; 3]>,
    #[serde(default)]
    shapes: Vec<Shape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGripper {
    origin: RawOrigin,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBase {
    #[serde(default)]
    shapes: Vec<Shape>,
}

impl RawOrigin {
    fn frame(&self, src: &Source, key: &str) -> Result<Frame> {
        assets::finite(&src.path, &format!("{key}.xyz"), &self.xyz)?;
        assets::finite(&src.path, &format!("{key}.rpy_deg"), &self.rpy_deg)?;
        Ok(Frame::from_xyz_rpy(
            self.xyz,
            self.rpy_deg.map(f64::to_radians),
        ))
    }
}

impl Robot {
    /// The nominal gripper frame `Π_j [N_j·Rz(q_j)]·N_7` (every error
    /// parameter zero; `Trans(0, 0, q_j)` for a prismatic joint).
    pub fn nominal_tool(&self, q: &[f64]) -> Frame {
        let mut f = Frame::identity();
        for (joint, qj) in self.joints.iter().zip(q) {
            f = joint.kind.moved(&f.mul(&joint.origin), *qj);
        }
        f.mul(&self.gripper)
    }

    /// Loads a built-in robot by name, a robot TOML file by path, or a URDF
    /// file (`.urdf`, tip the last link, meshes beside it; see [`crate::model::urdf`]):
    /// a serial arm of 1 to [`MAX_JOINTS`] revolute or prismatic joints, as
    /// [`Robot::parse_serial`] and [`urdf::parse_serial`] read them.
    pub fn load(name_or_path: &str) -> Result<Robot> {
        Robot::load_with(name_or_path, &UrdfOptions::default())
    }

    /// As [`Robot::load`], a URDF read with `options` (its tip link, where
    /// `package://` resolves). Options given for a TOML asset are an error
    /// (place `tip` or `package_path`), not ignored; so is a package path
    /// that is not a folder.
    pub fn load_with(name_or_path: &str, options: &UrdfOptions) -> Result<Robot> {
        if urdf::is_urdf(name_or_path) {
            let path = Path::new(name_or_path);
            let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
            return urdf::parse_serial(path, &text, &check_options(options)?);
        }
        let src = assets::source(name_or_path, assets::BUILTIN_ROBOTS, "robots")?;
        Robot::from_source(&src, options)
    }

    /// A robot from an asset's text already read: URDF when `src.path` says
    /// so (read with `options`), wirecal's TOML otherwise; any serial arm
    /// (as [`Robot::load`]).
    pub(crate) fn from_source(src: &Source, options: &UrdfOptions) -> Result<Robot> {
        if urdf::is_urdf(&src.path.to_string_lossy()) {
            return urdf::parse_serial(&src.path, &src.text, &check_options(options)?);
        }
        not_urdf_options(src, options)?;
        Robot::parse_serial(src)
    }

    /// Parses and validates a robot asset: a 6R arm (what the bench, the
    /// planner and the scenarios take; a prismatic joint is refused).
    pub fn parse(src: &Source) -> Result<Robot> {
        Robot::parse_raw(src, JOINTS..=JOINTS).map_err(|e| assets::with_location(e, &src.text))
    }

    /// As [`Robot::parse`], a serial arm of 1 to [`MAX_JOINTS`] revolute or
    /// prismatic joints (`kind = "prismatic"`, its `range_m` in metres): what
    /// the model, the kinematics and
    /// [`crate::identify::identifiable`] take (the bench, planner, logs and
    /// scenarios still take 6R arms only).
    pub fn parse_serial(src: &Source) -> Result<Robot> {
        Robot::parse_raw(src, 1..=MAX_JOINTS).map_err(|e| assets::with_location(e, &src.text))
    }

    fn parse_raw(src: &Source, counts: std::ops::RangeInclusive<usize>) -> Result<Robot> {
        let raw: RawRobot = assets::parse_toml(&src.path, &src.text)?;
        if !counts.contains(&raw.joint.len()) {
            let expected = if counts.start() == counts.end() {
                format!("{JOINTS} [[joint]] tables (a 6R arm)")
            } else {
                format!("{} to {} [[joint]] tables", counts.start(), counts.end())
            };
            return Err(Error::at(
                &src.path,
                "joint",
                format!("expected {expected}, found {}", raw.joint.len()),
            ));
        }
        let mut joints = Vec::with_capacity(raw.joint.len());
        for (j, rj) in raw.joint.iter().enumerate() {
            let key = format!("joint[{j}]");
            let origin = rj.origin.frame(src, &format!("{key}.origin"))?;
            let (lo, hi) = raw_range(src, &key, rj, counts.start() == counts.end())?;
            let l = &rj.link;
            assets::finite(&src.path, &format!("{key}.link.mass"), &[l.mass])?;
            assets::finite(&src.path, &format!("{key}.link.com"), &l.com)?;
            assets::finite(&src.path, &format!("{key}.link.inertia"), &l.inertia)?;
            if let Some(d) = &l.inertia_axes_rpy_deg {
                assets::finite(&src.path, &format!("{key}.link.inertia_axes_rpy_deg"), d)?;
            }
            if l.mass <= 0.0 {
                return Err(Error::at(
                    &src.path,
                    format!("{key}.link.mass"),
                    format!("expected a positive mass in kg, found {}", l.mass),
                ));
            }
            let [ix, iy, iz] = l.inertia;
            if ix <= 0.0 || iy <= 0.0 || iz <= 0.0 || ix + iy < iz || iy + iz < ix || iz + ix < iy {
                return Err(Error::at(
                    &src.path,
                    format!("{key}.link.inertia"),
                    format!(
                        "expected positive principal moments obeying the triangle inequality, found {:?}",
                        l.inertia
                    ),
                ));
            }
            for (s, shape) in l.shapes.iter().enumerate() {
                shape.validate(&src.path, &format!("{key}.link.shapes[{s}]"))?;
            }
            joints.push(Joint {
                name: rj.name.clone(),
                kind: rj.kind,
                origin,
                range: (lo, hi),
                link: Link {
                    mass: l.mass,
                    com: Vector3::from(l.com),
                    inertia: Vector3::from(l.inertia),
                    inertia_axes: l.inertia_axes_rpy_deg.map_or(Matrix3::identity(), |d| {
                        Frame::from_xyz_rpy([0.0; 3], d.map(f64::to_radians)).r
                    }),
                    shapes: l.shapes.clone(),
                },
            });
        }
        if let Some(m) = &raw.joint_map {
            m.check_count(&raw.name, joints.len())
                .map_err(|e| e.in_file(&src.path).with_place("joint_map"))?;
        }
        let gripper = raw.gripper.origin.frame(src, "gripper.origin")?;
        let base_shapes = raw.base.map(|b| b.shapes).unwrap_or_default();
        for (s, shape) in base_shapes.iter().enumerate() {
            shape.validate(&src.path, &format!("base.shapes[{s}]"))?;
        }
        Ok(Robot {
            name: raw.name,
            description: raw.description,
            joints,
            gripper,
            base_shapes,
            warnings: Vec::new(),
            urdf: None,
            joint_map: raw.joint_map,
        })
    }

    /// Joint ranges, one per joint: radians, metres for a prismatic joint.
    pub fn ranges(&self) -> Vec<(f64, f64)> {
        self.joints.iter().map(|j| j.range).collect()
    }

    /// The prismatic joints, 0-based, ascending (what a rig for this robot
    /// lists in [`crate::model::Rig::prismatic_joints`]).
    pub fn prismatic_joints(&self) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].kind == JointKind::Prismatic)
            .collect()
    }
}

/// Joint `rj`'s range in the model's units (rad, or m for a prismatic
/// joint), from the key its kind takes (`range_deg`, `range_m`); `six_r`:
/// the 6R reading, which takes revolute joints only.
fn raw_range(src: &Source, key: &str, rj: &RawJoint, six_r: bool) -> Result<(f64, f64)> {
    let (wanted, name, other, unit, kind) = match rj.kind {
        JointKind::Revolute => (
            rj.range_deg,
            "range_deg",
            rj.range_m.map(|_| "range_m"),
            "degrees",
            "revolute",
        ),
        JointKind::Prismatic => (
            rj.range_m,
            "range_m",
            rj.range_deg.map(|_| "range_deg"),
            "metres",
            "prismatic",
        ),
    };
    if six_r && rj.kind == JointKind::Prismatic {
        return Err(Error::at(
            &src.path,
            format!("{key}.kind"),
            "expected a revolute joint (a 6R arm: what the bench, the planner and the scenarios take), found a prismatic one (the model, the kinematics and the identifier read it as a serial arm)",
        ));
    }
    if let Some(other) = other {
        return Err(Error::at(
            &src.path,
            format!("{key}.{other}"),
            format!("expected `{name}` ({unit}) for a {kind} joint, found `{other}`"),
        ));
    }
    let Some([lo, hi]) = wanted else {
        return Err(Error::at(
            &src.path,
            format!("{key}.{name}"),
            format!("expected the joint's range [min, max] in {unit}, found none"),
        ));
    };
    assets::interval(&src.path, &format!("{key}.{name}"), lo, hi)?;
    Ok(match rj.kind {
        JointKind::Revolute => (lo.to_radians(), hi.to_radians()),
        JointKind::Prismatic => (lo, hi),
    })
}

/// The options, once every package path is checked to be a folder.
fn check_options(options: &UrdfOptions) -> Result<UrdfOptions> {
    if let Some(dir) = options.package_path.iter().find(|d| !d.is_dir()) {
        return Err(Error::at(
            dir,
            "package_path",
            "expected a folder holding ROS packages (package://NAME/… is looked up as FOLDER/NAME/…), found none there",
        ));
    }
    Ok(options.clone())
}

/// URDF options given for a TOML robot asset: an error, not a silent no-op.
fn not_urdf_options(src: &Source, options: &UrdfOptions) -> Result<()> {
    let place = if options.tip.is_some() {
        "tip"
    } else if !options.package_path.is_empty() {
        "package_path"
    } else {
        return Ok(());
    };
    Err(Error::at(
        &src.path,
        place,
        "expected a URDF robot asset (a .urdf file): a tip link and package paths apply to URDF only, and this is a wirecal TOML asset",
    ))
}
