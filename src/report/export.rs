//! The calibrated robot out: the identified robot as wirecal's TOML asset and
//! as URDF, the identified rig as a rig asset, and every parameter as CSV,
//! beside the report.
//!
//! The identified joint frames are `N'_j = N_j·Trans(a_j, b_j, 0)·Rx(α_j)·Ry(β_j)`
//! and `N'_7 = N_7·Trans(a_7, b_7, c_7)·Rx(α_7)·Ry(β_7)·Rz(γ_7)`: the model's
//! forward kinematics at the estimate with every error parameter zero. Each
//! link's mass, centre of mass and shapes stay where they were in its joint
//! frame, so they move with the corrected joint. The base (world) frame is the
//! one the identifier held fixed (the gauge, see `docs/robots.md`).

use crate::error::{Error, Result};
use crate::identify::Estimator;
use crate::identify::calibrate::{Run, Split};
use crate::identify::gauge::Gauge;
use crate::model::assets::{Shape, toml_degrees};
use crate::model::frame::{Frame, rot_z};
use crate::model::robot::{JointKind, Robot};
use crate::model::{Model, ParamLayout, calibrated, rig_toml};
use nalgebra::{DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

pub(crate) use crate::model::calibrated::robot as calibrated_robot;

/// Roll, pitch, yaw of `r = Rz(yaw)·Ry(pitch)·Rx(roll)`; pitch by `atan2`, so it
/// keeps full precision near ±90° (where `asin` would lose half the digits).
pub(crate) fn rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    // Yaw from the first column; roll from the rest once yaw and pitch are undone.
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let m = (rot_z(yaw) * crate::model::frame::rot_y(pitch)).transpose() * r;
    let roll = m[(2, 1)].atan2(m[(1, 1)]);
    [roll, pitch, yaw]
}

fn num(x: f64) -> String {
    // Shortest text that reads back to the same f64.
    let s = format!("{x:?}");
    if s == "-0.0" { "0.0".into() } else { s }
}

fn triple(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| num(*x)).collect();
    format!("[{}]", parts.join(", "))
}

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn origin_toml(f: &Frame) -> String {
    let p: [f64; 3] = f.p.into();
    let d = rpy(&f.r).map(toml_degrees);
    format!("{{ xyz = {}, rpy_deg = [{}] }}", triple(&p), d.join(", "))
}

/// The robot as wirecal's TOML asset (reads back with `Robot::load`).
pub fn robot_toml(robot: &Robot, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "\nname = {}", quoted(&robot.name));
    let _ = writeln!(s, "description = {}", quoted(&robot.description));
    if let Some(m) = &robot.joint_map {
        // A top-level key: before the first table.
        let e: Vec<String> = m.entries().iter().map(|e| quoted(e)).collect();
        let _ = writeln!(
            s,
            "# The controller's joints j1..j{n} to this model's q1..q{n} (docs/real-data.md).\njoint_map = [{}]",
            e.join(", "),
            n = e.len()
        );
    }
    for j in &robot.joints {
        let l = &j.link;
        let _ = writeln!(s, "\n[[joint]]\nname = {}", quoted(&j.name));
        let _ = writeln!(s, "origin = {}", origin_toml(&j.origin));
        // A prismatic joint's range is metres, under the key its kind takes.
        let _ = match j.kind {
            JointKind::Revolute => writeln!(
                s,
                "range_deg = [{}, {}]",
                toml_degrees(j.range.0),
                toml_degrees(j.range.1)
            ),
            JointKind::Prismatic => writeln!(
                s,
                "kind = \"prismatic\"\nrange_m = [{}, {}]",
                num(j.range.0),
                num(j.range.1)
            ),
        };
        let _ = writeln!(s, "[joint.link]\nmass = {}", num(l.mass));
        let _ = writeln!(s, "com = {}", triple(l.com.as_slice()));
        let _ = writeln!(s, "inertia = {}", triple(l.inertia.as_slice()));
        if l.inertia_axes != Matrix3::identity() {
            let d = rpy(&l.inertia_axes).map(toml_degrees);
            let _ = writeln!(s, "inertia_axes_rpy_deg = [{}]", d.join(", "));
        }
        let shapes: Vec<String> = l
            .shapes
            .iter()
            .map(|sh| format!("{{ {} }}", sh.to_toml_inline()))
            .collect();
        let _ = writeln!(s, "shapes = [{}]", shapes.join(",\n          "));
    }
    let _ = writeln!(s, "\n[gripper]\norigin = {}", origin_toml(&robot.gripper));
    let shapes: Vec<String> = robot
        .base_shapes
        .iter()
        .map(|sh| format!("{{ {} }}", sh.to_toml_inline()))
        .collect();
    let _ = writeln!(s, "\n[base]\nshapes = [{}]", shapes.join(",\n          "));
    s
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn v3(v: &[f64]) -> String {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" ")
}

fn origin_xml(f: &Frame) -> String {
    let p: [f64; 3] = f.p.into();
    format!(r#"<origin xyz="{}" rpy="{}"/>"#, v3(&p), v3(&rpy(&f.r)))
}

/// The rotation taking z onto `d`'s direction.
fn z_onto(d: &Vector3<f64>) -> Matrix3<f64> {
    let a = d.normalize();
    let c = a.z;
    if c < -1.0 + 1e-12 {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    }
    let vx = Vector3::z().cross(&a).cross_matrix();
    Matrix3::identity() + vx + vx * vx / (1.0 + c)
}

/// URDF `<collision>` elements for a shape (a capsule is a cylinder and two
/// spheres; a convex hull has no inline URDF form and is left out, with a comment).
fn collision_xml(shape: &Shape) -> String {
    let at = |p: &[f64; 3]| Frame {
        r: Matrix3::identity(),
        p: Vector3::from(*p),
    };
    let el = |f: &Frame, g: String| {
        format!(
            "    <collision>{}<geometry>{g}</geometry></collision>\n",
            origin_xml(f)
        )
    };
    let segment = |a: &[f64; 3], b: &[f64; 3], radius: f64| {
        let (va, vb) = (Vector3::from(*a), Vector3::from(*b));
        let f = Frame {
            r: z_onto(&(vb - va)),
            p: (va + vb) / 2.0,
        };
        el(
            &f,
            format!(
                r#"<cylinder radius="{}" length="{}"/>"#,
                num(radius),
                num((vb - va).norm())
            ),
        )
    };
    match shape {
        Shape::Sphere { center, radius } => el(
            &at(center),
            format!(r#"<sphere radius="{}"/>"#, num(*radius)),
        ),
        Shape::Cuboid {
            center,
            half_extents,
        } => el(
            &at(center),
            format!(r#"<box size="{}"/>"#, v3(&half_extents.map(|h| 2.0 * h))),
        ),
        Shape::Cylinder { a, b, radius } => segment(a, b, *radius),
        Shape::Capsule { a, b, radius } => {
            let ball = |c: &[f64; 3]| el(&at(c), format!(r#"<sphere radius="{}"/>"#, num(*radius)));
            segment(a, b, *radius) + &ball(a) + &ball(b)
        }
        Shape::Convex { points } => format!(
            "    <!-- a convex hull of {} points (from a mesh) is not written: keep your mesh -->\n",
            points.len()
        ),
    }
}

/// The robot as URDF: one link per model frame (every joint axis its frame's
/// z), joint origins the (calibrated) `N_j`, the tip link `tool` at `N_7`;
/// inertials and collisions in the link frames they had.
pub fn robot_urdf(robot: &Robot, header: &str) -> String {
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<!--\n{}\n-->\n<robot name=\"{}\">\n  <link name=\"base\">\n",
        xml(header).replace("--", "- -"),
        xml(&robot.name)
    );
    for sh in &robot.base_shapes {
        s += &collision_xml(sh);
    }
    s += "  </link>\n";
    let mut parent = "base".to_string();
    for (j, joint) in robot.joints.iter().enumerate() {
        let child = format!("link{}", j + 1);
        let _ = write!(
            s,
            "  <joint name=\"{}\" type=\"revolute\">\n    <parent link=\"{parent}\"/><child link=\"{child}\"/>\n    {}\n    <axis xyz=\"0 0 1\"/>\n    <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"0\"/>\n  </joint>\n",
            xml(&joint.name),
            origin_xml(&joint.origin),
            num(joint.range.0),
            num(joint.range.1)
        );
        let l = &joint.link;
        let i = l.inertia_axes * Matrix3::from_diagonal(&l.inertia) * l.inertia_axes.transpose();
        let _ = write!(
            s,
            "  <link name=\"{child}\">\n    <inertial>{}<mass value=\"{}\"/><inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial>\n",
            origin_xml(&Frame {
                r: Matrix3::identity(),
                p: l.com
            }),
            num(l.mass),
            num(i[(0, 0)]),
            num(i[(0, 1)]),
            num(i[(0, 2)]),
            num(i[(1, 1)]),
            num(i[(1, 2)]),
            num(i[(2, 2)])
        );
        for sh in &l.shapes {
            s += &collision_xml(sh);
        }
        s += "  </link>\n";
        parent = child;
    }
    let _ = write!(
        s,
        "  <joint name=\"tool\" type=\"fixed\">\n    <parent link=\"{parent}\"/><child link=\"tool\"/>\n    {}\n  </joint>\n  <link name=\"tool\"/>\n</robot>\n",
        origin_xml(&robot.gripper)
    );
    s
}

fn set_origin(p: &mut urdf_rs::Pose, f: &Frame) {
    p.xyz = urdf_rs::Vec3(f.p.into());
    p.rpy = urdf_rs::Vec3(rpy(&f.r));
}

/// The URDF a robot was read from, written back with the identified joint
/// origins: every link, joint, name, axis, limit, visual, collision and
/// inertial as it was (each stays where it was on its link, so meshes line
/// up), only the origins on the chain changed. The model's joint frame is the
/// URDF's turned by `A_j` (z onto the axis), so `N'_j = N_j·E_j` is the URDF
/// origin `O'_j = O_j·A_j·E_j·A_jᵀ`, about the same axis; `E_7` goes into the
/// last fixed joint before the tip, or, when the tip is the sixth joint's own
/// link, into a fixed joint to a new last link `TIP_calibrated`.
pub(crate) fn urdf_faithful(
    model: &Model,
    chain: &crate::model::urdf::UrdfChain,
    x: &DVector<f64>,
    gauge: &Gauge,
    header: &str,
) -> crate::error::Result<String> {
    let mut doc = chain.doc.clone();
    for (j, (index, a)) in chain.moving.iter().enumerate() {
        // A prismatic joint's frame carries its axis and zero offset; the
        // travel's scale has no place in a URDF (`calibrated::robot` warns).
        let mut e = if model.layout.is_prismatic(j) {
            model.layout.joint_motion(&Frame::identity(), x, j, 0.0)
        } else {
            ParamLayout::joint_error(&Frame::identity(), x, j)
        };
        if j == 0 {
            // The base motion `T` on `N_1·E_1` is `N_1·(N_1⁻¹·T·N_1)·E_1`.
            let n1 = model.robot.joints[0].origin;
            e = n1.inverse().mul(&gauge.base).mul(&n1).mul(&e);
        }
        let turned = Frame {
            r: a * e.r * a.transpose(),
            p: a * e.p,
        };
        let joint = &mut doc.joints[*index];
        let o = Frame::from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0).mul(&turned);
        set_origin(&mut joint.origin, &o);
    }
    let e7 = ParamLayout::gripper_error(&Frame::identity(), x, chain.moving.len())
        .mul(&gauge.tool_motion());
    match chain.last_fixed {
        Some(k) => {
            let joint = &mut doc.joints[k];
            let o = Frame::from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0).mul(&e7);
            set_origin(&mut joint.origin, &o);
        }
        None => {
            let link = format!("{}_calibrated", chain.tip);
            let mut joint = urdf_rs::Joint {
                name: format!("{link}_joint"),
                joint_type: urdf_rs::JointType::Fixed,
                origin: urdf_rs::Pose::default(),
                parent: urdf_rs::LinkName {
                    link: chain.tip.clone(),
                },
                child: urdf_rs::LinkName { link: link.clone() },
                axis: urdf_rs::Axis::default(),
                limit: urdf_rs::JointLimit::default(),
                calibration: None,
                dynamics: None,
                mimic: None,
                safety_controller: None,
            };
            set_origin(&mut joint.origin, &e7);
            doc.joints.push(joint);
            doc.links.push(urdf_rs::Link {
                name: link,
                inertial: urdf_rs::Inertial::default(),
                visual: Vec::new(),
                collision: Vec::new(),
            });
        }
    }
    let body = urdf_rs::write_to_string(&doc).map_err(|e| {
        crate::error::Error::output("URDF encoding of the calibrated robot failed", e)
    })?;
    Ok(format!(
        "<?xml version=\"1.0\"?>\n<!--\n{}\n-->\n{body}\n",
        xml(header).replace("--", "- -")
    ))
}

/// `calibrated-robot.urdf` for the estimate `x` in `gauge`: a robot read
/// from URDF goes back out as that URDF with the identified joint origins
/// (names, meshes and every element kept; see `urdf_faithful`); any other
/// robot in wirecal's own layout ([`robot_urdf`]), as is a URDF whose
/// document cannot be encoded again (the header then says why).
pub fn calibrated_urdf(model: &Model, x: &DVector<f64>, gauge: &Gauge, header: &str) -> String {
    let mut robot = calibrated_robot(model, x);
    gauge.apply(&mut robot);
    match &model.robot.urdf {
        Some(chain) => {
            let kept = format!(
                "{header}\nThe input URDF with the identified joint origins; every link, joint, visual, collision and inertial is as it was on its link."
            );
            urdf_faithful(model, chain, x, gauge, &kept).unwrap_or_else(|e| {
                robot_urdf(
                    &robot,
                    &format!("{header}\nWritten in wirecal's own link layout: {e}"),
                )
            })
        }
        None => robot_urdf(&robot, header),
    }
}

/// `parameters.csv`: every parameter of the model, estimated or held at
/// nominal (`name,nominal,estimate,sigma,unit,status,prior,predicted_sigma`;
/// σ empty where held, the predicted σ empty where a gauge holds it; status
/// `identified`, `held_gauge` or `held_weak`: [`crate::identify::Status`]).
pub(crate) fn parameters_csv(model: &Model, run: &Run) -> String {
    let mut s = String::from("name,nominal,estimate,sigma,unit,status,prior,predicted_sigma\n");
    for (i, row) in run.parameters.iter().enumerate() {
        let unit = model.layout.kind(i).unit();
        let c = &row.choice;
        let _ = writeln!(
            s,
            "{},{},{},{},{unit},{},{},{}",
            row.name,
            num(row.nominal),
            num(row.estimate),
            row.sigma.map_or(String::new(), num),
            c.status.name(),
            num(c.prior),
            c.predicted_sigma.map_or(String::new(), num)
        );
    }
    s
}

/// Which model to export (`[outputs] export` in a scenario): a split by its
/// calibration-set size and an estimator; each absent one by [`choose`]'s rule.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExportChoice {
    /// The calibration-set size asked for (a size beyond the measured poses
    /// is the split of every measured pose, as the splits themselves shrink).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<usize>,
    /// The estimator.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<Estimator>,
}

/// The model a report exports, and why that one.
#[derive(Debug, Clone, Serialize)]
pub struct Exported {
    /// Index of the split in the report's `splits`.
    pub split: usize,
    /// Its calibration and control poses.
    pub calibration_poses: usize,
    /// Its control poses.
    pub control_poses: usize,
    /// Index of the run in the split's `runs`.
    pub run: usize,
    /// Its estimator.
    pub method: Estimator,
    /// Why this one, a sentence.
    pub reason: String,
    /// The base and tool frames it is exported in ([`crate::identify::gauge`];
    /// `None`: the calibration poses do not fix them, and the identifier's
    /// own frames are exported).
    pub gauge: Option<Gauge>,
}

/// The model to export from `splits` as `choice` asks: the split of the
/// largest calibration set unless one is named; the estimator named, else,
/// where the split has control poses, the one with the lowest E_T on them
/// (what no estimate was fitted to), else the iterated EKF (its prior holds
/// what the readings leave loose), else the split's first. `None` without a
/// run; an error when the named split or estimator is not in the report.
pub fn choose(splits: &[Split], choice: &ExportChoice) -> Result<Option<Exported>> {
    let Some(last) = splits.iter().max_by_key(|s| s.calibration_poses) else {
        return Ok(None);
    };
    let measured = last.calibration_poses + last.control_poses;
    let (split, by_size) = match choice.split {
        Some(n) => {
            let want = n.min(measured);
            let k = splits
                .iter()
                .position(|s| s.calibration_poses == want)
                .ok_or_else(|| {
                    Error::input(format!(
                        "outputs.export.split = {n}: expected the calibration-set size of one of the splits ({})",
                        splits
                            .iter()
                            .map(|s| s.calibration_poses.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })?;
            (k, "the split asked for in outputs.export")
        }
        None => {
            let k = splits
                .iter()
                .rposition(|s| s.calibration_poses == last.calibration_poses)
                .unwrap_or(0);
            (k, "the largest calibration set")
        }
    };
    let sp = &splits[split];
    if sp.runs.is_empty() {
        return Ok(None);
    }
    let (run, why) = match choice.method {
        Some(m) => {
            let k = sp.runs.iter().position(|r| r.method == m).ok_or_else(|| {
                Error::input(format!(
                    "outputs.export.method = {m}: expected one of the estimators run ({})",
                    sp.runs
                        .iter()
                        .map(|r| r.method.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            (k, "the estimator asked for in outputs.export".to_string())
        }
        None => {
            let control = sp
                .runs
                .iter()
                .enumerate()
                .filter_map(|(k, r)| Some((k, r.control?.rms)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let ekf = sp
                .runs
                .iter()
                .position(|r| r.method == Estimator::IteratedEkf);
            if sp.runs.len() == 1 {
                (0, "the only estimator run".to_string())
            } else if let Some((k, _)) = control {
                (k, "the lowest E_T on the control poses".to_string())
            } else if let Some(k) = ekf {
                (
                    k,
                    "no control poses to judge by, so the iterated EKF, whose prior holds what the readings leave loose"
                        .to_string(),
                )
            } else {
                (
                    0,
                    "no control poses and no iterated EKF, so the first estimator run".to_string(),
                )
            }
        }
    };
    Ok(Some(Exported {
        split,
        calibration_poses: sp.calibration_poses,
        control_poses: sp.control_poses,
        run,
        method: sp.runs[run].method,
        reason: format!("{by_size}; {why}"),
        gauge: sp.runs[run].gauge,
    }))
}

/// The robot `run` exports: its estimate's joint frames, the base and tool
/// in its gauge ([`Run::gauge`]; the identifier's own where there is none).
/// `model` is the model of the run's layout.
pub(crate) fn exported_robot(model: &Model, run: &Run) -> Robot {
    let mut robot = calibrated_robot(model, &run.estimate.params);
    gauge_of(run).apply(&mut robot);
    robot
}

/// The gauge `run` is exported in: no motion where the calibration poses
/// did not fix one.
fn gauge_of(run: &Run) -> Gauge {
    run.gauge.unwrap_or_else(Gauge::identity)
}

/// The files for `run` (a report exports the one [`choose`] picks), whose
/// robot is `robot` ([`exported_robot`]): `calibrated-robot.toml`,
/// `calibrated-robot.urdf`, `calibrated-rig.toml` (wire rigs),
/// `parameters.csv`.
pub(crate) fn files(
    model: &Model,
    run: &Run,
    robot: &Robot,
) -> Result<Vec<(&'static str, String)>> {
    // A run that estimated sensor gains or joint compliances has them after
    // the model's parameters.
    let extended = model.clone().with_extensions(&run.estimate.layout);
    let model = &extended;
    let gauge = gauge_of(run);
    let mut rig = calibrated::rig(model, &run.estimate.params);
    gauge.apply_rig(&mut rig);
    let by = format!(
        "as identified by wirecal {} ({})",
        env!("CARGO_PKG_VERSION"),
        run.method
    );
    let header = format!(
        "{} {by}.\n{}{}",
        model.robot.name,
        match &run.gauge {
            Some(g) => format!(
                "Its base and tool frames deviate from the nominal robot's as little as the data allow (the minimum-deviation gauge over the {} calibration poses: the tool {:.3} mm and {:.3} mrad RMS from the nominal tool, {:.3} mm and {:.3} mrad as identified): see docs/robots.md.",
                g.poses,
                g.after[0] * 1e3,
                g.after[1] * 1e3,
                g.before[0] * 1e3,
                g.before[1] * 1e3
            ),
            None => "The base frame is the frame the identifier held fixed (the calibration poses do not fix a gauge): see docs/robots.md.".to_string(),
        },
        if model.layout.joint_compliance {
            "\nThe identified joint compliances (c1 …) are in parameters.csv: this format has no stiffness."
        } else {
            ""
        }
    );
    let rig_header = format!(
        "Rig {} {by}: nozzle holes, wire ends and zero offsets (the readings at home).\n\
         Its frames are the calibrated robot's (the gauge): see docs/robots.md.{}",
        model.rig.name,
        if model.layout.sensor_gain {
            "\nThe identified sensor gains (gain1 …) are in parameters.csv: this format has no scale."
        } else {
            ""
        }
    );
    let mut files = vec![
        ("calibrated-robot.toml", robot_toml(robot, &header)),
        (
            "calibrated-robot.urdf",
            calibrated_urdf(model, &run.estimate.params, &gauge, &header),
        ),
    ];
    let rig_header = if model.rig.tracker.is_some() {
        format!(
            "Rig {} {by}: the tracker's pose and the reflectors.\n\
             Its frames are the calibrated robot's (the gauge): see docs/robots.md.",
            model.rig.name
        )
    } else {
        rig_header
    };
    files.push(("calibrated-rig.toml", rig_toml::to_toml(&rig, &rig_header)?));
    files.push(("parameters.csv", parameters_csv(model, run)));
    Ok(files)
}
