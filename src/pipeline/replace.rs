//! Which results folder a run may replace: none, an empty one, or one made
//! from the same video (by content hash; a folder of frames by its path).
//! One made from another video only when asked (`--force`); a folder that
//! holds no run's results (its `record`: `track.json`, or a compliance
//! run's `compliance.json`) never, nor one made read-only (a user's way
//! of keeping it). Checked under the run's lock (`io::FolderLock::run`),
//! so that no other writer replaces the folder between the check and the
//! commit.

use crate::error::{Error, Result};
use std::path::Path;

/// What names the input a results folder was made from: its record file
/// and the key there that holds the input's path (its hash is the
/// provenance's).
pub(super) struct Record {
    pub file: &'static str,
    pub key: &'static str,
}

/// Checks that the results of `input` (a video; a capacitance log for a
/// prediction, as provenance records it) may be written into the run's
/// folder, whose `record` names the input it was made from.
pub(super) fn check(
    run: &crate::io::RunLock,
    record: Record,
    input: crate::io::Input,
    replace_other: bool,
) -> Result<()> {
    let dir = run.dir();
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::campaign(
            dir,
            "is a file, not a run's results folder; it is never replaced (choose another --out)",
        ));
    }
    let readonly = std::fs::metadata(dir)
        .map_err(|e| Error::io(dir, e))?
        .permissions()
        .readonly();
    if readonly {
        return Err(Error::campaign(
            dir,
            "is read-only, so it is kept: make it writable (chmod u+w) to replace it, or choose another --out",
        ));
    }
    let empty = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .next()
        .is_none();
    if empty {
        return Ok(());
    }
    let Some(old) = made_from(&dir.join(record.file), record.key) else {
        return Err(Error::campaign(
            dir,
            format!(
                "holds no run's results (no readable {}); it is never replaced (choose another --out)",
                record.file
            ),
        ));
    };
    let ours = (input.path, input.hash);
    let same = match (&old.1, &ours.1) {
        (Some(a), Some(b)) => a == b,
        (None, None) => old.0 == ours.0,
        _ => false,
    };
    if same || replace_other {
        return Ok(());
    }
    Err(Error::campaign(
        dir,
        format!(
            "holds the results of another {}, {} (its content differs from {}); give --force to replace them, or choose another --out",
            record.key, old.0, ours.0
        ),
    ))
}

/// The input a run folder was made from: its path (under `key`) and
/// content hash as its record (`track.json`, `compliance.json`,
/// `prediction.json`) states them.
fn made_from(record: &Path, key: &str) -> Option<(String, Option<String>)> {
    let text = std::fs::read_to_string(record).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let video = v.get(key)?.as_str()?.to_string();
    let hash = v["provenance"]["inputs"]
        .as_array()?
        .iter()
        .find(|i| i["path"].as_str() == Some(video.as_str()))
        .and_then(|i| i["hash"].as_str().map(String::from));
    Some((video, hash))
}
