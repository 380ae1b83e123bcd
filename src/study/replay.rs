//! `wirecal replay`: a log read back, windowed and identified as a run is.

use crate::error::{Error, Result};
use crate::identify::Estimator;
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
    let path = PathBuf::from(format!("{}#scenario", file.display()));
    let text = if log.metadata.scenario.trim().is_empty() {
        "name = \"replay\"\n"
    } else {
        &log.metadata.scenario
    };
    Ok(scenario::load_text(&path, text)?.scenario)
}

/// Identifies from a replay exactly as a run does from its visits (the
/// scenario's splits and priority, the logged truth for the pose errors),
/// with the estimators `estimators`.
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
        return Err(with_log_warnings(
            Error::unidentifiable(
                "no stationary window was found in the joint motion: expected dwells where the joint encoders hold still",
            )
            .in_file(&replay.log.file),
            replay,
        ));
    }
    let mut spec = pipeline::calibration_spec(scenario, model, replay.poses.len());
    spec.estimators = estimators.to_vec();
    let splits = calibrate::calibrate(
        model,
        &replay.poses,
        &replay.readings,
        &spec,
        replay.log.truth.as_ref(),
    )
    .map_err(|e| with_log_warnings(e, replay))?;
    let mut report = Report::new(model, "log", replay.poses.len(), splits)?;
    report.infeasible = unmeasured(&replay.log);
    Ok(report)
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
                q: before
                    .checked_sub(1)
                    .map_or([f64::NAN; 6], |i| log.samples[i].q),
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
pub fn replay_command_with(
    log: &Path,
    estimator: Estimator,
    compensation: Option<&Path>,
    out: &Path,
) -> Result<(Report, ReplayInfo)> {
    let opts = WindowOptions::default();
    let mut replay = replay_file(log, &opts)?;
    if let Some(file) = compensation {
        let table = crate::sensor::compensation::Compensation::load(file)?;
        let applied =
            crate::sensor::compensation::apply(&replay.log.model, &table, &mut replay.readings)
                .map_err(|e| e.in_file(file))?;
        replay.warnings.extend(applied.warnings());
    }
    let scenario = scenario_of(&replay.log, log)?;
    let recorded = scenario
        .rig
        .compensation
        .as_deref()
        .filter(|c| *c != "none");
    if let (Some(c), None) = (recorded, compensation) {
        replay.warnings.push(format!(
            "the run that recorded this log compensated its readings (rig.compensation = \"{c}\"); \
             this replay identifies from the raw readings, so its figures differ from the run's \
             (pass --compensation with the run's compensation.toml to reproduce them)"
        ));
    }
    let mut report = calibrate_replay(&replay, &scenario, &[estimator])?;
    if let Some(file) = compensation {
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
        window_options: opts,
        windows: replay.windows.clone(),
        warnings: replay.warnings.clone(),
    };
    let json = serde_json::to_string_pretty(&info)
        .map_err(|e| Error::output("JSON encoding failed", e))?;
    let p = out.join("replay.json");
    std::fs::write(&p, json + "\n").map_err(|e| Error::io(&p, e))?;
    Ok((report, info))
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
