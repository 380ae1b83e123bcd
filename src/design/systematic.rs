//! The bench's systematic reading errors at the nominal geometry, for the
//! prediction (docs/prediction.md): what the same visit order moves the same
//! way in every trial, so that it biases the estimate instead of scattering it.
//!
//! - Lost motion: the links follow the motors through the gear trains' play
//!   ([`Play`]), so each visit's joint offset is fixed by the visit order.
//! - Compliance: the links settle at `q + τ/K` under gravity and the wires'
//!   pull (τ from the nominal links' masses and the nominal wires' tension).
//! - The nozzle lip: the wire wraps around it, so the length read is the
//!   wrap plus the free span, not the straight distance the model uses.
//!
//! Each is taken to first order at the nominal geometry; the true robot's
//! deviations change them by a second-order amount.

use crate::bench::{PhysicsConfig, Play, Reel};
use crate::error::{Error, Result};
use crate::kinematics::compliance::{joint_loads, link_weights};
use crate::kinematics::{self, link_frames, wire_end};
use crate::model::Model;
use crate::model::poses::Pose;
use nalgebra::DVector;
use serde::Serialize;

use super::plan::NominalRig;

/// Which of the bench's systematic effects a prediction models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Systematics {
    /// Lost motion with its sign from the visit order (else as random noise).
    pub lost_motion: bool,
    /// Joint compliance under gravity and the wires' pull.
    pub compliance: bool,
    /// The wire's wrap around the nozzle lip.
    pub lip: bool,
}

impl Systematics {
    /// Every effect modelled.
    pub const ALL: Systematics = Systematics {
        lost_motion: true,
        compliance: true,
        lip: true,
    };
    /// None: the noise-only prediction.
    pub const NONE: Systematics = Systematics {
        lost_motion: false,
        compliance: false,
        lip: false,
    };

    /// Whether any effect is modelled.
    pub fn any(&self) -> bool {
        self.lost_motion || self.compliance || self.lip
    }
}

impl std::str::FromStr for Systematics {
    type Err = crate::error::Error;

    /// Parses `all`, `none` or a comma list of `lost-motion`, `compliance`,
    /// `lip`.
    fn from_str(text: &str) -> Result<Systematics> {
        match text.trim() {
            "all" => return Ok(Systematics::ALL),
            "none" => return Ok(Systematics::NONE),
            _ => {}
        }
        let mut s = Systematics::NONE;
        for word in text.split(',').map(str::trim) {
            match word {
                "lost-motion" => s.lost_motion = true,
                "compliance" => s.compliance = true,
                "lip" => s.lip = true,
                _ => {
                    return Err(Error::input(format!(
                        "expected all, none or a comma list of lost-motion, compliance, lip; found `{word}` in `{text}`"
                    ))
                    .with_place("systematics"));
                }
            }
        }
        Ok(s)
    }
}

/// The systematic errors of a sequence of visits.
#[derive(Debug, Clone)]
pub struct VisitBias {
    /// Per visit, every sensor's reading error (bench minus model, both
    /// zeroed at the rig's home), m.
    pub readings: Vec<DVector<f64>>,
    /// Per visit, the links' offset from the command, rad.
    pub joints: Vec<Pose>,
    /// The links' offset at the zeroing visit (home), rad.
    pub home: Pose,
}

/// Static joint torques at `q` for the parameters `x`: gravity on every link
/// downstream of each joint (when `gravity`) and the pull of each of `reels`
/// at its wire's end (none for an empty slice). What the bench's compliant
/// drives deflect by, divided by their stiffness.
pub fn static_torques(
    model: &Model,
    x: &DVector<f64>,
    reels: &[Reel],
    q: &Pose,
    gravity: bool,
) -> Vec<f64> {
    let frames = link_frames(model, x, q);
    let n = model.n_joints();
    let tool = frames[n];
    let mut forces = if gravity {
        link_weights(model, &frames[..n])
    } else {
        Vec::new()
    };
    for (i, reel) in reels.iter().enumerate() {
        let end = tool.point(&wire_end(model, x, i));
        forces.push((n - 1, end, reel.wire(&end).force()));
    }
    joint_loads(model, &frames[..n], &forces)
}

/// The systematic errors of visiting `visits` in order after the bench's
/// zeroing visit at the rig's home, with `which` effects on `physics`.
/// Poses outside the robot's joint ranges are not moved to (as the bench
/// refuses them) and get zero errors.
pub fn visit_bias(
    model: &Model,
    physics: &PhysicsConfig,
    visits: &[Pose],
    which: Systematics,
) -> Result<VisitBias> {
    let x = model.nominal_params();
    let rig = NominalRig::new(model, physics)?;
    let reels = rig.reels();
    let stiffness = physics.effective_stiffness();
    let gravity = physics.effective_gravity();
    let lost = if which.lost_motion {
        physics.effective_lost_motion()
    } else {
        vec![0.0; model.n_joints()]
    };
    let ranges = model.robot.ranges();
    // The bench's play starts centred on zero and first moves home.
    let mut play = Play::new(lost, Pose::zeros(model.n_joints()));
    let offset = |play: &mut Play, q: &Pose| -> Pose {
        let link = play.follow(q);
        let tau = if which.compliance && !physics.ideal {
            static_torques(model, &x, reels, q, gravity)
        } else {
            vec![0.0; q.len()]
        };
        Pose::from_fn(q.len(), |j| link[j] - q[j] + tau[j] / stiffness[j])
    };
    // What the sensors read at commanded `q` with the links at `q + d`.
    let lengths = |q: &Pose, d: &Pose| -> DVector<f64> {
        let actual = Pose::from_fn(q.len(), |j| q[j] + d[j]);
        let tool = kinematics::tool_frame(model, &x, &actual);
        let straight = kinematics::distances(model, &x, q);
        DVector::from_iterator(
            reels.len(),
            reels
                .iter()
                .enumerate()
                .zip(&straight)
                .map(|((i, reel), l)| {
                    let end = tool.point(&wire_end(model, &x, i));
                    let wire = if which.lip {
                        reel.wire(&end).length
                    } else {
                        (reel.nozzle - end).norm()
                    };
                    wire - l
                }),
        )
    };
    let home = model.rig.home;
    let home_offset = offset(&mut play, &home);
    let zero = lengths(&home, &home_offset);
    let mut readings = Vec::with_capacity(visits.len());
    let mut joints = Vec::with_capacity(visits.len());
    for q in visits {
        if !kinematics::ik::within(q, &ranges) {
            readings.push(DVector::zeros(reels.len()));
            joints.push(Pose::zeros(q.len()));
            continue;
        }
        let d = offset(&mut play, q);
        readings.push(lengths(q, &d) - &zero);
        joints.push(d);
    }
    Ok(VisitBias {
        readings,
        joints,
        home: home_offset,
    })
}
