//! `wirecal import`: a real rig's CSV, a tracker's points CSV, or a ROS 2
//! bag, into an MCAP log, with the scenario settings its replay uses.

use crate::args::UrdfArgs;
use crate::terminal::Terminal;
use clap::Args;
use std::path::PathBuf;
use wirecal::study::replay::{ImportOptions, Imported};
use wirecal::study::warn_all;

/// `wirecal import` arguments.
#[derive(Args)]
pub(crate) struct Import {
    /// The CSV file, or a ROS 2 bag (.mcap).
    csv: PathBuf,
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file (default: the scenario's robot.asset).
    #[arg(long)]
    robot: Option<String>,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// Rig asset: a built-in name (portal, isotropic, isotropic-shared, tracker) or a TOML file (default: the scenario's rig.asset).
    #[arg(long)]
    rig: Option<String>,
    /// A scenario file whose settings the log records for its replay (identification, robot.joint_map).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Overrides a setting of the scenario, e.g. `--set 'robot.joint_map=["j1","j2","j2 + j3","j4","j5","j6"]'`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// A tracker points file without a header line: its column names, comma-separated (`-` skips a column; docs/tracker.md).
    #[arg(long, value_delimiter = ',')]
    columns: Option<Vec<String>>,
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
        wirecal::study::staging::refuse_output_is_input(&self.csv, &self.output)?;
        let given = self.urdf.tip.is_some() || !self.urdf.package_path.is_empty();
        let topics = self.bag.topics();
        let options = ImportOptions {
            robot: self.robot.as_deref(),
            urdf: given.then(|| self.urdf.options()),
            rig: self.rig.as_deref(),
            scenario: self.scenario.as_deref(),
            set: &self.set,
            sensors: self.sensors,
            resolution: self.resolution,
            columns: self.columns.as_deref(),
            bag: Some(&topics),
        };
        match wirecal::study::replay::import(&self.csv, &self.output, &options)? {
            Imported::Points(p) => outln!(
                "wrote {}: {} poses of tracker points{}{}",
                self.output.display(),
                p.poses,
                if p.unseen > 0 {
                    format!(", {} reflector sightings missing", p.unseen)
                } else {
                    String::new()
                },
                if p.unmeasured > 0 {
                    format!(", {} poses marked not measured", p.unmeasured)
                } else {
                    String::new()
                }
            ),
            Imported::Bag(b) => {
                let notes: Vec<&String> = b.warnings.iter().chain(&b.not_measured).collect();
                warn_all(&Terminal, &notes);
                outln!(
                    "wrote {}: {} samples, {} poses measured, {} not ({})",
                    self.output.display(),
                    b.samples,
                    b.poses,
                    b.not_measured.len(),
                    b.time
                )
            }
            Imported::Wires(s) => outln!(
                "wrote {}: {} samples, {} stationary windows",
                self.output.display(),
                s.rows,
                s.windows
            ),
        }
        Ok(())
    }
}
