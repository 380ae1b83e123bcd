//! The bench's physics settings: time step, drives, settling, noise, sampling.

use crate::error::{Error, Result};
use crate::model::robot::{JOINTS, JointKind, Robot};
use serde::{Deserialize, Serialize};

/// Joint stiffness used in ideal mode, N·m/rad: rigid for any practical purpose
/// (a 50 N·m wire load deflects a joint by 5e-11 rad).
pub(crate) const IDEAL_STIFFNESS: f64 = 1e12;

/// Default joint repeatability σ per joint, rad (see [`PhysicsConfig::joint_repeatability`]).
/// Tuned so that ISO 9283 on the DOGHI stand-in gives the paper's measured
/// figures (§V.A; the measurement is in docs/iso9283.md).
pub const DEFAULT_JOINT_REPEATABILITY: [f64; JOINTS] = [3.8e-4, 3.8e-4, 3.8e-4, 1e-3, 1e-3, 1e-3];

/// Default lost motion per joint, rad (see [`PhysicsConfig::lost_motion`]),
/// tuned with [`DEFAULT_JOINT_REPEATABILITY`].
pub(crate) const DEFAULT_LOST_MOTION: [f64; JOINTS] =
    [3.7e-3, 3.7e-3, 3.7e-3, 7.2e-3, 7.2e-3, 7.2e-3];

/// Default drive stiffness of a revolute joint, N·m/rad.
const DEFAULT_STIFFNESS: f64 = 5e4;

/// Defaults of a prismatic joint (a ball-screw linear axis with a preloaded
/// nut): axial stiffness, N/m (screw, nut and bearings in series, 100–500
/// N/µm on catalogue axes); repeatability σ, m (±5 µm catalogue class);
/// lost motion, m (a preloaded nut's few µm).
const PRISMATIC_STIFFNESS: f64 = 2e8;
const PRISMATIC_REPEATABILITY: f64 = 2e-6;
const PRISMATIC_LOST_MOTION: f64 = 5e-6;

/// A per-joint key's defaults: a 6R arm's value on joints 1 to 3, on its
/// wrist (4 to 6), and a prismatic joint's.
type Defaults = (f64, f64, f64);
const STIFFNESS: Defaults = (DEFAULT_STIFFNESS, DEFAULT_STIFFNESS, PRISMATIC_STIFFNESS);
const REPEATABILITY: Defaults = (
    DEFAULT_JOINT_REPEATABILITY[0],
    DEFAULT_JOINT_REPEATABILITY[3],
    PRISMATIC_REPEATABILITY,
);
const LOST_MOTION: Defaults = (
    DEFAULT_LOST_MOTION[0],
    DEFAULT_LOST_MOTION[3],
    PRISMATIC_LOST_MOTION,
);

/// How the joint drives hold the commanded angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// Rapier's implicit multibody joint springs: settle to the exact static
    /// deflection τ/K whatever the time step (the default).
    Spring,
    /// Rapier's force-based position motors: keep a static bias that depends on
    /// the time step; kept to show why the springs are the default.
    Motor,
}

/// Physics settings of the bench. Every field has a default; a scenario may override any.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time step, s.
    pub dt: f64,
    /// Joint drive stiffness per joint, N·m/rad (Harmonic Drive order:
    /// 1e4–1e5), N/m for a prismatic joint. One value per joint of the robot
    /// (a scenario's is checked against it, [`PhysicsConfig::for_robot`]).
    pub stiffness: Vec<f64>,
    /// Drive damping as a fraction of critical, `D = 2ζ√(K·I)` with `I` the
    /// inertia about the joint axis at the target pose.
    pub damping_ratio: f64,
    /// Joint drive model.
    pub drive: Drive,
    /// Constraint solver iterations per step (1 is enough for springs; motors need ~4).
    pub solver_iterations: usize,
    /// Gravity (−z, 9.81 m/s²) on the links.
    pub gravity: bool,
    /// Ideal mode: rigid joints, no gravity, no joint repeatability noise or
    /// lost motion, ideal sensors (no lip,
    /// stretch, non-linearity, quantisation or noise). Readings then equal the
    /// kinematic model at the true parameters.
    pub ideal: bool,
    /// Joint repeatability: one standard deviation per joint of a random
    /// offset of the drive's target, drawn afresh for every visit, rad (the
    /// scatter of a joint's servo and encoder from one arrival to the next);
    /// m for a prismatic joint.
    pub joint_repeatability: Vec<f64>,
    /// Lost motion per joint, rad: the width of the gear train's dead band.
    /// The link follows the motor through a play operator (see
    /// [`crate::bench::Play`]): after a motion longer than the band it trails
    /// the command by half the band, `−s·lost_motion/2` with `s` the sign of
    /// the joint's last motion, so a pose reached from two sides differs; m
    /// for a prismatic joint.
    pub lost_motion: Vec<f64>,
    /// Settled when the largest joint change over one step is below this, rad.
    pub settle_dq: f64,
    /// … and the largest joint rate `|Δq|/dt` is below this, rad/s.
    pub settle_velocity: f64,
    /// Steps allowed for settling after a move before the visit fails.
    pub max_settle_steps: usize,
    /// Time the pose is held still after settling, sampled like the rest, s
    /// (what a data logger averages over).
    pub hold_time: f64,
    /// Rate of the samples a visit yields through the move and the dwell, Hz.
    pub sample_rate: f64,
    /// Move along a minimum-jerk trajectory between poses; false steps the
    /// drive targets to the next pose at once (for settling studies).
    pub moves: bool,
    /// Peak joint speed of the moves between poses, rad/s (a prismatic
    /// joint's: the same number in m/s).
    pub max_joint_speed: f64,
    /// Peak joint acceleration of the moves between poses, rad/s² (m/s² for
    /// a prismatic joint).
    pub max_joint_accel: f64,
    /// Time step while moving between poses, s, taken down to a whole number
    /// of `dt` that divides the sample period (so every sample instant ends a
    /// step); the dwell always steps at `dt`. The settled readings do not
    /// depend on it (the dwell settles to the same equilibrium, to far below
    /// the encoder's count), only the move's own samples do; `move_dt = dt`
    /// steps the moves at `dt` too.
    pub move_dt: f64,
    /// Time step of the hold after settling, s, on the same rule as
    /// `move_dt`: the settled joints barely move, so the hold's samples and
    /// its mean are those of a hold stepped at `dt` (within 1e-9 m, tested);
    /// `hold_dt = dt` steps it at `dt`. Settling itself always steps at `dt`.
    pub hold_dt: f64,
    /// Least distance between two wires' centre lines, m (a 0.45 mm wire
    /// diameter plus a margin for sag and vibration).
    pub wire_clearance: f64,
    /// Check the wires against the links, the structure and each other at
    /// every recorded sample of each move (at `sample_rate`), by the settled
    /// pose's rules and clearance: a wire that touched something on the way
    /// may have been deflected or rubbed, so the pose the move reaches is
    /// marked infeasible with what clashed, how deep and when, and the robot
    /// goes on to the next pose. On by default; with the planned route
    /// (`[poses] route`) the scenarios then draw poses whose path from home
    /// the wires clear on the nominal model (docs/moves.md). False judges
    /// the settled pose alone.
    pub check_moves: bool,
}

/// The shortest time step the bench takes, s (below it a run steps for days).
const MIN_DT: f64 = 1e-5;

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt: 1e-3,
            stiffness: vec![DEFAULT_STIFFNESS; JOINTS],
            damping_ratio: 1.0,
            drive: Drive::Spring,
            solver_iterations: 1,
            gravity: true,
            ideal: false,
            joint_repeatability: DEFAULT_JOINT_REPEATABILITY.to_vec(),
            lost_motion: DEFAULT_LOST_MOTION.to_vec(),
            settle_dq: 1e-9,
            settle_velocity: 1e-6,
            max_settle_steps: 3000,
            hold_time: 0.1,
            sample_rate: 100.0,
            moves: true,
            max_joint_speed: 1.0,
            max_joint_accel: 4.0,
            move_dt: 0.01,
            hold_dt: 0.01,
            wire_clearance: 1e-3,
            check_moves: true,
        }
    }
}

impl PhysicsConfig {
    /// The ideal-mode settings (see [`PhysicsConfig::ideal`]), other fields at their defaults.
    pub fn ideal() -> Self {
        PhysicsConfig {
            ideal: true,
            ..PhysicsConfig::default()
        }
    }

    /// The defaults for `robot`'s joints (the other settings at their
    /// defaults): a 6R arm's are [`PhysicsConfig::default`]'s. For any other
    /// arm, the last three joints of an arm of more than three take the 6R
    /// wrist's values (joints 4 to 6), every other revolute joint the 6R
    /// arm's (joints 1 to 3), and a prismatic joint a ball-screw axis's:
    /// stiffness 2e8 N/m, repeatability σ 2e-6 m, lost motion 5e-6 m.
    pub fn for_robot(robot: &Robot) -> Self {
        let mut c = PhysicsConfig::default();
        for (_, defaults, v) in c.per_joint_mut() {
            *v = default_per_joint(robot, defaults);
        }
        c
    }

    /// Checks the per-joint vectors against `robot`: each of `given` (the
    /// keys a scenario sets) must have one value per joint, and each not
    /// given takes `robot`'s default ([`PhysicsConfig::for_robot`]). Errors
    /// name the key (`physics.lost_motion`), both lengths and the robot.
    pub fn resolve(&mut self, robot: &Robot, given: &[&str]) -> Result<()> {
        let n = robot.joints.len();
        for (key, defaults, v) in self.per_joint_mut() {
            if !given.contains(&key) {
                *v = default_per_joint(robot, defaults);
            } else if v.len() != n {
                return Err(Error::input(format!(
                    "expected {n} values (one per joint of robot `{}`), found {}",
                    robot.name,
                    v.len()
                ))
                .with_place(format!("physics.{key}")));
            }
        }
        Ok(())
    }

    /// Refuses per-joint vectors that have not one value per joint of
    /// `robot` (as [`PhysicsConfig::resolve`] with every key given).
    pub(crate) fn check_joints(&self, robot: &Robot) -> Result<()> {
        self.clone().resolve(robot, &PhysicsConfig::PER_JOINT_KEYS)
    }

    /// The keys of `[physics]` that hold one value per joint.
    pub(crate) const PER_JOINT_KEYS: [&'static str; 3] =
        ["stiffness", "joint_repeatability", "lost_motion"];

    /// The per-joint vectors by key, with their defaults.
    fn per_joint_mut(&mut self) -> [(&'static str, Defaults, &mut Vec<f64>); 3] {
        [
            ("stiffness", STIFFNESS, &mut self.stiffness),
            (
                "joint_repeatability",
                REPEATABILITY,
                &mut self.joint_repeatability,
            ),
            ("lost_motion", LOST_MOTION, &mut self.lost_motion),
        ]
    }

    /// Joint stiffness in effect: the configured one, or rigid in ideal mode.
    pub(crate) fn effective_stiffness(&self) -> Vec<f64> {
        if self.ideal {
            vec![IDEAL_STIFFNESS; self.stiffness.len()]
        } else {
            self.stiffness.clone()
        }
    }

    /// Joint repeatability σ in effect (zero in ideal mode), rad.
    pub(crate) fn effective_joint_repeatability(&self) -> Vec<f64> {
        if self.ideal {
            vec![0.0; self.joint_repeatability.len()]
        } else {
            self.joint_repeatability.clone()
        }
    }

    /// Lost motion in effect (zero in ideal mode), rad.
    pub(crate) fn effective_lost_motion(&self) -> Vec<f64> {
        if self.ideal {
            vec![0.0; self.lost_motion.len()]
        } else {
            self.lost_motion.clone()
        }
    }

    /// Whether gravity acts (never in ideal mode).
    pub(crate) fn effective_gravity(&self) -> bool {
        self.gravity && !self.ideal
    }

    /// Steps between two samples: the sample period must be a whole number of steps.
    pub(crate) fn sample_every(&self) -> Result<usize> {
        let n = 1.0 / (self.sample_rate * self.dt);
        let k = n.round();
        if (n - k).abs() > 1e-9 * n.max(1.0) || k < 1.0 {
            return Err(Error::input(format!(
                "physics.sample_rate: expected a rate whose period is a whole number of time steps (dt = {} s), found {} Hz",
                self.dt, self.sample_rate
            )));
        }
        Ok(k as usize)
    }

    /// Steps of `dt` in one step of a move: `move_dt` in whole `dt`s, at
    /// least one, cut to a divisor of the sample period.
    pub(crate) fn move_stride(&self) -> Result<usize> {
        self.stride(self.move_dt)
    }

    /// Steps of `dt` in one step of the hold (see [`PhysicsConfig::hold_dt`]).
    pub(crate) fn hold_stride(&self) -> Result<usize> {
        self.stride(self.hold_dt)
    }

    /// `step` in whole `dt`s, at least one, cut to a divisor of the sample period.
    fn stride(&self, step: f64) -> Result<usize> {
        let whole = ((step / self.dt) * (1.0 + 1e-9)).floor().max(1.0) as usize;
        let every = self.sample_every()?;
        Ok((1..=whole.min(every))
            .rev()
            .find(|k| every.is_multiple_of(*k))
            .unwrap_or(1))
    }

    /// Checks every setting; errors name the key under `physics.`.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, want: &str, v: f64| {
            Err(Error::input(format!(
                "physics.{key}: expected {want}, found {v}"
            )))
        };
        let positive = [
            ("dt", self.dt),
            ("damping_ratio", self.damping_ratio),
            ("settle_dq", self.settle_dq),
            ("settle_velocity", self.settle_velocity),
            ("sample_rate", self.sample_rate),
            ("max_joint_speed", self.max_joint_speed),
            ("max_joint_accel", self.max_joint_accel),
            ("move_dt", self.move_dt),
            ("hold_dt", self.hold_dt),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "a finite positive number", v);
            }
        }
        for (j, k) in self.stiffness.iter().enumerate() {
            if !(k.is_finite() && *k > 0.0) {
                return bad(
                    &format!("stiffness[{j}]"),
                    "a positive stiffness in N·m/rad (N/m for a prismatic joint)",
                    *k,
                );
            }
        }
        for (key, values) in [
            ("joint_repeatability", &self.joint_repeatability),
            ("lost_motion", &self.lost_motion),
        ] {
            for (j, v) in values.iter().enumerate() {
                if !(v.is_finite() && *v >= 0.0) {
                    return bad(
                        &format!("{key}[{j}]"),
                        "a finite non-negative angle in rad (m for a prismatic joint)",
                        *v,
                    );
                }
            }
        }
        for (key, v) in [
            ("wire_clearance", self.wire_clearance),
            ("hold_time", self.hold_time),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, "a finite non-negative number", v);
            }
        }
        // Physical ranges: past them a run steps for days, or a value is a unit slip.
        for (key, want, v, lo, hi) in [
            (
                "dt",
                "a time step of at least 1e-5 s",
                self.dt,
                MIN_DT,
                f64::MAX,
            ),
            (
                "move_dt",
                "a time step of at least 1e-5 s",
                self.move_dt,
                MIN_DT,
                f64::MAX,
            ),
            (
                "hold_dt",
                "a time step of at least 1e-5 s",
                self.hold_dt,
                MIN_DT,
                f64::MAX,
            ),
            (
                "hold_time",
                "a hold of at most 60 s",
                self.hold_time,
                0.0,
                60.0,
            ),
            (
                "sample_rate",
                "a sample rate from 1 to 100000 Hz",
                self.sample_rate,
                1.0,
                1e5,
            ),
            (
                "max_joint_speed",
                "a joint speed from 0.001 to 100 rad/s",
                self.max_joint_speed,
                1e-3,
                100.0,
            ),
            (
                "max_joint_accel",
                "a joint acceleration from 0.001 to 10000 rad/s²",
                self.max_joint_accel,
                1e-3,
                1e4,
            ),
            (
                "damping_ratio",
                "a damping ratio of at most 100",
                self.damping_ratio,
                0.0,
                100.0,
            ),
            (
                "settle_dq",
                "a settle step of at most 0.01 rad",
                self.settle_dq,
                0.0,
                0.01,
            ),
            (
                "settle_velocity",
                "a settle velocity of at most 0.1 rad/s",
                self.settle_velocity,
                0.0,
                0.1,
            ),
            (
                "wire_clearance",
                "a clearance of at most 1 m",
                self.wire_clearance,
                0.0,
                1.0,
            ),
        ] {
            if !(lo..=hi).contains(&v) {
                return bad(key, want, v);
            }
        }
        for (key, values) in [
            ("joint_repeatability", &self.joint_repeatability),
            ("lost_motion", &self.lost_motion),
            ("stiffness", &self.stiffness),
        ] {
            let (want, hi) = if key == "stiffness" {
                ("a stiffness of at most 1e15 N·m/rad (1e12 is rigid)", 1e15)
            } else {
                (
                    "an angle of at most 0.05 rad (2.9°; a real arm's is below 1 mrad)",
                    0.05,
                )
            };
            if let Some((j, v)) = values.iter().enumerate().find(|(_, v)| **v > hi) {
                return bad(&format!("{key}[{j}]"), want, *v);
            }
        }
        if self.solver_iterations > 1000 || self.max_settle_steps > 10_000_000 {
            return Err(Error::input(format!(
                "physics.solver_iterations / max_settle_steps: expected at most 1000 iterations and 10000000 steps, found {} and {}",
                self.solver_iterations, self.max_settle_steps
            )));
        }
        if self.dt > 0.01 {
            return bad("dt", "a time step of at most 0.01 s", self.dt);
        }
        if self.move_dt > 0.01 {
            return bad("move_dt", "a time step of at most 0.01 s", self.move_dt);
        }
        if self.hold_dt > 0.01 {
            return bad("hold_dt", "a time step of at most 0.01 s", self.hold_dt);
        }
        if self.solver_iterations == 0 {
            return Err(Error::input(
                "physics.solver_iterations: expected at least 1 iteration, found 0",
            ));
        }
        if self.max_settle_steps == 0 {
            return Err(Error::input(
                "physics.max_settle_steps: expected at least 1 step, found 0",
            ));
        }
        self.sample_every().map(|_| ())
    }
}

/// `robot`'s values of a per-joint key from its `defaults` (the rule of
/// [`PhysicsConfig::for_robot`]).
fn default_per_joint(robot: &Robot, (arm, wrist, prismatic): Defaults) -> Vec<f64> {
    let n = robot.joints.len();
    robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| match joint.kind {
            JointKind::Prismatic => prismatic,
            JointKind::Revolute if n > 3 && j + 3 >= n => wrist,
            JointKind::Revolute => arm,
        })
        .collect()
}
