//! The sensors' characterisation (paper §III.B): each true sensor on the
//! linear slide (the bench's slide), 650 mm of stroke in 50 mm steps,
//! four passes alternating up and down; the errors `e_i = m_ref − m_sensor`,
//! a polynomial whose degree the data chooses ([`crate::sensor::polyfit`]), the
//! hysteresis, and the compensation table ([`crate::sensor::compensation`]).
//!
//! Both measurements are relative to the first reading: the sensor is zeroed
//! there (its counter preset to zero) and the reference is taken as the
//! encoder counts since that reading times the encoder's resolution. Every
//! pass approaches its first position from beyond it (an overrun), so each
//! reading of a pass is taken moving the pass's way. The payout of a reading
//! is the slide's start distance (nozzle to carriage at the first position,
//! known from the set-up) plus its reference measurement.

use crate::bench::reel::Reel;
use crate::bench::slide::{Slide, SlideConfig};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::sensor::compensation::{Compensation, Curve};
use crate::sensor::polyfit::{self, DegreeTest, Poly};
use crate::truth::Truth;
use serde::Serialize;

/// The test's protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// Measured stroke, m (the paper's 650 mm).
    pub stroke: f64,
    /// Step between positions, m (50 mm).
    pub step: f64,
    /// Passes, alternating up and down, the first up (4).
    pub passes: usize,
    /// Travel beyond the end positions before a pass starts, m.
    pub overrun: f64,
    /// Highest polynomial degree considered.
    pub max_degree: usize,
    /// Level of the nested F-tests that choose the degree.
    pub alpha: f64,
    /// The slide.
    pub slide: SlideConfig,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            stroke: 0.65,
            step: 0.05,
            passes: 4,
            overrun: 0.005,
            max_degree: 5,
            alpha: 0.01,
            slide: SlideConfig::default(),
        }
    }
}

/// One reading of the test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlideReading {
    /// Pass index (0-based).
    pub pass: usize,
    /// Whether the pass moves up (payout increasing).
    pub up: bool,
    /// Index of the position along the stroke (0 at the start).
    pub position: usize,
    /// Reference (optical encoder) since the first reading, m.
    pub m_ref_m: f64,
    /// Sensor reading since its zeroing, m.
    pub m_sensor_m: f64,
    /// `e = m_ref − m_sensor`, m.
    pub error_m: f64,
    /// Payout: start distance plus `m_ref`, m.
    pub payout_m: f64,
}

/// One sensor's characterisation.
#[derive(Debug, Clone, Serialize)]
pub struct SensorResult {
    /// Sensor name.
    pub sensor: String,
    /// Nozzle-to-carriage distance at the first position, m.
    pub start_m: f64,
    /// Every reading, pass after pass.
    pub points: Vec<SlideReading>,
    /// The chosen degree.
    pub degree: usize,
    /// The fitted error curve.
    pub fit: Poly,
    /// The nested F-tests, highest degree first.
    pub tests: Vec<DegreeTest>,
    /// RMS of the fit's residuals, m.
    pub residual_rms_m: f64,
    /// Per position: mean error of the up passes minus mean of the down passes, m.
    pub hysteresis_m: Vec<f64>,
    /// Mean of `hysteresis_m` over positions, m.
    pub hysteresis_mean_m: f64,
    /// Largest `|hysteresis_m|`, m.
    pub hysteresis_worst_m: f64,
    /// Payouts covered `[lo, hi]`, m.
    pub range_m: [f64; 2],
}

fn positions(p: &Protocol) -> Result<usize> {
    let n = p.stroke / p.step;
    if !(p.step > 0.0 && n.is_finite() && (n - n.round()).abs() < 1e-9 && n >= 1.0) {
        return Err(Error::input(format!(
            "characterisation: the stroke {} m must be a whole number of steps of {} m",
            p.stroke, p.step
        )));
    }
    if p.passes < 2 {
        return Err(Error::input(
            "characterisation: expected at least two passes (one up, one down)",
        ));
    }
    Ok(n.round() as usize + 1)
}

/// Characterises sensor `index` of `model`'s rig with its true hardware from
/// `truth`. The stroke is centred on the sensor's nominal home length (the
/// payouts a rig works around), within the sensor's range.
pub fn sensor(
    model: &Model,
    truth: &Truth,
    index: usize,
    protocol: &Protocol,
    seed: u64,
) -> Result<SensorResult> {
    let s = model.rig.sensors.get(index).ok_or_else(|| {
        Error::input(format!(
            "characterisation: rig `{}` has no sensor {}",
            model.rig.name,
            index + 1
        ))
    })?;
    let n = positions(protocol)?;
    let hw = &model.rig.hardware;
    let (lo, hi) = (s.range.0 + protocol.overrun, s.range.1 - protocol.overrun);
    if hi - lo < protocol.stroke {
        return Err(Error::input(format!(
            "characterisation: sensor {}'s range {:?} m is shorter than the stroke {} m",
            s.name, s.range, protocol.stroke
        )));
    }
    let start = (model.l0[index] - 0.5 * protocol.stroke).clamp(lo, hi - protocol.stroke);
    let mut reel = Reel::new(
        hw,
        s,
        index,
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::x(),
        truth,
        false,
    );
    // The counter is reset at the first reading, not preset as at the rig's home.
    reel.zero_error = 0.0;
    let mut slide = Slide::new(reel, start, hw.repeatability, &protocol.slide, seed)?;
    let res = protocol.slide.encoder_resolution;
    let mut points = Vec::with_capacity(n * protocol.passes);
    let mut first: Option<i64> = None;
    for pass in 0..protocol.passes {
        let up = pass % 2 == 0;
        let order: Vec<usize> = if up {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        let x_of = |k: usize| protocol.step * k as f64;
        let before = if up {
            -protocol.overrun
        } else {
            protocol.stroke + protocol.overrun
        };
        slide.visit(before, false)?;
        for k in order {
            let r = slide.visit(x_of(k), first.is_none())?;
            let c0 = *first.get_or_insert(r.reference_counts);
            let m_ref = (r.reference_counts - c0) as f64 * res;
            let m_sensor = r.sensor.ok_or_else(|| {
                Error::usage("characterisation: the sensor was read before zeroing")
            })?;
            points.push(SlideReading {
                pass,
                up,
                position: k,
                m_ref_m: m_ref,
                m_sensor_m: m_sensor,
                error_m: m_ref - m_sensor,
                payout_m: start + m_ref,
            });
        }
    }
    let p: Vec<f64> = points.iter().map(|x| x.payout_m).collect();
    let e: Vec<f64> = points.iter().map(|x| x.error_m).collect();
    let sel = polyfit::select(&p, &e, protocol.max_degree, protocol.alpha)?;
    let residual_rms = (sel.fit.rss / p.len() as f64).sqrt();
    let mean_of = |k: usize, up: bool| {
        let v: Vec<f64> = points
            .iter()
            .filter(|x| x.position == k && x.up == up)
            .map(|x| x.error_m)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let hysteresis: Vec<f64> = (0..n)
        .map(|k| mean_of(k, true) - mean_of(k, false))
        .collect();
    let range = p
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], &v| {
            [a.min(v), b.max(v)]
        });
    Ok(SensorResult {
        sensor: s.name.clone(),
        start_m: start,
        degree: sel.fit.poly.degree(),
        fit: sel.fit.poly,
        tests: sel.tests,
        residual_rms_m: residual_rms,
        hysteresis_mean_m: hysteresis.iter().sum::<f64>() / n as f64,
        hysteresis_worst_m: hysteresis.iter().fold(0.0, |a: f64, h| a.max(h.abs())),
        hysteresis_m: hysteresis,
        range_m: range,
        points,
    })
}

/// Characterises every sensor of the rig (or only the one named `only`).
/// Each sensor's noise stream derives from `seed` and its index.
pub fn all(
    model: &Model,
    truth: &Truth,
    protocol: &Protocol,
    seed: u64,
    only: Option<&str>,
) -> Result<Vec<SensorResult>> {
    let picked: Vec<usize> = match only {
        Some(name) => {
            let i = model
                .rig
                .sensors
                .iter()
                .position(|s| s.name == name)
                .ok_or_else(|| {
                    let names: Vec<&str> =
                        model.rig.sensors.iter().map(|s| s.name.as_str()).collect();
                    Error::input(format!(
                        "rig `{}` has no such sensor; expected one of {}",
                        model.rig.name,
                        names.join(", ")
                    ))
                    .with_place(format!("sensor {name}"))
                })?;
            vec![i]
        }
        None => (0..model.n_sensors()).collect(),
    };
    picked
        .into_iter()
        .map(|i| {
            let s = seed ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            sensor(model, truth, i, protocol, s)
        })
        .collect()
}

/// The compensation table of a characterisation.
pub fn compensation(results: &[SensorResult], source: &str) -> Compensation {
    let mut c = Compensation::new(source);
    for r in results {
        let mut curve = Curve::from_poly(&r.fit, r.range_m);
        curve.residual_rms_m = Some(r.residual_rms_m);
        curve.hysteresis_m = Some(r.hysteresis_mean_m);
        c.sensor.insert(r.sensor.clone(), curve);
    }
    c
}
