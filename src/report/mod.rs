//! The report of a calibration: `report.json` (schema `wirecal.report/1`,
//! documented in docs/report.md), `report.md`, laid out like the paper's
//! Tables 7 and 8, its figures as SVG files, and `report.html`, the same page
//! with the figures inline.

pub(crate) mod characterisation;
pub(crate) mod comparison;
mod compliance;
pub mod dh;
pub mod export;
pub mod heatmap;
mod html;
pub(crate) mod iso9283;
mod parameters;
pub mod picture;
pub(crate) mod plot;
mod registered;
mod screen;
pub(crate) mod table;
mod targets;
pub mod terminal;

use crate::bench::iso9283::Iso9283;
use crate::bench::registered::RegisteredFigure;
use crate::bench::targets::TargetTest;
use crate::bench::{InfeasiblePose, RouteCounts};
use crate::error::{Error, Result};
use crate::identify::calibrate::Split;
use crate::model::Model;
pub use screen::Screen;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use table::Table;

/// Identifies the JSON layout; bumped on incompatible changes.
pub(crate) const SCHEMA: &str = "wirecal.report/1";

/// Everything a run or a replay reports.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Always `wirecal.report/1`.
    pub schema: &'static str,
    /// wirecal's version.
    pub wirecal_version: &'static str,
    /// Where the readings came from: `simulation` or `log`, with `, readings compensated (WHAT)` when a compensation table was applied and `, imported from …` for an imported ROS 2 bag.
    pub source: String,
    /// Robot name.
    pub robot: String,
    /// Rig name.
    pub rig: String,
    /// Number of sensors.
    pub sensors: usize,
    /// Measured poses.
    pub poses: usize,
    /// Whether truth was available (simulation) for the pose errors.
    pub truth_known: bool,
    /// One entry per calibration/control split.
    pub splits: Vec<Split>,
    /// Poses that could not be measured, with the reasons.
    pub infeasible: Vec<InfeasiblePose>,
    /// How the bench's route through the poses was planned (`[poses]
    /// route`): poses refused before the run, detours through home,
    /// poses visited out of list order. Absent for a replayed log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route: Option<RouteCounts>,
    /// The ISO 9283 test of the same true robot, when the scenario asks for it
    /// (`outputs.iso9283`): the repeatability floor of the pose errors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso9283: Option<Iso9283>,
    /// The exported robot as a user gets it: registered on touch-ups on
    /// the bench beside the nominal robot and the true geometry registered
    /// the same way (a bench run; absent for a replayed log).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub registered: Option<RegisteredFigure>,
    /// The correction measured on the bench at target poses, when the
    /// scenario asks for it (`[targets]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub targets: Option<TargetTest>,
    /// What reading the robot had to work around (a URDF mesh not found or
    /// unreadable, and the fallback taken), one sentence each, as on stderr.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Each pose's residuals after calibration and the poses that stood out
    /// (a replayed log's, and a bench run's read back from its log).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub screen: Option<Screen>,
    /// What the readings are: `wires` or `tracker`.
    pub instrument: &'static str,
    /// The name of each reading of a pose: `S1 …` (wires), `R1.x R1.y …` (a tracker's points).
    pub reading_names: Vec<String>,
    /// Which split's and estimator's model is exported beside the report,
    /// and why ([`export::choose`]); absent without a run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exported: Option<export::Exported>,
    /// The calibrated robot and the parameters, by file name (`export::files`), written beside the report.
    #[serde(skip)]
    pub exports: Vec<(&'static str, String)>,
    /// The exported and the nominal robot as modified DH tables (with the exports).
    #[serde(skip)]
    pub dh: Option<dh::Tables>,
    /// The figures, written beside the report and shown in report.md and report.html.
    #[serde(skip)]
    pub figures: Vec<Figure>,
    /// The kind of each parameter the splits hold, in vector order (units in report.md).
    #[serde(skip)]
    pub kinds: Vec<crate::model::ParamKind>,
}

/// A figure of a report: an SVG file and its caption.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name, beside the report.
    pub file: &'static str,
    /// What it shows.
    pub caption: String,
    /// The SVG text.
    pub svg: String,
}

/// The name of each reading of a pose: `S1 …` for wires, `R1.x R1.y R1.z …` for a tracker.
fn reading_names(model: &Model) -> Vec<String> {
    if model.rig.tracker.is_some() {
        model
            .rig
            .gripper
            .iter()
            .flat_map(|g| ["x", "y", "z"].map(|a| format!("{}.{a}", g.name)))
            .collect()
    } else {
        (1..=model.n_sensors()).map(|i| format!("S{i}")).collect()
    }
}

impl Report {
    /// The runs whose estimator stopped before converging, one sentence each
    /// (a command that made them exits non-zero: [`crate::ErrorKind::NotConverged`]).
    pub(crate) fn unconverged(&self) -> Vec<String> {
        self.splits
            .iter()
            .flat_map(|sp| sp.runs.iter().map(move |r| (sp, r)))
            .filter(|(_, r)| !r.summary.termination.converged())
            .map(|(sp, r)| {
                format!(
                    "{} on the {}-pose calibration set {} after {} iterations",
                    r.method.label(),
                    sp.calibration_poses,
                    r.summary.termination.describe(),
                    r.summary.iterations.len()
                )
            })
            .collect()
    }

    /// An error of its own kind ([`crate::ErrorKind::NotConverged`]: the
    /// outputs stand) when an estimator stopped before converging, saying
    /// which; `Ok` otherwise.
    pub fn converged(&self) -> Result<()> {
        let runs = self.unconverged();
        if runs.is_empty() {
            return Ok(());
        }
        Err(Error::not_converged(format!(
            "the identification did not converge: {}; the outputs are written, but do not use this estimate (a higher identification.max_iterations, better starting frames or fewer parameters: docs/real-data.md)",
            runs.join("; ")
        )))
    }

    /// A report over `splits` of a calibration of `model`, exporting the
    /// model [`export::choose`]'s rule picks.
    pub fn new(model: &Model, source: &str, poses: usize, splits: Vec<Split>) -> Result<Report> {
        Report::exporting(
            model,
            source,
            poses,
            splits,
            &export::ExportChoice::default(),
        )
    }

    /// As [`Report::new`], exporting the model `choice` asks for.
    pub(crate) fn exporting(
        model: &Model,
        source: &str,
        poses: usize,
        splits: Vec<Split>,
        choice: &export::ExportChoice,
    ) -> Result<Report> {
        let exported = export::choose(&splits, choice)?;
        // A run that estimated gains or compliances has them after the model's.
        let layout = splits
            .iter()
            .find_map(|s| s.runs.first())
            .map_or(model.layout, |r| r.estimate.layout);
        let kinds = (0..layout.len()).map(|i| layout.kind(i)).collect();
        let mut warnings = model.robot.warnings.clone();
        let (mut exports, dh) = match &exported {
            Some(e) => {
                let run = &splits[e.split].runs[e.run];
                let calibrated = export::exported_robot(model, run);
                // What the exported robot cannot hold (a prismatic joint's
                // travel scale) is said where the user reads the run.
                for w in &calibrated.warnings {
                    if !warnings.contains(w) {
                        warnings.push(w.clone());
                    }
                }
                (
                    export::files(model, run, &calibrated)?,
                    // The DH rows are written for revolute joints only.
                    model
                        .robot
                        .joints
                        .iter()
                        .all(|j| j.kind == crate::model::JointKind::Revolute)
                        .then(|| dh::Tables::new(&model.robot, &calibrated)),
                )
            }
            None => (Vec::new(), None),
        };
        if let Some(t) = &dh {
            exports.extend(t.files(&model.robot.name));
        }
        let truth_known = splits
            .iter()
            .flat_map(|s| &s.runs)
            .any(|r| r.truth.is_some());
        Ok(Report {
            schema: SCHEMA,
            wirecal_version: env!("CARGO_PKG_VERSION"),
            source: source.to_string(),
            robot: model.robot.name.clone(),
            rig: model.rig.name.clone(),
            sensors: model.n_sensors(),
            poses,
            truth_known,
            infeasible: Vec::new(),
            route: None,
            iso9283: None,
            registered: None,
            targets: None,
            warnings,
            screen: None,
            instrument: if model.rig.tracker.is_some() {
                "tracker"
            } else {
                "wires"
            },
            reading_names: reading_names(model),
            exported,
            exports,
            dh,
            kinds,
            figures: Vec::new(),
            splits,
        })
    }

    /// The split and run whose model is exported ([`Report::exported`]).
    pub fn exported_run(&self) -> Option<(&Split, &crate::identify::calibrate::Run)> {
        let e = self.exported.as_ref()?;
        let sp = self.splits.get(e.split)?;
        Some((sp, sp.runs.get(e.run)?))
    }

    /// The sentence naming the exported model, if any.
    pub fn export_sentence(&self) -> Option<String> {
        let e = self.exported.as_ref()?;
        // The files that hold the exported model (not the nominal DH table).
        let files: Vec<&str> = self
            .exports
            .iter()
            .map(|(name, _)| *name)
            .filter(|name| *name != dh::NOMINAL)
            .collect();
        Some(format!(
            "Exported ({}): the {} model of the {} / {} split: {}.",
            files.join(", "),
            terminal::method(e.method),
            e.calibration_poses,
            e.control_poses,
            e.reason
        ))
    }

    /// The JSON text.
    pub fn json(&self) -> Result<String> {
        serde_json::to_string_pretty(self)
            .map_err(|e| Error::output("report JSON encoding failed", e))
    }

    /// The sentence on the bench's route ([`Report::route`]), if known.
    pub(crate) fn route_sentence(&self) -> Option<String> {
        self.route.map(|r| {
            format!(
                "Route: {} poses refused before the run (no straight joint path from home keeps the wires untangled on the nominal model), {} reached through home, {} visited out of list order.",
                r.refused, r.detours, r.reordered
            )
        })
    }

    /// The Markdown text.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# wirecal calibration report\n");
        let _ = writeln!(
            s,
            "Robot `{}`, rig `{}` with {} sensors, {} measured poses, readings from {}.\n",
            self.robot, self.rig, self.sensors, self.poses, self.source
        );
        if let Some(r) = self.route_sentence() {
            let _ = writeln!(s, "{r}\n");
        }
        // The rig first: what was measured, before the figures of how well.
        if let Some(f) = self.figures.iter().find(|f| f.file == picture::FILE) {
            let _ = writeln!(s, "![{}]({})\n", f.caption, f.file);
        }
        self.before_section(&mut s);
        self.after_section(&mut s);
        self.truth_section(&mut s);
        if let Some(r) = &self.registered {
            s.push('\n');
            s.push_str(&registered::markdown(r));
        }
        if let Some(sc) = &self.screen {
            s.push_str(&sc.markdown());
        }
        s.push_str(&compliance::markdown(&self.splits));
        s.push_str(&parameters::markdown(&self.splits, &self.kinds));
        if let Some(t) = &self.dh {
            s.push_str(&dh::markdown(t));
        }
        if let Some(t) = &self.targets {
            s.push('\n');
            s.push_str(&targets::markdown(t, self.iso9283.as_ref()));
        }
        if let Some(iso) = &self.iso9283 {
            s.push('\n');
            s.push_str(&self.floor(iso));
        }
        self.unmeasured_figures_warnings(&mut s);
        self.identifiability_section(&mut s);
        self.solvers_section(&mut s);
        s
    }

    /// The before table (nominal model), with the frames fitted for a tracker.
    fn before_section(&self, s: &mut String) {
        let mm = |v: f64| format!("{:.4}", v * 1e3);
        let _ = writeln!(
            s,
            "## Before calibration (nominal model; cf. the paper's Table 7)\n"
        );
        let mut t = Table::new(["Calibration set", "E_T [mm]", "E_T^max [mm]"]);
        for sp in &self.splits {
            t.row([
                format!("first {} measured poses", sp.calibration_poses),
                mm(sp.before_calibration.rms),
                mm(sp.before_calibration.max),
            ]);
        }
        let _ = write!(s, "{t}");
        if self
            .splits
            .iter()
            .any(|sp| sp.before_fitted_calibration.is_some())
        {
            let _ = writeln!(
                s,
                "\nThe table's before is the nominal robot with the tracker where the rig asset places it. \
                 With the tracker's pose and the reflectors fitted on the calibration set (the robot nominal), \
                 the before that measures the robot (calibration set / control set):\n"
            );
            let mut t = Table::new(["N° of poses", "E_T [mm], frames fitted", "E_T^max [mm]"]);
            for sp in &self.splits {
                if let Some(f) = &sp.before_fitted_calibration {
                    let ctl = sp.before_fitted_control;
                    t.row([
                        sp.calibration_poses.to_string(),
                        format!("{}/{}", mm(f.rms), ctl.map_or("-".into(), |c| mm(c.rms))),
                        format!("{}/{}", mm(f.max), ctl.map_or("-".into(), |c| mm(c.max))),
                    ]);
                }
            }
            let _ = write!(s, "{t}");
        }
    }

    /// The after table: each split and estimator, calibration / control set.
    fn after_section(&self, s: &mut String) {
        let mm = |v: f64| format!("{:.4}", v * 1e3);
        let _ = writeln!(
            s,
            "\n## After calibration (calibration set / control set; cf. Table 8)\n"
        );
        let mut t = Table::new(["Cal./control set", "Alg.", "E_T [mm]", "E_T^max [mm]"]);
        for sp in &self.splits {
            for r in &sp.runs {
                let ctl = |v: Option<f64>| v.map_or("-".to_string(), mm);
                let control = if sp.control_poses > 0 {
                    sp.control_poses.to_string()
                } else {
                    "-".into()
                };
                t.row([
                    format!("{}/{control}", sp.calibration_poses),
                    r.method.label().to_string(),
                    format!(
                        "{}/{}",
                        mm(r.calibration.rms),
                        ctl(r.control.map(|c| c.rms))
                    ),
                    format!(
                        "{}/{}",
                        mm(r.calibration.max),
                        ctl(r.control.map(|c| c.max))
                    ),
                ]);
            }
        }
        let _ = write!(s, "{t}");
    }

    /// The gripper pose against the truth, when the run knows it.
    fn truth_section(&self, s: &mut String) {
        let mm = |v: f64| format!("{:.4}", v * 1e3);
        if self.truth_known {
            let _ = writeln!(
                s,
                "\n## Gripper pose against the truth (all measured poses)\n\n\
                 *Best fit*: the estimate expressed in the true world and gripper frames, \
                 fitted over the poses (the gauge the readings cannot see): the model's own error, \
                 which no user can fit (they register the robot instead: the next section). \
                 *Rig frame*: the world fitted on the estimated nozzle points instead, so their \
                 uncertainty adds in. *Raw*: in the frames the identifier left, the held \
                 parameters at nominal, with no registration at all.\n"
            );
            let mut table = Table::new([
                "Cal. set",
                "Alg.",
                "E_Spos before [mm]",
                "E_Spos after [mm]",
                "E_Srot before [mrad]",
                "E_Srot after [mrad]",
                "E_Spos after, rig frame [mm]",
                "E_Spos after, raw [mm]",
            ]);
            for sp in &self.splits {
                for r in &sp.runs {
                    if let Some(t) = &r.truth {
                        table.row([
                            sp.calibration_poses.to_string(),
                            r.method.label().to_string(),
                            mm(t.before_aligned.position_rms),
                            mm(t.after_aligned.position_rms),
                            mm(t.before_aligned.rotation_rms),
                            mm(t.after_aligned.rotation_rms),
                            mm(t.after_rig_frame.position_rms),
                            mm(t.after_raw.position_rms),
                        ]);
                    }
                }
            }
            let _ = write!(s, "{table}");
        }
    }

    /// The poses not measured, the figures but the rig's, the warnings.
    fn unmeasured_figures_warnings(&self, s: &mut String) {
        if !self.infeasible.is_empty() {
            let _ = writeln!(s, "\n## Poses not measured ({})\n", self.infeasible.len());
            for p in &self.infeasible {
                let _ = writeln!(s, "- pose {}: {}", p.pose, p.reasons.join("; "));
            }
        }
        let plots: Vec<&Figure> = self
            .figures
            .iter()
            .filter(|f| f.file != picture::FILE)
            .collect();
        if !plots.is_empty() {
            let _ = writeln!(s, "\n## Figures\n");
            for f in plots {
                let _ = writeln!(s, "![{}]({})\n", f.caption, f.file);
            }
        }
        if !self.warnings.is_empty() {
            let _ = writeln!(s, "\n## Warnings\n");
            for w in &self.warnings {
                let _ = writeln!(s, "- {w}");
            }
        }
    }

    /// Each calibration set's identifiability.
    fn identifiability_section(&self, s: &mut String) {
        let _ = writeln!(s, "\n## Identifiability (per calibration set)\n");
        for sp in &self.splits {
            let a = &sp.identifiability;
            let o = &a.observability;
            let _ = writeln!(
                s,
                "- {} poses: {} parameters, rank {} (σ > {:.0e}·σ1), {} held at nominal ({}); O1 {:.3e}, condition {:.3e}",
                sp.calibration_poses,
                a.names.len(),
                a.rank,
                a.rtol,
                a.fixed.len(),
                a.fixed_names().join(" "),
                o.o1,
                o.condition
            );
        }
    }

    /// The solvers' logs, folded: for whoever debugs a fit, not for the reader of the answer.
    fn solvers_section(&self, s: &mut String) {
        let _ = writeln!(s, "\n## Solvers\n");
        for sp in &self.splits {
            for r in &sp.runs {
                let _ = writeln!(
                    s,
                    "<details><summary>{} calibration poses, {}</summary>\n\n```\n{}```\n\n</details>\n",
                    sp.calibration_poses,
                    r.method.label(),
                    r.summary.report()
                );
            }
        }
    }

    /// The pose errors after calibration set against the robot's ISO 9283
    /// repeatability, then the test's own tables.
    fn floor(&self, iso: &Iso9283) -> String {
        let mut s = String::new();
        let w = &iso.worst;
        let _ = writeln!(
            s,
            "## Calibration against the robot's repeatability (ISO 9283 floor)\n\n\
             A calibration cannot place the gripper better than the robot repeats: E_Spos \
             and E_Srot after calibration (best fit) beside the worst RP and vAP of the same \
             true robot. A ratio near 1 means the model is as good as the robot allows.\n"
        );
        let mut table = Table::new([
            "Cal. set",
            "Alg.",
            "E_Spos after [mm]",
            "RP [mm]",
            "vAP [mm]",
            "E_Spos/RP",
            "E_Srot after [mrad]",
            "RP_rot [mrad]",
            "vAP_rot [mrad]",
            "E_Srot/RP_rot",
        ]);
        for sp in &self.splits {
            for r in &sp.runs {
                if let Some(t) = &r.truth {
                    let (p, a) = (t.after_aligned.position_rms, t.after_aligned.rotation_rms);
                    table.row([
                        sp.calibration_poses.to_string(),
                        r.method.label().to_string(),
                        format!("{:.4}", p * 1e3),
                        format!("{:.3}", w.rp_position * 1e3),
                        format!("{:.3}", w.vap_position * 1e3),
                        format!("{:.2}", p / w.rp_position),
                        format!("{:.4}", a * 1e3),
                        format!("{:.3}", w.rp_orientation * 1e3),
                        format!("{:.3}", w.vap_orientation * 1e3),
                        format!("{:.2}", a / w.rp_orientation),
                    ]);
                }
            }
        }
        let _ = write!(s, "{table}");
        s.push('\n');
        s.push_str(&iso.markdown(3));
        s
    }

    /// Writes `report.json`, `report.md`, `report.html`, the
    /// [`figures`](Report::figures) and the [`exports`](Report::exports) into
    /// `dir`, creating it.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let json = dir.join("report.json");
        std::fs::write(&json, self.json()? + "\n").map_err(|e| Error::io(&json, e))?;
        let markdown = self.markdown();
        let page = html::page(
            &format!("wirecal: {} on {}", self.robot, self.rig),
            &markdown,
            &self.figures,
        );
        let files = [("report.md", markdown), ("report.html", page)];
        let figures = self.figures.iter().map(|f| (f.file, f.svg.clone()));
        for (name, text) in files.into_iter().chain(figures).chain(self.exports.clone()) {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
        }
        Ok(())
    }

    /// The plots: the singular value spectrum, per-sensor residuals before
    /// and after, and residual ranges per split and estimator in the style of
    /// Figure 10.
    pub fn plots(&self) -> Vec<Figure> {
        let mut out = Vec::new();
        let Some(last) = self.splits.last() else {
            return out;
        };
        let a = &last.identifiability;
        let threshold = a.rtol * a.singular_values.first().copied().unwrap_or(1.0);
        out.push(Figure {
            file: "spectrum.svg",
            caption: "The identification Jacobian's singular values, largest calibration set, with the rank threshold".into(),
            svg: plot::spectrum(
                &format!(
                    "Singular values, {} parameters, rank {}",
                    a.names.len(),
                    a.rank
                ),
                &a.singular_values,
                threshold,
            ),
        });
        let labels = self.reading_names.clone();
        let mut series: Vec<(&str, Vec<f64>)> = vec![(
            "before",
            last.before_per_sensor.iter().map(|v| v * 1e3).collect(),
        )];
        for r in &last.runs {
            series.push((
                r.method.label(),
                r.per_sensor.iter().map(|v| v * 1e3).collect(),
            ));
        }
        let (caption, title) = if self.instrument == "tracker" {
            (
                "RMS point residual per reflector coordinate before and after calibration, largest calibration set",
                "RMS residual per reflector coordinate",
            )
        } else {
            (
                "RMS wire residual per sensor before and after calibration, largest calibration set",
                "RMS residual per sensor",
            )
        };
        out.push(Figure {
            file: "residuals.svg",
            caption: caption.into(),
            svg: plot::bars(
                &format!("{title}, {} calibration poses", last.calibration_poses),
                "RMS residual [mm]",
                &labels,
                &series,
            ),
        });
        let mut ranges = Vec::new();
        for sp in &self.splits {
            for r in &sp.runs {
                let e = r.control.unwrap_or(r.calibration);
                ranges.push(plot::Range {
                    label: format!("{} {}", sp.calibration_poses, r.method.label()),
                    mean: e.mean_abs * 1e3,
                    min: e.min_abs * 1e3,
                    max: e.max * 1e3,
                });
            }
        }
        if let Some(sc) = &self.screen {
            out.push(sc.figure());
        }
        out.push(Figure {
            file: "ranges.svg",
            caption: "|residual| after calibration per split and estimator: mean and range (cf. the paper's Figure 10)".into(),
            svg: plot::ranges(
                "|residual| after calibration: mean and range (control set, else calibration set)",
                "|residual| [mm]",
                &ranges,
            ),
        });
        out
    }
}
