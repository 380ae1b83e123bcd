//! The registration's touch-ups, made on the bench as a user makes them on a
//! cell: the true robot jogged until its tool centre point (the true gripper
//! frame's origin) touches a point, and the joint encoders read there.
//!
//! - The tool centre point (the 4-point method): one fixed point, the
//!   nominal tool position at a well-conditioned pose near the middle of the
//!   rig's workspace ([`crate::bench::iso9283::reference_pose`]), touched
//!   with the tool turned by `tcp_angle` either way about its own x and y
//!   axes.
//! - The tool's orientation (the 6-point method, when `orientation` > 0):
//!   the same fixed point touched twice more with the tool in the reference
//!   pose's orientation, first with the point of the tool's x axis
//!   `orientation` from the TCP, then with that of its z axis (an
//!   elongator: ABB's "TCP and Z, X").
//! - The base: `points` points of known world position spread over the
//!   workspace: of the nominal tool positions at candidate poses drawn in the
//!   rig's workspace, the one farthest from their centre, then each time the
//!   one farthest from those chosen.
//!
//! The jog aims at the point plus the user's pointing error (`pointing`, one
//! standard deviation per axis), starting from the nominal model's angles
//! for it, and corrects by the nominal model's position Jacobian (a
//! controller's Cartesian jog) from where the true tool point is until it is
//! within [`JOG_TOL`] or [`JOG_VISITS`] visits are made. Each visit is a
//! bench visit: its lost motion follows the approach, its repeatability is a
//! fresh draw, the joints settle under gravity and the wires' pull. On a
//! noisy robot the jog therefore ends one repeatability draw from the point,
//! which is the touch-up noise the robot's repeatability sets.

use crate::bench::approach::OneSided;
use crate::bench::{Bench, Infeasible, Outcome};
use crate::error::{Error, Result};
use crate::kinematics::{self, ik};
use crate::model::Model;
use crate::model::frame::{Frame, rot_x, rot_y};
use crate::model::poses::{self, Pose};
use crate::model::robot::JOINTS;
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

/// A jog stops once the tool centre point is this close to its aim, m.
pub const JOG_TOL: f64 = 1e-6;

/// Visits a jog makes at most per touch.
pub const JOG_VISITS: usize = 6;

/// Candidate poses drawn per base point asked for.
const CANDIDATES: usize = 40;

/// How the touch-ups are made (`[registration]` in a scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TouchSpec {
    /// Points of known position the base is registered on (at least 3).
    pub points: usize,
    /// How far the 4-point method turns the tool about its x and y axes, rad.
    pub tcp_angle: f64,
    /// The user's pointing error at a touch, one standard deviation per axis, m.
    pub pointing: f64,
    /// How far from the TCP the 6-point method's points of the tool's x and
    /// z axes are, m; 0: no orientation teach (the tool's orientation as the
    /// model has it).
    #[serde(skip_serializing_if = "untaught")]
    pub orientation: f64,
    /// The final approach of every visit, when one-sided.
    pub approach: Option<OneSided>,
}

/// No orientation teach (`report.json` then says nothing of it).
fn untaught(lever: &f64) -> bool {
    *lever == 0.0
}

impl Default for TouchSpec {
    fn default() -> Self {
        TouchSpec {
            points: 4,
            tcp_angle: 30f64.to_radians(),
            pointing: 0.0,
            orientation: 0.0,
            approach: None,
        }
    }
}

/// One touch-up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Touch {
    /// The joint encoder angles at the touch (the command), rad.
    pub q: Pose,
    /// The bench's settled joint angles there (truth), rad.
    pub q_true: Pose,
    /// The point touched, world, m: a known point, or the 4-point method's
    /// fixed point.
    pub point: Vector3<f64>,
    /// How far the true tool point that touched (the TCP, or the 6-point
    /// method's point of an axis) was from the point, m.
    pub miss: f64,
    /// Visits the jog made.
    pub visits: usize,
}

/// The touch-ups of one registration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Touches {
    /// One point touched from several orientations (the 4-point method).
    pub tcp: Vec<Touch>,
    /// The same point touched by the points of the tool's x and z axes (the
    /// 6-point method's two more touches), when the orientation is taught.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation: Option<AxisTouches>,
    /// The base's points of known position.
    pub base: Vec<Touch>,
}

/// The 6-point method's two touches of the fixed point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisTouches {
    /// How far from the TCP the axes' points are, m.
    pub lever: f64,
    /// By the point of the tool's x axis.
    pub x: Touch,
    /// By the point of the tool's z axis.
    pub z: Touch,
}

impl Touches {
    /// The 4-point method's encoder angles (or the true ones, `true_angles`).
    pub fn tcp_angles(&self, true_angles: bool) -> Vec<Pose> {
        self.tcp
            .iter()
            .map(|t| if true_angles { t.q_true } else { t.q })
            .collect()
    }

    /// The 6-point method's two encoder angles (or the true ones) and its
    /// lever, m, when taught.
    pub(crate) fn orientation_angles(&self, true_angles: bool) -> Option<([Pose; 2], f64)> {
        self.orientation.as_ref().map(|o| {
            let q = |t: &Touch| if true_angles { t.q_true } else { t.q };
            ([q(&o.x), q(&o.z)], o.lever)
        })
    }

    /// The base's touches: encoder (or true) angles and known points.
    pub fn base_points(&self, true_angles: bool) -> Vec<(Pose, Vector3<f64>)> {
        self.base
            .iter()
            .map(|t| (if true_angles { t.q_true } else { t.q }, t.point))
            .collect()
    }

    /// Every touch's miss, m.
    pub(crate) fn misses(&self) -> impl Iterator<Item = f64> + '_ {
        self.tcp
            .iter()
            .chain(self.orientation.iter().flat_map(|o| [&o.x, &o.z]))
            .chain(&self.base)
            .map(|t| t.miss)
    }
}

/// The touch-ups' plan on the nominal model: the 4-point method's tool
/// frames with their nominal angles, and the base's points with theirs.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Tool frames at the fixed point, with the nominal angles reaching each.
    pub tcp: Vec<(Frame, Pose)>,
    /// The 6-point method's tool frames putting the points of the tool's x
    /// and z axes at the fixed point, with their nominal angles.
    pub orientation: Option<[(Frame, Pose); 2]>,
    /// Known points, with the nominal angles putting the tool there.
    pub base: Vec<(Vector3<f64>, Pose)>,
}

/// The touch-ups' plan for `model` (see the module doc); `seed` draws the
/// base's candidate poses.
pub fn plan(model: &Model, spec: &TouchSpec, seed: u64) -> Result<Plan> {
    if spec.points < 3 {
        return Err(Error::input(format!(
            "registration.points: expected at least 3 points to register the base on, found {}",
            spec.points
        )));
    }
    if !(spec.tcp_angle.is_finite() && spec.tcp_angle > 0.0 && spec.tcp_angle < 1.5) {
        return Err(Error::input(format!(
            "registration.tcp_angle_deg: expected an angle in (0°, 86°), found {}°",
            spec.tcp_angle.to_degrees()
        )));
    }
    if !(spec.orientation.is_finite() && (0.0..=1.0).contains(&spec.orientation)) {
        return Err(Error::input(format!(
            "registration.orientation_mm: expected a distance in [0, 1000] mm, found {} mm",
            spec.orientation * 1e3
        )));
    }
    let x = model.nominal_params();
    let ranges = model.robot.ranges();
    let opts = ik::IkOptions::default();
    let centre = crate::bench::iso9283::reference_pose(model, &x, opts.scale);
    let at = kinematics::tool_frame(model, &x, &centre);
    let orientation = if spec.orientation > 0.0 {
        let axis = |k: usize, name: &str| {
            let f = Frame {
                r: at.r,
                p: at.p - at.r.column(k) * spec.orientation,
            };
            ik::solve(model, &x, &f, &centre, &opts)
                .ok()
                .filter(|q| ik::within(q, &ranges))
                .map(|q| (f, q))
                .ok_or_else(|| {
                    Error::infeasible(format!(
                        "registration: robot `{}` cannot put the point {:.0} mm along its tool's {name} axis at {:?} m within its joint ranges (the 6-point method); lower registration.orientation_mm",
                        model.robot.name,
                        spec.orientation * 1e3,
                        at.p.as_slice()
                    ))
                })
        };
        Some([axis(0, "x")?, axis(2, "z")?])
    } else {
        None
    };
    let turns: [Matrix3<f64>; 4] = {
        let a = spec.tcp_angle;
        [rot_x(a), rot_x(-a), rot_y(a), rot_y(-a)]
    };
    let mut tcp = Vec::with_capacity(turns.len());
    for (k, turn) in turns.iter().enumerate() {
        let f = Frame {
            r: at.r * turn,
            p: at.p,
        };
        let q = ik::solve(model, &x, &f, &centre, &opts)
            .ok()
            .filter(|q| ik::within(q, &ranges))
            .ok_or_else(|| {
                Error::infeasible(format!(
                    "registration: robot `{}` cannot turn its tool by {:.1}° about its {} axis at {:?} m within its joint ranges (the 4-point method's touch {}); lower registration.tcp_angle_deg",
                    model.robot.name,
                    spec.tcp_angle.to_degrees() * if k % 2 == 0 { 1.0 } else { -1.0 },
                    if k < 2 { "x" } else { "y" },
                    at.p.as_slice(),
                    k + 1
                ))
            })?;
        tcp.push((f, q));
    }
    let candidates = poses::uniform(&model.rig.workspace, CANDIDATES * spec.points, seed);
    let at: Vec<Vector3<f64>> = candidates
        .iter()
        .map(|q| kinematics::tool_frame(model, &x, q).p)
        .collect();
    let mean = at.iter().sum::<Vector3<f64>>() / at.len() as f64;
    let farthest = |score: &dyn Fn(&Vector3<f64>) -> f64| {
        (0..at.len())
            .max_by(|&a, &b| score(&at[a]).total_cmp(&score(&at[b])))
            .unwrap_or(0)
    };
    let mut chosen = vec![farthest(&|p| (p - mean).norm())];
    while chosen.len() < spec.points {
        let next = farthest(&|p| {
            chosen
                .iter()
                .map(|&c| (p - at[c]).norm())
                .fold(f64::INFINITY, f64::min)
        });
        chosen.push(next);
    }
    Ok(Plan {
        tcp,
        orientation,
        base: chosen.into_iter().map(|c| (at[c], candidates[c])).collect(),
    })
}

/// The nominal model's joint Jacobian at `q` of the tool point `u` (tool
/// frame, m): the TCP's velocity plus `ω × R·u`, one column per joint.
fn position_jacobian(model: &Model, q: &Pose, u: &Vector3<f64>) -> DMatrix<f64> {
    let x = model.nominal_params();
    let j = kinematics::pose_joint_jacobian(model, &x, q);
    let ru = kinematics::tool_frame(model, &x, q).r * u;
    DMatrix::from_fn(3, model.n_joints(), |r, c| {
        let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        j[(r, c)] + w.cross(&ru)[r]
    })
}

/// The least joint motion that moves the tool point `u` by `off` at `q`
/// (`J⁺·off`); `None` at a singularity. A 6R arm's in fixed-size
/// arithmetic, as it always was (its bits unchanged).
fn least_step(model: &Model, q: &Pose, u: &Vector3<f64>, off: &Vector3<f64>) -> Option<Vec<f64>> {
    let j = position_jacobian(model, q, u);
    if j.ncols() == JOINTS {
        let j = SMatrix::<f64, 3, JOINTS>::from_fn(|r, c| j[(r, c)]);
        let jjt = j * j.transpose();
        return jjt
            .try_inverse()
            .map(|inv| (j.transpose() * (inv * off)).as_slice().to_vec());
    }
    let jjt = &j * j.transpose();
    let off = DMatrix::from_column_slice(3, 1, off.as_slice());
    jjt.try_inverse()
        .map(|inv| (j.transpose() * (inv * off)).as_slice().to_vec())
}

/// Jogs the true robot on `bench` from the nominal angles `q0` until the
/// tool point `u` (tool frame: the TCP is zero) is at `aim` (see the module
/// doc); `point` is what the touch is recorded against.
fn jog(
    bench: &mut Bench,
    model: &Model,
    q0: &Pose,
    (u, aim): (&Vector3<f64>, &Vector3<f64>),
    point: &Vector3<f64>,
    approach: Option<&OneSided>,
) -> Result<Touch> {
    let mut q = *q0;
    let mut visits = 0;
    loop {
        visits += 1;
        let v = bench.visit_approached(&q, approach)?;
        if let Outcome::Infeasible(why) = &v.outcome
            && let Some(r) = why
                .iter()
                .find(|r| matches!(r, Infeasible::JointRange { .. }))
        {
            return Err(Error::infeasible(format!(
                "registration: the jog to the touch-up point {:?} m left the joint ranges: {r}",
                point.as_slice()
            )));
        }
        let at = v.truth.tool.point(u);
        let off = aim - at;
        if off.norm() < JOG_TOL || visits >= JOG_VISITS {
            return Ok(Touch {
                q,
                q_true: v.truth.q,
                point: *point,
                miss: (at - point).norm(),
                visits,
            });
        }
        // The least joint motion that moves the tool point by `off` (J⁺·off).
        let step = least_step(model, &q, u, &off).ok_or_else(|| {
            Error::infeasible(format!(
                "registration: the jog to {:?} m met a singularity",
                point.as_slice()
            ))
        })?;
        for (a, d) in q.iter_mut().zip(step.iter()) {
            *a += d;
        }
    }
}

/// Makes the touch-ups of `plan` on `bench` (the 4-point method's, the
/// base's, then the 6-point method's two), the user's pointing errors drawn
/// from `seed`.
pub fn touch_up(
    bench: &mut Bench,
    model: &Model,
    plan: &Plan,
    spec: &TouchSpec,
    seed: u64,
) -> Result<Touches> {
    let mut rng = StdRng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).expect("unit normal is valid");
    let mut pointing = || Vector3::from_fn(|_, _| spec.pointing * unit.sample(&mut rng));
    let approach = spec.approach.as_ref();
    let mut tcp = Vec::with_capacity(plan.tcp.len());
    let tcp_point = Vector3::zeros();
    for (f, q) in &plan.tcp {
        let aim = f.p + pointing();
        tcp.push(jog(bench, model, q, (&tcp_point, &aim), &f.p, approach)?);
    }
    let mut base = Vec::with_capacity(plan.base.len());
    for (c, q) in &plan.base {
        let aim = c + pointing();
        base.push(jog(bench, model, q, (&tcp_point, &aim), c, approach)?);
    }
    let orientation = match &plan.orientation {
        Some(axes) => {
            let mut touch = |k: usize| {
                let (_, q) = &axes[k / 2];
                let c = plan.tcp[0].0.p;
                let u = Vector3::ith(k, spec.orientation);
                let aim = c + pointing();
                jog(bench, model, q, (&u, &aim), &c, approach)
            };
            Some(AxisTouches {
                lever: spec.orientation,
                x: touch(0)?,
                z: touch(2)?,
            })
        }
        None => None,
    };
    Ok(Touches {
        tcp,
        orientation,
        base,
    })
}
