//! Arguments several commands share: a scenario with its overrides, how a
//! URDF robot is read, an estimator.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use wirecal::identify::Estimator;
use wirecal::model::Robot;
use wirecal::model::urdf::UrdfOptions;
use wirecal::study::scenario;

/// The scenario a command works on, with its overrides.
#[derive(Args)]
pub(crate) struct ScenarioArgs {
    /// Scenario TOML file (default: the embedded default scenario).
    pub scenario: Option<PathBuf>,
    /// Overrides a field, e.g. `--set physics.dt=0.002 --set identification.splits=[50,102]`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sets the master seed (0 to 9223372036854775807: a TOML integer).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    pub seed: Option<u64>,
}

impl ScenarioArgs {
    /// The scenario, read and overridden (an override's error names it
    /// ``override `KEY=VALUE` ``: [`crate::flags::SET`]).
    pub fn load(&self) -> wirecal::Result<scenario::Loaded> {
        scenario::load(self.scenario.as_deref(), &self.set, self.seed)
    }

    /// `--out`, or `out/NAME` with `suffix` for the loaded scenario's name.
    pub fn out(out: Option<PathBuf>, loaded: &scenario::Loaded, suffix: &str) -> PathBuf {
        out.unwrap_or_else(|| {
            PathBuf::from("out").join(format!("{}{suffix}", loaded.scenario.name))
        })
    }
}

/// How a URDF robot asset is read: its tip link and where `package://` resolves.
#[derive(Args, Clone, Default)]
pub(crate) struct UrdfArgs {
    /// A URDF robot's tip link, the gripper frame (default: the file's last link).
    #[arg(long, value_name = "NAME")]
    pub tip: Option<String>,
    /// A folder holding ROS packages, where a URDF's `package://NAME/…` meshes are
    /// looked up as DIR/NAME/… (repeatable; tried before the URDF's own folders).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

impl UrdfArgs {
    pub fn options(&self) -> UrdfOptions {
        UrdfOptions {
            tip: self.tip.clone(),
            package_path: self.package_path.clone(),
        }
    }

    /// The robot asset `robot` read with these options.
    pub fn load(&self, robot: &str) -> wirecal::Result<Robot> {
        Robot::load_with(robot, &self.options())
    }
}

/// An identification algorithm, as scenario files and `report.json` spell it.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Algorithm {
    /// Newton–Raphson (Gauss–Newton, truncated SVD, LM safeguard).
    Nr,
    /// The iterated extended Kalman filter.
    Ekf,
    /// The extended Kalman filter, one pass.
    Ekf1,
}

impl From<Algorithm> for Estimator {
    fn from(a: Algorithm) -> Estimator {
        match a {
            Algorithm::Nr => Estimator::NewtonRaphson,
            Algorithm::Ekf => Estimator::IteratedEkf,
            Algorithm::Ekf1 => Estimator::OnePassEkf,
        }
    }
}
