//! `wirecal design-rig compare`: rig layouts side by side, by observability
//! over a pose set and by the calibration accuracy the bench and the
//! identifier reach with them.
//!
//! Each layout is a built-in rig, an asset file or one generated here
//! ([`crate::design::layout`]). Generated assets are written next to the report and
//! the trials run as a scenario sweep written there too (`design-scenario.toml`),
//! so `wirecal run` on it repeats them.

use crate::design::layout::Isotropy;
use crate::design::layout::isotropic::{self, IsotropicSpec};
use crate::design::layout::portal::{self, PortalSpec};
use crate::error::{Error, Result};
use crate::identify::identifiability::Observability;
use crate::identify::{self, Settings};
use crate::model::Model;
use crate::model::poses;
use crate::model::rig::{Layout, Rig};
use crate::model::robot::Robot;
use crate::report::table::Table;
use crate::seeds::Seeds;
use crate::study::pipeline;
use crate::study::prediction::{self, PredictOptions, SplitPrediction};
use crate::study::scenario;
use crate::study::sweep::Stat;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The layouts compared when none are named: the shipped isotropic rig, one
/// synthesised at the same frame distance, and the shipped portal.
pub const DEFAULT_LAYOUTS: &[&str] = &["isotropic", "gen:isotropic", "portal"];

/// One layout to compare, as named on the command line.
#[derive(Debug, Clone)]
pub enum LayoutSpec {
    /// A built-in rig name or an asset file, with an optional sensor count (`NAME@N`).
    Asset(String, Option<usize>),
    /// An isotropic layout synthesised here.
    Isotropic(IsotropicSpec),
    /// A portal generated here.
    Portal(PortalSpec),
}

fn number(token: &str, key: &str, value: &str) -> Result<f64> {
    value.parse::<f64>().map_err(|_| {
        Error::input(format!(
            "layout `{token}`: {key}: expected a number, found `{value}`"
        ))
    })
}

impl LayoutSpec {
    /// Parses `isotropic`, `portal@4`, `rigs/mine.toml`,
    /// `gen:isotropic,distance=1.2,radius=0.12` or `gen:portal,sensors=4,width=2.0`.
    pub fn parse(token: &str) -> Result<LayoutSpec> {
        let Some(rest) = token.strip_prefix("gen:") else {
            return Ok(match token.rsplit_once('@') {
                Some((name, n)) => {
                    let n = n.parse::<usize>().map_err(|_| {
                        Error::input(format!(
                            "layout `{token}`: expected NAME@N with N a sensor count"
                        ))
                    })?;
                    LayoutSpec::Asset(name.to_string(), Some(n))
                }
                None => LayoutSpec::Asset(token.to_string(), None),
            });
        };
        let mut parts = rest.split(',');
        let kind = parts.next().unwrap_or_default();
        let pairs: Vec<(&str, &str)> = parts
            .map(|p| {
                p.split_once('=').ok_or_else(|| {
                    Error::input(format!("layout `{token}`: expected key=value, found `{p}`"))
                })
            })
            .collect::<Result<_>>()?;
        match kind {
            "isotropic" => {
                let mut s = IsotropicSpec::default();
                for (k, v) in pairs {
                    match k {
                        "distance" => s.distance = number(token, k, v)?,
                        "radius" => s.radius = number(token, k, v)?,
                        "max_width" => s.max_width = Some(number(token, k, v)?),
                        "max_height" => s.max_height = Some(number(token, k, v)?),
                        "min_z" => s.min_z = Some(number(token, k, v)?),
                        "name" => s.name = v.to_string(),
                        _ => {
                            return Err(Error::input(format!(
                                "layout `{token}`: unknown key `{k}`; expected distance, radius, max_width, max_height, min_z or name"
                            )));
                        }
                    }
                }
                Ok(LayoutSpec::Isotropic(s))
            }
            "portal" => {
                let mut s = PortalSpec::default();
                for (k, v) in pairs {
                    match k {
                        "distance" => s.distance = number(token, k, v)?,
                        "width" => s.width = number(token, k, v)?,
                        "height" => s.height = number(token, k, v)?,
                        "cross" => s.cross = number(token, k, v)?,
                        "sensors" => {
                            s.sensors = v.parse().map_err(|_| {
                                Error::input(format!(
                                    "layout `{token}`: sensors: expected a count 1..=6, found `{v}`"
                                ))
                            })?
                        }
                        "name" => s.name = v.to_string(),
                        _ => {
                            return Err(Error::input(format!(
                                "layout `{token}`: unknown key `{k}`; expected distance, width, height, sensors, cross or name"
                            )));
                        }
                    }
                }
                Ok(LayoutSpec::Portal(s))
            }
            _ => Err(Error::input(format!(
                "layout `{token}`: expected gen:isotropic or gen:portal after `gen:`"
            ))),
        }
    }
}

/// How to compare.
#[derive(Debug, Clone, Serialize)]
pub struct CompareOptions {
    /// Robot asset: built-in name or file.
    pub robot: String,
    /// A URDF robot's tip link (absent: its last link).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// Folders `package://` resolves against for a URDF robot.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub package_path: Vec<String>,
    /// Poses per trial (and for the observability analysis).
    pub poses: usize,
    /// Calibration poses per trial; the rest of the measured poses are the control set.
    pub calibration_poses: usize,
    /// Trials per layout (seeds `seed`, `seed + 1`, …).
    pub trials: usize,
    /// Master seed.
    pub seed: u64,
    /// The bench's ideal mode (noise-free readings).
    pub ideal: bool,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            robot: "doghi".into(),
            tip: None,
            package_path: Vec::new(),
            poses: 102,
            calibration_poses: 70,
            trials: 1,
            seed: 1,
            ideal: false,
        }
    }
}

/// Observability of a layout over the first trial's pose set (before the bench's feasibility checks).
#[derive(Debug, Clone, Serialize)]
pub struct ObservabilityFigures {
    /// Parameters of the model.
    pub parameters: usize,
    /// Numerical rank of the identification Jacobian: the identifiable count.
    pub rank: usize,
    /// Directions no reading sees (parameters minus rank).
    pub null_directions: usize,
    /// O1–O5 and the condition number of the identifiable subset.
    pub indices: Observability,
}

/// Calibration figures over the trials, metres.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrationFigures {
    /// Trials run.
    pub trials: usize,
    /// Poses the bench could measure.
    pub measured_poses: Stat,
    /// E_T on the control set before calibration.
    pub e_t_control_before: Stat,
    /// E_T on the control set after calibration (N-R).
    pub e_t_control_after: Stat,
    /// E_T on the calibration set after calibration (N-R).
    pub e_t_calibration_after: Stat,
    /// E_Spos before calibration (best-fit frames).
    pub e_spos_before: Stat,
    /// E_Spos after calibration (N-R, best-fit frames).
    pub e_spos_after: Stat,
    /// E_Srot after calibration (N-R, best-fit frames), rad.
    pub e_srot_after: Stat,
}

/// One compared layout.
#[derive(Debug, Clone, Serialize)]
pub struct LayoutResult {
    /// Label (the command-line token, or the generated asset's name).
    pub label: String,
    /// The rig asset the trials used.
    pub asset: String,
    /// Layout family.
    pub layout: Layout,
    /// Sensors, ground points, gripper points.
    pub sensors: usize,
    /// Ground points.
    pub ground_points: usize,
    /// Gripper points.
    pub gripper_points: usize,
    /// The wire Jacobian's isotropy at the rig's home pose.
    pub home_isotropy: Isotropy,
    /// Observability.
    pub observability: ObservabilityFigures,
    /// Calibration accuracy reached.
    pub calibration: CalibrationFigures,
    /// The accuracy predicted without the bench ([`crate::design::predict`])
    /// on the trials' pose sets, for the Monte Carlo figures to check.
    pub predicted: SplitPrediction,
    /// The picture of the rig and robot as the first trial had it (SVG, beside
    /// `design.json`), as a run's `rig.svg`.
    pub picture: Option<String>,
    /// That picture's SVG text (not serialised: the file `picture` names).
    #[serde(skip)]
    pub picture_svg: Option<String>,
}

/// `design.json` (schema `wirecal.design/1`).
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    /// Always `wirecal.design/1`.
    pub schema: &'static str,
    /// How the comparison ran.
    pub options: CompareOptions,
    /// Per layout, in the order given.
    pub layouts: Vec<LayoutResult>,
}

struct Resolved {
    label: String,
    asset: String,
    /// The sensor count the trials take of the asset (`NAME@N`).
    sensors: Option<usize>,
    rig: Rig,
}

fn resolve(specs: &[LayoutSpec], robot: &Robot, out: &Path) -> Result<Vec<Resolved>> {
    let mut done: Vec<Resolved> = Vec::with_capacity(specs.len());
    for spec in specs {
        let unique = |name: &str| {
            let taken = |n: &str| done.iter().any(|r| r.label == n);
            let mut label = name.to_string();
            let mut k = 2;
            while taken(&label) {
                label = format!("{name}-{k}");
                k += 1;
            }
            label
        };
        let (label, asset, sensors, rig) = match spec {
            LayoutSpec::Asset(name, n) => {
                let mut rig = Rig::load(name)?;
                if let Some(n) = n {
                    rig = rig.with_sensors(*n)?;
                }
                let label = unique(&match n {
                    Some(n) => format!("{name}@{n}"),
                    None => name.clone(),
                });
                let builtin = crate::model::assets::BUILTIN_RIGS
                    .iter()
                    .any(|(b, _)| b == name);
                let asset = if builtin {
                    name.clone()
                } else {
                    std::fs::canonicalize(name)
                        .map_err(|e| Error::io(Path::new(name), e))?
                        .display()
                        .to_string()
                };
                (label, asset, *n, rig)
            }
            LayoutSpec::Isotropic(s) => {
                let label = unique(&s.name);
                let syn = isotropic::synthesise(
                    robot,
                    &IsotropicSpec {
                        name: label.clone(),
                        ..s.clone()
                    },
                )?;
                (
                    label.clone(),
                    write_generated(out, &label, &syn.text)?,
                    None,
                    syn.rig,
                )
            }
            LayoutSpec::Portal(s) => {
                let label = unique(&s.name);
                let (rig, text) = portal::generate(
                    robot,
                    &PortalSpec {
                        name: label.clone(),
                        ..s.clone()
                    },
                )?;
                (
                    label.clone(),
                    write_generated(out, &label, &text)?,
                    None,
                    rig,
                )
            }
        };
        done.push(Resolved {
            label,
            asset,
            sensors,
            rig,
        });
    }
    Ok(done)
}

fn write_generated(out: &Path, label: &str, text: &str) -> Result<String> {
    let dir = out.join("rigs");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let path = dir.join(format!("{label}.toml"));
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(format!("rigs/{label}.toml"))
}

/// `robot.tip` and `robot.package_path` lines (absolute paths) for the written scenario.
fn robot_keys(options: &CompareOptions) -> String {
    let q = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut keys = String::new();
    if let Some(t) = &options.tip {
        keys += &format!("tip = {}\n", q(t));
    }
    if !options.package_path.is_empty() {
        let dirs: Vec<String> = options.package_path.iter().map(|p| q(p)).collect();
        keys += &format!("package_path = [{}]\n", dirs.join(", "));
    }
    keys
}

/// The URDF options of a comparison's robot.
fn urdf_options(options: &CompareOptions) -> crate::model::urdf::UrdfOptions {
    crate::model::urdf::UrdfOptions {
        tip: options.tip.clone(),
        package_path: options.package_path.iter().map(PathBuf::from).collect(),
    }
}

/// The trials as a scenario sweep: one configuration per layout.
fn scenario_text(options: &CompareOptions, robot: &str, layouts: &[Resolved]) -> String {
    let q = |s: &str| toml::Value::String(s.to_string()).to_string();
    // Real sensors are characterised and compensated first, as the paper did;
    // ideal ones have no curve to correct.
    let compensation = if options.ideal {
        ""
    } else {
        ", compensation = \"bench\""
    };
    let configs: Vec<String> = layouts
        .iter()
        .map(|l| {
            let n = l
                .sensors
                .map_or(String::new(), |n| format!(", sensors = {n}"));
            format!("    {{ asset = {}{n}{compensation} }},", q(&l.asset))
        })
        .collect();
    format!(
        "# Written by `wirecal design-rig compare`: the calibration trials of the comparison.\n\
         # `wirecal run design-scenario.toml` repeats them as a sweep.\n\
         name = \"design-rig\"\n\
         description = \"Rig layouts compared by the calibration accuracy reached\"\n\
         seed = {}\n\n\
         [robot]\nasset = {}\n{}\n\
         [physics]\nideal = {}\n\n\
         [poses]\ncount = {}\n\n\
         [identification]\nalgorithms = [\"nr\"]\nsplits = [{}]\n\n\
         [outputs]\nmcap = false\nrrd = false\nplots = false\n\n\
         [sweep]\ntrials = {}\nconfigs = [\n{}\n]\n",
        options.seed,
        q(robot),
        robot_keys(options),
        options.ideal,
        options.poses,
        options.calibration_poses,
        options.trials,
        configs.join("\n")
    )
}

/// Time spent per layout, for the command's progress lines (kept out of the report files,
/// which are the same bytes for the same inputs).
#[derive(Debug, Clone)]
pub struct Timing {
    /// Label.
    pub label: String,
    /// Observability analysis, s.
    pub observability: f64,
    /// All trials of the layout, summed over threads, s.
    pub trials: f64,
    /// The prediction over the trials' pose sets, s.
    pub prediction: f64,
}

/// Compares `specs` and writes `design.json`, `design.md`, the generated assets
/// and `design-scenario.toml` into `out`.
pub fn compare(
    specs: &[LayoutSpec],
    options: &CompareOptions,
    out: &Path,
) -> Result<(DesignReport, Vec<Timing>)> {
    check_options(specs, options)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let robot = Robot::load_with(&options.robot, &urdf_options(options))?;
    let layouts = resolve(specs, &robot, out)?;
    let scenario_path = out.join("design-scenario.toml");
    let text = scenario_text(options, &robot_asset(options)?, &layouts);
    std::fs::write(&scenario_path, &text).map_err(|e| Error::io(&scenario_path, e))?;
    let loaded = scenario::load(Some(&scenario_path), &[], None)?;
    let analysed = layouts
        .iter()
        .enumerate()
        .map(|(c, l)| analyse(c, l, &robot, &loaded, options))
        .collect::<Result<Vec<_>>>()?;
    let jobs = pipeline::sweep_jobs(&loaded, false);
    let reports: Vec<(usize, f64, crate::report::Report)> = jobs
        .par_iter()
        .map(|&(c, trial, seed)| {
            let t0 = Instant::now();
            // Each layout's first trial is drawn.
            let r = pipeline::trial_report(&loaded, c, seed, trial == 0)
                .map_err(|e| e.context(format_args!("layout `{}`", layouts[c].label)))?;
            Ok((c, t0.elapsed().as_secs_f64(), r))
        })
        .collect::<Result<_>>()?;
    let mut results = Vec::with_capacity(layouts.len());
    let mut timings = Vec::with_capacity(layouts.len());
    for (c, (l, mut a)) in layouts.iter().zip(analysed).enumerate() {
        let mine: Vec<&crate::report::Report> =
            reports.iter().filter(|r| r.0 == c).map(|r| &r.2).collect();
        a.timing.trials = reports.iter().filter(|r| r.0 == c).map(|r| r.1).sum();
        timings.push(a.timing.clone());
        results.push(result(c, l, a, &mine));
    }
    let report = DesignReport {
        schema: "wirecal.design/1",
        options: options.clone(),
        layouts: results,
    };
    report.write(out)?;
    Ok((report, timings))
}

/// The options' counts, checked before anything is written.
fn check_options(specs: &[LayoutSpec], options: &CompareOptions) -> Result<()> {
    if specs.is_empty() {
        return Err(Error::input(
            "design-rig compare: expected at least one layout",
        ));
    }
    if options.trials == 0 || options.poses == 0 {
        return Err(Error::input(
            "design-rig compare: expected at least one trial and one pose",
        ));
    }
    if options.calibration_poses == 0 || options.calibration_poses > options.poses {
        return Err(Error::input(format!(
            "design-rig compare: calibration poses: expected 1..={} (the pose count), found {}",
            options.poses, options.calibration_poses
        )));
    }
    Ok(())
}

/// The robot as design-scenario.toml names it: a built-in name, or the
/// file's absolute path (the scenario is read from the output folder).
fn robot_asset(options: &CompareOptions) -> Result<String> {
    if crate::model::assets::BUILTIN_ROBOTS
        .iter()
        .any(|(b, _)| *b == options.robot)
    {
        return Ok(options.robot.clone());
    }
    Ok(std::fs::canonicalize(&options.robot)
        .map_err(|e| Error::io(Path::new(&options.robot), e))?
        .display()
        .to_string())
}

/// What a layout gives before its bench trials: its isotropy at home, its
/// observability over the first trial's poses, the accuracy predicted over
/// all trials' poses, and the time each took.
struct Analysed {
    iso: Isotropy,
    observability: ObservabilityFigures,
    predicted: SplitPrediction,
    timing: Timing,
}

/// Layout `c`, `l`, analysed on the trials' scenario `loaded`.
fn analyse(
    c: usize,
    l: &Resolved,
    robot: &Robot,
    loaded: &scenario::Loaded,
    options: &CompareOptions,
) -> Result<Analysed> {
    let t0 = Instant::now();
    let model = Model::try_new(robot.clone(), l.rig.clone())?;
    let pose_seed = Seeds::from_master(options.seed).poses;
    let set = poses::uniform(&model.rig.workspace, options.poses, pose_seed);
    let a = identify::identifiable(&model, &set, &Settings::default())?;
    let iso = Isotropy::of(&l.rig, &robot.nominal_tool(&l.rig.home));
    let observability = ObservabilityFigures {
        parameters: a.names.len(),
        rank: a.rank,
        null_directions: a.names.len() - a.rank,
        indices: a.observability,
    };
    let observability_time = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    // The trials' own configuration: the same rig, poses and physics.
    let config = loaded
        .scenario
        .sweep
        .as_ref()
        .and_then(|s| s.configs.get(c))
        .ok_or_else(|| Error::input("design-rig compare: the trials' scenario lost a layout"))?;
    let opts = PredictOptions {
        compensation_residual: 0.0,
        trials: options.trials,
        map: None,
        systematics: crate::design::systematic::Systematics::ALL,
    };
    let mut p = prediction::predict_config(loaded, config, &opts)
        .map_err(|e| e.context(format_args!("layout `{}`", l.label)))?;
    Ok(Analysed {
        iso,
        observability,
        predicted: p.splits.remove(0),
        timing: Timing {
            label: l.label.clone(),
            observability: observability_time,
            trials: 0.0,
            prediction: t0.elapsed().as_secs_f64(),
        },
    })
}

/// Layout `c`'s figures over its trials' reports `mine`.
fn result(c: usize, l: &Resolved, a: Analysed, mine: &[&crate::report::Report]) -> LayoutResult {
    let picture_svg = mine.first().and_then(|r| {
        let rig = r
            .figures
            .iter()
            .find(|f| f.file == crate::report::picture::FILE);
        rig.map(|f| f.svg.clone())
    });
    let name: String = l
        .label
        .chars()
        .map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '-' })
        .collect();
    let picture = picture_svg
        .as_ref()
        .map(|_| format!("rig-{}-{name}.svg", c + 1));
    LayoutResult {
        label: l.label.clone(),
        asset: l.asset.clone(),
        layout: l.rig.layout,
        sensors: l.rig.sensors.len(),
        ground_points: l.rig.ground.len(),
        gripper_points: l.rig.gripper.len(),
        home_isotropy: a.iso,
        observability: a.observability,
        calibration: calibration(mine),
        predicted: a.predicted,
        picture,
        picture_svg,
    }
}

/// The calibration figures of a layout's trials, each the first split's
/// first estimator.
fn calibration(mine: &[&crate::report::Report]) -> CalibrationFigures {
    let split = |r: &&crate::report::Report| r.splits.first().cloned();
    let splits: Vec<_> = mine.iter().filter_map(split).collect();
    let run = |s: &crate::identify::calibrate::Split| s.runs.first().cloned();
    let stat = |f: &dyn Fn(&crate::identify::calibrate::Split) -> Option<f64>| {
        Stat::of(splits.iter().filter_map(f))
    };
    CalibrationFigures {
        trials: mine.len(),
        measured_poses: Stat::of(mine.iter().map(|r| r.poses as f64)),
        e_t_control_before: stat(&|s| s.before_control.map(|c| c.rms)),
        e_t_control_after: stat(&|s| run(s).and_then(|r| r.control).map(|c| c.rms)),
        e_t_calibration_after: stat(&|s| run(s).map(|r| r.calibration.rms)),
        e_spos_before: stat(&|s| {
            run(s)
                .and_then(|r| r.truth)
                .map(|t| t.before_aligned.position_rms)
        }),
        e_spos_after: stat(&|s| {
            run(s)
                .and_then(|r| r.truth)
                .map(|t| t.after_aligned.position_rms)
        }),
        e_srot_after: stat(&|s| {
            run(s)
                .and_then(|r| r.truth)
                .map(|t| t.after_aligned.rotation_rms)
        }),
    }
}

impl DesignReport {
    /// The Markdown text: one column per layout.
    pub(crate) fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# wirecal design-rig\n");
        let _ = writeln!(s, "{}", self.setting());
        let mut t =
            Table::new(std::iter::once("").chain(self.layouts.iter().map(|l| l.label.as_str())));
        self.geometry_rows(&mut t);
        self.accuracy_rows(&mut t);
        let _ = writeln!(
            s,
            "{t}\nValues over trials: mean (min–max). Predicted: first order, no bench (docs/prediction.md), \
             over the same trials' nominally measurable poses; the bench adds what it leaves out. Generated assets are in `rigs/`; `design-scenario.toml` \
             repeats the trials with `wirecal run`."
        );
        let pictures: Vec<_> = self
            .layouts
            .iter()
            .filter_map(|l| Some((l, l.picture.as_ref()?)))
            .collect();
        if !pictures.is_empty() {
            let _ = writeln!(s, "\n## The rigs (first trial, true geometry)\n");
            for (l, file) in pictures {
                let _ = writeln!(s, "![{}]({file})\n", l.label);
            }
        }
        s
    }

    /// What was compared and how: the paragraph before the table.
    fn setting(&self) -> String {
        let o = &self.options;
        format!(
            "Robot `{}`; {} poses per trial drawn in each rig's workspace (seed {}), {} for calibration and the \
             rest as the control set; {} trial(s) per layout on the {} bench; Newton–Raphson. Observability: the \
             identification Jacobian over the first trial's {} nominal poses (column-scaled; O1–O5 of the \
             identifiable subset). Isotropy: `JᵀJ` of the wire Jacobian w.r.t. the gripper twist at home \
             (rotations about the gripper origin; condition with rotations per √(j′/j)).\n",
            o.robot,
            o.poses,
            o.seed,
            o.calibration_poses,
            o.trials,
            if o.ideal {
                "ideal (noise-free)"
            } else {
                "realistic"
            },
            o.poses
        )
    }

    /// A row of the table: `label`, then `f` of each layout.
    fn row(&self, t: &mut Table, label: &str, f: &dyn Fn(&LayoutResult) -> String) {
        t.row(std::iter::once(label.to_string()).chain(self.layouts.iter().map(f)));
    }

    /// The rows of each layout's geometry, isotropy and observability.
    fn geometry_rows(&self, t: &mut Table) {
        self.row(t, "layout", &|l| format!("{:?}", l.layout).to_lowercase());
        self.row(t, "sensors / ground / gripper points", &|l| {
            format!("{} / {} / {}", l.sensors, l.ground_points, l.gripper_points)
        });
        self.row(t, "home JᵀJ diagonal", &|l| {
            let d: Vec<String> = (0..6)
                .map(|a| format!("{:.3}", l.home_isotropy.jtj[a][a]))
                .collect();
            d.join(", ")
        });
        self.row(t, "home isotropy residual", &|l| {
            format!("{:.1e}", l.home_isotropy.residual)
        });
        self.row(t, "home condition", &|l| {
            format!("{:.3}", l.home_isotropy.condition)
        });
        self.row(t, "parameters", &|l| l.observability.parameters.to_string());
        self.row(t, "rank (identifiable)", &|l| {
            l.observability.rank.to_string()
        });
        let idx = |f: fn(&Observability) -> f64| {
            move |l: &LayoutResult| format!("{:.4e}", f(&l.observability.indices))
        };
        self.row(t, "O1", &idx(|o| o.o1));
        self.row(t, "O2", &idx(|o| o.o2));
        self.row(t, "O3", &idx(|o| o.o3));
        self.row(t, "O4", &idx(|o| o.o4));
        self.row(t, "O5", &idx(|o| o.o5));
        self.row(t, "condition", &idx(|o| o.condition));
    }

    /// The rows of the accuracy the bench trials reached, and the predicted one.
    fn accuracy_rows(&self, t: &mut Table) {
        let mm = |st: &Stat| {
            if st.n == 0 {
                "–".to_string()
            } else if st.n == 1 {
                format!("{:.4}", st.mean * 1e3)
            } else {
                format!(
                    "{:.4} ({:.4}–{:.4})",
                    st.mean * 1e3,
                    st.min * 1e3,
                    st.max * 1e3
                )
            }
        };
        self.row(t, "measured poses", &|l| {
            format!("{:.1}", l.calibration.measured_poses.mean)
        });
        self.row(t, "E_T control before [mm]", &|l| {
            mm(&l.calibration.e_t_control_before)
        });
        self.row(t, "E_T control after [mm]", &|l| {
            mm(&l.calibration.e_t_control_after)
        });
        self.row(t, "E_T calibration after [mm]", &|l| {
            mm(&l.calibration.e_t_calibration_after)
        });
        self.row(t, "E_Spos before [mm]", &|l| {
            mm(&l.calibration.e_spos_before)
        });
        self.row(t, "E_Spos after [mm]", &|l| mm(&l.calibration.e_spos_after));
        self.row(t, "E_Srot after [mrad]", &|l| {
            mm(&l.calibration.e_srot_after)
        });
        let p = |f: fn(&SplitPrediction) -> f64| {
            move |l: &LayoutResult| format!("{:.4}", f(&l.predicted) * 1e3)
        };
        self.row(
            t,
            "predicted E_T control after [mm]",
            &p(|p| p.control.map_or(f64::NAN, |c| c.e_t)),
        );
        self.row(
            t,
            "predicted E_T calibration after [mm]",
            &p(|p| p.calibration.e_t),
        );
        self.row(t, "predicted E_Spos after [mm]", &p(|p| p.e_spos_all));
        self.row(t, "predicted E_Srot after [mrad]", &p(|p| p.e_srot_all));
    }

    /// Writes `design.json`, `design.md` and the rigs' pictures into `dir`.
    pub(crate) fn write(&self, dir: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::output("design JSON encoding failed", e))?;
        let p = dir.join("design.json");
        std::fs::write(&p, json + "\n").map_err(|e| Error::io(&p, e))?;
        let p = dir.join("design.md");
        std::fs::write(&p, self.markdown()).map_err(|e| Error::io(&p, e))?;
        for l in &self.layouts {
            if let (Some(file), Some(svg)) = (&l.picture, &l.picture_svg) {
                let p = dir.join(file);
                std::fs::write(&p, svg).map_err(|e| Error::io(&p, e))?;
            }
        }
        Ok(())
    }
}

/// The default output folder of `design-rig`.
pub fn default_out() -> PathBuf {
    PathBuf::from("out/design-rig")
}
