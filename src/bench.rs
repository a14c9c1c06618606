//! `tracker bench`: on a 720p H.264 and a 1080p MJPEG synthetic run,
//! analyse's throughput against FFmpeg's own decoder (`ffmpeg -f null`)
//! and the project's decode-only loop, measured in alternating rounds; the
//! model grid's time; and a batch against the sum of its runs' decode-only
//! times. Tooling beside the pipeline: it
//! synthesises its own run with `synth`.

use crate::error::{Error, Result};
use crate::io::{Loaded, Opened};
use crate::params::RunParams;
use crate::places::{CampaignDir, SetupFile};
use crate::rig::Rig;
use crate::synth::{self, Scene};
use std::fmt;
use std::path::{Path, PathBuf};

/// One video's figures, frames per second of whole runs (opening the file
/// included): FFmpeg's own command decoding to nothing (`ffmpeg -f null`,
/// the decoder's limit), the project's decode-only loop, the tracking (in
/// this process), and the `tracker analyse` command as a user runs it
/// (process start-up, cycles, tables and figures included).
pub struct VideoReport {
    pub video: PathBuf,
    /// The camera file written for it and the rig file beside it.
    pub calib: PathBuf,
    pub rig: PathBuf,
    pub what: String,
    pub frames: usize,
    /// None when the `ffmpeg` command is not installed.
    pub ffmpeg_fps: Option<f64>,
    pub decode_fps: f64,
    pub analyse_fps: f64,
    pub command_fps: f64,
}

/// Tracking and model figures of one bench.
pub struct Report {
    pub videos: Vec<VideoReport>,
    pub grid_s: f64,
    pub designs: usize,
    pub solved: usize,
}

/// The bench videos in `dir`, synthesised when they are not there
/// (`duration` s of the bi-stable a15c18t135 as 720p H.264, and a third as
/// long as 1080p MJPEG, default effects); `log` is told when they are.
pub fn videos(dir: &Path, duration: f64, log: &dyn Fn(&str)) -> Result<Vec<(PathBuf, String)>> {
    let run = "a15c18t135";
    let mut out = Vec::new();
    for (sub, size, format, length, what) in [
        (
            "720p",
            synth::CameraSize::P720,
            synth::VideoFormat::Mp4,
            duration,
            "1280x720 H.264",
        ),
        (
            "1080p",
            synth::CameraSize::P1080,
            synth::VideoFormat::Avi,
            duration / 3.0,
            "1920x1080 MJPEG",
        ),
    ] {
        let d = dir.join(sub);
        let video = CampaignDir::new(&d).run_video(run, format.extension());
        if !video.is_file() {
            log(&format!(
                "bench: synthesising a {length:.0} s {what} run into {}",
                d.display()
            ));
            let params = RunParams::parse(run)?;
            let opts = synth::Options {
                out: d.clone(),
                runs: synth::run_specs(&[params], &synth::Responses::Table(None))?,
                length: synth::Length::Seconds(length),
                leadin_s: (2.0, 2.0),
                size,
                format,
                stills: 0,
                handheld: 0,
                ..Default::default()
            };
            synth::write_campaign(&opts, &|_| {})?;
        }
        out.push((video, what.to_string()));
    }
    Ok(out)
}

/// `ffmpeg -f null` on `video`: the whole process's seconds, or None when
/// the command is not installed.
fn ffmpeg_null(video: &Path) -> Option<f64> {
    let start = std::time::Instant::now();
    let status = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(video)
        .args(["-f", "null", "-"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .ok()?;
    status.success().then(|| start.elapsed().as_secs_f64())
}

/// `exe analyse VIDEO` as a whole process, its outputs into a scratch
/// folder beside the video's; its seconds.
fn analyse_command(exe: &Path, video: &Path, calib: &Path, rig: &Path) -> Result<f64> {
    let out = video.with_file_name("bench-analyse");
    // Absolute paths: one that starts with '-' is never read as a flag.
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let start = std::time::Instant::now();
    let status = std::process::Command::new(exe)
        .arg("analyse")
        .arg(abs(video))
        .arg("--calib")
        .arg(abs(calib))
        .arg("--rig")
        .arg(abs(rig))
        .arg("--out")
        .arg(abs(&out))
        .arg("-q")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| Error::io(exe, e))?;
    let secs = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    // Exit 3 is a run whose class is unclear: analysed all the same.
    if !matches!(status.code(), Some(0) | Some(3)) {
        return Err(Error::Command {
            command: format!("{} analyse {}", exe.display(), video.display()),
            status: status.to_string(),
        });
    }
    Ok(secs)
}

/// Times the four on each video (`exe` is the tracker whose `analyse`
/// command is run), alternating for `rounds` rounds and keeping each
/// one's best, then the model's 40-design grid.
pub fn run(videos: &[(PathBuf, String)], rounds: usize, exe: &Path) -> Result<Report> {
    let mut reports = Vec::new();
    for (video, what) in videos {
        let size = if what.starts_with("1920") {
            synth::CameraSize::P1080
        } else {
            synth::CameraSize::P720
        };
        let rig = Loaded::made(Rig::default(), "the synthetic rig");
        let cam = synth::truth_camera(&Scene::default_rig(&rig, size), &rig);
        let dir = video
            .parent()
            .and_then(Path::parent)
            .unwrap_or(Path::new("."));
        let campaign = CampaignDir::new(dir);
        let calib = campaign.plain_setup_file(SetupFile::Camera);
        let rig_file = campaign.rig();
        cam.write(&calib)?;
        let cam = Loaded::made(cam, "the synthetic rig's true camera");
        // Hashed before any timing: the analysis records the hash.
        let input = Opened::file(video);
        input.checked_hash()?;
        let (mut ffmpeg, mut decode, mut analyse) = (None::<f64>, f64::MAX, f64::MAX);
        let mut command = f64::MAX;
        let mut frames = 0;
        for _ in 0..rounds.max(1) {
            command = command.min(analyse_command(exe, video, &calib, &rig_file)?);
            if let Some(t) = ffmpeg_null(video) {
                ffmpeg = Some(ffmpeg.map_or(t, |b| b.min(t)));
            }
            let (n, t) = crate::source::decode_only(video)?;
            frames = n;
            decode = decode.min(t);
            let start = std::time::Instant::now();
            let setup = crate::tracking::Setup {
                cam: &cam,
                rig: &rig,
            };
            let opts = crate::tracking::Options::default();
            crate::tracking::analyse(&input, &setup, &opts, &|_, _| {})?;
            analyse = analyse.min(start.elapsed().as_secs_f64());
        }
        let fps = |t: f64| frames as f64 / t;
        reports.push(VideoReport {
            video: video.clone(),
            calib,
            rig: rig_file,
            what: what.clone(),
            frames,
            ffmpeg_fps: ffmpeg.map(fps),
            decode_fps: fps(decode),
            analyse_fps: fps(analyse),
            command_fps: fps(command),
        });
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
        videos: reports,
        grid_s: start.elapsed().as_secs_f64(),
        designs: designs.len(),
        solved: preds.iter().filter(|p| p.is_ok()).count(),
    })
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        for v in &self.videos {
            writeln!(
                f,
                "video: {} ({} frames, {})",
                v.video.display(),
                v.frames,
                v.what
            )?;
            match v.ffmpeg_fps {
                Some(x) => writeln!(
                    f,
                    "  ffmpeg -f null: {x:8.1} frames/s (the decoder's limit)"
                )?,
                None => writeln!(f, "  ffmpeg -f null:     (no ffmpeg command installed)")?,
            }
            writeln!(f, "  decode only:    {:8.1} frames/s", v.decode_fps)?;
            writeln!(
                f,
                "  analyse:        {:8.1} frames/s (tracking, in this process)",
                v.analyse_fps
            )?;
            writeln!(
                f,
                "  tracker analyse:{:8.1} frames/s (the whole command)",
                v.command_fps
            )?;
            if let Some(x) = v.ffmpeg_fps {
                writeln!(
                    f,
                    "  ratios: analyse {:.3} and decode-only {:.3} of ffmpeg -f null",
                    v.analyse_fps / x,
                    v.decode_fps / x
                )?;
                writeln!(
                    f,
                    "          tracker analyse {:.3} of ffmpeg -f null",
                    v.command_fps / x
                )?;
            }
            writeln!(
                f,
                "  analyse {:.3} of decode-only",
                v.analyse_fps / v.decode_fps
            )?;
        }
        writeln!(
            f,
            "model grid: {:.3} s for {} designs with full up/down sweeps ({} solved)",
            self.grid_s, self.designs, self.solved
        )
    }
}

/// A batch's wall time against the sum of its runs' decode-only times.
pub struct BatchBench {
    pub runs: usize,
    pub frames: usize,
    pub wall_s: f64,
    pub ceiling_s: f64,
    pub failed: usize,
}

/// Times a batch over the campaign folder (true camera, every run forced)
/// against the sum of its runs' decode-only times.
pub fn batch(campaign: &Path) -> Result<BatchBench> {
    let jobs = crate::batch::discover(campaign)?.jobs;
    let rig = Rig::load(&CampaignDir::new(campaign).rig())?;
    let cam = synth::truth_camera(&Scene::default_rig(&rig, synth::CameraSize::P720), &rig);
    let tmp = std::env::temp_dir().join(format!("tracker-bench-{}", std::process::id()));
    let camera_file = tmp.join("camera.json");
    crate::io::write_json(&camera_file, &cam)?;
    // Read back: each run's manifest records the camera file's hash.
    let cam = crate::calibration::CameraFile::load(&camera_file)?;
    let (mut ceiling, mut frames) = (0.0, 0);
    for j in &jobs {
        let (n, t) = crate::source::decode_only(j.video.path())?;
        ceiling += t;
        frames += n;
    }
    let opts = crate::batch::CampaignOptions {
        out: tmp.join("out"),
        jobs: None,
        force: true,
        shard: None,
        run: crate::pipeline::RunOptions::default(),
    };
    let start = std::time::Instant::now();
    let setup = crate::tracking::Setup {
        cam: &cam,
        rig: &rig,
    };
    let held = crate::io::FolderLock::whole(&opts.out)?;
    let o = crate::batch::run_campaign(&jobs, &setup, &opts, &held, &|_, _, _| {});
    drop(held);
    let wall_s = start.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    Ok(BatchBench {
        runs: jobs.len(),
        frames,
        wall_s,
        ceiling_s: ceiling,
        failed: o.failed.len(),
    })
}

impl fmt::Display for BatchBench {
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

/// `tracker bench --live`: the live path on a bench run played at its own
/// 30 frames/s and four times faster, its lines to nowhere: a line per
/// speed with the latency's p50, p99, max and the drops.
pub fn live(v: &VideoReport) -> Result<String> {
    use crate::live::{FrameSource, LineFormat, LiveOptions};
    let cam = crate::calibration::CameraFile::load(&v.calib)?;
    let rig = Rig::load(&v.rig)?;
    let mut out = String::new();
    for speed in [1.0, 4.0] {
        let source = FrameSource::File {
            path: v.video.clone(),
            fps: 30.0,
            realtime: Some(speed),
        };
        let opts = LiveOptions {
            format: LineFormat::Csv,
            udp: None,
            max_residual_mm: 0.3,
        };
        let stop = std::sync::atomic::AtomicBool::new(false);
        let setup = crate::tracking::Setup {
            cam: &cam,
            rig: &rig,
        };
        let s = crate::live::run(&source, &setup, &opts, &mut std::io::sink(), &stop)?;
        out += &format!(
            "live at {:.0} frames/s (720p): {}\n",
            30.0 * speed,
            s.line()
        );
    }
    Ok(out)
}
