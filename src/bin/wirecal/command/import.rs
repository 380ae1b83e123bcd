//! `wirecal import`: a real rig's CSV, or a tracker's points CSV, into an
//! MCAP log.

use crate::args::UrdfArgs;
use clap::Args;
use std::path::PathBuf;
use wirecal::model::rig::Rig;

/// `wirecal import` arguments.
#[derive(Args)]
pub(crate) struct Import {
    /// The CSV file.
    csv: PathBuf,
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// Rig asset: a built-in name (portal, isotropic, isotropic-shared, tracker) or a TOML file.
    #[arg(long)]
    rig: String,
    /// Use only the rig's first N sensors (default: all).
    #[arg(long)]
    sensors: Option<usize>,
    /// Wire encoder resolution, metres per count (default: the rig's `[sensor_hardware]`).
    #[arg(long, value_parser = crate::bounds::resolution)]
    resolution: Option<f64>,
    /// The log to write.
    #[arg(short, long)]
    output: PathBuf,
}

impl Import {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let rig = Rig::load(&self.rig)?;
        if rig.tracker.is_some() {
            return self.tracker(&rig);
        }
        let resolution = match self.resolution {
            Some(r) => r,
            None => rig.hardware.resolution(),
        };
        let s = wirecal::log::import::import_command_with(
            &self.csv,
            &self.robot,
            &self.urdf.options(),
            &self.rig,
            self.sensors,
            resolution,
            &self.output,
        )?;
        outln!(
            "wrote {}: {} samples, {} stationary windows",
            self.output.display(),
            s.rows,
            s.windows
        );
        Ok(())
    }

    /// A tracker's points CSV.
    fn tracker(&self, rig: &Rig) -> wirecal::Result<()> {
        if self.sensors.is_some() || self.resolution.is_some() {
            return Err(wirecal::Error::input(format!(
                "rig `{}` is a laser-tracker rig: --sensors and --resolution are for wire rigs",
                rig.name
            )));
        }
        let n = wirecal::log::points_csv::import_command(
            &self.csv,
            &self.robot,
            &self.urdf.options(),
            &self.rig,
            &self.output,
        )?;
        outln!(
            "wrote {}: {n} poses of tracker points",
            self.output.display()
        );
        Ok(())
    }
}
