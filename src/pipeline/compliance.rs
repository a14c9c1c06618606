//! A compliance run, as `tracker compliance` and a batch run it: the video
//! tracked, the load cell's log joined, the stiffness per region (and the
//! model's), written all or nothing.

use crate::error::{Error, Result};
use crate::io::{Opened, StagedDir};
use crate::model::ModelParams;
use crate::tracking::{self, Setup};
use std::path::PathBuf;

/// A compliance run's inputs: the video, the load cell's log and its
/// column names, and the rig and camera it was filmed with.
pub struct ComplianceInput<'a> {
    pub video: Opened,
    /// Where the load cell's log is (read when the run starts).
    pub log: PathBuf,
    /// The log's time, force and trigger columns.
    pub columns: crate::compliance::LogColumns,
    pub setup: Setup<'a>,
    /// The design, when known: the model's stiffness is joined to it.
    pub params: Option<crate::params::RunParams>,
    /// The log's clock: from the record, or given.
    pub clock: crate::compliance::ClockSource,
    /// Whether a results folder made from another video may be replaced
    /// (`--force`); without it, such a folder is an error that names both.
    pub replace_other: bool,
}

impl ComplianceInput<'_> {
    /// The run's name: its video's file stem (the folder its outputs go
    /// into, under a results folder's `compliance/` in a batch). A stem
    /// that cannot name a folder of its own (empty, `.`, `..`, hidden) is
    /// refused: the run's folder replaces whatever has that name.
    pub fn run(&self) -> Result<String> {
        crate::params::run_name(self.video.path())
    }
}

/// `tracker compliance` (and a batch's compliance runs): tracks the video,
/// joins the log, and writes `compliance.{parquet,csv}`,
/// `compliance_regions.{parquet,csv}`, `compliance.json` and
/// `compliance.{png,svg,pdf}` into the run's folder, held by `run`, all or
/// nothing. Every input is read
/// before any work.
pub fn process_compliance(
    input: &ComplianceInput,
    tracking_opts: &tracking::Options,
    model: Option<&ModelParams>,
    run_lock: &crate::io::RunLock,
    progress: &dyn Fn(usize, usize),
) -> Result<crate::compliance::ComplianceRun> {
    use crate::compliance::{self, ComplianceRun, ForceLog};
    let rope = input.setup.rig.rope.ok_or_else(|| {
        Error::rig(
            input.setup.rig.path(),
            "no [rope] table: tracker compliance needs where the rope is tied to the top plate, its pulley and the plate's centre of mass (docs/guide/compliance.md)",
        )
    })?;
    let log = ForceLog::load(&input.log, &input.columns)?;
    let dir = run_lock.dir();
    let record = super::replace::Record {
        file: "compliance.json",
        key: "video",
    };
    super::replace::check(run_lock, record, input.video.input(), input.replace_other)?;
    let track = tracking::analyse(&input.video, &input.setup, tracking_opts, progress)?;
    if track.rows.is_empty() {
        return Err(Error::video(input.video.path(), "no frames"));
    }
    let (samples, clock) = compliance::join(&track.rows, &log, &rope, input.clock)?;
    let mut regions = compliance::run_regions(&samples);
    let (curve, model_error) = match (model, &input.params) {
        (Some(p), Some(d)) => model_moments(p, d, &samples, &mut regions),
        _ => (Vec::new(), None),
    };
    let mut warnings: Vec<String> = clock.warning.into_iter().collect();
    if let Some(odd) = compliance::implausible(&regions, input.columns.unit) {
        if !input.columns.unit_stated {
            return Err(Error::log(log.path(), odd.refusal()));
        }
        warnings.push(format!("{}: {}", log.origin(), odd.warning()));
    }
    let run = input.run()?;
    let result = ComplianceRun {
        run: run.clone(),
        video: input.video.origin().stored(),
        log: log.origin().stored(),
        log_offset_s: clock.offset_s,
        log_offset_se_s: clock.se_s.is_finite().then_some(clock.se_s),
        log_offset_from: clock.from.as_str().into(),
        warnings,
        frames: track.frames,
        frames_flagged: track.frames_flagged,
        hysteresis: compliance::run_hysteresis(&samples, clock.se_s.max(0.0)),
        regions,
        model: model.copied().filter(|_| input.params.is_some()),
        model_error,
        provenance: crate::io::Provenance::new(
            vec![input.video.input(), log.input(), input.setup.rig.input()],
            Some(input.setup.cam.reference()),
        ),
    };
    let staged = StagedDir::new(dir)?;
    let tmp = staged.path();
    crate::io::write_table(&mut compliance::table(&samples), tmp, "compliance")?;
    crate::io::write_table(
        &mut compliance::regions_table(&result.regions),
        tmp,
        "compliance_regions",
    )?;
    crate::io::write_json(&tmp.join("compliance.json"), &result)?;
    crate::report::write_figure(
        &tmp.join("compliance"),
        &crate::report::ComplianceFigure {
            run: &run,
            samples: &samples,
            regions: &result.regions,
            model: &curve,
        },
    )?;
    staged.commit()?;
    Ok(result)
}

/// The model's moment over the angles the samples span (every 0.1
/// degree), and each region's predicted stiffness over its own range; or
/// why the model has none.
fn model_moments(
    p: &ModelParams,
    d: &crate::params::RunParams,
    samples: &[crate::compliance::Sample],
    regions: &mut [crate::compliance::Region],
) -> (Vec<(f64, f64)>, Option<String>) {
    let ok = samples.iter().filter(|s| s.ok);
    let lo = ok
        .clone()
        .map(|s| s.alpha_deg)
        .fold(f64::INFINITY, f64::min);
    let hi = ok.map(|s| s.alpha_deg).fold(f64::NEG_INFINITY, f64::max);
    let n = ((hi - lo) / 0.1).ceil().max(1.0) as usize;
    let angles: Vec<f64> = (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect();
    match crate::model::moment_curve(p, d, &angles) {
        Ok(c) => {
            let curve: Vec<(f64, f64)> = c.iter().map(|m| (m.alpha_deg, m.moment_nm)).collect();
            for r in regions.iter_mut() {
                r.predicted_nm_per_deg =
                    crate::compliance::slope_over(&curve, r.from_deg, r.to_deg);
            }
            (curve, None)
        }
        Err(e) => (Vec::new(), Some(e.to_string())),
    }
}
