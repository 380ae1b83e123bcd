//! The predicted error over the workspace as a coloured point cloud
//! (`wirecal predict --rrd`): one point per map sample at the nominal
//! gripper's position, coloured on one scale for all maps, with a legend.

use super::colour::sequential;
use super::{Guide, Recording, RecordingOptions, Variant, f32x3};
use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::Vector3;
use std::path::Path;

/// One map's points: where the gripper is and the error predicted there.
#[derive(Debug, Clone)]
pub struct MapCloud {
    /// Entity name under `world/prediction/` (e.g. `map-1`).
    pub name: String,
    /// Nominal gripper positions, world, m.
    pub points: Vec<Vector3<f64>>,
    /// Predicted error at each point, in `unit`.
    pub values: Vec<f64>,
}

/// Ticks on the legend.
const TICKS: usize = 11;

/// Writes the robot and rig of `model` (nominal, at home) and every map in
/// `clouds` as a point cloud coloured blue (lowest) → yellow → red (highest)
/// over the values of all of them, with the scale in `unit` as a labelled
/// colour bar (`world/prediction/legend`) and a text note (`prediction/legend`).
pub fn record_error_map(
    path: &Path,
    model: &Model,
    clouds: &[MapCloud],
    unit: &str,
    options: &RecordingOptions,
) -> Result<()> {
    if let Some(c) = clouds.iter().find(|c| c.points.len() != c.values.len()) {
        return Err(Error::input(format!(
            "prediction map `{}`: expected one value per point, found {} points and {} values",
            c.name,
            c.points.len(),
            c.values.len()
        )));
    }
    let finite = || {
        clouds
            .iter()
            .flat_map(|c| &c.values)
            .filter(|v| v.is_finite())
    };
    let lo = finite().copied().fold(f64::INFINITY, f64::min);
    let hi = finite().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(Error::input(
            "prediction map: no finite predicted error to colour",
        ));
    }
    // A flat map still gets a scale one unit-thousandth wide.
    let span = (hi - lo).max(1e-3 * hi.abs().max(1e-12));
    let x = model.nominal_params();
    let mut rec = Recording::create(path, model, options)?;
    rec.log_model(Variant::Nominal, &x, &Guide::designed(model, &x))?;
    rec.set_time(0, 0.0);
    rec.log_robot(Variant::Nominal, &x, &model.rig.home)?;
    for c in clouds {
        let pts: Vec<[f32; 3]> = c.points.iter().map(f32x3).collect();
        let colours: Vec<rerun::Color> = c
            .values
            .iter()
            .map(|v| sequential((v - lo) / span).into())
            .collect();
        rec.log_static(
            &format!("world/prediction/{}", c.name),
            &rerun::Points3D::new(pts)
                .with_radii([0.006])
                .with_colors(colours),
        )?;
    }
    // The colour bar: a row of labelled points beside the cloud's bounding box.
    let all = || clouds.iter().flat_map(|c| &c.points);
    let max = all().fold(Vector3::repeat(f64::NEG_INFINITY), |m, p| m.sup(p));
    let min = all().fold(Vector3::repeat(f64::INFINITY), |m, p| m.inf(p));
    let (start, end) = if max.x.is_finite() {
        (
            Vector3::new(max.x + 0.1, min.y, min.z),
            Vector3::new(max.x + 0.1, min.y, max.z.max(min.z + 0.2)),
        )
    } else {
        (Vector3::zeros(), Vector3::new(0.0, 0.0, 0.5))
    };
    let ticks: Vec<f64> = (0..TICKS).map(|i| i as f64 / (TICKS - 1) as f64).collect();
    let bar: Vec<[f32; 3]> = ticks
        .iter()
        .map(|t| f32x3(&(start + (end - start) * *t)))
        .collect();
    let labels: Vec<String> = ticks
        .iter()
        .map(|t| format!("{:.3} {unit}", lo + span * t))
        .collect();
    let colours: Vec<rerun::Color> = ticks.iter().map(|t| sequential(*t).into()).collect();
    rec.log_static(
        "world/prediction/legend",
        &rerun::Points3D::new(bar)
            .with_radii([0.015])
            .with_colors(colours)
            .with_labels(labels),
    )?;
    let mut note = format!(
        "Predicted position error after calibration (docs/prediction.md): blue {lo:.4} {unit} \
         → yellow → red {:.4} {unit}, one scale for every map.\n",
        lo + span
    );
    for c in clouds {
        note.push_str(&format!(
            "\n- world/prediction/{}: {} points at the nominal gripper's position",
            c.name,
            c.points.len()
        ));
    }
    rec.log_static(
        "prediction/legend",
        &rerun::TextDocument::from_markdown(note),
    )?;
    rec.finish()
}
