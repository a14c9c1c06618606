//! Cycles and classification against the synthetic truth.
//!
//! `matrix_of_runs` drives the cycles stage with the synthetic rig's own
//! trajectories (the angle a perfect tracker would see, plus tracking
//! noise and a few flagged frames) over the matrix a lab varies: the three
//! classes x both first sides x three protocols (2/4, 3/5, 2.5/3.5 s) x lead-ins from 0.3 s to
//! almost a whole period x 1 to 20 periods x 30 and 60 fps x starting at
//! rest or held, with random responses, with and without the voltage log.
//! The rendered videos in `videos_end_to_end` then take the same cases
//! through the whole pipeline and the CLI.

use crate::support;

use std::path::Path;
use tracker::cycles::{self, Cycles, Series, Thresholds, VoltageLog};
use tracker::protocol::{Protocol, Schedule, Side, Stability};
use tracker::synth::{self, Response, SplitMix, Start, TrueActivation};

/// A normal sample (Box-Muller).
fn normal(rng: &mut SplitMix) -> f64 {
    let u = rng.uniform().max(1e-12);
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * rng.uniform()).cos()
}

/// A random response of the class, spread over what the model and the
/// paper give.
fn response(class: Stability, rng: &mut SplitMix) -> Response {
    let mut u = |a: f64, b: f64| a + (b - a) * rng.uniform();
    let (peak, held) = match class {
        Stability::Monostable => (u(4.0, 12.0), 0.0),
        Stability::Bistable => {
            let p = u(12.0, 28.0);
            (p, p * u(0.45, 0.92))
        }
        Stability::Latched => {
            let p = u(20.0, 32.0);
            (p, p * u(0.85, 0.95))
        }
        Stability::Unclear => unreachable!("a response has a class"),
    };
    Response {
        class,
        peak_deg: peak,
        held_deg: held,
        natural_hz: u(0.8, 2.0),
        damping: u(0.4, 0.9),
        pullback: u(0.1, 0.5),
    }
}

/// One synthetic run's series: the true trajectory sampled at `fps` (on a
/// video clock running `clock` times the amplifier's), tracking noise of
/// 0.025 deg, and about 1 % of the frames flagged.
struct Run {
    t: Vec<f64>,
    alpha: Vec<f64>,
    truth: Vec<TrueActivation>,
    log: VoltageLog,
}

fn run(r: &Response, sch: &Schedule, start: Start, fps: f64, duration: f64, seed: u64) -> Run {
    let traj = synth::simulate(r, sch, start, duration);
    let frames = (duration * fps).round() as usize;
    let mut rng = SplitMix::new(seed);
    let t: Vec<f64> = (0..frames).map(|i| i as f64 / fps).collect();
    let alpha = t
        .iter()
        .map(|&t| {
            if rng.uniform() < 0.01 {
                f64::NAN
            } else {
                traj.alpha_at(t) + 0.025 * normal(&mut rng)
            }
        })
        .collect();
    let n = (duration * 100.0) as usize + 1;
    let lt: Vec<f64> = (0..n).map(|k| k as f64 / 100.0).collect();
    let v: Vec<(f64, f64)> = lt.iter().map(|&t| sch.voltage(t)).collect();
    Run {
        t,
        alpha,
        truth: synth::true_activations(&traj, fps, frames),
        log: VoltageLog {
            t: lt,
            left: v.iter().map(|x| x.0).collect(),
            right: v.iter().map(|x| x.1).collect(),
        },
    }
}

fn analyse(r: &Run, p: &Protocol, log: Option<&VoltageLog>) -> Cycles {
    cycles::analyse(
        &Series {
            t: &r.t,
            alpha: &r.alpha,
        },
        p,
        log,
        &Thresholds::default(),
        0.01,
    )
}

/// Every activation against the truth: sides, edges within one frame,
/// plateau and held angle within 0.05 degrees, and (where the activation
/// moves the angle) the peak within `peak_tol`. Returns the peak errors.
///
/// Why the peak's tolerance depends on the frame rate: a snap's peak lasts
/// about 0.1 s, three frames at 30 fps; with 0.025 deg of noise per frame
/// no estimate from those frames has a standard error under about 0.016
/// deg, so 0.05 would be exceeded by chance over the hundreds of peaks
/// here. At 60 fps 0.05 holds; at 30 fps 0.08 is asked, and the peaks' RMS
/// error over all runs is held under 0.025 deg.
fn check(case: &str, c: &Cycles, r: &Run, class: Stability, dt: f64) -> Vec<f64> {
    let peak_tol = if dt < 0.02 { 0.05 } else { 0.08 };
    let mut peak_errors = Vec::new();
    assert_eq!(c.class, class, "{case}: {}", c.reason);
    assert!(
        (0.0..=1.0).contains(&c.margin),
        "{case}: margin {}",
        c.margin
    );
    assert_eq!(c.activations.len(), r.truth.len(), "{case}");
    for (a, t) in c.activations.iter().zip(&r.truth) {
        assert_eq!(a.side, t.side, "{case}: activation {}", a.index);
        assert!(
            (a.t_on_s - t.t_on_s).abs() <= dt && (a.t_off_s - t.t_off_s).abs() <= dt,
            "{case}: edges {:.3}-{:.3} vs {:.3}-{:.3}",
            a.t_on_s,
            a.t_off_s,
            t.t_on_s,
            t.t_off_s
        );
        let moved = (t.plateau_deg - a.angle_before_deg).abs() > 1.0;
        let near = |x: f64, y: f64| (x - y).abs() <= 0.05 || (x.is_nan() && y.is_nan());
        assert!(
            near(a.plateau_deg, t.plateau_deg),
            "{case}: plateau {} vs {}",
            a.plateau_deg,
            t.plateau_deg
        );
        assert!(
            near(a.held_deg, t.held_deg),
            "{case}: held {} vs {}",
            a.held_deg,
            t.held_deg
        );
        if moved {
            assert!(
                (a.peak_deg - t.peak_deg).abs() <= peak_tol,
                "{case}: peak {} vs {} (t {:.3} vs {:.3})",
                a.peak_deg,
                t.peak_deg,
                a.t_peak_s,
                t.t_peak_s
            );
            peak_errors.push(a.peak_deg - t.peak_deg);
        }
    }
    peak_errors
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

#[test]
fn matrix_of_runs() {
    let mut rng = SplitMix::new(11);
    let mut cases = 0;
    let mut worst = [0.0f64; 3];
    let mut peaks = Vec::new();
    let mut contrast = f64::MAX;
    let mut coherence = f64::MAX;
    for class in [
        Stability::Monostable,
        Stability::Bistable,
        Stability::Latched,
    ] {
        for first in [Side::Left, Side::Right] {
            for (on, off) in [(2.0, 4.0), (3.0, 5.0), (2.5, 3.5)] {
                let p = Protocol {
                    on_s: on,
                    off_s: off,
                    ..Protocol::default()
                };
                let half = on + off;
                for (li, leadin) in [0.3, on + 0.7, 2.0 * half - 0.5].into_iter().enumerate() {
                    let k = cases;
                    cases += 1;
                    let fps = if k % 2 == 0 { 30.0 } else { 60.0 };
                    let periods = [1, 2, 3, 4][(k / 2) % 4];
                    let start = match (class, li % 2) {
                        (Stability::Monostable, _) => Start::Rest,
                        (Stability::Latched, 0) => Start::Rest,
                        _ => Start::Held(first.other()),
                    };
                    let r = response(class, &mut rng);
                    let sch = Schedule::new(&p, leadin, first);
                    let duration = leadin + 2.0 * periods as f64 * half + 0.5;
                    let data = run(&r, &sch, start, fps, duration, k as u64);
                    for with_log in [false, true] {
                        let case = format!(
                            "{} {first:?} first, {on}/{off} s, lead-in {leadin} s, {periods} periods, {fps} fps, {start:?}, log {with_log}",
                            class.as_str()
                        );
                        let c = analyse(&data, &p, with_log.then_some(&data.log));
                        peaks.extend(check(&case, &c, &data, class, 1.0 / fps));
                        contrast = contrast.min(c.segmentation.contrast);
                        coherence = coherence.min(c.segmentation.coherence);
                        for (a, t) in c.activations.iter().zip(&data.truth) {
                            worst[0] = worst[0].max((a.t_on_s - t.t_on_s).abs() * fps);
                            worst[1] = worst[1].max((a.plateau_deg - t.plateau_deg).abs());
                            if (t.plateau_deg - a.angle_before_deg).abs() > 1.0 {
                                worst[2] = worst[2].max((a.peak_deg - t.peak_deg).abs());
                            }
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{cases} runs x 2: worst on-edge {:.2} frames, plateau {:.3} deg, peak {:.3} deg (RMS {:.3} over {} peaks)",
        worst[0], worst[1], worst[2], rms(&peaks), peaks.len()
    );
    eprintln!("lowest of a right segmentation: coherence {coherence:.2}, contrast {contrast:.2}");
    assert!(rms(&peaks) < 0.025);
}

#[test]
fn long_runs_and_clocks() {
    // 150 s (the run reported wrong before) and 20 periods, mono-stable and
    // bi-stable, right roll first; then a camera clock 0.3 % fast.
    let mut rng = SplitMix::new(5);
    let p = Protocol::default();
    for (class, periods, fps) in [
        (Stability::Monostable, None, 30.0),
        (Stability::Bistable, Some(20), 30.0),
        (Stability::Latched, Some(20), 60.0),
    ] {
        let r = response(class, &mut rng);
        let sch = Schedule::new(&p, 1.9, Side::Right);
        let duration = periods
            .map(|n| 1.9 + 12.0 * n as f64 + 0.5)
            .unwrap_or(150.0);
        let data = run(
            &r,
            &sch,
            Start::natural(class, Side::Right),
            fps,
            duration,
            9,
        );
        for with_log in [false, true] {
            let case = format!("{} {duration} s, log {with_log}", class.as_str());
            let c = analyse(&data, &p, with_log.then_some(&data.log));
            check(&case, &c, &data, class, 1.0 / fps);
        }
    }
    // The video's clock runs 0.3 % fast: its timestamps stretch by 1.003.
    let r = response(Stability::Monostable, &mut rng);
    let sch = Schedule::new(&p, 0.8, Side::Left);
    let mut data = run(&r, &sch, Start::Rest, 30.0, 150.0, 4);
    for t in &mut data.t {
        *t *= 1.003;
    }
    for a in &mut data.truth {
        a.t_on_s *= 1.003;
        a.t_off_s *= 1.003;
    }
    let c = analyse(&data, &p, None);
    assert!(
        c.segmentation.notes.iter().any(|n| n.contains("clock")),
        "{:?}",
        c.segmentation.notes
    );
    check(
        "clock 0.3 % fast",
        &c,
        &data,
        Stability::Monostable,
        1.0 / 30.0,
    );
}

#[test]
fn a_video_that_starts_inside_an_activation() {
    let mut rng = SplitMix::new(8);
    let p = Protocol {
        on_s: 3.0,
        off_s: 5.0,
        ..Protocol::default()
    };
    for class in [Stability::Monostable, Stability::Bistable] {
        let r = response(class, &mut rng);
        // The protocol began 1.2 s before the video: a right activation is
        // in progress at t = 0.
        let sch = Schedule::new(&p, -1.2, Side::Right);
        let data = run(&r, &sch, Start::natural(class, Side::Right), 30.0, 40.0, 2);
        for with_log in [false, true] {
            let c = analyse(&data, &p, with_log.then_some(&data.log));
            check(class.as_str(), &c, &data, class, 1.0 / 30.0);
            assert!(c
                .segmentation
                .notes
                .iter()
                .any(|n| n.contains("starts inside")));
            assert_eq!(c.segmentation.first, Some(Side::Left));
        }
    }
}

#[test]
fn a_known_first_side_is_honoured_and_a_wrong_one_is_unclear() {
    let mut rng = SplitMix::new(3);
    let r = response(Stability::Monostable, &mut rng);
    let sch = Schedule::new(&Protocol::default(), 1.9, Side::Right);
    let data = run(&r, &sch, Start::Rest, 30.0, 30.0, 1);
    let right = Protocol {
        first: Some(Side::Right),
        ..Protocol::default()
    };
    check(
        "first right",
        &analyse(&data, &right, None),
        &data,
        Stability::Monostable,
        1.0 / 30.0,
    );
    // Told the left roll fired first, the fit can only pick a phase that
    // contradicts the motion: unclear, never a class.
    let left = Protocol {
        first: Some(Side::Left),
        ..Protocol::default()
    };
    let c = analyse(&data, &left, None);
    assert_eq!(c.class, Stability::Unclear, "{}", c.reason);
    assert!(c.margin.is_nan());
}

#[test]
fn a_log_with_its_sides_swapped_is_unclear() {
    let mut rng = SplitMix::new(4);
    for class in [
        Stability::Monostable,
        Stability::Bistable,
        Stability::Latched,
    ] {
        let r = response(class, &mut rng);
        let sch = Schedule::new(&Protocol::default(), 1.0, Side::Left);
        let data = run(&r, &sch, Start::natural(class, Side::Left), 30.0, 26.0, 6);
        let swapped = VoltageLog {
            left: data.log.right.clone(),
            right: data.log.left.clone(),
            t: data.log.t.clone(),
        };
        let c = analyse(&data, &Protocol::default(), Some(&swapped));
        assert_eq!(
            c.class,
            Stability::Unclear,
            "{}: {}",
            class.as_str(),
            c.reason
        );
        // Named for what it is where the motion runs clearly against the
        // log's sides, else as an inconsistent segmentation.
        assert!(
            c.reason
                .contains("the motion goes the other way from the voltage log's rolls")
                || c.reason.contains("inconsistent"),
            "{}",
            c.reason
        );
        println!("{}: {}", class.as_str(), c.reason);
    }
}

#[test]
fn no_motion_is_unclear() {
    let t: Vec<f64> = (0..900).map(|i| i as f64 / 30.0).collect();
    let mut rng = SplitMix::new(1);
    let alpha: Vec<f64> = t.iter().map(|_| 0.02 * normal(&mut rng)).collect();
    let c = cycles::analyse_standard(&t, &alpha, 0.0);
    assert_eq!(c.class, Stability::Unclear);
    assert!(c.margin.is_nan());
}

#[test]
fn contradictory_thresholds_are_refused() {
    let th = Thresholds {
        returns_below: 0.9,
        stays_above: 0.1,
        ..Thresholds::default()
    };
    assert!(th
        .validate()
        .unwrap_err()
        .to_string()
        .contains("returns_below"));
    for bad in [f64::NAN, 0.0, f64::INFINITY, -0.2] {
        let th = Thresholds {
            returns_below: bad,
            ..Thresholds::default()
        };
        assert!(th.validate().is_err(), "{bad}");
    }
}

#[test]
fn bad_voltage_logs_are_named() {
    let dir = support::scratch("vlog");
    let p = dir.join("log.csv");
    std::fs::write(&p, "t_s,v_left_V\n0,0\n1,0\n").unwrap();
    let e = VoltageLog::load(
        &p,
        &tracker::signal::Columns::new("t_s", "v_left_V", "v_right_V"),
    )
    .unwrap_err();
    assert!(matches!(e, tracker::Error::Log { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("log.csv") && e.contains("v_right_V"), "{e}");
    std::fs::write(&p, "t_s,v_left_V,v_right_V\n0,0,0\n1,abc,0\n").unwrap();
    let e = VoltageLog::load(
        &p,
        &tracker::signal::Columns::new("t_s", "v_left_V", "v_right_V"),
    )
    .unwrap_err();
    assert!(matches!(e, tracker::Error::Log { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("log.csv") && e.contains("v_left_V"), "{e}");
}

use support::{rows, tracker};

/// `tracker analyse VIDEO` with the true camera and default rig in `dir`,
/// into `out`, with `extra` arguments.
fn analyse_cli(
    dir: &Path,
    video: &Path,
    out: &Path,
    extra: &[&str],
) -> (Option<i32>, String, String) {
    let cam = dir.join("camera.json");
    let rig = dir.join("rig.toml");
    let mut a = vec![
        "analyse",
        video.to_str().unwrap(),
        "--calib",
        cam.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    tracker(&a)
}

fn column(table: &[Vec<String>], name: &str) -> Vec<String> {
    let i = table[0].iter().position(|h| h == name).unwrap();
    table[1..].iter().map(|r| r[i].clone()).collect()
}

fn numbers(table: &[Vec<String>], name: &str) -> Vec<f64> {
    column(table, name)
        .iter()
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect()
}

/// Rendered runs through `tracker synth` and `tracker analyse`: the
/// cases that were reported wrong (a mono-stable run with the right roll
/// first, on 2/4 and 3/5 s protocols), a latched design that starts held,
/// a bi-stable one at 60 fps in MJPEG, and a video that starts inside an
/// activation; each with the log found beside the runs and with
/// `--no-voltage`, against the truth's own cycles table.
#[test]
fn videos_end_to_end() {
    let dir = support::scratch("cycles-videos");
    let cam = dir.join("camera.json");
    tracker::io::write_json(&cam, &support::truth_camera(false)).unwrap();
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, tracker::rig::Rig::default().to_toml()).unwrap();
    struct Case {
        name: &'static str,
        run: &'static str,
        args: &'static [&'static str],
        class: &'static str,
        on_off: (&'static str, &'static str),
    }
    let cases = [
        Case {
            name: "mono-right-2-4",
            run: "a18c30t150",
            args: &["--first", "right", "--leadin", "1.9", "--periods", "1"],
            class: "monostable",
            on_off: ("2", "4"),
        },
        Case {
            name: "mono-right-3-5",
            run: "a18c30t150",
            args: &[
                "--first",
                "right",
                "--leadin",
                "0.4",
                "--on",
                "3",
                "--off",
                "5",
                "--periods",
                "1",
            ],
            class: "monostable",
            on_off: ("3", "5"),
        },
        Case {
            name: "latched-held",
            run: "a15c18t120",
            args: &[
                "--first",
                "left",
                "--leadin",
                "2.6",
                "--start",
                "held",
                "--periods",
                "1",
                "--responses",
                "table",
            ],
            class: "latched",
            on_off: ("2", "4"),
        },
        Case {
            name: "bi-60fps-mjpeg",
            run: "a15c18t135",
            args: &[
                "--first",
                "right",
                "--leadin",
                "0.3",
                "--fps",
                "60",
                "--format",
                "avi",
                "--duration",
                "13",
            ],
            class: "bistable",
            on_off: ("2", "4"),
        },
        Case {
            name: "cut-inside",
            run: "a18c30t150",
            args: &["--first", "left", "--leadin", "-1", "--duration", "17"],
            class: "monostable",
            on_off: ("2", "4"),
        },
    ];
    let mut worst = std::collections::BTreeMap::new();
    for c in &cases {
        let camp = dir.join(c.name);
        let d = camp.to_str().unwrap();
        let mut args = vec![
            "synth",
            d,
            "--runs",
            c.run,
            "--stills",
            "0",
            "--handheld",
            "0",
            "--quiet",
        ];
        args.extend_from_slice(c.args);
        let (code, _, err) = tracker(&args);
        assert_eq!(code, Some(0), "{}: {err}", c.name);
        let ext = if c.args.contains(&"avi") {
            "avi"
        } else {
            "mp4"
        };
        let video = camp.join(format!("runs/{}.{ext}", c.run));
        let truth = rows(&camp.join(format!("truth/{}_cycles.csv", c.run)));
        let fps: f64 = if c.args.contains(&"60") { 60.0 } else { 30.0 };
        // The 3/5 s protocol comes from the campaign's protocol file, the
        // others from the flags.
        let from_file = c.on_off == ("3", "5");
        if from_file {
            std::fs::write(
                camp.join("calibration/protocol.toml"),
                "on_s = 3.0\noff_s = 5.0\nvoltage_v = 3000\n",
            )
            .unwrap();
        }
        for no_voltage in [false, true] {
            let out = camp.join(if no_voltage { "motion" } else { "log" });
            let mut extra = if from_file {
                vec![]
            } else {
                vec!["--on", c.on_off.0, "--off", c.on_off.1]
            };
            if no_voltage {
                extra.push("--no-voltage");
            }
            let (code, stdout, err) = analyse_cli(&dir, &video, &out, &extra);
            let case = format!("{} (no voltage {no_voltage})", c.name);
            assert_eq!(code, Some(0), "{case}: {stdout}{err}");
            assert_eq!(
                err.contains("found beside the runs"),
                !no_voltage,
                "{case}: {err}"
            );
            let summary: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out.join(format!("{}/summary.json", c.run))).unwrap(),
            )
            .unwrap();
            assert_eq!(summary["class"], c.class, "{case}: {}", summary["reason"]);
            if from_file {
                let notes = summary["segmentation"]["notes"].to_string();
                assert!(notes.contains("protocol.toml"), "{case}: {notes}");
            }
            let got = rows(&out.join(format!("{}/cycles.csv", c.run)));
            assert_eq!(got.len(), truth.len(), "{case}");
            assert_eq!(column(&got, "side"), column(&truth, "side"), "{case}");
            for name in ["t_on_s", "t_off_s"] {
                for (g, t) in numbers(&got, name).iter().zip(numbers(&truth, name)) {
                    assert!((g - t).abs() <= 1.0 / fps, "{case}: {name} {g} vs {t}");
                }
            }
            // Plateaus and held angles are medians of many frames: 0.05
            // deg. A peak is a few frames, so one frame's tracking error
            // (up to 0.13 deg on H.264 at the default noise, docs/validation.md's
            // tracking table) goes into it: 0.1 deg.
            let before = numbers(&got, "angle_before_deg");
            for (name, tol) in [("plateau_deg", 0.05), ("held_deg", 0.05), ("peak_deg", 0.1)] {
                let g = numbers(&got, name);
                let t = numbers(&truth, name);
                for k in 0..g.len() {
                    let moved = (t[k] - before[k]).abs() > 1.0 || name != "peak_deg";
                    if moved && t[k].is_finite() {
                        let e = (g[k] - t[k]).abs();
                        worst
                            .entry(name)
                            .and_modify(|w: &mut f64| *w = w.max(e))
                            .or_insert(e);
                        assert!(e <= tol, "{case}: {name} {} vs {}", g[k], t[k]);
                    }
                }
            }
            for (g, t) in numbers(&got, "t_on_s")
                .iter()
                .zip(numbers(&truth, "t_on_s"))
            {
                let e = (g - t).abs() * fps;
                worst
                    .entry("t_on (frames)")
                    .and_modify(|w: &mut f64| *w = w.max(e))
                    .or_insert(e);
            }
        }
    }
    eprintln!("worst against the truth over the videos: {worst:?}");
    // The same bi-stable video with its log's sides swapped: unclear, a
    // warning and exit code 3, never a class.
    let camp = dir.join("bi-60fps-mjpeg");
    let log = rows(&camp.join("voltage/a15c18t135.csv"));
    let swapped: String = log
        .iter()
        .map(|r| format!("{},{},{}\n", r[0], r[2], r[1]))
        .collect();
    let bad = dir.join("swapped.csv");
    std::fs::write(
        &bad,
        swapped.replace("v_right_V,v_left_V", "v_left_V,v_right_V"),
    )
    .unwrap();
    let out = dir.join("swapped");
    let (code, _, err) = analyse_cli(
        &dir,
        &camp.join("runs/a15c18t135.avi"),
        &out,
        &["--voltage", bad.to_str().unwrap()],
    );
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("unclear")
            && err.contains("the motion goes the other way from the voltage log's rolls"),
        "{err}"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("a15c18t135/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["class"], "unclear");
    assert!(summary["margin"].is_null());
}

/// Played backwards, a mono-stable run looks like a run (rest, swing, hold,
/// swing back) whose swings settle before they happen; bi-stable and
/// latched runs backwards also move against their held states. Every run
/// played backwards is `unclear` (mono-stable ones for that reason),
/// without a log and with its own, unreversed, log; the same runs forwards
/// keep their class. Responses, protocols, lead-ins, frame rates (15 to
/// 120 fps) and noise (0.025 to 0.065 deg) are drawn at random.
#[test]
fn a_run_played_backwards_is_unclear() {
    let mut rng = SplitMix::new(21);
    for k in 0..36 {
        let class = [
            Stability::Monostable,
            Stability::Bistable,
            Stability::Latched,
        ][k % 3];
        let first = if rng.uniform() < 0.5 {
            Side::Left
        } else {
            Side::Right
        };
        let p = Protocol {
            on_s: 1.5 + 1.5 * rng.uniform(),
            off_s: 2.5 + 2.5 * rng.uniform(),
            ..Protocol::default()
        };
        let half = p.on_s + p.off_s;
        let leadin = 0.3 + (half - 0.3) * rng.uniform();
        let fps = [15.0, 30.0, 60.0, 120.0][(k / 3) % 4];
        let periods = 1 + k % 3;
        let extra = 0.04 * rng.uniform();
        let r = response(class, &mut rng);
        let sch = Schedule::new(&p, leadin, first);
        let duration = leadin + 2.0 * periods as f64 * half + 0.5 + rng.uniform();
        let start = Start::natural(class, first);
        let mut data = run(&r, &sch, start, fps, duration, 100 + k as u64);
        let mut noise = SplitMix::new(k as u64);
        for a in &mut data.alpha {
            *a += extra * normal(&mut noise);
        }
        let case = format!(
            "{} {first:?} first, {:.2}/{:.2} s, lead-in {leadin:.2} s, {periods} periods, {fps} fps, \
             noise +{extra:.3}, {:.2} Hz, damping {:.2}",
            class.as_str(),
            p.on_s,
            p.off_s,
            r.natural_hz,
            r.damping
        );
        let forwards = analyse(&data, &p, None);
        assert_eq!(forwards.class, class, "{case}: {}", forwards.reason);
        data.alpha.reverse();
        for with_log in [false, true] {
            let c = analyse(&data, &p, with_log.then_some(&data.log));
            assert_eq!(
                c.class,
                Stability::Unclear,
                "{case}, log {with_log}: backwards read as {}",
                c.class.as_str()
            );
            if class == Stability::Monostable && !with_log {
                assert!(
                    c.reason.contains("backwards in time"),
                    "{case}: {}",
                    c.reason
                );
            }
        }
    }
}
