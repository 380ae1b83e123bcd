//! `wirecal plan-poses`: an observability-optimal pose grid, its report and,
//! on request, the calibration accuracy it gives against random grids.

use crate::terminal::Terminal;
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use wirecal::design::plan::{self, Objective};
use wirecal::study::Show;
use wirecal::study::grid_trials;
use wirecal::study::scenario::{self, Loaded};
use wirecal::{Error, Result};

/// The command's arguments.
#[derive(Args)]
pub(crate) struct PlanPoses {
    /// Scenario giving the robot, rig, bench physics (feasibility), priority and tolerance, and
    /// for --trials the truth and the identifier (default: the embedded default scenario).
    scenario: Option<PathBuf>,
    /// Overrides a scenario field, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Poses in the grid (1 to 100000).
    #[arg(short = 'n', long, default_value_t = 102, value_parser = crate::bounds::poses)]
    poses: usize,
    /// Candidates drawn (1 to 200000; more than the grid's poses).
    #[arg(long, default_value_t = 5000, value_parser = crate::bounds::candidates)]
    candidates: usize,
    /// The index to optimise.
    #[arg(long, value_enum, default_value_t = Objective::O1)]
    objective: Objective,
    /// Draw candidates in the robot's full joint ranges instead of the rig's workspace.
    #[arg(long)]
    full_range: bool,
    /// Seed of the candidates, the exchange's start and the random grids.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Random feasible grids to compare with (1 to 10000).
    #[arg(long, default_value_t = 20, value_parser = crate::bounds::trials)]
    random_grids: usize,
    /// Also calibrate on the bench: TRIALS truths, the grid against one random grid each (0 to 10000).
    #[arg(long, default_value_t = 0, value_parser = crate::bounds::trials_or_none)]
    trials: usize,
    /// Control poses per trial, and those `--objective predicted` predicts on (drawn in the workspace; 0 to 100000).
    #[arg(long, default_value_t = 50, value_parser = crate::bounds::poses_or_none)]
    control: usize,
    /// Output folder: grid.toml, plan.json, plan.md (replaced whole and atomically).
    #[arg(long, default_value = "out/plan")]
    out: PathBuf,
    /// Also write the grid as a Rerun recording here.
    #[arg(long)]
    rrd: Option<PathBuf>,
}

#[derive(Serialize)]
struct Output<'a> {
    plan: &'a plan::PlanReport,
    predicted: &'a wirecal::study::prediction::GridPrediction,
    accuracy: Option<&'a grid_trials::Comparison>,
}

pub(crate) fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

impl PlanPoses {
    /// Plans the grid, predicts it, and with `--trials` calibrates on it.
    pub(crate) fn run(self) -> Result<()> {
        if self.rrd.is_some() && !cfg!(feature = "viz") {
            return Err(Error::input(
                "--rrd: this wirecal was built without the `viz` feature; rebuild with default features",
            ));
        }
        let loaded = scenario::load(self.scenario.as_deref(), &self.set, None)?;
        let (planned, outputs) = plan(&self, &loaded)?;
        let inputs = loaded.input_files();
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        wirecal::study::staging::atomically(&self.out, &inputs, |staged| {
            outputs.write(staged.path())?;
            if let Some(rrd) = &self.rrd {
                record(&staged.place(rrd), &outputs.model, &planned.grid)?;
                Terminal.note(&format!("wrote {}", rrd.display()));
            }
            Ok(())
        })?;
        let grid_path = self.out.join("grid.toml");
        Terminal.note(&format!("wrote {}", grid_path.display()));
        Ok(())
    }
}

/// What plan-poses writes.
struct Outputs {
    model: wirecal::model::Model,
    grid: String,
    json: String,
    markdown: String,
}

impl Outputs {
    /// The files of `output`, `grid` its grid.
    fn new(
        model: wirecal::model::Model,
        grid: &[wirecal::model::poses::Pose],
        output: &Output<'_>,
    ) -> Result<Outputs> {
        let json = serde_json::to_string_pretty(output)
            .map_err(|e| Error::output("JSON encoding failed", e))?;
        let kinds: Vec<_> = model.robot().joints.iter().map(|j| j.kind).collect();
        let mut markdown = output.plan.markdown();
        markdown.push_str(&output.predicted.markdown());
        if let Some(c) = output.accuracy {
            markdown.push_str(&c.markdown());
        }
        Ok(Outputs {
            grid: plan::grid::render(&output.plan.header(), grid, &kinds),
            json: json + "\n",
            markdown,
            model,
        })
    }

    /// grid.toml, plan.json and plan.md into `dir`; plan.md is the answer.
    fn write(&self, dir: &Path) -> Result<()> {
        write(&dir.join("grid.toml"), &self.grid)?;
        write(&dir.join("plan.json"), &self.json)?;
        write(&dir.join("plan.md"), &self.markdown)?;
        out!("{}", self.markdown);
        Ok(())
    }
}

/// The grid and, rendered, what is written of it.
fn plan(a: &PlanPoses, loaded: &Loaded) -> Result<(plan::Planned, Outputs)> {
    let s = &loaded.scenario;
    let model = wirecal::study::pipeline::model(loaded, &s.rig)?;
    let opts = plan::GridOptions {
        n: a.poses,
        candidates: a.candidates,
        objective: a.objective,
        full_range: a.full_range,
        seed: a.seed,
        random_grids: a.random_grids,
        priority: s.identification.priority.clone(),
        rtol: s.identification.rtol,
    };
    let control = wirecal::study::prediction::control_poses(loaded, &model, a.control)?;
    let planned = plan::plan_with_control(&model, &s.physics, &opts, &control)?;
    let r = &planned.report;
    Terminal.note(&format!(
        "{} of {} candidates feasible ({:.2} s); {} of them chosen by {} ({:.2} s, {} exchanges)",
        r.feasible,
        r.candidates,
        planned.screening_time.as_secs_f64(),
        r.n,
        r.objective.name(),
        planned.exchange_time.as_secs_f64(),
        r.stats.exchanges
    ));
    let predicted = wirecal::study::prediction::predict_grids(
        loaded,
        &model,
        &planned.grid,
        &planned.random,
        a.control,
    )?;
    let accuracy = if a.trials > 0 {
        let bar = Terminal.spinner(&format!("{} trials on the bench, two grids each", a.trials));
        let c = grid_trials::compare(
            loaded,
            &model,
            &planned.grid,
            &planned.random,
            a.trials,
            a.control,
        );
        bar.finish();
        Some(c?)
    } else {
        None
    };
    let output = Output {
        plan: r,
        predicted: &predicted,
        accuracy: accuracy.as_ref(),
    };
    let outputs = Outputs::new(model, &planned.grid, &output)?;
    Ok((planned, outputs))
}

#[cfg(feature = "viz")]
fn record(
    rrd: &Path,
    model: &wirecal::model::Model,
    grid: &[wirecal::model::poses::Pose],
) -> Result<()> {
    let options = wirecal::viz::RecordingOptions {
        recording_id: "wirecal-plan-poses".into(),
        ..Default::default()
    };
    wirecal::viz::record_grid(rrd, model, grid, &options)
}

#[cfg(not(feature = "viz"))]
fn record(_: &Path, _: &wirecal::model::Model, _: &[wirecal::model::poses::Pose]) -> Result<()> {
    Err(Error::input(
        "--rrd: this wirecal was built without the `viz` feature; rebuild with default features",
    ))
}
