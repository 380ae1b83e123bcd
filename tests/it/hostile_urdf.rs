//! Hostile input, round 3 (issue 34): URDFs, meshes, physics keys, sensor
//! hardware, the scenario name and predict, each with its named error.

use crate::fixtures::{scratch, wirecal_code};
use std::path::{Path, PathBuf};
use wirecal::model::urdf::{self, UrdfOptions};

fn doghi() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/doghi.urdf"))
        .unwrap()
}

/// `text` with the first `from` after `<… name="name"` replaced by `to`.
fn edit(text: &str, name: &str, from: &str, to: &str) -> String {
    let at = text.find(&format!("name=\"{name}\"")).unwrap();
    let k = at + text[at..].find(from).unwrap();
    format!("{}{to}{}", &text[..k], &text[k + from.len()..])
}

/// Parses `text` (a URDF in `dir`, its meshes beside it) and returns the error's text.
fn refused(dir: &Path, text: &str) -> String {
    let path = dir.join("arm.urdf");
    std::fs::write(&path, text).unwrap();
    match urdf::load(&path, &UrdfOptions::default()) {
        Ok(_) => panic!("expected a refusal of:\n{}", &text[..text.len().min(400)]),
        Err(e) => e.to_string(),
    }
}

/// `text` without its `<link name="name">…</link>` (joints still name it).
fn without_link(text: &str, name: &str) -> String {
    let a = text.find(&format!("<link name=\"{name}\">")).unwrap();
    let b = a + text[a..].find("</link>").unwrap() + "</link>".len();
    format!("{}{}", &text[..a], &text[b..])
}

fn assert_has(text: &str, needles: &[&str]) {
    for n in needles {
        assert!(text.contains(n), "expected {n:?} in: {text}");
    }
}

fn stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        out.extend([0u8; 12]);
        for v in t {
            v.iter().for_each(|x| out.extend(x.to_le_bytes()));
        }
        out.extend([0u8; 2]);
    }
    out
}

/// A URDF whose link3 carries one mesh collision (`attrs` on `<mesh>`).
fn with_mesh(file: &str, attrs: &str) -> String {
    edit(
        &doghi(),
        "link3",
        "<collision>",
        &format!(
            "<collision><geometry><mesh filename=\"{file}\" {attrs}/></geometry></collision><collision>"
        ),
    )
}

#[test]
fn degenerate_meshes_never_reach_parrys_hull_and_leave_no_shape() {
    let dir = scratch("hostile-mesh");
    let p = [0.1f32, 0.1, 0.1];
    std::fs::write(dir.join("point.stl"), stl(&[[p, p, p]])).unwrap();
    std::fs::write(
        dir.join("flat.stl"),
        stl(&[[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]]),
    )
    .unwrap();
    std::fs::write(dir.join("two.obj"), "v 0 0 0\nv 0.1 0 0\nf 1 2 1\n").unwrap();
    for file in ["point.stl", "flat.stl", "two.obj"] {
        let path = dir.join("arm.urdf");
        std::fs::write(&path, with_mesh(file, "")).unwrap();
        let robot = urdf::load(&path, &UrdfOptions::default()).unwrap();
        let w = robot.warnings.join("\n");
        assert_has(&w, &[file, "flat or empty", "link \"link3\""]);
    }
    // A real solid is kept: the stock robot's shapes and one hull more.
    let tetra = [
        [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 0.1], [0.1, 0.0, 0.0]],
    ];
    std::fs::write(dir.join("tetra.stl"), stl(&tetra)).unwrap();
    let path = dir.join("arm.urdf");
    std::fs::write(&path, with_mesh("tetra.stl", "")).unwrap();
    let robot = urdf::load(&path, &UrdfOptions::default()).unwrap();
    let stock = urdf::parse(&path, &doghi(), &UrdfOptions::default()).unwrap();
    assert_eq!(
        robot.joints[2].link.shapes.len(),
        stock.joints[2].link.shapes.len() + 1
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_mesh_with_non_finite_or_far_vertices_or_a_bad_scale_is_refused_by_name() {
    let dir = scratch("hostile-mesh-values");
    let nan = f32::NAN;
    let tri = |a: f32| [[a, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]];
    let solid = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.1], [0.1, 0.0, 0.0]];
    std::fs::write(dir.join("nan.stl"), stl(&[tri(nan), solid])).unwrap();
    // A 100 mm part written in mm, without scale="0.001 …": 100 m.
    std::fs::write(
        dir.join("mm.stl"),
        stl(&[tri(100.0), [[0.0, 0.0, 100.0]; 3]]),
    )
    .unwrap();
    std::fs::write(dir.join("tetra.stl"), stl(&[tri(0.0), solid])).unwrap();
    for (file, attrs, needles) in [
        ("nan.stl", "", &["nan.stl", "finite", "m"][..]),
        ("mm.stl", "", &["mm.stl", "within ±20 m", "unit mm"]),
        (
            "tetra.stl",
            "scale=\"0 0 0\"",
            &["scale", "non-zero", "<mesh>"],
        ),
        ("tetra.stl", "scale=\"NaN 1 1\"", &["scale", "finite"]),
        ("tetra.stl", "scale=\"1e309 1 1\"", &["scale", "finite"]),
    ] {
        let e = refused(&dir, &with_mesh(file, attrs));
        assert_has(&e, needles);
        assert_has(&e, &["arm.urdf", "link \"link3\""]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn joint_origins_axes_limits_and_masses_out_of_range_are_refused_where_read() {
    let dir = scratch("hostile-urdf-values");
    let base = doghi();
    let origin = |v: &str| edit(&base, "q1", "xyz=\"0.0 0.0 0.0\"", &format!("xyz=\"{v}\""));
    let q2 = |from: &str, to: &str| edit(&base, "q2", from, to);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (origin("NaN 0 0"), vec!["joint \"q1\" <origin>", "finite"]),
        (
            origin("1e200 0 0"),
            vec!["joint \"q1\" <origin>", "±1000 m"],
        ),
        (
            q2("rpy=\"1.5707963267948966 0.0 0.0\"", "rpy=\"inf 0 0\""),
            vec!["joint \"q2\" <origin>", "rpy"],
        ),
        (
            q2("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"NaN 0 1\"/>"),
            vec!["joint \"q2\" <axis>", "non-zero finite axis"],
        ),
        (
            q2("lower=\"-1.3962634015954636\"", "lower=\"-1e300\""),
            vec!["joint \"q2\" <limit>", "±100 rad"],
        ),
        (
            edit(
                &base,
                "link2",
                "<mass value=\"8.0\"/>",
                "<mass value=\"1e300\"/>",
            ),
            vec!["link \"link2\" <inertial>", "100000 kg"],
        ),
        (
            edit(&base, "link2", "ixx=\"0.15\"", "ixx=\"1e300\""),
            vec!["link \"link2\" <inertial>", "kg·m²"],
        ),
        (
            base.replace("</robot>", "<link name=\"link3\"/></robot>"),
            vec!["link \"link3\"", "declared twice"],
        ),
        (
            without_link(&base, "link3"),
            vec!["joint \"q", "<link name=\"link3\">"],
        ),
        (
            q2("<axis", "<mimic joint=\"q1\"/><axis"),
            vec!["joint \"q2\" <mimic>", "independent"],
        ),
    ];
    for (text, needles) in cases {
        let e = refused(&dir, &text);
        assert_has(&e, &needles);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_axis_of_huge_components_is_normalised_without_overflow() {
    let base = doghi();
    // q2's axis is z: 1e308 along z is z itself, not an overflowed norm.
    let text = edit(
        &base,
        "q2",
        "<axis xyz=\"0 0 1\"/>",
        "<axis xyz=\"0 0 1e308\"/>",
    );
    let a = urdf::parse(Path::new("a.urdf"), &text, &UrdfOptions::default()).unwrap();
    let b = urdf::parse(Path::new("a.urdf"), &base, &UrdfOptions::default()).unwrap();
    assert_eq!(a.joints[1].origin, b.joints[1].origin);
    // 1e308 1e308 0 is the diagonal of x and y, not z.
    let text = edit(
        &base,
        "q2",
        "<axis xyz=\"0 0 1\"/>",
        "<axis xyz=\"1e308 1e308 0\"/>",
    );
    let c = urdf::parse(Path::new("a.urdf"), &text, &UrdfOptions::default()).unwrap();
    let z = c.joints[1].origin.r.column(2).into_owned();
    let base_r = b.joints[1].origin.r;
    let want = base_r * nalgebra::Vector3::new(1.0, 1.0, 0.0).normalize();
    assert!((z - want).norm() < 1e-12, "{z} vs {want}");
}

#[test]
fn a_deeply_nested_urdf_is_refused_before_the_parser_recurses() {
    let base = doghi();
    for depth in [100, 100_000] {
        let text = base.replace(
            "</robot>",
            &format!("{}{}</robot>", "<x>".repeat(depth), "</x>".repeat(depth)),
        );
        let e = urdf::parse(Path::new("deep.urdf"), &text, &UrdfOptions::default())
            .unwrap_err()
            .to_string();
        assert_has(&e, &["deep.urdf", "nested at most 64"]);
    }
    // Comments, declarations and self-closing tags do not count.
    let text = base.replace("</robot>", &"<!-- <a><b> --><y/>".repeat(200)) + "</robot>";
    urdf::parse(Path::new("ok.urdf"), &text, &UrdfOptions::default()).unwrap();
}

fn code(args: &[&str]) -> (i32, String) {
    let (c, _, e) = wirecal_code(args);
    (c, e)
}

#[test]
fn physics_and_hardware_values_past_their_physical_range_are_refused_before_the_run() {
    let out = scratch("hostile-physics");
    let o = out.join("o");
    let o = o.to_str().unwrap();
    for (set, needles) in [
        ("physics.hold_time=1e7", &["physics.hold_time", "60 s"][..]),
        (
            "physics.max_joint_speed=1e-12",
            &["physics.max_joint_speed", "rad/s"],
        ),
        ("physics.dt=1e-12", &["physics.dt", "1e-5 s"]),
        (
            "physics.joint_repeatability=[1e3,0,0,0,0,0]",
            &["joint_repeatability[0]", "rad"],
        ),
        (
            "physics.lost_motion=[1,0,0,0,0,0]",
            &["lost_motion[0]", "rad"],
        ),
        (
            "identification.noise_mm=1e308",
            &["identification.noise_mm", "100 mm"],
        ),
        (
            "rig.hardware.drum_radius=1e-300",
            &["drum_radius", "per count", "1e-9 m"],
        ),
        ("rig.hardware.sample_noise=1e9", &["sample_noise", "m"]),
        ("rig.hardware.gain_sigma=10", &["gain_sigma"]),
        ("name=\"\"", &["name", "plain folder name"]),
        ("name=\"../up\"", &["name", "plain folder name"]),
    ] {
        let (c, e) = code(&["run", "--quick", "--set", set, "--out", o]);
        assert_eq!(c, 2, "{set}: {e}");
        assert_has(&e, needles);
        assert!(!Path::new(o).exists(), "{set}: wrote {o}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn predict_refuses_what_run_refuses_and_a_tracker_it_does_not_model() {
    let out = scratch("hostile-predict");
    let o: PathBuf = out.join("p");
    let o = o.to_str().unwrap();
    let mut args = vec!["predict", "--map-points", "5", "--out", o];
    let cases: [(&[&str], i32, &[&str]); 4] = [
        (
            &[
                "--set",
                "poses.count=1",
                "--set",
                "identification.splits=[1]",
            ],
            4,
            &["exact", "no more than"],
        ),
        (
            &[
                "--set",
                "poses.count=7",
                "--set",
                "identification.splits=[7]",
            ],
            4,
            &["exact"],
        ),
        (
            &[
                "--set",
                "rig.asset=\"tracker\"",
                "--set",
                "rig.compensation=\"none\"",
            ],
            2,
            &["tracker", "not predicted"],
        ),
        (&["--compensation-residual-mm", "1e300"], 2, &["100 mm"]),
    ];
    for (more, want, needles) in cases {
        args.truncate(5);
        args.extend(more);
        let (c, e) = code(&args);
        assert_eq!(c, want, "{more:?}: {e}");
        assert_has(&e, needles);
    }
    // Counts are bounded by the flags' parsers.
    for more in [["--map-points", "100000"], ["--trials", "1000000000"]] {
        let (c, e) = code(&["predict", more[0], more[1], "--out", o]);
        assert_eq!(c, 2, "{more:?}: {e}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn correct_and_import_never_overwrite_their_input_and_correct_bounds_joint_targets() {
    let dir = scratch("hostile-in-place");
    let doghi = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/doghi.urdf");
    let doghi = doghi.to_str().unwrap();
    let t = dir.join("t.csv");
    let text = "q1,q2,q3,q4,q5,q6\n0.1,-0.3,0.4,0.2,0.5,0.1\n";
    std::fs::write(&t, text).unwrap();
    let t = t.to_str().unwrap();
    let (c, e) = code(&["correct", t, "--robot", doghi, "--nominal", doghi, "-o", t]);
    assert_eq!(c, 2, "{e}");
    assert_has(&e, &["output other than the input"]);
    assert_eq!(std::fs::read_to_string(t).unwrap(), text);
    let (c, e) = code(&["import", t, "-o", t]);
    assert_eq!(c, 2, "{e}");
    assert_eq!(std::fs::read_to_string(t).unwrap(), text);
    // q1 = 1e20 rad: refused by line, not handed to the inverse kinematics.
    let huge = dir.join("huge.csv");
    std::fs::write(&huge, "q1,q2,q3,q4,q5,q6\n1e20,0,0,0,0,0\n").unwrap();
    let o = dir.join("o.csv");
    let (c, e) = code(&[
        "correct",
        huge.to_str().unwrap(),
        "--robot",
        doghi,
        "--nominal",
        doghi,
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 2, "{e}");
    assert_has(&e, &["huge.csv", "line 2", "±100 rad"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
