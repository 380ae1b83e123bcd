//! Numeric inverse kinematics against forward kinematics: closed loops.

use crate::fixtures::model;
use wirecal::kinematics;
use wirecal::kinematics::ik::{self, IkOptions};
use wirecal::model::poses;
use wirecal::truth::{self, Perturbation};

#[test]
fn inverse_kinematics_closes_the_loop_through_forward_kinematics() {
    let model = model("isotropic", None);
    // A perturbed model too: the solver must not rely on the nominal's structure.
    for x in [
        model.nominal_params(),
        truth::draw(&model, &Perturbation::DEFAULT, 3),
    ] {
        for (k, q) in poses::uniform(&model.rig().workspace, 20, 7)
            .iter()
            .enumerate()
        {
            let target = kinematics::tool_frame(&model, &x, q);
            // Start 0.1 rad off on every joint.
            let seed = wirecal::model::poses::Pose::from_fn(6, |j| {
                q[j] + if j % 2 == 0 { 0.1 } else { -0.1 }
            });
            let sol = ik::solve(&model, &x, &target, &seed, &IkOptions::default())
                .unwrap_or_else(|e| panic!("pose {k}: {e}"));
            let e = ik::pose_error(&target, &kinematics::tool_frame(&model, &x, &sol));
            assert!(
                e.fixed_rows::<3>(0).norm() < 1e-10,
                "pose {k}: position {e:?}"
            );
            assert!(
                e.fixed_rows::<3>(3).norm() < 1e-10,
                "pose {k}: rotation {e:?}"
            );
            // Away from singularities the seed leads back to the same joint angles.
            for j in 0..6 {
                assert!(
                    (sol[j] - q[j]).abs() < 1e-8,
                    "pose {k}, joint {j}: {} vs {}",
                    sol[j],
                    q[j]
                );
            }
        }
    }
}

#[test]
fn an_unreachable_target_is_an_error_not_a_panic() {
    let model = model("isotropic", None);
    let x = model.nominal_params();
    let mut target = kinematics::tool_frame(&model, &x, &model.rig().home);
    target.p.x += 5.0;
    let err = ik::solve(
        &model,
        &x,
        &target,
        &model.rig().home,
        &IkOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("reach"), "{err}");
}
