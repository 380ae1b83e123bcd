//! Atomic output folders: a command writes into a temporary folder beside
//! `out` and renames it into place only when everything is written, so a
//! reader never finds a mix of two runs, or a half run that looks whole.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Files that mark a folder as a wirecal output (one it may replace).
const MARKERS: &[&str] = &[
    "report.json",
    "report.md",
    "plan.json",
    "replay.json",
    "iso9283.json",
    "characterisation.json",
    "prediction.json",
    "compare.json",
];

/// Runs `write` into a staged folder for `out` and puts it in place when it
/// succeeds, or when it fails with an error after which the outputs stand
/// ([`ErrorKind::outputs_stand`](crate::error::ErrorKind::outputs_stand):
/// missed expectations, no convergence; that output is whole and says so). `inputs` are files the command reads: one inside `out`
/// would be deleted with the folder it replaces, so that is refused first.
pub fn atomically<T>(
    out: &Path,
    inputs: &[&Path],
    write: impl FnOnce(&Staged) -> Result<T>,
) -> Result<T> {
    refuse_inputs_inside(out, inputs)?;
    let staged = Staged::new(out)?;
    match write(&staged) {
        Ok(v) => {
            staged.commit()?;
            Ok(v)
        }
        Err(e) if e.kind().outputs_stand() => {
            staged.commit()?;
            Err(e)
        }
        Err(e) => Err(e),
    }
}

/// Refuses an output file that is the input it is made from (the same file
/// by any path or link): writing it would destroy what is being read.
pub fn refuse_output_is_input(input: &Path, output: &Path) -> Result<()> {
    if let (Ok(i), Ok(o)) = (input.canonicalize(), output.canonicalize())
        && i == o
    {
        return Err(Error::at(
            output,
            "output",
            format!(
                "expected an output other than the input {}: writing it would overwrite what it is made from; choose another output file",
                input.display()
            ),
        ));
    }
    Ok(())
}

/// Refuses inputs that lie inside `out`, which the commit replaces.
fn refuse_inputs_inside(out_arg: &Path, inputs: &[&Path]) -> Result<()> {
    let Ok(out) = out_arg.canonicalize() else {
        return Ok(()); // `out` does not exist yet: nothing inside it.
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|p| p.starts_with(&out)) {
            return Err(Error::at(
                input,
                "out",
                format!(
                    "this input lies inside the output folder ({}), which is replaced as a whole when the command succeeds; choose another output folder",
                    out_arg.display()
                ),
            ));
        }
    }
    Ok(())
}

/// A temporary folder beside `out`; removed unless committed.
pub struct Staged {
    out: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl Staged {
    /// Checks `out` and creates the temporary folder beside it.
    ///
    /// `out` may be missing, an empty folder or an earlier wirecal output
    /// (which a successful run replaces as a whole); anything else is refused,
    /// so a mistyped `out` never deletes a user's files.
    fn new(out: &Path) -> Result<Staged> {
        if out.exists() {
            if !out.is_dir() {
                return Err(Error::at(
                    out,
                    "out",
                    "expected a folder (or a path that does not exist yet), found a file",
                ));
            }
            let entries: Vec<_> = std::fs::read_dir(out)
                .map_err(|e| Error::io(out, e))?
                .filter_map(|e| e.ok())
                .collect();
            let ours = entries.is_empty() || MARKERS.iter().any(|m| out.join(m).is_file());
            if !ours {
                return Err(Error::at(
                    out,
                    "out",
                    format!(
                        "the folder exists and is not a wirecal output (none of {}); a run replaces its output folder as a whole, so choose a new or empty one",
                        MARKERS.join(", ")
                    ),
                ));
            }
        }
        let name = out
            .file_name()
            .ok_or_else(|| Error::input("expected a folder name, found none").with_place("out"))?
            .to_string_lossy()
            .into_owned();
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        std::fs::create_dir(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(Staged {
            out: out.to_path_buf(),
            tmp,
            committed: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Where to write a file the user named: inside `out` it goes into the
    /// staged folder (or the replacement would delete it), elsewhere it stays.
    pub fn place(&self, file: &Path) -> PathBuf {
        // Compared as absolute paths, so `./out/x.rrd` is inside `out`.
        let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        match absolute(file).strip_prefix(absolute(&self.out)) {
            Ok(rest) => self.tmp.join(rest),
            Err(_) => file.to_path_buf(),
        }
    }

    /// Moves the written folder to `out`, replacing an earlier output.
    fn commit(mut self) -> Result<()> {
        let old = self.tmp.with_extension("old");
        if self.out.exists() {
            std::fs::rename(&self.out, &old).map_err(|e| Error::io(&self.out, e))?;
        }
        std::fs::rename(&self.tmp, &self.out).map_err(|e| Error::io(&self.out, e))?;
        self.committed = true;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: a failed run must not leave its half output behind.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}
