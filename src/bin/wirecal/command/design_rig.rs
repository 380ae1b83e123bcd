//! `wirecal design-rig`: synthesise, generate and compare rig layouts.

use crate::args::UrdfArgs;
use crate::terminal::Terminal;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use wirecal::design::layout::isotropic::{self, IsotropicSpec};
use wirecal::design::layout::portal::{self, PortalSpec};
use wirecal::study::Show;
use wirecal::study::layout_comparison::{self, CompareOptions, LayoutSpec};
use wirecal::{Error, Result};

/// `wirecal design-rig` arguments: an action, or the default comparison's options.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct DesignRig {
    #[command(subcommand)]
    action: Option<Action>,
    /// Options of the default comparison (as `design-rig compare`).
    #[command(flatten)]
    compare: CompareArgs,
}

/// What `design-rig` does (compare the default layouts when none is given).
#[derive(Subcommand)]
enum Action {
    /// Synthesise an isotropic layout (JᵀJ ∝ diag(j,j,j,j′,j′,j′) at a pose) and write its asset.
    Isotropic(Isotropic),
    /// Generate a portal layout and write its asset.
    Portal(Portal),
    /// Compare layouts by observability and by the calibration accuracy reached.
    Compare {
        /// Layouts: built-in names or files (NAME@N for N sensors), `gen:isotropic[,key=value…]`,
        /// `gen:portal[,key=value…]` (default: isotropic gen:isotropic portal).
        layouts: Vec<String>,
        #[command(flatten)]
        options: CompareArgs,
    },
}

/// `design-rig isotropic` arguments.
#[derive(Args)]
struct Isotropic {
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long, default_value = "doghi")]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// The nozzle plane x = DISTANCE in the robot base frame, m.
    #[arg(long, default_value_t = 1.37)]
    distance: f64,
    /// Radius of the gripper-point circle, m.
    #[arg(long, default_value_t = 0.10)]
    radius: f64,
    /// The workspace point (and home): one value per joint in degrees (metres for a prismatic joint), comma-separated (default: all 0).
    #[arg(long, value_parser = crate::bounds::pose_deg, allow_hyphen_values = true)]
    pose: Option<crate::bounds::JointValues>,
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
}

/// `design-rig portal` arguments.
#[derive(Args)]
struct Portal {
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long, default_value = "doghi")]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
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
}

/// CompareOptions of `design-rig compare`.
#[derive(Args)]
struct CompareArgs {
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long, default_value = "doghi")]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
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
    #[arg(long, default_value_os_t = layout_comparison::default_out())]
    out: PathBuf,
}

/// Writes a generated asset to `out`, or out/design-rig/NAME.toml.
fn write(out: Option<PathBuf>, name: &str, text: &str) -> Result<()> {
    let path = out.unwrap_or_else(|| layout_comparison::default_out().join(format!("{name}.toml")));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Terminal.note(&format!("wrote {}", path.display()));
    Ok(())
}

impl DesignRig {
    /// The action, or the default comparison.
    pub(crate) fn run(self) -> Result<()> {
        match self.action {
            Some(Action::Isotropic(a)) => a.run(),
            Some(Action::Portal(a)) => a.run(),
            Some(Action::Compare { layouts, options }) => compare(&layouts, &options),
            None => compare(&[], &self.compare),
        }
    }
}

impl Isotropic {
    fn run(self) -> Result<()> {
        let (name, radius, distance) = (self.name, self.radius, self.distance);
        let robot = self.urdf.load(&self.robot)?;
        let spec = IsotropicSpec {
            name: name.clone(),
            pose_deg: self.pose.unwrap_or_else(|| vec![0.0; robot.joints.len()]),
            distance,
            radius,
            max_width: self.max_width,
            max_height: self.max_height,
            min_z: self.min_z,
            ..IsotropicSpec::default()
        };
        let syn = isotropic::synthesise(&robot, &spec)?;
        let iso = &syn.isotropy;
        outln!("isotropic layout `{name}`: nozzles on x = {distance} m, gripper circle {radius} m");
        outln!("JᵀJ at the workspace point (translations, rotations about the gripper origin):");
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
        write(self.out, &name, &syn.text)
    }
}

impl Portal {
    fn run(self) -> Result<()> {
        let robot = self.urdf.load(&self.robot)?;
        let spec = PortalSpec {
            name: self.name.clone(),
            home_deg: vec![0.0; robot.joints.len()],
            distance: self.distance,
            width: self.width,
            height: self.height,
            sensors: self.sensors,
            cross: self.cross,
            ..PortalSpec::default()
        };
        let (rig, text) = portal::generate(&robot, &spec)?;
        outln!(
            "portal layout `{}`: {} sensors on a {} × {} m portal at x = {} m",
            self.name,
            rig.sensors.len(),
            self.width,
            self.height,
            self.distance
        );
        write(self.out, &self.name, &text)
    }
}

/// The comparison's options, the URDF's package folders made absolute: the
/// written design-scenario.toml is read from the output folder.
fn options(a: &CompareArgs) -> Result<CompareOptions> {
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
    Ok(CompareOptions {
        robot: a.robot.clone(),
        tip: a.urdf.tip.clone(),
        package_path,
        poses: a.poses,
        calibration_poses: a.split,
        trials: a.trials,
        seed: a.seed,
        ideal: a.ideal,
    })
}

fn compare(layouts: &[String], a: &CompareArgs) -> Result<()> {
    let tokens: Vec<&str> = if layouts.is_empty() {
        layout_comparison::DEFAULT_LAYOUTS.to_vec()
    } else {
        layouts.iter().map(String::as_str).collect()
    };
    let specs = tokens
        .iter()
        .map(|t| LayoutSpec::parse(t))
        .collect::<Result<Vec<_>>>()?;
    let options = options(a)?;
    Terminal.note(&format!(
        "design-rig: {} layouts, {} trial(s) of {} poses each",
        specs.len(),
        options.trials,
        options.poses
    ));
    let bar = Terminal.spinner(&format!(
        "comparing {} layouts, {} trial(s) each",
        specs.len(),
        options.trials
    ));
    let compared = layout_comparison::compare(&specs, &options, &a.out);
    bar.finish();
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
        Terminal.note(&format!(
            "{}: {:.2} s analysis, {:.2} s prediction, {:.1} s trials",
            l.label, t.observability, t.prediction, t.trials
        ));
    }
    let design = Path::new(&a.out).join("design.md");
    Terminal.note(&format!("wrote {}", design.display()));
    let pictures: Vec<String> = report
        .layouts
        .iter()
        .filter_map(|l| l.picture.as_ref())
        .map(|p| Path::new(&a.out).join(p).display().to_string())
        .collect();
    outln!(
        "Open next: {} (the comparison); each rig as its first trial had it: {}.",
        design.display(),
        pictures.join(", ")
    );
    Ok(())
}
