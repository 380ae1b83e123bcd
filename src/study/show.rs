//! What a command says while it works and when it is done, apart from the
//! files it writes: its answer (results), diagnostics, and progress. The
//! command line draws them on the terminal (the answer on stdout, the rest on
//! stderr, the bars only on a terminal); a library caller passes [`Silent`]
//! or its own [`Show`].

/// Where a command's answer, diagnostics and progress go.
pub trait Show: Sync {
    /// Results: the answer table, what to open next, the expectations'
    /// verdicts (stdout on the command line), as given, newlines included.
    fn answer(&self, text: &str);
    /// A diagnostic line: what runs, what was written, a warning (stderr,
    /// after `wirecal: `).
    fn note(&self, line: &str);
    /// A line of results moved off stdout because stdout carries JSON
    /// (stderr, as given).
    fn aside(&self, line: &str);
    /// Progress through `len` items, each a `what` (visits, trials).
    fn bar(&self, len: usize, what: &str) -> Box<dyn Progress>;
    /// Work with no count to show, saying what runs.
    fn spinner(&self, what: &str) -> Box<dyn Progress>;
}

/// A bar or spinner [`Show`] draws.
pub trait Progress: Send + Sync {
    /// `done` items of the bar's `len` are done.
    fn set(&self, done: usize);
    /// One more item is done.
    fn inc(&self);
    /// The work is over: the bar goes away.
    fn finish(&self);
}

/// Shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Show for Silent {
    fn answer(&self, _: &str) {}
    fn note(&self, _: &str) {}
    fn aside(&self, _: &str) {}
    fn bar(&self, _: usize, _: &str) -> Box<dyn Progress> {
        Box::new(Silent)
    }
    fn spinner(&self, _: &str) -> Box<dyn Progress> {
        Box::new(Silent)
    }
}

impl Progress for Silent {
    fn set(&self, _: usize) {}
    fn inc(&self) {}
    fn finish(&self) {}
}

/// Warnings as [`Show::note`]s, each once: a repeated one says how many
/// times it came.
pub fn warn_all<S: AsRef<str>>(show: &dyn Show, warnings: &[S]) {
    let mut seen: Vec<(&str, usize)> = Vec::new();
    for w in warnings {
        match seen.iter_mut().find(|(s, _)| *s == w.as_ref()) {
            Some((_, n)) => *n += 1,
            None => seen.push((w.as_ref(), 1)),
        }
    }
    for (w, n) in seen {
        match n {
            1 => show.note(&format!("warning: {w}")),
            _ => show.note(&format!("warning ({n} times): {w}")),
        }
    }
}
