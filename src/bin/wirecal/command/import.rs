//! `wirecal import`: a real rig's CSV, a tracker's points CSV, or a ROS 2
//! bag, into an MCAP log.

use crate::args::UrdfArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;
use wirecal::model::rig::Rig;
use wirecal::study::show::warn_all;

/// `wirecal import` arguments.
#[derive(Args)]
pub(crate) struct Import {
    /// The CSV file, or a ROS 2 bag (.mcap).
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
    #[command(flatten)]
    bag: crate::bag_args::BagArgs,
}

impl Import {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let rig = Rig::load(&self.rig)?;
        if wirecal::log::ros2::is_mcap_file(&self.csv)? {
            return self.bag(&rig);
        }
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

    /// A ROS 2 bag (docs/ros2.md).
    fn bag(&self, rig: &Rig) -> wirecal::Result<()> {
        let done = wirecal::log::ros2::import_command(
            &self.csv,
            &self.robot,
            &self.urdf.options(),
            &self.rig,
            self.sensors,
            self.resolution.unwrap_or(rig.hardware.resolution()),
            &self.bag.topics(),
            &self.output,
        )?;
        let notes: Vec<&String> = done.warnings.iter().chain(&done.not_measured).collect();
        warn_all(&Terminal, &notes);
        outln!(
            "wrote {}: {} samples, {} poses measured, {} not ({})",
            self.output.display(),
            done.samples,
            done.poses,
            done.not_measured.len(),
            done.time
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
