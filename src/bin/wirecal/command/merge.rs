//! `wirecal merge`: a sweep's shards into one report.

use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;

/// `wirecal merge` arguments.
#[derive(Args)]
pub(crate) struct Merge {
    /// Shard files (`shard-K-of-N.json`) or folders holding them.
    inputs: Vec<PathBuf>,
    /// Output folder, replaced whole and atomically.
    #[arg(long)]
    out: PathBuf,
    /// Exit non-zero (1) when an expectation is missed.
    #[arg(long)]
    check: bool,
    /// Merge only the shards of this sweep (`wirecal run --sweep-id`): shard files of
    /// any other are refused, named.
    #[arg(long, value_name = "ID")]
    sweep_id: Option<String>,
}

impl Merge {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        wirecal::study::run_folder::merge(
            &self.inputs,
            &self.out,
            self.check,
            self.sweep_id.as_deref(),
            &Terminal,
        )
    }
}
