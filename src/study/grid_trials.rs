//! The calibration accuracy a grid gives, against random grids of the same
//! size: the scenario's bench (its truth draw, physics and noise) measures the
//! grid and a control set drawn in the workspace; the identifier calibrates on
//! the grid's measured poses and is judged on the control set (E_T) and
//! against the truth (E_Spos, E_Srot). Each trial draws its own truth; in a
//! trial the optimised grid and one random grid share the truth, the control
//! set and the bench seed.

use crate::bench::Outcome;
use crate::design::plan::Spread;
use crate::error::{Error, Result};
use crate::identify::evaluate::{self, WorldFrame};
use crate::model::Model;
use crate::model::poses::Pose;
use crate::report::table::Table;
use crate::seeds::Seeds;
use crate::study::pipeline;
use crate::study::scenario::Loaded;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// One calibration's figures.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Figures {
    /// Trial.
    pub trial: usize,
    /// Grid poses the bench could measure (the calibration set).
    pub calibration_poses: usize,
    /// Control poses measured.
    pub control_poses: usize,
    /// E_T on the calibration set after calibration, m.
    pub e_t: f64,
    /// E_T on the control set after calibration, m.
    pub e_t_control: f64,
    /// E_Spos after calibration (best-fit frames, all measured poses: the
    /// grid's and the control set's), m.
    pub e_spos: f64,
    /// E_Srot after calibration, rad.
    pub e_srot: f64,
    /// E_Spos on the control poses only (best-fit frames fitted there), m:
    /// the same poses for every grid of a trial.
    pub e_spos_control: f64,
    /// E_Srot on the control poses only, rad.
    pub e_srot_control: f64,
}

/// The optimised grid's figures beside the random grids'.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Estimator used (the scenario's first).
    pub method: crate::identify::Estimator,
    /// Control poses drawn per trial.
    pub control: usize,
    /// Per trial, the optimised grid.
    pub optimised: Vec<Figures>,
    /// Per trial, a random feasible grid.
    pub random: Vec<Figures>,
    /// Spreads over trials, by figure (`e_t`, `e_t_control`, `e_spos`, `e_srot`), in m and rad.
    pub optimised_summary: BTreeMap<&'static str, Spread>,
    /// The same for the random grids.
    pub random_summary: BTreeMap<&'static str, Spread>,
}

fn summary(f: &[Figures]) -> BTreeMap<&'static str, Spread> {
    let mut m = BTreeMap::new();
    m.insert("e_t", Spread::of(f.iter().map(|x| x.e_t)));
    m.insert("e_t_control", Spread::of(f.iter().map(|x| x.e_t_control)));
    m.insert("e_spos", Spread::of(f.iter().map(|x| x.e_spos)));
    m.insert("e_srot", Spread::of(f.iter().map(|x| x.e_srot)));
    m.insert(
        "e_spos_control",
        Spread::of(f.iter().map(|x| x.e_spos_control)),
    );
    m.insert(
        "e_srot_control",
        Spread::of(f.iter().map(|x| x.e_srot_control)),
    );
    m
}

/// Calibrates from `grid` followed by `control` on the scenario's bench with master `seed`.
pub(crate) fn calibrate_grid(
    loaded: &Loaded,
    model: &Model,
    grid: &[Pose],
    control: &[Pose],
    seed: u64,
    trial: usize,
) -> Result<Figures> {
    let s = &loaded.scenario;
    let poses: Vec<Pose> = grid.iter().chain(control).copied().collect();
    let mut samples = Vec::new();
    let sim = pipeline::simulate_poses(s, model.clone(), seed, &poses, grid.len(), &mut |x| {
        samples.push(x.clone())
    })?;
    let measured = |v: &[crate::bench::Visit]| {
        v.iter()
            .filter(|v| matches!(v.outcome, Outcome::Measured(_)))
            .count()
    };
    let n_cal = measured(&sim.visits[..grid.len()]);
    let n_control = measured(&sim.visits[grid.len()..]);
    if n_cal == 0 || n_control == 0 {
        return Err(Error::unidentifiable(format!(
            "trial {trial}: the bench measured {n_cal} grid poses and {n_control} control poses; expected some of each"
        )));
    }
    let meta = pipeline::run_metadata(loaded, &s.rig, &sim)?;
    let log = pipeline::in_memory_log(&meta, &sim, &samples)?;
    let mut scenario = s.clone();
    scenario.identification.splits = vec![n_cal];
    let methods = &s.identification.algorithms[..1];
    let run = pipeline::identify_log(loaded, &s.rig, &sim, seed, log, &scenario, methods)?;
    let (report, replayed) = (run.report, run.replay);
    let split = &report.splits[0];
    let run = &split.runs[0];
    let truth = run
        .truth
        .ok_or_else(|| Error::usage("the simulation's truth did not reach the report"))?;
    let control_set = &replayed.poses[split.calibration_poses..];
    let est = &run.estimate.params;
    let x_true = &sim.truth.params;
    let fit = evaluate::align(model, est, x_true, control_set, WorldFrame::BestFit);
    let on_control = evaluate::pose_errors(model, est, x_true, control_set, &fit);
    Ok(Figures {
        trial,
        calibration_poses: split.calibration_poses,
        control_poses: split.control_poses,
        e_t: run.calibration.rms,
        e_t_control: run.control.map_or(f64::NAN, |c| c.rms),
        e_spos: truth.after_aligned.position_rms,
        e_srot: truth.after_aligned.rotation_rms,
        e_spos_control: on_control.position_rms,
        e_srot_control: on_control.rotation_rms,
    })
}

/// Runs `trials` trials (seeds `scenario.seed + t`): the optimised `grid` and
/// `random[t]` each calibrated against `control` workspace poses.
pub fn compare(
    loaded: &Loaded,
    model: &Model,
    grid: &[Pose],
    random: &[Vec<Pose>],
    trials: usize,
    control: usize,
) -> Result<Comparison> {
    if trials == 0 || trials > random.len() || control == 0 {
        return Err(Error::input(format!(
            "expected 1..={} (one random grid each) and a control set",
            random.len()
        ))
        .with_place(format!("trials {trials}")));
    }
    let jobs: Vec<(usize, bool)> = (0..trials).flat_map(|t| [(t, true), (t, false)]).collect();
    let figures: Vec<Figures> = jobs
        .par_iter()
        .map(|&(t, optimised)| {
            let seed = loaded.scenario.seed.wrapping_add(t as u64);
            let set = pipeline::draw_poses(
                &loaded.scenario,
                &[model],
                control,
                Seeds::from_master(seed).poses,
                "control",
            )?;
            let g = if optimised { grid } else { &random[t][..] };
            calibrate_grid(loaded, model, g, &set, seed, t)
        })
        .collect::<Result<_>>()?;
    let (opt, rnd): (Vec<_>, Vec<_>) = figures.into_iter().zip(&jobs).partition(|(_, (_, o))| *o);
    let opt: Vec<Figures> = opt.into_iter().map(|(f, _)| f).collect();
    let rnd: Vec<Figures> = rnd.into_iter().map(|(f, _)| f).collect();
    Ok(Comparison {
        method: loaded.scenario.identification.algorithms[0],
        control,
        optimised_summary: summary(&opt),
        random_summary: summary(&rnd),
        optimised: opt,
        random: rnd,
    })
}

impl Comparison {
    /// As Markdown, mm and mrad.
    pub fn markdown(&self) -> String {
        let mut t = Table::new([
            "figure",
            "optimised mean",
            "min",
            "max",
            "random mean",
            "min",
            "max",
        ]);
        for (name, unit) in [
            ("e_t", "E_T calibration, mm"),
            ("e_t_control", "E_T control, mm"),
            ("e_spos", "E_Spos, mm"),
            ("e_srot", "E_Srot, mrad"),
            ("e_spos_control", "E_Spos on the control set, mm"),
            ("e_srot_control", "E_Srot on the control set, mrad"),
        ] {
            let (o, r) = (&self.optimised_summary[name], &self.random_summary[name]);
            t.row(std::iter::once(unit.to_string()).chain(
                [o.mean, o.min, o.max, r.mean, r.min, r.max].map(|v| format!("{:.4}", v * 1e3)),
            ));
        }
        format!(
            "\n## Calibration accuracy ({}, {} trials, {} control poses each)\n\n{t}",
            self.method.label(),
            self.optimised.len(),
            self.control
        )
    }
}
