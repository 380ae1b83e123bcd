//! `wirecal characterise`: a scenario's true sensors on the linear slide.

use crate::args::ScenarioArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;

/// `wirecal characterise` arguments.
#[derive(Args)]
pub(crate) struct Characterise {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Only this sensor (e.g. S1).
    #[arg(long)]
    sensor: Option<String>,
    /// Output folder (default: out/NAME-characterisation), replaced whole and atomically.
    #[arg(long)]
    out: Option<PathBuf>,
}

impl Characterise {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let loaded = self.scenario.load()?;
        let out = ScenarioArgs::out(self.out, &loaded, "-characterisation");
        wirecal::study::run_folder::characterise(&loaded, self.sensor.as_deref(), &out, &Terminal)
    }
}
