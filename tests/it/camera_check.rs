//! Each run checks that its camera is still its calibration's: the
//! reference board where the camera file puts it. A video mirrored,
//! flipped or taken after the camera was bumped is `unclear` (exit 3),
//! naming why; the same video re-encoded harder still passes.

use crate::support::{self, Camp};
use std::path::Path;

/// `ffmpeg -vf FILTER` of the tiny campaign's run into `to` (H.264, `crf`).
fn filtered(filter: &str, crf: u32, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    let ok = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(Camp::get().dir.join("runs/a18c30t150.mp4"))
        .args(["-vf", filter, "-c:v", "libx264", "-crf", &crf.to_string()])
        .args(["-pix_fmt", "yuv420p"])
        .arg(to)
        .status()
        .unwrap()
        .success();
    assert!(ok, "ffmpeg {filter}");
}

/// The tiny campaign's run through `ffmpeg -vf FILTER` (H.264, `crf`),
/// analysed: the exit code, the output, summary.json and track.json.
pub(crate) fn analysed(
    name: &str,
    filter: &str,
    crf: u32,
) -> (Option<i32>, String, serde_json::Value, serde_json::Value) {
    let c = Camp::get();
    let dir = support::scratch(&format!("camera-check-{name}"));
    let video = dir.join("a18c30t150.mp4");
    filtered(filter, crf, &video);
    let out = dir.join("out");
    let a = c.analyse_args(&video, None, &out);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, text) = support::tracker_joined(&a, 120);
    let run = out.join("a18c30t150");
    let summary = support::json(&run.join("summary.json"));
    let track = support::json(&run.join("track.json"));
    (code, text, summary, track)
}

#[test]
fn a_camera_that_held_still_passes_even_compressed_hard() {
    for (name, crf) in [("same", 18), ("crf34", 34)] {
        let (code, out, summary, track) = analysed(name, "null", crf);
        assert_eq!(code, Some(0), "{name}: {out}");
        let off = track["camera_check"]["offset_mm"].as_f64().unwrap();
        // The true camera: the board's corners within their own noise.
        assert!(off < 0.15, "{name}: board {off} mm off its place");
        let notes = summary["segmentation"]["notes"].to_string();
        assert!(notes.contains("the camera is its calibration's"), "{notes}");
    }
}

#[test]
fn a_mirrored_flipped_or_bumped_video_is_unclear() {
    // hflip and vflip mirror the scene; a shift of 6 px (about 2 mm at the
    // board) and a turn of half a degree are a bumped camera.
    for (name, filter) in [
        ("hflip", "hflip"),
        ("vflip", "vflip"),
        ("shift", "pad=iw+6:ih:6:0:white,crop=iw-6:ih:0:0"),
        ("turn", "rotate=0.5*PI/180:fillcolor=white"),
    ] {
        let (code, out, summary, track) = analysed(name, filter, 18);
        assert_eq!(code, Some(3), "{name}: {out}");
        let reason = summary["class"].as_str().unwrap().to_string()
            + " "
            + summary["reason"].as_str().unwrap_or_default();
        assert!(
            reason.starts_with("unclear") && reason.contains("reference board lies"),
            "{name}: {reason}"
        );
        let off = track["camera_check"]["offset_mm"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let tol = track["camera_check"]["tolerance_mm"].as_f64().unwrap();
        assert!(off > tol, "{name}: {off} <= {tol}");
    }
}

/// The tiny campaign's camera file with `from` replaced by `to`, written
/// as `name.yml` in a scratch folder.
fn edited_camera(name: &str, from: &str, to: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(Camp::get().dir.join("calibration/camera.yml")).unwrap();
    assert!(text.contains(from), "{from} not in the camera file");
    let dir = support::scratch(&format!("camera-edit-{name}"));
    let path = dir.join(format!("{name}.yml"));
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

#[test]
fn an_edited_camera_file_is_blamed_not_the_video() {
    let c = Camp::get();
    // Another image size, a focal length ten times too long, a k1 of 1e6:
    // exit 2, the camera file named first.
    for (name, from, to, says) in [
        (
            "size",
            "image_width: 1280",
            "image_width: 1920",
            "is a calibration for 1920x720 images",
        ),
        (
            "fx",
            "data: [ 1100., 0.",
            "data: [ 11000., 0.",
            "does not describe the camera of",
        ),
        (
            "k1",
            "data: [ -1.0000000000000001e-01",
            "data: [ 1.0e6",
            "does not describe the camera of",
        ),
        (
            "plane",
            "plane_rvec: !!opencv-matrix",
            "plane_rvec_: !!opencv-matrix",
            "plane_rvec",
        ),
    ] {
        let cam = edited_camera(name, from, to);
        let out = cam.parent().unwrap().join("out");
        let (code, text) = c.analyse_with(Some(&cam), &out, &["--quiet"]);
        assert_eq!(code, Some(2), "{name}: {text}");
        let first = text
            .lines()
            .find(|l| l.starts_with("tracker: error"))
            .unwrap_or_default();
        assert!(
            first.contains(&format!("{name}.yml: ")) && first.contains(says),
            "{name}: {text}"
        );
        assert!(
            !out.join("a18c30t150").exists(),
            "{name}: a run folder was written"
        );
    }
}

#[test]
fn a_camera_plane_turned_by_half_a_turn_is_unclear() {
    use nalgebra::{Rotation3, Vector3};
    let c = Camp::get();
    // About the plane's own x axis (it then faces away) and its normal.
    for (name, axis) in [
        ("about-x", Vector3::x_axis()),
        ("about-z", Vector3::z_axis()),
    ] {
        let mut cam = tracker::calibration::CameraFile::load(&c.dir.join("calibration/camera.yml"))
            .unwrap()
            .into_inner();
        let plane = cam.plane.as_mut().unwrap();
        let r = Rotation3::new(Vector3::from(plane.rvec))
            * Rotation3::from_axis_angle(&axis, std::f64::consts::PI);
        plane.rvec = r.scaled_axis().into();
        let dir = support::scratch(&format!("camera-turned-{name}"));
        let path = dir.join("camera.yml");
        cam.write(&path).unwrap();
        let out = dir.join("out");
        let (code, text) = c.analyse_with(Some(&path), &out, &["--quiet"]);
        assert_eq!(code, Some(3), "{name}: {text}");
        let s = support::json(&out.join("a18c30t150/summary.json"));
        assert!(
            s["reason"]
                .as_str()
                .unwrap()
                .contains("reference board lies"),
            "{name}: {s}"
        );
    }
}

#[test]
fn a_voltage_log_the_other_way_round_from_the_motion_is_unclear() {
    let c = Camp::get();
    let own = support::rows(&c.dir.join("voltage/a18c30t150.csv"));
    let dir = support::scratch("camera-check-swapped-log");
    let log = dir.join("swapped.csv");
    let body: String = own
        .iter()
        .map(|r| format!("{},{},{}\n", r[0], r[2], r[1]))
        .collect();
    std::fs::write(
        &log,
        body.replacen("v_right_V,v_left_V", "v_left_V,v_right_V", 1),
    )
    .unwrap();
    let out = dir.join("out");
    let (code, text) = c.analyse(&out, &["--voltage", log.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, Some(3), "{text}");
    let s = support::json(&out.join("a18c30t150/summary.json"));
    let reason = s["reason"].as_str().unwrap();
    assert!(
        reason.contains("the motion goes the other way from the voltage log's rolls"),
        "{reason}"
    );
}
