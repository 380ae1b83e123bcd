//! One direction of flow: scenario → truth → bench → readings → calibration →
//! report. A sweep runs that flow per configuration and trial, in parallel.

use crate::bench::characterise;
use crate::bench::iso9283::Iso9283;
use crate::bench::{Bench, RouteCounts, Sample, Simulation, Visit};
use crate::design::plan::NominalRig;
use crate::error::{Error, Result};
use crate::identify::calibrate::{CalibrationSpec, Split};
use crate::identify::{Estimator, NewtonOptions};
use crate::log::background::Background;
use crate::log::{
    self, Log, McapSink, MemoryLog, Origin, Recorder, RunMetadata, Sink, WindowOptions,
    write_bench_run,
};
use crate::model::Model;
use crate::model::assets;
use crate::model::poses::{self, Pose};
use crate::model::rig::{Rig, SensorHardware};
use crate::report::Report;
use crate::seeds::Seeds;
use crate::sensor::compensation::{self, Compensation};
use crate::study::scenario::{Loaded, RigSpec, RouteChoice, Scenario};
use crate::truth::Truth;
use serde::{Deserialize, Serialize};
use std::io::{Cursor, Seek, Write};
use std::path::Path;

/// The nominal model a scenario (or one sweep configuration) describes.
/// The scenario's priority is checked against it here, before anything is
/// simulated: a parameter it names must be one of the model's.
pub fn model(loaded: &Loaded, rig: &RigSpec) -> Result<Model> {
    let robot = loaded.robot()?;
    let mut r = Rig::load(&loaded.asset(&rig.asset))?;
    if let Some(n) = rig.sensors {
        r = r.with_sensors(n).map_err(|e| e.in_file(&loaded.path))?;
    }
    if r.tracker.is_some() {
        // Its instrument's figures are the asset's [tracker.hardware]; it has
        // no drums to characterise.
        let wired = [
            rig.hardware.as_ref().map(|_| "hardware"),
            rig.compensation
                .as_deref()
                .filter(|c| *c != "none")
                .map(|_| "compensation"),
        ];
        if let Some(key) = wired.into_iter().flatten().next() {
            return Err(Error::input(format!(
                "rig `{}` is a laser-tracker rig: `{key}` is for wire sensors; expected none (the tracker's figures are its asset's [tracker.hardware])",
                r.name
            ))
            .in_file(&loaded.path));
        }
    }
    if let Some(overrides) = &rig.hardware {
        r.hardware = hardware_with(&r.hardware, overrides, &loaded.path)?;
    }
    let model = Model::try_new(robot, r).map_err(|e| e.in_file(&loaded.path))?;
    loaded
        .scenario
        .identification
        .priority
        .tiers(&model)
        .map_err(|e| {
            let e = e
                .in_file(&loaded.path)
                .with_place("identification.priority");
            assets::with_location(e, &loaded.text)
        })?;
    Ok(model)
}

/// The rig's sensor hardware with a scenario's `[rig.hardware]` fields laid over it.
fn hardware_with(
    base: &SensorHardware,
    overrides: &toml::Table,
    scenario: &std::path::Path,
) -> Result<SensorHardware> {
    let mut table = toml::Table::try_from(base).map_err(|e| Error::output("rig.hardware", e))?;
    for (k, v) in overrides {
        table.insert(k.clone(), v.clone());
    }
    let hw: SensorHardware = table.try_into().map_err(|e: toml::de::Error| {
        Error::at(scenario, "rig.hardware", e.message().to_string()).with_underlying(e)
    })?;
    hw.validate(scenario, "rig.hardware")?;
    Ok(hw)
}

/// Draws the truth and the poses, and visits them on the bench.
/// `sink` sees every sample of every visit (for the recorder and the viewer).
pub fn simulate(
    scenario: &Scenario,
    model: Model,
    seed: u64,
    sink: &mut dyn FnMut(&crate::bench::Sample),
) -> Result<Simulation> {
    let poses = pose_set(scenario, &model, Seeds::from_master(seed).poses)?;
    let first = first_block(scenario, poses.len());
    simulate_poses(scenario, model, seed, &poses, first, sink)
}

/// How many of `n` poses of [`pose_set`] come before its control poses
/// (all of them without `[poses] file`): each block is routed on its own.
fn first_block(scenario: &Scenario, n: usize) -> usize {
    match scenario.poses.file {
        Some(_) => n.saturating_sub(scenario.poses.control),
        None => n,
    }
}

/// The poses a scenario visits: its `[poses] file` grid followed by
/// `control` poses drawn in the workspace, or `count` drawn poses (see
/// `draw_poses`).
pub fn pose_set(scenario: &Scenario, model: &Model, seed: u64) -> Result<Vec<Pose>> {
    pose_set_for(scenario, &[model], seed)
}

/// [`pose_set`] for runs of the same poses on each of `models` (a
/// comparison): the workspace is the first's, and a drawn pose must be
/// reachable on every one.
pub(crate) fn pose_set_for(scenario: &Scenario, models: &[&Model], seed: u64) -> Result<Vec<Pose>> {
    let spec = &scenario.poses;
    let Some(first) = models.first() else {
        return Err(Error::input("a pose set needs a model to draw for"));
    };
    match &spec.file {
        Some(file) => {
            let mut poses =
                crate::design::plan::grid::read(std::path::Path::new(file), &first.robot)?;
            poses.extend(draw_poses(
                scenario,
                models,
                spec.control,
                seed,
                "poses.control",
            )?);
            Ok(poses)
        }
        None => draw_poses(scenario, models, spec.count, seed, "poses.count"),
    }
}

/// Whether the scenario's route is planned on the nominal model:
/// `route = "planned"` and the bench checks its moves.
fn plans_route(scenario: &Scenario) -> bool {
    let p = &scenario.physics;
    scenario.poses.route == RouteChoice::Planned && p.check_moves && p.moves
}

/// `n` poses drawn uniformly in the first model's workspace from `seed`.
/// When the route is planned (`route = "planned"` with the moves checked),
/// the draw goes on until `n` poses pass the planner's rule from home on
/// every model's nominal rig ([`crate::design::plan::route::reachable`], at
/// most `n × REACH_DRAWS` candidates), so the route refuses none; too few
/// is an error at `key`. Otherwise the draw is [`poses::uniform`]'s.
pub(crate) fn draw_poses(
    scenario: &Scenario,
    models: &[&Model],
    n: usize,
    seed: u64,
    key: &str,
) -> Result<Vec<Pose>> {
    use crate::design::plan::route::{self, REACH_DRAWS};
    let Some(first) = models.first() else {
        return Err(Error::input("a pose draw needs a model to draw for"));
    };
    let ranges = &first.rig.workspace;
    if !plans_route(scenario) {
        return Ok(poses::uniform(ranges, n, seed));
    }
    let rigs: Vec<NominalRig> = models
        .iter()
        .map(|m| NominalRig::new(m, &scenario.physics))
        .collect::<Result<_>>()?;
    let homes: Vec<(&NominalRig, Pose)> = rigs
        .iter()
        .zip(models)
        .map(|(r, m)| (r, m.rig.home))
        .collect();
    let approach = scenario.poses.one_sided();
    route::reachable(
        &homes,
        poses::uniform_stream(ranges, seed),
        n,
        approach.as_ref(),
    )
        .map(|(poses, _)| poses)
        .map_err(|short| {
            // None at all is a robot on a rig placed for another (a URDF on the default rig).
            let hint = if short.passed == 0 {
                "; none at all: is the rig made for this robot? `wirecal design-rig isotropic --robot ROBOT --pose HOME_DEG` places one about its home (docs/design.md, assets/rigs/ur5e-isotropic.toml)"
            } else {
                ""
            };
            Error::infeasible(format!(
                "expected {n} poses whose straight joint path from home keeps the wires untangled on the nominal model (route = \"planned\" with physics.check_moves), found {} of the {} candidates drawn ({REACH_DRAWS} per pose asked for); ask for fewer, or set poses.route = \"draw\" to visit drawn poses as they come{hint}",
                short.passed, short.drawn
            ))
            .with_place(key)
        })
}

/// As [`simulate`], visiting `poses` instead of the scenario's: the first
/// `first` of them, then the rest, each block routed in turn (see
/// [`route`]), so the visits of each block stay together.
pub(crate) fn simulate_poses(
    scenario: &Scenario,
    model: Model,
    seed: u64,
    poses: &[Pose],
    first: usize,
    sink: &mut dyn FnMut(&crate::bench::Sample),
) -> Result<Simulation> {
    let truth = draw_truth(scenario, &model, seed);
    visit_poses(
        scenario,
        model,
        truth,
        seed,
        (poses, first),
        sink,
        &mut |_| {},
    )
}

/// The route the scenario's bench drives through `poses` (the first
/// `first`, then the rest), as steps on indices into `poses`: the
/// scenario's `[poses] route`, planned on the nominal model only.
pub fn route(
    scenario: &Scenario,
    model: &Model,
    poses: &[Pose],
    first: usize,
) -> Result<crate::design::plan::route::Route> {
    use crate::design::plan::route::{self, Route, Step};
    let approach = scenario.poses.one_sided();
    let draw = || {
        let ranges = model.robot.ranges();
        Route {
            steps: (0..poses.len())
                .map(|pose| Step::Drive {
                    pose,
                    via: approach
                        .iter()
                        .map(|a| a.pre_pose(&poses[pose], &ranges))
                        .collect(),
                    detour: false,
                })
                .collect(),
        }
    };
    if !plans_route(scenario) {
        return Ok(draw());
    }
    let rig = NominalRig::new(model, &scenario.physics)?;
    let home = model.rig.home;
    let first = first.min(poses.len());
    let approach = approach.as_ref();
    let mut out = route::plan(&rig, &home, &home, &poses[..first], approach);
    let start = out
        .steps
        .iter()
        .rev()
        .find_map(|s| match s {
            Step::Drive { pose, .. } => Some(poses[*pose]),
            Step::Refuse { .. } => None,
        })
        .unwrap_or(home);
    let rest = route::plan(&rig, &home, &start, &poses[first..], approach);
    out.steps.extend(rest.steps.into_iter().map(|s| match s {
        Step::Drive { pose, via, detour } => Step::Drive {
            pose: pose + first,
            via,
            detour,
        },
        Step::Refuse { pose, reasons } => Step::Refuse {
            pose: pose + first,
            reasons,
        },
    }));
    Ok(out)
}

/// The truth of a scenario's bench run with master seed `seed`.
fn draw_truth(scenario: &Scenario, model: &Model, seed: u64) -> Truth {
    Truth::draw(
        model,
        &scenario.truth.perturbation(),
        Seeds::from_master(seed).truth,
    )
}

/// As [`simulate_poses`] with the truth drawn, `poses` and the length of
/// their first block; `on_visit` hears of each visit as it ends.
fn visit_poses(
    scenario: &Scenario,
    model: Model,
    truth: Truth,
    seed: u64,
    (poses, first): (&[Pose], usize),
    sink: &mut dyn FnMut(&crate::bench::Sample),
    on_visit: &mut dyn FnMut(&Visit),
) -> Result<Simulation> {
    use crate::design::plan::route::Step;
    let route = route(scenario, &model, poses, first)?;
    let counts = RouteCounts {
        refused: route.refused(),
        detours: route.detours(),
        reordered: route.reordered(),
    };
    let mut bench = Bench::new(
        &model,
        &truth,
        &scenario.physics,
        Seeds::from_master(seed).bench,
    )?;
    let mut visits = Vec::with_capacity(poses.len());
    for step in route.steps {
        let v = match step {
            Step::Drive { pose, via, .. } => bench.visit_through(&via, &poses[pose], sink)?,
            Step::Refuse { pose, reasons } => bench.refuse(&poses[pose], reasons),
        };
        on_visit(&v);
        visits.push(v);
    }
    Ok(Simulation {
        steps: bench.steps(),
        sim_time: bench.time(),
        model,
        truth,
        visits,
        route: counts,
    })
}

/// What a scenario's calibration runs for `model` with `measured` poses.
pub fn calibration_spec(scenario: &Scenario, model: &Model, measured: usize) -> CalibrationSpec {
    let id = &scenario.identification;
    CalibrationSpec {
        // A split larger than what could be measured shrinks to all measured poses.
        splits: {
            let mut s: Vec<usize> = id.splits.iter().map(|&n| n.min(measured)).collect();
            s.dedup();
            s
        },
        estimators: id.algorithms.clone(),
        priority: id.priority.clone(),
        rtol: id.rtol,
        // The bench's prior is its truth's spread, unless the scenario states one.
        prior_sigma: Some(scenario.prior().sigmas(model)),
        // The user's reading σ, else the pilot fit's residual σ: the
        // readings' own scatter, robot included (rounding on an ideal bench).
        noise_sigma: id.noise_mm.map(|n| n * 1e-3),
        newton: NewtonOptions {
            max_iterations: id.max_iterations,
            ..NewtonOptions::default()
        },
        sensor_gain: id.sensor_gain,
        joint_compliance: id.joint_compliance,
    }
}

/// A single run: the simulation, its samples, its log and the report.
pub struct SingleRun {
    /// The bench run.
    pub sim: Simulation,
    /// Every sample the bench yielded.
    pub samples: Vec<Sample>,
    /// `log.mcap`'s bytes.
    pub log: Vec<u8>,
    /// The report.
    pub report: Report,
    /// What reading the log back warned of.
    pub warnings: Vec<String>,
    /// The compensation table applied to the readings, if any (the log
    /// keeps the raw readings: replay with this table gives the same numbers).
    pub compensation: Option<Compensation>,
}

/// What [`run_single`] is doing, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The bench starts visit `n` (the zeroing visit is 0).
    Visit(usize),
    /// The bench is done: the log is read back, the sensors characterised
    /// (when the rig compensates them) and the model identified.
    Identifying,
}

/// Simulates a scenario, records the run to MCAP, and identifies from that
/// log read back exactly as `wirecal replay` reads it, so a replay of the
/// log gives the same numbers. `log_path` only names the log in messages;
/// `on_stage` hears of each [`Stage`] as it starts.
pub fn run_single(
    loaded: &Loaded,
    log_path: &std::path::Path,
    on_stage: &mut dyn FnMut(Stage),
) -> Result<SingleRun> {
    run_single_observed(loaded, log_path, on_stage, &mut |_| {})
}

/// What a bench run hands on as it happens, besides its log (to the Rerun
/// recording, so that it is written while the bench runs).
// Read by the Rerun recording only.
#[cfg_attr(not(feature = "viz"), allow(dead_code))]
#[derive(Debug, Clone, Copy)]
pub(crate) enum Observed<'a> {
    /// The model and the drawn truth, before the first sample.
    Start(&'a Model, &'a Truth),
    /// A sample, in the bench's order.
    Sample(&'a Sample),
    /// A visit, once it has ended.
    Visit(&'a Visit),
}

/// [`run_single`], handing `observe` the truth, then each sample and
/// visit as the bench makes them.
pub(crate) fn run_single_observed(
    loaded: &Loaded,
    log_path: &std::path::Path,
    on_stage: &mut dyn FnMut(Stage),
    observe: &mut dyn FnMut(Observed<'_>),
) -> Result<SingleRun> {
    let s = &loaded.scenario;
    let model = model(loaded, &s.rig)?;
    let poses = pose_set(s, &model, Seeds::from_master(s.seed).poses)
        .map_err(|e| e.in_file(&loaded.path))?;
    run_on(loaded, &s.rig, model, &poses, log_path, on_stage, observe)
}

/// [`run_single`] on `rig` (whose model is `model`) at the commanded
/// `poses`: the truth drawn from the scenario's seed, the bench run with its
/// log encoded beside it (and each event handed to `observe`), and the
/// identification from that log.
pub(crate) fn run_on(
    loaded: &Loaded,
    rig: &RigSpec,
    model: Model,
    poses: &[Pose],
    log_path: &std::path::Path,
    on_stage: &mut dyn FnMut(Stage),
    observe: &mut dyn FnMut(Observed<'_>),
) -> Result<SingleRun> {
    let s = &loaded.scenario;
    let truth = draw_truth(s, &model, s.seed);
    observe(Observed::Start(&model, &truth));
    // Both bench callbacks hand events on.
    let observe = std::cell::RefCell::new(observe);
    // The log is encoded on its own thread while the bench runs.
    let rec = Recorder::with_sink(
        McapSink::new(Cursor::new(Vec::new()), true)?,
        &metadata_for(loaded, rig, &model)?,
    )?;
    let recorder = Background::start(rec, truth.params.clone());
    let mut visit = None;
    let sim = visit_poses(
        s,
        model,
        truth,
        s.seed,
        (poses, first_block(s, poses.len())),
        &mut |x| {
            if visit != Some(x.visit) {
                visit = Some(x.visit);
                on_stage(Stage::Visit(x.visit));
            }
            (observe.borrow_mut())(Observed::Sample(x));
            recorder.sample(x)
        },
        &mut |v| {
            (observe.borrow_mut())(Observed::Visit(v));
            recorder.visit(v)
        },
    );
    // The recorder's thread ends either way; the bench's error comes first.
    let recorded = recorder.finish();
    let sim = sim?;
    let (log, samples) = recorded?;
    let log = log.into_inner();
    on_stage(Stage::Identifying);
    let run = identify_log(
        loaded,
        rig,
        &sim,
        s.seed,
        log::read_log(&log, log_path)?,
        s,
        &s.identification.algorithms,
    )?;
    Ok(SingleRun {
        sim,
        samples,
        log,
        report: run.report,
        warnings: run.replay.warnings,
        compensation: run.compensation.map(|(_, table)| table),
    })
}

/// A bench run identified from its log.
pub(crate) struct Identified {
    /// The log turned into identification data.
    pub replay: log::Replay,
    /// The report, with the infeasible visits and where the readings came from.
    pub report: Report,
    /// The compensation applied to the readings, if any: its label and table.
    pub compensation: Option<(String, Compensation)>,
}

/// The one path from a bench run's log to its report, for runs, sweep
/// trials and grid trials alike: the log's stationary windows, the
/// compensation `rig` asks for (see [`compensate`]), and the identification
/// with `scenario`'s settings and the estimators `methods`.
pub(crate) fn identify_log(
    loaded: &Loaded,
    rig: &RigSpec,
    sim: &Simulation,
    seed: u64,
    log: Log,
    scenario: &Scenario,
    methods: &[Estimator],
) -> Result<Identified> {
    let mut replay = log::windows(log, &WindowOptions::default());
    let compensation = compensate(loaded, rig, sim, seed, &mut replay)?;
    if replay.poses.is_empty() && sim.visits.iter().all(|v| v.readings().is_none()) {
        return Err(Error::unidentifiable(format!(
            "no pose could be measured: every visit was infeasible ({})",
            infeasible_summary(&sim.infeasible())
        )));
    }
    let mut report = crate::study::replay::calibrate_replay(&replay, scenario, methods)?;
    report.source = match &compensation {
        Some((c, _)) => format!("simulation, readings compensated ({c})"),
        None => "simulation".into(),
    };
    report.infeasible = sim.infeasible();
    report.route = Some(sim.route);
    Ok(Identified {
        replay,
        report,
        compensation,
    })
}

/// The commonest reasons of infeasible visits, with how many visits each stopped
/// (a failed run's output folder, and its log, are not kept: the error says why).
fn infeasible_summary(visits: &[crate::bench::InfeasiblePose]) -> String {
    let mut counts: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for v in visits {
        for r in &v.reasons {
            *counts.entry(r.as_str()).or_default() += 1;
        }
    }
    let mut by_count: Vec<(&str, usize)> = counts.into_iter().collect();
    by_count.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let shown: Vec<String> = by_count
        .iter()
        .take(5)
        .map(|(r, n)| format!("{n} of {} visits: {r}", visits.len()))
        .collect();
    let more = by_count.len().saturating_sub(shown.len());
    format!(
        "{}{}",
        shown.join("; "),
        if more > 0 {
            format!("; and {more} other distinct reasons (lengths and angles differ by visit)")
        } else {
            String::new()
        }
    )
}

/// The ISO 9283 test of a scenario's true robot (`truth`, drawn from the
/// scenario's seed) on its physics, with its own noise stream; `quick` runs
/// `iso9283.quick_cycles`.
pub(crate) fn iso9283(
    loaded: &Loaded,
    model: &Model,
    truth: &Truth,
    quick: bool,
) -> Result<Iso9283> {
    let s = &loaded.scenario;
    crate::bench::iso9283::measure(
        model,
        truth,
        &s.physics,
        Seeds::from_master(s.seed).iso,
        s.iso9283.cycles(quick),
        s.iso9283.approach_mm * 1e-3,
    )
}

/// [`iso9283`] of the true robot that [`run_single`] draws (the same
/// truth, from the scenario's seed), so it can run beside the run.
pub(crate) fn iso9283_of_run(loaded: &Loaded, model: &Model, quick: bool) -> Result<Iso9283> {
    let s = &loaded.scenario;
    iso9283(loaded, model, &draw_truth(s, model, s.seed), quick)
}

/// What the registration on the bench gives a run: the figure as a user
/// gets it, and the target test (`[targets]`; `None` when off).
pub(crate) struct UserTest {
    /// The figure as a user gets it.
    pub registered: crate::bench::registered::RegisteredFigure,
    /// The target test.
    pub targets: Option<crate::bench::targets::TargetTest>,
}

/// Separates the user's pointing errors from the touch-up points' draw.
const POINTING_STREAM: u64 = 0x7041_4E71_0000_0001;

/// The robot as a user gets it, from a scenario's run (see
/// [`crate::bench::registered`]): on a fresh bench of the true robot of
/// `sim` (the targets' noise stream), the touch-ups of `[registration]`,
/// the nominal, the exported ([`Report::exported_run`]) and the true
/// geometry registered on them, their tool
/// errors over the run's calibration and control poses, and then, when the
/// scenario has `[targets]`, the target test on the same bench (target
/// poses drawn in the rig's workspace from their own stream; `quick`
/// visits `targets.quick_count`). `None` when the report has no estimate.
pub(crate) fn user_test(
    loaded: &Loaded,
    sim: &Simulation,
    report: &Report,
    quick: bool,
) -> Result<Option<UserTest>> {
    use crate::bench::registered::{Models, Registered, RegisteredFigure, SetErrors};
    use crate::bench::{targets, touch};
    let s = &loaded.scenario;
    let Some((split, run)) = report.exported_run() else {
        return Ok(None);
    };
    let seeds = Seeds::from_master(s.seed);
    let model = &sim.model;
    let spec = s.registration.touch(&s.poses);
    let plan =
        touch::plan(model, &spec, seeds.registration).map_err(|e| e.in_file(&loaded.path))?;
    let mut bench = Bench::new(model, &sim.truth, &s.physics, seeds.targets_bench)?;
    let touches = touch::touch_up(
        &mut bench,
        model,
        &plan,
        &spec,
        seeds.registration ^ POINTING_STREAM,
    )?;
    let x0 = model.nominal_params();
    let params = Models {
        nominal: &x0,
        calibrated: &run.estimate.params,
        floor: &sim.truth.params,
    };
    let registered = Registered::new(model, params, &touches, false)?;
    let at_true = Registered::new(model, params, &touches, true)?;
    // The identifier's poses: the measured visits, in the order visited.
    let measured: Vec<&Visit> = sim
        .visits
        .iter()
        .filter(|v| v.readings().is_some())
        .collect();
    let (cal, ctl) = measured.split_at(split.calibration_poses.min(measured.len()));
    let n = s.targets.count(quick);
    let targets = if n == 0 {
        None
    } else {
        let goals = poses::uniform(&model.rig.workspace, n, seeds.targets);
        Some(targets::measure(
            &mut bench,
            &registered,
            targets::Calibration {
                method: run.method,
                calibration_poses: split.calibration_poses,
            },
            &goals,
            &s.targets.bound(),
            spec.approach.as_ref(),
        )?)
    };
    let figure = RegisteredFigure {
        method: run.method,
        calibration_poses: split.calibration_poses,
        touch: spec,
        registrations: registered.registrations,
        calibration: registered.errors(cal, false),
        control: (!ctl.is_empty()).then(|| registered.errors(ctl, false)),
        // None measured all three ways (every correction refused): no figure.
        targets: targets
            .as_ref()
            .filter(|t| t.corrected > 0)
            .map(|t| SetErrors {
                poses: t.corrected,
                errors: Models {
                    nominal: t.before,
                    calibrated: t.after,
                    floor: t.floor,
                },
            }),
        targets_drawn: targets.as_ref().map_or(0, |t| t.count),
        true_angles: at_true.errors(&measured, true),
        touches,
    };
    Ok(Some(UserTest {
        registered: figure,
        targets,
    }))
}

/// Applies the compensation `rig` asks for to a replay's readings: a table
/// file, or `bench` (the run's true sensors characterised on the slide, with
/// a noise stream of their own from `seed`); `none` (for `--set`) or absent
/// applies nothing. Returns what was applied, if any: a label and the table.
pub(crate) fn compensate(
    loaded: &Loaded,
    rig: &RigSpec,
    sim: &Simulation,
    seed: u64,
    replayed: &mut log::Replay,
) -> Result<Option<(String, Compensation)>> {
    let Some(what) = rig.compensation.as_deref().filter(|w| *w != "none") else {
        return Ok(None);
    };
    let (table, label) = if what == "bench" {
        let results = characterise::all(
            &sim.model,
            &sim.truth,
            &characterise::Protocol::default(),
            Seeds::from_master(seed).bench ^ CHARACTERISATION_STREAM,
            None,
        )?;
        (
            characterise::compensation(&results, "bench"),
            "bench characterisation".to_string(),
        )
    } else {
        let path = std::path::PathBuf::from(loaded.asset(what));
        let table = Compensation::load(&path)
            .map_err(|e| e.context_at(&loaded.path, "rig.compensation"))?;
        (table, path.display().to_string())
    };
    let applied = compensation::apply(&sim.model, &table, &mut replayed.readings)?;
    replayed.warnings.extend(applied.warnings());
    Ok(Some((label, table)))
}

/// What a run would otherwise find only after its simulation: every rig's
/// model builds, the priority names parameters it has, and a compensation
/// table file loads.
pub(crate) fn preflight(loaded: &Loaded) -> Result<()> {
    let s = &loaded.scenario;
    let rigs: Vec<&RigSpec> = match (&s.sweep, &s.compare) {
        (Some(sw), _) => sw.configs.iter().collect(),
        (None, Some(c)) => c.rigs.iter().collect(),
        (None, None) => vec![&s.rig],
    };
    for rig in rigs {
        let model = model(loaded, rig)?;
        s.identification
            .priority
            .tiers(&model)
            .map_err(|e| e.context_at(&loaded.path, "identification.priority"))?;
        if let Some(what) = rig.compensation.as_deref()
            && what != "none"
            && what != "bench"
        {
            Compensation::load(std::path::Path::new(&loaded.asset(what)))
                .map_err(|e| e.context_at(&loaded.path, "rig.compensation"))?;
        }
    }
    Ok(())
}

/// Separates the characterisation's noise from the rig bench's.
pub(crate) const CHARACTERISATION_STREAM: u64 = 0xC4A2_AC7E_0000_0001;

/// The figures of one trial of a sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trial {
    /// Configuration index in the sweep.
    pub config: usize,
    /// Trial index within the configuration.
    pub trial: usize,
    /// Master seed of the trial.
    pub seed: u64,
    /// Measured poses.
    pub poses: usize,
    /// Sensors of the configuration.
    pub sensors: usize,
    /// Per estimator (first split): method label, E_T, E_Spos, E_Srot after (m, m, rad).
    pub after: Vec<TrialFigures>,
    /// E_T before calibration, m.
    pub before_e_t: f64,
    /// E_Spos before calibration (best fit), m.
    pub before_e_spos: f64,
    /// Rank of the identification Jacobian.
    pub rank: usize,
}

/// One estimator's figures in a trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialFigures {
    /// Estimator.
    pub method: Estimator,
    /// E_T on the calibration set, m.
    pub e_t: f64,
    /// E_Spos (best-fit frames), m.
    pub e_spos: f64,
    /// E_Srot (best-fit frames), rad.
    pub e_srot: f64,
}

/// The log a bench run writes, kept in memory: the [`Log`] that
/// [`log::read_log`] gives for the MCAP file of the same run, from the same
/// [`Recorder`], without the encoding (see `MemoryLog`).
pub fn in_memory_log(meta: &RunMetadata, sim: &Simulation, samples: &[Sample]) -> Result<Log> {
    record(MemoryLog::new(Path::new("<memory>")), meta, sim, samples)
}

/// Records a bench run into `sink`: the metadata, then [`write_bench_run`].
/// `samples` are what [`simulate`]'s sink was handed.
pub(crate) fn record<S: Sink>(
    sink: S,
    meta: &RunMetadata,
    sim: &Simulation,
    samples: &[Sample],
) -> Result<S::Output> {
    let mut rec = Recorder::with_sink(sink, meta)?;
    write_bench_run(&mut rec, &sim.truth.params, samples, &sim.visits)?;
    rec.finish()
}

/// The metadata of a scenario's bench run on `rig`: the scenario text as
/// run, the asset texts, versions, the sampling rate and the wire resolution.
pub fn run_metadata(loaded: &Loaded, rig: &RigSpec, sim: &Simulation) -> Result<RunMetadata> {
    metadata_for(loaded, rig, &sim.model)
}

/// [`run_metadata`] from the bench's model, before the run.
fn metadata_for(loaded: &Loaded, rig: &RigSpec, model: &Model) -> Result<RunMetadata> {
    let s = &loaded.scenario;
    let (robot, rig) =
        log::asset_sources(&loaded.asset(&s.robot.asset), &loaded.asset(&rig.asset))?;
    let mut meta = RunMetadata::new(
        Origin::Bench,
        &robot,
        &rig,
        model.n_sensors(),
        s.physics.sample_rate,
    );
    meta = meta.with_urdf_options(&loaded.urdf_options());
    meta.scenario = loaded.text.clone();
    meta.resolution_m = Some(model.rig.hardware.resolution());
    Ok(meta)
}

/// Records a scenario's bench run to MCAP on `w` (see `record`) and returns `w`.
pub fn record_simulation<W: Write + Seek>(
    w: W,
    loaded: &Loaded,
    sim: &Simulation,
    samples: &[Sample],
) -> Result<W> {
    let meta = run_metadata(loaded, &loaded.scenario.rig, sim)?;
    record(McapSink::new(w, true)?, &meta, sim, samples)
}

/// Runs one trial of a sweep configuration: simulate, calibrate, keep the figures.
pub fn trial(loaded: &Loaded, config: usize, trial: usize, seed: u64) -> Result<Trial> {
    let report = trial_report(loaded, config, seed, false)?;
    Ok(figures(
        &report.splits[0],
        config,
        trial,
        seed,
        report.poses,
        report.sensors,
    ))
}

/// The full report of one trial of a sweep configuration (what [`trial`] keeps
/// figures of), with the rig's picture if `picture` (design-rig shows it).
pub(crate) fn trial_report(
    loaded: &Loaded,
    config: usize,
    seed: u64,
    picture: bool,
) -> Result<Report> {
    let sweep = loaded
        .scenario
        .sweep
        .as_ref()
        .ok_or_else(|| Error::input("the scenario has no [sweep]"))?;
    let spec = &sweep.configs[config];
    let model = model(loaded, spec)?;
    let mut samples = Vec::new();
    let sim = simulate(&loaded.scenario, model, seed, &mut |s| {
        samples.push(s.clone())
    })
    .map_err(|e| e.in_file(&loaded.path))?;
    let meta = run_metadata(loaded, spec, &sim)?;
    let log = in_memory_log(&meta, &sim, &samples)?;
    let s = &loaded.scenario;
    let mut report = identify_log(
        loaded,
        spec,
        &sim,
        seed,
        log,
        s,
        &s.identification.algorithms,
    )?
    .report;
    if picture {
        report.figures.push(crate::report::picture::figure(&sim));
    }
    Ok(report)
}

fn figures(
    split: &Split,
    config: usize,
    trial: usize,
    seed: u64,
    poses: usize,
    sensors: usize,
) -> Trial {
    let before = split.runs.first().and_then(|r| r.truth);
    Trial {
        config,
        trial,
        seed,
        poses,
        sensors,
        after: split
            .runs
            .iter()
            .map(|r| TrialFigures {
                method: r.method,
                e_t: r.calibration.rms,
                e_spos: r.truth.map_or(f64::NAN, |t| t.after_aligned.position_rms),
                e_srot: r.truth.map_or(f64::NAN, |t| t.after_aligned.rotation_rms),
            })
            .collect(),
        before_e_t: split.before_calibration.rms,
        before_e_spos: before.map_or(f64::NAN, |t| t.before_aligned.position_rms),
        rank: split.identifiability.rank,
    }
}

/// The trial parameters (config, trial, seed) of a sweep, in a fixed order.
pub fn sweep_jobs(loaded: &Loaded, quick: bool) -> Vec<(usize, usize, u64)> {
    let Some(sw) = &loaded.scenario.sweep else {
        return Vec::new();
    };
    let trials = if quick {
        sw.quick_trials.unwrap_or(sw.trials).min(sw.trials)
    } else {
        sw.trials
    };
    let mut jobs = Vec::new();
    for c in 0..sw.configs.len() {
        for t in 0..trials {
            jobs.push((c, t, loaded.scenario.seed.wrapping_add(t as u64)));
        }
    }
    jobs
}
