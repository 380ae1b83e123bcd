//! Scenario files: loading, overrides, validation.

use crate::fixtures::scratch;
use std::path::{Path, PathBuf};
use wirecal::study::scenario;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_default_and_every_shipped_scenario_load() {
    let d = scenario::load(None, &[], None).unwrap();
    assert_eq!(d.scenario.name, "default");
    assert_eq!(d.scenario.poses.count, 102);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            scenario::load(Some(&p), &[], None).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    // Nine ship today (other branches may add more, none may vanish).
    assert!(n >= 9, "{n} scenarios");
}

#[test]
fn unknown_keys_and_bad_values_name_file_line_and_column() {
    let dir = scratch("scn");
    let p = write(&dir, "typo.toml", "name = \"t\"\n[poses]\ncout = 5\n");
    let e = scenario::load(Some(&p), &[], None).unwrap_err().to_string();
    assert!(
        e.contains("typo.toml: line 3, column 1") && e.contains("unknown field `cout`"),
        "{e}"
    );
    let p = write(
        &dir,
        "type.toml",
        "name = \"t\"\n[physics]\ndt = \"fast\"\n",
    );
    let e = scenario::load(Some(&p), &[], None).unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("expected"), "{e}");
    let p = write(
        &dir,
        "split.toml",
        "name = \"t\"\n[poses]\ncount = 10\n[identification]\nsplits = [20]\n",
    );
    let e = scenario::load(Some(&p), &[], None).unwrap_err().to_string();
    assert!(
        e.contains("identification.splits") && e.contains("1..=10"),
        "{e}"
    );
    let p = write(
        &dir,
        "expect.toml",
        "name = \"t\"\n[[expect]]\nindex = \"E_X\"\nmax = 1.0\n",
    );
    let e = scenario::load(Some(&p), &[], None).unwrap_err().to_string();
    assert!(e.contains("expect[0]") && e.contains("E_X"), "{e}");
}

#[test]
fn a_bad_priority_fails_before_anything_is_simulated() {
    let dir = scratch("priority");
    // A group that does not exist: when the scenario loads.
    let p = write(
        &dir,
        "group.toml",
        "name = \"t\"\n[identification]\npriority = \"robot,grippr\"\n",
    );
    let e = scenario::load(Some(&p), &[], None).unwrap_err().to_string();
    assert!(
        e.contains("group.toml: line 3") && e.contains("priority entry `grippr`"),
        "{e}"
    );
    // A parameter the rig does not have: when the scenario's model is built.
    let p = write(
        &dir,
        "param.toml",
        "name = \"t\"\n[identification]\npriority = \"robot,B9.x\"\n",
    );
    let loaded = scenario::load(Some(&p), &[], None).unwrap();
    assert_eq!(
        loaded.scenario.identification.priority.to_string(),
        "robot,B9.x"
    );
    let e = wirecal::study::pipeline::model(&loaded, &loaded.scenario.rig)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("param.toml: identification.priority (line 3, column 12)")
            && e.contains("priority entry `B9.x`"),
        "{e}"
    );
}

#[test]
fn overrides_and_seed_apply_and_are_recorded() {
    let d = scenario::load(
        None,
        &[
            "physics.dt=0.002".into(),
            "identification.splits=[40, 102]".into(),
            "rig.asset=portal".into(),
        ],
        Some(7),
    )
    .unwrap();
    assert_eq!(d.scenario.physics.dt, 0.002);
    assert_eq!(d.scenario.identification.splits, vec![40, 102]);
    assert_eq!(d.scenario.rig.asset, "portal");
    assert_eq!(d.scenario.seed, 7);
    assert!(d.text.contains("seed = 7"), "{}", d.text);
    let e = scenario::load(None, &["physics.dtt=0.002".into()], None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("override `physics.dtt=0.002`") && e.contains("unknown field `dtt`"),
        "{e}"
    );
    let e = scenario::load(None, &["nokey".into()], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("override `nokey`: expected key=value"), "{e}");
}

/// The 1-based line of the first line of `text` that starts with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn errors_after_overrides_name_the_line_of_the_users_own_file() {
    let default = include_str!("../../scenarios/default.toml");
    // A value an override did not touch keeps its line in the file (it used
    // to be counted in a re-serialised text the user never saw).
    let e = scenario::load(
        None,
        &[
            "poses.count=12".into(),
            "identification.splits=[10, 20]".into(),
        ],
        Some(3),
    )
    .unwrap_err()
    .to_string();
    let line = line_of(default, "splits = ");
    assert!(
        e.contains(&format!("identification.splits (line {line}, column 10)")),
        "{e}"
    );
    assert!(
        e.contains("from override `identification.splits=[10, 20]`"),
        "{e}"
    );
    // A wrong type in an override names the override and the line it wrote.
    let e = scenario::load(None, &["physics.dt=\"fast\"".into()], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("override `physics.dt=\"fast\"` (line "), "{e}");
    // The edited text keeps the user's comments and order; only the values change.
    let d = scenario::load(None, &["poses.count=200".into()], Some(9)).unwrap();
    assert_eq!(d.text.lines().count(), default.lines().count());
    assert_eq!(
        line_of(&d.text, "count = 200"),
        line_of(default, "count = 102")
    );
    assert_eq!(line_of(&d.text, "seed = 9"), line_of(default, "seed = "));
}
