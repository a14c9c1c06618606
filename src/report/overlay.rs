//! The overlay video (`<run>/overlay.mp4`): every frame of a run with what
//! the tracker measured drawn on it, read back from the run's finished
//! outputs (`track.json`, `angles.csv`, `markers.csv`, `summary.json`), so
//! that it can be made afterwards without tracking again. Each found marker
//! point is a magenta cross (dots with their expected outline, lines with
//! their fitted axis); the base frame P and the top plate's frame are drawn
//! through the calibration, so a wrong calibration shows as axes off their
//! plates; a panel gives the time, angle, sd, status and the active roll,
//! and a flagged frame gets a red border and says why.

use crate::calibration::CameraFile;
use crate::error::{Error, Result};
use crate::io::{Pixels, VideoFormat, VideoSink};
use crate::protocol::{Phase, Side};
use crate::source::Source;
use crate::summary::RunSummary;
use crate::tracking::{Row, Track};
use nalgebra::Vector2;
use opencv::core::{Mat, Point, Scalar};
use opencv::imgproc;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// The colour of the crosses on the marker points (BGR): magenta, which
/// nothing in a rig's grey scene has, so a test can find them again.
pub const CROSS_BGR: [f64; 3] = [255.0, 0.0, 255.0];
const BASE_BGR: [f64; 3] = [255.0, 160.0, 0.0];
const TOP_BGR: [f64; 3] = [0.0, 140.0, 255.0];
const X_AXIS_BGR: [f64; 3] = [0.0, 0.0, 230.0];
const Y_AXIS_BGR: [f64; 3] = [0.0, 170.0, 0.0];
/// Axis length (mm in the motion plane).
const AXIS_MM: f64 = 10.0;
/// Sub-pixel bits for OpenCV's drawing (coordinates times 16).
const SHIFT: i32 = 4;

/// Each frame's eight marker points (pixels; None where not found).
fn marker_points(track: &Track) -> Vec<[Option<Vector2<f64>>; 8]> {
    track
        .markers
        .chunks_exact(8)
        .map(|m| std::array::from_fn(|k| m[k].found.then(|| Vector2::new(m[k].u_px, m[k].v_px))))
        .collect()
}

fn colour(c: [f64; 3]) -> Scalar {
    Scalar::new(c[0], c[1], c[2], 0.0)
}

fn at(p: Vector2<f64>) -> Point {
    let k = (1 << SHIFT) as f64;
    Point::new((p.x * k).round() as i32, (p.y * k).round() as i32)
}

fn cv(e: opencv::Error) -> Error {
    Error::OpenCv {
        context: "drawing the overlay".into(),
        source: e,
    }
}

fn line(img: &mut Mat, a: Vector2<f64>, b: Vector2<f64>, c: [f64; 3], width: i32) -> Result<()> {
    imgproc::line(img, at(a), at(b), colour(c), width, imgproc::LINE_AA, SHIFT).map_err(cv)
}

fn cross(img: &mut Mat, p: Vector2<f64>) -> Result<()> {
    let d = 5.0;
    line(
        img,
        p - Vector2::new(d, 0.0),
        p + Vector2::new(d, 0.0),
        CROSS_BGR,
        1,
    )?;
    line(
        img,
        p - Vector2::new(0.0, d),
        p + Vector2::new(0.0, d),
        CROSS_BGR,
        1,
    )
}

fn text(img: &mut Mat, s: &str, x: i32, y: i32, c: [f64; 3]) -> Result<()> {
    imgproc::put_text(
        img,
        s,
        Point::new(x, y),
        imgproc::FONT_HERSHEY_SIMPLEX,
        0.6,
        colour(c),
        1,
        imgproc::LINE_AA,
        false,
    )
    .map_err(cv)
}

/// The side whose roll is on at `t`, if any.
fn active(phases: &[Phase], t: f64) -> Option<Side> {
    phases
        .iter()
        .find(|p| p.t_on <= t && t < p.t_off)
        .map(|p| p.side)
}

/// Everything the overlay draws on the frames.
struct Scene<'a> {
    track: &'a Track,
    points: Vec<[Option<Vector2<f64>>; 8]>,
    summary: &'a RunSummary,
    cam: &'a CameraFile,
    max_residual_mm: f64,
}

impl Scene<'_> {
    /// A point of P in the image, through the calibration.
    fn image_of(&self, p: Vector2<f64>) -> Option<Vector2<f64>> {
        crate::tracking::project_p(
            self.cam,
            self.track.base_angle_deg,
            self.track.base_origin_mm,
            p,
        )
    }

    /// A plate frame's axes at `origin` (P, mm) turned by `angle` (rad).
    fn axes(&self, img: &mut Mat, origin: Vector2<f64>, angle: f64) -> Result<()> {
        let (s, c) = angle.sin_cos();
        let ex = origin + AXIS_MM * Vector2::new(c, s);
        let ey = origin + AXIS_MM * Vector2::new(-s, c);
        if let (Some(o), Some(x), Some(y)) =
            (self.image_of(origin), self.image_of(ex), self.image_of(ey))
        {
            line(img, o, x, X_AXIS_BGR, 2)?;
            line(img, o, y, Y_AXIS_BGR, 2)?;
        }
        Ok(())
    }

    fn draw(&self, img: &mut Mat, k: usize) -> Result<()> {
        let (w, h) = (img.cols(), img.rows());
        let pts = self.points.get(k).copied().unwrap_or([None; 8]);
        for (plate, c) in [(0, BASE_BGR), (1, TOP_BGR)] {
            let p = &pts[4 * plate..4 * plate + 4];
            if let (Some(a), Some(b)) = (p[2], p[3]) {
                line(img, a, b, c, 1)?;
            }
            for d in p[..2].iter().flatten() {
                let r = (0.5 * self.track.expected_dot_diameter_px * (1 << SHIFT) as f64).round()
                    as i32;
                imgproc::circle(img, at(*d), r, colour(c), 1, imgproc::LINE_AA, SHIFT)
                    .map_err(cv)?;
            }
            for q in p.iter().flatten() {
                cross(img, *q)?;
            }
        }
        self.axes(img, Vector2::zeros(), 0.0)?;
        let Some(row) = self.track.rows.get(k) else {
            return Ok(());
        };
        if row.ok {
            self.axes(
                img,
                Vector2::new(row.x_mm, row.y_mm),
                row.alpha_deg.to_radians(),
            )?;
        }
        let lines = self.caption(k, row);
        imgproc::rectangle(
            img,
            opencv::core::Rect::new(0, 0, 640.min(w), 24 * lines.len() as i32 + 10),
            Scalar::all(0.0),
            -1,
            imgproc::LINE_8,
            0,
        )
        .map_err(cv)?;
        for (i, l) in lines.iter().enumerate() {
            let c = if !row.ok && i == 2 {
                [80.0, 80.0, 255.0]
            } else {
                [255.0, 255.0, 255.0]
            };
            text(img, l, 8, 24 * (i as i32 + 1), c)?;
        }
        if !row.ok {
            imgproc::rectangle(
                img,
                opencv::core::Rect::new(0, 0, w, h),
                colour([0.0, 0.0, 255.0]),
                8,
                imgproc::LINE_8,
                0,
            )
            .map_err(cv)?;
        }
        Ok(())
    }

    /// The caption of frame `k`: run, frame and time; the pose; the fit or
    /// why the frame is flagged; the rolls and the run's class.
    fn caption(&self, k: usize, row: &Row) -> [String; 4] {
        let roll = match active(&self.summary.segmentation.phases, row.t_s) {
            Some(Side::Left) => "left roll on",
            Some(Side::Right) => "right roll on",
            None => "rolls off",
        };
        let status = if row.ok {
            format!("ok, fit residual {:.3} mm", row.residual_mm)
        } else if row.markers_found < 6 {
            format!("FLAGGED: {} of 6 markers found", row.markers_found)
        } else {
            format!(
                "FLAGGED: fit residual {:.3} mm > {} mm",
                row.residual_mm, self.max_residual_mm
            )
        };
        [
            format!("{}  frame {k}  t {:.3} s", self.summary.run, row.t_s),
            if row.ok {
                format!(
                    "alpha {:.3} deg (sd {:.3})  x {:.2} mm  y {:.2} mm",
                    row.alpha_deg, row.alpha_sd_deg, row.x_mm, row.y_mm
                )
            } else {
                "alpha -".to_string()
            },
            status,
            format!("{roll}; run: {}", self.summary.class.as_str()),
        ]
    }
}

/// Writes `<dir>/overlay.mp4` (H.264, the run's size and frame rate) from a
/// finished run's track and summary and its video (`video`, else the one
/// the track names), through the calibration `cam`. `max_residual_mm` is
/// the flagging threshold the run used (for the flag's reason). Returns the
/// file written.
pub fn write_overlay(
    (track, summary): (&Track, &RunSummary),
    dir: &Path,
    video: Option<&Path>,
    cam: &CameraFile,
    max_residual_mm: f64,
    progress: &dyn Fn(usize, usize),
) -> Result<PathBuf> {
    let given = video.is_some();
    let video = video
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(&track.video));
    check_same_video(track, &video, given)?;
    let src = Source::open(&video, track.fps)?;
    let (w, h) = (src.info.width as usize, src.info.height as usize);
    let fps = if src.info.fps > 0.0 {
        src.info.fps
    } else {
        track.fps
    };
    let scene = Scene {
        track,
        points: marker_points(track),
        summary,
        cam,
        max_residual_mm,
    };
    let out = dir.join("overlay.mp4");
    let mut sink = VideoSink::open(&out, w, h, fps, VideoFormat::Mp4, 20, Pixels::Bgr)?;
    let (rx, handle) = src.start();
    let total = track.rows.len();
    let mut bgr = Mat::default();
    for frame in rx.iter() {
        imgproc::cvt_color_def(frame.image(), &mut bgr, imgproc::COLOR_GRAY2BGR).map_err(cv)?;
        scene.draw(&mut bgr, frame.index)?;
        sink.write(bgr.data_bytes().map_err(cv)?)?;
        progress(frame.index + 1, total);
    }
    drop(rx);
    handle
        .join()
        .map_err(|_| Error::bad_file(&video, "the decoding thread failed"))??;
    sink.finish()?;
    Ok(out)
}

/// Refuses a video whose content is not the one the run was measured from
/// (`track.json`'s hash): another run's, or the run's path after another
/// take replaced the file. A folder of frames has no hash and is taken by
/// its path.
fn check_same_video(track: &Track, video: &Path, given: bool) -> Result<()> {
    let expected = track
        .provenance
        .inputs
        .iter()
        .find(|i| i.path == track.video)
        .and_then(|i| i.hash.clone());
    let Some(expected) = expected else {
        return Ok(());
    };
    if !video.is_file() {
        return Err(Error::video(
            video,
            if given {
                "no such video file".to_string()
            } else {
                "the run's video is not there any more; give --video with where it is now"
                    .to_string()
            },
        ));
    }
    if crate::io::Opened::file(video).checked_hash()? == expected {
        return Ok(());
    }
    Err(Error::video(
        video,
        format!(
            "is not the video this run was measured from ({}): its content differs{}",
            track.video,
            if given {
                ""
            } else {
                "; the file was replaced since (give --video with the run's own video)"
            }
        ),
    ))
}

/// Blob `n` of an inspection, circled: a marker by name with its cross, a
/// stray or a rejection by its number in the table (which gives the
/// reason).
fn draw_candidate(
    img: &mut Mat,
    n: usize,
    b: &crate::detection::Blob,
    label: &crate::tracking::Label,
) -> Result<()> {
    use crate::tracking::{Label, MARKERS};
    let p = Vector2::new(b.x, b.y);
    let r = ((0.5 * b.major + 3.0) * (1 << SHIFT) as f64).round() as i32;
    // Markers by name; the others by their number in the table, which
    // gives the reason.
    let (col, name) = match label {
        Label::Marker(k) => (CROSS_BGR, MARKERS[*k].to_string()),
        Label::Stray => ([0.0, 220.0, 255.0], format!("{n} stray")),
        Label::Rejected(_) => ([40.0, 40.0, 230.0], n.to_string()),
    };
    imgproc::circle(img, at(p), r, colour(col), 1, imgproc::LINE_AA, SHIFT).map_err(cv)?;
    if matches!(label, Label::Marker(_)) {
        cross(img, p)?;
    }
    let x = (b.x + 0.5 * b.major + 6.0) as i32;
    imgproc::put_text(
        img,
        &name,
        Point::new(x, b.y as i32 + 4),
        imgproc::FONT_HERSHEY_SIMPLEX,
        0.4,
        colour(col),
        1,
        imgproc::LINE_AA,
        false,
    )
    .map_err(cv)?;
    Ok(())
}

/// The inspection of one frame as a PNG: every considered blob circled,
/// markers with a magenta cross and their name, marker-shaped strays in
/// yellow, rejected blobs in red with their number in the table (which
/// gives the reason), each missing marker's
/// expected place as a red ring with its name; the expected sizes at the
/// top.
pub fn inspection_png(frame: &Mat, ins: &crate::tracking::Inspection, path: &Path) -> Result<()> {
    use crate::tracking::MARKERS;
    let mut img = Mat::default();
    imgproc::cvt_color_def(frame, &mut img, imgproc::COLOR_GRAY2BGR).map_err(cv)?;
    let e = &ins.expected;
    for (n, (c, label)) in ins.blobs.iter().enumerate() {
        draw_candidate(&mut img, n, &c.blob, label)?;
    }
    for (k, f) in ins.markers.iter().enumerate() {
        if let (None, Some(p)) = (f.found, f.expected) {
            let r = ((2.0 * e.dot_radius) * (1 << SHIFT) as f64).round() as i32;
            imgproc::circle(
                &mut img,
                at(p),
                r,
                colour([0.0, 0.0, 255.0]),
                2,
                imgproc::LINE_AA,
                SHIFT,
            )
            .map_err(cv)?;
            text(
                &mut img,
                &format!("{} missing", MARKERS[k]),
                p.x as i32 + 20,
                p.y as i32 - 10,
                [0.0, 0.0, 255.0],
            )?;
        }
    }
    let width = 760.min(img.cols());
    imgproc::rectangle(
        &mut img,
        opencv::core::Rect::new(0, 0, width, 34),
        Scalar::all(0.0),
        -1,
        imgproc::LINE_8,
        0,
    )
    .map_err(cv)?;
    text(
        &mut img,
        &format!(
            "expected: dots {:.1} px across, lines {:.1} x {:.1} px; {} blobs considered",
            2.0 * e.dot_radius,
            e.line_length,
            e.line_width,
            ins.blobs.len()
        ),
        8,
        24,
        [255.0, 255.0, 255.0],
    )?;
    let size = (img.cols() as usize, img.rows() as usize);
    crate::io::write_png(path, img.data_bytes().map_err(cv)?, size, 3)
}
