//! Manifests: the content hashes of what a step's outputs were made from,
//! written last, so that a step whose manifest still matches its inputs is
//! up to date and one interrupted before it is redone.

use crate::error::Result;
use crate::io::hash_file;
use crate::pipeline::RunOptions;
use std::path::{Path, PathBuf};

/// Content hashes of files, by path: what a step's outputs were made from.
pub(super) fn content_manifest(files: &[PathBuf]) -> Result<serde_json::Value> {
    let mut m = serde_json::Map::new();
    for f in files {
        m.insert(
            f.to_string_lossy().into_owned(),
            serde_json::Value::String(hash_file(f)?),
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

/// The manifest of a run's inputs: content hashes and options.
pub(super) fn run_manifest(
    job: &super::Job,
    setup: &crate::tracking::Setup,
    opts: &RunOptions,
) -> Result<serde_json::Value> {
    Ok(serde_json::json!({
        "video_path": job.video.to_string_lossy(),
        "video": hash_file(&job.video)?,
        "voltage": job.voltage.as_ref().map(|v| hash_file(v)).transpose()?,
        "calibration": hash_file(setup.cam_path)?,
        "rig": hash_file(setup.rig_path)?,
        "options": opts.fingerprint(),
    }))
}
