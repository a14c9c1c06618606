//! The arguments validated into the library's options (the `HiArgs` of
//! ripgrep's shape): each `*Args` knows how to build what its command runs.

use super::lowargs::{
    AnalyseArgs, BatchArgs, CalibrateArgs, ComplianceArgs, LiveArgs, RunArgs, SetupFlags,
};
use super::synth::FirstSide;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tracker::calibration::CameraFile;
use tracker::cycles::VoltageLog;
use tracker::io::{Loaded, Opened};
use tracker::live::FrameSource;
use tracker::params::RunId;
use tracker::pipeline::{RunInput, RunOptions, RunSpec};
use tracker::places::{CampaignDir, LogKind, SetupFile};
use tracker::protocol::Protocol;
use tracker::rig::Rig;
use tracker::tracking::Setup;

/// The camera and rig files a video is measured with, found.
pub(crate) struct SetupFiles {
    pub(crate) calib: PathBuf,
    pub(crate) rig: PathBuf,
}

impl SetupFlags {
    /// `--calib` and `--rig`, else the files of the campaign folder the
    /// video is in (`camera.yml`, `rig.toml`, or the same in its
    /// `calibration/`), else `calibration/` in the working folder.
    pub(crate) fn files(&self, video: Option<&Path>) -> SetupFiles {
        let find = |given: &Option<PathBuf>, file: SetupFile| -> PathBuf {
            if let Some(p) = given {
                return p.clone();
            }
            let campaign = video
                .filter(|v| v.as_os_str() != "-" && !v.starts_with("/dev"))
                .map(CampaignDir::of_video);
            campaign
                .iter()
                .flat_map(|c| c.setup_candidates(file))
                .find(|p| tracker::io::present(p))
                .unwrap_or_else(|| CampaignDir::new("").setup_file(file))
        };
        SetupFiles {
            calib: find(&self.calib, SetupFile::Camera),
            rig: find(&self.rig, SetupFile::Rig),
        }
    }
}

/// The camera and the rig, loaded, and what loading the camera file
/// warned of (its JSON twin left out).
pub(crate) struct LoadedSetup {
    pub(crate) cam: Loaded<CameraFile>,
    pub(crate) rig: Loaded<Rig>,
    pub(crate) warnings: Vec<String>,
}

impl SetupFiles {
    /// The camera and rig files loaded (each error names its file).
    pub(crate) fn load(&self) -> Result<LoadedSetup> {
        let (cam, warnings) = CameraFile::load_with_notes(&self.calib)?;
        Ok(LoadedSetup {
            cam,
            rig: Rig::load(&self.rig)?,
            warnings,
        })
    }
}

impl LoadedSetup {
    pub(crate) fn setup(&self) -> Setup<'_> {
        Setup {
            cam: &self.cam,
            rig: &self.rig,
        }
    }
}

/// `tracker analyse` as asked: the run, its camera, rig and voltage log
/// loaded, its options, where its results go, and what to tell the user
/// before it starts.
pub(crate) struct AnalysePlan {
    pub(crate) spec: RunSpec,
    pub(crate) setup: LoadedSetup,
    pub(crate) log: Option<Loaded<VoltageLog>>,
    pub(crate) opts: RunOptions,
    pub(crate) out: PathBuf,
    pub(crate) replace_other: bool,
    /// `--overlay`: the largest top-plate residual drawn as measured (mm).
    pub(crate) overlay: Option<f64>,
    /// Where an input was found when it was not given.
    pub(crate) notes: Vec<String>,
}

impl AnalysePlan {
    /// The run's inputs for `pipeline::process_run`.
    pub(crate) fn input(&self) -> RunInput<'_> {
        RunInput {
            spec: &self.spec,
            setup: self.setup.setup(),
            log: self.log.as_ref(),
            replace_other: self.replace_other,
        }
    }
}

/// `tracker calibrate` as asked: the frames, the rig loaded, how to
/// calibrate, the camera file to write.
pub(crate) struct CalibratePlan {
    pub(crate) input: PathBuf,
    pub(crate) rig: Loaded<Rig>,
    pub(crate) job: tracker::pipeline::CalibrationJob,
    pub(crate) out: PathBuf,
}

/// `tracker compliance` as asked: the run's inputs (its camera and rig
/// loaded), the tracking and the model it is compared with, where its
/// results go, and what to warn of before it starts.
pub(crate) struct CompliancePlan<'a> {
    args: &'a ComplianceArgs,
    pub(crate) setup: LoadedSetup,
    log: PathBuf,
    replace_other: bool,
    pub(crate) tracking: tracker::tracking::Options,
    pub(crate) model: Option<tracker::model::ModelParams>,
    pub(crate) out: PathBuf,
    pub(crate) warnings: Vec<String>,
}

impl CompliancePlan<'_> {
    /// The run's inputs for `pipeline::process_compliance`.
    pub(crate) fn input(&self) -> tracker::pipeline::ComplianceInput<'_> {
        self.args
            .input(self.setup.setup(), (self.log.clone(), self.replace_other))
    }
}

impl CalibrateArgs {
    /// The calibration as asked, its rig loaded (`job`).
    pub(crate) fn plan(&self) -> Result<CalibratePlan> {
        Ok(CalibratePlan {
            input: self.input.clone(),
            rig: Rig::load(&self.rig)?,
            job: self.job()?,
            out: self.out.clone(),
        })
    }

    /// How to calibrate: the lens model, fixed intrinsics, corner
    /// refinement, which frames of a video.
    fn job(&self) -> Result<tracker::pipeline::CalibrationJob> {
        use tracker::calibration::{Options, Refine};
        let fixed = match &self.intrinsics {
            Some(p) => Some(
                CameraFile::load(p)
                    .with_context(|| format!("loading intrinsics {}", p.display()))?
                    .map(|c| c.lens()),
            ),
            None => None,
        };
        Ok(tracker::pipeline::CalibrationJob {
            options: Options {
                model: self.model,
                fixed,
                drop_ratio: self.drop_ratio,
            },
            refine: Refine {
                half_window: self.subpix_window,
                model_fit: !self.subpix_only,
                ..Default::default()
            },
            every: self.every,
            replace_plane: self.force,
        })
    }
}

impl RunArgs {
    /// The per-run options of `analyse` (and `batch`). The protocol: the
    /// flags over the protocol file (`file`, if any) over the rig's
    /// standard protocol.
    pub(crate) fn options(&self, file: Option<&Path>) -> Result<tracker::pipeline::RunOptions> {
        let (base, from) = match file {
            Some(f) => (Protocol::load(f)?, f.display().to_string()),
            None => (Protocol::default(), "the standard protocol".to_string()),
        };
        if self.first == Some(FirstSide::Random) {
            bail!("--first: left or right (random is for synth)");
        }
        let protocol = Protocol {
            on_s: self.on.unwrap_or(base.on_s),
            off_s: self.off.unwrap_or(base.off_s),
            first: self.first.map(|f| f.side()).unwrap_or(base.first),
            ..base
        };
        let flags: Vec<&str> = [
            (self.on.is_some(), "--on"),
            (self.off.is_some(), "--off"),
            (self.first.is_some(), "--first"),
        ]
        .iter()
        .filter(|x| x.0)
        .map(|x| x.1)
        .collect();
        let protocol_source = if flags.is_empty() {
            from
        } else {
            format!("{} over {from}", flags.join(", "))
        };
        let thresholds = tracker::cycles::Thresholds {
            returns_below: self.returns_below,
            stays_above: self.stays_above,
            ..Default::default()
        };
        thresholds
            .validate()
            .context("--returns-below and --stays-above")?;
        Ok(tracker::pipeline::RunOptions {
            tracking: tracker::tracking::Options {
                max_residual_mm: self.flagging.max_residual,
                stills_fps: self.fps,
                ..Default::default()
            },
            protocol,
            protocol_source,
            thresholds,
            voltage_columns: self.voltage_columns.clone(),
            model: Some((self.model.params()?.into_inner(), self.model.preset)),
        })
    }
}

impl AnalyseArgs {
    /// The run as asked, every input loaded: the run's name (the video's
    /// stem), its design and trial (`--params`, or the file name's; none
    /// when neither says: analysed without the model join), the camera
    /// and rig, the protocol (`--protocol`, else the campaign's), the
    /// voltage log (`--voltage`, none with `--no-voltage`, else the
    /// campaign layout's, said in a note).
    pub(crate) fn plan(&self) -> Result<AnalysePlan> {
        let name = tracker::params::run_name(&self.video)?;
        let id = self.params.or_else(|| RunId::from_file_name(&self.video));
        let setup = self.setup.files(Some(&self.video)).load()?;
        let protocol_file = self
            .protocol
            .clone()
            .or_else(|| CampaignDir::protocol_of(&self.video));
        let opts = self.run.options(protocol_file.as_deref())?;
        let mut notes = Vec::new();
        let voltage = match (&self.voltage, self.no_voltage) {
            (_, true) => None,
            (Some(v), false) => Some(v.clone()),
            (None, false) => {
                let run = id.map(|r| r.name());
                let found = CampaignDir::of_video(&self.video).log_of(
                    LogKind::Voltage,
                    &self.video,
                    run.as_deref(),
                );
                notes.extend(found.as_ref().map(|v| format!(
                    "analyse: using the voltage log {} (found beside the runs; --no-voltage to ignore it)",
                    v.display()
                )));
                found
            }
        };
        let spec = RunSpec {
            name,
            design: id.map(|i| i.params),
            trial: id.map_or(1, |i| i.trial),
            meta: Default::default(),
            video: Opened::file(&self.video),
            voltage,
        };
        Ok(AnalysePlan {
            log: spec.log(&opts.voltage_columns)?,
            spec,
            setup,
            opts,
            out: self.out.clone(),
            replace_other: self.force,
            overlay: self.overlay.then_some(self.run.flagging.max_residual),
            notes,
        })
    }
}

impl BatchArgs {
    /// The whole batch: the campaign, its files, the runs' options (the
    /// protocol from `--protocol`, else the campaign's protocol file).
    pub(crate) fn request(&self) -> Result<tracker::batch::BatchRequest> {
        let protocol_file = self
            .protocol
            .clone()
            .or_else(|| CampaignDir::of(&self.campaign).protocol());
        Ok(tracker::batch::BatchRequest {
            campaign: self.campaign.clone(),
            rig: self.rig.clone(),
            calib: self.calib.clone(),
            options: tracker::batch::CampaignOptions {
                out: self
                    .out
                    .clone()
                    .unwrap_or_else(|| CampaignDir::of(&self.campaign).root().join("results")),
                jobs: self.jobs,
                force: self.force,
                shard: self.shard,
                run: self.run.options(protocol_file.as_deref())?,
            },
            model: self.run.model.params()?.into_inner(),
        })
    }
}

impl ComplianceArgs {
    /// The load cell's log (`--load-cell`, or the old `--force LOG` with a
    /// warning) and whether results of another video may be replaced.
    fn log_and_replace(&self) -> Result<(PathBuf, bool, Option<String>)> {
        match (&self.load_cell, &self.force) {
            (Some(log), Some(Some(old))) => bail!(
                "--force {}: --force takes no file now; the load-cell log is --load-cell {} (give --force alone to replace results)",
                old.display(),
                log.display()
            ),
            (Some(log), force) => Ok((log.clone(), force.is_some(), None)),
            (None, Some(Some(old))) => Ok((
                old.clone(),
                false,
                Some(format!(
                    "--force {} is the old spelling of --load-cell {}; it goes in the next release (--force alone now replaces results)",
                    old.display(),
                    old.display()
                )),
            )),
            (None, _) => bail!("the load cell's log is missing: give --load-cell LOG"),
        }
    }

    /// The compliance run: its video, the load cell's log and columns,
    /// the design (`--params`, else the file name's), the clock, whether
    /// another video's results may be replaced.
    fn input<'a>(
        &'a self,
        setup: tracker::tracking::Setup<'a>,
        (log, replace_other): (PathBuf, bool),
    ) -> tracker::pipeline::ComplianceInput<'a> {
        use tracker::compliance::{ClockSource, LogColumns};
        tracker::pipeline::ComplianceInput {
            video: tracker::io::Opened::file(&self.video),
            log,
            replace_other,
            columns: LogColumns {
                time: self.force_columns.0.clone(),
                force: self.force_columns.1.clone(),
                trigger: self
                    .trigger_column
                    .clone()
                    .unwrap_or_else(|| "trigger".into()),
                trigger_required: self.trigger_column.is_some(),
                unit: self
                    .force_unit
                    .unwrap_or(tracker::compliance::ForceUnit::Newton),
                unit_stated: self.force_unit.is_some(),
            },
            setup,
            params: self
                .params
                .map(|id| id.params)
                .or_else(|| RunId::from_file_name(&self.video).map(|id| id.params)),
            clock: match self.offset {
                Some(s) => ClockSource::Given(s),
                None => ClockSource::Record,
            },
        }
    }

    /// The run as asked: its camera and rig loaded (their warnings, and
    /// the old spelling of `--load-cell`, to say), the load cell's log,
    /// the tracking's flagging, the model.
    pub(crate) fn plan(&self) -> Result<CompliancePlan<'_>> {
        let setup = self.setup.files(Some(&self.video)).load()?;
        let mut warnings = setup.warnings.clone();
        let model = self.model_params()?;
        let (log, replace_other, deprecated) = self.log_and_replace()?;
        warnings.extend(deprecated);
        Ok(CompliancePlan {
            args: self,
            setup,
            log,
            replace_other,
            tracking: tracker::tracking::Options {
                max_residual_mm: self.flagging.max_residual,
                ..Default::default()
            },
            model,
            out: self.out.clone(),
            warnings,
        })
    }

    /// The model the stiffness is compared with; none with `--no-model`.
    fn model_params(&self) -> Result<Option<tracker::model::ModelParams>> {
        if self.no_model {
            return Ok(None);
        }
        Ok(Some(self.model.params()?.into_inner()))
    }
}

impl LiveArgs {
    /// Where the frames come from: `-`, a camera under /dev, else a file.
    pub(crate) fn frame_source(&self) -> Result<FrameSource> {
        let Some(source) = self.source.clone() else {
            bail!("a frame source is needed without --capacitance");
        };
        let on_file = self.exposure_us.is_some() || self.gain.is_some();
        if source.as_os_str() == "-" {
            let Some(size) = self.size else {
                bail!("frames from stdin need --size WIDTHxHEIGHT (and --fps)");
            };
            if on_file {
                bail!("--exposure-us and --gain set a V4L2 camera's controls, not stdin's");
            }
            return Ok(FrameSource::Stdin {
                size,
                fps: self.fps,
                pix: self.pix.into(),
            });
        }
        if source.starts_with("/dev") {
            let Some(size) = self.size else {
                bail!(
                    "{}: a camera needs --size WIDTHxHEIGHT (and --fps)",
                    source.display()
                );
            };
            return Ok(FrameSource::Camera {
                device: source,
                size,
                fps: self.fps,
                exposure_us: self.exposure_us,
                gain: self.gain,
            });
        }
        if on_file {
            bail!(
                "{}: --exposure-us and --gain set a V4L2 camera's controls, not a file's",
                source.display()
            );
        }
        Ok(FrameSource::File {
            path: source,
            fps: self.fps,
            realtime: self.realtime.then_some(self.speed),
        })
    }
}
