//! The Rapier scene: the true robot as a multibody on a fixed base, with
//! compliant joint drives, and the rig's support structure as fixed colliders.
//!
//! Each link body's frame is its joint frame after the joint's motion
//! (`F_j` of [`crate::kinematics::link_frames`]). A revolute joint frees
//! Rapier's local angular x axis, a prismatic one its linear x axis, so both
//! joint frames carry the rotation `x → z`: the joint then turns about (or
//! slides along) `z` of its true frame, with Rapier's coordinate equal to
//! `q_j` for a revolute joint and to the true travel `(1 + scale_j)·q_j` m
//! beyond the travel offset for a prismatic one
//! ([`ParamLayout::joint_motion`]).

use super::config::{Drive, PhysicsConfig};
use crate::error::{Error, Result};
use crate::model::ParamLayout;
use crate::model::assets::Shape;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::{JointKind, Robot};
use nalgebra::{DVector, Matrix3, Vector3};
use rapier3d_f64::glamx::{DMat3, DQuat, DVec3};
use rapier3d_f64::math::Pose as Iso;
use rapier3d_f64::prelude::*;

/// Rapier's index of the angular x axis in a joint's six spatial coordinates.
const ANG_X: usize = 3;
/// … and of the linear x axis.
const LIN_X: usize = 0;

/// Converts a frame to a Rapier pose (an isometry).
pub(crate) fn to_pose(f: &Frame) -> Iso {
    let c = |i: usize| DVec3::new(f.r[(0, i)], f.r[(1, i)], f.r[(2, i)]);
    Iso::from_parts(
        to_vec(&f.p),
        DQuat::from_mat3(&DMat3::from_cols(c(0), c(1), c(2))).normalize(),
    )
}

/// Converts a Rapier pose to a frame.
pub(crate) fn to_frame(p: &Iso) -> Frame {
    let m = DMat3::from_quat(p.rotation);
    Frame {
        r: Matrix3::new(
            m.x_axis.x, m.y_axis.x, m.z_axis.x, m.x_axis.y, m.y_axis.y, m.z_axis.y, m.x_axis.z,
            m.y_axis.z, m.z_axis.z,
        ),
        p: to_na(p.translation),
    }
}

/// nalgebra → glam.
pub(crate) fn to_vec(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// glam → nalgebra.
pub(crate) fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// The true joint frames (relative to the previous link) at joint value 0:
/// `N_j·E_j` of a revolute joint, `N_j·Rx(α)·Ry(β)·Trans(0, 0, d)` of a
/// prismatic one (`layout.joint_motion` at `q = 0`), and the gripper
/// `N_{N+1}·E_{N+1}`.
pub(crate) fn true_origins(
    robot: &Robot,
    layout: &ParamLayout,
    x: &DVector<f64>,
) -> (Vec<Frame>, Frame) {
    let origins = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| match joint.kind {
            JointKind::Revolute => ParamLayout::joint_error(&joint.origin, x, j),
            JointKind::Prismatic => layout.joint_motion(&joint.origin, x, j, 0.0),
        })
        .collect();
    let n = robot.joints.len();
    (origins, ParamLayout::gripper_error(&robot.gripper, x, n))
}

/// A collider's shape and where it is attached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// The robot's fixed base.
    Base,
    /// Link `j` (0-based: the link joint `j` moves).
    Link(usize),
    /// Support-structure shape `s` of the rig.
    Structure(usize),
}

impl std::fmt::Display for Owner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Owner::Base => write!(f, "the robot base"),
            Owner::Link(j) => write!(f, "link {}", j + 1),
            Owner::Structure(s) => write!(f, "support structure shape {}", s + 1),
        }
    }
}

/// The physics world of the bench.
pub(crate) struct Scene {
    /// Rapier's sets, pipeline and parameters.
    world: PhysicsWorld,
    links: Vec<RigidBodyHandle>,
    joints: Vec<MultibodyJointHandle>,
    origins: Vec<Frame>,
    /// Rapier's coordinate per unit of joint value: 1 for a revolute joint,
    /// `1 + scale_j` (the true travel per commanded metre) for a prismatic one.
    gain: Vec<f64>,
    gripper: Frame,
    robot: Robot,
    drive: Drive,
    stiffness: Vec<f64>,
    damping_ratio: f64,
    damping: Vec<f64>,
    shapes: Vec<(Owner, ColliderHandle)>,
}

fn collider(shape: &Shape) -> Result<ColliderBuilder> {
    let (sh, pose) = shape.to_parry().ok_or_else(|| {
        Error::input(format!(
            "a convex shape whose points all lie in one plane cannot be a collider: {shape:?}"
        ))
    })?;
    Ok(ColliderBuilder::new(sh).position(pose))
}

impl Scene {
    /// Builds the true robot (`x_true`: the full true parameter vector) and the rig's structure.
    pub(crate) fn new(
        robot: &Robot,
        layout: &ParamLayout,
        rig: &Rig,
        x_true: &DVector<f64>,
        cfg: &PhysicsConfig,
    ) -> Result<Scene> {
        let n = robot.joints.len();
        if layout.joints != n || x_true.len() < layout.robot_params() {
            return Err(Error::input(format!(
                "robot `{}`: expected {n} joints and {} robot parameters, found {} and {}",
                robot.name,
                layout.robot_params(),
                layout.joints,
                x_true.len()
            )));
        }
        cfg.check_joints(robot)?;
        let (origins, gripper) = true_origins(robot, layout, x_true);
        let gain = robot
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| match joint.kind {
                JointKind::Revolute => 1.0,
                JointKind::Prismatic => 1.0 + x_true[ParamLayout::joint(j) + 1],
            })
            .collect();
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let mut shapes = Vec::new();
        // Robot shapes serve parry's feasibility checks only: massless, and
        // disabled so the pipeline spends no broad-phase work or contacts on them.
        let quiet = |b: ColliderBuilder| b.density(0.0).enabled(false);
        let base = bodies.insert(RigidBodyBuilder::fixed());
        for s in &robot.base_shapes {
            let h = colliders.insert_with_parent(quiet(collider(s)?), base, &mut bodies);
            shapes.push((Owner::Base, h));
        }
        // Rapier's revolute axis is local x; this rotation takes x to z.
        let x_to_z = Iso::from_rotation(DQuat::from_mat3(&DMat3::from_cols(
            DVec3::Z,
            DVec3::Y,
            DVec3::NEG_X,
        )));
        let mut parent = base;
        let mut world = Frame::identity();
        let mut links = Vec::with_capacity(n);
        let mut joints = Vec::with_capacity(n);
        for (j, joint) in robot.joints.iter().enumerate() {
            world = world.mul(&origins[j]);
            let l = &joint.link;
            let body = RigidBodyBuilder::dynamic()
                .pose(to_pose(&world))
                .additional_mass_properties(MassProperties::with_principal_inertia_frame(
                    to_vec(&l.com),
                    l.mass,
                    to_vec(&l.inertia),
                    to_pose(&Frame {
                        r: l.inertia_axes,
                        p: Vector3::zeros(),
                    })
                    .rotation,
                ))
                .can_sleep(false);
            let h = bodies.insert(body);
            for s in &l.shapes {
                let c = colliders.insert_with_parent(quiet(collider(s)?), h, &mut bodies);
                shapes.push((Owner::Link(j), c));
            }
            let axes = match joint.kind {
                JointKind::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
                JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
            };
            let data = GenericJointBuilder::new(axes)
                .local_frame1(to_pose(&origins[j]) * x_to_z)
                .local_frame2(x_to_z)
                .build();
            let jh = multibody_joints
                .insert(parent, h, data, true)
                .ok_or_else(|| {
                    Error::infeasible(format!(
                        "robot `{}`: Rapier refused the multibody joint {}",
                        robot.name, joint.name
                    ))
                })?;
            links.push(h);
            joints.push(jh);
            parent = h;
        }
        for (s, shape) in rig.structure.iter().enumerate() {
            let h = colliders.insert(collider(shape)?);
            shapes.push((Owner::Structure(s), h));
        }
        let params = IntegrationParameters {
            dt: cfg.dt,
            num_solver_iterations: cfg.solver_iterations,
            ..IntegrationParameters::default()
        };
        let g = if cfg.effective_gravity() { -9.81 } else { 0.0 };
        let mut scene = Scene {
            world: PhysicsWorld {
                gravity: Vector::new(0.0, 0.0, g),
                integration_parameters: params,
                bodies,
                colliders,
                multibody_joints,
                ..PhysicsWorld::new()
            },
            links,
            joints,
            origins,
            gain,
            gripper,
            robot: robot.clone(),
            drive: cfg.drive,
            stiffness: cfg.effective_stiffness(),
            damping_ratio: cfg.damping_ratio,
            damping: vec![0.0; n],
            shapes,
        };
        scene.set_target(&Pose::zeros(n));
        Ok(scene)
    }

    /// Rapier's coordinate of joint `j`: its angular or linear x axis.
    fn axis(&self, j: usize) -> usize {
        match self.robot.joints[j].kind {
            JointKind::Revolute => ANG_X,
            JointKind::Prismatic => LIN_X,
        }
    }

    /// The true joint values (from Rapier's joint coordinates): rad, m for a
    /// prismatic joint.
    pub(crate) fn q(&self) -> Pose {
        Pose::from_fn(self.joints.len(), |j| {
            self.world
                .multibody_joints
                .get(self.joints[j])
                .and_then(|(mb, id)| mb.link(id))
                .map_or(f64::NAN, |l| {
                    l.joint().coords()[self.axis(j)] / self.gain[j]
                })
        })
    }

    /// Sets every drive's target (angle or travel), with damping for the
    /// inertia (or mass) at that target.
    pub(crate) fn set_target(&mut self, target: &Pose) {
        let inertia = self.axis_inertias(target);
        for ((d, k), i) in self.damping.iter_mut().zip(&self.stiffness).zip(inertia) {
            *d = 2.0 * self.damping_ratio * (k * i).sqrt();
        }
        self.move_target(target);
    }

    /// Moves the drive targets, keeping the damping of the last [`Scene::set_target`].
    pub(crate) fn move_target(&mut self, target: &Pose) {
        for (j, value) in target.iter().enumerate() {
            let (k, d) = (self.stiffness[j], self.damping[j]);
            let (axis, rest) = (self.axis(j), value * self.gain[j]);
            let Some((mb, id)) = self.world.multibody_joints.get_mut(self.joints[j]) else {
                continue;
            };
            let Some(link) = mb.link_mut(id) else {
                continue;
            };
            let dof = link.assembly_id();
            let multibody_damping = match self.drive {
                Drive::Spring => {
                    link.joint.set_spring(axis, k, rest);
                    d
                }
                Drive::Motor => {
                    let axis = if axis == ANG_X {
                        JointAxis::AngX
                    } else {
                        JointAxis::LinX
                    };
                    link.joint
                        .data
                        .set_motor_model(axis, MotorModel::ForceBased)
                        .set_motor_position(axis, rest, k, d);
                    0.0
                }
            };
            mb.damping_mut()[dof] = multibody_damping;
        }
    }

    /// The inertia about each joint axis of everything it moves, at pose `q`,
    /// kg·m² (the diagonal of the joint-space mass matrix); for a prismatic
    /// joint the mass it moves, kg.
    pub(crate) fn axis_inertias(&self, q: &Pose) -> Vec<f64> {
        let frames = self.frames(q);
        let n = frames.len();
        (0..n)
            .map(|j| {
                let moved = &self.robot.joints[j..];
                if self.robot.joints[j].kind == JointKind::Prismatic {
                    return moved.iter().map(|joint| joint.link.mass).sum();
                }
                let z: Vector3<f64> = frames[j].r.column(2).into();
                let o = frames[j].p;
                (j..n)
                    .map(|k| {
                        let l = &self.robot.joints[k].link;
                        let zk = (frames[k].r * l.inertia_axes).transpose() * z;
                        let rot = zk.component_mul(&zk).dot(&l.inertia);
                        let c = frames[k].point(&l.com) - o;
                        rot + l.mass * z.cross(&c).norm_squared()
                    })
                    .sum()
            })
            .collect()
    }

    /// Link frames `F_j` at pose `q` from the true geometry (the bench's own kinematics).
    pub(crate) fn frames(&self, q: &Pose) -> Vec<Frame> {
        let mut f = Frame::identity();
        (0..self.origins.len())
            .map(|j| {
                f = self.robot.joints[j]
                    .kind
                    .moved(&f.mul(&self.origins[j]), q[j] * self.gain[j]);
                f
            })
            .collect()
    }

    /// The pose of link `j`'s body (its joint frame after rotation), world frame.
    pub(crate) fn link_pose(&self, j: usize) -> Frame {
        to_frame(self.world.bodies[self.links[j]].position())
    }

    /// The owner of the gripper link's shapes (the last link's).
    pub(crate) fn gripper(&self) -> Owner {
        super::feasibility::gripper_link(self.links.len())
    }

    /// The true gripper frame, from the last link body.
    pub(crate) fn tool(&self) -> Frame {
        self.link_pose(self.links.len() - 1).mul(&self.gripper)
    }

    /// Advances one step of `dt` seconds with `forces` (force, point of
    /// application, world frame) acting on the last link, replacing those of
    /// the previous step.
    pub(crate) fn step(&mut self, forces: &[(Vector3<f64>, Vector3<f64>)], dt: f64) {
        self.world.integration_parameters.dt = dt;
        let last = self.links[self.links.len() - 1];
        let rb = &mut self.world.bodies[last];
        // Both resets: the torque of point forces would otherwise accumulate.
        rb.reset_forces(false);
        rb.reset_torques(false);
        for (f, p) in forces {
            rb.add_force_at_point(to_vec(f), to_vec(p), false);
        }
        self.world.step();
    }

    /// Every collision shape with its owner and current world pose, in one
    /// allocation (the check along the moves places them at every sample).
    pub(crate) fn shapes(&self) -> Vec<(Owner, &dyn parry3d_f64::shape::Shape, Iso)> {
        let mut out = Vec::with_capacity(self.shapes.len());
        out.extend(self.shapes.iter().filter_map(|(owner, h)| {
            let c = self.world.colliders.get(*h)?;
            let pose = match (c.parent(), c.position_wrt_parent()) {
                (Some(b), Some(local)) => *self.world.bodies.get(b)?.position() * *local,
                _ => *c.position(),
            };
            Some((*owner, c.shape(), pose))
        }));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics;
    use crate::model::Model;
    use crate::model::assets::Source;
    use crate::truth::{Perturbation, draw};

    /// The FR3 (seven revolute joints), the UR5e on a track (a prismatic
    /// first joint) and the FR3 with a prismatic fourth joint.
    fn robots() -> Vec<Robot> {
        let root = env!("CARGO_MANIFEST_DIR");
        let fr3 = std::fs::read_to_string(format!("{root}/assets/robots/fr3.toml")).unwrap();
        let parse = |text: &str| {
            Robot::parse_serial(&Source {
                path: "fr3.toml".into(),
                text: text.to_string(),
            })
            .unwrap()
        };
        let mut slide = parse(&fr3);
        slide.name = "fr3 with a prismatic fourth joint".into();
        slide.joints[3].kind = JointKind::Prismatic;
        slide.joints[3].range = (-0.2, 0.2);
        vec![
            parse(&fr3),
            Robot::load(&format!("{root}/assets/robots/ur5e-track.urdf")).unwrap(),
            slide,
        ]
    }

    #[test]
    fn settled_link_frames_are_the_kinematic_models_at_the_truth_for_every_joint_kind() {
        let rig = Rig::load("isotropic").unwrap();
        let cfg = PhysicsConfig {
            settle_dq: 1e-13,
            ..PhysicsConfig::ideal()
        };
        for robot in robots() {
            let n = robot.joints.len();
            let model = Model::new_at(robot.clone(), rig.clone(), vec![0.0; n]);
            // A travel scale and offset on every prismatic joint, as a truth may hold.
            let mut x = draw(&model, &Perturbation::DEFAULT, 3);
            for j in (0..n).filter(|&j| model.layout().is_prismatic(j)) {
                x[ParamLayout::joint(j)] = 2e-3;
                x[ParamLayout::joint(j) + 1] = 1e-3;
            }
            let mut cfg = cfg.clone();
            cfg.resolve(&robot, &[]).unwrap();
            let mut scene = Scene::new(&robot, model.layout(), &rig, &x, &cfg).unwrap();
            let target = Pose::from_fn(n, |j| {
                let (lo, hi) = robot.joints[j].range;
                lo + (hi - lo) * (0.3 + 0.05 * j as f64)
            });
            scene.set_target(&target);
            let mut last = scene.q();
            for _ in 0..20_000 {
                scene.step(&[], cfg.dt);
                let q = scene.q();
                let dq = q
                    .iter()
                    .zip(last.iter())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                last = q;
                if dq < cfg.settle_dq {
                    break;
                }
            }
            let q = scene.q();
            let off_target = q
                .iter()
                .zip(target.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let frames = kinematics::link_frames(&model, &x, &q);
            let mut worst: f64 = 0.0;
            for (j, f) in frames.iter().take(n).enumerate() {
                let b = scene.link_pose(j);
                worst = worst.max((b.p - f.p).norm()).max((b.r - f.r).abs().max());
            }
            let tool = scene.tool();
            worst = worst.max((tool.p - frames[n].p).norm());
            println!(
                "{}: settled {off_target:.1e} from the target; link frames within {worst:.1e} of the model's",
                robot.name
            );
            // The bodies are placed from the joint coordinates: the frames
            // agree to rounding; the drives settle to far below the 1e-9 rule.
            assert!(worst < 1e-12, "{}: {worst:e}", robot.name);
            assert!(off_target < 1e-9, "{}: {off_target:e}", robot.name);
        }
    }
}
