//! Cycles and classification against the synthetic truth: a small campaign
//! covering all three classes, default noise and H.264, with and without the
//! voltage log.

mod common;

use std::path::Path;
use tracker::cycles::{self, Protocol, Series, Thresholds, VoltageLog};
use tracker::rig::Rig;
use tracker::synth::Effects;
use tracker::tracking::{self, Options};

const RUNS: [(&str, &str, f64, f64); 3] = [
    ("a15c18t135", "bistable", 25.0, 22.0),
    ("a18c30t150", "monostable", 6.47, 0.0),
    ("a15c18t120", "latched", 30.0, 27.5),
];

#[test]
fn campaign_of_three_classes() {
    let out = common::scratch("cycles");
    let names: Vec<&str> = RUNS.iter().map(|r| r.0).collect();
    common::synth_runs(&out, &names, 20.5, Effects::default(), false, None);
    let cam = common::truth_camera(false);
    let dt = 1.0 / 30.0;
    for (run, class, peak, held) in RUNS {
        let video = out.join(format!("runs/{run}.mp4"));
        let track = tracking::analyse(
            &video,
            &cam,
            Path::new("truth"),
            &Rig::default(),
            Path::new("rig.toml"),
            &Options::default(),
            &|_, _| {},
        )
        .unwrap();
        let t: Vec<f64> = track.rows.iter().map(|r| r.t_s).collect();
        let alpha: Vec<f64> = track.rows.iter().map(|r| r.alpha_deg).collect();
        let series = Series {
            t: &t,
            alpha: &alpha,
        };
        let log_path = out.join(format!("voltage/{run}.csv"));
        let log = VoltageLog::load(&log_path, ["t_s", "v_left_V", "v_right_V"]).unwrap();
        // A log whose clock runs 0.5 s ahead of the video's: the offset is
        // found from the motion and applied, the edges stay right.
        let shifted = VoltageLog {
            t: log.t.iter().map(|t| t + 0.5).collect(),
            ..log.clone()
        };
        let c = cycles::analyse(
            &series,
            &Protocol::default(),
            Some(&shifted),
            &Thresholds::default(),
            0.0,
        );
        let off = c.segmentation.log_offset_s.expect("offset found");
        assert!((off + 0.5).abs() <= 2.0 * dt, "{run}: offset {off}");
        assert_eq!(c.class, class);
        assert!((c.activations[0].t_on - 1.0).abs() <= 2.0 * dt);
        assert!(c.segmentation.notes.iter().any(|n| n.contains("offset")));
        for with_log in [false, true] {
            let c = cycles::analyse(
                &series,
                &Protocol::default(),
                with_log.then_some(&log),
                &Thresholds::default(),
                0.0,
            );
            eprintln!(
                "{run} (log {with_log}): {} margin {:.2}; {}; lead-in {:.3} s",
                c.class, c.margin, c.reason, c.segmentation.leadin_s
            );
            assert_eq!(c.class, class, "{run}");
            assert!(c.margin >= 0.15, "{run}: a wide margin");
            assert_eq!(c.activations.len(), 3);
            for (k, a) in c.activations.iter().enumerate() {
                // The truth's on-edges: lead-in 1 s, then every 6 s, left first.
                let on = 1.0 + 6.0 * k as f64;
                assert!(
                    (a.t_on - on).abs() <= 2.0 * dt,
                    "{run}: edge {} vs {on}",
                    a.t_on
                );
                assert!((a.t_off - (on + 2.0)).abs() <= 2.0 * dt);
                assert_eq!(a.side.sign(), if k % 2 == 0 { -1.0 } else { 1.0 });
                if class == "latched" && k > 0 {
                    continue;
                }
                eprintln!(
                    "  {:?}: plateau {:.3} held {:.3}",
                    a.side, a.plateau_deg, a.held_deg
                );
                assert!(
                    (a.plateau_deg - a.side.sign() * peak).abs() < 0.2,
                    "{run}: plateau {}",
                    a.plateau_deg
                );
                assert!(
                    (a.held_deg - a.side.sign() * held).abs() < 0.3,
                    "{run}: held {}",
                    a.held_deg
                );
            }
        }
    }
}

#[test]
fn too_short_a_run_is_unclear() {
    let t: Vec<f64> = (0..90).map(|i| i as f64 / 30.0).collect();
    let alpha = vec![0.0; 90];
    let c = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &Protocol::default(),
        None,
        &Thresholds::default(),
        0.0,
    );
    assert_eq!(c.class, "unclear");
    assert!(c.activations.is_empty());
}

#[test]
fn bad_voltage_logs_are_named() {
    let dir = common::scratch("vlog");
    let p = dir.join("log.csv");
    std::fs::write(&p, "t_s,v_left_V\n0,0\n1,0\n").unwrap();
    let e = VoltageLog::load(&p, ["t_s", "v_left_V", "v_right_V"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("log.csv") && e.contains("v_right_V"), "{e}");
    std::fs::write(&p, "t_s,v_left_V,v_right_V\n0,0,0\n1,abc,0\n").unwrap();
    let e = VoltageLog::load(&p, ["t_s", "v_left_V", "v_right_V"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("log.csv") && e.contains("v_left_V"), "{e}");
}
