//! Where a run's logs are: inside the campaign folder its video belongs
//! to (`voltage/`, `capacitance/`), never above it.

use crate::params::RunId;
use std::path::{Path, PathBuf};

/// The campaign folder a run video belongs to: the folder above `runs/`
/// in the default layout, else the video's own folder (a lab's folder of
/// videos). A run's logs are looked for inside it, never above it.
pub fn campaign_of(video: &Path) -> PathBuf {
    let folder = match video.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (folder.file_name(), folder.parent()) {
        (Some(n), Some(up)) if n == "runs" => {
            if up.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                up.to_path_buf()
            }
        }
        _ => folder.to_path_buf(),
    }
}

/// A log of a run video in its campaign folder:
/// `<campaign>/<folder>/<stem>.csv` (else `<run>.csv`, the run's name),
/// when it is there: `voltage` for the amplifier's, `capacitance` for the
/// rolls'. Any entry of that name counts, a link to nothing or a FIFO as
/// well: reading it then says what is wrong with it, rather than the run
/// going on as if the lab had left no log.
pub fn log_in(campaign: &Path, video: &Path, run: Option<&RunId>, folder: &str) -> Option<PathBuf> {
    let stem = video.file_stem().map(|s| s.to_string_lossy().into_owned());
    stem.into_iter()
        .chain(run.map(|r| r.name()))
        .map(|n| campaign.join(folder).join(format!("{n}.csv")))
        .find(|p| crate::io::present(p))
}

/// A log of a run video in the campaign folder it belongs to
/// (`campaign_of`, `log_in`).
pub fn log_beside(video: &Path, run: Option<&RunId>, folder: &str) -> Option<PathBuf> {
    log_in(&campaign_of(video), video, run, folder)
}

/// The voltage log beside a run video (`log_beside`).
pub fn voltage_log_beside(video: &Path, run: Option<&RunId>) -> Option<PathBuf> {
    log_beside(video, run, "voltage")
}
