//! nalgebra's iterative decompositions behind one guard. Its `svd()`,
//! `singular_values()`, `pseudo_inverse()` and `symmetric_eigen()` pass no
//! iteration limit, and on a NaN or an infinity they loop for ever (a URDF's
//! NaN joint origin hung the identifiability analysis): every call in wirecal
//! goes through here, which refuses non-finite input and caps the iterations,
//! so a decomposition either answers or says it could not (`None`).

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, DimDiff, DimMin, DimMinimum, DimSub, OMatrix, OVector, U1};
use nalgebra::{SVD, SymmetricEigen};

/// The most implicit-shift iterations one decomposition may take: far more
/// than a finite matrix of wirecal's sizes needs (a few per singular value),
/// few enough that giving up costs well under a second.
pub(crate) const MAX_ITERATIONS: usize = 100_000;

fn finite<R: Dim, C: Dim>(m: &OMatrix<f64, R, C>) -> bool
where
    DefaultAllocator: Allocator<R, C>,
{
    m.iter().all(|v| v.is_finite())
}

/// The SVD of `m` (singular values in descending order), or `None` for a
/// matrix with a non-finite entry or one that does not converge.
pub(crate) fn svd<R, C>(m: OMatrix<f64, R, C>, u: bool, v: bool) -> Option<SVD<f64, R, C>>
where
    R: DimMin<C>,
    C: Dim,
    DimMinimum<R, C>: DimSub<U1>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C>
        + Allocator<R>
        + Allocator<DimDiff<DimMinimum<R, C>, U1>>
        + Allocator<DimMinimum<R, C>, C>
        + Allocator<R, DimMinimum<R, C>>
        + Allocator<DimMinimum<R, C>>,
{
    if !finite(&m) {
        return None;
    }
    SVD::try_new(m, u, v, f64::EPSILON, MAX_ITERATIONS)
}

/// The singular values of `m`, descending; `None` as for [`svd`].
pub(crate) fn singular_values<R, C>(m: OMatrix<f64, R, C>) -> Option<OVector<f64, DimMinimum<R, C>>>
where
    R: DimMin<C>,
    C: Dim,
    DimMinimum<R, C>: DimSub<U1>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C>
        + Allocator<R>
        + Allocator<DimDiff<DimMinimum<R, C>, U1>>
        + Allocator<DimMinimum<R, C>, C>
        + Allocator<R, DimMinimum<R, C>>
        + Allocator<DimMinimum<R, C>>,
{
    svd(m, false, false).map(|s| s.singular_values)
}

/// The pseudo-inverse of `m`, singular values at or below `eps` taken as
/// zero; `None` as for [`svd`].
pub(crate) fn pseudo_inverse<R, C>(m: OMatrix<f64, R, C>, eps: f64) -> Option<OMatrix<f64, C, R>>
where
    R: DimMin<C>,
    C: Dim,
    DimMinimum<R, C>: DimSub<U1>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C, R>
        + Allocator<C>
        + Allocator<R>
        + Allocator<DimDiff<DimMinimum<R, C>, U1>>
        + Allocator<DimMinimum<R, C>, C>
        + Allocator<R, DimMinimum<R, C>>
        + Allocator<DimMinimum<R, C>>,
{
    svd(m, true, true)?.pseudo_inverse(eps).ok()
}

/// The eigen-decomposition of the symmetric `m` (its lower triangle read),
/// eigenvalues unsorted; `None` for a non-finite entry or no convergence.
pub(crate) fn symmetric_eigen<D>(m: OMatrix<f64, D, D>) -> Option<SymmetricEigen<f64, D>>
where
    D: DimSub<U1>,
    DefaultAllocator: Allocator<D, D> + Allocator<D> + Allocator<DimDiff<D, U1>>,
{
    if !finite(&m) {
        return None;
    }
    SymmetricEigen::try_new(m, f64::EPSILON, MAX_ITERATIONS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Matrix3};

    #[test]
    fn non_finite_input_is_refused_instead_of_looping() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut m = DMatrix::<f64>::identity(5, 4);
            m[(2, 1)] = bad;
            assert!(svd(m.clone(), true, true).is_none());
            assert!(singular_values(m.clone()).is_none());
            assert!(pseudo_inverse(m, 1e-12).is_none());
            let mut s = Matrix3::<f64>::identity();
            s[(1, 0)] = bad;
            assert!(symmetric_eigen(s).is_none());
            assert!(svd(s, true, true).is_none());
        }
    }

    #[test]
    fn finite_input_agrees_with_a_closed_form() {
        // diag(3, 2) rotated by 0.3 rad on each side: singular values 3 and 2.
        let r = |a: f64| nalgebra::Matrix2::new(a.cos(), -a.sin(), a.sin(), a.cos());
        let m = r(0.3) * nalgebra::Matrix2::new(3.0, 0.0, 0.0, 2.0) * r(-0.7);
        let sv = singular_values(m).unwrap();
        assert!(
            (sv[0] - 3.0).abs() < 1e-12 && (sv[1] - 2.0).abs() < 1e-12,
            "{sv}"
        );
        let inv = pseudo_inverse(m, 1e-12).unwrap();
        assert!((inv * m - nalgebra::Matrix2::identity()).abs().max() < 1e-12);
        let e = symmetric_eigen(nalgebra::Matrix2::new(2.0, 1.0, 1.0, 2.0)).unwrap();
        let mut ev = [e.eigenvalues[0], e.eigenvalues[1]];
        ev.sort_by(f64::total_cmp);
        assert!(
            (ev[0] - 1.0).abs() < 1e-12 && (ev[1] - 3.0).abs() < 1e-12,
            "{ev:?}"
        );
    }
}
