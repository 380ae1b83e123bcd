//! Compensation tables: each sensor's error curve from the characterisation
//! bench, and its application to a rig's readings. This is the identifier's
//! side: it knows the nominal model and the readings, nothing of the simulator.
//!
//! The error curve `e(p) = m_ref − m_sensor` is a function of the absolute
//! payout `p` (nozzle to wire end). A rig reading is relative to zeroing at the
//! home pose, `r = D(p) − D(p_home) + z` with `D(p) = p − e(p) + const` the
//! drum's reading, so `p − p_home + z = r + e(p) − e(p_home)`: the corrected
//! reading is `r + e(p) − e(p_home)`. Neither payout is known exactly. The
//! nominal home length `l0` stands for `p_home`, and `p` is solved for as
//! `p = l0 + r + e(p) − e(l0)` by fixed-point iteration (the raw `l0 + r` is off
//! by the error itself, millimetres, and `e′` reaches a few percent). A
//! wrong home length `l0 + δ` moves every correction by about
//! `(e′(p) − e′(l0))·δ`; its constant part goes into the identified `dl`.
//!
//! File format (`docs/compensation.md`):
//!
//! ```toml
//! format = "wirecal.compensation/1"
//! [sensor.S1]
//! degree = 3
//! centre_m = 1.05           # e(p) = Σ c_k·x^k with x = (p − centre_m)/half_width_m
//! half_width_m = 0.325
//! coefficients_m = [1.2e-4, -3.1e-4, 2.0e-5, 1.9e-4]
//! range_m = [0.725, 1.375]  # the payouts the bench covered
//! ```

use crate::error::{Error, Result};
use crate::model::Model;
use crate::sensor::polyfit::Poly;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The format tag of a compensation file.
pub(crate) const FORMAT: &str = "wirecal.compensation/1";

/// One sensor's error curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// Polynomial degree (the number of coefficients less one).
    pub degree: usize,
    /// Centre of the polynomial's variable, m of payout.
    pub centre_m: f64,
    /// Half-width of the polynomial's variable, m.
    pub half_width_m: f64,
    /// `e(p) = Σ c_k·x^k`, `x = (p − centre_m)/half_width_m`, lowest power first, m.
    pub coefficients_m: Vec<f64>,
    /// Payouts the characterisation covered `[lo, hi]`, m; outside it the
    /// polynomial is extrapolated.
    pub range_m: [f64; 2],
    /// Residual RMS of the fit, m (for information).
    #[serde(default)]
    pub residual_rms_m: Option<f64>,
    /// Mean hysteresis (up minus down), m (for information; not compensated).
    #[serde(default)]
    pub hysteresis_m: Option<f64>,
}

impl Curve {
    /// The curve from a fitted polynomial over `range`.
    pub(crate) fn from_poly(poly: &Poly, range: [f64; 2]) -> Curve {
        Curve {
            degree: poly.degree(),
            centre_m: poly.centre,
            half_width_m: poly.half_width,
            coefficients_m: poly.coefficients.clone(),
            range_m: range,
            residual_rms_m: None,
            hysteresis_m: None,
        }
    }

    /// The error `e(p)` at payout `p`, m.
    pub(crate) fn error(&self, p: f64) -> f64 {
        Poly {
            centre: self.centre_m,
            half_width: self.half_width_m,
            coefficients: self.coefficients_m.clone(),
        }
        .eval(p)
    }
}

/// A compensation table, keyed by sensor name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Compensation {
    /// Always `wirecal.compensation/1`.
    pub format: String,
    /// Free text: where the curves came from.
    #[serde(default)]
    pub source: String,
    /// Curves by sensor name.
    pub sensor: BTreeMap<String, Curve>,
}

impl Compensation {
    /// An empty table.
    pub(crate) fn new(source: impl Into<String>) -> Compensation {
        Compensation {
            format: FORMAT.into(),
            source: source.into(),
            sensor: BTreeMap::new(),
        }
    }

    /// Parses and checks a table; `path` names the file in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Compensation> {
        let c: Compensation = crate::model::assets::parse_toml(path, text)?;
        if c.format != FORMAT {
            return Err(Error::at(
                path,
                "format",
                format!("expected \"{FORMAT}\", found \"{}\"", c.format),
            ));
        }
        for (name, s) in &c.sensor {
            let at = |field: &str, msg: String| {
                Err(Error::at(path, format!("sensor.{name}.{field}"), msg))
            };
            if s.coefficients_m.len() != s.degree + 1 {
                return at(
                    "coefficients_m",
                    format!(
                        "expected {} coefficients for degree {}, found {}",
                        s.degree + 1,
                        s.degree,
                        s.coefficients_m.len()
                    ),
                );
            }
            crate::model::assets::finite(
                path,
                &format!("sensor.{name}.coefficients_m"),
                &s.coefficients_m,
            )?;
            if !(s.half_width_m.is_finite() && s.half_width_m > 0.0) {
                return at(
                    "half_width_m",
                    format!("expected a positive width, found {}", s.half_width_m),
                );
            }
            if !s.centre_m.is_finite() {
                return at(
                    "centre_m",
                    format!("expected a finite payout, found {}", s.centre_m),
                );
            }
            crate::model::assets::interval(
                path,
                &format!("sensor.{name}.range_m"),
                s.range_m[0],
                s.range_m[1],
            )?;
        }
        Ok(c)
    }

    /// Reads a table from a file.
    pub fn load(path: &Path) -> Result<Compensation> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Compensation::parse(path, &text)
    }

    /// The table as TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::output("compensation TOML encoding failed", e))
    }

    /// Writes the table to a file.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = format!(
            "# wirecal compensation table (docs/compensation.md): e(p) = m_ref − m_sensor,\n# a polynomial in x = (p − centre_m)/half_width_m, p the payout in m.\n{}",
            self.to_toml()?
        );
        std::fs::write(path, text).map_err(|e| Error::io(path, e))
    }

    /// Checks that every curve names a sensor of `model`'s rig.
    pub(crate) fn check(&self, model: &Model) -> Result<()> {
        for name in self.sensor.keys() {
            if !model.rig.sensors.iter().any(|s| &s.name == name) {
                let names: Vec<&str> = model.rig.sensors.iter().map(|s| s.name.as_str()).collect();
                return Err(Error::input(format!(
                    "compensation for sensor `{name}`: rig `{}` has no such sensor (it has {})",
                    model.rig.name,
                    names.join(", ")
                )));
            }
        }
        Ok(())
    }
}

/// Iterations of the payout's fixed point in [`apply`].
const FIXED_POINT_STEPS: usize = 6;

/// What [`apply`] did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Applied {
    /// Sensors corrected, by name.
    pub sensors: Vec<String>,
    /// Readings whose payout fell outside their curve's range (extrapolated), per sensor name.
    pub out_of_range: BTreeMap<String, usize>,
}

impl Applied {
    /// One warning naming every sensor with extrapolated readings and how many.
    pub fn warnings(&self) -> Vec<String> {
        // One line for all sensors: the same advice five times hides the count.
        let counts: Vec<String> = self
            .out_of_range
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(s, n)| format!("{s} {n}"))
            .collect();
        if counts.is_empty() {
            return Vec::new();
        }
        vec![format!(
            "compensation: readings outside the characterised range, where the curve was extrapolated: {}",
            counts.join(", ")
        )]
    }
}

/// Corrects pose-major `readings` (one per sensor of `model`, pose after
/// pose) in place: `r' = r + e(l0 + r') − e(l0)` for every sensor with a
/// curve (see the module doc); sensors without one are left as they are.
pub fn apply(model: &Model, comp: &Compensation, readings: &mut [f64]) -> Result<Applied> {
    comp.check(model)?;
    let n = model.n_sensors();
    if !readings.len().is_multiple_of(n) {
        return Err(Error::input(format!(
            "compensation: {} readings do not split into poses of {n} sensors",
            readings.len()
        )));
    }
    let mut applied = Applied::default();
    for (i, s) in model.rig.sensors.iter().enumerate() {
        let Some(curve) = comp.sensor.get(&s.name) else {
            continue;
        };
        let l0 = model.l0[i];
        let at_home = curve.error(l0);
        let mut outside = 0;
        for r in readings.iter_mut().skip(i).step_by(n) {
            let mut corrected = *r;
            // Contraction with factor |e′| ≪ 1: a few steps reach rounding.
            for _ in 0..FIXED_POINT_STEPS {
                corrected = *r + curve.error(l0 + corrected) - at_home;
            }
            let p = l0 + corrected;
            if p < curve.range_m[0] || p > curve.range_m[1] {
                outside += 1;
            }
            *r = corrected;
        }
        applied.sensors.push(s.name.clone());
        applied.out_of_range.insert(s.name.clone(), outside);
    }
    Ok(applied)
}
