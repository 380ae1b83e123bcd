//! Loading robot and rig assets: TOML files, validated into model types.
//!
//! The assets that ship with wirecal are embedded, so `--robot doghi` and
//! `--rig portal` work from any directory; any other value is read as a path.

use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The robot assets built into the binary, by name.
pub const BUILTIN_ROBOTS: &[(&str, &str)] =
    &[("doghi", include_str!("../../assets/robots/doghi.toml"))];

/// The rig assets built into the binary, by name.
pub const BUILTIN_RIGS: &[(&str, &str)] = &[
    ("portal", include_str!("../../assets/rigs/portal.toml")),
    (
        "isotropic",
        include_str!("../../assets/rigs/isotropic.toml"),
    ),
    (
        "isotropic-shared",
        include_str!("../../assets/rigs/isotropic-shared.toml"),
    ),
    ("tracker", include_str!("../../assets/rigs/tracker.toml")),
];

/// The text of an asset and the path it is reported under.
pub struct Source {
    /// Where the text came from (a real path, or `<builtin>/NAME.toml`).
    pub path: PathBuf,
    /// The TOML text.
    pub text: String,
}

/// Resolves `name_or_path` against the built-ins, else reads it as a file.
pub(crate) fn source(name_or_path: &str, builtins: &[(&str, &str)], dir: &str) -> Result<Source> {
    if let Some((name, text)) = builtins.iter().find(|(n, _)| *n == name_or_path) {
        return Ok(Source {
            path: PathBuf::from(format!("<builtin>/assets/{dir}/{name}.toml")),
            text: (*text).to_string(),
        });
    }
    let path = PathBuf::from(name_or_path);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        let names: Vec<&str> = builtins.iter().map(|(n, _)| *n).collect();
        Error::io(&path, e).with_hint(&format!(
            "expected a built-in name ({}) or a readable TOML file",
            names.join(", ")
        ))
    })?;
    Ok(Source { path, text })
}

/// Parses TOML into `T`, rejecting unknown keys; errors carry the line and column.
pub(crate) fn parse_toml<T: for<'de> Deserialize<'de>>(path: &Path, text: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let place = e
            .span()
            .map(|s| {
                let (line, col) = line_col(text, s.start);
                format!("line {line}, column {col}")
            })
            .unwrap_or_else(|| "document".to_string());
        Error::at(path, place, e.message().to_string()).with_underlying(e)
    })
}

/// Where a dotted key path (`identification.splits`, `joint[1].range_deg`,
/// `ground[0].xyz[1]`) sits in a TOML text: 1-based line and column of its value.
pub(crate) fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut table: &DeTable = root.get_ref();
    let mut span = None;
    let segments: Vec<&str> = path.split('.').collect();
    for (n, seg) in segments.iter().enumerate() {
        let (name, indices) = match seg.find('[') {
            Some(i) => (&seg[..i], &seg[i..]),
            None => (*seg, ""),
        };
        let mut value = table.get(name)?;
        for idx in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            let i: usize = idx.parse().ok()?;
            match value.get_ref() {
                DeValue::Array(a) => value = a.get(i)?,
                _ => return None,
            }
        }
        span = Some(value.span());
        if n + 1 < segments.len() {
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return None,
            }
        }
    }
    span.map(|s| line_col(text, s.start))
}

/// Adds the line and column of the error's key path, when the text has it.
pub(crate) fn with_location(err: Error, text: &str) -> Error {
    match err.place().and_then(|p| Some((p, locate(text, p)?))) {
        Some((place, (line, col))) => {
            let place = format!("{place} (line {line}, column {col})");
            err.with_place(place)
        }
        None => err,
    }
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Checks that every number is finite, naming the key when one is not.
pub(crate) fn finite(path: &Path, key: &str, values: &[f64]) -> Result<()> {
    for (i, v) in values.iter().enumerate() {
        if !v.is_finite() {
            let place = if values.len() > 1 {
                format!("{key}[{i}]")
            } else {
                key.to_string()
            };
            return Err(Error::at(
                path,
                place,
                format!("expected a finite number, found {v}"),
            ));
        }
    }
    Ok(())
}

/// Checks that `[lo, hi]` is a proper interval of finite numbers.
pub(crate) fn interval(path: &Path, key: &str, lo: f64, hi: f64) -> Result<()> {
    finite(path, key, &[lo, hi])?;
    if lo >= hi {
        return Err(Error::at(
            path,
            key,
            format!("expected [min, max] with min < max, found [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

/// A number as TOML, exactly (shortest representation that parses back to the same bits).
pub(crate) fn toml_num(v: f64) -> String {
    format!("{v:?}")
}

/// Numbers as a TOML array, exactly.
pub(crate) fn toml_triple(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| toml_num(*x)).collect();
    format!("[{}]", parts.join(", "))
}

/// Degrees for an angle in radians: the shortest decimal whose `to_radians` is `rad` again.
pub(crate) fn toml_degrees(rad: f64) -> String {
    let deg = rad.to_degrees();
    for digits in 0..=17 {
        let text = format!("{deg:.digits$}");
        if text.parse::<f64>().is_ok_and(|d| d.to_radians() == rad) {
            return toml_num(text.parse::<f64>().unwrap_or(deg));
        }
    }
    // No decimal converts back exactly: fall back to the nearest degrees value.
    toml_num(deg)
}

/// A collision shape in a link's (or the world's) frame, metres.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// A capsule between two points.
    Capsule {
        /// First end.
        a: [f64; 3],
        /// Second end.
        b: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A sphere.
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// An axis-aligned box.
    Cuboid {
        /// Centre.
        center: [f64; 3],
        /// Half extents along x, y, z.
        half_extents: [f64; 3],
    },
    /// A solid cylinder whose axis runs from `a` to `b` (URDF cylinders).
    Cylinder {
        /// Centre of one end face.
        a: [f64; 3],
        /// Centre of the other end face.
        b: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// The convex hull of points (URDF meshes, rotated boxes).
    Convex {
        /// The points, at least four not in one plane.
        points: Vec<[f64; 3]>,
    },
}

impl Shape {
    /// The shape as an inline TOML table, as the assets write it (exact numbers).
    pub(crate) fn to_toml_inline(&self) -> String {
        let (num, triple) = (toml_num, toml_triple);
        match self {
            Shape::Capsule { a, b, radius } => format!(
                "capsule = {{ a = {}, b = {}, radius = {} }}",
                triple(a),
                triple(b),
                num(*radius)
            ),
            Shape::Sphere { center, radius } => format!(
                "sphere = {{ center = {}, radius = {} }}",
                triple(center),
                num(*radius)
            ),
            Shape::Cuboid {
                center,
                half_extents,
            } => format!(
                "cuboid = {{ center = {}, half_extents = {} }}",
                triple(center),
                triple(half_extents)
            ),
            Shape::Cylinder { a, b, radius } => format!(
                "cylinder = {{ a = {}, b = {}, radius = {} }}",
                triple(a),
                triple(b),
                num(*radius)
            ),
            Shape::Convex { points } => format!(
                "convex = {{ points = [{}] }}",
                points
                    .iter()
                    .map(|p| triple(p))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }

    /// The parry shape and its pose in the owner's frame; `None` for a hull of
    /// points that all lie in one plane (validated assets never have one).
    pub(crate) fn to_parry(
        &self,
    ) -> Option<(parry3d_f64::shape::SharedShape, parry3d_f64::math::Pose)> {
        use parry3d_f64::math::{Pose, Rotation, Vector};
        use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};
        let v = |p: &[f64; 3]| Vector::from_array(*p);
        Some(match self {
            Shape::Capsule { a, b, radius } => (
                SharedShape::new(Capsule::new(v(a), v(b), *radius)),
                Pose::IDENTITY,
            ),
            Shape::Sphere { center, radius } => (
                SharedShape::new(Ball::new(*radius)),
                Pose::from_translation(v(center)),
            ),
            Shape::Cuboid {
                center,
                half_extents,
            } => (
                SharedShape::new(Cuboid::new(v(half_extents))),
                Pose::from_translation(v(center)),
            ),
            Shape::Cylinder { a, b, radius } => {
                // parry's cylinder runs along its local y.
                let d = v(b) - v(a);
                (
                    SharedShape::new(Cylinder::new(d.length() / 2.0, *radius)),
                    Pose::from_parts(
                        (v(a) + v(b)) / 2.0,
                        Rotation::from_rotation_arc(Vector::Y, d.normalize()),
                    ),
                )
            }
            Shape::Convex { points } => {
                let pts: Vec<Vector> = points.iter().map(v).collect();
                (SharedShape::convex_hull(&pts)?, Pose::IDENTITY)
            }
        })
    }

    /// Checks finiteness and positive sizes.
    pub(crate) fn validate(&self, path: &Path, key: &str) -> Result<()> {
        let positive = |k: &str, v: &[f64]| -> Result<()> {
            finite(path, &format!("{key}.{k}"), v)?;
            if let Some(x) = v.iter().find(|x| **x <= 0.0) {
                return Err(Error::at(
                    path,
                    format!("{key}.{k}"),
                    format!("expected a positive size in metres, found {x}"),
                ));
            }
            Ok(())
        };
        match self {
            Shape::Capsule { a, b, radius } => {
                finite(path, &format!("{key}.a"), a)?;
                finite(path, &format!("{key}.b"), b)?;
                positive("radius", &[*radius])
            }
            Shape::Sphere { center, radius } => {
                finite(path, &format!("{key}.center"), center)?;
                positive("radius", &[*radius])
            }
            Shape::Cuboid {
                center,
                half_extents,
            } => {
                finite(path, &format!("{key}.center"), center)?;
                positive("half_extents", half_extents)
            }
            Shape::Cylinder { a, b, radius } => {
                finite(path, &format!("{key}.a"), a)?;
                finite(path, &format!("{key}.b"), b)?;
                positive("radius", &[*radius])?;
                if a == b {
                    return Err(Error::at(
                        path,
                        format!("{key}.b"),
                        "expected a cylinder's end b apart from its end a",
                    ));
                }
                Ok(())
            }
            Shape::Convex { points } => {
                for (i, p) in points.iter().enumerate() {
                    finite(path, &format!("{key}.points[{i}]"), p)?;
                }
                if self.to_parry().is_none() {
                    return Err(Error::at(
                        path,
                        format!("{key}.points"),
                        "expected at least four points not in one plane (a solid hull)",
                    ));
                }
                Ok(())
            }
        }
    }
}
