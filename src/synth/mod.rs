//! `tracker synth`: a synthetic rig with exact ground truth.
//!
//! Renders the default rig (plates, markers, beam, rolls, cables, chessboard
//! plates) through a camera with lens distortion, and writes a campaign
//! folder: calibration stills, hand-held board frames, run videos, the truth
//! of every frame, voltage logs and the rig file. Every later stage is
//! tested against what this module writes.

mod capacitance;
mod compliance;
mod raster;
mod render;
mod scene;
mod trajectory;

pub use compliance::{ComplianceTruth, Profile, Ramp, FORCE_NOISE_N};
pub use render::{finish, Effects, Renderer, SplitMix};
pub use scene::{board_pose, CameraSize, Platform, Scene};
pub use trajectory::{simulate, true_activations, Response, Start, Trajectory, TrueActivation};

use crate::camera::Pose;
use crate::error::{Error, Result};
use crate::io;
pub use crate::io::VideoFormat;
use crate::io::{Pixels, VideoSink};
use crate::kinematics::tip_pose;
use crate::params::RunParams;
use crate::places::{CampaignDir, LogKind};
use crate::protocol::{Protocol, Schedule, Side, Stability};
use crate::rig::{BoardRole, Rig};
use nalgebra::{Rotation3, Vector3};
use polars::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One run to synthesise: its parameters and how it responds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthRun {
    pub params: RunParams,
    pub response: Response,
}

/// Where a run's response comes from: the hand-made table shipped in
/// `datasets/synth_responses.csv`, or another table of the same columns.
pub struct ResponseTable {
    rows: Vec<(String, Stability, f64, f64)>,
}

/// A run's response as the physics model predicts it for its parameters.
pub fn model_response(p: &crate::model::ModelParams, params: &RunParams) -> Result<Response> {
    let pr = crate::model::predict(p, params)?;
    let held = match pr.class {
        Stability::Monostable => 0.0,
        _ => pr.held_magnitude().abs(),
    };
    Ok(Response {
        class: pr.class,
        peak_deg: pr.peak_magnitude().abs(),
        held_deg: held,
        natural_hz: 1.5,
        damping: 0.6,
        pullback: 0.4,
    })
}

/// Where the synthetic runs' responses come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Responses {
    /// The physics model's prediction per run, with these parameters.
    Model(crate::model::ModelParams),
    /// A response table: the shipped one (None) or a file.
    Table(Option<PathBuf>),
}

/// The runs to synthesise: each design with its response.
pub fn run_specs(params: &[RunParams], from: &Responses) -> Result<Vec<SynthRun>> {
    match from {
        Responses::Model(model) => params
            .iter()
            .map(|p| {
                Ok(SynthRun {
                    params: *p,
                    response: model_response(model, p)?,
                })
            })
            .collect(),
        Responses::Table(file) => {
            let table = match file {
                Some(f) => ResponseTable::load(f)?,
                None => ResponseTable::builtin(),
            };
            params
                .iter()
                .map(|p| {
                    let response = table.response(p).ok_or_else(|| {
                        Error::invalid(format!("run {p}"), "the response table has no row for it")
                    })?;
                    Ok(SynthRun {
                        params: *p,
                        response,
                    })
                })
                .collect()
        }
    }
}

/// The hand-made response table shipped with the project.
const DEFAULT_TABLE: &str = include_str!("../../datasets/synth_responses.csv");

impl ResponseTable {
    /// The table shipped with the project.
    pub fn builtin() -> ResponseTable {
        Self::parse(DEFAULT_TABLE, Path::new("datasets/synth_responses.csv"))
            .expect("the shipped table parses")
    }

    /// Reads a table with columns run, class, peak_deg, held_deg.
    pub fn load(path: &Path) -> Result<ResponseTable> {
        let text = crate::io::read_input_text(path)?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<ResponseTable> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines.next().unwrap_or_default().trim();
        if header != "run,class,peak_deg,held_deg" {
            return Err(Error::bad_file(
                path,
                "expected the header run,class,peak_deg,held_deg",
            ));
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let bad = |what: &str| Error::bad_file(path, format!("row {}: {what}", i + 1));
            let f: Vec<&str> = line.split(',').map(str::trim).collect();
            if f.len() != 4 {
                return Err(bad("expected 4 fields"));
            }
            let class = f[1]
                .parse::<Stability>()
                .ok()
                .filter(|c| *c != Stability::Unclear)
                .ok_or_else(|| bad("class must be monostable, bistable or latched"))?;
            let num = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0);
            let peak = num(f[2]).ok_or_else(|| bad("peak_deg must be a non-negative number"))?;
            let held = num(f[3]).ok_or_else(|| bad("held_deg must be a non-negative number"))?;
            RunParams::parse(f[0])?;
            rows.push((f[0].to_string(), class, peak, held));
        }
        Ok(ResponseTable { rows })
    }

    /// The response of a design, if the table has it.
    pub fn response(&self, p: &RunParams) -> Option<Response> {
        let name = p.name();
        self.rows.iter().find(|r| r.0 == name).map(|r| Response {
            class: r.1,
            peak_deg: r.2,
            held_deg: r.3,
            natural_hz: 1.5,
            damping: 0.6,
            pullback: 0.4,
        })
    }
}

/// What to synthesise.
#[derive(Debug, Clone)]
pub struct Options {
    pub out: PathBuf,
    pub runs: Vec<SynthRun>,
    /// The camera's frame size.
    pub size: CameraSize,
    pub fps: f64,
    pub length: Length,
    /// The protocol's timing; `first: None` draws the first side per run.
    pub protocol: Protocol,
    /// Lead-in before the first activation, drawn per run uniformly in
    /// [min, max] s (equal ends fix it; negative starts the video inside
    /// the protocol).
    pub leadin_s: (f64, f64),
    pub start: StartRule,
    pub effects: Effects,
    pub format: VideoFormat,
    /// Number of calibration stills of the static rig.
    pub stills: usize,
    /// Number of hand-held single-board frames.
    pub handheld: usize,
    pub seed: u64,
    /// Frames during which the top plate's left dot is covered (occlusion
    /// test): first frame and count.
    pub occlude: Option<(usize, usize)>,
    /// The model the responses came from, if they did: written as
    /// truth/model.toml.
    pub model: Option<crate::model::ModelParams>,
    /// Designs to render compliance runs of (`compliance/`), the rope
    /// pulling through the model's holding moment (`model`, else the
    /// calibrated preset).
    pub compliance: Vec<RunParams>,
    /// Also write each run's capacitance log (`capacitance/`) and the
    /// self-sensing truth.
    pub capacitance: bool,
}

impl Default for Options {
    /// the default protocol with the lead-in drawn
    /// in 1 to 3 s and the first side drawn per run, 26 s runs at 30 fps,
    /// a lab camera's effects, H.264, no calibration frames.
    fn default() -> Self {
        Options {
            out: PathBuf::from("synth"),
            runs: Vec::new(),
            size: CameraSize::P720,
            fps: 30.0,
            length: Length::Seconds(26.0),
            protocol: Protocol::default(),
            leadin_s: (1.0, 3.0),
            start: StartRule::Natural,
            effects: Effects::default(),
            format: VideoFormat::Mp4,
            stills: 0,
            handheld: 0,
            seed: 1,
            occlude: None,
            model: None,
            compliance: Vec::new(),
            capacitance: false,
        }
    }
}

/// How long each run lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Length {
    /// The same number of seconds for every run.
    Seconds(f64),
    /// The lead-in, this many whole periods (two activations each) and
    /// half a second.
    Periods(usize),
}

/// Where each run starts, before its first activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartRule {
    /// A bi-stable design held where the previous activation left it, the
    /// others upright.
    Natural,
    /// Upright for every class.
    Rest,
    /// Bi-stable and latched designs held on the side opposite the first
    /// activation; mono-stable ones upright.
    Held,
}

impl StartRule {
    fn start(&self, class: Stability, first: Side) -> Start {
        match (self, class) {
            (StartRule::Natural, _) => Start::natural(class, first),
            (StartRule::Rest, _) | (StartRule::Held, Stability::Monostable) => Start::Rest,
            (StartRule::Held, _) => Start::Held(first.other()),
        }
    }
}

/// One run as it was synthesised: what the truth table records.
struct RunTruth<'a> {
    spec: &'a SynthRun,
    schedule: Schedule,
    start: Start,
    duration_s: f64,
}

/// The true camera, written to `truth/camera.json`.
#[derive(Debug, Serialize)]
struct CameraTruth<'a> {
    intrinsics: &'a crate::camera::Intrinsics,
    /// Motion plane P to camera.
    plane_rvec: Vector3<f64>,
    plane_tvec: Vector3<f64>,
    plane_pose: &'a Pose,
    boards: Vec<BoardTruth>,
    platform: &'a Platform,
}

#[derive(Debug, Serialize)]
struct BoardTruth {
    name: String,
    /// Board frame to P.
    in_plane: Pose,
    /// Board frame to camera.
    rvec: Vector3<f64>,
    tvec: Vector3<f64>,
}

/// The synthetic rig's true camera as a camera file: what a perfect
/// calibration would give (to test and benchmark tracking apart from
/// calibration).
pub fn truth_camera(scene: &Scene, rig: &Rig) -> crate::calibration::CameraFile {
    let reference = rig
        .boards
        .iter()
        .position(|b| b.role == BoardRole::Reference);
    let plane = reference.map(|ri| {
        let pose = scene.camera_pose.compose(&scene.board_poses[ri]);
        crate::calibration::PlaneFix {
            board: rig.boards[ri].name.clone(),
            offset_mm: rig.boards[ri].plane_offset_mm,
            rvec: pose.rvec().into(),
            tvec: pose.t.into(),
            rms_px: 0.0,
        }
    });
    crate::calibration::CameraFile {
        image_width: scene.camera.width,
        image_height: scene.camera.height,
        intrinsics: scene.camera,
        avg_reprojection_error: 0.0,
        model: "truth".into(),
        std_devs: None,
        covariance: None,
        views: Vec::new(),
        board_rms: Vec::new(),
        plane,
        uncertainty: None,
        rig_file: String::new(),
        warnings: Vec::new(),
        distinct_poses: 0,
        coverage: f64::NAN,
    }
}

/// `truth/runs.csv`: each run's design, response and protocol as drawn.
fn runs_table(runs: &[RunTruth]) -> DataFrame {
    let col = |f: &dyn Fn(&RunTruth) -> f64| runs.iter().map(f).collect::<Vec<f64>>();
    let txt = |f: &dyn Fn(&RunTruth) -> String| runs.iter().map(f).collect::<Vec<String>>();
    df!(
        "run" => txt(&|r| r.spec.params.name()),
        "a_mm" => col(&|r| r.spec.params.a_mm),
        "c_mm" => col(&|r| r.spec.params.c_mm),
        "t_mm" => col(&|r| r.spec.params.t_mm),
        "class" => txt(&|r| r.spec.response.class.as_str().into()),
        "peak_deg" => col(&|r| r.spec.response.peak_deg),
        "held_deg" => col(&|r| r.spec.response.held_deg),
        "natural_hz" => col(&|r| r.spec.response.natural_hz),
        "damping" => col(&|r| r.spec.response.damping),
        "leadin_s" => col(&|r| r.schedule.leadin_s),
        "first" => txt(&|r| r.schedule.first.as_str().into()),
        "on_s" => col(&|r| r.schedule.on_s),
        "off_s" => col(&|r| r.schedule.off_s),
        "start" => txt(&|r| match r.start {
            Start::Rest => "rest".into(),
            Start::Held(s) => format!("held_{}", s.as_str()),
        }),
        "duration_s" => col(&|r| r.duration_s),
    )
    .expect("columns of equal length")
}

/// The longest synthetic run (frames): an hour at 1000 frames/s.
pub const MAX_RUN_FRAMES: u64 = 3_600_000;

/// Writes a whole campaign folder; `progress` is told each frame written.
pub fn write_campaign(opts: &Options, progress: &dyn Fn(u64)) -> Result<Vec<PathBuf>> {
    let model = opts
        .model
        .unwrap_or_else(|| crate::model::ModelParams::preset(crate::model::Preset::Calibrated));
    opts.check(&model)?;
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let plain = Rig::default();
    let rig = Rig {
        rope: if opts.compliance.is_empty() {
            None
        } else {
            Some(compliance::draw_rope(
                &plain,
                &model,
                &opts.compliance,
                opts.seed,
            )?)
        },
        ..plain.clone()
    };
    let scene = Scene::default_rig(&rig, opts.size);
    let mut written = Vec::new();

    let campaign = CampaignDir::new(out);
    let rig_file = campaign.rig();
    io::write_bytes(&rig_file, rig.to_toml().as_bytes())?;
    written.push(rig_file);
    written.push(write_camera_truth(out, &scene, &rig)?);

    let renderer = Renderer::new(&scene, &plain);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let rest = RunParams {
        a_mm: 15.0,
        c_mm: 18.0,
        t_mm: 1.35,
    };
    let region = renderer.moving_region(&rest, 0.0);
    let sharp = renderer.frame(&region, &rest, &[0.0]);
    for i in 0..opts.stills {
        let img = render::finish(&sharp, w, h, &opts.effects, opts.seed ^ (0x5717 + i as u64));
        let path = campaign.frames().join(format!("still_{i:02}.png"));
        io::write_png(&path, &img, (w, h), 1)?;
        written.push(path);
    }
    written.extend(write_handheld(opts, &scene, &rig)?);

    let (files, runs) = write_runs(opts, &renderer, &scene, &model, progress)?;
    written.extend(files);
    for d in &opts.compliance {
        written.extend(compliance::write_compliance_run(
            opts, &scene, &rig, d, &model, progress,
        )?);
    }
    let mut df = runs_table(&runs);
    let runs_csv = campaign.truth("runs.csv");
    io::write_csv(&mut df, &runs_csv)?;
    written.push(runs_csv);
    if let Some(model) = &opts.model {
        let path = campaign.truth("model.toml");
        let header = "The model parameters the synthetic runs' responses came from (SI units).";
        io::write_bytes(&path, model.to_toml(header).as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// Renders every run with its truth and logs (and, with `capacitance`,
/// its capacitance log and the self-sensing truth).
fn write_runs<'a>(
    opts: &'a Options,
    renderer: &Renderer,
    scene: &Scene,
    model: &crate::model::ModelParams,
    progress: &dyn Fn(u64),
) -> Result<(Vec<PathBuf>, Vec<RunTruth<'a>>)> {
    let meter = opts
        .capacitance
        .then(|| capacitance::Meter::draw(model, scene.platform.beam_length_mm, opts.seed));
    let (mut written, mut runs, mut logs) = (Vec::new(), Vec::new(), Vec::new());
    for spec in &opts.runs {
        let run = plan_run(opts, spec);
        written.extend(write_run(opts, renderer, scene, &run, progress)?);
        if let Some(m) = &meter {
            let (path, truth) = capacitance::write_log(&opts.out, m, &run, opts.seed)?;
            written.push(path);
            logs.push(truth);
        }
        runs.push(run);
    }
    if let Some(m) = &meter {
        written.push(capacitance::write_truth(&opts.out, m, &logs)?);
    }
    Ok((written, runs))
}

fn write_camera_truth(out: &Path, scene: &Scene, rig: &Rig) -> Result<PathBuf> {
    let boards = rig
        .boards
        .iter()
        .zip(&scene.board_poses)
        .map(|(b, p)| {
            let cam = scene.camera_pose.compose(p);
            BoardTruth {
                name: b.name.clone(),
                in_plane: *p,
                rvec: cam.rvec(),
                tvec: cam.t,
            }
        })
        .collect();
    let truth = CameraTruth {
        intrinsics: &scene.camera,
        plane_rvec: scene.camera_pose.rvec(),
        plane_tvec: scene.camera_pose.t,
        plane_pose: &scene.camera_pose,
        boards,
        platform: &scene.platform,
    };
    let path = CampaignDir::new(out).truth("camera.json");
    io::write_json(&path, &truth)?;
    Ok(path)
}

/// The `k`-th hand-held pose: the board's centre spread over the image on
/// a 4 x 3 grid with jitter, 330 to 500 mm away, tilted up to 40 degrees
/// both ways and turned up to 25.
fn handheld_pose(k: usize, board: &crate::rig::Board, rng: &mut SplitMix) -> Pose {
    let z = 330.0 + 170.0 * rng.uniform();
    // Spread the board's centre over the image and tilt it both ways.
    let jitter = 0.6 + 0.4 * rng.uniform();
    let gx = ((k % 4) as f64 / 3.0 - 0.5) * jitter;
    let gy = (((k / 4) % 3) as f64 / 2.0 - 0.5) * jitter;
    let centre = Vector3::new(gx * 0.5 * z, gy * 0.3 * z, z);
    let tilt = |r: &mut SplitMix, max: f64| (2.0 * r.uniform() - 1.0) * max;
    let rot = Rotation3::from_euler_angles(
        tilt(rng, 40f64.to_radians()),
        tilt(rng, 40f64.to_radians()),
        tilt(rng, 25f64.to_radians()),
    );
    let pose = board_pose(board, Vector3::zeros(), 0.0, 0.0);
    let r = rot.matrix() * pose.r;
    Pose {
        r,
        t: centre + r * (-pose.r.transpose() * pose.t),
    }
}

/// Whether the view's only board and its quiet zone lie well inside the
/// frame (8 px from each edge).
fn inside_frame(view: &Scene, board: &crate::rig::Board, (w, h): (usize, usize)) -> bool {
    let s = board.square_mm;
    let (nc, nr) = (board.inner_corners[0] as f64, board.inner_corners[1] as f64);
    [
        (-2.2 * s, -2.2 * s),
        ((nc + 1.2) * s, -2.2 * s),
        ((nc + 1.2) * s, (nr + 1.2) * s),
        (-2.2 * s, (nr + 1.2) * s),
    ]
    .iter()
    .all(|&(x, y)| {
        let p = view.camera.distort_pixel(crate::camera::apply_h(
            &view.board_h(0),
            nalgebra::Vector2::new(x, y),
        ));
        p.x > 8.0 && p.y > 8.0 && p.x < w as f64 - 8.0 && p.y < h as f64 - 8.0
    })
}

/// The hand-held set: the rig's largest calibration board alone, moved
/// through varied poses that keep it whole in view.
fn write_handheld(opts: &Options, scene: &Scene, rig: &Rig) -> Result<Vec<PathBuf>> {
    if opts.handheld == 0 {
        return Ok(Vec::new());
    }
    let board = rig
        .boards
        .iter()
        .filter(|b| b.role == BoardRole::Calibration)
        .max_by_key(|b| b.inner_corners[0] * b.inner_corners[1])
        .unwrap_or(&rig.boards[0])
        .clone();
    let hand_rig = Rig::boards_only(vec![board.clone()]);
    let empty = Rig::boards_only(Vec::new());
    let bare = Scene {
        board_poses: Vec::new(),
        ..scene.clone()
    };
    let renderer = Renderer::new(&bare, &empty);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut rng = SplitMix::new(opts.seed ^ 0x4A4D);
    let mut written = Vec::new();
    let mut poses = Vec::new();
    let dir = CampaignDir::new(&opts.out).handheld();
    let mut attempts = 0;
    while poses.len() < opts.handheld {
        attempts += 1;
        if attempts > 10_000 {
            return Err(Error::Internal(
                "cannot place the hand-held board inside the frame".into(),
            ));
        }
        let k = poses.len();
        let pose = handheld_pose(k, &board, &mut rng);
        let view = Scene {
            camera_pose: Pose {
                r: nalgebra::Matrix3::identity(),
                t: Vector3::zeros(),
            },
            board_poses: vec![pose],
            ..scene.clone()
        };
        let inside = inside_frame(&view, &board, (w, h));
        if !inside {
            continue;
        }
        let img = render::finish(
            &renderer.still(&view.static_paints(&hand_rig)),
            w,
            h,
            &opts.effects,
            opts.seed ^ (0x4A4D0 + k as u64),
        );
        let path = dir.join(format!("hand_{k:02}.png"));
        io::write_png(&path, &img, (w, h), 1)?;
        written.push(path);
        poses.push((pose.rvec(), pose.t));
    }
    let rig_file = CampaignDir::handheld_rig(&dir);
    io::write_bytes(&rig_file, hand_rig.to_toml().as_bytes())?;
    written.push(rig_file);
    let truth = CampaignDir::new(&opts.out).truth("handheld.json");
    let views: Vec<_> = poses
        .iter()
        .enumerate()
        .map(|(k, (r, t))| serde_json::json!({"frame": format!("hand_{k:02}.png"), "rvec": r, "tvec": t}))
        .collect();
    io::write_json(
        &truth,
        &serde_json::json!({ "board": board.name, "views": views }),
    )?;
    written.push(truth);
    Ok(written)
}

/// Draws a run's lead-in and first side (from the seed and the run's name,
/// so that adding a run changes no other) and fixes its length.
fn plan_run<'a>(opts: &Options, spec: &'a SynthRun) -> RunTruth<'a> {
    let mut rng = SplitMix::new(opts.seed ^ io::fnv1a(spec.params.name().as_bytes()));
    let (lo, hi) = opts.leadin_s;
    let leadin = lo + (hi - lo) * rng.uniform();
    let first = opts.protocol.first.unwrap_or(if rng.uniform() < 0.5 {
        Side::Left
    } else {
        Side::Right
    });
    let schedule = Schedule::new(&opts.protocol, leadin, first);
    let duration_s = match opts.length {
        Length::Seconds(s) => s,
        Length::Periods(n) => leadin.max(0.0) + 2.0 * n as f64 * opts.protocol.half_period() + 0.5,
    };
    RunTruth {
        spec,
        schedule,
        start: opts.start.start(spec.response.class, first),
        duration_s,
    }
}

impl Options {
    /// The number of frames the runs will have in all (for progress).
    /// Checks, before anything is written, that every run is at most
    /// `MAX_RUN_FRAMES` long and that the model can draw every compliance
    /// design's ramp.
    fn check(&self, model: &crate::model::ModelParams) -> Result<()> {
        for spec in &self.runs {
            let frames = plan_run(self, spec).duration_s * self.fps;
            if frames.is_nan() || frames > MAX_RUN_FRAMES as f64 {
                return Err(Error::invalid(
                    format!("run {}", spec.params.name()),
                    format!("{frames:.0} frames; a synthetic run is at most {MAX_RUN_FRAMES}"),
                ));
            }
        }
        for d in &self.compliance {
            compliance::ramp_ends(model, d, 1.0).map_err(|e| {
                Error::invalid(format!("compliance design {}", d.name()), e.to_string())
            })?;
        }
        Ok(())
    }

    pub fn total_frames(&self) -> u64 {
        self.runs
            .iter()
            .map(|spec| (plan_run(self, spec).duration_s * self.fps).round() as u64)
            .sum()
    }
}

/// Renders one run's video and writes its truth and voltage log.
fn write_run(
    opts: &Options,
    renderer: &Renderer,
    scene: &Scene,
    run: &RunTruth,
    progress: &dyn Fn(u64),
) -> Result<Vec<PathBuf>> {
    let spec = run.spec;
    let name = spec.params.name();
    let frames = (run.duration_s * opts.fps).round() as usize;
    let traj = simulate(&spec.response, &run.schedule, run.start, run.duration_s);
    let max = spec.response.peak_deg.max(spec.response.held_deg) * 1.25 + 1.0;
    let region = renderer.moving_region(&spec.params, max);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let video = CampaignDir::new(&opts.out).run_video(&name, opts.format.extension());
    let mut sink = open_video(opts, scene, &video)?;
    let l = scene.platform.beam_length_mm;
    // Per frame: t, alpha, x, y, left and right volts.
    let mut rows: Vec<[f64; 6]> = Vec::with_capacity(frames);
    let mut occluder = None;
    for i in 0..frames {
        let t = i as f64 / opts.fps;
        let s = traj.sample(t);
        let alphas = exposure_angles(|t| traj.alpha_at(t), t, opts.effects.exposure_s);
        let mut sharp = renderer.frame(&region, &spec.params, &alphas);
        if let Some((first, count)) = opts.occlude {
            if i >= first && i < first + count {
                let o = occluder.get_or_insert_with(|| Occluder::new(scene, s.alpha_deg, l));
                o.apply(&mut sharp, w, h);
            }
        }
        let img = render::finish(
            &sharp,
            w,
            h,
            &opts.effects,
            opts.seed ^ ((i as u64) << 20) ^ io::fnv1a(name.as_bytes()),
        );
        sink.write(&img)?;
        let (x, y) = tip_pose(s.alpha_deg, l);
        rows.push([t, s.alpha_deg, x, y, s.v_left, s.v_right]);
        progress(1);
    }
    sink.finish()?;
    let truth = write_truth(opts, &name, &rows)?;
    let cycles = write_true_cycles(opts, &name, &traj, frames)?;
    let log = write_voltage_log(opts, &name, run)?;
    Ok(vec![video, truth, cycles, log])
}

/// A grey video of the scene's frame size at `video`, in the campaign's
/// format, rate and quality.
fn open_video(opts: &Options, scene: &Scene, video: &Path) -> Result<VideoSink> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    VideoSink::open(
        video,
        w,
        h,
        opts.fps,
        opts.format,
        opts.effects.crf,
        Pixels::Gray,
    )
}

/// `truth/<run>.csv`: every frame's true pose and voltages.
fn write_truth(opts: &Options, name: &str, rows: &[[f64; 6]]) -> Result<PathBuf> {
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let mut truth = df!(
        "frame" => (0..rows.len() as u32).collect::<Vec<_>>(),
        "t_s" => col(0),
        "alpha_deg" => col(1),
        "x_mm" => col(2),
        "y_mm" => col(3),
        "v_left_V" => col(4),
        "v_right_V" => col(5),
    )
    .expect("columns of equal length");
    let path = CampaignDir::new(&opts.out).truth(&format!("{name}.csv"));
    io::write_csv(&mut truth, &path)?;
    Ok(path)
}

/// `truth/<run>_cycles.csv`: every activation's true times and levels.
fn write_true_cycles(
    opts: &Options,
    name: &str,
    traj: &Trajectory,
    frames: usize,
) -> Result<PathBuf> {
    let acts = true_activations(traj, opts.fps, frames);
    let col = |f: &dyn Fn(&TrueActivation) -> f64| acts.iter().map(f).collect::<Vec<f64>>();
    let mut cycles = df!(
        "side" => acts.iter().map(|a| a.side.as_str()).collect::<Vec<_>>(),
        "t_on_s" => col(&|a| a.t_on_s),
        "t_off_s" => col(&|a| a.t_off_s),
        "peak_deg" => col(&|a| a.peak_deg),
        "t_peak_s" => col(&|a| a.t_peak_s),
        "plateau_deg" => col(&|a| a.plateau_deg),
        "held_deg" => col(&|a| a.held_deg),
    )
    .expect("columns of equal length");
    let path = CampaignDir::new(&opts.out).truth(&format!("{name}_cycles.csv"));
    io::write_csv(&mut cycles, &path)?;
    Ok(path)
}

/// `voltage/<run>.csv`: the amplifier's log, at 100 Hz over the video.
fn write_voltage_log(opts: &Options, name: &str, run: &RunTruth) -> Result<PathBuf> {
    let n = (run.duration_s * 100.0).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| k as f64 / 100.0).collect();
    let volts: Vec<(f64, f64)> = times.iter().map(|&t| run.schedule.voltage(t)).collect();
    let mut log = df!(
        "t_s" => &times,
        "v_left_V" => volts.iter().map(|v| v.0).collect::<Vec<_>>(),
        "v_right_V" => volts.iter().map(|v| v.1).collect::<Vec<_>>(),
    )
    .expect("columns of equal length");
    let path = CampaignDir::new(&opts.out).log(LogKind::Voltage, name);
    io::write_csv(&mut log, &path)?;
    Ok(path)
}

/// The angles to average over one exposure: enough sub-frames that the
/// plate moves under half a pixel between them.
fn exposure_angles(alpha_at: impl Fn(f64) -> f64, t: f64, exposure: f64) -> Vec<f64> {
    if exposure <= 0.0 {
        return vec![alpha_at(t)];
    }
    let a0 = alpha_at(t - exposure / 2.0);
    let a1 = alpha_at(t + exposure / 2.0);
    // About 7 px of plate motion per degree at the default scale.
    let k = ((a1 - a0).abs() * 14.0).ceil().clamp(1.0, 24.0) as usize;
    if k == 1 {
        return vec![alpha_at(t)];
    }
    (0..k)
        .map(|j| alpha_at(t - exposure / 2.0 + exposure * (j as f64 + 0.5) / k as f64))
        .collect()
}

/// A grey patch laid over the top plate's left dot, where it was when the
/// occlusion began (a hand or a cable passing in front).
struct Occluder {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Occluder {
    fn new(scene: &Scene, alpha_deg: f64, l: f64) -> Occluder {
        let (tx, ty) = tip_pose(alpha_deg, l);
        let (s, c) = alpha_deg.to_radians().sin_cos();
        let p = nalgebra::Vector2::new(tx + c * -15.0 - s * 8.0, ty + s * -15.0 + c * 8.0);
        let q = scene.project_plane(p);
        let r = 12.0;
        Occluder {
            x0: (q.x - r).max(0.0) as usize,
            y0: (q.y - r).max(0.0) as usize,
            x1: (q.x + r) as usize,
            y1: (q.y + r) as usize,
        }
    }

    fn apply(&self, img: &mut [f32], w: usize, h: usize) {
        for y in self.y0..self.y1.min(h) {
            for x in self.x0..self.x1.min(w) {
                img[y * w + x] = 150.0;
            }
        }
    }
}
