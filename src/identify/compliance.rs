//! The identified joint compliances of an estimate, as compliance and
//! stiffness with their σ (the elasto-geometric model is in
//! [`crate::kinematics::compliance`]).

use crate::identify::Estimate;
use crate::model::Model;
use crate::model::robot::JointKind;
use serde::Serialize;

/// One joint's identified compliance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointCompliance {
    /// Joint number, 1-based (`c1` is joint 1's).
    pub joint: usize,
    /// Revolute or prismatic: the compliance's units are rad/(N·m) or m/N
    /// ([`JointCompliance::compliance_unit`]); not written for a revolute
    /// joint.
    #[serde(skip_serializing_if = "is_revolute")]
    pub kind: JointKind,
    /// Compliance `c_j`, rad/(N·m) (m/N for a prismatic joint).
    pub compliance: f64,
    /// Its standard deviation, as `compliance`.
    pub compliance_sigma: f64,
    /// Stiffness `1/c_j`, N·m/rad (N/m for a prismatic joint); `None` unless
    /// the compliance is positive and larger than twice its σ (else its
    /// inverse says nothing).
    pub stiffness: Option<f64>,
    /// Its standard deviation to first order, `σ_c/c²`, as `stiffness`.
    pub stiffness_sigma: Option<f64>,
}

fn is_revolute(kind: &JointKind) -> bool {
    *kind == JointKind::Revolute
}

impl JointCompliance {
    /// The compliance's unit: `rad/(N·m)`, or `m/N` for a prismatic joint.
    pub fn compliance_unit(&self) -> &'static str {
        match self.kind {
            JointKind::Revolute => "rad/(N·m)",
            JointKind::Prismatic => "m/N",
        }
    }

    /// The stiffness's unit: `N·m/rad`, or `N/m` for a prismatic joint.
    pub fn stiffness_unit(&self) -> &'static str {
        match self.kind {
            JointKind::Revolute => "N·m/rad",
            JointKind::Prismatic => "N/m",
        }
    }
}

/// The compliances `est` identified, joint order; joints held at nominal
/// (not identifiable on the poses) are left out, as is every joint of an
/// estimate without compliances.
pub(crate) fn identified(model: &Model, est: &Estimate) -> Vec<JointCompliance> {
    (0..model.n_joints())
        .filter_map(|j| {
            let i = model.layout.compliance(j)?;
            let at = est.subset.iter().position(|&s| s == i)?;
            let (c, sigma) = (est.params[i], est.std_dev[at]);
            let resolved = c > 2.0 * sigma;
            Some(JointCompliance {
                joint: j + 1,
                kind: model.robot.joints[j].kind,
                compliance: c,
                compliance_sigma: sigma,
                stiffness: resolved.then(|| 1.0 / c),
                stiffness_sigma: resolved.then(|| sigma / (c * c)),
            })
        })
        .collect()
}
