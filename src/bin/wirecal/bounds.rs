//! Value parsers for flags: clap rejects an out-of-range count or a string
//! that does not parse with the flag's name and what was expected, before any
//! work starts (and exits 2, as any bad input does).

use wirecal::design::systematic::Systematics;
use wirecal::identify::Priority;
use wirecal::model::MAX_JOINTS;
use wirecal::model::poses::MAX_POSES;

/// Most candidates `plan-poses` draws (their rows take ~2.5 kB each).
pub const MAX_CANDIDATES: usize = 200_000;
/// Most trials or random grids a command runs.
pub const MAX_TRIALS: usize = 10_000;

fn count_in(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a whole number in {lo}..={hi}, found `{s}`"))?;
    if (lo..=hi).contains(&n) {
        Ok(n)
    } else {
        Err(format!("expected a whole number in {lo}..={hi}, found {n}"))
    }
}

/// A pose count, `1..=MAX_POSES`.
pub fn poses(s: &str) -> Result<usize, String> {
    count_in(s, 1, MAX_POSES)
}

/// A pose count that may be zero, `0..=MAX_POSES`.
pub fn poses_or_none(s: &str) -> Result<usize, String> {
    count_in(s, 0, MAX_POSES)
}

/// A candidate count, `1..=MAX_CANDIDATES`.
pub fn candidates(s: &str) -> Result<usize, String> {
    count_in(s, 1, MAX_CANDIDATES)
}

/// A trial count, `1..=MAX_TRIALS`.
pub fn trials(s: &str) -> Result<usize, String> {
    count_in(s, 1, MAX_TRIALS)
}

/// A trial count that may be zero, `0..=MAX_TRIALS`.
pub fn trials_or_none(s: &str) -> Result<usize, String> {
    count_in(s, 0, MAX_TRIALS)
}

/// A relative rank tolerance, strictly between 0 and 1.
pub fn rtol(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number in (0, 1), found `{s}`"))?;
    if x > 0.0 && x < 1.0 {
        Ok(x)
    } else {
        Err(format!("expected a number in (0, 1), found {s}"))
    }
}

/// A finite number at least `lo`.
fn at_least(s: &str, lo: f64, what: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected {what}, found `{s}`"))?;
    if x.is_finite() && x >= lo {
        Ok(x)
    } else {
        Err(format!("expected {what}, found {s}"))
    }
}

/// What the compensation leaves per reading, mm: finite, not negative.
pub fn residual_mm(s: &str) -> Result<f64, String> {
    let x = at_least(s, 0.0, "a finite non-negative length in mm")?;
    if x <= 100.0 {
        Ok(x)
    } else {
        Err(format!("expected a length of at most 100 mm, found {s}"))
    }
}

/// A wire encoder's resolution, metres per count: finite and positive.
pub fn resolution(s: &str) -> Result<f64, String> {
    let x = at_least(s, 0.0, "a positive number of metres per count")?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(format!(
            "expected a positive number of metres per count, found {s}"
        ))
    }
}

/// A trial count of `predict`, `1..=MAX_TRIALS`, as pose sets.
pub fn pose_sets(s: &str) -> Result<usize, String> {
    count_in(s, 1, MAX_TRIALS).map_err(|e| format!("{e} (at least 1 pose set)"))
}

/// A map's points per axis: at least 2, at most 1000.
pub fn map_points(s: &str) -> Result<usize, String> {
    count_in(s, 2, 1000).map_err(|e| format!("{e} (at least 2 points per axis)"))
}

/// Two different joints, 1-based, such as `2,3`: their 0-based indices
/// (at most [`MAX_JOINTS`]; the library checks them against the robot).
pub fn joint_pair(s: &str) -> Result<(usize, usize), String> {
    let joints: Option<Vec<usize>> = s.split(',').map(|j| j.trim().parse().ok()).collect();
    match joints.as_deref() {
        Some(&[x, y])
            if (1..=MAX_JOINTS).contains(&x) && (1..=MAX_JOINTS).contains(&y) && x != y =>
        {
            Ok((x - 1, y - 1))
        }
        _ => Err(format!(
            "expected two different joints in 1..={MAX_JOINTS} such as 2,3, found `{s}`"
        )),
    }
}

/// One flag value holding a joint value per joint. An alias, not `Vec<f64>`
/// written out: clap's derive reads a field typed `Vec` as a flag given
/// many times.
pub type JointValues = Vec<f64>;

/// Joint values, comma-separated: degrees (metres for a prismatic joint),
/// one per joint of the robot (the library checks the count against it).
pub fn pose_deg(s: &str) -> Result<JointValues, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|a| a.trim().parse::<f64>().ok().filter(|a| a.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("expected finite joint values in degrees, found `{s}`"))?;
    if !(1..=MAX_JOINTS).contains(&v.len()) {
        return Err(format!(
            "expected 1 to {MAX_JOINTS} joint values in degrees, found {}",
            v.len()
        ));
    }
    Ok(v)
}

/// The library's error as clap's: its message, which clap puts after the flag and value.
fn message<T>(r: wirecal::Result<T>) -> Result<T, String> {
    r.map_err(|e| e.message().to_string())
}

/// A priority order for the identifiable subset.
pub fn priority(s: &str) -> Result<Priority, String> {
    message(s.parse())
}

/// Which systematic errors a prediction models.
pub fn systematics(s: &str) -> Result<Systematics, String> {
    message(s.parse())
}

/// A shard, `K/N`, `env` or `env/N` (the scheduler's variables read now).
pub fn shard(s: &str) -> Result<(usize, usize), String> {
    message(wirecal::study::shards::parse(s, &|v| std::env::var(v).ok()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rtol_outside_the_open_unit_interval_is_refused() {
        for bad in ["nan", "NaN", "inf", "-inf", "1", "0", "-1", "1.5", "x", ""] {
            assert!(rtol(bad).is_err(), "{bad}");
        }
        assert_eq!(rtol("1e-9"), Ok(1e-9));
    }

    #[test]
    fn counts_beyond_their_bound_are_refused_with_the_bound() {
        let e = poses("100000000000").unwrap_err();
        assert!(e.contains(&MAX_POSES.to_string()), "{e}");
        assert!(poses("0").is_err());
        assert_eq!(poses_or_none("0"), Ok(0));
        assert!(candidates(&(MAX_CANDIDATES + 1).to_string()).is_err());
        assert_eq!(trials("3"), Ok(3));
        assert!(trials("-1").is_err());
    }

    #[test]
    fn parsed_strings_are_refused_with_what_was_expected() {
        assert_eq!(joint_pair("2,3"), Ok((1, 2)));
        for bad in ["2,2", "0,1", "1,13", "2", "1,2,3", "a,b"] {
            assert!(
                joint_pair(bad)
                    .unwrap_err()
                    .contains("two different joints")
            );
        }
        assert_eq!(
            pose_deg("0,10,-20,0,0,5"),
            Ok(vec![0.0, 10.0, -20.0, 0.0, 0.0, 5.0])
        );
        assert_eq!(pose_deg("0,0,0,-120,0,210,45").map(|v| v.len()), Ok(7));
        assert!(
            pose_deg(&["0"; 13].join(","))
                .unwrap_err()
                .contains("found 13")
        );
        assert!(pose_deg("0,0,0,0,0,nan").is_err());
        for bad in ["0", "-1e-6", "inf", "nan", "x"] {
            assert!(resolution(bad).is_err(), "{bad}");
        }
        assert!(residual_mm("-1").unwrap_err().contains("non-negative"));
        assert_eq!(residual_mm("0"), Ok(0.0));
        assert!(map_points("1").unwrap_err().contains("at least 2 points"));
        assert!(pose_sets("0").unwrap_err().contains("at least 1 pose set"));
        assert!(
            systematics("lost-motion,gears")
                .unwrap_err()
                .contains("`gears`")
        );
        assert!(
            shard("3/2")
                .unwrap_err()
                .contains("expected K/N with 1 ≤ K ≤ N")
        );
        assert!(priority("robot,nonsense").is_err());
    }
}
