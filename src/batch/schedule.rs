//! The runs of a campaign (or of one shard of it) analysed a few at a time
//! on threads, each skipped while its manifest matches its inputs.

use crate::error::{Error, Result};
use crate::pipeline::{process_run, RunInput, RunManifest, RunOptions, RunSpec};
use crate::tracking::Setup;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One machine's share of a campaign: every `count`-th run from `index`
/// (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = Error;

    /// Parses `I/N` with 0 <= I < N.
    fn from_str(s: &str) -> Result<Shard> {
        let parsed = s
            .split_once('/')
            .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        match parsed {
            Some((index, count)) if count > 0 && index < count => Ok(Shard { index, count }),
            _ => Err(Error::invalid(
                format!("shard '{s}'"),
                "expected I/N with 0 <= I < N, e.g. 0/4",
            )),
        }
    }
}

/// The jobs a shard (or, without one, the whole batch) processes.
pub fn shard_jobs(jobs: &[RunSpec], shard: Option<Shard>) -> Vec<&RunSpec> {
    jobs.iter()
        .enumerate()
        .filter(|(i, _)| shard.map(|s| i % s.count == s.index).unwrap_or(true))
        .map(|(_, j)| j)
        .collect()
}

/// How to run a campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    pub out: PathBuf,
    /// Runs at a time (default: one per core).
    pub jobs: Option<usize>,
    pub force: bool,
    pub shard: Option<Shard>,
    pub run: RunOptions,
}

/// What a batch did.
#[derive(Debug, Default)]
pub struct CampaignOutcome {
    pub done: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<(String, String)>,
    /// What the runs analysed want said (an unknown design, one outside
    /// the model's range).
    pub warnings: Vec<String>,
    pub frames: usize,
}

/// Runs every job (of this shard) up to `opts.jobs` at a time; a run whose
/// manifest matches its inputs is skipped unless `force`. `progress` is told
/// (run, frame, frames) as runs go, and (run, n, n) when one ends.
pub fn run_campaign(
    jobs: &[RunSpec],
    setup: &Setup,
    opts: &CampaignOptions,
    out: &crate::io::FolderLock,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> CampaignOutcome {
    let mine = shard_jobs(jobs, opts.shard);
    let next = AtomicUsize::new(0);
    let outcome = Mutex::new(CampaignOutcome::default());
    std::thread::scope(|s| {
        let cores = || std::thread::available_parallelism().map_or(2, |n| n.get());
        for _ in 0..opts.jobs.unwrap_or_else(cores).max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = mine.get(i) else { break };
                let name = job.name.clone();
                let result = (|| -> Result<Option<(usize, Vec<String>)>> {
                    let run = out.run(&name)?;
                    let dir = run.dir();
                    let files = crate::places::RunDir::new(dir);
                    let mpath = files.manifest();
                    let log = job.log(&opts.run.voltage_columns)?;
                    let m = RunManifest::of(job, log.as_ref(), setup, &opts.run)?;
                    if !opts.force
                        && files.summary().is_file()
                        && RunManifest::load(&mpath).as_ref() == Some(&m)
                    {
                        return Ok(None);
                    }
                    // The manifest is written last into the staged folder:
                    // the old run, manifest and all, stays until the new
                    // one is whole.
                    let input = RunInput {
                        spec: job,
                        setup: *setup,
                        log: log.as_ref(),
                        replace_other: opts.force,
                    };
                    let done = process_run(&input, &opts.run, &run, Some(&m), &|f, n| {
                        progress(&name, f, n)
                    })?;
                    Ok(Some((done.track.frames, done.warnings)))
                })();
                progress(&name, 1, 1);
                let mut o = outcome.lock().expect("not poisoned");
                match result {
                    Ok(None) => o.skipped.push(name),
                    Ok(Some((frames, mut warnings))) => {
                        o.frames += frames;
                        o.warnings.append(&mut warnings);
                        o.done.push(name)
                    }
                    Err(e) => o.failed.push((name, e.to_string())),
                }
            });
        }
    });
    outcome.into_inner().expect("not poisoned")
}
