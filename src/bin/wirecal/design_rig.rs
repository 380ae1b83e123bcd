//! `wirecal design-rig`: synthesise, generate and compare rig layouts.

use clap::Subcommand;
use std::path::{Path, PathBuf};
use wirecal::design::layout::isotropic::{self, IsotropicSpec};
use wirecal::design::layout::portal::{self, PortalSpec};
use wirecal::model::robot::JOINTS;
use wirecal::study::rig_comparison::{self, CompareOptions, LayoutSpec};
use wirecal::{Error, Result};

/// What `design-rig` does (compare the default layouts when none is given).
#[derive(Subcommand)]
pub enum Action {
    /// Synthesise an isotropic layout (JᵀJ ∝ diag(j,j,j,j′,j′,j′) at a pose) and write its asset.
    Isotropic {
        /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
        #[arg(long, default_value = "doghi")]
        robot: String,
        #[command(flatten)]
        urdf: crate::UrdfArgs,
        /// The nozzle plane x = DISTANCE in the robot base frame, m.
        #[arg(long, default_value_t = 1.37)]
        distance: f64,
        /// Radius of the gripper-point circle, m.
        #[arg(long, default_value_t = 0.10)]
        radius: f64,
        /// The workspace point (and home): six joint angles in degrees, comma-separated.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        pose: Option<Vec<f64>>,
        /// Largest outer frame width (y), m.
        #[arg(long)]
        max_width: Option<f64>,
        /// Largest outer frame height (z), m.
        #[arg(long)]
        max_height: Option<f64>,
        /// Lowest allowed nozzle height, m.
        #[arg(long, allow_negative_numbers = true)]
        min_z: Option<f64>,
        /// Asset name.
        #[arg(long, default_value = "isotropic-synth")]
        name: String,
        /// The asset file to write (default: out/design-rig/NAME.toml).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Generate a portal layout and write its asset.
    Portal {
        /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
        #[arg(long, default_value = "doghi")]
        robot: String,
        #[command(flatten)]
        urdf: crate::UrdfArgs,
        /// The nozzle plane x = DISTANCE in the robot base frame, m.
        #[arg(long, default_value_t = 1.20)]
        distance: f64,
        /// Distance between the posts' centre lines, m.
        #[arg(long, default_value_t = 2.10)]
        width: f64,
        /// Height of the portal's top, m.
        #[arg(long, default_value_t = 2.0)]
        height: f64,
        /// Number of sensors, 1..=6.
        #[arg(long, default_value_t = 6)]
        sensors: usize,
        /// Radius of the gripper cross, m.
        #[arg(long, default_value_t = 0.10)]
        cross: f64,
        /// Asset name.
        #[arg(long, default_value = "portal-gen")]
        name: String,
        /// The asset file to write (default: out/design-rig/NAME.toml).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Compare layouts by observability and by the calibration accuracy reached.
    Compare {
        /// Layouts: built-in names or files (NAME@N for N sensors), `gen:isotropic[,key=value…]`,
        /// `gen:portal[,key=value…]` (default: isotropic gen:isotropic portal).
        layouts: Vec<String>,
        #[command(flatten)]
        options: CompareArgs,
    },
}

/// CompareOptions of `design-rig compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long, default_value = "doghi")]
    robot: String,
    #[command(flatten)]
    urdf: crate::UrdfArgs,
    /// Poses per trial (1 to 100000).
    #[arg(long, default_value_t = 102, value_parser = crate::bounds::poses)]
    poses: usize,
    /// Calibration poses per trial (the rest are the control set; 1 to 100000).
    #[arg(long, default_value_t = 70, value_parser = crate::bounds::poses)]
    split: usize,
    /// Trials per layout (1 to 10000).
    #[arg(long, default_value_t = 1, value_parser = crate::bounds::trials)]
    trials: usize,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Noise-free bench (ideal mode).
    #[arg(long)]
    ideal: bool,
    /// Output folder.
    #[arg(long, default_value_os_t = rig_comparison::default_out())]
    out: PathBuf,
}

fn pose(p: Option<Vec<f64>>) -> Result<[f64; JOINTS]> {
    match p {
        None => Ok([0.0; JOINTS]),
        Some(v) => v.try_into().map_err(|v: Vec<f64>| {
            Error::input(format!(
                "--pose: expected six joint angles in degrees, found {}",
                v.len()
            ))
        }),
    }
}

fn write(out: Option<PathBuf>, name: &str, text: &str) -> Result<PathBuf> {
    let path = out.unwrap_or_else(|| rig_comparison::default_out().join(format!("{name}.toml")));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(path)
}

/// Runs `design-rig`: `action`, or the default comparison with `default` options.
pub fn run(action: Option<Action>, default: CompareArgs) -> Result<()> {
    match action.unwrap_or(Action::Compare {
        layouts: Vec::new(),
        options: default,
    }) {
        Action::Isotropic {
            robot,
            urdf,
            distance,
            radius,
            pose: p,
            max_width,
            max_height,
            min_z,
            name,
            out,
        } => {
            let spec = IsotropicSpec {
                name: name.clone(),
                pose_deg: pose(p)?,
                distance,
                radius,
                max_width,
                max_height,
                min_z,
                ..IsotropicSpec::default()
            };
            let syn = isotropic::synthesise(&urdf.load(&robot)?, &spec)?;
            let iso = &syn.isotropy;
            outln!(
                "isotropic layout `{name}`: nozzles on x = {distance} m, gripper circle {radius} m"
            );
            outln!(
                "JᵀJ at the workspace point (translations, rotations about the gripper origin):"
            );
            for r in &iso.jtj {
                let cells: Vec<String> = r.iter().map(|v| format!("{v:>10.6}")).collect();
                outln!("  {}", cells.join(" "));
            }
            outln!(
                "j = {:.12}, j′ = {:.12} m² (j′/radius² = {:.12}); largest relative deviation {:.1e}",
                iso.j,
                iso.j_prime,
                iso.j_prime / (radius * radius),
                iso.residual
            );
            outln!(
                "pattern phase {:.2}°, handedness {:+}; frame {:.3} m wide, {:.3} m high; wires {:.4} m at the pose",
                syn.phase.to_degrees(),
                syn.handedness,
                syn.frame_size.0,
                syn.frame_size.1,
                syn.lengths.iter().cloned().fold(0.0, f64::max)
            );
            let path = write(out, &name, &syn.text)?;
            eprintln!("wirecal: wrote {}", path.display());
            Ok(())
        }
        Action::Portal {
            robot,
            urdf,
            distance,
            width,
            height,
            sensors,
            cross,
            name,
            out,
        } => {
            let spec = PortalSpec {
                name: name.clone(),
                distance,
                width,
                height,
                sensors,
                cross,
                ..PortalSpec::default()
            };
            let (rig, text) = portal::generate(&urdf.load(&robot)?, &spec)?;
            outln!(
                "portal layout `{name}`: {} sensors on a {width} × {height} m portal at x = {distance} m",
                rig.sensors.len()
            );
            let path = write(out, &name, &text)?;
            eprintln!("wirecal: wrote {}", path.display());
            Ok(())
        }
        Action::Compare { layouts, options } => compare(&layouts, &options),
    }
}

fn compare(layouts: &[String], a: &CompareArgs) -> Result<()> {
    let tokens: Vec<&str> = if layouts.is_empty() {
        rig_comparison::DEFAULT_LAYOUTS.to_vec()
    } else {
        layouts.iter().map(String::as_str).collect()
    };
    let specs = tokens
        .iter()
        .map(|t| LayoutSpec::parse(t))
        .collect::<Result<Vec<_>>>()?;
    // The written design-scenario.toml is read from the output folder: absolute folders.
    let package_path = a
        .urdf
        .package_path
        .iter()
        .map(|d| {
            std::fs::canonicalize(d)
                .map(|p| p.display().to_string())
                .map_err(|e| Error::io(d, e))
        })
        .collect::<Result<Vec<_>>>()?;
    let options = CompareOptions {
        robot: a.robot.clone(),
        tip: a.urdf.tip.clone(),
        package_path,
        poses: a.poses,
        calibration_poses: a.split,
        trials: a.trials,
        seed: a.seed,
        ideal: a.ideal,
    };
    eprintln!(
        "wirecal: design-rig: {} layouts, {} trial(s) of {} poses each",
        specs.len(),
        options.trials,
        options.poses
    );
    let bar = crate::run::spinner(format!(
        "comparing {} layouts, {} trial(s) each",
        specs.len(),
        options.trials
    ));
    let compared = rig_comparison::compare(&specs, &options, &a.out);
    bar.finish_and_clear();
    let (report, timings) = compared?;
    for (l, t) in report.layouts.iter().zip(&timings) {
        let c = &l.calibration;
        // The figures are results; the timings, which vary run to run, a diagnostic.
        outln!(
            "  {:<18} rank {:>2}/{:<2} O1 {:.3e}  E_T control {:.4} -> {:.4} mm  E_Spos {:.4} -> {:.4} mm (predicted {:.4} mm)",
            l.label,
            l.observability.rank,
            l.observability.parameters,
            l.observability.indices.o1,
            c.e_t_control_before.mean * 1e3,
            c.e_t_control_after.mean * 1e3,
            c.e_spos_before.mean * 1e3,
            c.e_spos_after.mean * 1e3,
            l.predicted.e_spos_all * 1e3,
        );
        eprintln!(
            "wirecal: {}: {:.2} s analysis, {:.2} s prediction, {:.1} s trials",
            l.label, t.observability, t.prediction, t.trials
        );
    }
    eprintln!(
        "wirecal: wrote {}",
        Path::new(&a.out).join("design.md").display()
    );
    let pictures: Vec<String> = report
        .layouts
        .iter()
        .filter_map(|l| l.picture.as_ref())
        .map(|p| Path::new(&a.out).join(p).display().to_string())
        .collect();
    outln!(
        "Open next: {} (the comparison); each rig as its first trial had it: {}.",
        Path::new(&a.out).join("design.md").display(),
        pictures.join(", ")
    );
    Ok(())
}
