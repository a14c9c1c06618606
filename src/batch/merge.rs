//! The merge: the per-run outputs of a results folder made into the
//! campaign's table, figures and report.

use crate::error::{Error, Result};
use crate::pipeline::RunManifest;
use crate::summary::RunSummary;
use std::path::{Path, PathBuf};

/// `tracker merge`: the results folder `out` (of a batch, or of its
/// shards) merged under its lock; its runs are those with a manifest,
/// less those whose video is gone. A folder with no finished run is no
/// results folder: it is refused before any lock file is made in it.
pub fn merge_folder(out: &Path, model: &crate::model::ModelParams) -> Result<Merged> {
    if !out.is_dir() {
        return Err(Error::campaign(out, "no such results folder"));
    }
    if finished_runs(out, None)?.dirs.is_empty() {
        return Err(no_runs(out));
    }
    let lock = crate::io::FolderLock::whole(out)?;
    merge(&lock, &[], Some(model), None)
}

fn no_runs(out: &Path) -> Error {
    Error::campaign(
        out,
        "no finished runs (run folders with a manifest.json) to merge",
    )
}

/// What a merge put in the campaign table, the run folders it left out as
/// stale (their run is no longer in the campaign), and those left out as
/// copies of another (the same video's results twice: copy, kept).
pub struct Merged {
    pub rows: Vec<RunSummary>,
    pub stale: Vec<String>,
    pub duplicates: Vec<(String, String)>,
}

/// The compliance results' files under `<out>/compliance/`, by run name.
fn compliance_files(out: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(crate::places::ResultsDir::new(out).compliance()) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path().join("compliance.json")))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// The compliance results under `<out>/compliance/`, by run name.
fn compliance_results(out: &Path) -> Result<Vec<crate::compliance::ComplianceRun>> {
    compliance_files(out)
        .iter()
        .map(|p| crate::compliance::ComplianceRun::load(p))
        .collect()
}

/// A results folder's finished runs.
pub(super) struct Finished {
    /// The run folders to merge, sorted.
    pub dirs: Vec<PathBuf>,
    /// The names of the stale ones.
    pub stale: Vec<String>,
    /// Folders holding the results of a video another folder already
    /// holds (a copied run folder): (copy, kept).
    pub duplicates: Vec<(String, String)>,
}

/// The folder's name.
fn name_of(d: &Path) -> String {
    d.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The finished run folders of `out` (named like a run, with the manifest
/// written last), sorted, and the names of those that are stale: not in
/// `present` when given, else whose video named in the manifest is gone.
/// Runs are told apart by their video's content (the manifest's hash) and
/// what the campaign says the run is (design, trial, metadata): of folders
/// that hold the same, the one named as its summary names the run (else
/// the first by name) is kept, the others named as duplicates.
pub(super) fn finished_runs(out: &Path, present: Option<&[String]>) -> Result<Finished> {
    let entries = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?;
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let hidden = p
                .file_name()
                .and_then(|n| n.to_str())
                .is_none_or(|n| n.starts_with('.'));
            let run = crate::places::RunDir::new(p);
            !hidden && run.manifest().is_file() && run.summary().is_file()
        })
        .collect();
    dirs.sort();
    let mut stale = Vec::new();
    dirs.retain(|d| {
        let name = name_of(d);
        let keep = match present {
            Some(p) => p.contains(&name),
            None => RunManifest::load(&crate::places::RunDir::new(d).manifest())
                .map(|m| Path::new(&m.video_path).is_file())
                .unwrap_or(true),
        };
        if !keep {
            stale.push(name);
        }
        keep
    });
    let duplicates = drop_duplicates(&mut dirs);
    Ok(Finished {
        dirs,
        stale,
        duplicates,
    })
}

/// Removes from `dirs` every folder whose run (its video by content, its
/// design, trial and metadata) another folder holds too, keeping the one
/// whose name is its summary's run; returns (copy, kept).
fn drop_duplicates(dirs: &mut Vec<PathBuf>) -> Vec<(String, String)> {
    // One video analysed as one run (design, trial, metadata): a copied
    // folder has both the same.
    let video = |d: &Path| {
        RunManifest::load(&crate::places::RunDir::new(d).manifest()).map(|m| (m.video, m.run))
    };
    let own_name = |d: &Path| {
        RunSummary::load(&crate::places::RunDir::new(d).summary())
            .is_ok_and(|s| s.run == name_of(d))
    };
    let mut by_video: std::collections::BTreeMap<(String, String), Vec<PathBuf>> =
        Default::default();
    for d in dirs.iter() {
        if let Some(v) = video(d) {
            by_video.entry(v).or_default().push(d.clone());
        }
    }
    let mut duplicates = Vec::new();
    for group in by_video.values().filter(|g| g.len() > 1) {
        let kept = group
            .iter()
            .find(|d| own_name(d))
            .unwrap_or(&group[0])
            .clone();
        for d in group.iter().filter(|d| **d != kept) {
            duplicates.push((name_of(d), name_of(&kept)));
        }
    }
    duplicates.sort();
    dirs.retain(|d| !duplicates.iter().any(|(copy, _)| *copy == name_of(d)));
    duplicates
}

/// What a merge is made from: the finished run folders, the stale ones,
/// the compliance results, and the manifest of it all (the content hash
/// of every summary and compliance result, the failed and stale runs, the
/// model, the tool), which the merge writes last as `manifest.json`.
struct MergeInputs {
    runs: Finished,
    manifest: serde_json::Value,
}

impl MergeInputs {
    fn gather(
        out: &Path,
        failed: &[(String, String)],
        model: Option<&crate::model::ModelParams>,
        present: Option<&[String]>,
    ) -> Result<MergeInputs> {
        let runs = finished_runs(out, present)?;
        let hash = |p: &Path| -> Result<(String, serde_json::Value)> {
            let name = p
                .parent()
                .and_then(|d| d.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let bytes = std::fs::read(p).map_err(|e| Error::io(p, e))?;
            Ok((name, crate::io::hash_of(&bytes).into()))
        };
        let hashes = runs
            .dirs
            .iter()
            .map(|d| hash(&crate::places::RunDir::new(d).summary()))
            .collect::<Result<serde_json::Map<_, _>>>()?;
        let compliance = compliance_files(out)
            .iter()
            .map(|p| hash(p))
            .collect::<Result<serde_json::Map<_, _>>>()?;
        let manifest = serde_json::json!({
            "runs": hashes,
            "compliance": compliance,
            "failed": failed,
            "stale": runs.stale,
            "duplicates": runs.duplicates,
            "model": model,
            "tool": env!("CARGO_PKG_VERSION"),
        });
        Ok(MergeInputs { runs, manifest })
    }
}

/// Whether `out`'s merge is up to date: its manifest is the one a merge
/// now would write (false when there is none, as after a killed merge).
pub fn merged_up_to_date(
    out: &Path,
    failed: &[(String, String)],
    model: Option<&crate::model::ModelParams>,
    present: Option<&[String]>,
) -> bool {
    MergeInputs::gather(out, failed, model, present).is_ok_and(|m| {
        super::manifest::manifest_matches(
            &crate::places::ResultsDir::new(out).manifest(),
            &m.manifest,
        )
    })
}

/// Builds the campaign table (`campaign.parquet/.csv`), the figures and
/// `report.html` from the per-run outputs in `out`, and its manifest
/// (`manifest.json`) last: removed first, so that a merge cut short is
/// redone by the next batch, and the same inputs give the same outputs. `failed` lists runs to
/// report as failed. The folder is held whole by `out`. `present` names the campaign's runs (a batch knows
/// them): other run folders are stale. Without it (`tracker merge`), a run
/// whose video named in its manifest is gone is stale. Stale runs are left
/// out of the table and named in the report.
pub fn merge(
    held: &crate::io::FolderLock,
    failed: &[(String, String)],
    model: Option<&crate::model::ModelParams>,
    present: Option<&[String]>,
) -> Result<Merged> {
    let out = held.dir();
    let MergeInputs { runs, manifest } = MergeInputs::gather(out, failed, model, present)?;
    let Finished {
        dirs,
        stale,
        duplicates,
    } = runs;
    let loaded = dirs
        .iter()
        .map(|d| RunSummary::load(&crate::places::RunDir::new(d).summary()))
        .collect::<Result<Vec<_>>>()?;
    // Where the table came from: each run's summary, and the calibration
    // the runs were measured with.
    let inputs: Vec<crate::io::Input> = loaded.iter().map(|s| s.input()).collect();
    let rows: Vec<RunSummary> = loaded.into_iter().map(|s| s.into_inner()).collect();
    if rows.is_empty() {
        return Err(no_runs(out));
    }
    let staged = crate::io::StagedFiles::new(held, "merge")?;
    let dir = staged.path();
    let mut df = crate::summary::campaign_table(&rows);
    crate::io::write_table(&mut df, dir, "campaign")?;
    crate::io::write_table(
        &mut crate::summary::designs_table(&rows),
        dir,
        "campaign_designs",
    )?;
    let calibration = rows.iter().find_map(|r| r.provenance.calibration.clone());
    let provenance = crate::io::Provenance::new(inputs, calibration);
    crate::io::write_json(
        &dir.join("campaign.json"),
        &serde_json::json!({
            "provenance": provenance,
            "runs": rows.iter().map(|r| r.run.clone()).collect::<Vec<_>>(),
            "stale": stale,
            "duplicates": duplicates,
            "failed": failed,
        }),
    )?;
    // The figures plot against the design: a run of unknown design is in
    // the tables and the report, not in them.
    let known: Vec<RunSummary> = rows
        .iter()
        .filter(|r| r.params().is_some())
        .cloned()
        .collect();
    let designs: Vec<crate::params::RunParams> =
        known.iter().filter_map(RunSummary::params).collect();
    let curves = model
        .map(|m| crate::model::campaign_curves(m, &designs))
        .unwrap_or_default();
    crate::report::campaign_figures(dir, &known, &curves)?;
    let compliance = compliance_results(out)?;
    let left_out = crate::report::LeftOut {
        failed,
        stale: &stale,
        duplicates: &duplicates,
    };
    crate::report::campaign_html(out, dir, &rows, &left_out, &compliance, &provenance)?;
    // The old manifest goes before the new outputs come in, the new one
    // after: a merge cut short between has none, and is redone.
    let mpath = crate::places::ResultsDir::new(out).manifest();
    match std::fs::remove_file(&mpath) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(&mpath, e)),
        _ => {}
    }
    staged.commit()?;
    crate::io::write_json(&mpath, &manifest)?;
    Ok(Merged {
        rows,
        stale,
        duplicates,
    })
}
