//! The Rapier scene: the true robot as a multibody on a fixed base, with
//! compliant joint drives, and the rig's support structure as fixed colliders.
//!
//! Each link body's frame is its joint frame after the joint's rotation
//! (`F_j` of [`crate::kinematics::link_frames`]). A revolute joint frees
//! Rapier's local x axis, so both joint frames carry the rotation `x → z`:
//! the joint then turns about `z` of `N_j·E_j`, with Rapier's coordinate equal
//! to `q_j`.

use super::config::{Drive, PhysicsConfig};
use crate::error::{Error, Result};
use crate::model::ParamLayout;
use crate::model::assets::Shape;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::{JOINTS, Robot};
use nalgebra::{DVector, Matrix3, Vector3};
use rapier3d_f64::glamx::{DMat3, DQuat, DVec3};
use rapier3d_f64::math::Pose as Iso;
use rapier3d_f64::prelude::*;

/// Rapier's index of the angular x axis in a joint's six spatial coordinates.
const ANG_X: usize = 3;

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

/// The true joint frames `N_j·E_j` (relative to the previous link) and the gripper `N_7·E_7`.
pub(crate) fn true_origins(robot: &Robot, x: &DVector<f64>) -> ([Frame; JOINTS], Frame) {
    let origins = std::array::from_fn(|j| ParamLayout::joint_error(&robot.joints[j].origin, x, j));
    (
        origins,
        ParamLayout::gripper_error(&robot.gripper, x, JOINTS),
    )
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
    links: [RigidBodyHandle; JOINTS],
    joints: [MultibodyJointHandle; JOINTS],
    origins: [Frame; JOINTS],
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
        rig: &Rig,
        x_true: &DVector<f64>,
        cfg: &PhysicsConfig,
    ) -> Result<Scene> {
        if robot.joints.len() != JOINTS || x_true.len() < crate::model::ROBOT_PARAMS {
            return Err(Error::input(format!(
                "robot `{}`: expected {JOINTS} joints and {} robot parameters, found {} and {}",
                robot.name,
                crate::model::ROBOT_PARAMS,
                robot.joints.len(),
                x_true.len()
            )));
        }
        let (origins, gripper) = true_origins(robot, x_true);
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
        let mut links = Vec::with_capacity(JOINTS);
        let mut joints = Vec::with_capacity(JOINTS);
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
            let data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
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
            links: links
                .try_into()
                .map_err(|_| Error::input("expected six links"))?,
            joints: joints
                .try_into()
                .map_err(|_| Error::input("expected six joints"))?,
            origins,
            gripper,
            robot: robot.clone(),
            drive: cfg.drive,
            stiffness: cfg.effective_stiffness(),
            damping_ratio: cfg.damping_ratio,
            damping: vec![0.0; JOINTS],
            shapes,
        };
        scene.set_target(&Pose::zeros(JOINTS));
        Ok(scene)
    }

    /// The true joint angles (Rapier's joint coordinates), rad.
    pub(crate) fn q(&self) -> Pose {
        Pose::from_fn(self.joints.len(), |j| {
            self.world
                .multibody_joints
                .get(self.joints[j])
                .and_then(|(mb, id)| mb.link(id))
                .map_or(f64::NAN, |l| l.joint().coords()[ANG_X])
        })
    }

    /// Sets every drive's target angle, with damping for the inertia at that target.
    pub(crate) fn set_target(&mut self, target: &Pose) {
        let inertia = self.axis_inertias(target);
        for ((d, k), i) in self.damping.iter_mut().zip(&self.stiffness).zip(inertia) {
            *d = 2.0 * self.damping_ratio * (k * i).sqrt();
        }
        self.move_target(target);
    }

    /// Moves the drive targets, keeping the damping of the last [`Scene::set_target`].
    pub(crate) fn move_target(&mut self, target: &Pose) {
        for (j, angle) in target.iter().enumerate() {
            let (k, d) = (self.stiffness[j], self.damping[j]);
            let Some((mb, id)) = self.world.multibody_joints.get_mut(self.joints[j]) else {
                continue;
            };
            let Some(link) = mb.link_mut(id) else {
                continue;
            };
            let dof = link.assembly_id();
            let multibody_damping = match self.drive {
                Drive::Spring => {
                    link.joint.set_spring(ANG_X, k, *angle);
                    d
                }
                Drive::Motor => {
                    link.joint
                        .data
                        .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                        .set_motor_position(JointAxis::AngX, *angle, k, d);
                    0.0
                }
            };
            mb.damping_mut()[dof] = multibody_damping;
        }
    }

    /// The inertia about each joint axis of everything it moves, at pose `q`, kg·m²
    /// (the diagonal of the joint-space mass matrix).
    pub(crate) fn axis_inertias(&self, q: &Pose) -> [f64; JOINTS] {
        let frames = self.frames(q);
        std::array::from_fn(|j| {
            let z: Vector3<f64> = frames[j].r.column(2).into();
            let o = frames[j].p;
            (j..JOINTS)
                .map(|k| {
                    let l = &self.robot.joints[k].link;
                    let zk = (frames[k].r * l.inertia_axes).transpose() * z;
                    let rot = zk.component_mul(&zk).dot(&l.inertia);
                    let c = frames[k].point(&l.com) - o;
                    rot + l.mass * z.cross(&c).norm_squared()
                })
                .sum()
        })
    }

    /// Link frames `F_j` at pose `q` from the true geometry (the bench's own kinematics).
    pub(crate) fn frames(&self, q: &Pose) -> [Frame; JOINTS] {
        let mut f = Frame::identity();
        std::array::from_fn(|j| {
            f = f.mul(&self.origins[j]).rotate_z(q[j]);
            f
        })
    }

    /// The pose of link `j`'s body (its joint frame after rotation), world frame.
    pub(crate) fn link_pose(&self, j: usize) -> Frame {
        to_frame(self.world.bodies[self.links[j]].position())
    }

    /// The true gripper frame, from the last link body.
    pub(crate) fn tool(&self) -> Frame {
        self.link_pose(JOINTS - 1).mul(&self.gripper)
    }

    /// Advances one step of `dt` seconds with `forces` (force, point of
    /// application, world frame) acting on the last link, replacing those of
    /// the previous step.
    pub(crate) fn step(&mut self, forces: &[(Vector3<f64>, Vector3<f64>)], dt: f64) {
        self.world.integration_parameters.dt = dt;
        let rb = &mut self.world.bodies[self.links[JOINTS - 1]];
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
