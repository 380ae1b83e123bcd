//! Scenario files: one TOML file describes a study, from the robot and rig to
//! the expectations the results must meet. Documented field by field in
//! docs/scenarios.md.

use crate::bench::PhysicsConfig;
use crate::error::{Error, Result};
use crate::identify::Estimator;
use crate::identify::OutlierChoice;
use crate::identify::identifiability::{self, Priority};
use crate::model::assets;
use crate::model::joint_map::JointMap;
use crate::model::poses::MAX_POSES;
use crate::report::export::ExportChoice;
use crate::truth::Perturbation;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The scenario `wirecal run` runs when given none.
pub(crate) const DEFAULT: &str = include_str!("../../scenarios/default.toml");

/// A study.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used for output folders.
    pub name: String,
    /// What the study is for.
    #[serde(default)]
    pub description: String,
    /// Master seed: truth, poses and bench noise derive from it.
    #[serde(default = "one")]
    pub seed: u64,
    /// The robot.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The rig.
    #[serde(default)]
    pub rig: RigSpec,
    /// How far the true robot and rig are from nominal.
    #[serde(default)]
    pub truth: TruthSpec,
    /// The bench's physics.
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// The pose set.
    #[serde(default)]
    pub poses: PoseSpec,
    /// The identification.
    #[serde(default)]
    pub identification: IdentificationSpec,
    /// What to write.
    #[serde(default)]
    pub outputs: OutputSpec,
    /// The ISO 9283 repeatability test of the true robot.
    #[serde(default)]
    pub iso9283: IsoSpec,
    /// The correction measured on the bench at target poses.
    #[serde(default)]
    pub targets: TargetSpec,
    /// How the robots are registered on the cell for the figure as a user
    /// gets it (touch-ups on the bench).
    #[serde(default)]
    pub registration: RegistrationSpec,
    /// Repetitions over rigs and seeds (studies such as the paper's Figure 10).
    #[serde(default)]
    pub sweep: Option<SweepSpec>,
    /// Instruments side by side: several rigs on one truth and one pose set.
    #[serde(default)]
    pub compare: Option<CompareSpec>,
    /// Conditions the results must meet for `--check`.
    #[serde(default)]
    pub expect: Vec<Expectation>,
}

fn one() -> u64 {
    1
}

/// `[robot]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSpec {
    /// Built-in name or path (relative to the scenario file).
    pub asset: String,
    /// A URDF robot's tip link (the gripper frame); absent: the file's last link.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// Folders holding ROS packages, where a URDF's `package://NAME/…` meshes
    /// are looked up (relative to the scenario file).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub package_path: Vec<String>,
    /// The controller's joints `j1..j6` to the model's, one sum per model
    /// joint (`["j1", "j2", "j2 + j3", "j4", "j5", "j6"]` for FANUC's J3);
    /// replaces the robot asset's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_map: Option<JointMap>,
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec {
            asset: "doghi".into(),
            tip: None,
            package_path: Vec::new(),
            joint_map: None,
        }
    }
}

/// `[rig]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigSpec {
    /// Built-in name or path (relative to the scenario file).
    pub asset: String,
    /// Use only the first N sensors (all when absent).
    pub sensors: Option<usize>,
    /// Overrides of the asset's `[sensor_hardware]` fields (same names and units).
    pub hardware: Option<toml::Table>,
    /// Sensor compensation applied to the readings before identification: a
    /// table file (relative to the scenario), or `bench` to characterise this
    /// run's true sensors on the slide first and apply the result, or `none`.
    pub compensation: Option<String>,
}

impl Default for RigSpec {
    fn default() -> Self {
        RigSpec {
            asset: "isotropic".into(),
            sensors: None,
            hardware: None,
            compensation: None,
        }
    }
}

/// `[truth]`: one standard deviation per parameter group, in mm and mrad.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TruthSpec {
    /// Robot translations `a_j b_j c_7`, mm.
    pub translation_mm: f64,
    /// Robot rotations `alpha_j beta_j gamma_7`, mrad.
    pub rotation_mrad: f64,
    /// Ground points, mm.
    pub ground_mm: f64,
    /// Gripper points, mm.
    pub gripper_mm: f64,
    /// Zero-setting errors, mm.
    pub dl_mm: f64,
}

impl Default for TruthSpec {
    fn default() -> Self {
        let p = Perturbation::DEFAULT;
        TruthSpec {
            translation_mm: p.translation * 1e3,
            rotation_mrad: p.rotation * 1e3,
            ground_mm: p.ground * 1e3,
            gripper_mm: p.gripper * 1e3,
            dl_mm: p.dl * 1e3,
        }
    }
}

impl TruthSpec {
    /// In SI units.
    pub fn perturbation(&self) -> Perturbation {
        Perturbation {
            translation: self.translation_mm * 1e-3,
            rotation: self.rotation_mrad * 1e-3,
            ground: self.ground_mm * 1e-3,
            gripper: self.gripper_mm * 1e-3,
            dl: self.dl_mm * 1e-3,
        }
    }
}

/// `[poses]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseSpec {
    /// Number of poses drawn uniformly in the rig's workspace (without
    /// `file`); with the planned route, drawn until that many are reachable
    /// from home (`crate::study::pipeline::draw_poses`).
    pub count: usize,
    /// A pose-grid file (`wirecal plan-poses`), relative to the scenario file;
    /// its poses are visited in order instead of `count` drawn ones.
    pub file: Option<String>,
    /// With `file`: poses drawn in the workspace after the grid's, for a
    /// control set (drawn as `count`'s are).
    pub control: usize,
    /// The route the bench drives through the poses.
    pub route: RouteChoice,
    /// The final motion onto every pose (the registration's touch-ups and
    /// the targets' visits included: a user commands them the same way).
    pub approach: ApproachChoice,
    /// With `approach = "one-sided"`: how far below each pose every joint
    /// starts its last motion, degrees (more than the lost motion's band).
    pub approach_deg: f64,
}

impl Default for PoseSpec {
    fn default() -> Self {
        PoseSpec {
            count: 102,
            file: None,
            control: 0,
            route: RouteChoice::Planned,
            approach: ApproachChoice::Direct,
            approach_deg: 1.0,
        }
    }
}

impl PoseSpec {
    /// The one-sided approach the scenario asks for, if it does.
    pub(crate) fn one_sided(&self) -> Option<crate::bench::approach::OneSided> {
        (self.approach == ApproachChoice::OneSided).then_some(crate::bench::approach::OneSided {
            offset: self.approach_deg.to_radians(),
        })
    }
}

/// `[poses] approach`: how the robot makes its last motion onto a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ApproachChoice {
    /// Straight from wherever the robot was: each joint's lost motion takes
    /// its sign from the visit order.
    Direct,
    /// Through a pre-pose `approach_deg` below on every joint
    /// ([`crate::bench::approach::OneSided`]), as ISO 9283 approaches.
    OneSided,
}

/// `[poses] route`: how the bench goes from pose to pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RouteChoice {
    /// The poses in list order, each by the straight joint path from the last.
    Draw,
    /// As a cell plans it on the nominal model
    /// ([`crate::design::plan::route::plan`]): a clear move first, else a
    /// detour through home, and a pose unreachable from home refused
    /// before the run (the grid's poses and the control poses each routed
    /// in turn). The same as `draw` when `physics.check_moves` is off.
    Planned,
}

/// `[identification]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdentificationSpec {
    /// Estimators: `nr`, `ekf` (iterated), `ekf1` (one pass).
    pub algorithms: Vec<Estimator>,
    /// Calibration-set sizes; the rest of the measured poses is the control set.
    pub splits: Vec<usize>,
    /// Priority order for the identifiable subset (its groups are checked
    /// when the scenario loads, its parameter names when its model is built).
    pub priority: Priority,
    /// Relative rank tolerance.
    pub rtol: f64,
    /// σ of one reading, mm: what the selection predicts each parameter's σ
    /// with and the EKFs assume (default: the residual σ of a pilot
    /// Newton–Raphson fit, which holds the robot's scatter as well as the
    /// sensors'; docs/identifiability.md, "Weak directions").
    pub noise_mm: Option<f64>,
    /// What is known of each parameter group before the readings, one σ
    /// each in the keys of `[truth]` (mm, mrad); a key not given takes
    /// `[truth]`'s spread, the bench's own prior. A parameter the readings
    /// would determine worse than this is held at nominal, and the EKFs start
    /// from it.
    pub prior: PriorSpec,
    /// Estimate a scale (gain) per sensor, `gain1 …`, beside the geometry.
    pub sensor_gain: bool,
    /// Estimate a compliance per joint, `c1 … c6` (rad/(N·m)), beside the
    /// geometry, under the loads known from the robot and rig assets
    /// (docs/identifiability.md, "Joint compliance").
    pub joint_compliance: bool,
    /// Identify as if each pair's wires met at their gripper point: the rig
    /// asset's eyelet offsets are left out of the identifier's model (the
    /// bench keeps them), to measure what assuming shared points costs.
    pub shared_points: bool,
    /// Poses held out of every calibration set, for the control set: a
    /// fraction of the measured poses (spread evenly), every k-th
    /// (`{ every = 4 }`), or a list of the log's pose indices.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlSpec>,
    /// What is done with a pose whose residual after calibration stands out
    /// (`flag`: named in the report and on the terminal; `exclude`: also left
    /// out and the calibration repeated, one pose at a time).
    pub outliers: OutlierChoice,
    /// How far a pose's RMS residual (whitened) may stand above the
    /// residuals' robust σ before it is an outlier, in σ.
    pub outlier_sigma: f64,
    /// Newton–Raphson's iteration cap (a run that reaches it has not
    /// converged, and the command exits non-zero). Ill-conditioned fits
    /// (few poses for the parameters) take hundreds of damped steps: the
    /// default run's 12-pose cut needs 408 to reach its minimum, whose E_T is
    /// 20 % below that of its 50th iterate.
    pub max_iterations: usize,
}

/// `identification.control`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ControlSpec {
    /// Every k-th measured pose (the k-th, 2k-th, …).
    Every {
        /// k ≥ 2.
        every: usize,
    },
    /// These poses, by the log's pose index.
    Poses(Vec<usize>),
    /// This fraction of the measured poses, spread evenly over them.
    Fraction(f64),
}

impl ControlSpec {
    /// Which of `labels` (the measured poses' indices, in order) are held out.
    pub(crate) fn held_out(&self, labels: &[usize]) -> Vec<bool> {
        let n = labels.len();
        match self {
            ControlSpec::Every { every } => (0..n).map(|k| (k + 1) % every.max(&1) == 0).collect(),
            ControlSpec::Poses(list) => labels.iter().map(|l| list.contains(l)).collect(),
            ControlSpec::Fraction(f) => (0..n)
                .map(|k| ((k + 1) as f64 * f).floor() > (k as f64 * f).floor())
                .collect(),
        }
    }
}

impl Default for IdentificationSpec {
    fn default() -> Self {
        IdentificationSpec {
            algorithms: vec![Estimator::NewtonRaphson, Estimator::IteratedEkf],
            splits: vec![102],
            priority: Priority::default(),
            rtol: identifiability::RTOL,
            noise_mm: None,
            prior: PriorSpec::default(),
            sensor_gain: false,
            joint_compliance: false,
            shared_points: false,
            control: None,
            outliers: OutlierChoice::Flag,
            outlier_sigma: 5.0,
            max_iterations: 1000,
        }
    }
}

/// `[identification.prior]`: the prior σ of each parameter group, mm and
/// mrad, in `[truth]`'s keys; each absent key is `[truth]`'s spread.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PriorSpec {
    /// Robot translations `a_j b_j c_7`, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translation_mm: Option<f64>,
    /// Robot rotations `alpha_j beta_j gamma_7` (and a tracker's), mrad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_mrad: Option<f64>,
    /// Ground points (and a tracker's position), mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_mm: Option<f64>,
    /// Gripper points (a tracker's reflectors), mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gripper_mm: Option<f64>,
    /// Zero-setting errors, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dl_mm: Option<f64>,
}

impl Scenario {
    /// The identification's prior, in SI: `[identification.prior]` over
    /// `[truth]`'s spreads.
    pub fn prior(&self) -> Perturbation {
        let (p, t) = (&self.identification.prior, &self.truth);
        TruthSpec {
            translation_mm: p.translation_mm.unwrap_or(t.translation_mm),
            rotation_mrad: p.rotation_mrad.unwrap_or(t.rotation_mrad),
            ground_mm: p.ground_mm.unwrap_or(t.ground_mm),
            gripper_mm: p.gripper_mm.unwrap_or(t.gripper_mm),
            dl_mm: p.dl_mm.unwrap_or(t.dl_mm),
        }
        .perturbation()
    }
}

/// `[outputs]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Write `log.mcap`.
    pub mcap: bool,
    /// Write `bench.rrd`.
    pub rrd: bool,
    /// Write SVG plots.
    pub plots: bool,
    /// Run the ISO 9283 test on the same true robot and report RP and vAP
    /// beside the calibration's pose errors (the floor they are held against).
    pub iso9283: bool,
    /// Which model is exported (`calibrated-robot.*`, `parameters.csv`):
    /// `{ split = N, method = "nr" }`, each absent one by the rule of
    /// [`crate::report::export::choose`].
    pub export: ExportChoice,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            mcap: true,
            rrd: true,
            plots: true,
            iso9283: false,
            export: ExportChoice::default(),
        }
    }
}

/// `[iso9283]`: how the ISO 9283 test runs (`wirecal iso9283`, `outputs.iso9283`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IsoSpec {
    /// Cycles of each test (the standard's 30).
    pub cycles: usize,
    /// Cycles under `--quick`.
    pub quick_cycles: usize,
    /// Offset of the vAP pre-poses along each base axis, mm.
    pub approach_mm: f64,
}

impl Default for IsoSpec {
    fn default() -> Self {
        IsoSpec {
            cycles: crate::bench::iso9283::CYCLES,
            quick_cycles: 10,
            approach_mm: crate::bench::iso9283::APPROACH * 1e3,
        }
    }
}

/// `[targets]`: after calibration, the true robot on the bench at target
/// poses, nominal and corrected (see [`crate::bench::targets`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetSpec {
    /// Targets drawn in the rig's workspace (0: no test).
    pub count: usize,
    /// Targets under `--quick` (at most `count`).
    pub quick_count: usize,
    /// A correction turning any joint by more than this is refused, degrees
    /// (`wirecal correct --max-joint-deg`).
    pub max_joint_deg: f64,
    /// A correction moving the tool by more than this is refused, mm
    /// (`wirecal correct --max-tool-mm`).
    pub max_tool_mm: f64,
}

impl Default for TargetSpec {
    fn default() -> Self {
        let b = crate::kinematics::correct::Bound::default();
        TargetSpec {
            count: 0,
            quick_count: 10,
            max_joint_deg: b.joint.to_degrees(),
            max_tool_mm: b.tool * 1e3,
        }
    }
}

/// `[registration]`: how the robots are registered on the cell for the
/// figure as a user gets it ([`crate::bench::touch`]): the base on touched-up
/// points, the tool centre point by the 4-point method.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationSpec {
    /// Points of known position the base is registered on (at least 3).
    pub points: usize,
    /// How far the 4-point method turns the tool about its x and y axes, degrees.
    pub tcp_angle_deg: f64,
    /// The user's pointing error at each touch, one standard deviation per
    /// axis, mm, on top of the robot's own repeatability (which the bench's
    /// touch-ups carry).
    pub pointing_mm: f64,
    /// How far from the TCP the 6-point method's points of the tool's x and z
    /// axes are, mm: the tool's orientation is taught from two more touches
    /// of the 4-point method's point; 0 leaves it as the model has it.
    pub orientation_mm: f64,
}

impl Default for RegistrationSpec {
    fn default() -> Self {
        let t = crate::bench::touch::TouchSpec::default();
        RegistrationSpec {
            points: t.points,
            tcp_angle_deg: t.tcp_angle.to_degrees(),
            pointing_mm: t.pointing * 1e3,
            orientation_mm: t.orientation * 1e3,
        }
    }
}

impl RegistrationSpec {
    /// The touch-ups it asks for, with the poses' final approach.
    pub(crate) fn touch(&self, poses: &PoseSpec) -> crate::bench::touch::TouchSpec {
        crate::bench::touch::TouchSpec {
            points: self.points,
            tcp_angle: self.tcp_angle_deg.to_radians(),
            pointing: self.pointing_mm * 1e-3,
            orientation: self.orientation_mm * 1e-3,
            approach: poses.one_sided(),
        }
    }
}

impl TargetSpec {
    /// The bound past which a correction is refused.
    pub(crate) fn bound(&self) -> crate::kinematics::correct::Bound {
        crate::kinematics::correct::Bound {
            joint: self.max_joint_deg.to_radians(),
            tool: self.max_tool_mm * 1e-3,
        }
    }

    /// Targets to visit.
    pub fn count(&self, quick: bool) -> usize {
        if quick {
            self.quick_count.min(self.count)
        } else {
            self.count
        }
    }
}

impl IsoSpec {
    /// Cycles to run.
    pub(crate) fn cycles(&self, quick: bool) -> usize {
        if quick {
            self.quick_cycles.min(self.cycles)
        } else {
            self.cycles
        }
    }
}

/// `[sweep]`: the scenario is run once per configuration and trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Configurations: rig asset and sensor count.
    pub configs: Vec<RigSpec>,
    /// Trials per configuration, each with its own seed (`seed + trial`).
    pub trials: usize,
    /// Trials per configuration under `--quick`.
    #[serde(default)]
    pub quick_trials: Option<usize>,
}

/// `[compare]`: rigs measured and identified on one truth and one pose set
/// (the first rig's workspace), reported side by side. `[[expect]]`s name
/// their rig by `config`; the ISO 9283 indices need none.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// The rigs, each with the keys of `[rig]`.
    pub rigs: Vec<RigSpec>,
}

/// One `[[expect]]`: a bound on one figure of the results.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectation {
    /// Which figure: `E_T`, `E_T_max`, `E_Spos`, `E_Srot` (mm, mm, mm, mrad),
    /// `rank`, the ISO 9283 test's worst `RP`, `RP_rot`, `vAP`, `vAP_rot`
    /// (mm, mrad, mm, mrad; stage, algorithm, split and set do not apply), or
    /// the target test's `target_pos`, `target_rot`, `target_gain` (mm, mrad,
    /// a ratio; stage before or after; algorithm, split and set do not apply).
    pub index: String,
    /// `before` or `after` calibration.
    #[serde(default = "after")]
    pub stage: String,
    /// Estimator (ignored for `before` and `rank`).
    #[serde(default)]
    pub algorithm: Option<Estimator>,
    /// Calibration-set size (default: the first split).
    #[serde(default)]
    pub split: Option<usize>,
    /// `calibration` or `control` set (for E_T and E_T_max).
    #[serde(default = "calibration")]
    pub set: String,
    /// For sweeps: the sweep configuration's rig asset and sensor count.
    #[serde(default)]
    pub config: Option<RigSpec>,
    /// For sweeps: `mean` (default) or `max` over trials.
    #[serde(default)]
    pub over_trials: Option<String>,
    /// Upper bound, in the index's unit.
    #[serde(default)]
    pub max: Option<f64>,
    /// Lower bound, in the index's unit.
    #[serde(default)]
    pub min: Option<f64>,
}

/// The expectation indices that read the target test (`[targets]`): the RMS
/// position and orientation errors (mm, mrad; `stage` before or after
/// correction) and `target_gain`, the after/before ratio of the RMS position error.
pub(crate) const TARGET_INDICES: [&str; 3] = ["target_pos", "target_rot", "target_gain"];

/// The expectation indices that read the figure as a user gets it
/// (`registered` in `report.json`): the RMS tool position and orientation
/// error (mm, mrad) of the registered nominal (`stage = "before"`),
/// calibrated (`"after"`) or true geometry (`"floor"`) on the calibration,
/// control or target poses (`set`).
pub(crate) const REGISTERED_INDICES: [&str; 2] = ["registered_pos", "registered_rot"];

/// The expectation indices that read the ISO 9283 test's worst figures.
pub(crate) const ISO_INDICES: [&str; 4] = ["RP", "RP_rot", "vAP", "vAP_rot"];

fn after() -> String {
    "after".into()
}

fn calibration() -> String {
    "calibration".into()
}

/// A loaded scenario and where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The scenario.
    pub scenario: Scenario,
    /// Its final text (after `--set` and `--seed`), as recorded in the log.
    pub text: String,
    /// Where it was read from (`<builtin>/scenarios/default.toml` for the default).
    pub path: PathBuf,
}

impl Loaded {
    /// Resolves an asset path relative to the scenario file.
    pub(crate) fn asset(&self, name_or_path: &str) -> String {
        resolve_asset(&self.path, name_or_path)
    }

    /// The scenario's robot: `robot.asset` read with `robot.tip` and
    /// `robot.package_path`; an error in those names the scenario's key.
    pub fn robot(&self) -> Result<crate::model::robot::Robot> {
        load_robot(&self.path, &self.text, &self.scenario.robot)
    }

    /// `robot.tip` and `robot.package_path`, paths relative to the scenario file.
    pub fn urdf_options(&self) -> crate::model::urdf::UrdfOptions {
        urdf_options(&self.path, &self.scenario.robot)
    }

    /// The files a run reads: the scenario, its robot and rig assets,
    /// compensation tables and pose grid (built-in names are not files and
    /// are left out).
    pub fn input_files(&self) -> Vec<PathBuf> {
        let s = &self.scenario;
        let rigs = match (&s.sweep, &s.compare) {
            (Some(sw), _) => sw.configs.iter().collect(),
            (None, Some(c)) => c.rigs.iter().collect(),
            (None, None) => vec![&s.rig],
        };
        let mut names = vec![s.robot.asset.as_str()];
        for rig in rigs {
            names.push(&rig.asset);
            names.extend(rig.compensation.as_deref());
        }
        let mut files = vec![self.path.clone()];
        files.extend(
            names
                .into_iter()
                .map(|n| PathBuf::from(self.asset(n)))
                .filter(|p| p.is_file()),
        );
        // The grid the poses are read from (already resolved beside the scenario).
        files.extend(s.poses.file.as_deref().map(PathBuf::from));
        files
    }
}

fn urdf_options(scenario_path: &Path, spec: &RobotSpec) -> crate::model::urdf::UrdfOptions {
    crate::model::urdf::UrdfOptions {
        tip: spec.tip.clone(),
        package_path: spec
            .package_path
            .iter()
            .map(|p| PathBuf::from(resolve_asset(scenario_path, p)))
            .collect(),
    }
}

fn load_robot(
    scenario_path: &Path,
    text: &str,
    spec: &RobotSpec,
) -> Result<crate::model::robot::Robot> {
    let options = urdf_options(scenario_path, spec);
    let mut robot =
        crate::model::robot::Robot::load_with(&resolve_asset(scenario_path, &spec.asset), &options)
            .map_err(|e| {
                // The error is about the scenario's key when it names the option itself.
                let key = match e.place() {
                    Some("tip") => "robot.tip",
                    Some("package_path") => "robot.package_path",
                    Some(p) if p.starts_with("tip link") => "robot.tip",
                    _ => return e,
                };
                assets::with_location(e.context_at(scenario_path, key), text)
            })?;
    if let Some(m) = &spec.joint_map {
        m.check_joints(&robot).map_err(|e| {
            assets::with_location(e.context_at(scenario_path, "robot.joint_map"), text)
        })?;
        robot.joint_map = Some(m.clone());
    }
    Ok(robot)
}

/// An asset's built-in name, or its path relative to the scenario file at `scenario_path`.
fn resolve_asset(scenario_path: &Path, name_or_path: &str) -> String {
    let is_builtin = assets::BUILTIN_ROBOTS
        .iter()
        .chain(assets::BUILTIN_RIGS)
        .any(|(n, _)| *n == name_or_path);
    if is_builtin || Path::new(name_or_path).is_absolute() {
        return name_or_path.to_string();
    }
    match scenario_path.parent() {
        Some(dir) if !scenario_path.starts_with("<builtin>") => {
            dir.join(name_or_path).display().to_string()
        }
        _ => name_or_path.to_string(),
    }
}

/// Loads a scenario file (or the embedded default), applies `key=value`
/// overrides and an optional seed, and validates it. The overrides edit the
/// file's own text, so every line keeps its number; an error on a line an
/// override wrote names it as ``override `KEY=VALUE` ``.
pub fn load(path: Option<&Path>, overrides: &[String], seed: Option<u64>) -> Result<Loaded> {
    let (path, text) = match path {
        Some(p) => (
            p.to_path_buf(),
            std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?,
        ),
        None => (
            PathBuf::from("<builtin>/scenarios/default.toml"),
            DEFAULT.to_string(),
        ),
    };
    load_resolved(path, text, overrides, seed, true)
}

/// As [`load`], from text already read (`path` names it in errors and
/// resolves its relative paths): a log's recorded scenario, with overrides.
pub(crate) fn load_with(
    path: PathBuf,
    text: String,
    overrides: &[String],
    seed: Option<u64>,
) -> Result<Loaded> {
    load_resolved(path, text, overrides, seed, false)
}

/// As [`load_with`]; `resolve`: the per-joint physics checked against the
/// scenario's robot and completed from its defaults
/// ([`PhysicsConfig::resolve`]; a log's recorded scenario is not, as its
/// robot is the log's and its bench has run).
fn load_resolved(
    path: PathBuf,
    text: String,
    overrides: &[String],
    seed: Option<u64>,
    resolve: bool,
) -> Result<Loaded> {
    // Parse once as a table, to report syntax errors with their line and column.
    let _: toml::Table = assets::parse_toml(&path, &text)?;
    let (mut scenario, final_text): (Scenario, String) = if overrides.is_empty() && seed.is_none() {
        (assets::parse_toml(&path, &text)?, text)
    } else {
        let mut doc: toml_edit::DocumentMut = text
            .parse()
            .map_err(|e| Error::at(&path, "document", format!("{e}")))?;
        for o in overrides {
            apply_override(&mut doc, o)?;
        }
        if let Some(s) = seed {
            doc.insert("seed", toml_edit::value(s as i64));
        }
        let merged = doc.to_string();
        let scenario = toml::from_str(&merged).map_err(|e| {
            let at = e.span().map(|s| assets::line_col(&merged, s.start));
            let place = match (
                at,
                at.and_then(|(line, _)| written_by(&merged, overrides, line)),
            ) {
                (Some((l, c)), Some(o)) => format!("override `{o}` (line {l}, column {c})"),
                (Some((l, c)), None) => format!("line {l}, column {c}"),
                _ => "document".to_string(),
            };
            Error::at(&path, place, e.message().to_string()).with_underlying(e)
        })?;
        (scenario, merged)
    };
    resolve_grid(&mut scenario, &path, &final_text)?;
    let resolved = if resolve {
        resolve_physics(&mut scenario, &path, &final_text)
    } else {
        Ok(())
    };
    resolved.and_then(|()| validate(&scenario)).map_err(|e| {
        let overridden = e.place().and_then(|p| {
            overrides
                .iter()
                .find(|o| o.split_once('=').is_some_and(|(k, _)| k.trim() == p))
        });
        let e = assets::with_location(e.in_file(&path), &final_text);
        match overridden {
            Some(o) => {
                let place = format!("{}, from override `{o}`", e.place().unwrap_or_default());
                e.with_place(place)
            }
            None => e,
        }
    })?;
    Ok(Loaded {
        scenario,
        text: final_text,
        path,
    })
}

/// The override whose value sits on `line` of the edited text.
fn written_by<'a>(text: &str, overrides: &'a [String], line: usize) -> Option<&'a String> {
    overrides.iter().find(|o| {
        o.split_once('=')
            .and_then(|(k, _)| assets::locate(text, k.trim()))
            .is_some_and(|(l, _)| l == line)
    })
}

/// Loads a scenario from text already read (a shard file's copy).
pub fn load_text(path: &Path, text: &str) -> Result<Loaded> {
    let mut scenario: Scenario = assets::parse_toml(path, text)?;
    resolve_grid(&mut scenario, path, text)?;
    resolve_physics(&mut scenario, path, text)
        .and_then(|()| validate(&scenario))
        .map_err(|e| e.in_file(path))?;
    Ok(Loaded {
        scenario,
        text: text.to_string(),
        path: path.to_path_buf(),
    })
}

/// Makes `[poses] file` relative to the scenario file's folder and reads it
/// once, so a bad grid is reported (file and line) when the scenario loads.
/// The poses count toward `identification.splits` as `count` does.
fn resolve_grid(s: &mut Scenario, scenario_path: &Path, text: &str) -> Result<()> {
    let Some(file) = &s.poses.file else {
        return Ok(());
    };
    let mut p = PathBuf::from(file);
    if p.is_relative()
        && !scenario_path.starts_with("<builtin>")
        && let Some(dir) = scenario_path.parent()
    {
        p = dir.join(p);
    }
    let robot = load_robot(scenario_path, text, &s.robot)?;
    let grid = crate::design::plan::grid::read(&p, &robot)?;
    s.poses.count = grid.len() + s.poses.control;
    s.poses.file = Some(p.display().to_string());
    Ok(())
}

/// Checks `[physics]`'s per-joint vectors against the scenario's robot, each
/// not given set to the robot's defaults ([`PhysicsConfig::resolve`]): a 6R
/// arm's are the scenario's defaults as they were.
fn resolve_physics(s: &mut Scenario, scenario_path: &Path, text: &str) -> Result<()> {
    let table: toml::Table = assets::parse_toml(scenario_path, text)?;
    let physics = table.get("physics").and_then(toml::Value::as_table);
    let given: Vec<&str> = PhysicsConfig::PER_JOINT_KEYS
        .into_iter()
        .filter(|k| physics.is_some_and(|p| p.contains_key(*k)))
        .collect();
    let robot = load_robot(scenario_path, text, &s.robot)?;
    s.physics.resolve(&robot, &given)
}

/// Sets a dotted key (`physics.dt=0.002`, `identification.splits=[50,80]`).
/// The value is read as TOML, or as a string when it is not valid TOML.
fn apply_override(doc: &mut toml_edit::DocumentMut, item: &str) -> Result<()> {
    let (key, raw) = item.split_once('=').ok_or_else(|| {
        Error::input("expected key=value").with_place(format!("override `{item}`"))
    })?;
    let mut value: toml_edit::Value = raw
        .trim()
        .parse()
        .unwrap_or_else(|_| toml_edit::Value::from(raw));
    // The default spacing, not the command line's.
    value.decor_mut().clear();
    let parts: Vec<&str> = key.trim().split('.').collect();
    let mut cur: &mut dyn toml_edit::TableLike = doc.as_table_mut();
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p)
            .or_insert(toml_edit::table())
            .as_table_like_mut()
            .ok_or_else(|| {
                Error::input(format!("`{p}` is not a table"))
                    .with_place(format!("override `{item}`"))
            })?;
    }
    cur.insert(parts[parts.len() - 1], toml_edit::Item::Value(value));
    Ok(())
}

/// Largest truth perturbation σ a scenario may ask for, mm or mrad.
pub(crate) const MAX_TRUTH_SIGMA: f64 = 100.0;
/// Most ISO 9283 cycles a scenario may ask for (the standard asks for 30).
pub(crate) const MAX_CYCLES: usize = 1_000;
/// Most targets a scenario's target test may visit.
pub(crate) const MAX_TARGETS: usize = 100_000;
/// Most touch-up points a registration may ask for.
pub(crate) const MAX_TOUCH_POINTS: usize = 100;
/// Most trials per sweep configuration.
pub(crate) const MAX_TRIALS: usize = 10_000;

/// Refuses a scenario at `place` with `msg`.
fn refuse(place: &str, msg: String) -> Result<()> {
    Err(Error::input(msg).with_place(place))
}

/// Every bound of a scenario, in the order its tables are read: the first
/// one broken is the error.
fn validate(s: &Scenario) -> Result<()> {
    validate_name(s)?;
    validate_truth(s)?;
    s.physics.validate()?;
    if s.poses.count == 0 || s.poses.count > MAX_POSES {
        return refuse(
            "poses.count",
            format!(
                "expected a pose count in 1..={MAX_POSES}, found {}",
                s.poses.count
            ),
        );
    }
    validate_identification(s)?;
    validate_prior(s)?;
    validate_export(s)?;
    validate_tests(s)?;
    if !(s.poses.approach_deg.is_finite()
        && s.poses.approach_deg > 0.0
        && s.poses.approach_deg <= 45.0)
    {
        return refuse(
            "poses.approach_deg",
            format!(
                "expected an angle in (0°, 45°], found {}",
                s.poses.approach_deg
            ),
        );
    }
    validate_sweep_and_compare(s)?;
    for (i, e) in s.expect.iter().enumerate() {
        validate_expectation(s, i, e)?;
    }
    Ok(())
}

/// The name is the default output folder out/NAME: one plain folder name.
fn validate_name(s: &Scenario) -> Result<()> {
    if s.name.is_empty()
        || s.name == "."
        || s.name == ".."
        || s.name.contains(['/', '\\'])
        || s.name.chars().any(char::is_control)
    {
        return refuse(
            "name",
            format!(
                "expected a plain folder name (the run goes to out/NAME), found {:?}",
                s.name
            ),
        );
    }
    Ok(())
}

/// The truth's perturbation σ.
fn validate_truth(s: &Scenario) -> Result<()> {
    let t = &s.truth;
    for (k, v) in [
        ("truth.translation_mm", t.translation_mm),
        ("truth.rotation_mrad", t.rotation_mrad),
        ("truth.ground_mm", t.ground_mm),
        ("truth.gripper_mm", t.gripper_mm),
        ("truth.dl_mm", t.dl_mm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return refuse(
                k,
                format!("expected a non-negative standard deviation, found {v}"),
            );
        }
        // A perturbation is a manufacturing tolerance; past this the arm is
        // another robot, and the identifier's linearisation means nothing.
        if v > MAX_TRUTH_SIGMA {
            return refuse(
                k,
                format!(
                    "expected a standard deviation of at most {MAX_TRUTH_SIGMA} (mm or mrad; the paper's are 1), found {v}"
                ),
            );
        }
    }
    Ok(())
}

/// The identification's estimators, splits, tolerances and control set.
fn validate_identification(s: &Scenario) -> Result<()> {
    let id = &s.identification;
    if id.algorithms.is_empty() {
        return refuse(
            "identification.algorithms",
            "expected at least one of nr, ekf, ekf1".into(),
        );
    }
    if id.splits.is_empty() {
        return refuse(
            "identification.splits",
            "expected at least one calibration-set size".into(),
        );
    }
    if let Some(&n) = id.splits.iter().find(|&&n| n == 0 || n > s.poses.count) {
        return refuse(
            "identification.splits",
            format!(
                "expected sizes in 1..={} (poses.count), found {n}: set the splits with the count \
                 (a split above the poses measured, when some are infeasible, uses them all)",
                s.poses.count
            ),
        );
    }
    if !(id.rtol > 0.0 && id.rtol < 1.0) {
        return refuse(
            "identification.rtol",
            format!("expected a tolerance in (0, 1), found {}", id.rtol),
        );
    }
    match &id.control {
        Some(ControlSpec::Every { every }) if *every < 2 => {
            return refuse(
                "identification.control",
                format!("expected every = 2 or more (every k-th pose held out), found {every}"),
            );
        }
        Some(ControlSpec::Fraction(f)) if !(*f > 0.0 && *f < 1.0) => {
            return refuse(
                "identification.control",
                format!("expected a fraction in (0, 1) of the poses held out, found {f}"),
            );
        }
        Some(ControlSpec::Poses(p)) if p.is_empty() => {
            return refuse(
                "identification.control",
                "expected a list of pose indices to hold out, found an empty one".into(),
            );
        }
        _ => {}
    }
    if !(1..=10_000).contains(&id.max_iterations) {
        return refuse(
            "identification.max_iterations",
            format!("expected 1..=10000 iterations, found {}", id.max_iterations),
        );
    }
    if !(id.outlier_sigma.is_finite() && id.outlier_sigma > 1.0) {
        return refuse(
            "identification.outlier_sigma",
            format!("expected a threshold above 1 σ, found {}", id.outlier_sigma),
        );
    }
    if let Some(n) = id.noise_mm
        && !(n.is_finite() && (0.0..=100.0).contains(&n))
    {
        return refuse(
            "identification.noise_mm",
            format!("expected a noise σ from 0 to 100 mm, found {n}"),
        );
    }
    Ok(())
}

/// The identification's prior σ.
fn validate_prior(s: &Scenario) -> Result<()> {
    let id = &s.identification;
    let p = &id.prior;
    for (k, v) in [
        ("identification.prior.translation_mm", p.translation_mm),
        ("identification.prior.rotation_mrad", p.rotation_mrad),
        ("identification.prior.ground_mm", p.ground_mm),
        ("identification.prior.gripper_mm", p.gripper_mm),
        ("identification.prior.dl_mm", p.dl_mm),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v >= 0.0)
        {
            return refuse(
                k,
                format!(
                    "expected a non-negative standard deviation (0: known exactly, held at nominal), found {v}"
                ),
            );
        }
    }
    Ok(())
}

/// The exported split and method: ones the identification runs.
fn validate_export(s: &Scenario) -> Result<()> {
    let id = &s.identification;
    let ex = &s.outputs.export;
    if let Some(n) = ex.split
        && !id.splits.contains(&n)
    {
        return refuse(
            "outputs.export.split",
            format!(
                "expected one of identification.splits ({}), found {n}",
                id.splits
                    .iter()
                    .map(|n| n.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    if let Some(m) = ex.method
        && !id.algorithms.contains(&m)
    {
        return refuse(
            "outputs.export.method",
            format!(
                "expected one of identification.algorithms ({}), found {m}",
                id.algorithms
                    .iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    Ok(())
}

/// The ISO 9283 test, the target test and the registration.
fn validate_tests(s: &Scenario) -> Result<()> {
    let iso = &s.iso9283;
    if !(2..=MAX_CYCLES).contains(&iso.cycles) || !(2..=MAX_CYCLES).contains(&iso.quick_cycles) {
        return refuse(
            "iso9283.cycles",
            format!(
                "expected 2..={MAX_CYCLES} cycles (and quick_cycles), found {} and {}",
                iso.cycles, iso.quick_cycles
            ),
        );
    }
    if !(iso.approach_mm.is_finite() && iso.approach_mm > 0.0) {
        return refuse(
            "iso9283.approach_mm",
            format!("expected a positive distance, found {}", iso.approach_mm),
        );
    }
    if s.targets.count > MAX_TARGETS {
        return refuse(
            "targets.count",
            format!(
                "expected at most {MAX_TARGETS} targets, found {}",
                s.targets.count
            ),
        );
    }
    let t = &s.targets;
    for (k, v) in [
        ("targets.max_joint_deg", t.max_joint_deg),
        ("targets.max_tool_mm", t.max_tool_mm),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return refuse(k, format!("expected a positive bound, found {v}"));
        }
    }
    let r = &s.registration;
    if r.points < 3 || r.points > MAX_TOUCH_POINTS {
        return refuse(
            "registration.points",
            format!(
                "expected 3..={MAX_TOUCH_POINTS} points to register the base on, found {}",
                r.points
            ),
        );
    }
    if !(r.tcp_angle_deg.is_finite() && r.tcp_angle_deg > 0.0 && r.tcp_angle_deg <= 80.0) {
        return refuse(
            "registration.tcp_angle_deg",
            format!("expected an angle in (0°, 80°], found {}", r.tcp_angle_deg),
        );
    }
    if !(r.orientation_mm.is_finite() && (0.0..=1000.0).contains(&r.orientation_mm)) {
        return refuse(
            "registration.orientation_mm",
            format!(
                "expected a distance in [0, 1000] mm (0: no orientation teach), found {}",
                r.orientation_mm
            ),
        );
    }
    if !(r.pointing_mm.is_finite() && r.pointing_mm >= 0.0) {
        return refuse(
            "registration.pointing_mm",
            format!("expected a non-negative σ, found {}", r.pointing_mm),
        );
    }
    Ok(())
}

/// A sweep or a comparison, not both, and each well formed.
fn validate_sweep_and_compare(s: &Scenario) -> Result<()> {
    if s.targets.count > 0 && s.sweep.is_some() {
        return refuse(
            "targets.count",
            "a sweep does not run the target test: expected 0 with a [sweep]".into(),
        );
    }
    if let Some(sw) = &s.sweep
        && (sw.configs.is_empty()
            || !(1..=MAX_TRIALS).contains(&sw.trials)
            || sw
                .quick_trials
                .is_some_and(|q| !(1..=MAX_TRIALS).contains(&q)))
    {
        return refuse(
            "sweep",
            format!("expected at least one config and 1..={MAX_TRIALS} trials"),
        );
    }
    if let Some(c) = &s.compare {
        if s.sweep.is_some() {
            return refuse(
                "compare",
                "a comparison runs each rig once: expected [compare] or [sweep], not both".into(),
            );
        }
        if c.rigs.len() < 2 {
            return refuse(
                "compare.rigs",
                format!("expected two rigs or more, found {}", c.rigs.len()),
            );
        }
    }
    Ok(())
}

/// The `i`-th expectation: an index the run computes, its stage, set and bound.
fn validate_expectation(s: &Scenario, i: usize, e: &Expectation) -> Result<()> {
    let place = format!("expect[{i}]");
    if ISO_INDICES.contains(&e.index.as_str()) {
        if s.sweep.is_some() {
            return refuse(
                &place,
                format!(
                    "index `{}`: a sweep does not run the ISO 9283 test",
                    e.index
                ),
            );
        }
    } else if TARGET_INDICES.contains(&e.index.as_str()) {
        if s.targets.count == 0 {
            return refuse(
                &place,
                format!(
                    "index `{}` needs the target test: expected targets.count > 0",
                    e.index
                ),
            );
        }
    } else if REGISTERED_INDICES.contains(&e.index.as_str()) {
        if s.sweep.is_some() {
            return refuse(
                &place,
                format!("index `{}`: a sweep does not register its robots", e.index),
            );
        }
        if e.set == "targets" && s.targets.count == 0 {
            return refuse(
                &place,
                format!(
                    "index `{}` on set targets needs the target test: expected targets.count > 0",
                    e.index
                ),
            );
        }
    } else if !["E_T", "E_T_max", "E_Spos", "E_Srot", "rank"].contains(&e.index.as_str()) {
        return refuse(
            &place,
            format!(
                "index `{}`: expected E_T, E_T_max, E_Spos, E_Srot, rank, RP, RP_rot, vAP, vAP_rot, target_pos, target_rot, target_gain, registered_pos or registered_rot",
                e.index
            ),
        );
    }
    let floored = REGISTERED_INDICES.contains(&e.index.as_str())
        || ["target_pos", "target_rot"].contains(&e.index.as_str());
    if !(["before", "after"].contains(&e.stage.as_str()) || floored && e.stage == "floor") {
        return refuse(
            &place,
            format!(
                "stage `{}`: expected before or after{}",
                e.stage,
                if floored { " (or floor)" } else { "" }
            ),
        );
    }
    let targeted = REGISTERED_INDICES.contains(&e.index.as_str());
    if !(["calibration", "control"].contains(&e.set.as_str()) || targeted && e.set == "targets") {
        return refuse(
            &place,
            format!(
                "set `{}`: expected calibration or control{}",
                e.set,
                if targeted { " (or targets)" } else { "" }
            ),
        );
    }
    if e.max.is_none() && e.min.is_none() {
        return refuse(&place, "expected a bound: max, min or both".into());
    }
    if let Some(o) = &e.over_trials
        && !["mean", "max"].contains(&o.as_str())
    {
        return refuse(&place, format!("over_trials `{o}`: expected mean or max"));
    }
    Ok(())
}
