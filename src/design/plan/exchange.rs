//! Choosing `n` of the candidate poses by an observability index: DETMAX
//! (Mitchell 1974) on the determinant, and a short-listed exchange for the
//! indices that are not functions of the determinant.
//!
//! Candidate `c` adds the rows `A_c` (one per sensor, over the identifiable
//! subset's scaled columns) to the design, so its information is `A_cᵀA_c`
//! and every change of the design is a rank-k update of `M = Σ A_cᵀA_c`.
//!
//! * D and O1 (`O1 = det(M)^(1/2L)/√n`, so for a fixed `n` both have the same
//!   maximiser) use the determinant lemma, `det(M ± UUᵀ) = det(M)·det(I ± UᵀM⁻¹U)`,
//!   for every candidate's gain, and Sherman–Morrison–Woodbury to keep
//!   `M⁻¹Aᵀ` current after each exchange.
//! * O3, O4 and O5 depend on the eigenvalues: each step ranks the candidates
//!   by the first-order change of the index (`Σ_i f'(λ_i)·|A_c v_i|²`), then
//!   evaluates the index exactly (a symmetric eigen-decomposition) on a short
//!   list and takes the best of it.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, DMatrixViewMut, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The index a grid is chosen by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// O1, the geometric mean of the singular values over √n (Borm & Menq).
    O1,
    /// O3, the smallest singular value.
    O3,
    /// O4, the noise amplification index σ_L²/σ_1.
    O4,
    /// O5, (Σ 1/σ_i)⁻¹.
    O5,
    /// D-optimality: ln det(JᵀJ).
    D,
    /// The predicted E_Spos on the control poses after calibration, minimised (first order, noise only, before the robot's floor).
    Predicted,
}

impl Objective {
    /// Its name as the command line and the files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Objective::O1 => "o1",
            Objective::O3 => "o3",
            Objective::O4 => "o4",
            Objective::O5 => "o5",
            Objective::D => "d",
            Objective::Predicted => "predicted",
        }
    }

    fn determinant(self) -> bool {
        matches!(self, Objective::O1 | Objective::D)
    }

    /// The index of a design with information `m` over `poses` poses
    /// (−∞ for ln det, 0 for the others, when `m` is singular). Not for
    /// [`Objective::Predicted`], which needs the noise and the control poses
    /// ([`super::predicted::Context::value`]).
    pub(crate) fn value(self, m: &DMatrix<f64>, poses: usize) -> f64 {
        // A matrix that cannot be decomposed (not finite) counts as singular.
        let lambda = crate::linalg::symmetric_eigen(m.clone()).map_or_else(
            || vec![0.0; m.nrows()],
            |e| e.eigenvalues.as_slice().to_vec(),
        );
        self.of_eigenvalues(&lambda, poses)
    }

    fn of_eigenvalues(self, lambda: &[f64], poses: usize) -> f64 {
        let (min, max) = lambda
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
        if min <= 0.0 {
            return if self == Objective::D {
                f64::NEG_INFINITY
            } else {
                0.0
            };
        }
        let l = lambda.len() as f64;
        match self {
            Objective::D => lambda.iter().map(|x| x.ln()).sum(),
            Objective::O1 => {
                (lambda.iter().map(|x| x.ln()).sum::<f64>() / (2.0 * l)).exp()
                    / (poses as f64).sqrt()
            }
            Objective::O3 => min.sqrt(),
            Objective::O4 => min / max.sqrt(),
            Objective::O5 => 1.0 / lambda.iter().map(|x| 1.0 / x.sqrt()).sum::<f64>(),
            Objective::Predicted => {
                unreachable!("the predicted objective is not an eigenvalue index")
            }
        }
    }

    /// `∂f/∂λ_i` at eigenvalues `lambda` (for the short list's ranking).
    fn gradient(self, lambda: &[f64]) -> Vec<f64> {
        let imin = argmax(lambda.iter().map(|x| -x));
        let imax = argmax(lambda.iter().copied());
        let (min, max) = (lambda[imin].max(f64::MIN_POSITIVE), lambda[imax]);
        let mut g = vec![0.0; lambda.len()];
        match self {
            Objective::O3 => g[imin] = 0.5 / min.sqrt(),
            Objective::O4 => {
                g[imin] += 1.0 / max.sqrt();
                g[imax] -= 0.5 * min / max.powf(1.5);
            }
            Objective::O5 => {
                let s: f64 = lambda
                    .iter()
                    .map(|x| 1.0 / x.max(f64::MIN_POSITIVE).sqrt())
                    .sum();
                for (gi, x) in g.iter_mut().zip(lambda) {
                    *gi = 0.5 * x.max(f64::MIN_POSITIVE).powf(-1.5) / (s * s);
                }
            }
            Objective::O1 | Objective::D => {
                for (gi, x) in g.iter_mut().zip(lambda) {
                    *gi = 1.0 / x.max(f64::MIN_POSITIVE);
                }
            }
            Objective::Predicted => {
                unreachable!("the predicted objective is not an eigenvalue index")
            }
        }
        g
    }
}

/// `m += sign·b·bᵀ`.
fn add_outer(m: &mut DMatrix<f64>, b: &nalgebra::DMatrixView<'_, f64>, sign: f64) {
    m.gemm(sign, b, &b.transpose(), 1.0);
}

/// Index of the largest value; the first of equals (NaN never wins).
pub(crate) fn argmax(values: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, v) in values.enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best.0
}

/// The candidates' rows: column block `c` (`k` columns) of `at` is `A_cᵀ`.
#[derive(Debug, Clone)]
pub struct Candidates {
    at: DMatrix<f64>,
    k: usize,
    /// Each row's scaling: row `i` of `at` is parameter `i`'s Jacobian column times `scale[i]`.
    pub(crate) scale: DVector<f64>,
}

impl Candidates {
    /// From `at` (`p × k·count`): candidate `c`'s rows are the columns `c·k..(c+1)·k`.
    pub(crate) fn new(at: DMatrix<f64>, k: usize) -> Result<Candidates> {
        if k == 0 || !at.ncols().is_multiple_of(k) || at.ncols() == 0 {
            return Err(Error::input(format!(
                "candidate rows: expected a multiple of {k} columns, found {}",
                at.ncols()
            )));
        }
        let scale = DVector::from_element(at.nrows(), 1.0);
        Ok(Candidates { at, k, scale })
    }

    /// Sensors (rows) per candidate.
    pub(crate) fn k(&self) -> usize {
        self.k
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.at.ncols() / self.k
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Parameters (rows of `at`).
    pub(crate) fn params(&self) -> usize {
        self.at.nrows()
    }

    /// `A_cᵀ`, `p × k`.
    pub(crate) fn block(&self, c: usize) -> nalgebra::DMatrixView<'_, f64> {
        self.at.columns(c * self.k, self.k)
    }

    /// `Σ A_cᵀA_c` over `design`.
    pub(crate) fn information(&self, design: &[usize]) -> DMatrix<f64> {
        let p = self.params();
        let mut m = DMatrix::zeros(p, p);
        for &c in design {
            let b = self.block(c);
            add_outer(&mut m, &b, 1.0);
        }
        m
    }
}

/// What an exchange did.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Stats {
    /// Accepted exchanges (excursions that improved the index).
    pub exchanges: usize,
    /// Excursions tried.
    pub excursions: usize,
    /// Full recomputations of `M⁻¹Aᵀ`.
    pub refreshes: usize,
}

/// The determinant path's state: the design, `M`, `M⁻¹Aᵀ` and `ln det M`.
#[derive(Clone)]
pub(crate) struct DetState<'a> {
    cand: &'a Candidates,
    /// Chosen candidates.
    pub design: Vec<usize>,
    in_design: Vec<bool>,
    m: DMatrix<f64>,
    pt: DMatrix<f64>,
    /// `ln det M`, kept by the determinant lemma between refreshes.
    pub logdet: f64,
}

/// Columns of `M⁻¹Aᵀ` updated per parallel task.
const CHUNK_CANDIDATES: usize = 128;

impl<'a> DetState<'a> {
    /// The state of `design` on top of the prior information `prior`.
    pub(crate) fn new(
        cand: &'a Candidates,
        design: Vec<usize>,
        prior: DMatrix<f64>,
    ) -> Result<Self> {
        let mut in_design = vec![false; cand.len()];
        for &c in &design {
            in_design[c] = true;
        }
        let mut m = prior;
        m += cand.information(&design);
        let mut s = DetState {
            cand,
            design,
            in_design,
            m,
            pt: DMatrix::zeros(0, 0),
            logdet: 0.0,
        };
        s.refresh()?;
        Ok(s)
    }

    /// Recomputes `M⁻¹Aᵀ` and `ln det M` from `M`.
    pub(crate) fn refresh(&mut self) -> Result<()> {
        let chol = self.m.clone().cholesky().ok_or_else(|| {
            Error::unidentifiable(format!(
                "the {} poses cannot identify the {} parameters of the subset (singular information); ask for more poses or draw more candidates",
                self.design.len(),
                self.cand.params()
            ))
        })?;
        self.logdet = 2.0
            * chol
                .l_dirty()
                .diagonal()
                .iter()
                .map(|d| d.ln())
                .sum::<f64>();
        self.pt = chol.solve(&self.cand.at);
        Ok(())
    }

    /// `M⁻¹Aᵀ` as kept by the updates.
    #[cfg(test)]
    fn m_inv_at(&self) -> &DMatrix<f64> {
        &self.pt
    }

    /// `A_c M⁻¹ A_cᵀ`.
    fn gram(&self, c: usize) -> DMatrix<f64> {
        let k = self.cand.k;
        self.cand.block(c).tr_mul(&self.pt.columns(c * k, k))
    }

    /// `ln det(M + sign·A_cᵀA_c) − ln det M` by the determinant lemma (−∞ if singular).
    pub(crate) fn gain(&self, c: usize, sign: f64) -> f64 {
        let mut s = self.gram(c) * sign;
        for i in 0..self.cand.k {
            s[(i, i)] += 1.0;
        }
        match s.cholesky() {
            Some(ch) => 2.0 * ch.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>(),
            None => f64::NEG_INFINITY,
        }
    }

    /// Adds (`sign` = 1) or removes (−1) candidate `c`, updating `M⁻¹Aᵀ` by
    /// Sherman–Morrison–Woodbury: `(M + sUUᵀ)⁻¹ = M⁻¹ − s·M⁻¹U(I + sUᵀM⁻¹U)⁻¹UᵀM⁻¹`.
    pub(crate) fn apply(&mut self, c: usize, sign: f64) -> Result<()> {
        let k = self.cand.k;
        let p = self.cand.params();
        let mut s = self.gram(c) * sign;
        for i in 0..k {
            s[(i, i)] += 1.0;
        }
        let ch = s.cholesky().ok_or_else(|| {
            Error::unidentifiable("removing the pose would make the information singular")
        })?;
        self.logdet += 2.0 * ch.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        let pc = self.pt.columns(c * k, k).clone_owned();
        // M⁻¹U·(−s·S⁻¹), then each chunk gains (that)·(UᵀM⁻¹Aᵀ) = (that)·((M⁻¹U)ᵀAᵀ).
        let left = &pc * (ch.inverse() * -sign);
        let at = &self.cand.at;
        let width = CHUNK_CANDIDATES * k;
        self.pt
            .as_mut_slice()
            .par_chunks_mut(p * width)
            .enumerate()
            .for_each(|(n, chunk)| {
                let cols = chunk.len() / p;
                let mut view = DMatrixViewMut::from_slice(chunk, p, cols);
                let w = pc.tr_mul(&at.columns(n * width, cols));
                view.gemm(1.0, &left, &w, 1.0);
            });
        let b = self.cand.block(c);
        add_outer(&mut self.m, &b, sign);
        if sign > 0.0 {
            self.design.push(c);
            self.in_design[c] = true;
        } else {
            self.design.retain(|&d| d != c);
            self.in_design[c] = false;
        }
        Ok(())
    }

    /// The candidate outside the design whose addition raises `det M` most.
    fn best_addition(&self) -> usize {
        let gains: Vec<f64> = (0..self.cand.len())
            .into_par_iter()
            .map(|c| {
                if self.in_design[c] {
                    f64::NEG_INFINITY
                } else {
                    self.gain(c, 1.0)
                }
            })
            .collect();
        argmax(gains.into_iter())
    }

    /// The design point whose removal lowers `det M` least.
    fn best_removal(&self) -> usize {
        let gains: Vec<f64> = self.design.iter().map(|&c| self.gain(c, -1.0)).collect();
        self.design[argmax(gains.into_iter())]
    }
}

/// Exchanges between refreshes of `M⁻¹Aᵀ` (bounds the drift of the updates).
const REFRESH_EVERY: usize = 25;
/// An excursion must raise `ln det` by this much to count.
const LOGDET_TOL: f64 = 1e-9;

/// DETMAX: from `start`, excursions add the best `L` candidates one by one,
/// then remove the `L` least useful design points; an excursion that raises
/// `det M` is kept and the next starts at `L = 1`, one that does not is
/// undone and `L` grows, up to `max_excursion`, where the search ends.
pub(crate) fn detmax(
    cand: &Candidates,
    start: Vec<usize>,
    max_excursion: usize,
    max_exchanges: usize,
) -> Result<(Vec<usize>, f64, Stats)> {
    let p = cand.params();
    if start.is_empty() || start.len() >= cand.len() {
        return Err(Error::usage(format!(
            "exchange: expected a design of 1..{} poses (fewer than the candidates), found {}",
            cand.len(),
            start.len()
        )));
    }
    let mut state = DetState::new(cand, start, DMatrix::zeros(p, p))?;
    let mut stats = Stats {
        refreshes: 1,
        ..Stats::default()
    };
    'search: while stats.exchanges < max_exchanges {
        for len in 1..=max_excursion.max(1) {
            stats.excursions += 1;
            let before = state.logdet;
            let saved = (len > 1).then(|| state.clone());
            let mut added = Vec::with_capacity(len);
            for _ in 0..len {
                let c = state.best_addition();
                state.apply(c, 1.0)?;
                added.push(c);
            }
            let mut removed = Vec::with_capacity(len);
            for _ in 0..len {
                let c = state.best_removal();
                state.apply(c, -1.0)?;
                removed.push(c);
            }
            if state.logdet > before + LOGDET_TOL && added.iter().any(|c| !removed.contains(c)) {
                stats.exchanges += 1;
                if stats.exchanges.is_multiple_of(REFRESH_EVERY) {
                    state.refresh()?;
                    stats.refreshes += 1;
                }
                continue 'search;
            }
            match saved {
                Some(s) => state = s,
                // L = 1 left the design as it was (the added pose was removed).
                None => {
                    state.refresh()?;
                    stats.refreshes += 1;
                }
            }
        }
        break;
    }
    state.refresh()?;
    let mut design = state.design.clone();
    design.sort_unstable();
    Ok((design, state.logdet, stats))
}

/// Greedy forward selection by the determinant: `n` times, the candidate
/// raising `det(εI + M)` most (`ε` keeps the first steps well posed).
pub(crate) fn greedy_det(cand: &Candidates, n: usize, epsilon: f64) -> Result<Vec<usize>> {
    let p = cand.params();
    let mut state = DetState::new(cand, Vec::new(), DMatrix::identity(p, p) * epsilon)?;
    for _ in 0..n {
        let c = state.best_addition();
        state.apply(c, 1.0)?;
    }
    let mut design = state.design;
    design.sort_unstable();
    Ok(design)
}

/// Candidates evaluated exactly per step on the eigenvalue and the predicted paths.
pub(crate) const SHORT_LIST: usize = 8;

/// `trace(A_c W A_cᵀ)` of every candidate: the first-order change of the
/// index when `c` joins, for `W = Σ f'(λ_i) v_i v_iᵀ`.
fn first_order(cand: &Candidates, obj: Objective, m: &DMatrix<f64>) -> Vec<f64> {
    // Not decomposable (not finite): no candidate is preferred.
    let Some(eig) = crate::linalg::symmetric_eigen(m.clone()) else {
        return vec![0.0; cand.len()];
    };
    let g = obj.gradient(eig.eigenvalues.as_slice());
    let mut vg = eig.eigenvectors.clone();
    for (j, gj) in g.iter().enumerate() {
        vg.column_mut(j).scale_mut(*gj);
    }
    let w = &vg * eig.eigenvectors.transpose();
    let k = cand.k;
    (0..cand.len())
        .into_par_iter()
        .map(|c| {
            let b = cand.block(c);
            (&w * b).component_mul(&b).sum() / k as f64
        })
        .collect()
}

/// The best of a short list by the exact index after `m ± A_cᵀA_c`.
fn best_exact(
    cand: &Candidates,
    obj: Objective,
    m: &DMatrix<f64>,
    list: &[usize],
    sign: f64,
    poses: usize,
) -> (usize, f64) {
    let values: Vec<f64> = list
        .par_iter()
        .map(|&c| {
            let mut t = m.clone();
            let b = cand.block(c);
            add_outer(&mut t, &b, sign);
            obj.value(&t, poses)
        })
        .collect();
    let i = argmax(values.iter().copied());
    (list[i], values[i])
}

/// The `len` entries of `from` with the largest `score` (ties: the earlier).
pub(crate) fn top(
    from: impl Iterator<Item = usize>,
    score: &[f64],
    len: usize,
    largest: bool,
) -> Vec<usize> {
    let mut v: Vec<usize> = from.collect();
    v.sort_by(|&a, &b| {
        let o = score[b].total_cmp(&score[a]);
        let o = if largest { o } else { o.reverse() };
        o.then(a.cmp(&b))
    });
    v.truncate(len);
    v
}

/// Exchange for any index by first-order ranking and exact evaluation of a
/// short list: each step adds the best of the `SHORT_LIST` most promising
/// candidates and removes the best of the `SHORT_LIST` least harmful design
/// points, while the index rises.
pub(crate) fn exchange_eigen(
    cand: &Candidates,
    obj: Objective,
    start: Vec<usize>,
    max_exchanges: usize,
) -> Result<(Vec<usize>, f64, Stats)> {
    let n = start.len();
    let mut design = start;
    let mut m = cand.information(&design);
    let mut value = obj.value(&m, n);
    let mut stats = Stats::default();
    while stats.exchanges < max_exchanges {
        stats.excursions += 1;
        let score = first_order(cand, obj, &m);
        let outside = (0..cand.len()).filter(|c| !design.contains(c));
        let list = top(outside, &score, SHORT_LIST, true);
        let (add, _) = best_exact(cand, obj, &m, &list, 1.0, n + 1);
        let mut grown = m.clone();
        let b = cand.block(add);
        add_outer(&mut grown, &b, 1.0);
        let score = first_order(cand, obj, &grown);
        let list = top(design.iter().copied(), &score, SHORT_LIST, false);
        let (remove, after) = best_exact(cand, obj, &grown, &list, -1.0, n);
        if after <= value + 1e-12 * value.abs() {
            break;
        }
        let r = cand.block(remove);
        add_outer(&mut grown, &r, -1.0);
        m = grown;
        value = after;
        design.retain(|&c| c != remove);
        design.push(add);
        stats.exchanges += 1;
    }
    design.sort_unstable();
    Ok((design, value, stats))
}

/// Greedy forward selection by an eigenvalue index on `εI + M`, with the
/// same short list as [`exchange_eigen`].
pub(crate) fn greedy_eigen(
    cand: &Candidates,
    obj: Objective,
    n: usize,
    epsilon: f64,
) -> Result<Vec<usize>> {
    let p = cand.params();
    let mut m = DMatrix::identity(p, p) * epsilon;
    let mut design: Vec<usize> = Vec::with_capacity(n);
    for step in 0..n {
        let score = first_order(cand, obj, &m);
        let outside = (0..cand.len()).filter(|c| !design.contains(c));
        let list = top(outside, &score, SHORT_LIST, true);
        let (add, _) = best_exact(cand, obj, &m, &list, 1.0, step + 1);
        let b = cand.block(add);
        add_outer(&mut m, &b, 1.0);
        design.push(add);
    }
    design.sort_unstable();
    Ok(design)
}

/// `n` distinct candidates drawn uniformly. Same seed, same grid.
pub fn random(count: usize, n: usize, seed: u64) -> Vec<usize> {
    let mut all: Vec<usize> = (0..count).collect();
    all.shuffle(&mut StdRng::seed_from_u64(seed));
    all.truncate(n);
    all.sort_unstable();
    all
}

/// Chooses `n` candidates by `obj` starting from `start`: DETMAX for D and
/// O1. For the others the eigenvalue exchange runs from two starts, the
/// D-optimal design and the greedy design for `obj`, and keeps the better.
pub fn optimise(
    cand: &Candidates,
    obj: Objective,
    start: Vec<usize>,
) -> Result<(Vec<usize>, Stats)> {
    let n = start.len();
    let (design, _, stats) = detmax(cand, start, 3, 20 * n)?;
    if obj.determinant() {
        return Ok((design, stats));
    }
    let mut best: Option<(Vec<usize>, f64)> = None;
    let mut total = stats;
    for from in [design, greedy_eigen(cand, obj, n, GREEDY_EPSILON)?] {
        let (d, v, more) = exchange_eigen(cand, obj, from, 20 * n)?;
        total.exchanges += more.exchanges;
        total.excursions += more.excursions;
        if best.as_ref().is_none_or(|b| v > b.1) {
            best = Some((d, v));
        }
    }
    let (design, _) = best.ok_or_else(|| Error::usage("no design"))?;
    Ok((design, total))
}

/// The regularisation `ε` of greedy selection (the scaled information of a
/// typical grid has unit diagonal).
pub(crate) const GREEDY_EPSILON: f64 = 1e-6;

/// Greedy baseline for `obj`.
pub(crate) fn greedy(
    cand: &Candidates,
    obj: Objective,
    n: usize,
    epsilon: f64,
) -> Result<Vec<usize>> {
    if obj.determinant() {
        greedy_det(cand, n, epsilon)
    } else {
        greedy_eigen(cand, obj, n, epsilon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidates(count: usize, p: usize, k: usize, seed: u64) -> Candidates {
        use rand::RngExt;
        let mut rng = StdRng::seed_from_u64(seed);
        let at = DMatrix::from_fn(p, count * k, |_, _| rng.random_range(-1.0..1.0));
        Candidates::new(at, k).unwrap()
    }

    fn logdet(m: &DMatrix<f64>) -> f64 {
        m.clone().determinant().ln()
    }

    #[test]
    fn rank_k_updates_match_full_recomputation() {
        let cand = candidates(60, 8, 3, 1);
        let mut s = DetState::new(&cand, random(60, 6, 2), DMatrix::zeros(8, 8)).unwrap();
        for (c, sign) in [(50, 1.0), (7, 1.0), (s.design[0], -1.0), (33, 1.0)] {
            let before = logdet(&cand.information(&s.design));
            let gain = s.gain(c, sign);
            s.apply(c, sign).unwrap();
            let full = cand.information(&s.design);
            assert!((logdet(&full) - before - gain).abs() < 1e-10);
            assert!((s.logdet - logdet(&full)).abs() < 1e-10);
            let direct = full.clone().cholesky().unwrap().solve(&cand.at);
            let err = (s.m_inv_at() - &direct).abs().max();
            assert!(err < 1e-10 * direct.abs().max(), "{err}");
            assert!((&s.m - &full).abs().max() < 1e-12);
        }
    }

    #[test]
    fn detmax_beats_random_and_greedy_and_is_deterministic() {
        let cand = candidates(300, 10, 3, 3);
        let (n, p) = (12, cand.params());
        let (best, ld, _) = detmax(&cand, random(300, n, 4), 3, 1000).unwrap();
        assert_eq!(best.len(), n);
        assert!((ld - logdet(&cand.information(&best))).abs() < 1e-9);
        let greedy = greedy_det(&cand, n, 1e-6).unwrap();
        assert!(ld >= logdet(&cand.information(&greedy)) - 1e-12);
        for seed in 0..20 {
            assert!(ld > logdet(&cand.information(&random(300, n, 100 + seed))));
        }
        // No single swap of a design point for a candidate improves det M.
        let m = cand.information(&best);
        for &out in &best {
            for add in (0..300).filter(|c| !best.contains(c)) {
                let mut t = m.clone();
                let (a, b) = (cand.block(add), cand.block(out));
                add_outer(&mut t, &a, 1.0);
                add_outer(&mut t, &b, -1.0);
                assert!(logdet(&t) <= ld + 1e-9, "swap {out}->{add}");
            }
        }
        let (again, _, _) = detmax(&cand, random(300, n, 4), 3, 1000).unwrap();
        assert_eq!(best, again);
        let _ = p;
    }

    #[test]
    fn eigenvalue_exchange_beats_random_and_greedy() {
        let cand = candidates(200, 8, 3, 5);
        let n = 10;
        for obj in [Objective::O3, Objective::O4, Objective::O5] {
            let (best, stats) = optimise(&cand, obj, random(200, n, 6)).unwrap();
            let v = obj.value(&cand.information(&best), n);
            let g = greedy(&cand, obj, n, 1e-6).unwrap();
            let vg = obj.value(&cand.information(&g), n);
            assert!(v >= vg, "{obj:?}: {v} vs greedy {vg}");
            for seed in 0..20 {
                let r = obj.value(&cand.information(&random(200, n, 300 + seed)), n);
                assert!(v > r, "{obj:?}: {v} vs random {r}");
            }
            // Measured: 20 excursions for each index.
            assert!(stats.excursions >= 10, "{obj:?}: {}", stats.excursions);
        }
    }

    #[test]
    fn indices_match_the_singular_value_definitions() {
        let cand = candidates(20, 5, 2, 7);
        let design: Vec<usize> = (0..20).collect();
        let m = cand.information(&design);
        // J: the stacked rows; its singular values are √λ(M).
        let sv = cand.at.transpose().singular_values();
        let o = crate::identify::identifiability::Observability::from_singular_values(
            sv.as_slice(),
            20,
        );
        let close = |a: f64, b: f64| (a - b).abs() < 1e-10 * b.abs();
        assert!(close(Objective::O1.value(&m, 20), o.o1));
        assert!(close(Objective::O3.value(&m, 20), o.o3));
        assert!(close(Objective::O4.value(&m, 20), o.o4));
        assert!(close(Objective::O5.value(&m, 20), o.o5));
        assert!(close(Objective::D.value(&m, 20), logdet(&m)));
    }
}
