//! The nominal wire-sensor rig: nozzle holes on the ground, wire ends on the
//! gripper, which sensor joins which, and each sensor's range.

use crate::error::{Error, Result};
use crate::model::assets::{self, Shape, Source};
use crate::model::poses::Pose;
use crate::model::robot::MAX_JOINTS;
use nalgebra::Vector3;
use serde::Deserialize;

/// How the sensors are arranged (paper §III.C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// One gripper point per sensor, ground points on a portal.
    Portal,
    /// Six sensors on three gripper points, in pairs (Fassi–Legnani isotropic hexapod).
    Isotropic,
    /// No wires: a laser tracker sighting reflectors on the gripper ([`Rig::tracker`]).
    Tracker,
}

/// A named point, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Name (`B1`, `G1`, …).
    pub name: String,
    /// Coordinates: ground points in the world (robot base) frame, gripper points in the gripper frame.
    pub xyz: Vector3<f64>,
}

/// One draw-wire sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Name (`S1`, …).
    pub name: String,
    /// Index of its nozzle hole among the ground points.
    pub ground: usize,
    /// Index of its wire end among the gripper points.
    pub gripper: usize,
    /// Usable wire extension `[min, max]` from nozzle to wire end, metres.
    pub range: (f64, f64),
    /// The reading at the home pose, metres: 0 for an encoder zeroed there,
    /// the identified zero-setting error `dl` in a calibrated rig.
    pub zero_offset: f64,
    /// Where this wire ends relative to its gripper point, gripper frame, m:
    /// the eyelet or clip of a wire that shares the point with a partner
    /// cannot sit at the point itself. A known offset of the hardware (zero
    /// for a wire that ends at its point); the point's three parameters move
    /// the eyelet with it.
    pub eyelet: Vector3<f64>,
}

/// The largest eyelet offset a rig asset may give, m.
const MAX_EYELET: f64 = 0.05;

/// A nominal rig.
#[derive(Debug, Clone)]
pub struct Rig {
    /// Name from the asset.
    pub name: String,
    /// Free text from the asset.
    pub description: String,
    /// Layout family.
    pub layout: Layout,
    /// The pose at which the encoders are zeroed, one value per joint of the
    /// robot the rig is for: radians (metres for a prismatic joint).
    pub home: Pose,
    /// The joints (0-based, ascending) whose [`Rig::home`] and
    /// [`Rig::workspace`] values are metres: the prismatic joints of the
    /// robot the rig is for (asset key `prismatic_joints`, 1-based; those
    /// joints' `home_deg`/`min_deg`/`max_deg` are metres, the others
    /// degrees). [`crate::model::Model::try_new`] refuses a rig whose list
    /// is not the robot's.
    pub prismatic_joints: Vec<usize>,
    /// Joint sub-ranges in which the rig's wires can be used, one per joint,
    /// as [`Rig::home`] (pose grids are drawn here).
    pub workspace: Vec<(f64, f64)>,
    /// Nozzle holes, world frame.
    pub ground: Vec<Point>,
    /// Wire ends, gripper frame.
    pub gripper: Vec<Point>,
    /// Sensors.
    pub sensors: Vec<Sensor>,
    /// Fixed support-structure shapes, world frame.
    pub structure: Vec<Shape>,
    /// The draw-wire sensors' hardware figures (shared by every sensor of the rig).
    pub hardware: SensorHardware,
    /// The laser tracker of a tracker rig (whose gripper points are its
    /// reflectors and which has no wires); `None` for a wire rig.
    pub tracker: Option<crate::model::tracker::Tracker>,
}

/// Hardware figures of the draw-wire sensors: drum, encoder, spring, wire, nozzle guide.
///
/// Defaults are typical of commercial draw-wire sensors with an incremental
/// encoder (datasheet figures: 2–8 N retraction force, 0.01–0.35 % FS
/// linearity) and the paper's measured 0.1 mm repeatability (§III.B).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorHardware {
    /// Drum radius, m (the wire paid out per radian of drum rotation).
    pub drum_radius: f64,
    /// Encoder counts per drum revolution (after quadrature decoding).
    pub counts_per_rev: u32,
    /// Wire tension with the wire fully retracted, N.
    pub tension_at_zero: f64,
    /// Spring rate of the retraction spring, N per metre of wire paid out.
    pub spring_rate: f64,
    /// Axial stiffness EA of the wire, N.
    pub wire_ea: f64,
    /// Drum non-linearity: largest deviation from linear as a fraction of full scale
    /// (cubic for the first sensor, quadratic for the others, as the paper measured).
    /// The default 0.3 % sits at the low-cost end of datasheets, where the
    /// paper's sensors needed compensation and a 650 mm characterisation
    /// stroke tells the cubic from a quadratic.
    pub nonlinearity: f64,
    /// Repeatability, one standard deviation, m.
    pub repeatability: f64,
    /// Radius of the nozzle's rounded lip the wire wraps around, m.
    pub lip_radius: f64,
    /// Largest exit angle from the nozzle axis the guide accepts, degrees.
    pub guide_limit_deg: f64,
    /// Zero-setting error at the home pose, one standard deviation, m.
    pub zero_setting_sigma: f64,
    /// Hysteresis: width of the play between the wire and the drum (friction
    /// at the guide and the drum), m. The reading lags the payout by half of
    /// it in the direction the wire last moved.
    pub hysteresis: f64,
    /// White noise of every sample of the reading, one standard deviation, m:
    /// the encoder's edge jitter and the wire's vibration, drawn afresh for
    /// each sample on top of the per-visit [`SensorHardware::repeatability`],
    /// so a dwell's average reduces it and not the repeatability. The default
    /// 5e-5 m is about one encoder count (docs/sensors.md gives the class); 0
    /// turns it off.
    pub sample_noise: f64,
    /// Drum-radius (gain) tolerance, one standard deviation, relative: each
    /// sensor's true reading is `(1 + g)` times the payout, `g` drawn per
    /// sensor. The default 3e-4 is the class of precision drums (0.02–0.05 %,
    /// docs/sensors.md); 0 turns it off.
    pub gain_sigma: f64,
}

impl Default for SensorHardware {
    fn default() -> Self {
        SensorHardware {
            drum_radius: 0.025,
            counts_per_rev: 4096,
            tension_at_zero: 2.0,
            spring_rate: 3.0,
            wire_ea: 1.5e4,
            nonlinearity: 3e-3,
            repeatability: 1e-4,
            lip_radius: 2e-3,
            guide_limit_deg: 60.0,
            zero_setting_sigma: 1e-3,
            hysteresis: 3e-5,
            sample_noise: 5e-5,
            gain_sigma: 3e-4,
        }
    }
}

impl SensorHardware {
    /// Length of wire per encoder count, m.
    pub fn resolution(&self) -> f64 {
        std::f64::consts::TAU * self.drum_radius / f64::from(self.counts_per_rev)
    }

    /// Checks every figure, naming `key.field` in `path` when one is out of range.
    pub(crate) fn validate(&self, path: &std::path::Path, key: &str) -> Result<()> {
        let figures = [
            ("drum_radius", self.drum_radius, true),
            ("tension_at_zero", self.tension_at_zero, true),
            ("spring_rate", self.spring_rate, false),
            ("wire_ea", self.wire_ea, true),
            ("nonlinearity", self.nonlinearity, false),
            ("repeatability", self.repeatability, false),
            ("lip_radius", self.lip_radius, false),
            ("guide_limit_deg", self.guide_limit_deg, true),
            ("zero_setting_sigma", self.zero_setting_sigma, false),
            ("hysteresis", self.hysteresis, false),
            ("sample_noise", self.sample_noise, false),
            ("gain_sigma", self.gain_sigma, false),
        ];
        for (name, v, strictly) in figures {
            let place = format!("{key}.{name}");
            assets::finite(path, &place, &[v])?;
            if v < 0.0 || (strictly && v == 0.0) {
                let want = if strictly { "positive" } else { "non-negative" };
                return Err(Error::at(
                    path,
                    place,
                    format!("expected a {want} number, found {v}"),
                ));
            }
        }
        // Physical ranges (generous against datasheets: a unit slip lands far outside).
        for (name, v, hi, unit) in [
            ("drum_radius", self.drum_radius, 1.0, "m"),
            ("tension_at_zero", self.tension_at_zero, 1e4, "N"),
            ("spring_rate", self.spring_rate, 1e6, "N/m"),
            ("wire_ea", self.wire_ea, 1e15, "N"),
            ("nonlinearity", self.nonlinearity, 0.1, "of full scale"),
            ("repeatability", self.repeatability, 0.01, "m"),
            ("lip_radius", self.lip_radius, 0.1, "m"),
            ("zero_setting_sigma", self.zero_setting_sigma, 0.1, "m"),
            ("hysteresis", self.hysteresis, 0.01, "m"),
            ("sample_noise", self.sample_noise, 0.01, "m"),
            ("gain_sigma", self.gain_sigma, 0.01, "(relative)"),
        ] {
            if v > hi {
                return Err(Error::at(
                    path,
                    format!("{key}.{name}"),
                    format!("expected at most {hi} {unit}, found {v}"),
                ));
            }
        }
        // Below this a count stands for less than an atom's width: readings saturate.
        let resolution = self.resolution();
        if resolution < 1e-9 {
            return Err(Error::at(
                path,
                format!("{key}.drum_radius"),
                format!(
                    "expected a wire length per count (2π·drum_radius/counts_per_rev) of at least 1e-9 m, found {resolution:e} m"
                ),
            ));
        }
        if self.counts_per_rev == 0 {
            return Err(Error::at(
                path,
                format!("{key}.counts_per_rev"),
                "expected a positive number of counts per revolution, found 0",
            ));
        }
        if self.guide_limit_deg >= 90.0 {
            return Err(Error::at(
                path,
                format!("{key}.guide_limit_deg"),
                format!(
                    "expected an exit-angle limit below 90 degrees, found {}",
                    self.guide_limit_deg
                ),
            ));
        }
        Ok(())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRig {
    name: String,
    #[serde(default)]
    description: String,
    layout: Layout,
    home_deg: Vec<f64>,
    #[serde(default)]
    prismatic_joints: Vec<usize>,
    workspace: RawWorkspace,
    ground: Vec<RawPoint>,
    gripper: Vec<RawPoint>,
    sensor: Vec<RawSensor>,
    #[serde(default)]
    structure: Vec<Shape>,
    #[serde(default)]
    sensor_hardware: SensorHardware,
}

/// A rig asset's home pose, joint sub-ranges and prismatic joints (0-based), in SI.
pub(super) type HomeAndWorkspace = (Pose, Vec<(f64, f64)>, Vec<usize>);

/// A rig asset's `[workspace]`, degrees (wire and tracker rigs alike).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWorkspace {
    min_deg: Vec<f64>,
    max_deg: Vec<f64>,
}

impl RawWorkspace {
    /// The home pose and the joint sub-ranges in radians (metres for the
    /// 1-based `prismatic` joints, as written): `home_deg`, `min_deg` and
    /// `max_deg` of one equal length in 1..=[`MAX_JOINTS`] (one value per
    /// joint of the robot the rig is for), each range an interval; and
    /// `prismatic` 0-based.
    pub(super) fn radians(
        &self,
        path: &std::path::Path,
        home_deg: &[f64],
        prismatic: &[usize],
    ) -> Result<HomeAndWorkspace> {
        let n = home_deg.len();
        if !(1..=MAX_JOINTS).contains(&n) {
            return Err(Error::at(
                path,
                "home_deg",
                format!("expected 1 to {MAX_JOINTS} angles (one per joint), found {n}"),
            ));
        }
        assets::finite(path, "home_deg", home_deg)?;
        for (key, v) in [("min_deg", &self.min_deg), ("max_deg", &self.max_deg)] {
            if v.len() != n {
                return Err(Error::at(
                    path,
                    format!("workspace.{key}"),
                    format!(
                        "expected {n} angles (one per joint, as home_deg has), found {}",
                        v.len()
                    ),
                ));
            }
        }
        if let Some(w) = prismatic.windows(2).find(|w| w[0] >= w[1]) {
            return Err(Error::at(
                path,
                "prismatic_joints",
                format!(
                    "expected joint numbers in ascending order, each once, found {} then {}",
                    w[0], w[1]
                ),
            ));
        }
        if let Some(j) = prismatic.iter().find(|&&j| !(1..=n).contains(&j)) {
            return Err(Error::at(
                path,
                "prismatic_joints",
                format!("expected joint numbers in 1..={n} (home_deg has {n} values), found {j}"),
            ));
        }
        let prismatic: Vec<usize> = prismatic.iter().map(|j| j - 1).collect();
        // A prismatic joint's values are metres as written.
        let si = |j: usize, v: f64| {
            if prismatic.contains(&j) {
                v
            } else {
                v.to_radians()
            }
        };
        let mut workspace = Vec::with_capacity(n);
        for (j, (&lo, &hi)) in self.min_deg.iter().zip(&self.max_deg).enumerate() {
            assets::interval(path, &format!("workspace.min_deg/max_deg[{j}]"), lo, hi)?;
            workspace.push((si(j, lo), si(j, hi)));
        }
        let home = Pose::from_fn(n, |j| si(j, home_deg[j]));
        Ok((home, workspace, prismatic))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoint {
    name: String,
    xyz: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    name: String,
    ground: String,
    gripper: String,
    range: [f64; 2],
    #[serde(default)]
    zero_offset: f64,
    #[serde(default)]
    eyelet: [f64; 3],
}

fn points(src: &Source, key: &str, raw: &[RawPoint]) -> Result<Vec<Point>> {
    let mut out: Vec<Point> = Vec::with_capacity(raw.len());
    for (i, p) in raw.iter().enumerate() {
        assets::finite(&src.path, &format!("{key}[{i}].xyz"), &p.xyz)?;
        if out.iter().any(|q| q.name == p.name) {
            return Err(Error::at(
                &src.path,
                format!("{key}[{i}].name"),
                format!("expected unique point names, found `{}` twice", p.name),
            ));
        }
        out.push(Point {
            name: p.name.clone(),
            xyz: Vector3::from(p.xyz),
        });
    }
    Ok(out)
}

impl Rig {
    /// Loads a built-in rig by name, or a rig TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Rig> {
        let src = assets::source(name_or_path, assets::BUILTIN_RIGS, "rigs")?;
        Rig::parse(&src)
    }

    /// Parses and validates a rig asset.
    pub fn parse(src: &Source) -> Result<Rig> {
        Rig::parse_raw(src).map_err(|e| assets::with_location(e, &src.text))
    }

    fn parse_raw(src: &Source) -> Result<Rig> {
        if crate::model::tracker::is_tracker_asset(&src.text) {
            return crate::model::tracker::parse(src);
        }
        let raw: RawRig = assets::parse_toml(&src.path, &src.text)?;
        let path = &src.path;
        let (home, workspace, prismatic_joints) =
            raw.workspace
                .radians(path, &raw.home_deg, &raw.prismatic_joints)?;
        let ground = points(src, "ground", &raw.ground)?;
        let gripper = points(src, "gripper", &raw.gripper)?;
        if raw.sensor.is_empty() {
            return Err(Error::at(
                path,
                "sensor",
                "expected at least one [[sensor]]",
            ));
        }
        let mut sensors: Vec<Sensor> = Vec::with_capacity(raw.sensor.len());
        for (i, s) in raw.sensor.iter().enumerate() {
            let key = format!("sensor[{i}]");
            let find = |pts: &[Point], name: &str, field: &str| {
                pts.iter().position(|p| p.name == name).ok_or_else(|| {
                    let names: Vec<&str> = pts.iter().map(|p| p.name.as_str()).collect();
                    Error::at(
                        path,
                        format!("{key}.{field}"),
                        format!(
                            "expected the name of a [[{field}]] point ({}), found `{name}`",
                            names.join(", ")
                        ),
                    )
                })
            };
            let g = find(&ground, &s.ground, "ground")?;
            let k = find(&gripper, &s.gripper, "gripper")?;
            let [lo, hi] = s.range;
            assets::interval(path, &format!("{key}.range"), lo, hi)?;
            if lo < 0.0 {
                return Err(Error::at(
                    path,
                    format!("{key}.range"),
                    format!("expected a non-negative wire extension, found {lo}"),
                ));
            }
            if sensors.iter().any(|t| t.name == s.name) {
                return Err(Error::at(
                    path,
                    format!("{key}.name"),
                    format!("expected unique sensor names, found `{}` twice", s.name),
                ));
            }
            if let Some(t) = sensors.iter().find(|t| t.ground == g && t.gripper == k) {
                return Err(Error::at(
                    path,
                    key.clone(),
                    format!(
                        "sensor `{}` joins the same two points as `{}`: expected distinct wires",
                        s.name, t.name
                    ),
                ));
            }
            assets::finite(path, &format!("{key}.zero_offset"), &[s.zero_offset])?;
            assets::finite(path, &format!("{key}.eyelet"), &s.eyelet)?;
            let eyelet = Vector3::from(s.eyelet);
            // An eyelet is hardware beside its point, not a second layout.
            if eyelet.norm() > MAX_EYELET {
                return Err(Error::at(
                    path,
                    format!("{key}.eyelet"),
                    format!(
                        "expected an eyelet offset within {} mm of its gripper point, found {:.1} mm (a wire that ends that far away needs a gripper point of its own)",
                        MAX_EYELET * 1e3,
                        eyelet.norm() * 1e3
                    ),
                ));
            }
            sensors.push(Sensor {
                name: s.name.clone(),
                ground: g,
                gripper: k,
                range: (lo, hi),
                zero_offset: s.zero_offset,
                eyelet,
            });
        }
        let rig = Rig {
            name: raw.name,
            description: raw.description,
            layout: raw.layout,
            home,
            prismatic_joints,
            workspace,
            ground,
            gripper,
            sensors,
            structure: raw.structure,
            hardware: raw.sensor_hardware,
            tracker: None,
        };
        rig.hardware.validate(path, "sensor_hardware")?;
        for (s, shape) in rig.structure.iter().enumerate() {
            shape.validate(path, &format!("structure[{s}]"))?;
        }
        rig.check_pairing().map_err(|e| e.in_file(path))?;
        Ok(rig)
    }

    /// Checks that every point is used and that the pairing fits the layout.
    fn check_pairing(&self) -> Result<()> {
        for (i, p) in self.ground.iter().enumerate() {
            if !self.sensors.iter().any(|s| s.ground == i) {
                return Err(
                    Error::input(format!("point `{}` is joined by no sensor", p.name))
                        .with_place(format!("ground[{i}]")),
                );
            }
        }
        for (k, p) in self.gripper.iter().enumerate() {
            let n = self.sensors.iter().filter(|s| s.gripper == k).count();
            let ok = match self.layout {
                Layout::Portal => n == 1,
                Layout::Isotropic => n == 2,
                Layout::Tracker => n == 0,
            };
            if !ok {
                let want = match self.layout {
                    Layout::Portal => "exactly one sensor per gripper point (portal layout)",
                    Layout::Isotropic => "exactly two sensors per gripper point (isotropic layout)",
                    Layout::Tracker => "no wires on a reflector (tracker layout)",
                };
                return Err(Error::input(format!(
                    "point `{}` is joined by {n} sensors; expected {want}",
                    p.name
                ))
                .with_place(format!("gripper[{k}]")));
            }
        }
        Ok(())
    }

    /// Sensor `i`'s wire end at nominal, gripper frame: its gripper point plus its eyelet.
    pub fn wire_end(&self, i: usize) -> Vector3<f64> {
        let s = &self.sensors[i];
        self.gripper[s.gripper].xyz + s.eyelet
    }

    /// Whether any wire ends beside its gripper point rather than at it.
    pub fn has_eyelets(&self) -> bool {
        self.sensors.iter().any(|s| s.eyelet != Vector3::zeros())
    }

    /// The same rig with every wire ending at its gripper point (the eyelets
    /// dropped): what an identifier that assumes shared points models.
    pub fn with_shared_points(&self) -> Rig {
        let mut rig = self.clone();
        for s in &mut rig.sensors {
            s.eyelet = Vector3::zeros();
        }
        rig
    }

    /// The rig restricted to its first `n` sensors and the points they use.
    pub fn with_sensors(&self, n: usize) -> Result<Rig> {
        if self.tracker.is_some() {
            return Err(Error::input(format!(
                "rig `{}` is a laser-tracker rig: it sights reflectors and has no wire sensors to keep; expected no sensor count for it",
                self.name
            )));
        }
        if n == 0 || n > self.sensors.len() {
            return Err(Error::input(format!(
                "rig `{}` has {} sensors; expected a sensor count in 1..={}",
                self.name,
                self.sensors.len(),
                self.sensors.len()
            )));
        }
        let kept = &self.sensors[..n];
        let mut ground_map = vec![None; self.ground.len()];
        let mut gripper_map = vec![None; self.gripper.len()];
        let mut ground = Vec::new();
        let mut gripper = Vec::new();
        let mut sensors = Vec::new();
        for s in kept {
            let g = *ground_map[s.ground].get_or_insert_with(|| {
                ground.push(self.ground[s.ground].clone());
                ground.len() - 1
            });
            let k = *gripper_map[s.gripper].get_or_insert_with(|| {
                gripper.push(self.gripper[s.gripper].clone());
                gripper.len() - 1
            });
            sensors.push(Sensor {
                ground: g,
                gripper: k,
                ..s.clone()
            });
        }
        Ok(Rig {
            ground,
            gripper,
            sensors,
            ..self.clone()
        })
    }
}
