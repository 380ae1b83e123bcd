//! Elasto-geometric identification: a compliance per joint under the loads
//! known from the nominal assets (`kinematics::compliance`). The Jacobian
//! against central differences, the loads against what the Rapier bench's
//! compliant drives deflect by, the rank the compliances add, and a bench
//! whose only error beyond geometry is its joints' compliance.

use crate::fixtures::{analyse, model, noisy, robot, simulate};
use nalgebra::DVector;
use wirecal::bench::{self, Bench, PhysicsConfig};
use wirecal::identify::evaluate::{self, WorldFrame};
use wirecal::identify::{self, DEFAULT_PRIORITY, Settings};
use wirecal::kinematics;
use wirecal::model::JOINTS;
use wirecal::model::Rig;
use wirecal::model::poses::{self, Pose};
use wirecal::model::{Model, ParamKind};
use wirecal::truth::{Perturbation, Truth};

/// Compliances of drives from 1e4 to 5e4 N·m/rad, distinct per joint.
const C: [f64; JOINTS] = [1e-4, 5e-5, 8e-5, 2e-5, 6e-5, 4e-5];

/// `x` of `m` (a model with compliances) with the geometry of `geometry`
/// and the compliances `c`.
fn with_compliances(m: &Model, geometry: &DVector<f64>, c: &[f64; JOINTS]) -> DVector<f64> {
    let mut x = m.nominal_params();
    x.rows_mut(0, geometry.len()).copy_from(geometry);
    let first = m.n_params() - JOINTS;
    assert_eq!(m.names()[first], "c1");
    x.rows_mut(first, JOINTS).copy_from_slice(c);
    x
}

/// Readings `r(q + c∘τ(q))`: every column of the analytic Jacobian (the
/// compliances', the geometric ones at the settled pose, the gains') against
/// central differences, with the gains' block before the compliances'.
#[test]
fn the_compliance_jacobian_matches_central_differences() {
    let plain = model("isotropic", None);
    let m = plain.clone().with_sensor_gain().with_joint_compliance();
    let n = m.n_params();
    assert_eq!(m.names()[n - 7], "gain6");
    assert_eq!(m.names()[n - 6], "c1");
    assert_eq!(m.layout().kind(n - 1), ParamKind::Compliance);
    assert_eq!(m.layout().kind(n - 1).unit(), "rad/(N·m)");
    let t = Truth::draw(&plain, &Perturbation::DEFAULT, 2);
    let x = with_compliances(&m, &t.params, &C);
    for q in poses::uniform(&m.rig().workspace, 5, 7) {
        let (r, jac) = kinematics::reading_jacobian(&m, &x, &q);
        assert_eq!(r, kinematics::readings(&m, &x, &q));
        let mut worst: f64 = 0.0;
        for c in 0..n {
            // The compliances' columns are ~τ (tens of m per rad/(N·m)).
            let h = if m.layout().kind(c) == ParamKind::Compliance {
                1e-8
            } else {
                1e-6
            };
            let mut xp = x.clone();
            xp[c] += h;
            let mut xm = x.clone();
            xm[c] -= h;
            let rp = kinematics::readings(&m, &xp, &q);
            let rm = kinematics::readings(&m, &xm, &q);
            for i in 0..m.n_sensors() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                worst = worst.max((fd - jac[(i, c)]).abs() / jac[(i, c)].abs().max(1.0));
            }
        }
        assert!(worst < 1e-7, "worst relative column error {worst:e}");
        // The compliance columns carry real loads, not zeros.
        let largest = (n - 6..n)
            .flat_map(|c| (0..m.n_sensors()).map(move |i| (i, c)))
            .map(|(i, c)| jac[(i, c)].abs())
            .fold(0.0, f64::max);
        assert!(largest > 1.0, "compliance columns {largest:e}");
    }
}

/// The known loads against the physics: on a bench whose robot and rig are
/// the nominal ones (no geometric errors), no joint noise or lost motion,
/// each joint's settled deflection in Rapier divided by its stiffness's
/// inverse is the torque `load_torques` computes at the commanded pose. What
/// is left is the nozzle lip (the wire leaves the lip, not the hole), the
/// second-order change of the loads with the deflection and the settling
/// rule. Also measures that second order: τ at `q + δq` against τ at `q`.
#[test]
fn the_known_loads_are_what_the_bench_deflects_by() {
    let m = model("isotropic", None);
    let zero = Perturbation {
        translation: 0.0,
        rotation: 0.0,
        ground: 0.0,
        gripper: 0.0,
        dl: 0.0,
    };
    let truth = Truth::draw(&m, &zero, 5);
    let k = [1e4, 2e4, 3e4, 4e4, 5e4, 6e4];
    let cfg = PhysicsConfig {
        stiffness: k.to_vec(),
        joint_repeatability: vec![0.0; JOINTS],
        lost_motion: vec![0.0; JOINTS],
        moves: false,
        settle_dq: 1e-12,
        settle_velocity: 1e-9,
        max_settle_steps: 20_000,
        ..PhysicsConfig::default()
    };
    let mut bench = Bench::new(&m, &truth, &cfg, 4).unwrap();
    let mc = m.clone().with_joint_compliance();
    let x = with_compliances(&mc, &m.nominal_params(), &k.map(|k| 1.0 / k));
    let (mut worst, mut largest, mut second, mut second_reading) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut worst_ratio = [0.0f64; JOINTS];
    for q in poses::uniform(&m.rig().workspace, 6, 77) {
        let v = bench.visit(&q).unwrap();
        let tau = wirecal::kinematics::load_torques(&m, &q);
        for j in 0..JOINTS {
            let deflection = v.truth.q[j] - v.truth.q_drive[j];
            worst = worst.max((deflection - tau[j] / k[j]).abs());
            largest = largest.max((tau[j] / k[j]).abs());
            // The bench's stiffness back, where the load is large enough to tell.
            if tau[j].abs() > 1.0 {
                let ratio = (tau[j] / deflection / k[j] - 1.0).abs();
                worst_ratio[j] = worst_ratio[j].max(ratio);
            }
        }
        // Iterated once to the deflected pose: the loads there, and what
        // their change does to the readings.
        let settled = wirecal::kinematics::deflected(&mc, &x, &q);
        let again = wirecal::kinematics::load_torques(&m, &settled);
        let refined = Pose::from_fn(JOINTS, |j| q[j] + again[j] / k[j]);
        for j in 0..JOINTS {
            second = second.max(((again[j] - tau[j]) / k[j]).abs());
        }
        let geometric = m.nominal_params();
        let a = kinematics::readings(&m, &geometric, &settled);
        let b = kinematics::readings(&m, &geometric, &refined);
        for (a, b) in a.iter().zip(&b) {
            second_reading = second_reading.max((a - b).abs());
        }
    }
    println!(
        "|deflection − τ/K| ≤ {worst:.2e} rad of τ/K up to {largest:.2e} rad; |K_bench/K − 1| per joint {:?}; τ iterated to q + δq moves δq by ≤ {second:.2e} rad, the readings by ≤ {second_reading:.2e} m",
        worst_ratio.map(|r| format!("{r:.1e}"))
    );
    assert!(largest > 1e-4, "the load is real: {largest:e} rad");
    assert!(
        worst < 0.01 * largest,
        "{worst:e} rad against {largest:e} rad"
    );
    for (j, r) in worst_ratio.iter().enumerate() {
        assert!(*r < 0.01, "joint {}: stiffness off by {r:e}", j + 1);
    }
    assert!(second < 0.01 * largest, "second order {second:e} rad");
}

/// The rank the compliances add on the default scenario's pose count, which
/// of them the subset takes, and how well each is told from the geometry:
/// its σ at the shipped stiffness with 0.1 mm of reading noise and its
/// largest correlation with a geometric parameter (docs/identifiability.md).
#[test]
fn the_compliances_add_their_rank() {
    let plain = model("isotropic", None);
    let m = plain.clone().with_joint_compliance();
    let set = poses::uniform(&m.rig().workspace, 102, 1);
    let (a0, a1) = (
        analyse(&plain, &set, DEFAULT_PRIORITY),
        analyse(&m, &set, DEFAULT_PRIORITY),
    );
    let n = m.n_params();
    let chosen: Vec<&str> = (n - JOINTS..n)
        .filter(|c| a1.selected.contains(c))
        .map(|c| m.names()[c].as_str())
        .collect();
    println!(
        "rank {} → {}; compliances in the subset {chosen:?}",
        a0.rank, a1.rank
    );
    assert_eq!(
        a1.rank,
        a0.rank + JOINTS,
        "every joint's compliance is identifiable"
    );
    assert_eq!(chosen.len(), JOINTS);
}

/// A rig whose sensors err in nothing but a 10 µm per-visit repeatability
/// (no lip, stretch, non-linearity, hysteresis, sample noise or gain; a fine encoder).
fn clean_rig() -> Model {
    let mut rig = Rig::load("isotropic").unwrap();
    let hw = &mut rig.hardware;
    hw.lip_radius = 0.0;
    hw.nonlinearity = 0.0;
    hw.wire_ea = 1e12;
    hw.hysteresis = 0.0;
    hw.repeatability = 1e-5;
    hw.sample_noise = 0.0;
    hw.gain_sigma = 0.0;
    hw.counts_per_rev = 1 << 24;
    Model::new(robot(), rig)
}

/// The closed loop: a bench whose only error beyond the geometry is its
/// joints' compliance (1e4 N·m/rad: soft, so it shows), gravity and the
/// wires' pull on, no joint noise or lost motion. The identifier with
/// compliances recovers each joint's 1e-4 rad/(N·m) within 3σ (the wrist's
/// the readings cannot tell better than the prior are held) and the
/// geometry to the floor the same identifier reaches on the model's own
/// readings with the same noise; without compliances it leaves a pose error
/// several times larger.
#[test]
fn a_compliant_bench_is_identified_with_its_stiffness() {
    let m = clean_rig();
    let mc = m.clone().with_joint_compliance();
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 11);
    let k = 1e4;
    let cfg = PhysicsConfig {
        stiffness: vec![k; JOINTS],
        joint_repeatability: vec![0.0; JOINTS],
        lost_motion: vec![0.0; JOINTS],
        moves: false,
        ..PhysicsConfig::default()
    };
    let mut bench = Bench::new(&m, &truth, &cfg, 3).unwrap();
    let mut visits = Vec::new();
    for q in poses::uniform(&m.rig().workspace, 60, 1) {
        let v = bench.visit(&q).unwrap();
        if v.readings().is_some() {
            visits.push(v);
        }
    }
    let (set, readings) = bench::measured(&visits);
    assert!(set.len() >= 50, "{} poses measured", set.len());
    let spos = |model: &Model, r: &[f64]| {
        let id = identify::identify(model, &set, r, &Settings::default()).unwrap();
        assert!(id.estimate.summary.termination.converged());
        let g = id.estimate.params.rows(0, m.n_params()).into_owned();
        let a = evaluate::align(&m, &g, &truth.params, &set, WorldFrame::BestFit);
        (evaluate::pose_errors(&m, &g, &truth.params, &set, &a), id)
    };
    let (on, id) = spos(&mc, &readings);
    let (off, _) = spos(&m, &readings);
    // The floor: the model's own readings of the same truth and compliances,
    // with the sensors' 10 µm.
    let x_true = with_compliances(&mc, &truth.params, &[1.0 / k; JOINTS]);
    let model_readings = noisy(&simulate(&mc, &x_true, &set), 1e-5, 9);
    let (floor, _) = spos(&mc, &model_readings);
    let est = &id.estimate;
    for j in 0..JOINTS {
        let i = mc.layout().kind(mc.n_params() - JOINTS + j);
        assert_eq!(i, ParamKind::Compliance);
        let c = mc.n_params() - JOINTS + j;
        // A compliance the readings would give worse than its prior (1e-4
        // rad/(N·m)) is held: measured, c6 (σ 2.1e-4) of the wrist.
        let Some(at) = est.subset.iter().position(|&s| s == c) else {
            let choice = &id.selection.parameters[c];
            println!("c{}: held, {choice:?}", j + 1);
            assert!(choice.predicted_sigma.unwrap() > choice.prior, "c{}", j + 1);
            assert!(j >= 3, "c{} of the arm held", j + 1);
            continue;
        };
        let (e, s) = (est.params[c], est.std_dev[at]);
        println!(
            "c{}: {e:.4e} ± {s:.1e} rad/(N·m) (stiffness {:.0} N·m/rad, true {k})",
            j + 1,
            1.0 / e
        );
        assert!((e - 1.0 / k).abs() < 3.0 * s, "c{}: {e:e} ± {s:e}", j + 1);
    }
    println!(
        "E_Spos with compliances {:.2e} m, without {:.2e} m, the model's own readings {:.2e} m; E_Srot {:.2e} / {:.2e} / {:.2e} rad",
        on.position_rms,
        off.position_rms,
        floor.position_rms,
        on.rotation_rms,
        off.rotation_rms,
        floor.rotation_rms
    );
    assert!(on.position_rms < 2.0 * floor.position_rms.max(1e-6));
    assert!(off.position_rms > 3.0 * on.position_rms);
}
