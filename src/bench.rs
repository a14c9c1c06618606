//! `tracker bench`: analyse's throughput against a decode-only loop over
//! the same synthetic video, the model grid's time, and a batch against
//! the sum of its runs' decode-only times. Tooling beside the pipeline: it
//! synthesises its own run with `synth`.

use crate::error::{Error, Result};
use crate::params::RunParams;
use crate::rig::Rig;
use crate::synth::{self, Scene};
use std::fmt;
use std::path::{Path, PathBuf};

/// Tracking and model figures of one bench run.
pub struct Report {
    pub video: PathBuf,
    pub frames: usize,
    pub decode_fps: f64,
    pub analyse_fps: f64,
    pub grid_s: f64,
    pub designs: usize,
    pub solved: usize,
}

/// The bench run's video in `dir`, synthesised (`duration` s of the
/// bi-stable a15c18t135, 720p H.264, default effects) when it is not
/// there; `log` is told when it is.
pub fn video(dir: &Path, duration: f64, log: &dyn Fn(&str)) -> Result<PathBuf> {
    let run = "a15c18t135";
    let video = dir.join(format!("runs/{run}.mp4"));
    if !video.is_file() {
        log(&format!(
            "bench: synthesising a {duration:.0} s 720p H.264 run into {}",
            dir.display()
        ));
        let params = RunParams::parse(run)?;
        let opts = synth::Options {
            out: dir.to_path_buf(),
            runs: synth::run_specs(&[params], &synth::Responses::Table(None))?,
            length: synth::Length::Seconds(duration),
            leadin_s: (2.0, 2.0),
            ..Default::default()
        };
        synth::write_campaign(&opts, &|_| {})?;
    }
    Ok(video)
}

/// Times decode-only and analyse on `video`, alternating for `rounds`
/// rounds and keeping each one's best, then the model's 40-design grid.
pub fn run(video: &Path, rounds: usize) -> Result<Report> {
    let rig = Rig::default();
    let cam = synth::truth_camera(&Scene::default_rig(&rig, false), &rig);
    let (mut best_decode, mut best_analyse, mut frames) = (f64::MAX, f64::MAX, 0);
    for _ in 0..rounds.max(1) {
        let (n, t) = crate::source::decode_only(video)?;
        frames = n;
        best_decode = best_decode.min(t);
        let track = crate::tracking::analyse(
            video,
            &cam,
            Path::new("truth"),
            &rig,
            Path::new("rig.toml"),
            &crate::tracking::Options::default(),
            &|_, _| {},
        )?;
        best_analyse = best_analyse.min(track.processing_s);
    }
    let model = crate::model::ModelParams::preset(crate::model::Preset::Calibrated);
    let designs = crate::model::grid_designs(
        &[15.0, 18.0],
        &[18.0, 21.0, 24.0, 27.0, 30.0],
        &[1.35, 1.40, 1.45, 1.50],
    );
    let start = std::time::Instant::now();
    let preds = crate::model::predict_all(&model, &designs);
    Ok(Report {
        video: video.to_path_buf(),
        frames,
        decode_fps: frames as f64 / best_decode,
        analyse_fps: frames as f64 / best_analyse,
        grid_s: start.elapsed().as_secs_f64(),
        designs: designs.len(),
        solved: preds.iter().filter(|p| p.is_ok()).count(),
    })
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        writeln!(
            f,
            "video: {} ({} frames, 1280x720 H.264)",
            self.video.display(),
            self.frames
        )?;
        writeln!(f, "decode only: {:8.1} frames/s", self.decode_fps)?;
        writeln!(f, "analyse:     {:8.1} frames/s", self.analyse_fps)?;
        writeln!(
            f,
            "ratio:       {:8.1} % of decode-only",
            100.0 * self.analyse_fps / self.decode_fps
        )?;
        writeln!(
            f,
            "model grid:  {:8.3} s for {} designs with full up/down sweeps ({} solved)",
            self.grid_s, self.designs, self.solved
        )
    }
}

/// A batch's wall time against the sum of its runs' decode-only times.
pub struct BatchReport {
    pub runs: usize,
    pub frames: usize,
    pub wall_s: f64,
    pub ceiling_s: f64,
    pub failed: usize,
}

/// Times a batch over the campaign folder (true camera, every run forced)
/// against the sum of its runs' decode-only times.
pub fn batch(campaign: &Path) -> Result<BatchReport> {
    let (jobs, _) = crate::batch::discover(campaign)?;
    let rig_path = campaign.join("calibration/rig.toml");
    let rig = Rig::load(&rig_path)?;
    let cam = synth::truth_camera(&Scene::default_rig(&rig, false), &rig);
    let tmp = std::env::temp_dir().join(format!("tracker-bench-{}", std::process::id()));
    let cam_path = tmp.join("camera.json");
    crate::io::write_json(&cam_path, &cam)?;
    let (mut ceiling, mut frames) = (0.0, 0);
    for j in &jobs {
        let (n, t) = crate::source::decode_only(&j.video)?;
        ceiling += t;
        frames += n;
    }
    let opts = crate::batch::CampaignOptions {
        out: tmp.join("out"),
        jobs: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2),
        force: true,
        shard: None,
        run: crate::pipeline::RunOptions {
            tracking: Default::default(),
            protocol: Default::default(),
            protocol_source: "RIG.md's default".into(),
            thresholds: Default::default(),
            voltage_columns: ["t_s".into(), "v_left_V".into(), "v_right_V".into()],
            model: None,
        },
    };
    let start = std::time::Instant::now();
    let o = crate::batch::run_campaign(
        &jobs,
        &cam,
        &cam_path,
        &rig,
        &rig_path,
        &opts,
        &|_, _, _| {},
    );
    let wall_s = start.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    Ok(BatchReport {
        runs: jobs.len(),
        frames,
        wall_s,
        ceiling_s: ceiling,
        failed: o.failed.len(),
    })
}

impl fmt::Display for BatchReport {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        writeln!(
            f,
            "batch:       {} runs, {} frames: {:.2} s wall ({} failed)",
            self.runs, self.frames, self.wall_s, self.failed
        )?;
        writeln!(
            f,
            "ceiling:     {:.2} s (sum of decode-only times)",
            self.ceiling_s
        )?;
        writeln!(
            f,
            "ratio:       {:8.1} % of the ceiling's throughput",
            100.0 * self.ceiling_s / self.wall_s
        )
    }
}
