//! `plan-poses` at the size of the issue: 102 poses of 5,000 candidates on
//! the six-sensor isotropic rig, by O1 (DETMAX). Split into the feasibility
//! screening of the candidates, the rows (identifiable subset and scaled
//! Jacobian rows), the exchange, and the whole choice; then the same with
//! `--objective predicted` (its context, its exchange, and a whole
//! `plan_with_control` run with one random grid). Last, what the default
//! scenario plans before its bench runs: its 102 poses drawn reachable from
//! home (`pose_set`) and the route through them (`route`).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use wirecal::bench::PhysicsConfig;
use wirecal::design::plan::{self, NominalRig, Objective};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;

fn bench(c: &mut Criterion) {
    let model = Model::new(
        Robot::load("doghi").unwrap(),
        Rig::load("isotropic").unwrap(),
    );
    let physics = PhysicsConfig::default();
    let opts = plan::GridOptions {
        n: 102,
        candidates: 5000,
        objective: Objective::O1,
        full_range: false,
        seed: 1,
        random_grids: 1,
        priority: Default::default(),
        rtol: wirecal::identify::RTOL,
    };
    let rig = NominalRig::new(&model, &physics).unwrap();
    let ranges = &model.rig().workspace;
    let screened = plan::screen(&rig, ranges, opts.candidates, 1);
    let (cand, _) = plan::prepare(&model, &screened.feasible, &opts).unwrap();
    let start = plan::random_grid(cand.len(), opts.n, 2);
    let mut g = c.benchmark_group("plan_102_of_5000");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("feasibility", |b| {
        b.iter(|| plan::screen(&rig, ranges, black_box(opts.candidates), 1))
    });
    g.bench_function("rows", |b| {
        b.iter(|| plan::prepare(&model, black_box(&screened.feasible), &opts).unwrap())
    });
    g.bench_function("exchange", |b| {
        b.iter(|| plan::exchange(&cand, Objective::O1, black_box(start.clone())).unwrap())
    });
    g.bench_function("total", |b| {
        b.iter(|| {
            let rig = NominalRig::new(&model, &physics).unwrap();
            let s = plan::screen(&rig, ranges, black_box(opts.candidates), 1);
            let (cand, _) = plan::prepare(&model, &s.feasible, &opts).unwrap();
            let start = plan::random_grid(cand.len(), opts.n, 2);
            plan::exchange(&cand, Objective::O1, start).unwrap()
        })
    });
    g.finish();
    // `--objective predicted` (same grid size, 50 control poses in the
    // workspace): the objective's context, then DETMAX and the exchange.
    let control = wirecal::model::poses::uniform(ranges, 50, 3);
    let physics_budget =
        wirecal::design::predict::NoiseBudget::from_bench(&model.rig().hardware, &physics, 0.0);
    let (_, analysis) = plan::prepare(&model, &screened.feasible, &opts).unwrap();
    let context = || {
        plan::predicted::Context::new(
            &model,
            &screened.feasible,
            &cand,
            &analysis.selected,
            &physics_budget,
            &control,
        )
        .unwrap()
    };
    let ctx = context();
    let mut g = c.benchmark_group("plan_predicted_102_of_5000");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("context", |b| b.iter(context));
    g.bench_function("exchange", |b| {
        b.iter(|| plan::predicted::optimise(&cand, &ctx, black_box(start.clone())).unwrap())
    });
    g.bench_function("total", |b| {
        b.iter(|| {
            let mut o = opts.clone();
            o.objective = Objective::Predicted;
            plan::plan_with_control(&model, &physics, &o, black_box(&control)).unwrap()
        })
    });
    g.finish();
}

/// The default scenario's planning before the run.
fn scenario(c: &mut Criterion) {
    use wirecal::seeds::Seeds;
    use wirecal::study::{pipeline, scenario};
    let loaded = scenario::load(None, &[], None).unwrap();
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let seed = Seeds::from_master(s.seed).poses;
    let poses = pipeline::pose_set(s, &model, seed).unwrap();
    let mut g = c.benchmark_group("default_scenario_plan");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("reachable_draw", |b| {
        b.iter(|| pipeline::pose_set(s, &model, black_box(seed)).unwrap())
    });
    g.bench_function("route", |b| {
        b.iter(|| pipeline::route(s, &model, black_box(&poses), poses.len()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench, scenario);
criterion_main!(benches);
