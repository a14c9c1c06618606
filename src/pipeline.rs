//! The jobs the commands run, end to end with their outputs: the camera's
//! calibration (`calibrate`, and a batch's), and the per-run pipeline that
//! `analyse` runs for one video and `batch` for each run of a campaign:
//! track the markers, segment and classify the cycles, join the model's
//! prediction, and write the run's tables, summary and figure.

use crate::calibration::{self, CameraFile};
use crate::cycles::{self, Cycles, Series, Thresholds, VoltageLog};
use crate::error::{Error, Result};
use crate::model::{ModelParams, Preset};
use crate::params::RunId;
use crate::protocol::{Protocol, Side};
use crate::report::{AngleFigure, ModelLevels};
use crate::rig::Rig;
use crate::summary::{ModelJoin, RunSummary};
use crate::tracking::{self, Track};
use std::path::{Path, PathBuf};

/// How to calibrate: the fit's options, the corner refinement, which
/// frames of a video (every `every`-th), and the file fixed intrinsics
/// came from (for messages).
#[derive(Debug, Clone, Default)]
pub struct CalibrationJob {
    pub options: calibration::Options,
    pub refine: calibration::Refine,
    pub every: usize,
    pub fixed_from: Option<PathBuf>,
}

/// A finished calibration: the camera, the boards it came from, and the
/// files written.
pub struct Calibrated {
    pub cam: CameraFile,
    pub det: calibration::Detections,
    pub written: Vec<PathBuf>,
}

/// `tracker calibrate` (and a batch's calibration): finds the boards of `rig` in `input`, calibrates,
/// and writes the camera file `out` (YAML and its JSON twin) and
/// `<out>_residuals.png` beside it. Fixed intrinsics must be for the
/// frames' size.
pub fn calibrate(
    input: &Path,
    rig: &Rig,
    rig_path: &Path,
    job: &CalibrationJob,
    out: &Path,
    progress: &dyn Fn(u64, u64),
) -> Result<Calibrated> {
    let det = calibration::detect(input, rig, job.every, &job.refine, progress)?;
    if let Some(f) = &job.options.fixed {
        if (f.width, f.height) != (det.width, det.height) {
            let from = job
                .fixed_from
                .as_deref()
                .unwrap_or(Path::new("the intrinsics"));
            return Err(Error::bad_file(
                from,
                format!(
                    "intrinsics are for {}x{} frames but {} has {}x{}",
                    f.width,
                    f.height,
                    input.display(),
                    det.width,
                    det.height
                ),
            ));
        }
    }
    let cam = calibration::calibrate(&det, rig, rig_path, &job.options)?;
    let mut written = cam.write(out)?;
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let fig = out.with_file_name(format!("{stem}_residuals.png"));
    let res = calibration::residuals(&cam, &det, rig)?;
    let boards: Vec<String> = rig.boards.iter().map(|b| b.name.clone()).collect();
    let mut views: Vec<&calibration::ViewRms> = cam.views.iter().filter(|v| v.used).collect();
    views.sort_by(|a, b| b.rms_px.total_cmp(&a.rms_px));
    let worst: Vec<String> = views
        .iter()
        .take(3)
        .map(|v| format!("{} board '{}': {:.3} px", v.frame, v.board, v.rms_px))
        .collect();
    crate::report::residuals_figure(
        &crate::report::Residuals {
            corners: &res,
            boards: &boards,
            size: (cam.image_width, cam.image_height),
            rms: cam.avg_reprojection_error,
            worst: &worst,
        },
        &fig,
    )?;
    written.push(fig);
    Ok(Calibrated { cam, det, written })
}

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
    pub run: RunId,
    pub video: PathBuf,
    pub voltage: Option<PathBuf>,
    pub cam: &'a CameraFile,
    pub cam_path: &'a Path,
    pub rig: &'a Rig,
    pub rig_path: &'a Path,
}

/// Analyses one run into `dir`: `angles.parquet/.csv`, `track.json`,
/// `cycles.parquet/.csv`, `summary.json` and `angle.png/.svg`, written
/// into a temporary folder beside it that replaces `dir` whole at the end,
/// so that a failure leaves no half-written run. Every input (the voltage
/// log too) is read before any work. When the cycles cannot be measured
/// the angle series is still written and the summary's error says why.
pub fn process_run(
    input: &RunInput,
    opts: &RunOptions,
    dir: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<(Track, Result<RunSummary>)> {
    let log = match &input.voltage {
        Some(p) => {
            let c = &opts.voltage_columns;
            Some(VoltageLog::load(p, [&c[0], &c[1], &c[2]])?)
        }
        None => None,
    };
    let track = tracking::analyse(
        &input.video,
        input.cam,
        input.cam_path,
        input.rig,
        input.rig_path,
        &opts.tracking,
        progress,
    )?;
    let tmp = partial_dir(dir);
    let written = (|| {
        track.write(&tmp)?;
        Ok::<_, Error>(summarise(input, opts, &track, log.as_ref(), &tmp))
    })();
    let summary = match written {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    // A summary that failed to write leaves nothing; one without cycles
    // keeps the angle series it has.
    if let Err(e) = &summary {
        if !tmp.join("angles.csv").is_file() || !tmp.join("summary.json").is_file() {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(Error::BadValue(e.to_string()));
        }
    }
    replace_dir(&tmp, dir)?;
    Ok((track, summary))
}

/// The empty temporary folder beside `dir` that a run's outputs are
/// written into before they replace `dir` whole (`replace_dir`).
fn partial_dir(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    tmp
}

/// Replaces `dir` by the finished folder `tmp`.
fn replace_dir(tmp: &Path, dir: &Path) -> Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    std::fs::rename(tmp, dir).map_err(|e| Error::io(dir, e))
}

fn summarise(
    input: &RunInput,
    opts: &RunOptions,
    track: &Track,
    log: Option<&VoltageLog>,
    dir: &Path,
) -> Result<RunSummary> {
    let t: Vec<f64> = track.rows.iter().map(|r| r.t_s).collect();
    let alpha: Vec<f64> = track.rows.iter().map(|r| r.alpha_deg).collect();
    let flagged = track.frames_flagged as f64 / track.frames.max(1) as f64;
    let mut cyc = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &opts.protocol,
        log,
        &opts.thresholds,
        flagged,
    );
    let sd: Vec<f64> = track.rows.iter().map(|r| r.alpha_sd_deg).collect();
    cyc.attach_sd(&t, &sd);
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
    // The track's provenance already holds the video, rig and calibration
    // with their hashes: add the voltage log rather than hash them again.
    let mut provenance = track.provenance.clone();
    provenance
        .inputs
        .extend(input.voltage.as_deref().map(crate::io::Input::of));
    let summary = summary(
        &input.run,
        &cyc,
        track.frames,
        track.frames_flagged,
        opts.model.as_ref().map(|m| (&m.0, m.1)),
        provenance,
    );
    crate::io::write_json(&dir.join("summary.json"), &summary)?;
    let title = format!(
        "{}: {} (margin {:.2}), {} cycles",
        input.run.name(),
        cyc.class.as_str(),
        cyc.margin,
        cyc.activations.len()
    );
    crate::report::write_figure(
        &dir.join("angle"),
        &AngleFigure {
            t: &t,
            alpha: &alpha,
            cycles: &cyc,
            model: summary.model.as_ref().map(|m| ModelLevels {
                plateau_deg: m.predicted_plateau_deg,
                held_deg: m.predicted_held_deg,
            }),
            title,
        },
    )?;
    if cyc.activations.is_empty() {
        return Err(Error::BadValue(format!(
            "{}: no complete activation found ({}); the angle series is written",
            input.run.name(),
            cyc.reason
        )));
    }
    Ok(summary)
}

/// The run's summary: its cycles per side, and the model's prediction for
/// its parameters beside them (measured minus predicted on the plateau:
/// the model is quasi-static).
pub fn summary(
    id: &RunId,
    cycles: &Cycles,
    frames: usize,
    flagged: usize,
    model: Option<(&ModelParams, Preset)>,
    provenance: crate::io::Provenance,
) -> RunSummary {
    let l = cycles.side_stats(Side::Left);
    let r = cycles.side_stats(Side::Right);
    let measured_plateau = 0.5 * (l.plateau_deg.abs() + r.plateau_deg.abs());
    let measured_held = 0.5 * (-l.held_deg + r.held_deg);
    let params = &id.params;
    let model = model.map(|(mp, preset)| match crate::model::predict(mp, params) {
        Ok(p) => ModelJoin {
            preset: preset.as_str().into(),
            predicted_plateau_deg: p.peak_magnitude(),
            predicted_held_deg: p.held_magnitude(),
            predicted_class: p.class.as_str().into(),
            plateau_diff_deg: measured_plateau - p.peak_magnitude(),
            held_diff_deg: measured_held - p.held_magnitude(),
            error: None,
            parameters: *mp,
        },
        Err(e) => ModelJoin {
            preset: preset.as_str().into(),
            predicted_plateau_deg: f64::NAN,
            predicted_held_deg: f64::NAN,
            predicted_class: "none".into(),
            plateau_diff_deg: f64::NAN,
            held_diff_deg: f64::NAN,
            error: Some(e.to_string()),
            parameters: *mp,
        },
    });
    RunSummary {
        run: id.name(),
        trial: id.trial,
        a_mm: params.a_mm,
        c_mm: params.c_mm,
        t_mm: params.t_mm,
        class: cycles.class,
        margin: cycles.margin,
        reason: cycles.reason.clone(),
        cycles: cycles.activations.len(),
        frames,
        frames_flagged: flagged,
        peak_left_deg: l.peak_deg,
        plateau_left_deg: l.plateau_deg,
        plateau_left_sd_deg: l.plateau_sd_deg,
        plateau_left_meas_sd_deg: l.plateau_meas_sd_deg,
        held_left_deg: l.held_deg,
        peak_right_deg: r.peak_deg,
        plateau_right_deg: r.plateau_deg,
        plateau_right_sd_deg: r.plateau_sd_deg,
        plateau_right_meas_sd_deg: r.plateau_meas_sd_deg,
        held_right_deg: r.held_deg,
        segmentation: cycles.segmentation.clone(),
        model,
        provenance,
    }
}

/// A compliance run's inputs: the video, the load cell's log and its
/// column names, and the rig and camera it was filmed with.
pub struct ComplianceInput<'a> {
    pub video: PathBuf,
    pub log: PathBuf,
    /// The log's time and force columns.
    pub columns: [String; 2],
    pub rig: &'a Rig,
    pub rig_path: &'a Path,
    pub cam: &'a CameraFile,
    pub cam_path: &'a Path,
    /// The design, when known: the model's stiffness is joined to it.
    pub params: Option<crate::params::RunParams>,
}

impl ComplianceInput<'_> {
    /// The run's name: its video's file stem (the folder its outputs go
    /// into, under a results folder's `compliance/` in a batch).
    pub fn run(&self) -> String {
        self.video
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "compliance".into())
    }
}

/// `tracker compliance` (and a batch's compliance runs): tracks the video,
/// joins the log, and writes `compliance.{parquet,csv}`,
/// `compliance_regions.{parquet,csv}`, `compliance.json` and
/// `compliance.png/.svg` into `dir`, all or nothing. Every input is read
/// before any work.
pub fn process_compliance(
    input: &ComplianceInput,
    tracking_opts: &tracking::Options,
    model: Option<&ModelParams>,
    dir: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<crate::compliance::ComplianceRun> {
    use crate::compliance::{self, ComplianceRun, ForceLog};
    let rope = input.rig.rope.ok_or_else(|| {
        Error::bad_file(
            input.rig_path,
            "no [rope] table: tracker compliance needs where the rope is tied to the top plate, its pulley and the plate's centre of mass (README, \"Compliance\")",
        )
    })?;
    let log = ForceLog::load(&input.log, &input.columns[0], &input.columns[1])?;
    let track = tracking::analyse(
        &input.video,
        input.cam,
        input.cam_path,
        input.rig,
        input.rig_path,
        tracking_opts,
        progress,
    )?;
    if track.rows.is_empty() {
        return Err(Error::bad_file(&input.video, "no frames"));
    }
    let (samples, offset) = compliance::join(&track.rows, &log, &rope, &input.log)?;
    let mut regions = compliance::run_regions(&samples);
    let mut model_error = None;
    let mut curve = Vec::new();
    if let (Some(p), Some(d)) = (model, &input.params) {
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
                curve = c.iter().map(|m| (m.alpha_deg, m.moment_nm)).collect();
                for r in &mut regions {
                    r.predicted_nm_per_deg = compliance::slope_over(&curve, r.from_deg, r.to_deg);
                }
            }
            Err(e) => model_error = Some(e.to_string()),
        }
    }
    let run = input.run();
    let result = ComplianceRun {
        run: run.clone(),
        video: input.video.display().to_string(),
        log: input.log.display().to_string(),
        log_offset_s: offset,
        frames: track.frames,
        frames_flagged: track.frames_flagged,
        regions,
        model: model.copied().filter(|_| input.params.is_some()),
        model_error,
        provenance: crate::io::Provenance::new(
            &[&input.video, &input.log, input.rig_path],
            Some(input.cam.reference(input.cam_path)),
        ),
    };
    let tmp = partial_dir(dir);
    let written = (|| {
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        crate::io::write_table(&mut compliance::table(&samples), &tmp, "compliance")?;
        crate::io::write_table(
            &mut compliance::regions_table(&result.regions),
            &tmp,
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
        )
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    replace_dir(&tmp, dir)?;
    Ok(result)
}
