//! `wirecal identifiability`: which parameters a rig can identify over a
//! pose set.

use crate::args::UrdfArgs;
use clap::Args;
use wirecal::identify::Analysis;
use wirecal::identify::{self, Priority, Settings};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::poses;

/// `wirecal identifiability` arguments.
#[derive(Args)]
pub(crate) struct Identifiability {
    /// Robot asset: a built-in name (doghi), a TOML or a URDF file.
    #[arg(long, default_value = "doghi")]
    robot: String,
    #[command(flatten)]
    urdf: UrdfArgs,
    /// Rig asset: a built-in name (portal, isotropic, isotropic-shared, tracker) or a TOML file.
    #[arg(long, default_value = "isotropic")]
    rig: String,
    /// Use only the rig's first N sensors (default: all).
    #[arg(long)]
    sensors: Option<usize>,
    /// Number of poses, drawn uniformly in the rig's workspace (1 to 100000).
    #[arg(long, default_value_t = 102, value_parser = crate::bounds::poses)]
    poses: usize,
    /// Seed of the pose draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Relative rank tolerance, in (0, 1): σ_i > RTOL·σ_1 counts as identifiable.
    #[arg(long, default_value_t = wirecal::identify::RTOL, value_parser = crate::bounds::rtol)]
    rtol: f64,
    /// Priority order for the subset: groups (robot, base, arm, gripper, dl, ground, tool) and parameter names.
    #[arg(long, default_value = wirecal::identify::DEFAULT_PRIORITY, value_parser = crate::bounds::priority)]
    priority: Priority,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

impl Identifiability {
    pub(crate) fn run(self) -> wirecal::Result<()> {
        let robot = self.urdf.load(&self.robot)?;
        let mut rig = Rig::load(&self.rig)?;
        if let Some(n) = self.sensors {
            rig = rig.with_sensors(n)?;
        }
        let model = Model::try_new(robot, rig)?;
        let settings = Settings {
            priority: self.priority,
            rtol: self.rtol,
            ..Settings::default()
        };
        let set = poses::uniform(&model.rig().workspace, self.poses, self.seed);
        let analysis = identify::identifiable(&model, &set, &settings)?;
        if self.json {
            let text = serde_json::to_string_pretty(&analysis)
                .map_err(|e| wirecal::Error::output("JSON encoding failed", e))?;
            outln!("{text}");
        } else {
            print_rank(&model, &analysis);
            print_subset(&analysis);
        }
        Ok(())
    }
}

/// The rig, the rank and the singular values.
fn print_rank(model: &Model, a: &Analysis) {
    outln!(
        "rig `{}` ({:?}), {} sensors, {} poses, {} readings",
        model.rig().name,
        model.rig().layout,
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
}

/// The null space, the subset and its observability.
fn print_subset(a: &Analysis) {
    outln!(
        "\nnull space ({} directions; moving along one leaves every reading unchanged):",
        a.null_space.len()
    );
    for c in &a.null_space {
        let tag = match c.gauge {
            wirecal::identify::Gauge::GripperFrame => "gripper frame",
            wirecal::identify::Gauge::WorldFrame => "world frame  ",
            wirecal::identify::Gauge::TravelOffset => "travel offset",
            wirecal::identify::Gauge::Other => "other        ",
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
