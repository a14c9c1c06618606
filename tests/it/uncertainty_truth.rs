//! The per-frame uncertainty against the synthetic truth: over pixel noise
//! of 1, 2 and 4 grey levels and H.264 and MJPEG, the share of frames whose
//! true angle error lies within two of the reported standard deviations
//! (near 95 % if the sd is honest; docs/validation.md gives the figures). And the
//! raw marker points against the truth's projected centres.

use crate::support;

use std::path::Path;
use tracker::synth::{self, Effects, VideoFormat};
use tracker::tracking::{Options, Track};

fn synth_run(out: &Path, run: &str, fx: Effects, format: VideoFormat, seed: u64) {
    let table = synth::ResponseTable::builtin();
    let params = tracker::params::RunParams::parse(run).unwrap();
    let opts = synth::Options {
        out: out.to_path_buf(),
        runs: vec![synth::SynthRun {
            params,
            response: table.response(&params).unwrap(),
        }],
        length: synth::Length::Seconds(9.0),
        leadin_s: (0.5, 1.5),
        effects: fx,
        format,
        seed,
        stills: 0,
        handheld: 0,
        ..Default::default()
    };
    synth::write_campaign(&opts, &|_| {}).unwrap();
}

fn analyse(video: &Path) -> Track {
    support::analyse_with_truth(video, false, &Options::default()).unwrap()
}

/// The share of good frames whose alpha error, less the run's shared
/// (systematic) error, lies within 2 sd; the median sd; and the shared
/// error (the mean) against its stated sd.
fn coverage(out: &Path, run: &str, track: &Track) -> (f64, f64, f64) {
    let truth = support::truth(out, run);
    let errors = support::angle_errors(out, run, track);
    let shared = errors.iter().sum::<f64>() / errors.len() as f64;
    let (mut inside, mut n) = (0usize, 0usize);
    let mut sds = Vec::new();
    for (r, t) in track.rows.iter().zip(&truth) {
        if !r.ok {
            assert!(r.alpha_sd_deg.is_nan(), "a flagged frame has no sd");
            continue;
        }
        assert!(r.alpha_sd_deg > 0.0 && r.x_sd_mm > 0.0 && r.y_sd_mm > 0.0);
        n += 1;
        sds.push(r.alpha_sd_deg);
        if (r.alpha_deg - t.0 - shared).abs() <= 2.0 * r.alpha_sd_deg {
            inside += 1;
        }
    }
    sds.sort_by(f64::total_cmp);
    (inside as f64 / n as f64, sds[sds.len() / 2], shared)
}

/// Each measured activation's plateau error (less the run's shared error)
/// and its stated sd, matched to the truth's activation by its on-edge.
fn plateau_errors(out: &Path, run: &str, track: &Track, shared: f64) -> Vec<(f64, f64)> {
    use tracker::cycles::{self, Series, Thresholds};
    let t: Vec<f64> = track.rows.iter().map(|r| r.t_s).collect();
    let alpha: Vec<f64> = track.rows.iter().map(|r| r.alpha_deg).collect();
    let sd: Vec<f64> = track.rows.iter().map(|r| r.alpha_sd_deg).collect();
    let mut c = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &tracker::protocol::Protocol::default(),
        None,
        &Thresholds::default(),
        0.0,
    );
    c.attach_sd(&t, &sd);
    let path = out.join(format!("truth/{run}_cycles.csv"));
    let df = tracker::io::read_csv(&path).unwrap();
    let on = tracker::io::f64_column(&df, "t_on_s", &path).unwrap();
    let plateau = tracker::io::f64_column(&df, "plateau_deg", &path).unwrap();
    c.activations
        .iter()
        .filter_map(|a| {
            let k = (0..on.len()).find(|&k| (on[k] - a.t_on_s).abs() < 0.1)?;
            assert!(a.plateau_sd_deg > 0.0 && a.peak_sd_deg > 0.0);
            Some((a.plateau_deg - plateau[k] - shared, a.plateau_sd_deg))
        })
        .collect()
}

#[test]
fn two_sd_cover_about_95_percent_of_true_errors() {
    let mut report = Vec::new();
    let mut cases = Vec::new();
    let mut plateaus = Vec::new();
    for (k, noise) in [1.0, 2.0, 4.0].into_iter().enumerate() {
        for (format, ext) in [(VideoFormat::Mp4, "mp4"), (VideoFormat::Avi, "avi")] {
            let out = support::scratch(&format!("cover-{noise}-{ext}"));
            let run = ["a15c18t135", "a18c30t150", "a15c21t140"][k];
            let fx = Effects {
                noise_sigma: noise,
                ..Effects::default()
            };
            synth_run(&out, run, fx, format, 11 + k as u64);
            let track = analyse(&out.join(format!("runs/{run}.{ext}")));
            let (c, sd, shared) = coverage(&out, run, &track);
            plateaus.extend(plateau_errors(&out, run, &track, shared));
            report.push(format!(
                "noise {noise} {ext}: {:.1} % within 2 sd (median sd {sd:.4} deg); shared error \
                 {shared:+.4} deg, base sd {:.4} deg",
                100.0 * c,
                track.base_alpha_sd_deg
            ));
            cases.push((c, shared, track.base_alpha_sd_deg));
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    eprintln!("{}", report.join("\n"));
    let mut mean = 0.0;
    for (line, (c, shared, base_sd)) in report.iter().zip(&cases) {
        assert!((0.8..=1.0).contains(c), "{line}");
        assert!(
            shared.abs() <= 2.5 * base_sd,
            "{line}: the shared error is not covered"
        );
        mean += c / cases.len() as f64;
    }
    assert!((0.88..=0.99).contains(&mean), "mean coverage {mean:.3}");
    // Each activation's plateau against the truth's, less the run's shared
    // error, in units of its stated sd.
    let z: Vec<f64> = plateaus.iter().map(|(e, sd)| e / sd).collect();
    eprintln!("plateau errors / sd over {} activations: {z:.2?}", z.len());
    assert!(z.len() >= 6, "activations measured: {}", z.len());
    assert!(
        z.iter().all(|z| z.abs() < 3.0),
        "a plateau off by 3 sd or more"
    );
}

#[test]
fn marker_points_sit_on_the_truth() {
    let out = support::scratch("markers-truth");
    // Noise-free and lossless (x264 at crf 0), so that what is left is the
    // tracker's own error.
    let fx = Effects {
        crf: 0,
        ..Effects::clean()
    };
    support::synth_runs(&out, &["a15c18t135"], 9.0, fx, false, None);
    let track = analyse(&out.join("runs/a15c18t135.mp4"));
    let truth = support::true_points(&out, "a15c18t135");
    assert_eq!(track.markers.len(), 8 * truth.len(), "eight rows per frame");
    let mut worst = [0.0f64; 8];
    let mut sum = [0.0f64; 8];
    let mut n = 0usize;
    for (i, m) in track.markers.iter().enumerate() {
        assert_eq!(
            (m.frame, m.marker),
            (i / 8, i % 8),
            "frame by frame, in order"
        );
        if !m.found {
            continue;
        }
        let t = truth[m.frame][m.marker];
        let e = (m.u_px - t.0).hypot(m.v_px - t.1);
        worst[m.marker] = worst[m.marker].max(e);
        sum[m.marker] += e * e;
        n += 1;
    }
    let rms: Vec<f64> = sum.iter().map(|s| (s / (n / 8) as f64).sqrt()).collect();
    eprintln!("marker centres against the truth: RMS {rms:.4?} px, worst {worst:.4?} px");
    assert!(n > 7 * truth.len(), "nearly every marker found");
    // Measured: every dot centre within 0.005 px; the line ends (rebuilt
    // from the line's centroid and direction with the rig's length, so
    // not centres) 0.011 to 0.021 px.
    for k in 0..8 {
        let name = tracker::tracking::MARKER_NAMES[k];
        let dot = matches!(k, 0 | 1 | 4 | 5);
        let limit = if dot { 0.01 } else { 0.03 };
        assert!(
            worst[k] < limit,
            "{name}: {:.4} px from the truth",
            worst[k]
        );
        assert!(
            rms[k] < 0.025,
            "{name}: RMS {:.4} px from the truth",
            rms[k]
        );
    }
}
