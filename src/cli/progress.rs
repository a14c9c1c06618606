//! Progress on stderr: a bar per job when stderr is a terminal and not
//! `--quiet`, log lines otherwise.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// The style every bar shares.
pub(super) fn style() -> ProgressStyle {
    ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {rate} eta {eta}")
        .expect("valid template")
        .with_key(
            "rate",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0}/s", s.per_sec());
            },
        )
        .progress_chars("=> ")
}

/// One job's progress bar (hidden with `--quiet` or without a terminal).
pub(super) struct Bar(pub(super) ProgressBar);

impl Bar {
    pub(super) fn new(len: u64, quiet: bool, what: &str) -> Bar {
        let bar = ProgressBar::new(len);
        if quiet || !std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(style());
        bar.set_message(what.to_string());
        Bar(bar)
    }

    /// Item `i` of `n` (a length that grows as the job learns it).
    pub(super) fn at(&self, i: u64, n: u64) {
        self.0.set_length(n.max(i));
        self.0.set_position(i);
    }

    pub(super) fn inc(&self, n: u64) {
        self.0.inc(n);
    }

    pub(super) fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// A plain log line, unless `--quiet` (schedulers have no terminal).
pub(super) fn log(quiet: bool, msg: &str) {
    if !quiet {
        eprintln!("{msg}");
    }
}

/// Writes to stdout (`out!`); a closed pipe ends the process with exit
/// code 0, any other error is ignored as `print!` would not be.
pub(super) fn stdout(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|()| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
    }
}
