//! `wirecal predict`: the accuracy a scenario's calibration is predicted to
//! reach, without the bench (prediction.json, prediction.md, prediction-map*.svg).

use crate::args::ScenarioArgs;
use crate::command::plan_poses::write;
use crate::terminal::Terminal;
use std::path::{Path, PathBuf};
use wirecal::design::systematic::Systematics;
use wirecal::model::JointKind;
use wirecal::report::heatmap::{self, HeatMap};
use wirecal::study::Show;
use wirecal::study::prediction::{self, PredictOptions};
use wirecal::{Error, Result};

/// `wirecal predict` arguments.
#[derive(clap::Args)]
pub(crate) struct Predict {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (default: out/NAME-prediction), replaced whole and atomically.
    #[arg(long)]
    out: Option<PathBuf>,
    /// What the sensors' curve compensation leaves per reading, mm (one standard deviation).
    #[arg(long, default_value_t = 0.0, value_parser = crate::bounds::residual_mm)]
    compensation_residual_mm: f64,
    /// Average over this many trials' pose sets (seeds seed, seed+1, … as a sweep draws them; 1 to 10000).
    #[arg(long, default_value_t = 1, value_parser = crate::bounds::pose_sets)]
    trials: usize,
    /// The map's two joints, 1-based (e.g. 2,3), swept over the rig's workspace, the others at home.
    #[arg(long, default_value = "2,3", value_parser = crate::bounds::joint_pair)]
    map_joints: (usize, usize),
    /// Map points per axis (2 to 1000).
    #[arg(long, default_value_t = 60, value_parser = crate::bounds::map_points)]
    map_points: usize,
    /// The bench's systematic errors to model: all, none, or a comma list of
    /// lost-motion (its sign from the visit order), compliance (gravity and
    /// the wires' pull), lip (the wire's wrap around the nozzle).
    #[arg(long, default_value = "all", value_parser = crate::bounds::systematics)]
    systematics: Systematics,
    /// Also write the maps as a Rerun recording here: the predicted error as
    /// a point cloud at the gripper's positions, coloured on one scale with a legend.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Also print the JSON on stdout.
    #[arg(long)]
    json: bool,
}

impl Predict {
    pub(crate) fn run(self) -> Result<()> {
        if self.rrd.is_some() && !cfg!(feature = "viz") {
            return Err(Error::input(
                "--rrd: this wirecal was built without the `viz` feature; rebuild with default features",
            ));
        }
        let loaded = self.scenario.load()?;
        let (ja, jb) = self.map_joints;
        let opts = PredictOptions {
            compensation_residual: self.compensation_residual_mm * 1e-3,
            trials: self.trials,
            map: Some((ja, jb, self.map_points)),
            systematics: self.systematics,
        };
        let p = prediction::predict_scenario(&loaded, &opts)?;
        let out = ScenarioArgs::out(self.out, &loaded, "-prediction");
        let inputs = loaded.input_files();
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        let json = wirecal::study::staging::atomically(&out, &inputs, |staged| {
            write_outputs(staged.path(), &p)
        })?;
        if let Some(rrd) = &self.rrd {
            record(rrd, &loaded, &p)?;
            Terminal.note(&format!("wrote {}", rrd.display()));
        }
        if self.json {
            outln!("{json}");
        } else {
            out!("{}", p.markdown());
        }
        Terminal.note(&format!("wrote {}", out.display()));
        Ok(())
    }
}

/// prediction.json, prediction.md and the maps' SVGs into `out`; returns the JSON.
fn write_outputs(out: &Path, p: &prediction::ScenarioPrediction) -> Result<String> {
    let json =
        serde_json::to_string_pretty(&p).map_err(|e| Error::output("JSON encoding failed", e))?;
    write(&out.join("prediction.json"), &(json.clone() + "\n"))?;
    let mut md = p.markdown();
    for (k, (cfg, map)) in p
        .configs
        .iter()
        .filter_map(|c| c.map.as_ref().map(|m| (c, m)))
        .enumerate()
    {
        let mm: Vec<f64> = map.position.iter().map(|v| v * 1e3).collect();
        // The map is the largest split's (the prediction's last), first trial.
        let split = cfg.splits.last().map_or(String::new(), |sp| {
            format!(
                ", calibrated on {} poses ({} control)",
                sp.calibration_poses, sp.control_poses
            )
        });
        let title = format!(
            "Predicted E_Spos: {} ({} sensors){split}",
            cfg.rig, cfg.sensors
        );
        // A revolute joint's axis in degrees, a prismatic one's in mm.
        let axis = |j: usize, kind: JointKind, r: (f64, f64)| match kind {
            JointKind::Prismatic => (format!("q{} [mm]", j + 1), (r.0 * 1e3, r.1 * 1e3)),
            JointKind::Revolute => (
                format!("q{} [°]", j + 1),
                (r.0.to_degrees(), r.1.to_degrees()),
            ),
        };
        let (xl, x) = axis(map.joints.0, map.kinds.0, map.ranges.0);
        let (yl, y) = axis(map.joints.1, map.kinds.1, map.ranges.1);
        let svg = heatmap::heat_map(&HeatMap {
            title: &title,
            xlabel: &xl,
            ylabel: &yl,
            unit: "mm",
            x,
            y,
            n: map.n,
            values: &mm,
        });
        let name = format!("prediction-map-{}.svg", k + 1);
        write(&out.join(&name), &svg)?;
        md.push_str(&format!(
            "\n![{title}]({name})\n\nMap {}: {} × {} points over q{} × q{}, others at the rig's home, \
             with the covariance of the largest split's calibration (the first trial's poses); \
             predicted position error {:.4}–{:.4} mm.\n",
            k + 1,
            map.n,
            map.n,
            map.joints.0 + 1,
            map.joints.1 + 1,
            mm.iter().copied().fold(f64::INFINITY, f64::min),
            mm.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ));
    }
    write(&out.join("prediction.md"), &md)?;
    Ok(json)
}

/// The maps as point clouds: each map sample at the nominal gripper's
/// position (robot and rig of the first configuration drawn).
#[cfg(feature = "viz")]
fn record(
    rrd: &std::path::Path,
    loaded: &wirecal::study::scenario::Loaded,
    p: &prediction::ScenarioPrediction,
) -> Result<()> {
    use wirecal::viz::{MapCloud, RecordingOptions, record_error_map};
    let s = &loaded.scenario;
    let specs = match &s.sweep {
        Some(sw) => sw.configs.clone(),
        None => vec![s.rig.clone()],
    };
    let mut clouds = Vec::new();
    let mut first = None;
    for (k, (spec, map)) in specs
        .iter()
        .zip(&p.configs)
        .filter_map(|(spec, c)| c.map.as_ref().map(|m| (spec, m)))
        .enumerate()
    {
        let model = wirecal::study::pipeline::model(loaded, spec)?;
        let x = model.nominal_params();
        let points = map
            .joint_vectors(&model.rig().home)
            .iter()
            .map(|q| wirecal::kinematics::tool_frame(&model, &x, q).p)
            .collect();
        clouds.push(MapCloud {
            name: format!("map-{}", k + 1),
            points,
            values: map.position.iter().map(|v| v * 1e3).collect(),
        });
        first.get_or_insert(model);
    }
    let Some(model) = first else {
        return Err(Error::input("--rrd: the prediction has no map to record"));
    };
    let options = RecordingOptions {
        recording_id: "wirecal-predict".into(),
        ..Default::default()
    };
    record_error_map(rrd, &model, &clouds, "mm", &options)
}

#[cfg(not(feature = "viz"))]
fn record(
    _: &std::path::Path,
    _: &wirecal::study::scenario::Loaded,
    _: &prediction::ScenarioPrediction,
) -> Result<()> {
    Err(Error::input(
        "--rrd: this wirecal was built without the `viz` feature; rebuild with default features",
    ))
}
