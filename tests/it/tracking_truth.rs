//! `tracker analyse` against the synthetic truth.

use crate::support;

use std::path::Path;
use tracker::rig::Rig;
use tracker::synth::Effects;
use tracker::tracking::{self, Options, Track};

struct Errors {
    alpha_rms: f64,
    alpha_max: f64,
    x_rms: f64,
    y_rms: f64,
    flagged: Vec<usize>,
}

fn analyse(out: &Path, run: &str, hd: bool) -> Track {
    let video = out.join(format!("runs/{run}.mp4"));
    support::analyse_with_truth(&video, hd, &Options::default()).unwrap()
}

fn errors(out: &Path, run: &str, track: &Track) -> Errors {
    let truth = support::truth(out, run);
    assert_eq!(truth.len(), track.rows.len(), "one row per frame");
    let (mut sa, mut sx, mut sy, mut max, mut n) = (0.0, 0.0, 0.0, 0.0f64, 0.0);
    let mut flagged = Vec::new();
    for (r, t) in track.rows.iter().zip(&truth) {
        if !r.ok {
            assert!(r.alpha_deg.is_nan(), "a flagged frame carries no value");
            flagged.push(r.frame);
            continue;
        }
        let e = r.alpha_deg - t.0;
        sa += e * e;
        sx += (r.x_mm - t.1).powi(2);
        sy += (r.y_mm - t.2).powi(2);
        max = max.max(e.abs());
        n += 1.0;
    }
    let e = Errors {
        alpha_rms: (sa / n).sqrt(),
        alpha_max: max,
        x_rms: (sx / n).sqrt(),
        y_rms: (sy / n).sqrt(),
        flagged,
    };
    eprintln!(
        "{run}: alpha RMS {:.4} deg, worst {:.4} deg, x RMS {:.4} mm, y RMS {:.4} mm, flagged {}",
        e.alpha_rms,
        e.alpha_max,
        e.x_rms,
        e.y_rms,
        e.flagged.len()
    );
    e
}

#[test]
fn noise_free_720p() {
    let out = support::scratch("track-clean");
    support::synth_runs(&out, &["a15c18t135"], 14.0, Effects::clean(), false, None);
    let e = errors(&out, "a15c18t135", &analyse(&out, "a15c18t135", false));
    assert!(e.flagged.is_empty());
    assert!(e.alpha_rms < 0.02 && e.x_rms < 0.02 && e.y_rms < 0.02);
}

#[test]
fn default_noise_blur_and_h264_two_periods() {
    let out = support::scratch("track-default");
    support::synth_runs(&out, &["a18c30t150"], 25.0, Effects::default(), false, None);
    let e = errors(&out, "a18c30t150", &analyse(&out, "a18c30t150", false));
    assert!(e.flagged.is_empty(), "no frame lost: {:?}", e.flagged);
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn motion_blur_during_snaps() {
    let out = support::scratch("track-blur");
    let fx = Effects {
        exposure_s: 1.0 / 60.0,
        ..Effects::default()
    };
    support::synth_runs(&out, &["a15c18t135"], 14.0, fx, false, None);
    let e = errors(&out, "a15c18t135", &analyse(&out, "a15c18t135", false));
    assert!(e.flagged.is_empty(), "{:?}", e.flagged);
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn hd_preset() {
    let out = support::scratch("track-hd");
    support::synth_runs(&out, &["a15c21t140"], 8.0, Effects::default(), true, None);
    let e = errors(&out, "a15c21t140", &analyse(&out, "a15c21t140", true));
    assert!(e.flagged.is_empty());
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn occluded_marker_is_flagged_and_reacquired() {
    let out = support::scratch("track-occl");
    // The top plate's left dot is covered for frames 60..70 (at rest on a
    // held state, before the first activation ends).
    support::synth_runs(
        &out,
        &["a15c18t135"],
        8.0,
        Effects::default(),
        false,
        Some((10, 10)),
    );
    let track = analyse(&out, "a15c18t135", false);
    let e = errors(&out, "a15c18t135", &track);
    assert_eq!(e.flagged, (10..20).collect::<Vec<_>>());
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
    assert_eq!(track.frames_flagged, 10);
}

/// The error of analysing `video`, as text, after checking it is of the
/// kind given (`Video`: the video is at fault; `Camera`: the camera file).
fn analyse_err(
    video: &Path,
    cam: &tracker::calibration::CameraFile,
    rig: &Rig,
    kind: fn(&tracker::Error) -> bool,
) -> String {
    let e = tracking::analyse(
        &tracker::io::Opened::file(video),
        &tracking::Setup {
            cam: &tracker::io::Loaded::made(cam.clone(), "cam.yml"),
            rig: &tracker::io::Loaded::made(rig.clone(), "rig.toml"),
        },
        &Options::default(),
        &|_, _| {},
    )
    .map(|_| ())
    .unwrap_err();
    assert!(kind(&e), "{e:?}");
    e.to_string()
}

#[test]
fn bad_input_is_named() {
    let dir = support::scratch("track-bad");
    let cam = support::truth_camera(false);
    let rig = Rig::default();
    let e = analyse_err(&dir.join("nope.mp4"), &cam, &rig, |e| {
        matches!(e, tracker::Error::Video { .. })
    });
    assert!(e.contains("nope.mp4") && e.contains("no such"), "{e}");
    std::fs::write(dir.join("empty.mp4"), b"").unwrap();
    let e = analyse_err(&dir.join("empty.mp4"), &cam, &rig, |e| {
        matches!(e, tracker::Error::Video { .. })
    });
    assert!(e.contains("empty.mp4") && e.contains("empty"), "{e}");
    std::fs::write(dir.join("text.mp4"), b"this is not a video at all").unwrap();
    let e = analyse_err(&dir.join("text.mp4"), &cam, &rig, |e| {
        matches!(e, tracker::Error::Video { .. })
    });
    assert!(e.contains("text.mp4"), "{e}");
    // A video whose frame size is not the calibration's.
    support::synth_runs(&dir, &["a18c30t150"], 2.0, Effects::default(), false, None);
    let video = dir.join("runs/a18c30t150.mp4");
    let e = analyse_err(&video, &support::truth_camera(true), &rig, |e| {
        matches!(e, tracker::Error::Camera { .. })
    });
    assert!(e.contains("1280x720") && e.contains("1920x1080"), "{e}");
    // Markers that are not in the video (a rig file with other sizes).
    let mut other = rig.clone();
    let m = other.markers.as_mut().unwrap();
    for p in [&mut m.base, &mut m.top] {
        p.dot_diameter_mm = 9.0;
        p.dots = [[-25.0, p.dots[0][1]], [25.0, p.dots[1][1]]];
    }
    let e = analyse_err(&video, &cam, &other, |e| {
        matches!(e, tracker::Error::Video { .. })
    });
    assert!(e.contains("not found in the first"), "{e}");
    // A calibration without a motion plane.
    let mut no_plane = cam.clone();
    no_plane.plane = None;
    let e = analyse_err(&video, &no_plane, &rig, |e| {
        matches!(e, tracker::Error::Camera { .. })
    });
    assert!(
        e.contains("cam.yml") && e.contains("no motion plane"),
        "{e}"
    );
}

#[test]
fn truncated_mjpeg_analyses_what_decodes() {
    let dir = support::scratch("track-trunc");
    let table = tracker::synth::ResponseTable::builtin();
    let params = tracker::params::RunParams::parse("a18c30t150").unwrap();
    let opts = tracker::synth::Options {
        out: dir.clone(),
        runs: vec![tracker::synth::SynthRun {
            params,
            response: table.response(&params).unwrap(),
        }],
        length: tracker::synth::Length::Seconds(4.0),
        leadin_s: (1.0, 1.0),
        format: tracker::synth::VideoFormat::Avi,
        seed: 5,
        ..Default::default()
    };
    tracker::synth::write_campaign(&opts, &|_| {}).unwrap();
    let full = dir.join("runs/a18c30t150.avi");
    let bytes = std::fs::read(&full).unwrap();
    let cut = dir.join("cut.avi");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let cam = support::truth_camera(false);
    let track = tracking::analyse(
        &tracker::io::Opened::file(&cut),
        &tracking::Setup {
            cam: &tracker::io::Loaded::made(cam, "cam.yml"),
            rig: &tracker::io::Loaded::made(Rig::default(), "rig.toml"),
        },
        &Options::default(),
        &|_, _| {},
    )
    .unwrap();
    eprintln!(
        "truncated: {} frames, stopped: {:?}",
        track.frames, track.stopped
    );
    assert!(track.frames > 30 && track.frames < 120);
    assert!(track.stopped.is_some(), "says where it stopped");
    let truth = support::truth(&dir, "a18c30t150");
    for r in track.rows.iter().filter(|r| r.ok) {
        assert!(
            (r.alpha_deg - truth[r.frame].0).abs() < 0.2,
            "frame {}",
            r.frame
        );
    }
    assert!(track.rows.iter().filter(|r| r.ok).count() >= track.frames - 1);
}

#[test]
fn cli_rejects_malformed_params() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(["analyse", "somewhere.mp4", "--params", "a15x18"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a15x18") && err.contains("a15c18t135"),
        "{err}"
    );
}
