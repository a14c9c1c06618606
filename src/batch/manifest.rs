//! Manifests: the content hashes of what a step's outputs were made from,
//! written last, so that a step whose manifest still matches its inputs is
//! up to date and one interrupted before it is redone.

use crate::cycles::VoltageLog;
use crate::error::Result;
use crate::io::Loaded;
use crate::pipeline::{RunOptions, RunSpec};
use std::path::Path;

/// Content hashes of inputs, by the path each was given as: what a step's
/// outputs were made from.
pub(super) fn content_manifest<T>(inputs: &[&Loaded<T>]) -> Result<serde_json::Value> {
    let mut m = serde_json::Map::new();
    for f in inputs {
        m.insert(
            f.path().to_string_lossy().into_owned(),
            serde_json::Value::String(f.checked_hash()?.to_string()),
        );
    }
    Ok(serde_json::Value::Object(m))
}

/// Whether the manifest at `path` is `m` (the outputs it vouches for are
/// up to date).
pub(super) fn manifest_matches(path: &Path, m: &serde_json::Value) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .as_ref()
        == Some(m)
}

/// A run's manifest (`<run>/manifest.json`, written last): the content
/// hashes of its inputs and the options it was analysed with. Fields in
/// the order the file has always had them (alphabetical).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunManifest {
    pub calibration: String,
    pub options: String,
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
    pub(super) fn of(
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
