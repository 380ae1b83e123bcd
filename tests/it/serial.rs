//! Serial arms of any joint count (issue 32): the identifiable count of
//! wirecal's analysis for 5, 6 and 7 revolute joints on every rig kind
//! against an SVD of a central-difference Jacobian of a forward kinematics
//! written here (homogeneous 4×4 matrices; only the assets' nominal numbers
//! and the parameter names are wirecal's).

use nalgebra::{DMatrix, DVector, Matrix4, Vector3};
use wirecal::identify::{self, Settings};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;
use wirecal::model::Source;
use wirecal::model::frame::Frame;

fn fr3() -> Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/fr3.toml");
    let src = Source {
        path: path.into(),
        text: std::fs::read_to_string(path).unwrap(),
    };
    Robot::parse_serial(&src).unwrap()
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

/// The readings at `q` for the parameters `x`, looked up by name:
/// `Π [N_j·Trans(a, b, 0)·Rx(α)·Ry(β)·Rz(q_j)] · N_g·Trans(a, b, c)·Rx·Ry·Rz`.
fn readings(model: &Model, x: &DVector<f64>, q: &[f64]) -> Vec<f64> {
    let v = |name: &str| x[model.index_of(name).unwrap_or_else(|| panic!("{name}"))];
    let n = q.len();
    let mut m = Matrix4::identity();
    for (j, joint) in model.robot.joints.iter().enumerate() {
        let k = j + 1;
        m = m
            * homogeneous(&joint.origin)
            * trans(v(&format!("a{k}")), v(&format!("b{k}")), 0.0)
            * rot(0, v(&format!("alpha{k}")))
            * rot(1, v(&format!("beta{k}")))
            * rot(2, q[j]);
    }
    let g = n + 1;
    m = m
        * homogeneous(&model.robot.gripper)
        * trans(
            v(&format!("a{g}")),
            v(&format!("b{g}")),
            v(&format!("c{g}")),
        )
        * rot(0, v(&format!("alpha{g}")))
        * rot(1, v(&format!("beta{g}")))
        * rot(2, v(&format!("gamma{g}")));
    let rig = &model.rig;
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
fn identifiable_counts_match_an_independent_svd_for_5_6_7_joints_on_every_rig_kind() {
    let robots = [
        ("doghi5", doghi5()),
        ("doghi", crate::fixtures::robot()),
        ("fr3", fr3()),
    ];
    for rig in ["portal", "isotropic", "tracker"] {
        for (name, robot) in &robots {
            let n = robot.joints.len();
            let model = Model::new(robot.clone(), Rig::load(rig).unwrap());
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

#[test]
fn seven_joint_kinematics_match_the_independent_forward_kinematics() {
    let model = Model::new(fr3(), Rig::load("isotropic").unwrap());
    let mut x = model.nominal_params();
    for i in 0..model.layout().robot_params() {
        x[i] = 1e-3 * ((i * 7 % 11) as f64 - 5.0);
    }
    for q in poses(&model.robot, 5) {
        let ours = wirecal::kinematics::readings(&model, &x, &q);
        let theirs = readings(&model, &x, &q);
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a - b).abs() < 1e-12, "{a} against {b}");
        }
        // The analytic Jacobian against central differences.
        let (_, jac) = wirecal::kinematics::reading_jacobian(&model, &x, &q);
        let h = 1e-6;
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
