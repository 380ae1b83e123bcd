//! Whole recordings: a scenario's bench run from its samples and visits, and
//! a replayed log from its readings and the nominal model alone.

use super::{BenchRecorder, Guide, Recording, RecordingOptions, Variant, paths};
use crate::bench::Sample;
use crate::bench::Simulation;
use crate::error::{ErrorKind, Result};
use crate::identify::{self, Estimate, Measurements, Settings};
use crate::kinematics;
use crate::log::Replay;
use crate::model::Model;
use nalgebra::DVector;
use std::path::Path;

/// Residuals at which the wire colours saturate, m.
pub const RESIDUAL_SCALE: f64 = 1e-3;

impl Guide {
    /// The guides of a rig as designed: each nozzle at its point in `x`, aimed
    /// at its nominal wire end with the robot at home (as `Bench::new` aims
    /// them), with the rig hardware's angle limit.
    pub(crate) fn designed(model: &Model, x: &DVector<f64>) -> Vec<Guide> {
        let nominal = model.nominal_params();
        let home = kinematics::tool_frame(model, &nominal, &model.rig.home);
        let limit = model.rig.hardware.guide_limit_deg.to_radians();
        model
            .rig
            .sensors
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                let aim = home.point(&model.rig.wire_end(i)) - model.rig.ground[s.ground].xyz;
                let axis = aim.try_normalize(0.0)?;
                Some(Guide {
                    nozzle: kinematics::ground_point(model, x, s.ground),
                    axis,
                    limit,
                })
            })
            .collect()
    }
}

impl Recording {
    /// As [`Recording::log_bench`] without the bench: the true robot and rig
    /// with parameters `x_true` and the designed guides; wires are coloured
    /// over the rig hardware's tension span.
    pub(crate) fn log_truth(&mut self, x_true: &DVector<f64>) -> Result<()> {
        let guides = Guide::designed(&self.model, x_true);
        self.log_model(Variant::Truth, x_true, &guides)?;
        self.truth = Some(x_true.clone());
        Ok(())
    }

    /// Sets only the `sim_time` timeline for what follows (no pose index).
    pub(crate) fn set_sim_time(&self, t: f64) {
        self.rec.reset_time();
        self.rec.set_duration_secs(paths::SIM_TIME, t);
    }
}

/// Identifies every parameter the poses can tell with the front door's
/// defaults ([`identify::identify`]: Newton–Raphson from nominal); `None` when
/// the data cannot identify the model (no measured pose).
pub fn identify_all(model: &Model, data: &Measurements) -> Result<Option<Estimate>> {
    match identify::identify(model, data.poses, data.readings, &Settings::default()) {
        Ok(id) => Ok(Some(id.estimate)),
        Err(e) if e.kind() == ErrorKind::Unidentifiable => Ok(None),
        Err(e) => Err(e),
    }
}

/// Records a bench run to `path`: every sample (true robot and wires by
/// tension), every visit's end (with the reasons of infeasible poses), then
/// the identification from the measured poses, `estimate` or, if `None`,
/// [`identify_all`]'s.
pub fn record_simulation(
    path: &Path,
    sim: &Simulation,
    samples: &[Sample],
    estimate: Option<&Estimate>,
    options: &RecordingOptions,
) -> Result<()> {
    let mut rec = BenchRecorder::start(path, &sim.model, &sim.truth.params, options)?;
    let mut next = samples.iter().peekable();
    for v in &sim.visits {
        while let Some(s) = next.next_if(|s| s.visit <= v.index) {
            rec.sample(s);
        }
        rec.visit(v);
    }
    for s in next {
        rec.sample(s);
    }
    rec.identified(sim, estimate);
    rec.finish()
}

/// Records a replayed log to `path` from what a rig gives, with no truth:
/// the nominal robot at every sample's encoder angles with its wires coloured
/// by the residual of the readings (`sim_time` = log time), then the
/// identification over the stationary windows (`pose` = window index, at the
/// window's end), and the replay's warnings in `events`.
pub fn record_replay(path: &Path, replay: &Replay, options: &RecordingOptions) -> Result<()> {
    let model = &replay.log.model;
    let nominal = model.nominal_params();
    let mut rec = Recording::create(path, model, options)?;
    rec.log_model(
        Variant::Nominal,
        &nominal,
        &Guide::designed(model, &nominal),
    )?;
    for w in &replay.warnings {
        rec.set_sim_time(0.0);
        rec.log_event(w, true)?;
    }
    for s in &replay.log.samples {
        rec.set_sim_time(s.t_ns as f64 * 1e-9);
        rec.log_measurement(
            Variant::Nominal,
            &nominal,
            &s.q,
            &s.readings,
            RESIDUAL_SCALE,
        )?;
    }
    let data = replay.data();
    let stamps: Vec<(usize, f64)> = replay
        .windows
        .iter()
        .enumerate()
        .map(|(k, w)| (k, w.end_s))
        .collect();
    match identify_all(model, &data)? {
        Some(e) => rec.log_identification(&e, &data, &stamps, RESIDUAL_SCALE)?,
        None => {
            rec.set_sim_time(0.0);
            rec.log_event(
                &format!(
                    "{} stationary windows are too few to identify the robot",
                    replay.windows.len()
                ),
                true,
            )?;
        }
    }
    rec.finish()
}
