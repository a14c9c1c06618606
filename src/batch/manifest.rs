//! Manifests of a batch's own steps (its calibration, its merge): the
//! content hashes of what a step's outputs were made from, written last,
//! so that a step whose manifest still matches its inputs is up to date
//! and one interrupted before it is redone. (A run's own manifest is
//! `pipeline::RunManifest`.)

use crate::error::Result;
use crate::io::Loaded;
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
