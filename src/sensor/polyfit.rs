//! Least-squares polynomials whose degree the data chooses.
//!
//! The fit is in a centred, scaled variable `x = (p − centre)/half_width`
//! (so the Vandermonde columns stay of order one) and is solved by Householder
//! QR, never by the normal equations (which square the condition number).
//!
//! The degree is chosen by backward elimination with nested F-tests: start at
//! the highest candidate degree and drop the top term while the test says the
//! data does not need it (`F = ΔRSS / (RSS_d / ν) ~ F(1, ν)` under the
//! hypothesis that the top coefficient is zero, `ν = n − d − 1`). Backward,
//! not forward: a cubic seen over a window centred on its inflection has a
//! quadratic term near zero, and a forward search would stop before reaching
//! the cubic. The test's level is the false-positive rate per dropped term.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A polynomial in `x = (p − centre)/half_width`: `Σ_k coefficients[k]·x^k`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Poly {
    /// Centre of the variable, in `p`'s unit.
    pub centre: f64,
    /// Half-width of the variable, in `p`'s unit (positive).
    pub half_width: f64,
    /// Coefficients, lowest power first, in the value's unit.
    pub coefficients: Vec<f64>,
}

impl Poly {
    /// Degree (the number of coefficients less one).
    pub fn degree(&self) -> usize {
        self.coefficients.len().saturating_sub(1)
    }

    /// The value at `p` (Horner).
    pub fn eval(&self, p: f64) -> f64 {
        let x = (p - self.centre) / self.half_width;
        self.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * x + c)
    }
}

/// A least-squares fit of one degree.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The polynomial.
    pub poly: Poly,
    /// Residual sum of squares.
    pub rss: f64,
}

/// The Vandermonde matrix of `x` up to `degree`.
fn vandermonde(x: &[f64], degree: usize) -> DMatrix<f64> {
    DMatrix::from_fn(x.len(), degree + 1, |i, k| x[i].powi(k as i32))
}

/// Least-squares polynomial of `degree` through `(p, y)` by Householder QR,
/// with `x` centred and scaled to `[-1, 1]` over the span of `p`.
pub fn fit(p: &[f64], y: &[f64], degree: usize) -> Result<Fit> {
    if p.len() != y.len() || p.len() <= degree {
        return Err(Error::unidentifiable(format!(
            "a degree-{degree} fit needs more than {degree} points with one value each; found {} positions and {} values",
            p.len(),
            y.len()
        )));
    }
    if p.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(Error::input("a fit's positions and values must be finite"));
    }
    let (lo, hi) = p
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let half_width = 0.5 * (hi - lo);
    if half_width <= 0.0 {
        return Err(Error::unidentifiable(
            "a fit needs at least two distinct positions; all were equal",
        ));
    }
    let centre = 0.5 * (hi + lo);
    let x: Vec<f64> = p.iter().map(|v| (v - centre) / half_width).collect();
    let a = vandermonde(&x, degree);
    let b = DVector::from_column_slice(y);
    let qr = a.clone().qr();
    let qtb = qr.q().transpose() * &b;
    let r = qr.r();
    let coef = r
        .solve_upper_triangular(&qtb.rows(0, degree + 1).into_owned())
        .ok_or_else(|| {
            Error::unidentifiable(format!(
                "the degree-{degree} fit is rank deficient: expected at least {} distinct positions",
                degree + 1
            ))
        })?;
    let resid = &b - &a * &coef;
    Ok(Fit {
        poly: Poly {
            centre,
            half_width,
            coefficients: coef.iter().copied().collect(),
        },
        rss: resid.norm_squared(),
    })
}

/// The regularised incomplete beta function `I_x(a, b)` (Lentz's continued fraction).
pub fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = a * x.ln() + b * (1.0 - x).ln() - ln_beta(a, b);
    // The fraction converges fast for x < (a+1)/(a+b+2); use the symmetry otherwise.
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(1.0 - x, b, a);
    }
    let tiny = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = f64::from(m);
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        for num in [
            even,
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + num * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + num / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    ln_front.exp() * h / a
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos (g = 7, n = 9), good to ~1e-15 for x > 0.5.
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let s = G[1..]
        .iter()
        .enumerate()
        .fold(G[0], |acc, (i, g)| acc + g / (x + i as f64 + 1.0));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
}

/// Upper tail `P(F > f)` of the F distribution with `(d1, d2)` degrees of freedom.
pub fn f_survival(f: f64, d1: f64, d2: f64) -> f64 {
    if f <= 0.0 {
        return 1.0;
    }
    incomplete_beta(d2 / (d2 + d1 * f), 0.5 * d2, 0.5 * d1)
}

/// One step of the degree search: the test of degree `degree` against `degree − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DegreeTest {
    /// The larger degree.
    pub degree: usize,
    /// Its residual sum of squares.
    pub rss: f64,
    /// F statistic for its top coefficient.
    pub f: f64,
    /// `P(F > f)` if the top coefficient were zero.
    pub p_value: f64,
}

/// The chosen fit and the tests that chose it.
#[derive(Debug, Clone)]
pub struct Selection {
    /// The fit of the chosen degree.
    pub fit: Fit,
    /// Every nested test, highest degree first, down to the one that kept its term.
    pub tests: Vec<DegreeTest>,
}

/// Chooses the degree in `0..=max_degree` by backward elimination with
/// nested F-tests at level `alpha` (see the module doc), and fits it.
pub fn select(p: &[f64], y: &[f64], max_degree: usize, alpha: f64) -> Result<Selection> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::input(format!(
            "expected a test level in (0, 1), found {alpha}"
        )));
    }
    if p.len() < max_degree + 2 {
        return Err(Error::unidentifiable(format!(
            "choosing a degree up to {max_degree} needs at least {} points, found {}",
            max_degree + 2,
            p.len()
        )));
    }
    let n = p.len() as f64;
    let mut tests = Vec::new();
    let mut upper = fit(p, y, max_degree)?;
    for d in (1..=max_degree).rev() {
        let lower = fit(p, y, d - 1)?;
        let dof = n - d as f64 - 1.0;
        // An exact fit leaves nothing to test against: keep the term if it removed anything.
        let f = if upper.rss > 0.0 {
            (lower.rss - upper.rss).max(0.0) / (upper.rss / dof)
        } else if lower.rss > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        let p_value = if f.is_infinite() {
            0.0
        } else {
            f_survival(f, 1.0, dof)
        };
        tests.push(DegreeTest {
            degree: d,
            rss: upper.rss,
            f,
            p_value,
        });
        if p_value < alpha {
            return Ok(Selection { fit: upper, tests });
        }
        upper = lower;
    }
    Ok(Selection { fit: upper, tests })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, Normal};

    fn grid() -> Vec<f64> {
        // 14 positions, four passes: the characterisation protocol's layout.
        (0..4)
            .flat_map(|_| (0..14).map(|i| 0.7 + 0.05 * f64::from(i)))
            .collect()
    }

    #[test]
    fn exact_polynomials_are_recovered() {
        // Closed form: data on a cubic, in the raw variable, gives back its
        // coefficients once re-expanded from the centred variable.
        let p = grid();
        let c = [0.3e-3, -2e-3, 4e-3, 1.5e-3];
        let y: Vec<f64> = p
            .iter()
            .map(|v| c[0] + c[1] * v + c[2] * v * v + c[3] * v * v * v)
            .collect();
        let f = fit(&p, &y, 3).unwrap();
        assert!(f.rss < 1e-28, "{}", f.rss);
        for &v in &[0.7, 0.9, 1.11, 1.35] {
            let want = c[0] + c[1] * v + c[2] * v * v + c[3] * v * v * v;
            assert!((f.poly.eval(v) - want).abs() < 1e-15);
        }
        // A straight line through two points.
        let l = fit(&[1.0, 3.0], &[2.0, 6.0], 1).unwrap();
        assert!((l.poly.coefficients[0] - 4.0).abs() < 1e-14);
        assert!((l.poly.coefficients[1] - 2.0).abs() < 1e-14);
    }

    #[test]
    fn qr_agrees_with_an_svd_solution_on_noisy_data() {
        let p = grid();
        let mut rng = StdRng::seed_from_u64(3);
        let n = Normal::new(0.0, 1e-4).unwrap();
        let y: Vec<f64> = p
            .iter()
            .map(|v| 1e-3 * v * v + n.sample(&mut rng))
            .collect();
        for degree in 0..=5 {
            let f = fit(&p, &y, degree).unwrap();
            let x: Vec<f64> = p
                .iter()
                .map(|v| (v - f.poly.centre) / f.poly.half_width)
                .collect();
            let a = vandermonde(&x, degree);
            let svd = a.clone().svd(true, true);
            let b = DVector::from_column_slice(&y);
            let c = svd.solve(&b, 1e-14).unwrap();
            for k in 0..=degree {
                assert!(
                    (c[k] - f.poly.coefficients[k]).abs() < 1e-12,
                    "degree {degree}, k {k}"
                );
            }
            assert!(((&b - &a * &c).norm_squared() - f.rss).abs() < 1e-18);
        }
    }

    #[test]
    fn f_tail_matches_tabulated_quantiles() {
        // F(1, ν) = t(ν)²: the 1 % and 5 % points from standard tables.
        assert!((f_survival(7.171, 1.0, 50.0) - 0.01).abs() < 2e-4);
        assert!((f_survival(4.965, 1.0, 10.0) - 0.05).abs() < 2e-4);
        assert!((f_survival(3.326, 5.0, 10.0) - 0.05).abs() < 2e-4);
        // F(1, ∞) is χ²(1): P(F > 1.96²) → 0.05.
        assert!((f_survival(1.959_964_f64.powi(2), 1.0, 1e7) - 0.05).abs() < 1e-5);
        // I_x(1, 1) = x.
        assert!((incomplete_beta(0.3, 1.0, 1.0) - 0.3).abs() < 1e-14);
    }

    #[test]
    fn the_degree_search_finds_the_degree_of_synthetic_data() {
        let p = grid();
        let n = Normal::new(0.0, 1e-4).unwrap();
        // Polynomials of known degree in x ∈ [−1, 1]: top terms well above the noise.
        let shapes: [(usize, &[f64]); 4] = [
            (0, &[2e-4]),
            (1, &[1e-4, 1e-3]),
            (2, &[1e-4, 3e-4, -1e-3]),
            (3, &[0.0, 1e-4, 2e-4, 6e-4]),
        ];
        let mut misses = 0;
        for (degree, c) in shapes {
            for seed in 0..20 {
                let mut rng = StdRng::seed_from_u64(seed);
                let y: Vec<f64> = p
                    .iter()
                    .map(|v| {
                        let x = (v - 1.025) / 0.325;
                        c.iter().rev().fold(0.0, |a, k| a * x + k) + n.sample(&mut rng)
                    })
                    .collect();
                let s = select(&p, &y, 5, 0.01).unwrap();
                if s.fit.poly.degree() != degree {
                    misses += 1;
                }
            }
        }
        // Three tests at 1 % per fit: a few false keeps in 80 fits at most.
        assert!(misses <= 4, "{misses} of 80 fits chose the wrong degree");
    }
}
