//! The arguments of `tracker synth`, and their validation into what to
//! synthesise.

use super::values::{count, one_or_range_within, two_counts, within};
use anyhow::{bail, Result};
use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use tracker::model::{Assignment, ModelParams};
use tracker::params::RunParams;
use tracker::protocol::{Protocol, Side};
use tracker::synth::{self, Effects, VideoFormat};

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Format {
    Mp4,
    Avi,
}

#[derive(Parser)]
pub(crate) struct SynthArgs {
    /// Campaign folder to write.
    pub(crate) out: PathBuf,
    /// Runs to render, by name (comma-separated), e.g. a15c18t135,a18c30t150.
    #[arg(long, value_delimiter = ',', conflicts_with = "campaign")]
    pub(crate) runs: Vec<RunParams>,
    /// Render all 32 runs of a campaign.
    #[arg(long)]
    pub(crate) campaign: bool,
    /// Camera preset.
    #[arg(long, value_enum, default_value = "720p")]
    pub(crate) preset: Preset,
    /// Frame rate of the run videos (frames per second).
    #[arg(long, default_value_t = 30.0, value_parser = within(1.0, 1000.0, " frames/s"))]
    pub(crate) fps: f64,
    /// Length of each run (s).
    #[arg(long, default_value_t = 26.0, conflicts_with = "periods", value_parser = within(0.1, 3600.0, " s"))]
    pub(crate) duration: f64,
    /// Length of each run in whole periods (two activations each) after
    /// its lead-in, plus half a second.
    #[arg(long, value_parser = count(1, 1000))]
    pub(crate) periods: Option<usize>,
    /// Idle lead-in before the first activation (s): one value, or MIN,MAX
    /// to draw one per run. Negative starts the video inside the protocol.
    #[arg(long, allow_hyphen_values = true, default_value = "1,3", value_parser = one_or_range_within(-3600.0, 3600.0, " s"))]
    pub(crate) leadin: (f64, f64),
    /// Which roll fires first: left, right, or random per run (recorded
    /// in truth/runs.csv).
    #[arg(long, value_enum, default_value = "random")]
    pub(crate) first: FirstSide,
    /// Protocol: seconds on per activation.
    #[arg(long, default_value_t = 2.0, value_parser = within(0.05, 3600.0, " s"))]
    pub(crate) on: f64,
    /// Protocol: seconds off between activations.
    #[arg(long, default_value_t = 4.0, value_parser = within(0.05, 3600.0, " s"))]
    pub(crate) off: f64,
    /// Where a run starts: natural (bi-stable designs held, others
    /// upright), rest, or held (bi-stable and latched designs held on the
    /// side opposite the first activation).
    #[arg(long, value_enum, default_value = "natural")]
    pub(crate) start: StartArg,
    /// Sensor noise, standard deviation in grey levels.
    #[arg(long, default_value_t = Effects::default().noise_sigma, value_parser = within(0.0, 100.0, " grey levels"))]
    pub(crate) noise: f64,
    /// Optical blur, Gaussian standard deviation in pixels.
    #[arg(long, default_value_t = Effects::default().blur_sigma, value_parser = within(0.0, 20.0, " px"))]
    pub(crate) blur: f64,
    /// Exposure time (s) over which motion blurs; 0 for none.
    #[arg(long, default_value_t = Effects::default().exposure_s, value_parser = within(0.0, 1.0, " s"))]
    pub(crate) exposure: f64,
    /// H.264 constant rate factor, 0 to 51 (MJPEG: quality crf/8).
    #[arg(long, default_value_t = Effects::default().crf, value_parser = clap::value_parser!(u32).range(0..=51))]
    pub(crate) crf: u32,
    /// No noise, blur, motion blur, and near-lossless compression.
    #[arg(long)]
    pub(crate) clean: bool,
    /// Run videos as H.264 MP4 or MJPEG AVI.
    #[arg(long, value_enum, default_value = "mp4")]
    pub(crate) format: Format,
    /// Calibration stills of the static rig.
    #[arg(long, value_parser = count(0, 1000), default_value_t = 4)]
    pub(crate) stills: usize,
    /// Frames of a single hand-held board.
    #[arg(long, value_parser = count(0, 1000), default_value_t = 20)]
    pub(crate) handheld: usize,
    /// Where each run's class, peak and held angle come from: the physics
    /// model (its parameters from --preset, --model-file and --set) or a
    /// table.
    #[arg(long, value_enum, default_value = "model")]
    pub(crate) responses: Responses,
    /// Response table (run,class,peak_deg,held_deg) for --responses table
    /// (default: datasets/synth_responses.csv, shipped).
    #[arg(long)]
    pub(crate) table: Option<PathBuf>,
    /// Cover the top plate's left dot for COUNT frames from FIRST: FIRST,COUNT.
    #[arg(long, value_parser = two_counts(10_000_000))]
    pub(crate) occlude: Option<(usize, usize)>,
    /// Seed of every random draw (lead-ins, sides, noise, poses).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Also render compliance runs (compliance/: the rope pulling the top
    /// plate out and back at 0 V, and a load-cell log) of these designs.
    #[arg(long, value_delimiter = ',', num_args = 0.., default_missing_value = "a18c18t140,a15c18t135")]
    pub(crate) compliance: Option<Vec<RunParams>>,
    /// Also write each run's capacitance log (capacitance/<run>.csv, for
    /// `tracker selfsense`), the truth in truth/selfsense.json.
    #[arg(long)]
    pub(crate) capacitance: bool,
    /// --responses model: the model's preset, calibrated or literal
    /// (`--preset` here is the camera's).
    #[arg(long, default_value = "calibrated")]
    pub(crate) model_preset: tracker::model::Preset,
    /// --responses model: override a model parameter, NAME=VALUE (SI
    /// units), repeatable; recorded in truth/model.toml.
    #[arg(long = "set")]
    pub(crate) sets: Vec<Assignment>,
    /// --responses model: TOML file of NAME = VALUE model parameters.
    #[arg(long)]
    pub(crate) model_file: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub(crate) enum StartArg {
    Natural,
    Rest,
    Held,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub(crate) enum Responses {
    Model,
    Table,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub(crate) enum Preset {
    #[value(name = "540p")]
    P540,
    #[value(name = "720p")]
    P720,
    #[value(name = "1080p")]
    P1080,
}

impl SynthArgs {
    /// What to synthesise.
    pub(crate) fn options(&self) -> Result<synth::Options> {
        let params: Vec<RunParams> = if self.campaign {
            RunParams::campaign()
        } else if self.runs.is_empty() {
            vec!["a15c18t135".parse()?, "a18c30t150".parse()?]
        } else {
            self.runs.clone()
        };
        // A run's files are named by its design: twice would write one
        // run's files over the other's.
        if let Some((i, p)) = params
            .iter()
            .enumerate()
            .find(|(i, p)| params[..*i].contains(p))
        {
            bail!(
                "--runs: {} is given twice (run {}); each design is one run of the synthetic campaign",
                p.name(),
                i + 1
            );
        }
        let model =
            ModelParams::compose(self.model_preset, self.model_file.as_deref(), &self.sets)?
                .into_inner();
        let model_given = !self.sets.is_empty() || self.model_file.is_some();
        if model_given && (self.responses == Responses::Table || self.table.is_some()) {
            bail!("--set and --model-file choose the model of --responses model; the responses here come from a table");
        }
        let from = match (self.responses, &self.table) {
            (Responses::Model, None) => synth::Responses::Model(model),
            (_, table) => synth::Responses::Table(table.clone()),
        };
        Ok(synth::Options {
            out: self.out.clone(),
            runs: synth::run_specs(&params, &from)?,
            size: match self.preset {
                Preset::P540 => synth::CameraSize::P540,
                Preset::P720 => synth::CameraSize::P720,
                Preset::P1080 => synth::CameraSize::P1080,
            },
            fps: self.fps,
            length: match self.periods {
                Some(n) => synth::Length::Periods(n),
                None => synth::Length::Seconds(self.duration),
            },
            protocol: Protocol {
                on_s: self.on,
                off_s: self.off,
                first: self.first.side(),
                ..Protocol::default()
            },
            leadin_s: self.leadin,
            start: match self.start {
                StartArg::Natural => synth::StartRule::Natural,
                StartArg::Rest => synth::StartRule::Rest,
                StartArg::Held => synth::StartRule::Held,
            },
            effects: self.effects(),
            format: match self.format {
                Format::Mp4 => VideoFormat::Mp4,
                Format::Avi => VideoFormat::Avi,
            },
            stills: self.stills,
            handheld: self.handheld,
            seed: self.seed,
            occlude: self.occlude,
            model: matches!(from, synth::Responses::Model(_)).then_some(model),
            compliance: self.compliance.clone().unwrap_or_default(),
            capacitance: self.capacitance,
        })
    }

    /// The camera's effects: `--clean`, else the flags.
    fn effects(&self) -> Effects {
        if self.clean {
            Effects::clean()
        } else {
            Effects {
                noise_sigma: self.noise,
                blur_sigma: self.blur,
                exposure_s: self.exposure,
                crf: self.crf,
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub(crate) enum FirstSide {
    Left,
    Right,
    /// (synth only) drawn per run.
    Random,
}

impl FirstSide {
    pub(crate) fn side(self) -> Option<Side> {
        match self {
            FirstSide::Left => Some(Side::Left),
            FirstSide::Right => Some(Side::Right),
            FirstSide::Random => None,
        }
    }
}
