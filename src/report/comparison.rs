//! Instruments side by side (`[compare]`): one truth, one pose set, each rig
//! identified, its figures in one table: `compare.md`, `compare.json` and the
//! answer on stdout.

use crate::bench::iso9283::Iso9283;
use crate::error::{Error, Result};
use crate::identify::Estimator;
use crate::identify::calibrate::Run;
use crate::report::Report;
use crate::report::table::Table;
use crate::report::terminal;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// `compare.json`'s schema.
pub(crate) const SCHEMA: &str = "wirecal.comparison/1";

/// The comparison of instruments on one robot.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Comparison {
    /// Always [`SCHEMA`].
    pub schema: &'static str,
    /// The scenario's name.
    pub scenario: String,
    /// Poses visited by every rig (the same commanded angles).
    pub poses: usize,
    /// One entry per rig, in the scenario's order.
    pub rigs: Vec<RigFigures>,
    /// The ISO 9283 test of the true robot (the same for every rig): the
    /// repeatability floor no calibration goes below.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iso9283: Option<Iso9283>,
}

/// One rig's figures in a comparison.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct RigFigures {
    /// The label: the rig's name, with `@N` when it keeps N sensors.
    pub label: String,
    /// The folder (under the comparison's) holding the rig's full report and log.
    pub folder: String,
    /// Readings per measured pose (wires, or x y z per reflector).
    pub readings_per_pose: usize,
    /// Measured poses (of [`Comparison::poses`]).
    pub measured: usize,
    /// Rank of the identification Jacobian (first split).
    pub rank: usize,
    /// Per estimator of the first split.
    pub methods: Vec<MethodFigures>,
    /// The target test's RMS position error after correction, m (the exported model).
    pub target_after_m: Option<f64>,
    /// The same before correction (nominal angles), m.
    pub target_before_m: Option<f64>,
}

/// One estimator's figures for one rig.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct MethodFigures {
    /// Estimator.
    pub method: Estimator,
    /// E_Spos after calibration (best-fit frames), m.
    pub e_spos_m: f64,
    /// E_Srot after calibration (best-fit frames), rad.
    pub e_srot_rad: f64,
    /// RMS σ of the identified robot translations (`a_j b_j`, `a7 b7 c7`), m.
    pub sigma_translation_m: f64,
    /// RMS σ of the identified robot rotations, rad.
    pub sigma_rotation_rad: f64,
    /// Each identified robot parameter's σ (SI), by name.
    pub robot_sigma: Vec<(String, f64)>,
}

/// Robot parameters (the first 30) have names without a dot; the rig's
/// (`B1.x`, `T.alpha`, `R1.z`) have one.
fn is_robot(name: &str) -> bool {
    !name.contains('.') && !name.starts_with("dl") && !name.starts_with("gain")
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

impl MethodFigures {
    /// The figures of `run`.
    pub(crate) fn of(run: &Run) -> MethodFigures {
        let robot_sigma: Vec<(String, f64)> = run
            .parameters
            .iter()
            .filter(|p| is_robot(&p.name))
            .filter_map(|p| Some((p.name.clone(), p.sigma?)))
            .collect();
        let rotation = |n: &str| n.contains("alpha") || n.contains("beta") || n.contains("gamma");
        let pick = |rot: bool| -> Vec<f64> {
            robot_sigma
                .iter()
                .filter(|(n, _)| rotation(n) == rot)
                .map(|(_, s)| *s)
                .collect()
        };
        MethodFigures {
            method: run.method,
            e_spos_m: run.truth.map_or(f64::NAN, |t| t.after_aligned.position_rms),
            e_srot_rad: run.truth.map_or(f64::NAN, |t| t.after_aligned.rotation_rms),
            sigma_translation_m: rms(&pick(false)),
            sigma_rotation_rad: rms(&pick(true)),
            robot_sigma,
        }
    }
}

impl RigFigures {
    /// A rig's figures from its report.
    pub(crate) fn of(label: String, folder: String, report: &Report, readings: usize) -> Self {
        let split = report.splits.first();
        RigFigures {
            label,
            folder,
            readings_per_pose: readings,
            measured: report.poses,
            rank: split.map_or(0, |s| s.identifiability.rank),
            methods: split
                .map(|s| s.runs.iter().map(MethodFigures::of).collect())
                .unwrap_or_default(),
            target_after_m: report.targets.as_ref().map(|t| t.after.position.rms),
            target_before_m: report.targets.as_ref().map(|t| t.before.position.rms),
        }
    }
}

fn mm(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{:.4}", v * 1e3))
}

impl Comparison {
    /// The side-by-side rows: rig, method, then the figures.
    fn rows(&self) -> Vec<[String; 10]> {
        let mut rows = Vec::new();
        for r in &self.rigs {
            for m in &r.methods {
                rows.push([
                    r.label.clone(),
                    terminal::method(m.method),
                    format!("{}/{}", r.measured, self.poses),
                    r.readings_per_pose.to_string(),
                    r.rank.to_string(),
                    format!("{:.4}", m.e_spos_m * 1e3),
                    format!("{:.4}", m.e_srot_rad * 1e3),
                    format!("{:.2}", m.sigma_translation_m * 1e6),
                    format!("{:.2}", m.sigma_rotation_rad * 1e6),
                    mm(r.target_after_m),
                ]);
            }
        }
        rows
    }

    const HEADER: [&str; 10] = [
        "rig",
        "method",
        "measured",
        "readings/pose",
        "rank",
        "E_Spos after [mm]",
        "E_Srot after [mrad]",
        "σ robot transl. RMS [µm]",
        "σ robot rot. RMS [µrad]",
        "target error after [mm]",
    ];

    fn floor(&self) -> Option<String> {
        self.iso9283.as_ref().map(|iso| {
            format!(
                "The floor: the true robot's ISO 9283 repeatability RP = {:.4} mm, RP_rot = {:.4} mrad (l̄ + 3·S_l, worst of its test poses, {} cycles), its own scatter about a pose, which no calibration removes from a pose it is sent to (the target errors).",
                iso.worst.rp_position * 1e3,
                iso.worst.rp_orientation * 1e3,
                iso.cycles
            )
        })
    }

    /// What `wirecal run` prints: the table and the floor.
    pub(crate) fn answer(&self) -> String {
        let mut t = terminal::table(Self::HEADER);
        for r in self.rows() {
            t.add_row(r);
        }
        terminal::align_figures(&mut t, 2);
        let mut s = format!(
            "Instruments compared on one robot, one truth and the same {} commanded poses (first split; E_Spos, E_Srot with best-fit frames; σ over the identified robot parameters; targets corrected with the exported model):\n{t}\n",
            self.poses
        );
        if let Some(f) = self.floor() {
            s.push_str(&f);
            s.push('\n');
        }
        s
    }

    /// `compare.md`: the table, the floor and each robot parameter's σ per rig.
    pub(crate) fn markdown(&self) -> String {
        let mut s = format!("# Instruments compared: `{}`\n\n", self.scenario);
        let _ = writeln!(
            s,
            "One truth, the same {} commanded poses, each rig on its own bench run; its full report is in its folder ({}).\n",
            self.poses,
            self.rigs
                .iter()
                .map(|r| format!("[{}]({}/report.md)", r.label, r.folder))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let mut t = Table::new(Self::HEADER);
        for r in self.rows() {
            t.row(r);
        }
        let _ = writeln!(s, "{t}");
        if let Some(f) = self.floor() {
            let _ = writeln!(s, "{f}\n");
        }
        // The σ of each robot parameter, first estimator of each rig.
        let mut names: Vec<&str> = Vec::new();
        for r in &self.rigs {
            for (n, _) in r.methods.first().map_or(&[][..], |m| &m.robot_sigma) {
                if !names.contains(&n.as_str()) {
                    names.push(n);
                }
            }
        }
        let _ = writeln!(
            s,
            "## σ of the identified robot parameters\n\nµm or µrad, first estimator of each rig; — where the rig leaves the parameter at nominal (not identifiable from its readings).\n"
        );
        let mut header = vec!["parameter".to_string()];
        header.extend(self.rigs.iter().map(|r| r.label.clone()));
        let mut t = Table::new(header);
        for n in names {
            let mut row = vec![n.to_string()];
            for r in &self.rigs {
                let v = r
                    .methods
                    .first()
                    .and_then(|m| m.robot_sigma.iter().find(|(k, _)| k == n));
                row.push(v.map_or("—".into(), |(_, v)| format!("{:.3}", v * 1e6)));
            }
            t.row(row);
        }
        let _ = write!(s, "{t}");
        s
    }

    /// Writes `compare.json` and `compare.md` into `dir`.
    pub(crate) fn write(&self, dir: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::output("JSON encoding failed", e))?;
        for (name, text) in [
            ("compare.json", json + "\n"),
            ("compare.md", self.markdown()),
        ] {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
        }
        Ok(())
    }
}
