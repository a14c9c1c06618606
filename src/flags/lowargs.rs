//! The arguments as given (clap's derive structs, the `LowArgs` of
//! ripgrep's shape): every value typed where it is parsed, so that the
//! library never sees a flag's text. `hiargs` validates them into the
//! library's options.

use super::model::{ModelArgs, ModelCommon};
use super::synth::{FirstSide, SynthArgs};
use super::values::{count, force_unit, peer, two_names, within};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::net::SocketAddr;
use std::path::PathBuf;
use tracker::batch::Shard;
use tracker::calibration::LensModel;
use tracker::live::{FrameSize, SampleSource};
use tracker::params::RunId;
use tracker::places::CampaignDir;
use tracker::report::boards::Paper;
use tracker::signal::Columns;

#[derive(Parser)]
#[command(
    name = "tracker",
    version = tracker::io::VERSION.trim_start_matches("tracker "),
    about = "Calibrated bending angles of soft-robot T-platforms from video"
)]
pub(crate) struct Cli {
    /// Print no progress bars or log lines; results and warnings are still
    /// printed (results on stdout, warnings on stderr).
    #[arg(long, short, global = true)]
    pub(crate) quiet: bool,
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Make a lab folder ready to fill: a commented rig file, protocol.toml,
    /// a campaign.toml of the videos there, stills/ and the pages to print.
    Init(InitArgs),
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
    /// Self-sensing: fit the map from the rolls' capacitances to the angle
    /// on a tracked campaign, and predict the angle from capacitance alone.
    Selfsense(super::selfsense::SelfsenseArgs),
    /// Inspect one frame: every dark blob considered, the markers found, and
    /// why the others were not taken (a PNG and a table).
    Inspect(InspectArgs),
    /// Draw a finished run's measurements on its video: <dir>/overlay.mp4.
    Overlay(OverlayArgs),
    /// Write each board of a rig file, and its plate markers, as printable
    /// pages at true scale (SVG and PDF, with a 50 mm scale bar).
    Boards(BoardsArgs),
    /// Print a shell completion script: `tracker completions bash >
    /// ~/.local/share/bash-completion/completions/tracker`.
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}

/// The camera and rig files a video is measured with.
#[derive(Args, Clone)]
pub(crate) struct SetupFlags {
    /// Camera file from `tracker calibrate` (default: the video's campaign
    /// folder's camera.yml or calibration/camera.yml, else
    /// calibration/camera.yml here).
    #[arg(long)]
    pub(crate) calib: Option<PathBuf>,
    /// Rig file with the plate markers (and, for compliance, the [rope]
    /// table; default: as for --calib, rig.toml).
    #[arg(long)]
    pub(crate) rig: Option<PathBuf>,
}

/// When a frame is flagged.
#[derive(Args, Clone, Copy)]
pub(crate) struct Flagging {
    /// Flag frames whose top-plate fit residual exceeds this (mm).
    #[arg(long, default_value_t = 0.3, value_parser = within(0.001, 100.0, " mm"))]
    pub(crate) max_residual: f64,
}

#[derive(Parser)]
pub(crate) struct BoardsArgs {
    /// Rig file whose boards to print.
    #[arg(long, default_value_os_t = CampaignDir::new("").rig())]
    pub(crate) rig: PathBuf,
    /// Folder for `<board>.svg` and `<board>.pdf`.
    #[arg(long, default_value_os_t = CampaignDir::new("").boards())]
    pub(crate) out: PathBuf,
    /// Paper: a4, a3 or letter (a board is turned to landscape if it fits
    /// only so).
    #[arg(long, default_value = "a4")]
    pub(crate) paper: Paper,
}

#[derive(Parser)]
pub(crate) struct InitArgs {
    /// The lab's folder (created if missing; a file there is kept).
    pub(crate) dir: PathBuf,
    /// Paper of the printable pages: a4, a3 or letter.
    #[arg(long, default_value = "a4")]
    pub(crate) paper: Paper,
}

#[derive(Parser)]
pub(crate) struct BenchArgs {
    /// Folder with (or for) the synthetic bench run; a temporary one if not given.
    #[arg(long)]
    pub(crate) dir: Option<PathBuf>,
    /// Length of the 720p bench run (s); the 1080p one is a third as long.
    #[arg(long, default_value_t = 26.0, value_parser = within(1.0, 3600.0, " s"))]
    pub(crate) duration: f64,
    /// Alternating rounds of decode-only and analyse; the best of each counts.
    #[arg(long, default_value_t = 3, value_parser = count(1, 100))]
    pub(crate) rounds: usize,
    /// Also time a batch over this campaign folder against the sum of its
    /// runs' decode-only times (the ceiling).
    #[arg(long)]
    pub(crate) campaign: Option<PathBuf>,
    /// Also run `tracker live` on the 720p run played at 30 and 120
    /// frames/s: latency p50, p99, max and drops.
    #[arg(long)]
    pub(crate) live: bool,
}

#[derive(Parser)]
pub(crate) struct AnalyseArgs {
    /// Run video (MP4/H.264, AVI/MJPEG) or folder of frames.
    pub(crate) video: PathBuf,
    /// Run parameters such as a15c18t135 (default: from the file name;
    /// without either, the run is measured and classified without the
    /// model join).
    #[arg(long)]
    pub(crate) params: Option<RunId>,
    #[command(flatten)]
    pub(crate) setup: SetupFlags,
    /// Results folder; the run's outputs go into <out>/<video's stem>/.
    #[arg(long, default_value = "results")]
    pub(crate) out: PathBuf,
    /// Replace a results folder made from another video (by content).
    #[arg(long)]
    pub(crate) force: bool,
    /// The amplifier's voltage log (CSV). Default: ../voltage/<stem>.csv
    /// beside the video's folder (the campaign layout) when it is there;
    /// without a log the on-phases are found from the angle's motion and
    /// the protocol.
    #[arg(long, conflicts_with = "no_voltage")]
    pub(crate) voltage: Option<PathBuf>,
    /// Ignore any voltage log: on-phases from the motion alone.
    #[arg(long)]
    pub(crate) no_voltage: bool,
    /// Protocol file (on_s, off_s, first, voltage_v). Default:
    /// protocol.toml beside the video, else ../calibration/protocol.toml.
    #[arg(long)]
    pub(crate) protocol: Option<PathBuf>,
    /// Also write <out>/<run>/overlay.mp4: every frame with what was
    /// measured drawn on it (costs a second decode and an H.264 encode).
    #[arg(long)]
    pub(crate) overlay: bool,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

#[derive(Parser)]
pub(crate) struct ComplianceArgs {
    /// The compliance run's video (the rope pulling the top plate at 0 V).
    pub(crate) video: PathBuf,
    /// The load cell's log (CSV): time and rope force.
    #[arg(long, value_name = "LOG")]
    pub(crate) load_cell: Option<PathBuf>,
    /// Replace a results folder made from another video (by content).
    /// `--force LOG` is the load-cell log's old spelling: it still works
    /// in this release, with a warning; give `--load-cell LOG`.
    #[arg(long, num_args = 0..=1, value_name = "OLD_LOG")]
    pub(crate) force: Option<Option<PathBuf>>,
    /// Column names of the log: time (s), force (N).
    #[arg(long, default_value = "t_s,force_N", value_parser = two_names)]
    pub(crate) force_columns: (String, String),
    /// The force column's unit: N, mN, kN, gf, kgf or lbf. Without it the
    /// force is taken in newtons, and a stiffness more than ten times off
    /// the model's either way is refused as a unit slip; with it, such a
    /// stiffness is kept with a warning.
    #[arg(long, value_name = "UNIT", value_parser = force_unit)]
    pub(crate) force_unit: Option<tracker::compliance::ForceUnit>,
    /// The log's trigger column (the camera's record output, rising at
    /// the video's first frame): it fixes the clock, and the record
    /// checks it. Default: `trigger`, when the log has it.
    #[arg(long)]
    pub(crate) trigger_column: Option<String>,
    /// The log's clock minus the video's (s), when known (a trigger, a
    /// measured offset); default: fitted from the whole record.
    #[arg(long, allow_hyphen_values = true, value_parser = within(-3600.0, 3600.0, " s"))]
    pub(crate) offset: Option<f64>,
    /// Run parameters such as a18c24t140 for the model's stiffness
    /// (default: from the file name; none if it does not name them).
    #[arg(long)]
    pub(crate) params: Option<RunId>,
    #[command(flatten)]
    pub(crate) setup: SetupFlags,
    /// Results folder; the outputs go into <out>/<run>/.
    #[arg(long, default_value = "results/compliance")]
    pub(crate) out: PathBuf,
    #[command(flatten)]
    pub(crate) flagging: Flagging,
    /// Leave the model out.
    #[arg(long)]
    pub(crate) no_model: bool,
    #[command(flatten)]
    pub(crate) model: ModelCommon,
}

/// The pixel layout of raw frames on stdin.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Pix {
    /// One byte a pixel.
    Gray,
    /// Planar YUV 4:2:0 (the luma plane is used).
    Yuv420p,
}

impl From<Pix> for tracker::live::PixelFormat {
    fn from(p: Pix) -> Self {
        match p {
            Pix::Gray => tracker::live::PixelFormat::Gray,
            Pix::Yuv420p => tracker::live::PixelFormat::Yuv420p,
        }
    }
}

#[derive(Parser)]
pub(crate) struct LiveArgs {
    /// `-` for raw frames on stdin (`--size`, `--fps`, `--pix`), a video
    /// file, or a V4L2 camera `/dev/videoN` (built with `--features v4l`;
    /// `--size`, `--fps`, `--exposure-us`, `--gain`).
    #[arg(required_unless_present = "capacitance")]
    pub(crate) source: Option<PathBuf>,
    /// No camera: the angle from the rolls' capacitances alone, samples
    /// (t_s,c_left_pF,c_right_pF lines) from `-` (stdin) or `udp:HOST:PORT`
    /// (datagrams received there); needs `--map` and `--params`.
    #[arg(long, conflicts_with_all = ["source", "out"], requires_all = ["map", "params"])]
    pub(crate) capacitance: Option<SampleSource>,
    /// With --capacitance: the self-sensing map (`tracker selfsense fit`).
    #[arg(long, requires = "capacitance")]
    pub(crate) map: Option<PathBuf>,
    /// With --capacitance: the design, such as a15c18t135.
    #[arg(long, requires = "capacitance")]
    pub(crate) params: Option<RunId>,
    /// Frame size of stdin's raw frames: WIDTHxHEIGHT (px).
    #[arg(long)]
    pub(crate) size: Option<FrameSize>,
    /// Frame rate of stdin's frames (frames/s); their times are frame / fps.
    #[arg(long, default_value_t = 30.0, value_parser = within(0.1, 1000.0, " frames/s"))]
    pub(crate) fps: f64,
    /// Pixel layout of stdin's frames.
    #[arg(long, value_enum, default_value = "gray")]
    pub(crate) pix: Pix,
    /// A V4L2 camera (`/dev/videoN`, built with `--features v4l`): lock
    /// its exposure at this many microseconds (automatic exposure moves
    /// the markers' contrast).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=10_000_000))]
    pub(crate) exposure_us: Option<u32>,
    /// A V4L2 camera: lock its gain at this value (automatic gain off).
    #[arg(long, allow_hyphen_values = true, value_parser = clap::value_parser!(i32).range(-1_000_000..=1_000_000))]
    pub(crate) gain: Option<i32>,
    /// Play a video file at its own frame rate (frames that arrive while
    /// one is processed are dropped, as from a camera).
    #[arg(long)]
    pub(crate) realtime: bool,
    /// With --realtime, play the file this many times faster than its own
    /// frame rate (4: a 30 frames/s file arrives at 120 frames/s); the
    /// lines keep the file's times.
    #[arg(long, default_value_t = 1.0, value_parser = within(0.01, 100.0, ""))]
    pub(crate) speed: f64,
    /// JSON lines instead of CSV.
    #[arg(long)]
    pub(crate) json: bool,
    /// Also send each line as a UDP datagram to HOST:PORT.
    #[arg(long, value_parser = peer)]
    pub(crate) udp: Option<SocketAddr>,
    /// Folder to save the angle series in (angles.parquet, angles.csv).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) setup: SetupFlags,
    #[command(flatten)]
    pub(crate) flagging: Flagging,
}

#[derive(Parser)]
pub(crate) struct InspectArgs {
    /// Run video or folder of frames.
    pub(crate) video: PathBuf,
    /// The frame's index (from 0, in decoding order, as in angles.csv).
    #[arg(long, value_parser = count(0, 100_000_000), conflicts_with = "t", required_unless_present = "t")]
    pub(crate) frame: Option<usize>,
    /// The first frame at or after this time (s).
    #[arg(long, value_parser = within(0.0, 86_400.0, " s"))]
    pub(crate) t: Option<f64>,
    #[command(flatten)]
    pub(crate) setup: SetupFlags,
    /// The PNG to write (default: inspect-<frame>.png in the current folder).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 30.0, value_parser = within(0.1, 1000.0, " frames/s"))]
    pub(crate) fps: f64,
}

#[derive(Parser)]
pub(crate) struct OverlayArgs {
    /// A finished run's results folder (<out>/<run>/ of `tracker analyse`).
    pub(crate) dir: PathBuf,
    /// The run's video (default: the one its track.json names).
    #[arg(long)]
    pub(crate) video: Option<PathBuf>,
    /// Camera file (default: the one its track.json names).
    #[arg(long)]
    pub(crate) calib: Option<PathBuf>,
    /// The flagging threshold the run was analysed with, for the flags' reasons.
    #[command(flatten)]
    pub(crate) flagging: Flagging,
}

/// What every run's analysis takes besides its files.
#[derive(Parser, Clone)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    pub(crate) flagging: Flagging,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 30.0, value_parser = within(0.1, 1000.0, " frames/s"))]
    pub(crate) fps: f64,
    /// Column names of the voltage log: time, left, right.
    #[arg(long, default_value = "t_s,v_left_V,v_right_V")]
    pub(crate) voltage_columns: Columns,
    /// Protocol: seconds on per activation (default: the protocol file's,
    /// else the rig's standard 2 s).
    #[arg(long, value_parser = within(0.05, 3600.0, " s"))]
    pub(crate) on: Option<f64>,
    /// Protocol: seconds off between activations (default: the protocol
    /// file's, else the rig's standard 4 s).
    #[arg(long, value_parser = within(0.05, 3600.0, " s"))]
    pub(crate) off: Option<f64>,
    /// Protocol: the side of the first activation that starts in the video,
    /// when known (default: the protocol file's, else fitted).
    #[arg(long, value_enum)]
    pub(crate) first: Option<FirstSide>,
    /// Classification: retained fraction below which an activation returns to rest.
    #[arg(long, default_value_t = 0.2, value_parser = within(0.0, 1.0, ""))]
    pub(crate) returns_below: f64,
    /// Classification: retained fraction above which an activation stays.
    #[arg(long, default_value_t = 0.2, value_parser = within(0.0, 1.0, ""))]
    pub(crate) stays_above: f64,
    /// Model parameters joined with the measurement.
    #[command(flatten)]
    pub(crate) model: ModelCommon,
}

#[derive(Parser)]
pub(crate) struct BatchArgs {
    /// Campaign folder (calibration/, runs/<run>.mp4|avi, voltage/<run>.csv),
    /// or a campaign file (TOML) for another layout.
    pub(crate) campaign: PathBuf,
    /// Rig file (default: <campaign>/calibration/rig.toml).
    #[arg(long)]
    pub(crate) rig: Option<PathBuf>,
    /// Camera file (default: <campaign>/calibration/camera.yml if there,
    /// else calibrate from calibration/frames, with the lens from
    /// calibration/handheld when there).
    #[arg(long)]
    pub(crate) calib: Option<PathBuf>,
    /// Results folder (default: results/ in the campaign's folder, beside
    /// its campaign file).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Runs at a time (default: the number of cores).
    #[arg(long, value_parser = count(1, 1024))]
    pub(crate) jobs: Option<usize>,
    /// Redo runs whose outputs are up to date.
    #[arg(long)]
    pub(crate) force: bool,
    /// Process every N-th run starting at I (0-based): I/N.
    #[arg(long)]
    pub(crate) shard: Option<Shard>,
    /// Protocol file (default: <campaign>/calibration/protocol.toml, else
    /// <campaign>/runs/protocol.toml).
    #[arg(long)]
    pub(crate) protocol: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

#[derive(Parser)]
pub(crate) struct MergeArgs {
    /// Results folder of one or more (sharded) batches.
    pub(crate) out: PathBuf,
    #[command(flatten)]
    pub(crate) model: ModelCommon,
}

#[derive(Parser)]
pub(crate) struct CalibrateArgs {
    /// Folder of image frames (PNG, JPEG, TIFF, BMP), or a video (then every --every-th frame).
    pub(crate) input: PathBuf,
    /// Rig file describing the boards (and markers).
    #[arg(long, default_value_os_t = CampaignDir::new("").rig())]
    pub(crate) rig: PathBuf,
    /// Camera file to write (OpenCV FileStorage YAML; a .json twin beside it).
    #[arg(long, default_value_os_t = CampaignDir::new("").camera())]
    pub(crate) out: PathBuf,
    /// Use every N-th frame of a video.
    #[arg(long, default_value_t = 10, value_parser = count(1, 100_000))]
    pub(crate) every: usize,
    /// Lens model: auto, minimal, reduced, no-k3, full, rational.
    #[arg(long, default_value = "auto")]
    pub(crate) model: LensModel,
    /// Hold these intrinsics fixed (a camera file from a hand-held set)
    /// and only fix the motion plane.
    #[arg(long)]
    pub(crate) intrinsics: Option<PathBuf>,
    /// Drop views whose RMS exceeds this multiple of the median (above 1).
    #[arg(long, default_value_t = 3.0, value_parser = within(1.01, 100.0, ""))]
    pub(crate) drop_ratio: f64,
    /// Half window of the sub-pixel corner search (px; default: a third of
    /// the corner spacing).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=100))]
    pub(crate) subpix_window: Option<i32>,
    /// Keep cornerSubPix's corners as they are (OpenCV's own protocol),
    /// without the X-junction fit that follows it by default.
    #[arg(long)]
    pub(crate) subpix_only: bool,
    /// Replace a camera file that has the motion plane with one that has
    /// none (a lens-only calibration); without it that is refused.
    #[arg(long)]
    pub(crate) force: bool,
}
