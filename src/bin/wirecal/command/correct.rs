//! `wirecal correct`: the joint angles at which the calibrated robot puts
//! the tool where the nominal one would.

use crate::args::UrdfArgs;
use clap::Args;
use std::path::PathBuf;
use wirecal::kinematics::correct::{self, Corrected};
use wirecal::model::Model;
use wirecal::model::rig::Rig;

/// `wirecal correct` arguments.
#[derive(Args)]
pub(crate) struct Correct {
    /// Targets CSV: `q1..q6` (rad) or `x,y,z,roll,pitch,yaw` (m, rad).
    targets: PathBuf,
    /// The calibrated robot (`calibrated-robot.urdf` or `.toml` of a run).
    #[arg(long)]
    robot: String,
    /// The nominal robot the targets were made for (a built-in name, a TOML or a URDF file).
    #[arg(long)]
    nominal: String,
    /// How the URDF robots are read (both: the calibrated URDF keeps the nominal's link names).
    #[command(flatten)]
    urdf: UrdfArgs,
    /// The corrected CSV to write.
    #[arg(short, long)]
    output: PathBuf,
}

impl Correct {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let targets = &self.targets;
        let text = std::fs::read_to_string(targets).map_err(|e| wirecal::Error::io(targets, e))?;
        let list = correct::read_targets(targets, &text)?;
        // Tool poses need no rig: any shipped one completes the model.
        let rig = Rig::load("isotropic")?;
        let calibrated = Model::new(self.urdf.load(&self.robot)?, rig.clone());
        let nominal = Model::new(self.urdf.load(&self.nominal)?, rig);
        for w in calibrated
            .robot
            .warnings
            .iter()
            .chain(&nominal.robot.warnings)
        {
            eprintln!("wirecal: warning: {w}");
        }
        let results: Vec<Corrected> = list
            .iter()
            .map(|(_, t)| correct::correct_controller(&calibrated, &nominal, t))
            .collect();
        for (i, (r, (line, _))) in results.iter().zip(&list).enumerate() {
            if let Corrected::Unreachable(why) = r {
                eprintln!(
                    "wirecal: target {} (line {line}): unreachable: {why}",
                    i + 1
                );
            }
        }
        let output = &self.output;
        std::fs::write(output, correct::write_corrected(&results))
            .map_err(|e| wirecal::Error::io(output, e))?;
        let bad = results
            .iter()
            .filter(|r| matches!(r, Corrected::Unreachable(_)))
            .count();
        eprintln!(
            "wirecal: corrected {} of {} targets into {}",
            results.len() - bad,
            results.len(),
            output.display()
        );
        Ok(())
    }
}
