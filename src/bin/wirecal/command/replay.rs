//! `wirecal replay`: identify from an MCAP log into a report folder.

use crate::args::Algorithm;
use crate::terminal::Terminal;
use clap::Args;
use std::path::{Path, PathBuf};
use wirecal::study::run_folder::print_answer;
use wirecal::study::staging;
use wirecal::study::{Show, warn_all};

/// `wirecal replay` arguments.
#[derive(Args)]
pub(crate) struct Replay {
    /// The log.
    log: PathBuf,
    /// One identification algorithm (default: the scenario's, Newton–Raphson and the iterated EKF, as a run).
    #[arg(long, value_enum)]
    algorithm: Option<Algorithm>,
    /// A scenario file whose settings replace the log's own: everything but the bench (splits, identification.control, priority, algorithms, σ, priors, outliers, robot.joint_map).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Overrides a setting of the log's scenario (or of --scenario), e.g. `--set identification.control=0.25`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output folder (report.json, report.md, report.html, replay.json), replaced whole and atomically.
    #[arg(long)]
    out: PathBuf,
    /// Also save a Rerun recording of the log (nominal robot, wires by residual, calibration; a build without the default `viz` feature warns and writes none).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Also stream the recording to a Rerun viewer started from PATH (needs --rrd).
    #[arg(long, requires = "rrd")]
    spawn: bool,
    /// Correct the readings with this compensation table (`wirecal characterise` writes one).
    #[arg(long)]
    compensation: Option<PathBuf>,
}

impl Replay {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let log = &self.log;
        let mut inputs = vec![log.as_path()];
        inputs.extend(self.compensation.as_deref());
        inputs.extend(self.scenario.as_deref());
        let (report, info) = staging::atomically(&self.out, &inputs, |staged| {
            let options = wirecal::study::replay::ReplayOptions {
                scenario: self.scenario.as_deref(),
                set: &self.set,
                algorithm: self.algorithm.map(Into::into),
                compensation: self.compensation.as_deref(),
            };
            let replayed = wirecal::study::replay::replay(log, staged.path(), &options)?;
            if let Some(path) = &self.rrd {
                record(log, &staged.place(path), self.spawn)?;
                if cfg!(feature = "viz") {
                    Terminal.note(&format!("wrote {}", path.display()));
                }
            }
            Ok(replayed)
        })?;
        let warnings: Vec<&String> = report.warnings.iter().chain(&info.warnings).collect();
        warn_all(&Terminal, &warnings);
        Terminal.note(&format!(
            "{} poses from {} samples of {}",
            report.poses,
            info.samples,
            log.display()
        ));
        Terminal.note(&format!("wrote {}", self.out.join("report.md").display()));
        let rrd = self.rrd.as_deref().filter(|_| cfg!(feature = "viz"));
        print_answer(&Terminal, &report, &self.out, rrd);
        report.converged()
    }
}

/// Draws a replayed log in a Rerun recording (`replay --rrd`).
#[cfg(feature = "viz")]
fn record(log: &Path, rrd: &Path, spawn: bool) -> wirecal::Result<()> {
    let replay = wirecal::log::replay_file(log, &Default::default())?;
    let options = wirecal::viz::RecordingOptions {
        recording_id: format!("wirecal-replay-{}", log.display()),
        spawn,
        ..Default::default()
    };
    wirecal::viz::record_replay(rrd, &replay, &options)
}

#[cfg(not(feature = "viz"))]
fn record(_: &Path, rrd: &Path, _: bool) -> wirecal::Result<()> {
    // As `run` does: the report stands, the recording is skipped with a word.
    Terminal.note(&format!(
        "warning: built without the `viz` feature: {} not written",
        rrd.display()
    ));
    Ok(())
}
