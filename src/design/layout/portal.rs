//! The portal layout (paper §III.C, Figure 8): each sensor has its own nozzle
//! on a portal in front of the robot and its own wire end on a cross on the
//! gripper.
//!
//! Nozzles follow the shipped portal's pattern, scaled to the portal: three
//! under the crossbeam (at 0 and ±4/7 of the half width), two on the posts'
//! inner side (±6/7 of the half width at 0.55 of the height) and one low
//! (+6/7, 0.2 of the height). Taking the first N gives the paper's 1..6-sensor
//! studies. Each wire end sits on the side of the cross that faces its nozzle
//! at home, so the wires fan out without crossing there.

use super::{DEFAULT_WORKSPACE_DEG, numbered};
use crate::error::{Error, Result};
use crate::model::assets::Shape;
use crate::model::poses::Pose;
use crate::model::rig::{Layout, Point, Rig, Sensor, SensorHardware};
use crate::model::rig_toml as asset;
use crate::model::robot::{JOINTS, Robot};
use nalgebra::Vector3;

/// Nozzle pattern: (y as a fraction of the half width, z as a fraction of the height or,
/// when `None`, just under the crossbeam).
const PATTERN: [(f64, Option<f64>); 6] = [
    (4.0 / 7.0, None),
    (-4.0 / 7.0, None),
    (6.0 / 7.0, Some(0.55)),
    (-6.0 / 7.0, Some(0.55)),
    (0.0, None),
    (6.0 / 7.0, Some(0.2)),
];

/// What to generate.
#[derive(Debug, Clone)]
pub struct PortalSpec {
    /// Asset name.
    pub name: String,
    /// The nozzle plane: `x = distance` in the robot base frame, m.
    pub distance: f64,
    /// Distance between the posts' centre lines, m.
    pub width: f64,
    /// Height of the portal's top, m.
    pub height: f64,
    /// Number of sensors, 1..=6.
    pub sensors: usize,
    /// Radius of the gripper cross: each wire end's distance from the gripper axis, m.
    pub cross: f64,
    /// Half size of the portal's square profile, m.
    pub profile: f64,
    /// The home pose (encoders zeroed; the cross is oriented here), one
    /// value per joint of the robot: degrees (metres for a prismatic joint).
    pub home_deg: Vec<f64>,
    /// Usable wire extension of the sensors, m.
    pub range: (f64, f64),
}

impl Default for PortalSpec {
    fn default() -> Self {
        PortalSpec {
            name: "portal-gen".into(),
            distance: 1.20,
            width: 2.10,
            height: 2.0,
            sensors: 6,
            cross: 0.10,
            profile: 0.04,
            home_deg: vec![0.0; 6],
            range: (0.05, 2.0),
        }
    }
}

fn check(spec: &PortalSpec) -> Result<()> {
    let bad = |field: &str, v: f64| {
        Err(Error::input(format!(
            "portal layout: {field}: expected a positive length in metres, found {v}"
        )))
    };
    if !spec.distance.is_finite() {
        return Err(Error::input(format!(
            "portal layout: distance: expected a finite x coordinate in metres, found {}",
            spec.distance
        )));
    }
    for (field, v) in [
        ("width", spec.width),
        ("height", spec.height),
        ("cross", spec.cross),
        ("profile", spec.profile),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad(field, v);
        }
    }
    if !(1..=6).contains(&spec.sensors) {
        return Err(Error::input(format!(
            "portal layout: sensors: expected 1..=6, found {}",
            spec.sensors
        )));
    }
    if spec.height <= 5.0 * spec.profile || spec.width <= 4.0 * spec.profile {
        return Err(Error::input(format!(
            "portal layout: a {} × {} m portal is too small for a {} m profile",
            spec.width, spec.height, spec.profile
        )));
    }
    let (lo, hi) = spec.range;
    if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
        return Err(Error::input(format!(
            "portal layout: range: expected 0 ≤ min < max in metres, found [{lo}, {hi}]"
        )));
    }
    if let Some(v) = spec.home_deg.iter().find(|v| !v.is_finite()) {
        return Err(Error::input(format!(
            "portal layout: home: expected finite joint angles in degrees, found {v}"
        )));
    }
    Ok(())
}

/// The portal's nozzles, world frame.
pub(crate) fn nozzles(spec: &PortalSpec) -> Vec<Vector3<f64>> {
    let half = spec.width / 2.0;
    let under_beam = spec.height - 2.5 * spec.profile;
    PATTERN[..spec.sensors]
        .iter()
        .map(|&(fy, fz)| {
            Vector3::new(
                spec.distance,
                fy * half,
                fz.map_or(under_beam, |f| f * spec.height),
            )
        })
        .collect()
}

/// Generates the portal rig for `robot`; returns the rig (parsed back from its text) and the text.
pub fn generate(robot: &Robot, spec: &PortalSpec) -> Result<(Rig, String)> {
    check(spec)?;
    let home = super::pose_of(robot, &spec.home_deg, "portal layout")?;
    let tool = robot.nominal_tool(&home);
    let nozzles = nozzles(spec);
    let mut gripper = Vec::with_capacity(nozzles.len());
    for (i, b) in nozzles.iter().enumerate() {
        let local = tool.r.transpose() * (b - tool.p);
        let side = Vector3::new(local.x, local.y, 0.0);
        if side.norm() < 1e-6 * local.norm() {
            return Err(Error::infeasible(format!(
                "portal layout: nozzle B{} lies on the gripper's axis at home; expected it off to one side",
                i + 1
            )));
        }
        gripper.push(Point {
            name: format!("G{}", i + 1),
            xyz: side * (spec.cross / side.norm()),
        });
    }
    let ground = numbered("B", &nozzles);
    let sensors = (0..ground.len())
        .map(|i| Sensor {
            name: format!("S{}", i + 1),
            ground: i,
            gripper: i,
            range: spec.range,
            zero_offset: 0.0,
            eyelet: nalgebra::Vector3::zeros(),
        })
        .collect();
    let (p, half) = (spec.profile, spec.width / 2.0);
    let x = spec.distance + p + 0.01;
    let structure = vec![
        Shape::Cuboid {
            center: [x, half, spec.height / 2.0],
            half_extents: [p, p, spec.height / 2.0],
        },
        Shape::Cuboid {
            center: [x, -half, spec.height / 2.0],
            half_extents: [p, p, spec.height / 2.0],
        },
        Shape::Cuboid {
            center: [x, 0.0, spec.height - p],
            half_extents: [p, half + p, p],
        },
    ];
    let rig = Rig {
        name: spec.name.clone(),
        description: format!(
            "Generated portal layout: {} draw-wire sensors on a {} × {} m portal at x = {} m, one wire end each on a gripper cross.",
            spec.sensors, spec.width, spec.height, spec.distance
        ),
        layout: Layout::Portal,
        home: Pose::from_slice(&home).expect("pose_of checked the joint count"),
        prismatic_joints: robot.prismatic_joints(),
        // A six-joint arm's shipped sub-ranges about zero (the portal's
        // robots face it there); another arm's about its home.
        workspace: if robot.joints.len() == JOINTS {
            DEFAULT_WORKSPACE_DEG
                .map(|(a, b)| (a.to_radians(), b.to_radians()))
                .to_vec()
        } else {
            super::workspace_about(robot, &spec.home_deg)
        },
        ground,
        gripper,
        sensors,
        structure,
        hardware: SensorHardware::default(),
        tracker: None,
    };
    let header = format!(
        "Portal rig generated by `wirecal design-rig portal --distance {} --width {} --height {} --sensors {} --cross {}`\n\
         (paper §III.C, Figure 8; src/design/layout/portal.rs). Nozzles on the portal in the shipped portal's\n\
         pattern scaled to it; each wire end {} m from the gripper axis on the side facing its nozzle at\n\
         home. The structure: two posts and a crossbeam of {} m square profile behind the nozzles.\n\
         Coordinates: ground points in the robot base frame, gripper points in the gripper frame, metres.",
        spec.distance,
        spec.width,
        spec.height,
        spec.sensors,
        spec.cross,
        spec.cross,
        2.0 * spec.profile
    );
    let text = asset::to_toml(&rig, &header)?;
    let rig = asset::parse(&asset::generated_path(&spec.name), &text)?;
    Ok((rig, text))
}
