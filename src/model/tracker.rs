//! A laser-tracker rig: the instrument's pose in the world, the reflectors
//! (SMRs) fixed on the gripper, and the instrument's noise figures.
//!
//! A tracker rig is a [`Rig`] with no wires: its reflectors are the rig's
//! gripper points (`R1`, …, gripper frame) and [`Rig::tracker`] holds the
//! rest. Its readings are the reflectors' positions in the tracker's own
//! frame, three per reflector (x y z, m), reflector after reflector.

use crate::error::{Error, Result};
use crate::model::assets::{self, Shape, Source};
use crate::model::frame::Frame;
use crate::model::rig::{Layout, Point, RawWorkspace, Rig, SensorHardware};
use nalgebra::Vector3;
use serde::Deserialize;

/// The laser tracker of a tracker rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    /// The nominal pose of the tracker's frame in the world (robot base) frame:
    /// readings `y = pose⁻¹·p` for a reflector at world point `p`.
    pub pose: Frame,
    /// Each reflector's facing direction (the axis of its acceptance cone),
    /// unit, gripper frame, in the order of the rig's gripper points.
    pub normals: Vec<Vector3<f64>>,
    /// The instrument's noise and sighting figures.
    pub hardware: TrackerHardware,
}

/// A laser tracker's figures, one standard deviation each (SI units).
///
/// Defaults: Leica Absolute Tracker AT500 user manual, §2.8 (ISO 10360-10:2021
/// MPE figures, "typical results are half of the MPE values"): ADM
/// ±10 µm + 0.3 µm/m and transverse ±15 µm + 6 µm/m MPE, so σ = 5 µm + 0.15 µm/m
/// along the beam and 7.5 µm + 3 µrad·range across it, per encoder axis; the
/// Leica 1.5" Red Ring Reflector's ±30° acceptance angle.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerHardware {
    /// Distance (ADM) σ, constant part, m.
    pub distance_sigma: f64,
    /// Distance σ growing with the range, m per m.
    pub distance_sigma_per_m: f64,
    /// Each angle encoder's σ, rad (times the range: a transverse error).
    pub angle_sigma: f64,
    /// Transverse σ, constant part, m (per encoder axis).
    pub transverse_sigma: f64,
    /// Half-angle of each reflector's acceptance cone, degrees.
    pub acceptance_deg: f64,
    /// Usable range `[min, max]` from the tracker to a reflector, m.
    pub range: [f64; 2],
}

impl Default for TrackerHardware {
    fn default() -> Self {
        TrackerHardware {
            distance_sigma: 5e-6,
            distance_sigma_per_m: 0.15e-6,
            angle_sigma: 3e-6,
            transverse_sigma: 7.5e-6,
            acceptance_deg: 30.0,
            range: [0.8, 20.0],
        }
    }
}

impl TrackerHardware {
    /// σ along the beam at range `d`, m.
    pub(crate) fn sigma_along(&self, d: f64) -> f64 {
        self.distance_sigma + self.distance_sigma_per_m * d
    }

    /// σ across the beam (each of the two encoder directions) at range `d`, m.
    pub(crate) fn sigma_across(&self, d: f64) -> f64 {
        self.transverse_sigma + self.angle_sigma * d
    }

    /// A reading `y` (tracker frame, m) with the instrument's error for the
    /// unit normal draws `z`: `z[0]·σ_along` along the beam, `z[1]·σ_across`
    /// along the azimuth direction and `z[2]·σ_across` along the elevation
    /// direction (the tracker's z is its vertical axis). The encoder errors
    /// are taken to first order (range × angle), exact to ~1e-12 m at µrad.
    pub fn perturb(&self, y: &Vector3<f64>, z: [f64; 3]) -> Vector3<f64> {
        let d = y.norm();
        if d == 0.0 {
            return *y;
        }
        let u = y / d;
        // Straight up or down the azimuth direction is undefined: any perpendicular does.
        let az = Vector3::z()
            .cross(&u)
            .try_normalize(1e-12)
            .unwrap_or_else(|| u.cross(&Vector3::x()).normalize());
        let el = u.cross(&az);
        let (a, c) = (self.sigma_along(d), self.sigma_across(d));
        y + u * (a * z[0]) + az * (c * z[1]) + el * (c * z[2])
    }

    fn validate(&self, path: &std::path::Path) -> Result<()> {
        let figures = [
            ("distance_sigma", self.distance_sigma),
            ("distance_sigma_per_m", self.distance_sigma_per_m),
            ("angle_sigma", self.angle_sigma),
            ("transverse_sigma", self.transverse_sigma),
        ];
        for (name, v) in figures {
            let place = format!("tracker.hardware.{name}");
            assets::finite(path, &place, &[v])?;
            if v < 0.0 {
                return Err(Error::at(
                    path,
                    place,
                    format!("expected a non-negative σ, found {v}"),
                ));
            }
        }
        let a = self.acceptance_deg;
        if !(a > 0.0 && a < 90.0) {
            return Err(Error::at(
                path,
                "tracker.hardware.acceptance_deg",
                format!("expected a half-angle in (0, 90) degrees, found {a}"),
            ));
        }
        let [lo, hi] = self.range;
        assets::interval(path, "tracker.hardware.range", lo, hi)?;
        if lo < 0.0 {
            return Err(Error::at(
                path,
                "tracker.hardware.range",
                format!("expected a non-negative range, found {lo}"),
            ));
        }
        Ok(())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrackerRig {
    name: String,
    #[serde(default)]
    description: String,
    home_deg: Vec<f64>,
    #[serde(default)]
    prismatic_joints: Vec<usize>,
    workspace: RawWorkspace,
    tracker: RawTracker,
    reflector: Vec<RawReflector>,
    #[serde(default)]
    structure: Vec<Shape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTracker {
    #[serde(default)]
    xyz: Option<[f64; 3]>,
    #[serde(default)]
    rpy_deg: Option<[f64; 3]>,
    /// The robot base frame's pose in the tracker's frame as a 3 × 4 matrix
    /// `[R | t]` (t in mm), the layout laser-tracker software exports:
    /// `y = R·p + t` for a world point `p`.
    #[serde(default)]
    world_in_tracker_mm: Option<[[f64; 4]; 3]>,
    #[serde(default)]
    hardware: TrackerHardware,
}

impl RawTracker {
    /// The tracker frame's pose in the world, from either spelling.
    fn pose(&self, path: &std::path::Path) -> Result<Frame> {
        match (self.xyz, self.rpy_deg, &self.world_in_tracker_mm) {
            (Some(xyz), Some(rpy), None) => {
                assets::finite(path, "tracker.xyz", &xyz)?;
                assets::finite(path, "tracker.rpy_deg", &rpy)?;
                Ok(Frame::from_xyz_rpy(xyz, rpy.map(f64::to_radians)))
            }
            (None, None, Some(m)) => {
                let place = "tracker.world_in_tracker_mm";
                assets::finite(path, place, m.as_flattened())?;
                let r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
                // A matrix printed to a few digits is a rotation to those
                // digits: the nearest rotation (polar decomposition) is kept.
                let svd = crate::linalg::svd(r, true, true);
                let Some((Some(u), Some(vt))) = svd.map(|s| (s.u, s.v_t)) else {
                    return Err(Error::at(
                        path,
                        place,
                        "expected a rotation in the first three columns",
                    ));
                };
                let rot = u * vt;
                if (rot - r).abs().max() > 1e-3 || rot.determinant() < 0.0 {
                    return Err(Error::at(
                        path,
                        place,
                        "expected a rotation in the first three columns (orthonormal to 1e-3, determinant +1)",
                    ));
                }
                let t = Vector3::new(m[0][3], m[1][3], m[2][3]) * 1e-3;
                // y = R·p + t: the tracker frame in the world is its inverse.
                Ok(Frame { r: rot, p: t }.inverse())
            }
            _ => Err(Error::at(
                path,
                "tracker",
                "expected the tracker's pose as xyz and rpy_deg, or as world_in_tracker_mm (one of the two)",
            )),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReflector {
    name: String,
    xyz: [f64; 3],
    #[serde(default = "default_normal")]
    normal: [f64; 3],
}

fn default_normal() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// Whether an asset's text describes a tracker rig (it has a `[tracker]` table).
pub(crate) fn is_tracker_asset(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| t.contains_key("tracker"))
}

/// Parses and validates a tracker rig asset.
pub(crate) fn parse(src: &Source) -> Result<Rig> {
    let raw: RawTrackerRig = assets::parse_toml(&src.path, &src.text)?;
    let path = &src.path;
    let (home, workspace, prismatic_joints) =
        raw.workspace
            .radians(path, &raw.home_deg, &raw.prismatic_joints)?;
    let pose = raw.tracker.pose(path)?;
    raw.tracker.hardware.validate(path)?;
    if raw.reflector.is_empty() {
        return Err(Error::at(
            path,
            "reflector",
            "expected at least one [[reflector]]",
        ));
    }
    let mut gripper: Vec<Point> = Vec::with_capacity(raw.reflector.len());
    let mut normals = Vec::with_capacity(raw.reflector.len());
    for (i, r) in raw.reflector.iter().enumerate() {
        assets::finite(path, &format!("reflector[{i}].xyz"), &r.xyz)?;
        assets::finite(path, &format!("reflector[{i}].normal"), &r.normal)?;
        if gripper.iter().any(|p| p.name == r.name) {
            return Err(Error::at(
                path,
                format!("reflector[{i}].name"),
                format!("expected unique reflector names, found `{}` twice", r.name),
            ));
        }
        let n = Vector3::from(r.normal);
        if n.norm() < 1e-9 {
            return Err(Error::at(
                path,
                format!("reflector[{i}].normal"),
                "expected a non-zero facing direction, found [0, 0, 0]",
            ));
        }
        gripper.push(Point {
            name: r.name.clone(),
            xyz: Vector3::from(r.xyz),
        });
        normals.push(n.normalize());
    }
    for (s, shape) in raw.structure.iter().enumerate() {
        shape.validate(path, &format!("structure[{s}]"))?;
    }
    Ok(Rig {
        name: raw.name,
        description: raw.description,
        layout: Layout::Tracker,
        home,
        prismatic_joints,
        workspace,
        ground: Vec::new(),
        gripper,
        sensors: Vec::new(),
        structure: raw.structure,
        hardware: SensorHardware::default(),
        tracker: Some(Tracker {
            pose,
            normals,
            hardware: raw.tracker.hardware,
        }),
    })
}
