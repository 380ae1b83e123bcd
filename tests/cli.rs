//! The `wirecal` command line, run as a user would.

use std::process::Command;

fn wirecal(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_wirecal"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn identifiability_json_is_machine_readable() {
    for (args, rank, params) in [
        (vec!["--rig", "portal", "--sensors", "1"], 25, 37),
        (vec!["--rig", "portal", "--sensors", "6"], 60, 72),
        (vec!["--rig", "isotropic"], 51, 63),
    ] {
        let mut all = vec!["identifiability", "--json"];
        all.extend(args);
        let (ok, stdout, stderr) = wirecal(&all);
        assert!(ok, "{stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(v["rank"], rank);
        assert_eq!(v["names"].as_array().unwrap().len(), params);
        assert_eq!(v["selected"].as_array().unwrap().len(), rank);
        assert_eq!(v["null_space"].as_array().unwrap().len(), params - rank);
        assert!(v["observability"]["o1"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn identifiability_text_names_the_null_space() {
    let (ok, stdout, _) = wirecal(&["identifiability", "--rig", "portal", "--sensors", "2"]);
    assert!(ok);
    assert!(stdout.contains("numerical rank: 32"), "{stdout}");
    assert!(stdout.contains("null space (12 directions"), "{stdout}");
    assert!(stdout.contains("a7 - 1.0000·G"), "{stdout}");
}

#[test]
fn bad_arguments_fail_with_a_sentence() {
    let (ok, _, stderr) = wirecal(&["identifiability", "--rig", "portal", "--sensors", "7"]);
    assert!(!ok);
    assert!(
        stderr.contains("expected a sensor count in 1..=6"),
        "{stderr}"
    );
    let (ok, _, stderr) = wirecal(&["identifiability", "--rig", "missing.toml"]);
    assert!(!ok);
    assert!(stderr.starts_with("wirecal: missing.toml: "), "{stderr}");
}
