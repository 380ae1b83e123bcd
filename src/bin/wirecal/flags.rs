//! The flags behind the library's names: the library names a value by what
//! it is (`tip`, ``override `k=v` ``: the policy in `wirecal::error`), and a
//! command renames the places its own flags gave, by this table, once, where
//! main dispatches it. clap names the flags whose values it parses itself.

use wirecal::Result;

/// A flag, and the name the library gives the value it sets.
pub(crate) struct Flag {
    /// The place's first word, as the library writes it.
    value: &'static str,
    /// The flag, as the command line spells it.
    flag: &'static str,
}

const fn flag(value: &'static str, flag: &'static str) -> Flag {
    Flag { value, flag }
}

/// `--set KEY=VALUE`: the scenario's overrides.
pub(crate) const SET: Flag = flag("override", "--set");
/// `--check`.
pub(crate) const CHECK: Flag = flag("check", "--check");
/// `--shard` (its value is parsed by clap; a scenario without a sweep is not).
pub(crate) const SHARD: Flag = flag("shard", "--shard");
/// `--spawn`: the Rerun viewer.
pub(crate) const SPAWN: Flag = flag("spawn", "--spawn");
/// `--tip`: a URDF robot's tip link.
pub(crate) const TIP: Flag = flag("tip", "--tip");
/// `--package-path`: where `package://` resolves.
pub(crate) const PACKAGE_PATH: Flag = flag("package_path", "--package-path");
/// `--sensor`: `characterise` on one sensor.
pub(crate) const SENSOR: Flag = flag("sensor", "--sensor");
/// `--trials`: `plan-poses` on the bench.
pub(crate) const TRIALS: Flag = flag("trials", "--trials");
/// `--candidates`: `plan-poses`' candidate draw.
pub(crate) const CANDIDATES: Flag = flag("candidates", "--candidates");
/// `--control`: `plan-poses`' control poses.
pub(crate) const CONTROL: Flag = flag("control", "--control");
/// `--objective`: `plan-poses`' index.
pub(crate) const OBJECTIVE: Flag = flag("objective", "--objective");
/// `--sensors`: `import`'s wire sensors used.
pub(crate) const SENSORS: Flag = flag("sensors", "--sensors");
/// `--resolution`: `import`'s wire encoder resolution.
pub(crate) const RESOLUTION: Flag = flag("resolution", "--resolution");
/// `--columns`: `import`'s names for a headerless points file.
pub(crate) const COLUMNS: Flag = flag("columns", "--columns");
/// `--joint-names`: `import`'s joints by their names in a ROS 2 bag.
pub(crate) const JOINT_NAMES: Flag = flag("joint_names", "--joint-names");
/// `--wire-names`: `import`'s wire sensors by their names in a ROS 2 bag.
pub(crate) const WIRE_NAMES: Flag = flag("wire_names", "--wire-names");
/// `--max-joint-deg`: `correct`'s bound on a joint.
pub(crate) const MAX_JOINT_DEG: Flag = flag("max_joint_deg", "--max-joint-deg");
/// `--max-tool-mm`: `correct`'s bound at the tool.
pub(crate) const MAX_TOOL_MM: Flag = flag("max_tool_mm", "--max-tool-mm");
/// `--out`: a command's output folder.
pub(crate) const OUT: Flag = flag("out", "--out");

/// A command's result with its flags named: `flags` are those it has.
pub(crate) trait NameFlags<T> {
    fn name_flags(self, flags: &[Flag]) -> Result<T>;
}

impl<T> NameFlags<T> for Result<T> {
    fn name_flags(self, flags: &[Flag]) -> Result<T> {
        self.map_err(|e| flags.iter().fold(e, |e, f| e.relabel(f.value, f.flag)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_place_is_renamed_by_the_flags_given_only() {
        let e = || Err::<(), _>(wirecal::Error::input("x").with_place("sensor S9"));
        let named = e().name_flags(&[SET, SENSOR]).unwrap_err();
        assert_eq!(named.to_string(), "--sensor S9: x");
        let other = e().name_flags(&[SET, TIP]).unwrap_err();
        assert_eq!(other.to_string(), "sensor S9: x");
    }
}
