//! Rig layouts: the synthesised isotropic layout against a finite-difference
//! Jacobian, the asset round trip, the portal generator, `design-rig compare`.

use crate::fixtures::{self, model, robot, scratch, wirecal};
use nalgebra::{DMatrix, Matrix6};
use wirecal::design::layout::Isotropy;
use wirecal::design::layout::isotropic::{self, IsotropicSpec};
use wirecal::design::layout::portal::{self, PortalSpec};
use wirecal::kinematics;
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::rig_toml as asset;
use wirecal::study::layout_comparison::{self, CompareOptions, LayoutSpec};

/// `JᵀJ` of the wire lengths with respect to the gripper-frame errors
/// (`a7 b7 c7 α7 β7 γ7` for a six-joint arm) at nominal (small translations and rotations of the
/// gripper about its own origin, in its own axes), by central differences of
/// the model's wire lengths: independent of the layout module's Jacobian.
fn jtj_by_differences(model: &Model, q: &[f64]) -> Matrix6<f64> {
    let x0 = model.nominal_params();
    let g = model.layout().gripper_frame();
    let n = model.n_sensors();
    let central = |c: usize, h: f64| {
        let mut xp = x0.clone();
        let mut xm = x0.clone();
        xp[g + c] += h;
        xm[g + c] -= h;
        let (lp, lm) = (
            kinematics::distances(model, &xp, q),
            kinematics::distances(model, &xm, q),
        );
        (0..n)
            .map(|i| (lp[i] - lm[i]) / (2.0 * h))
            .collect::<Vec<f64>>()
    };
    // Richardson extrapolation of two central differences: O(h⁴) truncation,
    // with a step large enough that rounding stays near 1e-13.
    let h = 1e-3;
    let mut jac = DMatrix::zeros(n, 6);
    for c in 0..6 {
        let (d1, d2) = (central(c, h), central(c, h / 2.0));
        for i in 0..n {
            jac[(i, c)] = (4.0 * d2[i] - d1[i]) / 3.0;
        }
    }
    let m = jac.transpose() * jac;
    Matrix6::from_fn(|a, b| m[(a, b)])
}

fn assert_isotropic(m: &Matrix6<f64>, j: f64, jp: f64, tol: f64) {
    for a in 0..6 {
        for b in 0..6 {
            let want = match (a == b, a < 3) {
                (true, true) => j,
                (true, false) => jp,
                _ => 0.0,
            };
            let scale = match (a < 3, b < 3) {
                (true, true) => j,
                (false, false) => jp,
                _ => (j * jp).sqrt(),
            };
            let dev = (m[(a, b)] - want).abs() / scale;
            assert!(
                dev < tol,
                "JᵀJ[{a}][{b}] = {:e}, expected {want:e} (relative deviation {dev:e})\n{m}",
                m[(a, b)]
            );
        }
    }
}

/// The isotropic synthesis for a seven-joint arm (the FR3 at the pose of
/// assets/rigs/fr3-isotropic.toml): isotropic by the finite differences
/// above, a home of seven angles and a workspace about it by the rule for
/// arms of other than six joints; a pose of the wrong length is refused
/// naming both counts, and so is a portal's.
#[test]
fn a_seven_joint_arm_gets_an_isotropic_layout_and_poses_of_its_length() {
    let robot = wirecal::model::Robot::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/fr3.toml"
    ))
    .unwrap();
    let spec = IsotropicSpec {
        name: "fr3-isotropic".into(),
        pose_deg: vec![0.0, 0.0, 0.0, -120.0, 0.0, 210.0, 45.0],
        distance: 1.0,
        min_z: Some(0.0),
        ..IsotropicSpec::default()
    };
    let syn = isotropic::synthesise(&robot, &spec).unwrap();
    let rig = asset::parse(std::path::Path::new("fr3.toml"), &syn.text).unwrap();
    assert_eq!(rig.home.len(), 7);
    let deg: Vec<(f64, f64)> = rig
        .workspace
        .iter()
        .map(|(a, b)| (a.to_degrees(), b.to_degrees()))
        .collect();
    for (j, (lo, hi)) in deg.iter().enumerate() {
        let half = if j >= 4 { 35.0 } else { 20.0 };
        let q = spec.pose_deg[j];
        assert!(
            (lo - (q - half)).abs() < 1e-9 && (hi - (q + half)).abs() < 1e-9,
            "joint {}: {lo}..{hi}",
            j + 1
        );
    }
    let home = rig.home;
    let model = Model::try_new(robot.clone(), rig).unwrap();
    let rho2 = spec.radius * spec.radius;
    assert_isotropic(&jtj_by_differences(&model, &home), 2.0, rho2, 1e-10);
    // The committed asset is this synthesis, as generated.
    let shipped = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/rigs/fr3-isotropic.toml"
    ))
    .unwrap();
    assert!(shipped.ends_with(&syn.text));
    let six = IsotropicSpec {
        pose_deg: vec![0.0; 6],
        ..spec.clone()
    };
    let e = isotropic::synthesise(&robot, &six).unwrap_err().to_string();
    assert!(
        e.contains("pose: expected 7 joint values (one per joint of robot `fr3`), found 6"),
        "{e}"
    );
    let e = portal::generate(&robot, &PortalSpec::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected 7 joint values"), "{e}");
}

#[test]
fn synthesised_isotropic_layout_is_isotropic_by_finite_differences() {
    let robot = robot();
    for spec in [
        IsotropicSpec::default(),
        IsotropicSpec {
            pose_deg: vec![8.0, 5.0, -5.0, 15.0, -8.0, 30.0],
            distance: 1.35,
            radius: 0.12,
            ..IsotropicSpec::default()
        },
    ] {
        let syn = isotropic::synthesise(&robot, &spec).unwrap();
        // The asset as written, read back, is what the model sees.
        let rig = asset::parse(std::path::Path::new("synth.toml"), &syn.text).unwrap();
        let q = rig.home;
        let model = Model::new(robot.clone(), rig);
        let m = jtj_by_differences(&model, &q);
        let rho2 = spec.radius * spec.radius;
        assert_isotropic(&m, 2.0, rho2, 1e-10);
        // The closed form's own figures agree.
        assert!(
            (syn.isotropy.j - 2.0).abs() < 1e-13,
            "j = {}",
            syn.isotropy.j
        );
        assert!(
            (syn.isotropy.j_prime - rho2).abs() < 1e-13 * rho2,
            "j′ = {}",
            syn.isotropy.j_prime
        );
        assert!(
            syn.isotropy.residual < 1e-13,
            "residual {}",
            syn.isotropy.residual
        );
        assert!((syn.isotropy.condition - 1.0).abs() < 1e-9);
        // Every nozzle is on the frame plane, every wire in range, three gripper points in pairs.
        assert!(
            model
                .rig()
                .ground
                .iter()
                .all(|b| (b.xyz.x - spec.distance).abs() < 1e-12)
        );
        assert!(
            model
                .l0()
                .iter()
                .all(|&l| l > spec.range.0 && l < spec.range.1)
        );
        assert_eq!(model.rig().gripper.len(), 3);
        // The module's own gripper frame is the model's.
        let tool = kinematics::tool_frame(&model, &model.nominal_params(), &q);
        let mine = model.robot().nominal_tool(&q);
        assert!((tool.p - mine.p).norm() < 1e-14 && (tool.r - mine.r).abs().max() < 1e-14);
    }
}

#[test]
fn the_shipped_isotropic_asset_is_close_to_isotropic_and_the_check_sees_the_difference() {
    // Its header: JᵀJ = diag(2.004, 1.998, 1.998, 1.002, 1.002, 1.002) with
    // rotations per 0.10 m at the shared points, and diag(2.011, 1.994, 1.994,
    // 0.999, 1.012, 1.012) with each wire at its eyelet.
    for (name, header) in [
        (
            "isotropic-shared",
            [2.004, 1.998, 1.998, 1.002, 1.002, 1.002],
        ),
        ("isotropic", [2.011, 1.994, 1.994, 0.999, 1.012, 1.012]),
    ] {
        let rig = Rig::load(name).unwrap();
        let iso = Isotropy::of(&rig, &robot().nominal_tool(&rig.home));
        let d: Vec<f64> = (0..6)
            .map(|a| iso.jtj[a][a] / if a < 3 { 1.0 } else { 0.01 })
            .collect();
        for (got, want) in d.iter().zip(header) {
            assert!((got - want).abs() < 2e-3, "{name}: diagonal {d:?}");
        }
        assert!(
            iso.residual > 1e-3 && iso.residual < 0.1,
            "{name}: residual {}",
            iso.residual
        );
    }
}

#[test]
fn generated_assets_read_back_identically() {
    let robot = robot();
    let syn = isotropic::synthesise(&robot, &IsotropicSpec::default()).unwrap();
    let (portal, portal_text) = portal::generate(&robot, &PortalSpec::default()).unwrap();
    let mut rigs = vec![(syn.rig.clone(), syn.text.clone()), (portal, portal_text)];
    for name in ["isotropic", "portal"] {
        let rig = Rig::load(name).unwrap();
        let text = asset::to_toml(&rig, "a header\nof two lines").unwrap();
        rigs.push((rig, text));
    }
    let mut shapes = Vec::new();
    for (rig, text) in rigs {
        let back = asset::parse(std::path::Path::new("back.toml"), &text).unwrap();
        fixtures::assert_same_rig(&back, &rig);
        assert!(text.starts_with("# "), "no comment header:\n{text}");
        shapes.push(back.structure.len());
    }
    // The support structures' shapes: synthesised and shipped isotropic 4, portals 3.
    assert_eq!(shapes, [4, 3, 4, 3]);
}

#[test]
fn a_generated_asset_serves_a_scenario() {
    let dir = scratch("layout-scenario");
    let syn = isotropic::synthesise(&robot(), &IsotropicSpec::default()).unwrap();
    std::fs::write(dir.join("synth.toml"), &syn.text).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, "name = \"s\"\n[rig]\nasset = \"synth.toml\"\n").unwrap();
    let loaded = wirecal::study::scenario::load(Some(&path), &[], None).unwrap();
    let model = wirecal::study::pipeline::model(&loaded, &loaded.scenario.rig).unwrap();
    assert_eq!(model.rig().ground, syn.rig.ground);
    assert_eq!(model.n_sensors(), 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_portal_generator_reproduces_the_shipped_portal_nozzles_and_frame() {
    let robot = robot();
    let shipped = Rig::load("portal").unwrap();
    let (rig, _) = portal::generate(&robot, &PortalSpec::default()).unwrap();
    for (a, b) in rig.ground.iter().zip(&shipped.ground) {
        assert!((a.xyz - b.xyz).norm() < 1e-12, "{a:?} vs {b:?}");
    }
    assert_eq!(rig.structure.len(), shipped.structure.len());
    for (a, b) in rig.structure.iter().zip(&shipped.structure) {
        let (
            wirecal::model::Shape::Cuboid {
                center: ca,
                half_extents: ha,
            },
            wirecal::model::Shape::Cuboid {
                center: cb,
                half_extents: hb,
            },
        ) = (a, b)
        else {
            panic!("expected cuboids");
        };
        for k in 0..3 {
            assert!(
                (ca[k] - cb[k]).abs() < 1e-12 && (ha[k] - hb[k]).abs() < 1e-12,
                "{a:?} vs {b:?}"
            );
        }
    }
    // Each wire end sits at the cross radius, on the side facing its nozzle at home.
    let tool = robot.nominal_tool(&rig.home);
    for s in &rig.sensors {
        let g = &rig.gripper[s.gripper].xyz;
        assert!((g.norm() - 0.10).abs() < 1e-12);
        let toward = rig.ground[s.ground].xyz - tool.p;
        assert!((tool.r * g).dot(&toward) > 0.0);
    }
    // Fewer sensors: the first N of the six.
    for n in 1..=6 {
        let (few, _) = portal::generate(
            &robot,
            &PortalSpec {
                sensors: n,
                ..PortalSpec::default()
            },
        )
        .unwrap();
        let cut = rig.with_sensors(n).unwrap();
        assert_eq!(few.ground, cut.ground);
        assert_eq!(few.gripper, cut.gripper);
    }
}

#[test]
fn impossible_constraints_are_errors_that_say_why() {
    let robot = robot();
    let e = isotropic::synthesise(
        &robot,
        &IsotropicSpec {
            max_width: Some(1.0),
            ..IsotropicSpec::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("smallest frame") && e.contains("max_width"),
        "{e}"
    );
    let e = isotropic::synthesise(
        &robot,
        &IsotropicSpec {
            distance: 3.0,
            ..IsotropicSpec::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("within the range"), "{e}");
    let e = isotropic::synthesise(
        &robot,
        &IsotropicSpec {
            radius: -0.1,
            ..IsotropicSpec::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("radius"), "{e}");
    let e = portal::generate(
        &robot,
        &PortalSpec {
            sensors: 7,
            ..PortalSpec::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("1..=6"), "{e}");
    for (token, says) in [
        ("gen:cube", "gen:isotropic or gen:portal"),
        ("gen:isotropic,distance=far", "expected a number"),
        ("gen:portal,depth=2", "unknown key `depth`"),
        ("portal@x", "NAME@N"),
    ] {
        let e = LayoutSpec::parse(token).unwrap_err().to_string();
        assert!(e.contains(says), "{token}: {e}");
    }
}

#[test]
fn design_compare_writes_observability_and_calibration_figures() {
    let dir = scratch("layout-compare");
    let specs: Vec<LayoutSpec> = ["gen:isotropic", "gen:portal,sensors=4"]
        .iter()
        .map(|t| LayoutSpec::parse(t).unwrap())
        .collect();
    let options = CompareOptions {
        poses: 16,
        calibration_poses: 12,
        ideal: true,
        ..CompareOptions::default()
    };
    let (report, _) = layout_comparison::compare(&specs, &options, &dir).unwrap();
    assert_eq!(report.layouts.len(), 2);
    let (iso, portal) = (&report.layouts[0], &report.layouts[1]);
    assert!(iso.home_isotropy.residual < 1e-13);
    assert_eq!(portal.sensors, 4);
    // The rank against an independent computation on the same poses: the
    // SVD of a central-difference Jacobian of the readings (unit columns),
    // and the documented count, parameters − 12 (docs/identifiability.md).
    let model = model(dir.join("rigs/portal-gen.toml").to_str().unwrap(), None);
    let seed = wirecal::seeds::Seeds::from_master(options.seed).poses;
    let set = wirecal::model::poses::uniform(&model.rig().workspace, options.poses, seed);
    let x = model.nominal_params();
    let readings = |x: &nalgebra::DVector<f64>| -> Vec<f64> {
        set.iter()
            .flat_map(|q| kinematics::readings(&model, x, q))
            .collect()
    };
    let h = 1e-6;
    let mut jac = DMatrix::zeros(set.len() * model.n_sensors(), x.len());
    for c in 0..x.len() {
        let (mut up, mut down) = (x.clone(), x.clone());
        up[c] += h;
        down[c] -= h;
        let (ru, rd) = (readings(&up), readings(&down));
        let mut col = jac.column_mut(c);
        for (i, (u, d)) in ru.iter().zip(&rd).enumerate() {
            col[i] = (u - d) / (2.0 * h);
        }
        let n = col.norm();
        col /= n;
    }
    let mut sv: Vec<f64> = jac.singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let rank = sv.iter().filter(|s| **s > 1e-6 * sv[0]).count();
    // Measured: the last identifiable σ/σ1 5.5e-4, the first null one 2.0e-10.
    println!(
        "rank {rank} of {}: σ_r/σ1 {:e}, σ_r+1/σ1 {:e}",
        x.len(),
        sv[rank - 1] / sv[0],
        sv[rank] / sv[0]
    );
    assert!(sv[rank - 1] > 1e5 * sv[rank], "no clear gap: {sv:?}");
    assert_eq!(rank, x.len() - 12);
    assert_eq!(portal.observability.rank, rank);
    // Noise-free bench: calibration brings E_T on the calibration set to rounding.
    for l in &report.layouts {
        let c = &l.calibration;
        assert_eq!(c.trials, 1);
        assert!(
            c.e_t_calibration_after.mean < 1e-8,
            "{}: {:?}",
            l.label,
            c.e_t_calibration_after
        );
        assert!(c.e_t_control_before.mean > 1e-4);
    }
    for f in [
        "design.json",
        "design.md",
        "design-scenario.toml",
        "rigs/isotropic-synth.toml",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let md = std::fs::read_to_string(dir.join("design.md")).unwrap();
    assert!(md.contains("| rank (identifiable) |"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_design_rig_commands_write_assets_and_refuse_impossible_frames() {
    let dir = scratch("layout-cli");
    let file = dir.join("iso.toml");
    let (ok, stdout, stderr) = wirecal(&[
        "design-rig",
        "isotropic",
        "--distance",
        "1.3",
        "--pose=0,5,-5,0,0,10",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}{stderr}");
    assert!(stdout.contains("j = 2.000000000000"), "{stdout}");
    let rig = Rig::load(file.to_str().unwrap()).unwrap();
    assert_eq!(rig.home[1], 5f64.to_radians());
    let never = dir.join("never.toml");
    let (ok, _, stderr) = wirecal(&[
        "design-rig",
        "isotropic",
        "--max-height",
        "0.5",
        "--out",
        never.to_str().unwrap(),
    ]);
    assert!(!ok && stderr.contains("max_height"), "{stderr}");
    assert!(!dir.join("never.toml").exists());
    let file = dir.join("portal.toml");
    let (ok, _, stderr) = wirecal(&[
        "design-rig",
        "portal",
        "--sensors",
        "3",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(Rig::load(file.to_str().unwrap()).unwrap().sensors.len(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The synthesised workspace is the shipped rigs' sub-ranges about the pose
/// (it was about zero, which sent a UR5e facing away from its frame), and the
/// shipped UR5e rig is exactly what its header's command writes.
#[test]
fn isotropic_workspace_is_about_the_pose_and_the_ur5e_rig_is_its_synthesis() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let ur5e =
        wirecal::model::urdf::load(&dir.join("assets/robots/ur5e.urdf"), &Default::default())
            .unwrap();
    let pose_deg: Vec<f64> = vec![180.0, -90.0, 90.0, -180.0, -90.0, 0.0];
    let syn = isotropic::synthesise(
        &ur5e,
        &IsotropicSpec {
            name: "ur5e-isotropic".into(),
            pose_deg: pose_deg.clone(),
            distance: 1.0,
            min_z: Some(0.0),
            ..IsotropicSpec::default()
        },
    )
    .unwrap();
    let shipped = Rig::load(
        dir.join("assets/rigs/ur5e-isotropic.toml")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    // The DOGHI rig's sub-ranges, whose home is zero, moved to the pose.
    let doghi = Rig::load("isotropic").unwrap();
    for (j, deg) in pose_deg.iter().enumerate() {
        let q = deg.to_radians();
        let want = (q + doghi.workspace[j].0, q + doghi.workspace[j].1);
        for got in [syn.rig.workspace[j], shipped.workspace[j]] {
            assert!(
                (got.0 - want.0).abs() < 1e-12 && (got.1 - want.1).abs() < 1e-12,
                "joint {j}: {got:?}, expected {want:?}"
            );
            assert!(got.0 < q && q < got.1);
        }
    }
    assert_eq!(shipped.home, syn.rig.home);
    let xyz = |r: &Rig| {
        r.ground
            .iter()
            .chain(&r.gripper)
            .map(|p| p.xyz)
            .collect::<Vec<_>>()
    };
    assert_eq!(xyz(&shipped), xyz(&syn.rig));
    assert_eq!(shipped.structure, syn.rig.structure);
}

/// What still takes a six-joint arm only says so on the seven-joint FR3
/// (exit 2, naming the robot) instead of failing inside: `import` of a
/// CSV, of six angles or of seven (`predict` and `plan-poses` take any
/// joint count: tests/it/predict.rs, tests/it/plan.rs).
#[test]
fn six_joint_only_commands_refuse_a_seven_joint_arm_naming_it() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = scratch("import-fr3");
    for (name, header, row) in [
        (
            "six",
            "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg",
            "0,0,0,-120,0,210",
        ),
        (
            "seven",
            "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg",
            "0,0,0,-120,0,210,45",
        ),
    ] {
        let csv = dir.join(format!("{name}.csv"));
        std::fs::write(
            &csv,
            format!("t_s,{header},c1,c2,c3,c4,c5,c6\n0,{row},0,0,0,0,0,0\n"),
        )
        .unwrap();
        let out = dir.join(format!("{name}.mcap"));
        let (code, _, stderr) = fixtures::wirecal_code(&[
            "import",
            csv.to_str().unwrap(),
            "--robot",
            &format!("{root}/assets/robots/fr3.toml"),
            "--rig",
            &format!("{root}/assets/rigs/fr3-isotropic.toml"),
            "--output",
            out.to_str().unwrap(),
        ]);
        // Import reads the robot's seven angles; six are refused naming the file and column.
        if name == "seven" {
            assert_eq!(code, 0, "{name}: {stderr}");
            assert!(out.exists(), "{name}: the log written");
            continue;
        }
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(
            stderr
                .contains("six.csv: line 1, column 8: expected header column `q7_deg`, found `c1`")
                && stderr.contains("robot `fr3` has 7 joints, the header 6 joint columns"),
            "{name}: {stderr}"
        );
        assert!(!out.exists(), "{name}: no log written");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
