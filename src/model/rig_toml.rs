//! Rig assets written as TOML that [`Rig::parse`] reads back to the same rig.
//!
//! Numbers are written in Rust's shortest round-trip form, and angles in the
//! shortest decimal whose conversion to radians gives the rig's value, so the
//! parsed rig equals the written one field for field.

use crate::error::{Error, Result};
use crate::model::assets::{Source, toml_degrees as degrees, toml_num, toml_triple as triple};
use crate::model::rig::{Layout, Rig};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Joint values as a TOML list: angles (rad) in degrees, the `prismatic`
/// joints' travel (m) as it is.
fn list(v: &[f64], prismatic: &[usize]) -> String {
    let parts: Vec<String> = v
        .iter()
        .enumerate()
        .map(|(j, a)| {
            if prismatic.contains(&j) {
                toml_num(*a)
            } else {
                degrees(*a)
            }
        })
        .collect();
    format!("[{}]", parts.join(", "))
}

/// A rig asset's first keys: name, description, the layout when it is
/// written (a tracker's is implied by its table), home and workspace.
fn head(s: &mut String, rig: &Rig, layout: Option<&str>) {
    let _ = writeln!(s, "name = {}", quoted(&rig.name));
    let _ = writeln!(s, "description = {}", quoted(&rig.description));
    if let Some(layout) = layout {
        let _ = writeln!(s, "layout = \"{layout}\"");
    }
    let p = &rig.prismatic_joints;
    if !p.is_empty() {
        let numbers: Vec<String> = p.iter().map(|j| (j + 1).to_string()).collect();
        let _ = writeln!(s, "prismatic_joints = [{}]", numbers.join(", "));
    }
    let _ = writeln!(s, "home_deg = {}", list(&rig.home, p));
    let lo: Vec<f64> = rig.workspace.iter().map(|w| w.0).collect();
    let hi: Vec<f64> = rig.workspace.iter().map(|w| w.1).collect();
    let _ = writeln!(
        s,
        "\n[workspace]\nmin_deg = {}\nmax_deg = {}",
        list(&lo, p),
        list(&hi, p)
    );
}

/// The rig as asset TOML, after a comment header (each line gets `# `).
pub fn to_toml(rig: &Rig, header: &str) -> Result<String> {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "{}", format!("# {line}").trim_end());
    }
    if !header.is_empty() {
        s.push('\n');
    }
    let layout = match rig.layout {
        Layout::Portal => "portal",
        Layout::Isotropic => "isotropic",
        Layout::Tracker => return tracker_toml(rig, s),
    };
    head(&mut s, rig, Some(layout));
    for (key, points) in [("ground", &rig.ground), ("gripper", &rig.gripper)] {
        s.push('\n');
        for p in points {
            let _ = writeln!(
                s,
                "[[{key}]]\nname = {}\nxyz = {}",
                quoted(&p.name),
                triple(p.xyz.as_slice())
            );
        }
    }
    s.push('\n');
    for sensor in &rig.sensors {
        let _ = writeln!(
            s,
            "[[sensor]]\nname = {}\nground = {}\ngripper = {}\nrange = {}",
            quoted(&sensor.name),
            quoted(&rig.ground[sensor.ground].name),
            quoted(&rig.gripper[sensor.gripper].name),
            triple(&[sensor.range.0, sensor.range.1])
        );
        if sensor.zero_offset != 0.0 {
            let _ = writeln!(s, "zero_offset = {}", toml_num(sensor.zero_offset));
        }
        if sensor.eyelet != nalgebra::Vector3::zeros() {
            let _ = writeln!(s, "eyelet = {}", triple(sensor.eyelet.as_slice()));
        }
    }
    if !rig.structure.is_empty() {
        s.push('\n');
    }
    for st in &rig.structure {
        let _ = writeln!(s, "[[structure]]\n{}", st.to_toml_inline());
    }
    let hardware = toml::to_string(&rig.hardware)
        .map_err(|e| Error::output(&format!("rig `{}`: sensor_hardware", rig.name), e))?;
    let _ = write!(s, "\n[sensor_hardware]\n{hardware}");
    Ok(s)
}

/// A tracker rig as its asset's TOML (`s` holds the header already):
/// the tracker's pose, its figures, the reflectors with their normals.
fn tracker_toml(rig: &Rig, mut s: String) -> Result<String> {
    let Some(t) = &rig.tracker else {
        return Err(Error::input(format!(
            "rig `{}` has a tracker layout but no tracker",
            rig.name
        )));
    };
    head(&mut s, rig, None);
    let rpy = crate::model::frame::rpy_of(&t.pose.r);
    let _ = writeln!(
        s,
        "\n[tracker]\nxyz = {}\nrpy_deg = {}",
        triple(t.pose.p.as_slice()),
        list(&rpy, &[])
    );
    let hardware = toml::to_string(&t.hardware)
        .map_err(|e| Error::output(&format!("rig `{}`: tracker.hardware", rig.name), e))?;
    let _ = write!(s, "\n[tracker.hardware]\n{hardware}");
    for (p, n) in rig.gripper.iter().zip(&t.normals) {
        let _ = writeln!(
            s,
            "\n[[reflector]]\nname = {}\nxyz = {}\nnormal = {}",
            quoted(&p.name),
            triple(p.xyz.as_slice()),
            triple(n.as_slice())
        );
    }
    for st in &rig.structure {
        let _ = writeln!(s, "\n[[structure]]\n{}", st.to_toml_inline());
    }
    Ok(s)
}

/// Parses asset text produced here (reported under `path` in errors).
pub fn parse(path: &Path, text: &str) -> Result<Rig> {
    Rig::parse(&Source {
        path: path.to_path_buf(),
        text: text.to_string(),
    })
}

/// Where a generated asset is reported before it has a file.
pub(crate) fn generated_path(name: &str) -> PathBuf {
    PathBuf::from(format!("<generated>/{name}.toml"))
}
