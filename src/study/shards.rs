//! Which shard of a sweep a process runs: `K/N` as given, or `env` / `env/N`
//! from the variables a batch scheduler sets for each task of an array.
//!
//! - Slurm job arrays (`sbatch --array=…`): `SLURM_ARRAY_TASK_ID`, counted
//!   from `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT` tasks.
//! - Kubernetes Indexed Jobs: `JOB_COMPLETION_INDEX` (from 0); the Job does
//!   not tell its pods the completion count, so it is passed as `env/N`.
//!
//! `tools/slurm-sweep.sh` and `tools/k8s-sweep.yaml` run a sweep this way.

use super::sweep;
use crate::error::{Error, Result};

/// The Slurm array variables: this task's id, the array's lowest id, its task count.
const SLURM: [&str; 3] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
];
/// A Kubernetes Indexed Job's completion index, from 0.
const KUBERNETES: &str = "JOB_COMPLETION_INDEX";

/// Parses a shard spec, `K/N`, `env` or `env/N`, with 1 ≤ K ≤ N; `var` reads
/// an environment variable (`std::env::var(..).ok()` for the process's own).
pub fn parse(spec: &str, var: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize)> {
    let place = || format!("shard `{spec}`");
    let Some(rest) = spec.trim().strip_prefix("env") else {
        return sweep::parse_shard(spec);
    };
    let count = match rest.strip_prefix('/') {
        Some(n) => Some(
            n.trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| {
                    Error::input("expected env/N with N ≥ 1 the number of shards, e.g. env/8")
                        .with_place(place())
                })?,
        ),
        None if rest.is_empty() => None,
        None => {
            return Err(Error::input("expected K/N, env or env/N").with_place(place()));
        }
    };
    let number = |name: &str| -> Result<Option<usize>> {
        var(name)
            .map(|v| {
                v.trim().parse::<usize>().map_err(|_| {
                    Error::input(format!(
                        "the environment variable {name} is `{v}`; expected a whole number"
                    ))
                    .with_place(place())
                })
            })
            .transpose()
    };
    let (k, n) = if let Some(id) = number(SLURM[0])? {
        let min = number(SLURM[1])?.unwrap_or(0);
        let n = match count {
            Some(n) => n,
            None => number(SLURM[2])?.ok_or_else(|| {
                Error::input(format!(
                    "{} is set but {} is not; expected both (a Slurm job array) or a count, env/N",
                    SLURM[0], SLURM[2]
                ))
                .with_place(place())
            })?,
        };
        let k = id.checked_sub(min).ok_or_else(|| {
            Error::input(format!(
                "{} = {id} is below {} = {min}; expected a task of the array",
                SLURM[0], SLURM[1]
            ))
            .with_place(place())
        })?;
        (k + 1, n)
    } else if let Some(index) = number(KUBERNETES)? {
        let n = count.ok_or_else(|| {
            Error::input(format!(
                "{KUBERNETES} is set but a Kubernetes Job does not give its pods the completion count; expected env/N with N its `completions`"
            ))
            .with_place(place())
        })?;
        (index + 1, n)
    } else {
        return Err(Error::input(format!(
            "expected the scheduler's array variables ({} with {}, or {KUBERNETES}), found neither",
            SLURM[0], SLURM[2]
        ))
        .with_place(place()));
    };
    if k > n {
        return Err(Error::input(format!(
            "the scheduler's variables give shard {k} of {n}; expected a contiguous array of {n} tasks (e.g. sbatch --array=1-{n}, or completions: {n})"
        ))
        .with_place(place()));
    }
    Ok((k, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> + use<> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone())
    }

    #[test]
    fn reads_slurm_and_kubernetes_arrays() {
        let none = with(&[]);
        assert_eq!(parse("3/8", &none).unwrap(), (3, 8));
        // sbatch --array=0-3 and --array=1-4 both give shards 1..4 of 4.
        for (id, min, k) in [("0", "0", 1), ("3", "0", 4), ("1", "1", 1), ("4", "1", 4)] {
            let slurm = with(&[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_MIN", min),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]);
            assert_eq!(parse("env", &slurm).unwrap(), (k, 4), "id {id} min {min}");
        }
        let k8s = with(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(parse("env/5", &k8s).unwrap(), (3, 5));
    }

    #[test]
    fn says_what_is_missing_or_wrong() {
        let err =
            |spec: &str, vars: &[(&str, &str)]| parse(spec, &with(vars)).unwrap_err().to_string();
        assert!(err("env", &[]).contains("found neither"));
        let e = err("env", &[("JOB_COMPLETION_INDEX", "0")]);
        assert!(e.contains("env/N"), "{e}");
        let e = err("env/2", &[("JOB_COMPLETION_INDEX", "2")]);
        assert!(e.contains("shard 3 of 2"), "{e}");
        let e = err("env/2", &[("JOB_COMPLETION_INDEX", "x")]);
        assert!(e.contains("JOB_COMPLETION_INDEX is `x`"), "{e}");
        let e = err("env/0", &[]);
        assert!(e.contains("N ≥ 1"), "{e}");
        let e = err("envy", &[]);
        assert!(e.contains("expected K/N, env or env/N"), "{e}");
        // A sparse array (--array=1,5) cannot be cut into contiguous shards.
        let e = err(
            "env",
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ],
        );
        assert!(e.contains("contiguous"), "{e}");
    }
}
