//! `tracker batch` and `tracker merge`: the per-run pipeline run over a
//! whole campaign in parallel, resumably (a manifest of content hashes per
//! run, written last), shardable over machines, and merged into the
//! campaign's table, figures and report. Batch only schedules, resumes and
//! merges; the work of a run is `pipeline::process_run`.
//!
//! `init` makes a lab's folder ready to fill; `layout` finds a campaign's
//! files (`campaign_file` reads a campaign file) into a `campaign::Layout`;
//! `calibration` its camera, `schedule`
//! runs its runs (`manifest` says which are up to date), `compliance` its
//! compliance runs, `merge` builds its table and report; `selfsense` fits the campaign's
//! self-sensing map; `run` here does it all in order.

mod calibration;
mod campaign;
mod campaign_file;
mod compliance;
mod init;
mod layout;
mod manifest;
mod merge;
mod schedule;
mod selfsense;

use crate::io::{FolderLock, Loaded};
pub use calibration::campaign_calibration;
pub use campaign::{ComplianceJob, Layout};
pub use compliance::{run_compliance, ComplianceSetup};
pub use init::{init, Initialised, Missing, PROTOCOL_TEMPLATE, RIG_TEMPLATE};
pub use layout::{discover, layout, videos_in, Found};
pub use merge::{merge, merge_folder, merged_up_to_date, Merged};
pub use schedule::{run_campaign, shard_jobs, CampaignOptions, CampaignOutcome, Shard};
pub use selfsense::{selfsense_fit, SelfsenseDone, SelfsenseRequest};

use crate::calibration::CameraFile;
use crate::compliance::ComplianceRun;
use crate::error::Result;
use crate::model::ModelParams;
use crate::protocol::Stability;
use crate::rig::Rig;
use crate::tracking::Setup;
use std::path::{Path, PathBuf};

/// A whole batch: the campaign, the files that replace its own, the
/// options of its runs, and the model its runs are joined with.
#[derive(Debug, Clone)]
pub struct BatchRequest {
    /// A campaign folder or campaign file.
    pub campaign: PathBuf,
    /// The rig file (default: the layout's).
    pub rig: Option<PathBuf>,
    /// A camera file (default: the layout's, else calibrated now).
    pub calib: Option<PathBuf>,
    pub options: CampaignOptions,
    pub model: ModelParams,
}

/// What a batch tells as it goes.
pub enum BatchEvent<'a> {
    /// A file of the campaign that is not used, and why.
    Problem(&'a str),
    /// A warning about an input (a camera file's twin left out).
    Warning(&'a str),
    /// The camera was calibrated now from these frames into this file.
    Calibrated { frames: &'a Path, into: &'a Path },
    /// The runs are measured with this camera file, made before.
    Camera(&'a Path),
    /// How many runs this batch (or shard) has.
    Planned(usize),
    /// A run's progress (frame, frames), and (1, 1) when it ends.
    Progress {
        run: &'a str,
        frame: usize,
        frames: usize,
    },
    /// Every run analysed (or skipped, or failed).
    Analysed(&'a CampaignOutcome),
    /// A compliance run done.
    Compliance(&'a ComplianceRun),
}

/// What a batch did: its runs, its compliance runs that failed, the merge
/// (none for a shard, or when nothing changed), and the campaign's files
/// that were not used.
pub struct BatchReport {
    pub outcome: CampaignOutcome,
    pub compliance_failed: Vec<(String, String)>,
    pub merged: Option<Merged>,
    pub problems: Vec<String>,
}

impl BatchReport {
    /// Whether a run, a compliance run or a file of the campaign failed.
    pub fn failed(&self) -> bool {
        !self.outcome.failed.is_empty()
            || !self.compliance_failed.is_empty()
            || !self.problems.is_empty()
    }

    /// The merged runs whose class is unclear.
    pub fn unclear(&self) -> Vec<String> {
        self.merged
            .iter()
            .flat_map(|m| &m.rows)
            .filter(|r| r.class == Stability::Unclear)
            .map(|r| r.run.clone())
            .collect()
    }
}

/// The campaign's camera file (`campaign_calibration`) loaded, what was
/// done to get it told, and its warnings (a reduced lens model, a poor
/// coverage), which hold for every run.
fn camera(
    lay: &Layout,
    req: &BatchRequest,
    rig: &Loaded<Rig>,
    events: &(dyn Fn(BatchEvent) + Sync),
) -> Result<Loaded<CameraFile>> {
    let out = &req.options.out;
    let (camera_file, calibrated) = campaign_calibration(lay, req.calib.as_deref(), out, rig)?;
    if calibrated {
        events(BatchEvent::Calibrated {
            frames: &lay.frames,
            into: &camera_file,
        });
    }
    let (cam, notes) = CameraFile::load_with_notes(&camera_file)?;
    if !calibrated {
        events(BatchEvent::Camera(&camera_file));
    }
    for n in notes.iter().chain(&cam.warnings) {
        events(BatchEvent::Warning(n));
    }
    Ok(cam)
}

/// Runs a batch: the layout, the results folder's lock, the camera (found
/// or calibrated), every run of the shard, the compliance runs and the
/// merge (a whole batch only: a shard's runs are merged by `merge`).
pub fn run(req: &BatchRequest, events: &(dyn Fn(BatchEvent) + Sync)) -> Result<BatchReport> {
    let opts = &req.options;
    let lay = layout(&req.campaign)?;
    // A shard writes beside the other shards (on other machines too), so
    // only a whole batch, alone in the folder, clears what killed ones
    // left.
    let lock = match opts.shard {
        Some(s) => FolderLock::shard(&opts.out, s.index, s.count)?,
        None => {
            let lock = FolderLock::whole(&opts.out)?;
            crate::io::remove_orphans(&opts.out);
            lock
        }
    };
    let rig = Rig::load(req.rig.as_deref().unwrap_or(&lay.rig))?;
    for p in &lay.problems {
        events(BatchEvent::Problem(p));
    }
    for n in &lay.notes {
        events(BatchEvent::Warning(n));
    }
    let cam = camera(&lay, req, &rig, events)?;
    events(BatchEvent::Planned(shard_jobs(&lay.jobs, opts.shard).len()));
    let setup = Setup {
        cam: &cam,
        rig: &rig,
    };
    let outcome = run_campaign(&lay.jobs, &setup, opts, &lock, &|run, frame, frames| {
        events(BatchEvent::Progress { run, frame, frames })
    });
    for w in &outcome.warnings {
        events(BatchEvent::Warning(w));
    }
    events(BatchEvent::Analysed(&outcome));

    let setup = ComplianceSetup {
        setup,
        tracking: &opts.run.tracking,
        model: &req.model,
        out: &opts.out,
        force: opts.force,
    };
    let compliance_failed = match opts.shard {
        None => run_compliance(&lay.compliance, &setup, &|r| {
            events(BatchEvent::Compliance(r))
        }),
        Some(_) => Vec::new(),
    };
    let names: Vec<String> = lay.jobs.iter().map(|j| j.name.clone()).collect();
    // A merge whose manifest matches what it would be made from now is
    // kept; one cut short has none and is redone.
    let up_to_date = merged_up_to_date(&opts.out, &outcome.failed, Some(&req.model), Some(&names));
    let changed = !outcome.done.is_empty() || !outcome.failed.is_empty() || !up_to_date;
    // When every run failed there is nothing to merge: the report says
    // each run's cause.
    let any = !outcome.done.is_empty() || !outcome.skipped.is_empty();
    let merged = match opts.shard {
        None if changed && any => Some(merge(
            &lock,
            &outcome.failed,
            Some(&req.model),
            Some(&names),
        )?),
        _ => None,
    };
    Ok(BatchReport {
        outcome,
        compliance_failed,
        merged,
        problems: lay.problems,
    })
}
