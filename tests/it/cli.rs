//! The `wirecal` command line, run as a user would.

use crate::fixtures::{scratch, wirecal, wirecal_code};

#[test]
fn identifiability_json_is_machine_readable() {
    for (args, rank, params) in [
        (vec!["--rig", "portal", "--sensors", "1"], 25, 37),
        (vec!["--rig", "portal", "--sensors", "6"], 60, 72),
        (vec!["--rig", "isotropic"], 54, 63),
        (vec!["--rig", "isotropic-shared"], 51, 63),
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
        // O1 of the subset the default priority selects, on the default
        // poses, measured: rank 25 (1 sensor) 0.012595, 51 (isotropic-shared)
        // 0.018816, 54 (isotropic, eyelets) 0.016149, 60 (portal 6) 0.022709;
        // within 5 %. (Holding the gauge in the nozzles instead, the order
        // before the base and tool were last, gave 0.013705, 0.017944,
        // 0.015443, 0.021819: the index depends on the columns chosen.)
        let o1 = v["observability"]["o1"].as_f64().unwrap();
        let measured = match rank {
            25 => 0.012595,
            51 => 0.018816,
            54 => 0.016149,
            _ => 0.022709,
        };
        assert!((o1 / measured - 1.0).abs() < 0.05, "rank {rank}: O1 {o1}");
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

#[test]
fn the_command_line_names_its_flags_in_errors() {
    // The library names the value; the command line, the flag that gave it.
    for (args, says) in [
        (
            vec!["run", "--set", "nokey"],
            "--set `nokey`: expected key=value",
        ),
        (
            vec!["run", "--set", "physics.dtt=1"],
            "--set `physics.dtt=1` (line ",
        ),
        (
            vec!["run", "--shard", "3/2"],
            "'3/2' for '--shard <K/N|env|env/N>': expected K/N with 1 ≤ K ≤ N",
        ),
        (
            vec!["run", "--shard", "1/2", "--out", "/nonexistent/x"],
            "--shard: expected a scenario with a [sweep]",
        ),
        (
            vec!["identifiability", "--priority", "robot,nonsense"],
            "'robot,nonsense' for '--priority <PRIORITY>': ",
        ),
        (
            vec![
                "replay",
                "x.mcap",
                "--algorithm",
                "nr2",
                "--out",
                "/nonexistent/x",
            ],
            "'nr2' for '--algorithm <ALGORITHM>'",
        ),
        (
            vec!["characterise", "--sensor", "S9", "--out", "/nonexistent/x"],
            "--sensor S9: rig `isotropic` has no such sensor",
        ),
    ] {
        let (ok, _, stderr) = wirecal(&args);
        assert!(!ok && stderr.contains(says), "{args:?}: {stderr}");
    }
}

#[test]
fn iso9283_writes_its_files_and_checks_its_expectations() {
    let dir = scratch("cli-iso");
    let out = dir.to_str().unwrap();
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/iso9283.toml");
    // Two cycles: the statistics are loose, the files and the verdicts are the point.
    let (ok, stdout, stderr) = wirecal(&[
        "iso9283",
        scenario,
        "--quick",
        "--set",
        "iso9283.quick_cycles=2",
        "--json",
        "--out",
        out,
    ]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["schema"], "wirecal.iso9283/1");
    assert_eq!(v["cycles"], 2);
    assert_eq!(v["points"].as_array().unwrap().len(), 5);
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("iso9283.json")).unwrap()).unwrap();
    assert_eq!(on_disk, v);
    let md = std::fs::read_to_string(dir.join("iso9283.md")).unwrap();
    assert!(md.contains("| **worst** |"), "{md}");
    assert!(stderr.contains("RP [mm], ISO 9283 worst"), "{stderr}");
    // Two cycles and --check, with the expectations given.
    let check = |expect: &str| {
        wirecal_code(&[
            "iso9283",
            scenario,
            "--quick",
            "--set",
            "iso9283.quick_cycles=2",
            "--check",
            "--out",
            out,
            "--set",
            expect,
        ])
    };
    // An impossible bound fails --check and says which.
    // Verdicts are results: on stdout, the failure on stderr.
    let (code, stdout, stderr) = check("expect=[{ index = \"RP\", max = 1e-6 }]");
    assert_eq!(code, 1, "a missed expectation exits 1: {stderr}");
    assert!(stdout.contains("MISSED  RP [mm]"), "{stdout}");
    assert!(stderr.contains("1 of 1 expectations missed"), "{stderr}");
    // Expectations, but none that the ISO test answers: --check cannot pass on them.
    let (code, _, stderr) = check("expect=[{ index = \"E_T\", max = 1.0 }]");
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("none of the scenario's expectations applies"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--check` on a scenario with no expectations would pass whatever the
/// figures: it is refused before anything runs, and no folder is written.
#[test]
fn check_with_nothing_to_check_is_an_error() {
    let dir = scratch("cli-nothing-to-check");
    let out = dir.join("out");
    for cmd in ["run", "iso9283"] {
        let (ok, _, stderr) = wirecal(&[
            cmd,
            "--set",
            "expect=[]",
            "--check",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok, "{cmd}");
        assert!(
            stderr.contains("has no [[expect]], so there is nothing to check"),
            "{cmd}: {stderr}"
        );
        assert!(!out.exists(), "{cmd} wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_closed_stdout_does_not_panic_the_command() {
    // `wirecal identifiability | head -1`: the reader goes away first.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wirecal"))
        .args(["identifiability", "--poses", "30"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// README, "Exit codes": each kind of failure exits with its own code, and
/// `--help` lists them. (3, no convergence, has no command-line trigger yet:
/// `tests/it/staging.rs` holds its folder in place, and the binary's own
/// tests hold every kind to its code.)
#[test]
fn each_kind_of_failure_exits_with_its_code() {
    let dir = scratch("cli-exit-codes");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, "not an MCAP log").unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (args, code, says) in [
        (vec!["run", "--no-such-flag"], 2, "unexpected argument"),
        (vec!["run", "--shard", "0/2"], 2, "expected K/N"),
        (vec!["run", "--set", "nokey"], 2, "--set `nokey`"),
        (
            vec!["identifiability", "--rig", "missing.toml"],
            5,
            "missing.toml",
        ),
        (
            vec!["replay", garbage.to_str().unwrap(), "--out", out],
            6,
            "garbage.mcap",
        ),
        (
            vec![
                "run",
                "--set",
                "poses.count=3",
                "--set",
                "identification.splits=[3]",
                "--set",
                "expect=[]",
                "--set",
                "targets.count=0",
                "--out",
                out,
            ],
            4,
            "no more than the 18 identified parameters",
        ),
    ] {
        let (got, _, stderr) = wirecal_code(&args);
        assert_eq!(got, code, "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    let (code, help, _) = wirecal_code(&["--help"]);
    assert_eq!(code, 0);
    assert!(
        help.contains("Exit codes:") && help.contains("\n  3   an estimator did not converge"),
        "{help}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
