//! `correct`: the corrected angles put the calibrated robot's tool where the
//! nominal robot's would be (checked by the forward kinematics), a
//! correction past the bound is refused with its reason and its size unless
//! forced, an unreachable target is reported by row with its reason, and the
//! command writes the CSV a user reads.

use crate::fixtures::{model, scratch, wirecal};
use rand::{RngExt, SeedableRng};
use wirecal::kinematics::{
    self,
    correct::{self, Corrected, Target},
};
use wirecal::model::Model;
use wirecal::report::export;

/// The nominal robot's parameters each moved by up to ±`size` (m or rad),
/// and the calibrated robot they make.
fn calibrated(
    nominal: &Model,
    rng: &mut rand::rngs::StdRng,
    size: f64,
) -> (nalgebra::DVector<f64>, Model) {
    let mut x = nominal.nominal_params();
    for i in 0..wirecal::model::ROBOT_PARAMS {
        x[i] += rng.random_range(-size..size);
    }
    let robot = Model::new(
        wirecal::model::calibrated::robot(nominal, &x),
        nominal.rig().clone(),
    );
    (x, robot)
}

#[test]
fn corrected_angles_reach_the_nominal_tool_pose_on_the_calibrated_robot() {
    let nominal = model("isotropic", None);
    let mut rng = rand::rngs::StdRng::seed_from_u64(8);
    let (x, calibrated) = calibrated(&nominal, &mut rng, 2e-3);
    let ranges = nominal.robot().ranges();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q: [f64; 6] = std::array::from_fn(|j| {
            let (lo, hi) = ranges[j];
            rng.random_range(lo + 0.3 * (hi - lo)..hi - 0.3 * (hi - lo))
        });
        let want = kinematics::tool_frame(&nominal, &nominal.nominal_params(), &q);
        let Corrected::Reached(c) =
            correct::correct(&calibrated, &nominal, &Target::Joints(q.into()), None)
        else {
            panic!("{q:?} unreachable");
        };
        let qc = c.q;
        // Independent check: the truth-side model (nominal + x) at the corrected angles.
        let got = kinematics::tool_frame(&nominal, &x, &qc);
        worst = worst.max((got.p - want.p).norm());
        assert!(
            qc.iter().zip(&q).any(|(a, b)| (a - b).abs() > 1e-6),
            "no correction at all"
        );
    }
    println!("corrected targets: worst tool position error {worst:e} m");
    assert!(worst < 1e-10, "{worst:e}");
    // Beyond q2's range and out of reach: reported, not dropped.
    let far = Target::Tool(wirecal::model::frame::Frame {
        r: nalgebra::Matrix3::identity(),
        p: nalgebra::Vector3::new(5.0, 0.0, 0.0),
    });
    assert!(matches!(
        correct::correct(&calibrated, &nominal, &far, None),
        Corrected::Unreachable(_)
    ));
}

#[test]
fn the_correct_command_writes_one_row_per_target_and_names_the_unreachable() {
    let dir = scratch("correct");
    let targets = dir.join("targets.csv");
    // The second target puts q2 far outside its range [-80°, 44°].
    std::fs::write(
        &targets,
        "q1,q2,q3,q4,q5,q6\n0.1,-0.3,0.2,0.4,0.5,0.6\n0.1,2.5,0.2,0.4,0.5,0.6\n",
    )
    .unwrap();
    let out = dir.join("corrected.csv");
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/doghi.urdf");
    let (ok, _, err) = wirecal(&[
        "correct",
        targets.to_str().unwrap(),
        "--robot",
        urdf,
        "--nominal",
        "doghi",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("target 2 (line 3): unreachable") && err.contains("q2"),
        "{err}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(lines[0].ends_with(",joint_deg,tool_mm,reason"), "{text}");
    assert!(lines[1].starts_with("1,ok,"), "{text}");
    // The same robot: nothing to correct.
    assert!(lines[1].ends_with(",0.0,0.0,"), "{text}");
    assert!(lines[2].starts_with("2,unreachable,"), "{text}");
    let refused = |csv: &str| {
        std::fs::write(&targets, csv).unwrap();
        let (ok, _, err) = wirecal(&[
            "correct",
            targets.to_str().unwrap(),
            "--robot",
            "doghi",
            "--nominal",
            "doghi",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(!ok);
        err
    };
    let err = refused("q1,q2,q3,q4,q5,q6\n0,0,x,0,0,0\n");
    assert!(
        err.contains("targets.csv") && err.contains("line 2, column q3"),
        "{err}"
    );
    // Comment and blank lines are skipped and counted: the place is the
    // file's own line.
    let err = refused("# targets\nq1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n\n# the second\n0,0,x,0,0,0\n");
    assert!(err.contains("line 6, column q3"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A robot whose first joint sits 30 mm off the nominal one: every tool pose
/// of the nominal robot needs a correction of about that much.
fn shifted(nominal: &Model) -> nalgebra::DVector<f64> {
    let mut x = nominal.nominal_params();
    x[nominal.index_of("a1").unwrap()] += 30e-3;
    x
}

#[test]
fn a_correction_past_the_bound_is_refused_with_its_size_unless_forced() {
    let nominal = model("isotropic", None);
    let x = shifted(&nominal);
    let calibrated = Model::new(
        wirecal::model::calibrated::robot(&nominal, &x),
        nominal.rig().clone(),
    );
    let q = [0.1, -0.2, 0.1, 0.3, 0.4, -0.2];
    let target = Target::Joints(q.into());
    let bound = correct::Bound::default();
    assert_eq!(
        (bound.joint.to_degrees(), bound.tool),
        (2.0, 10e-3),
        "the documented default"
    );
    let Corrected::Refused(c, why) = correct::correct(&calibrated, &nominal, &target, Some(&bound))
    else {
        panic!("not refused");
    };
    assert!(
        why.contains("beyond the bound") && why.contains("10 mm"),
        "{why}"
    );
    // Its size, computed here on the calibrated parameters (not its asset).
    let (from, to) = (
        kinematics::tool_frame(&nominal, &x, &q),
        kinematics::tool_frame(&nominal, &x, &c.q),
    );
    assert!((c.tool - (to.p - from.p).norm()).abs() < 1e-12);
    let turned = q
        .iter()
        .zip(&c.q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!((c.joint - turned).abs() < 1e-12);
    assert!(c.tool > 25e-3 && c.tool < 35e-3, "{c:?}");
    assert!(why.contains(&format!("{:.3} mm", c.tool * 1e3)), "{why}");
    // Forced: the same angles, made.
    let Corrected::Reached(forced) = correct::correct(&calibrated, &nominal, &target, None) else {
        panic!("forced and not reached");
    };
    assert_eq!(forced, c);
    // A looser bound lets it through; the summary names the largest one.
    let loose = correct::Bound {
        joint: 10f64.to_radians(),
        tool: 0.1,
    };
    let results = vec![
        correct::correct(&calibrated, &nominal, &target, Some(&loose)),
        correct::correct(&calibrated, &nominal, &target, Some(&bound)),
    ];
    assert!(matches!(results[0], Corrected::Reached(_)));
    let list = vec![(2, target.clone()), (3, target)];
    let lines = correct::summary(&results, &list, &calibrated);
    println!("{}", lines.join("\n"));
    assert!(
        lines[0].starts_with("target 2 (line 3): refused"),
        "{lines:?}"
    );
    let last = lines.last().unwrap();
    assert!(
        last.starts_with("corrected 1 of 2 targets (1 refused, 0 unreachable)")
            && last.contains(&format!(
                "moves the tool by {:.3} mm (target 1)",
                results[0].correction().unwrap().tool * 1e3
            )),
        "{last}"
    );
}

#[test]
fn the_correct_command_refuses_past_its_bound_and_corrects_with_force() {
    let dir = scratch("correct-bound");
    let nominal = model("isotropic", None);
    let robot = dir.join("shifted.toml");
    std::fs::write(
        &robot,
        export::robot_toml(
            &wirecal::model::calibrated::robot(&nominal, &shifted(&nominal)),
            "joint 1 moved by 30 mm",
        ),
    )
    .unwrap();
    let targets = dir.join("targets.csv");
    std::fs::write(&targets, "q1,q2,q3,q4,q5,q6\n0.1,-0.2,0.1,0.3,0.4,-0.2\n").unwrap();
    let out = dir.join("corrected.csv");
    let run = |more: &[&str]| {
        let mut args = vec![
            "correct",
            targets.to_str().unwrap(),
            "--robot",
            robot.to_str().unwrap(),
            "--nominal",
            "doghi",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(more);
        let (ok, _, err) = wirecal(&args);
        assert!(ok, "{err}");
        (err, std::fs::read_to_string(&out).unwrap())
    };
    let (err, csv) = run(&[]);
    assert!(
        err.contains("target 1 (line 2): refused (--force") && err.contains("beyond the bound"),
        "{err}"
    );
    let row = csv.lines().nth(1).unwrap();
    assert!(row.starts_with("1,refused,,,,,,,"), "{csv}");
    let tool_mm: f64 = row.split(',').nth(9).unwrap().parse().unwrap();
    assert!(tool_mm > 25.0 && tool_mm < 35.0, "{row}");
    let (err, csv) = run(&["--force"]);
    assert!(
        err.contains("corrected 1 of 1 targets") && err.contains("--force"),
        "{err}"
    );
    assert!(csv.lines().nth(1).unwrap().starts_with("1,ok,"), "{csv}");
    let (_, csv) = run(&["--max-tool-mm", "50", "--max-joint-deg", "5"]);
    assert!(csv.lines().nth(1).unwrap().starts_with("1,ok,"), "{csv}");
    let (ok, _, err) = wirecal(&[
        "correct",
        targets.to_str().unwrap(),
        "--robot",
        "doghi",
        "--nominal",
        "doghi",
        "--max-tool-mm=-1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--max-tool-mm: expected a positive bound"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// At the zero pose (q5 = 0, the wrist's singularity) the exact correction
/// of a calibrated wrist turns q4 and q6 by tens of degrees; the damped one
/// stays within half a degree, puts the tool's position where the nominal
/// robot's is, and reports the rotation it leaves, as the forward
/// kinematics measure it.
/// The correction of joint target `q` within `bound`, which must be reached.
fn reached(
    calibrated: &Model,
    nominal: &Model,
    q: [f64; 6],
    bound: &correct::Bound,
) -> correct::Correction {
    match correct::correct(calibrated, nominal, &Target::Joints(q.into()), Some(bound)) {
        Corrected::Reached(c) => c,
        other => panic!("not corrected: {other:?}"),
    }
}

#[test]
fn at_a_wrist_singularity_the_correction_is_damped_and_says_what_it_leaves() {
    let nominal = model("isotropic", None);
    // Joint axes off by up to 0.5 mm / 0.5 mrad, as a calibration finds them.
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (x, calibrated) = calibrated(&nominal, &mut rng, 5e-4);
    let q = [0.0; 6];
    let want = kinematics::tool_frame(&nominal, &nominal.nominal_params(), &q);
    let forced = correct::correct(&calibrated, &nominal, &Target::Joints(q.into()), None);
    let exact = forced.correction().unwrap();
    println!("forced: {exact:?}");
    assert!(exact.joint > 10f64.to_radians(), "{exact:?}");
    let bound = correct::Bound::default();
    let c = reached(&calibrated, &nominal, q, &bound);
    println!("damped: {c:?}");
    assert!(c.joint < 0.5f64.to_radians(), "{c:?}");
    // Independent check: the calibrated geometry (nominal + x) at the angles.
    let got = kinematics::tool_frame(&nominal, &x, &c.q);
    let before = kinematics::tool_frame(&nominal, &x, &q);
    let angle = |a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>| {
        nalgebra::Rotation3::from_matrix_unchecked(a.transpose() * b).angle()
    };
    assert!(
        (got.p - want.p).norm() < 1e-6,
        "{:e}",
        (got.p - want.p).norm()
    );
    assert!((c.left[0] - (got.p - want.p).norm()).abs() < 1e-12);
    assert!((c.left[1] - angle(&got.r, &want.r)).abs() < 1e-9);
    // Position first: the arm's share of the position's correction turns the
    // tool too, and the wrist cannot take it back without a large turn, so
    // the rotation left is of the calibration's own size (mrad), not zero.
    println!(
        "rotation off the nominal pose: {:.3} mrad uncorrected, {:.3} mrad left",
        angle(&before.r, &want.r) * 1e3,
        c.left[1] * 1e3
    );
    assert!(c.left[1] > 1e-4 && c.left[1] < 5e-3);
    assert!(c.damped().unwrap().starts_with("damped: the tool is left"));
}

/// Away from a singularity the damped correction is nearly the exact one:
/// the tool's position where the nominal robot's is to a micrometre, and
/// about a tenth of the rotation the target needed left, as the forward
/// kinematics of the calibrated geometry measure it; under a quarter of the
/// bound the exact one is made.
#[test]
fn away_from_a_singularity_the_damped_correction_is_nearly_the_exact_one() {
    let nominal = model("isotropic", None);
    let mut rng = rand::rngs::StdRng::seed_from_u64(4);
    let (x, calibrated) = calibrated(&nominal, &mut rng, 5e-4);
    let q = [0.3, -0.4, 0.5, 0.2, 1.2, -0.3];
    let want = kinematics::tool_frame(&nominal, &nominal.nominal_params(), &q);
    let forced = correct::correct(&calibrated, &nominal, &Target::Joints(q.into()), None);
    let exact = forced.correction().unwrap();
    assert!(exact.left[0] < 1e-9 && exact.left[1] < 1e-9, "{exact:?}");
    let small = correct::Bound::default();
    assert!(exact.joint < small.joint / 4.0, "{exact:?}");
    let made = correct::correct(
        &calibrated,
        &nominal,
        &Target::Joints(q.into()),
        Some(&small),
    );
    assert_eq!(made.correction(), Some(exact));
    // A bound 4× the exact correction's largest joint turn: the damped one.
    let bound = correct::Bound {
        joint: exact.joint * 3.9,
        tool: 1.0,
    };
    let c = reached(&calibrated, &nominal, q, &bound);
    let angle = |a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>| {
        nalgebra::Rotation3::from_matrix_unchecked(a.transpose() * b).angle()
    };
    let got = kinematics::tool_frame(&nominal, &x, &c.q);
    let before = kinematics::tool_frame(&nominal, &x, &q);
    let (needed, left) = (angle(&before.r, &want.r), angle(&got.r, &want.r));
    println!(
        "position left {:.2e} m; rotation needed {:.3} mrad, left {:.4} mrad; joints moved {:.4}° (exact {:.4}°)",
        (got.p - want.p).norm(),
        needed * 1e3,
        left * 1e3,
        c.joint.to_degrees(),
        exact.joint.to_degrees()
    );
    assert!((got.p - want.p).norm() < 1e-6);
    assert!(needed > 1e-4 && left < 0.15 * needed && c.joint <= exact.joint);
}
