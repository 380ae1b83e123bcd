//! `wirecal predict`: a scenario's predicted accuracy after calibration
//! ([`crate::design::predict`]) for its rig, or for every configuration of
//! its sweep, on the poses its runs would visit, without the bench.

use crate::design::plan::NominalRig;
use crate::design::predict::{self, Bias, ErrorMap, NoiseBudget, PointPrediction, SetPrediction};
use crate::design::systematic::{self, Systematics};
use crate::error::Result;
use crate::identify::Settings;
use crate::model::poses::Pose;
use crate::report::table::Table;
use crate::seeds::Seeds;
use crate::study::pipeline;
use crate::study::scenario::{Loaded, RigSpec};
use nalgebra::DVector;
use serde::Serialize;
use std::fmt::Write as _;

/// Options of a scenario prediction.
#[derive(Debug, Clone)]
pub struct PredictOptions {
    /// What the sensors' compensation leaves per reading, m.
    pub compensation_residual: f64,
    /// Pose sets averaged over: the trials' seeds `seed`, `seed + 1`, … (at least 1).
    pub trials: usize,
    /// The map's joints (0-based) and points per axis; `None`: no map.
    pub map: Option<(usize, usize, usize)>,
    /// The bench's systematic errors modelled (the rest as noise or left out).
    pub systematics: Systematics,
}

/// One split's prediction, averaged (in the mean square) over the trials' pose sets.
#[derive(Debug, Clone, Serialize)]
pub struct SplitPrediction {
    /// Calibration poses (measurable ones first, as the bench measures them).
    pub calibration_poses: usize,
    /// Control poses.
    pub control_poses: usize,
    /// Figures on the calibration set.
    pub calibration: SetPrediction,
    /// Figures on the control set.
    pub control: Option<SetPrediction>,
    /// E_Spos over all measured poses (what a run's report gives), m.
    pub e_spos_all: f64,
    /// E_Srot over all measured poses, rad.
    pub e_srot_all: f64,
}

/// The prediction for one rig configuration.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigPrediction {
    /// Rig asset.
    pub rig: String,
    /// Sensors used.
    pub sensors: usize,
    /// Parameters identified.
    pub identified: usize,
    /// The noise assumed.
    pub budget: NoiseBudget,
    /// One entry per split.
    pub splits: Vec<SplitPrediction>,
    /// The predicted position error over two joints (first trial's poses, last split).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<ErrorMap>,
}

/// A scenario's prediction (`prediction.json`, schema `wirecal.prediction/1`).
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioPrediction {
    /// Schema name.
    pub schema: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// Trials' pose sets averaged over.
    pub trials: usize,
    /// One per configuration (the scenario's rig, or each of its sweep's).
    pub configs: Vec<ConfigPrediction>,
}

/// Mean-square average of set predictions.
fn mean_set(sets: &[SetPrediction]) -> SetPrediction {
    let n = sets.len().max(1) as f64;
    let ms =
        |f: fn(&SetPrediction) -> f64| (sets.iter().map(|s| f(s).powi(2)).sum::<f64>() / n).sqrt();
    SetPrediction {
        poses: sets.first().map_or(0, |s| s.poses),
        e_t: ms(|s| s.e_t),
        e_spos: ms(|s| s.e_spos),
        e_srot: ms(|s| s.e_srot),
        e_spos_floor: ms(|s| s.e_spos_floor),
        e_srot_floor: ms(|s| s.e_srot_floor),
    }
}

/// Predicts one configuration.
pub(crate) fn predict_config(
    loaded: &Loaded,
    spec: &RigSpec,
    opts: &PredictOptions,
) -> Result<ConfigPrediction> {
    let s = &loaded.scenario;
    let model = pipeline::model(loaded, spec)?;
    let nominal = NominalRig::new(&model, &s.physics)?;
    let budget =
        NoiseBudget::from_bench(&model.rig.hardware, &s.physics, opts.compensation_residual);
    let settings = Settings {
        priority: s.identification.priority.clone(),
        rtol: s.identification.rtol,
        ..Settings::default()
    };
    let trials = opts.trials.max(1);
    let mut per_split: Vec<Vec<(SetPrediction, Option<SetPrediction>, PointPrediction)>> =
        Vec::new();
    let mut map = None;
    let mut identified = 0;
    for t in 0..trials {
        let seed = s.seed.wrapping_add(t as u64);
        let drawn = pipeline::pose_set(s, &model, Seeds::from_master(seed).poses)
            .map_err(|e| e.in_file(&loaded.path))?;
        // The bench visits the drawn poses in draw order (the lost
        // motion's sign follows it; a planned route may reorder a few and
        // detour through home, which this leaves out: docs/moves.md) and
        // measures those it can.
        let visit_bias = opts
            .systematics
            .any()
            .then(|| systematic::visit_bias(&model, &s.physics, &drawn, opts.systematics))
            .transpose()?;
        let (poses, biases): (Vec<Pose>, Vec<DVector<f64>>) = drawn
            .iter()
            .enumerate()
            .filter(|(_, q)| nominal.check(q).is_empty())
            .map(|(k, q)| {
                let b = visit_bias.as_ref().map_or_else(
                    || DVector::zeros(model.n_sensors()),
                    |v| v.readings[k].clone(),
                );
                (*q, b)
            })
            .unzip();
        let spec = pipeline::calibration_spec(s, &model, poses.len());
        let splits = if spec.splits.is_empty() {
            vec![poses.len()]
        } else {
            spec.splits.clone()
        };
        per_split.resize(splits.len(), Vec::new());
        for (k, &n_cal) in splits.iter().enumerate() {
            let cut = n_cal.min(poses.len());
            let (cal, ctl) = poses.split_at(cut);
            let bias = Bias {
                calibration: biases[..cut].to_vec(),
                control: biases[cut..].to_vec(),
                lost_motion: opts.systematics.lost_motion,
            };
            let p = predict::predict_biased(&model, cal, ctl, &budget, &settings, &bias)?;
            // Over all measured poses with the calibration's covariance: the run's figure.
            let over_all = p.over(&model, &poses);
            identified = p.subset.len();
            if let (Some((a, b, n)), 0) = (opts.map, t)
                && k + 1 == splits.len()
            {
                map = Some(predict::error_map(&model, &p, a, b, n)?);
            }
            per_split[k].push((p.calibration, p.control, over_all));
        }
    }
    let splits = per_split
        .iter()
        .map(|runs| {
            let cal: Vec<_> = runs.iter().map(|r| r.0).collect();
            let ctl: Vec<_> = runs.iter().filter_map(|r| r.1).collect();
            let n = runs.len().max(1) as f64;
            let ms = |f: fn(&PointPrediction) -> f64| {
                (runs.iter().map(|r| f(&r.2).powi(2)).sum::<f64>() / n).sqrt()
            };
            let cal_m = mean_set(&cal);
            let ctl_m = (!ctl.is_empty()).then(|| mean_set(&ctl));
            SplitPrediction {
                calibration_poses: cal_m.poses,
                control_poses: ctl_m.map_or(0, |c| c.poses),
                calibration: cal_m,
                control: ctl_m,
                e_spos_all: ms(|p| p.position),
                e_srot_all: ms(|p| p.rotation),
            }
        })
        .collect();
    Ok(ConfigPrediction {
        rig: spec.asset.clone(),
        sensors: model.n_sensors(),
        identified,
        budget,
        splits,
        map,
    })
}

/// Predicts the scenario's rig, or every configuration of its sweep.
pub fn predict_scenario(loaded: &Loaded, opts: &PredictOptions) -> Result<ScenarioPrediction> {
    let s = &loaded.scenario;
    let specs: Vec<RigSpec> = match &s.sweep {
        Some(sw) => sw.configs.clone(),
        None => vec![s.rig.clone()],
    };
    let configs = specs
        .iter()
        .map(|spec| predict_config(loaded, spec, opts))
        .collect::<Result<Vec<_>>>()?;
    Ok(ScenarioPrediction {
        schema: "wirecal.prediction/1",
        scenario: s.name.clone(),
        trials: opts.trials.max(1),
        configs,
    })
}

impl ScenarioPrediction {
    /// The figures as a Markdown table, in mm and mrad.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Predicted accuracy after calibration: {}\n\n\
             First-order prediction (docs/prediction.md), averaged over {} pose set(s). \
             E_Spos/E_Srot: the calibrated model's error at the commanded joints after the \
             best-fit alignment, as a run's report gives it; \"+floor\": with the robot's own \
             scatter at a visit added.\n",
            self.scenario, self.trials
        );
        let mut t = Table::new([
            "Rig",
            "Sensors",
            "Identified",
            "Cal/ctl",
            "E_T cal [mm]",
            "E_T ctl [mm]",
            "E_Spos cal [mm]",
            "E_Spos ctl [mm]",
            "E_Spos all [mm]",
            "E_Srot cal [mrad]",
            "E_Srot ctl [mrad]",
            "E_Spos+floor cal [mm]",
        ]);
        let mm = |v: f64| format!("{:.4}", v * 1e3);
        for c in &self.configs {
            for sp in &c.splits {
                let ctl = sp.control.as_ref();
                let dash = || "-".to_string();
                t.row([
                    c.rig.clone(),
                    c.sensors.to_string(),
                    c.identified.to_string(),
                    format!("{}/{}", sp.calibration_poses, sp.control_poses),
                    mm(sp.calibration.e_t),
                    ctl.map_or_else(dash, |c| mm(c.e_t)),
                    mm(sp.calibration.e_spos),
                    ctl.map_or_else(dash, |c| mm(c.e_spos)),
                    mm(sp.e_spos_all),
                    mm(sp.calibration.e_srot),
                    ctl.map_or_else(dash, |c| mm(c.e_srot)),
                    mm(sp.calibration.e_spos_floor),
                ]);
            }
        }
        let _ = write!(s, "{t}");
        s
    }
}

/// `plan-poses`: the accuracy predicted for a planned grid and for random
/// grids of the same size, each calibrated on its own poses and checked on
/// the same control poses (`wirecal.plan-prediction/1` inside plan.json).
#[derive(Debug, Clone, Serialize)]
pub struct GridPrediction {
    /// The planned grid's figures.
    pub grid: SplitPrediction,
    /// Predicted E_Spos (all poses) of each random grid, m.
    pub random_e_spos: Vec<f64>,
}

/// `plan-poses`' `count` control poses: drawn in the rig's workspace with
/// the scenario's seed, as a run of the scenario draws its control poses
/// (`pipeline::draw_poses`: reachable from home when the route is planned).
pub fn control_poses(
    loaded: &Loaded,
    model: &crate::model::Model,
    count: usize,
) -> Result<Vec<Pose>> {
    pipeline::draw_poses(
        &loaded.scenario,
        &[model],
        count,
        Seeds::from_master(loaded.scenario.seed).poses,
        "control",
    )
}

/// Predicts `grid` and each of `random` with `control` control poses drawn
/// in the rig's workspace ([`control_poses`]), on the scenario's noise.
pub fn predict_grids(
    loaded: &Loaded,
    model: &crate::model::Model,
    grid: &[Pose],
    random: &[Vec<Pose>],
    control: usize,
) -> Result<GridPrediction> {
    let s = &loaded.scenario;
    let budget = NoiseBudget::from_bench(&model.rig.hardware, &s.physics, 0.0);
    let settings = Settings {
        priority: s.identification.priority.clone(),
        rtol: s.identification.rtol,
        ..Settings::default()
    };
    let ctl = control_poses(loaded, model, control)?;
    let one = |cal: &[Pose]| -> Result<SplitPrediction> {
        // The bench visits the grid, then the control poses: the lost
        // motion's sign follows that order, as in `wirecal predict`.
        let visits: Vec<Pose> = cal.iter().chain(&ctl).copied().collect();
        let vb = systematic::visit_bias(model, &s.physics, &visits, Systematics::ALL)?;
        let bias = Bias {
            calibration: vb.readings[..cal.len()].to_vec(),
            control: vb.readings[cal.len()..].to_vec(),
            lost_motion: Systematics::ALL.lost_motion,
        };
        let p = predict::predict_biased(model, cal, &ctl, &budget, &settings, &bias)?;
        let all: Vec<Pose> = cal.iter().chain(&ctl).copied().collect();
        let o = p.over(model, &all);
        Ok(SplitPrediction {
            calibration_poses: cal.len(),
            control_poses: ctl.len(),
            calibration: p.calibration,
            control: p.control,
            e_spos_all: o.position,
            e_srot_all: o.rotation,
        })
    };
    Ok(GridPrediction {
        grid: one(grid)?,
        random_e_spos: random
            .iter()
            .map(|g| one(g).map(|p| p.e_spos_all))
            .collect::<Result<_>>()?,
    })
}

impl GridPrediction {
    /// A Markdown section.
    pub fn markdown(&self) -> String {
        let r = crate::study::sweep::Stat::of(self.random_e_spos.iter().copied());
        let g = &self.grid;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "\n## Predicted accuracy (first order, no bench; docs/prediction.md)\n\n\
             Each grid calibrated on its own {} poses, checked on {} control poses drawn in the workspace.\n",
            g.calibration_poses, g.control_poses
        );
        let mut t = Table::new(["Grid", "E_Spos [mm]", "E_T control [mm]", "E_Srot [mrad]"]);
        t.row([
            "planned".to_string(),
            format!("{:.4}", g.e_spos_all * 1e3),
            g.control
                .map_or("-".to_string(), |c| format!("{:.4}", c.e_t * 1e3)),
            format!("{:.4}", g.e_srot_all * 1e3),
        ]);
        if r.n > 0 {
            t.row([
                format!("random ({}): mean (min–max)", r.n),
                format!(
                    "{:.4} ({:.4}–{:.4})",
                    r.mean * 1e3,
                    r.min * 1e3,
                    r.max * 1e3
                ),
                "-".to_string(),
                "-".to_string(),
            ]);
        }
        let _ = write!(s, "{t}");
        s
    }
}
