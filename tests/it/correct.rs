//! `correct`: the corrected angles put the calibrated robot's tool where the
//! nominal robot's would be (checked by the forward kinematics), an
//! unreachable target is reported by row with its reason, and the command
//! writes the CSV a user reads.

use crate::fixtures::{model, scratch, wirecal};
use rand::{RngExt, SeedableRng};
use wirecal::kinematics::{
    self,
    correct::{self, Corrected, Target},
};
use wirecal::model::Model;
use wirecal::report::export;

#[test]
fn corrected_angles_reach_the_nominal_tool_pose_on_the_calibrated_robot() {
    let nominal = model("isotropic", None);
    let mut rng = rand::rngs::StdRng::seed_from_u64(8);
    let mut x = nominal.nominal_params();
    for i in 0..wirecal::model::ROBOT_PARAMS {
        x[i] += rng.random_range(-2e-3..2e-3);
    }
    let calibrated = Model::new(export::calibrated_robot(&nominal, &x), nominal.rig.clone());
    let ranges = nominal.robot.ranges();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q: [f64; 6] = std::array::from_fn(|j| {
            let (lo, hi) = ranges[j];
            rng.random_range(lo + 0.3 * (hi - lo)..hi - 0.3 * (hi - lo))
        });
        let want = kinematics::tool_frame(&nominal, &nominal.nominal_params(), &q);
        let Corrected::Reached(qc) = correct::correct(&calibrated, &nominal, &Target::Joints(q))
        else {
            panic!("{q:?} unreachable");
        };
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
        correct::correct(&calibrated, &nominal, &far),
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
    assert!(lines[1].starts_with("1,ok,"), "{text}");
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
