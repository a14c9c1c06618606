//! Where a campaign's files are: a folder in the default layout (what
//! `tracker synth` writes: `calibration/`, `runs/`, `voltage/`), a plain
//! folder of videos with its rig file and stills, or a campaign file
//! (TOML) for any other, with each run's design, trial and free metadata
//! (docs/guide/batch.md).

use super::campaign::{drop_duplicates, ComplianceJob, Layout};
use crate::error::{Error, Result};
use crate::params::RunId;
use crate::pipeline::RunSpec;
use crate::places::{CampaignDir, LogKind, SetupFile};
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
    let campaign = CampaignDir::new(dir);
    let folder = if campaign.is_default_layout() {
        campaign.runs()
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
            voltage: CampaignDir::of_video(&f).log_of(
                LogKind::Voltage,
                &f,
                id.map(|i| i.name()).as_deref(),
            ),
            video: crate::io::Opened::file(&f),
        });
    }
    drop_duplicates(&mut jobs, &mut problems, &folder.display().to_string());
    if jobs.is_empty() {
        return Err(Error::campaign(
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

/// The layout of a campaign folder (a `campaign.toml` in it is read as
/// the campaign file), or of a campaign file (paths relative to the file),
/// with the folder's compliance runs.
pub fn layout(path: &Path) -> Result<Layout> {
    let mut lay = runs_layout(path)?;
    lay.compliance = compliance_jobs(path);
    Ok(lay)
}

fn runs_layout(path: &Path) -> Result<Layout> {
    if path.is_file() {
        return super::campaign_file::read(path);
    }
    if !path.is_dir() {
        return Err(Error::campaign(
            path,
            format!("no such campaign folder or campaign file; {EXPECTED}"),
        ));
    }
    let campaign = CampaignDir::new(path);
    let file = campaign.campaign_file();
    if file.is_file() {
        return super::campaign_file::read(&file);
    }
    let Found {
        jobs,
        problems,
        notes,
    } = discover(path)?;
    let default = campaign.is_default_layout();
    // The default layout keeps the rig's files in calibration/; a plain
    // folder beside its videos (calibration/ is looked in too).
    let first = |plain: PathBuf, in_default: PathBuf| {
        if !default && crate::io::present(&plain) {
            plain
        } else {
            in_default
        }
    };
    let setup = |f: SetupFile| first(campaign.plain_setup_file(f), campaign.setup_file(f));
    let ready = setup(SetupFile::Camera);
    Ok(Layout {
        jobs,
        problems,
        notes,
        rig: setup(SetupFile::Rig),
        calibration: crate::io::present(&ready).then_some(ready),
        frames: first(campaign.plain_frames(), campaign.frames()),
        handheld: first(campaign.plain_handheld(), campaign.handheld()),
        compliance: Vec::new(),
    })
}

/// The compliance runs of a campaign folder: each `compliance/<run>.mp4`
/// (or .avi) with its load-cell log `compliance/<run>_force.csv`.
fn compliance_jobs(campaign: &Path) -> Vec<ComplianceJob> {
    let Ok(videos) = videos_in(&CampaignDir::new(campaign).compliance()) else {
        return Vec::new();
    };
    videos
        .into_iter()
        .map(|video| ComplianceJob {
            log: CampaignDir::force_log_of(&video),
            video,
        })
        .collect()
}
