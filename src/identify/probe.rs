//! The frame a tracker rig's reflectors fix on the gripper: its pose against
//! the nominal reflectors (a rigid fit) and its σ from the estimate's
//! covariance. For a 6-D reading (a 6-DOF probe, an optical tracker) it is
//! the probe's pose on the tool: the import turns each such reading into the
//! rig's reflectors seen rigidly from the probe ([`crate::log::points_csv`]),
//! so the identified reflectors are the nominal ones moved by that pose.

use crate::identify::evaluate::kabsch;
use crate::identify::newton_raphson::Estimate;
use crate::model::Model;
use crate::model::frame::{Frame, log_rotation};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;

/// The reflectors' frame as identified, against the nominal one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReflectorFrame {
    /// Rotation from the nominal reflectors to the identified ones (axis·angle
    /// in the gripper frame), rad.
    pub rotation_rad: [f64; 3],
    /// σ of each component of `rotation_rad`, from the estimate's covariance, rad.
    pub rotation_sigma_rad: [f64; 3],
    /// Translation of the same rigid map (gripper frame), m.
    pub translation_m: [f64; 3],
    /// σ of each component of `translation_m`, m.
    pub translation_sigma_m: [f64; 3],
    /// RMS distance of the identified reflectors from the nominal ones moved
    /// rigidly: zero for 6-D readings, the reflectors' own errors otherwise, m.
    pub rigid_rms_m: f64,
}

/// The gripper points of `x`, in the rig's order.
fn points(model: &Model, x: &DVector<f64>) -> Vec<Vector3<f64>> {
    (0..model.layout.n_gripper)
        .map(|k| {
            let i = model.layout.gripper(k);
            Vector3::new(x[i], x[i + 1], x[i + 2])
        })
        .collect()
}

/// The rigid map from the nominal reflectors to those of `x`, as rotation
/// vector and translation.
fn fit(nominal: &[Vector3<f64>], model: &Model, x: &DVector<f64>) -> Option<(Frame, [f64; 6])> {
    let f = kabsch(nominal, &points(model, x))?;
    let w = log_rotation(&f.r);
    Some((f, [w[0], w[1], w[2], f.p[0], f.p[1], f.p[2]]))
}

/// The reflectors' frame of estimate `est` on a tracker rig with three or
/// more reflectors not in a line; `None` on any other rig.
pub fn of(model: &Model, est: &Estimate) -> Option<ReflectorFrame> {
    model.rig.tracker.as_ref()?;
    let nominal = points(model, &model.nominal_params());
    let (f, at) = fit(&nominal, model, &est.params)?;
    let rigid = points(model, &est.params)
        .iter()
        .zip(&nominal)
        .map(|(e, v)| (e - f.point(v)).norm_squared())
        .sum::<f64>()
        / nominal.len() as f64;
    // Linearised: J (central differences on the estimated reflector
    // coordinates; the map is smooth there) times the covariance times Jᵀ.
    let first = model.layout.gripper(0);
    let last = model.layout.gripper(model.layout.n_gripper);
    let n = est.subset.len();
    let mut j = DMatrix::<f64>::zeros(6, n);
    for (c, &i) in est.subset.iter().enumerate() {
        if !(first..last).contains(&i) {
            continue;
        }
        let h = 1e-6;
        let mut x = est.params.clone();
        x[i] += h;
        let (_, up) = fit(&nominal, model, &x)?;
        x[i] -= 2.0 * h;
        let (_, down) = fit(&nominal, model, &x)?;
        for r in 0..6 {
            j[(r, c)] = (up[r] - down[r]) / (2.0 * h);
        }
    }
    let cov = if est.covariance.shape() == (n, n) {
        &j * &est.covariance * j.transpose()
    } else {
        DMatrix::from_element(6, 6, f64::NAN)
    };
    let sigma = |r: usize| cov[(r, r)].max(0.0).sqrt();
    Some(ReflectorFrame {
        rotation_rad: [at[0], at[1], at[2]],
        rotation_sigma_rad: [sigma(0), sigma(1), sigma(2)],
        translation_m: [at[3], at[4], at[5]],
        translation_sigma_m: [sigma(3), sigma(4), sigma(5)],
        rigid_rms_m: rigid.sqrt(),
    })
}
