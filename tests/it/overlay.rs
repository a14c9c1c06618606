//! The overlay video: it decodes, has every frame, and its magenta crosses
//! sit on the measured marker points; `tracker overlay` remakes it from the
//! finished outputs alone; bad folders are named.

use crate::support;

use std::path::Path;
use tracker::source::Source;

const W: usize = 1280;
const H: usize = 720;

/// The centroid of the magenta pixels within `r` px of `p`, if any, in a
/// BGR frame.
fn magenta_near(px: &[u8], p: (f64, f64), r: f64) -> Option<(f64, f64, usize)> {
    let (w, h) = (W as i64, H as i64);
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for y in (p.1 - r).floor() as i64..=(p.1 + r).ceil() as i64 {
        for x in (p.0 - r).floor() as i64..=(p.0 + r).ceil() as i64 {
            if x < 0 || y < 0 || x >= w || y >= h {
                continue;
            }
            let i = 3 * (y * w + x) as usize;
            let (b, g, rr) = (px[i] as i32, px[i + 1] as i32, px[i + 2] as i32);
            if b > 150 && rr > 150 && g < 110 && (x as f64 - p.0).hypot(y as f64 - p.1) <= r {
                sx += x as f64;
                sy += y as f64;
                n += 1;
            }
        }
    }
    (n > 0).then(|| (sx / n as f64, sy / n as f64, n))
}

fn rows(path: &Path) -> Vec<Vec<String>> {
    support::rows(path).into_iter().skip(1).collect()
}

#[test]
fn overlay_has_every_frame_and_its_crosses_sit_on_the_markers() {
    let out = support::scratch("overlay");
    // A dot occluded for a few frames: those frames are flagged in the overlay too.
    let run = support::shared_run("a15c18t135", 8.0, Some((60, 5)));
    let cam = run.join("camera.yml");
    let res = out.join("results");
    let (code, _, err) = support::tracker(&[
        "analyse",
        run.join("runs/a15c18t135.mp4").to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--rig",
        run.join("calibration/rig.toml").to_str().unwrap(),
        "--out",
        res.to_str().unwrap(),
        "--overlay",
        "--quiet",
    ]);
    assert!(code == Some(0) || code == Some(3), "{err}");
    let dir = res.join("a15c18t135");
    let angles = rows(&dir.join("angles.csv"));
    let markers = rows(&dir.join("markers.csv"));
    // The overlay in colour, frame by frame, through the ffmpeg command.
    let mut child = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(dir.join("overlay.mp4"))
        .args(["-f", "rawvideo", "-pix_fmt", "bgr24", "-"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut px = vec![0u8; W * H * 3];
    let mut frames = 0;
    let mut checked = 0;
    let mut worst = 0.0f64;
    let mut flagged = 0;
    while std::io::Read::read_exact(&mut stdout, &mut px).is_ok() {
        let index = frames;
        frames += 1;
        if angles[index][10] == "false" {
            // A flagged frame stands out: a red border.
            let i = 3 * (360 * W + 2);
            assert!(
                px[i + 2] > 180 && px[i + 1] < 90 && px[i] < 90,
                "frame {index} has no red border"
            );
            flagged += 1;
        }
        if index % 29 != 0 {
            continue;
        }
        for m in &markers[8 * index..8 * index + 8] {
            if m[6] != "true" {
                continue;
            }
            let p: (f64, f64) = (m[2].parse().unwrap(), m[3].parse().unwrap());
            let (cx, cy, n) = magenta_near(&px, p, 6.0)
                .unwrap_or_else(|| panic!("frame {index}: no cross at {} {p:?}", m[1]));
            let off = (cx - p.0).hypot(cy - p.1);
            // H.264's half-resolution colour blurs a cross by about a pixel.
            assert!(
                n >= 8 && off < 1.2,
                "frame {index}: {}'s cross {off:.2} px off",
                m[1]
            );
            worst = worst.max(off);
            checked += 1;
        }
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(frames, angles.len(), "every frame");
    assert!(flagged >= 5, "the occluded frames are flagged: {flagged}");
    assert!(checked >= 60, "{checked} crosses checked");
    eprintln!("{checked} crosses, worst {worst:.2} px from the measured points");
    // Remade from the outputs alone, without tracking: the same frames.
    std::fs::remove_file(dir.join("overlay.mp4")).unwrap();
    let (code, _, err) = support::tracker(&["overlay", dir.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, Some(0), "{err}");
    let again = Source::open(&dir.join("overlay.mp4"), 30.0).unwrap();
    assert!(again.info.frames == 0 || again.info.frames == angles.len());
    // A folder that is not a run's results is named, and nothing is written.
    let (code, _, err) = support::tracker(&["overlay", out.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("track.json"), "{err}");
    assert!(!out.join("overlay.mp4").exists());
}
