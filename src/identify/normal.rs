//! The readings over a pose set and the normal equations `JᵀJ`, `Jᵀe` of a
//! subset of their Jacobian's columns, formed by the readings' sparsity.
//!
//! A sensor's own parameters (its ground point, zero setting, gain, the
//! gripper point its wire ends at) move its readings alone: their columns are
//! zero on every other sensor's rows. Split by reading slot (the `n` readings
//! of a pose), each entry of `JᵀJ` is a sum over the slots where both columns
//! are non-zero, so the products of one sensor's parameters with another's
//! (exactly zero) are never formed, nor the zero parts of a sensor column's
//! products with the robot's. On the shipped six-sensor rigs that is about a
//! third of the flops of the dense product; the sums are the dense ones less
//! their exact-zero terms. The Jacobian is kept for the subset only, slot by
//! slot, never as the full `poses·n × params` matrix.

use crate::identify::weights::Weights;
use crate::kinematics::reading_rows;
use crate::model::Model;
use nalgebra::{DMatrix, DVector, DVectorView};

/// Readings at a pose set and the subset's columns of their Jacobian.
pub(crate) struct Stacked {
    /// Readings per pose.
    n: usize,
    /// Poses, padded (see [`Stacked::at`]).
    poses: usize,
    /// Subset columns.
    p: usize,
    /// `cols[(s·p + c)·poses + k]`: column `c` at pose `k`'s reading `s`, so
    /// each slot's part of a column is one contiguous run for the dot products.
    cols: Vec<f64>,
    /// Whether column `c` has a non-zero on slot `s`: `nonzero[s·p + c]`.
    nonzero: Vec<bool>,
    /// The readings, pose-major (`stacked_jacobian`'s order).
    pub r: DVector<f64>,
}

impl Stacked {
    /// The readings of `model` at `x` over `poses`, and their Jacobian's
    /// `subset` columns, each pose's whitened by `weights` when given.
    pub(crate) fn at(
        model: &Model,
        x: &DVector<f64>,
        poses: &[impl AsRef<[f64]>],
        subset: &[usize],
        weights: Option<&Weights>,
    ) -> Stacked {
        let (n, p) = (model.n_readings(), subset.len());
        // Each run padded with zeros to a multiple of the dot product's
        // eight-way unrolling: no scalar tail.
        let count = poses.len().div_ceil(8) * 8;
        let mut r = DVector::zeros(poses.len() * n);
        let mut cols = vec![0.0; count * n * p];
        // One pose's rows, reused: it stays in cache, where the full
        // Jacobian's column-major rows are a page apart. Zeroed once, as
        // `reading_rows` writes the same entries at every pose.
        let mut rows = DMatrix::zeros(n, model.n_params());
        for (k, q) in poses.iter().enumerate() {
            let rk = &mut r.as_mut_slice()[k * n..(k + 1) * n];
            reading_rows(model, x, q.as_ref(), rk, &mut rows, 0);
            if let Some(w) = weights {
                w.whiten(k, rk);
                w.whiten_rows(k, &mut rows);
            }
            let rows = rows.as_slice();
            for (c, &i) in subset.iter().enumerate() {
                for (s, &v) in rows[i * n..(i + 1) * n].iter().enumerate() {
                    cols[(s * p + c) * count + k] = v;
                }
            }
        }
        // A scan of each run, which stops at its first non-zero (most runs' first entry).
        let nonzero = cols
            .chunks_exact(count)
            .map(|run| run.iter().any(|&v| v != 0.0))
            .collect();
        Stacked {
            n,
            poses: count,
            p,
            cols,
            nonzero,
            r,
        }
    }

    /// Column `c`'s readings of slot `s`, one per pose.
    fn column(&self, s: usize, c: usize) -> DVectorView<'_, f64> {
        DVectorView::from_slice(
            &self.cols[(s * self.p + c) * self.poses..][..self.poses],
            self.poses,
        )
    }

    /// `JᵀJ` and `Jᵀe` for residuals `e` (pose-major), in subset order.
    pub(crate) fn equations(&self, e: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
        let (n, p, poses) = (self.n, self.p, self.poses);
        let mut a = DMatrix::zeros(p, p);
        let mut g = DVector::zeros(p);
        let mut on = Vec::with_capacity(p);
        let mut e_slot = vec![0.0; poses];
        for s in 0..n {
            for (k, v) in e_slot.iter_mut().take(e.len() / n).enumerate() {
                *v = e[k * n + s];
            }
            let e_s = DVectorView::from_slice(&e_slot, poses);
            on.clear();
            on.extend((0..p).filter(|&c| self.nonzero[s * p + c]));
            for (x, &ca) in on.iter().enumerate() {
                let va = self.column(s, ca);
                g[ca] += va.dot(&e_s);
                for &cb in &on[..=x] {
                    a[(ca, cb)] += va.dot(&self.column(s, cb));
                }
            }
        }
        a.fill_upper_triangle_with_lower_triangle();
        (a, g)
    }
}

#[cfg(test)]
mod tests {
    use super::Stacked;
    use crate::kinematics::stacked_jacobian;
    use crate::model::Model;
    use crate::model::poses;
    use crate::model::rig::Rig;
    use crate::model::robot::Robot;
    use nalgebra::DVector;

    /// The sparse sums against the dense products of the full stacked
    /// Jacobian's subset columns, on every kind of rig and column.
    #[test]
    fn the_sparse_normal_equations_are_the_dense_ones() {
        for rig in ["isotropic", "isotropic-shared", "portal", "tracker"] {
            let model = Model::new(Robot::load("doghi").unwrap(), Rig::load(rig).unwrap())
                .with_sensor_gain()
                .with_joint_compliance();
            let np = model.n_params();
            // Off nominal, so no column is zero by symmetry.
            let x =
                model.nominal_params() + DVector::from_fn(np, |i, _| 1e-3 * (i as f64 * 0.7).sin());
            let set = poses::uniform(&model.rig.workspace, 13, 3);
            // Every third parameter left out, the rest in a shuffled order.
            let mut subset: Vec<usize> = (0..np).filter(|i| i % 3 != 1).collect();
            subset.reverse();
            subset.swap(0, 5);
            let (r, jac) = stacked_jacobian(&model, &x, &set);
            let e = DVector::from_fn(r.len(), |i, _| (i as f64 * 1.3).cos());
            let stacked = Stacked::at(&model, &x, &set, &subset, None);
            assert_eq!(stacked.r, r, "{rig}: readings");
            let (a, g) = stacked.equations(&e);
            let j = jac.select_columns(&subset);
            let (a_ref, g_ref) = (j.transpose() * &j, j.transpose() * &e);
            let da = (&a - &a_ref).amax() / a_ref.amax();
            let dg = (&g - &g_ref).amax() / g_ref.amax();
            assert!(
                da <= 1e-14 && dg <= 1e-14,
                "{rig}: JᵀJ {da:e}, Jᵀe {dg:e} apart"
            );
        }
    }
}
