//! Tracker points as CSV: the plain layout other calibration tools read, one
//! row per reflector per pose. Written by [`to_csv`], read by [`parse_csv`].
//!
//! ```text
//! pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m
//! 0,0.1,-0.2,0.05,0,0.3,0,R1,-2.041,0.113,0.262
//! 0,0.1,-0.2,0.05,0,0.3,0,R2,-2.043,0.021,0.205
//! ```
//!
//! - `pose`: the pose index, non-negative, one block of rows per pose, blocks
//!   in increasing order (poses the tracker did not see are simply absent).
//! - `q1_rad`..`q6_rad`: the joint encoder angles, radians, the same on every
//!   row of a pose.
//! - `reflector`: the rig's reflector name (`R1`, …); each exactly once per pose.
//! - `x_m y_m z_m`: the reflector's centre in the tracker's frame, metres.
//!
//! `#` starts a comment line; a UTF-8 byte-order mark is skipped. Numbers are
//! written in Rust's shortest round-trip form, so a file read back gives the
//! same bits.

use crate::csv_file::{self, records};
use crate::error::{Error, Result};
use crate::log::{Origin, Recorder, RunMetadata, SampleRecord, asset_sources};
use crate::model::Model;
use crate::model::poses::Pose;
use crate::model::rig::Rig;
use crate::model::robot::{JOINTS, Robot};
use crate::model::urdf::UrdfOptions;
use std::fmt::Write as _;
use std::path::Path;

/// The header line.
pub const HEADER: &str = "pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m";

/// The points of a tracker rig as CSV: `poses[k]` with `readings` pose-major
/// (x y z per reflector, the rig's order), pose indices `index[k]`.
pub fn to_csv(model: &Model, index: &[usize], poses: &[Pose], readings: &[f64]) -> Result<String> {
    let names: Vec<&str> = model.rig.gripper.iter().map(|p| p.name.as_str()).collect();
    let n = 3 * names.len();
    if model.rig.tracker.is_none() {
        return Err(Error::input(format!(
            "rig `{}` has no tracker: expected a tracker rig to write points",
            model.rig.name
        )));
    }
    if index.len() != poses.len() || readings.len() != poses.len() * n {
        return Err(Error::input(format!(
            "expected {} indices and {} readings for {} poses, found {} and {}",
            poses.len(),
            poses.len() * n,
            poses.len(),
            index.len(),
            readings.len()
        )));
    }
    let mut s = format!("{HEADER}\n");
    for ((k, q), r) in index.iter().zip(poses).zip(readings.chunks(n)) {
        let qs: Vec<String> = q.iter().map(|a| a.to_string()).collect();
        for (name, y) in names.iter().zip(r.chunks(3)) {
            let _ = writeln!(s, "{k},{},{name},{},{},{}", qs.join(","), y[0], y[1], y[2]);
        }
    }
    Ok(s)
}

/// The measured visits of a tracker rig's bench run as CSV (pose `k` is
/// `visits[k]`; unseen poses are left out), as `wirecal run` writes `points.csv`.
pub fn of_visits(model: &Model, visits: &[crate::bench::Visit]) -> Result<String> {
    let (mut index, mut poses, mut readings) = (Vec::new(), Vec::new(), Vec::new());
    for (k, v) in visits.iter().enumerate() {
        if let Some(r) = v.readings() {
            index.push(k);
            poses.push(v.q);
            readings.extend_from_slice(r);
        }
    }
    to_csv(model, &index, &poses, &readings)
}

/// Writes a tracker run's `points.csv` ([`of_visits`]) into `dir`; a wire
/// rig's run has none, and nothing is written.
pub fn write_for_run(dir: &Path, model: &Model, visits: &[crate::bench::Visit]) -> Result<()> {
    if model.rig.tracker.is_none() {
        return Ok(());
    }
    let p = dir.join("points.csv");
    std::fs::write(&p, of_visits(model, visits)?).map_err(|e| Error::io(&p, e))
}

/// `wirecal import POINTS.csv --robot R --rig TRACKER -o LOG.mcap`: a real
/// tracker's points as a log that `wirecal replay` identifies from. The file
/// holds no times: pose `k` of the file (in its order) is logged at `k` s,
/// its joint angles on `/joint/encoder`, its points on `/tracker/points`, its
/// dwell markers around them with the file's pose index, a chunk per pose.
/// Returns the number of poses written.
pub fn import_command(
    csv: &Path,
    robot: &str,
    urdf: &UrdfOptions,
    rig: &str,
    out: &Path,
) -> Result<usize> {
    let (robot_src, rig_src) = asset_sources(robot, rig)?;
    let model = Model::new(Robot::from_source(&robot_src, urdf)?, Rig::parse(&rig_src)?);
    let text = std::fs::read_to_string(csv).map_err(|e| Error::io(csv, e))?;
    let points = parse_csv(csv, &text, &model)?;
    let ranges = model.robot.ranges();
    for (i, q) in points.index.iter().zip(&points.poses) {
        // As the wire import: a degree figure's rounding, not an excursion.
        if let Some(j) =
            (0..JOINTS).find(|&j| !(ranges[j].0 - 1e-6..=ranges[j].1 + 1e-6).contains(&q[j]))
        {
            return Err(Error::at(
                csv,
                format!("pose {i}, q{}_rad", j + 1),
                format!(
                    "joint {} at {:.3}° is outside robot `{}`'s range [{:.3}°, {:.3}°]",
                    j + 1,
                    q[j].to_degrees(),
                    model.robot.name,
                    ranges[j].0.to_degrees(),
                    ranges[j].1.to_degrees()
                ),
            ));
        }
    }
    let meta =
        RunMetadata::new(Origin::Import, &robot_src, &rig_src, 0, 1.0).with_urdf_options(urdf);
    let mut rec = Recorder::create(out, &meta, false)?;
    let n = model.n_readings();
    for (k, ((i, q), r)) in points
        .index
        .iter()
        .zip(&points.poses)
        .zip(points.readings.chunks(n))
        .enumerate()
    {
        let t = k as f64;
        let write = |rec: &mut Recorder<_>| -> Result<()> {
            rec.sample(&SampleRecord {
                t,
                q_command: q,
                q_encoder: q,
                counts: &[],
                readings: &[],
                truth: None,
            })?;
            rec.dwell_start(*i, t)?;
            rec.tracker_points(*i, t, q, r)?;
            rec.dwell_end(*i, t, None)
        };
        write(&mut rec).map_err(|e| e.in_file(out))?;
    }
    rec.finish().map_err(|e| e.in_file(out))?;
    Ok(points.poses.len())
}

/// Points read from a CSV: the pose indices, poses and readings in the
/// identifier's layout (pose-major, the rig's reflector order).
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    /// The file's pose index of each pose.
    pub index: Vec<usize>,
    /// Joint angles, rad.
    pub poses: Vec<Pose>,
    /// x y z per reflector per pose, m.
    pub readings: Vec<f64>,
}

/// The pose being read: its index, angles, first line and points by reflector.
type Block = (usize, Pose, usize, Vec<Option<[f64; 3]>>);

/// Parses tracker points `text` (from `file`) for `model`'s reflectors.
pub fn parse_csv(file: &Path, text: &str, model: &Model) -> Result<Points> {
    let names: Vec<&str> = model.rig.gripper.iter().map(|p| p.name.as_str()).collect();
    if model.rig.tracker.is_none() {
        return Err(Error::input(format!(
            "rig `{}` has no tracker: expected a tracker rig to read points",
            model.rig.name
        ))
        .in_file(file));
    }
    let mut rows = records(file, text);
    let (line, header) = rows.next().ok_or_else(|| {
        Error::at(
            file,
            "line 1",
            format!("expected the header `{HEADER}`, found an empty file"),
        )
    })??;
    let got: Vec<&str> = header.iter().collect();
    if got.join(",") != HEADER {
        return Err(Error::at(
            file,
            format!("line {line}"),
            format!("expected the header `{HEADER}`, found `{}`", got.join(",")),
        ));
    }
    let mut out = Points {
        index: Vec::new(),
        poses: Vec::new(),
        readings: Vec::new(),
    };
    let mut block: Option<Block> = None;
    let finish = |b: Block, out: &mut Points| -> Result<()> {
        let (k, q, line, pts) = b;
        if let Some(i) = pts.iter().position(Option::is_none) {
            return Err(Error::at(
                file,
                format!("line {line}"),
                format!(
                    "pose {k} has no row for reflector {}: expected one per reflector ({})",
                    names[i],
                    names.join(", ")
                ),
            ));
        }
        out.index.push(k);
        out.poses.push(q);
        out.readings.extend(pts.into_iter().flatten().flatten());
        Ok(())
    };
    for row in rows {
        let (line, r) = row?;
        let place = |col: usize| format!("line {line}, column {}", col + 1);
        if r.len() != 11 {
            return Err(Error::at(
                file,
                format!("line {line}"),
                format!("expected 11 fields ({HEADER}), found {}", r.len()),
            ));
        }
        let num = |col: usize| csv_file::number(file, place(col), &r[col], "a finite number");
        let k: usize = r[0].parse().map_err(|_| {
            Error::at(
                file,
                place(0),
                format!("expected a non-negative pose index, found `{}`", &r[0]),
            )
        })?;
        let mut q: Pose = [0.0; JOINTS];
        for (j, a) in q.iter_mut().enumerate() {
            *a = num(1 + j)?;
        }
        let name = &r[7];
        let slot = names.iter().position(|n| *n == name).ok_or_else(|| {
            Error::at(
                file,
                place(7),
                format!(
                    "expected a reflector of rig `{}` ({}), found `{name}`",
                    model.rig.name,
                    names.join(", ")
                ),
            )
        })?;
        let y = [num(8)?, num(9)?, num(10)?];
        let same = matches!(&block, Some((bk, _, _, _)) if *bk == k);
        if !same {
            if let Some(b) = block.take() {
                if k <= b.0 {
                    return Err(Error::at(
                        file,
                        place(0),
                        format!(
                            "pose {k} after pose {}: expected each pose's rows together, in increasing order",
                            b.0
                        ),
                    ));
                }
                finish(b, &mut out)?;
            }
            block = Some((k, q, line, vec![None; names.len()]));
        }
        let Some((_, bq, _, pts)) = block.as_mut() else {
            continue;
        };
        if *bq != q {
            return Err(Error::at(
                file,
                place(1),
                format!(
                    "pose {k}'s joint angles differ from its first row's: expected one pose per index"
                ),
            ));
        }
        if pts[slot].replace(y).is_some() {
            return Err(Error::at(
                file,
                place(7),
                format!("reflector {name} appears twice in pose {k}: expected it once"),
            ));
        }
    }
    if let Some(b) = block.take() {
        finish(b, &mut out)?;
    }
    if out.poses.is_empty() {
        return Err(Error::at(
            file,
            "document",
            "expected at least one pose, found only the header",
        ));
    }
    Ok(out)
}
