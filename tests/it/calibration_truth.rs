//! Calibration against the synthetic truth, against OpenCV's published
//! result on its own sample photos, and on bad input.

use crate::support;

use nalgebra::Vector2;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tracker::calibration::{self, CameraFile, LensModel, Options, Refine};
use tracker::rig::Rig;
use tracker::synth::{self, Scene};

/// One synthetic calibration set (stills and hand-held frames, default
/// noise) shared by the tests of this file.
fn set() -> &'static PathBuf {
    static SET: OnceLock<PathBuf> = OnceLock::new();
    SET.get_or_init(|| {
        let out = support::scratch("calib-set");
        let opts = synth::Options {
            out: out.clone(),
            stills: 8,
            handheld: 16,
            seed: 7,
            ..Default::default()
        };
        synth::write_campaign(&opts, &|_| {}).unwrap();
        out
    })
}

fn run_with(dir: &Path, rig: &Path, opts: &Options, refine: &Refine) -> CameraFile {
    let rig_file = Rig::load(rig).unwrap();
    let det = calibration::detect(dir, &rig_file, 1, refine, &|_, _| {}).unwrap();
    calibration::calibrate(&det, &rig_file, opts).unwrap()
}

fn run(dir: &Path, rig: &Path, opts: &Options) -> CameraFile {
    run_with(dir, rig, opts, &Refine::default())
}

/// The hand-held set's calibration, made once per test run.
fn handheld() -> &'static CameraFile {
    static CAM: OnceLock<CameraFile> = OnceLock::new();
    CAM.get_or_init(|| {
        let s = set();
        run(
            &s.join("calibration/handheld"),
            &s.join("calibration/handheld/rig.toml"),
            &Options::default(),
        )
    })
}

#[test]
fn handheld_recovers_intrinsics() {
    let cam = handheld();
    let truth = Scene::default_rig(&Rig::default(), tracker::synth::CameraSize::P720).camera;
    let i = cam.intrinsics;
    eprintln!(
        "fx {} fy {} cx {} cy {} rms {}",
        i.fx, i.fy, i.cx, i.cy, cam.avg_reprojection_error
    );
    assert_eq!(cam.model, "full");
    assert!((i.fx / truth.fx - 1.0).abs() < 0.003);
    assert!((i.fy / truth.fy - 1.0).abs() < 0.003);
    assert!((i.cx - truth.cx).abs() < 2.0 && (i.cy - truth.cy).abs() < 2.0);
    assert!(cam.avg_reprojection_error < 0.3);
    // The coverage is stated, and warned about when below the threshold.
    eprintln!("hand-held coverage {:.3}", cam.coverage);
    assert!(cam.coverage > 0.0 && cam.coverage <= 1.0);
    let warned = cam.warnings.iter().any(|w| w.contains("of the image"));
    assert_eq!(
        warned,
        cam.coverage < tracker::calibration::COVERAGE_WARNING
    );
}

/// Largest error (mm) of the camera file's image-to-plane map over the
/// robot's area, and the largest bias (degrees) of the bending angle it
/// implies for angles up to 30 degrees.
fn plane_errors(cam: &CameraFile) -> (f64, f64) {
    let rig = Rig::default();
    let scene = Scene::default_rig(&rig, tracker::synth::CameraSize::P720);
    let plane = cam.plane.as_ref().expect("plane fixed");
    let ri = rig
        .boards
        .iter()
        .position(|b| b.name == "reference")
        .unwrap();
    let bp = scene.board_poses[ri];
    // P point -> reference board frame (the plane map's frame).
    let to_board = |p: Vector2<f64>| {
        let q = bp.r.transpose() * (nalgebra::Vector3::new(p.x, p.y, 0.0) - bp.t);
        Vector2::new(q.x, q.y)
    };
    let map = |p: Vector2<f64>| plane.image_to_plane(&cam.intrinsics, scene.project_plane(p));
    // The robot's area: the box the markers sweep (their extent included)
    // for angles up to 30 degrees either way. Origin and in-plane rotation
    // are the base markers' to fix, so the best rigid motion is taken out.
    let m = rig.markers.as_ref().unwrap();
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    let mut include = |p: Vector2<f64>, r: f64| {
        lo = lo.inf(&p.add_scalar(-r));
        hi = hi.sup(&p.add_scalar(r));
    };
    for k in -30..=30 {
        let alpha = k as f64;
        let (tx, ty) = tracker::kinematics::tip_pose(alpha, m.beam_length_mm);
        let (s, c) = alpha.to_radians().sin_cos();
        for (plate, on_top) in [(&m.base, false), (&m.top, true)] {
            let place = |d: [f64; 2]| {
                if on_top {
                    Vector2::new(tx + c * d[0] - s * d[1], ty + s * d[0] + c * d[1])
                } else {
                    Vector2::new(d[0], d[1])
                }
            };
            for d in plate.dots {
                include(place(d), plate.dot_diameter_mm / 2.0);
            }
            for d in plate.line {
                include(place(d), plate.line_width_mm / 2.0);
            }
        }
    }
    let grid: Vec<Vector2<f64>> = (0..=20)
        .flat_map(|j| {
            (0..=12).map(move |i| {
                Vector2::new(
                    lo.x + (hi.x - lo.x) * i as f64 / 12.0,
                    lo.y + (hi.y - lo.y) * j as f64 / 20.0,
                )
            })
        })
        .collect();
    let got: Vec<Vector2<f64>> = grid.iter().map(|p| map(*p)).collect();
    let want: Vec<Vector2<f64>> = grid.iter().map(|p| to_board(*p)).collect();
    let n = grid.len() as f64;
    let (cg, cw) = (
        got.iter().sum::<Vector2<f64>>() / n,
        want.iter().sum::<Vector2<f64>>() / n,
    );
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (g, w) in got.iter().zip(&want) {
        let (g, w) = (g - cg, w - cw);
        sxx += g.dot(&w);
        sxy += g.x * w.y - g.y * w.x;
    }
    let rot = nalgebra::Rotation2::new(sxy.atan2(sxx));
    let worst_mm = got
        .iter()
        .zip(&want)
        .map(|(g, w)| (rot * (g - cg) + cw - w).norm())
        .fold(0.0, f64::max);
    let dir = |a: Vector2<f64>, b: Vector2<f64>| (b - a).y.atan2((b - a).x);
    let mut worst_deg: f64 = 0.0;
    for k in -6..=6 {
        let alpha = 5.0 * k as f64;
        let (tx, ty) = tracker::kinematics::tip_pose(alpha, 110.0);
        let (s, c) = alpha.to_radians().sin_cos();
        let top = |d: [f64; 2]| Vector2::new(tx + c * d[0] - s * d[1], ty + s * d[0] + c * d[1]);
        let base = |d: [f64; 2]| Vector2::new(d[0], d[1]);
        let measured = dir(map(top(m.top.dots[0])), map(top(m.top.dots[1])))
            - dir(map(base(m.base.dots[0])), map(base(m.base.dots[1])));
        // The board frame's y runs down P's y: angles change sign.
        worst_deg = worst_deg.max((-measured.to_degrees() - alpha).abs());
    }
    (worst_mm, worst_deg)
}

#[test]
fn stills_alone_fix_the_plane() {
    let s = set();
    let cam = run(
        &s.join("calibration/frames"),
        &s.join("calibration/rig.toml"),
        &Options::default(),
    );
    let (mm, deg) = plane_errors(&cam);
    eprintln!(
        "stills alone ({}): plane map {mm:.4} mm, angle bias {deg:.4} deg; fx {}",
        cam.model, cam.intrinsics.fx
    );
    assert_eq!(cam.model, "reduced");
    assert!(mm < 0.05 && deg < 0.02);
    // The stated uncertainty (one standard deviation) is honest: the true
    // error lies within three of it, and it is not inflated either.
    let u = stated_covers(&cam, (mm, deg), "stills alone");
    assert!(u.plane_mm < 0.1 && u.angle_deg < 0.05);
}

/// The calibration's stated plane and angle uncertainty, which must hold
/// the true errors `(mm, deg)` within three of it.
fn stated_covers(cam: &CameraFile, (mm, deg): (f64, f64), what: &str) -> calibration::Uncertainty {
    let u = cam.uncertainty.expect("the uncertainty stated");
    eprintln!(
        "{what}, stated: plane {:.4} mm, angle {:.4} deg",
        u.plane_mm, u.angle_deg
    );
    assert!(mm < 3.0 * u.plane_mm && deg < 3.0 * u.angle_deg);
    u
}

/// Each view of the fixed reference board: its extrinsics, as OpenCV
/// reads them from the camera file (`extrinsic_parameters`, a row of
/// rvec and tvec per view), against the board's true pose.
fn views_pose_the_reference_board_as_the_truth(cam: &CameraFile) {
    use opencv::core::{FileStorage, FileStorage_Mode};
    use opencv::prelude::*;
    let rig = Rig::default();
    let scene = Scene::default_rig(&rig, tracker::synth::CameraSize::P720);
    let ri = rig
        .boards
        .iter()
        .position(|b| b.name == "reference")
        .unwrap();
    let truth = scene.camera_pose.compose(&scene.board_poses[ri]);
    let dir = support::scratch("extrinsics");
    let yml = dir.join("camera.yml");
    cam.write(&yml).unwrap();
    let fs = FileStorage::new_def(yml.to_str().unwrap(), FileStorage_Mode::READ as i32).unwrap();
    let m = fs.get("extrinsic_parameters").unwrap().mat().unwrap();
    assert_eq!((m.rows() as usize, m.cols()), (cam.views.len(), 6));
    let mut seen = 0;
    for (i, v) in cam
        .views
        .iter()
        .enumerate()
        .filter(|v| v.1.board == "reference")
    {
        let at = |j: i32| *m.at_2d::<f64>(i as i32, j).unwrap();
        let pose = tracker::camera::Pose::from_rvec(
            nalgebra::Vector3::new(at(0), at(1), at(2)),
            nalgebra::Vector3::new(at(3), at(4), at(5)),
        );
        let mm = (pose.t - truth.t).norm();
        let deg = nalgebra::Rotation3::from_matrix(&(pose.r.transpose() * truth.r))
            .angle()
            .to_degrees();
        eprintln!(
            "{}: reference board {mm:.3} mm, {deg:.4} deg from its true pose",
            v.frame
        );
        assert!(mm < 0.5 && deg < 0.1, "{}: {mm} mm, {deg} deg", v.frame);
        seen += 1;
    }
    assert!(seen >= 3, "{seen} views of the reference board");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn handheld_intrinsics_plus_stills_fix_the_plane() {
    let s = set();
    let opts = Options {
        fixed: Some(tracker::io::Loaded::made(
            handheld().lens(),
            "the hand-held lens",
        )),
        ..Options::default()
    };
    let cam = run(
        &s.join("calibration/frames"),
        &s.join("calibration/rig.toml"),
        &opts,
    );
    let (mm, deg) = plane_errors(&cam);
    eprintln!("hand-held + stills: plane map {mm:.4} mm, angle bias {deg:.4} deg");
    assert!(mm < 0.05 && deg < 0.02);
    // The hand-held lens's covariance carries to the plane and the angle:
    // the true error within three stated standard deviations, the
    // statement smaller than the stills alone give.
    let u = stated_covers(&cam, (mm, deg), "hand-held + stills");
    assert!(u.plane_mm < 0.05 && u.angle_deg < 0.02);
    assert_eq!(cam.std_devs.as_ref().map(Vec::len), Some(12));
    views_pose_the_reference_board_as_the_truth(&cam);
    // And through the camera file: the covariance is in the YAML.
    let dir = support::scratch("lens-cov");
    let lens = dir.join("lens.yml");
    handheld().write(&lens).unwrap();
    std::fs::remove_file(lens.with_extension("json")).unwrap();
    let (back, want) = (
        CameraFile::load(&lens).unwrap().into_inner().covariance,
        handheld().covariance.clone(),
    );
    let (back, want) = (
        back.expect("covariance_intrinsics read back"),
        want.unwrap(),
    );
    assert!(back
        .iter()
        .zip(&want)
        .all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1e-30)));
}

#[test]
fn camera_yml_loads_in_opencv_filestorage() {
    use opencv::core::{FileStorage, FileStorage_Mode};
    use opencv::prelude::*;
    let cam = handheld();
    let dir = support::scratch("yml");
    let path = dir.join("camera.yml");
    cam.write(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("%YAML:1.0"));
    let fs = FileStorage::new_def(path.to_str().unwrap(), FileStorage_Mode::READ as i32).unwrap();
    let k = fs.get("camera_matrix").unwrap().mat().unwrap();
    assert!((*k.at_2d::<f64>(0, 0).unwrap() - cam.intrinsics.fx).abs() < 1e-9);
    assert_eq!(fs.get("image_width").unwrap().to_i32().unwrap(), 1280);
    // The JSON twin and the YAML give the same camera.
    let back = CameraFile::load(&path.with_extension("json")).unwrap();
    assert_eq!(&*back, cam);
    std::fs::remove_file(path.with_extension("json")).unwrap();
    let yml = CameraFile::load(&path).unwrap();
    assert!(
        (yml.intrinsics.fx - cam.intrinsics.fx).abs() < 1e-9
            && yml.intrinsics.dist == cam.intrinsics.dist
    );
}

#[test]
fn reproduces_opencv_on_its_own_sample_photos() {
    let src = support::opencv_samples();
    let dir = support::scratch("opencv-left");
    for k in 1..=14 {
        if k != 10 {
            let name = format!("left{k:02}.jpg");
            std::fs::copy(src.join(&name), dir.join(&name)).unwrap();
        }
    }
    let rig_path = dir.join("rig.toml");
    std::fs::write(
        &rig_path,
        "[[board]]\nname = \"sample\"\ninner_corners = [9, 6]\nsquare_mm = 30.0\nrole = \"calibration\"\n",
    )
    .unwrap();
    // OpenCV's published protocol: a 5 x 5 half window, 30 iterations or
    // eps 0.1, the full five-term model.
    let opts = Options {
        model: LensModel::Full,
        drop_ratio: f64::INFINITY,
        ..Options::default()
    };
    let refine = Refine {
        half_window: Some(5),
        iterations: 30,
        eps: 0.1,
        model_fit: false,
    };
    let cam = run_with(&dir, &rig_path, &opts, &refine);
    let i = cam.intrinsics;
    eprintln!(
        "rms {} fx {} fy {} cx {} cy {}",
        cam.avg_reprojection_error, i.fx, i.fy, i.cx, i.cy
    );
    assert!((cam.avg_reprojection_error - 0.1963).abs() < 0.01);
    for (got, want) in [
        (i.fx, 532.81),
        (i.fy, 532.93),
        (i.cx, 342.50),
        (i.cy, 233.89),
    ] {
        assert!((got - want).abs() < 0.5, "{got} vs {want}");
    }
    // The same photos with the project's default corners (cornerSubPix,
    // then the X-junction fit).
    let fitted = run_with(&dir, &rig_path, &opts, &Refine::default());
    let j = fitted.intrinsics;
    eprintln!(
        "X-junction fit: rms {} fx {} fy {} cx {} cy {}; warnings {:?}",
        fitted.avg_reprojection_error, j.fx, j.fy, j.cx, j.cy, fitted.warnings
    );
    // Real photos agree: with the same lens model the corners fit it better
    // (measured 0.160 px against 0.196 px).
    assert!(fitted.avg_reprojection_error < cam.avg_reprojection_error - 0.02);
}

/// `tracker calibrate` on too few views for the model asked for: a message
/// naming the model and the count, exit code 2, and no camera file.
#[test]
fn cli_refuses_too_few_views_and_writes_nothing() {
    let s = set();
    let dir = support::scratch("calib-few");
    std::fs::copy(
        s.join("calibration/handheld/hand_00.png"),
        dir.join("hand_00.png"),
    )
    .unwrap();
    let out = dir.join("out/camera.yml");
    let rig = s.join("calibration/handheld/rig.toml");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
            .arg("calibrate")
            .arg(&dir)
            .arg("--rig")
            .arg(&rig)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let full = run(&["--model", "full"]);
    let err = String::from_utf8_lossy(&full.stderr);
    assert_eq!(full.status.code(), Some(2), "{err}");
    assert!(
        err.contains("too few views") && err.contains("full"),
        "{err}"
    );
    assert!(!out.exists() && !dir.join("out/camera.json").exists());
    // Left to choose, one view gets the minimal model, and says so.
    let auto = run(&[]);
    let said = String::from_utf8_lossy(&auto.stdout) + String::from_utf8_lossy(&auto.stderr);
    assert_eq!(auto.status.code(), Some(0), "{said}");
    assert!(said.contains("minimal lens model"), "{said}");
    // --quiet drops the "wrote" lines, never the result or the warning.
    let quiet = run(&["--quiet"]);
    let stdout = String::from_utf8_lossy(&quiet.stdout);
    assert!(
        stdout.contains("lens model: minimal") && !stdout.contains("wrote"),
        "{stdout}"
    );
    assert!(String::from_utf8_lossy(&quiet.stderr).contains("warning: only 1 distinct board pose"));
    let cam = CameraFile::load(&out).unwrap();
    assert_eq!(cam.model, "minimal");
}

/// What `detect` says about a bad calibration set.
fn detect_error(dir: &Path, rig: &Rig) -> String {
    calibration::detect(dir, rig, 1, &Refine::default(), &|_, _| {})
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_input_is_named() {
    let rig = Rig::default();
    let empty = support::scratch("empty");
    let e = detect_error(&empty, &rig);
    assert!(
        e.contains("no image frames (PNG, JPEG, TIFF or BMP)") && e.contains("empty"),
        "{e}"
    );
    let s = set();
    // A truncated image.
    let trunc = support::scratch("trunc");
    let bytes = std::fs::read(s.join("calibration/frames/still_00.png")).unwrap();
    std::fs::write(trunc.join("a.png"), &bytes[..bytes.len() / 3]).unwrap();
    let e = detect_error(&trunc, &rig);
    assert!(e.contains("a.png"), "{e}");
    // Frames of different sizes.
    let mixed = support::scratch("mixed");
    std::fs::copy(
        s.join("calibration/frames/still_00.png"),
        mixed.join("a.png"),
    )
    .unwrap();
    std::fs::copy(
        support::opencv_samples().join("left01.jpg"),
        mixed.join("b.jpg"),
    )
    .unwrap();
    // Frames of another size (portrait among landscape, another camera)
    // are left out, named, and the rest calibrate.
    let det = calibration::detect(&mixed, &rig, 1, &Refine::default(), &|_, _| {}).unwrap();
    assert_eq!(det.frames.len(), 1);
    assert!(
        det.left_out
            .iter()
            .any(|l| l.contains("b.jpg") && l.contains("640x480")),
        "{:?}",
        det.left_out
    );
    // No board of the rig in any frame.
    let other = support::scratch("other");
    std::fs::copy(
        support::opencv_samples().join("left01.jpg"),
        other.join("b.jpg"),
    )
    .unwrap();
    let small = Rig::parse(
        "[[board]]\nname = \"small\"\ninner_corners = [7, 4]\nsquare_mm = 10.0\nrole = \"reference\"\n",
        Path::new("small.toml"),
    )
    .unwrap();
    let e = detect_error(&other, &small);
    assert!(e.contains("no board") && e.contains("7x4"), "{e}");
    // A square reference board is refused (its axes are ambiguous); a
    // square calibration board is searched for like any other.
    let square_cal = Rig::parse(
        "[[board]]\nname = \"sq\"\ninner_corners = [6, 6]\nsquare_mm = 10.0\nrole = \"calibration\"\n",
        Path::new("sq.toml"),
    )
    .unwrap();
    if let Err(e) = calibration::detect(&other, &square_cal, 1, &Refine::default(), &|_, _| {}) {
        assert!(!e.to_string().contains("square grid"), "{e}");
    }
    let square = Rig::parse(
        "[[board]]\nname = \"sq\"\ninner_corners = [6, 6]\nsquare_mm = 10.0\nrole = \"reference\"\n",
        Path::new("sq.toml"),
    )
    .unwrap();
    let e = detect_error(&other, &square);
    assert!(e.contains("square grid"), "{e}");
}

/// A hand-held set filmed rather than photographed: every 2nd frame of
/// a video (near-lossless H.264) gives the same camera as the stills.
#[test]
fn every_nth_frame_of_a_video() {
    let s = set();
    let dir = support::scratch("calib-video");
    let video = dir.join("handheld.mp4");
    let status = std::process::Command::new("ffmpeg")
        .args(["-loglevel", "error", "-y", "-framerate", "5", "-i"])
        .arg(s.join("calibration/handheld/hand_%02d.png"))
        .args(["-c:v", "libx264", "-crf", "12", "-pix_fmt", "yuv420p"])
        .arg(&video)
        .status()
        .unwrap();
    assert!(status.success());
    let rig_path = s.join("calibration/handheld/rig.toml");
    let rig = Rig::load(&rig_path).unwrap();
    let det = calibration::detect(&video, &rig, 2, &Refine::default(), &|_, _| {}).unwrap();
    let sources: Vec<&str> = det.frames.iter().map(|f| f.source.as_str()).collect();
    assert_eq!(det.frames.len(), 8, "{sources:?}");
    assert!(sources[1].ends_with("handheld.mp4#2"), "{sources:?}");
    let cam = calibration::calibrate(&det, &rig, &Options::default()).unwrap();
    let truth = Scene::default_rig(&Rig::default(), tracker::synth::CameraSize::P720).camera;
    let i = cam.intrinsics;
    eprintln!(
        "video, every 2nd frame: fx {} fy {} cx {} cy {} rms {}",
        i.fx, i.fy, i.cx, i.cy, cam.avg_reprojection_error
    );
    assert!((i.fx / truth.fx - 1.0).abs() < 0.003);
    assert!((i.cx - truth.cx).abs() < 2.0 && (i.cy - truth.cy).abs() < 2.0);
}
