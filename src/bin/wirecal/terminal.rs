//! What the commands say, on the terminal: the answer on stdout, diagnostics
//! on stderr after `wirecal: `, progress bars on stderr when it is a
//! terminal (never in CI).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use wirecal::study::{Progress, Show};

/// The terminal as a [`Show`].
pub(crate) struct Terminal;

impl Show for Terminal {
    fn answer(&self, text: &str) {
        out!("{text}");
    }

    fn note(&self, line: &str) {
        eprintln!("wirecal: {line}");
    }

    fn aside(&self, line: &str) {
        eprintln!("{line}");
    }

    fn bar(&self, len: usize, what: &str) -> Box<dyn Progress> {
        Box::new(Bar(progress(len, what)))
    }

    fn spinner(&self, what: &str) -> Box<dyn Progress> {
        Box::new(Bar(spinner(what)))
    }
}

struct Bar(ProgressBar);

impl Progress for Bar {
    fn set(&self, done: usize) {
        self.0.set_position(done as u64);
    }

    fn inc(&self) {
        self.0.inc(1);
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// A progress bar of `len` `what` on stderr.
fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    // Silent in CI and when stderr is not a terminal.
    if std::env::var_os("CI").is_some() || !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, ETA {{eta}}"
    )) {
        bar.set_style(style);
    }
    bar
}

/// A spinner on stderr saying what runs, for work with no count to show;
/// hidden as the bar is.
fn spinner(what: &str) -> ProgressBar {
    let bar = progress(0, "");
    if let Ok(style) = ProgressStyle::with_template("{spinner} {msg}, {elapsed} elapsed") {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}
