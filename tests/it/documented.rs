//! Behaviours the documentation (README, docs/, `--help`) promises, one test each,
//! each quoting the sentence it holds the code to.

use crate::fixtures::{csv_of, drawn, metadata, model, scratch, wirecal};
use nalgebra::DVector;
use std::io::Cursor;
use std::path::Path;
use wirecal::identify::ekf::{self, EkfOptions};
use wirecal::identify::{self, Estimator, Measurements, Settings, evaluate};
use wirecal::log::{Origin, Recorder, read_log, record_model_run, topic};
use wirecal::truth::Perturbation;

/// docs/mcap.md: "`wirecal import DATA.csv --robot doghi --rig isotropic
/// [--sensors N] [--resolution M] -o LOG.mcap` (`--resolution` in metres per
/// count defaults to the rig's `[sensor_hardware]` resolution)", and
/// "`/wire/length` … readings (counts × resolution)". The resolution is
/// computed here from the asset's own `drum_radius` and `counts_per_rev`
/// (drum circumference / counts per revolution), not by the rig's method.
#[test]
fn import_without_a_resolution_uses_the_rigs_drum_and_counts_per_revolution() {
    let dir = scratch("doc-import-resolution");
    let asset: toml::Table = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/rigs/isotropic.toml"),
    )
    .unwrap()
    .parse()
    .unwrap();
    let hw = &asset["sensor_hardware"];
    let radius = hw["drum_radius"].as_float().unwrap();
    let counts_per_rev = hw["counts_per_rev"].as_integer().unwrap() as f64;
    let res = 2.0 * std::f64::consts::PI * radius / counts_per_rev;
    let m = metadata(Origin::Import, 100.0)
        .model(Path::new("m"))
        .unwrap();
    let (x, set, _) = drawn(&m, 8, 6, 8);
    let csv = dir.join("data.csv");
    std::fs::write(&csv, csv_of(&m, &x, &set, res)).unwrap();
    let counts: Vec<Vec<i64>> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(2)
        .map(|l| l.split(',').skip(7).map(|c| c.parse().unwrap()).collect())
        .collect();
    let import = |extra: &[&str], log: &Path| {
        let mut args = vec![
            "import",
            csv.to_str().unwrap(),
            "--robot",
            "doghi",
            "--rig",
            "isotropic",
            "-o",
            log.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (ok, _, err) = wirecal(&args);
        assert!(ok, "{err}");
        let bytes = std::fs::read(log).unwrap();
        read_log(&bytes, log).unwrap()
    };
    let read = import(&[], &dir.join("default.mcap"));
    assert_eq!(read.metadata.resolution_m, Some(res));
    assert_eq!(read.samples.len(), counts.len());
    for (k, (s, c)) in read.samples.iter().zip(&counts).enumerate() {
        for (i, (&r, &c)) in s.readings.iter().zip(c).enumerate() {
            assert_eq!(
                r,
                c as f64 * res,
                "row {k}, sensor {i}: {r} m from {c} counts"
            );
        }
    }
    // The flag, when given, is what converts: half the resolution, half every reading.
    let read = import(
        &["--resolution", &format!("{}", 0.5 * res)],
        &dir.join("flag.mcap"),
    );
    assert_eq!(read.metadata.resolution_m, Some(0.5 * res));
    let (s, c) = (&read.samples[40], &counts[40]);
    for (&r, &c) in s.readings.iter().zip(c) {
        assert_eq!(r, c as f64 * 0.5 * res);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A model-made log: 12 poses on the isotropic rig, moves of 0.3 s and dwells of 0.4 s at 100 Hz.
fn model_log() -> Vec<u8> {
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        &metadata(Origin::Bench, 100.0),
        true,
    )
    .unwrap();
    let m = rec.model().clone();
    let (x, set, _) = drawn(&m, 4, 12, 4);
    record_model_run(&mut rec, &x, &m.rig().home, &set, (0.3, 0.4, 100.0)).unwrap();
    rec.finish().unwrap().into_inner()
}

/// docs/mcap.md, "Bad logs": "sequence gaps and summary counts that differ
/// from what was read are named". A log rewritten record for record, each
/// message keeping its sequence number, less one `/wire/length` message: the
/// replay names the channel and the count, and goes on with the rest.
#[test]
fn a_missing_sequence_number_is_named_with_its_channel_and_count() {
    let dir = scratch("doc-sequence-gap");
    let whole = model_log();
    let mut w = mcap::Writer::with_options(
        Cursor::new(Vec::new()),
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)),
    )
    .unwrap();
    let mut lengths = 0;
    let mut dropped = None;
    for m in mcap::MessageStream::new(&whole).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == topic::WIRE_LENGTH {
            lengths += 1;
            // The 50th: in the second move, away from any dwell.
            if lengths == 50 {
                dropped = Some(m.sequence);
                continue;
            }
        }
        w.write(&m).unwrap();
    }
    w.finish().unwrap();
    assert_eq!(
        dropped,
        Some(50),
        "sequence numbers are 1, 2, … per channel"
    );
    let cut = dir.join("gap.mcap");
    std::fs::write(&cut, w.into_inner().into_inner()).unwrap();
    let out = dir.join("replay");
    let (ok, _, err) = wirecal(&[
        "replay",
        cut.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains(
            "wirecal: warning: 1 messages on /wire/length are missing (gaps in its sequence numbers): part of the log was skipped"
        ),
        "{err}"
    );
    assert!(err.contains("12 poses"), "{err}");
    // The same log whole warns of nothing of the kind.
    let full = dir.join("whole.mcap");
    std::fs::write(&full, &whole).unwrap();
    let (ok, _, err) = wirecal(&[
        "replay",
        full.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok && !err.contains("sequence numbers"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// E_T of `x` over `poses` against `readings`.
fn e_t(
    m: &wirecal::model::Model,
    x: &DVector<f64>,
    set: &[wirecal::model::poses::Pose],
    r: &[f64],
) -> f64 {
    evaluate::transducer_errors(
        m,
        x,
        &Measurements {
            poses: set,
            readings: r,
        },
    )
    .rms
}

/// scenarios/table6.toml: "its EKF stopped near 1e-6 m. Our one-pass EKF
/// also stops short, at its linearisation error, which varies with the
/// truth: E_T 1.5e-6 to 8.7e-4 m over 1..6 sensors and 3 trials …, where the
/// iterated one reaches rounding" (the iterated filter's rounding:
/// tests/it/ekf.rs). On Table 6's noise-free portal readings (102 poses; 6
/// sensors and 1), with what the pipeline gives the filter in ideal mode
/// (σ = 0, so the σ floor binds; the truth's perturbation as the prior), the
/// one-pass filter's E_T lies in 1e-7..1e-4 m (measured 2.2e-5 and 2.1e-6 m):
/// below a hundredth of the error before, and a million times the readings'
/// rounding.
#[test]
fn the_one_pass_ekf_stops_at_its_linearisation_error_on_noise_free_readings() {
    for sensors in [6, 1] {
        let m = model("portal", Some(sensors));
        let (_, set, r) = drawn(&m, 6, 102, 6);
        let s = Settings {
            estimator: Estimator::OnePassEkf,
            noise_sigma: Some(0.0),
            prior_sigma: Some(Perturbation::DEFAULT.sigmas(&m)),
            ..Settings::default()
        };
        let id = identify::identify(&m, &set, &r, &s).unwrap();
        let one = e_t(&m, &id.estimate.params, &set, &r);
        let before = e_t(&m, &m.nominal_params(), &set, &r);
        println!("portal {sensors}: E_T before {before:.2e} m, one-pass EKF {one:.2e} m");
        assert!(
            (1e-7..=1e-4).contains(&one) && one < 1e-2 * before,
            "portal {sensors}: one-pass EKF E_T {one:e} m (before {before:e} m)"
        );
    }
}

/// src/identify/ekf.rs, `EkfOptions::noise_floor` (default 1e-9 m): "Floor
/// on σ: readings are never trusted beyond this, m (keeps R invertible on
/// noise-free data)", applied as `σ = max(noise_sigma, noise_floor)`. Below
/// the floor every stated σ (0 as ideal runs state it, 1e-12) gives the
/// floor's estimate and covariance to the bit; above it (1e-8) the estimate moves.
#[test]
fn the_ekf_noise_floor_binds_below_1e_9_m_and_not_above() {
    let m = model("portal", Some(3));
    let (_, set, clean) = drawn(&m, 9, 40, 9);
    let r = crate::fixtures::noisy(&clean, 1e-7, 9);
    let sel = crate::fixtures::subset(&m, &set);
    let prior = Perturbation::DEFAULT.sigmas(&m);
    let data = Measurements {
        poses: &set,
        readings: &r,
    };
    let floor = EkfOptions::default().noise_floor;
    assert_eq!(floor, 1e-9);
    let run = |sigma: f64| {
        ekf::ekf(
            &m,
            &data,
            &sel,
            &prior,
            &EkfOptions {
                iterated: false,
                noise_sigma: sigma,
                ..EkfOptions::default()
            },
        )
        .unwrap()
    };
    let at = run(floor);
    assert!(at.params.iter().all(|v| v.is_finite()));
    for below in [0.0, 1e-12] {
        let e = run(below);
        assert_eq!(
            e.params, at.params,
            "σ = {below:e} is not held at the floor"
        );
        assert_eq!(e.std_dev, at.std_dev, "σ = {below:e}: covariance differs");
    }
    let above = run(10.0 * floor);
    assert_ne!(above.params, at.params, "σ = 1e-8 m was floored");
}

/// README: "an infeasible pose is reported with its reason, never
/// measured"; docs/scenarios.md: `wire_clearance` 0.001 m, "least distance
/// between two wires"; docs/planning.md names the reason as "wires S1 and S4
/// 0.6 mm apart (under the 1 mm clearance)". On the ideal bench at the
/// nominal truth, S3's nozzle is moved so that at one pose its wire passes
/// `δ` from the middle of S1's (the two share neither end): crossing (δ = 0)
/// and at 0.4 mm the pose is infeasible with that reason, its distance the
/// segment–segment distance computed here from the bench's wire ends; at 1.6
/// mm the two wires are not reported.
#[test]
fn wires_closer_than_the_clearance_are_infeasible_at_their_segment_distance() {
    use wirecal::bench::{Bench, Infeasible, Outcome, PhysicsConfig};
    use wirecal::model::{Point, Rig};
    use wirecal::truth::Truth;
    let rig = Rig::load("isotropic").unwrap();
    let (a, b) = (0, 2);
    assert!(
        rig.sensors[a].ground != rig.sensors[b].ground
            && rig.sensors[a].gripper != rig.sensors[b].gripper
    );
    let q = {
        let mut q = rig.home;
        q[0] += 0.25;
        q[4] -= 0.2;
        q
    };
    let bench_on = |rig: &Rig| {
        let m = wirecal::model::Model::new(crate::fixtures::robot(), rig.clone());
        let n = m.n_sensors();
        let truth = Truth {
            params: m.nominal_params(),
            zero_error: vec![0.0; n],
            nonlinearity_sign: vec![1.0; n],
            encoder_phase: vec![0.0; n],
            gain: vec![0.0; n],
        };
        Bench::new(&m, &truth, &PhysicsConfig::ideal(), 1).unwrap()
    };
    let seen = bench_on(&rig).visit(&q).unwrap();
    assert!(seen.readings().is_some(), "{:?}", seen.outcome);
    let (wa, wb) = (&seen.truth.wires[a], &seen.truth.wires[b]);
    let mid = (wa.exit + wa.end) / 2.0;
    let normal = (wa.end - wa.exit).cross(&(mid - wb.end)).normalize();
    for delta in [0.0, 4e-4, 1.6e-3] {
        let target = mid + normal * delta;
        let u = (target - wb.end).normalize();
        // S3's wire keeps its length and now runs through the target.
        let nozzle = wb.end
            + u * (wb.exit - wb.end)
                .norm()
                .max((target - wb.end).norm() + 0.2);
        let mut moved = rig.clone();
        moved.ground.push(Point {
            name: "Bx".into(),
            xyz: nozzle,
        });
        moved.sensors[b].ground = moved.ground.len() - 1;
        let v = bench_on(&moved).visit(&q).unwrap();
        let (wa, wb) = (&v.truth.wires[a], &v.truth.wires[b]);
        let here = crate::fixtures::segment_distance(&wa.exit, &wa.end, &wb.exit, &wb.end);
        assert!(
            (here - delta).abs() < 1e-6,
            "δ {delta:e}: wires {here:e} m apart"
        );
        let reasons = match &v.outcome {
            Outcome::Infeasible(r) => r.clone(),
            Outcome::Measured(_) => Vec::new(),
        };
        let close: Vec<&Infeasible> = reasons
            .iter()
            .filter(|r| matches!(r, Infeasible::WiresTooClose { .. }))
            .collect();
        if delta < 1e-3 {
            assert!(v.readings().is_none(), "δ {delta:e}: measured");
            let [
                Infeasible::WiresTooClose {
                    a: sa,
                    b: sb,
                    distance,
                    clearance,
                },
            ] = close[..]
            else {
                panic!("δ {delta:e}: {reasons:?}");
            };
            assert_eq!((sa.as_str(), sb.as_str()), ("S1", "S3"));
            assert_eq!(*clearance, 1e-3);
            assert!(
                (distance - here).abs() < 1e-9,
                "reported {distance:e} m, computed {here:e} m"
            );
            let said = close[0].to_string();
            assert_eq!(
                said,
                format!(
                    "wires S1 and S3 are {:.1} mm apart, under the 1.0 mm clearance",
                    here * 1e3
                )
            );
        } else {
            assert!(close.is_empty(), "δ {delta:e}: {reasons:?}");
        }
    }
}

/// Every file under `dir`, by path relative to it, with its bytes.
fn files(dir: &Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// docs/design.md: "Written to `--out` …: `design.json` …, `design.md`, the
/// generated assets under `rigs/`, and `design-scenario.toml` … The files
/// are the same bytes for the same inputs; timings go to stderr only." Two
/// comparisons of a synthesised layout (the noise-free bench, for time; two
/// trials, run in parallel), byte for byte, file for file, and their stdout.
#[test]
fn design_rig_writes_the_same_bytes_for_the_same_inputs() {
    let dir = scratch("doc-design-bytes");
    let run = |out: &Path| {
        let (ok, stdout, err) = wirecal(&[
            "design-rig",
            "compare",
            "gen:isotropic",
            "--poses",
            "14",
            "--split",
            "10",
            "--trials",
            "2",
            "--ideal",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        (files(out), stdout)
    };
    let (a, out_a) = run(&dir.join("a"));
    let (b, out_b) = run(&dir.join("b"));
    let names: Vec<_> = a.keys().map(|p| p.to_string_lossy().into_owned()).collect();
    for f in [
        "design.json",
        "design.md",
        "design-scenario.toml",
        "rigs/isotropic-synth.toml",
    ] {
        assert!(names.iter().any(|n| n == f), "{f} not written: {names:?}");
    }
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "different files"
    );
    for (f, bytes) in &a {
        assert!(bytes == &b[f], "{} differs between two runs", f.display());
    }
    // Each names its own folder (what to open next); nothing else may differ.
    let (a_dir, b_dir) = (dir.join("a"), dir.join("b"));
    let out_a = out_a.replace(a_dir.to_str().unwrap(), "OUT");
    let out_b = out_b.replace(b_dir.to_str().unwrap(), "OUT");
    assert!(out_a.contains("OUT/rig-1-isotropic-synth.svg"), "{out_a}");
    assert_eq!(out_a, out_b, "stdout differs (timings belong on stderr)");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// docs/planning.md: "with `--trials T`: the calibration accuracy the grid
/// gives. For each of T truths (seeds `scenario.seed + t`) the scenario's
/// bench measures the grid and, separately, random grid `t`, each followed
/// by the same `--control` random workspace poses, with the same bench
/// seed …; the first estimator calibrates on the grid's measured poses and
/// is judged by E_T on the control set and E_Spos/E_Srot against the truth
/// (best-fit frames, all measured poses)"; and "A scenario uses it with
/// `[poses] file = "grid.toml"`…; `control = N` adds N random workspace
/// poses after it". The figures in plan.json are checked for their counts,
/// their summaries recomputed here, plan.md's table against them, and
/// trial 0 of the optimised grid against a `wirecal run` of grid.toml with
/// the same control poses and seed: the same E_T and E_Spos.
#[test]
fn plan_poses_trials_write_their_figures_to_plan_json_and_plan_md() {
    let dir = scratch("doc-plan-trials");
    let out = dir.join("plan");
    // The realistic bench (E_T about 1 mm, not rounding), uncompensated for time.
    let bench = ["rig.compensation=none"];
    let mut args = vec![
        "plan-poses",
        "-n",
        // Enough that the grid poses the truth refuses on the way (near
        // the wires' crossings, docs/moves.md) leave more readings than
        // parameters.
        "16",
        "--candidates",
        "300",
        "--random-grids",
        "2",
        "--trials",
        "2",
        "--control",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    for s in bench {
        args.extend(["--set", s]);
    }
    let (ok, _, err) = wirecal(&args);
    assert!(ok, "{err}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    let acc = &json["accuracy"];
    assert_eq!(acc["method"], "nr");
    assert_eq!(acc["control"], 4);
    let keys = [
        "e_t",
        "e_t_control",
        "e_spos",
        "e_srot",
        "e_spos_control",
        "e_srot_control",
    ];
    for grid in ["optimised", "random"] {
        let trials = acc[grid].as_array().unwrap();
        assert_eq!(trials.len(), 2, "{grid}");
        for (t, f) in trials.iter().enumerate() {
            assert_eq!(f["trial"], t);
            let (cal, ctl) = (
                f["calibration_poses"].as_u64().unwrap(),
                f["control_poses"].as_u64().unwrap(),
            );
            assert!((1..=16).contains(&cal) && (1..=4).contains(&ctl), "{f}");
            // The same control poses after either grid; how many are
            // measured depends on the route from the grid's last pose (a
            // move can clash on the truth, docs/moves.md).
            for k in keys {
                let v = f[k].as_f64().unwrap();
                assert!(v.is_finite() && v >= 0.0, "{grid} trial {t}: {k} = {v}");
            }
        }
        let summary = &acc[format!("{grid}_summary")];
        for k in keys {
            let v: Vec<f64> = trials.iter().map(|f| f[k].as_f64().unwrap()).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let s = &summary[k];
            assert!((s["mean"].as_f64().unwrap() - mean).abs() <= 1e-15 * mean.abs());
            assert_eq!(
                s["min"].as_f64().unwrap(),
                v.iter().copied().fold(f64::MAX, f64::min)
            );
            assert_eq!(
                s["max"].as_f64().unwrap(),
                v.iter().copied().fold(f64::MIN, f64::max)
            );
        }
    }
    let md = std::fs::read_to_string(out.join("plan.md")).unwrap();
    assert!(
        md.contains("## Calibration accuracy (")
            && md.contains(", 2 trials, 4 control poses each)"),
        "{md}"
    );
    let row = md
        .lines()
        .find(|l| l.contains("E_Spos, mm"))
        .unwrap_or_else(|| panic!("no E_Spos row: {md}"));
    let mm = |grid: &str, k: &str| {
        format!(
            "{:.4}",
            acc[format!("{grid}_summary")]["e_spos"][k]
                .as_f64()
                .unwrap()
                * 1e3
        )
    };
    for want in [mm("optimised", "mean"), mm("random", "max")] {
        assert!(row.contains(&want), "{row} lacks {want}");
    }
    // Trial 0's optimised grid, as a scenario runs it.
    let t0 = &acc["optimised"][0];
    let grid = out.join("grid.toml");
    let run = dir.join("run");
    let split = format!("identification.splits=[{}]", t0["calibration_poses"]);
    let file = format!("poses.file=\"{}\"", grid.display());
    let mut args = vec!["run", "--out", run.to_str().unwrap()];
    for s in bench.iter().copied().chain([
        file.as_str(),
        "poses.control=4",
        split.as_str(),
        "identification.algorithms=[\"nr\"]",
        "expect=[]",
        "targets.count=0",
        "outputs.iso9283=false",
        "outputs.plots=false",
    ]) {
        args.extend(["--set", s]);
    }
    let (ok, _, err) = wirecal(&args);
    assert!(ok, "{err}");
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("report.json")).unwrap()).unwrap();
    let sp = &r["splits"][0];
    assert_eq!(sp["control_poses"], t0["control_poses"]);
    let nr = &sp["runs"][0];
    // grid.toml holds the poses in degrees as text: the run's poses are the
    // trial's to rounding, and so are the figures.
    for (what, run, trial) in [
        ("E_T on the grid", &nr["calibration"]["rms"], &t0["e_t"]),
        (
            "E_T on the control set",
            &nr["control"]["rms"],
            &t0["e_t_control"],
        ),
        (
            "E_Spos",
            &nr["truth"]["after_aligned"]["position_rms"],
            &t0["e_spos"],
        ),
    ] {
        let (a, b) = (run.as_f64().unwrap(), trial.as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b, "{what}: run {a:e}, trial {b:e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// docs/scenarios.md, `rig.compensation`: "a compensation table (`wirecal
/// characterise` writes one; format in compensation.md), path relative to
/// the scenario … The log keeps the raw readings"; docs/compensation.md: "the
/// corrected reading is `r' = r + e(p) − e(p_home)`" with `p = l0 + r'`, and
/// docs/report.md: "a compensated run adds ", readings compensated (WHAT)"".
/// A table whose only curve is S1's straight line `e(p) = k·(p − c)` gives
/// the closed form `r' = r / (1 − k)` on S1 and leaves the rest raw: the
/// run's E_T before calibration is the RMS computed here from its own log's
/// raw windows corrected so, and not the raw one.
#[test]
fn a_compensation_file_in_the_scenario_corrects_the_readings_it_names() {
    use wirecal::log::{WindowOptions, replay_file};
    let dir = scratch("doc-compensation-file");
    let k = 2e-3;
    std::fs::write(
        dir.join("linear.toml"),
        format!(
            "format = \"wirecal.compensation/1\"\nsource = \"a straight line\"\n\n[sensor.S1]\n\
             degree = 1\ncentre_m = 1.3\nhalf_width_m = 0.5\ncoefficients_m = [1e-3, {}]\n\
             range_m = [0.0, 3.0]\n",
            k * 0.5
        ),
    )
    .unwrap();
    let scn = dir.join("scenario.toml");
    std::fs::write(
        &scn,
        "name = \"compensation-file\"\nseed = 5\n[rig]\nasset = \"isotropic\"\n\
         compensation = \"linear.toml\"\n[physics]\nideal = true\n[poses]\ncount = 12\n[identification]\n\
         algorithms = [\"nr\"]\nsplits = [10]\n",
    )
    .unwrap();
    let run = dir.join("run");
    let (ok, _, err) = wirecal(&["run", scn.to_str().unwrap(), "--out", run.to_str().unwrap()]);
    assert!(ok, "{err}");
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("report.json")).unwrap()).unwrap();
    let source = r["source"].as_str().unwrap();
    assert!(
        source.starts_with("simulation, readings compensated (") && source.contains("linear.toml"),
        "{source}"
    );
    let raw = replay_file(&run.join("log.mcap"), &WindowOptions::default()).unwrap();
    let m = &raw.log.model;
    let n = m.n_sensors();
    let split = &r["splits"][0];
    let cal = split["calibration_poses"].as_u64().unwrap() as usize;
    assert_eq!(cal, 10);
    let rms = |readings: &[f64]| {
        let sq: f64 = raw.poses[..cal]
            .iter()
            .zip(readings.chunks(n))
            .flat_map(|(q, y)| {
                let p = wirecal::kinematics::readings(m, &m.nominal_params(), q);
                y.iter()
                    .zip(p)
                    .map(|(a, b)| (a - b) * (a - b))
                    .collect::<Vec<_>>()
            })
            .sum();
        (sq / (cal * n) as f64).sqrt()
    };
    let corrected: Vec<f64> = raw
        .readings
        .iter()
        .enumerate()
        .map(|(j, &v)| if j % n == 0 { v / (1.0 - k) } else { v })
        .collect();
    let (want, unchanged) = (rms(&corrected), rms(&raw.readings));
    let got = split["before_calibration"]["rms"].as_f64().unwrap();
    println!("E_T before: {got:e} reported, {want:e} corrected here, {unchanged:e} raw");
    assert!(
        (got - want).abs() <= 1e-12 * want,
        "E_T before {got:e}, expected {want:e} (raw readings: {unchanged:e})"
    );
    assert!(
        (unchanged - want).abs() > 1e-6 * want,
        "the table changes nothing here"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SWEEP cut to the isotropic rig, 12 poses and `--quick`'s 2 trials, with
/// an expectation no noise-free trial can meet (E_Spos at least 1 mm).
fn missed_sweep(out: &Path, env: &[(&str, &str)], more: &[&str]) -> (bool, String, String) {
    let scn = out.with_extension("toml");
    std::fs::write(&scn, crate::fixtures::SWEEP).unwrap();
    let mut args = vec![
        "run",
        scn.to_str().unwrap(),
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "expect=[{ index = \"E_Spos\", config = { asset = \"isotropic\" }, over_trials = \"max\", min = 1.0 }]",
        // One configuration of two trials of 12 poses: what the behaviours need, at a third of the cost.
        "--set",
        "sweep.configs=[{ asset = \"isotropic\" }]",
        "--set",
        "poses.count=12",
        "--set",
        "identification.splits=[12]",
    ];
    args.extend_from_slice(more);
    crate::fixtures::wirecal_env(env, &args)
}

/// README: "`--check` exits 1 when an expectation is missed (and says
/// which and by how much"; docs/scenarios.md: "`wirecal run --check` prints
/// every expectation with its value, writes them to `expectations.txt`, and
/// exits 1 (README, "Exit codes") naming each one missed and by how much";
/// `wirecal merge --help`: "Exit non-zero (1) when an expectation is
/// missed". The sweep and the merge of its two shards both fail with the
/// same verdict and code, and the same run without `--check` succeeds.
#[test]
fn a_missed_expectation_fails_sweep_check_and_merge_check() {
    let dir = scratch("doc-sweep-check");
    let whole = dir.join("whole");
    let (ok, stdout, err) = missed_sweep(&whole, &[], &["--check"]);
    assert!(!ok, "{err}");
    let said = std::fs::read_to_string(whole.join("expectations.txt")).unwrap();
    assert!(
        said.starts_with(
            "MISSED  max E_Spos [mm] after N-R, isotropic with 6 sensors (2 trials) = "
        ) && said.trim_end().ends_with("(expected ≥ 1; 1.0000 under)"),
        "{said}"
    );
    // The verdicts are results (stdout), the failure a diagnostic (stderr).
    assert!(stdout.contains(said.trim_end()), "{stdout}");
    assert!(err.contains("1 of 1 expectations missed"), "{err}");
    let parts = dir.join("parts");
    for k in ["1/2", "2/2"] {
        let (ok, _, err) = missed_sweep(&parts, &[], &["--shard", k]);
        assert!(ok, "{err}");
    }
    let merged = dir.join("merged");
    let merge = |check: bool| {
        let mut args = vec![
            "merge",
            parts.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ];
        if check {
            args.push("--check");
        }
        crate::fixtures::wirecal_code(&args)
    };
    let (code, _, err) = merge(true);
    assert_eq!(code, 1, "a missed expectation exits 1: {err}");
    assert!(err.contains("1 of 1 expectations missed"), "{err}");
    assert_eq!(
        std::fs::read_to_string(merged.join("expectations.txt")).unwrap(),
        said,
        "the merge's verdict is the sweep's"
    );
    let (code, _, err) = merge(false);
    assert_eq!(
        code, 0,
        "without --check a missed expectation is reported, not fatal: {err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// docs/scenarios.md: "Trials run in parallel (rayon)", and docs/mcap.md's
/// "the same scenario and seed give the same bytes": one thread or two, the
/// sweep writes the same report.json, report.md and e_spos.svg.
#[test]
fn sweep_results_are_the_same_bytes_on_one_thread_and_on_two() {
    let dir = scratch("doc-sweep-threads");
    let (one, two) = (dir.join("one"), dir.join("two"));
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        let (ok, _, err) = missed_sweep(out, &[("RAYON_NUM_THREADS", threads)], &[]);
        assert!(ok, "{err}");
    }
    for f in ["report.json", "report.md", "e_spos.svg"] {
        let (a, b) = (
            std::fs::read(one.join(f)).unwrap(),
            std::fs::read(two.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs between one thread and two");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
