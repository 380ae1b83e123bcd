//! `wirecal run`: a scenario headless, into its run folder.

use crate::args::ScenarioArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;
use wirecal::study::run_folder::{self, ShardRun, Viz};

/// `wirecal run` arguments.
#[derive(Args)]
pub struct Run {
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
    /// The sweep a shard belongs to, written into its file: `wirecal merge --sweep-id`
    /// refuses the shards of any other (1 to 64 letters, digits, `.`, `_`, `-`).
    #[arg(long, value_name = "ID", requires = "shard")]
    sweep_id: Option<String>,
    /// Keep the shard's file if `--out` holds it already from the same scenario, mode and
    /// sweep id (a rerun would write the same trials), instead of running the shard again.
    #[arg(long, requires = "shard")]
    resume: bool,
    /// Check the scenario, its assets and the shard, say what would run, and run nothing.
    #[arg(long)]
    dry_run: bool,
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
        let shard = self.shard.map(|shard| ShardRun {
            shard,
            sweep_id: self.sweep_id,
            resume: self.resume,
        });
        if self.dry_run {
            return run_folder::dry_run(&loaded, self.check, self.quick, shard.as_ref(), &Terminal);
        }
        let viz = Viz {
            rrd: self.rrd,
            spawn: self.spawn,
        };
        run_folder::run(
            &loaded,
            &out,
            self.check,
            self.quick,
            shard.as_ref(),
            &viz,
            &Terminal,
        )
    }
}
