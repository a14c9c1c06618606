//! `tracker selfsense fit`: a campaign's results folder and its runs'
//! capacitance logs into the self-sensing map, its tables and figure
//! (`<out>/selfsense/`, written whole or not at all, under the folder's
//! lock).

use crate::error::{Error, Result};
use crate::params::RunId;
use crate::places::{CampaignDir, LogKind};
use crate::selfsense::{self, Calibration, CapacitanceLog, RollGeometry, SensedRun, TrackedFrame};
use crate::signal::Columns;
use crate::summary::RunSummary;
use crate::tracking::Track;
use std::path::{Path, PathBuf};

/// What to fit.
#[derive(Debug, Clone)]
pub struct SelfsenseRequest {
    /// The campaign's results folder (of `tracker batch`).
    pub out: PathBuf,
    /// A folder of `<run>.csv` capacitance logs; default: each run's
    /// `capacitance/` folder beside its video's folder.
    pub logs: Option<PathBuf>,
    pub columns: Columns,
    /// The logs' capacitance unit (pF unless stated).
    pub unit: crate::selfsense::CapacitanceUnit,
    /// The rig's sizes (from the model's parameters).
    pub geometry: RollGeometry,
}

/// The fit, where it was written, and the runs left out with why.
pub struct SelfsenseDone {
    pub calibration: Calibration,
    pub dir: PathBuf,
    pub skipped: Vec<String>,
}

/// One finished run's input, or why it has none (no design, no log).
fn run_input(dir: &Path, req: &SelfsenseRequest) -> Result<std::result::Result<SensedRun, String>> {
    let summary = RunSummary::load(&crate::places::RunDir::new(dir).summary())?;
    let name = summary.run.clone();
    let Some(design) = summary.params() else {
        return Ok(Err(format!(
            "{name}: no design (a, c, t_B) to place its rolls"
        )));
    };
    let track = Track::load(dir)?;
    let video = PathBuf::from(&track.video);
    let id = RunId::parse(&name).ok();
    let found = match &req.logs {
        Some(d) => Some(d.join(format!("{name}.csv"))).filter(|p| p.is_file()),
        None => CampaignDir::of_video(&video).log_of(
            LogKind::Capacitance,
            &video,
            id.map(|i| i.name()).as_deref(),
        ),
    };
    let Some(found) = found else {
        return Ok(Err(format!("{name}: no capacitance log")));
    };
    let log = CapacitanceLog::load(&found, &req.columns)?.map(|l| l.in_unit(req.unit));
    let rows: Vec<_> = track.rows.iter().filter(|r| r.ok).collect();
    let rolls = selfsense::Rolls::new(req.geometry, &design);
    let frames = rows
        .iter()
        .map(|r| TrackedFrame {
            t_s: r.t_s,
            alpha_deg: r.alpha_deg,
            alpha_sd_deg: r.alpha_sd_deg,
            stretch: rolls.stretch(r.x_mm, r.y_mm, r.alpha_deg),
        })
        .collect();
    Ok(Ok(SensedRun {
        name,
        design,
        class: summary.class,
        frames,
        log,
    }))
}

/// Fits the map to every finished run of `req.out` that has a design and
/// a capacitance log, checks each run held out, and writes
/// `<out>/selfsense/`. `progress(done, total)` counts runs' clocks and
/// checks.
pub fn selfsense_fit(
    req: &SelfsenseRequest,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<SelfsenseDone> {
    if !req.out.is_dir() {
        return Err(Error::campaign(&req.out, "no such results folder"));
    }
    if let Some(d) = &req.logs {
        if !d.is_dir() {
            return Err(Error::campaign(d, "not a folder of capacitance logs"));
        }
    }
    // A folder with no finished run is no results folder: refused before
    // any lock file is made in it.
    if super::merge::finished_runs(&req.out, None)?.dirs.is_empty() {
        return Err(Error::campaign(
            &req.out,
            "no finished runs (run folders with a manifest.json): not a batch's results folder",
        ));
    }
    let _lock = crate::io::FolderLock::whole(&req.out)?;
    let dirs = super::merge::finished_runs(&req.out, None)?.dirs;
    let mut runs = Vec::new();
    let mut skipped = Vec::new();
    for d in &dirs {
        match run_input(d, req)? {
            Ok(r) => runs.push(r),
            Err(why) => skipped.push(why),
        }
    }
    if runs.len() < selfsense::MIN_RUNS {
        let looked = match &req.logs {
            Some(d) => format!("in {}", d.display()),
            None => "in capacitance/ beside the runs' videos".into(),
        };
        return Err(Error::invalid(
            format!("the runs of {}", req.out.display()),
            format!(
                "{} with a design and a capacitance log (looked {looked}); a map is fitted and cross-validated on at least {}{}",
                runs.len(),
                selfsense::MIN_RUNS,
                if skipped.is_empty() { String::new() } else { format!(". Left out: {}", skipped.join("; ")) }
            ),
        ));
    }
    let total = 2 * runs.len() as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let tick = || {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n, total);
    };
    let calibration = selfsense::calibrate(&runs, req.geometry, &tick)?;
    let dir = req.out.join("selfsense");
    let staged = crate::io::StagedDir::new(&dir)?;
    write(&calibration, staged.path())?;
    staged.commit()?;
    Ok(SelfsenseDone {
        calibration,
        dir,
        skipped,
    })
}

/// The map, the tables and the figure into `dir`.
fn write(c: &Calibration, dir: &Path) -> Result<()> {
    c.map.save(&dir.join("map.json"))?;
    for (mut df, stem) in [
        (c.runs_table(), "runs"),
        (c.classes_table(), "classes"),
        (c.frames_table(), "frames"),
    ] {
        crate::io::write_table_as(&mut df, dir, stem, &format!("selfsense/{stem}"))?;
    }
    crate::report::write_figure(&dir.join("selfsense"), &crate::report::SelfsenseFigure(c))
}
