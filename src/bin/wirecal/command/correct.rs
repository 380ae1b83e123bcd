//! `wirecal correct`: the joint angles at which the calibrated robot puts
//! the tool where the nominal one would.

use crate::args::UrdfArgs;
use clap::Args;
use std::path::PathBuf;
use wirecal::kinematics::correct::{self, Bound};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;

/// `wirecal correct` arguments.
#[derive(Args)]
pub(crate) struct Correct {
    /// Targets CSV: `q1..qN`, one per joint of the robot (rad), or `x,y,z,roll,pitch,yaw` (m, rad; a 6R arm).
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
    /// Refuse a target whose correction turns any joint by more than this, degrees.
    #[arg(long, default_value_t = 2.0)]
    max_joint_deg: f64,
    /// Refuse a target whose correction moves the tool by more than this, mm.
    #[arg(long, default_value_t = 10.0)]
    max_tool_mm: f64,
    /// Correct every target, whatever its correction (no bound).
    #[arg(long)]
    force: bool,
}

impl Correct {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let bound = Bound::from_user(self.max_joint_deg, self.max_tool_mm)?;
        let targets = &self.targets;
        let text = std::fs::read_to_string(targets).map_err(|e| wirecal::Error::io(targets, e))?;
        wirecal::study::staging::refuse_output_is_input(targets, &self.output)?;
        // Tool poses need no rig: any shipped one completes the model (its
        // encoders zeroed at q = 0 for an arm that is not 6R).
        let rig = Rig::load("isotropic")?;
        let model = |robot: Robot| match robot.joints.len() {
            n if n == rig.home.len() && robot.prismatic_joints().is_empty() => {
                Model::new(robot, rig.clone())
            }
            n => Model::new_at(robot, rig.clone(), vec![0.0; n]),
        };
        let calibrated = model(self.urdf.load(&self.robot)?);
        let nominal = model(self.urdf.load(&self.nominal)?);
        let joints = calibrated.n_joints();
        if nominal.n_joints() != joints {
            return Err(wirecal::Error::input(format!(
                "the calibrated robot `{}` has {joints} joints and the nominal robot `{}` {}: expected the same arm",
                calibrated.robot().name,
                nominal.robot().name,
                nominal.n_joints()
            )));
        }
        let list = correct::read_targets(targets, &text, joints)?;
        // A joint target past sixteen turns is a unit slip, and the inverse
        // kinematics would spin on it.
        for (line, t) in &list {
            if let correct::Target::Joints(q) = t
                && let Some(v) = q.iter().find(|v| v.abs() > 100.0)
            {
                return Err(wirecal::Error::at(
                    targets,
                    format!("line {line}"),
                    format!("expected joint angles within ±100 rad, found {v} rad"),
                ));
            }
        }
        for w in calibrated
            .robot()
            .warnings
            .iter()
            .chain(&nominal.robot().warnings)
        {
            eprintln!("wirecal: warning: {w}");
        }
        let results: Vec<_> = list
            .iter()
            .map(|(_, t)| {
                correct::correct_controller(
                    &calibrated,
                    &nominal,
                    t,
                    (!self.force).then_some(&bound),
                )
            })
            .collect();
        for line in correct::summary(&results, &list, &calibrated) {
            eprintln!("wirecal: {line}");
        }
        let output = &self.output;
        std::fs::write(output, correct::write_corrected(&results, joints))
            .map_err(|e| wirecal::Error::io(output, e))?;
        eprintln!(
            "wirecal: wrote {} ({})",
            output.display(),
            if self.force {
                "--force: no bound".to_string()
            } else {
                format!(
                    "refused past {}° on a joint or {} mm at the tool; --force corrects them all",
                    self.max_joint_deg, self.max_tool_mm
                )
            }
        );
        Ok(())
    }
}
