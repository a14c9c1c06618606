//! A campaign's compliance runs, each into `<out>/compliance/<run>/`.

use super::ComplianceJob;
use crate::params::RunId;
use crate::tracking::Setup;
use std::path::Path;

/// What a batch's compliance runs are measured with.
pub struct ComplianceSetup<'a> {
    pub setup: Setup<'a>,
    pub tracking: &'a crate::tracking::Options,
    pub model: &'a crate::model::ModelParams,
    /// The results folder: each run goes into `<out>/compliance/<run>/`.
    pub out: &'a Path,
    /// Whether a run's results made from another video may be replaced.
    pub force: bool,
}

/// Processes the compliance runs `jobs` (video, load-cell log), the
/// design from each file name; `done` is told each result. Returns the
/// runs that failed, with why.
pub fn run_compliance(
    jobs: &[ComplianceJob],
    s: &ComplianceSetup,
    done: &dyn Fn(&crate::compliance::ComplianceRun),
) -> Vec<(String, String)> {
    let mut failed = Vec::new();
    if jobs.is_empty() {
        return failed;
    }
    let folder = crate::places::ResultsDir::new(s.out).compliance();
    let held = match crate::io::FolderLock::shared(&folder) {
        Ok(h) => h,
        Err(e) => {
            let why = e.to_string();
            return jobs
                .iter()
                .map(|j| (j.video.display().to_string(), why.clone()))
                .collect();
        }
    };
    for ComplianceJob { video, log } in jobs {
        let input = crate::pipeline::ComplianceInput {
            video: crate::io::Opened::file(video),
            log: log.clone(),
            columns: Default::default(),
            setup: s.setup,
            params: RunId::from_file_name(video).map(|id| id.params),
            clock: crate::compliance::ClockSource::Record,
            replace_other: s.force,
        };
        let run = match input.run() {
            Ok(r) => r,
            Err(e) => {
                failed.push((video.display().to_string(), e.to_string()));
                continue;
            }
        };
        let processed = held.run(&run).and_then(|lock| {
            crate::pipeline::process_compliance(
                &input,
                s.tracking,
                Some(s.model),
                &lock,
                &|_, _| {},
            )
        });
        match processed {
            Ok(r) => done(&r),
            Err(e) => failed.push((run, e.to_string())),
        }
    }
    failed
}
