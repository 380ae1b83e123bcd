//! `plan-poses --objective predicted`: the grid that minimises the predicted
//! E_Spos on the control poses after calibration (first order, noise only,
//! before the robot's floor), an I-optimal design.
//!
//! On the planner's scaled subset, candidate `c` brings the rows `A_c` and
//! the readings' covariance `Σ_c` (`predict::reading_covariance`: the
//! sensors' noise and the joints' offsets through the joint Jacobian), so a
//! design has `M = Σ A_cᵀA_c`, `V = Σ A_cᵀΣ_cA_c` and the estimate's
//! covariance is the sandwich `C = M⁻¹VM⁻¹`, as [`predict::predict`] has it.
//! The aligned position error at control pose `k` is `L_k = A_k + B_k·ω`,
//! `ω` the world alignment's twist as a map of the subset's error (its
//! normal equations sum over the grid and the control poses, so it moves
//! with the grid); the objective is `tr(W C)/n_ctl` with `W = Σ_k L_kᵀL_k`,
//! which is `predict`'s control-set E_Spos² (before the floor).
//!
//! Each step ranks every candidate by the Woodbury value of `tr(W C)` after
//! the rank-k update `M ± A_cᵀA_c`, `V ± A_cᵀΣ_cA_c` with `W` held, then
//! evaluates a short list exactly (with the world alignment's change) and
//! takes the best: an exchange (add the best, remove the least useful) is
//! kept only when the exact value falls.

use super::exchange::{self, Candidates, SHORT_LIST, Stats};
use crate::design::predict::{self, NoiseBudget};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::model::poses::Pose;
use nalgebra::{DMatrix, DVector, Matrix6};
use rayon::prelude::*;

/// Candidates per parallel task of the Woodbury ranking.
const CHUNK: usize = 128;

/// An exchange must lower the objective by this fraction to count.
const REL_TOL: f64 = 1e-12;

/// What the predicted objective needs besides the candidates' rows: the
/// noise at each candidate, the world alignment's terms and the control
/// poses' position rows, all in the planner's column scaling.
pub struct Context {
    /// Per candidate, `Σ_c` (k × k).
    sigma: Vec<DMatrix<f64>>,
    /// Per candidate, `A_cᵀF_c` with `F_cF_cᵀ = Σ_c`, side by side (p × k·count).
    meat_rows: DMatrix<f64>,
    /// Per candidate, its share of the world alignment's normal equations.
    world_p: Vec<Matrix6<f64>>,
    /// Per candidate, the right-hand side's share (6 × p).
    world_q: Vec<DMatrix<f64>>,
    /// The control poses' shares.
    ctl_p: Matrix6<f64>,
    /// The control poses' right-hand side (6 × p).
    ctl_q: DMatrix<f64>,
    /// `Σ_k A_kᵀA_k` over the control poses (p × p).
    waa: DMatrix<f64>,
    /// `Σ_k B_kᵀA_k` (6 × p).
    ba: DMatrix<f64>,
    /// `Σ_k B_kᵀB_k`.
    bb: Matrix6<f64>,
    /// Control poses.
    n_ctl: usize,
}

/// A factor `F` with `F·Fᵀ = s` (Cholesky, or the eigen-decomposition's
/// non-negative part when `s` is only semi-definite).
fn factor(s: &DMatrix<f64>) -> DMatrix<f64> {
    if let Some(c) = s.clone().cholesky() {
        return c.l();
    }
    // Not decomposable (not finite): an unknown factor, NaN, never a zero noise.
    let Some(e) = crate::linalg::symmetric_eigen(s.clone()) else {
        return DMatrix::from_element(s.nrows(), s.ncols(), f64::NAN);
    };
    let mut f = e.eigenvectors;
    for (j, l) in e.eigenvalues.iter().enumerate() {
        f.column_mut(j).scale_mut(l.max(0.0).sqrt());
    }
    f
}

/// `m·diag(d)`.
fn scale_columns(mut m: DMatrix<f64>, d: &DVector<f64>) -> DMatrix<f64> {
    for (j, mut col) in m.column_iter_mut().enumerate() {
        col *= d[j];
    }
    m
}

impl Context {
    /// The context of `cand` (the rows of `feasible` over `subset`) for
    /// noise `budget` and `control` poses.
    pub fn new(
        model: &Model,
        feasible: &[Pose],
        cand: &Candidates,
        subset: &[usize],
        budget: &NoiseBudget,
        control: &[Pose],
    ) -> Result<Context> {
        budget.validate(model)?;
        let rv = budget.reading_variance();
        let jv = budget.joint_variance();
        if rv == 0.0 && jv.iter().all(|v| *v == 0.0) {
            return Err(Error::input(
                "the bench has no noise (physics.ideal, or zero sensor and joint repeatability), so every grid predicts zero error; choose o1, o3, o4, o5 or d",
            )
            .with_place("objective predicted"));
        }
        if control.is_empty() {
            return Err(Error::input(
                "expected control poses for the predicted objective to predict the error on (N ≥ 1)",
            )
            .with_place("control 0"));
        }
        if feasible.len() != cand.len() || subset.len() != cand.params() {
            return Err(Error::input(format!(
                "predicted objective: expected {} poses over {} parameters, found {} over {}",
                cand.len(),
                cand.params(),
                feasible.len(),
                subset.len()
            )));
        }
        let x = model.nominal_params();
        let g = predict::gripper_points(model, &x);
        let gripper = predict::gripper_from_points(model, subset, &g).ok_or_else(|| {
            Error::input(format!(
                "rig `{}` has {} gripper point(s), not three non-collinear ones, so the evaluation fits its gripper frame over the poses, which this objective does not model; choose o1, o3, o4, o5 or d",
                model.rig.name,
                g.len()
            ))
            .with_place("objective predicted")
        })?;
        let d = &cand.scale;
        let (k, p) = (cand.k(), cand.params());
        let per: Vec<(DMatrix<f64>, Matrix6<f64>, DMatrix<f64>)> = feasible
            .par_iter()
            .map(|q| {
                let sigma = predict::reading_covariance(model, &x, q, rv, &jv);
                let (wp, wq) = predict::world_terms(model, &x, subset, &g, q);
                (sigma, wp, scale_columns(wq, d))
            })
            .collect();
        let mut meat_rows = DMatrix::zeros(p, k * cand.len());
        for (c, (sigma, _, _)) in per.iter().enumerate() {
            let f = factor(sigma);
            meat_rows
                .columns_mut(c * k, k)
                .copy_from(&(cand.block(c) * f));
        }
        let mut ctx = Context {
            sigma: Vec::with_capacity(per.len()),
            meat_rows,
            world_p: Vec::with_capacity(per.len()),
            world_q: Vec::with_capacity(per.len()),
            ctl_p: Matrix6::zeros(),
            ctl_q: DMatrix::zeros(6, p),
            waa: DMatrix::zeros(p, p),
            ba: DMatrix::zeros(6, p),
            bb: Matrix6::zeros(),
            n_ctl: control.len(),
        };
        for (sigma, wp, wq) in per {
            ctx.sigma.push(sigma);
            ctx.world_p.push(wp);
            ctx.world_q.push(wq);
        }
        for q in control {
            let (wp, wq) = predict::world_terms(model, &x, subset, &g, q);
            ctx.ctl_p += wp;
            ctx.ctl_q += scale_columns(wq, d);
            let (a, b) = predict::aligned_rows(model, &x, subset, &gripper, q);
            let a = scale_columns(a.rows(0, 3).clone_owned(), d);
            let b = b.rows(0, 3).clone_owned();
            ctx.waa += a.transpose() * &a;
            ctx.ba += b.transpose() * &a;
            let bb = b.transpose() * &b;
            ctx.bb += Matrix6::from_column_slice(bb.as_slice());
        }
        Ok(ctx)
    }

    /// The predicted control-set E_Spos² (m², before the floor) of `design`,
    /// from scratch; `None` when its information is singular.
    pub fn value(&self, cand: &Candidates, design: &[usize]) -> Option<f64> {
        self.evaluate(&State::new(cand, self, design.to_vec()))
            .map(|e| e.value)
    }

    /// `W` for the world twist map `world` (6 × p).
    fn weight(&self, world: &DMatrix<f64>) -> DMatrix<f64> {
        let bb = DMatrix::from_column_slice(6, 6, self.bb.as_slice());
        let cross = world.transpose() * &self.ba;
        &self.waa + &cross + cross.transpose() + world.transpose() * bb * world
    }

    fn evaluate(&self, s: &State) -> Option<Eval> {
        let minv = s.m.clone().cholesky()?.inverse();
        let c0 = &minv * &s.v * &minv;
        let c0 = (&c0 + c0.transpose()) * 0.5;
        let world = predict::solve6(&(s.wp + self.ctl_p), &(&s.wq + &self.ctl_q));
        let w = self.weight(&world);
        let value = w.component_mul(&c0).sum() / self.n_ctl as f64;
        value.is_finite().then_some(Eval { value, minv, c0, w })
    }

    /// The Woodbury value of the objective after adding (`sign` = 1) or
    /// removing (−1) each of `list` from the design of `s` (evaluated as
    /// `e`), with `W` held at the design's (+∞ where the information would
    /// become singular).
    fn woodbury(
        &self,
        cand: &Candidates,
        s: &State,
        e: &Eval,
        list: &[usize],
        sign: f64,
    ) -> Vec<f64> {
        let p = cand.params();
        let k = cand.k();
        let z = &e.minv * &e.w * &e.minv;
        let t = &z * &s.v * &e.minv;
        let mut stack = DMatrix::zeros(4 * p, p);
        stack.rows_mut(0, p).copy_from(&e.minv);
        stack.rows_mut(p, p).copy_from(&z);
        stack.rows_mut(2 * p, p).copy_from(&e.c0);
        stack.rows_mut(3 * p, p).copy_from(&t);
        let base = e.w.component_mul(&e.c0).sum();
        let n = self.n_ctl as f64;
        list.par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                let mut u = DMatrix::zeros(p, k * chunk.len());
                for (i, &c) in chunk.iter().enumerate() {
                    u.columns_mut(i * k, k).copy_from(&cand.block(c));
                }
                let x = &stack * &u;
                let out: Vec<f64> = chunk
                    .iter()
                    .enumerate()
                    .map(|(i, &c)| {
                        let uc = u.columns(i * k, k);
                        let xc = x.columns(i * k, k);
                        let block = |r: usize| uc.tr_mul(&xc.rows(r * p, p));
                        let (h, zc, cc, tc) = (block(0), block(1), block(2), block(3));
                        let mut s_ = &h * sign;
                        for j in 0..k {
                            s_[(j, j)] += 1.0;
                        }
                        let Some(ch) = s_.cholesky() else {
                            return f64::INFINITY;
                        };
                        let kk = ch.inverse() * sign;
                        // zk = Zc·K, kz = K·Zc (both symmetric).
                        let zk = &zc * &kk;
                        let kz = zk.transpose();
                        let inner = &zc - &zk * &h - &h * &kz + &h * &kz * &kk * &h;
                        let f = base - 2.0 * (&kk * &tc).trace()
                            + (&kz * &kk * &cc).trace()
                            + sign * self.sigma[c].component_mul(&inner).sum();
                        f / n
                    })
                    .collect();
                out.into_iter()
            })
            .collect()
    }
}

/// A design's sums, kept by rank-k updates between steps.
#[derive(Clone)]
struct State {
    design: Vec<usize>,
    m: DMatrix<f64>,
    v: DMatrix<f64>,
    wp: Matrix6<f64>,
    wq: DMatrix<f64>,
}

/// A design's evaluation: the objective and what the Woodbury ranking needs.
struct Eval {
    value: f64,
    minv: DMatrix<f64>,
    c0: DMatrix<f64>,
    w: DMatrix<f64>,
}

impl State {
    fn new(cand: &Candidates, ctx: &Context, design: Vec<usize>) -> State {
        let p = cand.params();
        let mut s = State {
            design: Vec::with_capacity(design.len() + 1),
            m: DMatrix::zeros(p, p),
            v: DMatrix::zeros(p, p),
            wp: Matrix6::zeros(),
            wq: DMatrix::zeros(6, p),
        };
        for c in design {
            s.apply(cand, ctx, c, 1.0);
        }
        s
    }

    /// Adds (`sign` = 1) or removes (−1) candidate `c`.
    fn apply(&mut self, cand: &Candidates, ctx: &Context, c: usize, sign: f64) {
        let k = cand.k();
        let u = cand.block(c);
        self.m.gemm(sign, &u, &u.transpose(), 1.0);
        let f = ctx.meat_rows.columns(c * k, k);
        self.v.gemm(sign, &f, &f.transpose(), 1.0);
        self.wp += ctx.world_p[c] * sign;
        self.wq += &ctx.world_q[c] * sign;
        if sign > 0.0 {
            self.design.push(c);
        } else {
            self.design.retain(|&d| d != c);
        }
    }
}

/// The best of `list` for `sign` by exact evaluation: `(candidate, state, value)`.
fn best_exact(
    cand: &Candidates,
    ctx: &Context,
    s: &State,
    list: &[usize],
    sign: f64,
) -> Option<(usize, State, f64)> {
    list.par_iter()
        .map(|&c| {
            let mut t = s.clone();
            t.apply(cand, ctx, c, sign);
            let v = ctx.evaluate(&t).map_or(f64::INFINITY, |e| e.value);
            (c, t, v)
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(None, |best: Option<(usize, State, f64)>, item| match best {
            Some(b) if b.2 <= item.2 => Some(b),
            _ => Some(item),
        })
}

/// The exchange from `start`; `on_step` sees the design and the objective
/// (as the kept sums give it) after every accepted exchange. Returns the
/// design (sorted), its objective (m²) and what was done.
pub(crate) fn exchange_traced(
    cand: &Candidates,
    ctx: &Context,
    start: Vec<usize>,
    max_exchanges: usize,
    mut on_step: impl FnMut(&[usize], f64),
) -> Result<(Vec<usize>, f64, Stats)> {
    let singular = |n: usize| {
        Error::unidentifiable(format!(
            "the {n} poses cannot identify the {} parameters of the subset (singular information); ask for more poses or draw more candidates",
            cand.params()
        ))
    };
    let n = start.len();
    let mut state = State::new(cand, ctx, start);
    let mut eval = ctx.evaluate(&state).ok_or_else(|| singular(n))?;
    let mut stats = Stats::default();
    let mut in_design = vec![false; cand.len()];
    while stats.exchanges < max_exchanges {
        stats.excursions += 1;
        in_design.iter_mut().for_each(|b| *b = false);
        for &c in &state.design {
            in_design[c] = true;
        }
        let outside: Vec<usize> = (0..cand.len()).filter(|&c| !in_design[c]).collect();
        let mut score = vec![f64::INFINITY; cand.len()];
        for (&c, v) in outside
            .iter()
            .zip(ctx.woodbury(cand, &state, &eval, &outside, 1.0))
        {
            score[c] = v;
        }
        let list = exchange::top(outside.into_iter(), &score, SHORT_LIST, false);
        let Some((add, grown, _)) = best_exact(cand, ctx, &state, &list, 1.0) else {
            break;
        };
        let grown_eval = ctx.evaluate(&grown).ok_or_else(|| singular(n + 1))?;
        let members = grown.design.clone();
        for (&c, v) in members
            .iter()
            .zip(ctx.woodbury(cand, &grown, &grown_eval, &members, -1.0))
        {
            score[c] = v;
        }
        let list = exchange::top(members.into_iter(), &score, SHORT_LIST, false);
        let Some((remove, after, value)) = best_exact(cand, ctx, &grown, &list, -1.0) else {
            break;
        };
        if remove == add || value >= eval.value * (1.0 - REL_TOL) {
            break;
        }
        state = after;
        eval = ctx.evaluate(&state).ok_or_else(|| singular(n))?;
        stats.exchanges += 1;
        on_step(&state.design, eval.value);
    }
    let mut design = state.design;
    design.sort_unstable();
    Ok((design, eval.value, stats))
}

/// Chooses `start.len()` candidates by the predicted objective: DETMAX's
/// D-optimal design first (a well-posed start), then the exchange.
pub fn optimise(
    cand: &Candidates,
    ctx: &Context,
    start: Vec<usize>,
) -> Result<(Vec<usize>, Stats)> {
    let n = start.len();
    let (design, _, mut stats) = exchange::detmax(cand, start, 3, 20 * n)?;
    let (design, _, more) = exchange_traced(cand, ctx, design, 20 * n, |_, _| {})?;
    stats.exchanges += more.exchanges;
    stats.excursions += more.excursions;
    Ok((design, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// A synthetic context: random rows, covariances, alignment terms and
    /// control rows (the algebra does not care where they come from).
    fn synthetic(count: usize, p: usize, k: usize, seed: u64) -> (Candidates, Context) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut r = |rows: usize, cols: usize| {
            DMatrix::from_fn(rows, cols, |_, _| rng.random_range(-1.0..1.0))
        };
        let cand = Candidates::new(r(p, count * k), k).unwrap();
        let mut sigma = Vec::new();
        let mut meat_rows = DMatrix::zeros(p, k * count);
        let (mut world_p, mut world_q) = (Vec::new(), Vec::new());
        for c in 0..count {
            let f = r(k, k);
            let s = &f * f.transpose() + DMatrix::identity(k, k) * 0.1;
            meat_rows
                .columns_mut(c * k, k)
                .copy_from(&(cand.block(c) * factor(&s)));
            sigma.push(s);
            let b = r(3, 6);
            let bb = b.transpose() * &b;
            world_p.push(Matrix6::from_column_slice(bb.as_slice()));
            world_q.push(r(6, p) * 0.3);
        }
        let a = r(3 * 7, p);
        let b = r(3 * 7, 6);
        let bb = b.transpose() * &b;
        let ctx = Context {
            sigma,
            meat_rows,
            world_p,
            world_q,
            ctl_p: Matrix6::from_column_slice(bb.as_slice()),
            ctl_q: r(6, p),
            waa: a.transpose() * &a,
            ba: b.transpose() * &a,
            bb: Matrix6::from_column_slice(bb.as_slice()),
            n_ctl: 7,
        };
        (cand, ctx)
    }

    /// `tr(W (M')⁻¹V'(M')⁻¹)/n` by inverting the updated sums directly.
    fn direct(
        cand: &Candidates,
        ctx: &Context,
        s: &State,
        w: &DMatrix<f64>,
        c: usize,
        sign: f64,
    ) -> f64 {
        let mut t = s.clone();
        t.apply(cand, ctx, c, sign);
        let minv = t.m.clone().try_inverse().unwrap();
        let cov = &minv * &t.v * &minv;
        w.component_mul(&cov).sum() / ctx.n_ctl as f64
    }

    #[test]
    fn woodbury_values_equal_direct_inversion() {
        let (cand, ctx) = synthetic(40, 7, 3, 1);
        let s = State::new(&cand, &ctx, (0..6).collect());
        let e = ctx.evaluate(&s).unwrap();
        let add: Vec<usize> = (6..40).collect();
        for (&c, v) in add.iter().zip(ctx.woodbury(&cand, &s, &e, &add, 1.0)) {
            let d = direct(&cand, &ctx, &s, &e.w, c, 1.0);
            assert!((v - d).abs() <= 1e-10 * d.abs(), "add {c}: {v} vs {d}");
        }
        for (&c, v) in s
            .design
            .iter()
            .zip(ctx.woodbury(&cand, &s, &e, &s.design, -1.0))
        {
            let d = direct(&cand, &ctx, &s, &e.w, c, -1.0);
            assert!((v - d).abs() <= 1e-9 * d.abs(), "remove {c}: {v} vs {d}");
        }
    }

    #[test]
    fn each_exchange_lowers_the_objective_and_matches_a_fresh_evaluation() {
        let (cand, ctx) = synthetic(120, 8, 3, 2);
        let start = exchange::random(120, 10, 3);
        let first = ctx.value(&cand, &start).unwrap();
        let mut last = first;
        let mut steps = 0;
        let (design, value, stats) = exchange_traced(&cand, &ctx, start, 200, |d, v| {
            let fresh = ctx.value(&cand, d).unwrap();
            assert!(
                (v - fresh).abs() <= 1e-9 * fresh,
                "step {steps}: {v} vs {fresh}"
            );
            assert!(v < last, "step {steps}: {v} after {last}");
            last = v;
            steps += 1;
        })
        .unwrap();
        println!("{steps} exchanges: {first} to {value}");
        assert_eq!(stats.exchanges, steps);
        // Measured: 8 exchanges, from 1.017 to 0.399 (seed 2).
        assert!(steps >= 5, "{steps}");
        assert!(value < 0.5 * first, "{value} vs {first}");
        assert_eq!(value, last);
        assert!((ctx.value(&cand, &design).unwrap() - value).abs() <= 1e-9 * value);
        // Better than every random design of the same size.
        for seed in 0..20 {
            let r = ctx
                .value(&cand, &exchange::random(120, 10, 50 + seed))
                .unwrap();
            assert!(value < r, "random {seed}: {r} vs {value}");
        }
    }
}
