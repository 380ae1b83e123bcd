//! The folders of `wirecal run`, `merge`, `iso9283` and `characterise`: a
//! scenario's outputs written atomically ([`staging`]), what is said about
//! them ([`Show`]: the answer, progress, diagnostics) and the `check`
//! verdict (an error of kind [`ErrorKind::Check`] once the folder is in
//! place). The command line only parses its flags and calls these.

use crate::error::{Error, ErrorKind, Result};
use crate::study::expect::{self, Verdict};
use crate::study::pipeline;
use crate::study::pipeline::Stage;
use crate::study::recording;
use crate::study::scenario::Loaded;
use crate::study::shards;
use crate::study::show::{Show, warn_all};
use crate::study::staging;
use crate::study::sweep::{self, Shard};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Where the Rerun recording goes.
#[derive(Debug, Clone, Default)]
pub struct Viz {
    /// Recording file (default: `OUT/bench.rrd` when the scenario asks for one).
    pub rrd: Option<PathBuf>,
    /// Also open a viewer.
    pub spawn: bool,
}

/// Which shard of a sweep a run writes, and the sweep it belongs to.
#[derive(Debug, Clone)]
pub struct ShardRun {
    /// Shard K of N.
    pub shard: (usize, usize),
    /// The sweep's id, written into the shard file ([`shards::merge`] can
    /// then refuse the shards of any other).
    pub sweep_id: Option<String>,
    /// Keep a shard file already in `out` that this run would write
    /// (`shards::done`) instead of running the shard again.
    pub resume: bool,
}

/// Runs a loaded scenario into `out`, atomically: into a folder beside it,
/// renamed into place when all is written (replacing an earlier output); a
/// failed run leaves `out` as it was. Shards add their file to `out` instead.
/// `check`: missed expectations are an error ([`ErrorKind::Check`], the
/// folder in place); `quick`: fewer sweep trials; `shard`: K of N.
pub fn run(
    loaded: &Loaded,
    out: &Path,
    check: bool,
    quick: bool,
    shard: Option<&ShardRun>,
    viz: &Viz,
    show: &dyn Show,
) -> Result<()> {
    check_run(loaded, check, quick, shard)?;
    if let Some(s) = shard {
        if s.resume && shards::done(out, loaded, quick, s.shard, s.sweep_id.as_deref()) {
            show.note(&format!(
                "kept {}: it holds this shard of this sweep already (resume)",
                out.join(shards::file_name(s.shard.0, s.shard.1)).display()
            ));
            return Ok(());
        }
        let to = Some((s.shard, s.sweep_id.as_deref()));
        return run_sweep(loaded, out, out, check, quick, to, show);
    }
    let inputs = loaded.input_files();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    staging::atomically(out, &inputs, |staged| {
        if loaded.scenario.sweep.is_some() {
            run_sweep(loaded, staged.path(), out, check, quick, None, show)
        } else if loaded.scenario.compare.is_some() {
            run_compare(loaded, staged.path(), out, check, quick, show)
        } else {
            // A recording named inside `out` is written into the staged folder.
            let viz = Viz {
                rrd: viz.rrd.as_deref().map(|p| staged.place(p)),
                spawn: viz.spawn,
            };
            run_single(loaded, staged.path(), out, check, quick, &viz, show)
        }
    })
}

/// What a run checks before it runs anything: the scenario's assets and
/// settings, a check with something to check, a shard of a sweep that has
/// that many trials, a sweep id that reads the same everywhere.
fn check_run(loaded: &Loaded, check: bool, quick: bool, shard: Option<&ShardRun>) -> Result<()> {
    if let Some(s) = shard {
        if loaded.scenario.sweep.is_none() {
            return Err(Error::input("expected a scenario with a [sweep]").with_place("shard"));
        }
        if let Some(id) = &s.sweep_id {
            shards::check_sweep_id(id)?;
        }
        shards::jobs(loaded, quick, Some(s.shard))?;
    }
    pipeline::preflight(loaded)?;
    if check && loaded.scenario.expect.is_empty() {
        return Err(nothing_to_check(loaded));
    }
    Ok(())
}

/// The checks [`run`] makes before it starts, and what it would run, said
/// as the answer; nothing is run or written (`wirecal run --dry-run`).
pub fn dry_run(
    loaded: &Loaded,
    check: bool,
    quick: bool,
    shard: Option<&ShardRun>,
    show: &dyn Show,
) -> Result<()> {
    check_run(loaded, check, quick, shard)?;
    let s = &loaded.scenario;
    let what = if s.sweep.is_some() {
        let all = pipeline::sweep_jobs(loaded, quick).len();
        match shard {
            Some(r) => {
                let (k, n) = r.shard;
                let mine = shards::jobs(loaded, quick, Some(r.shard))?.len();
                format!("a sweep of {all} trials; shard {k} of {n} runs {mine} of them")
            }
            None => format!("a sweep of {all} trials"),
        }
    } else if let Some(c) = &s.compare {
        format!("a comparison of {} rigs", c.rigs.len())
    } else {
        "a single run".to_string()
    };
    show.answer(&format!(
        "scenario `{}`{}: {what}; its inputs check (a dry run: nothing run)\n",
        s.name,
        if quick { " (quick)" } else { "" }
    ));
    Ok(())
}

/// A single run written into `dir`, to be shown as `shown`.
fn run_single(
    loaded: &Loaded,
    out: &Path,
    shown: &Path,
    check: bool,
    quick: bool,
    viz: &Viz,
    show: &dyn Show,
) -> Result<()> {
    let s = &loaded.scenario;
    let model = pipeline::model(loaded, &s.rig)?;
    warn_all(show, &model.robot.warnings);
    show.note(&format!(
        "scenario `{}`: {} poses on rig `{}` ({} sensors), seed {}",
        s.name,
        s.poses.count,
        model.rig.name,
        model.n_sensors(),
        s.seed
    ));
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let log_path = out.join("log.mcap");
    // The recording is written on its own thread while the bench runs.
    let live = recording::Live::plan(s, &model, viz, out, shown, show);
    // The ISO 9283 test needs only the true robot, so it runs beside the
    // bench run, the log and the identification, on its own bench.
    std::thread::scope(|scope| {
        let iso = s
            .outputs
            .iso9283
            .then(|| scope.spawn(|| pipeline::iso9283_of_run(loaded, &model, quick)));
        single_with(loaded, out, shown, check, quick, live, &log_path, iso, show)
    })
}

/// The rest of [`run_single`], `iso` the ISO 9283 test running beside it.
#[allow(clippy::too_many_arguments)]
fn single_with(
    loaded: &Loaded,
    out: &Path,
    shown: &Path,
    check: bool,
    quick: bool,
    mut live: recording::Live,
    log_path: &Path,
    iso: Option<std::thread::ScopedJoinHandle<'_, Result<crate::bench::iso9283::Iso9283>>>,
    show: &dyn Show,
) -> Result<()> {
    let s = &loaded.scenario;
    let log_path = log_path.to_path_buf();
    let pipeline::SingleRun {
        sim,
        samples: _,
        log,
        mut report,
        warnings,
        compensation,
    } = {
        // The zeroing visit, then the poses.
        let bar = show.bar(s.poses.count + 1, "visits");
        let mut after = None;
        let compensated = s.rig.compensation.as_deref().is_some_and(|c| c != "none");
        let run = pipeline::run_single_observed(
            loaded,
            &log_path,
            &mut |stage| match stage {
                Stage::Visit(v) => bar.set(v),
                Stage::Identifying => {
                    bar.finish();
                    after = Some(show.spinner(if compensated {
                        "characterising the sensors on the slide, then identifying"
                    } else {
                        "identifying from the log"
                    }));
                }
            },
            &mut |o| live.observe(o),
        );
        bar.finish();
        if let Some(after) = after {
            after.finish();
        }
        run?
    };
    live.identified(&sim, &report);
    if let Some(iso) = iso {
        // Its figures are in the answer at the end.
        let wait = show.spinner("ISO 9283 cycles on the true robot");
        // A panic there is a bug, raised here as if it had happened here.
        let result = iso.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        report.iso9283 = Some(result?);
        wait.finish();
    }
    let wait = show.spinner(&format!(
        "registering the robots on touch-ups, then {} target poses",
        s.targets.count(quick)
    ));
    if let Some(u) = pipeline::user_test(loaded, &sim, &report, quick)? {
        report.registered = Some(u.registered);
        report.targets = u.targets;
    }
    wait.finish();
    // The log's warnings, then the report's own (the nominal robot's were
    // said first): a pose measured twice, the exported robot's travel scale.
    let said = &sim.model.robot.warnings;
    let report_own = report.warnings.iter().filter(|w| !said.contains(w));
    warn_all(show, &warnings.iter().chain(report_own).collect::<Vec<_>>());
    if s.outputs.mcap {
        std::fs::write(&log_path, &log).map_err(|e| Error::io(&log_path, e))?;
    }
    if let Some(table) = &compensation {
        // The log keeps the raw readings; replaying it with this table reproduces the run.
        table.write(&out.join("compensation.toml"))?;
    }
    // A tracker's points in the plain layout other calibration tools read.
    crate::log::points_csv::write_for_run(out, &sim.model, &sim.visits)?;
    report.figures.push(crate::report::picture::figure(&sim));
    if s.outputs.plots {
        let plots = report.plots();
        report.figures.extend(plots);
    }
    report.write(out)?;
    let recorded = live.finish(show)?;
    show.note(&format!(
        "{} of {} poses measured, {} steps ({:.1} s simulated); wrote {}",
        report.poses,
        s.poses.count,
        sim.steps,
        sim.sim_time,
        shown.join("report.md").display()
    ));
    print_answer(show, &report, shown, recorded.as_deref());
    let verdicts = expect::check_report(&s.expect, &report);
    finish(&verdicts, out, check, false, show)?;
    report.converged()
}

/// A `[compare]` scenario written into `out`, to be shown as `shown`.
fn run_compare(
    loaded: &Loaded,
    out: &Path,
    shown: &Path,
    check: bool,
    quick: bool,
    show: &dyn Show,
) -> Result<()> {
    let s = &loaded.scenario;
    show.note(&format!(
        "comparison `{}`: {} rigs, {} poses, seed {}",
        s.name,
        s.compare.as_ref().map_or(0, |c| c.rigs.len()),
        s.poses.count,
        s.seed
    ));
    let compared = crate::study::compare::run(loaded, out, quick, &mut |rig| {
        show.note(&format!(
            "rig `{rig}`: bench run, identification and targets"
        ))
    })?;
    show.note(&format!("wrote {}", shown.join("compare.md").display()));
    show.answer(&compared.comparison.answer());
    show.answer(&format!(
        "Open next: {} (the table and each parameter's σ per rig).\n",
        shown.join("compare.md").display()
    ));
    let verdicts = crate::study::compare::check(loaded, &compared);
    finish(&verdicts, out, check, false, show)
}

/// A sweep's trials into `out` (shown as `shown`): the whole sweep's report,
/// or with `shard` (K of N, and the sweep's id) the shard's file.
fn run_sweep(
    loaded: &Loaded,
    out: &Path,
    shown: &Path,
    check: bool,
    quick: bool,
    shard: Option<((usize, usize), Option<&str>)>,
    show: &dyn Show,
) -> Result<()> {
    let jobs = shards::jobs(loaded, quick, shard.map(|(s, _)| s))?;
    show.note(&format!(
        "sweep `{}`: {} trials{}{}",
        loaded.scenario.name,
        jobs.len(),
        if quick { " (quick)" } else { "" },
        shard.map_or(String::new(), |((k, n), _)| format!(
            ", shard {k}/{n} of {}",
            pipeline::sweep_jobs(loaded, quick).len()
        ))
    ));
    let bar = show.bar(jobs.len(), "trials");
    let trials: Vec<pipeline::Trial> = jobs
        .par_iter()
        .map(|&(c, t, seed)| {
            let r = pipeline::trial(loaded, c, t, seed);
            bar.inc();
            r
        })
        .collect::<Result<_>>()?;
    bar.finish();
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    if let Some(((k, n), sweep_id)) = shard {
        let file = Shard {
            schema: shards::SCHEMA.into(),
            scenario: loaded.text.clone(),
            scenario_path: Some(shards::recorded_path(loaded)),
            shard: k,
            shards: n,
            quick,
            sweep_id: sweep_id.map(str::to_string),
            trials,
        };
        let p = out.join(shards::file_name(k, n));
        let text = serde_json::to_string_pretty(&file)
            .map_err(|e| Error::output("shard JSON encoding failed", e))?;
        // Written beside and renamed: a merge watching the folder (tools/k8s-sweep.yaml)
        // sees a shard whole or not at all.
        let part = out.join(format!(".shard-{k}-of-{n}.json.part"));
        std::fs::write(&part, text + "\n").map_err(|e| Error::io(&part, e))?;
        std::fs::rename(&part, &p).map_err(|e| Error::io(&p, e))?;
        show.note(&format!(
            "wrote {}; merge all shards with `wirecal merge`",
            p.display()
        ));
        return Ok(());
    }
    let report = sweep::aggregate(&loaded.scenario, trials)?;
    report.write(out)?;
    show.note(&format!("wrote {}", shown.join("report.md").display()));
    show.answer(&report.answer());
    show.answer(&format!(
        "Open next: {} (the tables and plots).\n",
        shown.join("report.md").display()
    ));
    let verdicts = expect::check_sweep(&loaded.scenario.expect, &report);
    finish(&verdicts, out, check, false, show)
}

/// Merges the shard files of one sweep (`sweep_id`, when given) into one
/// sweep report; [`shards::merge`] checks that they add up.
pub fn merge(
    inputs: &[PathBuf],
    out: &Path,
    check: bool,
    sweep_id: Option<&str>,
    show: &dyn Show,
) -> Result<()> {
    let merged = shards::merge(shards::read(inputs)?, sweep_id)?;
    if check && merged.loaded.scenario.expect.is_empty() {
        return Err(nothing_to_check(&merged.loaded));
    }
    let report = sweep::aggregate(&merged.loaded.scenario, merged.trials)?;
    let inputs: Vec<&Path> = merged.files.iter().map(PathBuf::as_path).collect();
    staging::atomically(out, &inputs, |staged| {
        report.write(staged.path())?;
        show.note(&format!(
            "merged {} shards into {}",
            merged.shards,
            out.join("report.md").display()
        ));
        show.answer(&report.answer());
        let verdicts = expect::check_sweep(&merged.loaded.scenario.expect, &report);
        finish(&verdicts, staged.path(), check, false, show)
    })
}

/// `check` on a scenario with no `[[expect]]` would pass whatever the figures.
fn nothing_to_check(loaded: &Loaded) -> Error {
    Error::input(format!(
        "scenario `{}` has no [[expect]], so there is nothing to check \
         (add expectations, or run without the check)",
        loaded.scenario.name
    ))
    .with_place("check")
}

/// Checks the expectations; their verdicts are results, the answer's last
/// lines (moved aside when stdout carries JSON).
fn finish(
    verdicts: &[Verdict],
    out: &Path,
    check: bool,
    json_on_stdout: bool,
    show: &dyn Show,
) -> Result<()> {
    if verdicts.is_empty() {
        if check {
            // Expectations exist, but none that this command evaluates (e.g. `iso9283`
            // checks only the ISO indices): the output stands, the check fails.
            return Err(Error::new(
                ErrorKind::Check,
                "none of the scenario's expectations applies to this command's results",
            )
            .with_place("check"));
        }
        return Ok(());
    }
    let text: Vec<String> = verdicts.iter().map(Verdict::describe).collect();
    let met = verdicts.iter().filter(|v| v.ok).count();
    let lines = std::iter::once(format!(
        "Expectations (the scenario's [[expect]]): {met} of {} met",
        verdicts.len()
    ))
    .chain(text.iter().map(|t| format!("  {t}")));
    for l in lines {
        if json_on_stdout {
            show.aside(&l);
        } else {
            show.answer(&format!("{l}\n"));
        }
    }
    let p = out.join("expectations.txt");
    std::fs::write(&p, text.join("\n") + "\n").map_err(|e| Error::io(&p, e))?;
    let missed = verdicts.iter().filter(|v| !v.ok).count();
    if check && missed > 0 {
        return Err(Error::new(
            ErrorKind::Check,
            format!("{missed} of {} expectations missed", verdicts.len()),
        ));
    }
    Ok(())
}

/// Runs the ISO 9283 test of a scenario's true robot into `out` (`wirecal
/// iso9283`): `quick` runs its quick cycles, `json` puts the JSON in the
/// answer.
pub fn iso9283(
    loaded: &Loaded,
    out: &Path,
    check: bool,
    quick: bool,
    json: bool,
    show: &dyn Show,
) -> Result<()> {
    let s = &loaded.scenario;
    if s.sweep.is_some() {
        return Err(Error::input(
            "iso9283: expected a single-run scenario; a [sweep] varies the rig, not the robot",
        ));
    }
    if check && s.expect.is_empty() {
        return Err(nothing_to_check(loaded));
    }
    let model = pipeline::model(loaded, &s.rig)?;
    let truth = crate::truth::Truth::draw(
        &model,
        &s.truth.perturbation(),
        crate::seeds::Seeds::from_master(s.seed).truth,
    );
    let cycles = s.iso9283.cycles(quick);
    show.note(&format!(
        "ISO 9283 on the true `{}` of scenario `{}` (seed {}), {cycles} cycles",
        model.robot.name, s.name, s.seed
    ));
    let bar = show.spinner(&format!("ISO 9283: {cycles} cycles of 5 poses"));
    let iso = pipeline::iso9283(loaded, &model, &truth, quick);
    bar.finish();
    let iso = iso?;
    let inputs = loaded.input_files();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    staging::atomically(out, &inputs, |staged| {
        iso.write(staged.path())?;
        if json {
            show.answer(&format!("{}\n", iso.json()?));
        } else {
            print_iso(show, &iso);
        }
        show.note(&format!("wrote {}", out.join("iso9283.md").display()));
        finish(
            &expect::check_iso(&s.expect, &iso),
            staged.path(),
            check,
            json,
            show,
        )
    })
}

fn print_iso(show: &dyn Show, iso: &crate::bench::iso9283::Iso9283) {
    let w = &iso.worst;
    show.answer(&format!(
        "  ISO 9283 ({} cycles, cube edge {:.0} mm): RP {:.3} mm, ±{:.3} mrad; vAP {:.3} mm, {:.3} mrad\n",
        iso.cycles,
        iso.test_poses.cube.edge * 1e3,
        w.rp_position * 1e3,
        w.rp_orientation * 1e3,
        w.vap_position * 1e3,
        w.vap_orientation * 1e3
    ));
}

/// The answer: the results table, then what to open next (the report in
/// `out`, the recording `rrd` if one was written).
pub fn print_answer(
    show: &dyn Show,
    report: &crate::report::Report,
    out: &Path,
    rrd: Option<&Path>,
) {
    show.answer(&crate::report::terminal::answer(report));
    match rrd {
        Some(r) => show.answer(&format!(
            "Open next: {} (tables, plots, a picture of the rig); `rerun {}` (the bench in 3D).\n",
            out.join("report.html").display(),
            r.display()
        )),
        None => show.answer(&format!(
            "Open next: {} (tables, plots, a picture of the rig).\n",
            out.join("report.html").display()
        )),
    }
}

/// `wirecal characterise`: the scenario's true sensors (its truth draw) on
/// the slide, or only `sensor`, into `out`.
pub fn characterise(
    loaded: &Loaded,
    sensor: Option<&str>,
    out: &Path,
    show: &dyn Show,
) -> Result<()> {
    let s = &loaded.scenario;
    let model = pipeline::model(loaded, &s.rig)?;
    let seeds = crate::seeds::Seeds::from_master(s.seed);
    let truth = crate::truth::Truth::draw(&model, &s.truth.perturbation(), seeds.truth);
    let bar = show.spinner("characterising the sensors on the slide");
    let results = crate::bench::characterise::all(
        &model,
        &truth,
        &crate::bench::characterise::Protocol::default(),
        seeds.bench ^ pipeline::CHARACTERISATION_STREAM,
        sensor,
    );
    bar.finish();
    let results = results?;
    let title = format!(
        "scenario `{}`, rig `{}`, seed {}",
        s.name, model.rig.name, s.seed
    );
    let inputs = loaded.input_files();
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    staging::atomically(out, &inputs, |staged| {
        crate::report::characterisation::write(staged.path(), &results, &title)
    })?;
    for r in &results {
        show.answer(&format!(
            "  {}: degree {}, residual RMS {:.4} mm, hysteresis {:+.4} mm (worst {:.4} mm)\n",
            r.sensor,
            r.degree,
            r.residual_rms_m * 1e3,
            r.hysteresis_mean_m * 1e3,
            r.hysteresis_worst_m * 1e3
        ));
    }
    show.note(&format!(
        "wrote {}",
        out.join("characterisation.md").display()
    ));
    Ok(())
}
