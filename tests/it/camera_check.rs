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

fn analysed(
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
