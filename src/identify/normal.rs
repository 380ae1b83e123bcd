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

use crate::kinematics::reading_rows;
use crate::model::Model;
use crate::model::poses::Pose;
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
    /// The readings of `model` at `x` over `poses`, and their Jacobian's `subset` columns.
    pub(crate) fn at(model: &Model, x: &DVector<f64>, poses: &[Pose], subset: &[usize]) -> Stacked {
        let (n, p) = (model.n_readings(), subset.len());
        // Each run padded with zeros to a multiple of the dot product's
        // eight-way unrolling: no scalar tail.
        let count = poses.len().div_ceil(8) * 8;
        let mut r = DVector::zeros(poses.len() * n);
        let mut cols = vec![0.0; count * n * p];
        let mut nonzero = vec![false; n * p];
        // One pose's rows, reused: it stays in cache, where the full
        // Jacobian's column-major rows are a page apart. Zeroed once, as
        // `reading_rows` writes the same entries at every pose.
        let mut rows = DMatrix::zeros(n, model.n_params());
        for (k, q) in poses.iter().enumerate() {
            reading_rows(
                model,
                x,
                q,
                &mut r.as_mut_slice()[k * n..(k + 1) * n],
                &mut rows,
                0,
            );
            let rows = rows.as_slice();
            for (c, &i) in subset.iter().enumerate() {
                for (s, &v) in rows[i * n..(i + 1) * n].iter().enumerate() {
                    cols[(s * p + c) * count + k] = v;
                    nonzero[s * p + c] |= v != 0.0;
                }
            }
        }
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
