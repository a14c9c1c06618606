//! A campaign folder: its runs, the batch over them, and the merge of the
//! per-run outputs into the campaign's table, figures and report.

use crate::calibration::CameraFile;
use crate::error::{Error, Result};
use crate::params::RunId;
use crate::pipeline::{process_run, RunInput, RunOptions};
use crate::rig::Rig;
use crate::summary::RunSummary;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One run of a campaign.
#[derive(Debug, Clone)]
pub struct Job {
    pub run: RunId,
    pub video: PathBuf,
    pub voltage: Option<PathBuf>,
}

/// The voltage log of a run video in the campaign layout:
/// `<video's folder>/../voltage/<run>.csv`, when it is there.
pub fn voltage_log_beside(video: &Path, run: &RunId) -> Option<PathBuf> {
    let runs = video.parent().unwrap_or(Path::new("."));
    let campaign = match runs.parent() {
        Some(c) if !runs.as_os_str().is_empty() => c.to_path_buf(),
        _ => PathBuf::from(".."),
    };
    let p = campaign.join("voltage").join(format!("{}.csv", run.name()));
    p.is_file().then_some(p)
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
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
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

/// One machine's share of a campaign: every `count`-th run from `index`
/// (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 0 <= I < N.
    pub fn parse(s: &str) -> Result<Shard> {
        let parsed = s
            .split_once('/')
            .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        match parsed {
            Some((index, count)) if count > 0 && index < count => Ok(Shard { index, count }),
            _ => Err(Error::BadValue(format!(
                "--shard {s}: expected I/N with 0 <= I < N, e.g. 0/4"
            ))),
        }
    }
}

/// The jobs a shard (or, without one, the whole batch) processes.
pub fn shard_jobs(jobs: &[Job], shard: Option<Shard>) -> Vec<&Job> {
    jobs.iter()
        .enumerate()
        .filter(|(i, _)| shard.map(|s| i % s.count == s.index).unwrap_or(true))
        .map(|(_, j)| j)
        .collect()
}

/// How to run a campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    pub out: PathBuf,
    pub jobs: usize,
    pub force: bool,
    pub shard: Option<Shard>,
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

use crate::io::hash_file;

/// Content hashes of files, by path: what a step's outputs were made from.
fn content_manifest(files: &[PathBuf]) -> Result<serde_json::Value> {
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
fn manifest_matches(path: &Path, m: &serde_json::Value) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .as_ref()
        == Some(m)
}

/// The campaign's camera file: `given`, the layout's ready camera file,
/// or calibrated now from the layout's stills (with the lens from its
/// hand-held set when there is one) into `<out>/calibration/camera.yml`
/// with its residuals figure; calibrated again only when the frames or the
/// rig change. Returns the file and whether it was calibrated now.
pub fn campaign_calibration(
    lay: &Layout,
    given: Option<&Path>,
    out: &Path,
    rig: &Rig,
    rig_path: &Path,
) -> Result<(PathBuf, bool)> {
    use crate::calibration::{Options, Refine};
    use crate::pipeline::{self, CalibrationJob};
    if let Some(c) = given.map(Path::to_path_buf).or(lay.calibration.clone()) {
        return Ok((c, false));
    }
    let frames = &lay.frames;
    if !frames.is_dir() {
        return Err(Error::bad_file(
            frames,
            "no calibration: give --calib, or provide calibration/camera.yml or calibration frames here",
        ));
    }
    let cam_path = out.join("calibration/camera.yml");
    let hand = &lay.handheld;
    let mut inputs = crate::source::image_files(frames)?;
    if hand.is_dir() {
        inputs.extend(crate::source::image_files(hand).unwrap_or_default());
    }
    inputs.push(rig_path.to_path_buf());
    let m = content_manifest(&inputs)?;
    let mpath = out.join("calibration/manifest.json");
    if cam_path.is_file() && manifest_matches(&mpath, &m) {
        return Ok((cam_path, false));
    }
    let _ = std::fs::remove_file(&mpath);
    let fixed = if hand.is_dir() && hand.join("rig.toml").is_file() {
        let hrig_path = hand.join("rig.toml");
        let hrig = Rig::load(&hrig_path)?;
        let lens = pipeline::calibrate(
            hand,
            &hrig,
            &hrig_path,
            &CalibrationJob::default(),
            &out.join("calibration/lens.yml"),
            &|_, _| {},
        )?;
        Some((lens.cam.intrinsics, out.join("calibration/lens.yml")))
    } else {
        None
    };
    let job = CalibrationJob {
        options: Options {
            fixed: fixed.as_ref().map(|f| f.0),
            ..Default::default()
        },
        refine: Refine::default(),
        every: 1,
        fixed_from: fixed.map(|f| f.1),
    };
    pipeline::calibrate(frames, rig, rig_path, &job, &cam_path, &|_, _| {})?;
    crate::io::write_json(&mpath, &m)?;
    Ok((cam_path, true))
}

/// The manifest of a run's inputs: content hashes and options.
fn manifest(
    job: &Job,
    cam_path: &Path,
    rig_path: &Path,
    opts: &RunOptions,
) -> Result<serde_json::Value> {
    Ok(serde_json::json!({
        "video_path": job.video.to_string_lossy(),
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
    let mine = shard_jobs(jobs, opts.shard);
    let next = AtomicUsize::new(0);
    let outcome = Mutex::new(CampaignOutcome::default());
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = mine.get(i) else { break };
                let name = job.run.name();
                let dir = opts.out.join(&name);
                let mpath = dir.join("manifest.json");
                let result = (|| -> Result<Option<usize>> {
                    let m = manifest(job, cam_path, rig_path, &opts.run)?;
                    if !opts.force
                        && dir.join("summary.json").is_file()
                        && manifest_matches(&mpath, &m)
                    {
                        return Ok(None);
                    }
                    // An old manifest never vouches for new, half-written outputs.
                    let _ = std::fs::remove_file(&mpath);
                    let input = RunInput {
                        run: job.run,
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

/// A results folder held by one batch or merge at a time: `.tracker.lock`
/// (holding the process id) while it lives, removed when dropped. A lock
/// left by a process that no longer runs is taken over.
pub struct OutLock {
    path: PathBuf,
}

impl OutLock {
    pub fn acquire(out: &Path) -> Result<OutLock> {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let path = out.join(".tracker.lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    let _ = write!(f, "{}", std::process::id());
                    return Ok(OutLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
                    if alive {
                        return Err(Error::bad_file(
                            out,
                            format!(
                                "another batch or merge (process {pid}) is writing into this folder; wait for it, or use another --out"
                            ),
                        ));
                    }
                    // Left by a process that died: take it over.
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => return Err(Error::io(&path, e)),
            }
        }
        Err(Error::bad_file(
            &path,
            "cannot take the results folder's lock",
        ))
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether `out`'s campaign table lists exactly the runs named (false when
/// there is no table): a batch with nothing to analyse still merges when a
/// run was added or removed.
pub fn table_lists(out: &Path, runs: &[String]) -> bool {
    let path = out.join("campaign.csv");
    let Ok(df) = crate::io::read_csv(&path) else {
        return false;
    };
    let Ok(col) = df.column("run") else {
        return false;
    };
    let Ok(names) = col.str() else {
        return false;
    };
    let mut have: Vec<String> = names.iter().flatten().map(String::from).collect();
    let mut want = runs.to_vec();
    have.sort();
    want.sort();
    have == want
}

/// What a merge put in the campaign table, and the run folders it left
/// out as stale (their run is no longer in the campaign).
pub struct Merged {
    pub rows: Vec<RunSummary>,
    pub stale: Vec<String>,
}

/// The compliance results under `<out>/compliance/`, by run name.
fn compliance_results(out: &Path) -> Result<Vec<crate::compliance::ComplianceRun>> {
    let dir = out.join("compliance");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(Vec::new());
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path().join("compliance.json")))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| crate::compliance::ComplianceRun::load(p))
        .collect()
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

/// What a batch's compliance runs are measured with.
pub struct ComplianceSetup<'a> {
    pub cam: &'a CameraFile,
    pub cam_path: &'a Path,
    pub rig: &'a Rig,
    pub rig_path: &'a Path,
    pub tracking: &'a crate::tracking::Options,
    pub model: &'a crate::model::ModelParams,
    /// The results folder: each run goes into `<out>/compliance/<run>/`.
    pub out: &'a Path,
}

/// Processes the compliance runs `jobs` (video, load-cell log), the
/// design from each file name; `done` is told each result. Returns the
/// runs that failed, with why.
pub fn run_compliance(
    jobs: &[(PathBuf, PathBuf)],
    s: &ComplianceSetup,
    done: &dyn Fn(&crate::compliance::ComplianceRun),
) -> Vec<(String, String)> {
    let mut failed = Vec::new();
    for (video, log) in jobs {
        let input = crate::pipeline::ComplianceInput {
            video: video.clone(),
            log: log.clone(),
            columns: ["t_s".into(), "force_N".into()],
            rig: s.rig,
            rig_path: s.rig_path,
            cam: s.cam,
            cam_path: s.cam_path,
            params: RunId::from_file_name(video).map(|id| id.params),
        };
        let run = input.run();
        let dir = s.out.join("compliance").join(&run);
        match crate::pipeline::process_compliance(
            &input,
            s.tracking,
            Some(s.model),
            &dir,
            &|_, _| {},
        ) {
            Ok(r) => done(&r),
            Err(e) => failed.push((run, e.to_string())),
        }
    }
    failed
}

/// Builds the campaign table (`campaign.parquet/.csv`), the figures and
/// `report.html` from the per-run outputs in `out`. `failed` lists runs to
/// report as failed. `present` names the campaign's runs (a batch knows
/// them): other run folders are stale. Without it (`tracker merge`), a run
/// whose video named in its manifest is gone is stale. Stale runs are left
/// out of the table and named in the report.
pub fn merge(
    out: &Path,
    failed: &[(String, String)],
    model: Option<&crate::model::ModelParams>,
    present: Option<&[String]>,
) -> Result<Merged> {
    let entries = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?;
    // Finished runs: folders named like a run, with a manifest (written last).
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let named = p
                .file_name()
                .and_then(|n| n.to_str())
                .map(|n| RunId::parse(n).is_ok());
            p.join("manifest.json").is_file() && named.unwrap_or(false)
        })
        .collect();
    dirs.sort();
    let mut stale = Vec::new();
    dirs.retain(|d| {
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let keep = match present {
            Some(p) => p.contains(&name),
            None => std::fs::read_to_string(d.join("manifest.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|m| {
                    m.get("video_path")
                        .and_then(|v| v.as_str())
                        .map(String::from)
                })
                .map(|v| Path::new(&v).is_file())
                .unwrap_or(true),
        };
        if !keep {
            stale.push(name);
        }
        keep
    });
    let rows = dirs
        .iter()
        .map(|d| RunSummary::load(&d.join("summary.json")))
        .collect::<Result<Vec<_>>>()?;
    if rows.is_empty() {
        return Err(Error::bad_file(
            out,
            "no finished runs (run folders with a manifest.json) to merge",
        ));
    }
    let mut df = crate::summary::campaign_table(&rows);
    crate::io::write_table(&mut df, out, "campaign")?;
    let mut designs = crate::summary::designs_table(&rows);
    crate::io::write_table(&mut designs, out, "campaign_designs")?;
    // Where the table came from: each run's summary, and the calibration
    // the runs were measured with.
    let summaries: Vec<PathBuf> = dirs.iter().map(|d| d.join("summary.json")).collect();
    let paths: Vec<&Path> = summaries.iter().map(PathBuf::as_path).collect();
    let calibration = rows.iter().find_map(|r| r.provenance.calibration.clone());
    let provenance = crate::io::Provenance::new(&paths, calibration);
    crate::io::write_json(
        &out.join("campaign.json"),
        &serde_json::json!({
            "provenance": provenance,
            "runs": rows.iter().map(|r| r.run.clone()).collect::<Vec<_>>(),
            "stale": stale,
            "failed": failed,
        }),
    )?;
    let distinct = |f: fn(&RunSummary) -> f64| crate::summary::distinct(&rows, f);
    let cs = distinct(|r| r.c_mm);
    let curves = match (model, cs.first(), cs.last()) {
        (Some(m), Some(&c0), Some(&c1)) => crate::model::plateau_curves(
            m,
            &distinct(|r| r.a_mm),
            &distinct(|r| r.t_mm),
            (c0, c1),
            24,
        ),
        _ => Vec::new(),
    };
    crate::report::campaign_figures(out, &rows, &curves)?;
    let compliance = compliance_results(out)?;
    crate::report::campaign_html(out, &rows, failed, &stale, &compliance, &provenance)?;
    Ok(Merged { rows, stale })
}
