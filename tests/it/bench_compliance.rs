//! Compliance: the settled deflection of every joint under gravity and the
//! wires' pull equals τ/K, with τ computed here from the settled configuration
//! (link centres of mass × gravity and the wire forces, moments about each
//! true joint axis), independently of the physics engine. Also shows why the
//! bench drives its joints with implicit springs rather than motors.

use crate::fixtures::model;
use wirecal::bench::{Bench, Drive, PhysicsConfig, Visit};
use wirecal::design::systematic::static_torques;
use wirecal::model::JOINTS;
use wirecal::model::Model;
use wirecal::model::poses::{self, Pose};
use wirecal::truth::{Perturbation, Truth};

/// Largest `|deflection − τ/K|` over the joints and the largest `|τ/K|`.
fn compliance_error(
    model: &Model,
    truth: &Truth,
    bench: &Bench,
    visit: &Visit,
    k: &[f64; JOINTS],
    wires: bool,
) -> (f64, f64) {
    // The analytic torques (the library's, as the prediction uses them),
    // against what the Rapier drives actually deflect by.
    let reels = if wires { bench.reels() } else { &[] };
    let tau = static_torques(model, &truth.params, reels, &visit.truth.q, true);
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    for j in 0..JOINTS {
        let deflection = visit.truth.q[j] - visit.truth.q_drive[j];
        worst = worst.max((deflection - tau[j] / k[j]).abs());
        largest = largest.max((tau[j] / k[j]).abs());
    }
    (worst, largest)
}

fn tight(stiffness: [f64; JOINTS]) -> PhysicsConfig {
    PhysicsConfig {
        stiffness: stiffness.to_vec(),
        // Settled to far below the bound, so the test measures the drive, not the stop rule.
        settle_dq: 1e-13,
        settle_velocity: 1e-10,
        max_settle_steps: 20_000,
        ..PhysicsConfig::default()
    }
}

fn measured_poses(model: &Model, n: usize) -> Vec<Pose> {
    poses::uniform(&model.rig().workspace, n, 77)
}

#[test]
fn settled_deflection_is_static_torque_over_stiffness() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 3);
    // Distinct stiffness per joint, so a mix-up of joints cannot pass.
    for k in [[5e4; JOINTS], [1e4, 2e4, 3e4, 4e4, 6e4, 1e5]] {
        let cfg = tight(k);
        let mut bench = Bench::new(&model, &truth, &cfg, 4).unwrap();
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        let mut gravity_only: f64 = 0.0;
        for q in measured_poses(&model, 8) {
            let v = bench.visit(&q).unwrap();
            let (e, l) = compliance_error(&model, &truth, &bench, &v, &k, true);
            worst = worst.max(e);
            largest = largest.max(l);
            gravity_only =
                gravity_only.max(compliance_error(&model, &truth, &bench, &v, &k, false).0);
        }
        println!(
            "K = {k:?}: |deflection − τ/K| ≤ {worst:.2e} rad, largest τ/K {largest:.2e} rad, {gravity_only:.2e} rad if the wires are left out"
        );
        assert!(worst <= 1e-8, "K = {k:?}: {worst:e} rad");
        // The load is real: gravity deflects the shoulder by far more than the bound.
        assert!(
            largest > 1e-4,
            "K = {k:?}: largest deflection {largest:e} rad"
        );
    }
}

#[test]
fn springs_settle_exactly_whatever_dt_while_motors_keep_a_bias() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 3);
    let k = [5e4; JOINTS];
    let q = measured_poses(&model, 1)[0];
    let mut settled = Vec::new();
    for dt in [1e-3, 5e-4] {
        let cfg = PhysicsConfig { dt, ..tight(k) };
        let mut bench = Bench::new(&model, &truth, &cfg, 4).unwrap();
        let v = bench.visit(&q).unwrap();
        let (e, _) = compliance_error(&model, &truth, &bench, &v, &k, true);
        println!("springs, dt = {dt}: |deflection − τ/K| = {e:.2e} rad");
        assert!(e <= 1e-8, "springs at dt = {dt}: {e:e} rad");
        settled.push(v.truth.q);
    }
    let spread = (0..JOINTS)
        .map(|j| (settled[0][j] - settled[1][j]).abs())
        .fold(0.0, f64::max);
    assert!(spread <= 1e-9, "springs depend on dt: {spread:e} rad");

    let cfg = PhysicsConfig {
        drive: Drive::Motor,
        solver_iterations: 4,
        settle_dq: 1e-12,
        settle_velocity: 1e-9,
        ..tight(k)
    };
    let mut bench = Bench::new(&model, &truth, &cfg, 4).unwrap();
    let v = bench.visit(&q).unwrap();
    let (e, _) = compliance_error(&model, &truth, &bench, &v, &k, true);
    println!("force-based motors, dt = 1e-3, 4 iterations: |deflection − τ/K| = {e:.2e} rad");
    assert!(
        e > 1e-7,
        "the motors' static bias ({e:e} rad) has vanished: revisit the choice of springs"
    );
}
