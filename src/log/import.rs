//! The real-rig path: a CSV of timestamps, joint angles and wire counts into
//! a log with the same structure as a simulated one, minus the truth.
//!
//! Format (comma-separated, one header line, `#` starts a comment line):
//!
//! ```text
//! t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6
//! 0.00,0,0,0,0,0,0,0,0,0,0,0,0
//! 0.01,0.012,-0.003,0,0,0,0,12,-4,0,3,1,7
//! ```
//!
//! - `t_s`: time in seconds, finite, non-negative and strictly increasing.
//! - `q1_deg`..`q6_deg` (degrees) or `q1_rad`..`q6_rad` (radians): the joint
//!   encoder angles; all six columns in the same unit, which the header states.
//! - `c1`..`cN`: wire encoder counts since zeroing at the rig's home pose, one
//!   integer column per sensor in the rig's order (N sensors used).
//!
//! Readings are `counts × resolution` (metres per count). The joint command
//! channel repeats the encoder angles: a motor encoder reports the command.

use crate::error::{Error, Result};
use crate::log::{LogSample, WindowOptions, stationary_windows};
use crate::log::{Origin, Recorder, RunMetadata, SampleRecord, asset_sources};
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::JOINTS;
use std::collections::BTreeSet;
use std::path::Path;

/// One parsed CSV row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Time, s.
    pub t: f64,
    /// Joint angles, rad.
    pub q: Pose,
    /// Wire counts.
    pub counts: Vec<i64>,
}

/// Parses the CSV `text` (from `file`) for a rig with `sensors` sensors.
pub fn parse_csv(file: &Path, text: &str, sensors: usize) -> Result<Vec<Row>> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(Error::at(
            file,
            "line 1",
            "the file is empty: expected a header line `t_s,q1_deg,…,q6_deg,c1,…`",
        ));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let unit = match cols.get(1) {
        Some(c) if c.ends_with("_rad") => "rad",
        _ => "deg",
    };
    let mut want = vec!["t_s".to_string()];
    want.extend((1..=JOINTS).map(|j| format!("q{j}_{unit}")));
    want.extend((1..=sensors).map(|i| format!("c{i}")));
    for (c, w) in want.iter().enumerate() {
        let found = cols.get(c).copied().unwrap_or("<nothing>");
        if found != w {
            return Err(Error::at(
                file,
                format!("line {hline}, column {}", c + 1),
                format!(
                    "expected header column `{w}`, found `{found}` (header: t_s, q1_deg..q6_deg or q1_rad..q6_rad, c1..c{sensors})"
                ),
            ));
        }
    }
    if cols.len() != want.len() {
        return Err(Error::at(
            file,
            format!("line {hline}, column {}", want.len() + 1),
            format!(
                "expected {} columns for a rig with {sensors} sensors, found {}",
                want.len(),
                cols.len()
            ),
        ));
    }
    let to_rad: fn(f64) -> f64 = if unit == "deg" {
        f64::to_radians
    } else {
        |v| v
    };
    let mut rows: Vec<Row> = Vec::new();
    for (line, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != want.len() {
            return Err(Error::at(
                file,
                format!("line {line}"),
                format!(
                    "expected {} comma-separated fields, found {}",
                    want.len(),
                    fields.len()
                ),
            ));
        }
        let at = |c: usize| format!("line {line}, column {} ({})", c + 1, want[c]);
        let number = |c: usize, what: &str| -> Result<f64> {
            match fields[c].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(Error::at(
                    file,
                    at(c),
                    format!("expected {what}, found `{}`", fields[c]),
                )),
            }
        };
        let t = number(0, "a finite time in seconds")?;
        if t < 0.0 {
            return Err(Error::at(
                file,
                at(0),
                format!("expected a non-negative time, found {t}"),
            ));
        }
        if let Some(prev) = rows.last()
            && t <= prev.t
        {
            return Err(Error::at(
                file,
                at(0),
                format!(
                    "expected a time after the previous row's {} s, found {t}",
                    prev.t
                ),
            ));
        }
        let mut q = [0.0; JOINTS];
        for (j, qj) in q.iter_mut().enumerate() {
            *qj = to_rad(number(1 + j, &format!("a finite joint angle in {unit}"))?);
        }
        let mut counts = Vec::with_capacity(sensors);
        for i in 0..sensors {
            let c = 1 + JOINTS + i;
            counts.push(fields[c].parse::<i64>().map_err(|_| {
                Error::at(
                    file,
                    at(c),
                    format!("expected an integer count, found `{}`", fields[c]),
                )
            })?);
        }
        rows.push(Row { t, q, counts });
    }
    if rows.is_empty() {
        return Err(Error::at(
            file,
            format!("line {}", hline + 1),
            "expected data rows after the header, found none",
        ));
    }
    Ok(rows)
}

/// What an import wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImportSummary {
    /// Rows (samples) written.
    pub rows: usize,
    /// Stationary windows found (each ends a chunk).
    pub windows: usize,
}

/// Writes `rows` as a log: the recorder's channels without truth, a chunk
/// ending at each stationary window so a cut file keeps its whole poses.
pub fn write_log(
    out: &Path,
    meta: &RunMetadata,
    rows: &[Row],
    resolution: f64,
) -> Result<ImportSummary> {
    let readings: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| r.counts.iter().map(|&c| c as f64 * resolution).collect())
        .collect();
    let samples: Vec<LogSample> = rows
        .iter()
        .zip(&readings)
        .map(|(r, m)| {
            Ok(LogSample {
                t_ns: crate::log::nanos(r.t)?,
                q: r.q,
                readings: m.clone(),
            })
        })
        .collect::<Result<_>>()?;
    let windows = stationary_windows(&samples, &WindowOptions::default());
    let ends: BTreeSet<usize> = windows.iter().map(|w| w.end - 1).collect();
    let mut rec = Recorder::create(out, meta, false)?;
    for (k, (r, m)) in rows.iter().zip(&readings).enumerate() {
        rec.sample(&SampleRecord {
            t: r.t,
            q_command: &r.q,
            q_encoder: &r.q,
            counts: &r.counts,
            readings: m,
            truth: None,
        })
        .map_err(|e| e.in_file(out))?;
        if ends.contains(&k) {
            rec.end_chunk()?;
        }
    }
    rec.finish().map_err(|e| e.in_file(out))?;
    Ok(ImportSummary {
        rows: rows.len(),
        windows: windows.len(),
    })
}

/// `wirecal import DATA.csv --robot R --rig G [--sensors N] --resolution M -o LOG.mcap`.
pub fn import_command(
    csv: &Path,
    robot: &str,
    rig: &str,
    sensors: Option<usize>,
    resolution: f64,
    out: &Path,
) -> Result<ImportSummary> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::input(
            "expected a positive wire encoder resolution in metres per count",
        )
        .with_place(format!("resolution {resolution}")));
    }
    let (robot_src, rig_src) = asset_sources(robot, rig)?;
    let full = Rig::parse(&rig_src)?;
    let n = sensors.unwrap_or(full.sensors.len());
    full.with_sensors(n)?;
    let text = std::fs::read_to_string(csv).map_err(|e| Error::io(csv, e))?;
    let rows = parse_csv(csv, &text, n)?;
    let rate = if rows.len() > 1 {
        (rows.len() - 1) as f64 / (rows[rows.len() - 1].t - rows[0].t)
    } else {
        1.0
    };
    let mut meta = RunMetadata::new(Origin::Import, &robot_src, &rig_src, n, rate);
    meta.resolution_m = Some(resolution);
    write_log(out, &meta, &rows, resolution)
}
