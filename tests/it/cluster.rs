//! Sweeps on a cluster: `tools/slurm-sweep.sh` on a stand-in for Slurm's
//! commands (tests/it/inputs/fake-slurm; CI runs it on a real Slurm too),
//! `tools/k8s-sweep.yaml`'s shard and merge scripts as local processes, and
//! `wirecal merge` on shard files that do not add up.

use crate::fixtures::{SWEEP, scratch, wirecal};
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The files a sweep writes, which its merge must reproduce byte for byte.
const SWEEP_FILES: [&str; 4] = ["report.json", "report.md", "expectations.txt", "e_spos.svg"];

fn assert_same_sweep(one: &Path, merged: &Path) {
    for f in SWEEP_FILES {
        assert!(
            std::fs::read(one.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f} differs between {} and {}",
            one.display(),
            merged.display()
        );
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The scenario file and its whole run in one process (`--quick --check`).
fn one_process(dir: &Path) -> (PathBuf, PathBuf) {
    let scn = dir.join("sweep.toml");
    std::fs::write(&scn, SWEEP).unwrap();
    let one = dir.join("one");
    let (ok, _, err) = wirecal(&[
        "run",
        scn.to_str().unwrap(),
        "--quick",
        "--check",
        "--out",
        one.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    (scn, one)
}

/// A `wirecal` that fails shard 2 (of any count) while `dir/fail` exists.
fn flaky_wirecal(dir: &Path) -> PathBuf {
    let p = dir.join("flaky-wirecal");
    std::fs::write(
        &p,
        format!(
            "#!/usr/bin/env bash\n\
             for a in \"$@\"; do [[ $a == 2/* && -e {fail} ]] && {{ echo 'shard 2 made to fail' >&2; exit 1; }}; done\n\
             exec {real} \"$@\"\n",
            fail = dir.join("fail").display(),
            real = env!("CARGO_BIN_EXE_wirecal"),
        ),
    )
    .unwrap();
    chmod_x(&p);
    p
}

fn chmod_x(p: &Path) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// Slurm's commands stood in for: state in `state`, MaxArraySize `max_array`.
struct FakeSlurm {
    state: PathBuf,
    max_array: u32,
}

impl FakeSlurm {
    fn new(dir: &Path) -> FakeSlurm {
        let state = dir.join("fake-slurm");
        std::fs::create_dir_all(&state).unwrap();
        FakeSlurm {
            state,
            max_array: 1001,
        }
    }

    fn command(&self, program: &Path, cwd: &Path, wirecal: &Path) -> Command {
        let fake = Path::new(ROOT).join("tests/it/inputs/fake-slurm");
        let mut c = Command::new(program);
        c.current_dir(cwd)
            .env(
                "PATH",
                format!("{}:{}", fake.display(), std::env::var("PATH").unwrap()),
            )
            .env("FAKE_SLURM", &self.state)
            .env("FAKE_MAX_ARRAY", self.max_array.to_string())
            .env("WIRECAL", wirecal)
            .env_remove("WIRECAL_SWEEP_STEP");
        c
    }

    /// `tools/slurm-sweep.sh ARGS` run in `cwd`: success, stdout, stderr.
    fn submit(&self, cwd: &Path, wirecal: &Path, args: &[&str]) -> (bool, String, String) {
        let out = self
            .command(&Path::new(ROOT).join("tools/slurm-sweep.sh"), cwd, wirecal)
            .args(args)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }

    /// Runs the queued jobs in order; their `ID[_TASK] EXIT` lines so far.
    fn run_queue(&self, wirecal: &Path) -> Vec<String> {
        let fake = Path::new(ROOT).join("tests/it/inputs/fake-slurm/run-queue");
        let out = self.command(&fake, &self.state, wirecal).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(self.state.join("states"))
            .unwrap_or_default()
            .lines()
            .map(str::to_string)
            .collect()
    }

    /// The arguments sbatch was given for job `id`.
    fn args(&self, id: u32) -> Vec<String> {
        read(&self.state.join(format!("sbatch-{id}.args")))
            .lines()
            .map(str::to_string)
            .collect()
    }

    fn submitted(&self) -> usize {
        std::fs::read_dir(&self.state)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with("sbatch-")
            })
            .count()
    }
}

fn has(args: &[String], want: &str) -> bool {
    args.iter().any(|a| a == want)
}

/// Issue items 1–4 and 6 on the script's own logic: a failed shard ends the
/// merge (afterany) with the shard named, its log's end and the command that
/// resubmits it; `--only` runs just that shard into the same sweep; logs go
/// to OUT/logs whatever the submit folder; resources reach sbatch; `--check`
/// reaches the merge; the merge is then the one process's, byte for byte.
#[test]
fn slurm_script_resubmits_a_failed_shard_and_merges_as_one_process() {
    let dir = scratch("slurm-script");
    let (scn, one) = one_process(&dir);
    let wirecal = flaky_wirecal(&dir);
    std::fs::write(dir.join("fail"), "").unwrap();
    let slurm = FakeSlurm::new(&dir);
    // Submitted from a folder that is gone before the tasks start.
    let submit_dir = dir.join("submit");
    std::fs::create_dir_all(&submit_dir).unwrap();
    let out = dir.join("sweep");
    let (ok, stdout, err) = slurm.submit(
        &submit_dir,
        &wirecal,
        &[
            "--cpus-per-task",
            "1",
            "--mem",
            "1G",
            "--time=0:05:00",
            scn.to_str().unwrap(),
            out.to_str().unwrap(),
            "2",
            "--quick",
            "--check",
        ],
    );
    assert!(ok, "{err}");
    assert!(
        stdout.contains("array job 1") && stdout.contains("merge job 2"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&submit_dir).unwrap();
    let (array, merge) = (slurm.args(1), slurm.args(2));
    let o = out.display();
    for want in [
        "--array=1-2".to_string(),
        "--cpus-per-task=1".into(),
        "--mem=1G".into(),
        "--time=0:05:00".into(),
        "--requeue".into(),
        format!("--chdir={o}"),
        "--open-mode=append".into(),
        format!("--output={o}/logs/shard-%a.log"),
    ] {
        assert!(has(&array, &want), "{want} not in {array:?}");
    }
    for want in [
        "--dependency=afterany:1".to_string(),
        "--kill-on-invalid-dep=yes".into(),
        format!("--output={o}/logs/merge.log"),
        format!("--chdir={o}"),
    ] {
        assert!(has(&merge, &want), "{want} not in {merge:?}");
    }
    let states = slurm.run_queue(&wirecal);
    assert_eq!(states[0], "1_1 0", "{states:?}");
    assert!(
        states[1].starts_with("1_2 ") && states[1] != "1_2 0",
        "{states:?}"
    );
    assert_eq!(
        states[2], "2 2",
        "the merge fails loudly, an input error: {states:?}"
    );
    let log = read(&out.join("logs/merge.log"));
    assert!(log.contains("shard 2 of 2 is missing"), "{log}");
    assert!(
        log.contains("shard 2, task 1_2:") && log.contains("shard 2 made to fail"),
        "{log}"
    );
    assert!(log.contains(&format!("--only 2 {o}")), "{log}");
    assert!(!out.join("merged").exists());
    // The task's own threads: its CPUs.
    assert!(read(&out.join("logs/shard-1.log")).contains("shard 1 of 2 of sweep"));

    // Resubmitted by index into the same sweep: only shard 2 runs, then a merge.
    std::fs::remove_file(dir.join("fail")).unwrap();
    let (ok, _, err) = slurm.submit(&dir, &wirecal, &["--only", "2", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(has(&slurm.args(3), "--array=2"), "{:?}", slurm.args(3));
    assert!(has(&slurm.args(4), "--dependency=afterany:3"));
    let states = slurm.run_queue(&wirecal);
    assert_eq!(states[3..], ["3_2 0", "4 0"], "{states:?}");
    assert_same_sweep(&one, &out.join("merged"));
    // Each task's attempts in its one log, oldest first.
    let log2 = read(&out.join("logs/shard-2.log"));
    assert_eq!(log2.matches("shard 2 of 2 of sweep").count(), 2, "{log2}");

    // A merge still waiting when shards are resubmitted gives way to the new one,
    // which also waits for the tasks still queued.
    let (ok, _, err) = slurm.submit(&dir, &wirecal, &["--only", "1", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, _, err) = slurm.submit(&dir, &wirecal, &["--only", "2", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        has(&slurm.args(8), "--dependency=afterany:7:5"),
        "{:?}",
        slurm.args(8)
    );
    let states = slurm.run_queue(&wirecal);
    assert_eq!(
        states[5..],
        ["5_1 0", "7_2 0", "8 0"],
        "merge 6 was cancelled: {states:?}"
    );
    assert_same_sweep(&one, &out.join("merged"));
}

/// Issue items 5–7: nothing is created or queued when the shard count
/// exceeds MaxArraySize or the sweep's trials, when OUT holds another sweep,
/// or when the options are wrong; `--check` reaches the merge, whose job
/// fails with the exit code of a missed expectation.
#[test]
fn slurm_script_refuses_before_it_creates_or_queues_anything() {
    let dir = scratch("slurm-refuse");
    let scn = dir.join("sweep.toml");
    std::fs::write(&scn, SWEEP).unwrap();
    let s = scn.to_str().unwrap();
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_wirecal"));
    let mut slurm = FakeSlurm::new(&dir);
    slurm.max_array = 10;
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let refused = |slurm: &FakeSlurm, args: &[&str], says: &str| {
        let (ok, _, err) = slurm.submit(&dir, &bin, args);
        assert!(!ok && err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} created {o}");
        assert_eq!(slurm.submitted(), 0, "{args:?} queued a job");
    };
    refused(
        &slurm,
        &[s, o, "10"],
        "MaxArraySize = 10): expected at most 9 shards",
    );
    refused(&slurm, &[s, o, "0"], "SHARDS must be a whole number");
    // The quick sweep has 4 trials.
    refused(
        &slurm,
        &[s, o, "5", "--quick"],
        "5 shards for a sweep of 4 trials (quick)",
    );
    refused(
        &slurm,
        &[s, o, "2", "--time", "1:00"],
        "put it before SCENARIO",
    );
    refused(&slurm, &[s, o, "2", "--out", "x"], "sets --out itself");
    refused(
        &slurm,
        &[s, o, "2", "--set", "poses.count=0"],
        "do not check",
    );
    refused(&slurm, &["--only", "1", o], "holds no sweep");
    let (ok, _, err) = slurm.submit(&dir, Path::new("/nonexistent/wirecal"), &[s, o, "2"]);
    assert!(!ok && err.contains("is not found"), "{err}");
    assert!(!out.exists());

    // A sweep whose expectation is missed: every shard succeeds, the merge
    // job fails with exit 1.
    let (ok, _, err) = slurm.submit(
        &dir,
        &bin,
        &[
            s,
            o,
            "2",
            "--quick",
            "--check",
            "--set",
            "expect=[{ index = \"E_Spos\", max = 1e-9 }]",
        ],
    );
    assert!(ok, "{err}");
    let states = slurm.run_queue(&bin);
    assert_eq!(states, ["1_1 0", "1_2 0", "2 1"]);
    assert!(read(&out.join("merged/expectations.txt")).contains("MISSED"));
    // A second sweep into the same folder is refused, naming what is there.
    let (ok, _, err) = slurm.submit(&dir, &bin, &[s, o, "4", "--quick"]);
    assert!(
        !ok && err.contains("already holds a sweep") && err.contains("sweep.env"),
        "{err}"
    );
    assert_eq!(slurm.submitted(), 2);
    for (only, says) in [
        ("3", "the sweep has 2 shards"),
        ("1,x", "shard numbers separated by commas"),
    ] {
        let (ok, _, err) = slurm.submit(&dir, &bin, &["--only", only, o]);
        assert!(!ok && err.contains(says), "{err}");
    }
    let (ok, _, err) = slurm.submit(&dir, &bin, &["--only", "1", o, "extra"]);
    assert!(!ok && err.contains("give OUT alone"), "{err}");
    assert_eq!(slurm.submitted(), 2);
}

/// The text of the YAML literal block `key: |` (the first such key).
fn literal_block(yaml: &str, key: &str) -> String {
    let mut lines = yaml.lines();
    let head = format!("{key}: |");
    let at = lines
        .by_ref()
        .find(|l| l.trim_start() == head)
        .unwrap_or_else(|| panic!("no `{head}` in the file"));
    let indent = at.len() - at.trim_start().len();
    let mut body = Vec::new();
    for l in lines {
        let own = l.len() - l.trim_start().len();
        if !l.trim().is_empty() && own <= indent {
            break;
        }
        body.push(l);
    }
    let strip = body
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap();
    body.iter()
        .map(|l| l.get(strip..).unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// The value of the first `key: value` line.
fn scalar(yaml: &str, key: &str) -> String {
    yaml.lines()
        .find_map(|l| l.trim_start().strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no `{key}:` in the file"))
        .trim_matches('"')
        .to_string()
}

/// `tools/k8s-sweep.yaml`'s pods as local processes.
struct Pods {
    yaml: String,
    root: PathBuf,
    bin: PathBuf,
    scenario: PathBuf,
    run_options: String,
}

impl Pods {
    fn script(&self, which: &str, id: &str, env: &[(&str, &str)]) -> (i32, String) {
        let out = Command::new("sh")
            .arg("-c")
            .arg(literal_block(&self.yaml, which))
            .env(
                "PATH",
                format!("{}:{}", self.bin.display(), std::env::var("PATH").unwrap()),
            )
            .env("SWEEP_ROOT", &self.root)
            .env("SWEEP_ID", id)
            .env("SCENARIO", &self.scenario)
            .env("SHARDS", "2")
            .env("RUN_OPTIONS", &self.run_options)
            .env("RETRIES", scalar(&self.yaml, "RETRIES"))
            .env("HOSTNAME", "pod")
            .env("POLL_SECONDS", "0.1")
            .envs(env.iter().copied())
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stdout).into_owned()
                + &String::from_utf8_lossy(&out.stderr),
        )
    }

    /// Shard pod `index` on its try `failures + 1`.
    fn shard(&self, id: &str, index: usize, failures: usize) -> (i32, String) {
        let (i, f) = (index.to_string(), failures.to_string());
        self.script(
            "shard.sh",
            id,
            &[("JOB_COMPLETION_INDEX", &i), ("FAILURES", &f)],
        )
    }

    fn merge(&self, id: &str) -> (i32, String) {
        self.script("merge.sh", id, &[])
    }
}

/// Issue items 5, 6 and 8 on the Kubernetes file: its settings agree with
/// each other (the shard count, the retries, a volume claim, clean-up after
/// a day, the merge's own resources); its pods merge as one process; a shard
/// that fails on its last try ends the merge's wait with the shard named;
/// resubmitted under the same id, only that shard runs again; a sweep id
/// already merged is refused by both; `--check` reaches the merge.
#[test]
fn k8s_sweep_merges_as_one_process_and_guards_its_sweep_id() {
    let yaml = read(&Path::new(ROOT).join("tools/k8s-sweep.yaml"));
    let shards = scalar(&yaml, "SHARDS");
    assert_eq!(scalar(&yaml, "completions"), shards);
    assert_eq!(scalar(&yaml, "parallelism"), shards);
    assert_eq!(
        scalar(&yaml, "backoffLimitPerIndex"),
        scalar(&yaml, "RETRIES")
    );
    assert!(
        yaml.contains("kind: PersistentVolumeClaim") && yaml.contains("claimName: wirecal-sweep")
    );
    assert_eq!(yaml.matches("ttlSecondsAfterFinished: ").count(), 2);
    let merge_job = &yaml[yaml.find("name: wirecal-merge").unwrap()..];
    assert!(
        merge_job.contains("requests: {cpu: 250m, memory: 512Mi}"),
        "{merge_job}"
    );
    assert!(yaml.contains("job-index-failure-count"));

    let dir = scratch("k8s-pods");
    let (scn, one) = one_process(&dir);
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(flaky_wirecal(&dir), bin.join("wirecal")).unwrap();
    let pods = Pods {
        yaml,
        root: dir.join("volume"),
        bin,
        scenario: scn,
        run_options: "--quick\n--check\n".into(),
    };
    for k in 0..2 {
        let (rc, said) = pods.shard("a", k, 0);
        assert_eq!(rc, 0, "{said}");
    }
    let (rc, said) = pods.merge("a");
    assert_eq!(rc, 0, "{said}");
    let sweep = pods.root.join("a");
    assert_same_sweep(&one, &sweep.join("merged"));
    assert!(read(&sweep.join("logs/shard-1.log")).contains("shard 1 of 2 of sweep a"));
    // A sweep id already merged: neither a shard nor the merge runs again.
    let (rc, said) = pods.shard("a", 0, 0);
    assert!(rc == 2 && said.contains("already merged"), "{rc} {said}");
    let (rc, said) = pods.merge("a");
    assert!(rc == 2 && said.contains("already merged"), "{rc} {said}");

    // Shard 2 fails on both tries: the merge stops waiting and names it.
    std::fs::write(dir.join("fail"), "").unwrap();
    assert_eq!(pods.shard("b", 0, 0).0, 0);
    let (rc, _) = pods.shard("b", 1, 0);
    assert_eq!(rc, 1);
    assert!(
        !pods.root.join("b/parts/shard-2-of-2.failed").exists(),
        "a retry is due"
    );
    let (rc, said) = pods.shard("b", 1, 1);
    assert!(rc == 1 && said.contains("failed on its last try"), "{said}");
    let (rc, said) = pods.merge("b");
    assert_eq!(rc, 2, "{said}");
    assert!(said.contains("shard 2 of 2 is missing"), "{said}");
    assert!(
        said.contains("shard 2 failed (exit 1)") && said.contains("shard 2 made to fail"),
        "{said}"
    );
    // Reported, the failure no longer counts: the next apply waits for its own.
    assert!(
        pods.root
            .join("b/parts/shard-2-of-2.failed.reported")
            .is_file()
    );
    assert!(!pods.root.join("b/parts/shard-2-of-2.failed").exists());
    // Applied again under the same id: shard 1 is kept, shard 2 runs.
    std::fs::remove_file(dir.join("fail")).unwrap();
    let (rc, said) = pods.shard("b", 0, 0);
    assert!(rc == 0 && said.contains("kept"), "{said}");
    let (rc, said) = pods.shard("b", 1, 0);
    assert_eq!(rc, 0, "{said}");
    let (rc, said) = pods.merge("b");
    assert_eq!(rc, 0, "{said}");
    assert_same_sweep(&one, &pods.root.join("b/merged"));

    // A missed expectation: the merge exits 1.
    let pods = Pods {
        run_options: "--quick\n--check\n--set\nexpect=[{ index = \"E_Spos\", max = 1e-9 }]\n"
            .into(),
        ..pods
    };
    for k in 0..2 {
        assert_eq!(pods.shard("c", k, 0).0, 0);
    }
    let (rc, said) = pods.merge("c");
    assert_eq!(rc, 1, "{said}");
}

/// Issue 34's merge cases and issue 38's "refuses shards of another sweep":
/// shard files edited, emptied, duplicated, copied under another shard's
/// name, of another sweep or a count of 1e12 are refused with the file and
/// what is wrong, never merged without a word.
#[test]
fn merge_refuses_shards_that_do_not_add_up() {
    let dir = scratch("merge-refuses");
    let scn = dir.join("sweep.toml");
    std::fs::write(&scn, SWEEP).unwrap();
    let s = scn.to_str().unwrap();
    let parts = dir.join("parts");
    let p = parts.to_str().unwrap();
    for k in ["1/2", "2/2"] {
        let (ok, _, err) = wirecal(&[
            "run",
            s,
            "--quick",
            "--shard",
            k,
            "--sweep-id",
            "a",
            "--out",
            p,
        ]);
        assert!(ok, "{err}");
    }
    let (f1, f2) = (
        parts.join("shard-1-of-2.json"),
        parts.join("shard-2-of-2.json"),
    );
    let json = |f: &Path| -> serde_json::Value { serde_json::from_str(&read(f)).unwrap() };
    let (s1, s2) = (json(&f1), json(&f2));
    let merged = dir.join("merged");
    let m = merged.to_str().unwrap();
    let (ok, _, err) = wirecal(&["merge", p, "--sweep-id", "a", "--out", m]);
    assert!(ok, "{err}");
    // Each case: the two shard files as edited, and what the error says.
    let case = |name: &str,
                one: &serde_json::Value,
                two: Option<&serde_json::Value>,
                extra: &[&str],
                says: &[&str]| {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("shard-1-of-2.json"), one.to_string()).unwrap();
        if let Some(two) = two {
            std::fs::write(d.join("shard-2-of-2.json"), two.to_string()).unwrap();
        }
        let out = dir.join(format!("{name}-merged"));
        let mut args = vec!["merge", d.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (ok, _, err) = wirecal(&args);
        assert!(!ok, "{name}: merged");
        for w in says {
            assert!(err.contains(w), "{name}: `{w}` not in {err}");
        }
        assert!(!out.exists(), "{name}: wrote {}", out.display());
    };
    let edit = |v: &serde_json::Value, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = v.clone();
        f(&mut v);
        v
    };
    let emptied = edit(&s2, &|v| v["trials"] = serde_json::json!([]));
    case(
        "emptied",
        &s1,
        Some(&emptied),
        &[],
        &[
            "shard-2-of-2.json",
            "holds 0 of shard 2's 2 trials",
            "config 0 trial 1",
        ],
    );
    let dup = edit(&s1, &|v| {
        let t = v["trials"][0].clone();
        v["trials"].as_array_mut().unwrap().push(t);
    });
    case(
        "duplicated",
        &dup,
        Some(&s2),
        &[],
        &["shard-1-of-2.json", "config 0 trial 0 appears twice"],
    );
    // Shard 1's trials under shard 2's number.
    let copy = edit(&s1, &|v| v["shard"] = 2.into());
    case(
        "copy",
        &s1,
        Some(&copy),
        &[],
        &["config 0 trial 0 belongs to shard 1 of 2, not 2"],
    );
    let unknown = edit(&s2, &|v| v["trials"][0]["config"] = 7.into());
    case(
        "unknown-config",
        &s1,
        Some(&unknown),
        &[],
        &["config 7 trial", "2 configurations"],
    );
    let seed = edit(&s2, &|v| v["trials"][0]["seed"] = 99.into());
    case(
        "seed",
        &s1,
        Some(&seed),
        &[],
        &["has seed 99; the scenario gives it seed"],
    );
    let sensors = edit(&s2, &|v| v["trials"][0]["sensors"] = 5.into());
    case(
        "sensors",
        &s1,
        Some(&sensors),
        &[],
        &["5 sensors; the configuration uses 2"],
    );
    let negative = edit(&s2, &|v| v["trials"][0]["before_e_t"] = (-1.0).into());
    case(
        "negative",
        &s1,
        Some(&negative),
        &[],
        &["E_T before is -1; expected an RMS error"],
    );
    let method = edit(&s2, &|v| v["trials"][0]["after"] = serde_json::json!([]));
    case(
        "methods",
        &s1,
        Some(&method),
        &[],
        &["figures for []; expected the scenario's algorithms [N-R]"],
    );
    case(
        "missing",
        &s1,
        None,
        &[],
        &["shard 2 of 2 is missing from sweep `a`"],
    );
    // Another sweep: told apart by what differs.
    let other = edit(&s2, &|v| v["sweep_id"] = "b".into());
    case(
        "other-id",
        &s1,
        Some(&other),
        &["--sweep-id", "a"],
        &["shard-2-of-2.json", "not `a`", "sweep `b`"],
    );
    case(
        "two-sweeps",
        &s1,
        Some(&other),
        &[],
        &["more than one sweep", "sweep id (`b` against `a`)"],
    );
    let reseeded = edit(&s2, &|v| {
        let t = v["scenario"]
            .as_str()
            .unwrap()
            .replace("seed = 11", "seed = 12");
        v["scenario"] = t.into();
    });
    case(
        "seed-differs",
        &s1,
        Some(&reseeded),
        &[],
        &["in seed (12 against 11)"],
    );
    let full = edit(&s2, &|v| v["quick"] = false.into());
    case(
        "mode",
        &s1,
        Some(&full),
        &[],
        &["mode (full against quick)"],
    );
    // A count of 1e12: refused against the sweep's trials, nothing allocated for it.
    let huge = edit(&s1, &|v| v["shards"] = 1_000_000_000_000u64.into());
    let d = dir.join("huge");
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("shard-1-of-1000000000000.json");
    std::fs::write(&f, huge.to_string()).unwrap();
    let (ok, _, err) = wirecal(&["merge", f.to_str().unwrap(), "--out", m]);
    assert!(
        !ok && err.contains("1000000000000 shards of a sweep of 4 trials (quick)"),
        "{err}"
    );
    let float = edit(&s1, &|v| v["shards"] = 1e12.into());
    std::fs::write(&f, float.to_string()).unwrap();
    let (ok, _, err) = wirecal(&["merge", f.to_str().unwrap(), "--out", m]);
    assert!(
        !ok && err.contains("expected a wirecal shard file"),
        "{err}"
    );
    // And at run time, a shard count past the sweep's trials.
    let (ok, _, err) = wirecal(&[
        "run",
        s,
        "--quick",
        "--shard",
        "1/1000000000000",
        "--out",
        p,
    ]);
    assert!(
        !ok && err
            .contains("--shard `1/1000000000000`: 1000000000000 shards for a sweep of 4 trials"),
        "{err}"
    );
    // The merge given shards alone is untouched by the failures above.
    let (ok, _, err) = wirecal(&["merge", p, "--sweep-id", "a", "--out", m]);
    assert!(ok, "{err}");
}

/// `--resume` keeps a shard file of the same sweep and reruns any other;
/// `--dry-run` checks and runs nothing.
#[test]
fn resume_keeps_only_the_same_shard_and_dry_run_runs_nothing() {
    let dir = scratch("resume");
    let scn = dir.join("sweep.toml");
    std::fs::write(&scn, SWEEP).unwrap();
    let s = scn.to_str().unwrap();
    let parts = dir.join("parts");
    let p = parts.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", s, "--quick", "--shard", "1/2", "--out", p];
        args.extend_from_slice(extra);
        wirecal(&args)
    };
    let (ok, stdout, err) = run(&["--dry-run", "--sweep-id", "a"]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("a sweep of 4 trials; shard 1 of 2 runs 2 of them"),
        "{stdout}"
    );
    assert!(!parts.exists());
    let (ok, _, err) = run(&["--sweep-id", "a", "--resume"]);
    assert!(ok && !err.contains("kept"), "{err}");
    let (ok, _, err) = run(&["--sweep-id", "a", "--resume"]);
    assert!(ok && err.contains("kept"), "{err}");
    // Another sweep id, or another scenario: run again.
    let (ok, _, err) = run(&["--sweep-id", "b", "--resume"]);
    assert!(ok && !err.contains("kept"), "{err}");
    let (ok, _, err) = run(&["--sweep-id", "b", "--resume", "--seed", "4"]);
    assert!(ok && !err.contains("kept"), "{err}");
    let (ok, _, err) = run(&["--sweep-id", "a b"]);
    assert!(!ok && err.contains("--sweep-id `a b`"), "{err}");
}

/// A sweep on a pose grid (`[poses] file`, relative to the scenario) merges
/// wherever the merge runs: the shard records the scenario's path.
#[test]
fn merge_finds_the_scenarios_own_files_from_another_folder() {
    let dir = scratch("merge-grid");
    std::fs::create_dir_all(dir.join("scn/grids")).unwrap();
    std::fs::copy(
        Path::new(ROOT).join("scenarios/grids/isotropic-o1-102.toml"),
        dir.join("scn/grids/isotropic-o1-102.toml"),
    )
    .unwrap();
    let scn = dir.join("scn/sweep.toml");
    std::fs::write(&scn, SWEEP).unwrap();
    let parts = dir.join("parts");
    let (ok, _, err) = wirecal(&[
        "run",
        scn.to_str().unwrap(),
        "--quick",
        "--shard",
        "1/1",
        "--set",
        "poses.file=\"grids/isotropic-o1-102.toml\"",
        "--set",
        "sweep.configs=[{ asset = \"isotropic\" }]",
        "--set",
        "sweep.quick_trials=1",
        "--out",
        parts.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_wirecal"))
        .current_dir(&elsewhere)
        .args(["merge", "../parts", "--out", "merged"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(elsewhere.join("merged/report.json").is_file());
    // Without the scenario's files the merge says which it could not find.
    std::fs::remove_dir_all(dir.join("scn/grids")).unwrap();
    let (ok, _, err) = wirecal(&[
        "merge",
        parts.to_str().unwrap(),
        "--out",
        dir.join("m2").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("merge: the scenario of") && err.contains("isotropic-o1-102.toml"),
        "{err}"
    );
}
