//! The calibration model: nominal robot + nominal rig, and the named parameter vector.
//!
//! Parameter order (SI units): robot `a1 b1 alpha1 beta1 … a6 b6 alpha6 beta6
//! a7 b7 c7 alpha7 beta7 gamma7` (errors, zero at nominal; a prismatic joint
//! `j`'s four are `d_j scale_j alpha_j beta_j`, see [`ParamLayout::joint_motion`]), then the ground
//! points `B1.x B1.y B1.z …` and gripper points `G1.x …` (absolute coordinates),
//! then the zero-setting errors `dl1 …`, and, in a model made with
//! [`Model::with_sensor_gain`], the sensors' scale errors `gain1 …`, and,
//! in a model made with [`Model::with_joint_compliance`], the joints'
//! compliances `c1 … c6` (rad/(N·m)) last. A
//! tracker rig has no ground points and no sensors: after the robot come the
//! tracker's pose errors `T.x T.y T.z T.alpha T.beta T.gamma` (zero at
//! nominal: the true tracker frame is `T_nom·Trans(x, y, z)·Rx(α)·Ry(β)·Rz(γ)`),
//! then its reflectors `R1.x …` as gripper points.

pub(crate) mod assets;
pub mod calibrated;
pub mod dh;
pub mod frame;
pub(crate) mod joint_map;
pub mod poses;
pub(crate) mod rig;
pub mod rig_toml;
pub(crate) mod robot;
pub(crate) mod tracker;
pub mod urdf;

pub use assets::{BUILTIN_RIGS, BUILTIN_ROBOTS, Shape, Source};
pub use joint_map::JointMap;
pub use rig::{Layout, Point, Rig, Sensor, SensorHardware};
pub use robot::{JOINTS, Joint, JointKind, Link, MAX_JOINTS, Robot};
pub use tracker::{Tracker, TrackerHardware};

use crate::model::frame::Frame;
use nalgebra::DVector;

/// Number of robot parameters of a 6R arm: `6 + 4R` ([`ParamLayout::robot_params`]
/// for any joint count).
pub const ROBOT_PARAMS: usize = 6 + 4 * JOINTS;

/// What a parameter is, for units, scaling and perturbation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ParamKind {
    /// A robot translation error (`a_j`, `b_j`, `c_7`), m.
    RobotTranslation,
    /// A robot rotation error (`alpha_j`, `beta_j`, `gamma_7`), rad.
    RobotRotation,
    /// A ground-point coordinate, m.
    Ground,
    /// A gripper-point coordinate, m.
    Gripper,
    /// A sensor zero-setting error, m.
    ZeroOffset,
    /// A sensor scale (gain) error, relative (dimensionless).
    Gain,
    /// A joint's compliance `c_j` (`δq_j = c_j·τ_j`), rad/(N·m).
    Compliance,
    /// A prismatic joint's compliance `c_j` (`δq_j = c_j·F_j`, the force
    /// along its axis), m/N.
    LinearCompliance,
    /// A prismatic joint's travel scale error `scale_j` (its travel is
    /// `(1 + scale_j)·q_j`), relative (dimensionless).
    JointScale,
    /// A rotation error of the tracker's frame (`T.alpha T.beta T.gamma`), rad.
    /// The tracker's translation errors are [`ParamKind::Ground`], its
    /// reflectors [`ParamKind::Gripper`].
    GroundRotation,
}

impl ParamKind {
    /// True for angles (radians), false for lengths (metres).
    pub fn is_angle(self) -> bool {
        matches!(self, ParamKind::RobotRotation | ParamKind::GroundRotation)
    }

    /// The unit of the kind's values (SI), as `parameters.csv` writes it.
    pub fn unit(self) -> &'static str {
        match self {
            ParamKind::Gain | ParamKind::JointScale => "1",
            ParamKind::Compliance => "rad/(N·m)",
            ParamKind::LinearCompliance => "m/N",
            k if k.is_angle() => "rad",
            _ => "m",
        }
    }
}

/// Where each parameter sits in the vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamLayout {
    /// Number of robot joints (the robot's parameters are `4·joints + 6`).
    pub joints: usize,
    /// Which joints are prismatic (index `j` for joint `j`, 0-based; the
    /// entries past `joints` are false).
    pub prismatic: [bool; MAX_JOINTS],
    /// Number of ground points.
    pub n_ground: usize,
    /// Number of gripper points.
    pub n_gripper: usize,
    /// Number of sensors.
    pub n_sensors: usize,
    /// Whether each sensor has a scale (gain) parameter after the `dl`s.
    pub sensor_gain: bool,
    /// Whether each joint has a compliance parameter, last.
    pub joint_compliance: bool,
    /// Whether the rig is a tracker's (six pose errors after the ground points).
    pub tracker: bool,
}

impl ParamLayout {
    /// `f·Trans(a_j, b_j, 0)·Rx(α_j)·Ry(β_j)`: revolute joint `j`'s error
    /// parameters in `x` applied to `f` (its nominal origin, or the chain up
    /// to it); [`ParamLayout::joint_motion`] for either kind.
    pub(crate) fn joint_error(f: &Frame, x: &DVector<f64>, j: usize) -> Frame {
        let i = Self::joint(j);
        f.translate(&nalgebra::Vector3::new(x[i], x[i + 1], 0.0))
            .rotate_x(x[i + 2])
            .rotate_y(x[i + 3])
    }

    /// Whether joint `j` (0-based) is prismatic.
    pub(crate) fn is_prismatic(&self, j: usize) -> bool {
        self.prismatic.get(j).copied().unwrap_or(false)
    }

    /// `f` (joint `j`'s nominal origin, or the chain up to it) with joint
    /// `j`'s error parameters in `x` and its motion `q` applied: a revolute
    /// joint's `f·Trans(a_j, b_j, 0)·Rx(α_j)·Ry(β_j)·Rz(q)`, a prismatic
    /// joint's `f·Rx(α_j)·Ry(β_j)·Trans(0, 0, d_j + (1 + scale_j)·q)`.
    ///
    /// A prismatic joint's errors are its axis direction (`α_j`, `β_j`), the
    /// zero offset of its travel (`d_j`) and the scale of its travel
    /// (`scale_j`). Its axis position has no parameter: a constant
    /// translation commutes with the travel, so the next joints' `a`, `b`
    /// and the gripper's `a`, `b`, `c` carry it. For the same reason `d_j`
    /// is not identifiable (it is a translation along the axis, carried the
    /// same way): it is there so that a truth may hold it, and the
    /// identifiability analysis names it in the null space.
    pub fn joint_motion(&self, f: &Frame, x: &DVector<f64>, j: usize, q: f64) -> Frame {
        if !self.is_prismatic(j) {
            return Self::joint_error(f, x, j).rotate_z(q);
        }
        let i = Self::joint(j);
        f.rotate_x(x[i + 2])
            .rotate_y(x[i + 3])
            .translate(&nalgebra::Vector3::new(
                0.0,
                0.0,
                x[i] + (1.0 + x[i + 1]) * q,
            ))
    }

    /// `f·Trans(a_7, b_7, c_7)·Rx(α_7)·Ry(β_7)·Rz(γ_7)`: the gripper frame's
    /// error parameters in `x` (of a robot with `joints` joints) applied to `f`.
    pub(crate) fn gripper_error(f: &Frame, x: &DVector<f64>, joints: usize) -> Frame {
        let i = 4 * joints;
        f.translate(&nalgebra::Vector3::new(x[i], x[i + 1], x[i + 2]))
            .rotate_x(x[i + 3])
            .rotate_y(x[i + 4])
            .rotate_z(x[i + 5])
    }

    /// Total number of parameters.
    pub(crate) fn len(&self) -> usize {
        let compliances = if self.joint_compliance {
            self.joints
        } else {
            0
        };
        self.gains_end() + compliances
    }

    /// One past the last gain (past the last `dl` without gains).
    fn gains_end(&self) -> usize {
        let gains = if self.sensor_gain { self.n_sensors } else { 0 };
        self.dl(self.n_sensors) + gains
    }

    /// Index of joint `j`'s compliance (0-based), if the layout has them.
    pub(crate) fn compliance(&self, j: usize) -> Option<usize> {
        self.joint_compliance.then(|| self.gains_end() + j)
    }

    /// Number of tracker pose errors: 6 for a tracker rig, else 0.
    fn tracker_len(&self) -> usize {
        if self.tracker { 6 } else { 0 }
    }

    /// Index of the tracker's `T.x` (then `T.y T.z T.alpha T.beta T.gamma`).
    pub(crate) fn tracker(&self) -> usize {
        self.robot_params() + 3 * self.n_ground
    }

    /// Readings per pose: one per wire sensor, three (x y z) per reflector.
    pub(crate) fn readings(&self) -> usize {
        if self.tracker {
            3 * self.n_gripper
        } else {
            self.n_sensors
        }
    }

    /// Index of `a_j` for joint `j` (0-based); `alpha_j` is `+2`.
    pub(crate) fn joint(j: usize) -> usize {
        4 * j
    }

    /// Index of `a7` in a 6R arm (the gripper block `a7 b7 c7 alpha7 beta7
    /// gamma7`; [`ParamLayout::gripper_frame`] for any joint count).
    pub const GRIPPER_FRAME: usize = 4 * JOINTS;

    /// Index of the gripper block's first parameter (`a7` for six joints,
    /// `a{N+1}` for N).
    pub fn gripper_frame(&self) -> usize {
        4 * self.joints
    }

    /// Number of robot parameters: four per joint and the gripper frame's six.
    pub fn robot_params(&self) -> usize {
        4 * self.joints + 6
    }

    /// Index of ground point `i`'s x coordinate.
    pub fn ground(&self, i: usize) -> usize {
        self.robot_params() + 3 * i
    }

    /// Index of gripper point `k`'s x coordinate.
    pub fn gripper(&self, k: usize) -> usize {
        self.tracker() + self.tracker_len() + 3 * k
    }

    /// Index of sensor `i`'s zero-setting error.
    pub(crate) fn dl(&self, i: usize) -> usize {
        self.gripper(self.n_gripper) + i
    }

    /// Index of sensor `i`'s scale error, if the layout has them.
    pub(crate) fn gain(&self, i: usize) -> Option<usize> {
        self.sensor_gain.then(|| self.dl(self.n_sensors) + i)
    }

    /// The kind of parameter `idx`.
    pub fn kind(&self, idx: usize) -> ParamKind {
        if idx < self.robot_params() {
            if idx < self.gripper_frame() && idx % 4 == 1 && self.is_prismatic(idx / 4) {
                return ParamKind::JointScale;
            }
            let angle = if idx < self.gripper_frame() {
                idx % 4 >= 2
            } else {
                idx - self.gripper_frame() >= 3
            };
            if angle {
                ParamKind::RobotRotation
            } else {
                ParamKind::RobotTranslation
            }
        } else if idx < self.tracker() {
            ParamKind::Ground
        } else if idx < self.gripper(0) {
            if idx - self.tracker() < 3 {
                ParamKind::Ground
            } else {
                ParamKind::GroundRotation
            }
        } else if idx < self.dl(0) {
            ParamKind::Gripper
        } else if idx < self.dl(self.n_sensors) {
            ParamKind::ZeroOffset
        } else if idx < self.gains_end() {
            ParamKind::Gain
        } else if self.is_prismatic(idx - self.gains_end()) {
            ParamKind::LinearCompliance
        } else {
            ParamKind::Compliance
        }
    }
}

/// A nominal robot and rig, ready for kinematics (Pinocchio's `Model`: constant).
///
/// Built once from its robot and rig ([`Model::new`]) and read through
/// methods, so what it derives from them (the parameter layout, the zeroing
/// lengths, the parameter names) cannot go stale: another robot or rig is
/// another model.
#[derive(Debug, Clone)]
pub struct Model {
    /// The nominal robot ([`Model::robot`]).
    pub(crate) robot: Robot,
    /// The nominal rig ([`Model::rig`]).
    pub(crate) rig: Rig,
    /// Parameter layout for this robot and rig (derived: [`Model::layout`]).
    pub(crate) layout: ParamLayout,
    /// Nominal nozzle-to-wire-end distance of each sensor at the home pose, m
    /// (derived: [`Model::l0`]).
    pub(crate) l0: Vec<f64>,
    /// The pose the encoders are zeroed at (the rig's home for a 6R arm).
    home: Vec<f64>,
    names: Vec<String>,
}

impl Model {
    /// Builds the model and its zeroing lengths from nominal assets: the
    /// encoders are zeroed at the rig's home pose.
    ///
    /// # Panics
    /// If the rig's home and workspace do not have one value per joint of
    /// the robot (a caller's bug: a model built from user input goes through
    /// [`Model::try_new`], which refuses it).
    pub fn new(robot: Robot, rig: Rig) -> Model {
        Model::try_new(robot, rig).unwrap_or_else(|e| panic!("{}", e.message()))
    }

    /// As [`Model::new`], a rig whose home pose or workspace has not one value
    /// per joint of the robot refused, naming the rig, the robot and both
    /// lengths (a 6R rig asset given a 7-joint arm), and one whose
    /// [`Rig::prismatic_joints`] (the joints its values give in metres) are
    /// not the robot's prismatic joints.
    pub fn try_new(robot: Robot, rig: Rig) -> crate::error::Result<Model> {
        let n = robot.joints.len();
        if rig.home.len() != n || rig.workspace.len() != n {
            return Err(crate::error::Error::input(format!(
                "rig `{}` has a home pose of {} joint values and a workspace of {}: expected {n}, one per joint of robot `{}`",
                rig.name,
                rig.home.len(),
                rig.workspace.len(),
                robot.name
            )));
        }
        let prismatic = robot.prismatic_joints();
        if rig.prismatic_joints != prismatic {
            let numbers = |v: &[usize]| {
                let v: Vec<String> = v.iter().map(|j| (j + 1).to_string()).collect();
                format!("[{}]", v.join(", "))
            };
            return Err(crate::error::Error::input(format!(
                "rig `{}` gives joints {} in metres (`prismatic_joints`): expected {}, the prismatic joints of robot `{}` (their home_deg/min_deg/max_deg in metres, the others in degrees)",
                rig.name,
                numbers(&rig.prismatic_joints),
                numbers(&prismatic),
                robot.name
            )));
        }
        let home = rig.home.to_vec();
        Ok(Model::new_at(robot, rig, home))
    }

    /// The nominal robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The nominal rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The parameter layout for this robot and rig (derived from them when
    /// the model is built).
    pub fn layout(&self) -> &ParamLayout {
        &self.layout
    }

    /// The nominal nozzle-to-wire-end distance of each sensor at the home
    /// pose, m: readings are `distance − l0 + dl`, the encoder zeroed at home.
    pub fn l0(&self) -> &[f64] {
        &self.l0
    }

    /// As [`Model::new`], the encoders zeroed at `home` (one value per joint,
    /// rad or m), whatever the rig's home and workspace hold (a study of a
    /// robot on a rig made for another arm; the bench and the planner read
    /// the rig's).
    ///
    /// # Panics
    /// If `home`'s length is not the robot's joint count (a caller's bug).
    pub fn new_at(robot: Robot, rig: Rig, home: Vec<f64>) -> Model {
        assert_eq!(home.len(), robot.joints.len(), "one home angle per joint");
        let mut prismatic = [false; MAX_JOINTS];
        for (p, joint) in prismatic.iter_mut().zip(&robot.joints) {
            *p = joint.kind == JointKind::Prismatic;
        }
        let layout = ParamLayout {
            joints: robot.joints.len(),
            prismatic,
            n_ground: rig.ground.len(),
            n_gripper: rig.gripper.len(),
            n_sensors: rig.sensors.len(),
            sensor_gain: false,
            joint_compliance: false,
            tracker: rig.tracker.is_some(),
        };
        let names = param_names(&robot, &rig);
        let mut model = Model {
            robot,
            rig,
            layout,
            l0: Vec::new(),
            home,
            names,
        };
        // The nominal forward kinematics, without the error parameters (all zero
        // at nominal), so the model needs nothing of `kinematics`.
        let tool = model.robot.nominal_tool(&model.home);
        model.l0 = model
            .rig
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| {
                (model.rig.ground[s.ground].xyz - tool.point(&model.rig.wire_end(i))).norm()
            })
            .collect();
        model
    }

    /// The same model with every wire ending at its gripper point, the rig's
    /// eyelets dropped ([`Rig::with_shared_points`]): what an identifier that
    /// assumes shared points fits. Same parameters, zeroing lengths anew.
    pub fn with_shared_points(self) -> Model {
        if !self.rig.has_eyelets() {
            return self;
        }
        let layout = self.layout;
        Model::new_at(self.robot, self.rig.with_shared_points(), self.home).with_extensions(&layout)
    }

    /// The same model with the sensor gains and joint compliances `layout`
    /// has (a layout of this model's rig: what an estimate's parameter vector
    /// is laid out in); the ones it has already are kept.
    pub fn with_extensions(self, layout: &ParamLayout) -> Model {
        let mut m = self;
        if layout.sensor_gain {
            m = m.with_sensor_gain();
        }
        if layout.joint_compliance {
            m = m.with_joint_compliance();
        }
        m
    }

    /// The same model with a scale (gain) parameter per sensor, `gain1 …`,
    /// after the zero-setting errors: readings become `(1 + gain)(d − L0) + dl`.
    /// Nominal gains are zero. A model that has them is returned unchanged.
    pub fn with_sensor_gain(mut self) -> Model {
        if !self.layout.sensor_gain {
            self.layout.sensor_gain = true;
            // The gains sit before any compliances.
            let at = self.layout.dl(self.layout.n_sensors);
            self.names.splice(
                at..at,
                (1..=self.layout.n_sensors).map(|i| format!("gain{i}")),
            );
        }
        self
    }

    /// The same model with a compliance per joint, `c1 … c6` (rad/(N·m)),
    /// last: the joints deflect by `δq_j = c_j·τ_j(q)` under the known loads
    /// (see `crate::kinematics::compliance`) and the readings are those of
    /// `q + δq`. Nominal compliances are zero (rigid joints). A model that has
    /// them is returned unchanged.
    pub fn with_joint_compliance(mut self) -> Model {
        if !self.layout.joint_compliance {
            self.layout.joint_compliance = true;
            self.names
                .extend((1..=self.layout.joints).map(|j| format!("c{j}")));
        }
        self
    }

    /// The parameter names, in vector order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Index of a parameter by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.layout.len()
    }

    /// Number of sensors.
    pub fn n_sensors(&self) -> usize {
        self.layout.n_sensors
    }

    /// Readings per pose: one per wire sensor, or x y z per tracker reflector.
    pub fn n_readings(&self) -> usize {
        self.layout.readings()
    }

    /// The σ of one reading the estimators assume unless told, m: the wire
    /// sensors' repeatability; for a tracker, the RMS over x y z of its
    /// along- and across-beam σ at its range to the first reflector at home.
    pub fn reading_sigma(&self) -> f64 {
        match (&self.rig.tracker, self.rig.gripper.first()) {
            (Some(t), Some(g)) => {
                let d = (self.robot.nominal_tool(&self.home).point(&g.xyz) - t.pose.p).norm();
                let (a, c) = (t.hardware.sigma_along(d), t.hardware.sigma_across(d));
                ((a * a + 2.0 * c * c) / 3.0).sqrt()
            }
            _ => self.rig.hardware.repeatability,
        }
    }

    /// The nominal parameter vector: zero robot errors, the nominal points and
    /// the sensors' zero offsets.
    pub fn nominal_params(&self) -> DVector<f64> {
        let mut x = DVector::zeros(self.layout.len());
        for (i, p) in self.rig.ground.iter().enumerate() {
            x.fixed_rows_mut::<3>(self.layout.ground(i))
                .copy_from(&p.xyz);
        }
        for (k, p) in self.rig.gripper.iter().enumerate() {
            x.fixed_rows_mut::<3>(self.layout.gripper(k))
                .copy_from(&p.xyz);
        }
        for (i, s) in self.rig.sensors.iter().enumerate() {
            x[self.layout.dl(i)] = s.zero_offset;
        }
        x
    }

    /// Number of robot joints.
    pub fn n_joints(&self) -> usize {
        self.layout.joints
    }

    /// The pose the encoders are zeroed at, rad.
    pub fn home(&self) -> &[f64] {
        &self.home
    }

    /// The nominal transform `N_j` (0..N are the joints, N is the gripper's).
    pub(crate) fn origin(&self, j: usize) -> &Frame {
        if j < self.layout.joints {
            &self.robot.joints[j].origin
        } else {
            &self.robot.gripper
        }
    }
}

/// The names in vector order (a prismatic joint's four are `d_j scale_j
/// alpha_j beta_j`); the gripper block is numbered after the last joint
/// (`a7 … gamma7` for six joints).
fn param_names(robot: &Robot, rig: &Rig) -> Vec<String> {
    let mut names = Vec::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        let four = match joint.kind {
            JointKind::Revolute => ["a", "b", "alpha", "beta"],
            JointKind::Prismatic => ["d", "scale", "alpha", "beta"],
        };
        for p in four {
            names.push(format!("{p}{}", j + 1));
        }
    }
    let g = robot.joints.len() + 1;
    for p in ["a", "b", "c", "alpha", "beta", "gamma"] {
        names.push(format!("{p}{g}"));
    }
    for p in &rig.ground {
        for c in ["x", "y", "z"] {
            names.push(format!("{}.{c}", p.name));
        }
    }
    if rig.tracker.is_some() {
        for c in ["x", "y", "z", "alpha", "beta", "gamma"] {
            names.push(format!("T.{c}"));
        }
    }
    for p in &rig.gripper {
        for c in ["x", "y", "z"] {
            names.push(format!("{}.{c}", p.name));
        }
    }
    for i in 1..=rig.sensors.len() {
        names.push(format!("dl{i}"));
    }
    names
}
