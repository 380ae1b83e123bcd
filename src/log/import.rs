//! The real-rig path: a CSV of timestamps, joint angles and wire counts into
//! a log with the same structure as a simulated one, minus the truth.
//!
//! Format (comma-separated, one header line, `#` starts a comment line; read
//! with the `csv` crate, so quoted fields and CRLF line ends work, and a UTF-8
//! byte-order mark, which spreadsheet exports often start with, is skipped):
//!
//! ```text
//! t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6
//! 0.00,0,0,0,0,0,0,0,0,0,0,0,0
//! 0.01,0.012,-0.003,0,0,0,0,12,-4,0,3,1,7
//! ```
//!
//! - `t_s`: time in seconds, finite, non-negative and strictly increasing.
//! - `q1_deg`..`qN_deg` (degrees) or `q1_rad`..`qN_rad` (radians), one per
//!   joint of the robot (N = 1 to 12, six above): the joint encoder angles;
//!   every revolute joint's column in the same unit, which the header states.
//!   A prismatic joint's column is `qK_m`, its travel in metres whatever the
//!   angles' unit (`t_s,q1_deg,q2_deg,q3_m,q4_deg,…` for a SCARA).
//! - `c1`..`cS`: wire encoder counts since zeroing at the rig's home pose, one
//!   integer column per sensor in the rig's order (S sensors used).
//!
//! Readings are `counts × resolution` (metres per count). The joint command
//! channel repeats the encoder angles: a motor encoder reports the command.

use crate::csv_file::{self, records};
use crate::error::{Error, Result};
use crate::log::{LogSample, WindowOptions, stationary_windows};
use crate::log::{Origin, Recorder, RunMetadata, SampleRecord, asset_sources};
use crate::model::Model;
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::{JointKind, Robot};
use crate::model::urdf::UrdfOptions;
use std::collections::BTreeSet;
use std::path::Path;

/// Latest sample time a log holds (u64 nanoseconds, with margin), s.
const MAX_T_S: f64 = 1.8e10;

/// One parsed CSV row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Time, s.
    pub t: f64,
    /// Joint angles, rad (a prismatic joint's travel, m).
    pub q: Pose,
    /// Wire counts.
    pub counts: Vec<i64>,
    /// Line of the file it was read from (for messages).
    pub line: usize,
}

/// The joint columns of `robot` with its revolute joints in `unit` (`deg`
/// or `rad`): `qK_deg` or `qK_rad`, and `qK_m` for a prismatic joint.
fn joint_columns(robot: &Robot, unit: &str) -> Vec<String> {
    (robot.joints.iter().enumerate())
        .map(|(j, joint)| match joint.kind {
            JointKind::Revolute => format!("q{}_{unit}", j + 1),
            JointKind::Prismatic => format!("q{}_m", j + 1),
        })
        .collect()
}

/// The joint columns `robot` takes, for a message: `q1_deg..q6_deg or
/// q1_rad..q6_rad` (each listed when a joint is prismatic).
fn joint_columns_text(robot: &Robot) -> String {
    let (deg, rad) = (joint_columns(robot, "deg"), joint_columns(robot, "rad"));
    let range = |c: &[String]| match c {
        [one] => one.clone(),
        [first, .., last] => format!("{first}..{last}"),
        [] => String::new(),
    };
    if robot.joints.iter().all(|j| j.kind == JointKind::Revolute) {
        format!("{} or {}", range(&deg), range(&rad))
    } else if robot.joints.iter().all(|j| j.kind == JointKind::Prismatic) {
        deg.join(", ")
    } else {
        format!(
            "{} (or `_rad` for the angles; a prismatic joint's `_m`, its travel in metres, always)",
            deg.join(", ")
        )
    }
}

/// Parses the CSV `text` (from `file`) for `robot`'s joints and a rig with
/// `sensors` sensors.
pub fn parse_csv(file: &Path, text: &str, robot: &Robot, sensors: usize) -> Result<Vec<Row>> {
    let joints = robot.joints.len();
    let mut lines = records(file, text);
    let Some(first) = lines.next() else {
        return Err(Error::at(
            file,
            "line 1",
            format!(
                "the file is empty: expected a header line `t_s,{},c1,…`",
                joint_columns(robot, "deg").join(",")
            ),
        ));
    };
    let (hline, cols) = first?;
    // The angles' unit is the first revolute joint's column's.
    let revolute = robot
        .joints
        .iter()
        .position(|j| j.kind == JointKind::Revolute);
    let unit = match revolute.and_then(|r| cols.get(1 + r)) {
        Some(c) if c.ends_with("_rad") => "rad",
        _ => "deg",
    };
    let mut want = vec!["t_s".to_string()];
    want.extend(joint_columns(robot, unit));
    want.extend((1..=sensors).map(|i| format!("c{i}")));
    // The header's joint columns: those after `t_s` named as one (`q7_deg`).
    let is_joint = |c: &str| {
        c.strip_prefix('q')
            .and_then(|r| r.split_once('_'))
            .is_some_and(|(k, u)| k.parse::<usize>().is_ok() && ["deg", "rad", "m"].contains(&u))
    };
    let found_joints = (1..cols.len())
        .take_while(|&c| cols.get(c).is_some_and(is_joint))
        .count();
    let count = if found_joints == joints {
        String::new()
    } else {
        format!(
            "; robot `{}` has {joints} joints, the header {found_joints} joint column{}",
            robot.name,
            if found_joints == 1 { "" } else { "s" }
        )
    };
    for (c, w) in want.iter().enumerate() {
        let found = cols.get(c).unwrap_or("<nothing>");
        if found != w {
            let prismatic = c >= 1
                && robot
                    .joints
                    .get(c - 1)
                    .is_some_and(|j| j.kind == JointKind::Prismatic);
            let why = if prismatic {
                format!(
                    "; joint {c} of robot `{}` is prismatic: its column is its travel in metres, `{w}`, whatever the angles' unit",
                    robot.name
                )
            } else {
                String::new()
            };
            return Err(Error::at(
                file,
                format!("line {hline}, column {}", c + 1),
                format!(
                    "expected header column `{w}`, found `{found}` (header: t_s, {}, c1..c{sensors}){count}{why}",
                    joint_columns_text(robot)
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
    for record in lines {
        let (line, fields) = record?;
        if fields.len() != want.len() {
            return Err(Error::at(
                file,
                format!("line {line}"),
                format!(
                    "expected {} comma-separated fields, found {} (t_s, {joints} joint values, {sensors} counts)",
                    want.len(),
                    fields.len()
                ),
            ));
        }
        let at = |c: usize| format!("line {line}, column {} ({})", c + 1, want[c]);
        let number = |c: usize, what: &str| csv_file::number(file, at(c), &fields[c], what);
        let t = number(0, "a finite time in seconds")?;
        if !(0.0..MAX_T_S).contains(&t) {
            return Err(Error::at(
                file,
                at(0),
                format!("expected a time in [0, {MAX_T_S:e}) s, found {t:e}"),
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
        let mut q = Pose::zeros(joints);
        for (j, (qj, joint)) in q.iter_mut().zip(&robot.joints).enumerate() {
            *qj = match joint.kind {
                JointKind::Revolute => {
                    to_rad(number(1 + j, &format!("a finite joint angle in {unit}"))?)
                }
                JointKind::Prismatic => number(1 + j, "a finite joint travel in m")?,
            };
        }
        let mut counts = Vec::with_capacity(sensors);
        for i in 0..sensors {
            let c = 1 + joints + i;
            counts.push(fields[c].parse::<i64>().map_err(|_| {
                Error::at(
                    file,
                    at(c),
                    format!("expected an integer count, found `{}`", &fields[c]),
                )
            })?);
        }
        rows.push(Row { t, q, counts, line });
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
pub(crate) fn write_log(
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

/// How far a joint angle may sit outside the robot's range: rounding of a
/// degree figure, not a real excursion (rad).
const ANGLE_SLACK: f64 = 1e-6;
/// How far a reading may sit outside its sensor's range: the zero-setting
/// errors the identifier estimates are millimetres; 5 cm is well beyond them
/// and still far below a wrong resolution or a corrupt count (m).
pub(crate) const READING_SLACK_M: f64 = 0.05;

/// Rejects a joint angle outside the robot's ranges or a reading whose wire
/// extension (count × `resolution` + the nominal zeroing length `L0`) is
/// outside its sensor's range, naming the line and column.
pub fn check_ranges(file: &Path, rows: &[Row], model: &Model, resolution: f64) -> Result<()> {
    let (robot, rig) = (&model.robot, &model.rig);
    let ranges = robot.ranges();
    let joints = robot.joints.len();
    for r in rows {
        for (j, (&q, &(lo, hi))) in r.q.iter().zip(&ranges).enumerate() {
            if !(lo - ANGLE_SLACK..=hi + ANGLE_SLACK).contains(&q) {
                return Err(Error::at(
                    file,
                    format!("line {}, column {} (q{})", r.line, j + 2, j + 1),
                    format!(
                        "joint {} at {} is outside robot `{}`'s range {}",
                        j + 1,
                        robot.joints[j].kind.show(q),
                        robot.name,
                        robot.joints[j].kind.show_range((lo, hi))
                    ),
                ));
            }
        }
        for (i, (&c, s)) in r.counts.iter().zip(&rig.sensors).enumerate() {
            let m = c as f64 * resolution + model.l0[i];
            let (lo, hi) = s.range;
            if !(lo - READING_SLACK_M..=hi + READING_SLACK_M).contains(&m) {
                return Err(Error::at(
                    file,
                    format!("line {}, column {} (c{})", r.line, joints + 2 + i, i + 1),
                    format!(
                        "count {c} × {resolution} m puts wire {} at {m:.4} m, outside its range [{lo}, {hi}] m (±{READING_SLACK_M} m); check the count and --resolution",
                        s.name
                    ),
                ));
            }
        }
    }
    Ok(())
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
    import_command_with(
        csv,
        robot,
        &UrdfOptions::default(),
        rig,
        sensors,
        resolution,
        out,
    )
}

/// As [`import_command`], a URDF robot read with `urdf` (`--tip`,
/// `--package-path`), which the log records for its replay.
pub(crate) fn import_command_with(
    csv: &Path,
    robot: &str,
    urdf: &UrdfOptions,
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
    let model = Model::try_new(Robot::from_source(&robot_src, urdf)?, full.with_sensors(n)?)?;
    import_model(
        csv,
        out,
        &model,
        &RunMetadata::new(Origin::Import, &robot_src, &rig_src, n, 1.0).with_urdf_options(urdf),
        resolution,
    )
}

/// The import of `csv` into `out` for `model` (its rig's sensors those the
/// file has), with `meta` (the assets and scenario recorded; its sampling
/// rate and resolution are set from the file and `resolution`). The robot's
/// joint map, if any, takes the file's controller joints to the model's.
pub(crate) fn import_model(
    csv: &Path,
    out: &Path,
    model: &Model,
    meta: &RunMetadata,
    resolution: f64,
) -> Result<ImportSummary> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::input(
            "expected a positive wire encoder resolution in metres per count",
        )
        .with_place(format!("resolution {resolution}")));
    }
    let n = model.n_sensors();
    let text = std::fs::read_to_string(csv).map_err(|e| Error::io(csv, e))?;
    let mut rows = parse_csv(csv, &csv_file::squeezed(&text), &model.robot, n)?;
    if let Some(map) = &model.robot.joint_map {
        for r in rows.iter_mut() {
            r.q = map.to_model(&r.q);
        }
    }
    check_ranges(csv, &rows, model, resolution)?;
    let rate = if rows.len() > 1 {
        (rows.len() - 1) as f64 / (rows[rows.len() - 1].t - rows[0].t)
    } else {
        1.0
    };
    let mut meta = meta.clone();
    meta.sample_rate_hz = rate;
    meta.sensors = n;
    meta.resolution_m = Some(resolution);
    write_log(out, &meta, &rows, resolution)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2";

    fn doghi() -> Robot {
        Robot::load("doghi").unwrap()
    }

    #[test]
    fn a_spreadsheet_export_parses_bom_crlf_quotes_and_comments() {
        let f = Path::new("export.csv");
        let text = "\u{feff}# exported 2026-01-01, \"rig A\"\r\n\
             \"t_s\",\"q1_deg\",q2_deg , q3_deg,q4_deg,q5_deg,q6_deg,c1,c2\r\n\
             \r\n   \r\n  # an indented comment\r\n\
             0.0,90,0,0,0,0,0,\"10\",-20\r\n\
             0.01, 90 ,0,0,0,0,0,11,-21\r\n";
        let rows = parse_csv(f, text, &doghi(), 2).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].q[0], std::f64::consts::FRAC_PI_2);
        assert_eq!(rows[1].t, 0.01);
        assert_eq!(rows[1].counts, vec![11, -21]);
    }

    /// A prismatic joint's column is its travel in metres, whatever the angles' unit.
    #[test]
    fn a_prismatic_joint_column_is_in_metres_and_a_wrong_unit_is_named() {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
        let scara = Robot::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/robots/hsr065.urdf"
        ))
        .unwrap();
        let f = Path::new("scara.csv");
        let deg = "t_s,q1_deg,q2_deg,q3_m,q4_deg,c1\n0,90,0,0.125,45,3\n";
        let rows = parse_csv(f, deg, &scara, 1).unwrap();
        assert_eq!(rows[0].q, [FRAC_PI_2, 0.0, 0.125, FRAC_PI_4]);
        let rad = "t_s,q1_rad,q2_rad,q3_m,q4_rad,c1\n0,1,0,0.125,0.5,3\n";
        assert_eq!(
            parse_csv(f, rad, &scara, 1).unwrap()[0].q,
            [1.0, 0.0, 0.125, 0.5]
        );
        let e = parse_csv(f, &deg.replace("q3_m", "q3_deg"), &scara, 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("scara.csv: line 1, column 4: expected header column `q3_m`, found `q3_deg` (header: t_s, q1_deg, q2_deg, q3_m, q4_deg (or `_rad` for the angles; a prismatic joint's `_m`, its travel in metres, always), c1..c1); joint 3 of robot"),
            "{e}"
        );
        assert!(e.ends_with("is prismatic: its column is its travel in metres, `q3_m`, whatever the angles' unit"), "{e}");
    }

    #[test]
    fn errors_count_every_line_of_the_file() {
        let f = Path::new("data.csv");
        // Comment and blank lines count: the bad row is line 6.
        let text = format!("# c\n\n{HEAD}\n0.0,1,2,3,4,5,6,10,20\n# c\n0.1,1,2,3,4,5,6,10,x\n");
        let e = parse_csv(f, &text, &doghi(), 2).unwrap_err().to_string();
        assert!(
            e.starts_with("data.csv: line 6, column 9 (c2): expected an integer count, found `x`"),
            "{e}"
        );
        let text = format!("{HEAD}\r\n\r\n  \r\n0.0,1,2,3,4,5,6,10,x\r\n");
        let e = parse_csv(f, &text, &doghi(), 2).unwrap_err().to_string();
        assert!(e.starts_with("data.csv: line 4, column 9 (c2)"), "{e}");
        let e = parse_csv(f, &format!("\u{feff}{HEAD}\n"), &doghi(), 2)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("data.csv: line 2: expected data rows after the header"),
            "{e}"
        );
    }
}
