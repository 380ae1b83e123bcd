//! Rerun recordings (`.rrd`) of the cable geometry, the robot and the calibration.
//!
//! A [`Recording`] wraps a [`rerun::RecordingStream`] that saves to a file
//! (headless) and, on request, also streams to a spawned viewer. It draws
//! everything from the model's own kinematics ([`kinematics::link_frames`])
//! and a parameter vector, so the same calls serve a bench run (the true
//! parameters, with tensions) and a replay (the nominal parameters and the
//! readings alone, wires coloured by residual).
//!
//! Entity paths (see [`paths`]), all under a right-handed, z-up `world`:
//! - `world/base`, `world/structure`: the robot's fixed base and the rig's frame (static);
//! - `world/{truth,nominal,identified}/link1..6` and `…/gripper`: link and
//!   gripper transforms per time point, with their shapes beneath (static, in
//!   the link frame); `…/gripper/points` the wire ends; `…/nozzles` the ground
//!   points; `…/guides` the nozzle guides' exit cones;
//! - `…/wires`: one line strip per sensor, coloured by tension or residual,
//!   red and labelled with the reason when the pose is infeasible;
//! - `sensors/{tension,reading}/S1…`: per-sensor scalars;
//! - `calibration/…`: the identifier's iterations on the `iteration` timeline;
//! - `residuals/{before,after}/S1…`: per-sensor residuals at each pose, and
//!   `residuals/rms_{before,after}_mm` bar charts;
//! - `events`: a text log of visits and infeasible poses.
//!
//! Timelines: `pose` (sequence: the visit or window index), `sim_time`
//! (duration, s) and `iteration` (sequence, identification only). Rerun's
//! wall-clock `log_time` timeline is switched off and the recording id is
//! fixed, so the same inputs give the same content; rerun still stamps each
//! chunk and row with a time-based id and cuts chunks on a wall-clock tick,
//! so the file's bytes and its chunk boundaries differ from run to run; the
//! rows (entity, time points, values) do not (`tools/check_rrd.sh --compare`).

mod bench;
pub mod colour;
mod columns;
mod map;
mod plan;
mod runs;
mod stream;

pub use map::{MapCloud, record_error_map};
pub use plan::record_grid;
pub use runs::{RESIDUAL_SCALE, identify_all, record_replay, record_simulation};
pub use stream::BenchRecorder;

use crate::error::{Error, ErrorKind, Result};
use crate::identify::{Estimate, Measurements, residuals};
use crate::kinematics;
use crate::model::Model;
use crate::model::assets::Shape;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use colour::Rgba;
use nalgebra::{DVector, Rotation3, UnitQuaternion, Vector3};
use rerun::RecordingStream;
use rerun::components::FillMode;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Entity paths and timeline names, for callers and checks.
pub mod paths {
    /// The 3D scene root (right-handed, z up).
    pub(crate) const WORLD: &str = "world";
    /// The robot's fixed base shapes.
    pub(crate) const BASE: &str = "world/base";
    /// The rig's support structure.
    pub(crate) const STRUCTURE: &str = "world/structure";
    /// Text log of visits and infeasible poses.
    pub(crate) const EVENTS: &str = "events";
    /// Identification series root.
    pub(crate) const CALIBRATION: &str = "calibration";
    /// Per-sensor residual root.
    pub(crate) const RESIDUALS: &str = "residuals";
    /// Per-sensor scalar root.
    pub(crate) const SENSORS: &str = "sensors";
    /// Sequence timeline: index of the visit (bench) or stationary window (replay).
    pub(crate) const POSE: &str = "pose";
    /// Duration timeline: simulation or log time, s.
    pub(crate) const SIM_TIME: &str = "sim_time";
    /// Sequence timeline of the identifier's iterations (0 = the start).
    pub(crate) const ITERATION: &str = "iteration";
}

/// Which parameter vector a drawn robot stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The bench's true robot and rig: drawn solid.
    Truth,
    /// The nominal model the identifier starts from: a translucent ghost.
    Nominal,
    /// The identified model: a translucent ghost of another colour.
    Identified,
}

impl Variant {
    /// The entity name under `world/`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Variant::Truth => "truth",
            Variant::Nominal => "nominal",
            Variant::Identified => "identified",
        }
    }

    /// `world/NAME`.
    pub(crate) fn root(self) -> String {
        format!("{}/{}", paths::WORLD, self.name())
    }

    fn colour(self) -> Rgba {
        match self {
            Variant::Truth => Rgba([225, 150, 60, 255]),
            Variant::Nominal => Rgba([70, 130, 235, 90]),
            Variant::Identified => Rgba([60, 200, 110, 90]),
        }
    }

    fn fill(self) -> FillMode {
        match self {
            Variant::Truth => FillMode::Solid,
            _ => FillMode::TransparentFillMajorWireframe,
        }
    }
}

/// How the wires are coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WireColour {
    /// By tension: blue at `low`, yellow midway, red at `high` (N).
    Tension {
        /// Tension drawn blue, N.
        low: f64,
        /// Tension drawn red, N.
        high: f64,
    },
    /// By signed residual (measured − model): blue at `−scale`, grey at 0, red at `+scale` (m).
    Residual {
        /// Residual drawn fully saturated, m.
        scale: f64,
    },
}

/// One wire to draw: a polyline from the nozzle to the wire end, world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct WireLine {
    /// The points of the wire, nozzle first.
    pub points: Vec<Vector3<f64>>,
    /// The value the colour maps (tension in N, or residual in m).
    pub value: f64,
    /// Why this wire makes its pose infeasible, if it does.
    pub infeasible: Option<String>,
}

/// A nozzle guide: the cone of exit directions it accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Guide {
    /// The nozzle hole, world frame, m.
    pub nozzle: Vector3<f64>,
    /// Unit axis, out of the nozzle into the workspace.
    pub axis: Vector3<f64>,
    /// Largest exit angle from the axis, rad.
    pub limit: f64,
}

/// Settings of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingOptions {
    /// Rerun recording id: fixed, so that the same run gives the same recording.
    pub recording_id: String,
    /// Also stream to a Rerun viewer spawned from `PATH`.
    pub spawn: bool,
    /// The viewer executable to spawn instead of `rerun` from `PATH`.
    pub viewer: Option<PathBuf>,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        RecordingOptions {
            recording_id: "wirecal".to_string(),
            spawn: false,
            viewer: None,
        }
    }
}

/// Length of a drawn guide cone along its axis, m.
const GUIDE_LENGTH: f64 = 0.06;
/// Drawn radius of a wire, m.
const WIRE_RADIUS: f32 = 0.003;
/// Drawn radius of an infeasible wire, m.
const INFEASIBLE_RADIUS: f32 = 0.006;
/// How long closing waits for a spawned viewer to take the data.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(30);

/// An open Rerun recording of one model.
pub struct Recording {
    rec: RecordingStream,
    model: Model,
    path: PathBuf,
    spawned: bool,
    static_logged: Vec<Variant>,
    /// The colour map of tension-coloured wires.
    tension: WireColour,
    /// The bench's true parameters, once [`Recording::log_bench`] has run.
    truth: Option<DVector<f64>>,
    /// Samples not sent yet (see [`columns`]).
    pending: RefCell<columns::SampleColumns>,
}

fn rerun_error(
    path: &Path,
    what: &str,
    e: impl std::error::Error + Send + Sync + 'static,
) -> Error {
    Error::output(what, e).in_file(path)
}

impl Recording {
    /// Opens a recording that saves to `path` (creating its folder), and logs
    /// the scene's fixed parts: the world axes, the robot base and the rig's
    /// structure.
    ///
    /// With `options.spawn`, it also streams to a Rerun viewer started from
    /// `PATH`; that fails, before anything is written, when none is installed.
    pub fn create(path: &Path, model: &Model, options: &RecordingOptions) -> Result<Recording> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let viewer = if options.spawn {
            let spawn = rerun::SpawnOptions {
                executable_path: options.viewer.as_ref().map(|p| p.display().to_string()),
                ..Default::default()
            };
            Some(rerun::spawn(&spawn).map_err(|e| {
                Error::new(
                    ErrorKind::Output,
                    format!(
                        "cannot start a Rerun viewer ({e}). Install one with `pip install rerun-sdk==0.36.3` (it provides the `rerun` command), or record without a viewer and open {} later with `rerun {}`",
                        path.display(),
                        path.display()
                    ),
                )
                .with_place("spawn")
                .with_underlying(e)
            })?)
        } else {
            None
        };
        let rec = rerun::RecordingStreamBuilder::new("wirecal")
            .recording_id(options.recording_id.clone())
            // Ignore the RERUN env var: a requested file is always written.
            .enabled(true)
            .save(path)
            .map_err(|e| rerun_error(path, "cannot open the Rerun recording", e))?;
        // Wall-clock stamps would make every recording differ.
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        if let Some(info) = &viewer {
            let file = rerun::sink::FileSink::new(path)
                .map_err(|e| rerun_error(path, "cannot open the Rerun recording", e))?;
            let uri = format!("rerun+http://127.0.0.1:{}/proxy", info.port)
                .parse()
                .map_err(|e| rerun_error(path, "bad viewer address", e))?;
            rec.set_sinks((file, rerun::sink::GrpcSink::new(uri)));
        }
        let r = Recording {
            rec,
            model: model.clone(),
            path: path.to_path_buf(),
            spawned: viewer.is_some(),
            static_logged: Vec::new(),
            tension: tension_span(model),
            truth: None,
            pending: RefCell::default(),
        };
        r.log_static(paths::WORLD, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        r.log_shapes(
            paths::BASE,
            &model.robot.base_shapes,
            Rgba([120, 120, 125, 255]),
            FillMode::Solid,
        )?;
        r.log_shapes(
            paths::STRUCTURE,
            &model.rig.structure,
            Rgba([150, 150, 160, 255]),
            FillMode::Solid,
        )?;
        Ok(r)
    }

    fn err(&self, e: impl std::error::Error + Send + Sync + 'static) -> Error {
        rerun_error(&self.path, "Rerun logging failed", e)
    }

    // Buffered samples go first, so row ids keep the order of the calls.
    fn log(&self, entity: &str, what: &impl rerun::AsComponents) -> Result<()> {
        self.send_samples()?;
        self.rec.log(entity, what).map_err(|e| self.err(e))
    }

    fn log_static(&self, entity: &str, what: &impl rerun::AsComponents) -> Result<()> {
        self.send_samples()?;
        self.rec.log_static(entity, what).map_err(|e| self.err(e))
    }

    /// Sets the time point of what follows: pose index and simulation time (s).
    pub fn set_time(&self, pose: usize, sim_time: f64) {
        self.rec
            .set_time_sequence(paths::POSE, i64::try_from(pose).unwrap_or(i64::MAX));
        self.rec.set_duration_secs(paths::SIM_TIME, sim_time);
    }

    /// Logs the static parts of a robot drawn with parameters `x`: link and
    /// gripper shapes (in their frames), wire ends (gripper frame), nozzles
    /// (world) and their guides. Called once per variant; the robot is placed
    /// by [`Recording::log_robot`].
    pub(crate) fn log_model(
        &mut self,
        variant: Variant,
        x: &DVector<f64>,
        guides: &[Guide],
    ) -> Result<()> {
        self.check_params(x)?;
        let root = variant.root();
        for (j, joint) in self.model.robot.joints.iter().enumerate() {
            self.log_shapes(
                &format!("{root}/link{}", j + 1),
                &joint.link.shapes,
                variant.colour(),
                variant.fill(),
            )?;
        }
        let m = &self.model;
        let ends: Vec<[f32; 3]> = (0..m.rig.gripper.len())
            .map(|k| f32x3(&kinematics::gripper_point(m, x, k)))
            .collect();
        let names: Vec<String> = m.rig.gripper.iter().map(|p| p.name.clone()).collect();
        self.log_static(
            &format!("{root}/gripper/points"),
            &rerun::Points3D::new(ends)
                .with_radii([0.008])
                .with_colors([variant.colour().opaque()])
                .with_labels(names),
        )?;
        self.log_static(
            &format!("{root}/gripper/axes"),
            &rerun::TransformAxes3D::new(0.08),
        )?;
        let nozzles: Vec<[f32; 3]> = (0..m.rig.ground.len())
            .map(|i| f32x3(&kinematics::ground_point(m, x, i)))
            .collect();
        let names: Vec<String> = m.rig.ground.iter().map(|p| p.name.clone()).collect();
        self.log_static(
            &format!("{root}/nozzles"),
            &rerun::Points3D::new(nozzles)
                .with_radii([0.012])
                .with_colors([variant.colour().opaque()])
                .with_labels(names),
        )?;
        if !guides.is_empty() {
            let strips: Vec<Vec<[f32; 3]>> = guides.iter().flat_map(guide_strips).collect();
            self.log_static(
                &format!("{root}/guides"),
                &rerun::LineStrips3D::new(strips)
                    .with_radii([0.001])
                    .with_colors([Rgba([200, 200, 200, 255])]),
            )?;
        }
        if !self.static_logged.contains(&variant) {
            self.static_logged.push(variant);
        }
        Ok(())
    }

    /// Places the robot of `variant` at joint angles `q` with parameters `x`,
    /// at the current time point: a transform for every link (from
    /// [`kinematics::link_frames`]) and for the gripper.
    pub fn log_robot(&self, variant: Variant, x: &DVector<f64>, q: &Pose) -> Result<()> {
        self.place_robot(variant, x, q, None)
    }

    /// As [`Recording::log_robot`] but with the gripper frame given, as the
    /// bench measures it; the links come from the kinematics.
    pub(crate) fn log_robot_with_tool(
        &self,
        variant: Variant,
        x: &DVector<f64>,
        q: &Pose,
        tool: &Frame,
    ) -> Result<()> {
        self.place_robot(variant, x, q, Some(tool))
    }

    fn place_robot(
        &self,
        variant: Variant,
        x: &DVector<f64>,
        q: &Pose,
        tool: Option<&Frame>,
    ) -> Result<()> {
        let root = variant.root();
        for (j, (t, r)) in self.robot_placement(x, q, tool)?.into_iter().enumerate() {
            let what = rerun::Transform3D::from_translation_rotation(t, r);
            if j < self.model.n_joints() {
                self.log(&format!("{root}/link{}", j + 1), &what)?;
            } else {
                self.log(&format!("{root}/gripper"), &what)?;
            }
        }
        Ok(())
    }

    /// The translation and rotation of every link, then of the gripper (its
    /// frame `tool` when given, else from the kinematics).
    fn robot_placement(
        &self,
        x: &DVector<f64>,
        q: &Pose,
        tool: Option<&Frame>,
    ) -> Result<Vec<Rigid>> {
        self.check_params(x)?;
        let mut frames = kinematics::link_frames(&self.model, x, q);
        if let (Some(tool), Some(last)) = (tool, frames.last_mut()) {
            *last = *tool;
        }
        Ok(frames.iter().map(rigid).collect())
    }

    /// A ghost: logs the static parts of `variant` on first use, then places
    /// it at `q` at the current time point.
    pub(crate) fn log_ghost(&mut self, variant: Variant, x: &DVector<f64>, q: &Pose) -> Result<()> {
        if !self.static_logged.contains(&variant) {
            self.log_model(variant, x, &[])?;
        }
        self.log_robot(variant, x, q)
    }

    /// The straight wires of the model with parameters `x` at `q`: nozzle to
    /// wire end, each with the value `values[i]`.
    pub fn model_wires(&self, x: &DVector<f64>, q: &Pose, values: &[f64]) -> Vec<WireLine> {
        let m = &self.model;
        let tool = kinematics::tool_frame(m, x, q);
        m.rig
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| WireLine {
                points: vec![
                    kinematics::ground_point(m, x, s.ground),
                    tool.point(&kinematics::wire_end(m, x, i)),
                ],
                value: values.get(i).copied().unwrap_or(f64::NAN),
                infeasible: None,
            })
            .collect()
    }

    /// Logs the wires of `variant` at the current time point: one strip per
    /// sensor, coloured by `colour`, labelled with the sensor, its value and,
    /// when infeasible, the reason (drawn red and thicker).
    pub fn log_wires(
        &self,
        variant: Variant,
        wires: &[WireLine],
        colour: WireColour,
    ) -> Result<()> {
        let w = self.wire_rows(wires, colour)?;
        self.log(
            &format!("{}/wires", variant.root()),
            &rerun::LineStrips3D::new(w.strips)
                .with_colors(w.colours)
                .with_radii(w.radii)
                .with_labels(w.labels),
        )
    }

    /// What [`Recording::log_wires`] draws of `wires`, appended to `out`:
    /// one strip, colour, radius and label per sensor.
    fn wire_rows_into(
        &self,
        wires: &[WireLine],
        colour: WireColour,
        out: &mut WireRows,
    ) -> Result<()> {
        let sensors = &self.model.rig.sensors;
        if wires.len() != sensors.len() {
            return Err(Error::input(format!(
                "expected {} wires (one per sensor of rig `{}`), found {}",
                sensors.len(),
                self.model.rig.name,
                wires.len()
            )));
        }
        for (w, s) in wires.iter().zip(sensors) {
            out.strips
                .push(w.points.iter().map(f32x3).collect::<Vec<_>>());
            let value = match colour {
                WireColour::Tension { .. } => format!("{:.2} N", w.value),
                WireColour::Residual { .. } => format!("{:+.3} mm", w.value * 1e3),
            };
            match &w.infeasible {
                Some(why) => {
                    out.colours.push(colour::INFEASIBLE);
                    out.radii.push(INFEASIBLE_RADIUS);
                    out.labels.push(format!("{} ✗ {why}", s.name));
                }
                None => {
                    out.colours.push(colour::wire(colour, w.value));
                    out.radii.push(WIRE_RADIUS);
                    out.labels.push(format!("{} {value}", s.name));
                }
            }
        }
        Ok(())
    }

    fn wire_rows(&self, wires: &[WireLine], colour: WireColour) -> Result<WireRows> {
        let mut out = WireRows::default();
        self.wire_rows_into(wires, colour, &mut out)?;
        Ok(out)
    }

    /// Logs one scalar per sensor under `sensors/KIND/S…` at the current time point.
    pub(crate) fn log_sensor_scalars(&self, kind: &str, values: &[f64]) -> Result<()> {
        for (s, v) in self.model.rig.sensors.iter().zip(values) {
            self.log(
                &format!("{}/{kind}/{}", paths::SENSORS, s.name),
                &rerun::Scalars::single(*v),
            )?;
        }
        Ok(())
    }

    /// Adds a line to the `events` text log at the current time point.
    pub(crate) fn log_event(&self, text: &str, warning: bool) -> Result<()> {
        let level = if warning {
            rerun::TextLogLevel::WARN
        } else {
            rerun::TextLogLevel::INFO
        };
        self.log(
            paths::EVENTS,
            &rerun::TextLog::new(text.to_string()).with_level(level),
        )
    }

    /// A replay pose, from what a rig gives (no truth), at the current time
    /// point: the model with parameters `x` (the nominal one in a replay)
    /// placed at the encoder angles `q`, its wires coloured by the residual
    /// `readings − model` (saturated at `scale`, m), and the readings as scalars.
    pub fn log_measurement(
        &mut self,
        variant: Variant,
        x: &DVector<f64>,
        q: &Pose,
        readings: &[f64],
        scale: f64,
    ) -> Result<()> {
        self.check_readings(readings)?;
        self.log_ghost(variant, x, q)?;
        let predicted = kinematics::readings(&self.model, x, q);
        let e: Vec<f64> = readings
            .iter()
            .zip(&predicted)
            .map(|(r, p)| r - p)
            .collect();
        let wires = self.model_wires(x, q, &e);
        self.log_wires(variant, &wires, WireColour::Residual { scale })?;
        self.log_sensor_scalars("reading", readings)
    }

    /// Logs an identification:
    /// - its iterations as scalar series on the `iteration` timeline
    ///   (`calibration/cost`, `calibration/log10_cost`, `calibration/e_t_mm`,
    ///   `calibration/step_norm`), with the solver's report as a text document;
    /// - at every pose of `data` (time points from `stamps`: pose index and
    ///   time, one per pose), the nominal and the identified robots as ghosts
    ///   with their wires coloured by residual, and the per-sensor residuals
    ///   before (nominal) and after (identified) under `residuals/`;
    /// - per-sensor RMS residuals before and after as bar charts.
    pub fn log_identification(
        &mut self,
        estimate: &Estimate,
        data: &Measurements,
        stamps: &[(usize, f64)],
        scale: f64,
    ) -> Result<()> {
        data.validate(&self.model)?;
        if stamps.len() != data.poses.len() {
            return Err(Error::input(format!(
                "expected one time stamp per pose ({}), found {}",
                data.poses.len(),
                stamps.len()
            )));
        }
        // A run that estimated sensor gains or joint compliances has them
        // after the model's parameters: its residuals need them, its ghosts
        // and wires do not.
        let fitted = self.model.clone().with_extensions(&estimate.layout);
        if estimate.params.len() != fitted.n_params() {
            return Err(Error::input(format!(
                "expected {} parameters for rig `{}`, found {}",
                fitted.n_params(),
                self.model.rig.name,
                estimate.params.len()
            )));
        }
        self.log_iterations(estimate)?;
        let nominal = self.model.nominal_params();
        let before = residuals(&self.model, &nominal, data);
        let after = residuals(&fitted, &estimate.params, data);
        let n = self.model.n_sensors();
        let names: Vec<String> = self
            .model
            .rig
            .sensors
            .iter()
            .map(|s| s.name.clone())
            .collect();
        for when in ["before", "after"] {
            for name in &names {
                self.log_static(
                    &format!("{}/{when}/{name}", paths::RESIDUALS),
                    &rerun::SeriesLines::new().with_names([format!("{name} {when} [mm]")]),
                )?;
            }
        }
        // The gains and compliances come last: the robot and the wires are
        // drawn from the rest.
        let geometry = estimate.params.rows(0, self.model.n_params()).into_owned();
        for (k, q) in data.poses.iter().enumerate() {
            let (pose, t) = stamps[k];
            self.set_time(pose, t);
            for (variant, x, e, when) in [
                (Variant::Nominal, &nominal, &before, "before"),
                (Variant::Identified, &geometry, &after, "after"),
            ] {
                let e = &e.as_slice()[k * n..(k + 1) * n];
                self.log_ghost(variant, x, q)?;
                let wires = self.model_wires(x, q, e);
                self.log_wires(variant, &wires, WireColour::Residual { scale })?;
                for (name, v) in names.iter().zip(e) {
                    self.log(
                        &format!("{}/{when}/{name}", paths::RESIDUALS),
                        &rerun::Scalars::single(v * 1e3),
                    )?;
                }
            }
        }
        for (when, e) in [("before", &before), ("after", &after)] {
            let rms: Vec<f64> = (0..n)
                .map(|i| {
                    let m = data.poses.len().max(1) as f64;
                    let ss: f64 = (0..data.poses.len()).map(|k| e[k * n + i].powi(2)).sum();
                    (ss / m).sqrt() * 1e3
                })
                .collect();
            self.log_static(
                &format!("{}/rms_{when}_mm", paths::RESIDUALS),
                &rerun::BarChart::new(rms),
            )?;
        }
        Ok(())
    }

    /// The identifier's iterations as scalar series (iteration 0 is the start).
    fn log_iterations(&self, estimate: &Estimate) -> Result<()> {
        let s = &estimate.summary;
        let c = paths::CALIBRATION;
        for (name, label) in [
            ("cost", "cost ½‖e‖² [m²]"),
            ("log10_cost", "log10 cost"),
            ("e_t_mm", "E_T (RMS residual) [mm]"),
            ("step_norm", "step norm (scaled) [m]"),
        ] {
            self.log_static(
                &format!("{c}/{name}"),
                &rerun::SeriesLines::new().with_names([label]),
            )?;
        }
        self.log_static(
            &format!("{c}/report"),
            &rerun::TextDocument::new(s.report()),
        )?;
        // The series live on `iteration` alone, not at the last pose logged.
        self.rec.reset_time();
        let mut points = vec![(s.initial_cost, s.initial_rms, None)];
        points.extend(
            s.iterations
                .iter()
                .map(|i| (i.cost, i.rms, Some(i.step_norm))),
        );
        for (k, (cost, rms, step)) in points.into_iter().enumerate() {
            self.rec
                .set_time_sequence(paths::ITERATION, i64::try_from(k).unwrap_or(i64::MAX));
            self.log(&format!("{c}/cost"), &rerun::Scalars::single(cost))?;
            // The cost falls by many decades; its logarithm shows the convergence.
            self.log(
                &format!("{c}/log10_cost"),
                &rerun::Scalars::single(cost.max(f64::MIN_POSITIVE).log10()),
            )?;
            self.log(&format!("{c}/e_t_mm"), &rerun::Scalars::single(rms * 1e3))?;
            if let Some(step) = step {
                self.log(&format!("{c}/step_norm"), &rerun::Scalars::single(step))?;
            }
        }
        self.rec.disable_timeline(paths::ITERATION);
        Ok(())
    }

    /// Writes everything out and closes the file (and the viewer stream).
    pub fn finish(self) -> Result<()> {
        self.send_samples()?;
        let flushed = if self.spawned {
            self.rec.flush_with_timeout(FLUSH_TIMEOUT)
        } else {
            self.rec.flush_blocking()
        };
        flushed.map_err(|e| rerun_error(&self.path, "cannot write the Rerun recording", e))?;
        self.rec.disconnect();
        Ok(())
    }

    fn check_params(&self, x: &DVector<f64>) -> Result<()> {
        if x.len() != self.model.n_params() {
            return Err(Error::input(format!(
                "expected {} parameters for rig `{}`, found {}",
                self.model.n_params(),
                self.model.rig.name,
                x.len()
            )));
        }
        Ok(())
    }

    fn check_readings(&self, r: &[f64]) -> Result<()> {
        if r.len() != self.model.n_sensors() {
            return Err(Error::input(format!(
                "expected {} readings (one per sensor of rig `{}`), found {}",
                self.model.n_sensors(),
                self.model.rig.name,
                r.len()
            )));
        }
        Ok(())
    }

    /// Logs shapes, static in `entity`'s frame, grouped by kind under
    /// `entity/{capsules,spheres,boxes,cylinders}`, each convex hull its own `entity/hulls/N` mesh.
    fn log_shapes(
        &self,
        entity: &str,
        shapes: &[Shape],
        colour: Rgba,
        fill: FillMode,
    ) -> Result<()> {
        let (mut cap_len, mut cap_rad, mut cap_at, mut cap_rot) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut sph_at, mut sph_rad) = (Vec::new(), Vec::new());
        let (mut box_at, mut box_half) = (Vec::new(), Vec::new());
        let (mut cyl_len, mut cyl_rad, mut cyl_at, mut cyl_rot) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut hulls = Vec::new();
        for s in shapes {
            match s {
                Shape::Capsule { a, b, radius } => {
                    let (a, b) = (Vector3::from(*a), Vector3::from(*b));
                    let d = b - a;
                    cap_len.push(d.norm() as f32);
                    cap_rad.push(*radius as f32);
                    cap_at.push(f32x3(&a));
                    cap_rot.push(quaternion(&z_to(&d)));
                }
                Shape::Sphere { center, radius } => {
                    sph_at.push(center.map(|v| v as f32));
                    sph_rad.push(*radius as f32);
                }
                Shape::Cuboid {
                    center,
                    half_extents,
                } => {
                    box_at.push(center.map(|v| v as f32));
                    box_half.push(half_extents.map(|v| v as f32));
                }
                Shape::Cylinder { a, b, radius } => {
                    // Rerun's cylinders are centred on their origin, along z.
                    let (a, b) = (Vector3::from(*a), Vector3::from(*b));
                    let d = b - a;
                    cyl_len.push(d.norm() as f32);
                    cyl_rad.push(*radius as f32);
                    cyl_at.push(f32x3(&((a + b) / 2.0)));
                    cyl_rot.push(quaternion(&z_to(&d)));
                }
                Shape::Convex { points } => hulls.push(points),
            }
        }
        if !cyl_len.is_empty() {
            self.log_static(
                &format!("{entity}/cylinders"),
                &rerun::Cylinders3D::from_lengths_and_radii(cyl_len, cyl_rad)
                    .with_centers(cyl_at)
                    .with_quaternions(cyl_rot)
                    .with_colors([colour])
                    .with_fill_mode(fill),
            )?;
        }
        for (n, points) in hulls.into_iter().enumerate() {
            let pts: Vec<parry3d_f64::math::Vector> = points
                .iter()
                .map(|p| parry3d_f64::math::Vector::from_array(*p))
                .collect();
            // A degenerate set (flat, coincident) has no hull to draw; `convex_hull` unwraps on it.
            let Ok((vertices, faces)) = parry3d_f64::transformation::try_convex_hull(&pts) else {
                continue;
            };
            self.log_static(
                &format!("{entity}/hulls/{n}"),
                &rerun::Mesh3D::new(vertices.iter().map(|v| v.to_array().map(|x| x as f32)))
                    .with_triangle_indices(faces)
                    .with_albedo_factor(rerun::Rgba32::from(colour.0)),
            )?;
        }
        if !cap_len.is_empty() {
            self.log_static(
                &format!("{entity}/capsules"),
                &rerun::Capsules3D::from_lengths_and_radii(cap_len, cap_rad)
                    .with_translations(cap_at)
                    .with_quaternions(cap_rot)
                    .with_colors([colour])
                    .with_fill_mode(fill),
            )?;
        }
        if !sph_at.is_empty() {
            self.log_static(
                &format!("{entity}/spheres"),
                &rerun::Ellipsoids3D::from_centers_and_radii(sph_at, sph_rad)
                    .with_colors([colour])
                    .with_fill_mode(fill),
            )?;
        }
        if !box_at.is_empty() {
            self.log_static(
                &format!("{entity}/boxes"),
                &rerun::Boxes3D::from_centers_and_half_sizes(box_at, box_half)
                    .with_colors([colour])
                    .with_fill_mode(fill),
            )?;
        }
        Ok(())
    }
}

/// Tension from a fully retracted wire to the longest sensor's full scale.
fn tension_span(model: &Model) -> WireColour {
    let hw = &model.rig.hardware;
    let reach = model
        .rig
        .sensors
        .iter()
        .map(|s| s.range.1)
        .fold(0.0, f64::max);
    WireColour::Tension {
        low: hw.tension_at_zero,
        high: hw.tension_at_zero + hw.spring_rate * reach,
    }
}

fn f32x3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quaternion(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

/// The rotation taking +z onto `d` (identity for a zero vector).
fn z_to(d: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = Vector3::z();
    UnitQuaternion::rotation_between(&z, d).unwrap_or_else(|| {
        if d.dot(&z) < 0.0 {
            // Antiparallel: any half turn about an axis normal to z.
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        } else {
            UnitQuaternion::identity()
        }
    })
}

/// A frame as Rerun draws it: translation and rotation.
type Rigid = ([f32; 3], rerun::Quaternion);

fn rigid(f: &Frame) -> Rigid {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f.r));
    (f32x3(&f.p), quaternion(&q))
}

/// Wires as drawn: per sensor a strip, its colour, radius and label.
#[derive(Debug, Default)]
struct WireRows {
    strips: Vec<Vec<[f32; 3]>>,
    colours: Vec<Rgba>,
    radii: Vec<f32>,
    labels: Vec<String>,
}

/// A guide's exit cone: its rim and four generators from the nozzle.
fn guide_strips(g: &Guide) -> Vec<Vec<[f32; 3]>> {
    let axis = g.axis.normalize();
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    let r = GUIDE_LENGTH * g.limit.tan();
    let centre = g.nozzle + axis * GUIDE_LENGTH;
    let rim_at = |a: f64| centre + (u * a.cos() + v * a.sin()) * r;
    let rim: Vec<[f32; 3]> = (0..=32)
        .map(|k| f32x3(&rim_at(std::f64::consts::TAU * f64::from(k) / 32.0)))
        .collect();
    let mut strips = vec![rim];
    for k in 0..4 {
        let a = std::f64::consts::FRAC_PI_2 * f64::from(k);
        strips.push(vec![f32x3(&g.nozzle), f32x3(&rim_at(a))]);
    }
    strips
}
