//! Atomic output folders for every command that writes one: a
//! second command into the same `--out` replaces the first's output whole, a
//! failed one leaves it as it was, and an input inside `--out` (which the
//! replacement would delete) is refused before anything is written.

use crate::fixtures::{scratch, small_run, wirecal};
use std::path::Path;

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_replay_replaces_its_out_whole_and_refuses_a_log_inside_it() {
    let dir = scratch("staging-replay");
    let run = dir.join("run");
    let (ok, err) = small_run(&run, &[]);
    assert!(ok, "{err}");
    let log = run.join("log.mcap");
    let before = names(&run);
    // Replaying the run's log into the run's own folder would delete the log.
    let (ok, _, err) = wirecal(&["replay", s(&log), "--out", s(&run)]);
    assert!(!ok);
    assert!(
        err.contains("log.mcap") && err.contains("--out: this input lies inside the output folder"),
        "{err}"
    );
    assert_eq!(names(&run), before);

    let out = dir.join("replay");
    let (ok, _, err) = wirecal(&["replay", s(&log), "--out", s(&out)]);
    assert!(ok, "{err}");
    // The run compensated its readings (rig.compensation = "bench"); a raw replay says its figures differ.
    assert!(err.contains("compensated its readings"), "{err}");
    let first = names(&out);
    for f in ["replay.json", "report.json", "report.md"] {
        assert!(first.contains(&f.to_string()), "{first:?}");
    }
    std::fs::write(out.join("stale.txt"), "from an earlier run").unwrap();
    let (ok, _, err) = wirecal(&["replay", s(&log), "--out", s(&out)]);
    assert!(ok, "{err}");
    assert_eq!(
        names(&out),
        first,
        "the second replay left a file of the first"
    );
    // A replay that fails (not an MCAP file) leaves the output as it was, and no temporary folder.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, "not a log").unwrap();
    let (ok, _, err) = wirecal(&["replay", s(&junk), "--out", s(&out)]);
    assert!(!ok);
    assert!(err.contains("not an MCAP file"), "{err}");
    assert_eq!(names(&out), first);
    assert_eq!(
        names(&dir),
        ["junk.mcap", "replay", "run"].map(String::from)
    );
    // With the run's table the replay says which table it applied, and does not warn.
    let table = run.join("compensation.toml");
    let (ok, _, err) = wirecal(&[
        "replay",
        s(&log),
        "--compensation",
        s(&table),
        "--out",
        s(&out),
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("compensated its readings"), "{err}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        json["source"],
        format!("log, readings compensated ({})", table.display())
    );
}

#[test]
fn a_plan_replaces_its_out_whole_and_refuses_its_scenario_inside_it() {
    let dir = scratch("staging-plan");
    let out = dir.join("plan");
    let plan = |scenario: Option<&Path>| {
        let mut args = vec!["plan-poses", "-n", "30", "--candidates", "200"];
        args.extend(["--random-grids", "1", "--out", s(&out)]);
        args.extend(scenario.map(s));
        wirecal(&args)
    };
    let (ok, _, err) = plan(None);
    assert!(ok, "{err}");
    let first = names(&out);
    assert_eq!(
        first,
        ["grid.toml", "plan.json", "plan.md"].map(String::from)
    );
    std::fs::write(out.join("stale.txt"), "from an earlier plan").unwrap();
    let (ok, _, err) = plan(None);
    assert!(ok, "{err}");
    assert_eq!(names(&out), first);
    // The user's scenario kept inside the output folder would go with it.
    let scenario = out.join("mine.toml");
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/default.toml");
    std::fs::copy(default, &scenario).unwrap();
    let (ok, _, err) = plan(Some(&scenario));
    assert!(!ok);
    assert!(
        err.contains("mine.toml")
            && err.contains("--out: this input lies inside the output folder"),
        "{err}"
    );
    assert!(scenario.is_file());
}

/// Missed expectations and no convergence leave whole outputs that say what
/// is wrong with them (README, "Exit codes": 1 and 3): the folder is put in
/// place with the error; any other error leaves the old one.
#[test]
fn outputs_that_stand_are_put_in_place_with_their_error() {
    use wirecal::{Error, ErrorKind};
    let dir = scratch("staging-stand");
    let out = dir.join("out");
    for (error, stands) in [
        (Error::not_converged("the cap was reached"), true),
        (
            Error::new(ErrorKind::Check, "1 of 1 expectations missed"),
            true,
        ),
        (Error::input("bad"), false),
    ] {
        let _ = std::fs::remove_dir_all(&out);
        let kind = error.kind();
        let got = wirecal::study::staging::atomically(&out, &[], |staged| {
            std::fs::write(staged.path().join("report.json"), "{}").unwrap();
            Err::<(), _>(error)
        });
        assert_eq!(got.unwrap_err().kind(), kind);
        assert_eq!(out.join("report.json").is_file(), stands, "{kind:?}");
        assert_eq!(kind.outputs_stand(), stands);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
