//! Where a campaign's files are: a folder in the default layout (what
//! `tracker synth` writes: `calibration/`, `runs/`, `voltage/`), a plain
//! folder of videos with its rig file and stills, or a campaign file
//! (TOML) for any other, with each run's design, trial and free metadata
//! (docs/guide/batch.md).

use super::campaign::{drop_duplicates, Layout};
use crate::error::{Error, Result};
use crate::params::RunId;
use crate::pipeline::RunSpec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The video files a folder holds (.mp4, .avi, .mov, .mkv), sorted.
pub fn videos_in(dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(video_entries(dir)?.files)
}

/// A folder's entries named like videos: the regular files (sorted), the
/// hidden ones (skipped with a note), and those that are no file to read
/// (a dangling link, a FIFO, a device: each with why).
struct VideoEntries {
    files: Vec<PathBuf>,
    hidden: Vec<PathBuf>,
    odd: Vec<(PathBuf, &'static str)>,
}

fn video_entries(dir: &Path) -> Result<VideoEntries> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut named: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_video(p))
        .collect();
    named.sort();
    let mut v = VideoEntries {
        files: Vec::new(),
        hidden: Vec::new(),
        odd: Vec::new(),
    };
    for p in named {
        if crate::io::is_hidden(&p) {
            v.hidden.push(p);
        } else if let Some(why) = crate::io::not_a_file(&p) {
            v.odd.push((p, why.why()));
        } else {
            v.files.push(p);
        }
    }
    Ok(v)
}

fn is_video(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

const VIDEO_EXTENSIONS: [&str; 4] = ["mp4", "avi", "mov", "mkv"];

/// What a campaign may look like, for an error that finds none.
const EXPECTED: &str = "expected one of:\n  \
    a folder of videos with its rig file and stills: trial3.mp4, trial4.mp4, rig.toml, stills/*.png (voltage/<video's stem>.csv optional);\n  \
    the default layout: calibration/rig.toml, calibration/frames/, runs/<run>.mp4, voltage/<run>.csv;\n  \
    a campaign file (campaign.toml in the folder, or its path) listing [[run]] video = \"...\" params = \"a15c18t135\".\n\
    `tracker init DIR` writes the rig file and a campaign.toml of the videos found (docs/guide/batch.md)";

/// The runs a folder of videos holds, what keeps files out of them, and
/// what was skipped.
pub struct Found {
    pub jobs: Vec<RunSpec>,
    /// Files that are no run, and why (two files of one run, a dangling
    /// link, a FIFO): a batch with any exits 2.
    pub problems: Vec<String>,
    /// Files skipped by rule (hidden ones), said once.
    pub notes: Vec<String>,
}

/// The runs of a folder of videos (`runs/` in the default layout, else the
/// folder itself), their voltage logs, and the problems that keep files
/// out (two files of one run, a video that is no file to read). A video whose name names a design
/// (`a15c18t135.mp4`, `a15c18t135_2.mp4`) is that design's trial; any
/// other is a run of unknown design, named by its stem.
pub fn discover(dir: &Path) -> Result<Found> {
    let runs = dir.join("runs");
    let folder = if runs.is_dir() {
        runs
    } else {
        dir.to_path_buf()
    };
    let mut jobs = Vec::new();
    let mut problems = Vec::new();
    let mut notes = Vec::new();
    let entries = video_entries(&folder)?;
    for (p, why) in &entries.odd {
        problems.push(format!("{}: {why}; not a run", p.display()));
    }
    for h in &entries.hidden {
        notes.push(format!(
            "{}: a hidden file (a macOS `._` twin?); skipped",
            h.display()
        ));
    }
    for f in entries.files {
        let id = RunId::from_file_name(&f);
        let name = match id {
            Some(id) => id.name(),
            None => match crate::params::run_name(&f) {
                Ok(n) => n,
                Err(e) => {
                    problems.push(format!("{e}; skipped"));
                    continue;
                }
            },
        };
        jobs.push(RunSpec {
            name,
            design: id.map(|i| i.params),
            trial: id.map_or(1, |i| i.trial),
            meta: BTreeMap::new(),
            voltage: super::logs::voltage_log_beside(&f, id.as_ref()),
            video: crate::io::Opened::file(&f),
        });
    }
    drop_duplicates(&mut jobs, &mut problems, &folder.display().to_string());
    if jobs.is_empty() {
        return Err(Error::bad_file(
            &folder,
            format!("no run videos (.mp4, .avi, .mov, .mkv); {EXPECTED}"),
        ));
    }
    Ok(Found {
        jobs,
        problems,
        notes,
    })
}

/// The folder of a campaign given as a folder or as its campaign file.
pub fn campaign_folder(campaign: &Path) -> PathBuf {
    if campaign.is_file() {
        match campaign.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    } else {
        campaign.to_path_buf()
    }
}

/// The layout of a campaign folder (a `campaign.toml` in it is read as
/// the campaign file), or of a campaign file (paths relative to the file).
pub fn layout(path: &Path) -> Result<Layout> {
    if path.is_file() {
        return super::campaign_file::read(path);
    }
    if !path.is_dir() {
        return Err(Error::bad_file(
            path,
            format!("no such campaign folder or campaign file; {EXPECTED}"),
        ));
    }
    let file = path.join("campaign.toml");
    if file.is_file() {
        return super::campaign_file::read(&file);
    }
    let Found {
        jobs,
        problems,
        notes,
    } = discover(path)?;
    let default = path.join("runs").is_dir();
    // The default layout keeps the rig's files in calibration/; a plain
    // folder beside its videos (calibration/ is looked in too).
    let first = |plain: &str, default_path: &str| {
        let p = path.join(plain);
        if !default && crate::io::present(&p) {
            p
        } else {
            path.join(default_path)
        }
    };
    let ready = first("camera.yml", "calibration/camera.yml");
    Ok(Layout {
        jobs,
        problems,
        notes,
        rig: first("rig.toml", "calibration/rig.toml"),
        calibration: crate::io::present(&ready).then_some(ready),
        frames: first("stills", "calibration/frames"),
        handheld: first("handheld", "calibration/handheld"),
    })
}

/// The compliance runs of a campaign folder: each `compliance/<run>.mp4`
/// (or .avi) with its load-cell log `compliance/<run>_force.csv`.
pub fn compliance_jobs(campaign: &Path) -> Vec<(PathBuf, PathBuf)> {
    let dir = campaign.join("compliance");
    let Ok(videos) = videos_in(&dir) else {
        return Vec::new();
    };
    videos
        .into_iter()
        .map(|v| {
            let stem = v
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let log = dir.join(format!("{stem}_force.csv"));
            (v, log)
        })
        .collect()
}
