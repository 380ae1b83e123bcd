//! How each pose's readings are weighted: a whitening matrix per pose, so that
//! the estimators fit `W_k·(z_k − h_k(x))`, residuals of one σ each.
//!
//! - A reading that was not taken (NaN: a reflector the tracker did not see)
//!   gets a zero row and column: it adds nothing, and the rest of its pose counts.
//! - A tracker's points are weighted along and across its beam
//!   ([`crate::model::tracker::TrackerHardware`]: its distance meter is about
//!   three times better than its angle encoders at 2 m): `W = σ_ref·Σ^{-1/2}`,
//!   `Σ = σ_along²·uuᵀ + σ_across²·(I − uuᵀ)` with `u` the beam's direction to
//!   the measured point, so the whitened residuals are in metres at the
//!   model's reading σ ([`Model::reading_sigma`]), which the EKF's `R` keeps.
//! - A wire rig's readings, every one taken, are not weighted at all: the
//!   estimators then run on the readings as they are, to the bit.

use crate::identify::Measurements;
use crate::model::Model;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Per-pose whitening of a pose set's readings.
#[derive(Debug, Clone)]
pub(crate) struct Weights {
    /// Readings per pose.
    n: usize,
    /// `W_k`, n × n, column-major, pose after pose.
    w: Vec<f64>,
    /// Readings taken (finite).
    seen: usize,
}

impl Weights {
    /// The weights of `data`, or `None` when every reading is taken and the
    /// rig weights none (a wire rig): the identity.
    pub(crate) fn of<Q>(model: &Model, data: &Measurements<Q>) -> Option<Weights> {
        let n = model.n_readings();
        let seen = data.readings.iter().filter(|r| r.is_finite()).count();
        let tracker = model.rig.tracker.as_ref();
        if tracker.is_none() && seen == data.readings.len() {
            return None;
        }
        let sigma_ref = model.reading_sigma();
        let mut w = vec![0.0; data.poses.len() * n * n];
        for (k, z) in data.readings.chunks(n).enumerate() {
            let wk = &mut w[k * n * n..(k + 1) * n * n];
            match tracker {
                Some(t) => {
                    for (b, p) in z.chunks(3).enumerate() {
                        if !p.iter().all(|v| v.is_finite()) {
                            continue;
                        }
                        let y = Vector3::new(p[0], p[1], p[2]);
                        let d = y.norm();
                        let (a, c) = (t.hardware.sigma_along(d), t.hardware.sigma_across(d));
                        let block = if d > 0.0 && a > 0.0 && c > 0.0 {
                            let u = y / d;
                            let uu = u * u.transpose();
                            (uu / a + (Matrix3::identity() - uu) / c) * sigma_ref
                        } else {
                            Matrix3::identity()
                        };
                        for i in 0..3 {
                            for j in 0..3 {
                                wk[(3 * b + j) * n + 3 * b + i] = block[(i, j)];
                            }
                        }
                    }
                }
                None => {
                    for (i, r) in z.iter().enumerate() {
                        if r.is_finite() {
                            wk[i * n + i] = 1.0;
                        }
                    }
                }
            }
        }
        Some(Weights { n, w, seen })
    }

    /// Readings taken.
    pub(crate) fn seen(&self) -> usize {
        self.seen
    }

    fn matrix(&self, k: usize) -> nalgebra::DMatrixView<'_, f64> {
        let nn = self.n * self.n;
        nalgebra::DMatrixView::from_slice(&self.w[k * nn..(k + 1) * nn], self.n, self.n)
    }

    /// `v ← W_k·v` for pose `k`'s readings (an unseen reading, NaN, as 0).
    pub(crate) fn whiten(&self, k: usize, v: &mut [f64]) {
        let x = nalgebra::DVector::from_iterator(
            self.n,
            v.iter().map(|r| if r.is_finite() { *r } else { 0.0 }),
        );
        let y = self.matrix(k) * x;
        v.copy_from_slice(y.as_slice());
    }

    /// `rows ← W_k·rows` for pose `k`'s Jacobian rows (n × params).
    pub(crate) fn whiten_rows(&self, k: usize, rows: &mut DMatrix<f64>) {
        *rows = self.matrix(k) * &*rows;
    }

    /// All of `readings` (pose-major) whitened.
    pub(crate) fn whiten_all(&self, readings: &[f64]) -> Vec<f64> {
        let mut out = readings.to_vec();
        for (k, chunk) in out.chunks_mut(self.n).enumerate() {
            self.whiten(k, chunk);
        }
        out
    }
}
