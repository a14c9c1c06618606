//! `tracker batch` and `tracker merge`: the library's batch run with a bar
//! per active run under one overall (or log lines without a terminal), and
//! the campaign table printed.

use super::progress::{log, style};
use super::Exit;
use crate::flags::{BatchArgs, MergeArgs};
use anyhow::Result;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use tracker::batch::{BatchEvent, Merged};

/// Progress of a batch.
struct BatchProgress {
    multi: MultiProgress,
    overall: ProgressBar,
    bars: Mutex<HashMap<String, ProgressBar>>,
    /// When the runs started (after the calibration).
    start: Mutex<std::time::Instant>,
    quiet: bool,
}

impl BatchProgress {
    fn new(quiet: bool) -> BatchProgress {
        let multi = MultiProgress::new();
        if quiet || !std::io::stderr().is_terminal() {
            multi.set_draw_target(ProgressDrawTarget::hidden());
        }
        // Every bar draws through `multi` (one redraw, no bar left frozen on
        // the screen), and log lines go above the bars (`line`).
        let overall = multi.add(ProgressBar::new(0));
        overall.set_style(style());
        overall.set_message("runs");
        BatchProgress {
            multi,
            overall,
            bars: Mutex::new(HashMap::new()),
            start: Mutex::new(std::time::Instant::now()),
            quiet,
        }
    }

    fn secs(&self) -> f64 {
        self.start
            .lock()
            .expect("not poisoned")
            .elapsed()
            .as_secs_f64()
    }

    /// A log line above the bars (a plain line without a terminal).
    fn line(&self, msg: &str) {
        if self.multi.is_hidden() {
            log(self.quiet, msg);
        } else {
            let _ = self.multi.println(msg);
        }
    }

    /// Told (run, frame, frames) as runs go, and (run, 1, 1) when one ends.
    fn update(&self, run: &str, i: usize, n: usize) {
        let mut b = self.bars.lock().expect("not poisoned");
        if i == n && n == 1 {
            if let Some(bar) = b.remove(run) {
                bar.finish_and_clear();
                self.multi.remove(&bar);
            }
            self.overall.inc(1);
            let secs = self.secs();
            self.line(&format!("batch: {run} done ({secs:.0} s)"));
            return;
        }
        let bar = b.entry(run.to_string()).or_insert_with(|| {
            let bar = self
                .multi
                .insert_before(&self.overall, ProgressBar::new(n as u64));
            bar.set_style(style());
            bar.set_message(run.to_string());
            bar
        });
        bar.set_length(n.max(i) as u64);
        bar.set_position(i as u64);
    }

    fn event(&self, e: BatchEvent) {
        match e {
            // A file left out is a warning: printed with --quiet too.
            BatchEvent::Problem(p) => eprintln!("warning: batch: {p}"),
            BatchEvent::Warning(w) => eprintln!("warning: {w}"),
            BatchEvent::Calibrated { frames, into } => self.line(&format!(
                "batch: calibrated from {} into {}",
                frames.display(),
                into.display()
            )),
            BatchEvent::Camera(path) => self.line(&format!(
                "batch: measuring with the camera file {}",
                path.display()
            )),
            BatchEvent::Planned(n) => {
                *self.start.lock().expect("not poisoned") = std::time::Instant::now();
                self.overall.set_length(n as u64)
            }
            BatchEvent::Progress { run, frame, frames } => self.update(run, frame, frames),
            BatchEvent::Analysed(o) => {
                self.overall.finish_and_clear();
                let secs = self.secs();
                self.line(&format!(
                    "batch: {} analysed, {} up to date, {} failed in {secs:.1} s ({:.0} frames/s)",
                    o.done.len(),
                    o.skipped.len(),
                    o.failed.len(),
                    o.frames as f64 / secs.max(1e-9)
                ));
            }
            BatchEvent::Compliance(r) => {
                for w in &r.warnings {
                    eprintln!("warning: {w}");
                }
                self.line(&format!("batch: compliance {}", r.text().trim_end()))
            }
        }
    }
}

pub(super) fn batch_cmd(a: &BatchArgs, quiet: bool) -> Result<Exit> {
    let req = a.request()?;
    let shown = BatchProgress::new(quiet);
    let report = tracker::batch::run(&req, &|e| shown.event(e))?;
    if let Some(m) = &report.merged {
        print_campaign(m, &req.options.out, quiet);
    }
    for (run, why) in report
        .outcome
        .failed
        .iter()
        .chain(&report.compliance_failed)
    {
        eprintln!("tracker: run {run} failed: {why}");
    }
    if report.failed() {
        anyhow::bail!(
            "{} run(s) failed, {} compliance run(s) failed, {} file(s) not usable",
            report.outcome.failed.len(),
            report.compliance_failed.len(),
            report.problems.len()
        );
    }
    let unclear = report.unclear();
    if !unclear.is_empty() {
        eprintln!(
            "warning: class unclear for {} run(s): {} (reasons in campaign.csv and report.html)",
            unclear.len(),
            unclear.join(", ")
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn print_campaign(m: &Merged, out: &std::path::Path, quiet: bool) {
    if !m.stale.is_empty() {
        eprintln!(
            "warning: left out of the campaign table, as their runs are no longer in the campaign: {}",
            m.stale.join(", ")
        );
    }
    for (copy, kept) in &m.duplicates {
        eprintln!(
            "warning: {copy} left out of the campaign table: it holds the results of the same video as {kept}"
        );
    }
    out!("{}", tracker::summary::campaign_text(&m.rows));
    for (from, runs) in phases_sources(&m.rows) {
        outln!("phases from {from}: {}", runs.join(", "));
    }
    if !quiet {
        outln!(
            "wrote {}/campaign.{{parquet,csv}}, figures and report.html",
            out.display()
        );
    }
}

/// The runs grouped by what set their phases (each run's own voltage log
/// counted as one source), in the order first seen.
fn phases_sources(rows: &[tracker::summary::RunSummary]) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for r in rows {
        let from = if r.phases_from.starts_with("voltage log") {
            "each run's voltage log".to_string()
        } else if r.phases_from.is_empty() {
            "(not recorded: analysed by an older tracker)".to_string()
        } else {
            r.phases_from.clone()
        };
        match out.iter_mut().find(|o| o.0 == from) {
            Some(o) => o.1.push(r.run.clone()),
            None => out.push((from, vec![r.run.clone()])),
        }
    }
    out
}

pub(super) fn merge_cmd(a: &MergeArgs, quiet: bool) -> Result<()> {
    let mp = a.model.params()?;
    let merged = tracker::batch::merge_folder(&a.out, &mp)?;
    print_campaign(&merged, &a.out, quiet);
    Ok(())
}
