//! A URDF with a collision mesh beside it (issue 34): the input is the
//! XML, a NUL byte, then the mesh file's bytes. The mesh is written beside
//! the URDF as `mesh.stl` and `mesh.obj` (one reference may name either),
//! so the parser reads it as it reads a user's: the STL and OBJ readers,
//! the vertex and scale checks, and the convex hull.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;
use wirecal::model::urdf::{self, UrdfOptions};

/// One folder per fuzzing process, made once.
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("wirecal-fuzz-urdf-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch folder");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let Some(nul) = data.iter().position(|&b| b == 0) else {
        return;
    };
    let Ok(text) = std::str::from_utf8(&data[..nul]) else {
        return;
    };
    let mesh = &data[nul + 1..];
    let dir = dir();
    for name in ["mesh.stl", "mesh.obj"] {
        std::fs::write(dir.join(name), mesh).expect("the mesh written");
    }
    let _ = urdf::parse(&dir.join("robot.urdf"), text, &UrdfOptions::default());
});
