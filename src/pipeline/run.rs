//! One run, as `analyse` runs it for a video and `batch` for each run of a
//! campaign: track the markers, segment and classify the cycles, join the
//! model's prediction, and write the run's tables, summary and figure.

use crate::cycles::{self, Cycles, Series, Thresholds, VoltageLog};
use crate::error::Result;
use crate::io::{Loaded, Opened, Origin};
use crate::model::{ModelParams, Preset};
use crate::params::RunParams;
use crate::protocol::{Protocol, Side};
use crate::report::{AngleFigure, ModelLevels};
use crate::signal::Columns;
use crate::summary::{ModelJoin, RunSummary, Sides};
use crate::tracking::{self, Setup, Track};
use std::path::{Path, PathBuf};

/// Everything a run's analysis depends on besides its video and log.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunOptions {
    pub tracking: tracking::Options,
    pub protocol: Protocol,
    /// Where the protocol came from (recorded in the summary's notes).
    #[serde(skip)]
    pub protocol_source: String,
    pub thresholds: Thresholds,
    pub voltage_columns: Columns,
    pub model: Option<(ModelParams, Preset)>,
}

/// Every option that changes a run's outputs, and the tool's version: what
/// a run's manifest records, so that a change of any redoes the run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct Fingerprint(serde_json::Value);

impl RunOptions {
    /// The options' fingerprint: every field but the protocol's source
    /// (only a note), and the tool's version.
    pub fn fingerprint(&self) -> Fingerprint {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
        }
        Fingerprint(v)
    }
}

impl Default for RunOptions {
    /// The standard options: the rig's standard protocol, the default
    /// tracking and thresholds, the voltage log's standard columns, no model.
    fn default() -> RunOptions {
        RunOptions {
            tracking: Default::default(),
            protocol: Default::default(),
            protocol_source: "the standard protocol".into(),
            thresholds: Default::default(),
            voltage_columns: Columns::new("t_s", "v_left_V", "v_right_V"),
            model: None,
        }
    }
}

/// One run as a campaign (or `analyse`) names it: its name, design,
/// trial and metadata, and its files.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The run's name: its results folder's and its summary's (`analyse`:
    /// the video's stem; `batch`: a design's name with `-r<trial>`, else
    /// the video's stem, or the campaign file's `name`).
    pub name: String,
    /// The design (from the name when it parses, else given); none when
    /// unknown: the run is measured and classified, with no model join.
    pub design: Option<RunParams>,
    /// Which trial of its design (1 for the first).
    pub trial: u32,
    /// Free metadata of the run (a campaign file's keys: date, operator,
    /// ...), carried into its summary and the campaign table.
    pub meta: crate::summary::Metadata,
    pub video: Opened,
    /// Where the run's voltage log is, when it has one (`RunSpec::log`
    /// reads it).
    pub voltage: Option<PathBuf>,
}

impl RunSpec {
    /// The run's voltage log, read with `columns`; None when it has none.
    pub fn log(&self, columns: &Columns) -> Result<Option<Loaded<VoltageLog>>> {
        self.voltage
            .as_deref()
            .map(|p| VoltageLog::load(p, columns))
            .transpose()
    }
}

/// The inputs of one run.
#[derive(Debug, Clone)]
pub struct RunInput<'a> {
    pub spec: &'a RunSpec,
    pub setup: Setup<'a>,
    /// The run's voltage log (`RunSpec::log`), read before any work.
    pub log: Option<&'a Loaded<VoltageLog>>,
    /// Whether a results folder made from another video may be replaced
    /// (`--force`); without it, such a folder is an error that names both.
    pub replace_other: bool,
}

/// A run analysed: its track and its summary (a run with no complete
/// activation is a result: its class is `unclear`, with the reason).
pub struct RunOutcome {
    pub track: Track,
    pub summary: RunSummary,
    /// What the user should know (an unknown design, one outside the
    /// model's range), said once.
    pub warnings: Vec<String>,
}

/// Analyses one run into its folder, held by `run`: `angles.parquet/.csv`, `track.json`,
/// `cycles.parquet/.csv`, `summary.json` and `angle.{png,svg,pdf}`, and
/// a batch's `manifest` (`manifest.json`) after them, written into a
/// staged folder beside it that replaces `dir` whole at the end, so that a
/// failure leaves no half-written run and the old one untouched. Every
/// input (the voltage log too) is read, and the run's folder held and
/// checked to be this video's results folder or none, before any work.
pub fn process_run(
    input: &RunInput,
    opts: &RunOptions,
    run: &crate::io::RunLock,
    manifest: Option<&super::RunManifest>,
    progress: &dyn Fn(usize, usize),
) -> Result<RunOutcome> {
    let log = input.log;
    let dir = run.dir();
    let record = super::replace::Record {
        file: crate::places::RunDir::TRACK,
        key: "video",
    };
    super::replace::check(run, record, input.spec.video.input(), input.replace_other)?;
    let track = tracking::analyse(&input.spec.video, &input.setup, &opts.tracking, progress)?;
    if let (Some(log), Some(first), Some(last)) = (log, track.rows.first(), track.rows.last()) {
        log.check_against((first.t_s, last.t_s))?;
    }
    let staged = crate::io::StagedDir::new(dir)?;
    track.write(staged.path())?;
    let summary = summarise(input, opts, &track, staged.path())?;
    if let Some(m) = manifest {
        crate::io::write_json(&crate::places::RunDir::new(staged.path()).manifest(), m)?;
    }
    staged.commit()?;
    Ok(RunOutcome {
        track,
        summary,
        warnings: design_warnings(input, opts),
    })
}

fn summarise(input: &RunInput, opts: &RunOptions, track: &Track, dir: &Path) -> Result<RunSummary> {
    let log = input.log;
    let t: Vec<f64> = track.rows.iter().map(|r| r.t_s).collect();
    let alpha: Vec<f64> = track.rows.iter().map(|r| r.alpha_deg).collect();
    let flagged = track.frames_flagged as f64 / track.frames.max(1) as f64;
    let mut cyc = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &opts.protocol,
        log.map(|l| &**l),
        &opts.thresholds,
        flagged,
    );
    if let Some(l) = log {
        silent_log(&mut cyc, l);
    }
    camera_verdict(&mut cyc, track.camera_check.as_ref());
    let sd: Vec<f64> = track.rows.iter().map(|r| r.alpha_sd_deg).collect();
    cyc.attach_sd(&t, &sd);
    let mut notes = source_notes(input, opts);
    notes.append(&mut cyc.segmentation.notes);
    cyc.segmentation.notes = notes;
    crate::io::write_table(&mut cyc.table(), dir, "cycles")?;
    // The track's provenance already holds the video, rig and calibration
    // with their hashes: add the voltage log rather than hash them again.
    let mut provenance = track.provenance.clone();
    provenance.inputs.extend(log.map(|l| l.input()));
    let summary = summary(
        input.spec,
        &cyc,
        track.frames,
        track.frames_flagged,
        opts.model.as_ref().map(|m| (&m.0, m.1)),
        phases_from(&cyc, log.map(|l| l.origin()), &opts.protocol_source),
        provenance,
    );
    crate::io::write_json(&crate::places::RunDir::new(dir).summary(), &summary)?;
    let title = format!(
        "{}: {} (margin {:.2}), {} cycles",
        input.spec.name,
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
    Ok(summary)
}

/// The camera check's verdict on a run: `unclear` when the camera moved
/// since its calibration, else a note that it held or why it was not
/// checked.
fn camera_verdict(cyc: &mut Cycles, check: Option<&crate::calibration::CameraCheck>) {
    let Some(c) = check else { return };
    match (c.moved(), &c.unchecked) {
        (Some(why), _) => cyc.set_unclear(why),
        (None, Some(why)) => cyc
            .segmentation
            .notes
            .push(format!("the camera was not checked against its calibration: {why}")),
        (None, None) => cyc.segmentation.notes.push(format!(
            "the camera is its calibration's: the reference board within {:.2} mm of its place (tolerance {:.2} mm)",
            c.offset_mm, c.tolerance_mm
        )),
    }
}

/// The notes a run's segmentation starts with: the protocol and where it
/// came from, and the voltage log.
fn source_notes(input: &RunInput, opts: &RunOptions) -> Vec<String> {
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
    if let Some(log) = &input.log {
        notes.push(format!("voltage log: {}", log.origin()));
    }
    notes
}

/// What a run's design means for the model join: none when unknown, an
/// extrapolation outside the model's range.
fn design_warnings(input: &RunInput, opts: &RunOptions) -> Vec<String> {
    if opts.model.is_none() {
        return Vec::new();
    }
    match &input.spec.design {
        None => vec![format!(
            "{}: the design (a, c, t_B) is not known (give --params, or params in the campaign file): measured and classified, without the model's prediction",
            input.spec.name
        )],
        Some(d) => d.range_warning().into_iter().collect(),
    }
}

/// What set a run's on-phases, in words: its voltage log, or the
/// angle's motion fitted with the protocol from `protocol_source`.
fn phases_from(cyc: &Cycles, voltage: Option<&Origin>, protocol_source: &str) -> String {
    match (cyc.segmentation.source.as_str(), voltage) {
        ("voltage log", Some(v)) => format!("voltage log {}", v.stored()),
        ("angle and protocol", _) => format!("the angle's motion and {protocol_source}"),
        _ => "nothing: no motion matching the protocol".into(),
    }
}

/// An unclear run whose voltage log records no activation says so.
fn silent_log(cyc: &mut Cycles, log: &Loaded<VoltageLog>) {
    if log.is_silent() && cyc.class == crate::protocol::Stability::Unclear {
        cyc.reason = format!(
            "the voltage log {} records no activation (both voltages zero throughout)",
            log.origin()
        );
    }
}

/// The run's summary: its cycles per side, and the model's prediction for
/// its parameters beside them (measured minus predicted on the plateau:
/// the model is quasi-static).
pub fn summary(
    run: &RunSpec,
    cycles: &Cycles,
    frames: usize,
    flagged: usize,
    model: Option<(&ModelParams, Preset)>,
    phases_from: String,
    provenance: crate::io::Provenance,
) -> RunSummary {
    let sides = crate::summary::Sides {
        left: cycles.side_stats(Side::Left),
        right: cycles.side_stats(Side::Right),
    };
    let design = run.design.as_ref();
    let model = model
        .zip(design)
        .map(|((mp, preset), params)| join_model(mp, preset, params, &sides));
    RunSummary {
        run: run.name.clone(),
        trial: run.trial,
        a_mm: design.map_or(f64::NAN, |d| d.a_mm),
        c_mm: design.map_or(f64::NAN, |d| d.c_mm),
        t_mm: design.map_or(f64::NAN, |d| d.t_mm),
        meta: run.meta.clone(),
        class: cycles.class,
        margin: cycles.margin,
        reason: cycles.reason.clone(),
        cycles: cycles.activations.len(),
        frames,
        frames_flagged: flagged,
        sides,
        segmentation: cycles.segmentation.clone(),
        phases_from,
        model,
        provenance,
    }
}

/// The model's prediction for `params` beside the run's figures: measured
/// minus predicted on the plateau and the held angle (`Sides::plateau`,
/// `Sides::held`), or why the model has none.
fn join_model(mp: &ModelParams, preset: Preset, params: &RunParams, sides: &Sides) -> ModelJoin {
    match crate::model::predict(mp, params) {
        Ok(p) => ModelJoin {
            preset,
            predicted_plateau_deg: p.peak_magnitude(),
            predicted_held_deg: p.held_magnitude(),
            predicted_class: Some(p.class),
            plateau_diff_deg: sides.plateau() - p.peak_magnitude(),
            held_diff_deg: sides.held() - p.held_magnitude(),
            error: None,
            parameters: *mp,
        },
        Err(e) => ModelJoin {
            preset,
            predicted_plateau_deg: f64::NAN,
            predicted_held_deg: f64::NAN,
            predicted_class: None,
            plateau_diff_deg: f64::NAN,
            held_diff_deg: f64::NAN,
            error: Some(e.to_string()),
            parameters: *mp,
        },
    }
}
