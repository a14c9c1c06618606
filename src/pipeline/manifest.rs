//! A run's manifest (`<run>/manifest.json`, written last into its folder):
//! what its outputs were made from, so that a batch skips a run whose
//! manifest still matches its inputs and redoes one cut short before it.

use super::{Fingerprint, RunOptions, RunSpec};
use crate::cycles::VoltageLog;
use crate::error::Result;
use crate::io::Loaded;
use std::path::Path;

/// A run's manifest (`<run>/manifest.json`, written last): the content
/// hashes of its inputs and the options it was analysed with. Fields in
/// the order the file has always had them (alphabetical).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunManifest {
    pub calibration: String,
    pub options: Fingerprint,
    pub rig: String,
    /// The run's design, trial and metadata as the campaign gives them
    /// (a change redoes the run: its summary carries them).
    pub run: String,
    pub video: String,
    /// The video's path as the batch was given it.
    pub video_path: String,
    pub voltage: Option<String>,
}

impl RunManifest {
    /// The manifest a run of `job` would have now.
    pub fn of(
        job: &RunSpec,
        log: Option<&Loaded<VoltageLog>>,
        setup: &crate::tracking::Setup,
        opts: &RunOptions,
    ) -> Result<RunManifest> {
        Ok(RunManifest {
            calibration: setup.cam.checked_hash()?.to_string(),
            options: opts.fingerprint(),
            rig: setup.rig.checked_hash()?.to_string(),
            run: format!(
                "{}|{}|{:?}",
                job.design.map(|d| d.name()).unwrap_or_default(),
                job.trial,
                job.meta
            ),
            video: job.video.checked_hash()?.to_string(),
            video_path: job.video.origin().stored(),
            voltage: log
                .map(|l| l.checked_hash().map(str::to_string))
                .transpose()?,
        })
    }

    /// A run folder's manifest, if it has a readable one.
    pub fn load(path: &Path) -> Option<RunManifest> {
        let text = std::fs::read_to_string(path).ok()?;
        serde_json::from_str(&text).ok()
    }
}
