//! Helpers shared by the integration tests: scratch folders, the tracker
//! binary run with a time limit, CSV and JSON read back, and synthetic runs
//! rendered once per test run and shared by their parameters.

use opencv::prelude::MatTraitConst;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// OpenCV's own left-camera chessboard photos (9 x 6 inner corners) with
/// its published calibration (datasets/opencv-left-9x6/SOURCE.md).
pub fn opencv_samples() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/opencv-left-9x6")
}

/// A fresh, empty folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tracker-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Wraps an 8-bit grey frame in an OpenCV matrix.
pub fn mat(img: &[u8], w: usize, h: usize) -> opencv::core::Mat {
    opencv::core::Mat::new_rows_cols_with_data(h as i32, w as i32, img)
        .unwrap()
        .try_clone()
        .unwrap()
}

use tracker::calibration::CameraFile;
use tracker::rig::Rig;
use tracker::synth::{self, Effects, Scene, SynthRun};

/// The synthetic rig's true camera as a camera file.
pub fn truth_camera(hd: bool) -> CameraFile {
    let rig = Rig::default();
    synth::truth_camera(&Scene::default_rig(&rig, size(hd)), &rig)
}

/// The 1080p camera, or the 720p one.
pub fn size(hd: bool) -> synth::CameraSize {
    if hd {
        synth::CameraSize::P1080
    } else {
        synth::CameraSize::P720
    }
}

/// Synthesises runs into `out` (no calibration frames; lead-in 1 s, the
/// first side drawn per run).
pub fn synth_runs(
    out: &std::path::Path,
    runs: &[&str],
    duration_s: f64,
    effects: Effects,
    hd: bool,
    occlude: Option<(usize, usize)>,
) {
    let table = synth::ResponseTable::builtin();
    let runs = runs
        .iter()
        .map(|r| {
            let params = tracker::params::RunParams::parse(r).unwrap();
            SynthRun {
                params,
                response: table.response(&params).unwrap(),
            }
        })
        .collect();
    let opts = synth::Options {
        out: out.to_path_buf(),
        runs,
        size: size(hd),
        length: synth::Length::Seconds(duration_s),
        leadin_s: (1.0, 1.0),
        effects,
        seed: 3,
        occlude,
        ..Default::default()
    };
    synth::write_campaign(&opts, &|_| {}).unwrap();
}

/// A synthetic run rendered once per test run and shared by every test
/// that asks for the same one (default effects, 720p, lead-in 1 s): its
/// folder, with the true camera as `camera.yml`. Tests read it and write
/// their outputs elsewhere.
pub fn shared_run(run: &str, duration_s: f64, occlude: Option<(usize, usize)>) -> PathBuf {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    type Slot = Arc<OnceLock<PathBuf>>;
    static RUNS: OnceLock<Mutex<HashMap<String, Slot>>> = OnceLock::new();
    let key = format!("{run}-{duration_s}-{occlude:?}");
    let slot = RUNS
        .get_or_init(Default::default)
        .lock()
        .unwrap()
        .entry(key.clone())
        .or_default()
        .clone();
    slot.get_or_init(|| {
        let dir = scratch(&format!(
            "shared-{}",
            key.replace(['(', ')', ',', ' '], "_")
        ));
        synth_runs(&dir, &[run], duration_s, Effects::default(), false, occlude);
        truth_camera(false).write(&dir.join("camera.yml")).unwrap();
        dir
    })
    .clone()
}

/// Tracks `input` (a video or a folder of frames) with the synthetic rig's
/// true camera (720p, or 1080p with `hd`) and its default rig.
pub fn analyse_with_truth(
    input: &Path,
    hd: bool,
    opts: &tracker::tracking::Options,
) -> tracker::Result<tracker::tracking::Track> {
    let cam = tracker::io::Loaded::made(truth_camera(hd), "truth");
    let rig = tracker::io::Loaded::made(tracker::rig::Rig::default(), "rig.toml");
    let setup = tracker::tracking::Setup {
        cam: &cam,
        rig: &rig,
    };
    tracker::tracking::analyse(&tracker::io::Opened::file(input), &setup, opts, &|_, _| {})
}

/// Each measured frame's angle error against the run's truth (deg): the
/// flagged frames left out.
pub fn angle_errors(out: &Path, run: &str, track: &tracker::tracking::Track) -> Vec<f64> {
    track
        .rows
        .iter()
        .zip(&truth(out, run))
        .filter(|(r, _)| r.ok)
        .map(|(r, t)| r.alpha_deg - t.0)
        .collect()
}

/// The truth table of a run: (alpha_deg, x_mm, y_mm) per frame.
pub fn truth(out: &std::path::Path, run: &str) -> Vec<(f64, f64, f64)> {
    let path = out.join(format!("truth/{run}.csv"));
    let df = tracker::io::read_csv(&path).unwrap();
    let a = tracker::io::f64_column(&df, "alpha_deg", &path).unwrap();
    let x = tracker::io::f64_column(&df, "x_mm", &path).unwrap();
    let y = tracker::io::f64_column(&df, "y_mm", &path).unwrap();
    a.into_iter()
        .zip(x)
        .zip(y)
        .map(|((a, x), y)| (a, x, y))
        .collect()
}

/// Runs the tracker binary with a time limit: exit code (None if killed
/// or ended by a signal), stdout, stderr. A hang fails the test.
pub fn tracker_within(args: &[&str], limit_s: u64) -> (Option<i32>, String, String) {
    tracker_at(None, args, limit_s)
}

/// Runs the tracker binary in the working folder `cwd`: exit code and
/// everything it printed, stdout then stderr.
pub fn tracker_in(cwd: &Path, args: &[&str], limit_s: u64) -> (Option<i32>, String) {
    let (code, out, err) = tracker_at(Some(cwd), args, limit_s);
    (code, out + &err)
}

fn tracker_at(cwd: Option<&Path>, args: &[&str], limit_s: u64) -> (Option<i32>, String, String) {
    use std::io::Read;
    use std::time::{Duration, Instant};
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"));
    if let Some(d) = cwd {
        cmd.current_dir(d);
    }
    let mut child = cmd
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Both pipes drained as the child runs (a full pipe would stall it).
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut b = Vec::new();
            let _ = r.read_to_end(&mut b);
            String::from_utf8_lossy(&b).into_owned()
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(limit_s) {
            let _ = child.kill();
            panic!("tracker {args:?} still running after {limit_s} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.code(), out.join().unwrap(), err.join().unwrap())
}

/// Runs the tracker binary (ten minutes at most): exit code, stdout, stderr.
pub fn tracker(args: &[&str]) -> (Option<i32>, String, String) {
    tracker_within(args, 600)
}

/// Runs the tracker binary: exit code and everything it printed, stdout
/// then stderr.
pub fn tracker_joined(args: &[&str], limit_s: u64) -> (Option<i32>, String) {
    let (code, out, err) = tracker_within(args, limit_s);
    (code, out + &err)
}

/// `batch CAMPAIGN --out OUT --quiet` (two minutes at most): its exit
/// code, and its stdout and stderr joined.
pub fn batch_quietly(campaign: &Path, out: &Path) -> (Option<i32>, String) {
    let (c, o) = (campaign.to_string_lossy(), out.to_string_lossy());
    tracker_joined(&["batch", &c, "--out", &o, "--quiet"], 120)
}

/// A JSON file read back.
pub fn json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A CSV file's rows as strings (for tables without quoted fields).
pub fn rows(path: &std::path::Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// The true image position of every marker point in every frame, in
/// `MARKER_NAMES` order (through the synthetic scene's own projection).
pub fn true_points(out: &std::path::Path, run: &str) -> Vec<[(f64, f64); 8]> {
    use nalgebra::Vector2;
    let rig = Rig::default();
    let scene = Scene::default_rig(&rig, tracker::synth::CameraSize::P720);
    let m = rig.markers.as_ref().unwrap();
    let plate = |pm: &tracker::rig::PlateMarkers| [pm.dots[0], pm.dots[1], pm.line[0], pm.line[1]];
    truth(out, run)
        .iter()
        .map(|&(alpha, x, y)| {
            let (s, c) = alpha.to_radians().sin_cos();
            let mut pts = [(0.0, 0.0); 8];
            for (k, p) in plate(&m.base).into_iter().chain(plate(&m.top)).enumerate() {
                let q = if k < 4 {
                    Vector2::new(p[0], p[1])
                } else {
                    Vector2::new(x + c * p[0] - s * p[1], y + s * p[0] + c * p[1])
                };
                let px = scene.project_plane(q);
                pts[k] = (px.x, px.y);
            }
            pts
        })
        .collect()
}

/// A tiny campaign (one mono-stable run, 14 s at 15 fps), its rig and the
/// true camera as camera.yml with its JSON twin.
pub struct Camp {
    pub dir: PathBuf,
}

impl Camp {
    pub fn get() -> &'static Camp {
        static C: OnceLock<Camp> = OnceLock::new();
        C.get_or_init(|| {
            let dir = scratch("bad-input");
            let d = dir.to_str().unwrap();
            let (code, out) = tracker_joined(
                &[
                    "synth",
                    d,
                    "--runs",
                    "a18c30t150",
                    "--duration",
                    "14",
                    "--fps",
                    "15",
                    "--leadin",
                    "1",
                    "--stills",
                    "1",
                    "--handheld",
                    "0",
                    "--quiet",
                ],
                120,
            );
            assert_eq!(code, Some(0), "{out}");
            truth_camera(false)
                .write(&dir.join("calibration/camera.yml"))
                .unwrap();
            Camp { dir }
        })
    }

    /// A new campaign folder `name` whose runs are the tiny run's video
    /// under each of `runs`' names, with its rig and camera files.
    pub fn copied_as(&self, name: &str, runs: &[&str]) -> PathBuf {
        let camp = scratch(name);
        for d in ["runs", "calibration"] {
            std::fs::create_dir_all(camp.join(d)).unwrap();
        }
        for run in runs {
            let to = camp.join(format!("runs/{run}.mp4"));
            std::fs::copy(self.dir.join("runs/a18c30t150.mp4"), to).unwrap();
        }
        for f in ["rig.toml", "camera.yml", "camera.json"] {
            let to = camp.join("calibration").join(f);
            std::fs::copy(self.dir.join("calibration").join(f), to).unwrap();
        }
        camp
    }

    pub fn p(&self, rel: &str) -> String {
        self.dir.join(rel).to_string_lossy().into_owned()
    }

    /// `analyse` of the campaign's run with the true camera (or `calib`),
    /// into `out`.
    pub fn analyse(&self, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
        self.analyse_with(None, out, extra)
    }

    pub fn analyse_with(
        &self,
        calib: Option<&Path>,
        out: &Path,
        extra: &[&str],
    ) -> (Option<i32>, String) {
        let video = self.dir.join("runs/a18c30t150.mp4");
        let mut a = self.analyse_args(&video, calib, out);
        a.extend(extra.iter().map(|s| s.to_string()));
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        tracker_joined(&a, 60)
    }

    /// `analyse VIDEO --calib CAM --rig RIG --out OUT`, with the
    /// campaign's rig and true camera (or `calib`).
    pub fn analyse_args(&self, video: &Path, calib: Option<&Path>, out: &Path) -> Vec<String> {
        let cam = match calib {
            Some(c) => c.to_path_buf(),
            None => self.dir.join("calibration/camera.yml"),
        };
        let rig = self.dir.join("calibration/rig.toml");
        let s = |p: &Path| p.to_string_lossy().into_owned();
        vec![
            "analyse".into(),
            s(video),
            "--calib".into(),
            s(&cam),
            "--rig".into(),
            s(&rig),
            "--out".into(),
            s(out),
        ]
    }
}

/// Every file under `dir` (relative path, bytes) whose name ends with one
/// of `ends`, sorted: what a rerun must reproduce byte for byte.
pub fn files_ending(dir: &Path, ends: &[&str]) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = entries_under(dir)
        .into_iter()
        .filter(|p| !p.is_dir() && ends.iter().any(|x| p.to_string_lossy().ends_with(x)))
        .map(|p| {
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            let bytes = std::fs::read(&p).unwrap();
            (rel, bytes)
        })
        .collect();
    v.sort();
    v
}

/// What a write cut short could leave under `dir`: staged folders
/// (`.partial-`) and temporary files (`.tmp`).
pub fn leftovers(dir: &Path) -> Vec<String> {
    entries_under(dir)
        .into_iter()
        .filter(|p| {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            name.contains(".partial-") || name.ends_with(".tmp")
        })
        .map(|p| p.to_string_lossy().into_owned())
        .collect()
}

/// Every file and folder under `dir` (what cannot be read is left out).
fn entries_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            v.push(p);
        }
    }
    v
}

/// Every file under `dir` with its bytes: a folder's whole state, to
/// compare before and after a command that must touch nothing.
pub fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    files_ending(dir, &[""])
}

/// The first `seconds` of a video, stream-copied by ffmpeg into `to`:
/// another video (other content) of the same run.
pub fn cut_video(from: &Path, seconds: f64, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    let ok = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(from)
        .args(["-t", &seconds.to_string(), "-c", "copy"])
        .arg(to)
        .status()
        .unwrap()
        .success();
    assert!(ok, "ffmpeg cut {}", from.display());
}

/// A campaign table of eight designs whose measured angles are the
/// model's own (from `model grid`), as batch writes one.
pub fn model_campaign_table(dir: &Path) -> PathBuf {
    let grid = dir.join("grid");
    let g = grid.to_str().unwrap();
    let args = [
        "model",
        "grid",
        "--a",
        "15,18",
        "--c",
        "18,24",
        "--t",
        "1.35,1.50",
    ];
    let (code, text) = tracker_joined(&[&args[..], &["--out", g]].concat(), 60);
    assert_eq!(code, Some(0), "{text}");
    let rows = rows(&grid.join("predictions.csv"));
    let col = |n: &str| rows[0].iter().position(|h| h == n).unwrap();
    let mut csv = String::from(
        "run,a_mm,c_mm,t_mm,class,plateau_left_deg,plateau_right_deg,held_left_deg,held_right_deg\n",
    );
    for r in &rows[1..] {
        let (peak, held) = (&r[col("peak_deg")], &r[col("held_deg")]);
        let design = ["run", "a_mm", "c_mm", "t_mm", "class"].map(|n| r[col(n)].as_str());
        csv += &format!("{},-{peak},{peak},-{held},{held}\n", design.join(","));
    }
    let path = dir.join("campaign.csv");
    std::fs::write(&path, csv).unwrap();
    path
}

/// A PDF's one page rendered by poppler's pdftoppm at `dpi` into `work`,
/// as a grey image: width, height, pixels.
pub fn render_pdf(pdf: &Path, dpi: u32, work: &Path) -> (usize, usize, Vec<u8>) {
    use opencv::prelude::*;
    let stem = work.join("page");
    let status = std::process::Command::new("pdftoppm")
        .args(["-r", &dpi.to_string(), "-gray", "-png", "-singlefile"])
        .arg(pdf)
        .arg(&stem)
        .status()
        .expect("pdftoppm (poppler-utils) runs: scripts/setup.sh installs it");
    assert!(status.success(), "pdftoppm failed on {}", pdf.display());
    let img = tracker::source::read_gray(&stem.with_extension("png")).unwrap();
    let (w, h) = (img.cols() as usize, img.rows() as usize);
    (w, h, img.data_bytes().unwrap().to_vec())
}
