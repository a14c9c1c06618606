//! The arguments validated into the library's options (the `HiArgs` of
//! ripgrep's shape): each `*Args` knows how to build what its command runs.

use super::lowargs::{
    AnalyseArgs, BatchArgs, CalibrateArgs, ComplianceArgs, LiveArgs, RunArgs, Setup,
};
use super::synth::FirstSide;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tracker::live::FrameSource;
use tracker::params::RunId;
use tracker::protocol::Protocol;

/// The camera and rig files a video is measured with, found.
pub(crate) struct SetupFiles {
    pub(crate) calib: PathBuf,
    pub(crate) rig: PathBuf,
}

impl Setup {
    /// `--calib` and `--rig`, else the files of the campaign folder the
    /// video is in (`camera.yml`, `rig.toml`, or the same in its
    /// `calibration/`), else `calibration/` in the working folder.
    pub(crate) fn files(&self, video: Option<&Path>) -> SetupFiles {
        let find = |given: &Option<PathBuf>, name: &str| -> PathBuf {
            if let Some(p) = given {
                return p.clone();
            }
            let campaign = video
                .filter(|v| v.as_os_str() != "-" && !v.starts_with("/dev"))
                .map(tracker::batch::campaign_of);
            campaign
                .iter()
                .flat_map(|c| [c.join(name), c.join("calibration").join(name)])
                .find(|p| tracker::io::present(p))
                .unwrap_or_else(|| Path::new("calibration").join(name))
        };
        SetupFiles {
            calib: find(&self.calib, "camera.yml"),
            rig: find(&self.rig, "rig.toml"),
        }
    }
}

impl CalibrateArgs {
    /// How to calibrate: the lens model, fixed intrinsics, corner
    /// refinement, which frames of a video.
    pub(crate) fn job(&self) -> Result<tracker::pipeline::CalibrationJob> {
        use tracker::calibration::{CameraFile, Options, Refine};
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
    /// The run's design and trial: `--params`, or the file name's; none
    /// when neither says (the run is analysed without the model join).
    pub(crate) fn run_id(&self) -> Option<RunId> {
        self.params.or_else(|| RunId::from_file_name(&self.video))
    }

    /// The voltage log: `--voltage`, none with `--no-voltage`, else the
    /// campaign layout's (and whether it was found there).
    pub(crate) fn voltage_log(&self, run: Option<&RunId>) -> (Option<PathBuf>, bool) {
        if self.no_voltage {
            (None, false)
        } else if let Some(v) = &self.voltage {
            (Some(v.clone()), false)
        } else {
            let found = tracker::batch::voltage_log_beside(&self.video, run);
            let beside = found.is_some();
            (found, beside)
        }
    }
}

impl BatchArgs {
    /// The whole batch: the campaign, its files, the runs' options (the
    /// protocol from `--protocol`, else the campaign's protocol file).
    pub(crate) fn request(&self) -> Result<tracker::batch::BatchRequest> {
        let protocol_file = self
            .protocol
            .clone()
            .or_else(|| Protocol::file_for_campaign(&self.campaign));
        Ok(tracker::batch::BatchRequest {
            campaign: self.campaign.clone(),
            rig: self.rig.clone(),
            calib: self.calib.clone(),
            options: tracker::batch::CampaignOptions {
                out: self.out.clone().unwrap_or_else(|| {
                    tracker::batch::campaign_folder(&self.campaign).join("results")
                }),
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
    pub(crate) fn log_and_replace(&self) -> Result<(PathBuf, bool, Option<String>)> {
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
    pub(crate) fn input<'a>(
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

    /// The model the stiffness is compared with; none with `--no-model`.
    pub(crate) fn model_params(&self) -> Result<Option<tracker::model::ModelParams>> {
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
