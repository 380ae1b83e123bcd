//! Rerun recordings: the replay path (readings and the nominal model, no
//! truth) and the identification, written to a file; and the errors on bad
//! calls. `tools/check_rrd.sh` reads such files back with rerun's own tools.

use crate::fixtures::{drawn, model};
use nalgebra::DVector;
use std::path::PathBuf;
use wirecal::identify::{self, Measurements, Settings};
use wirecal::model::poses;
use wirecal::truth::Perturbation;
use wirecal::viz::{Recording, RecordingOptions, Variant};

/// Reads `path` back with Rerun's own decoder (`tools/check_rrd.sh`: PyPI
/// rerun-sdk 0.36.3's `rerun rrd verify`, `rrd print` and its Python
/// `RrdReader`) and checks the entity paths and counts `args` give
/// (docs/viz.md, "Checking a recording with Rerun's own tools").
fn check_rrd(path: &std::path::Path, args: &[&str]) {
    let tool = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/check_rrd.sh");
    let out = std::process::Command::new(tool)
        .arg(path)
        .args(args)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{}: {said}", path.display());
}

fn out(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("viz")
        .join(name)
}

/// Writes a replay-style recording: model readings at the truth, drawn on the
/// nominal model, then identified.
fn write_replay(path: &std::path::Path) -> usize {
    let model = model("isotropic", None);
    let (_, set, readings) = drawn(&model, 7, 20, 3);
    let nominal = model.nominal_params();
    let mut rec = Recording::create(path, &model, &RecordingOptions::default()).unwrap();
    let n = model.n_sensors();
    for (k, q) in set.iter().enumerate() {
        rec.set_time(k, k as f64 * 2.0);
        rec.log_measurement(
            Variant::Nominal,
            &nominal,
            q,
            &readings[k * n..(k + 1) * n],
            1e-3,
        )
        .unwrap();
    }
    let est = identify::identify(&model, &set, &readings, &Settings::default())
        .unwrap()
        .estimate;
    let data = Measurements {
        poses: &set,
        readings: &readings,
    };
    let stamps: Vec<(usize, f64)> = (0..set.len()).map(|k| (k, k as f64 * 2.0)).collect();
    rec.log_identification(&est, &data, &stamps, 1e-3).unwrap();
    rec.finish().unwrap();
    est.summary.iterations.len()
}

#[test]
fn a_replay_recording_is_written_as_an_rrd_file() {
    let path = out("replay.rrd");
    let _ = std::fs::remove_file(&path);
    let iterations = write_replay(&path);
    assert!(iterations >= 1);
    let bytes = std::fs::read(&path).unwrap();
    // Rerun's RRD stream header.
    assert_eq!(&bytes[..4], b"RRF2", "not an RRD file: {:?}", &bytes[..4]);
    // 20 poses × two ghosts of 7 transforms and 6 wires at least: well over a few kB.
    assert!(bytes.len() > 20_000, "only {} bytes", bytes.len());
    // Decoded: the model, both ghosts with six wire strips a row, the 20
    // poses' residuals before and after, the iterations and the report (a
    // whole run's recordings are read back so by .ci/run, at ~6 s each).
    check_rrd(
        &path,
        &[
            "--sensors",
            "S1,S2,S3,S4,S5,S6",
            "--variants",
            "nominal,identified",
            "--measured",
            "20",
        ],
    );
}

#[test]
fn spawn_without_a_viewer_fails_clearly_before_writing() {
    let path = out("spawn.rrd");
    let _ = std::fs::remove_file(&path);
    let options = RecordingOptions {
        spawn: true,
        viewer: Some(PathBuf::from("/nonexistent/rerun")),
        ..RecordingOptions::default()
    };
    let err = match Recording::create(&path, &model("isotropic", None), &options) {
        Ok(_) => panic!("spawning a missing viewer succeeded"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("spawn: cannot start a Rerun viewer"), "{err}");
    assert!(err.contains("pip install rerun-sdk==0.36.3"), "{err}");
    assert!(
        !path.exists(),
        "a file was written although the viewer failed"
    );
}

#[test]
fn bad_calls_get_errors_that_say_what_was_expected() {
    let model = model("isotropic", None);
    let mut rec = Recording::create(&out("bad.rrd"), &model, &RecordingOptions::default()).unwrap();
    let short = DVector::zeros(3);
    let q = model.rig().home;
    let e = rec.log_robot(Variant::Nominal, &short, &q).unwrap_err();
    assert!(e.to_string().contains("expected"), "{e}");
    let nominal = model.nominal_params();
    let e = rec
        .log_measurement(Variant::Nominal, &nominal, &q, &[0.0; 2], 1e-3)
        .unwrap_err();
    assert!(e.to_string().contains("6 readings"), "{e}");
    let wires = rec.model_wires(&nominal, &q, &[0.0; 6]);
    let e = rec
        .log_wires(
            Variant::Nominal,
            &wires[..5],
            wirecal::viz::WireColour::Residual { scale: 1e-3 },
        )
        .unwrap_err();
    assert!(e.to_string().contains("expected 6 wires"), "{e}");
    rec.finish().unwrap();
}

#[test]
fn bench_samples_need_the_bench_logged_first() {
    use wirecal::bench::{Bench, PhysicsConfig};
    use wirecal::truth::Truth;
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let bench = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 1).unwrap();
    let home = bench.home_visit().unwrap();
    let mut rec =
        Recording::create(&out("order.rrd"), &model, &RecordingOptions::default()).unwrap();
    let e = rec.log_visit(home).unwrap_err();
    assert!(e.to_string().contains("log_bench first"), "{e}");
    rec.log_bench(&bench, &truth.params).unwrap();
    rec.log_visit(home).unwrap();
    rec.finish().unwrap();
}

#[test]
fn whole_recordings_of_a_scenario_run_and_of_its_replay() {
    use wirecal::log::replay_file;
    use wirecal::study::pipeline;
    use wirecal::study::pipeline::record_simulation as record_mcap;
    use wirecal::study::scenario;
    let loaded = scenario::load(
        None,
        &["poses.count=10".into(), "identification.splits=[10]".into()],
        None,
    )
    .unwrap();
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let mut samples = Vec::new();
    let sim = pipeline::simulate(s, model, s.seed, &mut |x| samples.push(x.clone())).unwrap();
    assert!(!samples.is_empty());

    let rrd = out("scenario.rrd");
    wirecal::viz::record_simulation(&rrd, &sim, &samples, None, &RecordingOptions::default())
        .unwrap();
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2");

    let mcap = out("scenario.mcap");
    std::fs::create_dir_all(mcap.parent().unwrap()).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(&mcap).unwrap());
    record_mcap(file, &loaded, &sim, &samples).unwrap();
    let replay = replay_file(&mcap, &Default::default()).unwrap();
    let rrd = out("scenario-replay.rrd");
    wirecal::viz::record_replay(&rrd, &replay, &RecordingOptions::default()).unwrap();
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2");
    assert!(bytes.len() > 20_000, "only {} bytes", bytes.len());
}

/// The recording's thread (`viz::BenchRecorder`): an error there (here a
/// sample with a reading short) comes back from `finish` naming the file and
/// what was expected, and the unfinished file is removed; a recorder dropped
/// unfinished (a failed run) leaves no file; `finish` without the end is a
/// usage error, not a recording that silently lacks its identification.
#[test]
fn the_recording_thread_reports_its_errors_and_leaves_no_half_file() {
    use wirecal::bench::{Bench, PhysicsConfig};
    use wirecal::truth::Truth;
    use wirecal::viz::BenchRecorder;
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 1).unwrap();
    let mut samples = Vec::new();
    let q = poses::uniform(&model.rig().workspace, 1, 3)[0];
    let visit = bench
        .visit_sampled(&q, &mut |s| samples.push(s.clone()))
        .unwrap();
    let sim = wirecal::bench::Simulation {
        steps: 0,
        sim_time: visit.dwell_end,
        model: model.clone(),
        truth: truth.clone(),
        visits: vec![visit.clone()],
        route: Default::default(),
    };
    let options = RecordingOptions::default();

    let path = out("thread-error.rrd");
    let mut rec = BenchRecorder::start(&path, &model, &truth.params, &options).unwrap();
    let mut bad = samples[0].clone();
    bad.readings.pop();
    rec.sample(&bad);
    for s in &samples {
        rec.sample(s);
    }
    rec.visit(&visit);
    rec.identified(&sim, None);
    let e = rec.finish().unwrap_err().to_string();
    assert!(e.contains(&path.display().to_string()), "{e}");
    assert!(e.contains("expected 6 readings"), "{e}");
    assert!(!path.exists(), "the unfinished recording was left behind");

    let path = out("thread-dropped.rrd");
    let rec = BenchRecorder::start(&path, &model, &truth.params, &options).unwrap();
    rec.sample(&samples[0]);
    drop(rec);
    assert!(
        !path.exists(),
        "a recording dropped unfinished was left behind"
    );

    let path = out("thread-no-end.rrd");
    let rec = BenchRecorder::start(&path, &model, &truth.params, &options).unwrap();
    let e = rec.finish().unwrap_err().to_string();
    assert!(e.contains("before BenchRecorder::identified"), "{e}");
    assert!(!path.exists());

    let path = out("thread-ok.rrd");
    let mut rec = BenchRecorder::start(&path, &model, &truth.params, &options).unwrap();
    for s in &samples {
        rec.sample(s);
    }
    rec.visit(&visit);
    rec.identified(&sim, None);
    rec.finish().unwrap();
    assert_eq!(&std::fs::read(&path).unwrap()[..4], b"RRF2");
}
