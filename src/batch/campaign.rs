//! A campaign folder: its runs, the batch over them, and the merge of the
//! per-run outputs into the campaign's table, figures and report.

use super::{process_run, RunInput, RunOptions};
use crate::calibration::CameraFile;
use crate::error::{Error, Result};
use crate::params::RunParams;
use crate::rig::Rig;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One run of a campaign.
#[derive(Debug, Clone)]
pub struct Job {
    pub params: RunParams,
    pub video: PathBuf,
    pub voltage: Option<PathBuf>,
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
        let Some(params) = RunParams::from_file_name(&f) else {
            problems.push(format!(
                "{}: the name does not parse as a run (e.g. a15c18t135.mp4); skipped",
                f.display()
            ));
            continue;
        };
        let voltage = dir.join(format!("voltage/{}.csv", params.name()));
        jobs.push(Job {
            params,
            video: f,
            voltage: voltage.is_file().then_some(voltage),
        });
    }
    let mut names: Vec<String> = jobs.iter().map(|j| j.params.name()).collect();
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
    jobs.retain(|j| !dups.contains(&j.params.name()));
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
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let f: CampaignFile = toml::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("not a campaign file: {e}")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let at = |p: &Path| base.join(p);
        let mut jobs = Vec::new();
        let mut problems = Vec::new();
        for (i, r) in f.runs.iter().enumerate() {
            let video = at(&r.video);
            let params = match &r.params {
                Some(p) => RunParams::parse(p).map_err(|e| Error::bad_file(path, format!("run[{i}].params: {e}")))?,
                None => RunParams::from_file_name(&video).ok_or_else(|| {
                    Error::bad_file(path, format!("run[{i}]: give params (e.g. params = \"a15c18t135\"); the video's name does not say them"))
                })?,
            };
            if jobs.iter().any(|j: &Job| j.params == params) {
                problems.push(format!(
                    "{}: run {params} is listed more than once; only the first is used",
                    path.display()
                ));
                continue;
            }
            jobs.push(Job {
                params,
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

/// How to run a campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    pub out: PathBuf,
    pub jobs: usize,
    pub force: bool,
    /// Process every N-th run starting at I: (I, N).
    pub shard: Option<(usize, usize)>,
    pub run: RunOptions,
}

/// What a batch did.
#[derive(Debug, Default)]
pub struct CampaignOutcome {
    pub done: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<(String, String)>,
    pub frames: usize,
}

fn hash_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let h = crate::io::fnv1a(&bytes);
    Ok(format!("{h:016x}-{}", bytes.len()))
}

/// Content hashes of files, by path: what a step's outputs were made from.
pub fn content_manifest(files: &[PathBuf]) -> Result<serde_json::Value> {
    let mut m = serde_json::Map::new();
    for f in files {
        m.insert(
            f.to_string_lossy().into_owned(),
            serde_json::Value::String(hash_file(f)?),
        );
    }
    Ok(serde_json::Value::Object(m))
}

/// The manifest of a run's inputs: content hashes and options.
fn manifest(
    job: &Job,
    cam_path: &Path,
    rig_path: &Path,
    opts: &RunOptions,
) -> Result<serde_json::Value> {
    Ok(serde_json::json!({
        "video": hash_file(&job.video)?,
        "voltage": job.voltage.as_ref().map(|v| hash_file(v)).transpose()?,
        "calibration": hash_file(cam_path)?,
        "rig": hash_file(rig_path)?,
        "options": opts.fingerprint(),
    }))
}

/// Runs every job (of this shard) up to `opts.jobs` at a time; a run whose
/// manifest matches its inputs is skipped unless `force`. `progress` is told
/// (run, frame, frames) as runs go, and (run, n, n) when one ends.
#[allow(clippy::too_many_arguments)]
pub fn run_campaign(
    jobs: &[Job],
    cam: &CameraFile,
    cam_path: &Path,
    rig: &Rig,
    rig_path: &Path,
    opts: &CampaignOptions,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> CampaignOutcome {
    let mine: Vec<&Job> = jobs
        .iter()
        .enumerate()
        .filter(|(i, _)| opts.shard.map(|(k, n)| i % n == k).unwrap_or(true))
        .map(|(_, j)| j)
        .collect();
    let next = AtomicUsize::new(0);
    let outcome = Mutex::new(CampaignOutcome::default());
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = mine.get(i) else { break };
                let name = job.params.name();
                let dir = opts.out.join(&name);
                let mpath = dir.join("manifest.json");
                let result = (|| -> Result<Option<usize>> {
                    let m = manifest(job, cam_path, rig_path, &opts.run)?;
                    if !opts.force && dir.join("summary.json").is_file() {
                        if let Ok(text) = std::fs::read_to_string(&mpath) {
                            if serde_json::from_str::<serde_json::Value>(&text)
                                .ok()
                                .as_ref()
                                == Some(&m)
                            {
                                return Ok(None);
                            }
                        }
                    }
                    // An old manifest never vouches for new, half-written outputs.
                    let _ = std::fs::remove_file(&mpath);
                    let input = RunInput {
                        params: job.params,
                        video: job.video.clone(),
                        voltage: job.voltage.clone(),
                        cam,
                        cam_path,
                        rig,
                        rig_path,
                    };
                    let (track, summary) =
                        process_run(&input, &opts.run, &dir, &|f, n| progress(&name, f, n))?;
                    summary?;
                    crate::io::write_json(&mpath, &m)?;
                    Ok(Some(track.frames))
                })();
                progress(&name, 1, 1);
                let mut o = outcome.lock().expect("not poisoned");
                match result {
                    Ok(None) => o.skipped.push(name),
                    Ok(Some(frames)) => {
                        o.frames += frames;
                        o.done.push(name)
                    }
                    Err(e) => o.failed.push((name, e.to_string())),
                }
            });
        }
    });
    outcome.into_inner().expect("not poisoned")
}

/// One row of the campaign table, read from a run's `summary.json`.
#[derive(Debug, Clone)]
pub struct CampaignRow {
    pub run: String,
    pub a_mm: f64,
    pub c_mm: f64,
    pub t_mm: f64,
    pub class: String,
    pub margin: f64,
    pub reason: String,
    pub peak_left: f64,
    pub peak_right: f64,
    pub plateau_left: f64,
    pub plateau_right: f64,
    pub held_left: f64,
    pub held_right: f64,
    pub cycles: f64,
    pub frames_flagged: f64,
    pub model_plateau: f64,
    pub model_held: f64,
    pub model_class: String,
    pub plateau_diff: f64,
    pub held_diff: f64,
}

impl CampaignRow {
    /// The run's settled angle: the mean of both sides' plateau
    /// magnitudes (what the quasi-static model predicts).
    pub fn plateau(&self) -> f64 {
        0.5 * (self.plateau_left.abs() + self.plateau_right.abs())
    }
}

fn read_row(path: &Path) -> Result<CampaignRow> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::bad_file(path, format!("not a run summary: {e}")))?;
    let f = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    let m = |k: &str| {
        v.get("model")
            .and_then(|m| m.get(k))
            .and_then(|x| x.as_f64())
            .unwrap_or(f64::NAN)
    };
    let s = |x: Option<&serde_json::Value>| x.and_then(|x| x.as_str()).unwrap_or("").to_string();
    Ok(CampaignRow {
        run: s(v.get("run")),
        a_mm: f("a_mm"),
        c_mm: f("c_mm"),
        t_mm: f("t_mm"),
        class: s(v.get("class")),
        margin: f("margin"),
        reason: s(v.get("reason")),
        peak_left: f("peak_left_deg"),
        peak_right: f("peak_right_deg"),
        plateau_left: f("plateau_left_deg"),
        plateau_right: f("plateau_right_deg"),
        held_left: f("held_left_deg"),
        held_right: f("held_right_deg"),
        cycles: f("cycles"),
        frames_flagged: f("frames_flagged"),
        model_plateau: m("predicted_plateau_deg"),
        model_held: m("predicted_held_deg"),
        model_class: s(v.get("model").and_then(|m| m.get("predicted_class"))),
        plateau_diff: m("plateau_diff_deg"),
        held_diff: m("held_diff_deg"),
    })
}

/// Builds the campaign table (`campaign.parquet/.csv`), the figures and
/// `report.html` from the per-run outputs in `out`. `failed` lists runs to
/// report as failed.
pub fn merge(
    out: &Path,
    failed: &[(String, String)],
    model: Option<&crate::model::ModelParams>,
) -> Result<Vec<CampaignRow>> {
    let entries = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?;
    // Finished runs: folders named like a run, with a manifest (written last).
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let named = p
                .file_name()
                .and_then(|n| n.to_str())
                .map(|n| RunParams::parse(n).is_ok());
            p.join("manifest.json").is_file() && named.unwrap_or(false)
        })
        .collect();
    dirs.sort();
    let rows = dirs
        .iter()
        .map(|d| read_row(&d.join("summary.json")))
        .collect::<Result<Vec<_>>>()?;
    if rows.is_empty() {
        return Err(Error::bad_file(
            out,
            "no finished runs (run folders with a manifest.json) to merge",
        ));
    }
    use polars::prelude::*;
    let col = |f: &dyn Fn(&CampaignRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let txt = |f: &dyn Fn(&CampaignRow) -> String| rows.iter().map(f).collect::<Vec<String>>();
    let mut df = df!(
        "run" => txt(&|r| r.run.clone()),
        "a_mm" => col(&|r| r.a_mm),
        "c_mm" => col(&|r| r.c_mm),
        "t_mm" => col(&|r| r.t_mm),
        "class" => txt(&|r| r.class.clone()),
        "margin" => col(&|r| r.margin),
        "peak_left_deg" => col(&|r| r.peak_left),
        "peak_right_deg" => col(&|r| r.peak_right),
        "plateau_left_deg" => col(&|r| r.plateau_left),
        "plateau_right_deg" => col(&|r| r.plateau_right),
        "held_left_deg" => col(&|r| r.held_left),
        "held_right_deg" => col(&|r| r.held_right),
        "cycles" => col(&|r| r.cycles),
        "frames_flagged" => col(&|r| r.frames_flagged),
        "model_plateau_deg" => col(&|r| r.model_plateau),
        "model_held_deg" => col(&|r| r.model_held),
        "model_class" => txt(&|r| r.model_class.clone()),
        "plateau_diff_deg" => col(&|r| r.plateau_diff),
        "held_diff_deg" => col(&|r| r.held_diff),
        "reason" => txt(&|r| r.reason.clone()),
    )
    .expect("columns of equal length");
    crate::io::write_table(&mut df, out, "campaign")?;
    crate::report::campaign_figures(out, &rows, model)?;
    crate::report::campaign_html(out, &rows, failed)?;
    Ok(rows)
}
