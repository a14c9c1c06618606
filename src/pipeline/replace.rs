//! Which results folder a run may replace: none, an empty one, or one made
//! from the same video (by content hash; a folder of frames by its path).
//! One made from another video only when asked (`--force`); a folder that
//! holds no run's results (its `record`: `track.json`, or a compliance
//! run's `compliance.json`) never.

use crate::error::{Error, Result};
use std::path::Path;

/// Checks that the run of `video` may be written into `dir`, a results
/// folder whose `record` names the video it was made from.
pub(super) fn check(dir: &Path, record: &str, video: &Path, replace_other: bool) -> Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::bad_file(
            dir,
            "is a file, not a run's results folder; it is never replaced (choose another --out)",
        ));
    }
    let empty = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .next()
        .is_none();
    if empty {
        return Ok(());
    }
    let Some(old) = made_from(&dir.join(record)) else {
        return Err(Error::bad_file(
            dir,
            format!("holds no run's results (no readable {record}); it is never replaced (choose another --out)"),
        ));
    };
    let ours = (
        crate::io::stored_path(video),
        crate::io::hash_file(video).ok(),
    );
    let same = match (&old.1, &ours.1) {
        (Some(a), Some(b)) => a == b,
        (None, None) => old.0 == ours.0,
        _ => false,
    };
    if same || replace_other {
        return Ok(());
    }
    Err(Error::bad_file(
        dir,
        format!(
            "holds the results of another video, {} (its content differs from {}); give --force to replace them, or choose another --out",
            old.0, ours.0
        ),
    ))
}

/// The video a run folder was made from: its path and content hash as its
/// record (`track.json`, `compliance.json`) states them.
fn made_from(record: &Path) -> Option<(String, Option<String>)> {
    let text = std::fs::read_to_string(record).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let video = v.get("video")?.as_str()?.to_string();
    let hash = v["provenance"]["inputs"]
        .as_array()?
        .iter()
        .find(|i| i["path"].as_str() == Some(video.as_str()))
        .and_then(|i| i["hash"].as_str().map(String::from));
    Some((video, hash))
}
