//! The merge: the per-run outputs of a results folder made into the
//! campaign's table, figures and report.

use super::manifest::RunManifest;
use crate::error::{Error, Result};
use crate::params::RunId;
use crate::summary::RunSummary;
use std::path::{Path, PathBuf};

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

/// The finished run folders of `out` (named like a run, with the manifest
/// written last), sorted, and the names of those that are stale: not in
/// `present` when given, else whose video named in the manifest is gone.
fn finished_runs(out: &Path, present: Option<&[String]>) -> Result<(Vec<PathBuf>, Vec<String>)> {
    let entries = std::fs::read_dir(out).map_err(|e| Error::io(out, e))?;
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
            None => RunManifest::load(&d.join("manifest.json"))
                .map(|m| Path::new(&m.video_path).is_file())
                .unwrap_or(true),
        };
        if !keep {
            stale.push(name);
        }
        keep
    });
    Ok((dirs, stale))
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
    let (dirs, stale) = finished_runs(out, present)?;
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
    crate::io::write_table(
        &mut crate::summary::designs_table(&rows),
        out,
        "campaign_designs",
    )?;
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
    let designs: Vec<crate::params::RunParams> = rows.iter().map(RunSummary::params).collect();
    let curves = model
        .map(|m| crate::model::campaign_curves(m, &designs))
        .unwrap_or_default();
    crate::report::campaign_figures(out, &rows, &curves)?;
    let compliance = compliance_results(out)?;
    crate::report::campaign_html(out, &rows, failed, &stale, &compliance, &provenance)?;
    Ok(Merged { rows, stale })
}
