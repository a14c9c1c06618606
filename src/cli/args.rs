//! The arguments as given (clap's derive structs, the `LowArgs` of
//! ripgrep's shape), and their validation into the library's options (the
//! `HiArgs`): each `*Args` knows how to build what its command runs.

pub(super) use super::model_args::*;
pub(super) use super::synth_args::*;
use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use tracker::protocol::Protocol;

#[derive(Parser)]
#[command(
    name = "tracker",
    version,
    about = "Calibrated bending angles of soft-robot T-platforms from video"
)]
pub(super) struct Cli {
    /// Print no progress bars or log lines; results and warnings are still
    /// printed (results on stdout, warnings on stderr).
    #[arg(long, short, global = true)]
    pub(super) quiet: bool,
    #[command(subcommand)]
    pub(super) command: Command,
}

#[derive(Subcommand)]
pub(super) enum Command {
    /// Render a synthetic rig with exact ground truth into a campaign folder.
    Synth(SynthArgs),
    /// Calibrate the camera from chessboard frames and fix the motion plane.
    Calibrate(CalibrateArgs),
    /// Measure the top plate's pose and bending angle in every frame of a run.
    Analyse(AnalyseArgs),
    /// Benchmark: analyse throughput against decode-only on one synthetic
    /// run, and the model grid's time.
    Bench(BenchArgs),
    /// The quasi-static physics model: one design, a grid, or the best design.
    Model(ModelArgs),
    /// Reprocess a whole campaign: calibrate once, analyse every run in
    /// parallel (resumably), and build the campaign's table, figures and report.
    Batch(BatchArgs),
    /// Build the campaign's table, figures and report from per-run outputs
    /// (after sharded batches).
    Merge(MergeArgs),
    /// The tracker as a real-time angle sensor: frames from stdin or a
    /// video, one line per frame on stdout (and UDP).
    Live(LiveArgs),
    /// The compliance experiment: moment against angle from a video and a
    /// load cell's log, with the stiffness per region (and the model's).
    Compliance(ComplianceArgs),
    /// Inspect one frame: every dark blob considered, the markers found, and
    /// why the others were not taken (a PNG and a table).
    Inspect(InspectArgs),
    /// Draw a finished run's measurements on its video: <dir>/overlay.mp4.
    Overlay(OverlayArgs),
    /// Write each board of a rig file as a printable page at true scale
    /// (SVG and PDF, with a 50 mm scale bar to check the printer).
    Boards(BoardsArgs),
    /// Print a shell completion script: `tracker completions bash >
    /// ~/.local/share/bash-completion/completions/tracker`.
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}

#[derive(Parser)]
pub(super) struct BoardsArgs {
    /// Rig file whose boards to print.
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// Folder for `<board>.svg` and `<board>.pdf`.
    #[arg(long, default_value = "calibration/boards")]
    pub(super) out: PathBuf,
    /// Paper: a4, a3 or letter (a board is turned to landscape if it fits
    /// only so).
    #[arg(long, default_value = "a4")]
    pub(super) paper: String,
}

#[derive(Parser)]
pub(super) struct BenchArgs {
    /// Folder with (or for) the synthetic bench run; a temporary one if not given.
    #[arg(long)]
    pub(super) dir: Option<PathBuf>,
    /// Length of the 720p bench run (s); the 1080p one is a third as long.
    #[arg(long, default_value_t = 26.0)]
    pub(super) duration: f64,
    /// Alternating rounds of decode-only and analyse; the best of each counts.
    #[arg(long, default_value_t = 3)]
    pub(super) rounds: usize,
    /// Also time a batch over this campaign folder against the sum of its
    /// runs' decode-only times (the ceiling).
    #[arg(long)]
    pub(super) campaign: Option<PathBuf>,
    /// Also run `tracker live` on the 720p run played at 30 and 120
    /// frames/s: latency p50, p99, max and drops.
    #[arg(long)]
    pub(super) live: bool,
}

#[derive(Parser)]
pub(super) struct AnalyseArgs {
    /// Run video (MP4/H.264, AVI/MJPEG) or folder of frames.
    pub(super) video: PathBuf,
    /// Run parameters such as a15c18t135 (default: from the file name).
    #[arg(long)]
    pub(super) params: Option<String>,
    /// Camera file from `tracker calibrate`.
    #[arg(long, default_value = "calibration/camera.yml")]
    pub(super) calib: PathBuf,
    /// Rig file with the plate markers.
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// Results folder; the run's outputs go into <out>/<run>/.
    #[arg(long, default_value = "results")]
    pub(super) out: PathBuf,
    /// The amplifier's voltage log (CSV). Default: ../voltage/<run>.csv
    /// beside the video's folder (the campaign layout) when it is there;
    /// without a log the on-phases are found from the angle's motion and
    /// the protocol.
    #[arg(long, conflicts_with = "no_voltage")]
    pub(super) voltage: Option<PathBuf>,
    /// Ignore any voltage log: on-phases from the motion alone.
    #[arg(long)]
    pub(super) no_voltage: bool,
    /// Protocol file (on_s, off_s, first, voltage_v). Default:
    /// protocol.toml beside the video, else ../calibration/protocol.toml.
    #[arg(long)]
    pub(super) protocol: Option<PathBuf>,
    /// Also write <out>/<run>/overlay.mp4: every frame with what was
    /// measured drawn on it (costs a second decode and an H.264 encode).
    #[arg(long)]
    pub(super) overlay: bool,
    #[command(flatten)]
    pub(super) run: RunArgs,
}

#[derive(Parser)]
pub(super) struct ComplianceArgs {
    /// The compliance run's video (the rope pulling the top plate at 0 V).
    pub(super) video: PathBuf,
    /// The load cell's log (CSV): time and rope force.
    #[arg(long)]
    pub(super) force: PathBuf,
    /// Column names of the log: time (s), force (N).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 2,
        default_value = "t_s,force_N"
    )]
    pub(super) force_columns: Vec<String>,
    /// Run parameters such as a18c24t140 for the model's stiffness
    /// (default: from the file name; none if it does not name them).
    #[arg(long)]
    pub(super) params: Option<String>,
    /// Camera file from `tracker calibrate`.
    #[arg(long, default_value = "calibration/camera.yml")]
    pub(super) calib: PathBuf,
    /// Rig file with the plate markers and the [rope] table.
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// Results folder; the outputs go into <out>/<run>/.
    #[arg(long, default_value = "results/compliance")]
    pub(super) out: PathBuf,
    /// Flag frames whose top-plate fit residual exceeds this (mm).
    #[arg(long, default_value_t = 0.3)]
    pub(super) max_residual: f64,
    /// Leave the model out.
    #[arg(long)]
    pub(super) no_model: bool,
    #[command(flatten)]
    pub(super) model: ModelCommon,
}

#[derive(Parser)]
pub(super) struct LiveArgs {
    /// `-` for raw frames on stdin (`--size`, `--fps`, `--pix`), a video
    /// file, or a V4L2 camera `/dev/videoN` (built with `--features v4l`;
    /// `--size`, `--fps`, `--exposure-us`, `--gain`).
    pub(super) source: PathBuf,
    /// Frame size of stdin's raw frames: WIDTHxHEIGHT (px).
    #[arg(long)]
    pub(super) size: Option<String>,
    /// Frame rate of stdin's frames (frames/s); their times are frame / fps.
    #[arg(long, default_value_t = 30.0)]
    pub(super) fps: f64,
    /// Pixel layout of stdin's frames: gray (one byte a pixel) or yuv420p
    /// (the luma plane is used).
    #[arg(long, default_value = "gray")]
    pub(super) pix: String,
    /// A V4L2 camera (`/dev/videoN`, built with `--features v4l`): lock
    /// its exposure at this many microseconds (automatic exposure moves
    /// the markers' contrast).
    #[arg(long)]
    pub(super) exposure_us: Option<u32>,
    /// A V4L2 camera: lock its gain at this value (automatic gain off).
    #[arg(long)]
    pub(super) gain: Option<i32>,
    /// Play a video file at its own frame rate (frames that arrive while
    /// one is processed are dropped, as from a camera).
    #[arg(long)]
    pub(super) realtime: bool,
    /// With --realtime, play the file this many times faster than its own
    /// frame rate (4: a 30 frames/s file arrives at 120 frames/s); the
    /// lines keep the file's times.
    #[arg(long, default_value_t = 1.0)]
    pub(super) speed: f64,
    /// JSON lines instead of CSV.
    #[arg(long)]
    pub(super) json: bool,
    /// Also send each line as a UDP datagram to HOST:PORT.
    #[arg(long)]
    pub(super) udp: Option<String>,
    /// Folder to save the angle series in (angles.parquet, angles.csv).
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Camera file from `tracker calibrate`.
    #[arg(long, default_value = "calibration/camera.yml")]
    pub(super) calib: PathBuf,
    /// Rig file with the plate markers.
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// Flag frames whose top-plate fit residual exceeds this (mm).
    #[arg(long, default_value_t = 0.3)]
    pub(super) max_residual: f64,
}

#[derive(Parser)]
pub(super) struct InspectArgs {
    /// Run video or folder of frames.
    pub(super) video: PathBuf,
    /// The frame's index (from 0, in decoding order, as in angles.csv).
    #[arg(long, conflicts_with = "t", required_unless_present = "t")]
    pub(super) frame: Option<usize>,
    /// The first frame at or after this time (s).
    #[arg(long)]
    pub(super) t: Option<f64>,
    /// Camera file from `tracker calibrate`.
    #[arg(long, default_value = "calibration/camera.yml")]
    pub(super) calib: PathBuf,
    /// Rig file with the plate markers.
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// The PNG to write (default: inspect-<frame>.png beside the current folder).
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 30.0)]
    pub(super) fps: f64,
}

#[derive(Parser)]
pub(super) struct OverlayArgs {
    /// A finished run's results folder (<out>/<run>/ of `tracker analyse`).
    pub(super) dir: PathBuf,
    /// The run's video (default: the one its track.json names).
    #[arg(long)]
    pub(super) video: Option<PathBuf>,
    /// Camera file (default: the one its track.json names).
    #[arg(long)]
    pub(super) calib: Option<PathBuf>,
    /// The flagging threshold the run was analysed with (mm), for the
    /// flags' reasons.
    #[arg(long, default_value_t = 0.3)]
    pub(super) max_residual: f64,
}

/// What every run's analysis takes besides its files.
#[derive(Parser, Clone)]
pub(super) struct RunArgs {
    /// Flag frames whose top-plate fit residual exceeds this (mm).
    #[arg(long, default_value_t = 0.3)]
    pub(super) max_residual: f64,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 30.0)]
    pub(super) fps: f64,
    /// Column names of the voltage log: time, left, right.
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1..=3,
        default_value = "t_s,v_left_V,v_right_V"
    )]
    pub(super) voltage_columns: Vec<String>,
    /// Protocol: seconds on per activation (default: the protocol file's,
    /// else RIG.md's 2 s).
    #[arg(long)]
    pub(super) on: Option<f64>,
    /// Protocol: seconds off between activations (default: the protocol
    /// file's, else RIG.md's 4 s).
    #[arg(long)]
    pub(super) off: Option<f64>,
    /// Protocol: the side of the first activation that starts in the video,
    /// when known (default: the protocol file's, else fitted).
    #[arg(long, value_enum)]
    pub(super) first: Option<FirstSide>,
    /// Classification: retained fraction below which an activation returns to rest.
    #[arg(long, default_value_t = 0.2)]
    pub(super) returns_below: f64,
    /// Classification: retained fraction above which an activation stays.
    #[arg(long, default_value_t = 0.2)]
    pub(super) stays_above: f64,
    /// Model parameters joined with the measurement.
    #[command(flatten)]
    pub(super) model: ModelCommon,
}

#[derive(Parser)]
pub(super) struct BatchArgs {
    /// Campaign folder (calibration/, runs/<run>.mp4|avi, voltage/<run>.csv),
    /// or a campaign file (TOML) for another layout.
    pub(super) campaign: PathBuf,
    /// Rig file (default: <campaign>/calibration/rig.toml).
    #[arg(long)]
    pub(super) rig: Option<PathBuf>,
    /// Camera file (default: <campaign>/calibration/camera.yml if there,
    /// else calibrate from calibration/frames, with the lens from
    /// calibration/handheld when there).
    #[arg(long)]
    pub(super) calib: Option<PathBuf>,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub(super) out: PathBuf,
    /// Runs at a time (default: the number of cores).
    #[arg(long)]
    pub(super) jobs: Option<usize>,
    /// Redo runs whose outputs are up to date.
    #[arg(long)]
    pub(super) force: bool,
    /// Process every N-th run starting at I (0-based): I/N.
    #[arg(long)]
    pub(super) shard: Option<String>,
    /// Protocol file (default: <campaign>/calibration/protocol.toml, else
    /// <campaign>/runs/protocol.toml).
    #[arg(long)]
    pub(super) protocol: Option<PathBuf>,
    #[command(flatten)]
    pub(super) run: RunArgs,
}

#[derive(Parser)]
pub(super) struct MergeArgs {
    /// Results folder of one or more (sharded) batches.
    pub(super) out: PathBuf,
    #[command(flatten)]
    pub(super) model: ModelCommon,
}

#[derive(Parser)]
pub(super) struct CalibrateArgs {
    /// Folder of PNG/JPEG frames, or a video (then every --every-th frame).
    pub(super) input: PathBuf,
    /// Rig file describing the boards (and markers).
    #[arg(long, default_value = "calibration/rig.toml")]
    pub(super) rig: PathBuf,
    /// Camera file to write (OpenCV FileStorage YAML; a .json twin beside it).
    #[arg(long, default_value = "calibration/camera.yml")]
    pub(super) out: PathBuf,
    /// Use every N-th frame of a video.
    #[arg(long, default_value_t = 10)]
    pub(super) every: usize,
    /// Lens model: auto, minimal, reduced, no-k3, full, rational.
    #[arg(long, default_value = "auto")]
    pub(super) model: String,
    /// Hold these intrinsics fixed (a camera file from a hand-held session)
    /// and only fix the motion plane.
    #[arg(long)]
    pub(super) intrinsics: Option<PathBuf>,
    /// Drop views whose RMS exceeds this multiple of the median.
    #[arg(long, default_value_t = 3.0)]
    pub(super) drop_ratio: f64,
    /// Half window of the sub-pixel corner search (default: a third of the
    /// corner spacing).
    #[arg(long)]
    pub(super) subpix_window: Option<i32>,
    /// Keep cornerSubPix's corners as they are (OpenCV's own protocol),
    /// without the X-junction fit that follows it by default.
    #[arg(long)]
    pub(super) subpix_only: bool,
}

impl CalibrateArgs {
    /// How to calibrate: the lens model, fixed intrinsics, corner
    /// refinement, which frames of a video.
    pub(super) fn job(&self) -> Result<tracker::pipeline::CalibrationJob> {
        use tracker::calibration::{CameraFile, LensModel, Options, Refine};
        if self.every == 0 {
            bail!("--every must be at least 1");
        }
        if !(self.drop_ratio.is_finite() && self.drop_ratio > 1.0) {
            bail!(
                "--drop-ratio must be a number above 1 (a multiple of the median view RMS), not {}",
                self.drop_ratio
            );
        }
        let fixed = match &self.intrinsics {
            Some(p) => Some(
                CameraFile::load(p)
                    .with_context(|| format!("loading intrinsics {}", p.display()))?
                    .intrinsics,
            ),
            None => None,
        };
        Ok(tracker::pipeline::CalibrationJob {
            options: Options {
                model: LensModel::parse(&self.model)?,
                fixed,
                drop_ratio: self.drop_ratio,
            },
            refine: Refine {
                half_window: self.subpix_window,
                model_fit: !self.subpix_only,
                ..Default::default()
            },
            every: self.every,
            fixed_from: self.intrinsics.clone(),
        })
    }
}

impl RunArgs {
    /// The per-run options of `analyse` (and `batch`). The protocol: the
    /// flags over the protocol file (`file`, if any) over RIG.md's default.
    pub(super) fn options(&self, file: Option<&Path>) -> Result<tracker::pipeline::RunOptions> {
        let c = &self.voltage_columns;
        if c.len() != 3 {
            bail!("--voltage-columns: expected three names, TIME,LEFT,RIGHT");
        }
        let (base, from) = match file {
            Some(f) => (Protocol::load(f)?, f.display().to_string()),
            None => (Protocol::default(), "RIG.md's default".to_string()),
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
        protocol.validate("--on/--off")?;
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
        thresholds.validate()?;
        for (name, v) in [("--max-residual", self.max_residual), ("--fps", self.fps)] {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be a positive number, not {v}");
            }
        }
        Ok(tracker::pipeline::RunOptions {
            tracking: tracker::tracking::Options {
                max_residual_mm: self.max_residual,
                stills_fps: self.fps,
                ..Default::default()
            },
            protocol,
            protocol_source,
            thresholds,
            voltage_columns: [c[0].clone(), c[1].clone(), c[2].clone()],
            model: Some(self.model.params()?),
        })
    }
}

impl AnalyseArgs {
    /// The run parameters of `--params`, or of the file name.
    pub(super) fn run_id(&self) -> Result<tracker::params::RunId> {
        match &self.params {
            Some(p) => Ok(tracker::params::RunId::parse(p)?),
            None => tracker::params::RunId::from_file_name(&self.video).with_context(|| {
                format!(
                    "{}: the file name does not name the run's parameters; give --params (e.g. --params a15c18t135)",
                    self.video.display()
                )
            }),
        }
    }

    /// The voltage log: `--voltage`, none with `--no-voltage`, else the
    /// campaign layout's (and whether it was found there).
    pub(super) fn voltage_log(&self, run: &tracker::params::RunId) -> (Option<PathBuf>, bool) {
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
    /// Runs at a time: `--jobs`, else the cores.
    pub(super) fn jobs(&self) -> Result<usize> {
        match self.jobs {
            Some(0) => bail!("--jobs must be at least 1"),
            Some(n) => Ok(n),
            None => Ok(std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2)),
        }
    }
}
