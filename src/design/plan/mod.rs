//! Observability-optimal pose grids (`wirecal plan-poses`).
//!
//! Candidates are drawn in the joint ranges (the rig's workspace sub-ranges,
//! or the robot's full ranges), screened by the bench's feasibility rules at
//! the nominal geometry (`feasible`), and `n` of them are chosen by an
//! observability index of the identifiable subset ([`exchange`]). The subset
//! and its gauge are fixed as the identifier fixes them
//! ([`identifiability::analyse`] with the same priority and tolerance).
//!
//! The exchange works on one column scaling for every design: each column
//! divided by its norm over all feasible candidates times `√(n/count)`, so a
//! typical `n`-pose grid has unit columns, as [`identifiability::scale_columns`]
//! gives them. The indices reported for a grid are then recomputed the
//! identifier's way, with the grid's own scaling ([`Indices`]).

pub(crate) mod exchange;
pub(crate) mod feasible;
pub mod grid;
pub mod order;
pub mod predicted;
pub mod route;

pub use exchange::{Objective, optimise as exchange, random as random_grid};
pub use feasible::{NominalRig, kind as infeasible_kind, move_points};

use crate::bench::{Infeasible, PhysicsConfig};
use crate::design::predict::NoiseBudget;
use crate::error::{Error, Result};
use crate::identify::Priority;
use crate::identify::identifiability;
use crate::kinematics;
use crate::model::Model;
use crate::model::poses::{self, Pose};
use crate::report::table::Table;
use exchange::Candidates;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Candidates used to choose the identifiable subset (a random sample of the
/// feasible ones: the subset follows the rig's structure, not the sample).
const SUBSET_SAMPLE: usize = 500;

/// What pose grid to plan.
#[derive(Debug, Clone)]
pub struct GridOptions {
    /// Poses in the grid.
    pub n: usize,
    /// Candidates drawn.
    pub candidates: usize,
    /// The index to maximise.
    pub objective: Objective,
    /// Draw in the robot's full joint ranges instead of the rig's workspace.
    pub full_range: bool,
    /// Seed of the candidate draw, the exchange's start and the random grids.
    pub seed: u64,
    /// Random feasible grids of the same size to compare with.
    pub random_grids: usize,
    /// Priority order of the identifiable subset.
    pub priority: Priority,
    /// Relative rank tolerance.
    pub rtol: f64,
}

impl Default for GridOptions {
    /// `wirecal plan-poses`' defaults: 102 poses of 5000 candidates by O1,
    /// seed 1, 20 random grids, the default priority and rank tolerance.
    fn default() -> Self {
        GridOptions {
            n: 102,
            candidates: 5000,
            objective: Objective::O1,
            full_range: false,
            seed: 1,
            random_grids: 20,
            priority: Default::default(),
            rtol: identifiability::RTOL,
        }
    }
}

/// Candidates drawn and screened.
#[derive(Debug, Clone)]
pub struct Screening {
    /// The feasible candidates, in draw order.
    pub feasible: Vec<Pose>,
    /// Candidates drawn.
    pub drawn: usize,
    /// How many rejected candidates had each kind of reason (a pose may have several).
    pub reasons: BTreeMap<&'static str, usize>,
}

/// Draws `count` candidates in `ranges` and keeps those `rig` can measure
/// and, when it checks moves, reach from its home pose by the rule a
/// planned route refuses by ([`route::plan`]), so a planned grid run with
/// `route = "planned"` has no pose refused before the run.
pub fn screen(rig: &NominalRig, ranges: &[(f64, f64)], count: usize, seed: u64) -> Screening {
    let drawn = poses::uniform(ranges, count, seed);
    let verdicts: Vec<Vec<Infeasible>> = drawn
        .par_iter()
        .map(|q| {
            let why = rig.check(q);
            if !why.is_empty() {
                return why;
            }
            rig.check_move(rig.home(), q)
                .into_iter()
                .map(|c| Infeasible::Unreachable { clash: Box::new(c) })
                .collect()
        })
        .collect();
    let mut reasons = BTreeMap::new();
    let mut feasible = Vec::new();
    for (q, why) in drawn.iter().zip(&verdicts) {
        if why.is_empty() {
            feasible.push(*q);
        }
        let mut kinds: Vec<&'static str> = why.iter().map(feasible::kind).collect();
        kinds.sort_unstable();
        kinds.dedup();
        for k in kinds {
            *reasons.entry(k).or_insert(0) += 1;
        }
    }
    Screening {
        feasible,
        drawn: count,
        reasons,
    }
}

/// The candidates' scaled rows over the parameters `subset`, and the scaling
/// (column norms over all `poses`, times `√(n/count)`).
pub(crate) fn rows(
    model: &Model,
    x: &DVector<f64>,
    poses: &[Pose],
    subset: &[usize],
    n: usize,
) -> Result<Candidates> {
    let k = model.n_sensors();
    let p = subset.len();
    let blocks: Vec<DMatrix<f64>> = poses
        .par_iter()
        .map(|q| {
            let (_, jac) = kinematics::reading_jacobian(model, x, q);
            jac.select_columns(subset).transpose()
        })
        .collect();
    let mut at = DMatrix::zeros(p, k * poses.len());
    for (c, b) in blocks.iter().enumerate() {
        at.columns_mut(c * k, k).copy_from(b);
    }
    let factor = (n as f64 / poses.len() as f64).sqrt();
    let mut scale = DVector::from_element(p, 1.0);
    for (i, mut row) in at.row_iter_mut().enumerate() {
        let norm = row.norm() * factor;
        if norm > 0.0 {
            row /= norm;
            scale[i] = 1.0 / norm;
        }
    }
    let mut cand = Candidates::new(at, k)?;
    cand.scale = scale;
    Ok(cand)
}

/// A grid's indices, computed as the identifier computes them.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Indices {
    /// O1..O5 and the condition number of the grid's identifiable subset
    /// (its own column scaling, [`identifiability::analyse`]).
    pub o1: f64,
    /// O2.
    pub o2: f64,
    /// O3.
    pub o3: f64,
    /// O4.
    pub o4: f64,
    /// O5.
    pub o5: f64,
    /// σ_1/σ_L.
    pub condition: f64,
    /// ln det(JᵀJ) of the subset, grid scaling (`2L·ln(O1·√n)`).
    pub ln_det: f64,
    /// Numerical rank of the grid's full Jacobian.
    pub rank: usize,
    /// The planner's objective for the grid (planner scaling; for
    /// `predicted`, the predicted control-set E_Spos in m, noise only).
    pub objective: f64,
}

/// Reads one index of [`Indices`].
type Field = fn(&Indices) -> f64;

/// The indices reported for every grid, by name.
const INDEX_FIELDS: [(&str, Field); 8] = [
    ("o1", |i| i.o1),
    ("o2", |i| i.o2),
    ("o3", |i| i.o3),
    ("o4", |i| i.o4),
    ("o5", |i| i.o5),
    ("condition", |i| i.condition),
    ("ln_det", |i| i.ln_det),
    ("objective", |i| i.objective),
];

/// Mean, smallest and largest of one index over the random grids.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    pub(crate) fn of(v: impl Iterator<Item = f64>) -> Spread {
        let v: Vec<f64> = v.collect();
        Spread {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            min: v.iter().cloned().fold(f64::INFINITY, f64::min),
            max: v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// The random grids' indices, each as a spread.
#[derive(Debug, Clone, Serialize)]
pub struct RandomGrids {
    /// How many.
    pub grids: usize,
    /// O1..O5, condition, ln det, objective spreads, by name.
    pub indices: BTreeMap<&'static str, Spread>,
}

/// What `plan-poses` found.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    /// Robot and rig names.
    pub robot: String,
    /// Rig name.
    pub rig: String,
    /// Sensors.
    pub sensors: usize,
    /// The index maximised.
    pub objective: Objective,
    /// Poses in the grid.
    pub n: usize,
    /// Seed.
    pub seed: u64,
    /// Candidates drawn, and in which ranges (`workspace` or `robot`).
    pub candidates: usize,
    /// `workspace` (the rig's sub-ranges) or `robot` (the full ranges).
    pub ranges: &'static str,
    /// Candidates that passed the feasibility checks.
    pub feasible: usize,
    /// Rejected candidates per kind of reason.
    pub rejected: BTreeMap<&'static str, usize>,
    /// The identifiable subset the objective is computed over.
    pub subset: Vec<String>,
    /// Parameters held at nominal (the gauge).
    pub fixed: Vec<String>,
    /// The optimised grid.
    pub optimised: Indices,
    /// The greedy baseline.
    pub greedy: Indices,
    /// Random feasible grids of the same size.
    pub random: RandomGrids,
    /// What the exchange did.
    pub stats: exchange::Stats,
    /// How the grid's moves were checked and ordered.
    pub moves: order::MoveOrder,
}

/// A planned grid with its report and the time each stage took.
pub struct Planned {
    /// The grid in visit order: candidate draw order, but for poses put later
    /// to avoid a clash on the way ([`order::visit_order`]).
    pub grid: Vec<Pose>,
    /// The random feasible grids it was compared with.
    pub random: Vec<Vec<Pose>>,
    /// The report.
    pub report: PlanReport,
    /// Feasibility screening time.
    pub screening_time: Duration,
    /// Rows, subset and exchange time.
    pub exchange_time: Duration,
}

fn derived(seed: u64, stream: u64) -> u64 {
    crate::seeds::Seeds::from_master(seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)).poses
}

/// Chooses the identifiable subset and builds the candidates' rows.
pub fn prepare(
    model: &Model,
    feasible: &[Pose],
    opts: &GridOptions,
) -> Result<(Candidates, identifiability::Analysis)> {
    let x = model.nominal_params();
    let sample: Vec<Pose> = exchange::random(
        feasible.len(),
        SUBSET_SAMPLE.min(feasible.len()),
        derived(opts.seed, 1),
    )
    .into_iter()
    .map(|i| feasible[i])
    .collect();
    let analysis = identifiability::analyse(model, &x, &sample, &opts.priority, opts.rtol)?;
    let cand = rows(model, &x, feasible, &analysis.selected, opts.n)?;
    Ok((cand, analysis))
}

/// The planner's objective for `design`: the index, or for
/// [`Objective::Predicted`] the predicted control-set E_Spos (m).
fn objective_value(
    cand: &Candidates,
    ctx: Option<&predicted::Context>,
    design: &[usize],
    objective: Objective,
) -> Result<f64> {
    match (objective, ctx) {
        (Objective::Predicted, Some(ctx)) => ctx.value(cand, design).map(f64::sqrt).ok_or_else(|| {
            Error::unidentifiable(format!(
                "plan-poses: a grid of {} poses cannot identify the subset (singular information)",
                design.len()
            ))
        }),
        (Objective::Predicted, None) => Err(Error::input(
            "plan-poses: the predicted objective needs its control poses",
        )),
        (o, _) => Ok(o.value(&cand.information(design), design.len())),
    }
}

/// The indices of `grid`, the identifier's way, with the planner's `objective` value.
pub(crate) fn indices(
    model: &Model,
    grid: &[Pose],
    objective: f64,
    opts: &GridOptions,
) -> Result<Indices> {
    let a = identifiability::analyse(
        model,
        &model.nominal_params(),
        grid,
        &opts.priority,
        opts.rtol,
    )?;
    let o = a.observability;
    let l = a.selected.len() as f64;
    Ok(Indices {
        o1: o.o1,
        o2: o.o2,
        o3: o.o3,
        o4: o.o4,
        o5: o.o5,
        condition: o.condition,
        ln_det: 2.0 * l * (o.o1 * (grid.len() as f64).sqrt()).ln(),
        rank: a.rank,
        objective,
    })
}

/// Plans a grid for `model` with the bench settings `physics`, for every
/// objective but [`Objective::Predicted`] (see [`plan_with_control`]).
pub fn plan(model: &Model, physics: &PhysicsConfig, opts: &GridOptions) -> Result<Planned> {
    plan_with_control(model, physics, opts, &[])
}

/// As [`plan`]; [`Objective::Predicted`] predicts the error on `control`
/// with the bench's noise (`physics`, no compensation residual), as
/// `plan-poses` reports its prediction.
pub fn plan_with_control(
    model: &Model,
    physics: &PhysicsConfig,
    opts: &GridOptions,
    control: &[Pose],
) -> Result<Planned> {
    if opts.n == 0 || opts.random_grids == 0 {
        return Err(Error::input(
            "plan-poses: expected at least one pose and one random grid",
        ));
    }
    let t0 = Instant::now();
    let rig = NominalRig::new(model, physics)?;
    let ranges = if opts.full_range {
        model.robot.ranges()
    } else {
        model.rig.workspace.clone()
    };
    let s = screen(&rig, &ranges, opts.candidates, derived(opts.seed, 0));
    let screening_time = t0.elapsed();
    let t1 = Instant::now();
    let k = model.n_sensors();
    if s.feasible.len() <= opts.n {
        return Err(Error::infeasible(format!(
            "only {} of {} candidates are feasible, no more than the {} poses asked for (the exchange needs some to choose from); draw more candidates or ask for fewer poses",
            s.feasible.len(),
            s.drawn,
            opts.n
        ))
        .with_place(format!("candidates {}", opts.candidates)));
    }
    let (cand, analysis) = prepare(model, &s.feasible, opts)?;
    if opts.n * k < cand.params() {
        return Err(Error::unidentifiable(format!(
            "plan-poses: {} poses give {} readings, fewer than the {} identifiable parameters",
            opts.n,
            opts.n * k,
            cand.params()
        )));
    }
    let start = exchange::random(cand.len(), opts.n, derived(opts.seed, 2));
    let ctx = match opts.objective {
        Objective::Predicted => {
            let budget = NoiseBudget::from_bench(&model.rig.hardware, physics, 0.0);
            Some(predicted::Context::new(
                model,
                &s.feasible,
                &cand,
                &analysis.selected,
                &budget,
                control,
            )?)
        }
        _ => None,
    };
    let (design, stats) = match &ctx {
        Some(ctx) => predicted::optimise(&cand, ctx, start)?,
        None => exchange::optimise(&cand, opts.objective, start)?,
    };
    let exchange_time = t1.elapsed();
    // The predicted objective's greedy baseline is D's (see docs/planning.md).
    let greedy_by = match opts.objective {
        Objective::Predicted => Objective::D,
        o => o,
    };
    let greedy = exchange::greedy(&cand, greedy_by, opts.n, exchange::GREEDY_EPSILON)?;
    let score = |d: &[usize]| objective_value(&cand, ctx.as_ref(), d, opts.objective);
    let pick = |d: &[usize]| -> Vec<Pose> { d.iter().map(|&i| s.feasible[i]).collect() };
    let drawn = pick(&design);
    let (visits, moves) = order::visit_order(&rig, &model.rig.home, &drawn);
    let grid: Vec<Pose> = visits.iter().map(|&i| drawn[i]).collect();
    let randoms: Vec<Vec<usize>> = (0..opts.random_grids)
        .map(|r| exchange::random(cand.len(), opts.n, derived(opts.seed, 100 + r as u64)))
        .collect();
    let random_idx: Vec<Indices> = randoms
        .par_iter()
        .map(|d| indices(model, &pick(d), score(d)?, opts))
        .collect::<Result<_>>()?;
    let by_name: BTreeMap<&'static str, Spread> = INDEX_FIELDS
        .iter()
        .map(|(name, f)| (*name, Spread::of(random_idx.iter().map(f))))
        .collect();
    let report = PlanReport {
        robot: model.robot.name.clone(),
        rig: model.rig.name.clone(),
        sensors: k,
        objective: opts.objective,
        n: opts.n,
        seed: opts.seed,
        candidates: s.drawn,
        ranges: if opts.full_range {
            "robot"
        } else {
            "workspace"
        },
        feasible: s.feasible.len(),
        rejected: s.reasons.clone(),
        subset: analysis
            .selected_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        fixed: analysis
            .fixed_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        optimised: indices(model, &grid, score(&design)?, opts)?,
        greedy: indices(model, &pick(&greedy), score(&greedy)?, opts)?,
        random: RandomGrids {
            grids: opts.random_grids,
            indices: by_name,
        },
        stats,
        moves,
    };
    Ok(Planned {
        grid,
        random: randoms.iter().map(|d| pick(d)).collect(),
        report,
        screening_time,
        exchange_time,
    })
}

impl PlanReport {
    /// The `[plan]` header of the grid file.
    pub fn header(&self) -> Vec<(&'static str, String)> {
        let o = &self.optimised;
        vec![
            ("objective", format!("\"{}\"", self.objective.name())),
            ("robot", format!("{:?}", self.robot)),
            ("rig", format!("{:?}", self.rig)),
            ("poses", self.n.to_string()),
            ("candidates", self.candidates.to_string()),
            ("feasible", self.feasible.to_string()),
            ("ranges", format!("\"{}\"", self.ranges)),
            ("seed", self.seed.to_string()),
            ("o1", format!("{:e}", o.o1)),
            ("o2", format!("{:e}", o.o2)),
            ("o3", format!("{:e}", o.o3)),
            ("o4", format!("{:e}", o.o4)),
            ("o5", format!("{:e}", o.o5)),
            ("condition", format!("{:e}", o.condition)),
            ("ln_det", format!("{:e}", o.ln_det)),
        ]
    }

    /// The report as Markdown.
    pub fn markdown(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Pose grid: {} of {} candidates by {}\n\nRobot `{}`, rig `{}` ({} sensors), candidates in the {} ranges, seed {}.\n",
            self.n,
            self.candidates,
            self.objective.name().to_uppercase(),
            self.robot,
            self.rig,
            self.sensors,
            self.ranges,
            self.seed
        );
        let _ = writeln!(
            s,
            "Feasible: {} of {}. Rejected, by reason (a pose may have several):\n",
            self.feasible, self.candidates
        );
        for (k, v) in &self.rejected {
            let _ = writeln!(s, "- {k}: {v}");
        }
        let m = &self.moves;
        let _ = writeln!(
            s,
            "\nMoves: {} from the rig's home pose through the grid, checked on the way (see docs/planning.md); {} poses visited out of draw order to avoid a clash, {} moves clash all the same.",
            m.moves, m.deferred, m.clashing
        );
        let _ = writeln!(
            s,
            "\nIdentifiable subset: {} parameters; held at nominal: {}.\n",
            self.subset.len(),
            self.fixed.join(" ")
        );
        let mut t = Table::new([
            "index",
            "optimised",
            "greedy",
            "random mean",
            "random min",
            "random max",
        ]);
        for (name, f) in INDEX_FIELDS {
            let r = &self.random.indices[name];
            t.row(
                std::iter::once(name.to_string()).chain(
                    [f(&self.optimised), f(&self.greedy), r.mean, r.min, r.max]
                        .map(|v| format!("{v:.4e}")),
                ),
            );
        }
        let what = match self.objective {
            Objective::Predicted => "predicted control-set E_Spos in m (first order, noise only, before the floor; lower is better; the greedy baseline is D's)".to_string(),
            o => format!("{} with one scaling for every grid", o.name()),
        };
        let _ = writeln!(
            s,
            "{t}\nO1..O5, condition and ln det are the identifier's (each grid's own column scaling); `objective` is the planner's {}. Random: {} feasible grids of {} poses. Exchange: {} exchanges in {} excursions.",
            what, self.random.grids, self.n, self.stats.exchanges, self.stats.excursions
        );
        s
    }
}
