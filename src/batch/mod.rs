//! `tracker batch` and `tracker merge`: the per-run pipeline (tracking,
//! cycles, summary, figure) that `analyse` runs for one video, run over a
//! whole campaign in parallel, resumably (a manifest of content hashes per
//! run, written last), shardable over machines, and merged into the
//! campaign's table, figures and report.

mod campaign;

pub use campaign::{
    content_manifest, discover, layout, merge, run_campaign, CampaignOptions, CampaignOutcome,
    CampaignRow, Job, Layout,
};

use crate::calibration::CameraFile;
use crate::cycles::{self, Series, Thresholds, VoltageLog};
use crate::error::{Error, Result};
use crate::model::{ModelParams, Preset};
use crate::params::RunParams;
use crate::protocol::Protocol;
use crate::report::{AngleFigure, RunSummary};
use crate::rig::Rig;
use crate::tracking::{self, Track};
use std::path::{Path, PathBuf};

/// Everything a run's analysis depends on besides its video and log.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub tracking: tracking::Options,
    pub protocol: Protocol,
    /// Where the protocol came from (recorded in the summary's notes).
    pub protocol_source: String,
    pub thresholds: Thresholds,
    pub voltage_columns: [String; 3],
    pub model: Option<(ModelParams, Preset)>,
}

impl RunOptions {
    /// A text that changes whenever an option that changes the outputs does.
    pub fn fingerprint(&self) -> String {
        format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{}",
            self.tracking,
            self.protocol,
            self.thresholds,
            self.voltage_columns,
            self.model.map(|m| (
                serde_json::to_string(&m.0).unwrap_or_default(),
                m.1.as_str()
            )),
            env!("CARGO_PKG_VERSION")
        )
    }
}

/// The inputs of one run.
#[derive(Debug, Clone)]
pub struct RunInput<'a> {
    pub params: RunParams,
    pub video: PathBuf,
    pub voltage: Option<PathBuf>,
    pub cam: &'a CameraFile,
    pub cam_path: &'a Path,
    pub rig: &'a Rig,
    pub rig_path: &'a Path,
}

/// Analyses one run into `dir`: `angles.parquet/.csv` and `track.json`
/// first, then `cycles.parquet/.csv`, `summary.json` and `angle.png/.svg`.
/// When the cycles cannot be measured the angle series stays written and
/// the error says why.
pub fn process_run(
    input: &RunInput,
    opts: &RunOptions,
    dir: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<(Track, Result<RunSummary>)> {
    let track = tracking::analyse(
        &input.video,
        input.cam,
        input.cam_path,
        input.rig,
        input.rig_path,
        &opts.tracking,
        progress,
    )?;
    track.write(dir)?;
    let summary = summarise(input, opts, &track, dir);
    Ok((track, summary))
}

fn summarise(input: &RunInput, opts: &RunOptions, track: &Track, dir: &Path) -> Result<RunSummary> {
    let log = match &input.voltage {
        Some(p) => {
            let c = &opts.voltage_columns;
            Some(VoltageLog::load(p, [&c[0], &c[1], &c[2]])?)
        }
        None => None,
    };
    let t: Vec<f64> = track.rows.iter().map(|r| r.t_s).collect();
    let alpha: Vec<f64> = track.rows.iter().map(|r| r.alpha_deg).collect();
    let flagged = track.frames_flagged as f64 / track.frames.max(1) as f64;
    let mut cyc = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &opts.protocol,
        log.as_ref(),
        &opts.thresholds,
        flagged,
    );
    let p = &opts.protocol;
    let mut notes = vec![format!(
        "protocol: {} s on, {} s off{}, from {}",
        p.on_s,
        p.off_s,
        p.first
            .map(|s| format!(", {} roll first", s.as_str()))
            .unwrap_or_default(),
        opts.protocol_source
    )];
    if let Some(v) = &input.voltage {
        notes.push(format!("voltage log: {}", v.display()));
    }
    notes.append(&mut cyc.segmentation.notes);
    cyc.segmentation.notes = notes;
    crate::io::write_table(&mut cyc.table(), dir, "cycles")?;
    let summary = RunSummary::new(
        &input.params,
        &cyc,
        track.frames,
        track.frames_flagged,
        opts.model.as_ref().map(|m| (&m.0, m.1)),
    );
    crate::io::write_json(&dir.join("summary.json"), &summary)?;
    let title = format!(
        "{}: {} (margin {:.2}), {} cycles",
        input.params.name(),
        cyc.class,
        cyc.margin,
        cyc.activations.len()
    );
    crate::report::write_figure(
        &dir.join("angle"),
        &AngleFigure {
            t: &t,
            alpha: &alpha,
            cycles: &cyc,
            title,
        },
    )?;
    if cyc.activations.is_empty() {
        return Err(Error::BadValue(format!(
            "{}: no complete activation found ({}); the angle series is written",
            input.params.name(),
            cyc.reason
        )));
    }
    Ok(summary)
}
