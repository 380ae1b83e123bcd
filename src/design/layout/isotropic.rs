//! Synthesis of the isotropic layout (paper §III.C, after Fassi & Legnani's
//! isotropic hexapod with two terns of legs), in closed form.
//!
//! Three gripper points `G_k` sit at 120° on a circle of radius `ρ` in the
//! gripper's xy plane; two wires leave each. With `n` the gripper z axis and
//! `e_r`, `e_t` the radial and tangential directions of `G_k`, the two wires of
//! `G_k` run along
//!
//! `u± = (±(√(3/2)·e_r + h·√(1/2)·e_t) + n) / √3`   (`h = ±1` the handedness).
//!
//! A wire's row of `J` is `[uᵀ, (g×u)ᵀ]` with `g = ρ·e_r`, and
//! `g×u = ρ·((u·e_t)·n − (n·u)·e_t)`. The six lines form two terns with
//! three-fold symmetry about `n`, so every in-plane vector term averages out
//! and each block of `JᵀJ` is isotropic in the plane; the mirror pair (the
//! `±`) cancels the terms odd in the in-plane part. What is left: the
//! translation block needs `Σ(n·u)² = 2` over the six wires (each
//! `n·u = 1/√3`, 54.7° from `n`), the rotation block `Σ(u·e_t)² = 1` (each
//! `(u·e_t)² = 1/6`, 30° off radial), and then
//! `JᵀJ = diag(2, 2, 2, ρ², ρ², ρ²)` exactly, about the gripper origin
//! (tests/it/layout.rs checks it against finite differences of the wire lengths).
//!
//! A wire's Jacobian row depends only on its line, not on where along it the
//! nozzle sits, so each nozzle is placed where its line meets the frame plane
//! `x = distance` (robot base frame): isotropy holds whatever the plane. The
//! pattern's free rotation about `n` (the phase) and the handedness are chosen
//! to give the smallest frame that meets the constraints.

use super::{Isotropy, numbered};
use crate::error::{Error, Result};
use crate::model::assets::Shape;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::rig::{Layout, Rig, Sensor, SensorHardware};
use crate::model::rig_toml as asset;
use crate::model::robot::Robot;
use nalgebra::Vector3;

/// Phase steps searched over the pattern's 120° period.
const PHASE_STEPS: usize = 1200;

/// What to synthesise: the workspace point and the frame constraints.
#[derive(Debug, Clone)]
pub struct IsotropicSpec {
    /// Asset name.
    pub name: String,
    /// The workspace point: the joint pose where the layout is isotropic,
    /// one value per joint of the robot (degrees; metres for a prismatic
    /// joint); also the rig's home.
    pub pose_deg: Vec<f64>,
    /// The nozzle plane: `x = distance` in the robot base frame, m.
    pub distance: f64,
    /// Radius of the gripper-point circle, m.
    pub radius: f64,
    /// Largest outer width (along y) of the frame, m.
    pub max_width: Option<f64>,
    /// Largest outer height (along z) of the frame, m.
    pub max_height: Option<f64>,
    /// Lowest height a nozzle may have (the floor), m.
    pub min_z: Option<f64>,
    /// Usable wire extension of the sensors, m.
    pub range: (f64, f64),
    /// Half size of the frame's square tubes, m.
    pub tube: f64,
    /// Clearance from the nozzles to the inner edge of the frame, m.
    pub margin: f64,
}

impl Default for IsotropicSpec {
    fn default() -> Self {
        IsotropicSpec {
            name: "isotropic-synth".into(),
            pose_deg: vec![0.0; 6],
            distance: 1.37,
            radius: 0.10,
            max_width: None,
            max_height: None,
            min_z: None,
            range: (0.05, 2.0),
            tube: 0.025,
            margin: 0.05,
        }
    }
}

/// A synthesised isotropic rig.
#[derive(Debug, Clone)]
pub struct Synthesis {
    /// The rig, as parsed back from [`Synthesis::text`].
    pub rig: Rig,
    /// The asset text.
    pub text: String,
    /// `JᵀJ` at the workspace point, computed from the parsed rig.
    pub isotropy: Isotropy,
    /// The pattern's rotation about the gripper z axis (of `G1` from the gripper x axis), rad.
    pub phase: f64,
    /// Handedness of the wire pairs, ±1.
    pub handedness: f64,
    /// Outer frame size (width along y, height along z), m.
    pub frame_size: (f64, f64),
    /// Wire lengths at the workspace point, m.
    pub lengths: Vec<f64>,
}

/// The nozzles of one candidate pattern: world points and wire lengths.
struct Candidate {
    phase: f64,
    handedness: f64,
    gripper: Vec<Vector3<f64>>,
    nozzles: Vec<Vector3<f64>>,
    lengths: Vec<f64>,
}

impl Candidate {
    fn new(tool: &Frame, spec: &IsotropicSpec, phase: f64, handedness: f64) -> Option<Candidate> {
        let (a, b) = ((1.5f64).sqrt(), (0.5f64).sqrt());
        let n = Vector3::z();
        let mut gripper = Vec::with_capacity(3);
        let mut nozzles = Vec::with_capacity(6);
        let mut lengths = Vec::with_capacity(6);
        for k in 0..3 {
            let angle = phase + std::f64::consts::TAU * k as f64 / 3.0;
            let (s, c) = angle.sin_cos();
            let (er, et) = (Vector3::new(c, s, 0.0), Vector3::new(-s, c, 0.0));
            let g = er * spec.radius;
            let p = tool.point(&g);
            for sign in [1.0, -1.0] {
                let u_local = ((er * a + et * (handedness * b)) * sign + n) / 3f64.sqrt();
                let u = tool.r * u_local;
                if u.x <= 1e-9 {
                    return None;
                }
                let t = (spec.distance - p.x) / u.x;
                if t < spec.range.0 || t > spec.range.1 {
                    return None;
                }
                nozzles.push(p + u * t);
                lengths.push(t);
            }
            gripper.push(g);
        }
        Some(Candidate {
            phase,
            handedness,
            gripper,
            nozzles,
            lengths,
        })
    }

    /// The nozzles' extent in the frame plane: (y min, y max, z min, z max).
    fn extent(&self) -> (f64, f64, f64, f64) {
        self.nozzles.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(a, b, c, d), p| (a.min(p.y), b.max(p.y), c.min(p.z), d.max(p.z)),
        )
    }

    fn frame_size(&self, spec: &IsotropicSpec) -> (f64, f64) {
        let (y0, y1, z0, z1) = self.extent();
        let pad = 2.0 * (spec.margin + 2.0 * spec.tube);
        (y1 - y0 + pad, z1 - z0 + pad)
    }

    fn fits(&self, spec: &IsotropicSpec) -> bool {
        let (w, h) = self.frame_size(spec);
        let (_, _, z0, _) = self.extent();
        spec.max_width.is_none_or(|m| w <= m)
            && spec.max_height.is_none_or(|m| h <= m)
            && spec.min_z.is_none_or(|m| z0 >= m)
    }
}

fn check(spec: &IsotropicSpec) -> Result<()> {
    let bad = |field: &str, what: &str, v: f64| {
        Err(Error::input(format!(
            "isotropic layout: {field}: expected {what}, found {v}"
        )))
    };
    if !spec.distance.is_finite() {
        return bad("distance", "a finite x coordinate in metres", spec.distance);
    }
    for (field, v) in [("radius", spec.radius), ("tube", spec.tube)] {
        if !(v.is_finite() && v > 0.0) {
            return bad(field, "a positive length in metres", v);
        }
    }
    if !(spec.margin.is_finite() && spec.margin >= 0.0) {
        return bad("margin", "a non-negative length in metres", spec.margin);
    }
    for (field, v) in [
        ("max_width", spec.max_width),
        ("max_height", spec.max_height),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return bad(field, "a positive length in metres", v);
        }
    }
    if let Some(v) = spec.min_z
        && !v.is_finite()
    {
        return bad("min_z", "a finite height in metres", v);
    }
    if let Some(v) = spec.pose_deg.iter().find(|v| !v.is_finite()) {
        return bad("pose", "finite joint angles in degrees", *v);
    }
    let (lo, hi) = spec.range;
    if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
        return Err(Error::input(format!(
            "isotropic layout: range: expected 0 ≤ min < max in metres, found [{lo}, {hi}]"
        )));
    }
    Ok(())
}

/// Synthesises the isotropic rig for `robot` under `spec`.
pub fn synthesise(robot: &Robot, spec: &IsotropicSpec) -> Result<Synthesis> {
    check(spec)?;
    let q = super::pose_of(robot, &spec.pose_deg, "isotropic layout")?;
    let tool = robot.nominal_tool(&q);
    let mut best: Option<(f64, Candidate)> = None;
    let mut reachable = 0usize;
    let mut smallest = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for handedness in [1.0, -1.0] {
        for step in 0..PHASE_STEPS {
            let phase = std::f64::consts::TAU / 3.0 * step as f64 / PHASE_STEPS as f64;
            let Some(c) = Candidate::new(&tool, spec, phase, handedness) else {
                continue;
            };
            reachable += 1;
            let (w, h) = c.frame_size(spec);
            smallest = (
                smallest.0.min(w),
                smallest.1.min(h),
                smallest.2.max(c.extent().2),
            );
            if !c.fits(spec) {
                continue;
            }
            let area = w * h;
            if best.as_ref().is_none_or(|(a, _)| area < *a) {
                best = Some((area, c));
            }
        }
    }
    let Some((_, c)) = best else {
        let l = spec.distance - tool.p.x;
        return Err(Error::infeasible(if reachable == 0 {
            format!(
                "isotropic layout: no rotation of the pattern keeps every wire within the range [{}, {}] m \
                 and heading for the frame plane x = {} m, which lies {l:.3} m in front of the gripper \
                 (a wire at 54.7° from the gripper axis to a plane facing the gripper is {:.3} m long); \
                 expected a nearer plane or a pose facing it",
                spec.range.0,
                spec.range.1,
                spec.distance,
                l * 3f64.sqrt(),
            )
        } else {
            format!(
                "isotropic layout: no rotation of the pattern meets the frame constraints at x = {} m: \
                 the smallest frame is {:.3} m wide and {:.3} m high and the lowest nozzle at best at z = {:.3} m; \
                 expected a larger max_width/max_height, a lower min_z, or a nearer frame",
                spec.distance, smallest.0, smallest.1, smallest.2
            )
        }));
    };
    let rig = build(spec, &c, robot, &q);
    let frame_size = c.frame_size(spec);
    let header = header(spec, &c, frame_size);
    // The figures are those of the rig as its asset reads back, and go into its header.
    let text = asset::to_toml(&rig, &header)?;
    let rig = asset::parse(&asset::generated_path(&spec.name), &text)?;
    let isotropy = Isotropy::of(&rig, &tool);
    Ok(Synthesis {
        isotropy,
        text: asset::to_toml(&rig, &header_with(&header, &isotropy))?,
        rig,
        phase: c.phase,
        handedness: c.handedness,
        frame_size,
        lengths: c.lengths,
    })
}

fn build(spec: &IsotropicSpec, c: &Candidate, robot: &Robot, home: &[f64]) -> Rig {
    let ground = numbered("B", &c.nozzles);
    let gripper = numbered("G", &c.gripper);
    let sensors = (0..6)
        .map(|i| Sensor {
            name: format!("S{}", i + 1),
            ground: i,
            gripper: i / 2,
            range: spec.range,
            zero_offset: 0.0,
            eyelet: nalgebra::Vector3::zeros(),
        })
        .collect();
    let (y0, y1, z0, z1) = c.extent();
    Rig {
        name: spec.name.clone(),
        description: format!(
            "Synthesised isotropic layout: six draw-wire sensors on three gripper points, nozzles on a frame at x = {} m.",
            spec.distance
        ),
        layout: Layout::Isotropic,
        home: Pose::from_slice(home).expect("pose_of checked the joint count"),
        prismatic_joints: robot.prismatic_joints(),
        // The shipped sub-ranges about the pose, not about zero: a robot whose
        // gripper faces the frame at another pose (a UR5e's at q1 = 180°)
        // would otherwise be sent to face away from it.
        workspace: super::workspace_about(robot, &spec.pose_deg),
        ground,
        gripper,
        sensors,
        structure: rectangle(spec.distance, spec.tube, spec.margin, (y0, y1), (z0, z1)),
        hardware: SensorHardware::default(),
        tracker: None,
    }
}

/// A rectangle of square tubes (half size `tube`) behind the plane `x = distance`,
/// around the nozzles' extent with `margin` clear inside.
pub(super) fn rectangle(
    distance: f64,
    tube: f64,
    margin: f64,
    y: (f64, f64),
    z: (f64, f64),
) -> Vec<Shape> {
    let x = distance + tube + 0.01;
    let (ya, yb) = (y.0 - margin - tube, y.1 + margin + tube);
    let (za, zb) = (z.0 - margin - tube, z.1 + margin + tube);
    let (yc, zc) = ((ya + yb) / 2.0, (za + zb) / 2.0);
    let (hy, hz) = ((yb - ya) / 2.0 + tube, (zb - za) / 2.0 - tube);
    vec![
        Shape::Cuboid {
            center: [x, yc, za],
            half_extents: [tube, hy, tube],
        },
        Shape::Cuboid {
            center: [x, yc, zb],
            half_extents: [tube, hy, tube],
        },
        Shape::Cuboid {
            center: [x, ya, zc],
            half_extents: [tube, tube, hz],
        },
        Shape::Cuboid {
            center: [x, yb, zc],
            half_extents: [tube, tube, hz],
        },
    ]
}

fn header(spec: &IsotropicSpec, c: &Candidate, size: (f64, f64)) -> String {
    let pose: Vec<String> = spec.pose_deg.iter().map(|v| format!("{v}")).collect();
    let mut limits = Vec::new();
    if let Some(v) = spec.max_width {
        limits.push(format!("--max-width {v}"));
    }
    if let Some(v) = spec.max_height {
        limits.push(format!("--max-height {v}"));
    }
    if let Some(v) = spec.min_z {
        limits.push(format!("--min-z {v}"));
    }
    format!(
        "Isotropic rig synthesised by `wirecal design-rig isotropic --distance {} --radius {} --pose {}{}`\n\
         (paper §III.C, after Fassi & Legnani's isotropic hexapod with two terns; src/design/layout/isotropic.rs).\n\
         \n\
         Three wire ends at 120° on a {} m circle in the gripper's xy plane, two wires each; each pair\n\
         runs at 54.7° from the gripper z axis, mirrored about it, at 30° from the radial direction.\n\
         The nozzles sit where those lines meet the plane x = {} m (robot base frame). Pattern phase\n\
         {:.2}°, handedness {:+}: the smallest frame meeting the constraints, {:.3} m wide and {:.3} m high.\n\
         Longest wire at the workspace point: {:.4} m.\n\
         Coordinates: ground points in the robot base frame, gripper points in the gripper frame, metres.",
        spec.distance,
        spec.radius,
        pose.join(","),
        if limits.is_empty() {
            String::new()
        } else {
            format!(" {}", limits.join(" "))
        },
        spec.radius,
        spec.distance,
        c.phase.to_degrees(),
        c.handedness,
        size.0,
        size.1,
        c.lengths.iter().cloned().fold(0.0, f64::max),
    )
}

fn header_with(header: &str, iso: &Isotropy) -> String {
    let d: Vec<String> = (0..6).map(|a| format!("{:.6}", iso.jtj[a][a])).collect();
    format!(
        "{header}\n\
         \n\
         At the workspace point (twist about the gripper origin, rotations in rad):\n\
         JᵀJ = diag({}), j = {:.6}, j′ = {:.6} m² (= radius²);\n\
         largest relative deviation from diag(j, j, j, j′, j′, j′): {:.1e}.",
        d.join(", "),
        iso.j,
        iso.j_prime,
        iso.residual
    )
}
