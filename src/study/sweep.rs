//! Sweeps: a study repeated over rig configurations and seeds (the paper's
//! Table 6 and Figure 10), their aggregate, and shards for batch schedulers.

use crate::error::{Error, Result};
use crate::identify::Estimator;
use crate::report::plot;
use crate::report::table::Table;
use crate::study::pipeline::Trial;
use crate::study::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Mean and range of a figure over trials.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stat {
    /// Trials counted (non-finite values are left out).
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Stat {
    /// The statistics of the finite values.
    pub(crate) fn of(values: impl Iterator<Item = f64>) -> Stat {
        let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        let n = v.len();
        Stat {
            n,
            mean: if n > 0 {
                v.iter().sum::<f64>() / n as f64
            } else {
                f64::NAN
            },
            min: v.iter().cloned().fold(f64::INFINITY, f64::min),
            max: v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// One estimator's figures over the trials of a configuration.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorSummary {
    /// Estimator.
    pub method: Estimator,
    /// E_T on the calibration set, m.
    pub e_t: Stat,
    /// E_Spos (best-fit frames), m.
    pub e_spos: Stat,
    /// E_Srot (best-fit frames), rad.
    pub e_srot: Stat,
}

/// One configuration of a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigSummary {
    /// Rig asset.
    pub rig: String,
    /// Sensors used.
    pub sensors: usize,
    /// The sensor compensation applied (`rig.compensation`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compensation: Option<String>,
    /// E_T before calibration, m.
    pub before_e_t: Stat,
    /// E_Spos before calibration (best fit), m.
    pub before_e_spos: Stat,
    /// Rank of the identification Jacobian.
    pub rank: Stat,
    /// Per estimator.
    pub methods: Vec<EstimatorSummary>,
}

/// The aggregate of a sweep (`report.json`, schema `wirecal.sweep/1`).
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    /// Always `wirecal.sweep/1`.
    pub schema: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// Per configuration, in the scenario's order.
    pub configs: Vec<ConfigSummary>,
    /// Every trial.
    pub trials: Vec<Trial>,
}

/// Aggregates trials (any order, e.g. from merged shards, but each once)
/// into a report.
pub fn aggregate(scenario: &Scenario, mut trials: Vec<Trial>) -> Result<SweepReport> {
    let sw = scenario
        .sweep
        .as_ref()
        .ok_or_else(|| Error::input("the scenario has no [sweep]"))?;
    trials.sort_by_key(|t| (t.config, t.trial));
    if let Some(w) = trials
        .windows(2)
        .find(|w| (w[0].config, w[0].trial) == (w[1].config, w[1].trial))
    {
        return Err(Error::usage(format!(
            "config {} trial {} is given twice; expected each trial once",
            w[0].config, w[0].trial
        )));
    }
    let mut configs = Vec::new();
    for (c, spec) in sw.configs.iter().enumerate() {
        let ts: Vec<&Trial> = trials.iter().filter(|t| t.config == c).collect();
        let methods = scenario
            .identification
            .algorithms
            .iter()
            .map(|&m| {
                let f = |g: &dyn Fn(&crate::study::pipeline::TrialFigures) -> f64| {
                    Stat::of(
                        ts.iter()
                            .filter_map(|t| t.after.iter().find(|a| a.method == m))
                            .map(g),
                    )
                };
                EstimatorSummary {
                    method: m,
                    e_t: f(&|a| a.e_t),
                    e_spos: f(&|a| a.e_spos),
                    e_srot: f(&|a| a.e_srot),
                }
            })
            .collect();
        configs.push(ConfigSummary {
            rig: spec.asset.clone(),
            sensors: ts.first().map_or(spec.sensors.unwrap_or(0), |t| t.sensors),
            compensation: spec.compensation.clone(),
            before_e_t: Stat::of(ts.iter().map(|t| t.before_e_t)),
            before_e_spos: Stat::of(ts.iter().map(|t| t.before_e_spos)),
            rank: Stat::of(ts.iter().map(|t| t.rank as f64)),
            methods,
        });
    }
    Ok(SweepReport {
        schema: "wirecal.sweep/1",
        scenario: scenario.name.clone(),
        configs,
        trials,
    })
}

impl ConfigSummary {
    /// `rig sensors`, and the compensation when one was applied.
    pub(crate) fn label(&self) -> String {
        match &self.compensation {
            Some(c) => format!("{} {} (compensation {c})", self.rig, self.sensors),
            None => format!("{} {}", self.rig, self.sensors),
        }
    }
}

impl SweepReport {
    /// The Markdown text: a Table-6-like grid and the Figure-10 ranges.
    pub(crate) fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# wirecal sweep `{}`\n", self.scenario);
        let head: Vec<String> = self.configs.iter().map(ConfigSummary::label).collect();
        let _ = writeln!(s, "Mean over trials (cf. the paper's Table 6).\n");
        let mut t = Table::new(
            ["", "Alg."]
                .into_iter()
                .chain(head.iter().map(String::as_str)),
        );
        // mm and mrad, as the rest of the Markdown; noise-free sweeps reach
        // 1e-10 mm, which only an exponent shows.
        let milli = |v: f64| {
            let v = 1e3 * v;
            if v == 0.0 || v.abs() >= 1e-3 {
                format!("{v:.4}")
            } else {
                format!("{v:.2e}")
            }
        };
        let row = |t: &mut Table, label: &str, alg: &str, f: &dyn Fn(&ConfigSummary) -> f64| {
            let cells = self.configs.iter().map(|c| milli(f(c)));
            t.row(
                [label.to_string(), alg.to_string()]
                    .into_iter()
                    .chain(cells),
            );
        };
        row(&mut t, "E_T before [mm]", "-", &|c| c.before_e_t.mean);
        let methods: Vec<Estimator> = self
            .configs
            .first()
            .map_or(Vec::new(), |c| c.methods.iter().map(|m| m.method).collect());
        for (label, pick) in [
            ("E_T [mm]", 0usize),
            ("E_Spos [mm]", 1),
            ("E_Srot [mrad]", 2),
        ] {
            for (k, m) in methods.iter().enumerate() {
                row(&mut t, label, m.label(), &|c| {
                    let f = &c.methods[k];
                    [f.e_t, f.e_spos, f.e_srot][pick].mean
                });
            }
        }
        // A rank is a count: its mean over trials, to one decimal.
        t.row(
            ["rank".to_string(), "-".to_string()]
                .into_iter()
                .chain(self.configs.iter().map(|c| format!("{:.1}", c.rank.mean))),
        );
        let _ = write!(s, "{t}");
        let _ = writeln!(
            s,
            "\nE_Spos after calibration: mean and range over trials (cf. Figure 10).\n"
        );
        let mut t = Table::new([
            "Configuration",
            "Alg.",
            "trials",
            "mean [mm]",
            "min [mm]",
            "max [mm]",
        ]);
        for c in &self.configs {
            for m in &c.methods {
                t.row([
                    c.label(),
                    m.method.label().to_string(),
                    m.e_spos.n.to_string(),
                    format!("{:.4}", m.e_spos.mean * 1e3),
                    format!("{:.4}", m.e_spos.min * 1e3),
                    format!("{:.4}", m.e_spos.max * 1e3),
                ]);
            }
        }
        let _ = write!(s, "{t}");
        s
    }

    /// The per-configuration table a sweep prints on the terminal when it ends.
    pub fn answer(&self) -> String {
        use crate::report::terminal;
        let mut t = terminal::table([
            "configuration",
            "method",
            "trials",
            "E_T [mm]\nafter",
            "E_Spos [mm] after\nmean (min–max)",
            "E_Srot [mrad]\nafter",
            "rank",
        ]);
        for c in &self.configs {
            for m in &c.methods {
                t.add_row([
                    c.label(),
                    terminal::method(m.method),
                    m.e_spos.n.to_string(),
                    format!("{:.4}", m.e_t.mean * 1e3),
                    format!(
                        "{:.4} ({:.4}–{:.4})",
                        m.e_spos.mean * 1e3,
                        m.e_spos.min * 1e3,
                        m.e_spos.max * 1e3
                    ),
                    format!("{:.3}", m.e_srot.mean * 1e3),
                    format!("{:.1}", c.rank.mean),
                ]);
            }
        }
        terminal::align_figures(&mut t, 2);
        format!(
            "Sweep `{}`: means over trials, after calibration.\n{t}\n\
             E_T: RMS wire-reading residual; E_Spos, E_Srot: RMS gripper position and \
             orientation error against the true robot, after a best-fit alignment.\n",
            self.scenario
        )
    }

    /// Writes `report.json`, `report.md` and `e_spos.svg` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::output("sweep JSON encoding failed", e))?;
        let p = dir.join("report.json");
        std::fs::write(&p, json + "\n").map_err(|e| Error::io(&p, e))?;
        let p = dir.join("report.md");
        std::fs::write(&p, self.markdown()).map_err(|e| Error::io(&p, e))?;
        let first = self
            .configs
            .first()
            .and_then(|c| c.methods.first())
            .map(|m| m.method);
        if let Some(m) = first {
            let ranges: Vec<plot::Range> = self
                .configs
                .iter()
                .filter_map(|c| {
                    c.methods
                        .iter()
                        .find(|f| f.method == m)
                        .map(|f| plot::Range {
                            // The rig's name whole and the count spelt out: "isotropic 6"
                            // shortened reads as the ISO 9283 standard.
                            label: format!(
                                "{} rig\n{} sensor{}",
                                &c.rig,
                                c.sensors,
                                if c.sensors == 1 { "" } else { "s" }
                            ),
                            mean: f.e_spos.mean * 1e3,
                            min: f.e_spos.min * 1e3,
                            max: f.e_spos.max * 1e3,
                        })
                })
                .collect();
            let svg = plot::ranges(
                &format!("E_Spos after calibration ({})", m.label()),
                "E_Spos [mm]",
                &ranges,
            );
            let p = dir.join("e_spos.svg");
            std::fs::write(&p, svg).map_err(|e| Error::io(&p, e))?;
        }
        Ok(())
    }
}

/// A shard's trials, with the scenario text they were run from
/// (`shard-K-of-N.json`; read and merged by [`crate::study::shards`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// Always `wirecal.shard/1` (`crate::study::shards::SCHEMA`).
    pub schema: String,
    /// The scenario text (after overrides), so a merge needs nothing else.
    pub scenario: String,
    /// Where the scenario was read from (absolute): what its relative paths
    /// (a `[poses] file`) are relative to when a merge loads the text again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario_path: Option<PathBuf>,
    /// This shard's number, 1-based.
    pub shard: usize,
    /// Shards in all.
    pub shards: usize,
    /// Whether the sweep ran in quick mode.
    pub quick: bool,
    /// The sweep this shard belongs to (`wirecal run --sweep-id`), so that a
    /// merge can refuse the stale parts of another sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_id: Option<String>,
    /// The trials this shard ran.
    pub trials: Vec<Trial>,
}

/// Parses `K/N` (1 ≤ K ≤ N).
pub(crate) fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad =
        || Error::input("expected K/N with 1 ≤ K ≤ N, e.g. 3/8").with_place(format!("shard `{s}`"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}
