//! Command-line interface: parses arguments, runs a stage, reports progress
//! and turns errors into messages and exit codes (2 for bad input).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use tracker::params::RunParams;
use tracker::protocol::{Protocol, Side};
use tracker::synth::{self, Effects, ResponseTable, RunSpec, VideoFormat};

#[derive(Parser)]
#[command(
    name = "tracker",
    version,
    about = "Calibrated bending angles of soft-robot T-platforms from video"
)]
struct Cli {
    /// Print no progress bars or log lines (warnings still go to stderr).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
}

#[derive(Parser)]
#[command(args_conflicts_with_subcommands = true)]
struct ModelArgs {
    #[command(subcommand)]
    action: Option<ModelAction>,
    /// The design, e.g. a15c18t135.
    #[arg(long)]
    params: Option<String>,
    #[command(flatten)]
    setup: ModelSetup,
}

/// The model's parameters: preset, file, overrides.
#[derive(Parser, Clone)]
struct ModelCommon {
    /// Model parameter preset: calibrated (kappa 1.1615) or literal (kappa 1).
    #[arg(long = "preset", default_value = "calibrated")]
    model_preset: String,
    /// Override a model parameter: NAME=VALUE (SI units), repeatable.
    #[arg(long = "set")]
    sets: Vec<String>,
    /// TOML file of NAME = VALUE model parameter overrides.
    #[arg(long)]
    model_file: Option<PathBuf>,
}

/// The model's parameters and where its outputs go.
#[derive(Parser, Clone)]
struct ModelSetup {
    #[command(flatten)]
    common: ModelCommon,
    /// Output folder for tables and figures.
    #[arg(long, default_value = "results/model")]
    out: PathBuf,
}

#[derive(Subcommand)]
enum ModelAction {
    /// Predict a grid of designs (default: the campaign's 32 plus c = 27).
    Grid {
        #[command(flatten)]
        setup: ModelSetup,
        #[arg(long, value_delimiter = ',', default_value = "18,21,24,27,30")]
        c: Vec<f64>,
        #[arg(long, value_delimiter = ',', default_value = "15,18")]
        a: Vec<f64>,
        #[arg(long, value_delimiter = ',', default_value = "1.35,1.40,1.45,1.50")]
        t: Vec<f64>,
    },
    /// Search for the largest reversible peak within limits.
    Optimise {
        #[command(flatten)]
        setup: ModelSetup,
        #[arg(long, value_delimiter = ',', num_args = 2, default_value = "12,20")]
        a_range: Vec<f64>,
        #[arg(long, value_delimiter = ',', num_args = 2, default_value = "15,32")]
        c_range: Vec<f64>,
        #[arg(long, value_delimiter = ',', num_args = 2, default_value = "1.25,1.60")]
        t_range: Vec<f64>,
        /// Grid step of a and c (mm).
        #[arg(long, default_value_t = 1.0)]
        step: f64,
        /// Grid step of t_B (mm).
        #[arg(long, default_value_t = 0.05)]
        t_step: f64,
        /// Largest roll strain allowed (stretch - 1).
        #[arg(long, default_value_t = 0.5)]
        max_strain: f64,
        /// Largest electric field allowed (V/um).
        #[arg(long, default_value_t = 80.0)]
        max_field: f64,
        /// Only designs that hold their angle without power.
        #[arg(long)]
        require_bistable: bool,
    },
}

#[derive(Parser)]
struct BenchArgs {
    /// Folder with (or for) the synthetic bench run; a temporary one if not given.
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Length of the bench run (s).
    #[arg(long, default_value_t = 26.0)]
    duration: f64,
    /// Alternating rounds of decode-only and analyse; the best of each counts.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Also time a batch over this campaign folder against the sum of its
    /// runs' decode-only times (the ceiling).
    #[arg(long)]
    campaign: Option<PathBuf>,
}

#[derive(Parser)]
struct AnalyseArgs {
    /// Run video (MP4/H.264, AVI/MJPEG) or folder of frames.
    video: PathBuf,
    /// Run parameters such as a15c18t135 (default: from the file name).
    #[arg(long)]
    params: Option<String>,
    /// Camera file from `tracker calibrate`.
    #[arg(long, default_value = "calibration/camera.yml")]
    calib: PathBuf,
    /// Rig file with the plate markers.
    #[arg(long, default_value = "calibration/rig.toml")]
    rig: PathBuf,
    /// Results folder; the run's outputs go into <out>/<run>/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// The amplifier's voltage log (CSV). Default: ../voltage/<run>.csv
    /// beside the video's folder (the campaign layout) when it is there;
    /// without a log the on-phases are found from the angle's motion and
    /// the protocol.
    #[arg(long, conflicts_with = "no_voltage")]
    voltage: Option<PathBuf>,
    /// Ignore any voltage log: on-phases from the motion alone.
    #[arg(long)]
    no_voltage: bool,
    /// Protocol file (on_s, off_s, first, voltage_v). Default:
    /// protocol.toml beside the video, else ../calibration/protocol.toml.
    #[arg(long)]
    protocol: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
}

/// What every run's analysis takes besides its files.
#[derive(Parser, Clone)]
struct RunArgs {
    /// Flag frames whose top-plate fit residual exceeds this (mm).
    #[arg(long, default_value_t = 0.3)]
    max_residual: f64,
    /// Frame rate of a folder of frames.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Column names of the voltage log: time, left, right.
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 3,
        default_value = "t_s,v_left_V,v_right_V"
    )]
    voltage_columns: Vec<String>,
    /// Protocol: seconds on per activation (default: the protocol file's,
    /// else RIG.md's 2 s).
    #[arg(long)]
    on: Option<f64>,
    /// Protocol: seconds off between activations (default: the protocol
    /// file's, else RIG.md's 4 s).
    #[arg(long)]
    off: Option<f64>,
    /// Protocol: the side of the first activation that starts in the video,
    /// when known (default: the protocol file's, else fitted).
    #[arg(long, value_enum)]
    first: Option<FirstSide>,
    /// Classification: retained fraction below which an activation returns to rest.
    #[arg(long, default_value_t = 0.2)]
    returns_below: f64,
    /// Classification: retained fraction above which an activation stays.
    #[arg(long, default_value_t = 0.2)]
    stays_above: f64,
    /// Model parameters joined with the measurement.
    #[command(flatten)]
    model: ModelCommon,
}

#[derive(Parser)]
struct BatchArgs {
    /// Campaign folder (calibration/, runs/<run>.mp4|avi, voltage/<run>.csv),
    /// or a campaign file (TOML) for another layout.
    campaign: PathBuf,
    /// Rig file (default: <campaign>/calibration/rig.toml).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// Camera file (default: <campaign>/calibration/camera.yml if there,
    /// else calibrate from calibration/frames, with the lens from
    /// calibration/handheld when there).
    #[arg(long)]
    calib: Option<PathBuf>,
    /// Results folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Runs at a time (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Redo runs whose outputs are up to date.
    #[arg(long)]
    force: bool,
    /// Process every N-th run starting at I (0-based): I/N.
    #[arg(long)]
    shard: Option<String>,
    /// Protocol file (default: <campaign>/calibration/protocol.toml, else
    /// <campaign>/runs/protocol.toml).
    #[arg(long)]
    protocol: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Parser)]
struct MergeArgs {
    /// Results folder of one or more (sharded) batches.
    out: PathBuf,
    #[command(flatten)]
    model: ModelCommon,
}

#[derive(Parser)]
struct CalibrateArgs {
    /// Folder of PNG/JPEG frames, or a video (then every --every-th frame).
    input: PathBuf,
    /// Rig file describing the boards (and markers).
    #[arg(long, default_value = "calibration/rig.toml")]
    rig: PathBuf,
    /// Camera file to write (OpenCV FileStorage YAML; a .json twin beside it).
    #[arg(long, default_value = "calibration/camera.yml")]
    out: PathBuf,
    /// Use every N-th frame of a video.
    #[arg(long, default_value_t = 10)]
    every: usize,
    /// Lens model: auto, minimal, reduced, no-k3, full, rational.
    #[arg(long, default_value = "auto")]
    model: String,
    /// Hold these intrinsics fixed (a camera file from a hand-held session)
    /// and only fix the motion plane.
    #[arg(long)]
    intrinsics: Option<PathBuf>,
    /// Drop views whose RMS exceeds this multiple of the median.
    #[arg(long, default_value_t = 3.0)]
    drop_ratio: f64,
    /// Half window of the sub-pixel corner search (default: a third of the
    /// corner spacing).
    #[arg(long)]
    subpix_window: Option<i32>,
    /// Keep cornerSubPix's corners as they are (OpenCV's own protocol),
    /// without the X-junction fit that follows it by default.
    #[arg(long)]
    subpix_only: bool,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum FirstSide {
    Left,
    Right,
    /// (synth only) drawn per run.
    Random,
}

impl FirstSide {
    fn side(self) -> Option<Side> {
        match self {
            FirstSide::Left => Some(Side::Left),
            FirstSide::Right => Some(Side::Right),
            FirstSide::Random => None,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Mp4,
    Avi,
}

#[derive(Parser)]
struct SynthArgs {
    /// Campaign folder to write.
    out: PathBuf,
    /// Runs to render, by name (comma-separated), e.g. a15c18t135,a18c30t150.
    #[arg(long, value_delimiter = ',', conflicts_with = "campaign")]
    runs: Vec<String>,
    /// Render all 32 runs of a campaign.
    #[arg(long)]
    campaign: bool,
    /// Camera preset.
    #[arg(long, value_enum, default_value = "720p")]
    preset: Preset,
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Length of each run (s).
    #[arg(long, default_value_t = 26.0, conflicts_with = "periods")]
    duration: f64,
    /// Length of each run in whole periods (two activations each) after
    /// its lead-in, plus half a second.
    #[arg(long)]
    periods: Option<usize>,
    /// Idle lead-in before the first activation (s): one value, or MIN,MAX
    /// to draw one per run. Negative starts the video inside the protocol.
    #[arg(long, value_delimiter = ',', num_args = 1..=2, allow_negative_numbers = true, default_value = "1,3")]
    leadin: Vec<f64>,
    /// Which roll fires first: left, right, or random per run (recorded
    /// in truth/runs.csv).
    #[arg(long, value_enum, default_value = "random")]
    first: FirstSide,
    /// Protocol: seconds on per activation.
    #[arg(long, default_value_t = 2.0)]
    on: f64,
    /// Protocol: seconds off between activations.
    #[arg(long, default_value_t = 4.0)]
    off: f64,
    /// Where a run starts: natural (bi-stable designs held, others
    /// upright), rest, or held (bi-stable and latched designs held on the
    /// side opposite the first activation).
    #[arg(long, value_enum, default_value = "natural")]
    start: StartArg,
    /// Sensor noise, standard deviation in grey levels.
    #[arg(long, default_value_t = Effects::default().noise_sigma)]
    noise: f64,
    /// Optical blur, Gaussian standard deviation in pixels.
    #[arg(long, default_value_t = Effects::default().blur_sigma)]
    blur: f64,
    /// Exposure time (s) over which motion blurs; 0 for none.
    #[arg(long, default_value_t = Effects::default().exposure_s)]
    exposure: f64,
    /// H.264 constant rate factor (MJPEG: quality crf/8).
    #[arg(long, default_value_t = Effects::default().crf)]
    crf: u32,
    /// No noise, blur, motion blur, and near-lossless compression.
    #[arg(long)]
    clean: bool,
    #[arg(long, value_enum, default_value = "mp4")]
    format: Format,
    /// Calibration stills of the static rig.
    #[arg(long, default_value_t = 4)]
    stills: usize,
    /// Frames of a single hand-held board.
    #[arg(long, default_value_t = 20)]
    handheld: usize,
    /// Where each run's class, peak and held angle come from: the physics
    /// model (calibrated preset) or a table.
    #[arg(long, value_enum, default_value = "model")]
    responses: Responses,
    /// Response table (run,class,peak_deg,held_deg) for --responses table
    /// (default: datasets/synth_responses.csv, shipped).
    #[arg(long)]
    table: Option<PathBuf>,
    /// Cover the top plate's left dot for COUNT frames from FIRST: FIRST,COUNT.
    #[arg(long, value_delimiter = ',', num_args = 2)]
    occlude: Vec<usize>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum StartArg {
    Natural,
    Rest,
    Held,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Responses {
    Model,
    Table,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Preset {
    #[value(name = "720p")]
    P720,
    #[value(name = "1080p")]
    P1080,
}

/// Runs the CLI; returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let done = |r: Result<()>| r.map(|()| Exit::Done);
    let result = match &cli.command {
        Command::Synth(a) => done(synth_cmd(a, cli.quiet)),
        Command::Calibrate(a) => done(calibrate_cmd(a, cli.quiet)),
        Command::Analyse(a) => analyse_cmd(a, cli.quiet),
        Command::Bench(a) => done(bench_cmd(a, cli.quiet)),
        Command::Model(a) => done(model_cmd(a, cli.quiet)),
        Command::Batch(a) => batch_cmd(a, cli.quiet),
        Command::Merge(a) => done(merge_cmd(a, cli.quiet)),
    };
    match result {
        Ok(Exit::Done) => 0,
        Ok(Exit::Unclear) => 3,
        Err(e) => {
            eprintln!("tracker: error: {e:#}");
            2
        }
    }
}

/// How a command that ran to the end went: 0, or 3 when the outputs are
/// written but a run's class is `unclear` (README, "Exit codes").
enum Exit {
    Done,
    Unclear,
}

/// A progress bar on stderr when it is a terminal and not `--quiet`.
fn progress(len: u64, quiet: bool, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// A plain log line, unless `--quiet` (schedulers have no terminal).
fn log(quiet: bool, msg: &str) {
    if !quiet {
        eprintln!("{msg}");
    }
}

fn synth_cmd(a: &SynthArgs, quiet: bool) -> Result<()> {
    let params: Vec<RunParams> = if a.campaign {
        RunParams::campaign()
    } else if a.runs.is_empty() {
        vec![
            RunParams::parse("a15c18t135")?,
            RunParams::parse("a18c30t150")?,
        ]
    } else {
        a.runs
            .iter()
            .map(|r| RunParams::parse(r))
            .collect::<tracker::Result<_>>()?
    };
    let runs = if a.responses == Responses::Model && a.table.is_none() {
        let model = tracker::model::ModelParams::preset(tracker::model::Preset::Calibrated);
        params
            .iter()
            .map(|p| {
                Ok(RunSpec {
                    params: *p,
                    response: synth::model_response(&model, p)?,
                })
            })
            .collect::<Result<Vec<_>>>()?
    } else {
        let table = match &a.table {
            Some(p) => ResponseTable::load(p)?,
            None => ResponseTable::builtin(),
        };
        params
            .iter()
            .map(|p| {
                table
                    .response(p)
                    .map(|response| RunSpec {
                        params: *p,
                        response,
                    })
                    .with_context(|| format!("run {p}: the response table has no row for it"))
            })
            .collect::<Result<Vec<_>>>()?
    };
    if !(a.fps.is_finite() && a.fps > 0.0 && a.duration.is_finite() && a.duration > 0.0) {
        bail!("--fps and --duration must be positive numbers");
    }
    if a.periods == Some(0) {
        bail!("--periods must be at least 1");
    }
    let leadin = match a.leadin.as_slice() {
        [x] => (*x, *x),
        [lo, hi] if lo <= hi => (*lo, *hi),
        _ => bail!("--leadin: expected S or MIN,MAX with MIN <= MAX"),
    };
    if !(leadin.0.is_finite() && leadin.1.is_finite()) {
        bail!("--leadin must be finite");
    }
    let protocol = Protocol {
        on_s: a.on,
        off_s: a.off,
        first: a.first.side(),
        ..Protocol::default()
    };
    protocol.validate("--on/--off")?;
    let effects = if a.clean {
        Effects::clean()
    } else {
        Effects {
            noise_sigma: a.noise,
            blur_sigma: a.blur,
            exposure_s: a.exposure,
            crf: a.crf,
        }
    };
    let opts = synth::Options {
        out: a.out.clone(),
        runs,
        hd: a.preset == Preset::P1080,
        fps: a.fps,
        length: match a.periods {
            Some(n) => synth::Length::Periods(n),
            None => synth::Length::Seconds(a.duration),
        },
        protocol,
        leadin_s: leadin,
        start: match a.start {
            StartArg::Natural => synth::StartRule::Natural,
            StartArg::Rest => synth::StartRule::Rest,
            StartArg::Held => synth::StartRule::Held,
        },
        effects,
        format: match a.format {
            Format::Mp4 => VideoFormat::Mp4,
            Format::Avi => VideoFormat::Avi,
        },
        stills: a.stills,
        handheld: a.handheld,
        seed: a.seed,
        occlude: match a.occlude.as_slice() {
            [f, n] => Some((*f, *n)),
            _ => None,
        },
    };
    let frames = opts.total_frames();
    let bar = progress(frames, quiet, "synth");
    let start = std::time::Instant::now();
    let written = synth::write_campaign(&opts, &|n| bar.inc(n))
        .with_context(|| format!("synthesising into {}", a.out.display()))?;
    bar.finish_and_clear();
    log(
        quiet,
        &format!(
            "synth: wrote {} files into {} ({} runs, {} frames, {:.1} s)",
            written.len(),
            a.out.display(),
            opts.runs.len(),
            frames,
            start.elapsed().as_secs_f64()
        ),
    );
    Ok(())
}

fn calibrate_cmd(a: &CalibrateArgs, quiet: bool) -> Result<()> {
    use tracker::calibration::{self, CameraFile, LensModel};
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let model = LensModel::parse(&a.model)?;
    let fixed = match &a.intrinsics {
        Some(p) => Some(
            CameraFile::load(p)
                .with_context(|| format!("loading intrinsics {}", p.display()))?
                .intrinsics,
        ),
        None => None,
    };
    let bar = progress(0, quiet, "frames");
    let refine = calibration::Refine {
        half_window: a.subpix_window,
        model_fit: !a.subpix_only,
        ..Default::default()
    };
    let det = calibration::detect(&a.input, &rig, a.every, &refine, &|i, n| {
        bar.set_length(n);
        bar.set_position(i);
    })
    .with_context(|| format!("finding the boards in {}", a.input.display()))?;
    bar.finish_and_clear();
    if let Some(f) = &fixed {
        if (f.width, f.height) != (det.width, det.height) {
            bail!(
                "{}: intrinsics are for {}x{} frames but {} has {}x{}",
                a.intrinsics.as_ref().expect("fixed").display(),
                f.width,
                f.height,
                a.input.display(),
                det.width,
                det.height
            );
        }
    }
    let opts = calibration::Options {
        model,
        fixed,
        drop_ratio: a.drop_ratio,
    };
    let cam = calibration::calibrate(&det, &rig, &a.rig, &opts)?;
    let written = cam.write(&a.out)?;
    let fig = a.out.with_file_name(format!(
        "{}_residuals.png",
        a.out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    ));
    tracker::report::residuals_figure(&cam, &det, &rig, &fig)?;
    if quiet {
        // Quiet drops the summary, never what the user must know.
        for w in &cam.warnings {
            eprintln!("warning: {w}");
        }
    } else {
        print!("{}", calibration::summary(&cam, &det, &rig));
        for p in written.iter().chain([&fig]) {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The run parameters of `--params`, or of the file name.
fn run_params(given: Option<&str>, video: &std::path::Path) -> Result<RunParams> {
    match given {
        Some(p) => Ok(RunParams::parse(p)?),
        None => RunParams::from_file_name(video).with_context(|| {
            format!(
                "{}: the file name does not name the run's parameters; give --params (e.g. --params a15c18t135)",
                video.display()
            )
        }),
    }
}

/// The per-run options of `analyse` (and `batch`). The protocol: the
/// flags over the protocol file (`file`, if any) over RIG.md's default.
fn run_options(r: &RunArgs, file: Option<&std::path::Path>) -> Result<tracker::batch::RunOptions> {
    let c = &r.voltage_columns;
    let (base, from) = match file {
        Some(f) => (Protocol::load(f)?, f.display().to_string()),
        None => (Protocol::default(), "RIG.md's default".to_string()),
    };
    let protocol = Protocol {
        on_s: r.on.unwrap_or(base.on_s),
        off_s: r.off.unwrap_or(base.off_s),
        first: r.first.map(|f| f.side()).unwrap_or(base.first),
        ..base
    };
    protocol.validate("--on/--off")?;
    if r.first == Some(FirstSide::Random) {
        bail!("--first: left or right (random is for synth)");
    }
    let flags: Vec<&str> = [
        (r.on.is_some(), "--on"),
        (r.off.is_some(), "--off"),
        (r.first.is_some(), "--first"),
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
        returns_below: r.returns_below,
        stays_above: r.stays_above,
        ..Default::default()
    };
    thresholds.validate()?;
    Ok(tracker::batch::RunOptions {
        tracking: tracker::tracking::Options {
            max_residual_mm: r.max_residual,
            stills_fps: r.fps,
            ..Default::default()
        },
        protocol,
        protocol_source,
        thresholds,
        voltage_columns: [c[0].clone(), c[1].clone(), c[2].clone()],
        model: Some(model_params(&r.model)?),
    })
}

/// The voltage log of a run video in the campaign layout:
/// `<video's folder>/../voltage/<run>.csv`.
fn campaign_voltage_log(video: &std::path::Path, run: &RunParams) -> Option<PathBuf> {
    let runs = video.parent().unwrap_or(std::path::Path::new("."));
    let campaign = match runs.parent() {
        Some(c) if !runs.as_os_str().is_empty() => c.to_path_buf(),
        _ => PathBuf::from(".."),
    };
    let p = campaign.join("voltage").join(format!("{}.csv", run.name()));
    p.is_file().then_some(p)
}

fn analyse_cmd(a: &AnalyseArgs, quiet: bool) -> Result<Exit> {
    use tracker::calibration::CameraFile;
    let params = run_params(a.params.as_deref(), &a.video)?;
    let cam = CameraFile::load(&a.calib)
        .with_context(|| format!("loading the calibration {}", a.calib.display()))?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let protocol_file = a
        .protocol
        .clone()
        .or_else(|| Protocol::file_for_video(&a.video));
    let opts = run_options(&a.run, protocol_file.as_deref())?;
    let voltage = if a.no_voltage {
        None
    } else if let Some(v) = &a.voltage {
        Some(v.clone())
    } else {
        let found = campaign_voltage_log(&a.video, &params);
        if let Some(v) = &found {
            log(
                quiet,
                &format!(
                    "analyse: using the voltage log {} (found beside the runs; --no-voltage to ignore it)",
                    v.display()
                ),
            );
        }
        found
    };
    let bar = progress(0, quiet, params.name().as_str());
    let input = tracker::batch::RunInput {
        params,
        video: a.video.clone(),
        voltage,
        cam: &cam,
        cam_path: &a.calib,
        rig: &rig,
        rig_path: &a.rig,
    };
    let dir = a.out.join(params.name());
    let (track, summary) = tracker::batch::process_run(&input, &opts, &dir, &|i, n| {
        bar.set_length(n.max(i) as u64);
        bar.set_position(i as u64);
    })?;
    bar.finish_and_clear();
    if !quiet {
        println!(
            "{}: {} frames, {} flagged, {:.0} frames/s; base plate at {:.3} deg (fit {:.3} mm)",
            params.name(),
            track.frames,
            track.frames_flagged,
            track.frames_per_second,
            track.base_angle_deg,
            track.base_residual_mm
        );
        if let Some(why) = &track.stopped {
            println!("warning: {why}");
        }
        println!("wrote {}", dir.display());
    }
    let summary = summary?;
    if !quiet {
        print!("{}", summary.text());
    }
    if summary.class == "unclear" {
        eprintln!(
            "warning: {}: class unclear: {}",
            summary.run, summary.reason
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn bench_cmd(a: &BenchArgs, quiet: bool) -> Result<()> {
    use tracker::rig::Rig;
    use tracker::synth::Scene;
    let dir = match &a.dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("tracker-bench-{}", std::process::id())),
    };
    let run = "a15c18t135";
    let video = dir.join(format!("runs/{run}.mp4"));
    let rig = Rig::default();
    let scene = Scene::default_rig(&rig, false);
    if !video.is_file() {
        log(
            quiet,
            &format!(
                "bench: synthesising a {:.0} s 720p H.264 run into {}",
                a.duration,
                dir.display()
            ),
        );
        let table = ResponseTable::builtin();
        let params = RunParams::parse(run)?;
        let response = table
            .response(&params)
            .context("the built-in table has the bench run")?;
        let opts = synth::Options {
            out: dir.clone(),
            runs: vec![RunSpec { params, response }],
            length: synth::Length::Seconds(a.duration),
            leadin_s: (2.0, 2.0),
            ..Default::default()
        };
        synth::write_campaign(&opts, &|_| {})?;
    }
    let cam = synth::truth_camera(&scene, &rig);
    let mut best_decode = f64::MAX;
    let mut best_analyse = f64::MAX;
    let mut frames = 0;
    // Alternate the two, a few rounds, and keep each one's best time.
    for _ in 0..a.rounds {
        let (n, t) = tracker::tracking::decode_only(&video)?;
        frames = n;
        best_decode = best_decode.min(t);
        let track = tracker::tracking::analyse(
            &video,
            &cam,
            std::path::Path::new("truth"),
            &rig,
            std::path::Path::new("rig.toml"),
            &tracker::tracking::Options::default(),
            &|_, _| {},
        )?;
        best_analyse = best_analyse.min(track.processing_s);
    }
    let (dec, ana) = (frames as f64 / best_decode, frames as f64 / best_analyse);
    println!(
        "video: {} ({frames} frames, 1280x720 H.264)",
        video.display()
    );
    println!("decode only: {dec:8.1} frames/s");
    println!("analyse:     {ana:8.1} frames/s");
    println!("ratio:       {:8.1} % of decode-only", 100.0 * ana / dec);
    let model = tracker::model::ModelParams::preset(tracker::model::Preset::Calibrated);
    let designs: Vec<RunParams> = [18.0, 21.0, 24.0, 27.0, 30.0]
        .iter()
        .flat_map(|&c| [15.0, 18.0].map(move |a| (a, c)))
        .flat_map(|(a, c)| {
            [1.35, 1.40, 1.45, 1.50].map(move |t| RunParams {
                a_mm: a,
                c_mm: c,
                t_mm: t,
            })
        })
        .collect();
    let start = std::time::Instant::now();
    let preds = tracker::model::predict_all(&model, &designs);
    let t = start.elapsed().as_secs_f64();
    let ok = preds.iter().filter(|p| p.is_ok()).count();
    println!(
        "model grid:  {t:8.3} s for {} designs with full up/down sweeps ({ok} solved)",
        designs.len()
    );
    if let Some(c) = &a.campaign {
        bench_batch(c)?;
    }
    Ok(())
}

/// A batch's wall time against the sum of its runs' decode-only times.
fn bench_batch(campaign: &std::path::Path) -> Result<()> {
    let (jobs, _) = tracker::batch::discover(campaign)?;
    let rig_path = campaign.join("calibration/rig.toml");
    let rig = tracker::rig::Rig::load(&rig_path)?;
    let scene = tracker::synth::Scene::default_rig(&rig, false);
    let cam = synth::truth_camera(&scene, &rig);
    let cam_path =
        std::env::temp_dir().join(format!("tracker-bench-cam-{}.json", std::process::id()));
    tracker::io::write_json(&cam_path, &cam)?;
    let mut ceiling = 0.0;
    let mut frames = 0;
    for j in &jobs {
        let (n, t) = tracker::tracking::decode_only(&j.video)?;
        ceiling += t;
        frames += n;
    }
    let out = std::env::temp_dir().join(format!("tracker-bench-batch-{}", std::process::id()));
    let opts = tracker::batch::CampaignOptions {
        out: out.clone(),
        jobs: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2),
        force: true,
        shard: None,
        run: tracker::batch::RunOptions {
            tracking: Default::default(),
            protocol: Default::default(),
            protocol_source: "RIG.md's default".into(),
            thresholds: Default::default(),
            voltage_columns: ["t_s".into(), "v_left_V".into(), "v_right_V".into()],
            model: None,
        },
    };
    let start = std::time::Instant::now();
    let o = tracker::batch::run_campaign(
        &jobs,
        &cam,
        &cam_path,
        &rig,
        &rig_path,
        &opts,
        &|_, _, _| {},
    );
    let wall = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&cam_path);
    println!(
        "batch:       {} runs, {frames} frames: {wall:.2} s wall ({} failed)",
        jobs.len(),
        o.failed.len()
    );
    println!("ceiling:     {ceiling:.2} s (sum of decode-only times)");
    println!(
        "ratio:       {:8.1} % of the ceiling's throughput",
        100.0 * ceiling / wall
    );
    Ok(())
}

/// The model's parameters from the preset, the file and the overrides.
fn model_params(c: &ModelCommon) -> Result<(tracker::model::ModelParams, tracker::model::Preset)> {
    use tracker::model::{ModelParams, Preset};
    let preset = Preset::parse(&c.model_preset)?;
    let mut p = ModelParams::preset(preset);
    if let Some(f) = &c.model_file {
        p.apply_file(f)?;
    }
    for s in &c.sets {
        p.set(s)?;
    }
    Ok((p, preset))
}

fn model_cmd(a: &ModelArgs, quiet: bool) -> Result<()> {
    use tracker::model;
    let setup = match &a.action {
        None => &a.setup,
        Some(ModelAction::Grid { setup, .. }) | Some(ModelAction::Optimise { setup, .. }) => setup,
    };
    let (p, preset) = model_params(&setup.common)?;
    let out = &setup.out;
    match &a.action {
        None => {
            let Some(name) = &a.params else {
                bail!("tracker model needs --params (e.g. --params a15c18t135), or a subcommand: grid, optimise");
            };
            let d = RunParams::parse(name)?;
            let pr = model::predict(&p, &d)?;
            let list = |v: &[f64]| {
                v.iter()
                    .map(|x| format!("{x:+.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            println!(
                "{} ({} preset), angles in RIG.md's sign (alpha = -theta):",
                d.name(),
                preset.as_str()
            );
            println!(
                "  stable at 0 V:           {} deg",
                list(&pr.stable_unactuated_deg)
            );
            println!(
                "  stable at {:.0} V (left): {} deg",
                p.v_max,
                list(&pr.stable_actuated_deg)
            );
            println!(
                "  left roll:  peak {:+.2} deg, held {:+.2} deg",
                pr.peak_deg, pr.held_deg
            );
            println!(
                "  right roll: peak {:+.2} deg, held {:+.2} deg (mirrored)",
                -pr.peak_deg, -pr.held_deg
            );
            match pr.snap_v {
                Some(v) => println!("  snaps at {v:.0} V"),
                None => println!("  no snap (no jump over 2 degrees)"),
            }
            println!(
                "  class {}: bistable unactuated {}, bistable actuated (latched) {}",
                pr.class.as_str(),
                pr.bistable_unactuated,
                pr.bistable_actuated
            );
            println!(
                "  largest strain {:.1} %, peak field {:.1} V/um, initial strain {:.1} %, initial tension {:.2} N",
                100.0 * pr.strain_max,
                pr.field_max_v_per_um,
                100.0 * pr.strain_initial,
                pr.tension_initial_n
            );
            let stem = out.join(format!("{}_sweep", d.name()));
            tracker::report::write_figure(&stem, &tracker::report::SweepFigure(&pr))?;
            tracker::io::write_json(&out.join(format!("{}.json", d.name())), &pr)?;
            log(
                quiet,
                &format!(
                    "wrote {}.png, .svg and {}.json",
                    stem.display(),
                    out.join(d.name()).display()
                ),
            );
        }
        Some(ModelAction::Grid { c, a: av, t, .. }) => {
            let designs: Vec<RunParams> = t
                .iter()
                .flat_map(|&t| {
                    av.iter().flat_map(move |&a| {
                        c.iter().map(move |&c| RunParams {
                            a_mm: a,
                            c_mm: c,
                            t_mm: t,
                        })
                    })
                })
                .collect();
            let start = std::time::Instant::now();
            let preds = model::predict_all(&p, &designs);
            let secs = start.elapsed().as_secs_f64();
            let mut df = model::predictions_table(&p, preset, &designs, &preds);
            tracker::io::write_table(&mut df, out, "predictions")?;
            let ok: Vec<model::Prediction> = preds
                .iter()
                .filter_map(|r| r.as_ref().ok().cloned())
                .collect();
            tracker::report::write_figure(
                &out.join("predictions"),
                &tracker::report::GridFigure(&ok),
            )?;
            println!(
                "{:<12} {:>9} {:>9} {:>11} {:>7}",
                "run", "peak_deg", "held_deg", "class", "snap_V"
            );
            for (d, r) in designs.iter().zip(&preds) {
                match r {
                    Ok(q) => println!(
                        "{:<12} {:>9.2} {:>9.2} {:>11} {:>7}",
                        d.name(),
                        q.peak_magnitude(),
                        q.held_magnitude(),
                        q.class.as_str(),
                        q.snap_v
                            .map(|v| format!("{v:.0}"))
                            .unwrap_or_else(|| "-".into())
                    ),
                    Err(e) => println!("{:<12} {e}", d.name()),
                }
            }
            log(
                quiet,
                &format!(
                    "{} designs in {secs:.2} s; wrote {}/predictions.{{parquet,csv,png,svg}}",
                    designs.len(),
                    out.display()
                ),
            );
        }
        Some(ModelAction::Optimise {
            a_range,
            c_range,
            t_range,
            step,
            t_step,
            max_strain,
            max_field,
            require_bistable,
            ..
        }) => {
            let search = model::Search {
                a_mm: (a_range[0], a_range[1]),
                c_mm: (c_range[0], c_range[1]),
                t_mm: (t_range[0], t_range[1]),
                step_mm: *step,
                t_step_mm: *t_step,
                max_strain: *max_strain,
                max_field_v_per_um: *max_field,
                require_bistable: *require_bistable,
            };
            let o = model::optimise(&p, &search);
            match &o.best {
                Some(b) => println!(
                    "best of {} designs: {} (a {} mm, c {} mm, t_B {:.2} mm): peak {:.2} deg, held {:.2} deg, {}, strain {:.1} %, field {:.1} V/um",
                    o.designs,
                    b.params.name(),
                    b.params.a_mm,
                    b.params.c_mm,
                    b.params.t_mm,
                    b.peak_magnitude(),
                    b.held_magnitude(),
                    b.class.as_str(),
                    100.0 * b.strain_max,
                    b.field_max_v_per_um
                ),
                None => println!("no design of the {} searched meets the constraints", o.designs),
            }
            println!("binding constraint: {}", o.binding);
        }
    }
    Ok(())
}

/// The campaign's calibration: the given file, the layout's camera file, or
/// calibrated now from the layout's frames (lens from its hand-held set when
/// there) into <out>/calibration/camera.yml, again only when they change.
fn campaign_calibration(
    a: &BatchArgs,
    lay: &tracker::batch::Layout,
    rig: &tracker::rig::Rig,
    rig_path: &std::path::Path,
    quiet: bool,
) -> Result<PathBuf> {
    use tracker::calibration::{self, CameraFile, Options, Refine};
    if let Some(c) = a.calib.as_ref().or(lay.calibration.as_ref()) {
        return Ok(c.clone());
    }
    let frames = &lay.frames;
    if !frames.is_dir() {
        bail!(
            "{}: no calibration: give --calib, or provide a camera.yml or calibration frames ({} is not there)",
            a.campaign.display(),
            frames.display()
        );
    }
    let out = a.out.join("calibration/camera.yml");
    let hand = &lay.handheld;
    // Calibrate again only when the frames or the rig changed.
    let mut inputs = calibration::image_files(frames)?;
    if hand.is_dir() {
        inputs.extend(calibration::image_files(hand).unwrap_or_default());
    }
    inputs.push(rig_path.to_path_buf());
    let manifest = tracker::batch::content_manifest(&inputs)?;
    let mpath = a.out.join("calibration/manifest.json");
    if out.is_file()
        && std::fs::read_to_string(&mpath)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            == Some(manifest.clone())
    {
        return Ok(out);
    }
    let _ = std::fs::remove_file(&mpath);
    let fixed = if hand.is_dir() && hand.join("rig.toml").is_file() {
        let hrig_path = hand.join("rig.toml");
        let hrig = tracker::rig::Rig::load(&hrig_path)?;
        let det = calibration::detect(hand, &hrig, 1, &Refine::default(), &|_, _| {})?;
        let lens = calibration::calibrate(&det, &hrig, &hrig_path, &Options::default())?;
        lens.write(&a.out.join("calibration/lens.yml"))?;
        Some(lens.intrinsics)
    } else {
        None
    };
    let det = calibration::detect(frames, rig, 1, &Refine::default(), &|_, _| {})?;
    let cam: CameraFile = calibration::calibrate(
        &det,
        rig,
        rig_path,
        &Options {
            fixed,
            ..Default::default()
        },
    )?;
    cam.write(&out)?;
    tracker::io::write_json(&mpath, &manifest)?;
    log(
        quiet,
        &format!(
            "batch: calibrated from {} into {}",
            frames.display(),
            out.display()
        ),
    );
    Ok(out)
}

fn batch_cmd(a: &BatchArgs, quiet: bool) -> Result<Exit> {
    use indicatif::MultiProgress;
    use std::collections::HashMap;
    use std::sync::Mutex;
    let lay = tracker::batch::layout(&a.campaign)?;
    let rig_path = a.rig.clone().unwrap_or_else(|| lay.rig.clone());
    let rig = tracker::rig::Rig::load(&rig_path)?;
    let (jobs, problems) = (&lay.jobs, &lay.problems);
    for p in problems.iter() {
        log(quiet, &format!("batch: {p}"));
    }
    let shard = match &a.shard {
        None => None,
        Some(s) => {
            let parsed = s
                .split_once('/')
                .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
            match parsed {
                Some((i, n)) if n > 0 && i < n => Some((i, n)),
                _ => bail!("--shard {s}: expected I/N with 0 <= I < N, e.g. 0/4"),
            }
        }
    };
    let cam_path = campaign_calibration(a, &lay, &rig, &rig_path, quiet)?;
    let cam = tracker::calibration::CameraFile::load(&cam_path)
        .with_context(|| format!("loading the calibration {}", cam_path.display()))?;
    let protocol_file = a
        .protocol
        .clone()
        .or_else(|| Protocol::file_for_campaign(&a.campaign));
    let opts = tracker::batch::CampaignOptions {
        out: a.out.clone(),
        jobs: a.jobs.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2)
        }),
        force: a.force,
        shard,
        run: run_options(&a.run, protocol_file.as_deref())?,
    };
    let mine = jobs
        .iter()
        .enumerate()
        .filter(|(i, _)| shard.map(|(k, n)| i % n == k).unwrap_or(true))
        .count();
    let multi = MultiProgress::new();
    if quiet || !std::io::stderr().is_terminal() {
        multi.set_draw_target(ProgressDrawTarget::hidden());
    }
    let overall = multi.add(progress(mine as u64, true, "runs"));
    if !quiet && std::io::stderr().is_terminal() {
        overall.set_draw_target(ProgressDrawTarget::stderr());
    }
    let bars: Mutex<HashMap<String, ProgressBar>> = Mutex::new(HashMap::new());
    let start = std::time::Instant::now();
    let outcome = tracker::batch::run_campaign(
        jobs,
        &cam,
        &cam_path,
        &rig,
        &rig_path,
        &opts,
        &|run, i, n| {
            let mut b = bars.lock().expect("not poisoned");
            if i == n && n == 1 {
                if let Some(bar) = b.remove(run) {
                    bar.finish_and_clear();
                    multi.remove(&bar);
                }
                overall.inc(1);
                log(
                    quiet,
                    &format!("batch: {run} done ({:.0} s)", start.elapsed().as_secs_f64()),
                );
                return;
            }
            let bar = b
                .entry(run.to_string())
                .or_insert_with(|| multi.add(progress(n as u64, quiet, run)));
            bar.set_length(n.max(i) as u64);
            bar.set_position(i as u64);
        },
    );
    overall.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    log(
        quiet,
        &format!(
            "batch: {} analysed, {} up to date, {} failed in {secs:.1} s ({:.0} frames/s)",
            outcome.done.len(),
            outcome.skipped.len(),
            outcome.failed.len(),
            outcome.frames as f64 / secs.max(1e-9)
        ),
    );
    let merged = a.out.join("report.html").is_file() && a.out.join("campaign.parquet").is_file();
    let mut unclear = Vec::new();
    if shard.is_none() && (!outcome.done.is_empty() || !outcome.failed.is_empty() || !merged) {
        let (mp, _) = model_params(&a.run.model)?;
        let rows = tracker::batch::merge(&a.out, &outcome.failed, Some(&mp))?;
        if !quiet {
            print_campaign(&rows);
            println!(
                "wrote {}/campaign.{{parquet,csv}}, figures and report.html",
                a.out.display()
            );
        }
        unclear = rows
            .iter()
            .filter(|r| r.class == "unclear")
            .map(|r| r.run.clone())
            .collect();
    }
    for (run, why) in &outcome.failed {
        eprintln!("tracker: run {run} failed: {why}");
    }
    if !outcome.failed.is_empty() || !problems.is_empty() {
        bail!(
            "{} run(s) failed, {} file(s) not usable",
            outcome.failed.len(),
            problems.len()
        );
    }
    if !unclear.is_empty() {
        eprintln!(
            "warning: class unclear for {} run(s): {} (reasons in campaign.csv and report.html)",
            unclear.len(),
            unclear.join(", ")
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn print_campaign(rows: &[tracker::batch::CampaignRow]) {
    println!(
        "{:<12} {:>11} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>11}",
        "run", "class", "margin", "plat_L", "plat_R", "held_L", "held_R", "model", "model_class"
    );
    for r in rows {
        println!(
            "{:<12} {:>11} {:>7.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>11}",
            r.run,
            r.class,
            r.margin,
            r.plateau_left,
            r.plateau_right,
            r.held_left,
            r.held_right,
            r.model_plateau,
            r.model_class
        );
    }
}

fn merge_cmd(a: &MergeArgs, quiet: bool) -> Result<()> {
    let (mp, _) = model_params(&a.model)?;
    let rows = tracker::batch::merge(&a.out, &[], Some(&mp))?;
    if !quiet {
        print_campaign(&rows);
        println!(
            "wrote {}/campaign.{{parquet,csv}}, figures and report.html",
            a.out.display()
        );
    }
    Ok(())
}
