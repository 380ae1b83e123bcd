//! `wirecal run`: a scenario headless, into its run folder.

use crate::args::ScenarioArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;
use wirecal::study::run_folder::{self, Viz};

/// `wirecal run` arguments.
#[derive(Args)]
pub(crate) struct Run {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (default: out/NAME), replaced whole and atomically when the run succeeds.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit non-zero (1) when an expectation is missed.
    #[arg(long)]
    check: bool,
    /// Fewer trials in sweeps (every scenario still runs).
    #[arg(long)]
    quick: bool,
    /// Run only shard K of N of a sweep's trials and write them to the output folder;
    /// `env` takes K and N from a Slurm job array's variables, `env/N` K from
    /// a Kubernetes Indexed Job's JOB_COMPLETION_INDEX.
    #[arg(long, value_name = "K/N|env|env/N", value_parser = crate::bounds::shard)]
    shard: Option<(usize, usize)>,
    /// Write the Rerun recording here (default: OUT/bench.rrd; a build without the default `viz` feature warns and writes none).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Also open a Rerun viewer (needs `rerun` on PATH and the `viz` feature).
    #[arg(long)]
    spawn: bool,
}

impl Run {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let loaded = self.scenario.load()?;
        let out = ScenarioArgs::out(self.out, &loaded, "");
        let viz = Viz {
            rrd: self.rrd,
            spawn: self.spawn,
        };
        run_folder::run(
            &loaded, &out, self.check, self.quick, self.shard, &viz, &Terminal,
        )
    }
}
