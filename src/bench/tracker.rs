//! The laser tracker on the bench: at the settled pose it sights each
//! reflector on the true gripper (the Rapier body's pose, as the wires read
//! it) from the true tracker frame, and reads its x y z in that frame with
//! the instrument's noise. A reflector it cannot see makes the pose
//! infeasible, with the reason: outside the reflector's acceptance cone,
//! outside the instrument's range, or a link or structure shape on the beam
//! (parry, the beam trimmed where it leaves the gripper's own link).

use super::feasibility::{Infeasible, Placed, wire_meets};
use super::scene::Owner;
use crate::kinematics::gripper_point;
use crate::kinematics::points::tracker_frame;
use crate::model::Model;
use crate::model::frame::Frame;
use crate::model::tracker::TrackerHardware;
use nalgebra::{DVector, Vector3};

/// The true tracker and reflectors of a bench.
#[derive(Debug, Clone)]
pub(crate) struct Sight {
    /// The true tracker frame in the world.
    pose: Frame,
    /// The true reflector centres, gripper frame.
    reflectors: Vec<Vector3<f64>>,
    /// Their facing directions, gripper frame (as built: not perturbed).
    normals: Vec<Vector3<f64>>,
    pub(crate) names: Vec<String>,
    hardware: TrackerHardware,
}

impl Sight {
    /// The tracker of a tracker rig with true parameters `x`; `None` for a wire rig.
    pub(crate) fn new(model: &Model, x: &DVector<f64>) -> Option<Sight> {
        let t = model.rig.tracker.as_ref()?;
        Some(Sight {
            pose: tracker_frame(model, x)?,
            reflectors: (0..model.rig.gripper.len())
                .map(|k| gripper_point(model, x, k))
                .collect(),
            normals: t.normals.clone(),
            names: model.rig.gripper.iter().map(|p| p.name.clone()).collect(),
            hardware: t.hardware,
        })
    }

    /// Number of readings: x y z per reflector.
    pub(crate) fn len(&self) -> usize {
        3 * self.reflectors.len()
    }

    /// Every reason a reflector cannot be sighted with the gripper at `tool`
    /// among `shapes` (empty if all can).
    /// `gripper`: the owner of the gripper link's shapes, which carry the reflectors.
    pub(crate) fn check(
        &self,
        tool: &Frame,
        shapes: &[Placed<'_>],
        gripper: Owner,
    ) -> Vec<Infeasible> {
        let mut out = Vec::new();
        let limit = self.hardware.acceptance_deg.to_radians();
        let [lo, hi] = self.hardware.range;
        for ((g, n), name) in self.reflectors.iter().zip(&self.normals).zip(&self.names) {
            let p = tool.point(g);
            let beam = self.pose.p - p;
            let d = beam.norm();
            if !(lo..=hi).contains(&d) {
                out.push(Infeasible::TrackerRange {
                    reflector: name.clone(),
                    distance: d,
                    range: (lo, hi),
                });
                continue;
            }
            let angle = (tool.r * n).dot(&(beam / d)).clamp(-1.0, 1.0).acos();
            if angle > limit {
                out.push(Infeasible::OutsideAcceptance {
                    reflector: name.clone(),
                    angle,
                    limit,
                });
            }
            for (owner, shape, pose) in shapes {
                let own = *owner == gripper;
                if wire_meets(&self.pose.p, &p, *shape, pose, own) {
                    out.push(Infeasible::BeamBlocked {
                        reflector: name.clone(),
                        what: *owner,
                    });
                }
            }
        }
        out
    }

    /// The readings with the gripper at `tool`: each reflector's x y z in the
    /// tracker frame, m, perturbed by the unit normal draws `z` (three per reflector).
    pub(crate) fn read(&self, tool: &Frame, z: &[f64]) -> Vec<f64> {
        let inv = self.pose.inverse();
        self.reflectors
            .iter()
            .zip(z.chunks(3))
            .flat_map(|(g, z)| {
                let y = inv.point(&tool.point(g));
                let y = self.hardware.perturb(&y, [z[0], z[1], z[2]]);
                [y.x, y.y, y.z]
            })
            .collect()
    }
}
