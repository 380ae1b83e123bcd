//! The `wirecal` command line.

/// `print!` to stdout that ignores a closed pipe (`wirecal run | head`):
/// `print!` would panic, and a run must still finish and put its folder in
/// place; the results are in its files.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

/// `println!` to stdout that ignores a closed pipe, as [`out!`].
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod bounds;
mod design_rig;
mod plan_poses;
mod predict;
mod recording;
mod run;
mod staging;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use wirecal::identify::identifiability::{self, Analysis};
use wirecal::identify::{self, Estimator, Settings};
use wirecal::model::Model;
use wirecal::model::poses;
use wirecal::model::rig::Rig;
use wirecal::model::robot::Robot;
use wirecal::study::{scenario, shards};

#[derive(Parser)]
#[command(
    name = "wirecal",
    version,
    about = "Virtual test bench and identifier for robot calibration with draw-wire sensors"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The scenario a command works on, with its overrides.
#[derive(clap::Args)]
struct ScenarioArgs {
    /// Scenario TOML file (default: the embedded default scenario).
    scenario: Option<PathBuf>,
    /// Overrides a field, e.g. `--set physics.dt=0.002 --set identification.splits=[50,102]`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Sets the master seed (0 to 9223372036854775807: a TOML integer).
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    seed: Option<u64>,
}

impl ScenarioArgs {
    fn load(&self) -> wirecal::Result<scenario::Loaded> {
        scenario::load(self.scenario.as_deref(), &self.set, self.seed).map_err(overrides_as_flags)
    }
}

/// Names a scenario's overrides by the flags that gave them.
fn overrides_as_flags(e: wirecal::Error) -> wirecal::Error {
    e.relabel("override ", "--set ")
}

/// How a URDF robot asset is read: its tip link and where `package://` resolves.
#[derive(clap::Args, Clone, Default)]
pub(crate) struct UrdfArgs {
    /// A URDF robot's tip link, the gripper frame (default: the file's last link).
    #[arg(long, value_name = "NAME")]
    tip: Option<String>,
    /// A folder holding ROS packages, where a URDF's `package://NAME/…` meshes are
    /// looked up as DIR/NAME/… (repeatable; tried before the URDF's own folders).
    #[arg(long = "package-path", value_name = "DIR")]
    package_path: Vec<PathBuf>,
}

impl UrdfArgs {
    pub(crate) fn options(&self) -> wirecal::model::urdf::UrdfOptions {
        wirecal::model::urdf::UrdfOptions {
            tip: self.tip.clone(),
            package_path: self.package_path.clone(),
        }
    }

    /// The robot asset `robot` read with these options; an error in an option names its flag.
    pub(crate) fn load(&self, robot: &str) -> wirecal::Result<Robot> {
        Robot::load_with(robot, &self.options()).map_err(|e| {
            e.relabel("tip", "--tip")
                .relabel("package_path", "--package-path")
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scenario headless: simulate, record, identify, report (the embedded default when no file is given).
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output folder (default: out/NAME), replaced whole and atomically when the run succeeds.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Exit non-zero when an expectation is missed.
        #[arg(long)]
        check: bool,
        /// Fewer trials in sweeps (every scenario still runs).
        #[arg(long)]
        quick: bool,
        /// Run only shard K of N of a sweep's trials and write them to the output folder;
        /// `env` takes K and N from a Slurm job array's variables, `env/N` K from
        /// a Kubernetes Indexed Job's JOB_COMPLETION_INDEX.
        #[arg(long, value_name = "K/N|env|env/N")]
        shard: Option<String>,
        /// The sweep a shard belongs to, written into its file: `wirecal merge --sweep-id`
        /// refuses the shards of any other (1 to 64 letters, digits, `.`, `_`, `-`).
        #[arg(long, value_name = "ID", requires = "shard")]
        sweep_id: Option<String>,
        /// Keep the shard's file if `--out` holds it already from the same scenario, mode and
        /// sweep id (a rerun would write the same trials), instead of running the shard again.
        #[arg(long, requires = "shard")]
        resume: bool,
        /// Check the scenario, its assets and the shard, say what would run, and run nothing.
        #[arg(long)]
        dry_run: bool,
        /// Write the Rerun recording here (default: OUT/bench.rrd; a build without the default `viz` feature warns and writes none).
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Also open a Rerun viewer (needs `rerun` on PATH and the `viz` feature).
        #[arg(long)]
        spawn: bool,
    },
    /// ISO 9283 pose repeatability (RP) and multi-directional variation (vAP) of a scenario's true robot.
    Iso9283 {
        // Its robot, truth and physics.
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output folder for iso9283.json and iso9283.md (default: out/NAME-iso9283), replaced whole and atomically.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Exit non-zero when an RP/vAP expectation is missed.
        #[arg(long)]
        check: bool,
        /// Run iso9283.quick_cycles cycles instead of iso9283.cycles.
        #[arg(long)]
        quick: bool,
        /// Also print the JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Merges the shards of a sweep (`wirecal run --shard K/N` outputs) into one report.
    Merge {
        /// Shard files (`shard-K-of-N.json`) or folders holding them.
        inputs: Vec<PathBuf>,
        /// Output folder, replaced whole and atomically.
        #[arg(long)]
        out: PathBuf,
        /// Exit non-zero when an expectation is missed.
        #[arg(long)]
        check: bool,
        /// Merge only the shards of this sweep (`wirecal run --sweep-id`): shard files of
        /// any other are refused, named.
        #[arg(long, value_name = "ID")]
        sweep_id: Option<String>,
    },
    /// Which parameters a rig can identify over a pose set: SVD rank, named null space, subset, O1–O5.
    Identifiability {
        /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
        #[arg(long, default_value = "doghi")]
        robot: String,
        #[command(flatten)]
        urdf: UrdfArgs,
        /// Rig asset: a built-in name (portal, isotropic) or a TOML file.
        #[arg(long, default_value = "isotropic")]
        rig: String,
        /// Use only the rig's first N sensors (default: all).
        #[arg(long)]
        sensors: Option<usize>,
        /// Number of poses, drawn uniformly in the rig's workspace (1 to 100000).
        #[arg(long, default_value_t = 102, value_parser = bounds::poses)]
        poses: usize,
        /// Seed of the pose draw.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Relative rank tolerance, in (0, 1): σ_i > RTOL·σ_1 counts as identifiable.
        #[arg(long, default_value_t = identifiability::RTOL, value_parser = bounds::rtol)]
        rtol: f64,
        /// Priority order for the subset: groups (robot, gripper, dl, ground, tool) and parameter names.
        #[arg(long, default_value = identifiability::DEFAULT_PRIORITY)]
        priority: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Rig layouts: synthesise an isotropic one, generate a portal, compare layouts (default: compare).
    #[command(args_conflicts_with_subcommands = true)]
    DesignRig {
        #[command(subcommand)]
        action: Option<design_rig::Action>,
        /// Options of the default comparison (as `design-rig compare`).
        #[command(flatten)]
        compare: design_rig::CompareArgs,
    },
    /// Chooses an observability-optimal pose grid among feasible candidates; writes grid.toml, plan.json, plan.md.
    PlanPoses(plan_poses::PlanPoses),
    /// Predicts the accuracy after calibration without the bench: E_T, E_Spos, E_Srot and an error map.
    Predict(predict::Predict),
    /// Identify from an MCAP log (simulated or imported): writes report.json, report.md and report.html.
    Replay {
        /// The log.
        log: PathBuf,
        /// Identification algorithm: nr, ekf (iterated) or ekf1 (one pass).
        #[arg(long, default_value = "nr")]
        algorithm: String,
        /// Output folder (report.json, report.md, report.html, replay.json), replaced whole and atomically.
        #[arg(long)]
        out: PathBuf,
        /// Also save a Rerun recording of the log (nominal robot, wires by residual, calibration; a build without the default `viz` feature warns and writes none).
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Also stream the recording to a Rerun viewer started from PATH (needs --rrd).
        #[arg(long, requires = "rrd")]
        spawn: bool,
        /// Correct the readings with this compensation table (`wirecal characterise` writes one).
        #[arg(long)]
        compensation: Option<PathBuf>,
    },
    /// Characterise a scenario's true sensors on the linear slide: errors, fitted degree, hysteresis, compensation.toml.
    Characterise {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Only this sensor (e.g. S1).
        #[arg(long)]
        sensor: Option<String>,
        /// Output folder (default: out/NAME-characterisation), replaced whole and atomically.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Turn a real rig's CSV (t_s, q1_deg..q6_deg or q1_rad..q6_rad, c1..cN), or a tracker's points CSV (docs/tracker.md) with a tracker rig, into an MCAP log.
    Import {
        /// The CSV file.
        csv: PathBuf,
        /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
        #[arg(long)]
        robot: String,
        #[command(flatten)]
        urdf: UrdfArgs,
        /// Rig asset: a built-in name (portal, isotropic) or a TOML file.
        #[arg(long)]
        rig: String,
        /// Use only the rig's first N sensors (default: all).
        #[arg(long)]
        sensors: Option<usize>,
        /// Wire encoder resolution, metres per count (default: the rig's `[sensor_hardware]`).
        #[arg(long)]
        resolution: Option<f64>,
        /// The log to write.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Corrects targets: the joint angles at which the calibrated robot puts the tool where the nominal one would (docs/robots.md).
    Correct {
        /// Targets CSV: `q1..q6` (rad) or `x,y,z,roll,pitch,yaw` (m, rad).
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
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("wirecal: {e}");
            ExitCode::from(e.kind().exit_code())
        }
    }
}

fn run(cli: Cli) -> wirecal::Result<()> {
    match cli.command {
        Command::Run {
            scenario,
            out,
            check,
            quick,
            shard,
            sweep_id,
            resume,
            dry_run,
            rrd,
            spawn,
        } => {
            let loaded = scenario.load()?;
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(&loaded.scenario.name));
            let shard = shard
                .as_deref()
                .map(|s| {
                    shards::parse(s, &|v| std::env::var(v).ok())
                        .map_err(|e| e.relabel("shard ", "--shard "))
                })
                .transpose()?
                .map(|shard| run::ShardRun {
                    shard,
                    sweep_id,
                    resume,
                });
            if dry_run {
                return run::dry_run(&loaded, check, quick, shard.as_ref());
            }
            run::run(
                &loaded,
                &out,
                check,
                quick,
                shard.as_ref(),
                &run::Viz { rrd, spawn },
            )
        }
        Command::Iso9283 {
            scenario,
            out,
            check,
            quick,
            json,
        } => {
            let loaded = scenario.load()?;
            let out = out.unwrap_or_else(|| {
                PathBuf::from("out").join(format!("{}-iso9283", loaded.scenario.name))
            });
            run::iso9283(&loaded, &out, check, quick, json)
        }
        Command::Merge {
            inputs,
            out,
            check,
            sweep_id,
        } => run::merge(&inputs, &out, check, sweep_id.as_deref()),
        Command::PlanPoses(args) => plan_poses::run(&args),
        Command::Predict(args) => predict::run(&args),
        Command::Identifiability {
            robot,
            urdf,
            rig,
            sensors,
            poses: n_poses,
            seed,
            rtol,
            priority,
            json,
        } => {
            let robot = urdf.load(&robot)?;
            let mut rig = Rig::load(&rig)?;
            if let Some(n) = sensors {
                rig = rig.with_sensors(n)?;
            }
            let model = Model::new(robot, rig);
            let settings = Settings {
                priority: priority.parse()?,
                rtol,
                ..Settings::default()
            };
            let set = poses::uniform(&model.rig.workspace, n_poses, seed);
            let analysis = identify::identifiable(&model, &set, &settings)?;
            if json {
                let text = serde_json::to_string_pretty(&analysis)
                    .map_err(|e| wirecal::Error::output("JSON encoding failed", e))?;
                outln!("{text}");
            } else {
                print_analysis(&model, &analysis);
            }
            Ok(())
        }
        Command::DesignRig { action, compare } => design_rig::run(action, compare),
        Command::Replay {
            log,
            algorithm,
            out,
            rrd,
            spawn,
            compensation,
        } => {
            let estimator: Estimator = algorithm.parse()?;
            let mut inputs = vec![log.as_path()];
            inputs.extend(compensation.as_deref());
            let (report, info) = staging::atomically(&out, &inputs, |staged| {
                let replayed = wirecal::study::replay::replay_command_with(
                    &log,
                    estimator,
                    compensation.as_deref(),
                    staged.path(),
                )?;
                if let Some(path) = &rrd {
                    record_replay(&log, &staged.place(path), spawn)?;
                    if cfg!(feature = "viz") {
                        eprintln!("wirecal: wrote {}", path.display());
                    }
                }
                Ok(replayed)
            })?;
            let warnings: Vec<&String> = report.warnings.iter().chain(&info.warnings).collect();
            run::warn_all(&warnings);
            eprintln!(
                "wirecal: {} poses from {} samples of {}",
                report.poses,
                info.samples,
                log.display()
            );
            eprintln!("wirecal: wrote {}", out.join("report.md").display());
            run::print_answer(
                &report,
                &out,
                rrd.as_deref().filter(|_| cfg!(feature = "viz")),
            );
            Ok(())
        }
        Command::Characterise {
            scenario,
            sensor,
            out,
        } => {
            let loaded = scenario.load()?;
            let out = out.unwrap_or_else(|| {
                PathBuf::from("out").join(format!("{}-characterisation", loaded.scenario.name))
            });
            run::characterise(&loaded, sensor.as_deref(), &out)
        }
        Command::Correct {
            targets,
            robot,
            nominal,
            urdf,
            output,
        } => {
            use wirecal::kinematics::correct::{self, Corrected};
            let text =
                std::fs::read_to_string(&targets).map_err(|e| wirecal::Error::io(&targets, e))?;
            let list = correct::read_targets(&targets, &text)?;
            // Tool poses need no rig: any shipped one completes the model.
            let rig = Rig::load("isotropic")?;
            let calibrated = Model::new(urdf.load(&robot)?, rig.clone());
            let nominal = Model::new(urdf.load(&nominal)?, rig);
            for w in calibrated
                .robot
                .warnings
                .iter()
                .chain(&nominal.robot.warnings)
            {
                eprintln!("wirecal: warning: {w}");
            }
            let results: Vec<Corrected> = list
                .iter()
                .map(|(_, t)| correct::correct(&calibrated, &nominal, t))
                .collect();
            for (i, (r, (line, _))) in results.iter().zip(&list).enumerate() {
                if let Corrected::Unreachable(why) = r {
                    eprintln!(
                        "wirecal: target {} (line {line}): unreachable: {why}",
                        i + 1
                    );
                }
            }
            std::fs::write(&output, correct::write_corrected(&results))
                .map_err(|e| wirecal::Error::io(&output, e))?;
            let bad = results
                .iter()
                .filter(|r| matches!(r, Corrected::Unreachable(_)))
                .count();
            eprintln!(
                "wirecal: corrected {} of {} targets into {}",
                results.len() - bad,
                results.len(),
                output.display()
            );
            Ok(())
        }
        Command::Import {
            csv,
            robot,
            urdf,
            rig,
            sensors,
            resolution,
            output,
        } => {
            let loaded_rig = Rig::load(&rig)?;
            if loaded_rig.tracker.is_some() {
                if sensors.is_some() || resolution.is_some() {
                    return Err(wirecal::Error::input(format!(
                        "rig `{}` is a laser-tracker rig: --sensors and --resolution are for wire rigs",
                        loaded_rig.name
                    )));
                }
                let n = wirecal::log::points_csv::import_command(
                    &csv,
                    &robot,
                    &urdf.options(),
                    &rig,
                    &output,
                )
                .map_err(|e| {
                    e.relabel("tip", "--tip")
                        .relabel("package_path", "--package-path")
                })?;
                outln!("wrote {}: {n} poses of tracker points", output.display());
                return Ok(());
            }
            let resolution = match resolution {
                Some(r) => r,
                None => loaded_rig.hardware.resolution(),
            };
            let s = wirecal::log::import::import_command_with(
                &csv,
                &robot,
                &urdf.options(),
                &rig,
                sensors,
                resolution,
                &output,
            )
            .map_err(|e| {
                e.relabel("resolution ", "--resolution ")
                    .relabel("tip", "--tip")
                    .relabel("package_path", "--package-path")
            })?;
            outln!(
                "wrote {}: {} samples, {} stationary windows",
                output.display(),
                s.rows,
                s.windows
            );
            Ok(())
        }
    }
}

fn print_analysis(model: &Model, a: &Analysis) {
    outln!(
        "rig `{}` ({:?}), {} sensors, {} poses, {} readings",
        model.rig.name,
        model.rig.layout,
        model.n_sensors(),
        a.poses,
        a.readings
    );
    outln!(
        "parameters: {}   numerical rank: {}   (tolerance σ > {:.0e}·σ1; gap σ{}/σ{} = {:.2e})",
        a.names.len(),
        a.rank,
        a.rtol,
        a.rank,
        a.rank + 1,
        a.gap
    );
    let sv = &a.singular_values;
    outln!(
        "singular values of the column-scaled Jacobian: σ1 = {:.4e}, σ{} = {:.4e}{}",
        sv[0],
        a.rank,
        sv[a.rank - 1],
        if a.rank < sv.len() {
            format!(", σ{} = {:.2e}", a.rank + 1, sv[a.rank])
        } else {
            String::new()
        }
    );
    outln!(
        "\nnull space ({} directions; moving along one leaves every reading unchanged):",
        a.null_space.len()
    );
    for c in &a.null_space {
        let tag = match c.gauge {
            identifiability::Gauge::GripperFrame => "gripper frame",
            identifiability::Gauge::WorldFrame => "world frame  ",
            identifiability::Gauge::Other => "other        ",
        };
        outln!("  [{tag}] {c}");
    }
    outln!(
        "\nidentifiable subset ({}): {}",
        a.selected.len(),
        a.selected_names().join(" ")
    );
    outln!(
        "held at nominal ({}): {}",
        a.fixed.len(),
        a.fixed_names().join(" ")
    );
    let o = &a.observability;
    outln!(
        "\nobservability of the subset: O1 {:.4e}  O2 {:.4e}  O3 {:.4e}  O4 {:.4e}  O5 {:.4e}  condition {:.4e}",
        o.o1,
        o.o2,
        o.o3,
        o.o4,
        o.o5,
        o.condition
    );
}

/// Draws a replayed log in a Rerun recording (`replay --rrd`).
#[cfg(feature = "viz")]
fn record_replay(log: &std::path::Path, rrd: &std::path::Path, spawn: bool) -> wirecal::Result<()> {
    let replay = wirecal::log::replay_file(log, &Default::default())?;
    let options = wirecal::viz::RecordingOptions {
        recording_id: format!("wirecal-replay-{}", log.display()),
        spawn,
        ..Default::default()
    };
    wirecal::viz::record_replay(rrd, &replay, &options).map_err(|e| e.relabel("spawn", "--spawn"))
}

#[cfg(not(feature = "viz"))]
fn record_replay(_: &std::path::Path, rrd: &std::path::Path, _: bool) -> wirecal::Result<()> {
    // As `run` does: the report stands, the recording is skipped with a word.
    eprintln!(
        "wirecal: warning: built without the `viz` feature: {} not written",
        rrd.display()
    );
    Ok(())
}
