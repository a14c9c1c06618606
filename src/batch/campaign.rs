//! What a campaign is once its files are found, whichever shape it came
//! in: its runs (each a `pipeline::RunSpec`: name, design, trial,
//! metadata, video, log) and where its rig, camera and stills are
//! (`Layout`).

use crate::pipeline::RunSpec;
use std::path::PathBuf;

/// Where a campaign's files are.
#[derive(Debug, Clone)]
pub struct Layout {
    pub jobs: Vec<RunSpec>,
    /// Files left out, and why (a batch with any exits 2).
    pub problems: Vec<String>,
    /// Files skipped by rule (hidden ones), said once.
    pub notes: Vec<String>,
    pub rig: PathBuf,
    /// A ready camera file, when there is one.
    pub calibration: Option<PathBuf>,
    /// Stills of the rig to calibrate from, and an optional hand-held set.
    pub frames: PathBuf,
    pub handheld: PathBuf,
    /// The compliance runs of the campaign folder's `compliance/`.
    pub compliance: Vec<ComplianceJob>,
}

/// A compliance run of a campaign: its video and its load-cell log.
#[derive(Debug, Clone)]
pub struct ComplianceJob {
    pub video: PathBuf,
    pub log: PathBuf,
}

/// Two jobs of one name (or one design's trial twice) are reported and
/// neither is used.
pub(super) fn drop_duplicates(jobs: &mut Vec<RunSpec>, problems: &mut Vec<String>, place: &str) {
    let mut names: Vec<String> = jobs.iter().map(|j| j.name.clone()).collect();
    names.sort();
    let mut dups: Vec<String> = names
        .windows(2)
        .filter(|w| w[0] == w[1])
        .map(|w| w[0].clone())
        .collect();
    dups.dedup();
    for d in &dups {
        problems.push(format!(
            "run {d} appears more than once in {place}; none of its files is used"
        ));
    }
    jobs.retain(|j| !dups.contains(&j.name));
}
