//! Moves and holds stepped coarsely (`physics.move_dt`, `physics.hold_dt`,
//! the slide's own) against the 1 kHz reference: the same bench, truth, seed
//! and poses run both ways, every dwell compared.

use crate::fixtures::{model, model_with, visit_all};
use wirecal::bench::{Bench, Outcome, Phase, PhysicsConfig, Sample};
use wirecal::model::poses;
use wirecal::truth::{Perturbation, Truth};

/// The isotropic rig without the samples' white noise: it dithers each
/// sample across the encoder's edges, so a settled state 1e-9 m apart could
/// flip a count; the noise draws themselves are the same both ways (each
/// visit's own stream).
fn quiet_isotropic() -> wirecal::model::Model {
    model_with(
        "isotropic",
        wirecal::model::SensorHardware {
            sample_noise: 0.0,
            ..wirecal::model::Rig::load("isotropic").unwrap().hardware
        },
    )
}

/// Runs the same bench, truth, seed and poses with `reference` and `coarse`
/// physics, and asserts every dwell agrees: the readings within 1e-9 m, the
/// counts, the settled wires and joints within 1e-9, and the hold samples
/// (what a replay averages) count for count. Returns the poses measured.
fn assert_same_dwells(reference: &PhysicsConfig, coarse: &PhysicsConfig, n_poses: usize) -> usize {
    let model = quiet_isotropic();
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 7);
    let poses = poses::uniform(&model.rig().workspace, n_poses, 3);
    let run = |cfg: &PhysicsConfig| {
        // The dwells are compared; the check along the moves, whose clash
        // times follow the move's step, is on_the_way.rs's.
        let cfg = PhysicsConfig {
            check_moves: false,
            ..cfg.clone()
        };
        let mut bench = Bench::new(&model, &truth, &cfg, 5).unwrap();
        visit_all(&mut bench, &poses)
    };
    let (reference_visits, ref_samples) = run(reference);
    let (coarse_visits, samples) = run(coarse);
    assert_eq!(reference_visits.len(), coarse_visits.len());
    let mut measured = 0;
    for (r, c) in reference_visits.iter().zip(&coarse_visits) {
        let k = r.index;
        // The same moves; the dwell may settle a step or two sooner or later.
        assert_eq!(r.move_steps, c.move_steps, "visit {k}");
        match (&r.outcome, &c.outcome) {
            (Outcome::Measured(a), Outcome::Measured(b)) => {
                measured += 1;
                assert_eq!(a.counts, b.counts, "visit {k}: encoder counts");
                for (x, y) in a.metres.iter().zip(&b.metres) {
                    assert!((x - y).abs() <= 1e-9, "visit {k}: reading {x} against {y}");
                }
            }
            // The same reasons, as a user reads them (their distances agree to 1e-15 m).
            (Outcome::Infeasible(a), Outcome::Infeasible(b)) => {
                let said = |r: &[wirecal::bench::Infeasible]| -> Vec<String> {
                    r.iter().map(ToString::to_string).collect()
                };
                assert_eq!(said(a), said(b), "visit {k}");
            }
            (a, b) => panic!("visit {k}: {a:?} against {b:?}"),
        }
        // Below the counts: the settled state itself.
        for (a, b) in r.truth.wires.iter().zip(&c.truth.wires) {
            assert!(
                (a.length - b.length).abs() <= 1e-9,
                "visit {k}: wire length {} against {} m",
                a.length,
                b.length
            );
        }
        for j in 0..6 {
            assert!(
                (r.truth.q[j] - c.truth.q[j]).abs() <= 1e-9,
                "visit {k} joint {j}"
            );
        }
    }
    // The still stretch a replay averages (the hold after settling, which
    // ends each dwell): the same counts, sample for sample.
    let hold = (reference.hold_time * reference.sample_rate) as usize;
    let holds = |s: &[Sample], visit: usize| -> Vec<Vec<i64>> {
        let dwell: Vec<_> = s
            .iter()
            .filter(|s| s.visit == visit && s.phase == Phase::Dwell)
            .collect();
        dwell[dwell.len() - hold..]
            .iter()
            .map(|s| s.counts.clone())
            .collect()
    };
    let mut differ = 0;
    for v in &reference_visits {
        let (a, b) = (holds(&ref_samples, v.index), holds(&samples, v.index));
        assert_eq!(a.len(), b.len(), "visit {}: hold samples", v.index);
        differ += a.iter().zip(&b).filter(|(x, y)| x != y).count();
    }
    assert_eq!(differ, 0, "hold samples whose counts differ");
    measured
}

#[test]
fn coarse_moves_give_the_reference_dwells() {
    let reference = PhysicsConfig {
        move_dt: 1e-3,
        ..PhysicsConfig::default()
    };
    let measured = assert_same_dwells(&reference, &PhysicsConfig::default(), 12);
    assert!(measured >= 8, "only {measured} poses measured");
}

#[test]
fn coarse_holds_give_the_reference_dwells() {
    // The default bench's compliant joints, and the rigid, repeatable robot
    // of the Figure-10 studies, each against its holds stepped at 1 kHz.
    let rigid = PhysicsConfig {
        stiffness: vec![1e12; 6],
        joint_repeatability: vec![0.0; 6],
        lost_motion: vec![0.0; 6],
        ..PhysicsConfig::default()
    };
    for coarse in [PhysicsConfig::default(), rigid] {
        let reference = PhysicsConfig {
            hold_dt: coarse.dt,
            ..coarse.clone()
        };
        let measured = assert_same_dwells(&reference, &coarse, 12);
        assert!(measured >= 8, "only {measured} poses measured");
    }
}

#[test]
fn coarse_slide_moves_and_holds_give_the_reference_characterisation() {
    use wirecal::bench::characterise::{self, Protocol};
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 7);
    // A short stroke keeps the 1 kHz reference cheap; the moves are as long as the full test's.
    let run = |move_dt: f64, hold_dt: f64| {
        let mut p = Protocol {
            stroke: 0.2,
            passes: 2,
            ..Protocol::default()
        };
        p.slide.move_dt = move_dt;
        p.slide.hold_dt = hold_dt;
        characterise::sensor(&model, &truth, 0, &p, 9).unwrap()
    };
    let slide = Protocol::default().slide;
    let reference = run(1e-3, 1e-3);
    for (move_dt, hold_dt) in [(slide.move_dt, 1e-3), (slide.move_dt, slide.hold_dt)] {
        let coarse = run(move_dt, hold_dt);
        assert_eq!(reference.points.len(), coarse.points.len());
        for (r, c) in reference.points.iter().zip(&coarse.points) {
            assert_eq!(r.m_ref_m, c.m_ref_m, "reference encoder at {r:?}");
            assert!(
                (r.m_sensor_m - c.m_sensor_m).abs() <= 1e-9,
                "sensor {} against {} m (move_dt {move_dt}, hold_dt {hold_dt})",
                r.m_sensor_m,
                c.m_sensor_m
            );
        }
        assert_eq!(reference.degree, coarse.degree);
    }
}
