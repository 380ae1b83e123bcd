//! Serial arms of any joint count (issue 32): the identifiable count of
//! wirecal's analysis for 5, 6 and 7 revolute joints and for chains with a
//! prismatic joint on every rig kind against an SVD of a central-difference
//! Jacobian of a forward kinematics written here (homogeneous 4×4 matrices;
//! only the assets' nominal numbers and the parameter names are wirecal's).

use nalgebra::{DMatrix, DVector, Matrix4, Vector3};
use wirecal::identify::{self, Settings};
use wirecal::model::JointKind;
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;
use wirecal::model::Source;
use wirecal::model::frame::Frame;

/// `robot` on `rig`, a rig made for a 6R arm: the encoders zeroed at the
/// rig's home for a 6R arm, at `q = 0` for any other (a six-joint arm with a
/// prismatic joint too: the rig's home gives that joint in degrees).
fn model_on(robot: Robot, rig: Rig) -> Model {
    match robot.joints.len() {
        6 if robot.prismatic_joints().is_empty() => Model::new(robot, rig),
        n => Model::new_at(robot, rig, vec![0.0; n]),
    }
}

fn fr3() -> Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/fr3.toml");
    let src = Source {
        path: path.into(),
        text: std::fs::read_to_string(path).unwrap(),
    };
    Robot::parse_serial(&src).unwrap()
}

/// A UR5e on a linear track (assets/robots/ur5e-track.urdf): its first
/// joint prismatic.
fn ur5e_track() -> Robot {
    serial_urdf("ur5e-track.urdf")
}

/// A URDF asset of assets/robots read as a serial chain.
fn serial_urdf(file: &str) -> Robot {
    let path = format!("{}/assets/robots/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    wirecal::model::urdf::parse_serial(
        std::path::Path::new(&path),
        &text,
        &wirecal::model::urdf::UrdfOptions::default(),
    )
    .unwrap()
}

/// DENSO's HSR065 SCARA (assets/robots/hsr065.urdf): revolute, revolute,
/// prismatic, revolute, every axis parallel.
fn hsr065() -> Robot {
    serial_urdf("hsr065.urdf")
}

/// The DOGHI stand-in with its third joint sliding instead of turning
/// (±0.2 m along the same axis): a prismatic joint mid-chain.
fn doghi_p3() -> Robot {
    let mut r = crate::fixtures::robot();
    r.joints[2].kind = JointKind::Prismatic;
    r.joints[2].range = (-0.2, 0.2);
    r
}

/// The DOGHI stand-in cut to its first five joints (the gripper on the fifth).
fn doghi5() -> Robot {
    let mut r = crate::fixtures::robot();
    r.joints.truncate(5);
    r
}

fn homogeneous(f: &Frame) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&f.r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&f.p);
    m
}

fn trans(x: f64, y: f64, z: f64) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m[(0, 3)] = x;
    m[(1, 3)] = y;
    m[(2, 3)] = z;
    m
}

/// Rotation by `a` about axis 0 (x), 1 (y) or 2 (z).
fn rot(axis: usize, a: f64) -> Matrix4<f64> {
    let (s, c) = a.sin_cos();
    let (i, j) = [(1, 2), (2, 0), (0, 1)][axis];
    let mut m = Matrix4::identity();
    m[(i, i)] = c;
    m[(j, j)] = c;
    m[(i, j)] = -s;
    m[(j, i)] = s;
    m
}

fn point(m: &Matrix4<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    m.fixed_view::<3, 3>(0, 0) * p + m.fixed_view::<3, 1>(0, 3)
}

/// The tool frame at `q` for the parameters `x`, looked up by name:
/// `Π [N_j·Trans(a, b, 0)·Rx(α)·Ry(β)·Rz(q_j)] · N_g·Trans(a, b, c)·Rx·Ry·Rz`,
/// a prismatic joint's factor `N_j·Rx(α)·Ry(β)·Trans(0, 0, d + (1 + scale)·q_j)`.
fn tool(model: &Model, x: &DVector<f64>, q: &[f64]) -> Matrix4<f64> {
    let v = |name: &str| x[model.index_of(name).unwrap_or_else(|| panic!("{name}"))];
    let mut m: Matrix4<f64> = Matrix4::identity();
    for (j, joint) in model.robot().joints.iter().enumerate() {
        let k = j + 1;
        let tilt = rot(0, v(&format!("alpha{k}"))) * rot(1, v(&format!("beta{k}")));
        m *= homogeneous(&joint.origin);
        m = match joint.kind {
            JointKind::Revolute => {
                m * trans(v(&format!("a{k}")), v(&format!("b{k}")), 0.0) * tilt * rot(2, q[j])
            }
            JointKind::Prismatic => {
                let travel = v(&format!("d{k}")) + (1.0 + v(&format!("scale{k}"))) * q[j];
                m * tilt * trans(0.0, 0.0, travel)
            }
        };
    }
    let g = q.len() + 1;
    m * homogeneous(&model.robot().gripper)
        * trans(
            v(&format!("a{g}")),
            v(&format!("b{g}")),
            v(&format!("c{g}")),
        )
        * rot(0, v(&format!("alpha{g}")))
        * rot(1, v(&format!("beta{g}")))
        * rot(2, v(&format!("gamma{g}")))
}

/// The readings at `q` for the parameters `x`, looked up by name, of the tool of [`tool`].
fn readings(model: &Model, x: &DVector<f64>, q: &[f64]) -> Vec<f64> {
    let v = |name: &str| x[model.index_of(name).unwrap_or_else(|| panic!("{name}"))];
    let m = tool(model, x, q);
    let rig = &model.rig();
    let xyz = |p: &str| {
        Vector3::new(
            v(&format!("{p}.x")),
            v(&format!("{p}.y")),
            v(&format!("{p}.z")),
        )
    };
    if let Some(t) = &rig.tracker {
        let tracker = homogeneous(&t.pose)
            * trans(v("T.x"), v("T.y"), v("T.z"))
            * rot(0, v("T.alpha"))
            * rot(1, v("T.beta"))
            * rot(2, v("T.gamma"));
        let inv = tracker.try_inverse().unwrap();
        return rig
            .gripper
            .iter()
            .flat_map(|r| {
                let y = point(&inv, &point(&m, &xyz(&r.name)));
                [y.x, y.y, y.z]
            })
            .collect();
    }
    rig.sensors
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let end = xyz(&rig.gripper[s.gripper].name) + s.eyelet;
            (xyz(&rig.ground[s.ground].name) - point(&m, &end)).norm() - model.l0()[i]
                + v(&format!("dl{}", i + 1))
        })
        .collect()
}

/// Poses spread over the joint ranges (a fixed low-discrepancy sequence).
fn poses(robot: &Robot, count: usize) -> Vec<Vec<f64>> {
    (0..count)
        .map(|k| {
            robot
                .joints
                .iter()
                .enumerate()
                .map(|(j, joint)| {
                    let (lo, hi) = joint.range;
                    let u = ((k + 1) as f64 * (0.618_033_988_75 + 0.1 * j as f64)).fract();
                    lo + (hi - lo) * (0.1 + 0.8 * u)
                })
                .collect()
        })
        .collect()
}

/// The rank of the column-scaled central-difference Jacobian at nominal.
fn independent_rank(model: &Model, poses: &[Vec<f64>]) -> usize {
    let x0 = model.nominal_params();
    let rows = poses.len() * model.n_readings();
    let mut jac = DMatrix::zeros(rows, x0.len());
    let h = 1e-6;
    for c in 0..x0.len() {
        let (mut up, mut down) = (x0.clone(), x0.clone());
        up[c] += h;
        down[c] -= h;
        let col: Vec<f64> = poses
            .iter()
            .flat_map(|q| {
                let (a, b) = (readings(model, &up, q), readings(model, &down, q));
                a.into_iter()
                    .zip(b)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut col = DVector::from_vec(col);
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        }
        jac.set_column(c, &col);
    }
    let sv = jac.singular_values();
    let max = sv.max();
    // The central differences' error (~h² and rounding/h) sits far below 1e-7
    // of the largest singular value, and the structural zeros far below that.
    sv.iter().filter(|&&s| s > 1e-7 * max).count()
}

#[test]
fn identifiable_counts_match_an_independent_svd_for_5_6_7_joints_and_prismatic_on_every_rig_kind() {
    let robots = [
        ("doghi5", doghi5()),
        ("doghi", crate::fixtures::robot()),
        ("fr3", fr3()),
        ("ur5e-track", ur5e_track()),
        ("doghi-p3", doghi_p3()),
        ("hsr065", hsr065()),
    ];
    for rig in ["portal", "isotropic", "tracker"] {
        for (name, robot) in &robots {
            let n = robot.joints.len();
            let model = model_on(robot.clone(), Rig::load(rig).unwrap());
            assert_eq!(model.layout().robot_params(), 4 * n + 6);
            let set = poses(robot, 40);
            let analysis = identify::identifiable(&model, &set, &Settings::default()).unwrap();
            let independent = independent_rank(&model, &set);
            assert_eq!(
                analysis.rank, independent,
                "{name} ({n} joints) on {rig}: wirecal's rank against the finite-difference SVD's"
            );
            assert_eq!(analysis.selected.len(), analysis.rank, "{name} on {rig}");
            // The largest gap in the spectrum is at the rank: no borderline count.
            assert!(analysis.gap > 1e4, "{name} on {rig}: gap {}", analysis.gap);
            let g = n + 1;
            assert!(
                model.index_of(&format!("gamma{g}")).is_some(),
                "{name}: gripper block a{g}..gamma{g}"
            );
            // A prismatic joint's travel offset is named in the null space
            // (the basis found by elimination may mix it into another
            // direction, so only its presence is asserted).
            for (j, joint) in robot.joints.iter().enumerate() {
                if joint.kind != JointKind::Prismatic {
                    continue;
                }
                let d = format!("d{}", j + 1);
                let carried = analysis
                    .null_space
                    .iter()
                    .find(|c| c.terms.iter().any(|(t, _)| *t == d))
                    .unwrap_or_else(|| panic!("{name} on {rig}: {d} in the null space"));
                println!("{name} on {rig}: {carried}");
            }
            println!(
                "{name} ({n} joints) on {rig}: {} of {} parameters",
                analysis.rank,
                model.n_params()
            );
        }
    }
}

#[test]
fn the_6r_model_refuses_seven_joints_and_names_the_key() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/fr3.toml");
    let src = Source {
        path: path.into(),
        text: std::fs::read_to_string(path).unwrap(),
    };
    let e = Robot::parse(&src).unwrap_err().to_string();
    assert!(
        e.contains("joint") && e.contains("expected 6 [[joint]] tables (a 6R arm), found 7"),
        "{e}"
    );
    // Twice FR3's seven joints: past the most the model takes.
    let (head, rest) = src.text.split_once("[[joint]]").unwrap();
    let (joints, gripper) = rest.split_once("[gripper]").unwrap();
    let many = Source {
        path: "fourteen.toml".into(),
        text: format!("{head}[[joint]]{joints}[[joint]]{joints}[gripper]{gripper}"),
    };
    let e = Robot::parse_serial(&many).unwrap_err().to_string();
    assert!(
        e.contains("expected 1 to 12 [[joint]] tables, found 14"),
        "{e}"
    );
}

/// The readings, their parameter and joint Jacobians and the tool pose's
/// Jacobians of FR3 (7R), the UR5e on a track (a prismatic first joint) and
/// DOGHI with a prismatic third joint, on a wire rig and a tracker, against
/// this file's forward kinematics and its central differences.
#[test]
fn serial_kinematics_and_jacobians_match_the_independent_forward_kinematics() {
    for (robot, rig) in [
        (fr3(), "isotropic"),
        (ur5e_track(), "isotropic"),
        (ur5e_track(), "tracker"),
        (doghi_p3(), "portal"),
        (doghi_p3(), "tracker"),
        (hsr065(), "isotropic"),
        (hsr065(), "tracker"),
    ] {
        kinematics_match(&model_on(robot, Rig::load(rig).unwrap()));
    }
}

fn kinematics_match(model: &Model) {
    let model = model.clone();
    let mut x = model.nominal_params();
    for i in 0..model.layout().robot_params() {
        x[i] = 1e-3 * ((i * 7 % 11) as f64 - 5.0);
    }
    let h = 1e-6;
    for q in poses(model.robot(), 5) {
        // The joint Jacobian of the readings (per rad, per m of travel).
        let jq = wirecal::kinematics::reading_joint_jacobian(&model, &x, &q);
        for j in 0..q.len() {
            let (mut up, mut down) = (q.clone(), q.clone());
            up[j] += h;
            down[j] -= h;
            let (a, b) = (readings(&model, &x, &up), readings(&model, &x, &down));
            for r in 0..a.len() {
                let fd = (a[r] - b[r]) / (2.0 * h);
                assert!(
                    (jq[(r, j)] - fd).abs() < 1e-7,
                    "{}: row {r}, joint {}: {} against {fd}",
                    model.robot().name,
                    j + 1,
                    jq[(r, j)]
                );
            }
        }
        // The tool pose's parameter and joint Jacobians: the origin's
        // velocity and the angular velocity (δR·Rᵀ's axial vector).
        let pose_fd = |at: &dyn Fn(f64) -> Matrix4<f64>| -> [f64; 6] {
            let (a, b, m) = (at(h), at(-h), at(0.0));
            let dp = (a.fixed_view::<3, 1>(0, 3) - b.fixed_view::<3, 1>(0, 3)) / (2.0 * h);
            let dr = (a.fixed_view::<3, 3>(0, 0) - b.fixed_view::<3, 3>(0, 0)) / (2.0 * h)
                * m.fixed_view::<3, 3>(0, 0).transpose();
            [dp[0], dp[1], dp[2], dr[(2, 1)], dr[(0, 2)], dr[(1, 0)]]
        };
        let jp = wirecal::kinematics::pose_jacobian(&model, &x, &q);
        for c in 0..model.layout().robot_params() {
            let fd = pose_fd(&|e| {
                let mut y = x.clone();
                y[c] += e;
                tool(&model, &y, &q)
            });
            for (r, f) in fd.iter().enumerate() {
                assert!(
                    (jp[(r, c)] - f).abs() < 1e-7,
                    "{}: pose row {r}, {}: {} against {f}",
                    model.robot().name,
                    model.names()[c],
                    jp[(r, c)]
                );
            }
        }
        let jpq = wirecal::kinematics::pose_joint_jacobian(&model, &x, &q);
        for j in 0..q.len() {
            let fd = pose_fd(&|e| {
                let mut p = q.clone();
                p[j] += e;
                tool(&model, &x, &p)
            });
            for (r, f) in fd.iter().enumerate() {
                assert!(
                    (jpq[(r, j)] - f).abs() < 1e-7,
                    "{}: pose row {r}, joint {}: {} against {f}",
                    model.robot().name,
                    j + 1,
                    jpq[(r, j)]
                );
            }
        }
        let ours = wirecal::kinematics::readings(&model, &x, &q);
        let theirs = readings(&model, &x, &q);
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a - b).abs() < 1e-12, "{a} against {b}");
        }
        // The analytic Jacobian against central differences.
        let (_, jac) = wirecal::kinematics::reading_jacobian(&model, &x, &q);
        for c in 0..model.n_params() {
            let (mut up, mut down) = (x.clone(), x.clone());
            up[c] += h;
            down[c] -= h;
            let (a, b) = (readings(&model, &up, &q), readings(&model, &down, &q));
            for r in 0..a.len() {
                let fd = (a[r] - b[r]) / (2.0 * h);
                assert!(
                    (jac[(r, c)] - fd).abs() < 1e-7,
                    "row {r}, {}: {} against {fd}",
                    model.names()[c],
                    jac[(r, c)]
                );
            }
        }
    }
}

/// A noise-free 7-joint identification through the front door, with both
/// estimators: FR3 on the isotropic and portal rigs and the UR5e on a track
/// (a prismatic first joint) on the isotropic and portal rigs, the default
/// perturbation drawn, readings of the independent forward kinematics
/// above. The estimate must give the truth's readings to 1e-12 m on the
/// calibration poses and on poses it never saw (what every identifiable
/// combination being found means; the gauge held at nominal moves no reading).
#[test]
fn a_noise_free_seven_joint_identification_gives_the_true_readings_with_both_estimators() {
    use wirecal::identify::Estimator;
    use wirecal::truth::{Perturbation, draw};
    for (name, robot, rig) in [
        ("fr3", fr3(), "isotropic"),
        ("fr3", fr3(), "portal"),
        ("ur5e-track", ur5e_track(), "isotropic"),
        ("ur5e-track", ur5e_track(), "portal"),
    ] {
        let model = model_on(robot, Rig::load(rig).unwrap());
        let truth = draw(&model, &Perturbation::DEFAULT, 7);
        if name == "ur5e-track" {
            // The track's travel scale and offset are drawn too (1 mm/m, 1 mm).
            for p in ["d1", "scale1"] {
                assert!(truth[model.index_of(p).unwrap()] != 0.0, "{p} drawn");
            }
        }
        let all = poses(model.robot(), 80);
        let (calibration, control) = all.split_at(60);
        let measured: Vec<f64> = calibration
            .iter()
            .flat_map(|q| readings(&model, &truth, q))
            .collect();
        for estimator in [Estimator::NewtonRaphson, Estimator::IteratedEkf] {
            let settings = Settings {
                estimator,
                ..Settings::default()
            };
            let found = identify::identify(&model, calibration, &measured, &settings).unwrap();
            assert_eq!(
                found.selection.selected.len(),
                found.analysis.rank,
                "{rig}, {estimator:?}: noise-free readings hold no parameter weak"
            );
            let worst = |set: &[Vec<f64>]| {
                set.iter()
                    .flat_map(|q| {
                        let (a, b) = (
                            wirecal::kinematics::readings(&model, &found.estimate.params, q),
                            readings(&model, &truth, q),
                        );
                        a.into_iter().zip(b).map(|(a, b)| (a - b).abs())
                    })
                    .fold(0.0, f64::max)
            };
            let (fit, unseen) = (worst(calibration), worst(control));
            println!(
                "{name} on {rig}, {estimator:?}: {} of {} parameters, worst reading error {fit:.1e} m (calibration), {unseen:.1e} m (unseen poses)",
                found.analysis.rank,
                model.n_params()
            );
            assert!(fit <= 1e-12, "{rig}, {estimator:?}: calibration {fit:e} m");
            assert!(unseen <= 1e-12, "{rig}, {estimator:?}: unseen {unseen:e} m");
        }
    }
}

/// Poses of the wrong length are refused with the count expected.
#[test]
fn measurements_of_the_wrong_joint_count_are_refused() {
    let model = model_on(fr3(), Rig::load("isotropic").unwrap());
    let six = vec![vec![0.1; 6]; 30];
    let r = vec![0.0; 30 * model.n_readings()];
    let e = identify::identify(&model, &six, &r, &Settings::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pose 0 has 6 joint angles: expected 7 (one per joint of `fr3`)"),
        "{e}"
    );
}

/// The tool's pose error `c(dq)` of `cal` (parameters `xc`) at
/// `target + dq` against `goal` (six rows: position, then the rotation's
/// skew part), by this file's forward kinematics.
fn pose_gap(
    cal: &Model,
    xc: &DVector<f64>,
    goal: &Matrix4<f64>,
    target: &[f64],
    dq: &nalgebra::SVector<f64, 7>,
) -> nalgebra::SVector<f64, 6> {
    let q: Vec<f64> = (0..7).map(|j| target[j] + dq[j]).collect();
    let m = tool(cal, xc, &q);
    let r: nalgebra::Matrix3<f64> =
        goal.fixed_view::<3, 3>(0, 0).transpose() * m.fixed_view::<3, 3>(0, 0);
    let p = m.fixed_view::<3, 1>(0, 3) - goal.fixed_view::<3, 1>(0, 3);
    nalgebra::SVector::<f64, 6>::new(
        p[0],
        p[1],
        p[2],
        0.5 * (r[(2, 1)] - r[(1, 2)]),
        0.5 * (r[(0, 2)] - r[(2, 0)]),
        0.5 * (r[(1, 0)] - r[(0, 1)]),
    )
}

/// The minimum-norm correction of a 7-joint `cal` for `target` (the tool
/// where `nominal` puts it there), computed from its Lagrange condition
/// written as a null-space projection: the tool's pose error `c(dq)`
/// ([`pose_gap`]) is zero and `dq` is orthogonal to the self-motion
/// direction `n` (the null vector of `∂c/∂dq`, central differences, by
/// cofactors: `n_i = (−1)^i·det C_{−i}`), seven equations for seven angles
/// solved by Newton steps on `[C; nᵀ]`. Returns `dq` and `n` at it.
fn minimum_norm_correction(
    cal: &Model,
    nominal: &Model,
    target: &[f64],
) -> (nalgebra::SVector<f64, 7>, nalgebra::SVector<f64, 7>) {
    use nalgebra::{SMatrix, SVector};
    let (xc, x0) = (cal.nominal_params(), nominal.nominal_params());
    let goal = tool(nominal, &x0, target);
    let c = |dq: &SVector<f64, 7>| pose_gap(cal, &xc, &goal, target, dq);
    let jac = |dq: &SVector<f64, 7>| -> SMatrix<f64, 6, 7> {
        let h = 1e-6;
        let mut j = SMatrix::<f64, 6, 7>::zeros();
        for k in 0..7 {
            let (mut up, mut down) = (*dq, *dq);
            up[k] += h;
            down[k] -= h;
            j.set_column(k, &((c(&up) - c(&down)) / (2.0 * h)));
        }
        j
    };
    let null = |cm: &SMatrix<f64, 6, 7>| -> SVector<f64, 7> {
        SVector::<f64, 7>::from_fn(|i, _| {
            let minor =
                SMatrix::<f64, 6, 6>::from_fn(|r, k| cm[(r, if k < i { k } else { k + 1 })]);
            if i % 2 == 0 {
                minor.determinant()
            } else {
                -minor.determinant()
            }
        })
        .normalize()
    };
    let mut dq = SVector::<f64, 7>::zeros();
    for _ in 0..40 {
        let cm = jac(&dq);
        let n = null(&cm);
        let f = SVector::<f64, 7>::from_fn(|r, _| if r < 6 { c(&dq)[r] } else { n.dot(&dq) });
        let mut m = SMatrix::<f64, 7, 7>::zeros();
        m.fixed_view_mut::<6, 7>(0, 0).copy_from(&cm);
        m.set_row(6, &n.transpose());
        dq -= m.lu().solve(&f).unwrap();
    }
    assert!(
        c(&dq).amax() < 1e-12,
        "the test's solution reaches the goal: {}",
        c(&dq).amax()
    );
    (dq, null(&jac(&dq)))
}

/// The least joint correction on a redundant arm: FR3 calibrated (the
/// default perturbation folded into its frames) against its nominal model,
/// against the test's own minimum-norm correction
/// ([`minimum_norm_correction`]).
#[test]
fn the_least_correction_of_a_seven_joint_arm_is_the_minimum_norm_one() {
    use nalgebra::SVector;
    use wirecal::kinematics::correct::least_correction;
    use wirecal::model::calibrated;
    use wirecal::truth::{Perturbation, draw};
    let nominal = model_on(fr3(), Rig::load("isotropic").unwrap());
    let truth = draw(&nominal, &Perturbation::DEFAULT, 11);
    let cal = model_on(calibrated::robot(&nominal, &truth), nominal.rig().clone());
    let (xc, x0) = (cal.nominal_params(), nominal.nominal_params());
    for target in poses(nominal.robot(), 6) {
        let goal = tool(&nominal, &x0, &target);
        let (dq, n) = minimum_norm_correction(&cal, &nominal, &target);
        let ours = least_correction(&cal, &nominal, &target).unwrap();
        let ours = SVector::<f64, 7>::from_fn(|j, _| ours[j] - target[j]);
        let off = (ours - dq).amax();
        println!(
            "|dq| {:.4}°, self-motion part {:.1e} rad, against the test's {off:.1e} rad",
            dq.norm().to_degrees(),
            ours.dot(&n)
        );
        assert!(off < 1e-9, "{off:e} rad from the minimum-norm correction");
        let left = pose_gap(&cal, &xc, &goal, &target, &ours).amax();
        assert!(left < 1e-10, "ours reaches the goal: {left}");
        // Corrections of a degree or so: the self-motion had room to drift.
        assert!(dq.norm() > 1e-4, "a correction to compare: {}", dq.norm());
    }
}

/// FR3's chain as a URDF (kinematics.yaml's origins and limits, as in
/// assets/robots/fr3.toml), `extra` inserted before `</robot>`, `joint7`'s
/// element replaced by `seventh` when given.
fn fr3_urdf(seventh: Option<&str>, extra: &str) -> String {
    let h = std::f64::consts::FRAC_PI_2;
    let origins = [
        ([0.0, 0.0, 0.333], 0.0),
        ([0.0, 0.0, 0.0], -h),
        ([0.0, -0.316, 0.0], h),
        ([0.0825, 0.0, 0.0], h),
        ([-0.0825, 0.384, 0.0], -h),
        ([0.0, 0.0, 0.0], h),
        ([0.088, 0.0, 0.0], h),
    ];
    let limits = [
        (-2.7437, 2.7437),
        (-1.7837, 1.7837),
        (-2.9007, 2.9007),
        (-3.0421, -0.1518),
        (-2.8065, 2.8065),
        (0.5445, 4.5169),
        (-3.0159, 3.0159),
    ];
    let mut s = String::from("<robot name=\"fr3\">\n");
    for k in 0..=8 {
        s += &format!("<link name=\"fr3_link{k}\"/>\n");
    }
    for (j, ((xyz, roll), (lo, hi))) in origins.iter().zip(limits).enumerate() {
        let k = j + 1;
        let joint = format!(
            "<joint name=\"fr3_joint{k}\" type=\"revolute\"><parent link=\"fr3_link{j}\"/><child link=\"fr3_link{k}\"/><origin xyz=\"{} {} {}\" rpy=\"{roll} 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"{lo}\" upper=\"{hi}\" effort=\"87\" velocity=\"2\"/></joint>\n",
            xyz[0], xyz[1], xyz[2]
        );
        s += match (k, seventh) {
            (7, Some(other)) => other,
            _ => &joint,
        };
    }
    s += "<joint name=\"fr3_joint8\" type=\"fixed\"><parent link=\"fr3_link7\"/><child link=\"fr3_link8\"/><origin xyz=\"0 0 0.107\" rpy=\"0 0 0\"/></joint>\n";
    s += extra;
    s += "</robot>\n";
    s
}

/// A 7-joint URDF read by `urdf::parse_serial` is the asset's arm (the same
/// tool frames to 1e-12 m); `urdf::parse` (6R) refuses it at its seventh
/// joint; chains the model cannot take are refused with the joint's name
/// and the reason.
#[test]
fn a_seven_joint_urdf_reads_as_the_asset_and_chains_the_model_cannot_take_are_named() {
    use std::path::Path;
    use wirecal::kinematics::tool_frame;
    use wirecal::model::urdf::{UrdfOptions, parse, parse_serial};
    let path = Path::new("fr3.urdf");
    let options = UrdfOptions::default();
    let read = parse_serial(path, &fr3_urdf(None, ""), &options).unwrap();
    assert_eq!(read.joints.len(), 7);
    let asset = fr3();
    let rig = Rig::load("isotropic").unwrap();
    let (a, b) = (
        model_on(read.clone(), rig.clone()),
        model_on(asset.clone(), rig),
    );
    for q in poses(&asset, 8) {
        let (fa, fb) = (
            tool_frame(&a, &a.nominal_params(), &q),
            tool_frame(&b, &b.nominal_params(), &q),
        );
        assert!(
            (fa.p - fb.p).norm() < 1e-12,
            "{:?} against {:?}",
            fa.p,
            fb.p
        );
        assert!((fa.r - fb.r).amax() < 1e-12);
    }
    for (j, (r, t)) in read.joints.iter().zip(&asset.joints).enumerate() {
        assert!(
            (r.range.0 - t.range.0).abs() < 1e-4 && (r.range.1 - t.range.1).abs() < 1e-4,
            "joint {}: {:?} against {:?}",
            j + 1,
            r.range,
            t.range
        );
    }
    let e = parse(path, &fr3_urdf(None, ""), &options)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint \"fr3_joint7\"") && e.contains("(a 6R arm); this is a seventh"),
        "{e}"
    );
    let kind = |k: &str, axis: &str, more: &str| {
        format!(
            "<joint name=\"fr3_joint7\" type=\"{k}\"><parent link=\"fr3_link6\"/><child link=\"fr3_link7\"/><origin xyz=\"0.088 0 0\" rpy=\"1.5707963267948966 0 0\"/><axis xyz=\"{axis}\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>{more}</joint>\n"
        )
    };
    let cases = [
        (
            kind("prismatic", "0 0 0", ""),
            "",
            "<axis>: expected a non-zero finite axis",
        ),
        (kind("floating", "0 0 1", ""), "", "found a floating joint"),
        (kind("planar", "0 0 1", ""), "", "found a planar joint"),
        (
            kind("revolute", "0 0 0", ""),
            "",
            "<axis>: expected a non-zero finite axis",
        ),
        (
            kind("revolute", "0 0 1", "<mimic joint=\"fr3_joint6\"/>"),
            "",
            "<mimic>: expected independent joints: a joint that mimics another is not calibrated on its own (wirecal identifies each of the 7 joints' errors on its own)",
        ),
        (
            kind("revolute", "0 0 1", ""),
            "<joint name=\"back\" type=\"fixed\"><parent link=\"fr3_link3\"/><child link=\"fr3_link7\"/></joint>\n",
            "a loop",
        ),
    ];
    for (seventh, extra, why) in cases {
        let e = parse_serial(path, &fr3_urdf(Some(&seventh), extra), &options)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fr3.urdf"), "{e}");
        assert!(e.contains(why), "{why}: {e}");
        assert!(
            e.contains("joint \"fr3_joint7\"") || e.contains("joint \"back\""),
            "{why}: the joint named: {e}"
        );
        println!("{e}");
    }
}

/// The UR5e on a track reads as 7 joints, the first prismatic with its
/// limits in metres; the 6R readings (URDF and TOML) refuse a prismatic
/// joint by name; a TOML prismatic joint takes `range_m`, not `range_deg`.
#[test]
fn a_prismatic_joint_reads_from_urdf_and_toml_and_the_6r_readings_refuse_it() {
    use std::path::Path;
    use wirecal::model::urdf::{UrdfOptions, parse};
    let track = ur5e_track();
    assert_eq!(track.joints.len(), 7);
    assert_eq!(track.joints[0].kind, JointKind::Prismatic);
    assert_eq!(track.joints[0].range, (0.0, 1.5));
    assert!(
        track.joints[1..]
            .iter()
            .all(|j| j.kind == JointKind::Revolute)
    );
    assert!(track.warnings.is_empty(), "{:?}", track.warnings);
    let model = model_on(track.clone(), Rig::load("isotropic").unwrap());
    let names = &model.names()[..8];
    assert_eq!(
        names,
        [
            "d1", "scale1", "alpha1", "beta1", "a2", "b2", "alpha2", "beta2"
        ]
    );
    assert_eq!(
        model.layout().kind(1),
        wirecal::model::ParamKind::JointScale
    );
    // The track slides the tool along the rail's x axis, metre for metre.
    let (mut q0, mut q1) = (vec![0.3; 7], vec![0.3; 7]);
    q0[0] = 0.2;
    q1[0] = 1.2;
    let moved = track.nominal_tool(&q1).p - track.nominal_tool(&q0).p;
    assert!(
        (moved - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12,
        "{moved:?}"
    );
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/ur5e-track.urdf");
    let text = std::fs::read_to_string(path).unwrap();
    let e = parse(Path::new(path), &text, &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint \"track\"") && e.contains("(a 6R arm), found a prismatic joint"),
        "{e}"
    );
    // A branch off the path (a finger on the last link) moves nothing on
    // it: read without it, named in the warnings.
    let finger = "<link name=\"finger\"/><joint name=\"finger_joint\" type=\"prismatic\"><parent link=\"fr3_link7\"/><child link=\"finger\"/><axis xyz=\"0 1 0\"/><limit lower=\"0\" upper=\"0.04\" effort=\"1\" velocity=\"1\"/></joint>\n";
    let options = UrdfOptions {
        tip: Some("fr3_link8".into()),
        ..UrdfOptions::default()
    };
    let branched = wirecal::model::urdf::parse_serial(
        Path::new("fr3.urdf"),
        &fr3_urdf(None, finger),
        &options,
    )
    .unwrap();
    assert_eq!(branched.joints.len(), 7);
    assert!(
        branched.warnings.iter().any(|w| w.contains(
            "joint(s) finger_joint move links off the path to the tip \"fr3_link8\" (a branch)"
        )),
        "{:?}",
        branched.warnings
    );
    // The TOML asset: DOGHI with its third joint prismatic.
    let doghi = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/doghi.toml");
    let text = std::fs::read_to_string(doghi).unwrap();
    let (head, rest) = text.split_once("range_deg = [-66.0, 46.0]").unwrap();
    let source = |range: &str| Source {
        path: "p3.toml".into(),
        text: format!("{head}kind = \"prismatic\"\n{range}{rest}"),
    };
    let serial = Robot::parse_serial(&source("range_m = [-0.2, 0.2]")).unwrap();
    assert_eq!(serial.joints[2].kind, JointKind::Prismatic);
    assert_eq!(serial.joints[2].range, (-0.2, 0.2));
    let e = Robot::parse(&source("range_m = [-0.2, 0.2]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint[2].kind") && e.contains("found a prismatic one"),
        "{e}"
    );
    let e = Robot::parse_serial(&source("range_deg = [-66.0, 46.0]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint[2].range_deg")
            && e.contains("expected `range_m` (metres) for a prismatic joint"),
        "{e}"
    );
    let e = Robot::parse_serial(&source("")).unwrap_err().to_string();
    assert!(
        e.contains("joint[2].range_m")
            && e.contains("expected the joint's range [min, max] in metres, found none"),
        "{e}"
    );
}

/// `wirecal correct` on a calibrated FR3 (the default perturbation folded
/// in, exported as TOML and as URDF), targets of seven angles: every row is
/// the test's own minimum-norm correction ([`minimum_norm_correction`],
/// for the robot as the file reads back) within 1e-9 rad and puts the tool
/// where the nominal robot does (this file's forward kinematics); past the
/// bound a target is refused with its figures, a correction leaving a joint
/// range is unreachable; a row of six angles, a 6R header and a tool pose
/// are refused, naming the file, the line and the counts.
#[test]
fn the_correct_command_gives_a_seven_joint_arm_its_least_correction() {
    use crate::fixtures::{scratch, wirecal, wirecal_code};
    use nalgebra::SVector;
    use wirecal::model::calibrated;
    use wirecal::report::export;
    use wirecal::truth::{Perturbation, draw};
    let dir = scratch("correct-seven");
    let rig = Rig::load("isotropic").unwrap();
    let nominal = model_on(fr3(), rig.clone());
    let truth = draw(&nominal, &Perturbation::DEFAULT, 11);
    let robot = calibrated::robot(&nominal, &truth);
    let toml = dir.join("fr3-calibrated.toml");
    std::fs::write(
        &toml,
        export::robot_toml(&robot, "FR3, default perturbation"),
    )
    .unwrap();
    let urdf = dir.join("fr3-calibrated.urdf");
    std::fs::write(
        &urdf,
        export::robot_urdf(&robot, "FR3, default perturbation"),
    )
    .unwrap();
    let fr3_path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/fr3.toml");
    let header = "q1,q2,q3,q4,q5,q6,q7";
    let row = |q: &[f64]| -> String {
        let v: Vec<String> = q.iter().map(|v| format!("{v:?}")).collect();
        v.join(",")
    };
    let targets = poses(nominal.robot(), 5);
    let csv = dir.join("targets.csv");
    let rows: Vec<String> = targets.iter().map(|t| row(t)).collect();
    std::fs::write(&csv, format!("{header}\n{}\n", rows.join("\n"))).unwrap();
    let out = dir.join("corrected.csv");
    let (csv_s, out_s) = (csv.to_str().unwrap(), out.to_str().unwrap());
    let correct = |robot: &std::path::Path, more: &[&str]| -> (String, String) {
        let mut args = vec![
            "correct",
            csv_s,
            "--robot",
            robot.to_str().unwrap(),
            "--nominal",
            fr3_path,
            "-o",
            out_s,
        ];
        args.extend(more);
        let (ok, _, err) = wirecal(&args);
        assert!(ok, "{err}");
        (err, std::fs::read_to_string(&out).unwrap())
    };
    let read_back = |path: &std::path::Path| -> Robot {
        let text = std::fs::read_to_string(path).unwrap();
        if path.extension().is_some_and(|e| e == "urdf") {
            wirecal::model::urdf::parse_serial(path, &text, &Default::default()).unwrap()
        } else {
            Robot::parse_serial(&Source {
                path: path.into(),
                text,
            })
            .unwrap()
        }
    };
    let x0 = nominal.nominal_params();
    for file in [&toml, &urdf] {
        let (err, written) = correct(file, &[]);
        assert!(
            err.contains("corrected 5 of 5 targets (0 refused, 0 unreachable)"),
            "{err}"
        );
        let mut lines = written.lines();
        assert_eq!(
            lines.next(),
            Some(format!("row,status,{header},joint_deg,tool_mm,reason").as_str())
        );
        let cal = model_on(read_back(file), rig.clone());
        let xc = cal.nominal_params();
        for (k, (line, target)) in lines.zip(&targets).enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(
                (f[0], f[1], f.len()),
                (format!("{}", k + 1).as_str(), "ok", 12),
                "{line}"
            );
            let ours =
                SVector::<f64, 7>::from_fn(|j, _| f[2 + j].parse::<f64>().unwrap() - target[j]);
            let (dq, _) = minimum_norm_correction(&cal, &nominal, target);
            let off = (ours - dq).amax();
            let goal = tool(&nominal, &x0, target);
            let left = pose_gap(&cal, &xc, &goal, target, &ours).amax();
            println!(
                "{}: target {}, |dq| {:.4}°, {off:.1e} rad from the test's, tool left {left:.1e}",
                file.display(),
                k + 1,
                dq.norm().to_degrees()
            );
            assert!(off < 1e-9, "{off:e} rad from the minimum-norm correction");
            assert!(
                left < 1e-10,
                "the tool is left {left:e} off the nominal pose"
            );
            let joint_deg: f64 = f[9].parse().unwrap();
            assert!((joint_deg - dq.amax().to_degrees()).abs() < 1e-7, "{line}");
        }
    }
    // Past a bound of 0.001° every target is refused with its figures.
    let (err, written) = correct(&toml, &["--max-joint-deg", "0.001"]);
    assert!(
        err.contains("target 1 (line 2): refused (--force") && err.contains("beyond the bound"),
        "{err}"
    );
    assert!(err.contains("corrected 0 of 5 targets (5 refused"), "{err}");
    let first = written.lines().nth(1).unwrap();
    assert!(first.starts_with("1,refused,,,,,,,,"), "{written}");
    let cal = model_on(read_back(&toml), rig.clone());
    let (dq, _) = minimum_norm_correction(&cal, &nominal, &targets[0]);
    let joint_deg: f64 = first.split(',').nth(9).unwrap().parse().unwrap();
    assert!((joint_deg - dq.amax().to_degrees()).abs() < 1e-7, "{first}");
    // joint4's range is [-174.2995°, -8.6975°]: a target at -5° stays
    // outside it after a correction of a fraction of a degree.
    let mut outside = targets[0].clone();
    outside[3] = (-5f64).to_radians();
    std::fs::write(&csv, format!("{header}\n{}\n", row(&outside))).unwrap();
    let (err, written) = correct(&toml, &[]);
    let line = written.lines().nth(1).unwrap();
    assert!(
        line.starts_with("1,unreachable,,,,,,,,,,\"joint joint4 would be at -")
            && line.contains("outside its range [-174.299°, -8.697°]"),
        "{line}"
    );
    assert!(
        err.contains("target 1 (line 2): unreachable: joint joint4"),
        "{err}"
    );
    // Refused as input (exit 2), naming the file, the line and the counts.
    for (text, expect) in [
        (
            format!("{header}\n{}\n{}\n", rows[0], row(&targets[1][..6])),
            "line 3: expected 7 values, found 6",
        ),
        (
            format!("q1,q2,q3,q4,q5,q6\n{}\n", row(&targets[1][..6])),
            "line 1: expected the header `q1,q2,q3,q4,q5,q6,q7`",
        ),
        (
            "x,y,z,roll,pitch,yaw\n0.4,0,0.5,0,0,0\n".to_string(),
            "a tool pose names no joint angles of an arm of 7 joints",
        ),
    ] {
        std::fs::write(&csv, text).unwrap();
        let (code, _, err) = wirecal_code(&[
            "correct",
            csv_s,
            "--robot",
            toml.to_str().unwrap(),
            "--nominal",
            fr3_path,
            "-o",
            out_s,
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("targets.csv") && err.contains(expect), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// DENSO's SCARA reads with the figures its file cites: four joints
/// (revolute, revolute, prismatic, revolute), their ranges, the 0.65 m
/// reach at zero, the shaft sliding the tool along z metre for metre, and
/// a warning that its masses are derived (the file gives none).
#[test]
#[allow(
    clippy::approx_constant,
    reason = "DENSO's file gives joint_4's range as ±6.283185 rad, six decimals, not 2π"
)]
fn the_denso_scara_reads_with_its_published_figures() {
    let r = hsr065();
    let kinds: Vec<JointKind> = r.joints.iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Revolute,
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Revolute
        ]
    );
    let ranges: Vec<(f64, f64)> = r.joints.iter().map(|j| j.range).collect();
    assert_eq!(
        ranges,
        [
            (-2.268928, 2.268928),
            (-2.617994, 2.617994),
            (-0.1, 0.22),
            (-6.283185, 6.283185)
        ]
    );
    let at = |q: [f64; 4]| r.nominal_tool(&q).p;
    assert!((at([0.0; 4]) - Vector3::new(0.65, 0.0, 0.0)).norm() < 1e-15);
    // Arm 1 turned a right angle, arm 2 folded back a right angle.
    let folded = at([
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
    ]);
    assert!(
        (folded - Vector3::new(0.275, 0.375, 0.0)).norm() < 1e-15,
        "{folded:?}"
    );
    let slid = at([0.3, 0.4, 0.2, 1.0]) - at([0.3, 0.4, -0.1, 1.0]);
    assert!(
        (slid - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-15,
        "{slid:?}"
    );
    assert!(
        r.warnings.iter().any(|w| w.contains("have no <inertial>")),
        "{:?}",
        r.warnings
    );
}

/// DENSO's SCARA, noise-free, through the front door (Newton–Raphson and
/// the iterated EKF), readings of this file's forward kinematics. On the
/// tracker every identifiable combination comes back exactly (≤ 1e-12 m on
/// poses it never saw, both estimators). On the wire rigs it cannot: some of the directions
/// the analysis finds unidentifiable at the nominal robot (its tool never
/// tilts and every axis is vertical) are so to first order only, so the
/// parameters held at nominal leave a residual that falls with the square
/// of the truth's distance from nominal: measured here at the default
/// perturbation, a tenth and a hundredth of it (ratios near 100).
#[test]
fn a_noise_free_scara_is_exact_on_a_tracker_and_second_order_on_wires() {
    use wirecal::identify::Estimator;
    use wirecal::truth::{Perturbation, draw};
    for rig in ["tracker", "isotropic", "portal"] {
        let model = model_on(hsr065(), Rig::load(rig).unwrap());
        let nominal = model.nominal_params();
        let drawn = draw(&model, &Perturbation::DEFAULT, 7);
        assert!(
            drawn[model.index_of("scale3").unwrap()] != 0.0,
            "scale3 drawn"
        );
        let all = poses(model.robot(), 80);
        let (calibration, control) = all.split_at(60);
        for estimator in [Estimator::NewtonRaphson, Estimator::IteratedEkf] {
            let settings = Settings {
                estimator,
                ..Settings::default()
            };
            let mut worst = Vec::new();
            for scale in [1.0, 0.1, 0.01] {
                let truth = &nominal + (&drawn - &nominal) * scale;
                let measured: Vec<f64> = calibration
                    .iter()
                    .flat_map(|q| readings(&model, &truth, q))
                    .collect();
                let found = identify::identify(&model, calibration, &measured, &settings).unwrap();
                let unseen = control
                    .iter()
                    .flat_map(|q| {
                        let a = wirecal::kinematics::readings(&model, &found.estimate.params, q);
                        a.into_iter()
                            .zip(readings(&model, &truth, q))
                            .map(|(a, b)| (a - b).abs())
                    })
                    .fold(0.0, f64::max);
                println!(
                    "hsr065 on {rig}, {estimator:?}, perturbation ×{scale}: {} of {} parameters, worst unseen reading error {unseen:.1e} m",
                    found.analysis.rank,
                    model.n_params()
                );
                worst.push(unseen);
            }
            if rig == "tracker" {
                // Measured: N-R 1.3e-15 m, the iterated EKF 1.0e-15 m.
                assert!(
                    worst.iter().all(|&w| w <= 1e-12),
                    "{rig}, {estimator:?}: {worst:?}"
                );
            } else {
                let ratios = [worst[0] / worst[1], worst[1] / worst[2]];
                assert!(
                    worst[0] > 1e-7 && ratios.iter().all(|r| (70.0..140.0).contains(r)),
                    "{rig}, {estimator:?}: {worst:?} (ratios {ratios:?})"
                );
            }
        }
    }
}
