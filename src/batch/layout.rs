//! Where a campaign's files are: the default folder layout (what `tracker
//! synth` writes) or a campaign file (TOML) for any other, its runs, their
//! voltage logs and its compliance runs.

use crate::error::{Error, Result};
use crate::params::RunId;
use std::path::{Path, PathBuf};

/// One run of a campaign.
#[derive(Debug, Clone)]
pub struct Job {
    pub run: RunId,
    pub video: PathBuf,
    pub voltage: Option<PathBuf>,
}

/// The voltage log of a run video in the campaign layout:
/// `<video's folder>/../voltage/<stem>.csv` (else `<run>.csv`, the run's
/// name), when it is there.
pub fn voltage_log_beside(video: &Path, run: &RunId) -> Option<PathBuf> {
    let runs = video.parent().unwrap_or(Path::new("."));
    let campaign = match runs.parent() {
        Some(c) if !runs.as_os_str().is_empty() => c.to_path_buf(),
        _ => PathBuf::from(".."),
    };
    let stem = video.file_stem().map(|s| s.to_string_lossy().into_owned());
    stem.into_iter()
        .chain([run.name()])
        .map(|n| campaign.join("voltage").join(format!("{n}.csv")))
        .find(|p| p.is_file())
}

/// The runs of a campaign folder (`runs/<name>.mp4|avi`, optional
/// `voltage/<name>.csv`), and the problems that keep files out: names that
/// do not parse, and duplicates.
pub fn discover(dir: &Path) -> Result<(Vec<Job>, Vec<String>)> {
    let runs = dir.join("runs");
    let entries = std::fs::read_dir(&runs).map_err(|e| Error::io(&runs, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .map(|e| matches!(e.to_ascii_lowercase().as_str(), "mp4" | "avi"))
                .unwrap_or(false)
        })
        .collect();
    files.sort();
    let mut problems = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    for f in files {
        let Some(run) = RunId::from_file_name(&f) else {
            problems.push(format!(
                "{}: the name does not parse as a run (e.g. a15c18t135.mp4); skipped",
                f.display()
            ));
            continue;
        };
        jobs.push(Job {
            run,
            voltage: voltage_log_beside(&f, &run),
            video: f,
        });
    }
    let mut names: Vec<String> = jobs.iter().map(|j| j.run.name()).collect();
    names.sort();
    let dups: Vec<String> = names
        .windows(2)
        .filter(|w| w[0] == w[1])
        .map(|w| w[0].clone())
        .collect();
    for d in &dups {
        problems.push(format!(
            "run {d} appears more than once in {}; none of its files is used",
            runs.display()
        ));
    }
    jobs.retain(|j| !dups.contains(&j.run.name()));
    if jobs.is_empty() {
        return Err(Error::bad_file(
            &runs,
            "no run videos (runs/<name>.mp4 or .avi) to process",
        ));
    }
    Ok((jobs, problems))
}

/// Where a campaign's files are: the default layout of a folder (what
/// `tracker synth` writes), or a campaign file (TOML) for any other.
#[derive(Debug, Clone)]
pub struct Layout {
    pub jobs: Vec<Job>,
    /// Files left out, and why.
    pub problems: Vec<String>,
    pub rig: PathBuf,
    /// A ready camera file, when there is one.
    pub calibration: Option<PathBuf>,
    /// Stills of the rig to calibrate from, and an optional hand-held set.
    pub frames: PathBuf,
    pub handheld: PathBuf,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignFile {
    rig: Option<PathBuf>,
    calibration: Option<PathBuf>,
    frames: Option<PathBuf>,
    handheld: Option<PathBuf>,
    #[serde(rename = "run", default)]
    runs: Vec<RunEntry>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RunEntry {
    params: Option<String>,
    video: PathBuf,
    voltage: Option<PathBuf>,
}

/// The layout of a campaign folder, or of a campaign file (`*.toml`, paths
/// relative to the file).
pub fn layout(path: &Path) -> Result<Layout> {
    if path.is_file() {
        let text = crate::io::read_input_text(path)?;
        let f: CampaignFile = toml::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("not a campaign file: {e}")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let at = |p: &Path| base.join(p);
        let mut jobs = Vec::new();
        let mut problems = Vec::new();
        for (i, r) in f.runs.iter().enumerate() {
            let video = at(&r.video);
            let run = match &r.params {
                Some(p) => RunId::parse(p).map_err(|e| Error::bad_file(path, format!("run[{i}].params: {e}")))?,
                None => RunId::from_file_name(&video).ok_or_else(|| {
                    Error::bad_file(path, format!("run[{i}]: give params (e.g. params = \"a15c18t135\"); the video's name does not say them"))
                })?,
            };
            if jobs.iter().any(|j: &Job| j.run == run) {
                problems.push(format!(
                    "{}: run {} is listed more than once; only the first is used",
                    run.name(),
                    path.display()
                ));
                continue;
            }
            jobs.push(Job {
                run,
                video,
                voltage: r.voltage.as_ref().map(|v| at(v)),
            });
        }
        if jobs.is_empty() {
            return Err(Error::bad_file(
                path,
                "no [[run]] tables: nothing to process",
            ));
        }
        return Ok(Layout {
            jobs,
            problems,
            rig: at(f
                .rig
                .as_deref()
                .unwrap_or(Path::new("calibration/rig.toml"))),
            calibration: f.calibration.map(|c| at(&c)),
            frames: at(f
                .frames
                .as_deref()
                .unwrap_or(Path::new("calibration/frames"))),
            handheld: at(f
                .handheld
                .as_deref()
                .unwrap_or(Path::new("calibration/handheld"))),
        });
    }
    if !path.is_dir() {
        return Err(Error::bad_file(
            path,
            "no such campaign folder or campaign file",
        ));
    }
    let (jobs, problems) = discover(path)?;
    let ready = path.join("calibration/camera.yml");
    Ok(Layout {
        jobs,
        problems,
        rig: path.join("calibration/rig.toml"),
        calibration: ready.is_file().then_some(ready),
        frames: path.join("calibration/frames"),
        handheld: path.join("calibration/handheld"),
    })
}

/// The compliance runs of a campaign folder: each `compliance/<run>.mp4`
/// (or .avi) with its load-cell log `compliance/<run>_force.csv`.
pub fn compliance_jobs(campaign: &Path) -> Vec<(PathBuf, PathBuf)> {
    let dir = campaign.join("compliance");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut jobs: Vec<(PathBuf, PathBuf)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mp4" || e == "avi"))
        .map(|v| {
            let stem = v
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let log = dir.join(format!("{stem}_force.csv"));
            (v, log)
        })
        .collect();
    jobs.sort();
    jobs
}
