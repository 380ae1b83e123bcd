//! The planner's feasibility check: the bench's rules (`bench::feasibility::check`)
//! applied at the nominal geometry and the commanded pose, without physics.
//!
//! The links' shapes are placed by the nominal link frames (a Rapier link
//! body's frame is its joint frame after the rotation, `F_j` of
//! [`kinematics::link_frames`]), the wires run from nominal reels aimed as the
//! bench aims them (at the nominal wire ends at home) to the nominal wire ends.
//!
//! A move is checked as the bench checks it ([`NominalRig::check_move`]):
//! the wires against the bodies and each other along the bench's
//! minimum-jerk path, at a few instants rather than at every sample.

use crate::bench::feasibility::{self, Infeasible, Placed};
use crate::bench::move_clashes::MoveClashes;
use crate::bench::scene::{Owner, to_pose};
use crate::bench::trajectory::MinJerk;
use crate::bench::{PhysicsConfig, Reel, Wire};
use crate::error::{Error, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::Shape as AssetShape;
use crate::model::poses::Pose;
use crate::model::rig::Sensor;
use crate::truth::Truth;
use nalgebra::{DVector, Vector3};
use parry3d_f64::math::Pose as Iso;
use parry3d_f64::shape::SharedShape;

/// The nominal rig as the planner sees it.
pub struct NominalRig {
    x: DVector<f64>,
    model: Model,
    reels: Vec<Reel>,
    ends: Vec<Vector3<f64>>,
    sensors: Vec<Sensor>,
    limits: Vec<f64>,
    clearance: f64,
    ranges: Vec<(f64, f64)>,
    /// The rig's home pose, where the wires are hooked on.
    home: Pose,
    /// The bench's moves: speed and acceleration limits, and whether they are checked.
    moves: (f64, f64, bool),
    /// Shapes in their owner's frame: base and structure in the world, links in `F_j`.
    shapes: Vec<(Owner, SharedShape, Iso)>,
}

fn parry(shape: &AssetShape) -> Result<(SharedShape, Iso)> {
    shape.to_parry().ok_or_else(|| {
        Error::input(format!(
            "a convex shape whose points all lie in one plane cannot be checked against: {shape:?}"
        ))
    })
}

impl NominalRig {
    /// The nominal rig of `model`; `physics` gives the wire clearance and
    /// whether the reels are ideal (no lip: the wire leaves the nozzle hole).
    pub fn new(model: &Model, physics: &PhysicsConfig) -> Result<NominalRig> {
        let x = model.nominal_params();
        let n = model.n_sensors();
        // The nominal sensor: no zero-setting error, no phase; only the geometry matters here.
        let truth = Truth {
            params: x.clone(),
            zero_error: vec![0.0; n],
            nonlinearity_sign: vec![1.0; n],
            encoder_phase: vec![0.0; n],
            gain: vec![0.0; n],
        };
        let home = kinematics::tool_frame(model, &x, &model.rig.home);
        let mut reels = Vec::with_capacity(n);
        let mut ends = Vec::with_capacity(n);
        for (i, s) in model.rig.sensors.iter().enumerate() {
            let nozzle = kinematics::ground_point(model, &x, s.ground);
            let end = kinematics::wire_end(model, &x, i);
            let aim = home.point(&end) - nozzle;
            if !(aim.norm() > 0.0 && aim.norm().is_finite()) {
                return Err(Error::input(format!(
                    "rig `{}`: sensor {} has its wire end on its nozzle at home; expected them apart",
                    model.rig.name, s.name
                )));
            }
            reels.push(Reel::new(
                &model.rig.hardware,
                s,
                i,
                nozzle,
                aim,
                &truth,
                physics.ideal,
            ));
            ends.push(end);
        }
        let mut shapes = Vec::new();
        for s in &model.robot.base_shapes {
            let (sh, p) = parry(s)?;
            shapes.push((Owner::Base, sh, p));
        }
        for (j, joint) in model.robot.joints.iter().enumerate() {
            for s in &joint.link.shapes {
                let (sh, p) = parry(s)?;
                shapes.push((Owner::Link(j), sh, p));
            }
        }
        for (k, s) in model.rig.structure.iter().enumerate() {
            let (sh, p) = parry(s)?;
            shapes.push((Owner::Structure(k), sh, p));
        }
        Ok(NominalRig {
            limits: reels.iter().map(|r| r.guide_limit).collect(),
            reels,
            ends,
            sensors: model.rig.sensors.clone(),
            clearance: physics.wire_clearance,
            ranges: model.robot.ranges(),
            home: model.rig.home,
            moves: (
                physics.max_joint_speed,
                physics.max_joint_accel,
                physics.moves && physics.check_moves,
            ),
            shapes,
            x,
            model: model.clone(),
        })
    }

    /// The nominal sensors' reels (lip, tension), in the rig's sensor order.
    pub(crate) fn reels(&self) -> &[Reel] {
        &self.reels
    }

    /// The rig's home pose, where the wires are hooked on.
    pub fn home(&self) -> &Pose {
        &self.home
    }

    /// Every reason commanded pose `q` cannot be measured on the nominal rig (empty if it can).
    pub fn check(&self, q: &Pose) -> Vec<Infeasible> {
        let out = feasibility::joint_ranges(&self.ranges, q);
        if !out.is_empty() {
            // As on the bench: the controller refuses the command.
            return out;
        }
        let (placed, wires) = self.place(q);
        feasibility::check(
            &placed,
            &self.sensors,
            &wires,
            &self.limits,
            self.clearance,
            feasibility::gripper_link(self.ranges.len()),
        )
    }

    /// The shapes and wires at commanded pose `q`, nominal geometry.
    fn place(&self, q: &Pose) -> (Vec<Placed<'_>>, Vec<Wire>) {
        let frames = kinematics::link_frames(&self.model, &self.x, q);
        let n = self.ranges.len();
        let links: Vec<Iso> = frames[..n].iter().map(to_pose).collect();
        let placed: Vec<Placed<'_>> = self
            .shapes
            .iter()
            .map(|(owner, shape, local)| {
                let pose = match owner {
                    Owner::Link(j) => links[*j] * *local,
                    _ => *local,
                };
                (*owner, shape.as_ref(), pose)
            })
            .collect();
        let tool = frames[n];
        let wires: Vec<_> = self
            .reels
            .iter()
            .zip(&self.ends)
            .map(|(r, g)| r.wire(&tool.point(g)))
            .collect();
        (placed, wires)
    }

    /// The robot's joint ranges.
    pub fn ranges(&self) -> &[(f64, f64)] {
        &self.ranges
    }

    /// The clashes of the bench's move from `from` to `to` (the minimum-jerk
    /// path at the physics' speed and acceleration limits, a straight line
    /// in joint space), as [`Infeasible::OnTheWay`] reasons with their time
    /// into the move; empty if it is clear, or if the scenario does not check
    /// moves. The wires are checked at [`move_points`] instants, equally
    /// spaced in time, and at the end, not at every sample as the bench does;
    /// wires that pass through each other between two are found all the same.
    pub fn check_move(&self, from: &Pose, to: &Pose) -> Vec<Infeasible> {
        let (speed, accel, checked) = self.moves;
        if !checked {
            return Vec::new();
        }
        let path = MinJerk::new(*from, *to, speed, accel);
        let n = move_points(from, to);
        let mut sweep = MoveClashes::new(self.place(from).1);
        // The ends too: clear at a feasible pose, they close the crossing check.
        for k in 1..=n + 1 {
            let t = path.duration * k as f64 / (n + 1) as f64;
            let (placed, wires) = self.place(&path.at(t));
            sweep.sample(
                t,
                &placed,
                &self.sensors,
                &wires,
                self.clearance,
                feasibility::gripper_link(self.ranges.len()),
            );
        }
        sweep.reasons()
    }
}

/// The largest step of the planner's move checks, rad: between two checked
/// instants no joint turns more than this. At the DOGHI stand-in's reach
/// (about 0.8 m from the first joint to the gripper) the gripper then moves at
/// most ~40 mm between checks, less than the diameter of the thinnest link a
/// wire can cross (the 45 mm forearm, 30 mm gripper capsules), so a wire that
/// sweeps through a link is seen at a checked instant (one that sweeps
/// through another wire is found by the crossing test between instants).
pub(crate) const MOVE_STEP: f64 = 0.05;

/// Instants at which the planner checks a move from `from` to `to`: enough
/// that the minimum-jerk path, whose fastest stretch covers 1.875 times its
/// mean, turns no joint more than `MOVE_STEP` between two (a prismatic
/// joint: moves it no more than that many metres), at least three.
pub fn move_points(from: &Pose, to: &Pose) -> usize {
    let span = from
        .iter()
        .zip(to.iter())
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    ((1.875 * span / MOVE_STEP).ceil() as usize).max(4) - 1
}

/// A short name for the kind of an infeasibility, for tallies.
pub fn kind(r: &Infeasible) -> &'static str {
    match r {
        Infeasible::JointRange { .. } => "joint range",
        Infeasible::WireRange { .. } => "wire range",
        Infeasible::GuideAngle { .. } => "exit angle",
        Infeasible::WireContact {
            what: Owner::Structure(_),
            ..
        } => "wire–structure contact",
        Infeasible::WireContact { .. } => "wire–link contact",
        Infeasible::WiresTooClose { .. } => "wire–wire clearance",
        Infeasible::Collision { .. } => "collision",
        Infeasible::OutsideAcceptance { .. } => "reflector acceptance",
        Infeasible::BeamBlocked { .. } => "beam blocked",
        Infeasible::TrackerRange { .. } => "tracker range",
        Infeasible::OnTheWay { .. } => "clash on the way",
        Infeasible::Unreachable { .. } => "unreachable from home",
    }
}
