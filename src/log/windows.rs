//! Stationary windows: the dwells of a log found from its joint motion, each
//! averaged into one pose of identification data.

use crate::error::{Error, Result};
use crate::log::MarkerEvent;
use crate::model::poses::Pose;
use serde::Serialize;
use std::ops::Range;
use std::path::Path;

use super::reader::*;

/// How stationary windows are told apart from motion.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WindowOptions {
    /// A window's samples stay within this of its first sample on every joint, rad.
    pub joint_tolerance: f64,
    /// Shortest window kept, s.
    pub min_duration: f64,
    /// Fewest samples in a window kept.
    pub min_samples: usize,
}

impl Default for WindowOptions {
    fn default() -> Self {
        // A minimum-jerk move changes some joint by far more than 1e-7 rad
        // between two 100 Hz samples, even in its first and last; a motor
        // encoder at rest repeats its value.
        WindowOptions {
            joint_tolerance: 1e-7,
            min_duration: 0.05,
            min_samples: 3,
        }
    }
}

/// The stationary windows of `samples`: maximal runs whose joint angles stay
/// within `opts.joint_tolerance` of the run's first sample, long enough to keep.
pub(crate) fn stationary_windows(samples: &[LogSample], opts: &WindowOptions) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    let keep = |r: Range<usize>, out: &mut Vec<Range<usize>>| {
        if r.len() >= opts.min_samples.max(1) {
            let dt = (samples[r.end - 1].t_ns - samples[r.start].t_ns) as f64 * 1e-9;
            if dt >= opts.min_duration {
                out.push(r);
            }
        }
    };
    for i in 1..=samples.len() {
        let moved = i == samples.len()
            || (0..samples[start].q.len())
                .any(|j| (samples[i].q[j] - samples[start].q[j]).abs() > opts.joint_tolerance);
        if moved {
            keep(start..i, &mut out);
            start = i;
        }
    }
    out
}

/// Mean about the last value: a run of equal values averages to that value, to the bit.
pub(crate) fn mean(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let Some(anchor) = values.clone().last() else {
        return f64::NAN;
    };
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + (v - anchor), n + 1));
    anchor + sum / n as f64
}

/// One stationary window and what it gave.
#[derive(Debug, Clone, Serialize)]
pub struct Window {
    /// First sample's time, s.
    pub start_s: f64,
    /// Last sample's time, s.
    pub end_s: f64,
    /// Samples averaged (the window's inner samples, its two edge samples left out).
    pub samples: usize,
    /// The logger's index of the pose (a tracker reading's, or the measured
    /// dwell's whose end marker falls in the window), when the log says.
    pub pose: Option<usize>,
}

impl Replay {
    /// The name of pose `k` of the identification data in reports: the
    /// logger's pose index, else its place among the windows.
    pub(crate) fn pose_label(&self, k: usize) -> usize {
        self.windows.get(k).and_then(|w| w.pose).unwrap_or(k)
    }
}

/// A log turned into identification data.
#[derive(Debug, Clone)]
pub struct Replay {
    /// What was read.
    pub log: Log,
    /// The windows used, one per pose.
    pub windows: Vec<Window>,
    /// Mean joint angles of each window, rad.
    pub poses: Vec<Pose>,
    /// Mean readings of each window, pose-major, m.
    pub readings: Vec<f64>,
    /// The log's warnings followed by the windowing's.
    pub warnings: Vec<String>,
}

/// Past this RMS of the nominal model's wire-reading residual, m, the
/// readings were not taken with the log's robot and rig: a robot built to
/// its drawings misses by millimetres (the default truth by 2.4 mm), and
/// past it the identifier's linearisation means nothing.
pub(crate) const MAX_NOMINAL_RESIDUAL_M: f64 = 0.1;

/// Past this RMS, m, a replay warns that the log's models may not be the
/// readings' (possible for a robot far off its drawings, or a rig moved).
pub(crate) const WARN_NOMINAL_RESIDUAL_M: f64 = 0.02;

/// A tracker's points must spread about their centre as the nominal robot's
/// reflectors do over the same poses, to within this factor (mm read as m
/// spread 1000 times wider, points all at one place not at all).
pub(crate) const MAX_SPREAD_RATIO: f64 = 1.5;

impl Replay {
    /// Whether the readings agree with the log's own metadata (its robot
    /// and rig): refused with the figure when they cannot have been taken
    /// with them, a warning (returned) when they are far off but possible.
    /// A wire rig's readings are judged by the nominal model's RMS residual,
    /// a tracker's points by their spread against the nominal reflectors'
    /// (the tracker's own placement is registered later, so a residual would
    /// say nothing yet).
    pub fn agreement(&self) -> Result<Vec<String>> {
        let model = &self.log.model;
        let x = model.nominal_params();
        let n = model.n_readings();
        let nominal: Vec<f64> = self
            .poses
            .iter()
            .flat_map(|q| crate::kinematics::readings(model, &x, q))
            .collect();
        if self.poses.is_empty() || nominal.len() != self.readings.len() {
            return Ok(Vec::new());
        }
        let names = format!("robot `{}` and rig `{}`", model.robot.name, model.rig.name);
        let fail = |what: String| -> Result<Vec<String>> {
            Err(Error::log(
                &self.log.file,
                "metadata",
                format!(
                    "the readings cannot have been taken with the log's {names}: {what}; were they recorded with another robot or rig, or in other units?"
                ),
            ))
        };
        if model.rig.tracker.is_some() {
            let spread = |r: &[f64]| -> Option<f64> {
                let pts: Vec<[f64; 3]> = r
                    .chunks_exact(3)
                    .zip(self.readings.chunks_exact(3))
                    .filter(|(_, m)| m.iter().all(|v| v.is_finite()))
                    .map(|(p, _)| [p[0], p[1], p[2]])
                    .collect();
                let k = pts.len() as f64;
                if pts.len() < 2 {
                    return None;
                }
                let c: [f64; 3] =
                    std::array::from_fn(|i| pts.iter().map(|p| p[i]).sum::<f64>() / k);
                let ss: f64 = pts
                    .iter()
                    .map(|p| (0..3).map(|i| (p[i] - c[i]).powi(2)).sum::<f64>())
                    .sum();
                Some((ss / k).sqrt())
            };
            let (Some(seen), Some(expected)) = (spread(&self.readings), spread(&nominal)) else {
                return Ok(Vec::new());
            };
            if expected > 0.0
                && !(seen / expected <= MAX_SPREAD_RATIO && seen * MAX_SPREAD_RATIO >= expected)
            {
                return fail(format!(
                    "the tracker's points spread {seen:.6} m (RMS) about their centre where the nominal reflectors spread {expected:.4} m over the same {} poses, {:.3e} times as far (expected within a factor {MAX_SPREAD_RATIO})",
                    self.poses.len(),
                    seen / expected
                ));
            }
            return Ok(Vec::new());
        }
        let (mut ss, mut count, mut worst) = (0.0, 0usize, (0usize, 0.0f64));
        for (k, (m, p)) in self.readings.iter().zip(&nominal).enumerate() {
            let d = m - p;
            if d.is_finite() {
                ss += d * d;
                count += 1;
                if d.abs() > worst.1.abs() {
                    worst = (k % n, d);
                }
            }
        }
        if count == 0 {
            return Ok(Vec::new());
        }
        let rms = (ss / count as f64).sqrt();
        let figure = format!(
            "the nominal model misses its wire readings by {:.1} mm RMS over {} poses (the most, sensor {}: {:.1} mm)",
            rms * 1e3,
            self.poses.len(),
            model.rig.sensors[worst.0].name,
            worst.1 * 1e3
        );
        if rms > MAX_NOMINAL_RESIDUAL_M {
            return fail(format!(
                "{figure}, where a robot built to its drawings misses by millimetres (at most {} mm is identified)",
                MAX_NOMINAL_RESIDUAL_M * 1e3
            ));
        }
        if rms > WARN_NOMINAL_RESIDUAL_M {
            return Ok(vec![format!(
                "{figure}: far more than a robot's and rig's tolerances (over {} mm); check that the log's {names} are the ones the readings were taken with",
                WARN_NOMINAL_RESIDUAL_M * 1e3
            )]);
        }
        Ok(Vec::new())
    }

    /// The identification data.
    #[cfg(feature = "viz")]
    pub(crate) fn data(&self) -> crate::identify::Measurements<'_> {
        crate::identify::Measurements {
            poses: &self.poses,
            readings: &self.readings,
        }
    }
}

/// Finds the stationary windows of `log` and averages each into a pose: the
/// mean joint angles and readings of the window's samples, its first and last
/// left out.
///
/// Markers, where a logger wrote them, are used only to leave out the dwells
/// it marked as not measurable (e.g. a wire touching a link).
pub fn windows(log: Log, opts: &WindowOptions) -> Replay {
    if log.model.rig.tracker.is_some() {
        return tracker_poses(log);
    }
    let mut warnings = log.warnings.clone();
    let mut excluded: Vec<(f64, f64, usize, String)> = Vec::new();
    for m in &log.markers {
        if m.event == MarkerEvent::DwellEnd && m.measured == Some(false) {
            let start = log
                .markers
                .iter()
                .find(|s| s.event == MarkerEvent::DwellStart && s.pose == m.pose)
                .map_or(m.t_s, |s| s.t_s);
            excluded.push((start, m.t_s, m.pose, m.reasons.join("; ")));
        }
    }
    let (mut out_w, mut poses, mut readings) = (Vec::new(), Vec::new(), Vec::new());
    for r in stationary_windows(&log.samples, opts) {
        let w = &log.samples[r.clone()];
        let (t0, t1) = (w[0].t_ns as f64 * 1e-9, w[w.len() - 1].t_ns as f64 * 1e-9);
        // A marker's time and a sample's may differ by rounding to the ns.
        if let Some((_, _, pose, why)) = excluded
            .iter()
            .find(|(a, b, _, _)| *a <= t1 + 1e-9 && *b >= t0 - 1e-9)
        {
            warnings.push(format!(
                "skipped the window {t0:.3}–{t1:.3} s: the logger marked pose {pose} as not measured ({why})"
            ));
            continue;
        }
        // The edge samples may straddle the arrival and the departure; the
        // inner ones are the dwell itself (a kept window has three or more).
        let w = if w.len() >= 3 { &w[1..w.len() - 1] } else { w };
        poses.push(Pose::from_fn(w[0].q.len(), |j| {
            mean(w.iter().map(|s| s.q[j]))
        }));
        for i in 0..log.model.n_sensors() {
            readings.push(mean(w.iter().map(|s| s.readings[i])));
        }
        let pose = log
            .markers
            .iter()
            .find(|m| {
                m.event == MarkerEvent::DwellEnd
                    && m.measured != Some(false)
                    && m.t_s >= t0 - 1e-9
                    && m.t_s <= t1 + 1e-9
            })
            .map(|m| m.pose);
        out_w.push(Window {
            start_s: t0,
            end_s: t1,
            samples: w.len(),
            pose,
        });
    }
    warnings.extend(closing_warnings(
        &log,
        out_w.len(),
        "stationary windows from joint motion",
    ));
    Replay {
        log,
        windows: out_w,
        poses,
        readings,
        warnings,
    }
}

/// What every replay ends its warnings with: the poses lost in damaged
/// stretches, and whether the `found` `what` disagree with the number of
/// measured dwells the logger marked (in a log with markers).
fn closing_warnings(log: &Log, found: usize, what: &str) -> Vec<String> {
    let ends = log
        .markers
        .iter()
        .filter(|m| m.event == MarkerEvent::DwellEnd && m.measured == Some(true))
        .count();
    let unlike = (!log.markers.is_empty() && ends != found)
        .then(|| format!("found {found} {what}, but the logger marked {ends} measured dwells"));
    log.lost
        .iter()
        .map(|l| lost_poses(log, l))
        .chain(unlike)
        .collect()
}

/// A tracker rig's log as identification data: one pose per reading on
/// `/tracker/points` (the tracker reads once, at the settled pose, with the
/// joint angles beside it), each its own window of one sample; readings at a
/// pose the logger marked not measured are left out with a warning.
fn tracker_poses(log: Log) -> Replay {
    let mut warnings = log.warnings.clone();
    let (mut out_w, mut poses, mut readings) = (Vec::new(), Vec::new(), Vec::new());
    for p in &log.points {
        let unmeasured = log.markers.iter().find(|m| {
            m.event == MarkerEvent::DwellEnd && m.pose == p.pose && m.measured == Some(false)
        });
        let t = p.t_ns as f64 * 1e-9;
        if let Some(m) = unmeasured {
            warnings.push(format!(
                "skipped the tracker reading at {t:.3} s: the logger marked pose {} as not measured ({})",
                p.pose,
                m.reasons.join("; ")
            ));
            continue;
        }
        poses.push(p.q);
        readings.extend_from_slice(&p.readings);
        out_w.push(Window {
            start_s: t,
            end_s: t,
            samples: 1,
            pose: Some(p.pose),
        });
    }
    warnings.extend(closing_warnings(
        &log,
        out_w.len(),
        &format!("tracker readings on {}", crate::log::topic::TRACKER_POINTS),
    ));
    Replay {
        log,
        windows: out_w,
        poses,
        readings,
        warnings,
    }
}

/// Which poses a lost stretch of the log held: its time range and, when the
/// logger wrote markers, the poses between the marked ones either side.
fn lost_poses(log: &Log, lost: &Lost) -> String {
    let before = log
        .markers
        .iter()
        .filter(|m| m.t_s < lost.start_s)
        .map(|m| m.pose)
        .max();
    let range = match lost.end_s {
        Some(end) => format!("{:.3}–{end:.3} s", lost.start_s),
        None => format!("after {:.3} s", lost.start_s),
    };
    let after = lost.end_s.and_then(|end| {
        log.markers
            .iter()
            .filter(|m| m.t_s > end)
            .map(|m| m.pose)
            .min()
    });
    let first = before.map_or(0, |b| b + 1);
    let poses = match after {
        Some(a) if a == first + 1 => {
            format!(": pose {first} of the run (from 0), by the logger's markers either side")
        }
        Some(a) if a > first + 1 => format!(
            ": poses {first}–{} of the run (from 0), by the logger's markers either side",
            a - 1
        ),
        Some(_) => String::new(),
        None if before.is_some() => format!(
            ": every pose after pose {} of the run (from 0), by the logger's markers",
            first - 1
        ),
        None => String::new(),
    };
    format!("lost what was recorded {range} ({}){poses}", lost.why)
}

/// Reads `path` and turns it into identification data.
pub fn replay_file(path: &Path, opts: &WindowOptions) -> Result<Replay> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(windows(read_log(&bytes, path)?, opts))
}
