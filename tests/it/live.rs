//! `tracker live`: a synthetic run piped through stdin at its frame rate,
//! and the same file read directly, give analyse's angles (within 0.001
//! degrees) with no drops; the UDP datagrams received on loopback are the
//! lines on stdout; stdin without a frame size is refused.

use crate::support;

use std::collections::HashMap;
use std::process::{Command, Stdio};
use tracker::synth::Effects;

/// frame -> alpha_deg (None when flagged) from CSV text with a header.
fn angles(text: &str, frame_col: usize, alpha_col: usize) -> HashMap<usize, Option<f64>> {
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[frame_col].parse().unwrap(), c[alpha_col].parse().ok())
        })
        .collect()
}

fn worst_diff(a: &HashMap<usize, Option<f64>>, b: &HashMap<usize, Option<f64>>) -> (f64, usize) {
    let mut worst = 0.0f64;
    let mut n = 0;
    for (f, x) in b {
        if let (Some(x), Some(Some(y))) = (x, a.get(f)) {
            worst = worst.max((x - y).abs());
            n += 1;
        }
    }
    (worst, n)
}

#[test]
fn live_gives_analyses_angles_from_stdin_and_from_a_file() {
    let out = support::scratch("live");
    // Noise-free and lossless: the frames live and analyse see are the same.
    let fx = Effects {
        crf: 0,
        ..Effects::clean()
    };
    support::synth_runs(&out, &["a15c18t135"], 5.0, fx, false, None);
    let cam = out.join("camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let (video, rig) = (
        out.join("runs/a15c18t135.mp4"),
        out.join("calibration/rig.toml"),
    );
    let (v, c, r) = (
        video.to_str().unwrap(),
        cam.to_str().unwrap(),
        rig.to_str().unwrap(),
    );
    let res = out.join("results");
    let (code, _, err) = support::tracker(&[
        "analyse",
        v,
        "--calib",
        c,
        "--rig",
        r,
        "--out",
        res.to_str().unwrap(),
        "-q",
    ]);
    assert!(code == Some(0) || code == Some(3), "{err}");
    let analysed = std::fs::read_to_string(res.join("a15c18t135/angles.csv")).unwrap();
    let truth = angles(&analysed, 0, 2);

    // From the file, as fast as it decodes.
    // The 5 s run has one activation: its class is unclear (exit 3), as
    // analyse says.
    let (code, stdout, err) = support::tracker(&["live", v, "--calib", c, "--rig", r]);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("unclear"), "{err}");
    assert!(err.contains(" 0 dropped"), "{err}");
    let (worst, n) = worst_diff(&truth, &angles(&stdout, 0, 2));
    eprintln!(
        "file: {n} frames, worst {worst:.6} deg from analyse; {}",
        err.lines().next().unwrap()
    );
    assert!(
        n + 5 >= truth.len() && worst < 0.001,
        "{n} frames, worst {worst}"
    );

    // Through stdin at the run's frame rate (ffmpeg -re), YUV 4:2:0, and
    // over UDP on loopback.
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(std::time::Duration::from_secs(3)))
        .unwrap();
    let port = sock.local_addr().unwrap().port();
    let udp = std::thread::spawn(move || {
        let mut lines = Vec::new();
        let mut buf = [0u8; 2048];
        while let Ok(n) = sock.recv(&mut buf) {
            lines.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
        lines
    });
    let mut ff = Command::new("ffmpeg")
        .args([
            "-v", "error", "-re", "-i", v, "-f", "rawvideo", "-pix_fmt", "yuv420p", "-",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let live = Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args([
            "live", "-", "--size", "1280x720", "--fps", "30", "--pix", "yuv420p", "--json",
        ])
        .args([
            "--udp",
            &format!("127.0.0.1:{port}"),
            "--calib",
            c,
            "--rig",
            r,
        ])
        .args(["--out", out.join("live").to_str().unwrap()])
        .stdin(ff.stdout.take().unwrap())
        .output()
        .unwrap();
    assert!(ff.wait().unwrap().success());
    let err = String::from_utf8_lossy(&live.stderr);
    assert_eq!(live.status.code(), Some(3), "{err}");
    let stdout = String::from_utf8_lossy(&live.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    let got: HashMap<usize, Option<f64>> = lines
        .iter()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["frame"].as_u64().unwrap() as usize,
                v["alpha_deg"].as_f64(),
            )
        })
        .collect();
    // Every frame has its line or is counted as dropped. None of the first
    // frames is dropped: the first frame's whole-frame search (about 10 ms
    // cold) is shorter than a frame's time, and a frame arriving during it
    // waits in the slot. A frame may be dropped later when the machine is
    // busy (the other tests beside this one): at most 2 % of them.
    let frames = truth.len();
    let missing: Vec<usize> = (0..frames).filter(|k| !got.contains_key(k)).collect();
    assert!(
        err.contains(&format!(
            "{} frames tracked, {} dropped",
            frames - missing.len(),
            missing.len()
        )) && !missing.iter().any(|&k| k < 5)
            && missing.len() * 50 <= frames,
        "frames dropped: {missing:?}; {err}"
    );
    let (worst, n) = worst_diff(&truth, &got);
    eprintln!(
        "stdin: {n} frames, worst {worst:.6} deg from analyse; {}",
        err.lines().next().unwrap()
    );
    assert!(
        n + 5 >= truth.len() && worst < 0.001,
        "{n} frames, worst {worst}"
    );
    assert!(out.join("live/angles.csv").is_file(), "the series is saved");
    let received = udp.join().unwrap();
    assert_eq!(received, lines, "UDP datagrams are stdout's lines");

    // Stdin without a frame size: named, exit 2.
    let (code, _, err) = support::tracker(&["live", "-", "--calib", c, "--rig", r]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--size"), "{err}");
}

/// A camera without the `v4l` feature is refused with the two ways to
/// read it (CI builds without the feature).
#[test]
fn a_camera_without_the_v4l_feature_is_refused_with_the_ways_to_read_it() {
    let dir = support::scratch("live-camera");
    let cam = dir.join("camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, tracker::rig::Rig::default().to_toml()).unwrap();
    let (code, _, err) = support::tracker(&[
        "live",
        "/dev/video0",
        "--size",
        "640x480",
        "--calib",
        cam.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("/dev/video0")
            && err.contains("--features v4l")
            && err.contains("ffmpeg -f v4l2"),
        "{err}"
    );
}

/// Frames on stdin that are not of the size `--size` says: input that ends
/// inside a frame is refused (exit 2), naming the flags, the series not
/// written.
#[test]
fn stdin_that_ends_inside_a_frame_is_refused() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let dir = support::scratch("live-partial");
    let cam = dir.join("camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, tracker::rig::Rig::default().to_toml()).unwrap();
    let out = dir.join("series");
    let mut live = Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["live", "-", "--size", "1280x720", "--fps", "30", "--calib"])
        .arg(&cam)
        .arg("--rig")
        .arg(&rig)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Two and a half grey 1280x720 frames.
    let bytes = vec![200u8; 1280 * 720 * 5 / 2];
    live.stdin.take().unwrap().write_all(&bytes).unwrap();
    let done = live.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(2), "{err}");
    assert!(
        err.contains("stdin ended") && err.contains("--size"),
        "{err}"
    );
    assert!(!out.with_extension("csv").exists() && !out.join("angles.csv").exists());
}

/// YUV frames read as grey (`--pix gray` for yuv420p frames): two frames
/// in three carry chroma where the image should be, most frames are
/// flagged and the class is `unclear`, exit 3, never a clean exit; read as
/// what they are, the same frames give the run's class, exit 0.
#[test]
fn yuv_frames_read_as_grey_are_unclear() {
    use std::process::{Command, Stdio};
    let out = support::scratch("live-yuv-as-grey");
    support::synth_runs(&out, &["a18c30t150"], 14.0, Effects::default(), false, None);
    let cam = out.join("camera.yml");
    support::truth_camera(false).write(&cam).unwrap();
    let video = out.join("runs/a18c30t150.mp4");
    for (pix, want) in [("yuv420p", 0), ("gray", 3)] {
        let mut ff = Command::new("ffmpeg")
            .args(["-v", "error", "-i"])
            .arg(&video)
            .args(["-f", "rawvideo", "-pix_fmt", "yuv420p", "-"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let live = Command::new(env!("CARGO_BIN_EXE_tracker"))
            .args([
                "live", "-", "--size", "1280x720", "--fps", "30", "--pix", pix,
            ])
            .arg("--calib")
            .arg(&cam)
            .arg("--rig")
            .arg(out.join("calibration/rig.toml"))
            .stdin(ff.stdout.take().unwrap())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let _ = ff.wait();
        let err = String::from_utf8_lossy(&live.stderr);
        assert_eq!(live.status.code(), Some(want), "--pix {pix}: {err}");
    }
}
