//! `wirecal replay`: a log read back, windowed and identified as a run is.

use crate::error::{Error, ErrorKind, Result};
use crate::identify::Estimator;
use crate::identify::OutlierChoice;
use crate::identify::calibrate;
use crate::report::Report;
use crate::study::pipeline;
use crate::study::scenario::{self, Scenario};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::log::*;

/// What replay adds to the run's report: how the log was turned into poses.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayInfo {
    /// The log file.
    pub log: String,
    /// Bench or import.
    pub origin: crate::log::Origin,
    /// Joint and wire samples read.
    pub samples: usize,
    /// Messages read per topic.
    pub messages: BTreeMap<String, usize>,
    /// Window settings.
    pub window_options: WindowOptions,
    /// The windows used, one per pose.
    pub windows: Vec<Window>,
    /// What was skipped, and why.
    pub warnings: Vec<String>,
}

/// The scenario a log was recorded from, or the defaults when it has none (an import).
pub fn scenario_of(log: &Log, file: &Path) -> Result<Scenario> {
    Ok(loaded_of(log, file, &[])?.scenario)
}

/// [`scenario_of`] with `overrides` (`--set`) applied, as loaded.
fn loaded_of(log: &Log, file: &Path, overrides: &[String]) -> Result<scenario::Loaded> {
    let path = PathBuf::from(format!("{}#scenario", file.display()));
    let text = if log.metadata.scenario.trim().is_empty() {
        "name = \"replay\"\n"
    } else {
        &log.metadata.scenario
    };
    scenario::load_with(path, text.to_string(), overrides, None)
}

/// Identifies from a replay exactly as a run does from its visits (the
/// scenario's splits and priority, the logged truth for the pose errors),
/// with the estimators `estimators`: the poses `identification.control`
/// holds out form every split's control set, each pose's residuals are
/// screened for outliers (`identification.outliers`), and each outlier is
/// named in the report's warnings, or left out and the calibration repeated.
pub fn calibrate_replay(
    replay: &Replay,
    scenario: &Scenario,
    estimators: &[Estimator],
) -> Result<Report> {
    // Assuming shared points fits the rig without its eyelets; the truth's
    // parameters have the same layout, so the evaluation is unchanged.
    let shared;
    let model = if scenario.identification.shared_points {
        shared = replay.log.model.clone().with_shared_points();
        &shared
    } else {
        &replay.log.model
    };
    if replay.poses.is_empty() {
        let unmeasured = unmeasured(&replay.log).len();
        let why = if unmeasured > 0 {
            format!(
                "no pose to identify from: the logger marked every dwell it ended ({unmeasured}) as not measured (the reasons follow)"
            )
        } else {
            "no stationary window was found in the joint motion: expected dwells where the joint encoders hold still".to_string()
        };
        return Err(with_log_warnings(
            Error::unidentifiable(why).in_file(&replay.log.file),
            replay,
        ));
    }
    let disagreement = replay
        .agreement()
        .map_err(|e| with_log_warnings(e, replay))?;
    let id = &scenario.identification;
    let n = model.n_readings();
    let labels: Vec<usize> = (0..replay.poses.len())
        .map(|k| replay.pose_label(k))
        .collect();
    // The held-out poses go last: every split's control set holds them.
    let held = id
        .control
        .as_ref()
        .map_or(vec![false; labels.len()], |c| c.held_out(&labels));
    let mut order: Vec<usize> = (0..labels.len()).filter(|&k| !held[k]).collect();
    let pool = order.len();
    order.extend((0..labels.len()).filter(|&k| held[k]));
    if id.control.is_some() && (pool == 0 || pool == labels.len()) {
        return Err(Error::input(format!(
            "identification.control holds out {} of the {} measured poses: expected some for the calibration and some for the control set",
            labels.len() - pool,
            labels.len()
        )));
    }
    let mut data = Data {
        labels: order.iter().map(|&k| labels[k]).collect(),
        poses: order.iter().map(|&k| replay.poses[k]).collect(),
        readings: order
            .iter()
            .flat_map(|&k| replay.readings[k * n..(k + 1) * n].iter().copied())
            .collect(),
        pool,
    };
    let mut spec = pipeline::calibration_spec(scenario, model, pool);
    spec.estimators = estimators.to_vec();
    let calibrate = |d: &Data, spec: &calibrate::CalibrationSpec| {
        calibrate::calibrate(
            model,
            &d.poses,
            &d.readings,
            spec,
            replay.log.truth.as_ref(),
        )
        .map_err(|e| with_log_warnings(e, replay))
    };
    let mut splits = calibrate(&data, &spec)?;
    let mut screen = screen_of(model, &data, &splits, id);
    let mut excluded = Vec::new();
    let all_poses = screen.clone();
    if id.outliers == OutlierChoice::Exclude {
        // Worst first, one at a time: a gross error drags the fit, and
        // others stand out only through it.
        while let Some(worst) = screen
            .poses
            .iter()
            .filter(|p| p.outlier && p.set == "calibration")
            .max_by(|a, b| a.normalised.total_cmp(&b.normalised))
            .cloned()
        {
            if data.pool <= 1 || excluded.len() * 5 >= labels.len() {
                break;
            }
            let k = data
                .labels
                .iter()
                .position(|l| *l == worst.pose)
                .unwrap_or(0);
            data.labels.remove(k);
            data.poses.remove(k);
            data.readings.drain(k * n..(k + 1) * n);
            data.pool -= 1;
            spec.splits = spec.splits.iter().map(|&s| s.min(data.pool)).collect();
            spec.splits.dedup();
            excluded.push(worst);
            splits = calibrate(&data, &spec)?;
            screen = screen_of(model, &data, &splits, id);
        }
    }
    // The scenario's export choice, its estimator only if this replay ran it.
    let export = &scenario.outputs.export;
    let choice = crate::report::export::ExportChoice {
        split: export.split,
        method: export.method.filter(|m| estimators.contains(m)),
    };
    let mut report = Report::exporting(model, "log", data.poses.len(), splits, &choice)?;
    report.warnings.extend(disagreement);
    report.warnings.extend(repeated_poses(&data.poses, &report));
    report.infeasible = unmeasured(&replay.log);
    for p in screen.poses.iter().filter(|p| p.outlier) {
        report.warnings.push(format!(
            "pose {} ({} set) stands out: its residual is {:.1} σ of the fit (RMS {:.4} mm, max {:.4} mm, against a robust σ of {:.4} mm){}",
            p.pose,
            p.set,
            p.normalised,
            p.rms * 1e3,
            p.max * 1e3,
            screen.scale * 1e3,
            if id.outliers == OutlierChoice::Flag {
                "; `--set identification.outliers=exclude` leaves such poses out"
            } else {
                ""
            }
        ));
    }
    for p in &excluded {
        report.warnings.push(format!(
            "left out pose {} as an outlier ({:.1} σ, RMS {:.4} mm): E_T after {} on the calibration set {:.4} mm with it, {:.4} mm without",
            p.pose,
            p.normalised,
            p.rms * 1e3,
            screen.method.label(),
            all_poses.e_t_after * 1e3,
            screen.e_t_after * 1e3
        ));
    }
    let with_every_pose = (!excluded.is_empty()).then_some(all_poses.e_t_after);
    report.screen = Some(crate::report::Screen {
        excluded,
        with_every_pose,
        control: data.labels[data.pool..].to_vec(),
        ..screen
    });
    Ok(report)
}

/// The poses identified from, in calibration order: the first `pool` may
/// calibrate, the rest are held out for control.
struct Data {
    labels: Vec<usize>,
    poses: Vec<crate::model::poses::Pose>,
    readings: Vec<f64>,
    pool: usize,
}

/// Each pose's residuals after the largest split's first estimator.
fn screen_of(
    model: &crate::model::Model,
    data: &Data,
    splits: &[calibrate::Split],
    id: &scenario::IdentificationSpec,
) -> crate::report::Screen {
    use crate::identify::{Measurements, screen};
    let n = model.n_readings();
    let split = splits
        .iter()
        .max_by_key(|s| s.calibration_poses)
        .expect("a calibration has a split");
    let run = &split.runs[0];
    let x = &run.estimate.params;
    let c = split.calibration_poses;
    let cal = Measurements {
        poses: &data.poses[..c],
        readings: &data.readings[..c * n],
    };
    let ctl = Measurements {
        poses: &data.poses[c..],
        readings: &data.readings[c * n..],
    };
    let scale = screen::robust_scale(model, x, &cal);
    let t = id.outlier_sigma;
    let mut poses =
        screen::pose_residuals(model, x, &cal, &data.labels[..c], "calibration", scale, t);
    if !ctl.poses.is_empty() {
        // A control pose is predicted, not fitted: it stands out only
        // against the other control poses (never below the fit's σ).
        let ctl_scale = screen::robust_scale(model, x, &ctl).max(scale);
        poses.extend(screen::pose_residuals(
            model,
            x,
            &ctl,
            &data.labels[c..],
            "control",
            ctl_scale,
            t,
        ));
    }
    crate::report::Screen {
        method: run.method,
        calibration_poses: c,
        scale,
        threshold: t,
        choice: id.outliers,
        e_t_after: run.calibration.rms,
        poses,
        excluded: Vec::new(),
        with_every_pose: None,
        control: Vec::new(),
    }
}

/// The poses the logger marked not measured, with its reasons and the joint
/// encoder angles of the last sample at or before the mark (NaN, `null` in
/// `report.json`, when the log holds none).
fn unmeasured(log: &Log) -> Vec<crate::bench::InfeasiblePose> {
    log.markers
        .iter()
        .filter(|m| m.event == MarkerEvent::DwellEnd && m.measured == Some(false))
        .map(|m| {
            let t_ns = (m.t_s * 1e9).round() as u64;
            let before = log.samples.partition_point(|s| s.t_ns <= t_ns);
            crate::bench::InfeasiblePose {
                pose: m.pose,
                q: before.checked_sub(1).map_or(
                    crate::model::poses::Pose::from_fn(log.model.n_joints(), |_| f64::NAN),
                    |i| log.samples[i].q,
                ),
                reasons: m.reasons.clone(),
            }
        })
        .collect()
}

/// `e` with what reading the log skipped, which is often why it failed (a
/// cut or damaged log holds fewer poses than were recorded).
fn with_log_warnings(e: Error, replay: &Replay) -> Error {
    if replay.warnings.is_empty() {
        e
    } else {
        e.with_hint(&format!(
            "reading {}: {}",
            replay.log.file.display(),
            replay.warnings.join("; ")
        ))
    }
}

/// `wirecal replay LOG --algorithm A --out DIR`: reads the log, identifies
/// with `estimator`, and writes the run's `report.json` and `report.md` plus
/// `replay.json` (windows and warnings) into `DIR`.
pub fn replay_command(
    log: &Path,
    estimator: Estimator,
    out: &Path,
) -> Result<(Report, ReplayInfo)> {
    replay_command_with(log, estimator, None, out)
}

/// As [`replay_command`], with the readings corrected by a compensation
/// table first (`wirecal replay --compensation FILE`).
pub(crate) fn replay_command_with(
    log: &Path,
    estimator: Estimator,
    compensation: Option<&Path>,
    out: &Path,
) -> Result<(Report, ReplayInfo)> {
    replay(
        log,
        out,
        &ReplayOptions {
            algorithm: Some(estimator),
            compensation,
            ..ReplayOptions::default()
        },
    )
}

/// What `wirecal replay` takes beyond the log.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReplayOptions<'a> {
    /// A scenario file whose settings replace the log's recorded scenario
    /// (`--scenario`): everything but the bench (splits, control, priority,
    /// algorithms, σ, priors, outliers, the robot's joint map).
    pub scenario: Option<&'a Path>,
    /// `key=value` overrides on that scenario (`--set`).
    pub set: &'a [String],
    /// One estimator instead of the scenario's `identification.algorithms`.
    pub algorithm: Option<Estimator>,
    /// A compensation table to correct the readings with first.
    pub compensation: Option<&'a Path>,
}

/// `wirecal replay LOG --out DIR [--scenario FILE] [--set K=V]…`: reads the
/// log, identifies with the scenario's settings (the log's own, or the file
/// given, with the overrides), and writes the run's `report.json`,
/// `report.md`, the calibrated robot and rig, `replay.json` (windows and
/// warnings) and `scenario.toml` (the settings used) into `DIR`.
pub fn replay(log: &Path, out: &Path, opts: &ReplayOptions) -> Result<(Report, ReplayInfo)> {
    let wopts = WindowOptions::default();
    let mut replay = replay_file(log, &wopts)?;
    if let Some(file) = opts.compensation {
        let table = crate::sensor::compensation::Compensation::load(file)?;
        let applied =
            crate::sensor::compensation::apply(&replay.log.model, &table, &mut replay.readings)
                .map_err(|e| e.in_file(file))?;
        replay.warnings.extend(applied.warnings());
    }
    refuse_unreplayable(opts.set, &replay.log)?;
    let recorded = loaded_of(&replay.log, log, &[])?;
    let loaded = match opts.scenario {
        // Its settings, for the log's robot and rig (as the log's own scenario is read).
        Some(path) => settings_of(path, opts.set)?,
        None => loaded_of(&replay.log, log, opts.set)?,
    };
    remap_joints(&mut replay, &recorded, &loaded, opts.set)?;
    let scenario = &loaded.scenario;
    let compensated = recorded
        .scenario
        .rig
        .compensation
        .as_deref()
        .filter(|c| *c != "none");
    if let (Some(c), None) = (compensated, opts.compensation) {
        replay.warnings.push(format!(
            "the run that recorded this log compensated its readings (rig.compensation = \"{c}\"); \
             this replay identifies from the raw readings, so its figures differ from the run's \
             (pass --compensation with the run's compensation.toml to reproduce them)"
        ));
    }
    let estimators = match opts.algorithm {
        Some(e) => vec![e],
        None => scenario.identification.algorithms.clone(),
    };
    let mut report = calibrate_replay(&replay, scenario, &estimators)?;
    if let Some(file) = opts.compensation {
        report.source = format!("log, readings compensated ({})", file.display());
    }
    if let Some(from) = &replay.log.metadata.imported_from {
        report.source = format!("{}, imported from {from}", report.source);
    }
    report.figures.push(rig_figure(&replay));
    let plots = report.plots();
    report.figures.extend(plots);
    report.write(out)?;
    let info = ReplayInfo {
        log: log.display().to_string(),
        origin: replay.log.metadata.origin,
        samples: replay.log.samples.len(),
        messages: replay.log.messages.clone(),
        window_options: wopts,
        windows: replay.windows.clone(),
        warnings: replay.warnings.clone(),
    };
    let json = serde_json::to_string_pretty(&info)
        .map_err(|e| Error::output("JSON encoding failed", e))?;
    let p = out.join("replay.json");
    std::fs::write(&p, json + "\n").map_err(|e| Error::io(&p, e))?;
    let p = out.join("scenario.toml");
    std::fs::write(&p, &loaded.text).map_err(|e| Error::io(&p, e))?;
    Ok((report, info))
}

/// A warning when some measured poses repeat another exactly: they add
/// readings but no geometry, so the figures rest on fewer poses than they
/// count (20 copies of one pose identify 9 of a tracker rig's 45 parameters).
fn repeated_poses(poses: &[crate::model::poses::Pose], report: &Report) -> Option<String> {
    let mut distinct: Vec<Vec<u64>> = poses
        .iter()
        .map(|q| q.iter().map(|v| v.to_bits()).collect())
        .collect();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() == poses.len() {
        return None;
    }
    let largest = report.splits.iter().max_by_key(|s| s.calibration_poses);
    let rank = largest.map_or(String::new(), |s| {
        let a = &s.identifiability;
        format!(
            "; the largest calibration set identifies {} of {} parameters, the rest held at nominal",
            a.rank,
            a.names.len()
        )
    });
    Some(format!(
        "{} of the {} measured poses repeat another exactly ({} distinct): repeated poses add readings, not geometry{rank}",
        poses.len() - distinct.len(),
        poses.len(),
        distinct.len()
    ))
}

/// The settings a replay honours (with what lies under them): the
/// identification's. Every other key set up the bench that took the readings.
const REPLAYABLE: &[&str] = &[
    "name",
    "description",
    "identification",
    "robot.joint_map",
    "outputs.export",
];

/// Refuses an override (`--set`) a replay cannot honour, naming the key and
/// why: the readings were taken on the log's robot and rig by its bench, and
/// cannot be replayed onto others; applied, such a key would be ignored.
fn refuse_unreplayable(overrides: &[String], log: &Log) -> Result<()> {
    for item in overrides {
        let key = item
            .split_once('=')
            .map_or(item.as_str(), |(k, _)| k)
            .trim();
        let honoured = REPLAYABLE.iter().any(|p| {
            key.strip_prefix(p)
                .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
        });
        if honoured {
            continue;
        }
        let model = &log.model;
        let why = match key.split('.').next().unwrap_or(key) {
            "robot" => format!(
                "the log's readings were taken with robot `{}` and cannot be replayed onto another",
                model.robot.name
            ),
            "rig" if key == "rig.compensation" => {
                "the log holds the raw readings; a replay compensates them with a table given as --compensation".into()
            }
            "rig" => format!(
                "the log's readings were taken on rig `{}` and cannot be replayed onto another rig or other sensors",
                model.rig.name
            ),
            _ => "it sets up the bench (truth, physics, poses, seed, …) that took the readings, and a log holds the readings only".into(),
        };
        return Err(Error::input(format!(
            "a replay cannot honour `{key}`: {why}; a replay sets only {} (run the scenario with this setting instead)",
            REPLAYABLE
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .with_place(format!("override `{item}`")));
    }
    Ok(())
}

/// The log's joints are the model's through the joint map the import used
/// (its recorded scenario's, else the robot asset's); a replay whose
/// scenario names another map gets the poses through that one instead, and
/// the calibrated robot records it.
/// A map of another joint count than the log's robot is refused, named
/// where it was given (`overrides` on `wanted`).
fn remap_joints(
    replay: &mut Replay,
    recorded: &scenario::Loaded,
    wanted: &scenario::Loaded,
    overrides: &[String],
) -> Result<()> {
    let robot = &replay.log.model.robot;
    for (loaded, set) in [(recorded, &[] as &[String]), (wanted, overrides)] {
        if let Some(m) = &loaded.scenario.robot.joint_map {
            m.check_joints(robot)
                .map_err(|e| joint_map_error(e, loaded, set))?;
        }
    }
    let asset = replay.log.model.robot.joint_map.clone();
    let used = recorded.scenario.robot.joint_map.clone().or(asset);
    let want = wanted.scenario.robot.joint_map.clone().or(used.clone());
    if used != want {
        for q in replay.poses.iter_mut() {
            let j = used.as_ref().map_or(*q, |m| m.to_controller(q));
            *q = want.as_ref().map_or(j, |m| m.to_model(&j));
        }
        replay.warnings.push(format!(
            "the log's joints were recorded through the joint map {}; this replay uses {}",
            used.as_ref()
                .map_or("(none)".into(), |m| format!("{:?}", m.entries())),
            want.as_ref()
                .map_or("(none)".into(), |m| format!("{:?}", m.entries()))
        ));
    }
    replay.log.model.robot.joint_map = want;
    Ok(())
}

/// The log's nominal rig at home and at its first pose, wires straight: a
/// log holds no truth and no bench, so no wire is judged.
fn rig_figure(replay: &Replay) -> crate::report::Figure {
    use crate::report::picture::{self, Posed};
    let model = &replay.log.model;
    let x = model.nominal_params();
    let posed = |label: String, q: crate::model::poses::Pose, faint: bool| Posed {
        label,
        q,
        wires: picture::straight_wires(model, &x, &q),
        faint,
        reasons: Vec::new(),
    };
    let mut poses = vec![posed("home (nominal)".into(), model.rig.home, true)];
    poses.extend(
        replay
            .poses
            .first()
            .map(|q| posed("the log's first pose (nominal)".into(), *q, false)),
    );
    crate::report::Figure {
        file: picture::FILE,
        caption: "The log's rig and robot, nominal geometry, front and top views: at home (outline) and at the first logged pose".into(),
        svg: picture::svg(
            &format!("Rig `{}` with robot `{}` (nominal geometry)", model.rig.name, model.robot.name),
            model,
            &x,
            &poses,
        ),
    }
}

/// What `wirecal import` takes.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions<'a> {
    /// The robot asset (a built-in name, a TOML or a URDF file); `None`: the scenario's `robot.asset`.
    pub robot: Option<&'a str>,
    /// How a URDF robot is read (`--tip`, `--package-path`); the scenario's when empty.
    pub urdf: Option<crate::model::urdf::UrdfOptions>,
    /// The rig asset; `None`: the scenario's `rig.asset`.
    pub rig: Option<&'a str>,
    /// A scenario file for the settings the log records (`identification`,
    /// `robot.joint_map`), which `wirecal replay` then uses.
    pub scenario: Option<&'a Path>,
    /// `key=value` overrides on it (`--set`).
    pub set: &'a [String],
    /// A wire rig's sensors used (its first N; default all).
    pub sensors: Option<usize>,
    /// A wire rig's encoder resolution, m per count (default the rig's).
    pub resolution: Option<f64>,
    /// A tracker points file's column names, when it has no header line.
    pub columns: Option<&'a [String]>,
    /// Where a ROS 2 bag holds the joints, the wires and the tracker (docs/ros2.md);
    /// `None`: the default topics.
    pub bag: Option<&'a crate::log::ros2::Topics>,
}

/// What an import wrote.
#[derive(Debug, Clone, PartialEq)]
pub enum Imported {
    /// A wire rig's samples.
    Wires(crate::log::import::ImportSummary),
    /// A tracker's points.
    Points(crate::log::points_csv::PointsSummary),
    /// A ROS 2 bag's poses.
    Bag(crate::log::ros2::BagImport),
}

/// `wirecal import DATA --robot R --rig G [--scenario FILE] [--set K=V]… -o LOG`:
/// a real rig's CSV (wire counts, or a tracker's points with a tracker rig)
/// as a log, with the scenario's settings recorded in it for the replay,
/// the controller's joints taken to the model's by `robot.joint_map`.
///
/// The log is written beside `out` under a temporary name and renamed into
/// place when whole: a failure (a full disk) leaves no partial log, and an
/// earlier `out` stands.
pub fn import(csv: &Path, out: &Path, opts: &ImportOptions) -> Result<Imported> {
    let name = out
        .file_name()
        .map_or_else(|| "import".into(), |n| n.to_string_lossy().into_owned());
    let tmp = out.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    // Removed by a signal's clean-up too (`staging::abandon`).
    crate::study::staging::hold(&tmp);
    let done = match import_into(csv, &tmp, opts) {
        Ok(imported) => std::fs::rename(&tmp, out)
            .map(|()| imported)
            .map_err(|e| Error::io(out, e)),
        // Named by the file the user gave, not the temporary one; a write
        // that failed without a file (the MCAP writer's) is the log's.
        Err(e) => Err(match e.kind() {
            ErrorKind::Io | ErrorKind::Output => e.file_renamed(&tmp, out).in_file(out),
            _ => e.file_renamed(&tmp, out),
        }),
    };
    crate::study::staging::release(&tmp);
    done
}

/// [`import`] into `out` as it is named.
fn import_into(csv: &Path, out: &Path, opts: &ImportOptions) -> Result<Imported> {
    let loaded = match opts.scenario {
        // The scenario's robot is the import's: its bench settings are checked against it.
        Some(p) if opts.robot.is_none() => scenario::load(Some(p), opts.set, None)?,
        // Another robot is imported: the scenario gives settings only, as a log's does.
        Some(p) => settings_of(p, opts.set)?,
        None => scenario::load_with(
            PathBuf::from("<import>"),
            "name = \"import\"\n".into(),
            opts.set,
            None,
        )?,
    };
    let s = &loaded.scenario;
    let robot_name = opts
        .robot
        .map_or_else(|| loaded.asset(&s.robot.asset), str::to_string);
    let rig_name = opts
        .rig
        .map_or_else(|| loaded.asset(&s.rig.asset), str::to_string);
    let urdf = opts.urdf.clone().unwrap_or_else(|| loaded.urdf_options());
    let (robot_src, rig_src) = asset_sources(&robot_name, &rig_name)?;
    let mut robot = crate::model::robot::Robot::from_source(&robot_src, &urdf)?;
    if let Some(m) = &s.robot.joint_map {
        m.check_joints(&robot)
            .map_err(|e| joint_map_error(e, &loaded, opts.set))?;
        robot.joint_map = Some(m.clone());
    }
    let full = crate::model::rig::Rig::parse(&rig_src)?;
    let tracker = full.tracker.is_some();
    if tracker && (opts.sensors.is_some() || opts.resolution.is_some()) {
        return Err(Error::input(format!(
            "rig `{}` is a laser-tracker rig: a sensor count and a resolution are for wire rigs",
            full.name
        ))
        .with_place(if opts.sensors.is_some() {
            "sensors"
        } else {
            "resolution"
        }));
    }
    if !tracker && opts.columns.is_some() {
        return Err(Error::input(format!(
            "rig `{}` is a wire rig: column names are for a tracker's points file",
            full.name
        ))
        .with_place("columns"));
    }
    // The log's scenario: the settings as given, the assets as imported.
    let text = recorded_scenario(&loaded.text, &robot_name, &rig_name)?;
    if crate::log::ros2::is_mcap_file(csv)? {
        let n = if tracker {
            0
        } else {
            opts.sensors.unwrap_or(full.sensors.len())
        };
        let rig = if tracker { full } else { full.with_sensors(n)? };
        let resolution = opts.resolution.unwrap_or(rig.hardware.resolution());
        let map = robot.joint_map.clone();
        let model = crate::model::Model::try_new(robot, rig)?;
        let mut meta =
            RunMetadata::new(Origin::Import, &robot_src, &rig_src, n, 1.0).with_urdf_options(&urdf);
        meta.scenario = text;
        let topics = opts.bag.cloned().unwrap_or_default();
        let to_model = |j: &crate::model::poses::Pose| map.as_ref().map_or(*j, |m| m.to_model(j));
        return crate::log::ros2::import_bag(
            csv, out, &model, &meta, &topics, resolution, &to_model,
        )
        .map(Imported::Bag);
    }
    if tracker {
        let model = crate::model::Model::try_new(robot, full)?;
        let job = crate::log::points_csv::PointsImport {
            model: &model,
            robot: &robot_src,
            urdf: &urdf,
            rig: &rig_src,
            scenario: &text,
            columns: opts.columns,
        };
        return crate::log::points_csv::import(csv, out, &job).map(Imported::Points);
    }
    let n = opts.sensors.unwrap_or(full.sensors.len());
    let rig = full.with_sensors(n)?;
    let resolution = opts.resolution.unwrap_or(rig.hardware.resolution());
    let model = crate::model::Model::try_new(robot, rig)?;
    let mut meta =
        RunMetadata::new(Origin::Import, &robot_src, &rig_src, n, 1.0).with_urdf_options(&urdf);
    meta.scenario = text;
    crate::log::import::import_model(csv, out, &model, &meta, resolution).map(Imported::Wires)
}

/// The scenario file at `path` with `overrides`, for its settings only: its
/// per-joint physics are not resolved against its own robot (another's
/// poses are read with it).
fn settings_of(path: &Path, overrides: &[String]) -> Result<scenario::Loaded> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    scenario::load_with(path.to_path_buf(), text, overrides, None)
}

/// A scenario's `robot.joint_map` refused for its robot, named where it was
/// given: the override that set it (`overrides`), else the scenario file's key.
fn joint_map_error(e: Error, loaded: &scenario::Loaded, overrides: &[String]) -> Error {
    let key = "robot.joint_map";
    let set = overrides
        .iter()
        .rev()
        .find(|o| o.split_once('=').is_some_and(|(k, _)| k.trim() == key));
    match set {
        Some(o) => e.with_place(format!("override `{o}`")),
        None => crate::model::assets::with_location(e.context_at(&loaded.path, key), &loaded.text),
    }
}

/// The scenario `text` with `robot.asset` and `rig.asset` set to what was imported.
fn recorded_scenario(text: &str, robot: &str, rig: &str) -> Result<String> {
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| Error::input(format!("the scenario: {e}")))?;
    doc["robot"]["asset"] = toml_edit::value(robot);
    doc["rig"]["asset"] = toml_edit::value(rig);
    Ok(doc.to_string())
}
