//! ISO 9283: the statistics against closed forms, the test's geometry against
//! forward kinematics, and the procedure against an independent prediction.

// Indices name the poses, axes and joints of the standard.
#![allow(clippy::needless_range_loop)]

use crate::fixtures::model;
use nalgebra::Vector3;
use wirecal::bench::iso9283::{self, Attained};
use wirecal::bench::{PhysicsConfig, Play};
use wirecal::kinematics;
use wirecal::truth::{Perturbation, Truth};

fn at(p: [f64; 3], a: [f64; 3]) -> Attained {
    Attained {
        position: Vector3::from(p),
        angles: Vector3::from(a),
    }
}

#[test]
fn repeatability_matches_the_closed_form() {
    // Pairs c ± r·u: the barycentre is c, and the distances are r, twice each.
    let c = Vector3::new(0.5, -0.2, 0.9);
    let u = [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        Vector3::new(1.0, 1.0, 1.0).normalize(),
    ];
    let (d, e) = (1e-3, 2e-4);
    let mut poses = Vec::new();
    for (k, u) in u.iter().enumerate() {
        let r = (k + 1) as f64 * 1e-3;
        for s in [1.0, -1.0] {
            let i = poses.len() as f64;
            poses.push(Attained {
                position: c + u * (s * r),
                angles: Vector3::new(0.3 + s * d, 0.1, e * i),
            });
        }
    }
    let rp = iso9283::repeatability(&poses).unwrap();
    // l = 1,1,2,2,3,3,4,4 mm: mean 2.5 mm, Σ(l − l̄)² = 10 mm².
    let s_l = (10.0f64 / 7.0).sqrt() * 1e-3;
    assert!((rp.barycentre - c).norm() < 1e-15);
    assert!((rp.l_mean - 2.5e-3).abs() < 1e-15);
    assert!((rp.s_l - s_l).abs() < 1e-15);
    assert!((rp.position - (2.5e-3 + 3.0 * s_l)).abs() < 1e-15);
    // a = 0.3 ± d alternately: S = d·√(8/7); b constant; c = e·i, i = 0..7: S = e·√6.
    assert!((rp.s_angles[0] - d * (8.0f64 / 7.0).sqrt()).abs() < 1e-15);
    assert!(rp.s_angles[1].abs() < 1e-15);
    assert!((rp.s_angles[2] - e * 6.0f64.sqrt()).abs() < 1e-15);
    assert!((rp.orientation() - 3.0 * d * (8.0f64 / 7.0).sqrt()).abs() < 1e-15);
    assert!(iso9283::repeatability(&poses[..1]).is_err());
}

#[test]
fn variation_matches_the_closed_form() {
    // Three directions, each a symmetric spread about its own mean.
    let means = [[0.0, 0.0, 0.0], [3e-3, 0.0, 0.0], [0.0, 4e-3, 0.0]];
    let angles = [[0.0, 5e-4, 1e-3], [1e-3, 5e-4, 2e-3], [-2e-3, 5e-4, 3e-3]];
    let groups: Vec<Vec<Attained>> = (0..3)
        .map(|h| {
            [1.0, -1.0]
                .iter()
                .map(|s| {
                    let p = std::array::from_fn(|a| means[h][a] + s * 1e-4 * (a + 1) as f64);
                    let r = std::array::from_fn(|a| angles[h][a] + s * 3e-4);
                    at(p, r)
                })
                .collect()
        })
        .collect();
    let v = iso9283::variation(&groups).unwrap();
    // Barycentres 3, 4 and 5 mm apart; mean angles differ by at most 3, 0 and 2 mrad.
    assert!((v.position - 5e-3).abs() < 1e-15, "{}", v.position);
    assert!((v.angles[0] - 3e-3).abs() < 1e-15);
    assert!(v.angles[1].abs() < 1e-15);
    assert!((v.angles[2] - 2e-3).abs() < 1e-15);
    assert!((v.orientation() - 3e-3).abs() < 1e-15);
    assert!(iso9283::variation(&groups[..1]).is_err());
    assert!(iso9283::variation(&[groups[0].clone(), Vec::new()]).is_err());
}

#[test]
fn the_test_poses_are_where_the_standard_says() {
    let model = crate::fixtures::model("isotropic", None);
    let x = model.nominal_params();
    let poses = iso9283::test_poses(&model, 0.05).unwrap();
    let cube = &poses.cube;
    let p = cube.points();
    let [c1, c2, c7, c8] = cube.plane_corners();
    let n = (c2 - c1).cross(&(c7 - c1)).normalize();
    let diag = 3.0f64.sqrt() * cube.edge;
    assert!((p[0] - cube.centre).norm() < 1e-15);
    assert!((c8 - c1).dot(&n).abs() < 1e-12, "C8 off the plane");
    for (k, corner) in [c1, c2, c7, c8].iter().enumerate() {
        assert!(
            (p[k + 1] - cube.centre).dot(&n).abs() < 1e-12,
            "P{} off the plane",
            k + 2
        );
        assert!(((p[k + 1] - corner).norm() - 0.1 * diag).abs() < 1e-12);
    }
    for k in 0..5 {
        // The nominal model reaches every pose and pre-pose exactly.
        let f = kinematics::tool_frame(&model, &x, &poses.poses[k]);
        assert!((f.p - p[k]).norm() < 1e-10);
        assert!((f.r - cube.orientation).norm() < 1e-10);
        for a in 0..3 {
            let g = kinematics::tool_frame(&model, &x, &poses.pre_poses[k][a]);
            let mut want = p[k];
            want[a] -= 0.05;
            assert!((g.p - want).norm() < 1e-10, "P{} pre-pose {a}", k + 1);
            assert!((g.r - cube.orientation).norm() < 1e-10);
        }
    }
    // The cube is the largest of its sequence in the workspace: one size up, a corner falls out.
    let bigger = iso9283::Cube {
        edge: cube.edge / 0.95,
        ..cube.clone()
    };
    let seed = iso9283::reference_pose(&model, &x, 0.1);
    let fits = bigger.corners().iter().all(|c| {
        let f = wirecal::model::frame::Frame {
            r: cube.orientation,
            p: *c,
        };
        wirecal::kinematics::ik::solve(&model, &x, &f, &seed, &Default::default())
            .is_ok_and(|q| wirecal::kinematics::ik::within(&q, &model.rig().workspace))
    });
    assert!(!fits, "a cube of edge {} m fits too", bigger.edge);
}

/// Lost motion alone on a rigid robot: RP vanishes, and vAP equals the
/// prediction of a play operator run over the test's command sequence through
/// the true forward kinematics.
#[test]
fn the_procedure_measures_the_predicted_lost_motion() {
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 4);
    let physics = PhysicsConfig {
        gravity: false,
        stiffness: vec![1e12; 6],
        joint_repeatability: vec![0.0; 6],
        lost_motion: vec![2e-3, 1e-3, 3e-3, 4e-3, 2e-3, 5e-3],
        ..PhysicsConfig::default()
    };
    let cycles = 2;
    let iso = iso9283::measure(&model, &truth, &physics, 9, cycles, 0.05).unwrap();
    let poses = &iso.test_poses;
    // The same sequence by hand: home (zeroing), RP's warm-up and cycles, then vAP's.
    let mut play = Play::new(
        physics.lost_motion.clone(),
        wirecal::model::poses::Pose::zeros(6),
    );
    play.follow(&model.rig().home);
    for _ in 0..=cycles {
        for k in (0..5).rev() {
            play.follow(&poses.poses[k]);
        }
    }
    let mut predicted = vec![vec![Vec::new(); 3]; 5];
    for c in 0..=cycles {
        for k in 0..5 {
            for a in 0..3 {
                play.follow(&poses.pre_poses[k][a]);
                let q = play.follow(&poses.poses[k]);
                let f = kinematics::tool_frame(&model, &truth.params, &q);
                if c > 0 {
                    predicted[k][a].push(Attained::from_frame(&f, &poses.cube.orientation));
                }
            }
        }
    }
    for (k, p) in iso.points.iter().enumerate() {
        assert!(p.rp.position < 1e-7, "{}: RP {} m", p.name, p.rp.position);
        let want = iso9283::variation(&predicted[k]).unwrap();
        assert!(want.position > 1e-4, "{}: the lost motion shows", p.name);
        assert!(
            (p.vap.position - want.position).abs() < 1e-6,
            "{}: vAP {} m, predicted {} m",
            p.name,
            p.vap.position,
            want.position
        );
        for a in 0..3 {
            assert!(
                (p.vap.angles[a] - want.angles[a]).abs() < 1e-6,
                "{}: vAP angle {a}: {} vs {}",
                p.name,
                p.vap.angles[a],
                want.angles[a]
            );
        }
    }
}

#[test]
fn ideal_mode_repeats_exactly() {
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 4);
    let iso = iso9283::measure(&model, &truth, &PhysicsConfig::ideal(), 9, 2, 0.05).unwrap();
    let w = iso.worst;
    assert!(w.rp_position < 1e-7 && w.vap_position < 1e-7, "{w:?}");
    assert!(w.rp_orientation < 1e-6 && w.vap_orientation < 1e-6, "{w:?}");
}
