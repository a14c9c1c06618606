//! `tracker analyse` against the synthetic truth.

mod common;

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
    let cam = common::truth_camera(hd);
    let rig = Rig::default();
    let video = out.join(format!("runs/{run}.mp4"));
    tracking::analyse(
        &video,
        &cam,
        Path::new("truth"),
        &rig,
        Path::new("rig.toml"),
        &Options::default(),
        &|_, _| {},
    )
    .unwrap()
}

fn errors(out: &Path, run: &str, track: &Track) -> Errors {
    let truth = common::truth(out, run);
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
    let out = common::scratch("track-clean");
    common::synth_runs(&out, &["a15c18t135"], 14.0, Effects::clean(), false, None);
    let e = errors(&out, "a15c18t135", &analyse(&out, "a15c18t135", false));
    assert!(e.flagged.is_empty());
    assert!(e.alpha_rms < 0.02 && e.x_rms < 0.02 && e.y_rms < 0.02);
}

#[test]
fn default_noise_blur_and_h264_two_periods() {
    let out = common::scratch("track-default");
    common::synth_runs(&out, &["a18c30t150"], 25.0, Effects::default(), false, None);
    let e = errors(&out, "a18c30t150", &analyse(&out, "a18c30t150", false));
    assert!(e.flagged.is_empty(), "no frame lost: {:?}", e.flagged);
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn motion_blur_during_snaps() {
    let out = common::scratch("track-blur");
    let fx = Effects {
        exposure_s: 1.0 / 60.0,
        ..Effects::default()
    };
    common::synth_runs(&out, &["a15c18t135"], 14.0, fx, false, None);
    let e = errors(&out, "a15c18t135", &analyse(&out, "a15c18t135", false));
    assert!(e.flagged.is_empty(), "{:?}", e.flagged);
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn hd_preset() {
    let out = common::scratch("track-hd");
    common::synth_runs(&out, &["a15c21t140"], 8.0, Effects::default(), true, None);
    let e = errors(&out, "a15c21t140", &analyse(&out, "a15c21t140", true));
    assert!(e.flagged.is_empty());
    assert!(e.alpha_rms < 0.05 && e.alpha_max < 0.2);
}

#[test]
fn occluded_marker_is_flagged_and_reacquired() {
    let out = common::scratch("track-occl");
    // The top plate's left dot is covered for frames 60..70 (at rest on a
    // held state, before the first activation ends).
    common::synth_runs(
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
