//! What a calibration says about each pose: its residuals after calibration,
//! which poses stand out (outliers), and the "before" a real rig's user
//! needs: the nominal robot with the frames the readings cannot see fitted.
//!
//! A pose's figure is the RMS of its whitened residuals (a tracker's along and
//! across its beam, `identify::weights`), in units of the residuals'
//! robust σ: `1.4826 × median |e|` over the calibration set's readings, never
//! below the instrument's own σ ([`Model::reading_sigma`]), so that a clean
//! fit near the noise floor names nothing. A pose whose figure exceeds the
//! threshold (default 5 σ) is an outlier: one bad coordinate of 5 mm on a
//! 0.2 mm fit stands out by two orders of magnitude, a Gaussian pose of nine
//! readings by three σ at most in a thousand.

use crate::identify::weights::Weights;
use crate::identify::{Measurements, NewtonOptions, residuals};
use crate::model::Model;
use nalgebra::DVector;
use serde::Serialize;

/// `identification.outliers`: what is done with a pose that stands out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum OutlierChoice {
    /// Name each outlying pose; identify from all of them.
    #[default]
    Flag,
    /// Leave each out, worst first, refitting after each, until none is left.
    Exclude,
}

/// One pose's residuals after calibration.
#[derive(Debug, Clone, Serialize)]
pub struct PoseResidual {
    /// The pose, by the log's pose index.
    pub pose: usize,
    /// `calibration` or `control`.
    pub set: &'static str,
    /// RMS of its residuals (readings taken), m.
    pub rms: f64,
    /// Largest |residual|, m.
    pub max: f64,
    /// RMS of its whitened residuals over the robust σ.
    pub normalised: f64,
    /// Above the threshold.
    pub outlier: bool,
}

/// Each pose's residuals of model `x` on `data`, with `labels` (the poses'
/// names) and `set`, in σ of `scale` (m, whitened units).
pub(crate) fn pose_residuals(
    model: &Model,
    x: &DVector<f64>,
    data: &Measurements,
    labels: &[usize],
    set: &'static str,
    scale: f64,
    threshold: f64,
) -> Vec<PoseResidual> {
    let n = model.n_readings();
    let e = residuals(model, x, data);
    let w = whitened(model, x, data);
    (0..data.poses.len())
        .map(|k| {
            let raw: Vec<f64> = e.as_slice()[k * n..(k + 1) * n]
                .iter()
                .copied()
                .filter(|v| !v.is_nan())
                .collect();
            let seen = raw.len().max(1) as f64;
            let ww: f64 = w[k * n..(k + 1) * n].iter().map(|v| v * v).sum();
            let normalised = (ww / seen).sqrt() / scale;
            PoseResidual {
                pose: labels.get(k).copied().unwrap_or(k),
                set,
                rms: (raw.iter().map(|v| v * v).sum::<f64>() / seen).sqrt(),
                max: raw.iter().fold(0.0, |a: f64, v| a.max(v.abs())),
                normalised,
                outlier: normalised > threshold,
            }
        })
        .collect()
}

/// The whitened residuals of `x` on `data` (0 where not taken).
fn whitened(model: &Model, x: &DVector<f64>, data: &Measurements) -> Vec<f64> {
    let n = model.n_readings();
    let mut e: Vec<f64> = residuals(model, x, data).iter().copied().collect();
    if let Some(w) = Weights::of(model, data) {
        for (k, chunk) in e.chunks_mut(n).enumerate() {
            w.whiten(k, chunk);
        }
    }
    e
}

/// The robust σ of the whitened residuals of `x` on `data`, m: `1.4826 ×
/// median |e|` over the readings taken, at least the instrument's σ.
pub(crate) fn robust_scale(model: &Model, x: &DVector<f64>, data: &Measurements) -> f64 {
    let taken: Vec<bool> = data.readings.iter().map(|r| r.is_finite()).collect();
    let mut a: Vec<f64> = whitened(model, x, data)
        .into_iter()
        .zip(&taken)
        .filter(|(_, t)| **t)
        .map(|(v, _)| v.abs())
        .collect();
    a.sort_by(f64::total_cmp);
    let median = match a.len() {
        0 => 0.0,
        m if m % 2 == 1 => a[m / 2],
        m => 0.5 * (a[m / 2 - 1] + a[m / 2]),
    };
    (1.4826 * median).max(model.reading_sigma())
}

/// The parameters of the frames the readings cannot see apart from the
/// robot: a tracker's pose and its reflectors. A wire rig has none (its
/// nozzle holes are measured in the robot's base frame).
pub(crate) fn frame_parameters(model: &Model) -> Vec<usize> {
    if model.rig.tracker.is_none() {
        return Vec::new();
    }
    let l = &model.layout;
    (l.tracker()..l.gripper(l.n_gripper)).collect()
}

/// The nominal robot with the frames of [`frame_parameters`] fitted to
/// `data` by Newton–Raphson (the robot's 30 held at nominal): the "before"
/// that measures the robot, not the guess of where the instrument stands.
/// Starts from a rigid fit of the tracker frame to the points, so a rough
/// placement converges. `None` for a wire rig or when the fit fails.
pub(crate) fn frames_fitted(model: &Model, data: &Measurements) -> Option<DVector<f64>> {
    let subset = frame_parameters(model);
    if subset.is_empty() || data.readings.len() <= subset.len() {
        return None;
    }
    let start = crate::identify::selection::start(model, data);
    crate::identify::newton_raphson_from(
        model,
        &start,
        data,
        &subset,
        &NewtonOptions {
            max_iterations: 100,
            ..NewtonOptions::default()
        },
    )
    .ok()
    .map(|e| e.params)
}
