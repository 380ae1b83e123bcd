//! `wirecal iso9283`: the ISO 9283 test of a scenario's true robot.

use crate::args::ScenarioArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;

/// `wirecal iso9283` arguments.
#[derive(Args)]
pub struct Iso9283 {
    // Its robot, truth and physics.
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder for iso9283.json and iso9283.md (default: out/NAME-iso9283), replaced whole and atomically.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit non-zero (1) when an RP/vAP expectation is missed.
    #[arg(long)]
    check: bool,
    /// Run iso9283.quick_cycles cycles instead of iso9283.cycles.
    #[arg(long)]
    quick: bool,
    /// Also print the JSON on stdout.
    #[arg(long)]
    json: bool,
}

impl Iso9283 {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let loaded = self.scenario.load()?;
        let out = ScenarioArgs::out(self.out, &loaded, "-iso9283");
        wirecal::study::run_folder::iso9283(
            &loaded, &out, self.check, self.quick, self.json, &Terminal,
        )
    }
}
